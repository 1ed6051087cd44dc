//! Moving and growing a map's frame: the same cells on the same lattice, a different
//! window of them.
//!
//! A robot that drives past the edge of its map loses every update there (cells outside
//! the map are skipped). OctoMap grows its tree, and ROS costmaps resize or roll their
//! window; here [`SemanticGrid::reframe`] copies any window of the map's cell lattice
//! (inside, overlapping or wholly outside it), with the cells it did not have unknown,
//! and [`SemanticGrid::grown_to_cover`] the smallest such window that keeps the whole
//! map and covers some world points with a margin (the robot's pose and its sensor's
//! reach). Every cell keeps its values to the bit, and its world position up to the
//! rounding of the new origin (`origin + k resolution`, within about 1e-16 of the
//! map's extent): mapping into a grown map goes on as in a map that was large enough
//! from the start, exactly so when both are reframes of the same map.

use super::cell_buffer::CellBuffer;
use super::{GridError, GridGeometry, ScanScratch, SemanticGrid, check_size};

impl SemanticGrid {
    /// A copy of the window of `width x height` cells whose lower-left cell is
    /// `(ix0, iy0)` in this map's cell coordinates. The window may reach beyond the map
    /// or lie wholly outside it: its cells that this map does not have are unknown
    /// (log-odds 0, no updates). Its origin is the corner of cell `(ix0, iy0)`, computed
    /// as [`crop`](Self::crop) computes it, which `reframe` equals inside the map.
    ///
    /// # Errors
    /// [`GridError::InvalidArgument`] (`window`) for an empty window or one whose far
    /// edge overflows `i64`, and for an origin that is not finite;
    /// [`GridError::TooLarge`] for a window of more than [`MAX_VALUES`](super::MAX_VALUES)
    /// values.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let mut g = SemanticGrid::with_layer_names(GridGeometry::new(4, 3, 0.5, [0.0, 0.0])?, &["a"])?;
    /// g.add_log_odds(0, 0, 0, 1.0)?;
    /// // two more columns on the left and one more row below
    /// let grown = g.reframe(-2, -1, 6, 4)?;
    /// assert_eq!(grown.geometry().origin, [-1.0, -0.5]);
    /// assert_eq!(grown.log_odds_at(2, 1, 0)?, 1.0); // the same cell, moved
    /// assert_eq!(grown.count_at(0, 0, 0)?, 0); // a new cell: unknown
    /// // the same world point falls in the same cell
    /// assert_eq!(grown.geometry().world_to_cell(0.2, 0.2), Some((2, 1)));
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn reframe(
        &self,
        ix0: i64,
        iy0: i64,
        width: usize,
        height: usize,
    ) -> Result<SemanticGrid, GridError> {
        let g = &self.geometry;
        let n = self.layers.len();
        let window = |why: &str| GridError::InvalidArgument {
            argument: "window",
            expected: why.to_string(),
            got: format!("ix={ix0}, iy={iy0}, width={width}, height={height}"),
        };
        if width == 0 || height == 0 {
            return Err(window("a window of at least one cell"));
        }
        check_size(width as u64, height as u64, n as u64)?;
        // Within MAX_VALUES, so both sizes fit an i64.
        let (ix1, iy1) = match (
            ix0.checked_add(width as i64),
            iy0.checked_add(height as i64),
        ) {
            (Some(x), Some(y)) => (x, y),
            _ => return Err(window("a window whose far edge is within the i64 range")),
        };
        let geometry = self.window_geometry(ix0, iy0, width, height);
        if !(geometry.origin[0].is_finite() && geometry.origin[1].is_finite()) {
            return Err(window("a window whose corner has finite world coordinates"));
        }
        let mut log_odds = CellBuffer::zeroed(width * height * n)?;
        let mut counts = CellBuffer::zeroed(width * height * n)?;
        // The columns and rows both frames have, in this map's coordinates.
        let (xs, xe) = (ix0.max(0), ix1.min(g.width as i64));
        let (ys, ye) = (iy0.max(0), iy1.min(g.height as i64));
        if xs < xe && ys < ye {
            let run = (xe - xs) as usize * n;
            for iy in ys..ye {
                let from = (iy as usize * g.width + xs as usize) * n;
                let to = ((iy - iy0) as usize * width + (xs - ix0) as usize) * n;
                log_odds[to..to + run].copy_from_slice(&self.log_odds[from..from + run]);
                counts[to..to + run].copy_from_slice(&self.counts[from..from + run]);
            }
        }
        Ok(SemanticGrid {
            geometry,
            layers: self.layers.clone(),
            log_odds,
            counts,
            scratch: ScanScratch::default(),
        })
    }

