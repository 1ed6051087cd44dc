//! Multi-channel SLIC (simple linear iterative clustering) over an `(H, W, C)` grid.
//!
//! The algorithm of Achanta et al. (2012), with scikit-image's meaning of `compactness`
//! so that values carry over (the features are first rescaled jointly to `[0, 1]` over
//! the unmasked cells, as scikit-image does):
//!
//! 1. **Seeds** on a regular grid of step `S = sqrt(N / K)` (`N` unmasked cells, `K` =
//!    `n_segments`); each seed moves to the lowest-gradient unmasked cell of its 3 x 3
//!    neighbourhood (gradient `|f(x+1) - f(x-1)|^2 + |f(y+1) - f(y-1)|^2`).
//! 2. **Assignment**: every cell within the original `2S x 2S` window around a centre
//!    (±S) takes the centre with the smallest distance
//!    `D = sum_c w_c (f_c - mu_c)^2 / m^2 + ((dy sy)^2 + (dx sx)^2) / S^2`
//!    (`m` = `compactness`, `w` optional per-feature weights, `sy, sx` the spacing). With
//!    SLICO (`slic_zero`) the colour term of each centre is divided by the largest colour
//!    distance it saw in the previous iteration instead of `m^2`. Ties go to the centre
//!    created first.
//! 3. **Update**: each centre moves to the mean position and features of its cells (a
//!    centre without cells stays). Stop after `max_num_iter` iterations or when no centre
//!    moved more than `tol` cells.
//! 4. **Connectivity** ([`super::connectivity::enforce_connectivity`]):
//!    every label becomes one 4-connected piece, pieces under `min_size_factor * N / K`
//!    cells join a neighbour, pieces stop growing at `max_size_factor * N / K`.
//!
//! Masked cells (`mask[i] == false`) take part in nothing and get the label `-1`.
//! Features are stored planar internally so that the inner loop over a window row
//! vectorises. Assignment and update run over fixed bands of rows (in parallel with the
//! `rayon` feature), so the result is deterministic and the same for any thread count.

use super::SupercellError;
use super::connectivity::enforce_connectivity;
use pulp::{Arch, Simd, WithSimd};

/// Settings of [`slic`] (scikit-image's names).
#[derive(Debug, Clone, PartialEq)]
pub struct SlicParams {
    /// Approximate number of supercells `K`.
    pub n_segments: usize,
    /// Balance of feature similarity and space: larger is more compact (`m`).
    pub compactness: f64,
    /// Most k-means iterations (at least one assignment always runs).
    pub max_num_iter: usize,
    /// Cell spacing along `(y, x)`.
    pub spacing: [f64; 2],
    /// Optional weight of each feature in the distance.
    pub feature_weights: Option<Vec<f64>>,
    /// SLICO: adapt the compactness of each supercell to its own colour spread.
    pub slic_zero: bool,
    /// Make every label one connected piece of bounded size.
    pub enforce_connectivity: bool,
    /// Pieces smaller than this times `N / K` join a neighbour.
    pub min_size_factor: f64,
    /// Pieces stop growing at this times `N / K`.
    pub max_size_factor: f64,
    /// Stop early when no centre moves more than this many cells (0: never).
    pub tol: f64,
    /// Gaussian smoothing widths `[sigma_y, sigma_x]` in cells, applied to the rescaled
    /// features before segmenting ([`smoothing`](super::smoothing); 0: none).
    pub sigma: [f64; 2],
    /// Take the three rescaled channels as sRGB and segment in CIELAB
    /// ([`colour`](super::colour)); `compactness` is then in Lab units, as in
    /// scikit-image.
    pub convert2lab: bool,
}

impl Default for SlicParams {
    fn default() -> Self {
        Self {
            n_segments: 100,
            compactness: 10.0,
            max_num_iter: 10,
            spacing: [1.0, 1.0],
            feature_weights: None,
            slic_zero: false,
            enforce_connectivity: true,
            min_size_factor: 0.5,
            max_size_factor: 3.0,
            tol: 0.0,
            sigma: [0.0, 0.0],
            convert2lab: false,
        }
    }
}

/// A label raster.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segmentation {
    /// Height in cells.
    pub height: usize,
    /// Width in cells.
    pub width: usize,
    /// Label of every cell, `(H, W)` row-major: `0..n_labels`, or `-1` for masked cells.
    pub labels: Vec<i32>,
    /// Number of labels.
    pub n_labels: usize,
    /// k-means iterations run.
    pub iterations: usize,
}

