//! Exact grid traversal of a line segment (Amanatides & Woo, 1987).
//!
//! [`CellTraversal`] visits, in order from start to end and each exactly once, every cell
//! that a segment touches, with half-open cells: cell `i` along an axis is `[i, i + 1)`,
//! so a point on a border belongs to the cell with the larger index. Formally it yields
//! the distinct values of `(floor(x(t)), floor(y(t)))` for `t` in `[0, 1]`, in the order
//! of `t`, for the segment `p(t) = p0 + t (p1 - p0)` in grid coordinates.
//!
//! This fixes what happens at the degenerate cases:
//!
//! - a segment through a cell corner moving up-right (or down-left) steps diagonally and
//!   does not visit the two side cells, which it touches in no point;
//! - a segment through a corner moving up-left or down-right touches the corner point,
//!   which belongs to one of the side cells, and visits it;
//! - a segment along a grid line belongs to the cells above / right of that line;
//! - a zero-length segment visits its one cell.
//!
//! Crossing times are computed from the original end points at every step (no
//! accumulated increments), and the end of the walk compares cell borders with the end
//! point directly, so the last cell yielded is always the cell of the end point.

/// Iterator over the cells `(ix, iy)` a segment in grid coordinates passes, in order.
///
/// Grid coordinates are world coordinates shifted by the origin and divided by the
/// resolution ([`GridGeometry::to_grid_coords`](super::GridGeometry::to_grid_coords)).
/// Cells are unbounded `i64` pairs; clipping to a map is the caller's business.
///
/// # Example
/// ```
/// use sogm_core::grid::CellTraversal;
/// let cells: Vec<_> = CellTraversal::new((0.5, 0.5), (2.5, 1.5)).collect();
/// assert_eq!(cells, vec![(0, 0), (1, 0), (1, 1), (2, 1)]);
/// // Through a corner, up-right: a diagonal step.
/// let diag: Vec<_> = CellTraversal::new((0.5, 0.5), (1.5, 1.5)).collect();
/// assert_eq!(diag, vec![(0, 0), (1, 1)]);
/// ```
#[derive(Debug, Clone)]
pub struct CellTraversal {
    ix: i64,
    iy: i64,
    sx: i64,
    sy: i64,
    /// Steps left along x and y to the end point's cell.
    kx: i64,
    ky: i64,
    x0: f64,
    y0: f64,
    /// The next x and y borders in the direction of travel (integer-valued, exact).
    bx: f64,
    by: f64,
    /// `sx` and `sy` as floats: how the borders move at a step.
    fsx: f64,
    fsy: f64,
    /// `sx |dy|` and `sy |dx|`: `(bx - x0) px` is the crossing time of `bx` scaled by
    /// `|dx dy|`, compared against `(by - y0) py` without a division, so exact ties stay
    /// exact.
    px: f64,
    py: f64,
    started: bool,
}

/// `floor` as `i64`, saturating.
#[inline]
fn cell_of(v: f64) -> i64 {
    v.floor() as i64
}

#[inline]
fn direction(d: f64) -> i64 {
    if d > 0.0 {
        1
    } else if d < 0.0 {
        -1
    } else {
        0
    }
}

impl CellTraversal {
    /// Traversal of the segment from `start` to `end` (grid coordinates, finite).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::CellTraversal;
    /// // a zero-length segment visits its one cell; a backwards one walks down
    /// assert_eq!(CellTraversal::new((2.2, 3.7), (2.9, 3.1)).collect::<Vec<_>>(), [(2, 3)]);
    /// assert_eq!(CellTraversal::new((2.5, 0.5), (-0.5, 0.5)).collect::<Vec<_>>(), [(2, 0), (1, 0), (0, 0), (-1, 0)]);
    /// ```
    pub fn new(start: (f64, f64), end: (f64, f64)) -> Self {
        Self::starting_at(start, end, 0.0)
    }

