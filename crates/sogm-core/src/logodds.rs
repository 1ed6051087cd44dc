//! Probabilities and log-odds.
//!
//! A cell's belief is stored as log-odds `L = ln(p / (1 - p))`; evidence from independent
//! observations adds up in this space. Log-odds 0 (p = 0.5) means "no evidence". Before a
//! probability is turned into a logit it is clipped to `[eps, 1 - eps]` so that 0 and 1
//! stay finite; [`DEFAULT_EPS`] is the value used wherever a caller does not choose one.

/// The default clipping constant for [`logit_clipped`]: probabilities are clipped to
/// `[1e-6, 1 - 1e-6]`, so every logit lies within about ±13.8.
pub const DEFAULT_EPS: f64 = 1e-6;

/// Log-odds of a probability, `ln(p / (1 - p))`, without clipping (`±inf` at 0 and 1).
///
/// # Example
/// ```
/// assert_eq!(sogm_core::logodds::logit(0.5), 0.0);
/// assert!((sogm_core::logodds::logit(0.7) - 0.8472978603872037).abs() < 1e-12);
/// ```
#[inline]
pub fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// Log-odds of `p` after clipping it to `[eps, 1 - eps]`.
///
/// # Example
/// ```
/// use sogm_core::logodds::{logit_clipped, DEFAULT_EPS};
/// assert!(logit_clipped(0.0, DEFAULT_EPS).is_finite());
/// assert_eq!(logit_clipped(1.0, 0.25), 3.0_f64.ln());
/// ```
#[inline]
pub fn logit_clipped(p: f64, eps: f64) -> f64 {
    logit(p.clamp(eps, 1.0 - eps))
}

/// Probability of log-odds `l`, `1 / (1 + exp(-l))`, stable for large `|l|`.
///
/// # Example
/// ```
/// assert_eq!(sogm_core::logodds::probability(0.0), 0.5);
/// assert!(sogm_core::logodds::probability(-800.0) >= 0.0);
/// ```
#[inline]
pub fn probability(l: f64) -> f64 {
    if l >= 0.0 {
        1.0 / (1.0 + (-l).exp())
    } else {
        let e = l.exp();
        e / (1.0 + e)
    }
}