/// One window row of the assignment step: distances of cells `x0..x0+len` of a row to
/// one centre, kept where smaller than the best so far (branch-free, so it vectorises).
/// Only the lanes `lo..hi` are in the window: the row is widened to whole vectors of 8
/// cells, and the extra lanes are computed but never kept.
struct RowJob<'a> {
    planar: &'a [f32],
    plane: usize,
    base: usize,
    len: usize,
    x0: usize,
    lo: usize,
    hi: usize,
    dy2: f32,
    cx: f32,
    sx2: f32,
    mu: &'a [f32],
    colour_scale: f32,
    label: i32,
}

impl RowJob<'_> {
    /// The row in whole vectors of `S::F32_LANES` cells, then the cells left over one by
    /// one, with the same operations in the same order (so the same bits) in both.
    #[inline(always)]
    fn assign<S: Simd, const C: usize>(&self, simd: S, dist: &mut [f32], labels: &mut [i32]) {
        let n = self.len;
        let (dist, labels) = (&mut dist[..n], &mut labels[..n]);
        let mut planes: [&[f32]; C] = [&[]; C];
        let mut mu = [0.0f32; C];
        for k in 0..C {
            let o = k * self.plane + self.base;
            planes[k] = &self.planar[o..o + n];
            mu[k] = self.mu[k];
        }
        let start = self.x0 as f32 - self.cx;
        let (label, dy2, sx2, scale) = (self.label, self.dy2, self.sx2, self.colour_scale);
        let (lo, hi) = (self.lo as f32, self.hi as f32);

        let lanes = S::F32_LANES;
        let full = n - n % lanes;
        let mut iota_lanes = [0.0f32; 16];
        for (i, v) in iota_lanes.iter_mut().enumerate() {
            *v = i as f32;
        }
        let iota = S::as_simd_f32s(&iota_lanes[..lanes]).0[0];
        let mut plane_v: [&[S::f32s]; C] = [&[]; C];
        for k in 0..C {
            plane_v[k] = S::as_simd_f32s(&planes[k][..full]).0;
        }
        let (dist_v, dist_rest) = S::as_mut_simd_f32s(dist);
        let (lab_v, lab_rest) = S::as_mut_simd_i32s(labels);
        let mut mu_v = [simd.splat_f32s(0.0); C];
        for k in 0..C {
            mu_v[k] = simd.splat_f32s(mu[k]);
        }
        let (lo_v, hi_v) = (simd.splat_f32s(lo), simd.splat_f32s(hi));
        let (zero_v, unlabelled_v) = (simd.splat_f32s(0.0), simd.splat_i32s(-1));
        let (start_v, dy2_v, sx2_v, scale_v, label_v) = (
            simd.splat_f32s(start),
            simd.splat_f32s(dy2),
            simd.splat_f32s(sx2),
            simd.splat_f32s(scale),
            simd.splat_i32s(label),
        );
        for (v, (dd, ll)) in dist_v.iter_mut().zip(lab_v.iter_mut()).enumerate() {
            // Lane indices as exact small integers in f32.
            let j = simd.add_f32s(simd.splat_f32s((v * lanes) as f32), iota);
            let dx = simd.add_f32s(start_v, j);
            let e = simd.sub_f32s(plane_v[0][v], mu_v[0]);
            let mut colour = simd.mul_f32s(e, e);
            for k in 1..C {
                let e = simd.sub_f32s(plane_v[k][v], mu_v[k]);
                colour = simd.add_f32s(colour, simd.mul_f32s(e, e));
            }
            let spatial = simd.add_f32s(dy2_v, simd.mul_f32s(simd.mul_f32s(dx, dx), sx2_v));
            let total = simd.add_f32s(spatial, simd.mul_f32s(colour, scale_v));
            let inside = simd.and_m32s(
                simd.greater_than_or_equal_f32s(j, lo_v),
                simd.less_than_f32s(j, hi_v),
            );
            // The old values pass through a `max` that changes nothing (distances are
            // >= 0, labels >= -1) but hides that they were just loaded from where the
            // result goes: a blend of a value with its own location's old content
            // becomes a masked store otherwise, which is very slow on some CPUs (AMD
            // Zen 1).
            let d = simd.max_f32s(*dd, zero_v);
            let l = simd.max_i32s(*ll, unlabelled_v);
            let better = simd.and_m32s(inside, simd.less_than_f32s(total, d));
            *dd = simd.select_f32s(better, total, d);
            *ll = simd.select_i32s(better, label_v, l);
        }
        for (t, (dd, ll)) in dist_rest.iter_mut().zip(lab_rest.iter_mut()).enumerate() {
            let jj = full + t;
            let j = jj as f32;
            let dx = start + j;
            let e = planes[0][jj] - mu[0];
            let mut colour = e * e;
            for k in 1..C {
                let e = planes[k][jj] - mu[k];
                colour += e * e;
            }
            let total = dy2 + dx * dx * sx2 + colour * scale;
            if j >= lo && j < hi && total < *dd {
                *dd = total;
                *ll = label;
            }
        }
    }

    #[inline(always)]
    fn assign_any(&self, dist: &mut [f32], labels: &mut [i32], colour: &mut [f32]) {
        let colour = &mut colour[..self.len];
        colour.iter_mut().for_each(|v| *v = 0.0);
        for (k, m) in self.mu.iter().enumerate() {
            let o = k * self.plane + self.base;
            for (cv, v) in colour.iter_mut().zip(&self.planar[o..o + self.len]) {
                let e = v - m;
                *cv += e * e;
            }
        }
        for (j, ((dd, ll), cv)) in dist
            .iter_mut()
            .zip(labels.iter_mut())
            .zip(colour.iter())
            .enumerate()
        {
            let dx = (self.x0 + j) as f32 - self.cx;
            let total = self.dy2 + dx * dx * self.sx2 + cv * self.colour_scale;
            let better = total < *dd;
            *dd = if better { total } else { *dd };
            *ll = if better { self.label } else { *ll };
        }
    }
}

