//! quadwalk-model (being written).
