//! The errors of the [`grid`](super) module.

/// Everything that can go wrong when building, updating, reading or storing a grid.
///
/// Every variant says what was wrong and what was expected; an operation that returns one
/// has left the grid exactly as it was.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridError, GridGeometry, SemanticGrid};
/// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(4, 3, 0.1, [0.0, 0.0])?, &["obstacle"])?;
/// let err = g.add_log_odds(4, 0, 0, 0.85).unwrap_err();
/// assert!(matches!(err, GridError::CellOutOfRange { ix: 4, width: 4, .. }));
/// assert_eq!(err.to_string(), "cell (4, 0) is outside the 4 x 3 map");
/// assert_eq!(g.count_at(3, 0, 0)?, 0); // and the grid is as it was
/// # Ok::<(), GridError>(())
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// An argument had a value outside its domain (a zero size, a negative resolution,
    /// inverted clamping bounds, an empty window, ...).
    #[error("invalid {argument}: expected {expected}, got {got}")]
    InvalidArgument {
        /// The argument's name.
        argument: &'static str,
        /// What the argument must be.
        expected: String,
        /// What it was.
        got: String,
    },
    /// A grid (or a file header) asked for more values than [`MAX_VALUES`](super::MAX_VALUES).
    #[error("a grid of {values} values (cells x layers) is larger than the limit of {limit}")]
    TooLarge {
        /// Values requested.
        values: u128,
        /// The limit.
        limit: u64,
    },
    /// A layer name that the grid does not have.
    #[error("unknown layer {name:?}; the grid has layers: {available}")]
    UnknownLayer {
        /// The name asked for.
        name: String,
        /// The grid's layer names, comma separated.
        available: String,
    },
    /// A layer index `>= N`.
    #[error("layer index {index} out of range for a grid of {n_layers} layers")]
    LayerIndexOutOfRange {
        /// The index asked for.
        index: usize,
        /// Number of layers of the grid.
        n_layers: usize,
    },
    /// A cell index outside the map.
    #[error("cell ({ix}, {iy}) is outside the {width} x {height} map")]
    CellOutOfRange {
        /// Column asked for.
        ix: i64,
        /// Row asked for.
        iy: i64,
        /// Map width in cells.
        width: usize,
        /// Map height in cells.
        height: usize,
    },
    /// A world point outside the map where one inside was needed.
    #[error("point {index} at ({x}, {y}) is outside the map ({geometry})")]
    PointOutsideMap {
        /// Position of the point in its array.
        index: usize,
        /// World x.
        x: f64,
        /// World y.
        y: f64,
        /// The map's geometry.
        geometry: String,
    },
    /// NaN or infinity where a finite number was needed.
    #[error("{argument} must be finite, but element {index} is NaN or infinite")]
    NonFinite {
        /// The argument's name.
        argument: &'static str,
        /// Position of the first bad element.
        index: usize,
    },
    /// Arrays that must have the same length do not.
    #[error("{argument}: expected length {expected}, got length {got}")]
    LengthMismatch {
        /// The argument's name.
        argument: &'static str,
        /// The length it must have.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// Two grids that must have the same geometry and layers do not.
    #[error("grid geometry mismatch: expected {expected}, got {got}")]
    GeometryMismatch {
        /// This grid's geometry.
        expected: String,
        /// The other grid's geometry.
        got: String,
    },
    /// A file that is truncated, foreign or inconsistent.
    #[error("invalid {format} file: {reason}")]
    Format {
        /// The file format (`npz`, `PGM`, `map_server YAML`, ...).
        format: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A file written by a newer version of sogm.
    #[error(
        "unsupported {format} format version {found}; this sogm reads versions up to {supported}"
    )]
    UnsupportedVersion {
        /// The file format.
        format: &'static str,
        /// The version in the file.
        found: u64,
        /// The newest version this library reads.
        supported: u64,
    },
    /// The operating system refused to read or write a file.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file's path.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl GridError {
    /// A [`GridError::Format`] error.
    pub(crate) fn format(format: &'static str, reason: impl Into<String>) -> Self {
        GridError::Format {
            format,
            reason: reason.into(),
        }
    }

    /// A [`GridError::Io`] error for `path`.
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        GridError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