/// The inputs of one assignment step, shared by every band.
struct AssignStep<'a> {
    centres: &'a [Centre],
    radius: i64,
    h: usize,
    w: usize,
    c: usize,
    slic_zero: bool,
    max_colour: &'a [f64],
    planar: &'a [f32],
    /// Every centre's features in single precision, `(K, C)`.
    means: &'a [f32],
    sy2: f64,
    sx2: f64,
}

impl AssignStep<'_> {
    /// Assigns the cells of band `b` to the nearest centre whose window reaches them:
    /// every such centre in centre order, so the result does not depend on scheduling.
    #[inline(always)]
    fn band<S: Simd>(&self, simd: S, b: usize, dist_band: &mut [f32], lab_band: &mut [i32]) {
        let (h, w, radius) = (self.h, self.w, self.radius);
        let mut colour = vec![0.0f32; w];
        let (ys, ye) = (b * BAND, ((b + 1) * BAND).min(h));
        for (k, ctr) in self.centres.iter().enumerate() {
            let (cy, cx) = (ctr.y.round() as i64, ctr.x.round() as i64);
            let y0 = ((cy - radius).max(0) as usize).max(ys);
            let y1 = (((cy + radius).min(h as i64 - 1)) as usize).min(ye - 1);
            if y0 > y1 || cy + radius < ys as i64 {
                continue;
            }
            let (x0, x1) = (
                (cx - radius).max(0) as usize,
                ((cx + radius).min(w as i64 - 1)) as usize,
            );
            let colour_scale = if self.slic_zero {
                (1.0 / self.max_colour[k]) as f32
            } else {
                1.0
            };
            // The window's columns widened to whole vectors of 8 cells (within the row;
            // not for the general-C path, which visits exactly the window).
            let n = x1 - x0 + 1;
            let n8 = n.next_multiple_of(8);
            let (wx0, len, lo) = if self.c > 4 || n8 > w {
                (x0, n, 0)
            } else if x0 + n8 <= w {
                (x0, n8, 0)
            } else {
                (w - n8, n8, x0 - (w - n8))
            };
            for y in y0..=y1 {
                let row = RowJob {
                    planar: self.planar,
                    plane: h * w,
                    base: y * w + wx0,
                    len,
                    x0: wx0,
                    lo,
                    hi: lo + n,
                    dy2: ((y as f64 - ctr.y).powi(2) * self.sy2) as f32,
                    cx: ctr.x as f32,
                    sx2: self.sx2 as f32,
                    mu: &self.means[k * self.c..(k + 1) * self.c],
                    colour_scale,
                    label: k as i32,
                };
                let local = (y - ys) * w + wx0;
                let (dist_row, label_row) = (
                    &mut dist_band[local..local + len],
                    &mut lab_band[local..local + len],
                );
                match self.c {
                    1 => row.assign::<S, 1>(simd, dist_row, label_row),
                    2 => row.assign::<S, 2>(simd, dist_row, label_row),
                    3 => row.assign::<S, 3>(simd, dist_row, label_row),
                    4 => row.assign::<S, 4>(simd, dist_row, label_row),
                    _ => row.assign_any(dist_row, label_row, &mut colour),
                }
            }
        }
    }
}

