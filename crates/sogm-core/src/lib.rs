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
//!   counts, exact ray traversal, scan integration with an inverse sensor model, fusion,
//!   cropping, and files (`.npz`, ROS `nav_msgs/OccupancyGrid`, `map_server` PGM + YAML).
//! - [`hmm`]: HMMs with sparse transitions (the paper's hierarchical Bakis topology) and
//!   Gaussian-mixture emissions; scaled forward–backward, Viterbi, Baum–Welch, sampling.
//! - [`kmeans`]: deterministic Lloyd's k-means from given centres.
//! - [`supercell`]: multi-channel SLIC with masks, SLICO and connectivity enforcement;
//!   statistics, clustered grid, point cloud, refinement and quality metrics.
//! - [`path`]: the cells of a planned path, in order, with their distance along it.
//! - [`classify`]: F1 scores and the confusion matrix of a decoding; the baselines.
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
pub mod grid;
pub mod hmm;
pub mod kmeans;
pub mod logodds;
pub mod path;
pub mod supercell;
