//! Baum–Welch (EM) training over many sequences.
//!
//! **E-step.** For each sequence, the scaled forward–backward pass gives the state
//! posteriors `gamma_t(i)` and the edge posteriors `xi_t(i, j)` (only over stored edges,
//! so structural zeros stay exactly zero), and each state's mixture splits `gamma_t(i)`
//! over its components. Sequences are processed in parallel with the `rayon` feature; the
//! per-sequence statistics are then summed in sequence order, so the result does not
//! depend on the number of threads.
//!
//! **M-step** (each group only if its letter is in [`ParamSet`]):
//!
//! - `s`: `pi_i ∝ max(gamma_0(i) + a - 1, 0)` with the Dirichlet prior `a`
//!   (`startprob_prior`);
//! - `t`: `a_ij ∝ max(sum_t xi_t(i, j) + a - 1, 0)` over the stored edges of row `i`;
//! - `w`: `w_ik = (R_ik + a - 1) / (R_i + M (a - 1))`, `R_ik` the component's summed
//!   responsibility (negative values clipped to 0);
//! - `m`: `mu_ik = sum_t r_t x_t / R_ik`;
//! - `c`: `var_ik = sum_t r_t (x_t - mu_ik)^2 / R_ik` (full: the weighted scatter
//!   matrix; spherical: the mean of the diagonal variances over the features; tied: the
//!   components' scatter matrices summed and divided by `R_i`), centred on the **new**
//!   means (the standard update), then floored at `min_covar` (full and tied: every
//!   eigenvalue raised to at least `min_covar`). hmmlearn's `GMMHMM` centres on the
//!   means of the previous iteration instead; both converge to the same fixed points, but
//!   single steps differ.
//!
//! The emission statistics are sums of `x - mu` and of `(x - mu)^2` (or the outer
//! products) about each component's current mean `mu` ([`SufficientStats::means`]), not
//! about zero: sums about zero lose the spread of data far from zero for it, so that for
//! timestamps in seconds (`1.7e9`, a spread of seconds) the covariances came out
//! thousands off, and for means a million apart with a spread of `1e-3` every digit was
//! lost. About the means the rounding is that of the spread itself, wherever the data
//! lie, in [`Hmm::fit`] and in [`Hmm::expectation`] with [`Hmm::maximize`] alike. The
//! M-step moves the new means back (`mu + sum (x - mu) / R`) and centres the
//! covariances from the same sums. Statistics pooled over tied states whose means differ
//! are first moved to one point.
//!
//! A row, state or component that received no responsibility keeps its previous
//! parameters, so a model never becomes NaN. With emission tying (`tie`), the statistics
//! of all states of a group are pooled and every state of the group gets the same mixture.

use std::ops::ControlFlow;

use super::backward::TransitionSums;
use super::emission_stats::DiagEmissionStats;
use super::{CovarianceType, Gmm, Hmm, HmmError};

/// Which parameter groups EM updates (or initialises), in hmmlearn's letters: `s` start
/// probabilities, `t` transitions, `m` means, `c` covariances, `w` mixture weights.
///
/// # Example
/// ```
/// use sogm_core::hmm::{Gmm, Hmm, ParamSet, TrainOptions, Transitions};
/// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 0, 0.5), (1, 1, 0.5)])?;
/// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-0.5, 0.5], vec![1.0, 1.0])?;
/// let mut hmm = Hmm::new(vec![0.5, 0.5], t, e)?;
/// let x: Vec<f64> = (0..100).map(|i| if (i / 10) % 2 == 0 { -2.0 } else { 2.0 }).collect();
/// // the protocol's "st": train start and transitions, keep the hand-chosen emissions
/// let opts = TrainOptions { params: ParamSet::parse("st")?, ..TrainOptions::default() };
/// hmm.fit(&[&x], &opts)?;
/// assert_eq!(hmm.emissions().means(), [-0.5, 0.5]);
/// assert!(hmm.transitions().prob(0, 0) > 0.8);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamSet {
    /// `s`
    pub start: bool,
    /// `t`
    pub trans: bool,
    /// `m`
    pub means: bool,
    /// `c`
    pub covars: bool,
    /// `w`
    pub weights: bool,
}

impl ParamSet {
    /// Every group (`"stmcw"`).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::ParamSet;
    /// assert_eq!(ParamSet::all(), ParamSet::parse("stmcw")?);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn all() -> Self {
        Self {
            start: true,
            trans: true,
            means: true,
            covars: true,
            weights: true,
        }
    }

    /// Parses letters from `"stmcw"`.
    ///
    /// # Example
    /// ```
    /// let p = sogm_core::hmm::ParamSet::parse("mc")?;
    /// assert!(p.means && p.covars && !p.start);
    /// assert!(sogm_core::hmm::ParamSet::parse("x").is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn parse(letters: &str) -> Result<Self, HmmError> {
        if let Some(c) = letters.chars().find(|c| !"stmcw".contains(*c)) {
            return Err(HmmError::InvalidArgument {
                argument: "params",
                expected: "letters from \"stmcw\"".into(),
                got: format!("{letters:?} (with {c:?})"),
            });
        }
        Ok(Self {
            start: letters.contains('s'),
            trans: letters.contains('t'),
            means: letters.contains('m'),
            covars: letters.contains('c'),
            weights: letters.contains('w'),
        })
    }
}