/// One band of the assignment, compiled for the best instruction set the CPU has (AVX2
/// where present, chosen at run time by `pulp`): the distance loops are plain scalar
/// code that the compiler vectorises, four lanes wide with AVX2. Same operations, same
/// bits, on any CPU.
struct Band<'a, 'b>(&'a AssignStep<'a>, usize, &'b mut [f32], &'b mut [i32]);

impl WithSimd for Band<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Band(step, b, dist, labels) = self;
        step.band(simd, b, dist, labels);
    }
}

/// Rows per band of the assignment and update steps (fixed, so that sums are added in
/// the same order whatever the number of threads).
const BAND: usize = 32;

/// Per-band partial sums of the update step.
struct BandSums {
    count: Vec<usize>,
    /// Sums of row and column indices: whole numbers, kept as such.
    sum_y: Vec<u64>,
    sum_x: Vec<u64>,
    sum_f: Vec<f64>,
    max_colour: Vec<f64>,
}

impl BandSums {
    fn new(k: usize, c: usize) -> Self {
        Self {
            count: vec![0; k],
            sum_y: vec![0; k],
            sum_x: vec![0; k],
            sum_f: vec![0.0; k * c],
            max_colour: vec![0.0; k],
        }
    }

    fn add(&mut self, o: &BandSums) {
        fn sum<T: Copy + std::ops::AddAssign>(a: &mut [T], b: &[T]) {
            a.iter_mut().zip(b).for_each(|(a, b)| *a += *b);
        }
        sum(&mut self.count, &o.count);
        sum(&mut self.sum_y, &o.sum_y);
        sum(&mut self.sum_x, &o.sum_x);
        sum(&mut self.sum_f, &o.sum_f);
        self.max_colour
            .iter_mut()
            .zip(&o.max_colour)
            .for_each(|(a, b)| *a = a.max(*b));
    }
}

/// Adds the features of the cells `cells` (one run of a label along a row) to `sums`,
/// cell by cell in order, the `C` features side by side so that their additions overlap.
#[inline]
fn add_run<const C: usize>(
    planar: &[f32],
    plane: usize,
    cells: std::ops::Range<usize>,
    sums: &mut [f64],
) {
    let mut acc = [0.0f64; C];
    let mut rows: [&[f32]; C] = [&[]; C];
    for k in 0..C {
        acc[k] = sums[k];
        rows[k] = &planar[k * plane + cells.start..k * plane + cells.end];
    }
    #[allow(clippy::needless_range_loop)] // the C rows side by side, cell by cell
    for i in 0..cells.len() {
        for k in 0..C {
            acc[k] += rows[k][i] as f64;
        }
    }
    sums[..C].copy_from_slice(&acc);
}

/// Adds the features of the run of `row[start]`'s label that starts at `start` to `sums`,
/// cell by cell in order (the additions of [`add_run`]), finding its end on the way;
/// returns the end. `base` is the row's first cell in a plane.
#[inline]
fn sum_run<const C: usize>(
    row: &[i32],
    planar: &[f32],
    plane: usize,
    base: usize,
    start: usize,
    sums: &mut [f64],
) -> usize {
    let label = row[start];
    let mut acc = [0.0f64; C];
    let mut rows: [&[f32]; C] = [&[]; C];
    for k in 0..C {
        acc[k] = sums[k];
        rows[k] = &planar[k * plane + base..k * plane + base + row.len()];
    }
    let mut x = start;
    loop {
        for k in 0..C {
            acc[k] += rows[k][x] as f64;
        }
        x += 1;
        if x == row.len() || row[x] != label {
            break;
        }
    }
    sums[..C].copy_from_slice(&acc);
    x
}

struct Centre {
    y: f64,
    x: f64,
    f: Vec<f64>,
}

