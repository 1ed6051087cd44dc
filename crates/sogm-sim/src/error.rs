//! The errors of the simulator.

/// Everything that can go wrong when building or running a simulation.
///
/// # Example
/// ```
/// use sogm_sim::scene::Scene;
/// use sogm_sim::SimError;
/// let err = Scene::from_json("{\"floor\": [1, 1], \"colour\": 3}").unwrap_err();
/// assert!(matches!(err, SimError::InvalidScene(_)));
/// assert!(err.to_string().starts_with("invalid scene: "));
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A scene that is not physically sensible (negative sizes, objects off the table,
    /// overlapping objects) or a scene file with unknown or missing fields.
    #[error("invalid scene: {0}")]
    InvalidScene(String),
    /// Sensor or run parameters out of range.
    #[error("invalid {argument}: expected {expected}, got {got}")]
    InvalidArgument {
        /// The parameter's name.
        argument: &'static str,
        /// What it must be.
        expected: String,
        /// What it was.
        got: String,
    },
    /// A commanded path that would leave the table or enter an object, or a table with
    /// no free room for the robot to map.
    #[error("unsafe path: {0}")]
    UnsafePath(String),
    /// The caller stopped the run: its progress callback returned `ControlFlow::Break`
    /// after `step` of the run's `steps` steps (see
    /// [`simulate_mapping_cancellable`](crate::run::simulate_mapping_cancellable)).
    #[error("the mapping run was stopped after {step} of {steps} steps")]
    Stopped {
        /// Steps run before the stop.
        step: usize,
        /// Steps the run would have taken.
        steps: usize,
    },
    /// An error of the grid the simulator writes into.
    #[error(transparent)]
    Grid(#[from] sogm_core::grid::GridError),
}

impl SimError {
    /// An [`InvalidArgument`](Self::InvalidArgument) for `argument`: what it must be and
    /// what it was.
    pub(crate) fn invalid(
        argument: &'static str,
        expected: impl Into<String>,
        got: impl std::fmt::Debug,
    ) -> Self {
        Self::InvalidArgument {
            argument,
            expected: expected.into(),
            got: format!("{got:?}"),
        }
    }
}