/// Conjugate priors of the emissions, hmmlearn's `means_prior`, `means_weight`,
/// `covars_prior` and `covars_weight`: with them the M-step gives MAP estimates.
///
/// For component `k` of state `i` with responsibility sum `R`, weighted sums `S1 = sum r
/// x` and `S2 = sum r x x^T`, the updates are hmmlearn `GaussianHMM`'s:
///
/// - `mu = (w_m mu_0 + S1) / (w_m + R)`;
/// - diag: `var = (c_0 + w_m (mu - mu_0)^2 + S2 - 2 mu S1 + mu^2 R) / max(max(w_c - 1, 0)
///   + R, 1e-5)` per feature; spherical: the mean of that over the features;
/// - full: `C = (Psi + w_m (mu - mu_0)(mu - mu_0)^T + S2 - S1 mu^T - mu S1^T + mu mu^T R) /
///   (max(w_c - F, 0) + R)`; tied: the numerators of the state's components summed over
///   one `Psi`, divided by `max(w_c - F, 0) + R_i` (with a shared covariance, over all
///   states, with the prior of state 0);
///
/// then the `min_covar` floor. `w_m = 0`, `c_0 = Psi = 0`, `w_c = 1` give the maximum
/// likelihood update.
///
/// # Example
/// ```
/// use sogm_core::hmm::{EmissionPriors, Gmm, Hmm, TrainOptions, Transitions};
/// let t = Transitions::from_edges(1, &[(0, 0, 1.0)])?;
/// let hmm = Hmm::new(vec![1.0], t, Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?)?;
/// let x = vec![4.0; 10]; // ten steps at 4
/// // a prior mean 0 worth ten pseudo-steps pulls the estimate halfway
/// let priors = EmissionPriors {
///     means_prior: vec![0.0],
///     means_weight: vec![10.0],
///     covars_prior: vec![0.0],
///     covars_weight: vec![1.0],
/// };
/// let mut map = hmm.clone();
/// map.fit(&[&x], &TrainOptions { n_iter: 1, priors: Some(priors), ..TrainOptions::default() })?;
/// let mut ml = hmm.clone();
/// ml.fit(&[&x], &TrainOptions { n_iter: 1, ..TrainOptions::default() })?;
/// assert!((map.emissions().means()[0] - 2.0).abs() < 1e-9);
/// assert!((ml.emissions().means()[0] - 4.0).abs() < 1e-9);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct EmissionPriors {
    /// Prior means `mu_0`, `(n, M, F)`.
    pub means_prior: Vec<f64>,
    /// Pseudo-counts `w_m` of the prior means, `(n, M)`, each `>= 0`.
    pub means_weight: Vec<f64>,
    /// Prior scatter `c_0` / `Psi`, in the shape of the model's `covars`.
    pub covars_prior: Vec<f64>,
    /// Degrees of freedom `w_c`, `(n, M)` (tied: `(n,)`).
    pub covars_weight: Vec<f64>,
}

/// Settings of [`Hmm::fit`].
///
/// # Example
/// ```
/// use sogm_core::hmm::{Gmm, Hmm, TrainOptions, Transitions};
/// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 0, 0.5), (1, 1, 0.5)])?;
/// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-0.5, 0.5], vec![1.0; 2])?;
/// let mut hmm = Hmm::new(vec![0.5, 0.5], t, e)?;
/// let x: Vec<f64> = (0..60).map(|i| if i < 30 { -1.0 } else { 1.0 }).collect();
/// let opts = TrainOptions { n_iter: 50, tol: 1e-6, min_covar: 0.05, ..TrainOptions::default() };
/// let report = hmm.fit(&[&x], &opts)?;
/// assert!(report.converged && report.history.len() < 50);
/// assert!(hmm.emissions().covars().iter().all(|&v| v >= 0.05)); // the floor holds
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    /// Most EM iterations.
    pub n_iter: usize,
    /// Stop when the log-likelihood improves by less than this.
    pub tol: f64,
    /// Groups to update.
    pub params: ParamSet,
    /// Dirichlet prior of the start probabilities (1: none).
    pub startprob_prior: f64,
    /// Dirichlet prior of every transition row (1: none).
    pub transmat_prior: f64,
    /// Dirichlet prior of the mixture weights (1: none).
    pub weights_prior: f64,
    /// Floor of every variance after each M-step.
    pub min_covar: f64,
    /// Emission tying: `tie[state]` is the state's group; `None` ties nothing.
    pub tie: Option<Vec<usize>>,
    /// One covariance matrix shared by every state and component (hmmlearn
    /// `GaussianHMM`'s `"tied"`): the scatter matrices of all of them pooled. Needs full
    /// or tied covariances, no `tie` groups, and covariances that are already all equal.
    pub shared_covariance: bool,
    /// Priors of the means and covariances (`None`: maximum likelihood).
    pub priors: Option<EmissionPriors>,
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            n_iter: 10,
            tol: 1e-2,
            params: ParamSet::all(),
            startprob_prior: 1.0,
            transmat_prior: 1.0,
            weights_prior: 1.0,
            min_covar: 1e-3,
            tie: None,
            shared_covariance: false,
            priors: None,
        }
    }
}

/// Expected sufficient statistics of sequences under a model.
///
/// # Example
/// ```
/// use sogm_core::hmm::{Gmm, Hmm, Transitions};
/// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 0, 0.5), (1, 1, 0.5)])?;
/// let hmm = Hmm::new(vec![0.5, 0.5], t, Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![0.5; 2])?)?;
/// let x = [-1.0, -1.1, 0.9, 1.0];
/// let s = hmm.sequence_stats(&x)?;
/// // the expected visits sum to the sequence length, the expected transitions to T - 1
/// assert!((s.post.iter().sum::<f64>() - 4.0).abs() < 1e-9);
/// assert!((s.trans.iter().sum::<f64>() - 3.0).abs() < 1e-9);
/// assert!((s.log_likelihood - hmm.score(&x)?).abs() < 1e-9);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SufficientStats {
    /// Summed log-likelihood of the sequences.
    pub log_likelihood: f64,
    /// `sum gamma_0(i)`, `(n,)`.
    pub start: Vec<f64>,
    /// `sum_t xi_t(e)` per stored edge, in edge order.
    pub trans: Vec<f64>,
    /// `sum_t gamma_t(i)`, `(n,)`.
    pub post: Vec<f64>,
    /// Summed component responsibilities, `(n, M)`.
    pub post_mix: Vec<f64>,
    /// Responsibility-weighted sums of `x - mu` (`mu` the component's mean in
    /// [`means`](Self::means)), `(n, M, F)`.
    pub sum_x: Vec<f64>,
    /// Responsibility-weighted sums of `(x - mu)^2`, `(n, M, F)` (diagonal covariances),
    /// or of the outer products `(x - mu)(x - mu)^T`, `(n, M, F, F)` (full covariances).
    pub sum_xx: Vec<f64>,
    /// The component means `(n, M, F)` the sums are taken about: those of the model that
    /// computed them. Sums about zero would lose the spread of data far from zero for it
    /// (a spread of `1e-3` around `1e6`); about the means they keep its digits.
    pub means: Vec<f64>,
}

impl SufficientStats {
    fn zeros(hmm: &Hmm) -> Self {
        let e = hmm.emissions();
        let (n, m, f) = (hmm.n_states(), e.n_mix(), e.n_features());
        let cl = e.covariance_type().len(f);
        Self {
            log_likelihood: 0.0,
            start: vec![0.0; n],
            trans: vec![0.0; hmm.transitions().n_edges()],
            post: vec![0.0; n],
            post_mix: vec![0.0; n * m],
            sum_x: vec![0.0; n * m * f],
            sum_xx: vec![0.0; n * m * cl],
            means: e.means().to_vec(),
        }
    }

