//! The semantic occupancy grid map (SOGM).
//!
//! A [`SemanticGrid`] is `N` named layers over one [`GridGeometry`]: layer `k` holds, for
//! every cell `m`, the log-odds `L_k(m)` that the layer's classifier (obstacle, corner,
//! anomaly, ...) fired there. Evidence is fused by adding the inverse sensor model's
//! log-odds and clamping to the layer's bounds (OctoMap's clamping policy, default
//! `[-2.0, 3.5]`):
//!
//! ```text
//! L(m | z_1:t) = clamp(L(m | z_1:t-1) + L(m | z_t, x_t), l_min, l_max)
//! ```
//!
//! Storage is row-major, channel-last `(H, W, N)` as in scikit-image: the value of layer
//! `k` at cell `(ix, iy)` is at `(iy * W + ix) * N + k`. Cell `(0, 0)` sits at the map
//! origin (as in `nav_msgs/OccupancyGrid`), `x` grows to the right and `y` up, and a world
//! point maps to `ix = floor((x - origin_x) / resolution)`. Next to the log-odds the grid
//! counts the updates of every cell and layer, so "never observed" is known, not guessed
//! from `L = 0`.
//!
//! Submodules: [`traverse`] (exact Amanatides–Woo cell traversal), [`scan`] (rays and
//! scans with an inverse sensor model and OctoMap's once-per-scan rule), [`npz`]
//! (self-describing `.npz` files), [`ros`] (`nav_msgs/OccupancyGrid` data and the
//! `map_server` PGM + YAML pair), [`raycast`] (the first occupied cell along a ray, as
//! OctoMap's `castRay`).
//!
//! Every fallible operation checks all of its input before it changes anything, so an
//! error leaves the grid exactly as it was.

mod cell_buffer;
mod error;
#[cfg(feature = "npz")]
pub mod npz;
pub mod raycast;
mod reframe;
pub mod ros;
pub mod scan;
pub mod traverse;

use cell_buffer::CellBuffer;
pub use error::GridError;
pub use scan::{InverseSensorModel, LayerModel, ScanScratch, ScanUpdate};
pub use traverse::CellTraversal;

use crate::logodds;

/// The most values (cells x layers) a grid may hold: 2^30, about 4 GiB of log-odds plus
/// 4 GiB of counts. Larger requests (for example a corrupt file header) are refused
/// before anything is allocated.
pub const MAX_VALUES: u64 = 1 << 30;

/// OctoMap's default lower clamping bound of a layer's log-odds (p ≈ 0.12).
pub const DEFAULT_CLAMP_MIN: f32 = -2.0;
/// OctoMap's default upper clamping bound of a layer's log-odds (p ≈ 0.97).
pub const DEFAULT_CLAMP_MAX: f32 = 3.5;

/// Where the grid lies in the world and how fine it is.
///
/// # Example
/// ```
/// use sogm_core::grid::GridGeometry;
/// // 4 m x 2 m at 10 cm, the map's lower-left corner at (-2, -1) as in a map_server YAML
/// let g = GridGeometry::new(40, 20, 0.1, [-2.0, -1.0])?;
/// assert_eq!((g.width, g.height, g.n_cells()), (40, 20, 800));
/// assert_eq!(g.to_string(), "40 x 20 cells of 0.1 m at origin (-2, -1)");
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    /// Number of cells along x (columns).
    pub width: usize,
    /// Number of cells along y (rows).
    pub height: usize,
    /// Edge length of a square cell in metres.
    pub resolution: f64,
    /// World coordinates `[x, y]` (metres) of the lower-left corner of cell `(0, 0)`.
    pub origin: [f64; 2],
}