fn check(
    features: &[f64],
    h: usize,
    w: usize,
    c: usize,
    mask: Option<&[bool]>,
    p: &SlicParams,
) -> Result<usize, SupercellError> {
    if h == 0 || w == 0 || c == 0 {
        return Err(SupercellError::InvalidArgument {
            argument: "image",
            expected: "an (H, W, C) grid with H, W, C >= 1".into(),
            got: format!("({h}, {w}, {c})"),
        });
    }
    if features.len() != h * w * c {
        return Err(SupercellError::LengthMismatch {
            argument: "image",
            expected: h * w * c,
            got: features.len(),
        });
    }
    // Whole chunks first (a loop without an early exit vectorises), then the position.
    let all_finite = features
        .chunks(4096)
        .all(|chunk| chunk.iter().fold(true, |ok, v| ok & v.is_finite()));
    if let Some(i) = (!all_finite)
        .then(|| features.iter().position(|v| !v.is_finite()))
        .flatten()
    {
        return Err(SupercellError::NonFinite {
            argument: "image",
            index: i,
        });
    }
    let widest = (super::smoothing::MAX_RADIUS as f64 - 0.5) / super::smoothing::TRUNCATE;
    if let Some(s) = p
        .sigma
        .iter()
        .find(|s| !(s.is_finite() && **s >= 0.0 && **s < widest))
    {
        return Err(SupercellError::InvalidArgument {
            argument: "sigma",
            expected: format!("finite smoothing widths >= 0 and below {widest} cells"),
            got: format!("{s}"),
        });
    }
    if p.convert2lab && c != 3 {
        return Err(SupercellError::InvalidArgument {
            argument: "convert2lab",
            expected: "an image of 3 channels (sRGB)".into(),
            got: format!("{c} channels"),
        });
    }
    let n = match mask {
        Some(m) if m.len() != h * w => {
            return Err(SupercellError::LengthMismatch {
                argument: "mask",
                expected: h * w,
                got: m.len(),
            });
        }
        Some(m) => m.iter().filter(|&&v| v).count(),
        None => h * w,
    };
    if p.n_segments == 0 || p.n_segments > n.max(1) {
        return Err(SupercellError::InvalidArgument {
            argument: "n_segments",
            expected: format!("1 <= n_segments <= the number of unmasked cells ({n})"),
            got: format!("{}", p.n_segments),
        });
    }
    if !(p.compactness.is_finite() && p.compactness > 0.0) {
        return Err(SupercellError::InvalidArgument {
            argument: "compactness",
            expected: "a finite number > 0".into(),
            got: format!("{}", p.compactness),
        });
    }
    if !p.spacing.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(SupercellError::InvalidArgument {
            argument: "spacing",
            expected: "finite positive (y, x) spacing".into(),
            got: format!("{:?}", p.spacing),
        });
    }
    if let Some(wts) = &p.feature_weights
        && (wts.len() != c || !wts.iter().all(|v| v.is_finite() && *v >= 0.0))
    {
        return Err(SupercellError::InvalidArgument {
            argument: "feature_weights",
            expected: format!("{c} finite non-negative weights"),
            got: format!("{wts:?}"),
        });
    }
    if !(p.min_size_factor.is_finite()
        && p.max_size_factor.is_finite()
        && p.min_size_factor >= 0.0
        && p.max_size_factor > p.min_size_factor)
    {
        return Err(SupercellError::InvalidArgument {
            argument: "min_size_factor/max_size_factor",
            expected: "0 <= min_size_factor < max_size_factor".into(),
            got: format!("{} / {}", p.min_size_factor, p.max_size_factor),
        });
    }
    if n == 0 {
        return Err(SupercellError::InvalidArgument {
            argument: "mask",
            expected: "at least one unmasked cell".into(),
            got: "none".into(),
        });
    }
    Ok(n)
}

