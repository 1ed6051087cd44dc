//! k-means clustering (Lloyd's algorithm) from given initial centres.
//!
//! Used to initialise mixture means and as the paper's k-means baseline, where the
//! centres start at the hand-chosen class means so that clusters map to classes. The
//! result is deterministic: no randomness inside, ties go to the lowest centre index, and
//! an emptied cluster keeps its previous centre.
//!
//! [`kmeans`] stops where no centre moved farther than an absolute tolerance;
//! [`kmeans_relative`] sets that tolerance relative to the data's [`spread`], as
//! scikit-learn does, so that the same data in any unit stop at the same iteration.

use crate::far_scale::{FAR, FAR_INVERSE, SquaredDistance};

/// Errors of [`kmeans`].
///
/// # Example
/// ```
/// use sogm_core::kmeans::{kmeans, KMeansError};
/// let err = kmeans(&[0.0, f64::NAN], 1, &[0.0], 10, 1e-9).unwrap_err();
/// assert!(matches!(err, KMeansError::NonFinite { argument: "data", index: 1 }));
/// assert!(matches!(kmeans(&[0.0, 1.0, 2.0], 2, &[0.0, 0.0], 10, 1e-9), Err(KMeansError::InvalidArgument { argument: "data", .. })));
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum KMeansError {
    /// Sizes that do not fit together (no points, no centres, ragged rows).
    #[error("invalid {argument}: {reason}")]
    InvalidArgument {
        /// The argument's name.
        argument: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// NaN or infinity in the data or the centres.
    #[error("{argument} must be finite, but element {index} is NaN or infinite")]
    NonFinite {
        /// The argument's name.
        argument: &'static str,
        /// Flat index of the first bad value.
        index: usize,
    },
}

/// The outcome of [`kmeans`].
///
/// # Example
/// ```
/// use sogm_core::kmeans::kmeans;
/// let r = kmeans(&[0.0, 1.0, 10.0, 11.0], 1, &[0.0, 5.0], 100, 1e-9)?;
/// assert_eq!((r.centres.as_slice(), r.labels.as_slice()), (&[0.5, 10.5][..], &[0, 0, 1, 1][..]));
/// assert_eq!(r.inertia, 4.0 * 0.25);
/// assert!(r.iterations >= 1);
/// # Ok::<(), sogm_core::kmeans::KMeansError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct KMeans {
    /// Final centres `(k, F)` row-major.
    pub centres: Vec<f64>,
    /// Cluster of every point.
    pub labels: Vec<usize>,
    /// Sum of squared distances of the points to their centres.
    pub inertia: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// Index of the centre nearest to `x` (lowest index on ties) and the squared distance
/// (infinite where it overflows, zero or subnormal where it underflows; such distances
/// are still compared correctly).
///
/// # Example
/// ```
/// use sogm_core::kmeans::nearest;
/// // two centres in two features; the query is nearer the second
/// assert_eq!(nearest(&[2.0, 2.0], &[0.0, 0.0, 3.0, 3.0], 2), (1, 2.0));
/// assert_eq!(nearest(&[1.5], &[1.0, 2.0], 1).0, 0); // ties go to the lowest index
/// ```
#[inline]
pub fn nearest(x: &[f64], centres: &[f64], f: usize) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (c, centre) in centres.chunks_exact(f).enumerate() {
        let d: f64 = x.iter().zip(centre).map(|(a, b)| (a - b) * (a - b)).sum();
        if d < best.1 {
            best = (c, d);
        }
    }
    if best.1 == f64::INFINITY {
        // Every squared distance overflowed (a finite one would be below them all).
        best.0 = nearest_far(x, centres, f);
    } else if best.1 < NEAR {
        // The nearest squared distances may have underflowed, to zero or to subnormal
        // numbers without their digits: compare the centres that near again.
        best.0 = nearest_near(x, centres, f);
        let centre = &centres[best.0 * f..(best.0 + 1) * f];
        best.1 = x.iter().zip(centre).map(|(a, b)| (a - b) * (a - b)).sum();
    }
    best
}

/// Squared distances below this may have lost digits to underflow (the smallest normal
/// number times 2^53: a term below it kept fewer than all its bits).
const NEAR: f64 = f64::MIN_POSITIVE * 9_007_199_254_740_992.0;

/// [`nearest`] where the nearest squared distances lie below [`NEAR`]: the centres that
/// near compared on their differences scaled by 2^600 (exact), whose squares keep every
/// digit; the others are farther.
#[cold]
#[inline(never)]
fn nearest_near(x: &[f64], centres: &[f64], f: usize) -> usize {
    let mut near: Option<(usize, f64)> = None;
    for (c, centre) in centres.chunks_exact(f).enumerate() {
        let plain: f64 = x.iter().zip(centre).map(|(a, b)| (a - b) * (a - b)).sum();
        if plain >= NEAR {
            continue;
        }
        let scaled: f64 = x
            .iter()
            .zip(centre)
            .map(|(a, b)| ((a - b) * FAR_INVERSE) * ((a - b) * FAR_INVERSE))
            .sum();
        if near.is_none_or(|(_, d)| scaled < d) {
            near = Some((c, scaled));
        }
    }
    near.map_or(0, |(c, _)| c)
}