    /// Adds the statistics `other` of other sequences (from another machine, or a later
    /// batch): then these are the statistics of all of them together, as
    /// [`Hmm::expectation`] gives them. Sums taken about other means (statistics of a
    /// model with the same shape but other parameters) are first moved to these
    /// statistics' [`means`](Self::means).
    ///
    /// # Errors
    /// `other` of another shape (an [`HmmError::InvalidArgument`] naming `other`); `self`
    /// is then unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 0, 0.5), (1, 1, 0.5)])?;
    /// let hmm = Hmm::new(vec![0.5, 0.5], t, Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![0.5; 2])?)?;
    /// let (a, b) = ([-1.0, -1.1, 0.9, 1.0], [1.2, 0.8]);
    /// // Statistics gathered apart and merged are those of the sequences together.
    /// let mut merged = hmm.sequence_stats(&a)?;
    /// merged.merge(&hmm.sequence_stats(&b)?)?;
    /// assert_eq!(merged, hmm.expectation(&[&a, &b])?);
    /// // Statistics of another shape are refused.
    /// let t = Transitions::from_edges(1, &[(0, 0, 1.0)])?;
    /// let one = Hmm::new(vec![1.0], t, Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?)?;
    /// assert!(merged.merge(&one.sequence_stats(&a)?).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn merge(&mut self, other: &SufficientStats) -> Result<(), HmmError> {
        for (part, len, expected) in [
            ("start", other.start.len(), self.start.len()),
            ("trans", other.trans.len(), self.trans.len()),
            ("post", other.post.len(), self.post.len()),
            ("post_mix", other.post_mix.len(), self.post_mix.len()),
            ("sum_x", other.sum_x.len(), self.sum_x.len()),
            ("sum_xx", other.sum_xx.len(), self.sum_xx.len()),
            ("means", other.means.len(), self.means.len()),
        ] {
            if len != expected {
                return Err(HmmError::InvalidArgument {
                    argument: "other",
                    expected: format!("{part} of length {expected}, as these statistics"),
                    got: format!("length {len}"),
                });
            }
        }
        self.log_likelihood += other.log_likelihood;
        for (a, b) in [
            (&mut self.start, &other.start),
            (&mut self.trans, &other.trans),
            (&mut self.post, &other.post),
            (&mut self.post_mix, &other.post_mix),
        ] {
            a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        }
        // Component by component (chunks, so that statistics whose fields disagree
        // with each other cannot index out of bounds).
        let k = self.post_mix.len();
        if let (Some(f), Some(cl)) = (
            self.sum_x.len().checked_div(k),
            self.sum_xx.len().checked_div(k),
        ) {
            let mut delta = vec![0.0; f];
            let ours = self
                .sum_x
                .chunks_exact_mut(f.max(1))
                .zip(self.sum_xx.chunks_exact_mut(cl.max(1)))
                .zip(self.means.chunks_exact(f.max(1)));
            let theirs = other
                .sum_x
                .chunks_exact(f.max(1))
                .zip(other.sum_xx.chunks_exact(cl.max(1)))
                .zip(other.means.chunks_exact(f.max(1)))
                .zip(&other.post_mix);
            for (((s1, s2), mu), (((o1, o2), omu), &r)) in ours.zip(theirs) {
                delta
                    .iter_mut()
                    .zip(omu.iter().zip(mu.iter()))
                    .for_each(|(d, (t, o))| *d = t - o);
                add_moved_sums(s1, s2, o1, o2, r, &delta);
            }
        }
        Ok(())
    }
}

/// Adds one component's sums `s1` of `x - a` and `s2` of `(x - a)^2` (diagonal, `F`) or of
/// `(x - a)(x - a)^T` (`F x F`), of responsibility `r`, to sums `out1`, `out2` about
/// `b = a - delta`: `x - b = (x - a) + delta`. Where `delta` is zero, a plain sum.
fn add_moved_sums(
    out1: &mut [f64],
    out2: &mut [f64],
    s1: &[f64],
    s2: &[f64],
    r: f64,
    delta: &[f64],
) {
    let f = s1.len();
    if delta.iter().all(|&v| v == 0.0) {
        out1.iter_mut().zip(s1).for_each(|(o, v)| *o += v);
        out2.iter_mut().zip(s2).for_each(|(o, v)| *o += v);
        return;
    }
    for d in 0..f {
        out1[d] += s1[d] + r * delta[d];
    }
    if s2.len() == f {
        for d in 0..f {
            out2[d] += s2[d] + 2.0 * delta[d] * s1[d] + r * delta[d] * delta[d];
        }
    } else {
        for a in 0..f {
            for b in 0..f {
                out2[a * f + b] +=
                    s2[a * f + b] + delta[a] * s1[b] + s1[a] * delta[b] + r * delta[a] * delta[b];
            }
        }
    }
}

/// What [`Hmm::fit`] did.
///
/// # Example
/// ```
/// use sogm_core::hmm::{Gmm, Hmm, TrainOptions, Transitions};
/// let t = Transitions::from_edges(1, &[(0, 0, 1.0)])?;
/// let mut hmm = Hmm::new(vec![1.0], t, Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?)?;
/// let x = [0.5, 1.5, 1.0, 1.0];
/// let report = hmm.fit(&[&x], &TrainOptions { n_iter: 5, ..TrainOptions::default() })?;
/// // one Gaussian: the first M-step reaches the optimum, so the third E-step finds no
/// // improvement over the second and EM stops there, well before n_iter
/// assert!(report.converged && report.history.len() == 3);
/// assert!(report.history[1] > report.history[0]);
/// assert!((report.history[2] - report.history[1]).abs() < 1e-9);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// Log-likelihood of the training data before each M-step.
    pub history: Vec<f64>,
    /// Whether the improvement fell below `tol` (not merely `n_iter` reached).
    pub converged: bool,
}

