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
//!    With `subsample_stride = s > 1` (fast-slic's idea), every iteration but the last
//!    assigns and sums only the rows `y % s == i % s` (iteration `i`), so the centres
//!    move to the means of a rotating third (for `s = 3`) of their cells; the last
//!    iteration assigns every row. As in plain SLIC, the labels are those of the
//!    `max_num_iter`-th assignment, to the centres of `max_num_iter - 1` updates.
//! 4. **Connectivity** ([`super::connectivity::enforce_connectivity`]):
//!    every label becomes one 4-connected piece, pieces under `min_size_factor * N / K`
//!    cells join a neighbour, pieces stop growing at `max_size_factor * N / K`.
//!
//! Masked cells (`mask[i] == false`) take part in nothing and get the label `-1`.
//! Features are stored by row and feature internally (`(H, C, W)`: each feature of a
//! row contiguous, in single precision) so that the inner loop over a window row
//! vectorises. Without a mask (and without `convert2lab` or `sigma`) they are stored in
//! their own units relative to the first value, times `sqrt(w_c)`, in the one pass that
//! also checks them and finds their range `r`: the
//! rescaling to `[0, 1]` only divides every colour term by `r^2`, so every distance is
//! kept `(m r)^2` times scikit-image's instead (the spatial term multiplied by
//! `(m r)^2`; SLICO's colour terms divided by `(m r)^2`-scaled largest distances), which
//! leaves every comparison the same. Features whose range is far from 1 (outside
//! `1e-6..=1e6`) are rescaled first, so that squares stay well inside single precision.
//! Assignment and the update's sums run together over fixed bands of rows (in parallel
//! with the `rayon` feature), so the result is deterministic and the same for any
//! thread count.

use super::SupercellError;
use super::connectivity::enforce_connectivity;
use super::search_window::{
    BandPass, BandSums, Iteration, STRIP, SearchWindow, SumsTable, assign_and_sum_band,
    spatial_terms, touching_by_band,
};

/// Settings of [`slic`] (scikit-image's names).
///
/// # Example
/// ```
/// use sogm_core::supercell::{slic, SlicParams};
/// // scikit-image's defaults, except the number of supercells and the compactness
/// let p = SlicParams { n_segments: 16, compactness: 0.5, ..Default::default() };
/// assert!(p.enforce_connectivity && p.max_num_iter == 10 && p.subsample_stride == 1);
/// let img: Vec<f64> = (0..32 * 32).map(|i| ((i % 32) as f64 / 8.0).floor()).collect();
/// let seg = slic(&img, 32, 32, 1, None, &p)?;
/// assert!((10..=24).contains(&seg.n_labels));
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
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
    /// Subsampled iterations (fast-slic's idea): every iteration `i` but the last assigns
    /// and sums only the rows `y % subsample_stride == i % subsample_stride`; the last
    /// assigns every row to the final centres. 1 (the default): every row, plain SLIC.
    pub subsample_stride: usize,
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
            subsample_stride: 1,
            sigma: [0.0, 0.0],
            convert2lab: false,
        }
    }
}

/// A label raster.
///
/// # Example
/// ```
/// use sogm_core::supercell::{slic, SlicParams};
/// // a mask: the right half is never observed, so its cells get -1
/// let (h, w) = (8, 16);
/// let mask: Vec<bool> = (0..h * w).map(|i| i % w < 8).collect();
/// let seg = slic(&vec![0.5; h * w], h, w, 1, Some(&mask), &SlicParams { n_segments: 2, ..Default::default() })?;
/// assert_eq!((seg.height, seg.width, seg.labels.len()), (h, w, h * w));
/// assert!(seg.labels.iter().zip(&mask).all(|(&l, &m)| (l >= 0) == m));
/// assert!(seg.labels.iter().all(|&l| l < seg.n_labels as i32));
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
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

/// Rows per band of an iteration: bands are assigned and summed independently (in
/// parallel with the `rayon` feature), each taking every centre whose window reaches it
/// in centre order.
const BAND: usize = 32;

struct Centre {
    y: f64,
    x: f64,
    f: Vec<f64>,
}