impl GridGeometry {
    /// Checks and builds a geometry.
    ///
    /// # Errors
    /// [`GridError::InvalidArgument`] for a zero width or height, a resolution that is not
    /// finite and positive or a non-finite origin; [`GridError::TooLarge`] if the grid
    /// would have more than [`MAX_VALUES`] cells.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::GridGeometry;
    /// let g = GridGeometry::new(300, 200, 0.05, [-7.5, -5.0])?;
    /// assert_eq!(g.world_to_cell(0.0, 0.0), Some((150, 100)));
    /// assert!(GridGeometry::new(0, 10, 0.05, [0.0, 0.0]).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 2],
    ) -> Result<Self, GridError> {
        if width == 0 || height == 0 {
            return Err(GridError::InvalidArgument {
                argument: "width/height",
                expected: "at least 1 cell in each direction".into(),
                got: format!("width={width}, height={height}"),
            });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(GridError::InvalidArgument {
                argument: "resolution",
                expected: "a finite number of metres per cell > 0".into(),
                got: format!("{resolution}"),
            });
        }
        if !(origin[0].is_finite() && origin[1].is_finite()) {
            return Err(GridError::InvalidArgument {
                argument: "origin",
                expected: "finite world coordinates".into(),
                got: format!("{origin:?}"),
            });
        }
        check_size(width as u64, height as u64, 1)?;
        Ok(Self {
            width,
            height,
            resolution,
            origin,
        })
    }

    /// Number of cells, `width * height`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::GridGeometry;
    /// assert_eq!(GridGeometry::new(300, 200, 0.05, [0.0, 0.0])?.n_cells(), 60_000);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn n_cells(&self) -> usize {
        self.width * self.height
    }

    /// Continuous grid coordinates of a world point: `((x - ox) / res, (y - oy) / res)`.
    /// The integer part is the cell index.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::GridGeometry;
    /// let g = GridGeometry::new(10, 10, 0.5, [-1.0, 2.0])?;
    /// assert_eq!(g.to_grid_coords(0.25, 3.0), (2.5, 2.0)); // in cell (2, 2)
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    #[inline]
    pub fn to_grid_coords(&self, x: f64, y: f64) -> (f64, f64) {
        (
            (x - self.origin[0]) / self.resolution,
            (y - self.origin[1]) / self.resolution,
        )
    }

    /// The (possibly outside) cell of a world point, `floor` of its grid coordinates,
    /// saturated to the `i64` range.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::GridGeometry;
    /// let g = GridGeometry::new(10, 10, 0.5, [0.0, 0.0])?;
    /// assert_eq!(g.world_to_cell_unbounded(-0.2, 7.3), (-1, 14)); // outside the map
    /// assert_eq!(g.world_to_cell(-0.2, 7.3), None);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    #[inline]
    pub fn world_to_cell_unbounded(&self, x: f64, y: f64) -> (i64, i64) {
        let (gx, gy) = self.to_grid_coords(x, y);
        (gx.floor() as i64, gy.floor() as i64)
    }

    /// The cell `(ix, iy)` containing a world point, or `None` outside the map or for a
    /// non-finite point. Cells are half-open: a point on a cell border belongs to the cell
    /// with the larger index.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::GridGeometry;
    /// let g = GridGeometry::new(10, 10, 0.5, [0.0, 0.0])?;
    /// assert_eq!(g.world_to_cell(1.0, 0.49), Some((2, 0))); // x = 1.0 is on a border: cell 2
    /// assert_eq!(g.world_to_cell(5.0, 0.0), None); // the right edge is outside
    /// assert_eq!(g.world_to_cell(f64::NAN, 0.0), None);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    #[inline]
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (ix, iy) = self.world_to_cell_unbounded(x, y);
        self.contains_cell(ix, iy)
            .then_some((ix as usize, iy as usize))
    }

    /// Whether `(ix, iy)` is a cell of this map.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::GridGeometry;
    /// let g = GridGeometry::new(3, 2, 1.0, [0.0, 0.0])?;
    /// assert!(g.contains_cell(2, 1));
    /// assert!(!g.contains_cell(3, 1) && !g.contains_cell(0, -1));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    #[inline]
    pub fn contains_cell(&self, ix: i64, iy: i64) -> bool {
        ix >= 0 && iy >= 0 && (ix as u64) < self.width as u64 && (iy as u64) < self.height as u64
    }

    /// World coordinates of the centre of cell `(ix, iy)`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::GridGeometry;
    /// let g = GridGeometry::new(10, 10, 0.5, [-1.0, 0.0])?;
    /// assert_eq!(g.cell_center(0, 3), [-0.75, 1.75]);
    /// assert_eq!(g.world_to_cell(-0.75, 1.75), Some((0, 3)));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    #[inline]
    pub fn cell_center(&self, ix: i64, iy: i64) -> [f64; 2] {
        [
            self.origin[0] + (ix as f64 + 0.5) * self.resolution,
            self.origin[1] + (iy as f64 + 0.5) * self.resolution,
        ]
    }
}

impl std::fmt::Display for GridGeometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} x {} cells of {} m at origin ({}, {})",
            self.width, self.height, self.resolution, self.origin[0], self.origin[1]
        )
    }
}

/// Refuses grids of more than [`MAX_VALUES`] values before anything is allocated.
pub(crate) fn check_size(width: u64, height: u64, layers: u64) -> Result<(), GridError> {
    let values = (width as u128) * (height as u128) * (layers as u128);
    if values > MAX_VALUES as u128 {
        return Err(GridError::TooLarge {
            values,
            limit: MAX_VALUES,
        });
    }
    Ok(())
}

