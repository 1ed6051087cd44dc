//! A SLIC centre's search window, and one k-means iteration over the windows.
//!
//! A centre at `(cy, cx)` searches the cells within `radius` of its rounded position
//! (clipped to the grid): the original paper's `2S x 2S` window. An iteration runs band
//! by band ([`assign_and_sum_band`]), and each band in strips of a few rows that stay in
//! the second cache level (of every row, or of every `stride`-th row in a subsampled
//! iteration):
//!
//! - **Assignment**: every centre whose window reaches the strip, in centre order (ties
//!   go to the centre created first), visits its rows of the strip over whole vectors of
//!   8 cells; a cell takes the centre where its distance is smaller than the best so
//!   far. The spatial term along a row, `(dx sx)^2 / S^2`, is the same in every row of a
//!   window and is computed once per window and iteration; the lanes a row is widened by (to
//!   whole vectors) get `+inf` there, so that they are never taken and the loop needs no
//!   mask.
//! - **Sums for the update**: once a strip is assigned its labels are final. A centre's
//!   cells all lie in its window, so its sums (count, position, features; for SLICO the
//!   largest colour distance) are masked sums over its rows of the strip, taken right
//!   away while the strip is in the cache. This needs no runs of equal labels, which are
//!   only a few cells long on noisy grids.
//!
//! A band returns the sums of the centres it touched; bands are added in band order, so
//! the sums do not depend on the number of threads. The loops are explicit vector code
//! over 8 logical lanes whatever the vector width (`pulp` picks AVX2 where the CPU has
//! it), with the same operations in the same order, so the labels and sums have the same
//! bits on every CPU (a vector width that does not divide 8 lanes, such as AVX-512's,
//! which this build does not enable, would take the cell-by-cell path instead). Feature sums are kept in single precision per lane for at most a
//! strip (and [`GROUPS_PER_FLUSH`] groups of 8 cells), then added to double precision.

use pulp::{Simd, WithSimd};

/// Lanes per group: the window rows are widened to whole groups.
pub(super) const LANES: usize = 8;

/// The cells a centre searches: rows `y0..=y1`, and in each row the `len` cells from
/// `x0`, of which lanes `lo..hi` lie in the window (the others widen the row to whole
/// groups of [`LANES`] where the grid is wide enough).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct SearchWindow {
    pub y0: usize,
    pub y1: usize,
    pub x0: usize,
    pub len: usize,
    pub lo: usize,
    pub hi: usize,
}

impl SearchWindow {
    /// The window of a centre at `(cy, cx)` in an `h x w` grid.
    pub(super) fn of(cy: f64, cx: f64, radius: i64, h: usize, w: usize) -> Self {
        let (cy, cx) = (cy.round() as i64, cx.round() as i64);
        let y0 = (cy - radius).max(0) as usize;
        let y1 = (cy + radius).min(h as i64 - 1) as usize;
        let (x0, x1) = (
            (cx - radius).max(0) as usize,
            ((cx + radius).min(w as i64 - 1)) as usize,
        );
        let n = x1 - x0 + 1;
        let wide = n.next_multiple_of(LANES);
        let (wx0, len, lo) = if wide > w {
            (x0, n, 0)
        } else if x0 + wide <= w {
            (x0, wide, 0)
        } else {
            (w - wide, wide, x0 - (w - wide))
        };
        Self {
            y0,
            y1,
            x0: wx0,
            len,
            lo,
            hi: lo + n,
        }
    }
}

/// The spatial term along a row of every window, `(dx sx)^2 / S^2` for the lanes in the
/// window and `+inf` for the lanes that widen it, the same in every row of the window:
/// all windows' terms one after the other, and where each window's start.
pub(super) fn spatial_terms(
    windows: &[SearchWindow],
    positions: &[(f64, f64)],
    sx2: f64,
) -> (Vec<f32>, Vec<usize>) {
    let sx2 = sx2 as f32;
    let mut terms = Vec::with_capacity(windows.iter().map(|w| w.len).sum());
    let mut at = Vec::with_capacity(windows.len());
    // Lane numbers as floats, so that the loop below is one of plain vector arithmetic.
    let widest = windows.iter().map(|w| w.hi).max().unwrap_or(0);
    let lane: Vec<f32> = (0..widest).map(|j| j as f32).collect();
    for (win, &(_, cx)) in windows.iter().zip(positions) {
        let base = terms.len();
        at.push(base);
        let start = win.x0 as f32 - cx as f32;
        terms.resize(base + win.len, f32::INFINITY);
        // The lanes in the window, without a branch per lane.
        let lanes = &lane[win.lo..win.hi];
        for (&j, t) in lanes.iter().zip(&mut terms[base + win.lo..base + win.hi]) {
            let dx = start + j;
            *t = dx * dx * sx2;
        }
    }
    (terms, at)
}