/// The smallest and largest value and whether all are finite, in one pass over four
/// lanes (where all are finite, the minimum and maximum of any order).
fn range_and_finite(features: &[f64]) -> (f64, f64, bool) {
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    let mut finite = [true; 4];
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
            finite[lane] &= q[lane].is_finite();
        }
    }
    let rest = quads.remainder().iter();
    let lo = lo
        .into_iter()
        .chain(rest.clone().copied())
        .fold(f64::INFINITY, f64::min);
    let hi = hi
        .into_iter()
        .chain(rest.clone().copied())
        .fold(f64::NEG_INFINITY, f64::max);
    let finite = finite.iter().all(|&f| f) && rest.clone().all(|v| v.is_finite());
    (lo, hi, finite)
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
    if p.subsample_stride == 0 {
        return Err(SupercellError::InvalidArgument {
            argument: "subsample_stride",
            expected: "an integer >= 1".into(),
            got: "0".into(),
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

/// The error for features of which some are not finite (`finite` false), at the first
/// such value.
fn non_finite(features: &[f64], finite: bool) -> Result<(), SupercellError> {
    match (!finite).then(|| features.iter().position(|v| !v.is_finite())) {
        Some(Some(index)) => Err(SupercellError::NonFinite {
            argument: "image",
            index,
        }),
        _ => Ok(()),
    }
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
    Ok(SlicInput::new(features, h, w, c, mask, p)?.segment())
}

/// A grid made ready for [`slic`]: the features checked, rescaled jointly to `[0, 1]`,
/// colour-converted and smoothed where asked, and laid out as scaled single-precision
/// planes, with the parameters. [`SlicInput::segment`] runs the rest. The split lets a
/// caller read borrowed input (a numpy buffer under the GIL) only while it prepares.
///
/// # Example
/// ```
/// use sogm_core::supercell::{slic, SlicInput, SlicParams};
/// let (h, w) = (20, 40);
/// let img: Vec<f64> = (0..h * w).map(|i| if i % w < 20 { 0.0 } else { 1.0 }).collect();
/// let p = SlicParams { n_segments: 2, compactness: 0.1, ..Default::default() };
/// let prepared = SlicInput::new(&img, h, w, 1, None, &p)?;
/// assert_eq!(prepared.segment(), slic(&img, h, w, 1, None, &p)?);
/// # Ok::<(), sogm_core::supercell::SupercellError>(())
/// ```
#[derive(Debug, Clone)]
pub struct SlicInput {
    h: usize,
    w: usize,
    c: usize,
    n_cells: usize,
    mask: Option<Vec<bool>>,
    planar: Vec<f32>,
    /// scikit-image's distances times this: features are kept in their own units
    /// (times the square roots of the weights) instead of divided by `m range`, so the
    /// spatial term is multiplied by `(m range)^2` instead, and SLICO's colour term by
    /// it until a centre has its own largest colour distance.
    distance_scale: f64,
    params: SlicParams,
}

impl SlicInput {
    /// Checks and prepares an `(H, W, C)` row-major feature grid for [`slic`].
    ///
    /// # Errors
    /// As [`slic`].
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::{SlicInput, SlicParams};
    /// // the input is checked when it is prepared
    /// let p = SlicParams::default();
    /// assert!(SlicInput::new(&[0.0, f64::NAN], 1, 2, 1, None, &SlicParams { n_segments: 1, ..p.clone() }).is_err());
    /// assert!(SlicInput::new(&[0.0; 4], 2, 2, 1, None, &SlicParams { n_segments: 5, ..p }).is_err()); // more supercells than cells
    /// ```
    pub fn new(
        features: &[f64],
        h: usize,
        w: usize,
        c: usize,
        mask: Option<&[bool]>,
        p: &SlicParams,
    ) -> Result<Self, SupercellError> {
        let n_cells = check(features, h, w, c, mask, p)?;
        let unmasked = |i: usize| mask.is_none_or(|m| m[i]);
        let weights: Vec<f64> = p.feature_weights.clone().unwrap_or_else(|| vec![1.0; c]);
        let root_weights: Vec<f64> = weights.iter().map(|v| v.sqrt()).collect();
        // scikit-image's meaning of `compactness`: features are first rescaled jointly to
        // [0, 1] over the unmasked cells, so that the value does not depend on their scale.
        // The features are finite, so minima and maxima taken in any order are the same.
        let unmasked_range = |lo: f64, hi: f64| match mask {
            None => (lo, hi),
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
        let range_of = |(lo, hi): (f64, f64)| if hi > lo { hi - lo } else { 1.0 };
        // scikit-image's order: rescale, then colour conversion, then smoothing; the result
        // is segmented as it is.
        let smooth = p.sigma.iter().any(|&s| s > 0.0);
        // Rescaled to [0, 1] over the unmasked cells (as scikit-image does), in two passes.
        let rescaled = |features: &[f64], lo: f64, range: f64| {
            let scale: Vec<f64> = root_weights.iter().map(|r| r / range).collect();
            Planes::of(features, w, lo, &scale).values
        };
        let (planar, range) = if p.convert2lab || smooth || mask.is_some() {
            let (lo, hi, finite) = range_and_finite(features);
            non_finite(features, finite)?;
            let (lo, hi) = unmasked_range(lo, hi);
            let range = range_of((lo, hi));
            if !(p.convert2lab || smooth) {
                (rescaled(features, lo, range), 1.0)
            } else {
                let mut v: Vec<f64> = features.iter().map(|x| (x - lo) / range).collect();
                if p.convert2lab {
                    super::colour::rgb_image_to_lab(&mut v);
                }
                super::smoothing::gaussian_filter(&mut v, h, w, c, p.sigma)?;
                (Planes::of(&v, w, 0.0, &root_weights).values, 1.0)
            }
        } else {
            // Nothing masked, nothing to prepare: one pass, the planes relative to the
            // first value, and the checks and range on the way. Only the scale of the
            // features matters to the distances (a shift cancels in every difference),
            // and the range's part of it is taken by the spatial term instead (see
            // `distance_scale`). Every value lies within the range of the first one.
            let planes = Planes::of(features, w, features[0], &root_weights);
            non_finite(features, planes.finite)?;
            let range = range_of((planes.lo, planes.hi));
            if (1e-6..=1e6).contains(&range) {
                (planes.values, range)
            } else {
                // Far from unit scale: rescaled after all, so that squared differences
                // stay well inside single precision.
                (rescaled(features, planes.lo, range), 1.0)
            }
        };
        Ok(Self {
            h,
            w,
            c,
            n_cells,
            mask: mask.map(<[bool]>::to_vec),
            planar,
            distance_scale: (p.compactness * range).powi(2),
            params: p.clone(),
        })
    }

    /// Segments the prepared grid (see [`slic`]).
    ///
    /// # Example
    /// ```
    /// use sogm_core::supercell::{SlicInput, SlicParams};
    /// let img: Vec<f64> = (0..16 * 16).map(|i| if i % 16 < 8 { 0.0 } else { 1.0 }).collect();
    /// let prepared = SlicInput::new(&img, 16, 16, 1, None, &SlicParams { n_segments: 4, compactness: 0.1, ..Default::default() })?;
    /// // segmenting is deterministic: the same input gives the same labels every time
    /// assert_eq!(prepared.segment(), prepared.segment());
    /// # Ok::<(), sogm_core::supercell::SupercellError>(())
    /// ```
    pub fn segment(&self) -> Segmentation {
        let (h, w, n_cells, p) = (self.h, self.w, self.n_cells, &self.params);
        let mask = self.mask.as_deref();
        let unmasked = |i: usize| mask.is_none_or(|m| m[i]);
        let KMeans {
            centres,
            mut labels,
            iterations,
            ..
        } = self.k_means();
        // Cells of no window (possible only far from every centre) take the nearest centre.
        // Usually there are none: a minimum (which vectorises) says so before a search.
        let unlabelled = labels.iter().copied().min().is_some_and(|l| l < 0);
        if unlabelled {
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
        }

        let n_labels = if p.enforce_connectivity {
            let segment = n_cells as f64 / p.n_segments as f64;
            let min_size = (p.min_size_factor * segment) as usize;
            let max_size = ((p.max_size_factor * segment) as usize).max(1);
            enforce_connectivity(&mut labels, h, w, min_size, max_size)
        } else {
            compact_labels(&mut labels)
        };
        Segmentation {
            height: h,
            width: w,
            labels,
            n_labels,
            iterations,
        }
    }

    /// The grid step `S` and what every assignment pass shares.
    fn shared(&self) -> (f64, Shared<'_>) {
        let p = &self.params;
        let step = (self.n_cells as f64 / p.n_segments as f64).sqrt();
        let stride = p.subsample_stride;
        let shared = Shared {
            planar: &self.planar,
            h: self.h,
            w: self.w,
            c: self.c,
            mask: self.mask.as_deref(),
            radius: step.ceil() as i64,
            sy2: p.spacing[0] * p.spacing[0] / (step * step) * self.distance_scale,
            sx2: p.spacing[1] * p.spacing[1] / (step * step) * self.distance_scale,
            slic_zero: p.slic_zero,
            distance_scale: self.distance_scale,
            // Bands hold whole strips of the rows an iteration takes (every row, or every
            // `stride`-th): 32 rows, or 2 strips of subsampled rows.
            band_rows: if stride == 1 {
                BAND
            } else {
                2 * STRIP * stride
            },
        };
        (step, shared)
    }

    /// Seeds and k-means (steps 1 to 3 of the [module docs](self)): the final centres
    /// and the labels of their last assignment (`-1` where no window reached).
    fn k_means(&self) -> KMeans {
        let (h, w, c, p) = (self.h, self.w, self.c, &self.params);
        let (mask, planar) = (self.mask.as_deref(), &self.planar);
        let unmasked = |i: usize| mask.is_none_or(|m| m[i]);
        let (step, shared) = self.shared();

        // 1. Seeds.
        let ny = ((h as f64 / step).round() as usize).max(1);
        let nx = ((w as f64 / step).round() as usize).max(1);
        let gradient = |y: usize, x: usize| -> f64 {
            let at = |yy: usize, xx: usize, k: usize| planar[(yy * c + k) * w + xx] as f64;
            let (y0, y1) = (y.saturating_sub(1), (y + 1).min(h - 1));
            let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
            (0..c)
                .map(|k| {
                    (at(y, x1, k) - at(y, x0, k)).powi(2) + (at(y1, x, k) - at(y0, x, k)).powi(2)
                })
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
                        f: (0..c)
                            .map(|k| planar[((i / w) * c + k) * w + i % w] as f64)
                            .collect(),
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
                f: (0..c)
                    .map(|k| planar[((i / w) * c + k) * w + i % w] as f64)
                    .collect(),
            });
        }

        // 2.-3. k-means restricted to windows.
        let k_n = centres.len();
        // i32 labels beside f32 distances: same lane width, so the assignment vectorises.
        // The distances are a strip's scratch (see `BandPass`), one per band task.
        let mut cell_labels = vec![-1i32; h * w];
        // SLICO's largest colour distance of each centre, scikit-image's 1 to begin with.
        let mut max_colour = vec![self.distance_scale; k_n];
        let mut iterations = 0;
        let stride = p.subsample_stride;
        // At least one assignment, so that every cell gets the label of a centre. With
        // subsampled iterations the last one assigns every row (see below).
        let sampled = p.max_num_iter.max(1) - usize::from(stride > 1);
        for i in 0..sampled {
            iterations += 1;
            let bands = shared.pass(
                &centres,
                &max_colour,
                (stride, i % stride, true),
                &mut cell_labels,
            );
            let mut sums = SumsTable::zeros(k_n, c);
            for band in &bands {
                for (j, &k) in band.centres.iter().enumerate() {
                    sums.add_row(k, &band.sums, j);
                }
            }
            let mut moved = 0.0f64;
            for (k, (ctr, most)) in centres.iter_mut().zip(max_colour.iter_mut()).enumerate() {
                if sums.count[k] == 0 {
                    continue;
                }
                let n = sums.count[k] as f64;
                let (ny_, nx_) = (sums.sum_y[k] as f64 / n, sums.sum_x[k] as f64 / n);
                moved = moved.max(((ny_ - ctr.y).powi(2) + (nx_ - ctr.x).powi(2)).sqrt());
                ctr.y = ny_;
                ctr.x = nx_;
                for (f, sum) in ctr.f.iter_mut().zip(sums.features(k)) {
                    *f = sum / n;
                }
                if p.slic_zero && sums.max_colour[k] > 0.0 {
                    *most = sums.max_colour[k];
                }
            }
            if p.tol > 0.0 && moved < p.tol {
                break;
            }
        }
        if stride > 1 {
            // Subsampled iterations leave most rows with the labels of older centres: the
            // last iteration assigns every row to the final centres (its update would
            // change no label, as in plain SLIC, whose labels are those of the last
            // assignment).
            iterations += 1;
            shared.pass(&centres, &max_colour, (1, 0, false), &mut cell_labels);
        }
        KMeans {
            centres,
            max_colour,
            labels: cell_labels,
            iterations,
        }
    }
}

/// Features by row and feature, `(H, C, W)`, `(value - offset) scale[k]` in single
/// precision, with the smallest and largest value read and whether all were finite.
struct Planes {
    values: Vec<f32>,
    lo: f64,
    hi: f64,
    finite: bool,
}

impl Planes {
    /// The planes of `features` (rows of `w` cells of `scale.len()` features): each row
    /// read once, from memory, for its range and then for its planes (from the cache).
    /// Written in order without zeroing first (one thread), or in blocks of rows in
    /// parallel (several), the same values.
    fn of(features: &[f64], w: usize, offset: f64, scale: &[f64]) -> Self {
        let c = scale.len();
        let row_len = c * w;
        // Feature k of a row.
        fn feature(
            row: &[f64],
            c: usize,
            offset: f64,
            scale: f64,
            k: usize,
        ) -> impl Iterator<Item = f32> + '_ {
            row.chunks_exact(c)
                .map(move |cell| ((cell[k] - offset) * scale) as f32)
        }
        let join =
            |a: (f64, f64, bool), b: (f64, f64, bool)| (a.0.min(b.0), a.1.max(b.1), a.2 && b.2);
        let none = (f64::INFINITY, f64::NEG_INFINITY, true);
        let in_order = || {
            let mut values = Vec::with_capacity(features.len());
            let mut range = none;
            for row in features.chunks_exact(row_len) {
                range = join(range, range_and_finite(row));
                for (k, &sk) in scale.iter().enumerate() {
                    values.extend(feature(row, c, offset, sk, k));
                }
            }
            (values, range)
        };
        #[cfg(not(feature = "rayon"))]
        let (values, (lo, hi, finite)) = in_order();
        #[cfg(feature = "rayon")]
        let (values, (lo, hi, finite)) = if rayon::current_num_threads() == 1 {
            in_order()
        } else {
            use rayon::prelude::*;
            const ROWS: usize = 16;
            let mut values = vec![0.0f32; features.len()];
            let range = values
                .par_chunks_mut(ROWS * row_len)
                .zip(features.par_chunks(ROWS * row_len))
                .map(|(out, rows)| {
                    let mut range = none;
                    let pairs = out
                        .chunks_exact_mut(row_len)
                        .zip(rows.chunks_exact(row_len));
                    for (out, row) in pairs {
                        range = join(range, range_and_finite(row));
                        for (k, out) in out.chunks_exact_mut(w).enumerate() {
                            for (o, v) in out.iter_mut().zip(feature(row, c, offset, scale[k], k)) {
                                *o = v;
                            }
                        }
                    }
                    range
                })
                .reduce(|| none, join);
            (values, range)
        };
        Self {
            values,
            lo,
            hi,
            finite,
        }
    }
}

/// The result of [`SlicInput::k_means`].
struct KMeans {
    centres: Vec<Centre>,
    /// SLICO's largest colour distance of each centre (1 without SLICO), as the next
    /// pass would use it (read by the tests).
    #[cfg_attr(not(test), allow(dead_code))]
    max_colour: Vec<f64>,
    labels: Vec<i32>,
    iterations: usize,
}

/// What every assignment pass of one segmentation shares.
struct Shared<'a> {
    planar: &'a [f32],
    h: usize,
    w: usize,
    c: usize,
    mask: Option<&'a [bool]>,
    radius: i64,
    sx2: f64,
    sy2: f64,
    slic_zero: bool,
    /// See [`SlicInput`]'s field.
    distance_scale: f64,
    band_rows: usize,
}