/// [`nearest`] where every squared distance overflows: compared on scaled coordinates.
#[cold]
#[inline(never)]
fn nearest_far(x: &[f64], centres: &[f64], f: usize) -> usize {
    let mut far: Option<(usize, SquaredDistance)> = None;
    for (c, centre) in centres.chunks_exact(f).enumerate() {
        let d = SquaredDistance::between(x, centre);
        if far.is_none_or(|(_, b)| d.cmp(&b).is_lt()) {
            far = Some((c, d));
        }
    }
    far.map_or(0, |(c, _)| c)
}

/// Lloyd's k-means of `data` (`(N, F)` row-major) from `init` (`(k, F)`), until no centre
/// moves by more than `tol` (Euclidean) or `max_iter` iterations. Values so large that
/// squared distances or sums overflow (beyond about 1e154) are compared and averaged
/// after an exact scaling by 2^-600, differences so small that their squares underflow
/// (below about 1e-146) compared after an exact scaling by 2^600, and the moves of the
/// centres measured without either.
///
/// # Example
/// ```
/// let data = [0.0, 0.1, 0.2, 5.0, 5.1, 5.2];
/// let r = sogm_core::kmeans::kmeans(&data, 1, &[1.0, 4.0], 50, 1e-9)?;
/// assert_eq!(r.labels, vec![0, 0, 0, 1, 1, 1]);
/// assert!((r.centres[1] - 5.1).abs() < 1e-12);
/// # Ok::<(), sogm_core::kmeans::KMeansError>(())
/// ```
pub fn kmeans(
    data: &[f64],
    n_features: usize,
    init: &[f64],
    max_iter: usize,
    tol: f64,
) -> Result<KMeans, KMeansError> {
    check(data, n_features, init)?;
    Ok(lloyd(data, n_features, init, max_iter, tol))
}

/// [`kmeans`] with its tolerance relative to the data: it stops where no centre moved
/// farther than `relative_tol` times the data's [`spread`] (scikit-learn's choice), so
/// that the data in any unit (multiplied by any power of two, exactly) give the same
/// clusters, where an absolute tolerance would stop data on a small scale at once.
///
/// # Errors
/// As [`kmeans`], and [`KMeansError::InvalidArgument`] for a `relative_tol` that is not
/// a finite number >= 0.
///
/// # Example
/// ```
/// use sogm_core::kmeans::{kmeans, kmeans_relative};
/// let data = [0.0, 0.1, 0.2, 0.9, 5.0, 5.1, 5.2];
/// let init = [0.0, 0.1];
/// let unit = kmeans_relative(&data, 1, &init, 100, 1e-8)?;
/// assert_eq!(unit.labels, [0, 0, 0, 0, 1, 1, 1]);
/// // The same points in units of 2^-60: the same clusters and iterations.
/// let tiny: Vec<f64> = data.iter().map(|v| v * 2f64.powi(-60)).collect();
/// let init_tiny = [0.0, 0.1 * 2f64.powi(-60)];
/// let small = kmeans_relative(&tiny, 1, &init_tiny, 100, 1e-8)?;
/// assert_eq!((small.labels.as_slice(), small.iterations), (unit.labels.as_slice(), unit.iterations));
/// // An absolute tolerance of 1e-8 stops them after the first step, every move being smaller.
/// assert_eq!(kmeans(&tiny, 1, &init_tiny, 100, 1e-8)?.iterations, 1);
/// # Ok::<(), sogm_core::kmeans::KMeansError>(())
/// ```
pub fn kmeans_relative(
    data: &[f64],
    n_features: usize,
    init: &[f64],
    max_iter: usize,
    relative_tol: f64,
) -> Result<KMeans, KMeansError> {
    check(data, n_features, init)?;
    if !(relative_tol.is_finite() && relative_tol >= 0.0) {
        return Err(KMeansError::InvalidArgument {
            argument: "relative_tol",
            reason: format!("expected a finite number >= 0, got {relative_tol}"),
        });
    }
    let tol = (relative_tol * spread(data, n_features)).min(f64::MAX);
    Ok(lloyd(data, n_features, init, max_iter, tol))
}

