//! Gaussian-mixture emissions with diagonal or full covariances.
//!
//! Every state has a mixture of `M` components over `F` features. Arrays are row-major:
//! `weights[s, m]`, `means[s, m, f]`, and `covars[s, m, f]` (diagonal variances) or
//! `covars[s, m, f, f]` (full, symmetric positive definite).
//!
//! Diagonal components evaluate all `K = n M` log-densities at once from the expanded
//! quadratic form, feature-major so that the loop over components vectorises. Full
//! components use the Cholesky factor `L` of the covariance: `ln N(x) = -0.5 (F ln 2 pi +
//! 2 sum ln L_ii + |L^-1 (x - mu)|^2)`.

use super::HmmError;

/// `ln(2 pi)`.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// The covariance structure of the components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CovarianceType {
    /// One variance per feature.
    Diag,
    /// A full symmetric positive definite matrix.
    Full,
}

impl CovarianceType {
    /// hmmlearn's spelling (`"diag"`, `"full"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            CovarianceType::Diag => "diag",
            CovarianceType::Full => "full",
        }
    }

    /// Parses hmmlearn's spelling.
    pub fn parse(text: &str) -> Result<Self, HmmError> {
        match text {
            "diag" => Ok(CovarianceType::Diag),
            "full" => Ok(CovarianceType::Full),
            other => Err(HmmError::InvalidArgument {
                argument: "covariance_type",
                expected: "\"diag\" or \"full\"".into(),
                got: format!("{other:?}"),
            }),
        }
    }

    /// Values per component's covariance: `F` or `F * F`.
    pub fn len(&self, f: usize) -> usize {
        match self {
            CovarianceType::Diag => f,
            CovarianceType::Full => f.saturating_mul(f),
        }
    }
}

/// Gaussian mixtures, one per state.
///
/// # Example
/// ```
/// use sogm_core::hmm::Gmm;
/// let g = Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?;
/// let mut ll = vec![0.0];
/// g.log_likelihoods(&[0.0], &mut ll);
/// assert!((ll[0] + 0.5 * (2.0 * std::f64::consts::PI).ln()).abs() < 1e-12);
/// let full = Gmm::full(1, 1, 2, vec![1.0], vec![0.0, 0.0], vec![1.0, 0.0, 0.0, 1.0])?;
/// let mut ll2 = vec![0.0];
/// full.log_likelihoods(&[0.0, 0.0], &mut ll2);
/// assert!((ll2[0] + (2.0 * std::f64::consts::PI).ln()).abs() < 1e-12);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Gmm {
    kind: CovarianceType,
    n_states: usize,
    n_mix: usize,
    n_features: usize,
    weights: Vec<f64>,
    means: Vec<f64>,
    covars: Vec<f64>,
    /// Per component: `ln w - 0.5 (F ln 2 pi + ln det)` (diagonal: folded into `konst`).
    log_norm: Vec<f64>,
    /// Diagonal: the quadratic form expanded for all components, feature-major:
    /// `ln(w N(x)) = konst[k] + sum_d (quad[d][k] x_d^2 + lin[d][k] x_d)`.
    konst: Vec<f64>,
    quad: Vec<f64>,
    lin: Vec<f64>,
    /// Diagonal: the same forms component-major (`(M, n4)` and `(F, M, n4)`, each row
    /// padded with zeros to `n4`, a multiple of 4 states), for the mixture kernel that
    /// evaluates four states per vector.
    konst_cm: Vec<f64>,
    quad_cm: Vec<f64>,
    lin_cm: Vec<f64>,
    /// Full: lower Cholesky factors of the covariances, `(K, F, F)` row-major.
    chol: Vec<f64>,
}

/// Lower Cholesky factor of a symmetric `f x f` matrix, or `None` if it is not positive
/// definite.
pub(crate) fn cholesky(a: &[f64], f: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; f * f];
    for i in 0..f {
        for j in 0..=i {
            let mut s = a[i * f + j];
            for k in 0..j {
                s -= l[i * f + k] * l[j * f + k];
            }
            if i == j {
                if !(s > 0.0 && s.is_finite()) {
                    return None;
                }
                l[i * f + i] = s.sqrt();
            } else {
                l[i * f + j] = s / l[j * f + j];
            }
        }
    }
    Some(l)
}

impl Gmm {
    /// Mixtures with diagonal covariances (`vars`: `(n, M, F)`).
    ///
    /// # Errors
    /// See [`Gmm::new`].
    pub fn diag(
        n_states: usize,
        n_mix: usize,
        n_features: usize,
        weights: Vec<f64>,
        means: Vec<f64>,
        vars: Vec<f64>,
    ) -> Result<Self, HmmError> {
        Self::new(
            CovarianceType::Diag,
            n_states,
            n_mix,
            n_features,
            weights,
            means,
            vars,
        )
    }

