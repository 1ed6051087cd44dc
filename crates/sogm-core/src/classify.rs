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

use crate::kmeans::{KMeansError, kmeans};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Per-class and macro scores of a decoding.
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
/// Different lengths, or a label outside `0..n_classes`.
///
/// # Example
/// ```
/// let s = sogm_core::classify::score(&[0, 0, 1, 1], &[0, 1, 1, 1], 2)?;
/// assert_eq!(s.confusion, vec![1, 1, 0, 2]);
/// assert!((s.f1[1] - 0.8).abs() < 1e-12);
/// # Ok::<(), String>(())
/// ```
pub fn score(truth: &[usize], predicted: &[usize], n_classes: usize) -> Result<Scores, String> {
    if truth.len() != predicted.len() {
        return Err(format!(
            "truth and predicted have different lengths ({} and {})",
            truth.len(),
            predicted.len()
        ));
    }
    if let Some(&bad) = truth.iter().chain(predicted).find(|&&c| c >= n_classes) {
        return Err(format!("class {bad} outside 0..{n_classes}"));
    }
    let c = n_classes;
    let mut confusion = vec![0u64; c * c];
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

/// The most frequent class of `train` (the lowest on ties).
pub fn majority_class(train: &[usize], n_classes: usize) -> usize {
    let mut counts = vec![0usize; n_classes.max(1)];
    for &c in train.iter().filter(|&&c| c < n_classes) {
        counts[c] += 1;
    }
    let mut best = 0;
    for (k, &n) in counts.iter().enumerate() {
        if n > counts[best] {
            best = k;
        }
    }
    best
}

/// `n` classes drawn from the class distribution of `train`, seeded.
pub fn stratified_random(train: &[usize], n_classes: usize, n: usize, seed: u64) -> Vec<usize> {
    let mut counts = vec![0f64; n_classes.max(1)];
    for &c in train.iter().filter(|&&c| c < n_classes) {
        counts[c] += 1.0;
    }
    let total: f64 = counts.iter().sum();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            if total == 0.0 {
                return 0;
            }
            let u: f64 = rng.random::<f64>() * total;
            let mut acc = 0.0;
            for (k, &w) in counts.iter().enumerate() {
                acc += w;
                if u < acc {
                    return k;
                }
            }
            n_classes - 1
        })
        .collect()
}

/// The k-means baseline: clusters of `observations` (`(T, F)` in the model's feature
/// space) started at the class means (`(C, F)`), so that cluster `c` is class `c`.
pub fn kmeans_classes(
    observations: &[f64],
    n_features: usize,
    class_means: &[f64],
    max_iter: usize,
) -> Result<Vec<usize>, KMeansError> {
    Ok(kmeans(observations, n_features, class_means, max_iter, 1e-9)?.labels)
}