/// Segments an `(H, W, C)` row-major feature grid into supercells (see the
/// [module docs](self)).
///
/// # Errors
/// Empty or mismatched sizes, NaN or infinite features, `n_segments` outside
/// `1..=` the number of unmasked cells, `compactness <= 0`, bad spacing or weights.
///
/// # Example
/// ```
/// use sogm_core::supercell::{slic, SlicParams};
/// // Two halves of different value: two supercells along the boundary.
/// let (h, w) = (20, 40);
/// let img: Vec<f64> = (0..h * w).map(|i| if i % w < 20 { 0.0 } else { 1.0 }).collect();
/// let seg = slic(&img, h, w, 1, None, &SlicParams { n_segments: 2, compactness: 0.1, ..Default::default() })?;
/// assert_eq!(seg.n_labels, 2);
/// assert!(seg.labels[..20].iter().all(|&l| l == seg.labels[0]));
/// assert_ne!(seg.labels[0], seg.labels[39]);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
pub fn slic(
    features: &[f64],
    h: usize,
    w: usize,
    c: usize,
    mask: Option<&[bool]>,
    p: &SlicParams,
) -> Result<Segmentation, SupercellError> {
    let n_cells = check(features, h, w, c, mask, p)?;
    let unmasked = |i: usize| mask.is_none_or(|m| m[i]);
    let weights: Vec<f64> = p.feature_weights.clone().unwrap_or_else(|| vec![1.0; c]);
    // scikit-image's meaning of `compactness`: features are first rescaled jointly to
    // [0, 1] over the unmasked cells, so that the value does not depend on their scale.
    // The features are finite, so minima and maxima taken in any order are the same.
    let (lo, hi) = match mask {
        None => {
            let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
            let mut quads = features.chunks_exact(4);
            for q in &mut quads {
                for lane in 0..4 {
                    lo[lane] = if q[lane] < lo[lane] {
                        q[lane]
                    } else {
                        lo[lane]
                    };
                    hi[lane] = if q[lane] > hi[lane] {
                        q[lane]
                    } else {
                        hi[lane]
                    };
                }
            }
            let rest = quads.remainder().iter();
            let lo = lo
                .into_iter()
                .chain(rest.clone().copied())
                .fold(f64::INFINITY, f64::min);
            let hi = hi
                .into_iter()
                .chain(rest.copied())
                .fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        }
        Some(_) => {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for i in (0..h * w).filter(|&i| unmasked(i)) {
                for v in &features[i * c..(i + 1) * c] {
                    lo = lo.min(*v);
                    hi = hi.max(*v);
                }
            }
            (lo, hi)
        }
    };
    let range = if hi > lo { hi - lo } else { 1.0 };
    // scikit-image's order: rescale, then colour conversion, then smoothing; the result
    // is segmented as it is.
    let smooth = p.sigma.iter().any(|&s| s > 0.0);
    let prepared = if p.convert2lab || smooth {
        let mut v: Vec<f64> = features.iter().map(|x| (x - lo) / range).collect();
        if p.convert2lab {
            super::colour::rgb_image_to_lab(&mut v);
        }
        super::smoothing::gaussian_filter(&mut v, h, w, c, p.sigma)?;
        Some(v)
    } else {
        None
    };
    let (features, lo, range) = match &prepared {
        Some(v) => (v.as_slice(), 0.0, 1.0),
        None => (features, lo, range),
    };
    // Planar features, pre-scaled by sqrt(w_c) / m so that the colour term is a plain sum.
    let inv_m = 1.0 / p.compactness;
    // Single precision: the assignment step streams these planes once per window visit,
    // and half the bytes is twice the lanes; sums and centres stay in double precision.
    let mut planar = vec![0.0f32; c * h * w];
    let root_weights: Vec<f64> = weights.iter().map(|v| v.sqrt()).collect();
    let to_planar = |(k, plane): (usize, &mut [f32])| {
        let wk = root_weights[k];
        for (p, cell) in plane.iter_mut().zip(features.chunks_exact(c)) {
            *p = ((cell[k] - lo) / range * wk * inv_m) as f32;
        }
    };
    // One plane per task: each value as before, bit for bit.
    #[cfg(feature = "rayon")]
    {
        use rayon::prelude::*;
        planar
            .par_chunks_exact_mut(h * w)
            .enumerate()
            .for_each(to_planar);
    }
    #[cfg(not(feature = "rayon"))]
    planar
        .chunks_exact_mut(h * w)
        .enumerate()
        .for_each(to_planar);
    let step = (n_cells as f64 / p.n_segments as f64).sqrt();
    let (sy2, sx2) = (
        p.spacing[0] * p.spacing[0] / (step * step),
        p.spacing[1] * p.spacing[1] / (step * step),
    );

    // 1. Seeds.
    let ny = ((h as f64 / step).round() as usize).max(1);
    let nx = ((w as f64 / step).round() as usize).max(1);
    let gradient = |y: usize, x: usize| -> f64 {
        let at = |yy: usize, xx: usize, k: usize| planar[k * h * w + yy * w + xx] as f64;
        let (y0, y1) = (y.saturating_sub(1), (y + 1).min(h - 1));
        let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
        (0..c)
            .map(|k| (at(y, x1, k) - at(y, x0, k)).powi(2) + (at(y1, x, k) - at(y0, x, k)).powi(2))
            .sum()
    };
    let mut centres: Vec<Centre> = Vec::with_capacity(ny * nx);
    for gy in 0..ny {
        for gx in 0..nx {
            let cy = (((gy as f64 + 0.5) * h as f64 / ny as f64) as usize).min(h - 1);
            let cx = (((gx as f64 + 0.5) * w as f64 / nx as f64) as usize).min(w - 1);
            let mut best: Option<(f64, usize, usize)> = None;
            for y in cy.saturating_sub(1)..=(cy + 1).min(h - 1) {
                for x in cx.saturating_sub(1)..=(cx + 1).min(w - 1) {
                    if !unmasked(y * w + x) {
                        continue;
                    }
                    let g = gradient(y, x);
                    if best.is_none_or(|b| g < b.0) {
                        best = Some((g, y, x));
                    }
                }
            }
            if let Some((_, y, x)) = best {
                let i = y * w + x;
                centres.push(Centre {
                    y: y as f64,
                    x: x as f64,
                    f: (0..c).map(|k| planar[k * h * w + i] as f64).collect(),
                });
            }
        }
    }
    if centres.is_empty() {
        // A sparse mask missed every seed: seed at the first unmasked cell.
        let i = (0..h * w).find(|&i| unmasked(i)).unwrap_or(0);
        centres.push(Centre {
            y: (i / w) as f64,
            x: (i % w) as f64,
            f: (0..c).map(|k| planar[k * h * w + i] as f64).collect(),
        });
    }

    // 2.-3. k-means restricted to windows.
    let k_n = centres.len();
    let radius = step.ceil() as i64;
    // i32 labels beside f32 distances: same lane width, so the assignment vectorises.
    let mut cell_labels = vec![-1i32; h * w];
    let mut dist = vec![f32::INFINITY; h * w];
    let mut max_colour = vec![1.0f64; k_n];
    let mut iterations = 0;
    // At least one assignment, so that every cell gets the label of a centre.
    for _ in 0..p.max_num_iter.max(1) {
        iterations += 1;
        dist.iter_mut().for_each(|d| *d = f32::INFINITY);
        let means: Vec<f32> = centres
            .iter()
            .flat_map(|ctr| ctr.f.iter().map(|&v| v as f32))
            .collect();
        // Assignment, by bands of rows: each band takes every centre whose window
        // reaches it, in centre order, so the result is the same however the bands are
        // scheduled (in parallel with the `rayon` feature).
        let step = AssignStep {
            centres: &centres,
            radius,
            h,
            w,
            c,
            slic_zero: p.slic_zero,
            max_colour: &max_colour,
            planar: &planar,
            means: &means,
            sy2,
            sx2,
        };
        #[cfg(feature = "rayon")]
        {
            use rayon::prelude::*;
            dist.par_chunks_mut(BAND * w)
                .zip(cell_labels.par_chunks_mut(BAND * w))
                .enumerate()
                .for_each(|(b, (d, l))| Arch::new().dispatch(Band(&step, b, d, l)));
        }
        #[cfg(not(feature = "rayon"))]
        dist.chunks_mut(BAND * w)
            .zip(cell_labels.chunks_mut(BAND * w))
            .enumerate()
            .for_each(|(b, (d, l))| Arch::new().dispatch(Band(&step, b, d, l)));
        if let Some(m) = mask {
            for (l, &keep) in cell_labels.iter_mut().zip(m) {
                if !keep {
                    *l = -1;
                }
            }
        }
        // Update: partial sums per band, added in band order (thread-count independent).
        // Labels come in runs along a row: each run's sums are carried in registers and
        // written back once. The additions are the same, in the same order, as adding
        // cell by cell (positions and counts are whole numbers, exact in f64 either way).
        let band_sums = |b: usize| -> BandSums {
            let mut s = BandSums::new(k_n, c);
            for y in b * BAND..((b + 1) * BAND).min(h) {
                let row = &cell_labels[y * w..(y + 1) * w];
                if !p.slic_zero && c <= 4 {
                    // Runs found and summed in one pass (one loop exit per run).
                    let mut x = 0;
                    while x < w {
                        let l = row[x];
                        if l < 0 {
                            x += 1;
                            continue;
                        }
                        let l = l as usize;
                        let sums = &mut s.sum_f[l * c..(l + 1) * c];
                        let end = match c {
                            1 => sum_run::<1>(row, &planar, h * w, y * w, x, sums),
                            2 => sum_run::<2>(row, &planar, h * w, y * w, x, sums),
                            3 => sum_run::<3>(row, &planar, h * w, y * w, x, sums),
                            _ => sum_run::<4>(row, &planar, h * w, y * w, x, sums),
                        };
                        let n = end - x;
                        s.count[l] += n;
                        s.sum_y[l] += (n * y) as u64;
                        s.sum_x[l] += ((x + end - 1) * n / 2) as u64;
                        x = end;
                    }
                    continue;
                }
                for (l, columns) in super::runs::Runs::of(row) {
                    let (x, end) = (columns.start, columns.end);
                    if l >= 0 {
                        let l = l as usize;
                        let n = end - x;
                        s.count[l] += n;
                        s.sum_y[l] += (n * y) as u64;
                        s.sum_x[l] += ((x + end - 1) * n / 2) as u64;
                        let sums = &mut s.sum_f[l * c..(l + 1) * c];
                        let cells = y * w + x..y * w + end;
                        match c {
                            1 => add_run::<1>(&planar, h * w, cells, sums),
                            2 => add_run::<2>(&planar, h * w, cells, sums),
                            3 => add_run::<3>(&planar, h * w, cells, sums),
                            4 => add_run::<4>(&planar, h * w, cells, sums),
                            _ => {
                                for (kk, sum) in sums.iter_mut().enumerate() {
                                    let plane = &planar[kk * h * w..(kk + 1) * h * w];
                                    for &v in &plane[cells.clone()] {
                                        *sum += v as f64;
                                    }
                                }
                            }
                        }
                        if p.slic_zero {
                            let mut most = s.max_colour[l];
                            for i in y * w + x..y * w + end {
                                let mut col = 0.0;
                                for kk in 0..c {
                                    let v = planar[kk * h * w + i] as f64;
                                    col += (v - centres[l].f[kk]).powi(2);
                                }
                                most = most.max(col);
                            }
                            s.max_colour[l] = most;
                        }
                    }
                }
            }
            s
        };
        let n_bands = h.div_ceil(BAND);
        #[cfg(feature = "rayon")]
        let partial: Vec<BandSums> = {
            use rayon::prelude::*;
            (0..n_bands).into_par_iter().map(band_sums).collect()
        };
        #[cfg(not(feature = "rayon"))]
        let partial: Vec<BandSums> = (0..n_bands).map(band_sums).collect();
        let mut total = BandSums::new(k_n, c);
        for part in &partial {
            total.add(part);
        }
        let BandSums {
            count,
            sum_y,
            sum_x,
            sum_f,
            max_colour: new_max,
        } = total;
        let mut moved = 0.0f64;
        for (k, ctr) in centres.iter_mut().enumerate() {
            if count[k] == 0 {
                continue;
            }
            let n = count[k] as f64;
            let (ny_, nx_) = (sum_y[k] as f64 / n, sum_x[k] as f64 / n);
            moved = moved.max(((ny_ - ctr.y).powi(2) + (nx_ - ctr.x).powi(2)).sqrt());
            ctr.y = ny_;
            ctr.x = nx_;
            for kk in 0..c {
                ctr.f[kk] = sum_f[k * c + kk] / n;
            }
            if p.slic_zero && new_max[k] > 0.0 {
                max_colour[k] = new_max[k];
            }
        }
        if p.tol > 0.0 && moved < p.tol {
            break;
        }
    }
    let mut labels: Vec<i32> = cell_labels;
    // Cells of no window (possible only far from every centre) take the nearest centre.
    for (i, label) in labels.iter_mut().enumerate() {
        if *label < 0 && unmasked(i) {
            let (y, x) = ((i / w) as f64, (i % w) as f64);
            let mut best = (f64::INFINITY, 0usize);
            for (k, ctr) in centres.iter().enumerate() {
                let d = (y - ctr.y).powi(2) + (x - ctr.x).powi(2);
                if d < best.0 {
                    best = (d, k);
                }
            }
            *label = best.1 as i32;
        }
    }

    let n_labels = if p.enforce_connectivity {
        let segment = n_cells as f64 / p.n_segments as f64;
        let min_size = (p.min_size_factor * segment) as usize;
        let max_size = ((p.max_size_factor * segment) as usize).max(1);
        enforce_connectivity(&mut labels, h, w, min_size, max_size)
    } else {
        compact_labels(&mut labels)
    };
    Ok(Segmentation {
        height: h,
        width: w,
        labels,
        n_labels,
        iterations,
    })
}

/// Renumbers the non-negative labels to `0..L` in order of first appearance.
pub(crate) fn compact_labels(labels: &mut [i32]) -> usize {
    let max = labels.iter().copied().max().unwrap_or(-1);
    if max < 0 {
        return 0;
    }
    let mut map = vec![-1i32; max as usize + 1];
    let mut next = 0;
    for l in labels.iter_mut() {
        if *l < 0 {
            continue;
        }
        let m = &mut map[*l as usize];
        if *m < 0 {
            *m = next;
            next += 1;
        }
        *l = *m;
    }
    next as usize
}