    /// The smallest [`reframe`](Self::reframe) of this map that keeps all of it and
    /// covers every world point with `margin` metres around it (a square of side
    /// `2 margin`, for example a robot's pose and its sensor's reach). A map that already
    /// covers them is returned as an equal copy.
    ///
    /// # Errors
    /// [`GridError::InvalidArgument`] for a margin that is not finite and `>= 0`;
    /// [`GridError::NonFinite`] for a point that is not finite; `InvalidArgument`
    /// (`points/margin`) when the grown map would hold more than
    /// [`MAX_VALUES`](super::MAX_VALUES) values.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::{GridGeometry, SemanticGrid};
    /// let g = SemanticGrid::with_layer_names(GridGeometry::new(10, 10, 0.1, [0.0, 0.0])?, &["a"])?;
    /// // the robot at (1.2, 0.5) with a sensor reaching 0.3 m: up to x = 1.5, which
    /// // lies in cell 15 (a point on a cell border belongs to the larger index)
    /// let grown = g.grown_to_cover(&[[1.2, 0.5]], 0.3)?;
    /// let geometry = grown.geometry();
    /// assert_eq!((geometry.width, geometry.height), (16, 10));
    /// assert_eq!(geometry.origin, [0.0, 0.0]);
    /// assert!(geometry.world_to_cell(1.5, 0.5).is_some());
    /// # Ok::<(), sogm_core::grid::GridError>(())
    /// ```
    pub fn grown_to_cover(
        &self,
        points: &[[f64; 2]],
        margin: f64,
    ) -> Result<SemanticGrid, GridError> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(GridError::InvalidArgument {
                argument: "margin",
                expected: "a finite distance >= 0 m".into(),
                got: format!("{margin}"),
            });
        }
        if let Some(index) = points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(GridError::NonFinite {
                argument: "points",
                index,
            });
        }
        let g = &self.geometry;
        let corners: Vec<[f64; 2]> = points
            .iter()
            .flat_map(|p| {
                [
                    [p[0] - margin, p[1] - margin],
                    [p[0] + margin, p[1] + margin],
                ]
            })
            .collect();
        let (mut lo, mut hi) = ([0i64, 0], [g.width as i64 - 1, g.height as i64 - 1]);
        for c in &corners {
            let (ix, iy) = g.world_to_cell_unbounded(c[0], c[1]);
            lo = [lo[0].min(ix), lo[1].min(iy)];
            hi = [hi[0].max(ix), hi[1].max(iy)];
        }
        // The grown map finds its cells from its own origin, which is this map's corner of
        // cell `lo` up to rounding: a corner on a cell border may fall one cell further
        // out there. Widen until the grown map's own arithmetic covers every corner.
        for _ in 0..4 {
            let (width, height) = self.cover_size(lo, hi, margin)?;
            let frame = self.window_geometry(lo[0], lo[1], width, height);
            let mut widened = false;
            for c in &corners {
                let (jx, jy) = frame.world_to_cell_unbounded(c[0], c[1]);
                for (j, k, size) in [(jx, 0, width), (jy, 1, height)] {
                    if j < 0 {
                        lo[k] = lo[k].saturating_sub(1);
                        widened = true;
                    } else if j >= size as i64 {
                        hi[k] = hi[k].saturating_add(1);
                        widened = true;
                    }
                }
            }
            if !widened {
                return self.reframe(lo[0], lo[1], width, height);
            }
        }
        let (width, height) = self.cover_size(lo, hi, margin)?;
        self.reframe(lo[0], lo[1], width, height)
    }

    /// The geometry of the window whose lower-left cell is `(ix0, iy0)` of this map: its
    /// origin is that cell's corner. The one place that computes it, so that the frame
    /// `grown_to_cover` checks is the frame `reframe` makes, to the bit.
    fn window_geometry(&self, ix0: i64, iy0: i64, width: usize, height: usize) -> GridGeometry {
        let g = &self.geometry;
        let corner = g.cell_center(ix0, iy0);
        GridGeometry {
            width,
            height,
            resolution: g.resolution,
            origin: [
                corner[0] - 0.5 * g.resolution,
                corner[1] - 0.5 * g.resolution,
            ],
        }
    }

    /// The size of the frame from cell `lo` to cell `hi` (inclusive), refused by name
    /// when it would hold more than [`MAX_VALUES`](super::MAX_VALUES) values.
    fn cover_size(
        &self,
        lo: [i64; 2],
        hi: [i64; 2],
        margin: f64,
    ) -> Result<(usize, usize), GridError> {
        // In i128: a far point's cell saturates at the i64 range.
        let width = (hi[0] as i128 - lo[0] as i128 + 1) as u128;
        let height = (hi[1] as i128 - lo[1] as i128 + 1) as u128;
        let values = width
            .saturating_mul(height)
            .saturating_mul(self.layers.len() as u128);
        if values > super::MAX_VALUES as u128 {
            return Err(GridError::InvalidArgument {
                argument: "points/margin",
                expected: format!(
                    "points that a grid of at most {} values (cells x layers) covers with \
                     the map",
                    super::MAX_VALUES
                ),
                got: format!(
                    "points and a margin of {margin} m that need {width} x {height} cells x {} \
                     layers",
                    self.layers.len()
                ),
            });
        }
        Ok((width as usize, height as usize))
    }
}
