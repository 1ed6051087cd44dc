//! The errors of the [`hmm`](super) module.

/// Everything that can go wrong when building or using an HMM.
///
/// # Example
/// ```
/// use sogm_core::hmm::{Gmm, HmmError};
/// // every error names the argument, what was expected and what came
/// let err = Gmm::diag(1, 2, 1, vec![0.5, 0.6], vec![0.0, 1.0], vec![1.0, 1.0]).unwrap_err();
/// assert!(matches!(err, HmmError::NotStochastic { argument: "weights", .. }));
/// let err = Gmm::diag(1, 1, 1, vec![1.0], vec![0.0, 1.0], vec![1.0]).unwrap_err();
/// assert!(matches!(err, HmmError::LengthMismatch { expected: 1, got: 2, .. }));
/// assert_eq!(err.to_string(), "means: expected length 1, got length 2");
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HmmError {
    /// An argument had a value outside its domain.
    #[error("invalid {argument}: expected {expected}, got {got}")]
    InvalidArgument {
        /// The argument's name.
        argument: &'static str,
        /// What it must be.
        expected: String,
        /// What it was.
        got: String,
    },
    /// Arrays whose sizes must agree do not.
    #[error("{argument}: expected length {expected}, got length {got}")]
    LengthMismatch {
        /// The argument's name.
        argument: &'static str,
        /// The length it must have.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// NaN or infinity in an observation or parameter.
    #[error("{argument} must be finite, but element {index} is NaN or infinite")]
    NonFinite {
        /// The argument's name.
        argument: &'static str,
        /// Flat index of the first bad element.
        index: usize,
    },
    /// A probability vector that does not sum to one (or has negative entries).
    #[error(
        "{argument} row {row} must be a probability distribution (non-negative, sum 1), sums to {sum}"
    )]
    NotStochastic {
        /// The argument's name.
        argument: &'static str,
        /// The offending row.
        row: usize,
        /// Its sum.
        sum: f64,
    },
    /// An empty observation sequence.
    #[error("observation sequences must not be empty")]
    EmptySequence,
    /// The sequence has probability zero under the model (no state path explains it).
    #[error(
        "the observation sequence is impossible under the model (probability 0 at step {step})"
    )]
    ImpossibleSequence {
        /// The first step at which every path has probability zero.
        step: usize,
    },
    /// The operating system refused to read or write a model file.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file's path.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}