/// The spread of `data` (`(N, F)` row-major): the square root of the mean over the
/// features of their population variances, the scale against which
/// [`kmeans_relative`] sets its tolerance. Computed on the data divided by their largest
/// absolute value, so that it never overflows and the data multiplied by a power of two
/// give the spread multiplied by it, exactly. `0` for no data or constant data, NaN for
/// non-finite data or an `n_features` that does not divide their length.
///
/// # Example
/// ```
/// use sogm_core::kmeans::spread;
/// // Two features with variances 1 and 9: the root of their mean is sqrt(5).
/// let s = spread(&[-1.0, -3.0, 1.0, 3.0], 2);
/// assert!((s - 5f64.sqrt()).abs() < 1e-15);
/// assert_eq!(spread(&[1e300, -1e300], 1), 1e300);
/// assert_eq!(spread(&[2.0, 2.0, 2.0], 1), 0.0);
/// ```
pub fn spread(data: &[f64], n_features: usize) -> f64 {
    let f = n_features;
    if f == 0 || !data.len().is_multiple_of(f) || data.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let largest = data.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if data.is_empty() || largest == 0.0 {
        return 0.0;
    }
    let n = (data.len() / f) as f64;
    let mut total = 0.0;
    for k in 0..f {
        let column = data.iter().skip(k).step_by(f).map(|v| v / largest);
        let mean = column.clone().sum::<f64>() / n;
        total += column.map(|z| (z - mean) * (z - mean)).sum::<f64>() / n;
    }
    (total / f as f64).sqrt() * largest
}

/// The checks of [`kmeans`]: sizes that fit, finite values.
fn check(data: &[f64], n_features: usize, init: &[f64]) -> Result<(), KMeansError> {
    let f = n_features;
    if f == 0 || data.is_empty() || !data.len().is_multiple_of(f) {
        return Err(KMeansError::InvalidArgument {
            argument: "data",
            reason: format!(
                "expected a non-empty (N, {f}) array, got {} values",
                data.len()
            ),
        });
    }
    if init.is_empty() || !init.len().is_multiple_of(f) {
        return Err(KMeansError::InvalidArgument {
            argument: "init",
            reason: format!(
                "expected a non-empty (k, {f}) array, got {} values",
                init.len()
            ),
        });
    }
    for (argument, v) in [("data", data), ("init", init)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(KMeansError::NonFinite { argument, index: i });
        }
    }
    Ok(())
}

/// Lloyd's iterations of [`kmeans`] on checked arguments.
fn lloyd(data: &[f64], n_features: usize, init: &[f64], max_iter: usize, tol: f64) -> KMeans {
    let f = n_features;
    let k = init.len() / f;
    let mut centres = init.to_vec();
    let mut labels = vec![0usize; data.len() / f];
    let mut iterations = 0;
    let mut moves = vec![0.0; f];
    for _ in 0..max_iter {
        iterations += 1;
        for (x, l) in data.chunks_exact(f).zip(labels.iter_mut()) {
            *l = nearest(x, &centres, f).0;
        }
        let mut sums = vec![0.0; k * f];
        let mut counts = vec![0usize; k];
        for (x, &l) in data.chunks_exact(f).zip(&labels) {
            counts[l] += 1;
            sums[l * f..(l + 1) * f]
                .iter_mut()
                .zip(x)
                .for_each(|(s, v)| *s += v);
        }
        let mut shift = 0.0f64;
        for c in 0..k {
            if counts[c] == 0 {
                continue;
            }
            let count = counts[c] as f64;
            let sum = &mut sums[c * f..(c + 1) * f];
            let overflowed = sum.iter().any(|s| !s.is_finite());
            if overflowed {
                // Values so large that their sum overflows: sum them scaled (exactly).
                sum.fill(0.0);
                for (x, _) in data.chunks_exact(f).zip(&labels).filter(|(_, l)| **l == c) {
                    sum.iter_mut().zip(x).for_each(|(s, v)| *s += v * FAR);
                }
            }
            for ((old, s), step) in centres[c * f..(c + 1) * f]
                .iter_mut()
                .zip(sum.iter())
                .zip(moves.iter_mut())
            {
                let new = if overflowed {
                    s / count * FAR_INVERSE
                } else {
                    s / count
                };
                *step = new - *old;
                *old = new;
            }
            shift = shift.max(length(&moves));
        }
        if shift <= tol {
            break;
        }
    }
    let mut inertia = 0.0;
    for (x, l) in data.chunks_exact(f).zip(labels.iter_mut()) {
        let (c, d) = nearest(x, &centres, f);
        *l = c;
        inertia += d;
    }
    KMeans {
        centres,
        labels,
        inertia,
        iterations,
    }
}

/// The Euclidean length of `v`, taken on `v` divided by its largest absolute value so
/// that it neither underflows to zero for tiny moves nor overflows for huge ones.
fn length(v: &[f64]) -> f64 {
    let largest = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if largest == 0.0 || !largest.is_finite() {
        return largest;
    }
    v.iter()
        .map(|x| (x / largest) * (x / largest))
        .sum::<f64>()
        .sqrt()
        * largest
}