/// The inputs of one k-means iteration, shared by every band.
pub(super) struct Iteration<'a> {
    /// Features by row, `(H, C, W)`: row `y` of feature `k` from `(y C + k) W`,
    /// pre-scaled so that the colour term is a plain sum.
    pub planar: &'a [f32],
    pub w: usize,
    pub c: usize,
    /// Cells to segment (`None`: all).
    pub mask: Option<&'a [bool]>,
    /// Every centre's `(y, x)`.
    pub positions: &'a [(f64, f64)],
    /// Every centre's window.
    pub windows: &'a [SearchWindow],
    /// Every window's spatial terms along a row ([`spatial_terms`]), window `k`'s from
    /// `spatial_at[k]`.
    pub spatial: &'a [f32],
    pub spatial_at: &'a [usize],
    /// Every centre's features, `(K, C)`.
    pub means: &'a [f32],
    /// Every centre's colour scale (1, or SLICO's reciprocal largest colour distance).
    pub colour_scale: &'a [f32],
    /// `sy^2 / S^2`.
    pub sy2: f64,
    /// SLICO: also find each centre's largest colour distance.
    pub slic_zero: bool,
    /// Rows assigned (and summed): those with `y % stride == phase` (every row with a
    /// stride of 1; subsampled iterations take every `stride`-th row).
    pub stride: usize,
    pub phase: usize,
    /// Also take the sums for the update (not for a last assignment after the update).
    pub sums: bool,
}

/// The rows of a strip: `count` rows from `first`, `stride` apart. Row `first + j
/// stride` is the strip's slot `j`, which is its row of the distance scratch.
#[derive(Debug, Clone, Copy)]
struct Rows {
    first: usize,
    count: usize,
    stride: usize,
}

impl Rows {
    /// The row of slot `j`.
    fn row(&self, j: usize) -> usize {
        self.first + j * self.stride
    }

    /// The slots of the rows `y0..=y1`, possibly none: the slots before each end
    /// counted (at most [`STRIP`] comparisons each, where a division would cost more).
    fn slots_within(&self, y0: usize, y1: usize) -> std::ops::Range<usize> {
        let (mut lo, mut hi) = (0, 0);
        for j in 0..STRIP {
            let (inside, y) = (j < self.count, self.row(j));
            lo += (inside && y < y0) as usize;
            hi += (inside && y <= y1) as usize;
        }
        lo.min(hi)..hi
    }

    /// The strips of the rows `ys..ye` with `y % stride == phase`, [`STRIP`] rows each
    /// (the last possibly fewer).
    fn strips(ys: usize, ye: usize, stride: usize, phase: usize) -> impl Iterator<Item = Rows> {
        let first = ys + (phase + stride - ys % stride) % stride;
        let n = if first < ye {
            (ye - first).div_ceil(stride)
        } else {
            0
        };
        (0..n).step_by(STRIP).map(move |j| Rows {
            first: first + j * stride,
            count: STRIP.min(n - j),
            stride,
        })
    }
}

/// What the update step needs of the cells of several centres (one band's, or all), in
/// flat arrays: one allocation per array, not one per centre.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SumsTable {
    c: usize,
    /// Cells with each centre's label.
    pub count: Vec<u64>,
    /// Sums of their row and column indices (exact).
    pub sum_y: Vec<u64>,
    pub sum_x: Vec<u64>,
    /// Sums of their features, `(n, c)` row-major.
    pub sum_f: Vec<f64>,
    /// The largest colour distance of a cell to its centre's features (SLICO only;
    /// 0 otherwise).
    pub max_colour: Vec<f64>,
}

impl SumsTable {
    /// No cells for `n` centres of `c` features.
    pub(super) fn zeros(n: usize, c: usize) -> Self {
        Self {
            c,
            count: vec![0; n],
            sum_y: vec![0; n],
            sum_x: vec![0; n],
            sum_f: vec![0.0; n * c],
            max_colour: vec![0.0; n],
        }
    }

    /// The feature sums of centre `i`.
    pub(super) fn features(&self, i: usize) -> &[f64] {
        &self.sum_f[i * self.c..(i + 1) * self.c]
    }

    /// Centre `i`'s sums, to add to.
    fn row(&mut self, i: usize) -> SumsRow<'_> {
        SumsRow {
            count: &mut self.count[i],
            sum_y: &mut self.sum_y[i],
            sum_x: &mut self.sum_x[i],
            sum_f: &mut self.sum_f[i * self.c..(i + 1) * self.c],
            max_colour: &mut self.max_colour[i],
        }
    }

    /// Adds centre `j`'s sums of `other` to centre `i`'s.
    pub(super) fn add_row(&mut self, i: usize, other: &SumsTable, j: usize) {
        self.count[i] += other.count[j];
        self.sum_y[i] += other.sum_y[j];
        self.sum_x[i] += other.sum_x[j];
        let c = self.c;
        for (a, b) in self.sum_f[i * c..(i + 1) * c]
            .iter_mut()
            .zip(other.features(j))
        {
            *a += b;
        }
        self.max_colour[i] = self.max_colour[i].max(other.max_colour[j]);
    }
}

/// One centre's sums in a [`SumsTable`].
struct SumsRow<'a> {
    count: &'a mut u64,
    sum_y: &'a mut u64,
    sum_x: &'a mut u64,
    sum_f: &'a mut [f64],
    max_colour: &'a mut f64,
}

