//! The errors of the [`supercell`](super) module.

/// Everything that can go wrong when segmenting a grid or computing supercell statistics.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SupercellError {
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
    #[error("{argument} has {got} elements, expected {expected}")]
    LengthMismatch {
        /// The argument's name.
        argument: &'static str,
        /// The size it must have.
        expected: usize,
        /// Its size.
        got: usize,
    },
    /// NaN or infinity in the features.
    #[error("{argument} must be finite, but element {index} is NaN or infinite")]
    NonFinite {
        /// The argument's name.
        argument: &'static str,
        /// Flat index of the first bad value.
        index: usize,
    },
}