/// One named layer of a semantic grid with its clamping bounds.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, Layer, SemanticGrid};
/// let layers = vec![Layer::new("obstacle"), Layer::with_clamp("anomaly", -1.0, 1.0)];
/// let mut g = SemanticGrid::new(GridGeometry::new(2, 2, 0.1, [0.0, 0.0])?, layers)?;
/// g.add_log_odds(0, 0, 1, 5.0)?;
/// assert_eq!(g.log_odds_at(0, 0, 1)?, 1.0); // the anomaly layer's own bound
/// assert_eq!(g.layers()[0].clamp_max, 3.5); // OctoMap's default
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// The classifier's name, unique within a grid (for example `"obstacle"`).
    pub name: String,
    /// Lower clamping bound of the log-odds.
    pub clamp_min: f32,
    /// Upper clamping bound of the log-odds.
    pub clamp_max: f32,
}

impl Layer {
    /// A layer with OctoMap's default clamping bounds `[-2.0, 3.5]`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{DEFAULT_CLAMP_MAX, DEFAULT_CLAMP_MIN, Layer};
    /// let l = Layer::new("corner");
    /// assert_eq!((l.name.as_str(), l.clamp_min, l.clamp_max), ("corner", DEFAULT_CLAMP_MIN, DEFAULT_CLAMP_MAX));
    /// ```
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            clamp_min: DEFAULT_CLAMP_MIN,
            clamp_max: DEFAULT_CLAMP_MAX,
        }
    }

    /// A layer with the given clamping bounds (checked when the grid is built).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, Layer, SemanticGrid};
    /// let geometry = GridGeometry::new(2, 2, 0.1, [0.0, 0.0])?;
    /// assert!(SemanticGrid::new(geometry, vec![Layer::with_clamp("a", -1.0, 2.0)]).is_ok());
    /// // bounds must straddle 0 (the unobserved log-odds): refused when the grid is built
    /// assert!(SemanticGrid::new(geometry, vec![Layer::with_clamp("a", 0.5, 2.0)]).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn with_clamp(name: impl Into<String>, clamp_min: f32, clamp_max: f32) -> Self {
        Self {
            name: name.into(),
            clamp_min,
            clamp_max,
        }
    }

    #[inline]
    fn clamp(&self, value: f32) -> f32 {
        value.clamp(self.clamp_min, self.clamp_max)
    }
}

/// A semantic occupancy grid map: `N` log-odds layers over one geometry, with per-cell,
/// per-layer observation counts.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, SemanticGrid};
/// let mut grid = SemanticGrid::with_layer_names(
///     GridGeometry::new(4, 3, 0.5, [0.0, 0.0])?,
///     &["corner", "obstacle"],
/// )?;
/// grid.add_log_odds(1, 2, 1, 0.85)?;
/// grid.add_log_odds(1, 2, 1, 10.0)?; // clamped at 3.5
/// assert_eq!(grid.log_odds_at(1, 2, 1)?, 3.5);
/// assert_eq!(grid.count_at(1, 2, 1)?, 2);
/// assert!(!grid.is_observed(0, 0));
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone)]
pub struct SemanticGrid {
    geometry: GridGeometry,
    layers: Vec<Layer>,
    log_odds: CellBuffer<f32>,
    counts: CellBuffer<u32>,
    scratch: ScanScratch,
}

