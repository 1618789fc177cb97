//! quadwalk-config (being written).
