//! Rays and scans: integrating range measurements with an inverse sensor model.
//!
//! A ray goes from the sensor at `start` to the measured point `end` (world
//! coordinates). Its cells are those of the exact traversal
//! ([`CellTraversal`](super::CellTraversal)); the cell containing `end` is the *end
//! cell*, every other cell is *passed*. A ray that hit something adds the model's
//! `hit` log-odds to its end cell; a max-range ray (no hit) leaves its end cell alone.
//! Every passed cell gets the model's `pass` log-odds. This is OctoMap's convention
//! (`computeRayKeys` excludes the end key).
//!
//! A scan integrates many rays from one origin at once under OctoMap's rule: **within one
//! scan a cell is updated at most once, and a hit wins over a pass.** A cell crossed by
//! ten beams of one scan receives one pass update; a cell that is the end of one beam and
//! crossed by another receives one hit update.
//!
//! Rays are clipped at the map border: cells outside the map are skipped, and a hit whose
//! end cell lies outside the map is dropped (counted in [`ScanUpdate::dropped_hits`]).
//!
//! Several layers can be written by one scan, each with its own [`InverseSensorModel`];
//! one [`LayerModel`] per layer.
//!
//! The once-per-scan bookkeeping is a bitmap of the cells seen in the scan (one bit per
//! cell, 500 KB for 2000 x 2000, so it stays in the caches while the rays are walked),
//! allocated at the first scan and reused. The walk sets a ray's bits without testing
//! them (a cell marked twice is still one mark) and gives the ray's end cell back the
//! bit it had. The passes are then applied in raster order over the scan's bounding box,
//! which reads and writes the grid's rows front to back instead of jumping along every
//! ray; the bits are counted and cleared on the way, and the cache lines of the marked
//! cells a few rows ahead are prefetched, since the bitmap already knows them.

use super::{GridError, SemanticGrid, traverse::for_each_map_cell};
use crate::logodds;

/// Log-odds an observation adds to a cell: `pass` where a ray went through, `hit` at the
/// end of a ray that hit something.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
/// // OctoMap's defaults: p(occupied | pass) = 0.4, p(occupied | hit) = 0.7
/// let ism = InverseSensorModel::from_probabilities(0.4, 0.7)?;
/// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(4, 1, 1.0, [0.0, 0.0])?, &["obstacle"])?;
/// g.integrate_ray([0.5, 0.5], [3.5, 0.5], true, &[LayerModel::new(0, ism)])?;
/// assert!((g.probability(1, 0, 0)? - 0.4).abs() < 1e-6 && (g.probability(3, 0, 0)? - 0.7).abs() < 1e-6);
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseSensorModel {
    /// Log-odds added to every cell a ray passes (usually < 0: evidence of "not there").
    pub pass: f32,
    /// Log-odds added to the end cell of a ray that hit (usually > 0).
    pub hit: f32,
}

impl InverseSensorModel {
    /// A model from log-odds.
    ///
    /// # Errors
    /// [`GridError::NonFinite`] for NaN or infinite log-odds.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::InverseSensorModel;
    /// let m = InverseSensorModel::new(-0.4, 0.85)?;
    /// assert_eq!((m.pass, m.hit), (-0.4, 0.85));
    /// assert!(InverseSensorModel::new(f32::NAN, 0.85).is_err());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn new(pass: f32, hit: f32) -> Result<Self, GridError> {
        if !pass.is_finite() {
            return Err(GridError::NonFinite {
                argument: "pass",
                index: 0,
            });
        }
        if !hit.is_finite() {
            return Err(GridError::NonFinite {
                argument: "hit",
                index: 0,
            });
        }
        Ok(Self { pass, hit })
    }

    /// A model from the probabilities `p(m | pass)` and `p(m | hit)` (OctoMap's defaults
    /// are 0.4 and 0.7).
    ///
    /// # Errors
    /// [`GridError::InvalidArgument`] unless both lie strictly between 0 and 1.
    ///
    /// # Example
    /// ```
    /// let m = sogm_core::grid::InverseSensorModel::from_probabilities(0.4, 0.7)?;
    /// assert!((m.hit - 0.8473).abs() < 1e-4 && (m.pass + 0.4055).abs() < 1e-4);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn from_probabilities(p_pass: f64, p_hit: f64) -> Result<Self, GridError> {
        for (argument, p) in [("p_pass", p_pass), ("p_hit", p_hit)] {
            if !(p > 0.0 && p < 1.0) {
                return Err(GridError::InvalidArgument {
                    argument,
                    expected: "a probability strictly between 0 and 1".into(),
                    got: format!("{p}"),
                });
            }
        }
        Self::new(logodds::logit(p_pass) as f32, logodds::logit(p_hit) as f32)
    }
}