impl PartialEq for SemanticGrid {
    fn eq(&self, other: &Self) -> bool {
        self.geometry == other.geometry
            && self.layers == other.layers
            && self.counts[..] == other.counts[..]
            && self.log_odds.len() == other.log_odds.len()
            && self
                .log_odds
                .iter()
                .zip(other.log_odds.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

impl SemanticGrid {
    /// A grid with all log-odds 0 (p = 0.5) and no observations.
    ///
    /// # Errors
    /// [`GridError::InvalidArgument`] for no layers, an empty or duplicate layer name or
    /// clamping bounds that are not finite with `min < 0 < max`; [`GridError::TooLarge`]
    /// above [`MAX_VALUES`] values.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, Layer, SemanticGrid};
    /// let geometry = GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?;
    /// let g = SemanticGrid::new(geometry, vec![Layer::new("anomaly"), Layer::new("obstacle")])?;
    /// assert_eq!(g.shape(), [2, 3, 2]);
    /// assert!(g.probabilities().iter().all(|&p| p == 0.5)); // nothing observed yet
    /// assert!(SemanticGrid::new(geometry, vec![Layer::new("a"), Layer::new("a")]).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn new(geometry: GridGeometry, layers: Vec<Layer>) -> Result<Self, GridError> {
        validate_layers(&layers)?;
        check_size(
            geometry.width as u64,
            geometry.height as u64,
            layers.len() as u64,
        )?;
        let n = geometry.n_cells() * layers.len();
        Ok(Self {
            geometry,
            log_odds: CellBuffer::zeroed(n)?,
            counts: CellBuffer::zeroed(n)?,
            layers,
            scratch: ScanScratch::default(),
        })
    }

    /// A grid whose layers have the given names and OctoMap's default clamping bounds.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["anomaly", "corner", "obstacle"])?;
    /// assert_eq!(g.layer_names(), ["anomaly", "corner", "obstacle"]);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn with_layer_names(geometry: GridGeometry, names: &[&str]) -> Result<Self, GridError> {
        Self::new(geometry, names.iter().map(|n| Layer::new(*n)).collect())
    }

    /// Builds a grid from its parts (as read from a file), checking every invariant:
    /// shapes, finite log-odds within each layer's bounds.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, Layer, SemanticGrid};
    /// let geometry = GridGeometry::new(2, 1, 0.1, [0.0, 0.0])?;
    /// let g = SemanticGrid::from_parts(geometry, vec![Layer::new("a")], vec![1.5, -0.5], vec![3, 1])?;
    /// assert_eq!((g.log_odds_at(1, 0, 0)?, g.count_at(0, 0, 0)?), (-0.5, 3));
    /// // a value outside the layer's clamping bounds, or a wrong length, is refused
    /// assert!(SemanticGrid::from_parts(geometry, vec![Layer::new("a")], vec![9.0, 0.0], vec![1, 1]).is_err());
    /// assert!(SemanticGrid::from_parts(geometry, vec![Layer::new("a")], vec![0.0], vec![1]).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn from_parts(
        geometry: GridGeometry,
        layers: Vec<Layer>,
        log_odds: Vec<f32>,
        counts: Vec<u32>,
    ) -> Result<Self, GridError> {
        validate_layers(&layers)?;
        check_size(
            geometry.width as u64,
            geometry.height as u64,
            layers.len() as u64,
        )?;
        let n = geometry.n_cells() * layers.len();
        for (argument, len) in [("log_odds", log_odds.len()), ("counts", counts.len())] {
            if len != n {
                return Err(GridError::LengthMismatch {
                    argument,
                    expected: n,
                    got: len,
                });
            }
        }
        let nl = layers.len();
        for (i, &v) in log_odds.iter().enumerate() {
            let layer = &layers[i % nl];
            if !v.is_finite() || v < layer.clamp_min || v > layer.clamp_max {
                return Err(GridError::InvalidArgument {
                    argument: "log_odds",
                    expected: format!(
                        "finite values within the clamping bounds [{}, {}] of layer {:?}",
                        layer.clamp_min, layer.clamp_max, layer.name
                    ),
                    got: format!("{v} at flat index {i}"),
                });
            }
        }
        Ok(Self {
            geometry,
            layers,
            log_odds: CellBuffer::from_vec(log_odds)?,
            counts: CellBuffer::from_vec(counts)?,
            scratch: ScanScratch::default(),
        })
    }