    /// Traversal of the part `t >= t_start` of the segment from `start` to `end`; the
    /// first cell is the one containing `p(t_start)`. Used to skip the part of a long ray
    /// that lies outside a map.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::CellTraversal;
    /// // the second half of the segment from (0.5, 0.5) to (8.5, 0.5)
    /// let cells: Vec<_> = CellTraversal::starting_at((0.5, 0.5), (8.5, 0.5), 0.5).collect();
    /// assert_eq!(cells.first(), Some(&(4, 0)));
    /// assert_eq!(cells.last(), Some(&(8, 0)));
    /// assert_eq!(cells.len(), 5);
    /// ```
    pub fn starting_at(start: (f64, f64), end: (f64, f64), t_start: f64) -> Self {
        let (x0, y0) = start;
        let (x1, y1) = end;
        let dx = x1 - x0;
        let dy = y1 - y0;
        let (ix, iy) = if t_start > 0.0 {
            (cell_of(x0 + t_start * dx), cell_of(y0 + t_start * dy))
        } else {
            (cell_of(x0), cell_of(y0))
        };
        let (sx, sy) = (direction(dx), direction(dy));
        let left = |e: i64, i: i64, s: i64| e.saturating_sub(i).saturating_mul(s).max(0);
        let border = |i: i64, s: i64| if s > 0 { i as f64 + 1.0 } else { i as f64 };
        Self {
            ix,
            iy,
            sx,
            sy,
            kx: left(cell_of(x1), ix, sx),
            ky: left(cell_of(y1), iy, sy),
            x0,
            y0,
            bx: border(ix, sx),
            by: border(iy, sy),
            fsx: sx as f64,
            fsy: sy as f64,
            px: sx as f64 * dy.abs(),
            py: sy as f64 * dx.abs(),
            started: false,
        }
    }

    /// The cell the traversal is at (the last one yielded, or the first before any).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::CellTraversal;
    /// let mut walk = CellTraversal::new((0.5, 0.5), (2.5, 0.5));
    /// assert_eq!(walk.current(), (0, 0)); // the first cell, before any is yielded
    /// walk.next();
    /// walk.next();
    /// assert_eq!(walk.current(), (1, 0));
    /// ```
    pub fn current(&self) -> (i64, i64) {
        (self.ix, self.iy)
    }
}

impl Iterator for CellTraversal {
    type Item = (i64, i64);

    #[inline]
    fn next(&mut self) -> Option<(i64, i64)> {
        if !self.started {
            self.started = true;
            return Some((self.ix, self.iy));
        }
        self.step().map(|_| (self.ix, self.iy))
    }
}

impl CellTraversal {
    /// Moves to the next cell and says which axes moved (`(x, y)`; both at a diagonal
    /// step), or `None` at the end. Does not yield the first cell: use
    /// [`current`](Self::current) for it. This is the inner loop of scan integration,
    /// which keeps a flat cell index up to date from the steps.
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::CellTraversal;
    /// let mut t = CellTraversal::new((0.5, 0.5), (2.5, 1.5));
    /// assert_eq!(t.current(), (0, 0));
    /// assert_eq!(t.step(), Some((true, false))); // to (1, 0)
    /// assert_eq!(t.step(), Some((false, true))); // to (1, 1)
    /// assert_eq!(t.step(), Some((true, false))); // to (2, 1), the end point's cell
    /// assert_eq!((t.current(), t.step()), ((2, 1), None));
    /// ```
    #[inline]
    pub fn step(&mut self) -> Option<(bool, bool)> {
        self.started = true;
        // Moving up, the border `i + 1` is entered at its crossing time; moving down, cell
        // `i` is left just after crossing `i`. Either way the walk along an axis ends in
        // the cell of the end point.
        let (step_x, step_y) = match (self.kx > 0, self.ky > 0) {
            (false, false) => return None,
            (true, false) => (true, false),
            (false, true) => (false, true),
            (true, true) => self.first_crossing(),
        };
        self.advance(step_x, step_y);
        Some((step_x, step_y))
    }