impl Hmm {
    /// Expected sufficient statistics of one sequence `(T, F)` row-major (see
    /// [`maximize`](Self::maximize) for an example).
    ///
    /// # Errors
    /// The errors of [`posteriors`](Self::posteriors).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(1, &[(0, 0, 1.0)])?;
    /// let hmm = Hmm::new(vec![1.0], t, Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?)?;
    /// let s = hmm.sequence_stats(&[1.0, 2.0, 3.0])?;
    /// // one state: every step is certain, so the statistics are plain sums
    /// assert_eq!((s.post.as_slice(), s.sum_x.as_slice(), s.sum_xx.as_slice()), (&[3.0][..], &[6.0][..], &[14.0][..]));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn sequence_stats(&self, x: &[f64]) -> Result<SufficientStats, HmmError> {
        self.sequence_stats_of(x, true)
    }

    /// [`Self::sequence_stats`], with the emission statistics (`post`, `post_mix`,
    /// `sum_x`, `sum_xx`) left at zero unless `emissions`: an EM that trains neither
    /// means, covariances nor weights reads none of them.
    fn sequence_stats_of(&self, x: &[f64], emissions: bool) -> Result<SufficientStats, HmmError> {
        let lattice = if emissions {
            self.forward_keeping_components(x)?
        } else {
            self.forward(x)?
        };
        let e = self.emissions();
        let (n, m, f) = (self.n_states(), e.n_mix(), e.n_features());
        let full = !e.covariance_type().is_diagonal();
        let fresh = || {
            let mut s = SufficientStats::zeros(self);
            s.log_likelihood = lattice.log_likelihood();
            s
        };
        let stats = std::cell::RefCell::new(fresh());
        // Diagonal mixtures from the scaled lattice: the emission statistics in vector
        // lanes, with the same bits as the loop below.
        let diag = (emissions && !full && lattice.log.is_none())
            .then(|| std::cell::RefCell::new(DiagEmissionStats::new(n, m, f, e.means())));
        let trans = std::cell::RefCell::new(TransitionSums::new(self.transitions()));
        let mut comp = vec![0.0; m];
        let means = e.means();
        let mut dx = vec![0.0; f];
        self.smooth(
            &lattice,
            true,
            || {
                *stats.borrow_mut() = fresh();
                trans.borrow_mut().clear();
                if let Some(d) = &diag {
                    d.borrow_mut().clear();
                }
            },
            |t, gamma, xi| {
                let stats = &mut *stats.borrow_mut();
                if t == 0 {
                    stats.start.iter_mut().zip(gamma).for_each(|(s, g)| *s += g);
                }
                if let Some(xi) = xi {
                    trans.borrow_mut().add(&xi);
                }
                if !emissions {
                    return;
                }
                let xt = &x[t * f..(t + 1) * f];
                if let Some(d) = &diag {
                    let (ce, b) = (
                        &lattice.comp_exp[t * n * m..(t + 1) * n * m],
                        &lattice.b[t * n..(t + 1) * n],
                    );
                    d.borrow_mut().add_step(gamma, ce, b, xt);
                    return;
                }
                for (i, &g) in gamma.iter().enumerate() {
                    if g == 0.0 {
                        continue;
                    }
                    stats.post[i] += g;
                    if m == 1 {
                        comp[0] = 1.0;
                    } else if let Some(log) = &lattice.log {
                        // From the log-space lattice's component densities.
                        let lc = &log.log_comp[(t * n + i) * m..(t * n + i + 1) * m];
                        let lb = log.log_b[t * n + i];
                        comp.iter_mut()
                            .zip(lc)
                            .for_each(|(c, v)| *c = (v - lb).exp());
                    } else {
                        // Responsibilities from the forward pass's scaled densities.
                        let ce = &lattice.comp_exp[(t * n + i) * m..(t * n + i + 1) * m];
                        let bj = lattice.b[t * n + i];
                        comp.iter_mut().zip(ce).for_each(|(c, v)| *c = v / bj);
                    }
                    for (k, &rk) in comp.iter().enumerate() {
                        let r = g * rk;
                        let idx = i * m + k;
                        stats.post_mix[idx] += r;
                        // About the component's mean (see `SufficientStats::means`).
                        let mu = &means[idx * f..(idx + 1) * f];
                        dx.iter_mut()
                            .zip(xt.iter().zip(mu))
                            .for_each(|(d, (v, mu))| *d = v - mu);
                        let sx = &mut stats.sum_x[idx * f..(idx + 1) * f];
                        sx.iter_mut().zip(&dx).for_each(|(s, v)| *s += r * v);
                        if full {
                            let sxx = &mut stats.sum_xx[idx * f * f..(idx + 1) * f * f];
                            for a in 0..f {
                                let ra = r * dx[a];
                                for b in 0..f {
                                    sxx[a * f + b] += ra * dx[b];
                                }
                            }
                        } else {
                            let sx2 = &mut stats.sum_xx[idx * f..(idx + 1) * f];
                            sx2.iter_mut().zip(&dx).for_each(|(s, v)| *s += r * v * v);
                        }
                    }
                }
            },
        );
        let mut stats = stats.into_inner();
        trans.into_inner().finish(&mut stats.trans);
        if let Some(d) = diag {
            d.into_inner().finish(&mut stats);
        }
        Ok(stats)
    }

    /// The E-step over many sequences: statistics summed in sequence order (in parallel
    /// with the `rayon` feature; the result is the same for any number of threads). See
    /// [`maximize`](Self::maximize) for an example.
    ///
    /// # Errors
    /// No sequences, and the errors of [`posteriors`](Self::posteriors) for any of them.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(1, &[(0, 0, 1.0)])?;
    /// let hmm = Hmm::new(vec![1.0], t, Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?)?;
    /// let total = hmm.expectation(&[&[1.0, 2.0], &[3.0]])?;
    /// assert_eq!((total.post[0], total.sum_x[0], total.start[0]), (3.0, 6.0, 2.0)); // two starts
    /// assert!(hmm.expectation(&[]).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn expectation(&self, sequences: &[&[f64]]) -> Result<SufficientStats, HmmError> {
        self.expectation_of(sequences, true)
    }

    /// [`Self::expectation`], with the emission statistics only if `emissions`.
    fn expectation_of(
        &self,
        sequences: &[&[f64]],
        emissions: bool,
    ) -> Result<SufficientStats, HmmError> {
        if sequences.is_empty() {
            return Err(HmmError::EmptySequence);
        }
        let per =
            super::sequences::each_sequence(sequences, |x| self.sequence_stats_of(x, emissions))?;
        let mut total = SufficientStats::zeros(self);
        for s in &per {
            total.merge(s)?;
        }
        Ok(total)
    }

    /// The M-step (see the [module docs](self)).
    ///
    /// # Errors
    /// Invalid options (negative floor, a tie map of the wrong length), or statistics of
    /// another model's shape; the model is then unchanged. The statistics may come from a
    /// model with other parameters of the same shape: they carry the means they are
    /// taken about ([`SufficientStats::means`]).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, TrainOptions, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 0, 0.5), (1, 1, 0.5)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-0.5, 0.5], vec![1.0, 1.0])?;
    /// let hmm = Hmm::new(vec![0.5, 0.5], t, e)?;
    /// let a: Vec<f64> = (0..40).map(|i| if i < 20 { -2.0 } else { 2.0 }).collect();
    /// let b = vec![2.0; 10];
    /// // The E-step over both sequences sums the statistics of each (so it can be split
    /// // across machines or over time).
    /// let both = hmm.expectation(&[&a, &b])?;
    /// let (sa, sb) = (hmm.sequence_stats(&a)?, hmm.sequence_stats(&b)?);
    /// assert!((both.log_likelihood - (sa.log_likelihood + sb.log_likelihood)).abs() < 1e-9);
    /// assert!((both.post[1] - (sa.post[1] + sb.post[1])).abs() < 1e-9);
    /// // One M-step from them is one iteration of `fit`.
    /// let mut by_hand = hmm.clone();
    /// by_hand.maximize(&both, &TrainOptions::default())?;
    /// let mut fitted = hmm.clone();
    /// fitted.fit(&[&a, &b], &TrainOptions { n_iter: 1, ..TrainOptions::default() })?;
    /// assert_eq!(by_hand, fitted);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn maximize(
        &mut self,
        stats: &SufficientStats,
        opts: &TrainOptions,
    ) -> Result<(), HmmError> {
        check_options(self, opts)?;
        check_stats(self, stats)?;
        let e = self.emissions().clone();
        let (n, m, f) = (self.n_states(), e.n_mix(), e.n_features());
        let mut start = self.start().to_vec();
        if opts.params.start {
            dirichlet_update(&mut start, &stats.start, opts.startprob_prior);
        }
        let mut probs = self.transitions().probs().to_vec();
        if opts.params.trans {
            for i in 0..n {
                let r = self.transitions().row(i);
                dirichlet_update(&mut probs[r.clone()], &stats.trans[r], opts.transmat_prior);
            }
        }
        // Pool emission statistics by tie group.
        let kind = e.covariance_type();
        let cl = kind.len(f);
        let group: Vec<usize> = match &opts.tie {
            Some(t) => t.clone(),
            None => (0..n).collect(),
        };
        let n_groups = group.iter().max().map_or(0, |g| g + 1);
        let mut post = vec![0.0; n_groups];
        let mut post_mix = vec![0.0; n_groups * m];
        let mut sum_x = vec![0.0; n_groups * m * f];
        let mut sum_xx = vec![0.0; n_groups * m * cl];
        // Each group's sums are taken about the means of its first state: those of a
        // state whose means differ (a tie map over states not yet tied) are moved there.
        let mut origin = vec![f64::NAN; n_groups * m * f];
        for (i, &g) in group.iter().enumerate().rev() {
            origin[g * m * f..(g + 1) * m * f]
                .copy_from_slice(&stats.means[i * m * f..(i + 1) * m * f]);
        }
        let mut delta = vec![0.0; f];
        for (i, &g) in group.iter().enumerate() {
            post[g] += stats.post[i];
            for k in 0..m {
                let (gi, si) = (g * m + k, i * m + k);
                post_mix[gi] += stats.post_mix[si];
                for d in 0..f {
                    delta[d] = stats.means[si * f + d] - origin[gi * f + d];
                }
                add_moved_sums(
                    &mut sum_x[gi * f..(gi + 1) * f],
                    &mut sum_xx[gi * cl..(gi + 1) * cl],
                    &stats.sum_x[si * f..(si + 1) * f],
                    &stats.sum_xx[si * cl..(si + 1) * cl],
                    stats.post_mix[si],
                    &delta,
                );
            }
        }
        let mut weights = e.weights().to_vec();
        let mut means = e.means().to_vec();
        let mut covars = e.covars().to_vec();
        let mut shared_scatter = vec![0.0; if opts.shared_covariance { f * f } else { 0 }];
        let mut shared_weight = 0.0;
        for i in 0..n {
            let g = group[i];
            if post[g] <= 0.0 {
                continue;
            }
            if opts.params.weights {
                dirichlet_update(
                    &mut weights[i * m..(i + 1) * m],
                    &post_mix[g * m..(g + 1) * m],
                    opts.weights_prior,
                );
            }
            // Tied: the state's matrix pools its components' scatter matrices (and with a
            // shared covariance, all states' do).
            let mut tied_scatter = vec![
                0.0;
                if kind == CovarianceType::Tied {
                    f * f
                } else {
                    0
                }
            ];
            let mut tied_weight = 0.0;
            for k in 0..m {
                let (gi, si) = (g * m + k, i * m + k);
                let r = post_mix[gi];
                if r <= 0.0 {
                    continue;
                }
                // The sums are about `o`: means and priors are moved by it, and the new
                // means moved back.
                let o = &origin[gi * f..(gi + 1) * f];
                let about_o =
                    |v: &[f64]| -> Vec<f64> { v.iter().zip(o).map(|(v, o)| v - o).collect() };
                if let Some(pr) = &opts.priors {
                    let mu0 = about_o(&pr.means_prior[si * f..(si + 1) * f]);
                    let map = MapComponent {
                        kind,
                        f,
                        r,
                        s1: &sum_x[gi * f..(gi + 1) * f],
                        s2: &sum_xx[gi * cl..(gi + 1) * cl],
                        mu0: &mu0,
                        w_m: pr.means_weight[si],
                    };
                    // The means the covariances are centred on: the new ones when `m`
                    // is trained.
                    let mu = if opts.params.means {
                        let mu = map.mean();
                        for d in 0..f {
                            means[si * f + d] = o[d] + mu[d];
                        }
                        mu
                    } else {
                        about_o(&means[si * f..(si + 1) * f])
                    };
                    if opts.params.covars {
                        let c_n = map.scatter(&mu);
                        match kind {
                            CovarianceType::Spherical | CovarianceType::Diag => {
                                let w_c = pr.covars_weight[si];
                                let c_d = ((w_c - 1.0).max(0.0) + r).max(1e-5);
                                let v: Vec<f64> = (0..f)
                                    .map(|d| {
                                        let c0 = if kind == CovarianceType::Diag {
                                            pr.covars_prior[si * f + d]
                                        } else {
                                            pr.covars_prior[si]
                                        };
                                        (c0 + c_n[d]) / c_d
                                    })
                                    .collect();
                                if kind == CovarianceType::Diag {
                                    for d in 0..f {
                                        covars[si * f + d] = v[d].max(opts.min_covar);
                                    }
                                } else {
                                    let mean = v.iter().sum::<f64>() / f as f64;
                                    covars[si] = mean.max(opts.min_covar);
                                }
                            }
                            CovarianceType::Full | CovarianceType::Tied
                                if opts.shared_covariance =>
                            {
                                shared_scatter
                                    .iter_mut()
                                    .zip(&c_n)
                                    .for_each(|(t, c)| *t += c);
                                shared_weight += r;
                            }
                            CovarianceType::Full => {
                                let w_c = pr.covars_weight[si];
                                let c_d = (w_c - f as f64).max(0.0) + r;
                                let psi = &pr.covars_prior[si * f * f..(si + 1) * f * f];
                                let mut c: Vec<f64> =
                                    c_n.iter().zip(psi).map(|(c, p)| (p + c) / c_d).collect();
                                floor_eigenvalues(&mut c, f, opts.min_covar);
                                covars[si * f * f..(si + 1) * f * f].copy_from_slice(&c);
                            }
                            CovarianceType::Tied => {
                                tied_scatter.iter_mut().zip(&c_n).for_each(|(t, c)| *t += c);
                                tied_weight += r;
                            }
                        }
                    }
                    continue;
                }
                let ex: Vec<f64> = (0..f).map(|d| sum_x[gi * f + d] / r).collect();
                if opts.params.means {
                    for d in 0..f {
                        means[si * f + d] = o[d] + ex[d];
                    }
                }
                if opts.params.covars {
                    // Centred on the current means (the new ones when `m` is trained),
                    // about `o`.
                    let mu = if opts.params.means {
                        ex.clone()
                    } else {
                        about_o(&means[si * f..(si + 1) * f])
                    };
                    let var =
                        |d: usize| sum_xx[gi * f + d] / r - 2.0 * mu[d] * ex[d] + mu[d] * mu[d];
                    let matrix = || {
                        let mut c = vec![0.0; f * f];
                        for a in 0..f {
                            for b in 0..f {
                                c[a * f + b] = sum_xx[gi * f * f + a * f + b] / r
                                    - mu[a] * ex[b]
                                    - ex[a] * mu[b]
                                    + mu[a] * mu[b];
                            }
                        }
                        c
                    };
                    match kind {
                        CovarianceType::Spherical => {
                            let mean_var = (0..f).map(var).sum::<f64>() / f as f64;
                            covars[si] = mean_var.max(opts.min_covar);
                        }
                        CovarianceType::Diag => {
                            for d in 0..f {
                                covars[si * f + d] = var(d).max(opts.min_covar);
                            }
                        }
                        CovarianceType::Full | CovarianceType::Tied if opts.shared_covariance => {
                            for (t, c) in shared_scatter.iter_mut().zip(matrix()) {
                                *t += r * c;
                            }
                            shared_weight += r;
                        }
                        CovarianceType::Full => {
                            let mut c = matrix();
                            floor_eigenvalues(&mut c, f, opts.min_covar);
                            covars[si * f * f..(si + 1) * f * f].copy_from_slice(&c);
                        }
                        CovarianceType::Tied => {
                            for (t, c) in tied_scatter.iter_mut().zip(matrix()) {
                                *t += r * c;
                            }
                            tied_weight += r;
                        }
                    }
                }
            }
            if tied_weight > 0.0 {
                let mut c: Vec<f64> = match &opts.priors {
                    None => tied_scatter.iter().map(|t| t / tied_weight).collect(),
                    Some(pr) => {
                        let c_d = (pr.covars_weight[i] - f as f64).max(0.0) + tied_weight;
                        let psi = &pr.covars_prior[i * f * f..(i + 1) * f * f];
                        tied_scatter
                            .iter()
                            .zip(psi)
                            .map(|(t, p)| (p + t) / c_d)
                            .collect()
                    }
                };
                floor_eigenvalues(&mut c, f, opts.min_covar);
                covars[i * f * f..(i + 1) * f * f].copy_from_slice(&c);
            }
        }
        if shared_weight > 0.0 {
            let mut c: Vec<f64> = match &opts.priors {
                None => shared_scatter.iter().map(|t| t / shared_weight).collect(),
                Some(pr) => {
                    let c_d = (pr.covars_weight[0] - f as f64).max(0.0) + shared_weight;
                    let psi = &pr.covars_prior[..f * f];
                    shared_scatter
                        .iter()
                        .zip(psi)
                        .map(|(t, p)| (p + t) / c_d)
                        .collect()
                }
            };
            floor_eigenvalues(&mut c, f, opts.min_covar);
            for matrix in covars.chunks_exact_mut(f * f) {
                matrix.copy_from_slice(&c);
            }
        }
        let emissions = Gmm::new(kind, n, m, f, weights, means, covars)?;
        let mut transitions = self.transitions().clone();
        transitions.set_probs(probs)?;
        *self = Hmm::new(start, transitions, emissions)?;
        Ok(())
    }

    /// Baum–Welch: up to `n_iter` EM iterations over the sequences, stopping when the
    /// log-likelihood improves by less than `tol` (as hmmlearn, the M-step of the last
    /// iteration is applied).
    ///
    /// The model changes only if the fit succeeds: on an error it stays as it was. Data
    /// far from zero for their spread (timestamps, say) keep their digits, as the
    /// statistics are taken about the component means (see the [module docs](self)).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, TrainOptions, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 0, 0.5), (1, 1, 0.5)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-0.5, 0.5], vec![1.0, 1.0])?;
    /// let mut hmm = Hmm::new(vec![0.5, 0.5], t, e)?;
    /// let x: Vec<f64> = (0..200).map(|i| if (i / 20) % 2 == 0 { -2.0 } else { 2.0 }).collect();
    /// let report = hmm.fit(&[&x], &TrainOptions::default())?;
    /// assert!(report.history.windows(2).all(|w| w[1] >= w[0] - 1e-9));
    /// assert!(hmm.transitions().prob(0, 0) > 0.9);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn fit(
        &mut self,
        sequences: &[&[f64]],
        opts: &TrainOptions,
    ) -> Result<FitReport, HmmError> {
        self.fit_observed(sequences, opts, |_, _| ControlFlow::Continue(()))
    }

    /// [`Self::fit`], calling `observe(iteration, log_likelihood)` after each EM
    /// iteration (counted from 1, with the log-likelihood before its M-step) so that a
    /// caller can report progress or stop: [`ControlFlow::Break`] ends the fit after that
    /// iteration, with the M-step applied and `converged` false.
    ///
    /// # Example
    /// ```
    /// use std::ops::ControlFlow;
    /// use sogm_core::hmm::{Gmm, Hmm, TrainOptions, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.5), (0, 1, 0.5), (1, 0, 0.5), (1, 1, 0.5)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-0.5, 0.5], vec![1.0, 1.0])?;
    /// let mut hmm = Hmm::new(vec![0.5, 0.5], t, e)?;
    /// let x: Vec<f64> = (0..200).map(|i| if (i / 20) % 2 == 0 { -2.0 } else { 2.0 }).collect();
    /// let opts = TrainOptions { n_iter: 50, tol: 0.0, ..TrainOptions::default() };
    /// let mut seen = Vec::new();
    /// let report = hmm.fit_observed(&[&x], &opts, |iteration, log_likelihood| {
    ///     seen.push((iteration, log_likelihood));
    ///     if iteration == 3 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    /// })?;
    /// assert_eq!(seen.len(), 3);
    /// assert_eq!(seen.iter().map(|s| s.1).collect::<Vec<_>>(), report.history);
    /// assert!(!report.converged);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn fit_observed(
        &mut self,
        sequences: &[&[f64]],
        opts: &TrainOptions,
        mut observe: impl FnMut(usize, f64) -> ControlFlow<()>,
    ) -> Result<FitReport, HmmError> {
        check_options(self, opts)?;
        // Reserved for at most 1024 iterations: `n_iter` is a limit, not a promise.
        let mut history = Vec::with_capacity(opts.n_iter.min(1024));
        let mut converged = false;
        // Without `m`, `c` or `w` the M-step reads no emission statistics.
        let p = opts.params;
        let emissions = p.means || p.covars || p.weights;
        // `self` changes only once the fit has succeeded.
        let mut model = self.clone();
        for _ in 0..opts.n_iter {
            let stats = model.expectation_of(sequences, emissions)?;
            model.maximize(&stats, opts)?;
            history.push(stats.log_likelihood);
            let k = history.len();
            if k >= 2 && history[k - 1] - history[k - 2] < opts.tol {
                converged = true;
            }
            if observe(k, stats.log_likelihood).is_break() || converged {
                break;
            }
        }
        *self = model;
        Ok(FitReport { history, converged })
    }
}

