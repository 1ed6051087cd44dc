//! # sogm-core
//!
//! The engine of **sogm**: semantic occupancy grid maps (SOGMs), fused from a robot's
//! classifiers, and the tools that turn them into a decision about the path ahead, after
//! the paper "Path Evaluation via HMM on Semantical Occupancy Grid Maps" (Korthals, Exner,
//! Schöpping, Hesse).
//!
//! This crate has no Python, no simulator and no threads it did not ask for, so that an
//! onboard controller can link it alone.
//!
//! ## Modules
//!
//! - [`logodds`]: probabilities, log-odds and the logit clipping shared by every module.
//! - [`grid`]: the semantic grid — geometry, log-odds layers with clamping, observation
//!   counts, exact ray traversal, scan integration with an inverse sensor model, ray
//!   casting (OctoMap's `castRay`), fusion, cropping, and files (`.npz`, ROS
//!   `nav_msgs/OccupancyGrid`, `map_server` PGM + YAML).
//! - [`hmm`]: HMMs with sparse transitions (the paper's hierarchical Bakis topology) and
//!   Gaussian-mixture emissions (hmmlearn's spherical, diagonal, full and tied
//!   covariances); scaled forward–backward, Viterbi, Baum–Welch with optional MAP priors,
//!   sampling.
//! - [`kmeans`]: deterministic Lloyd's k-means from given centres.
//! - [`supercell`]: multi-channel SLIC with masks, SLICO, connectivity enforcement,
//!   optional Gaussian smoothing and CIELAB conversion; statistics, clustered grid, point
//!   cloud, refinement and quality metrics.
//! - [`path`]: the cells of a planned path, in order, with their distance along it.
//! - [`classify`]: F1 scores and the confusion matrix of a decoding; the baselines.
//!
//! ## Guide: the whole pipeline on a controller
//!
//! 1. **Map.** A [`grid::SemanticGrid`] fuses each classifier's evidence into its layer:
//!    [`grid::SemanticGrid::integrate_scan`] with a [`grid::InverseSensorModel`] per layer.
//! 2. **Segment.** [`supercell::slic()`] groups cells whose (logit) probabilities agree;
//!    [`supercell::SupercellStats`] gives each supercell's mean, the clustered grid and
//!    the point cloud.
//! 3. **Read a path.** [`path::traverse_path`] lists the cells of a planned trajectory;
//!    the observation of a step is its supercell's mean probability.
//! 4. **Decode.** A [`hmm::ClassModel`] (trained in Python with `sogm.BakisHMM` and saved,
//!    or built here) gives the class of every step; [`hmm::OnlineDecoder`] does it one
//!    observation at a time.
//!
//! ```
//! use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
//! use sogm_core::hmm::{ClassModel, Decoding, Gmm, InputTransform};
//! use sogm_core::logodds::{logit_clipped, probability, DEFAULT_EPS};
//! use sogm_core::path::traverse_path;
//! use sogm_core::supercell::{slic, SlicParams, SupercellStats};
//!
//! // 1. A 1 m x 0.4 m strip at 2 cm; an obstacle between x = 0.5 and 0.7 m, scanned
//! //    from both ends.
//! let g = GridGeometry::new(50, 20, 0.02, [0.0, 0.0])?;
//! let mut grid = SemanticGrid::with_layer_names(g, &["obstacle"])?;
//! let model = [LayerModel::new(0, InverseSensorModel::from_probabilities(0.4, 0.7)?)];
//! for (origin, face) in [([0.05, 0.2], 0.5), ([0.95, 0.2], 0.7)] {
//!     let ends: Vec<[f64; 2]> = (0..19).map(|i| [face, 0.01 + 0.02 * i as f64]).collect();
//!     for _ in 0..3 {
//!         grid.integrate_scan(origin, &ends, &vec![true; ends.len()], &model)?;
//!     }
//! }
//! // 2. Supercells on the logits.
//! let logits: Vec<f64> = grid.probabilities().iter().map(|&p| logit_clipped(p, DEFAULT_EPS)).collect();
//! let seg = slic(&logits, 20, 50, 1, None, &SlicParams { n_segments: 25, compactness: 0.3, ..Default::default() })
//!     .expect("slic");
//! let stats = SupercellStats::compute(&seg.labels, 20, 50, &logits, 1).expect("stats");
//! // 3. A path along the strip; each step reads its supercell's mean probability.
//! let steps = traverse_path(&g, &[[0.01, 0.21], [0.99, 0.21]])?;
//! let obs: Vec<f64> = steps.cells.iter()
//!     .map(|&(ix, iy)| probability(stats.mean[seg.labels[iy * 50 + ix] as usize]))
//!     .collect();
//! // 4. Two classes, free and obstacle, as Bakis chains of 2 states on the logits.
//! let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-1.0, -1.0, 1.0, 1.0], vec![0.3; 4])?;
//! let m = ClassModel::bakis(vec!["free".into(), "obstacle".into()], 2, 1, 0.3, e, InputTransform::logit())?;
//! let classes = m.decode_classes(&obs, Decoding::Viterbi)?;
//! assert_eq!(classes.first(), Some(&0)); // free near the start
//! assert!(classes.contains(&1)); // the obstacle is found on the way
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Example: integrate one laser scan
//!
//! ```
//! use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
//!
//! let geometry = GridGeometry::new(200, 200, 0.01, [0.0, 0.0])?;
//! let mut grid = SemanticGrid::with_layer_names(geometry, &["anomaly", "corner", "obstacle"])?;
//! let obstacle = grid.layer_index("obstacle")?;
//! let model = [LayerModel::new(obstacle, InverseSensorModel::from_probabilities(0.4, 0.7)?)];
//! // Three beams from the middle of the map; the first two hit something.
//! let ends = [[1.5, 1.0], [1.0, 1.5], [0.2, 1.0]];
//! let hits = [true, true, false];
//! let update = grid.integrate_scan([1.0, 1.0], &ends, &hits, &model)?;
//! assert_eq!(update.hit_cells, 2);
//! assert!(grid.probability(150, 100, obstacle)? > 0.6);
//! # Ok::<(), sogm_core::grid::GridError>(())
//! ```
#![warn(missing_docs)]

pub mod classify;
mod far_scale;
pub mod grid;
pub mod hmm;
pub mod kmeans;
pub mod logodds;
pub mod path;
pub mod supercell;