    /// Mixtures with full covariances (`covars`: `(n, M, F, F)`).
    ///
    /// # Errors
    /// See [`Gmm::new`].
    pub fn full(
        n_states: usize,
        n_mix: usize,
        n_features: usize,
        weights: Vec<f64>,
        means: Vec<f64>,
        covars: Vec<f64>,
    ) -> Result<Self, HmmError> {
        Self::new(
            CovarianceType::Full,
            n_states,
            n_mix,
            n_features,
            weights,
            means,
            covars,
        )
    }

    /// Checks and builds the mixtures.
    ///
    /// # Errors
    /// Sizes that do not match, weights that are not distributions, non-finite means,
    /// variances that are not positive, full covariances that are not symmetric positive
    /// definite.
    pub fn new(
        kind: CovarianceType,
        n_states: usize,
        n_mix: usize,
        n_features: usize,
        weights: Vec<f64>,
        means: Vec<f64>,
        covars: Vec<f64>,
    ) -> Result<Self, HmmError> {
        if n_states == 0 || n_mix == 0 || n_features == 0 {
            return Err(HmmError::InvalidArgument {
                argument: "sizes",
                expected: "at least one state, component and feature".into(),
                got: format!("{n_states} states, {n_mix} components, {n_features} features"),
            });
        }
        let f = n_features;
        let cl = kind.len(f);
        let too_large = || HmmError::InvalidArgument {
            argument: "sizes",
            expected: "states x components x features that fit in memory".into(),
            got: format!("{n_states} states, {n_mix} components, {n_features} features"),
        };
        let k = n_states.checked_mul(n_mix).ok_or_else(too_large)?;
        let means_len = k.checked_mul(f).ok_or_else(too_large)?;
        let covars_len = k.checked_mul(cl).ok_or_else(too_large)?;
        for (argument, len, expected) in [
            ("weights", weights.len(), k),
            ("means", means.len(), means_len),
            ("covars", covars.len(), covars_len),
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
        if let Some(i) = covars.iter().position(|v| !v.is_finite()) {
            return Err(HmmError::NonFinite {
                argument: "covars",
                index: i,
            });
        }
        let mut g = Self {
            kind,
            n_states,
            n_mix,
            n_features,
            weights,
            means,
            covars,
            log_norm: vec![0.0; k],
            konst: Vec::new(),
            quad: Vec::new(),
            lin: Vec::new(),
            konst_cm: Vec::new(),
            quad_cm: Vec::new(),
            lin_cm: Vec::new(),
            chol: Vec::new(),
        };
        match kind {
            CovarianceType::Diag => {
                if let Some(i) = g.covars.iter().position(|v| *v <= 0.0) {
                    return Err(HmmError::InvalidArgument {
                        argument: "covars",
                        expected: "finite variances > 0".into(),
                        got: format!("{} at flat index {i}", g.covars[i]),
                    });
                }
                g.konst = vec![0.0; k];
                g.quad = vec![0.0; k * f];
                g.lin = vec![0.0; k * f];
                for c in 0..k {
                    let v = &g.covars[c * f..(c + 1) * f];
                    g.log_norm[c] = g.weights[c].ln()
                        - 0.5 * (f as f64 * LN_2PI + v.iter().map(|x| x.ln()).sum::<f64>());
                    g.konst[c] = g.log_norm[c];
                    for (d, vd) in v.iter().enumerate() {
                        let (iv, mu) = (1.0 / vd, g.means[c * f + d]);
                        g.quad[d * k + c] = -0.5 * iv;
                        g.lin[d * k + c] = iv * mu;
                        g.konst[c] -= 0.5 * iv * mu * mu;
                    }
                }
                // State-major component c = s M + j becomes component-major j stride + s,
                // each component's row padded with zeros to a multiple of 4 states.
                let stride = n_states.next_multiple_of(4);
                let cm = |c: usize| (c % n_mix) * stride + c / n_mix;
                let rows = n_mix * stride;
                g.konst_cm = vec![0.0; rows];
                g.quad_cm = vec![0.0; rows * f];
                g.lin_cm = vec![0.0; rows * f];
                for c in 0..k {
                    g.konst_cm[cm(c)] = g.konst[c];
                    for d in 0..f {
                        g.quad_cm[d * rows + cm(c)] = g.quad[d * k + c];
                        g.lin_cm[d * rows + cm(c)] = g.lin[d * k + c];
                    }
                }
            }
            CovarianceType::Full => {
                g.chol = Vec::with_capacity(k * f * f);
                for c in 0..k {
                    let a = &g.covars[c * f * f..(c + 1) * f * f];
                    let symmetric = (0..f).all(|i| {
                        (0..i).all(|j| {
                            (a[i * f + j] - a[j * f + i]).abs()
                                <= 1e-10 * (a[i * f + i].abs() + a[j * f + j].abs())
                        })
                    });
                    let l = cholesky(a, f).filter(|_| symmetric).ok_or_else(|| {
                        HmmError::InvalidArgument {
                            argument: "covars",
                            expected: "symmetric positive definite matrices".into(),
                            got: format!("component {c} (state {}, mix {})", c / n_mix, c % n_mix),
                        }
                    })?;
                    let log_det: f64 = 2.0 * (0..f).map(|i| l[i * f + i].ln()).sum::<f64>();
                    g.log_norm[c] = g.weights[c].ln() - 0.5 * (f as f64 * LN_2PI + log_det);
                    g.chol.extend(l);
                }
            }
        }
        Ok(g)
    }

    /// The covariance structure.
    pub fn covariance_type(&self) -> CovarianceType {
        self.kind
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

    /// Mixture weights `(n, M)`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Means `(n, M, F)`.
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// Covariances: `(n, M, F)` variances or `(n, M, F, F)` matrices.
    pub fn covars(&self) -> &[f64] {
        &self.covars
    }

    /// Lower Cholesky factor `(F, F)` of component `c`'s covariance (full only; for a
    /// diagonal component, the square roots of its variances on the diagonal).
    pub fn cholesky_factor(&self, c: usize) -> Vec<f64> {
        let f = self.n_features;
        match self.kind {
            CovarianceType::Full => self.chol[c * f * f..(c + 1) * f * f].to_vec(),
            CovarianceType::Diag => {
                let mut l = vec![0.0; f * f];
                for d in 0..f {
                    l[d * f + d] = self.covars[c * f + d].sqrt();
                }
                l
            }
        }
    }

    /// `ln(w_k N(x | mu_k, Sigma_k))` of component `c`.
    #[inline]
    fn component(&self, x: &[f64], c: usize) -> f64 {
        let f = self.n_features;
        let mu = &self.means[c * f..(c + 1) * f];
        match self.kind {
            CovarianceType::Diag => {
                let v = &self.covars[c * f..(c + 1) * f];
                let q: f64 = x
                    .iter()
                    .zip(mu)
                    .zip(v)
                    .map(|((xi, mi), vi)| (xi - mi) * (xi - mi) / vi)
                    .sum();
                self.log_norm[c] - 0.5 * q
            }
            CovarianceType::Full => {
                let l = &self.chol[c * f * f..(c + 1) * f * f];
                // Forward substitution L y = x - mu; q = |y|^2.
                let mut y = [0.0f64; 16];
                let mut heap;
                let y: &mut [f64] = if f <= 16 {
                    &mut y[..f]
                } else {
                    heap = vec![0.0; f];
                    &mut heap
                };
                let mut q = 0.0;
                for i in 0..f {
                    let mut s = x[i] - mu[i];
                    for j in 0..i {
                        s -= l[i * f + j] * y[j];
                    }
                    y[i] = s / l[i * f + i];
                    q += y[i] * y[i];
                }
                self.log_norm[c] - 0.5 * q
            }
        }
    }

    /// `ln(w_k N(x))` of each component of state `s`, into `out` (length `M`).
    pub fn component_log_likelihoods(&self, x: &[f64], s: usize, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate().take(self.n_mix) {
            *o = self.component(x, s * self.n_mix + k);
        }
    }

    /// `ln(w_k N(x))` of all `n M` components at once into `out` (state-major).
    #[inline]
    pub fn all_component_log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let k = self.n_states * self.n_mix;
        match self.kind {
            CovarianceType::Diag => {
                out[..k].copy_from_slice(&self.konst);
                for (d, &xd) in x.iter().enumerate().take(self.n_features) {
                    let x2 = xd * xd;
                    let quad = &self.quad[d * k..(d + 1) * k];
                    let lin = &self.lin[d * k..(d + 1) * k];
                    for ((o, q), l) in out[..k].iter_mut().zip(quad).zip(lin) {
                        *o += q * x2 + l * xd;
                    }
                }
            }
            CovarianceType::Full => {
                for (c, o) in out[..k].iter_mut().enumerate() {
                    *o = self.component(x, c);
                }
            }
        }
    }

    /// Log-likelihoods of one observation under every state's mixture, with a buffer of
    /// length `n M` for the components.
    #[inline]
    pub fn log_likelihoods_with(&self, x: &[f64], out: &mut [f64], comps: &mut [f64]) {
        let m = self.n_mix;
        if self.kind == CovarianceType::Diag {
            let forms = super::vexp::DiagForms {
                m,
                stride: self.n_states.next_multiple_of(4),
                konst: &self.konst_cm,
                quad: &self.quad_cm,
                lin: &self.lin_cm,
            };
            super::vexp::diag_mixture_log_likelihoods(
                &x[..self.n_features],
                &forms,
                &mut out[..self.n_states],
            );
            return;
        }
        self.all_component_log_likelihoods(x, comps);
        if m == 1 {
            out[..self.n_states].copy_from_slice(&comps[..self.n_states]);
            return;
        }
        super::vexp::log_sum_exp_rows(&comps[..self.n_states * m], m, &mut out[..self.n_states]);
    }

    /// Log-likelihood of one observation `x` (length `F`) under every state's mixture,
    /// written to `out` (length `n`), by log-sum-exp over the components.
    pub fn log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let mut comps = vec![0.0; self.n_states * self.n_mix];
        self.log_likelihoods_with(x, out, &mut comps);
    }
}