/// Which layer a scan writes and with which model.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
/// // one laser scan writes two layers, each with its own inverse sensor model
/// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(4, 1, 1.0, [0.0, 0.0])?, &["corner", "obstacle"])?;
/// let models = [
///     LayerModel::new(0, InverseSensorModel::new(-0.1, 0.4)?),
///     LayerModel::new(1, InverseSensorModel::new(-0.4, 0.85)?),
/// ];
/// g.integrate_ray([0.5, 0.5], [2.5, 0.5], true, &models)?;
/// assert_eq!((g.log_odds_at(2, 0, 0)?, g.log_odds_at(2, 0, 1)?), (0.4, 0.85));
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerModel {
    /// Index of the layer.
    pub layer: usize,
    /// The inverse sensor model for that layer.
    pub model: InverseSensorModel,
}

impl LayerModel {
    /// Pairs a layer index with a model.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{InverseSensorModel, LayerModel};
    /// let m = LayerModel::new(2, InverseSensorModel::new(-0.4, 0.85)?);
    /// assert_eq!((m.layer, m.model.hit), (2, 0.85));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn new(layer: usize, model: InverseSensorModel) -> Self {
        Self { layer, model }
    }
}

/// What one scan changed.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
/// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(5, 1, 1.0, [0.0, 0.0])?, &["obstacle"])?;
/// let m = [LayerModel::new(0, InverseSensorModel::new(-0.4, 0.85)?)];
/// // a hit beyond the map's right edge: the passes inside count, the hit is dropped
/// let u = g.integrate_scan([0.5, 0.5], &[[9.5, 0.5], [2.5, 0.5]], &[true, false], &m)?;
/// assert_eq!((u.passed_cells, u.hit_cells, u.dropped_hits), (5, 0, 1));
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScanUpdate {
    /// Distinct cells that received a pass update.
    pub passed_cells: usize,
    /// Distinct cells that received a hit update.
    pub hit_cells: usize,
    /// Rays that hit something outside the map (their hit was not recorded).
    pub dropped_hits: usize,
}

/// Reusable once-per-scan bookkeeping. Cloning gives a fresh, empty one.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
/// // every grid owns one; a clone of the grid starts with an empty one of its own
/// let mut a = SemanticGrid::with_layer_names(GridGeometry::new(5, 1, 1.0, [0.0, 0.0])?, &["obstacle"])?;
/// let m = [LayerModel::new(0, InverseSensorModel::new(-0.4, 0.85)?)];
/// a.integrate_ray([0.5, 0.5], [3.5, 0.5], true, &m)?;
/// let mut b = a.clone();
/// a.integrate_ray([0.5, 0.5], [3.5, 0.5], true, &m)?;
/// b.integrate_ray([0.5, 0.5], [3.5, 0.5], true, &m)?;
/// assert_eq!(a, b);
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Default)]
pub struct ScanScratch {
    /// One bit per cell, `words` 64-bit words per row: cells seen in the current scan.
    /// All clear between scans.
    seen: Vec<u64>,
    words: usize,
    hits: Vec<u32>,
}

