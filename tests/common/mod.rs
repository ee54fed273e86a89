//! Shared test data.
pub mod climb_data;
