//! Ray casting on one layer: the first occupied cell along a ray, as OctoMap's
//! `castRay`, for collision checks on board and for simulating a range sensor on a map.
//!
//! A ray from `origin` along `direction` walks the cells it crosses ([`CellTraversal`],
//! the same exact traversal the scans use) up to `max_range` metres or the map's border.
//! A cell is *occupied* when its log-odds in the layer are at least the threshold's
//! (OctoMap's rule), *unknown* when the layer never observed it. The walk stops at the
//! first occupied cell ([`RayCast::Hit`]), or at the first unknown cell unless unknown
//! cells are ignored ([`RayCast::Unknown`]); otherwise the ray is [`RayCast::Free`].
//! Distances run from the origin to where the ray enters the cell (0 for the origin's
//! own cell).
//!
//! [`CellTraversal`]: super::CellTraversal

use super::traverse::walk_map_cells;
use super::{GridError, SemanticGrid};
use crate::logodds;

/// Farthest origin from the map, in cells along either axis.
const MAX_OFFSET: f64 = 1e15;

/// What a cast ray found.
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, SemanticGrid};
/// use sogm_core::grid::raycast::{RayCast, RayCastParams};
/// let mut grid = SemanticGrid::with_layer_names(GridGeometry::new(5, 1, 1.0, [0.0, 0.0])?, &["obstacle"])?;
/// grid.add_log_odds(0, 0, 0, -1.0)?; // free; cells 1.. never observed
/// let mut p = RayCastParams { layer: 0, threshold: 0.5, max_range: 10.0, ignore_unknown: false };
/// let stop = grid.cast_rays(&[[0.5, 0.5]], &[[1.0, 0.0]], &p)?[0];
/// assert_eq!(stop, RayCast::Unknown { cell: (1, 0), distance: 0.5 });
/// p.ignore_unknown = true; // walk on to the map's border, 4.5 m away
/// assert_eq!(grid.cast_rays(&[[0.5, 0.5]], &[[1.0, 0.0]], &p)?[0], RayCast::Free { distance: 4.5 });
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RayCast {
    /// An occupied cell `(ix, iy)`, entered `distance` metres from the origin.
    Hit {
        /// The cell.
        cell: (usize, usize),
        /// Metres from the origin to where the ray enters the cell.
        distance: f64,
    },
    /// A cell the layer never observed, which stops the ray unless unknown cells are
    /// ignored.
    Unknown {
        /// The cell.
        cell: (usize, usize),
        /// Metres from the origin to where the ray enters the cell.
        distance: f64,
    },
    /// Nothing within reach: `distance` is how far the ray was checked (`max_range`, or
    /// less where it left the map; 0 when it never met the map).
    Free {
        /// Metres checked.
        distance: f64,
    },
}

/// How rays are cast (see the [module docs](self)).
///
/// # Example
/// ```
/// use sogm_core::grid::{GridGeometry, SemanticGrid};
/// use sogm_core::grid::raycast::{RayCast, RayCastParams};
/// let mut grid = SemanticGrid::with_layer_names(GridGeometry::new(1, 8, 1.0, [0.0, 0.0])?, &["obstacle"])?;
/// for iy in 0..8 {
///     grid.add_log_odds(0, iy, 0, if iy == 5 { 0.5 } else { -1.0 })?; // p(5) ≈ 0.62
/// }
/// let strict = RayCastParams { layer: 0, threshold: 0.7, max_range: 3.0, ignore_unknown: false };
/// let lenient = RayCastParams { threshold: 0.6, max_range: 8.0, ..strict };
/// let up = [[0.0, 1.0]];
/// assert_eq!(grid.cast_rays(&[[0.5, 0.5]], &up, &strict)?[0], RayCast::Free { distance: 3.0 });
/// assert!(matches!(grid.cast_rays(&[[0.5, 0.5]], &up, &lenient)?[0], RayCast::Hit { cell: (0, 5), .. }));
/// # Ok::<(), sogm_core::grid::GridError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayCastParams {
    /// Layer whose occupancy stops the ray.
    pub layer: usize,
    /// Occupancy probability from which a cell counts as occupied, in `(0, 1)`.
    pub threshold: f64,
    /// Longest ray, metres (`> 0`).
    pub max_range: f64,
    /// Walk through never-observed cells instead of stopping there.
    pub ignore_unknown: bool,
}

/// Parameter `t` in `[0, 1]` of the segment `p0 + t d` where it enters cell `(ix, iy)`.
fn entry(p0: (f64, f64), d: (f64, f64), ix: usize, iy: usize) -> f64 {
    let axis = |p: f64, d: f64, i: usize| {
        if d > 0.0 {
            (i as f64 - p) / d
        } else if d < 0.0 {
            (i as f64 + 1.0 - p) / d
        } else {
            f64::NEG_INFINITY
        }
    };
    axis(p0.0, d.0, ix).max(axis(p0.1, d.1, iy)).max(0.0)
}