    /// Which borders the segment crosses first, when steps are left along both axes:
    /// `(x, y)`, both at the same time (a corner).
    #[inline(always)]
    fn first_crossing(&self) -> (bool, bool) {
        let nx = (self.bx - self.x0) * self.px;
        let ny = (self.by - self.y0) * self.py;
        if nx < ny {
            (true, false)
        } else if ny < nx {
            (false, true)
        } else {
            // Same time: an upward crossing happens at `t`, a downward one just after it.
            let down_x = self.sx < 0;
            let down_y = self.sy < 0;
            (!down_x || down_y, !down_y || down_x)
        }
    }

    /// Moves one cell along the axes given.
    #[inline(always)]
    fn advance(&mut self, step_x: bool, step_y: bool) {
        if step_x {
            self.ix += self.sx;
            self.bx += self.fsx;
            self.kx -= 1;
        }
        if step_y {
            self.iy += self.sy;
            self.by += self.fsy;
            self.ky -= 1;
        }
    }

    /// Step direction along x and y (`-1`, `0` or `1`).
    ///
    /// # Example
    /// ```
    /// use sogm_core::grid::CellTraversal;
    /// assert_eq!(CellTraversal::new((0.5, 0.5), (-3.0, 0.5)).directions(), (-1, 0));
    /// assert_eq!(CellTraversal::new((0.5, 0.5), (2.0, 4.0)).directions(), (1, 1));
    /// ```
    pub fn directions(&self) -> (i64, i64) {
        (self.sx, self.sy)
    }
}

/// Calls `f(ix, iy)` for every cell of a `width x height` map that the segment from
/// `start` to `end` (grid coordinates, finite) passes, in order, each once. Parts of the
/// segment outside the map are skipped without walking them.
#[inline]
pub(crate) fn for_each_map_cell(
    width: usize,
    height: usize,
    start: (f64, f64),
    end: (f64, f64),
    mut f: impl FnMut(usize, usize),
) {
    walk_map_cells(width, height, start, end, |ix, iy| {
        f(ix, iy);
        true
    });
}

/// [`for_each_map_cell`] that stops as soon as `f` returns `false`.
#[inline]
pub(crate) fn walk_map_cells(
    width: usize,
    height: usize,
    start: (f64, f64),
    end: (f64, f64),
    mut f: impl FnMut(usize, usize) -> bool,
) {
    let (w, h) = (width as f64, height as f64);
    let inside = |x: f64, y: f64| x >= 0.0 && y >= 0.0 && x < w && y < h;
    if inside(start.0, start.1) && inside(end.0, end.1) {
        // Both ends in the (convex) map: so is every cell between, no checks needed. The
        // steps are `CellTraversal::step`'s, in two loops: while steps are left along
        // both axes, then the straight rest along one.
        let mut t = CellTraversal::new(start, end);
        if !f(t.ix as usize, t.iy as usize) {
            return;
        }
        while t.kx > 0 && t.ky > 0 {
            let (step_x, step_y) = t.first_crossing();
            t.advance(step_x, step_y);
            if !f(t.ix as usize, t.iy as usize) {
                return;
            }
        }
        while t.kx > 0 || t.ky > 0 {
            let (step_x, step_y) = (t.kx > 0, t.ky > 0);
            t.advance(step_x, step_y);
            if !f(t.ix as usize, t.iy as usize) {
                return;
            }
        }
        return;
    }
    let t_start = if inside(start.0, start.1) {
        0.0
    } else {
        // Clip against the map widened by a margin of two cells: the first cell is then
        // computed from a point outside the map, so rounding cannot skip a map cell.
        match clip_segment(start, end, (-2.0, -2.0), (w + 2.0, h + 2.0)) {
            Some(t) => t,
            None => return,
        }
    };
    // The walk starts in the map widened by two cells and ends where it leaves the map,
    // or that wider box without having entered the map: a segment does not come back to
    // a convex box, and a long one that passes by the map is not walked to its end. (One
    // more cell of margin for the rounding of the clipped start.)
    let (w_out, h_out) = (width as i64 + 3, height as i64 + 3);
    let mut entered = false;
    for (ix, iy) in CellTraversal::starting_at(start, end, t_start) {
        let in_map =
            ix >= 0 && iy >= 0 && (ix as u64) < width as u64 && (iy as u64) < height as u64;
        if in_map {
            entered = true;
            if !f(ix as usize, iy as usize) {
                return;
            }
        } else if entered || ix < -3 || iy < -3 || ix > w_out || iy > h_out {
            return;
        }
    }
}

