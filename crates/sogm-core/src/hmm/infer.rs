//! Inference: emission log-likelihoods, scaled forward–backward, score, state posteriors,
//! and Viterbi over the sparse structure.
//!
//! The forward pass normalises the forward variables at every step (Rabiner's scaling),
//! which keeps sequences of any length in range. A state whose filtered probability
//! falls below the smallest normal double is then kept as 0: the pass bounds the mass it
//! drops that way, and a sequence whose bound is not negligible (the data later turn to
//! such a state) is computed in log space instead (module `log_space`). The backward
//! pass (module `backward`) is checked step by step and falls back to log space where the
//! scaling overflows, so posteriors and EM statistics stay finite and exact.

use super::log_space::LostMass;
use super::max_plus::{BackPointer, MaxPlusEdges};
use super::sum_product::SumProductEdges;
use super::{Gmm, HmmError, Transitions};

/// Steps whose emissions are evaluated in one call: enough for long vector loops, few
/// enough that the block and its component buffer stay in the second-level cache (92 KB
/// for 90 states of two components).
const EMISSION_BLOCK: usize = 64;

/// Steps per chunk of a Viterbi pass over several threads: the next chunk's emissions
/// are evaluated while this chunk's steps run.
#[cfg(feature = "rayon")]
const PARALLEL_CHUNK: usize = 1024;

/// An HMM: start probabilities, sparse transitions, diagonal-GMM emissions.
///
/// # Example
/// ```
/// use sogm_core::hmm::{Gmm, Hmm, Transitions};
/// // two classes of two Bakis states each, one feature
/// let t = Transitions::bakis(2, 2, 1, 0.1)?;
/// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-1.0, -1.0, 1.0, 1.0], vec![0.2; 4])?;
/// let hmm = Hmm::new(vec![0.5, 0.0, 0.5, 0.0], t, e)?;
/// let x = [-1.1, -0.8, -1.0, 0.9, 1.2, 1.0];
/// let (_, states) = hmm.viterbi(&x)?;
/// assert_eq!(states, [0, 1, 1, 2, 3, 3]);
/// assert!(hmm.score(&x)? > hmm.score(&[1.0, -1.0, 1.0, -1.0, 1.0, -1.0])?);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Hmm {
    start: Vec<f64>,
    transitions: Transitions,
    emissions: Gmm,
}

/// The scaled forward lattice of one sequence (see [`Hmm::forward`]).
#[derive(Debug, Clone)]
pub(crate) struct Lattice {
    pub(crate) n: usize,
    /// Scaled emissions `(T, n)`.
    pub(crate) b: Vec<f64>,
    /// Normalised forward variables `(T, n)`.
    pub(crate) alpha: Vec<f64>,
    /// Per-step normalisers `c_t`.
    pub(crate) scale: Vec<f64>,
    /// Sum of the per-step emission maxima.
    pub(crate) offset: f64,
    /// Scaled component densities `(T, n M)` (only from
    /// [`Hmm::forward_keeping_components`]; empty otherwise).
    pub(crate) comp_exp: Vec<f64>,
    /// The same lattice in log space, for a sequence the scaled pass could not hold
    /// (then `b`, `alpha`, `scale` and `comp_exp` are empty).
    pub(crate) log: Option<LogLattice>,
}

/// A forward lattice in log space (module `log_space`).
#[derive(Debug, Clone)]
pub(crate) struct LogLattice {
    /// `ln b_t(j)` minus the step's offset, `(T, n)`.
    pub(crate) log_b: Vec<f64>,
    /// The per-step log normalisers.
    pub(crate) log_c: Vec<f64>,
    /// Every component's `ln(w N)` minus the step's offset, `(T, n M)` (when kept).
    pub(crate) log_comp: Vec<f64>,
}

impl Lattice {
    pub(crate) fn log_likelihood(&self) -> f64 {
        match &self.log {
            Some(l) => self.offset + l.log_c.iter().sum::<f64>(),
            None => self.offset + self.scale.iter().map(|c| c.ln()).sum::<f64>(),
        }
    }

    /// Steps of the sequence.
    pub(crate) fn len(&self) -> usize {
        match &self.log {
            Some(l) => l.log_c.len(),
            None => self.scale.len(),
        }
    }
}

