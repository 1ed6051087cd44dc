//! k-means clustering (Lloyd's algorithm) from given initial centres.
//!
//! Used to initialise mixture means and as the paper's k-means baseline, where the
//! centres start at the hand-chosen class means so that clusters map to classes. The
//! result is deterministic: no randomness inside, ties go to the lowest centre index, and
//! an emptied cluster keeps its previous centre.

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
/// (infinite where it overflows; such distances are still compared correctly).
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
    }
    best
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
/// after an exact scaling by 2^-600.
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
    let k = init.len() / f;
    let mut centres = init.to_vec();
    let mut labels = vec![0usize; data.len() / f];
    let mut iterations = 0;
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
            let mut d2 = 0.0;
            for (old, s) in centres[c * f..(c + 1) * f].iter_mut().zip(sum.iter()) {
                let new = if overflowed {
                    s / count * FAR_INVERSE
                } else {
                    s / count
                };
                d2 += (new - *old).powi(2);
                *old = new;
            }
            shift = shift.max(d2.sqrt());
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
    Ok(KMeans {
        centres,
        labels,
        inertia,
        iterations,
    })
}