/// Parameter `t` in `[0, 1]` where the segment enters the box `[lo, hi]`, or `None` when
/// it misses the box (Liang–Barsky).
fn clip_segment(start: (f64, f64), end: (f64, f64), lo: (f64, f64), hi: (f64, f64)) -> Option<f64> {
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p0, p1, l, h) in [(start.0, end.0, lo.0, hi.0), (start.1, end.1, lo.1, hi.1)] {
        let d = p1 - p0;
        if d == 0.0 {
            if p0 < l || p0 > h {
                return None;
            }
            continue;
        }
        let (mut a, mut b) = ((l - p0) / d, (h - p0) / d);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        t0 = t0.max(a);
        t1 = t1.min(b);
        if t0 > t1 {
            return None;
        }
    }
    Some(t0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn walked(w: usize, h: usize, p0: (f64, f64), p1: (f64, f64)) -> Vec<(i64, i64)> {
        let mut cells = Vec::new();
        for_each_map_cell(w, h, p0, p1, |ix, iy| cells.push((ix as i64, iy as i64)));
        cells
    }

    fn iterated(w: usize, h: usize, p0: (f64, f64), p1: (f64, f64)) -> Vec<(i64, i64)> {
        CellTraversal::new(p0, p1)
            .filter(|&(ix, iy)| ix >= 0 && iy >= 0 && ix < w as i64 && iy < h as i64)
            .collect()
    }

    #[test]
    fn long_segments_that_pass_by_the_map_end_where_they_leave_it() {
        // Each of these would take up to 10^15 steps if walked to its end (found by
        // fuzzing: a scan from just below a map with beams of 10^9 cells never ended).
        let (w, h) = (40, 30);
        for (p0, p1) in [
            ((1.7, -0.8), (-1e8, -7e8)),
            ((-1.0, -1.0), (-1e15, 3e14)),
            ((-5.0, -1.5), (1e15, -1.5)),
            ((41.5, 10.0), (41.5, 1e15)),
        ] {
            assert_eq!(walked(w, h, p0, p1), vec![], "{p0:?} -> {p1:?}");
        }
        // Passing through the map from far away: the map's cells, as the plain traversal
        // gives them.
        for (p0, p1) in [
            ((-1e5, 10.3), (1e5, 20.7)),
            ((20.2, -3e4), (10.9, 5e4)),
            ((-1.5, -1.2), (1e5, 5e4)),
        ] {
            let cells = walked(w, h, p0, p1);
            assert!(!cells.is_empty());
            assert_eq!(cells, iterated(w, h, p0, p1), "{p0:?} -> {p1:?}");
        }
    }

    #[test]
    fn the_map_walk_visits_the_cells_of_the_traversal_in_its_order() {
        let (w, h) = (40, 30);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // Coordinates on a coarse lattice make corners, borders, axis-parallel and
        // zero-length segments common; the rest are arbitrary. Some ends leave the map.
        let point = |rng: &mut ChaCha8Rng| -> (f64, f64) {
            match rng.random_range(0..3) {
                0 => (
                    f64::from(rng.random_range(-8..=176)) * 0.25,
                    f64::from(rng.random_range(-8..=128)) * 0.25,
                ),
                1 => (rng.random_range(0.0..40.0), rng.random_range(0.0..30.0)),
                _ => (rng.random_range(-5.0..45.0), rng.random_range(-5.0..35.0)),
            }
        };
        for _ in 0..20_000 {
            let p0 = point(&mut rng);
            let p1 = if rng.random_range(0..10) == 0 {
                p0
            } else {
                point(&mut rng)
            };
            assert_eq!(
                walked(w, h, p0, p1),
                iterated(w, h, p0, p1),
                "{p0:?} -> {p1:?}"
            );
        }
    }
}