/// Buffers of [`Hmm::forward_step`], allocated once per sequence or stream.
#[derive(Debug, Clone)]
pub(crate) struct ForwardScratch {
    /// Every component's density relative to the step's offset, `(n, M)`.
    pub(crate) comps: Vec<f64>,
    /// Where states share their mixtures: each distinct mixture's components, `(d, M)`.
    shared: Vec<f64>,
    /// The predicted probabilities `sum_i alpha_{t-1}(i) a_ij`.
    pub(crate) pred: Vec<f64>,
    /// The bound on the mass the steps so far have dropped.
    pub(crate) lost: LostMass,
    /// The transitions, laid out for the prediction step.
    edges: SumProductEdges,
}

impl ForwardScratch {
    pub(crate) fn new(hmm: &Hmm) -> Self {
        Self {
            comps: vec![0.0; hmm.n_states() * hmm.emissions().n_mix()],
            shared: vec![
                0.0;
                hmm.emissions().shared_mixtures().map_or(0, |(d, _)| d)
                    * hmm.emissions().n_mix()
            ],
            pred: vec![0.0; hmm.n_states()],
            lost: LostMass::new(hmm.n_states()),
            edges: SumProductEdges::new(hmm.transitions()),
        }
    }
}

/// One scaled forward step (see [`Hmm::forward_step`]), compiled for the best
/// instruction set the CPU has: the prediction, the component densities relative to the
/// best reachable one, the scaled emissions, the normaliser `c_t`, the normalised
/// `alpha_t` and the bound on the dropped mass. The loops over the states are branch-free
/// so that they vectorise; sums over the states are added state by state in order, as in
/// scalar code, so that every value has the same bits on any CPU.
struct ForwardStep<'a> {
    hmm: &'a Hmm,
    prev: Option<&'a [f64]>,
    x_t: &'a [f64],
    scratch: &'a mut ForwardScratch,
    b_t: &'a mut [f64],
    alpha_t: &'a mut [f64],
    comp_exp: Option<&'a mut [f64]>,
}

impl ForwardStep<'_> {
    /// `(offset, c_t)`; an error where no reachable state can emit `x_t`.
    fn run(self) -> Result<(f64, f64), HmmError> {
        pulp::Arch::new().dispatch(self)
    }
}

impl ForwardStep<'_> {
    /// Every state's component densities relative to the best reachable one (the
    /// offset, returned), four lanes at a time.
    #[inline(always)]
    fn component_densities(
        emissions: &super::Gmm,
        x_t: &[f64],
        pred: &[f64],
        comps: &mut [f64],
    ) -> Result<f64, HmmError> {
        let m = emissions.n_mix();
        emissions.all_component_log_likelihoods(x_t, comps);
        // The best component among the states the chain can be in (maxima in any order
        // are the same value).
        let mut top = f64::NEG_INFINITY;
        match m {
            1 => {
                for (&c, &p) in comps.iter().zip(pred) {
                    top = top.max(if p > 0.0 { c } else { f64::NEG_INFINITY });
                }
            }
            2 => {
                for (c, &p) in comps.chunks_exact(2).zip(pred) {
                    top = top.max(if p > 0.0 {
                        c[0].max(c[1])
                    } else {
                        f64::NEG_INFINITY
                    });
                }
            }
            _ => {
                for (c, &p) in comps.chunks_exact(m).zip(pred) {
                    if p > 0.0 {
                        top = c.iter().cloned().fold(top, f64::max);
                    }
                }
            }
        }
        if top == f64::NEG_INFINITY {
            return Err(HmmError::ImpossibleSequence { step: 0 });
        }
        // Every component's density relative to the best, four lanes at a time.
        super::vexp::exp_shifted_in_place(comps, top);
        Ok(top)
    }
}

