//! Output files of a run: its summary ([`summary`], `summary.json`), its CSV
//! tables ([`tables`]), all written atomically ([`atomic`]).

pub mod atomic;
pub mod outcome;
pub mod summary;
pub mod tables;