impl SemanticGrid {
    /// Casts one ray per origin and direction (`origins` of length 1 is used for every
    /// direction); see the [module docs](self).
    ///
    /// # Errors
    /// Non-finite or zero-length input, `origins` neither of length 1 nor of the length
    /// of `directions`, a layer out of range, a threshold outside `(0, 1)` or a range
    /// that is not positive.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// use sogm_core::grid::raycast::{RayCast, RayCastParams};
    /// let mut grid = SemanticGrid::with_layer_names(GridGeometry::new(10, 1, 0.1, [0.0, 0.0])?, &["obstacle"])?;
    /// for ix in 0..10 {
    ///     grid.add_log_odds(ix, 0, 0, if ix == 6 { 2.0 } else { -1.0 })?;
    /// }
    /// let p = RayCastParams { layer: 0, threshold: 0.5, max_range: 5.0, ignore_unknown: false };
    /// let found = grid.cast_rays(&[[0.05, 0.05]], &[[1.0, 0.0], [-1.0, 0.0]], &p)?;
    /// assert!(matches!(found[0], RayCast::Hit { cell: (6, 0), distance } if (distance - 0.55).abs() < 1e-12));
    /// assert!(matches!(found[1], RayCast::Free { distance } if (distance - 0.05).abs() < 1e-12));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn cast_rays(
        &self,
        origins: &[[f64; 2]],
        directions: &[[f64; 2]],
        params: &RayCastParams,
    ) -> Result<Vec<RayCast>, GridError> {
        self.check_layer(params.layer)?;
        let invalid = |argument: &'static str, expected: &str, got: String| {
            Err(GridError::InvalidArgument {
                argument,
                expected: expected.into(),
                got,
            })
        };
        if !(params.threshold > 0.0 && params.threshold < 1.0) {
            return invalid(
                "threshold",
                "a probability in (0, 1)",
                format!("{}", params.threshold),
            );
        }
        if !(params.max_range.is_finite() && params.max_range > 0.0) {
            return invalid(
                "max_range",
                "a finite range > 0",
                format!("{}", params.max_range),
            );
        }
        if origins.len() != 1 && origins.len() != directions.len() {
            return invalid(
                "origins",
                "one origin or one per direction",
                format!(
                    "{} origins for {} directions",
                    origins.len(),
                    directions.len()
                ),
            );
        }
        for (argument, points) in [("origins", origins), ("directions", directions)] {
            if let Some(index) = points
                .iter()
                .position(|p| !(p[0].is_finite() && p[1].is_finite()))
            {
                return Err(GridError::NonFinite { argument, index });
            }
        }
        if let Some(i) = directions.iter().position(|d| d[0] == 0.0 && d[1] == 0.0) {
            return invalid(
                "directions",
                "non-zero directions",
                format!("(0, 0) at index {i}"),
            );
        }
        let g = self.geometry;
        // Far beyond the map the arithmetic of the walk loses every digit: refused.
        if let Some(index) = origins.iter().position(|o| {
            let (x, y) = g.to_grid_coords(o[0], o[1]);
            !(x.abs() <= MAX_OFFSET && y.abs() <= MAX_OFFSET)
        }) {
            return Err(GridError::InvalidArgument {
                argument: "origins",
                expected: format!("points within {MAX_OFFSET:e} cells of the map"),
                got: format!("{:?} at index {index}", origins[index]),
            });
        }
        let n = self.layers.len();
        let level = logodds::logit(params.threshold) as f32;
        let reach = params.max_range / g.resolution; // in cells
        Ok(directions
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let o = origins[if origins.len() == 1 { 0 } else { i }];
                let norm = d[0].hypot(d[1]);
                let p0 = g.to_grid_coords(o[0], o[1]);
                // No ray needs to go beyond the farthest corner of the map; a shorter
                // walk keeps its arithmetic finite for any max_range.
                let farthest = [(0.0, 0.0), (g.width as f64, 0.0), (0.0, g.height as f64)]
                    .into_iter()
                    .chain([(g.width as f64, g.height as f64)])
                    .map(|(x, y)| (x - p0.0).hypot(y - p0.1))
                    .fold(0.0, f64::max);
                let walked = reach.min(farthest + 2.0);
                let range = walked * g.resolution; // metres
                let step = (d[0] / norm * walked, d[1] / norm * walked);
                let p1 = (p0.0 + step.0, p0.1 + step.1);
                let mut found = None;
                let mut last = None;
                walk_map_cells(g.width, g.height, p0, p1, |ix, iy| {
                    let k = (iy * g.width + ix) * n + params.layer;
                    last = Some((ix, iy));
                    let distance = entry(p0, step, ix, iy) * range;
                    if self.counts[k] == 0 {
                        if !params.ignore_unknown {
                            found = Some(RayCast::Unknown {
                                cell: (ix, iy),
                                distance,
                            });
                        }
                    } else if self.log_odds[k] >= level {
                        found = Some(RayCast::Hit {
                            cell: (ix, iy),
                            distance,
                        });
                    }
                    found.is_none()
                });
                found.unwrap_or_else(|| {
                    // Checked up to the end of the ray, or to where it left the map.
                    let distance = match last {
                        None => 0.0,
                        Some((ix, iy)) => {
                            let inside = |x: f64, y: f64| {
                                x >= 0.0 && y >= 0.0 && x < g.width as f64 && y < g.height as f64
                            };
                            if inside(p1.0, p1.1) {
                                params.max_range
                            } else {
                                exit(p0, step, ix, iy) * range
                            }
                        }
                    };
                    RayCast::Free { distance }
                })
            })
            .collect())
    }
}

/// Parameter `t` in `[0, 1]` of the segment `p0 + t d` where it leaves cell `(ix, iy)`.
fn exit(p0: (f64, f64), d: (f64, f64), ix: usize, iy: usize) -> f64 {
    let axis = |p: f64, d: f64, i: usize| {
        if d > 0.0 {
            (i as f64 + 1.0 - p) / d
        } else if d < 0.0 {
            (i as f64 - p) / d
        } else {
            f64::INFINITY
        }
    };
    axis(p0.0, d.0, ix).min(axis(p0.1, d.1, iy)).clamp(0.0, 1.0)
}
