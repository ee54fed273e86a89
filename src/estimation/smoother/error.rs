//! The smoother's error type: bad input is reported, never a panic.

/// Errors of the smoother. Bad input is reported, never a panic.
#[derive(Debug, thiserror::Error)]
pub enum SmootherError {
    /// A sample's tendon triples do not match the model's sections.
    #[error("sample {sample}: expected tendon lengths for {expected} section(s), got {got}")]
    SectionCount {
        /// Sample index.
        sample: usize,
        /// Sections in the model.
        expected: usize,
        /// Triples given.
        got: usize,
    },
    /// A value breaks a rule.
    #[error("{what} = {value}: {rule}")]
    InvalidInput {
        /// What was wrong.
        what: String,
        /// The offending value.
        value: String,
        /// The rule it breaks.
        rule: String,
    },
    /// A factor's key does not fit the graph.
    #[error("factor {factor}, key {key}: {reason}")]
    BadKey {
        /// Factor index.
        factor: usize,
        /// The key(s).
        key: String,
        /// Why.
        reason: String,
    },
    /// No samples.
    #[error("the graph needs at least one sample")]
    Empty,
    /// The information matrix is singular (a variable is unconstrained).
    #[error(
        "information matrix not positive definite at sample {sample} (an unconstrained variable?)"
    )]
    NotPositiveDefinite {
        /// First sample block whose pivot failed.
        sample: usize,
    },
    /// A JSON document could not be read or does not follow the schema.
    #[error("graph JSON: {0}")]
    Json(String),
}