impl Clone for ScanScratch {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl ScanScratch {
    /// Makes room for a `width x height` map (all bits clear).
    fn begin(&mut self, width: usize, height: usize) {
        let words = width.div_ceil(64);
        if self.words != words || self.seen.len() != words * height {
            self.words = words;
            self.seen.clear();
            self.seen.resize(words * height, 0);
        }
    }
}

/// Rows of a scan's bounding box ahead of the one being updated whose cache lines are
/// prefetched: the bitmap already says which cells they will need, and a row's update
/// takes about as long as memory takes to answer.
const PREFETCH_ROWS: usize = 4;

/// Asks the CPU to start loading the cache line that holds `value`: a hint, which changes
/// no value and cannot fault (`prefetcht0` on x86-64, nothing elsewhere).
#[inline(always)]
fn prefetch<T>(value: &T) {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse"))]
    safe_arch::prefetch_t0(value);
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse")))]
    let _ = value;
}

/// The pass update of a cell when a scan models all `N` layers in order.
#[inline(always)]
fn pass_all<const N: usize>(
    pass: &[f32; 4],
    lo: &[f32; 4],
    hi: &[f32; 4],
) -> impl Fn(&mut [f32], &mut [u32]) {
    let (pass, lo, hi) = (*pass, *lo, *hi);
    move |lo_cell: &mut [f32], ct_cell: &mut [u32]| {
        let (lo_cell, ct_cell) = (&mut lo_cell[..N], &mut ct_cell[..N]);
        for k in 0..N {
            lo_cell[k] = (lo_cell[k] + pass[k]).clamp(lo[k], hi[k]);
            ct_cell[k] = ct_cell[k].saturating_add(1);
        }
    }
}

/// The raster pass of a scan: the marked cells of its bounding box, row by row.
struct RasterPass {
    words: usize,
    width: usize,
    n: usize,
    x_lo: usize,
    x_hi: usize,
    y_lo: usize,
    y_hi: usize,
}

impl RasterPass {
    /// The bitmap words of row `iy` that the bounding box covers.
    #[inline]
    fn row_words(&self, iy: usize) -> std::ops::RangeInclusive<usize> {
        iy * self.words + self.x_lo / 64..=iy * self.words + self.x_hi / 64
    }

    /// Calls `update(log_odds, counts)` on the values of every marked cell (its `n`
    /// layers), in raster order, clears the marks and returns how many there were. The
    /// cache lines of the cells [`PREFETCH_ROWS`] rows ahead are requested on the way.
    #[inline(always)]
    fn apply(
        &self,
        seen: &mut [u64],
        log_odds: &mut [f32],
        counts: &mut [u32],
        update: impl Fn(&mut [f32], &mut [u32]),
    ) -> usize {
        let n = self.n;
        let first_word = self.x_lo / 64;
        let mut marked = 0usize;
        for iy in self.y_lo..=self.y_hi {
            let ahead = iy + PREFETCH_ROWS;
            if ahead <= self.y_hi {
                for (k, &word) in seen[self.row_words(ahead)].iter().enumerate() {
                    if word != 0 {
                        let cell = ahead * self.width + (first_word + k) * 64;
                        let from = (cell + word.trailing_zeros() as usize) * n;
                        let to = (cell + 63 - word.leading_zeros() as usize) * n + n;
                        // Values are 4 bytes: 16 to a cache line.
                        for i in (from & !15..to).step_by(16) {
                            prefetch(&log_odds[i]);
                            prefetch(&counts[i]);
                        }
                    }
                }
            }
            let row = self.row_words(iy);
            for (k, word) in seen[row].iter_mut().enumerate() {
                let mut bits = *word;
                *word = 0;
                marked += bits.count_ones() as usize;
                while bits != 0 {
                    let ix = (first_word + k) * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let base = (iy * self.width + ix) * n;
                    update(&mut log_odds[base..base + n], &mut counts[base..base + n]);
                }
            }
        }
        marked
    }
}

impl SemanticGrid {
    /// Integrates one ray from `start` to `end` (world coordinates): the same as a scan of
    /// one beam.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
    /// let mut grid = SemanticGrid::with_layer_names(GridGeometry::new(10, 1, 1.0, [0.0, 0.0])?, &["obstacle"])?;
    /// let m = [LayerModel::new(0, InverseSensorModel::new(-0.4, 0.85)?)];
    /// let u = grid.integrate_ray([0.5, 0.5], [6.5, 0.5], true, &m)?;
    /// assert_eq!((u.passed_cells, u.hit_cells), (6, 1));
    /// assert_eq!(grid.log_odds_at(6, 0, 0)?, 0.85);
    /// assert_eq!(grid.log_odds_at(3, 0, 0)?, -0.4);
    /// assert_eq!(grid.count_at(7, 0, 0)?, 0);
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn integrate_ray(
        &mut self,
        start: [f64; 2],
        end: [f64; 2],
        hit: bool,
        models: &[LayerModel],
    ) -> Result<ScanUpdate, GridError> {
        self.integrate_scan(start, &[end], &[hit], models)
    }