/// A band's sums: those of `centres[i]` in row `i` of `sums`, in centre order.
pub(super) struct BandSums {
    pub centres: Vec<usize>,
    pub sums: SumsTable,
}

impl BandSums {
    /// The sums of the touching centres (none when the pass took no sums).
    fn of(touching: &[Touching], sums: SumsTable) -> Self {
        Self {
            centres: touching
                .iter()
                .map(|t| t.k)
                .take(sums.count.len())
                .collect(),
            sums,
        }
    }
}

/// One band of rows `ys..ys + labels.len() / w`: assigns its cells, then sums them for
/// the update, and returns the sums of every centre whose window reaches the band, in
/// centre order.
///
/// The band is visited in strips of [`STRIP`] rows, small enough to stay in the second
/// cache level: every centre whose window reaches the strip, in centre order (ties go to
/// the centre created first), takes its rows of the strip; then the strip's labels are
/// final and are summed centre by centre right away. The result does not depend on how
/// bands are scheduled.
pub(super) struct BandPass<'a, 'b> {
    pub step: &'a Iteration<'a>,
    pub ys: usize,
    /// The distances of the strip being assigned: [`STRIP`] rows of scratch, reset for
    /// every strip (the sums read only the labels), so they stay in the first cache level
    /// instead of streaming a grid of distances through memory every iteration.
    pub dist: &'b mut [f32],
    pub labels: &'b mut [i32],
    /// The centres whose windows reach the band, in centre order ([`touching_by_band`]).
    pub touching: &'b [Touching],
}

/// See [`BandPass`]: run through `pulp::Arch::dispatch`.
pub(super) fn assign_and_sum_band(band: BandPass<'_, '_>) -> BandSums {
    pulp::Arch::new().dispatch(band)
}

/// Rows per strip of a band.
pub(super) const STRIP: usize = 4;

/// Groups of 8 cells a lane sums in single precision before it is added to the
/// double-precision sums.
const GROUPS_PER_FLUSH: usize = 32;

impl WithSimd for BandPass<'_, '_> {
    type Output = BandSums;
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> Self::Output {
        let lanes_fit = S::F32_LANES <= LANES && LANES.is_multiple_of(S::F32_LANES);
        match (self.step.c, self.step.slic_zero, lanes_fit) {
            (1, false, true) => self.run::<S, 1, false>(simd),
            (2, false, true) => self.run::<S, 2, false>(simd),
            (3, false, true) => self.run::<S, 3, false>(simd),
            (4, false, true) => self.run::<S, 4, false>(simd),
            (1, true, true) => self.run::<S, 1, true>(simd),
            (2, true, true) => self.run::<S, 2, true>(simd),
            (3, true, true) => self.run::<S, 3, true>(simd),
            (4, true, true) => self.run::<S, 4, true>(simd),
            _ => self.run_any(),
        }
    }
}

/// A centre whose window reaches the band.
#[derive(Debug, Clone, Copy)]
pub(super) struct Touching {
    k: usize,
    win: SearchWindow,
    /// Start of its spatial terms in [`Iteration::spatial`].
    sp: usize,
}

impl Touching {
    /// The slots of its rows in the strip `rows`, possibly none.
    fn rows_in(&self, rows: &Rows) -> std::ops::Range<usize> {
        rows.slots_within(self.win.y0, self.win.y1)
    }
}

/// The centres whose windows reach each band of `band_rows` rows (of `h`), in centre
/// order: one visit of every window's bands instead of one test of every window per band.
pub(super) fn touching_by_band(
    step: &Iteration<'_>,
    band_rows: usize,
    h: usize,
) -> Vec<Vec<Touching>> {
    let mut counts = vec![0usize; h.div_ceil(band_rows)];
    for win in step.windows {
        for n in &mut counts[win.y0 / band_rows..=win.y1 / band_rows] {
            *n += 1;
        }
    }
    let mut bands: Vec<Vec<Touching>> = counts.into_iter().map(Vec::with_capacity).collect();
    for (k, win) in step.windows.iter().enumerate() {
        let touching = Touching {
            k,
            win: *win,
            sp: step.spatial_at[k],
        };
        for band in &mut bands[win.y0 / band_rows..=win.y1 / band_rows] {
            band.push(touching);
        }
    }
    bands
}

/// A centre's lanes for one strip (8 logical lanes: cell `8 g + i` of a window row goes
/// to lane `i`, whatever the vector width): feature sums and SLICO's maxima in single
/// precision, flushed to the double-precision sums every [`GROUPS_PER_FLUSH`] groups and
/// at the end of the strip; counts, columns (from the window's first cell) and rows
/// (from the strip's first row) in integer lanes, added up at the end of the strip.
struct Lanes<S: Simd, const C: usize> {
    features: [[S::f32s; LANES]; C],
    most: [S::f32s; LANES],
    columns: [S::i32s; LANES],
    taken: [S::i32s; LANES],
    rows: [S::i32s; LANES],
    groups: usize,
}

