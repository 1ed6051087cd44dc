//! Hidden Markov models with sparse transitions and Gaussian-mixture emissions.
//!
//! The paper decodes the class of every step along a path with a *hierarchical*
//! left-right HMM: each class is a Bakis chain of `J` states (self, next, skip-one), and
//! the last state of a chain may pass to the first state of another class's chain
//! ([`Transitions::bakis`]). Emissions are Gaussian mixtures over the layers' logits
//! ([`Gmm`]).
//!
//! Transitions are stored sparsely (successor and predecessor lists over one edge array),
//! so structural zeros cost nothing: the forward–backward recursions and Viterbi cost
//! `O(T (edges + n M F))`, not `O(T n²)`. All inference is numerically stable for very long
//! sequences: forward–backward is scaled per step (emissions are exponentiated relative to
//! their per-step maximum), Viterbi works in log space.
//!
//! Layout: [`topology`] (sparse transitions, Bakis chains), [`gmm`] (emissions),
//! [`transform`] (logit input), [`infer`] (forward–backward, Viterbi), [`train`]
//! (Baum–Welch), [`sample`], [`model`] (states grouped into classes: the path decoder),
//! [`online`] (streaming and fixed-lag decoding), [`file`](mod@file) (JSON model files),
//! [`sequences`] (batches of sequences, in parallel).

mod backward;
mod emission_stats;
mod error;
pub mod file;
pub mod gmm;
pub mod infer;
mod log_space;
mod max_plus;
pub mod model;
pub mod online;
pub mod sample;
pub mod sequences;
mod sum_product;
pub mod topology;
pub mod train;
pub mod transform;
mod vexp;

pub use error::HmmError;
pub use gmm::{CovarianceType, Gmm};
pub use infer::{Hmm, Posteriors};
pub use model::{ClassModel, Decoding};
pub use online::{LaggedDecision, OnlineDecoder};
pub use topology::Transitions;
pub use train::{EmissionPriors, FitReport, ParamSet, SufficientStats, TrainOptions};
pub use transform::InputTransform;