/// One component's statistics and mean prior, for the MAP updates of [`EmissionPriors`].
struct MapComponent<'a> {
    kind: CovarianceType,
    f: usize,
    r: f64,
    s1: &'a [f64],
    /// `F` sums of squares (diagonal kinds) or the `F x F` sum of outer products.
    s2: &'a [f64],
    mu0: &'a [f64],
    w_m: f64,
}

impl MapComponent<'_> {
    /// `(w_m mu_0 + S1) / (w_m + R)`, as `lambda mu_0 + S1 / (w_m + R)` with `lambda =
    /// w_m / (w_m + R)` in `[0, 1]`: the same value, without the product `w_m mu_0` that
    /// overflows for a huge prior weight (the sums are about the component's mean, so
    /// `mu_0` is the prior's distance from it), and `S1 / R` exactly without a prior.
    fn mean(&self) -> Vec<f64> {
        let lambda = self.w_m / (self.w_m + self.r);
        (0..self.f)
            .map(|d| lambda * self.mu0[d] + self.s1[d] / (self.w_m + self.r))
            .collect()
    }

    /// The covariance numerator around `mu` without the prior scatter: per feature for
    /// the diagonal kinds, `F x F` otherwise.
    fn scatter(&self, mu: &[f64]) -> Vec<f64> {
        let (f, r, s1, s2) = (self.f, self.r, self.s1, self.s2);
        let dm: Vec<f64> = (0..f).map(|d| mu[d] - self.mu0[d]).collect();
        if self.kind.is_diagonal() {
            (0..f)
                .map(|d| self.w_m * dm[d] * dm[d] + s2[d] - 2.0 * mu[d] * s1[d] + mu[d] * mu[d] * r)
                .collect()
        } else {
            let mut c = vec![0.0; f * f];
            for a in 0..f {
                for b in 0..f {
                    c[a * f + b] =
                        self.w_m * dm[a] * dm[b] + s2[a * f + b] - s1[a] * mu[b] - mu[a] * s1[b]
                            + mu[a] * mu[b] * r;
                }
            }
            c
        }
    }
}

