//! Supercells: segmentation of a semantic grid into compact regions whose cells do not
//! contradict each other.
//!
//! SOGMs are noisy, sparse, and their layers are mis-registered against each other; the
//! paper groups neighbouring cells into supercells and lets each cell read its
//! supercell's statistics. [`slic`](fn@slic) is multi-channel SLIC over any number of float
//! features (the caller chooses the feature space; for SOGMs the logits of the layer
//! probabilities) with a mask of cells to leave out (never-observed cells), SLICO, early
//! stopping and connectivity enforcement; [`connectivity`] makes every label one
//! connected piece of a bounded size; [`stats`] gives each supercell's statistics, the
//! clustered grid and the topometric point cloud; [`refine`] splits and merges supercells
//! by their variance; [`metrics`] scores a segmentation against ground truth. For colour
//! images and noisy inputs, SLIC can first convert sRGB to CIELAB ([`colour`]) and smooth
//! the grid with a Gaussian ([`smoothing`]), as scikit-image's `slic` does.

pub mod colour;
pub mod connectivity;
mod error;
pub mod metrics;
pub mod refine;
mod search_window;
pub mod slic;
pub mod smoothing;
pub mod stats;

pub use error::SupercellError;
pub use slic::{Segmentation, SlicInput, SlicParams, slic};
pub use stats::{PointCloud, SupercellStats};
