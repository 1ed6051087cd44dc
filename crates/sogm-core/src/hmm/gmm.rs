//! Gaussian-mixture emissions with spherical, diagonal, full or tied covariances.
//!
//! Every state has a mixture of `M` components over `F` features. Arrays are row-major:
//! `weights[s, m]`, `means[s, m, f]`, and the covariances in hmmlearn's `GMMHMM` shapes:
//!
//! | [`CovarianceType`] | `covars` | each component's covariance |
//! |---|---|---|
//! | `Spherical` | `[s, m]` | `covars[s, m] I` |
//! | `Diag` | `[s, m, f]` | `diag(covars[s, m, :])` |
//! | `Full` | `[s, m, f, f]` | `covars[s, m]` (symmetric positive definite) |
//! | `Tied` | `[s, f, f]` | `covars[s]`, shared by the components of state `s` |
//!
//! Spherical components are evaluated as diagonal ones and tied components as full ones,
//! so each structure costs what its evaluated form costs; the constraint matters in
//! training, where the M-step estimates the shared parameters (see [`super::train`]).
//!
//! Diagonal components evaluate all `K = n M` log-densities at once from the expanded
//! quadratic form, feature-major so that the loop over components vectorises. The
//! expansion rounds off about `1e-16 mu^2 / v` nats. Where some mean lies that far from
//! zero for its variance (`mu^2 / v > 2^20`, such as a timestamp in seconds with a
//! spread of seconds, where the expansion loses some 70 nats), the forms are taken about
//! the middle of each feature's means instead, and the observations moved by it, at the
//! same speed. Where even that is not accurate (means far apart for their variances),
//! the forms are direct, `ln(w N(x)) = konst + sum_d -0.5 (x_d - mu_d)^2 / v_d`, as
//! hmmlearn evaluates every density, through the same vectorised kernels. Where
//! states share their mixtures (tied emissions, as `BakisHMM(tie="class")` trains them),
//! and at most half the states have one of their own, the per-state log-likelihoods of a
//! block of steps evaluate each distinct mixture once and copy its value to its states
//! (the same bits; Viterbi on three classes of 30 tied states 3x faster), and the forward
//! pass does the same with the component densities (score 16 % faster there). Full
//! components use the Cholesky factor `L` of the covariance: `ln N(x) = -0.5 (F ln 2 pi +
//! 2 sum ln L_ii + |L^-1 (x - mu)|^2)`.

use super::HmmError;

/// `ln(2 pi)`.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// The covariance structure of the components (hmmlearn's `covariance_type`).
///
/// # Example
/// ```
/// use sogm_core::hmm::CovarianceType;
/// let kind = CovarianceType::parse("tied")?;
/// assert_eq!(kind, CovarianceType::Tied);
/// assert_eq!(kind.covars_len(2, 3, 4), Some(2 * 4 * 4)); // one matrix per state
/// assert!(CovarianceType::Spherical.is_diagonal());
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CovarianceType {
    /// One variance per component, the same for every feature.
    Spherical,
    /// One variance per component and feature.
    Diag,
    /// A full symmetric positive definite matrix per component.
    Full,
    /// A full symmetric positive definite matrix per state, shared by its components.
    Tied,
}

impl CovarianceType {
    /// Every structure, in hmmlearn's order.
    pub const ALL: [CovarianceType; 4] = [
        CovarianceType::Spherical,
        CovarianceType::Diag,
        CovarianceType::Full,
        CovarianceType::Tied,
    ];

