//! quadwalk-robot (being written).
#![no_std]
