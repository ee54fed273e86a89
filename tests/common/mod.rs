//! Shared test data.
pub mod climb_data;
pub mod smoother_checks;