/// The lanes of `v` (`per_group` vectors) added in lane order.
#[inline(always)]
fn lane_sum<S: Simd>(v: &[S::i32s]) -> u64 {
    let mut ints = [0i32; LANES];
    S::as_mut_simd_i32s(&mut ints).0.copy_from_slice(v);
    ints.iter().map(|&v| v as u64).sum()
}

impl<S: Simd, const C: usize> Lanes<S, C> {
    fn new(simd: S) -> Self {
        Self {
            features: [[simd.splat_f32s(0.0); LANES]; C],
            most: [simd.splat_f32s(0.0); LANES],
            columns: [simd.splat_i32s(0); LANES],
            taken: [simd.splat_i32s(0); LANES],
            rows: [simd.splat_i32s(0); LANES],
            groups: 0,
        }
    }

    /// Adds the single-precision lanes and the columns to `sums`, in lane order, and
    /// clears them.
    #[inline(always)]
    fn flush(&mut self, simd: S, sums: &mut SumsRow<'_>, slico: bool) {
        let per_group = LANES / S::F32_LANES;
        for k in 0..C {
            let mut lane = [0.0f32; LANES];
            S::as_mut_simd_f32s(&mut lane)
                .0
                .copy_from_slice(&self.features[k][..per_group]);
            sums.sum_f[k] += lane.iter().fold(0.0f64, |a, &v| a + v as f64);
            self.features[k] = [simd.splat_f32s(0.0); LANES];
        }
        if slico {
            let mut lane = [0.0f32; LANES];
            S::as_mut_simd_f32s(&mut lane)
                .0
                .copy_from_slice(&self.most[..per_group]);
            *sums.max_colour = lane.iter().fold(*sums.max_colour, |a, &v| a.max(v as f64));
            self.most = [simd.splat_f32s(0.0); LANES];
        }
        *sums.sum_x += lane_sum::<S>(&self.columns[..per_group]);
        self.columns = [simd.splat_i32s(0); LANES];
        self.groups = 0;
    }

    /// [`Self::flush`], then the counts: cells of rows from `y0`, columns from `x0`.
    #[inline(always)]
    fn finish(&mut self, simd: S, sums: &mut SumsRow<'_>, (y0, x0): (usize, usize), slico: bool) {
        let per_group = LANES / S::F32_LANES;
        self.flush(simd, sums, slico);
        let n = lane_sum::<S>(&self.taken[..per_group]);
        *sums.count += n;
        *sums.sum_x += n * x0 as u64;
        *sums.sum_y += n * y0 as u64 + lane_sum::<S>(&self.rows[..per_group]);
    }
}

impl BandPass<'_, '_> {
    /// Assigns the rows `rows` (a strip) to every touching centre whose window reaches
    /// them, centre by centre, then leaves the masked cells out.
    #[inline(always)]
    fn assign_strip<S: Simd, const C: usize, const SLICO: bool>(
        &mut self,
        simd: S,
        rows: &Rows,
        touching: &[Touching],
        spatial: &[f32],
        colour: &mut [f32],
    ) {
        let step = self.step;
        let w = step.w;
        for t in touching {
            let (k, win) = (t.k, t.win);
            let mine = t.rows_in(rows);
            if mine.is_empty() {
                continue;
            }
            let row = WindowRow {
                planar: step.planar,
                plane: w,
                len: win.len,
                spatial_x: &spatial[t.sp..t.sp + win.len],
                mu: &step.means[k * step.c..(k + 1) * step.c],
                scale: step.colour_scale[k],
                label: k as i32,
            };
            for slot in mine {
                let y = rows.row(slot);
                let dy2 = ((y as f64 - step.positions[k].0).powi(2) * step.sy2) as f32;
                let (local, in_strip) = ((y - self.ys) * w + win.x0, slot * w + win.x0);
                let (d, l) = (
                    &mut self.dist[in_strip..in_strip + win.len],
                    &mut self.labels[local..local + win.len],
                );
                let base = y * step.c * w + win.x0;
                if C == 0 {
                    row.assign_any(base, dy2, d, l, &mut colour[..win.len]);
                } else {
                    row.assign::<S, C, SLICO>(simd, base, dy2, d, l);
                }
            }
        }
        if let Some(m) = step.mask {
            for slot in 0..rows.count {
                let y = rows.row(slot);
                let cells = (y - self.ys) * w..(y - self.ys + 1) * w;
                for (l, &keep) in self.labels[cells].iter_mut().zip(&m[y * w..(y + 1) * w]) {
                    if !keep {
                        *l = -1;
                    }
                }
            }
        }
    }

