//! Shared fixtures of the workspace tests: the seed's reference data and small helpers.