impl pulp::WithSimd for ForwardStep<'_> {
    type Output = Result<(f64, f64), HmmError>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        let ForwardStep {
            hmm,
            prev,
            x_t,
            scratch,
            b_t,
            alpha_t,
            comp_exp,
        } = self;
        let ForwardScratch {
            comps,
            shared,
            pred,
            lost,
            edges,
        } = scratch;
        match prev {
            None => {
                pred.copy_from_slice(&hmm.start);
                lost.reset();
            }
            // The bound on the dropped mass moves with the same transitions.
            Some(prev) if lost.active => {
                edges.predict_both(prev, pred, &lost.lost, &mut lost.carried)
            }
            Some(prev) => edges.predict(prev, pred),
        }
        let (pred, emissions) = (&pred[..], &hmm.emissions);
        let (n, m) = (pred.len(), emissions.n_mix());
        let comps = &mut comps[..n * m];
        let top = match emissions.shared_mixtures() {
            // Each distinct mixture once, its densities then copied to its states: the
            // same operations as for every state, so the same bits.
            Some((d, of_state)) => {
                let once = &mut shared[..d * m];
                emissions.distinct_component_log_likelihoods(x_t, once);
                let mut top = f64::NEG_INFINITY;
                for (&i, &p) in of_state.iter().zip(pred) {
                    if p > 0.0 {
                        let i = i as usize;
                        top = once[i * m..(i + 1) * m].iter().fold(top, |t, &c| t.max(c));
                    }
                }
                if top == f64::NEG_INFINITY {
                    return Err(HmmError::ImpossibleSequence { step: 0 });
                }
                super::vexp::exp_shifted_in_place(once, top);
                for (row, &i) in comps.chunks_exact_mut(m).zip(of_state) {
                    let i = i as usize;
                    row.copy_from_slice(&once[i * m..(i + 1) * m]);
                }
                top
            }
            None => Self::component_densities(emissions, x_t, pred, comps)?,
        };
        if let Some(out) = comp_exp {
            // The densities of the reachable states (the others stay as they were).
            let rows = out[..n * m].chunks_exact_mut(m).zip(comps.chunks_exact(m));
            for ((o, c), &p) in rows.zip(pred) {
                if p > 0.0 {
                    o.copy_from_slice(c);
                }
            }
        }
        // The scaled emissions: the sum over the components, in order. No forward mass
        // where unreachable, but the bound on the dropped mass may be there: it moves with
        // every state's emission (kept finite: it only bounds).
        let sums = b_t.iter_mut().zip(alpha_t.iter_mut()).zip(pred);
        match m {
            1 => {
                for (((b, a), &p), &bj) in sums.zip(comps.iter()) {
                    let reach = p > 0.0;
                    *b = if reach { bj } else { bj.min(f64::MAX) };
                    *a = if reach { p * bj } else { 0.0 };
                }
            }
            2 => {
                for (((b, a), &p), c) in sums.zip(comps.chunks_exact(2)) {
                    let (reach, bj) = (p > 0.0, c[0] + c[1]);
                    *b = if reach { bj } else { bj.min(f64::MAX) };
                    *a = if reach { p * bj } else { 0.0 };
                }
            }
            _ => {
                for (((b, a), &p), c) in sums.zip(comps.chunks_exact(m)) {
                    let (reach, bj) = (p > 0.0, c.iter().sum::<f64>());
                    *b = if reach { bj } else { bj.min(f64::MAX) };
                    *a = if reach { p * bj } else { 0.0 };
                }
            }
        }
        // State by state in order (unreachable states add +0, which changes nothing).
        let c_t = alpha_t.iter().fold(0.0, |s, &a| s + a);
        if c_t <= 0.0 || !c_t.is_finite() {
            return Err(HmmError::ImpossibleSequence { step: 0 });
        }
        alpha_t.iter_mut().for_each(|v| *v /= c_t);
        lost.finish_step(pred, b_t, alpha_t, c_t);
        Ok((top, c_t))
    }
}

/// The result of forward–backward on one sequence.
///
/// # Example
/// ```
/// use sogm_core::hmm::{Gmm, Hmm, Transitions};
/// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 0, 0.1), (1, 1, 0.9)])?;
/// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-1.0, 1.0], vec![0.5, 0.5])?;
/// let hmm = Hmm::new(vec![0.5, 0.5], t, e)?;
/// let post = hmm.posteriors(&[-1.0, 1.0, 1.2])?;
/// assert_eq!(post.gamma.len(), 3 * 2); // (T, n)
/// assert!(post.gamma[0] > 0.5 && post.gamma[5] > 0.5);
/// assert!((post.log_likelihood - hmm.score(&[-1.0, 1.0, 1.2])?).abs() < 1e-12);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Posteriors {
    /// `ln P(O | model)`.
    pub log_likelihood: f64,
    /// State posteriors `P(s_t = i | O)`, `(T, n)` row-major.
    pub gamma: Vec<f64>,
}