    /// The grid's geometry.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let geometry = GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?;
    /// assert_eq!(SemanticGrid::with_layer_names(geometry, &["a"])?.geometry(), &geometry);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The layers, in storage order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a", "b"])?;
    /// assert_eq!(g.layers()[1].name, "b");
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Number of layers `N`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a", "b"])?;
    /// assert_eq!(g.n_layers(), 2);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn n_layers(&self) -> usize {
        self.layers.len()
    }

    /// The array shape `(H, W, N)`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a", "b"])?;
    /// assert_eq!(g.shape(), [2, 3, 2]); // (H, W, N) as a numpy array
    /// assert_eq!(g.log_odds().len(), 2 * 3 * 2);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn shape(&self) -> [usize; 3] {
        [self.geometry.height, self.geometry.width, self.layers.len()]
    }

    /// Index of the layer called `name`.
    ///
    /// # Errors
    /// [`GridError::UnknownLayer`] naming the layers the grid has.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["corner", "obstacle"])?;
    /// assert_eq!(g.layer_index("obstacle")?, 1);
    /// let err = g.layer_index("anomaly").unwrap_err();
    /// assert!(err.to_string().contains("corner, obstacle"));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn layer_index(&self, name: &str) -> Result<usize, GridError> {
        self.layers
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| GridError::UnknownLayer {
                name: name.to_string(),
                available: self.layer_names().join(", "),
            })
    }

    /// The layer names in storage order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["corner", "obstacle"])?;
    /// assert_eq!(g.layer_names(), ["corner", "obstacle"]);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn layer_names(&self) -> Vec<String> {
        self.layers.iter().map(|l| l.name.clone()).collect()
    }

    /// Checks a layer index.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a", "b"])?;
    /// assert!(g.check_layer(1).is_ok() && g.check_layer(2).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn check_layer(&self, layer: usize) -> Result<(), GridError> {
        if layer >= self.layers.len() {
            return Err(GridError::LayerIndexOutOfRange {
                index: layer,
                n_layers: self.layers.len(),
            });
        }
        Ok(())
    }

    /// All log-odds, `(H, W, N)` row-major.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a", "b"])?;
    /// g.add_log_odds(2, 1, 1, 0.85)?;
    /// // cell (ix, iy), layer k sits at (iy * W + ix) * N + k
    /// assert_eq!(g.log_odds()[(1 * 3 + 2) * 2 + 1], 0.85);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn log_odds(&self) -> &[f32] {
        &self.log_odds
    }

    /// All observation counts, `(H, W, N)` row-major: how many updates each cell of each
    /// layer received (saturating at `u32::MAX`).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds(1, 0, 0, -0.4)?;
    /// g.add_log_odds(1, 0, 0, -0.4)?;
    /// assert_eq!(g.counts(), [0, 2, 0, 0, 0, 0]);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn counts(&self) -> &[u32] {
        &self.counts
    }

    /// All probabilities `1 / (1 + exp(-L))`, `(H, W, N)` row-major.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(2, 1, 0.1, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds(0, 0, 0, 2.0)?;
    /// let p = g.probabilities();
    /// assert!((p[0] - 1.0 / (1.0 + (-2.0f64).exp())).abs() < 1e-12);
    /// assert_eq!(p[1], 0.5);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn probabilities(&self) -> Vec<f64> {
        self.log_odds
            .iter()
            .map(|&l| logodds::probability(l as f64))
            .collect()
    }

    /// Flat index of `(ix, iy, layer)` after checking it.
    fn flat_index(&self, ix: usize, iy: usize, layer: usize) -> Result<usize, GridError> {
        self.check_cell(ix, iy)?;
        self.check_layer(layer)?;
        Ok(self.cell_index(ix, iy) * self.layers.len() + layer)
    }

    /// Checks that `(ix, iy)` is a cell of the map.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a"])?;
    /// assert!(g.check_cell(2, 1).is_ok());
    /// assert!(g.check_cell(3, 0).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn check_cell(&self, ix: usize, iy: usize) -> Result<(), GridError> {
        if ix >= self.geometry.width || iy >= self.geometry.height {
            return Err(GridError::CellOutOfRange {
                ix: ix as i64,
                iy: iy as i64,
                width: self.geometry.width,
                height: self.geometry.height,
            });
        }
        Ok(())
    }

    #[inline]
    fn cell_index(&self, ix: usize, iy: usize) -> usize {
        iy * self.geometry.width + ix
    }

    /// Log-odds of one cell of one layer.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds(2, 1, 0, -0.4)?;
    /// assert_eq!(g.log_odds_at(2, 1, 0)?, -0.4);
    /// assert!(g.log_odds_at(2, 1, 1).is_err()); // no second layer
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn log_odds_at(&self, ix: usize, iy: usize, layer: usize) -> Result<f32, GridError> {
        Ok(self.log_odds[self.flat_index(ix, iy, layer)?])
    }

    /// Probability of one cell of one layer.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds(0, 1, 0, (0.7f32 / 0.3).ln())?;
    /// assert!((g.probability(0, 1, 0)? - 0.7).abs() < 1e-6);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn probability(&self, ix: usize, iy: usize, layer: usize) -> Result<f64, GridError> {
        Ok(logodds::probability(self.log_odds_at(ix, iy, layer)? as f64))
    }

    /// Observation count of one cell of one layer.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds(0, 1, 0, 0.0)?; // an update that adds nothing still counts
    /// assert_eq!((g.count_at(0, 1, 0)?, g.log_odds_at(0, 1, 0)?), (1, 0.0));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn count_at(&self, ix: usize, iy: usize, layer: usize) -> Result<u32, GridError> {
        Ok(self.counts[self.flat_index(ix, iy, layer)?])
    }

    /// Whether any layer of cell `(ix, iy)` was ever updated (false outside the map).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a", "b"])?;
    /// g.add_log_odds(1, 1, 1, -0.4)?;
    /// assert!(g.is_observed(1, 1) && !g.is_observed(0, 0));
    /// assert!(!g.is_observed(9, 9)); // outside the map
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn is_observed(&self, ix: usize, iy: usize) -> bool {
        if self.check_cell(ix, iy).is_err() {
            return false;
        }
        let n = self.layers.len();
        let base = self.cell_index(ix, iy) * n;
        self.counts[base..base + n].iter().any(|&c| c > 0)
    }

    /// Adds `value` log-odds to one cell of one layer, clamps, and counts the update.
    ///
    /// # Errors
    /// A cell or layer outside the grid, or a non-finite value; the grid is unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let geometry = GridGeometry::new(4, 3, 0.1, [0.0, 0.0])?;
    /// let mut g = SemanticGrid::with_layer_names(geometry, &["obstacle"])?;
    /// g.add_log_odds(1, 2, 0, 0.85)?; // a hit
    /// g.add_log_odds(1, 2, 0, 9.0)?; // clamped at OctoMap's 3.5
    /// assert_eq!((g.log_odds_at(1, 2, 0)?, g.count_at(1, 2, 0)?), (3.5, 2));
    /// assert!(g.add_log_odds(4, 0, 0, 0.85).is_err()); // outside: nothing changes
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn add_log_odds(
        &mut self,
        ix: usize,
        iy: usize,
        layer: usize,
        value: f32,
    ) -> Result<(), GridError> {
        let i = self.flat_index(ix, iy, layer)?;
        if !value.is_finite() {
            return Err(GridError::NonFinite {
                argument: "value",
                index: 0,
            });
        }
        self.apply(i, layer, value);
        Ok(())
    }

    /// Adds log-odds to many cells of one layer in one call: `values[i]` to cell
    /// `(ix[i], iy[i])`. A cell listed twice is updated twice, in order (each update is
    /// clamped). All input is checked before the first update.
    ///
    /// # Errors
    /// Arrays of different lengths, a cell or layer outside the grid, a non-finite value;
    /// the grid is unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(3, 2, 0.1, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds_many(&[0, 2, 0], &[0, 1, 0], 0, &[0.85, -0.4, 0.85])?;
    /// assert_eq!((g.log_odds_at(0, 0, 0)?, g.count_at(0, 0, 0)?), (1.7, 2));
    /// // one bad cell and nothing is applied
    /// assert!(g.add_log_odds_many(&[1, 5], &[0, 0], 0, &[0.85, 0.85]).is_err());
    /// assert_eq!(g.count_at(1, 0, 0)?, 0);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn add_log_odds_many(
        &mut self,
        ix: &[usize],
        iy: &[usize],
        layer: usize,
        values: &[f32],
    ) -> Result<(), GridError> {
        self.check_layer(layer)?;
        for (argument, len) in [("iy", iy.len()), ("values", values.len())] {
            if len != ix.len() {
                return Err(GridError::LengthMismatch {
                    argument,
                    expected: ix.len(),
                    got: len,
                });
            }
        }
        for i in 0..ix.len() {
            self.check_cell(ix[i], iy[i])?;
            if !values[i].is_finite() {
                return Err(GridError::NonFinite {
                    argument: "values",
                    index: i,
                });
            }
        }
        let n = self.layers.len();
        for i in 0..ix.len() {
            let flat = self.cell_index(ix[i], iy[i]) * n + layer;
            self.apply(flat, layer, values[i]);
        }
        Ok(())
    }

    /// Adds `value` at flat index `i` (of `layer`), clamps, counts. Unchecked.
    #[inline]
    fn apply(&mut self, i: usize, layer: usize, value: f32) {
        self.log_odds[i] = self.layers[layer].clamp(self.log_odds[i] + value);
        self.counts[i] = self.counts[i].saturating_add(1);
    }

    /// Replaces one layer with a prior: `log_odds[c]` for every cell `c` (row-major
    /// `(H, W)`) where `known[c]` is true, clamped to the layer's bounds; such cells count
    /// as observed once. Unknown cells are reset to log-odds 0 and count 0.
    ///
    /// # Errors
    /// A layer outside the grid, `log_odds` or `known` not of one value per cell, or a
    /// NaN log-odds; the grid is unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(2, 1, 0.1, [0.0, 0.0])?, &["a"])?;
    /// g.set_layer_prior(0, &[2.0, 7.0], &[true, false])?; // a known and an unknown cell
    /// assert_eq!((g.log_odds_at(0, 0, 0)?, g.count_at(0, 0, 0)?), (2.0, 1));
    /// assert!(!g.is_observed(1, 0));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn set_layer_prior(
        &mut self,
        layer: usize,
        log_odds: &[f32],
        known: &[bool],
    ) -> Result<(), GridError> {
        self.check_layer(layer)?;
        let cells = self.geometry.n_cells();
        for (argument, len) in [("log_odds", log_odds.len()), ("known", known.len())] {
            if len != cells {
                return Err(GridError::LengthMismatch {
                    argument,
                    expected: cells,
                    got: len,
                });
            }
        }
        if let Some(i) = log_odds.iter().position(|v| v.is_nan()) {
            return Err(GridError::NonFinite {
                argument: "log_odds",
                index: i,
            });
        }
        let n = self.layers.len();
        for c in 0..cells {
            let i = c * n + layer;
            if known[c] {
                self.log_odds[i] = self.layers[layer].clamp(log_odds[c]);
                self.counts[i] = 1;
            } else {
                self.log_odds[i] = 0.0;
                self.counts[i] = 0;
            }
        }
        Ok(())
    }

    /// Probabilities of every layer at many world points: row `i` of the result (length
    /// `points.len() * N`) holds the `N` layer probabilities of the cell containing
    /// `points[i]`.
    ///
    /// # Errors
    /// [`GridError::NonFinite`] or [`GridError::PointOutsideMap`] naming the first bad point.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// // 1 m x 1 m at 10 cm, centred on the origin; two layers.
    /// let geometry = GridGeometry::new(10, 10, 0.1, [-0.5, -0.5])?;
    /// let mut g = SemanticGrid::with_layer_names(geometry, &["anomaly", "obstacle"])?;
    /// g.add_log_odds(5, 5, 1, 0.85)?; // the cell from (0, 0) to (0.1, 0.1)
    /// let p = g.probabilities_at(&[[0.05, 0.05], [-0.3, 0.2]])?;
    /// assert_eq!(p[..2], [0.5, g.probability(5, 5, 1)?]);
    /// assert_eq!(p[2..], [0.5, 0.5]);
    /// assert!(g.probabilities_at(&[[2.0, 0.0]]).is_err()); // outside the map
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn probabilities_at(&self, points: &[[f64; 2]]) -> Result<Vec<f64>, GridError> {
        let n = self.layers.len();
        let mut out = Vec::with_capacity(points.len() * n);
        for (i, p) in points.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(GridError::NonFinite {
                    argument: "points",
                    index: i,
                });
            }
            let (ix, iy) =
                self.geometry
                    .world_to_cell(p[0], p[1])
                    .ok_or(GridError::PointOutsideMap {
                        index: i,
                        x: p[0],
                        y: p[1],
                        geometry: self.geometry.to_string(),
                    })?;
            self.push_probabilities(ix, iy, &mut out);
        }
        Ok(out)
    }

    /// Appends the layer probabilities of cell `(ix, iy)` (inside the map) to `out`.
    #[inline]
    fn push_probabilities(&self, ix: usize, iy: usize, out: &mut Vec<f64>) {
        let n = self.layers.len();
        let base = self.cell_index(ix, iy) * n;
        out.extend(
            self.log_odds[base..base + n]
                .iter()
                .map(|&l| logodds::probability(l as f64)),
        );
    }

    /// Probabilities of every layer at many cells: row `i` of the result (length
    /// `ix.len() * N`) holds the `N` layer probabilities of cell `(ix[i], iy[i])`, the
    /// same values as [`Self::probabilities`] there (for the steps of a path, without
    /// converting the whole map).
    ///
    /// # Errors
    /// [`GridError::LengthMismatch`] for index arrays of different lengths,
    /// [`GridError::CellOutOfRange`] naming the first cell outside the map.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g =
    ///     SemanticGrid::with_layer_names(GridGeometry::new(4, 3, 0.1, [0.0, 0.0])?, &["a", "b"])?;
    /// g.add_log_odds(2, 1, 1, 0.85)?;
    /// let p = g.probabilities_of_cells(&[2, 0], &[1, 0])?;
    /// assert_eq!(p[..2], [0.5, g.probability(2, 1, 1)?]);
    /// assert_eq!(p[2..], [0.5, 0.5]);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn probabilities_of_cells(
        &self,
        ix: &[usize],
        iy: &[usize],
    ) -> Result<Vec<f64>, GridError> {
        if ix.len() != iy.len() {
            return Err(GridError::LengthMismatch {
                argument: "iy",
                expected: ix.len(),
                got: iy.len(),
            });
        }
        let n = self.layers.len();
        let mut out = Vec::with_capacity(ix.len() * n);
        for (&x, &y) in ix.iter().zip(iy) {
            self.check_cell(x, y)?;
            self.push_probabilities(x, y, &mut out);
        }
        Ok(out)
    }

    /// Fuses the evidence of `other` into this grid: log-odds add (independent evidence),
    /// clamped to this grid's bounds; counts add.
    ///
    /// # Errors
    /// [`GridError::GeometryMismatch`] unless both grids have the same geometry and the
    /// same layer names in the same order; the grid is unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let geometry = GridGeometry::new(3, 3, 0.1, [0.0, 0.0])?;
    /// let mut a = SemanticGrid::with_layer_names(geometry, &["obstacle"])?;
    /// let mut b = a.clone();
    /// a.add_log_odds(0, 0, 0, 0.85)?; // two robots saw the same cell
    /// b.add_log_odds(0, 0, 0, 0.85)?;
    /// a.fuse(&b)?;
    /// assert_eq!((a.log_odds_at(0, 0, 0)?, a.count_at(0, 0, 0)?), (1.7, 2));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn fuse(&mut self, other: &SemanticGrid) -> Result<(), GridError> {
        if self.geometry != other.geometry {
            return Err(GridError::GeometryMismatch {
                expected: self.geometry.to_string(),
                got: other.geometry.to_string(),
            });
        }
        if self.layer_names() != other.layer_names() {
            return Err(GridError::GeometryMismatch {
                expected: format!("layers [{}]", self.layer_names().join(", ")),
                got: format!("layers [{}]", other.layer_names().join(", ")),
            });
        }
        let n = self.layers.len();
        for (i, (l, &o)) in self
            .log_odds
            .iter_mut()
            .zip(other.log_odds.iter())
            .enumerate()
        {
            *l = self.layers[i % n].clamp(*l + o);
        }
        for (c, &o) in self.counts.iter_mut().zip(other.counts.iter()) {
            *c = c.saturating_add(o);
        }
        Ok(())
    }

    /// A copy of the window of `width x height` cells whose lower-left cell is
    /// `(ix0, iy0)`; its origin is that cell's corner.
    ///
    /// # Errors
    /// An empty window or one that reaches outside the map.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(8, 6, 0.5, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds(5, 4, 0, 1.0)?;
    /// let w = g.crop(4, 3, 2, 2)?; // cells 4..6 x 3..5
    /// assert_eq!(w.geometry().origin, [2.0, 1.5]);
    /// assert_eq!(w.log_odds_at(1, 1, 0)?, 1.0);
    /// assert!(g.crop(7, 0, 2, 1).is_err()); // reaches past the right edge
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn crop(
        &self,
        ix0: usize,
        iy0: usize,
        width: usize,
        height: usize,
    ) -> Result<SemanticGrid, GridError> {
        let g = &self.geometry;
        if width == 0
            || height == 0
            || ix0.checked_add(width).is_none_or(|e| e > g.width)
            || iy0.checked_add(height).is_none_or(|e| e > g.height)
        {
            return Err(GridError::InvalidArgument {
                argument: "window",
                expected: format!(
                    "a non-empty window inside the {} x {} map",
                    g.width, g.height
                ),
                got: format!("ix={ix0}, iy={iy0}, width={width}, height={height}"),
            });
        }
        // Inside the map: both offsets and sizes are within its (i64-sized) extent.
        self.reframe(ix0 as i64, iy0 as i64, width, height)
    }
}

fn validate_layers(layers: &[Layer]) -> Result<(), GridError> {
    if layers.is_empty() {
        return Err(GridError::InvalidArgument {
            argument: "layers",
            expected: "at least one layer".into(),
            got: "none".into(),
        });
    }
    for (i, l) in layers.iter().enumerate() {
        if l.name.is_empty() {
            return Err(GridError::InvalidArgument {
                argument: "layers",
                expected: "non-empty layer names".into(),
                got: format!("an empty name at position {i}"),
            });
        }
        if layers[..i].iter().any(|o| o.name == l.name) {
            return Err(GridError::InvalidArgument {
                argument: "layers",
                expected: "unique layer names".into(),
                got: format!("{:?} twice", l.name),
            });
        }
        if !(l.clamp_min.is_finite()
            && l.clamp_max.is_finite()
            && l.clamp_min < 0.0
            && l.clamp_max > 0.0)
        {
            return Err(GridError::InvalidArgument {
                argument: "clamp",
                expected: "finite bounds with min < 0 < max".into(),
                got: format!("[{}, {}] for layer {:?}", l.clamp_min, l.clamp_max, l.name),
            });
        }
    }
    Ok(())
}