    /// Assignment and sums for `C` features known at compile time. A centre's cells of a
    /// strip are summed in [`Lanes`] and flushed to its double-precision sums after the
    /// strip (and every [`GROUPS_PER_FLUSH`] groups); counts, rows and columns in integer
    /// lanes, added up once per strip.
    #[inline(always)]
    fn run<S: Simd, const C: usize, const SLICO: bool>(mut self, simd: S) -> BandSums {
        let step = self.step;
        let (w, plane) = (step.w, step.w);
        let ye = self.ys + self.labels.len() / w;
        let per_group = LANES / S::F32_LANES;
        let (touching, spatial) = (self.touching, step.spatial);
        let mut sums = SumsTable::zeros(if step.sums { touching.len() } else { 0 }, C);
        let (zero_f, zero_i, one_i) =
            (simd.splat_f32s(0.0), simd.splat_i32s(0), simd.splat_i32s(1));
        let mut iota = [0i32; LANES];
        for (i, v) in iota.iter_mut().enumerate() {
            *v = i as i32;
        }
        let iota_v = S::as_simd_i32s(&iota).0;
        let mut colour = Vec::new();
        for rows in Rows::strips(self.ys, ye, step.stride, step.phase) {
            self.dist[..rows.count * w].fill(f32::INFINITY);
            self.assign_strip::<S, C, SLICO>(simd, &rows, touching, spatial, &mut colour);
            if !step.sums {
                continue;
            }
            for (i, t) in touching.iter().enumerate() {
                let mine = t.rows_in(&rows);
                if mine.is_empty() {
                    continue;
                }
                let s = &mut sums.row(i);
                let win = t.win;
                let (n, label) = (win.len, t.k as i32);
                let full = n - n % LANES;
                let label_v = simd.splat_i32s(label);
                let mut mu_v = [zero_f; C];
                for (k, m) in mu_v.iter_mut().enumerate() {
                    *m = simd.splat_f32s(step.means[t.k * C + k]);
                }
                let mut lanes = Lanes::<S, C>::new(simd);
                let first_row = rows.row(mine.start);
                for slot in mine {
                    let y = rows.row(slot);
                    let base = y * C * w + win.x0;
                    let local = (y - self.ys) * w + win.x0;
                    let lab_v = S::as_simd_i32s(&self.labels[local..local + full]).0;
                    let mut plane_v: [&[S::f32s]; C] = [&[]; C];
                    for (k, p) in plane_v.iter_mut().enumerate() {
                        let o = k * plane + base;
                        *p = S::as_simd_f32s(&step.planar[o..o + full]).0;
                    }
                    let row_v = simd.splat_i32s((y - first_row) as i32);
                    for g in 0..full / LANES {
                        let at = simd.splat_i32s((g * LANES) as i32);
                        for v in 0..per_group {
                            let idx = g * per_group + v;
                            let hit = simd.equal_i32s(lab_v[idx], label_v);
                            lanes.taken[v] =
                                simd.add_i32s(lanes.taken[v], simd.select_i32s(hit, one_i, zero_i));
                            lanes.rows[v] =
                                simd.add_i32s(lanes.rows[v], simd.select_i32s(hit, row_v, zero_i));
                            let col = simd.add_i32s(at, iota_v[v]);
                            lanes.columns[v] =
                                simd.add_i32s(lanes.columns[v], simd.select_i32s(hit, col, zero_i));
                            for (sum, plane) in lanes.features.iter_mut().zip(&plane_v) {
                                let f = simd.select_f32s(hit, plane[idx], zero_f);
                                sum[v] = simd.add_f32s(sum[v], f);
                            }
                            if SLICO {
                                let e = simd.sub_f32s(plane_v[0][idx], mu_v[0]);
                                let mut d = simd.mul_f32s(e, e);
                                for k in 1..C {
                                    let e = simd.sub_f32s(plane_v[k][idx], mu_v[k]);
                                    d = simd.add_f32s(d, simd.mul_f32s(e, e));
                                }
                                lanes.most[v] =
                                    simd.max_f32s(lanes.most[v], simd.select_f32s(hit, d, zero_f));
                            }
                        }
                        lanes.groups += 1;
                        if lanes.groups == GROUPS_PER_FLUSH {
                            lanes.flush(simd, s, SLICO);
                        }
                    }
                    // Cells past the last whole group (grids narrower than a group).
                    for j in full..n {
                        if self.labels[local + j] == label {
                            let mut d = 0.0f32;
                            for k in 0..C {
                                let v = step.planar[k * plane + base + j];
                                s.sum_f[k] += v as f64;
                                let e = v - step.means[t.k * C + k];
                                d += e * e;
                            }
                            if SLICO {
                                *s.max_colour = s.max_colour.max(d as f64);
                            }
                            *s.count += 1;
                            *s.sum_y += y as u64;
                            *s.sum_x += (win.x0 + j) as u64;
                        }
                    }
                }
                lanes.finish(simd, s, (first_row, win.x0), SLICO);
            }
        }
        BandSums::of(touching, sums)
    }

