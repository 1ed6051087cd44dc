//! Scoring decoded classes, and the paper's baselines.
//!
//! **Scores.** The confusion matrix `M[t][p]` counts steps of true class `t` decoded as
//! `p`; per class, precision `M[c][c] / sum_t M[t][c]`, recall `M[c][c] / sum_p M[c][p]`
//! and F1 their harmonic mean (0 where undefined, as scikit-learn's `zero_division=0`);
//! the macro F1 is the mean F1 over the classes `0..C`.
//!
//! **Baselines.** The majority class of the training data; a stratified random guess
//! drawing each step from the training class distribution (seeded, ChaCha8); and k-means
//! with `k = C` started at the hand-chosen class means, so that cluster `c` is class `c`.

use crate::kmeans::{KMeansError, kmeans_relative};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Errors of scoring and of the majority and stratified baselines.
///
/// # Example
/// ```
/// use sogm_core::classify::{score, ClassifyError};
/// assert!(matches!(score(&[0, 1], &[0], 2), Err(ClassifyError::LengthMismatch { truth: 2, predicted: 1 })));
/// let err = score(&[0, 3], &[0, 1], 3).unwrap_err();
/// assert_eq!(err.to_string(), "class 3 outside 0..3");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ClassifyError {
    /// `truth` and `predicted` of different lengths.
    #[error("truth and predicted have different lengths ({truth} and {predicted})")]
    LengthMismatch {
        /// Length of `truth`.
        truth: usize,
        /// Length of `predicted`.
        predicted: usize,
    },
    /// A class label outside `0..n_classes`.
    #[error("class {class} outside 0..{n_classes}")]
    ClassOutOfRange {
        /// The label.
        class: usize,
        /// The number of classes.
        n_classes: usize,
    },
    /// A result too large to allocate (a confusion matrix of `n_classes^2` counts, or
    /// `n` drawn classes); nothing was computed.
    #[error("{argument}: expected a size whose result fits in memory, got {got}")]
    TooLarge {
        /// The argument that sets the size.
        argument: &'static str,
        /// Its value.
        got: usize,
    },
}

/// A zeroed vector of `len` values, or [`ClassifyError::TooLarge`].
fn zeros<T: Clone + Default>(
    len: Option<usize>,
    argument: &'static str,
    got: usize,
) -> Result<Vec<T>, ClassifyError> {
    let too_large = ClassifyError::TooLarge { argument, got };
    let len = len.ok_or(too_large.clone())?;
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| too_large)?;
    v.resize(len, T::default());
    Ok(v)
}

/// Per-class and macro scores of a decoding.
///
/// # Example
/// ```
/// use sogm_core::classify::score;
/// // three classes; class 2 is never predicted
/// let s = score(&[0, 0, 1, 1, 2], &[0, 0, 1, 0, 1], 3)?;
/// assert_eq!(s.confusion, [2, 0, 0, 1, 1, 0, 0, 1, 0]); // rows: true class
/// assert_eq!((s.precision[0], s.recall[1], s.f1[2]), (2.0 / 3.0, 0.5, 0.0));
/// assert!((s.macro_f1 - s.f1.iter().sum::<f64>() / 3.0).abs() < 1e-12);
/// # Ok::<(), sogm_core::classify::ClassifyError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Scores {
    /// `(C, C)` row-major: rows true class, columns decoded class.
    pub confusion: Vec<u64>,
    /// Precision per class.
    pub precision: Vec<f64>,
    /// Recall per class.
    pub recall: Vec<f64>,
    /// F1 per class.
    pub f1: Vec<f64>,
    /// Mean F1 over the classes.
    pub macro_f1: f64,
}

/// Scores `predicted` against `truth` over classes `0..n_classes`.
///
/// # Errors
/// Different lengths, a label outside `0..n_classes`, or `n_classes` so large that the
/// confusion matrix cannot be allocated.
///
/// # Example
/// ```
/// let s = sogm_core::classify::score(&[0, 0, 1, 1], &[0, 1, 1, 1], 2)?;
/// assert_eq!(s.confusion, vec![1, 1, 0, 2]);
/// assert!((s.f1[1] - 0.8).abs() < 1e-12);
/// # Ok::<(), sogm_core::classify::ClassifyError>(())
/// ```
pub fn score(
    truth: &[usize],
    predicted: &[usize],
    n_classes: usize,
) -> Result<Scores, ClassifyError> {
    if truth.len() != predicted.len() {
        return Err(ClassifyError::LengthMismatch {
            truth: truth.len(),
            predicted: predicted.len(),
        });
    }
    if let Some(&bad) = truth.iter().chain(predicted).find(|&&c| c >= n_classes) {
        return Err(ClassifyError::ClassOutOfRange {
            class: bad,
            n_classes,
        });
    }
    let c = n_classes;
    let mut confusion: Vec<u64> = zeros(c.checked_mul(c), "n_classes", c)?;
    for (&t, &p) in truth.iter().zip(predicted) {
        confusion[t * c + p] += 1;
    }
    let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    let mut precision = Vec::with_capacity(c);
    let mut recall = Vec::with_capacity(c);
    let mut f1 = Vec::with_capacity(c);
    for k in 0..c {
        let tp = confusion[k * c + k];
        let predicted_k: u64 = (0..c).map(|t| confusion[t * c + k]).sum();
        let true_k: u64 = (0..c).map(|p| confusion[k * c + p]).sum();
        let (pr, rc) = (ratio(tp, predicted_k), ratio(tp, true_k));
        precision.push(pr);
        recall.push(rc);
        f1.push(ratio(2 * tp, predicted_k + true_k));
    }
    let macro_f1 = if c == 0 {
        0.0
    } else {
        f1.iter().sum::<f64>() / c as f64
    };
    Ok(Scores {
        confusion,
        precision,
        recall,
        f1,
        macro_f1,
    })
}