/// Symmetrises `a` (`f x f`) and raises every eigenvalue below `floor` to `floor`: the
/// full-covariance form of the `min_covar` floor (cyclic Jacobi rotations; `f` is small).
pub(crate) fn floor_eigenvalues(a: &mut [f64], f: usize, floor: f64) {
    for i in 0..f {
        for j in 0..i {
            let v = 0.5 * (a[i * f + j] + a[j * f + i]);
            a[i * f + j] = v;
            a[j * f + i] = v;
        }
    }
    let mut d = a.to_vec();
    let mut v = vec![0.0; f * f];
    for i in 0..f {
        v[i * f + i] = 1.0;
    }
    for _sweep in 0..64 {
        let off: f64 = (0..f)
            .flat_map(|i| (0..f).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| d[i * f + j] * d[i * f + j])
            .sum();
        let scale: f64 = (0..f)
            .map(|i| d[i * f + i] * d[i * f + i])
            .sum::<f64>()
            .max(1e-300);
        if off <= 1e-30 * scale {
            break;
        }
        for p in 0..f {
            for q in p + 1..f {
                let apq = d[p * f + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (d[q * f + q] - d[p * f + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..f {
                    let (dkp, dkq) = (d[k * f + p], d[k * f + q]);
                    d[k * f + p] = c * dkp - s * dkq;
                    d[k * f + q] = s * dkp + c * dkq;
                }
                for k in 0..f {
                    let (dpk, dqk) = (d[p * f + k], d[q * f + k]);
                    d[p * f + k] = c * dpk - s * dqk;
                    d[q * f + k] = s * dpk + c * dqk;
                }
                for k in 0..f {
                    let (vkp, vkq) = (v[k * f + p], v[k * f + q]);
                    v[k * f + p] = c * vkp - s * vkq;
                    v[k * f + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let eig: Vec<f64> = (0..f).map(|i| d[i * f + i]).collect();
    if eig.iter().all(|&e| e >= floor) {
        return;
    }
    for i in 0..f {
        for j in 0..f {
            a[i * f + j] = (0..f)
                .map(|k| v[i * f + k] * eig[k].max(floor) * v[j * f + k])
                .sum();
        }
    }
}

/// `p ∝ max(counts + prior - 1, 0)`; a row with nothing left keeps its old values.
fn dirichlet_update(p: &mut [f64], counts: &[f64], prior: f64) {
    if let Some(new) = dirichlet_map(counts, prior) {
        p.copy_from_slice(&new);
    }
}

/// The MAP estimate of a categorical distribution under a symmetric Dirichlet prior:
/// `max(counts + prior - 1, 0)` normalised, or `None` when nothing is left.
///
/// A prior near `f64::MAX` makes the sum overflow: the terms are then halved (exact for
/// normal numbers) and divided by the largest before they are summed, so the estimate is
/// the near-uniform one the prior asks for instead of zeros. Below that the result is
/// `v / sum` to the bit, as it always was.
fn dirichlet_map(counts: &[f64], prior: f64) -> Option<Vec<f64>> {
    // `prior - 1` first: with no prior it is exactly 0 and tiny counts keep their value
    // (`c + 1 - 1` would round them to 0).
    let a1 = prior - 1.0;
    let new: Vec<f64> = counts.iter().map(|c| (c + a1).max(0.0)).collect();
    let s: f64 = new.iter().sum();
    if s > 0.0 && s.is_finite() {
        return Some(new.iter().map(|v| v / s).collect());
    }
    let halves: Vec<f64> = counts
        .iter()
        .map(|c| (0.5 * c + 0.5 * a1).max(0.0))
        .collect();
    let top = halves.iter().copied().fold(0.0, f64::max);
    if !(top > 0.0 && top.is_finite()) {
        return None;
    }
    let s: f64 = halves.iter().map(|v| v / top).sum();
    Some(halves.iter().map(|v| v / top / s).collect())
}

/// Statistics of the model's shape: those of [`Hmm::expectation`] under a model with the
/// same states, edges, components, features and covariance type.
fn check_stats(hmm: &Hmm, stats: &SufficientStats) -> Result<(), HmmError> {
    let e = hmm.emissions();
    let (n, m, f) = (hmm.n_states(), e.n_mix(), e.n_features());
    let cl = e.covariance_type().len(f);
    for (part, len, expected) in [
        ("start", stats.start.len(), n),
        ("trans", stats.trans.len(), hmm.transitions().n_edges()),
        ("post", stats.post.len(), n),
        ("post_mix", stats.post_mix.len(), n * m),
        ("sum_x", stats.sum_x.len(), n * m * f),
        ("sum_xx", stats.sum_xx.len(), n * m * cl),
        ("means", stats.means.len(), n * m * f),
    ] {
        if len != expected {
            return Err(HmmError::InvalidArgument {
                argument: "stats",
                expected: format!("{part} of length {expected} (this model's shape)"),
                got: format!("length {len}"),
            });
        }
    }
    Ok(())
}

fn check_options(hmm: &Hmm, opts: &TrainOptions) -> Result<(), HmmError> {
    if !(opts.min_covar.is_finite() && opts.min_covar > 0.0) {
        return Err(HmmError::InvalidArgument {
            argument: "min_covar",
            expected: "a finite number > 0".into(),
            got: format!("{}", opts.min_covar),
        });
    }
    for (argument, v) in [
        ("startprob_prior", opts.startprob_prior),
        ("transmat_prior", opts.transmat_prior),
        ("weights_prior", opts.weights_prior),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(HmmError::InvalidArgument {
                argument,
                expected: "a finite Dirichlet concentration > 0".into(),
                got: format!("{v}"),
            });
        }
    }
    if opts.tol.is_nan() {
        return Err(HmmError::InvalidArgument {
            argument: "tol",
            expected: "a number (-inf never stops early)".into(),
            got: format!("{}", opts.tol),
        });
    }
    if let Some(pr) = &opts.priors {
        let e = hmm.emissions();
        let (n, m, f) = (e.n_states(), e.n_mix(), e.n_features());
        let weights_len = if e.covariance_type() == CovarianceType::Tied {
            n
        } else {
            n * m
        };
        for (argument, len, expected) in [
            ("means_prior", pr.means_prior.len(), n * m * f),
            ("means_weight", pr.means_weight.len(), n * m),
            ("covars_prior", pr.covars_prior.len(), e.covars().len()),
            ("covars_weight", pr.covars_weight.len(), weights_len),
        ] {
            if len != expected {
                return Err(HmmError::LengthMismatch {
                    argument,
                    expected,
                    got: len,
                });
            }
        }
        for (argument, v) in [
            ("means_prior", &pr.means_prior),
            ("means_weight", &pr.means_weight),
            ("covars_prior", &pr.covars_prior),
            ("covars_weight", &pr.covars_weight),
        ] {
            if let Some(index) = v.iter().position(|x| !x.is_finite()) {
                return Err(HmmError::NonFinite { argument, index });
            }
        }
        if let Some(w) = pr.means_weight.iter().find(|w| **w < 0.0) {
            return Err(HmmError::InvalidArgument {
                argument: "means_weight",
                expected: "pseudo-counts >= 0".into(),
                got: format!("{w}"),
            });
        }
    }
    if opts.shared_covariance {
        let e = hmm.emissions();
        let why = if e.covariance_type().is_diagonal() {
            Some(format!("{} covariances", e.covariance_type().as_str()))
        } else if opts.tie.is_some() {
            Some("tie groups as well".to_string())
        } else {
            let f = e.n_features();
            let first = &e.covars()[..f * f];
            (!e.covars().chunks_exact(f * f).all(|c| c == first))
                .then(|| "covariances that differ between states".to_string())
        };
        if let Some(got) = why {
            return Err(HmmError::InvalidArgument {
                argument: "shared_covariance",
                expected: "full or tied covariances, all equal, and no tie groups".into(),
                got,
            });
        }
    }
    if let Some(t) = &opts.tie {
        if t.len() != hmm.n_states() {
            return Err(HmmError::LengthMismatch {
                argument: "tie",
                expected: hmm.n_states(),
                got: t.len(),
            });
        }
        if let Some(&g) = t.iter().find(|&&g| g >= hmm.n_states()) {
            return Err(HmmError::InvalidArgument {
                argument: "tie",
                expected: format!("group indices below {}", hmm.n_states()),
                got: format!("{g}"),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::dirichlet_update;

    #[test]
    fn tiny_counts_are_normalised_without_a_prior_and_an_empty_row_is_kept() {
        let mut p = [0.5, 0.5];
        dirichlet_update(&mut p, &[1e-30, 3e-30], 1.0);
        assert!((p[0] - 0.25).abs() < 1e-15 && (p[1] - 0.75).abs() < 1e-15);
        let before = p;
        dirichlet_update(&mut p, &[0.0, 0.0], 1.0);
        assert_eq!(p, before);
        // A prior of 2 adds one pseudo-count to each entry.
        dirichlet_update(&mut p, &[1.0, 0.0], 2.0);
        assert!((p[0] - 2.0 / 3.0).abs() < 1e-15);
    }
}
