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
    /// The quadratic form expanded for all `K = n M` components at once, feature-major
    /// so that the inner loop runs over components: `ln(w N(x)) = konst[k] +
    /// sum_d (quad[d][k] x_d^2 + lin[d][k] x_d)`.
    konst: Vec<f64>,
    quad: Vec<f64>,
    lin: Vec<f64>,
}

/// `ln w - 0.5 (F ln 2 pi + sum ln var)` of every component.
fn log_norm_vec(weights: &[f64], vars: &[f64], f: usize) -> Vec<f64> {
    (0..weights.len())
        .map(|c| {
            let v = &vars[c * f..(c + 1) * f];
            weights[c].ln() - 0.5 * (f as f64 * LN_2PI + v.iter().map(|x| x.ln()).sum::<f64>())
        })
        .collect()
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
        let inv_vars: Vec<f64> = vars.iter().map(|v| 1.0 / v).collect();
        let mut konst: Vec<f64> = log_norm_vec(&weights, &vars, n_features);
        let mut quad = vec![0.0; sm * n_features];
        let mut lin = vec![0.0; sm * n_features];
        for c in 0..sm {
            for d in 0..n_features {
                let (iv, mu) = (inv_vars[c * n_features + d], means[c * n_features + d]);
                quad[d * sm + c] = -0.5 * iv;
                lin[d * sm + c] = iv * mu;
                konst[c] -= 0.5 * iv * mu * mu;
            }
        }
        Ok(Self {
            n_states,
            n_mix,
            n_features,
            weights,
            means,
            vars,
            log_norm,
            inv_vars,
            konst,
            quad,
            lin,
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

    /// `ln(w_k N(x | mu_k, var_k))` of all `n M` components at once into `out`
    /// (length `n M`, state-major): the quadratic form expanded so that the loop over
    /// components vectorises.
    #[inline]
    pub fn all_component_log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let k = self.konst.len();
        out[..k].copy_from_slice(&self.konst);
        for (d, &xd) in x.iter().enumerate().take(self.n_features) {
            let (x2, quad, lin) = (
                xd * xd,
                &self.quad[d * k..(d + 1) * k],
                &self.lin[d * k..(d + 1) * k],
            );
            for ((o, q), l) in out[..k].iter_mut().zip(quad).zip(lin) {
                *o += q * x2 + l * xd;
            }
        }
    }

    /// Log-likelihoods of one observation under every state's mixture (see
    /// [`log_likelihoods`](Self::log_likelihoods)), with a caller-provided buffer of
    /// length `n M` for the components.
    #[inline]
    pub fn log_likelihoods_with(&self, x: &[f64], out: &mut [f64], comps: &mut [f64]) {
        let m = self.n_mix;
        self.all_component_log_likelihoods(x, comps);
        if m == 1 {
            out[..self.n_states].copy_from_slice(&comps[..self.n_states]);
            return;
        }
        for (o, c) in out.iter_mut().zip(comps.chunks_exact(m)) {
            let best = c.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            *o = if best == f64::NEG_INFINITY {
                best
            } else if m == 2 {
                best + (-(c[0] - c[1]).abs()).exp().ln_1p()
            } else {
                best + c.iter().map(|v| (v - best).exp()).sum::<f64>().ln()
            };
        }
    }

    /// Log-likelihood of one observation `x` (length `F`) under every state's mixture,
    /// written to `out` (length `n_states`), by log-sum-exp over the components.
    pub fn log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let mut comps = vec![0.0; self.n_states * self.n_mix];
        self.log_likelihoods_with(x, out, &mut comps);
    }
}