impl Hmm {
    /// Checks and builds a model.
    ///
    /// # Errors
    /// `start` not a distribution of the right length, or transitions and emissions with
    /// different numbers of states.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-1.0, 1.0], vec![0.1, 0.1])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, e)?;
    /// let (_, path) = hmm.viterbi(&[-1.0, -0.9, 1.1, 0.8])?;
    /// assert_eq!(path, vec![0, 0, 1, 1]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn new(
        start: Vec<f64>,
        transitions: Transitions,
        emissions: Gmm,
    ) -> Result<Self, HmmError> {
        let n = transitions.n_states();
        if emissions.n_states() != n {
            return Err(HmmError::LengthMismatch {
                argument: "emissions",
                expected: n,
                got: emissions.n_states(),
            });
        }
        if start.len() != n {
            return Err(HmmError::LengthMismatch {
                argument: "startprob",
                expected: n,
                got: start.len(),
            });
        }
        let sum: f64 = start.iter().sum();
        if start.iter().any(|p| !p.is_finite() || *p < 0.0)
            || (sum - 1.0).abs() > super::topology::ROW_SUM_TOLERANCE
        {
            return Err(HmmError::NotStochastic {
                argument: "startprob",
                row: 0,
                sum,
            });
        }
        Ok(Self {
            start,
            transitions,
            emissions,
        })
    }

    /// Number of states.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let hmm = Hmm::new(vec![1.0, 0.0], Transitions::bakis(1, 2, 1, 0.0)?, Gmm::diag(2, 1, 1, vec![1.0; 2], vec![0.0; 2], vec![1.0; 2])?)?;
    /// assert_eq!(hmm.n_states(), 2);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn n_states(&self) -> usize {
        self.start.len()
    }

    /// Start probabilities.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let hmm = Hmm::new(vec![1.0, 0.0], Transitions::bakis(1, 2, 1, 0.0)?, Gmm::diag(2, 1, 1, vec![1.0; 2], vec![0.0; 2], vec![1.0; 2])?)?;
    /// assert_eq!(hmm.start(), [1.0, 0.0]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// The transition structure.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::bakis(1, 2, 1, 0.0)?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t.clone(), Gmm::diag(2, 1, 1, vec![1.0; 2], vec![0.0; 2], vec![1.0; 2])?)?;
    /// assert_eq!(hmm.transitions(), &t);
    /// assert_eq!(hmm.transitions().prob(0, 1), 0.5);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn transitions(&self) -> &Transitions {
        &self.transitions
    }

    /// The emission mixtures.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![1.0; 2])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], Transitions::bakis(1, 2, 1, 0.0)?, e)?;
    /// assert_eq!(hmm.emissions().means(), [-1.0, 1.0]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn emissions(&self) -> &Gmm {
        &self.emissions
    }

    /// Checks a sequence `(T, F)` row-major and returns `T`.
    pub(crate) fn check(&self, x: &[f64]) -> Result<usize, HmmError> {
        let f = self.emissions.n_features();
        if x.is_empty() {
            return Err(HmmError::EmptySequence);
        }
        if !x.len().is_multiple_of(f) {
            return Err(HmmError::InvalidArgument {
                argument: "X",
                expected: format!("rows of {f} features"),
                got: format!("{} values", x.len()),
            });
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(HmmError::NonFinite {
                argument: "X",
                index: i,
            });
        }
        Ok(x.len() / f)
    }

    /// Emission log-likelihoods `(T, n)` row-major of a sequence `(T, F)` row-major.
    ///
    /// # Errors
    /// An empty sequence, one whose length is not a multiple of the features, or a
    /// non-finite value.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// // Two states, left to right, emitting around -1 and +1 (one feature).
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-1.0, 1.0], vec![0.1, 0.1])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, e)?;
    /// let b = hmm.emission_log_likelihoods(&[-1.0, 1.0])?;
    /// assert!(b[0] > b[1] && b[3] > b[2]); // each step is likelier in its own state
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn emission_log_likelihoods(&self, x: &[f64]) -> Result<Vec<f64>, HmmError> {
        let t_len = self.check(x)?;
        let (n, f) = (self.n_states(), self.emissions.n_features());
        let mut out = vec![0.0; t_len * n];
        let mut comps = vec![0.0; EMISSION_BLOCK * n * self.emissions.n_mix()];
        for (xb, o) in x
            .chunks(EMISSION_BLOCK * f)
            .zip(out.chunks_mut(EMISSION_BLOCK * n))
        {
            self.emissions.block_log_likelihoods_with(xb, o, &mut comps);
        }
        Ok(out)
    }

    /// `ln P(O | model)` by the scaled forward recursion.
    ///
    /// # Errors
    /// An empty sequence, one whose length is not a multiple of the features, a
    /// non-finite value, or a sequence that no state path can produce.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// // One state emitting a standard normal: ln P(O) is the sum of its log-densities.
    /// let t = Transitions::from_edges(1, &[(0, 0, 1.0)])?;
    /// let hmm = Hmm::new(vec![1.0], t, Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?)?;
    /// let expected = -(2.0 * std::f64::consts::PI).ln() - 0.5; // x = 0 and x = 1
    /// assert!((hmm.score(&[0.0, 1.0])? - expected).abs() < 1e-9);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn score(&self, x: &[f64]) -> Result<f64, HmmError> {
        // The forward recursion without keeping the lattice: two alpha rows suffice.
        let t_len = self.check(x)?;
        let n = self.n_states();
        let f = self.emissions.n_features();
        let mut scratch = ForwardScratch::new(self);
        let (mut prev, mut cur, mut b) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        // Summed as Lattice::log_likelihood sums, so both give the same bits.
        let (mut offset, mut log_scale) = (0.0, 0.0);
        for t in 0..t_len {
            let (top, c) = self
                .forward_step(
                    (t > 0).then_some(&prev[..]),
                    &x[t * f..(t + 1) * f],
                    &mut scratch,
                    &mut b,
                    &mut cur,
                    None,
                )
                .map_err(|_| HmmError::ImpossibleSequence { step: t })?;
            if !scratch.lost.within_tolerance() {
                return Ok(self.log_lattice(x, false)?.log_likelihood());
            }
            offset += top;
            log_scale += c.ln();
            std::mem::swap(&mut prev, &mut cur);
        }
        Ok(offset + log_scale)
    }

    /// Forward–backward: the log-likelihood and the state posteriors.
    ///
    /// # Errors
    /// An empty sequence, one whose length is not a multiple of the features, a
    /// non-finite value, or a sequence that no state path can produce.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// // Two states, left to right, emitting around -1 and +1 (one feature).
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-1.0, 1.0], vec![0.1, 0.1])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, e)?;
    /// let x = [-1.0, -0.9, 1.1, 0.8];
    /// let p = hmm.posteriors(&x)?;
    /// assert!((p.log_likelihood - hmm.score(&x)?).abs() < 1e-9);
    /// assert!(p.gamma[0] > 0.99 && p.gamma[7] > 0.99); // (T, n): state 0 first, 1 last
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn posteriors(&self, x: &[f64]) -> Result<Posteriors, HmmError> {
        let lattice = self.forward(x)?;
        let n = self.n_states();
        let mut gamma = vec![0.0; lattice.len() * n];
        self.smooth(
            &lattice,
            false,
            || {},
            |t, g, _| gamma[t * n..(t + 1) * n].copy_from_slice(g),
        );
        Ok(Posteriors {
            log_likelihood: lattice.log_likelihood(),
            gamma,
        })
    }

    /// The scaled forward pass: emissions `b'_t = exp(ln b_t - max_t)`, normalised
    /// `alpha_t` and the scales `c_t`, so that `ln P(O) = sum_t (max_t + ln c_t)`; or the
    /// lattice in log space where the scaled one would drop mass that matters.
    pub(crate) fn forward(&self, x: &[f64]) -> Result<Lattice, HmmError> {
        self.forward_impl(x, false)
    }

    /// The forward pass that also keeps every component's scaled density
    /// `exp(ln(w N) - offset_t)` (`(T, n M)`), from which EM reads the component
    /// responsibilities without evaluating a density or an exponential again.
    pub(crate) fn forward_keeping_components(&self, x: &[f64]) -> Result<Lattice, HmmError> {
        self.forward_impl(x, true)
    }

    fn forward_impl(&self, x: &[f64], keep: bool) -> Result<Lattice, HmmError> {
        let t_len = self.check(x)?;
        let n = self.n_states();
        let f = self.emissions.n_features();
        let mut b = vec![0.0; t_len * n];
        let mut alpha = vec![0.0; t_len * n];
        let mut scale = vec![0.0; t_len];
        let mut offset = 0.0;
        let mut scratch = ForwardScratch::new(self);
        let k = n * self.emissions.n_mix();
        let mut comp_exp = if keep {
            vec![0.0; t_len * k]
        } else {
            Vec::new()
        };
        for t in 0..t_len {
            let (prev, cur) = alpha.split_at_mut(t * n);
            let prev = (t > 0).then(|| &prev[(t - 1) * n..]);
            let keep_t = keep.then(|| &mut comp_exp[t * k..(t + 1) * k]);
            let (top, c) = self
                .forward_step(
                    prev,
                    &x[t * f..(t + 1) * f],
                    &mut scratch,
                    &mut b[t * n..(t + 1) * n],
                    &mut cur[..n],
                    keep_t,
                )
                .map_err(|_| HmmError::ImpossibleSequence { step: t })?;
            if !scratch.lost.within_tolerance() {
                return self.log_lattice(x, keep);
            }
            offset += top;
            scale[t] = c;
        }
        Ok(Lattice {
            n,
            b,
            alpha,
            scale,
            offset,
            comp_exp,
            log: None,
        })
    }

    /// One step of the scaled forward recursion: from the normalised `alpha_{t-1}`
    /// (`None` at the first step) and the observation `x_t` (already transformed), writes
    /// the scaled emissions `b_t` and the normalised `alpha_t`, and returns the emission
    /// offset and the normaliser `c_t`, so that `ln P(x_t | x_<t) = offset + ln c_t`.
    /// `scratch` keeps the step's predicted probabilities and component densities.
    ///
    /// Emissions are taken relative to the best component among the states the chain can
    /// be in at `t`, so that the scaled values cannot all underflow when unreachable
    /// states explain the data better; no logarithm per state is needed.
    pub(crate) fn forward_step(
        &self,
        prev: Option<&[f64]>,
        x_t: &[f64],
        scratch: &mut ForwardScratch,
        b_t: &mut [f64],
        alpha_t: &mut [f64],
        comp_exp: Option<&mut [f64]>,
    ) -> Result<(f64, f64), HmmError> {
        let n = self.n_states();
        ForwardStep {
            hmm: self,
            prev,
            x_t,
            scratch,
            b_t: &mut b_t[..n],
            alpha_t: &mut alpha_t[..n],
            comp_exp,
        }
        .run()
    }

    /// The most probable state path and its log-probability `ln P(O, path)`, in log space
    /// over the sparse predecessor lists (ties go to the lowest predecessor index).
    ///
    /// # Errors
    /// An empty sequence, one whose length is not a multiple of the features, a
    /// non-finite value, or a sequence that no state path can produce.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// // Two states, left to right, emitting around -1 and +1 (one feature).
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-1.0, 1.0], vec![0.1, 0.1])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, e)?;
    /// let x = [-1.0, -0.9, 1.1, 0.8];
    /// let (log_p, path) = hmm.viterbi(&x)?;
    /// assert_eq!(path, vec![0, 0, 1, 1]);
    /// assert!(log_p <= hmm.score(&x)?); // one path's share of the total probability
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn viterbi(&self, x: &[f64]) -> Result<(f64, Vec<usize>), HmmError> {
        self.check(x)?;
        let n = self.n_states();
        let f = self.emissions.n_features();
        // Emissions are evaluated a block of steps at a time (never a (T, n) table).
        let mut logb = vec![0.0; n];
        let mut comps = vec![0.0; n * self.emissions.n_mix()];
        self.emissions
            .log_likelihoods_with(&x[..f], &mut logb, &mut comps);
        let delta: Vec<f64> = (0..n).map(|i| self.start[i].ln() + logb[i]).collect();
        let mut edges = MaxPlusEdges::new(&self.transitions);
        // Back pointers are slots in the target's predecessor list: one byte each where
        // no state has more than 256 predecessors (a quarter of the memory traffic).
        if edges.widest <= 256 {
            self.viterbi_from::<u8>(x, &mut edges, delta, logb, comps)
        } else {
            self.viterbi_from::<u32>(x, &mut edges, delta, logb, comps)
        }
    }

    /// The Viterbi recursion from the first step's `delta`, with back pointers of type
    /// `B`, and the backtrack.
    fn viterbi_from<B: BackPointer + Send>(
        &self,
        x: &[f64],
        edges: &mut MaxPlusEdges,
        mut delta: Vec<f64>,
        mut logb: Vec<f64>,
        mut comps: Vec<f64>,
    ) -> Result<(f64, Vec<usize>), HmmError> {
        let n = self.n_states();
        let f = self.emissions.n_features();
        let t_len = x.len() / f;
        let mut next = vec![f64::NEG_INFINITY; n];
        let mut back = vec![B::default(); t_len * n];
        #[cfg(feature = "rayon")]
        if rayon::current_num_threads() > 1 && t_len > 2 * PARALLEL_CHUNK {
            self.viterbi_steps_in_parallel(x, edges, &mut delta, &mut next, &mut back);
            return self.viterbi_backtrack(edges, &delta, &back, t_len);
        }
        // Emissions a block of steps at a time, into buffers that stay in the caches.
        logb.resize(EMISSION_BLOCK * n, 0.0);
        comps.resize(EMISSION_BLOCK * comps.len(), 0.0);
        let mut t = 1;
        while t < t_len {
            let steps = EMISSION_BLOCK.min(t_len - t);
            let block = &mut logb[..steps * n];
            self.emissions.block_log_likelihoods_with(
                &x[t * f..(t + steps) * f],
                block,
                &mut comps,
            );
            edges.steps(
                &mut delta,
                &mut next,
                block,
                &mut back[t * n..(t + steps) * n],
            );
            t += steps;
        }
        self.viterbi_backtrack(edges, &delta, &back, t_len)
    }

    /// The recursion's steps `1..T` with the emissions of the next chunk of steps
    /// evaluated on the other threads while this chunk's max-plus steps run: the same
    /// values as one thread (each emission is computed alone, the steps in order).
    #[cfg(feature = "rayon")]
    fn viterbi_steps_in_parallel<B: BackPointer + Send>(
        &self,
        x: &[f64],
        edges: &mut MaxPlusEdges,
        delta: &mut Vec<f64>,
        next: &mut Vec<f64>,
        back: &mut [B],
    ) {
        use rayon::prelude::*;
        let (n, f) = (self.n_states(), self.emissions.n_features());
        let k = n * self.emissions.n_mix();
        let t_len = x.len() / f;
        let emissions = |range: std::ops::Range<usize>, out: &mut [f64]| {
            out[..range.len() * n]
                .par_chunks_mut(EMISSION_BLOCK * n)
                .zip(x[range.start * f..range.end * f].par_chunks(EMISSION_BLOCK * f))
                .for_each_init(
                    || vec![0.0; EMISSION_BLOCK * k],
                    |comps, (o, xb)| self.emissions.block_log_likelihoods_with(xb, o, comps),
                );
        };
        let chunk = |c: usize| {
            let a = 1 + c * PARALLEL_CHUNK;
            a.min(t_len)..(a + PARALLEL_CHUNK).min(t_len)
        };
        let (mut cur, mut ahead) = (vec![0.0; PARALLEL_CHUNK * n], vec![0.0; PARALLEL_CHUNK * n]);
        emissions(chunk(0), &mut cur);
        let mut c = 0;
        while !chunk(c).is_empty() {
            let (now, then) = (chunk(c), chunk(c + 1));
            let back_now = &mut back[now.start * n..now.end * n];
            rayon::join(
                || edges.steps(delta, next, &cur[..now.len() * n], back_now),
                || emissions(then, &mut ahead),
            );
            std::mem::swap(&mut cur, &mut ahead);
            c += 1;
        }
    }

    /// The best final state and the path back from it through the back pointers.
    fn viterbi_backtrack<B: BackPointer>(
        &self,
        edges: &MaxPlusEdges,
        delta: &[f64],
        back: &[B],
        t_len: usize,
    ) -> Result<(f64, Vec<usize>), HmmError> {
        let n = self.n_states();
        let (mut state, &best) =
            delta
                .iter()
                .enumerate()
                .fold((0, &f64::NEG_INFINITY), |acc, (i, v)| {
                    if *v > *acc.1 { (i, v) } else { acc }
                });
        if best == f64::NEG_INFINITY {
            return Err(HmmError::ImpossibleSequence { step: t_len - 1 });
        }
        let mut path = vec![0usize; t_len];
        for t in (1..t_len).rev() {
            path[t] = state;
            state = edges.predecessor(state, back[t * n + state].slot());
        }
        path[0] = state;
        Ok((best, path))
    }
}