/// The most frequent class of `train` (the lowest on ties; 0 when `train` has no label
/// below `n_classes`).
///
/// # Example
/// ```
/// use sogm_core::classify::majority_class;
/// assert_eq!(majority_class(&[0, 2, 2, 1, 2], 3), 2);
/// assert_eq!(majority_class(&[0, 1], 2), 0); // a tie: the lower class
/// ```
pub fn majority_class(train: &[usize], n_classes: usize) -> usize {
    let counts = present_class_counts(train, n_classes);
    let mut best = 0;
    for (k, &n) in counts.iter().enumerate() {
        if n > counts[best] {
            best = k;
        }
    }
    best
}

/// Counts of the classes `0..=` the largest label of `train` below `n_classes` (at least
/// one entry): the classes above never occur, so they need no room.
fn present_class_counts(train: &[usize], n_classes: usize) -> Vec<usize> {
    let size = train
        .iter()
        .filter(|&&c| c < n_classes)
        .max()
        .map_or(1, |&m| m + 1);
    let mut counts = vec![0usize; size];
    for &c in train.iter().filter(|&&c| c < n_classes) {
        counts[c] += 1;
    }
    counts
}

/// `n` classes drawn from the class distribution of `train`, seeded (all 0 when `train`
/// has no label below `n_classes`).
///
/// # Errors
/// [`ClassifyError::TooLarge`] when `n` classes cannot be allocated.
///
/// # Example
/// ```
/// use sogm_core::classify::stratified_random;
/// let drawn = stratified_random(&[0, 0, 0, 2], 3, 1000, 7)?;
/// assert!(drawn.iter().all(|&c| c == 0 || c == 2)); // class 1 never occurs in training
/// assert_eq!(drawn, stratified_random(&[0, 0, 0, 2], 3, 1000, 7)?); // seeded
/// # Ok::<(), sogm_core::classify::ClassifyError>(())
/// ```
pub fn stratified_random(
    train: &[usize],
    n_classes: usize,
    n: usize,
    seed: u64,
) -> Result<Vec<usize>, ClassifyError> {
    let counts: Vec<f64> = present_class_counts(train, n_classes)
        .into_iter()
        .map(|c| c as f64)
        .collect();
    let total: f64 = counts.iter().sum();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<usize> = zeros(Some(n), "n", n)?;
    if total == 0.0 {
        return Ok(out);
    }
    for o in out.iter_mut() {
        // u < total, and the running sum of whole counts reaches total exactly, so some
        // class is always chosen; the last one stands in for rounding that cannot occur.
        let u: f64 = rng.random::<f64>() * total;
        let mut acc = 0.0;
        *o = counts.len() - 1;
        for (k, &w) in counts.iter().enumerate() {
            acc += w;
            if u < acc {
                *o = k;
                break;
            }
        }
    }
    Ok(out)
}

/// The k-means baseline: clusters of `observations` (`(T, F)` in the model's feature
/// space) started at the class means (`(C, F)`), so that cluster `c` is class `c`.
///
/// With `max_iter = 0` the centres never move: every observation gets the class of the
/// nearest class mean, the nearest-mean baseline (an HMM's emissions without its
/// sequence model). Otherwise Lloyd's iterations stop where no centre moved farther than
/// 1e-9 times the observations' [`spread`](crate::kmeans::spread)
/// ([`kmeans_relative`]), or after `max_iter`.
///
/// # Errors
/// The [`KMeansError`]s of [`kmeans_relative`]: mismatched sizes or non-finite values.
///
/// # Example
/// ```
/// use sogm_core::classify::kmeans_classes;
/// // Two features; class means at (0, 0) and (4, 4).
/// let x = [0.5, 0.0, 1.0, 1.5, 3.0, 2.0, 4.5, 4.0];
/// let means = [0.0, 0.0, 4.0, 4.0];
/// assert_eq!(kmeans_classes(&x, 2, &means, 0)?, vec![0, 0, 1, 1]); // nearest mean
/// assert_eq!(kmeans_classes(&x, 2, &means, 100)?, vec![0, 0, 1, 1]);
/// # Ok::<(), sogm_core::kmeans::KMeansError>(())
/// ```
pub fn kmeans_classes(
    observations: &[f64],
    n_features: usize,
    class_means: &[f64],
    max_iter: usize,
) -> Result<Vec<usize>, KMeansError> {
    Ok(kmeans_relative(observations, n_features, class_means, max_iter, 1e-9)?.labels)
}