    /// hmmlearn's spelling (`"spherical"`, `"diag"`, `"full"`, `"tied"`).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::CovarianceType;
    /// for kind in CovarianceType::ALL {
    ///     assert_eq!(CovarianceType::parse(kind.as_str())?, kind);
    /// }
    /// assert_eq!(CovarianceType::Diag.as_str(), "diag");
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn as_str(&self) -> &'static str {
        match self {
            CovarianceType::Spherical => "spherical",
            CovarianceType::Diag => "diag",
            CovarianceType::Full => "full",
            CovarianceType::Tied => "tied",
        }
    }

    /// Parses hmmlearn's spelling.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::CovarianceType;
    /// assert_eq!(CovarianceType::parse("full")?, CovarianceType::Full);
    /// let err = CovarianceType::parse("diagonal").unwrap_err();
    /// assert!(err.to_string().contains("covariance_type"));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn parse(text: &str) -> Result<Self, HmmError> {
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == text)
            .ok_or_else(|| HmmError::InvalidArgument {
                argument: "covariance_type",
                expected: "\"spherical\", \"diag\", \"full\" or \"tied\"".into(),
                got: format!("{text:?}"),
            })
    }

    /// Whether components are evaluated as diagonal Gaussians (spherical, diag) rather
    /// than through a Cholesky factor (full, tied).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::CovarianceType;
    /// assert!(CovarianceType::Diag.is_diagonal() && CovarianceType::Spherical.is_diagonal());
    /// assert!(!CovarianceType::Full.is_diagonal() && !CovarianceType::Tied.is_diagonal());
    /// ```
    pub fn is_diagonal(&self) -> bool {
        matches!(self, CovarianceType::Spherical | CovarianceType::Diag)
    }

    /// Values of one component's covariance in its evaluated form: `F` (spherical,
    /// diag) or `F * F` (full, tied).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::CovarianceType;
    /// assert_eq!(CovarianceType::Spherical.len(3), 3); // evaluated as a diagonal
    /// assert_eq!(CovarianceType::Tied.len(3), 9); // evaluated as a full matrix
    /// ```
    pub fn len(&self, f: usize) -> usize {
        if self.is_diagonal() {
            f
        } else {
            f.saturating_mul(f)
        }
    }

    /// Length of the `covars` array of `n` states with `m` components over `f`
    /// features (see the table in the [module docs](self)); `None` on overflow.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::CovarianceType;
    /// // 90 states, 2 components, 3 features (the W-HMM workload)
    /// assert_eq!(CovarianceType::Spherical.covars_len(90, 2, 3), Some(180));
    /// assert_eq!(CovarianceType::Diag.covars_len(90, 2, 3), Some(540));
    /// assert_eq!(CovarianceType::Full.covars_len(90, 2, 3), Some(1620));
    /// assert_eq!(CovarianceType::Diag.covars_len(usize::MAX, 2, 3), None);
    /// ```
    pub fn covars_len(&self, n: usize, m: usize, f: usize) -> Option<usize> {
        match self {
            CovarianceType::Spherical => n.checked_mul(m),
            CovarianceType::Diag => n.checked_mul(m)?.checked_mul(f),
            CovarianceType::Full => n.checked_mul(m)?.checked_mul(f.checked_mul(f)?),
            CovarianceType::Tied => n.checked_mul(f.checked_mul(f)?),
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
    /// In the shape of `kind` (see the module docs).
    covars: Vec<f64>,
    /// Every component's own covariance in its evaluated form: `(K, F)` variances
    /// (spherical, diag) or `(K, F, F)` matrices (full, tied).
    expanded: Vec<f64>,
    /// Per component: `ln w - 0.5 (F ln 2 pi + ln det)` (diagonal: folded into `konst`).
    log_norm: Vec<f64>,
    /// Diagonal: the quadratic form expanded for all components, feature-major:
    /// `ln(w N(x)) = konst[k] + sum_d (quad[d][k] x_d + lin[d][k]) x_d`.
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
    /// Diagonal, where at most half the states have mixtures of their own (tied
    /// emissions): the forms of the distinct mixtures only, evaluated once per step and
    /// copied to the states that share them.
    distinct: Option<DistinctForms>,
    /// Diagonal: whether the forms are direct, `konst[c] + sum_d quad[d][c] (x_d +
    /// lin[d][c])^2` with `lin = -mu`, instead of expanded. The expanded forms add
    /// `mu^2 / v` to the constant and take it off again through the linear term, which
    /// loses about `1e-16 mu^2 / v` nats; where that could exceed `1e-10` even about the
    /// centre, the forms are direct, as hmmlearn evaluates every density.
    direct: bool,
    /// Diagonal: the point the expanded forms are taken about, where they are accurate
    /// about it but not about zero (means far from zero but near each other, such as
    /// timestamps); observations are moved by it before they are evaluated.
    centre: Option<Vec<f64>>,
}

/// The largest `mu^2 / v` of a diagonal component evaluated by the expanded forms: its
/// rounding then stays below `2^20 * 2^-53`, about `1e-10` nats.
const EXPANDED_FORM_LIMIT: f64 = 1_048_576.0;

/// The component-major forms of a set of distinct mixtures, and which one each state has.
#[derive(Debug, Clone, PartialEq)]
struct DistinctForms {
    /// Distinct mixtures.
    n: usize,
    /// The distinct mixture of every state.
    of_state: Vec<u32>,
    konst_cm: Vec<f64>,
    quad_cm: Vec<f64>,
    lin_cm: Vec<f64>,
    /// The same forms state-major, as `Gmm::konst`, `quad` and `lin` lay them out, for
    /// the component densities of the forward pass.
    konst: Vec<f64>,
    quad: Vec<f64>,
    lin: Vec<f64>,
}

/// The expanded quadratic forms `konst[c] + sum_d (quad[d K + c] x_d + lin[d K + c]) x_d`
/// of `K = konst.len()` components into `out[..K]`, feature by feature in order. In
/// Horner's form, because `quad x^2 + lin x` is `-inf + inf = NaN` once `x` is so large
/// that both products overflow; `(quad x + lin) x` is then `-inf`, the density's limit.
/// Direct forms (`direct`): `konst[c] + sum_d (quad z) z` with `z = x_d + lin[d K + c]`.
#[inline(always)]
fn diag_forms(forms: [&[f64]; 3], direct: bool, x: &[f64], f: usize, out: &mut [f64]) {
    let [konst, quad, lin] = forms;
    let k = konst.len();
    out[..k].copy_from_slice(konst);
    for (d, &xd) in x.iter().enumerate().take(f) {
        let rows = d * k..(d + 1) * k;
        super::vexp::add_feature_terms(&mut out[..k], &quad[rows.clone()], &lin[rows], xd, direct);
    }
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
    /// Mixtures with diagonal covariances (`vars`: `(n, M, F)`; `weights`: `(n, M)`,
    /// `means`: `(n, M, F)`, all row-major).
    ///
    /// # Errors
    /// See [`Gmm::new`].
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// // One state, two components in one feature: an even mixture of N(-1, 0.5) and N(1, 0.5).
    /// let g = Gmm::diag(1, 2, 1, vec![0.5, 0.5], vec![-1.0, 1.0], vec![0.5, 0.5])?;
    /// assert_eq!((g.n_states(), g.n_mix(), g.n_features()), (1, 2, 1));
    /// assert!(Gmm::diag(1, 2, 1, vec![0.5, 0.6], vec![-1.0, 1.0], vec![0.5, 0.5]).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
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
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let correlated = vec![1.0, 0.8, 0.8, 1.0]; // one state, one component, two features
    /// assert!(Gmm::full(1, 1, 2, vec![1.0], vec![0.0, 0.0], correlated).is_ok());
    /// let not_definite = vec![1.0, 2.0, 2.0, 1.0];
    /// assert!(Gmm::full(1, 1, 2, vec![1.0], vec![0.0, 0.0], not_definite).is_err());
    /// ```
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
    /// variances that are not positive or that doubles cannot evaluate a Gaussian with
    /// (`1 / v` overflows: subnormal variances), full covariances
    /// that are not symmetric positive definite.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{CovarianceType, Gmm};
    /// // two states, one spherical component each over two features
    /// let g = Gmm::new(CovarianceType::Spherical, 2, 1, 2, vec![1.0, 1.0], vec![0.0, 0.0, 3.0, 3.0], vec![1.0, 4.0])?;
    /// assert_eq!(g.component_covars(), [1.0, 1.0, 4.0, 4.0]); // repeated over the features
    /// // a covariance that is not positive definite is refused
    /// let bad = Gmm::new(CovarianceType::Full, 1, 1, 2, vec![1.0], vec![0.0, 0.0], vec![1.0, 2.0, 2.0, 1.0]);
    /// assert!(bad.is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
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
        k.checked_mul(cl).ok_or_else(too_large)?;
        let covars_len = kind.covars_len(n_states, n_mix, f).ok_or_else(too_large)?;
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
        // Each component's own covariance: spherical variances repeated over the
        // features, tied matrices repeated over the components.
        let expanded = match kind {
            CovarianceType::Diag | CovarianceType::Full => covars.clone(),
            CovarianceType::Spherical => covars
                .iter()
                .flat_map(|&v| std::iter::repeat_n(v, f))
                .collect(),
            CovarianceType::Tied => {
                // n M F F values from n F F: refused, not aborted, when it does not fit.
                let mut v = Vec::new();
                v.try_reserve_exact(k * cl).map_err(|_| too_large())?;
                for c in covars.chunks_exact(f * f) {
                    for _ in 0..n_mix {
                        v.extend_from_slice(c);
                    }
                }
                v
            }
        };
        let mut g = Self {
            kind,
            n_states,
            n_mix,
            n_features,
            weights,
            means,
            covars,
            expanded,
            log_norm: vec![0.0; k],
            konst: Vec::new(),
            quad: Vec::new(),
            lin: Vec::new(),
            konst_cm: Vec::new(),
            quad_cm: Vec::new(),
            lin_cm: Vec::new(),
            chol: Vec::new(),
            distinct: None,
            direct: false,
            centre: None,
        };
        if kind.is_diagonal() {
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
                let v = &g.expanded[c * f..(c + 1) * f];
                g.log_norm[c] = g.weights[c].ln()
                    - 0.5 * (f as f64 * LN_2PI + v.iter().map(|x| x.ln()).sum::<f64>());
                for (d, vd) in v.iter().enumerate() {
                    // A subnormal variance (1 / v overflows) makes every density's
                    // quadratic form infinite and its evaluation NaN: such a Gaussian
                    // cannot be evaluated in doubles. (A mean huge for its variance can:
                    // its forms are taken about the means' centre, or kept direct.)
                    if !(1.0 / vd).is_finite() {
                        return Err(HmmError::InvalidArgument {
                            argument: "covars",
                            expected: "variances whose Gaussian doubles can evaluate \
                                (1 / v finite)"
                                .into(),
                            got: format!(
                                "variance {vd:e} (state {}, mix {}, feature {d})",
                                c / n_mix,
                                c % n_mix
                            ),
                        });
                    }
                }
            }
            if !g.expand_about(&vec![0.0; f]) {
                // About the middle of the means of each feature instead of zero: accurate
                // where the means lie near each other, however far from zero.
                let centre: Vec<f64> = (0..f)
                    .map(|d| {
                        let of_feature = (0..k).map(|c| g.means[c * f + d]);
                        let lo = of_feature.clone().fold(f64::INFINITY, f64::min);
                        let hi = of_feature.fold(f64::NEG_INFINITY, f64::max);
                        lo / 2.0 + hi / 2.0
                    })
                    .collect();
                if g.expand_about(&centre) {
                    g.centre = Some(centre);
                } else {
                    g.direct_forms();
                }
            }
            let all: Vec<usize> = (0..n_states).collect();
            (g.konst_cm, g.quad_cm, g.lin_cm) = g.component_major_forms(&all);
            // States whose forms have the same bits have the same mixture.
            let mut first: std::collections::HashMap<Vec<u64>, u32> = Default::default();
            let mut reps = Vec::new();
            let of_state: Vec<u32> = (0..n_states)
                .map(|s| {
                    let mut key = Vec::with_capacity(n_mix * (1 + 2 * f));
                    for c in s * n_mix..(s + 1) * n_mix {
                        key.push(g.konst[c].to_bits());
                        for d in 0..f {
                            key.push(g.quad[d * k + c].to_bits());
                            key.push(g.lin[d * k + c].to_bits());
                        }
                    }
                    *first.entry(key).or_insert_with(|| {
                        reps.push(s);
                        (reps.len() - 1) as u32
                    })
                })
                .collect();
            if 2 * reps.len() <= n_states {
                let (konst_cm, quad_cm, lin_cm) = g.component_major_forms(&reps);
                let (konst, quad, lin) =
                    g.forms_of(&reps, reps.len() * n_mix, |i, j| i * n_mix + j);
                g.distinct = Some(DistinctForms {
                    n: reps.len(),
                    of_state,
                    konst_cm,
                    quad_cm,
                    lin_cm,
                    konst,
                    quad,
                    lin,
                });
            }
        } else {
            g.chol = Vec::new();
            g.chol
                .try_reserve_exact(k * f * f)
                .map_err(|_| too_large())?;
            for c in 0..k {
                let a = &g.expanded[c * f * f..(c + 1) * f * f];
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
                        got: if kind == CovarianceType::Tied {
                            format!("the matrix of state {}", c / n_mix)
                        } else {
                            format!("component {c} (state {}, mix {})", c / n_mix, c % n_mix)
                        },
                    }
                })?;
                let log_det: f64 = 2.0 * (0..f).map(|i| l[i * f + i].ln()).sum::<f64>();
                g.log_norm[c] = g.weights[c].ln() - 0.5 * (f as f64 * LN_2PI + log_det);
                g.chol.extend(l);
            }
        }
        Ok(g)
    }

    /// The covariance structure.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{CovarianceType, Gmm};
    /// let g = Gmm::diag(1, 1, 2, vec![1.0], vec![0.0, 0.0], vec![1.0, 1.0])?;
    /// assert_eq!(g.covariance_type(), CovarianceType::Diag);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn covariance_type(&self) -> CovarianceType {
        self.kind
    }

    /// Number of states.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let g = Gmm::diag(3, 1, 2, vec![1.0; 3], vec![0.0; 6], vec![1.0; 6])?;
    /// assert_eq!(g.n_states(), 3);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Components per mixture.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// // 3 states of 2 components over 1 feature
    /// let g = Gmm::diag(3, 2, 1, vec![0.5; 6], vec![0.0; 6], vec![1.0; 6])?;
    /// assert_eq!((g.n_states(), g.n_mix(), g.n_features()), (3, 2, 1));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn n_mix(&self) -> usize {
        self.n_mix
    }

    /// Features per observation.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let g = Gmm::diag(1, 1, 3, vec![1.0], vec![0.0; 3], vec![1.0; 3])?;
    /// assert_eq!(g.n_features(), 3); // the SOGM's three layers
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Mixture weights `(n, M)`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let g = Gmm::diag(1, 2, 1, vec![0.25, 0.75], vec![-1.0, 1.0], vec![1.0, 2.0])?;
    /// assert_eq!((g.weights(), g.means(), g.covars()), (&[0.25, 0.75][..], &[-1.0, 1.0][..], &[1.0, 2.0][..]));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Means `(n, M, F)`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// // (n, M, F) = (1, 1, 3): one mean of three features
    /// let g = Gmm::diag(1, 1, 3, vec![1.0], vec![0.1, 0.2, 0.3], vec![1.0; 3])?;
    /// assert_eq!(g.means(), [0.1, 0.2, 0.3]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn means(&self) -> &[f64] {
        &self.means
    }

    /// Covariances in the shape of [`Gmm::covariance_type`]: `(n, M)`, `(n, M, F)`,
    /// `(n, M, F, F)` or `(n, F, F)` (see the [module docs](self)).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{CovarianceType, Gmm};
    /// // tied: one (F, F) matrix per state, shared by its two components
    /// let g = Gmm::new(CovarianceType::Tied, 1, 2, 2, vec![0.5, 0.5], vec![0.0; 4], vec![2.0, 0.5, 0.5, 1.0])?;
    /// assert_eq!(g.covars().len(), 4);
    /// assert_eq!(g.component_covars().len(), 8); // repeated for each component
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn covars(&self) -> &[f64] {
        &self.covars
    }

    /// Every component's own covariance, `(n M, F)` variances (spherical, diag) or
    /// `(n M, F, F)` matrices (full, tied): spherical variances repeated over the
    /// features, tied matrices over the components.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{CovarianceType, Gmm};
    /// let g = Gmm::new(CovarianceType::Tied, 1, 2, 1, vec![0.5, 0.5], vec![-1.0, 1.0], vec![3.0])?;
    /// assert_eq!(g.component_covars(), [3.0, 3.0]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn component_covars(&self) -> &[f64] {
        &self.expanded
    }

    /// Lower Cholesky factor `(F, F)` of component `c`'s covariance (for a diagonal
    /// component, the square roots of its variances on the diagonal).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let full = Gmm::full(1, 1, 2, vec![1.0], vec![0.0; 2], vec![4.0, 2.0, 2.0, 5.0])?;
    /// assert_eq!(full.cholesky_factor(0), [2.0, 0.0, 1.0, 2.0]); // L L^T = [[4, 2], [2, 5]]
    /// let diag = Gmm::diag(1, 1, 2, vec![1.0], vec![0.0; 2], vec![4.0, 9.0])?;
    /// assert_eq!(diag.cholesky_factor(0), [2.0, 0.0, 0.0, 3.0]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn cholesky_factor(&self, c: usize) -> Vec<f64> {
        let f = self.n_features;
        if self.kind.is_diagonal() {
            let mut l = vec![0.0; f * f];
            for d in 0..f {
                l[d * f + d] = self.expanded[c * f + d].sqrt();
            }
            l
        } else {
            self.chol[c * f * f..(c + 1) * f * f].to_vec()
        }
    }

    /// Fills the diagonal expanded forms about `centre` (per feature): those of
    /// `x - centre` under means `mu - centre`. Whether they are accurate (every
    /// `(mu - centre)^2 / v` within [`EXPANDED_FORM_LIMIT`]).
    fn expand_about(&mut self, centre: &[f64]) -> bool {
        let (f, k) = (self.n_features, self.n_states * self.n_mix);
        let mut accurate = true;
        for c in 0..k {
            self.konst[c] = self.log_norm[c];
            for (d, centre_d) in centre.iter().enumerate().take(f) {
                let (iv, mu) = (
                    1.0 / self.expanded[c * f + d],
                    self.means[c * f + d] - centre_d,
                );
                self.quad[d * k + c] = -0.5 * iv;
                self.lin[d * k + c] = iv * mu;
                self.konst[c] -= 0.5 * iv * mu * mu;
                accurate &= iv * mu * mu <= EXPANDED_FORM_LIMIT;
            }
        }
        accurate
    }

    /// Fills the diagonal forms in their direct form: the constant `ln w - 0.5 (F ln 2 pi
    /// + ln det)`, `quad = -0.5 / v` and `lin = -mu`.
    fn direct_forms(&mut self) {
        let (f, k) = (self.n_features, self.n_states * self.n_mix);
        for c in 0..k {
            self.konst[c] = self.log_norm[c];
            for d in 0..f {
                self.quad[d * k + c] = -0.5 / self.expanded[c * f + d];
                self.lin[d * k + c] = -self.means[c * f + d];
            }
        }
        self.direct = true;
    }

    /// `eval` of the first `F` values of `x`, moved by the centre of the expanded forms
    /// if they have one (on the stack for up to 16 features); of `x` itself otherwise.
    #[inline(always)]
    fn about_centre<R>(&self, x: &[f64], eval: impl FnOnce(&[f64]) -> R) -> R {
        let Some(centre) = &self.centre else {
            return eval(x);
        };
        let f = self.n_features;
        let mut buf = [0.0; 16];
        let mut heap;
        let moved: &mut [f64] = if f <= buf.len() {
            &mut buf[..f]
        } else {
            heap = vec![0.0; f];
            &mut heap
        };
        for ((m, v), c) in moved.iter_mut().zip(x).zip(centre) {
            *m = v - c;
        }
        eval(moved)
    }

    /// `ln(w_k N(x | mu_k, Sigma_k))` of component `c`.
    #[inline]
    fn component(&self, x: &[f64], c: usize) -> f64 {
        let f = self.n_features;
        let mu = &self.means[c * f..(c + 1) * f];
        if self.kind.is_diagonal() {
            let v = &self.expanded[c * f..(c + 1) * f];
            let q: f64 = x
                .iter()
                .zip(mu)
                .zip(v)
                .map(|((xi, mi), vi)| (xi - mi) * (xi - mi) / vi)
                .sum();
            self.log_norm[c] - 0.5 * q
        } else {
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

    /// `ln(w_k N(x))` of each component of state `s`, into `out` (length `M`).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let g = Gmm::diag(1, 2, 1, vec![0.5, 0.5], vec![0.0, 2.0], vec![1.0, 1.0])?;
    /// let mut out = [0.0; 2];
    /// g.component_log_likelihoods(&[0.0], 0, &mut out);
    /// let ln_n0 = -0.5 * (2.0 * std::f64::consts::PI).ln(); // ln N(0 | 0, 1)
    /// assert!((out[0] - (0.5f64.ln() + ln_n0)).abs() < 1e-12);
    /// assert!((out[1] - (0.5f64.ln() + ln_n0 - 2.0)).abs() < 1e-12);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn component_log_likelihoods(&self, x: &[f64], s: usize, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate().take(self.n_mix) {
            *o = self.component(x, s * self.n_mix + k);
        }
    }

    /// Where states share their diagonal mixtures (at most half the states have one of
    /// their own): the number of distinct mixtures and the distinct mixture of each state.
    pub(crate) fn shared_mixtures(&self) -> Option<(usize, &[u32])> {
        self.distinct.as_ref().map(|d| (d.n, &d.of_state[..]))
    }

    /// [`Self::all_component_log_likelihoods`] of the distinct mixtures of
    /// [`Self::shared_mixtures`] (`out` of length `distinct M`, mixture-major): the
    /// same operations as for each of their states, so the same bits.
    #[inline(always)]
    pub(crate) fn distinct_component_log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let d = self.distinct.as_ref().expect("shared mixtures");
        self.about_centre(x, |x| {
            diag_forms(
                [&d.konst, &d.quad, &d.lin],
                self.direct,
                x,
                self.n_features,
                out,
            );
        });
    }

    /// `ln(w_k N(x))` of all `n M` components at once into `out` (state-major).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// // two states of two components: all four values, state-major
    /// let g = Gmm::diag(2, 2, 1, vec![0.5; 4], vec![0.0, 1.0, 2.0, 3.0], vec![1.0; 4])?;
    /// let (mut all, mut one) = ([0.0; 4], [0.0; 2]);
    /// g.all_component_log_likelihoods(&[1.5], &mut all);
    /// g.component_log_likelihoods(&[1.5], 1, &mut one);
    /// assert!((all[2] - one[0]).abs() < 1e-12 && (all[3] - one[1]).abs() < 1e-12);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    #[inline(always)]
    pub fn all_component_log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        if self.kind.is_diagonal() {
            let forms = [&self.konst[..], &self.quad, &self.lin];
            self.about_centre(x, |x| {
                diag_forms(forms, self.direct, x, self.n_features, out)
            });
        } else {
            let k = self.n_states * self.n_mix;
            for (c, o) in out[..k].iter_mut().enumerate() {
                *o = self.component(x, c);
            }
        }
    }

    /// The diagonal forms of the mixtures of `states`, component-major: component `j` of
    /// the `i`-th state listed at `j stride + i`, each component's row padded with zeros
    /// to a multiple of 4 states (`(M, stride)` and `(F, M, stride)`).
    fn component_major_forms(&self, states: &[usize]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let stride = states.len().next_multiple_of(4);
        self.forms_of(states, self.n_mix * stride, |i, j| j * stride + i)
    }

    /// The diagonal forms of component `j` of the `i`-th state of `states` at `at(i, j)`
    /// of rows of `rows` values (`(rows,)` and `(F, rows)`, zeros elsewhere).
    fn forms_of(
        &self,
        states: &[usize],
        rows: usize,
        at: impl Fn(usize, usize) -> usize,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (m, f, k) = (self.n_mix, self.n_features, self.n_states * self.n_mix);
        let (mut konst, mut quad, mut lin) =
            (vec![0.0; rows], vec![0.0; rows * f], vec![0.0; rows * f]);
        for (i, &s) in states.iter().enumerate() {
            for j in 0..m {
                let (c, at) = (s * m + j, at(i, j));
                konst[at] = self.konst[c];
                for d in 0..f {
                    quad[d * rows + at] = self.quad[d * k + c];
                    lin[d * rows + at] = self.lin[d * k + c];
                }
            }
        }
        (konst, quad, lin)
    }

    /// Log-likelihoods of one observation under every state's mixture, with a buffer of
    /// length `n M` for the components.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let g = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![0.0, 1.0], vec![1.0, 1.0])?;
    /// let (mut out, mut comps) = ([0.0; 2], [0.0; 2]); // comps: n M values, reused step to step
    /// for x in [0.0, 1.0] {
    ///     g.log_likelihoods_with(&[x], &mut out, &mut comps);
    ///     assert!((out[0] - out[1] - (1.0 - 2.0 * x) / 2.0).abs() < 1e-12);
    /// }
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    #[inline]
    pub fn log_likelihoods_with(&self, x: &[f64], out: &mut [f64], comps: &mut [f64]) {
        let (n, f) = (self.n_states, self.n_features);
        self.block_log_likelihoods_with(&x[..f], &mut out[..n], comps);
    }

    /// Log-likelihoods of a block of observations (`x` holds `B` steps of `F` features,
    /// `out` `B n` values, step-major) under every state's mixture, with a buffer of at
    /// least `B n M` values for the components. The same bits as
    /// [`Self::log_likelihoods_with`] step by step; diagonal mixtures of two components
    /// run the block's exponentials and logarithms in one loop.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// let g = Gmm::diag(2, 2, 1, vec![0.5; 4], vec![0.0, 1.0, 2.0, 3.0], vec![1.0; 4])?;
    /// let x = [0.0, 0.7, 2.5]; // three steps of one feature
    /// let (mut block, mut comps) = (vec![0.0; 3 * 2], vec![0.0; 3 * 2 * 2]);
    /// g.block_log_likelihoods_with(&x, &mut block, &mut comps);
    /// let mut one = [0.0; 2];
    /// for (t, xt) in x.iter().enumerate() {
    ///     g.log_likelihoods(&[*xt], &mut one);
    ///     assert_eq!(&block[t * 2..t * 2 + 2], &one); // the same bits
    /// }
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    #[inline]
    pub fn block_log_likelihoods_with(&self, x: &[f64], out: &mut [f64], comps: &mut [f64]) {
        let (m, n, f) = (self.n_mix, self.n_states, self.n_features);
        // Expanded forms about a centre read the block moved by it.
        let moved: Vec<f64>;
        let x = match &self.centre {
            None => x,
            Some(centre) => {
                moved = x
                    .chunks_exact(f)
                    .flat_map(|xt| xt.iter().zip(centre).map(|(v, c)| v - c))
                    .collect();
                &moved
            }
        };
        if let Some(d) = &self.distinct {
            // Each distinct mixture once (the same operations as for every state, so the
            // same bits), then copied to its states. At most n / 2 distinct mixtures:
            // their values and the kernel's scratch fit in the `n M` per step of `comps`.
            let steps = out.len() / n;
            let (once, scratch) = comps.split_at_mut(steps * d.n);
            let forms = super::vexp::DiagForms {
                m,
                direct: self.direct,
                stride: d.n.next_multiple_of(4),
                konst: &d.konst_cm,
                quad: &d.quad_cm,
                lin: &d.lin_cm,
            };
            super::vexp::diag_mixture_log_likelihoods(x, &forms, d.n, once, scratch);
            for (o, v) in out.chunks_exact_mut(n).zip(once.chunks_exact(d.n)) {
                for (o, &i) in o.iter_mut().zip(&d.of_state) {
                    *o = v[i as usize];
                }
            }
            return;
        }
        if self.kind.is_diagonal() {
            let forms = super::vexp::DiagForms {
                m,
                direct: self.direct,
                stride: n.next_multiple_of(4),
                konst: &self.konst_cm,
                quad: &self.quad_cm,
                lin: &self.lin_cm,
            };
            super::vexp::diag_mixture_log_likelihoods(x, &forms, n, out, comps);
            return;
        }
        for (xt, o) in x.chunks_exact(f).zip(out.chunks_exact_mut(n)) {
            self.all_component_log_likelihoods(xt, comps);
            if m == 1 {
                o.copy_from_slice(&comps[..n]);
            } else {
                super::vexp::log_sum_exp_rows(&comps[..n * m], m, o);
            }
        }
    }

    /// Log-likelihood of one observation `x` (length `F`) under every state's mixture,
    /// written to `out` (length `n`), by log-sum-exp over the components.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::Gmm;
    /// // an even mixture of N(-1, 1) and N(1, 1), at x = 1
    /// let g = Gmm::diag(1, 2, 1, vec![0.5, 0.5], vec![-1.0, 1.0], vec![1.0, 1.0])?;
    /// let mut ll = [0.0];
    /// g.log_likelihoods(&[1.0], &mut ll);
    /// let n = |z: f64| (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
    /// assert!((ll[0] - (0.5 * n(2.0) + 0.5 * n(0.0)).ln()).abs() < 1e-12);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let mut comps = vec![0.0; self.n_states * self.n_mix];
        self.log_likelihoods_with(x, out, &mut comps);
    }
}