    /// Integrates a scan: rays from `origin` to each `ends[i]`, which hit something where
    /// `hits[i]` is true, into the layers named by `models` — each cell at most once per
    /// scan, a hit winning over a pass (see the [module docs](self)).
    ///
    /// # Errors
    /// Non-finite coordinates, `ends` and `hits` of different lengths, no model, a layer
    /// given twice or out of range; the grid is unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, InverseSensorModel, LayerModel, SemanticGrid};
    /// let geometry = GridGeometry::new(10, 3, 1.0, [0.0, 0.0])?;
    /// let mut grid = SemanticGrid::with_layer_names(geometry, &["obstacle"])?;
    /// let m = [LayerModel::new(0, InverseSensorModel::new(-0.4, 0.85)?)];
    /// // Two beams along row 1, hitting in cells 6 and 4.
    /// let u = grid.integrate_scan([0.5, 1.5], &[[6.5, 1.5], [4.5, 1.5]], &[true, true], &m)?;
    /// assert_eq!((u.passed_cells, u.hit_cells), (5, 2)); // cells 0-3 and 5; 4 and 6
    /// assert_eq!((grid.log_odds_at(2, 1, 0)?, grid.count_at(2, 1, 0)?), (-0.4, 1)); // once
    /// assert_eq!(grid.log_odds_at(4, 1, 0)?, 0.85); // the hit wins over the other's pass
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn integrate_scan(
        &mut self,
        origin: [f64; 2],
        ends: &[[f64; 2]],
        hits: &[bool],
        models: &[LayerModel],
    ) -> Result<ScanUpdate, GridError> {
        if !(origin[0].is_finite() && origin[1].is_finite()) {
            return Err(GridError::NonFinite {
                argument: "origin",
                index: 0,
            });
        }
        if hits.len() != ends.len() {
            return Err(GridError::LengthMismatch {
                argument: "hits",
                expected: ends.len(),
                got: hits.len(),
            });
        }
        if let Some(i) = ends
            .iter()
            .position(|e| !(e[0].is_finite() && e[1].is_finite()))
        {
            return Err(GridError::NonFinite {
                argument: "ends",
                index: i,
            });
        }
        self.check_models(models)?;

        let geometry = self.geometry;
        let n = self.layers.len();
        let (width, height) = (geometry.width, geometry.height);
        self.scratch.begin(width, height);
        let mut update = ScanUpdate::default();
        let start = geometry.to_grid_coords(origin[0], origin[1]);
        let ScanScratch {
            seen,
            words,
            hits: hit_cells,
        } = &mut self.scratch;
        let words = *words;
        hit_cells.clear();
        // The rows and columns the scan can touch: the bounding box of the origin and
        // the end points, clipped to the map.
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (start.0, start.0, start.1, start.1);
        for e in ends {
            let g = geometry.to_grid_coords(e[0], e[1]);
            x_lo = x_lo.min(g.0);
            x_hi = x_hi.max(g.0);
            y_lo = y_lo.min(g.1);
            y_hi = y_hi.max(g.1);
        }
        let clip = |v: f64, size: usize| v.floor().clamp(0.0, (size - 1) as f64) as usize;
        let (x_lo, x_hi) = (clip(x_lo, width), clip(x_hi, width));
        let (y_lo, y_hi) = (clip(y_lo, height), clip(y_hi, height));
        let bit = move |ix: usize, iy: usize| (iy * words + ix / 64, 1u64 << (ix % 64));

        // 1. Mark the end cells of the hits, so that passes never touch them.
        for (e, _) in ends.iter().zip(hits).filter(|(_, h)| **h) {
            match geometry.world_to_cell(e[0], e[1]) {
                Some((ix, iy)) => {
                    let (word, mask) = bit(ix, iy);
                    if seen[word] & mask == 0 {
                        seen[word] |= mask;
                        hit_cells.push((iy * width + ix) as u32);
                    }
                }
                None => update.dropped_hits += 1,
            }
        }
        // 2. Walk every ray and mark its cells, other than the ray's own end cell: marks
        //    are set unconditionally (a cell seen before stays marked, and the walk needs
        //    no test per cell); the end cell, which the walk visits last when it lies in
        //    the map, gets back the mark it had before.
        for e in ends {
            let end = geometry.to_grid_coords(e[0], e[1]);
            let end_mark = geometry.world_to_cell(e[0], e[1]).map(|(ix, iy)| {
                let (word, mask) = bit(ix, iy);
                (word, mask, seen[word] & mask)
            });
            for_each_map_cell(width, height, start, end, |ix, iy| {
                let (word, mask) = bit(ix, iy);
                seen[word] |= mask;
            });
            if let Some((word, mask, before)) = end_mark {
                seen[word] = (seen[word] & !mask) | before;
            }
        }
        update.hit_cells = hit_cells.len();
        // 3. Apply the updates, all modelled layers of a cell together (they share a
        //    cache line): the hits from their list (their bits cleared first), then the
        //    passes in raster order over the bounding box, counting and clearing the bits.
        let layer_updates: Vec<(usize, f32, f32, f32, f32)> = models
            .iter()
            .map(|m| {
                let l = &self.layers[m.layer];
                (m.layer, m.model.pass, m.model.hit, l.clamp_min, l.clamp_max)
            })
            .collect();
        let log_odds = &mut self.log_odds[..];
        let counts = &mut self.counts[..];
        for &c in hit_cells.iter() {
            let c = c as usize;
            let (word, mask) = bit(c % width, c / width);
            seen[word] &= !mask;
            let base = c * n;
            for &(k, _, hit, lo, hi) in &layer_updates {
                log_odds[base + k] = (log_odds[base + k] + hit).clamp(lo, hi);
                counts[base + k] = counts[base + k].saturating_add(1);
            }
        }
        let raster = RasterPass {
            words,
            width,
            n,
            x_lo,
            x_hi,
            y_lo,
            y_hi,
        };
        // Every layer modelled, in order (the usual case): a fixed-size update per cell.
        let every_layer =
            layer_updates.len() == n && layer_updates.iter().enumerate().all(|(i, u)| u.0 == i);
        let lanes = |f: fn(&(usize, f32, f32, f32, f32)) -> f32| -> [f32; 4] {
            let mut a = [0.0; 4];
            for (a, u) in a.iter_mut().zip(&layer_updates) {
                *a = f(u);
            }
            a
        };
        let (pass, lo, hi) = (lanes(|u| u.1), lanes(|u| u.3), lanes(|u| u.4));
        update.passed_cells = match (every_layer, n) {
            (true, 1) => raster.apply(seen, log_odds, counts, pass_all::<1>(&pass, &lo, &hi)),
            (true, 2) => raster.apply(seen, log_odds, counts, pass_all::<2>(&pass, &lo, &hi)),
            (true, 3) => raster.apply(seen, log_odds, counts, pass_all::<3>(&pass, &lo, &hi)),
            (true, 4) => raster.apply(seen, log_odds, counts, pass_all::<4>(&pass, &lo, &hi)),
            _ => raster.apply(
                seen,
                log_odds,
                counts,
                |lo_cell: &mut [f32], ct_cell: &mut [u32]| {
                    for &(k, pass, _, lo, hi) in &layer_updates {
                        lo_cell[k] = (lo_cell[k] + pass).clamp(lo, hi);
                        ct_cell[k] = ct_cell[k].saturating_add(1);
                    }
                },
            ),
        };
        Ok(update)
    }

    fn check_models(&self, models: &[LayerModel]) -> Result<(), GridError> {
        if models.is_empty() {
            return Err(GridError::InvalidArgument {
                argument: "models",
                expected: "at least one layer model".into(),
                got: "none".into(),
            });
        }
        for (i, m) in models.iter().enumerate() {
            self.check_layer(m.layer)?;
            if models[..i].iter().any(|o| o.layer == m.layer) {
                return Err(GridError::InvalidArgument {
                    argument: "models",
                    expected: "each layer at most once".into(),
                    got: format!("layer {:?} twice", self.layers[m.layer].name),
                });
            }
            InverseSensorModel::new(m.model.pass, m.model.hit)?;
        }
        Ok(())
    }
}