impl Shared<'_> {
    /// One assignment of the rows `y % stride == phase` to `centres` (with the update's
    /// sums where `sums`), band by band (in parallel with `rayon`): every band's sums of
    /// the centres it touched, in band order, so that adding them in this order gives
    /// the same result for any number of threads.
    fn pass(
        &self,
        centres: &[Centre],
        max_colour: &[f64],
        (stride, phase, sums): (usize, usize, bool),
        cell_labels: &mut [i32],
    ) -> Vec<BandSums> {
        let (h, w) = (self.h, self.w);
        let means: Vec<f32> = centres
            .iter()
            .flat_map(|ctr| ctr.f.iter().map(|&v| v as f32))
            .collect();
        let windows: Vec<SearchWindow> = centres
            .iter()
            .map(|ctr| SearchWindow::of(ctr.y, ctr.x, self.radius, h, w))
            .collect();
        let positions: Vec<(f64, f64)> = centres.iter().map(|ctr| (ctr.y, ctr.x)).collect();
        let colour_scale: Vec<f32> = if self.slic_zero {
            max_colour
                .iter()
                .map(|m| (self.distance_scale / m) as f32)
                .collect()
        } else {
            vec![1.0; centres.len()]
        };
        let (spatial, spatial_at) = spatial_terms(&windows, &positions, self.sx2);
        let step = Iteration {
            planar: self.planar,
            w,
            c: self.c,
            mask: self.mask,
            positions: &positions,
            windows: &windows,
            spatial: &spatial,
            spatial_at: &spatial_at,
            means: &means,
            colour_scale: &colour_scale,
            sy2: self.sy2,
            slic_zero: self.slic_zero,
            stride,
            phase,
            sums,
        };
        let band_rows = self.band_rows;
        let touching = touching_by_band(&step, band_rows, h);
        let pass = |dist: &mut Vec<f32>, (b, labels): (usize, &mut [i32])| {
            assign_and_sum_band(BandPass {
                step: &step,
                ys: b * band_rows,
                dist,
                labels,
                touching: &touching[b],
            })
        };
        // The distances are a strip's scratch (see `BandPass`), one per band task. On one
        // thread the bands run on the calling thread, in order (the same sums).
        let strip_cells = STRIP * w;
        let in_order = |cell_labels: &mut [i32]| {
            let mut dist = vec![f32::INFINITY; strip_cells];
            cell_labels
                .chunks_mut(band_rows * w)
                .enumerate()
                .map(|band| pass(&mut dist, band))
                .collect()
        };
        #[cfg(feature = "rayon")]
        if rayon::current_num_threads() > 1 {
            use rayon::prelude::*;
            return cell_labels
                .par_chunks_mut(band_rows * w)
                .enumerate()
                .map_init(|| vec![f32::INFINITY; strip_cells], pass)
                .collect();
        }
        in_order(cell_labels)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A noisy grid of three smooth channels.
    fn grid(h: usize, w: usize) -> Vec<f64> {
        let mut state = 7u64;
        (0..h * w * 3)
            .map(|i| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let noise = (state >> 40) as f64 / (1u64 << 24) as f64 - 0.5;
                let (y, x, k) = ((i / 3) / w, (i / 3) % w, i % 3);
                ((y / 9 + x / 13 + k) % 3) as f64 + 0.4 * noise
            })
            .collect()
    }

    /// `n_segments` seeds and compactness 0.3, the other settings the defaults.
    fn params(n_segments: usize) -> SlicParams {
        SlicParams {
            n_segments,
            compactness: 0.3,
            ..SlicParams::default()
        }
    }

    /// `p` with subsampled iterations of `stride` rows.
    fn strided(p: &SlicParams, stride: usize) -> SlicParams {
        SlicParams {
            subsample_stride: stride,
            ..p.clone()
        }
    }

    #[test]
    fn subsampled_iterations_end_with_every_row_assigned_to_the_final_centres() {
        let (h, w) = (61, 83);
        let img = grid(h, w);
        for slic_zero in [false, true] {
            for stride in [2, 3, 5] {
                let p = SlicParams {
                    max_num_iter: 4,
                    slic_zero,
                    ..strided(&params(40), stride)
                };
                let input = SlicInput::new(&img, h, w, 3, None, &p).expect("valid input");
                let km = input.k_means();
                // The reference: one assignment of every row to the final centres.
                let mut expected = vec![-1i32; h * w];
                let (_, shared) = input.shared();
                shared.pass(&km.centres, &km.max_colour, (1, 0, false), &mut expected);
                let what = format!("stride {stride}, slic_zero {slic_zero}");
                assert_eq!(km.labels, expected, "{what}");
                assert!(km.labels.iter().all(|&l| l >= 0));
                // Subsampling changes the centres: the labels differ from plain SLIC's.
                let plain = SlicInput::new(&img, h, w, 3, None, &strided(&p, 1))
                    .expect("valid input")
                    .k_means();
                assert_ne!(km.labels, plain.labels, "{what}");
            }
        }
    }

    #[test]
    fn labels_do_not_depend_on_the_scale_or_offset_of_the_features() {
        // The features are rescaled to [0, 1] as scikit-image does (here by scaling the
        // spatial term instead): a power-of-two factor changes no bit; other factors and
        // offsets, and ranges far from 1 (rescaled first), at most a few cells.
        let (h, w) = (57, 71);
        let img = grid(h, w);
        for slic_zero in [false, true] {
            let p = SlicParams {
                slic_zero,
                ..params(40)
            };
            let base = slic(&img, h, w, 3, None, &p).expect("valid");
            let transformed =
                |f: f64, o: f64| -> Vec<f64> { img.iter().map(|v| v * f + o).collect() };
            for f in [2f64.powi(-16), 0.25, 2f64.powi(16)] {
                let got = slic(&transformed(f, 0.0), h, w, 3, None, &p).expect("valid");
                assert_eq!(got, base, "factor {f}, slic_zero {slic_zero}");
            }
            for (f, o) in [
                (1e-9, 0.0),
                (1e9, 0.0),
                (3.7, 0.0),
                (1.0, 1e3),
                (1e12, -5e12),
            ] {
                let got = slic(&transformed(f, o), h, w, 3, None, &p).expect("valid");
                let same = got
                    .labels
                    .iter()
                    .zip(&base.labels)
                    .filter(|(a, b)| a == b)
                    .count();
                assert!(
                    same as f64 >= 0.99 * (h * w) as f64,
                    "factor {f}, offset {o}, slic_zero {slic_zero}: {same} of {} cells",
                    h * w
                );
            }
            // Masked cells take no part, whatever they hold (the first cell among them).
            let mask: Vec<bool> = (0..h * w).map(|i| i % w > 8 || i / w > 5).collect();
            let masked = slic(&img, h, w, 3, Some(&mask), &p).expect("valid");
            let mut wild = img.clone();
            for (i, v) in wild.iter_mut().enumerate() {
                if !mask[i / 3] {
                    *v = 1e30 * (i % 7) as f64 - 2e30;
                }
            }
            let got = slic(&wild, h, w, 3, Some(&mask), &p).expect("valid");
            assert_eq!(got, masked, "slic_zero {slic_zero}");
        }
    }

    #[test]
    fn one_subsampled_iteration_is_one_plain_iteration() {
        // The only iteration is the last, which assigns every row: plain SLIC's labels.
        let (h, w) = (47, 59);
        let img = grid(h, w);
        let p = SlicParams {
            max_num_iter: 1,
            ..params(30)
        };
        let plain = slic(&img, h, w, 3, None, &p).expect("plain");
        for stride in [2, 3] {
            let sub = slic(&img, h, w, 3, None, &strided(&p, stride)).expect("subsampled");
            assert_eq!(sub, plain, "stride {stride}");
        }
        // Ten iterations: nine subsampled ones and the last; the same count.
        let ten = SlicParams {
            max_num_iter: 10,
            ..strided(&p, 3)
        };
        assert_eq!(slic(&img, h, w, 3, None, &ten).expect("ten").iterations, 10);
    }

    #[test]
    fn a_stride_of_zero_is_refused_and_one_taller_than_the_grid_labels_every_cell() {
        let (h, w) = (30, 40);
        let img = grid(h, w);
        let p = params(12);
        let err = slic(&img, h, w, 3, None, &strided(&p, 0)).expect_err("a stride of 0");
        assert!(err.to_string().contains("subsample_stride"), "{err}");
        // A stride taller than the grid: the iterations that see no row move nothing.
        let tall = slic(&img, h, w, 3, None, &strided(&p, 100)).expect("a tall stride");
        assert!(tall.labels.iter().all(|&l| l >= 0) && tall.n_labels > 1);
    }
}