    /// Assignment and sums for any number of features (or vector widths that do not
    /// divide 8 lanes): the assignment's general row loop, and the sums cell by cell in
    /// double precision.
    fn run_any(mut self) -> BandSums {
        let step = self.step;
        let (w, c, plane) = (step.w, step.c, step.w);
        let ye = self.ys + self.labels.len() / w;
        let (touching, spatial) = (self.touching, step.spatial);
        let mut sums = SumsTable::zeros(if step.sums { touching.len() } else { 0 }, c);
        let mut colour = vec![0.0f32; w.next_multiple_of(LANES)];
        for rows in Rows::strips(self.ys, ye, step.stride, step.phase) {
            self.dist[..rows.count * w].fill(f32::INFINITY);
            self.assign_strip::<pulp::Scalar, 0, true>(
                pulp::Scalar::new(),
                &rows,
                touching,
                spatial,
                &mut colour,
            );
            if !step.sums {
                continue;
            }
            for (i, t) in touching.iter().enumerate() {
                let s = &mut sums.row(i);
                let win = t.win;
                for y in t.rows_in(&rows).map(|slot| rows.row(slot)) {
                    let local = (y - self.ys) * w + win.x0;
                    for j in 0..win.len {
                        if self.labels[local + j] != t.k as i32 {
                            continue;
                        }
                        let i = y * c * w + win.x0 + j;
                        let mut d = 0.0f32;
                        for k in 0..c {
                            let v = step.planar[k * plane + i];
                            s.sum_f[k] += v as f64;
                            let e = v - step.means[t.k * c + k];
                            d += e * e;
                        }
                        if step.slic_zero {
                            *s.max_colour = s.max_colour.max(d as f64);
                        }
                        *s.count += 1;
                        *s.sum_y += y as u64;
                        *s.sum_x += (win.x0 + j) as u64;
                    }
                }
            }
        }
        BandSums::of(touching, sums)
    }
}

/// One centre's constants for the rows of its window.
struct WindowRow<'a> {
    planar: &'a [f32],
    plane: usize,
    len: usize,
    spatial_x: &'a [f32],
    mu: &'a [f32],
    scale: f32,
    label: i32,
}

