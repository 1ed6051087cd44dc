//! The errors of the [`supercell`](super) module.

/// Everything that can go wrong when segmenting a grid or computing supercell statistics.
///
/// # Example
/// ```
/// use sogm_core::supercell::{slic, SlicParams, SupercellError};
/// let p = SlicParams { n_segments: 4, ..Default::default() };
/// let err = slic(&[0.0; 6], 2, 3, 1, None, &SlicParams { compactness: 0.0, ..p.clone() }).unwrap_err();
/// assert!(matches!(err, SupercellError::InvalidArgument { argument: "compactness", .. }));
/// assert!(matches!(slic(&[0.0; 5], 2, 3, 1, None, &p), Err(SupercellError::LengthMismatch { .. })));
/// ```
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
    #[error("{argument}: expected {expected} elements, got {got}")]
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
