//! Gaussian-mixture emissions with diagonal covariances.

use super::HmmError;

/// `ln(2 pi)`.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// One Gaussian mixture of `M` components over `F` features per state, diagonal
/// covariances. Arrays are row-major: `weights[s, m]`, `means[s, m, f]`, `vars[s, m, f]`.
///
/// # Example
/// ```
/// use sogm_core::hmm::DiagGmm;
/// let g = DiagGmm::new(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?;
/// let mut ll = vec![0.0];
/// g.log_likelihoods(&[0.0], &mut ll);
/// assert!((ll[0] + 0.5 * (2.0 * std::f64::consts::PI).ln()).abs() < 1e-12);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DiagGmm {
    n_states: usize,
    n_mix: usize,
    n_features: usize,
    weights: Vec<f64>,
    means: Vec<f64>,
    vars: Vec<f64>,
    /// Per component: `ln w - 0.5 (F ln 2 pi + sum ln var)`.
    log_norm: Vec<f64>,
    inv_vars: Vec<f64>,
}

impl DiagGmm {
    /// Checks and builds the mixtures.
    ///
    /// # Errors
    /// Sizes that do not match, weights that are not distributions, non-finite means,
    /// non-positive variances.
    pub fn new(
        n_states: usize,
        n_mix: usize,
        n_features: usize,
        weights: Vec<f64>,
        means: Vec<f64>,
        vars: Vec<f64>,
    ) -> Result<Self, HmmError> {
        if n_states == 0 || n_mix == 0 || n_features == 0 {
            return Err(HmmError::InvalidArgument {
                argument: "sizes",
                expected: "at least one state, component and feature".into(),
                got: format!("{n_states} states, {n_mix} components, {n_features} features"),
            });
        }
        let (sm, smf) = (n_states * n_mix, n_states * n_mix * n_features);
        for (argument, len, expected) in [
            ("weights", weights.len(), sm),
            ("means", means.len(), smf),
            ("covars", vars.len(), smf),
        ] {
            if len != expected {
                return Err(HmmError::LengthMismatch {
                    argument,
                    expected,
                    got: len,
                });
            }
        }
        for s in 0..n_states {
            let row = &weights[s * n_mix..(s + 1) * n_mix];
            let sum: f64 = row.iter().sum();
            if row.iter().any(|w| !w.is_finite() || *w < 0.0)
                || (sum - 1.0).abs() > super::topology::ROW_SUM_TOLERANCE
            {
                return Err(HmmError::NotStochastic {
                    argument: "weights",
                    row: s,
                    sum,
                });
            }
        }
        if let Some(i) = means.iter().position(|m| !m.is_finite()) {
            return Err(HmmError::NonFinite {
                argument: "means",
                index: i,
            });
        }
        if let Some(i) = vars.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(HmmError::InvalidArgument {
                argument: "covars",
                expected: "finite variances > 0".into(),
                got: format!("{} at flat index {i}", vars[i]),
            });
        }
        let log_norm = (0..sm)
            .map(|c| {
                let v = &vars[c * n_features..(c + 1) * n_features];
                weights[c].ln()
                    - 0.5 * (n_features as f64 * LN_2PI + v.iter().map(|x| x.ln()).sum::<f64>())
            })
            .collect();
        let inv_vars = vars.iter().map(|v| 1.0 / v).collect();
        Ok(Self {
            n_states,
            n_mix,
            n_features,
            weights,
            means,
            vars,
            log_norm,
            inv_vars,
        })
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Components per mixture.
    pub fn n_mix(&self) -> usize {
        self.n_mix
    }

    /// Features per observation.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Mixture weights `(n_states, n_mix)`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Means `(n_states, n_mix, n_features)`.
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// Variances `(n_states, n_mix, n_features)`.
    pub fn vars(&self) -> &[f64] {
        &self.vars
    }

    /// Log of `weight * N(x | mean, var)` of each component of state `s`, into `out`
    /// (length `n_mix`).
    pub fn component_log_likelihoods(&self, x: &[f64], s: usize, out: &mut [f64]) {
        let (m, f) = (self.n_mix, self.n_features);
        for (k, c) in out.iter_mut().enumerate().take(m) {
            let idx = s * m + k;
            let mu = &self.means[idx * f..(idx + 1) * f];
            let iv = &self.inv_vars[idx * f..(idx + 1) * f];
            let mut q = 0.0;
            for ((xi, mi), vi) in x.iter().zip(mu).zip(iv) {
                let d = xi - mi;
                q += d * d * vi;
            }
            *c = self.log_norm[idx] - 0.5 * q;
        }
    }

    /// Log-likelihood of one observation `x` (length `F`) under every state's mixture,
    /// written to `out` (length `n_states`), by log-sum-exp over the components.
    pub fn log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let (m, f) = (self.n_mix, self.n_features);
        let mut comp = [0.0f64; 16];
        let mut heap;
        let comp: &mut [f64] = if m <= 16 {
            &mut comp[..m]
        } else {
            heap = vec![0.0; m];
            &mut heap
        };
        for (s, o) in out.iter_mut().enumerate().take(self.n_states) {
            let mut best = f64::NEG_INFINITY;
            for (k, c) in comp.iter_mut().enumerate() {
                let idx = s * m + k;
                let mu = &self.means[idx * f..(idx + 1) * f];
                let iv = &self.inv_vars[idx * f..(idx + 1) * f];
                let mut q = 0.0;
                for ((xi, mi), vi) in x.iter().zip(mu).zip(iv) {
                    let d = xi - mi;
                    q += d * d * vi;
                }
                *c = self.log_norm[idx] - 0.5 * q;
                best = best.max(*c);
            }
            *o = if m == 1 {
                comp[0]
            } else if best == f64::NEG_INFINITY {
                best
            } else {
                best + comp.iter().map(|c| (c - best).exp()).sum::<f64>().ln()
            };
        }
    }
}
