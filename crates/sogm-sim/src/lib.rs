//! # sogm-sim
//!
//! The table-top simulator of the AMiRo mini-robot that produces semantic occupancy grid
//! maps and their ground truth for sogm. This crate is a skeleton for now: the scene, the
//! robot, its sensors and inverse sensor models land with the simulator issue. It already
//! fixes the boundary: the simulator writes into [`sogm_core::grid::SemanticGrid`] through
//! its ray and scan API, and nothing in `sogm-core` depends on this crate.
#![warn(missing_docs)]

/// The layer names the simulator writes, in the default order of the paper's SOGM.
///
/// # Example
/// ```
/// assert_eq!(sogm_sim::DEFAULT_LAYERS, ["anomaly", "corner", "obstacle"]);
/// ```
pub const DEFAULT_LAYERS: [&str; 3] = ["anomaly", "corner", "obstacle"];
