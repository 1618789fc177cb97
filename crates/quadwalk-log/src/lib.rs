//! quadwalk-log (being written).
