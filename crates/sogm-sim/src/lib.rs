//! # sogm-sim
//!
//! A fast, deterministic ray-cast simulator of the AMiRo mini-robot on a table top,
//! replacing the paper's Gazebo recordings: it produces semantic occupancy grid maps and
//! their ground truth in seconds.
//!
//! - [`scene`]: floor, table and objects (mugs, boxes, books), random or from JSON, each
//!   with its ground-truth class.
//! - [`world`]: the scene as rapier colliders; rays through rapier's BVH query pipeline.
//! - [`amiro`]: the robot (size, differential-drive kinematics with limits) and a path
//!   planner that keeps it on the table and off the objects.
//! - [`sensors`]: the tilted Hokuyo-like laser scanner and the front camera with its
//!   simulated anomaly detector.
//! - [`texture`]: table-top patches (stains, tape, glare) that the detectors misread
//!   every time they look, the persistent part of a SOGM's noise.
//! - [`ism`]: classifiers and inverse sensor models of the three layers (anomaly,
//!   corner, obstacle), written through `sogm-core`'s scan API.
//! - [`run`]: mapping runs (coverage at 10 Hz, odometry noise), the ground-truth raster,
//!   evaluation paths.
//!
//! Nothing in `sogm-core` depends on this crate.
#![warn(missing_docs)]

pub mod amiro;
mod error;
mod exact_cylinder;
pub mod ism;
pub mod run;
pub mod scene;
pub mod sensors;
pub mod texture;
pub mod world;

pub use error::SimError;

/// The layer names the simulator writes, in the default order of the paper's SOGM.
///
/// # Example
/// ```
/// assert_eq!(sogm_sim::DEFAULT_LAYERS, ["anomaly", "corner", "obstacle"]);
/// ```
pub const DEFAULT_LAYERS: [&str; 3] = ["anomaly", "corner", "obstacle"];

/// The revision of what the simulator computes, raised whenever the same scene,
/// parameters and seed give another map, ground truth or path: caches of simulated maps
/// (such as `sogm reproduce`'s) key on it, so that they never serve what older code made.
///
/// Revision 2: the mugs' rays are cast exactly (parry's GJK cast was wrong on about 2 % of
/// the rays reaching a mug).
///
/// # Example
/// ```
/// assert!(sogm_sim::OUTPUT_REVISION >= 2);
/// ```
pub const OUTPUT_REVISION: u32 = 2;