impl WindowRow<'_> {
    /// One row from cell `base`: `D = (dy2 + spatial_x) + colour * scale`, kept where
    /// smaller than `dist`. Whole vectors of `S::F32_LANES` cells, then the cells left
    /// over one by one, with the same operations in the same order.
    #[inline(always)]
    fn assign<S: Simd, const C: usize, const SLICO: bool>(
        &self,
        simd: S,
        base: usize,
        dy2: f32,
        dist: &mut [f32],
        labels: &mut [i32],
    ) {
        let n = self.len;
        let mut planes: [&[f32]; C] = [&[]; C];
        let mut mu = [0.0f32; C];
        for k in 0..C {
            let o = k * self.plane + base;
            planes[k] = &self.planar[o..o + n];
            mu[k] = self.mu[k];
        }
        let lanes = S::F32_LANES;
        let full = n - n % lanes;
        let mut plane_v: [&[S::f32s]; C] = [&[]; C];
        for k in 0..C {
            plane_v[k] = S::as_simd_f32s(&planes[k][..full]).0;
        }
        let sp_v = S::as_simd_f32s(&self.spatial_x[..full]).0;
        let (dist_v, dist_rest) = S::as_mut_simd_f32s(&mut dist[..n]);
        let (lab_v, lab_rest) = S::as_mut_simd_i32s(&mut labels[..n]);
        let mut mu_v = [simd.splat_f32s(0.0); C];
        for k in 0..C {
            mu_v[k] = simd.splat_f32s(mu[k]);
        }
        let (zero_v, unlabelled_v) = (simd.splat_f32s(0.0), simd.splat_i32s(-1));
        let (dy2_v, scale_v, label_v) = (
            simd.splat_f32s(dy2),
            simd.splat_f32s(self.scale),
            simd.splat_i32s(self.label),
        );
        for (v, ((dd, ll), &sp)) in dist_v
            .iter_mut()
            .zip(lab_v.iter_mut())
            .zip(sp_v)
            .enumerate()
        {
            let e = simd.sub_f32s(plane_v[0][v], mu_v[0]);
            let mut colour = simd.mul_f32s(e, e);
            for k in 1..C {
                let e = simd.sub_f32s(plane_v[k][v], mu_v[k]);
                colour = simd.add_f32s(colour, simd.mul_f32s(e, e));
            }
            // Without SLICO the scale is 1: the product would be the colour term itself.
            let colour = if SLICO {
                simd.mul_f32s(colour, scale_v)
            } else {
                colour
            };
            let total = simd.add_f32s(simd.add_f32s(dy2_v, sp), colour);
            // The old values pass through a `max` that changes nothing (distances are
            // >= 0, labels >= -1) but hides that they were just loaded from where the
            // result goes: a blend of a value with its own location's old content
            // becomes a masked store otherwise, which is very slow on some CPUs (AMD
            // Zen 1).
            let d = simd.max_f32s(*dd, zero_v);
            let l = simd.max_i32s(*ll, unlabelled_v);
            let better = simd.less_than_f32s(total, d);
            *dd = simd.select_f32s(better, total, d);
            *ll = simd.select_i32s(better, label_v, l);
        }
        for (t, (dd, ll)) in dist_rest.iter_mut().zip(lab_rest.iter_mut()).enumerate() {
            let j = full + t;
            let e = planes[0][j] - mu[0];
            let mut colour = e * e;
            for k in 1..C {
                let e = planes[k][j] - mu[k];
                colour += e * e;
            }
            let total = (dy2 + self.spatial_x[j]) + colour * self.scale;
            if total < *dd {
                *dd = total;
                *ll = self.label;
            }
        }
    }

    /// [`Self::assign`] for any number of features: the colour term feature by feature
    /// over the row into `colour`, then the distances (the same additions in the same
    /// order).
    #[inline(always)]
    fn assign_any(
        &self,
        base: usize,
        dy2: f32,
        dist: &mut [f32],
        labels: &mut [i32],
        colour: &mut [f32],
    ) {
        let n = self.len;
        for (k, m) in self.mu.iter().enumerate() {
            let o = k * self.plane + base;
            let plane = &self.planar[o..o + n];
            if k == 0 {
                for (cv, v) in colour.iter_mut().zip(plane) {
                    let e = v - m;
                    *cv = e * e;
                }
            } else {
                for (cv, v) in colour.iter_mut().zip(plane) {
                    let e = v - m;
                    *cv += e * e;
                }
            }
        }
        for (((dd, ll), cv), sp) in dist
            .iter_mut()
            .zip(labels.iter_mut())
            .zip(colour.iter())
            .zip(self.spatial_x)
        {
            let total = (dy2 + sp) + cv * self.scale;
            let better = total < *dd;
            *dd = if better { total } else { *dd };
            *ll = if better { self.label } else { *ll };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_clipped_and_widened_to_whole_groups_inside_the_grid() {
        // Interior: 2r + 1 = 7 cells widened to 8 from the window's start.
        let win = SearchWindow::of(10.0, 10.0, 3, 20, 30);
        assert_eq!(
            (win.y0, win.y1, win.x0, win.len, win.lo, win.hi),
            (7, 13, 7, 8, 0, 7)
        );
        // At the right border the widening goes to the left.
        let win = SearchWindow::of(10.0, 29.0, 3, 20, 30);
        assert_eq!((win.x0, win.len, win.lo, win.hi), (22, 8, 4, 8));
        // A grid narrower than a group: exactly the window.
        let win = SearchWindow::of(0.4, 2.0, 3, 5, 5);
        assert_eq!(
            (win.y0, win.y1, win.x0, win.len, win.lo, win.hi),
            (0, 3, 0, 5, 0, 5)
        );
    }

    struct Case {
        h: usize,
        w: usize,
        c: usize,
        planar: Vec<f32>,
        mask: Option<Vec<bool>>,
        positions: Vec<(f64, f64)>,
        windows: Vec<SearchWindow>,
        means: Vec<f32>,
        colour_scale: Vec<f32>,
        slic_zero: bool,
    }

    fn case(h: usize, w: usize, c: usize, slic_zero: bool, masked: bool, seed: u64) -> Case {
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as u32
        };
        let planar: Vec<f32> = (0..c * h * w)
            .map(|_| (next() % 1000) as f32 / 300.0)
            .collect();
        let mask = masked.then(|| (0..h * w).map(|_| next() % 5 != 0).collect());
        let radius = 4;
        let mut positions = Vec::new();
        for gy in (2..h).step_by(5) {
            for gx in (1..w).step_by(5) {
                let jitter = |v: u32| (v % 100) as f64 / 100.0 - 0.5;
                positions.push((gy as f64 + jitter(next()), gx as f64 + jitter(next())));
            }
        }
        let windows = positions
            .iter()
            .map(|&(y, x)| SearchWindow::of(y, x, radius, h, w))
            .collect();
        let means = (0..positions.len() * c)
            .map(|_| (next() % 1000) as f32 / 300.0)
            .collect();
        let colour_scale = (0..positions.len())
            .map(|_| {
                if slic_zero {
                    0.5 + (next() % 100) as f32 / 50.0
                } else {
                    1.0
                }
            })
            .collect();
        Case {
            h,
            w,
            c,
            planar,
            mask,
            positions,
            windows,
            means,
            colour_scale,
            slic_zero,
        }
    }

    /// A label no assignment gives: rows a pass leaves alone keep it.
    const UNTOUCHED: i32 = 12345;

    /// The assignment of the rows `y % stride == phase` cell by cell, centre by centre,
    /// with the same operations (the other rows keep [`UNTOUCHED`]); then each centre's
    /// sums over its labelled cells of those rows in double precision.
    fn reference(
        cs: &Case,
        sy2: f64,
        sx2: f64,
        (stride, phase): (usize, usize),
    ) -> (Vec<i32>, SumsTable) {
        let (h, w, c) = (cs.h, cs.w, cs.c);
        let taken = |i: usize| (i / w) % stride == phase;
        let mut labels: Vec<i32> = (0..h * w)
            .map(|i| if taken(i) { -1 } else { UNTOUCHED })
            .collect();
        let mut dist = vec![f32::INFINITY; h * w];
        for (k, win) in cs.windows.iter().enumerate() {
            let (cy, cx) = cs.positions[k];
            for y in (win.y0..=win.y1).filter(|y| y % stride == phase) {
                let dy2 = ((y as f64 - cy).powi(2) * sy2) as f32;
                for j in win.lo..win.hi {
                    let i = y * w + win.x0 + j;
                    let dx = (win.x0 as f32 - cx as f32) + j as f32;
                    let sp = dx * dx * sx2 as f32;
                    let at = |f: usize| cs.planar[(y * c + f) * w + win.x0 + j];
                    let e = at(0) - cs.means[k * c];
                    let mut colour = e * e;
                    for f in 1..c {
                        let e = at(f) - cs.means[k * c + f];
                        colour += e * e;
                    }
                    let colour = if cs.slic_zero {
                        colour * cs.colour_scale[k]
                    } else {
                        colour
                    };
                    let total = (dy2 + sp) + colour;
                    if total < dist[i] {
                        dist[i] = total;
                        labels[i] = k as i32;
                    }
                }
            }
        }
        if let Some(m) = &cs.mask {
            for (i, (l, &keep)) in labels.iter_mut().zip(m).enumerate() {
                if !keep && taken(i) {
                    *l = -1;
                }
            }
        }
        let mut sums = SumsTable::zeros(cs.windows.len(), c);
        for (i, &l) in labels.iter().enumerate() {
            if l < 0 || !taken(i) {
                continue;
            }
            let s = &mut sums.row(l as usize);
            *s.count += 1;
            *s.sum_y += (i / w) as u64;
            *s.sum_x += (i % w) as u64;
            let mut d = 0.0f32;
            for f in 0..c {
                let v = cs.planar[((i / w) * c + f) * w + i % w];
                s.sum_f[f] += v as f64;
                let e = v - cs.means[l as usize * c + f];
                d += e * e;
            }
            if cs.slic_zero {
                *s.max_colour = s.max_colour.max(d as f64);
            }
        }
        (labels, sums)
    }

    #[test]
    fn band_passes_assign_like_the_plain_loops_and_sum_each_centres_cells() {
        // Every row, and subsampled rows (every 2nd or 3rd, any phase).
        let rows = [(1, 0), (3, 0), (3, 2), (2, 1)];
        for (h, w) in [(37, 61), (9, 5), (40, 24)] {
            for c in 1..=6 {
                for slic_zero in [false, true] {
                    for (masked, &(stride, phase)) in [false, true]
                        .into_iter()
                        .flat_map(|m| rows.iter().map(move |r| (m, r)))
                    {
                        let cs = case(h, w, c, slic_zero, masked, (h * 131 + w * 7 + c) as u64);
                        let (sy2, sx2) = (0.04, 0.09);
                        let (expected_labels, expected_sums) =
                            reference(&cs, sy2, sx2, (stride, phase));
                        let (spatial, spatial_at) = spatial_terms(&cs.windows, &cs.positions, sx2);
                        let step = Iteration {
                            planar: &cs.planar,
                            w,
                            c,
                            mask: cs.mask.as_deref(),
                            positions: &cs.positions,
                            windows: &cs.windows,
                            spatial: &spatial,
                            spatial_at: &spatial_at,
                            means: &cs.means,
                            colour_scale: &cs.colour_scale,
                            sy2,
                            slic_zero,
                            stride,
                            phase,
                            sums: true,
                        };
                        // Bands of 7 rows (any partition gives the same labels).
                        let bands = |step: &Iteration<'_>| {
                            let mut dist = vec![0.0f32; STRIP * w];
                            let mut labels = vec![UNTOUCHED; h * w];
                            let mut sums = SumsTable::zeros(cs.windows.len(), c);
                            let touching = touching_by_band(step, 7, h);
                            for (b, l) in labels.chunks_mut(7 * w).enumerate() {
                                let band = BandPass {
                                    step,
                                    ys: b * 7,
                                    dist: &mut dist,
                                    labels: l,
                                    touching: &touching[b],
                                };
                                let got = assign_and_sum_band(band);
                                for (j, &k) in got.centres.iter().enumerate() {
                                    sums.add_row(k, &got.sums, j);
                                }
                            }
                            (labels, sums)
                        };
                        let (labels, sums) = bands(&step);
                        let what = format!(
                            "{h}x{w}, c = {c}, slic_zero {slic_zero}, masked {masked}, \
                             rows {phase} mod {stride}"
                        );
                        assert_eq!(labels, expected_labels, "{what}");
                        // Without the sums: the same labels, and no cells counted.
                        let (unsummed, none) = bands(&Iteration {
                            sums: false,
                            ..step
                        });
                        assert_eq!(unsummed, expected_labels, "{what}");
                        assert_eq!(none, SumsTable::zeros(cs.windows.len(), c), "{what}");
                        let (s, e) = (&sums, &expected_sums);
                        for k in 0..cs.windows.len() {
                            assert_eq!(
                                (s.count[k], s.sum_y[k], s.sum_x[k]),
                                (e.count[k], e.sum_y[k], e.sum_x[k]),
                                "{what}"
                            );
                            for (a, b) in s.features(k).iter().zip(e.features(k)) {
                                assert!(
                                    (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                                    "{what}: {a} vs {b}"
                                );
                            }
                            assert!(
                                (s.max_colour[k] - e.max_colour[k]).abs()
                                    <= 1e-5 * e.max_colour[k].max(1.0)
                            );
                        }
                    }
                }
            }
        }
    }
}
