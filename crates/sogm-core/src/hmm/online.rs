//! Streaming decoding for an onboard controller: push one observation at a time.
//!
//! After every push the decoder knows the **filtered** class posterior
//! `P(w_t | o_1..o_t)` (the normalised forward variable summed per class). With a lag
//! `L > 0` it also gives **fixed-lag smoothed** decisions: when observation `t` arrives,
//! the posterior of step `t - L` given everything up to `t`, by a backward pass over the
//! last `L + 1` steps. The cost per push is `O(edges + n M F)` plus `O(L edges)` for the
//! smoothing. At the last step of a stream the filtered posterior equals the offline
//! posterior of that step.
//!
//! The filter runs in log space, `ln alpha_t(j) = lse_i(ln alpha_{t-1}(i) + ln a_ij) +
//! ln b_j(o_t) - ln c_t`, normalised at every step: no state is ever rounded to 0, so a
//! state that falls thousands of nats behind and is later the only one the data fit
//! keeps its exact share (a scaled filter drops it below the smallest double, and a
//! stream cannot go back to compute it again, as the offline passes do). A push costs
//! one log-sum-exp per state over its predecessors, a few microseconds for 90 states.
//! The fixed-lag smoother runs Rabiner's scaled backward recursion over the window,
//! and the same recursion in log space where that fails.
//!
//! A stream can be checkpointed and resumed ([`OnlineDecoder::to_json`],
//! [`OnlineDecoder::from_json`]): a versioned JSON document of the model (the model file
//! format of [`file`](super::file)) and the filter's window, every number written so that
//! it reads back to the same bits, so a resumed decoder continues exactly as the original
//! would have:
//!
//! ```json
//! {
//!   "format": "sogm.online_decoder",
//!   "version": 1,
//!   "model": {...},                 // a sogm.class_hmm model file
//!   "lag": 4, "steps": 120, "log_likelihood": -301.2,
//!   "window": [                     // the last min(steps, lag + 1) steps, oldest first
//!     {"log_alpha": [...], "log_b": [...], "log_c": -2.5}   // null for -inf
//!   ]
//! }
//! ```

use super::backward::log_sum_exp;
use super::model::argmax;
use super::{ClassModel, HmmError};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// A decision of the fixed-lag smoother.
///
/// # Example
/// ```
/// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
/// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
/// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
/// let mut online = OnlineDecoder::new(m, 2);
/// let stream = [-2.0, 0.1, -1.8, -2.1];
/// let decisions: Vec<_> = stream.iter().filter_map(|x| online.push(&[*x]).transpose()).collect::<Result<_, _>>()?;
/// // decisions about steps 0 and 1, each seeing two steps further
/// assert_eq!(decisions.iter().map(|d| d.step).collect::<Vec<_>>(), [0, 1]);
/// assert_eq!(decisions[1].class, 0); // the ambiguous 0.1 is read as free once -1.8 and -2.1 arrived
/// assert!((decisions[1].posterior.iter().sum::<f64>() - 1.0).abs() < 1e-12);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LaggedDecision {
    /// The step the decision is about.
    pub step: usize,
    /// The most probable class of that step.
    pub class: usize,
    /// The class posterior of that step given the observations up to `step + lag`.
    pub posterior: Vec<f64>,
}

/// The streaming decoder of a [`ClassModel`].
///
/// # Example
/// ```
/// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
/// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-2.0, -2.0, 2.0, 2.0], vec![0.1; 4])?;
/// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 2, 1, 0.2, e,
///     InputTransform::Identity)?;
/// let mut online = OnlineDecoder::new(m, 1);
/// assert!(online.push(&[-2.1])?.is_none()); // no lagged decision yet
/// let d = online.push(&[-1.9])?.expect("a decision about step 0");
/// assert_eq!((d.step, d.class), (0, 0));
/// online.push(&[2.0])?;
/// assert!(online.filtered()[1] > 0.9);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone)]
pub struct OnlineDecoder {
    model: ClassModel,
    lag: usize,
    /// `ln` of the start probabilities.
    log_start: Vec<f64>,
    /// `ln a_ij` of each state's predecessor edges, in the order of the predecessor
    /// lists.
    log_pred_prob: Vec<f64>,
    /// One observation's component log-densities, `(n M)`.
    comps: Vec<f64>,
    /// The last `lag + 1` steps.
    window: VecDeque<FilterStep>,
    steps: usize,
    log_likelihood: f64,
}

/// One step of the filter.
#[derive(Debug, Clone)]
struct FilterStep {
    /// The normalised `ln alpha_t`, `(n)`.
    log_alpha: Vec<f64>,
    /// The emission log-likelihoods `ln b_j(o_t)`, `(n)`.
    log_b: Vec<f64>,
    /// `ln c_t = ln P(o_t | o_1..o_{t-1})`.
    log_c: f64,
    /// `b_j(o_t) / c_t`, for the smoother's scaled recursion (kept only with a lag).
    ratio: Vec<f64>,
}

impl FilterStep {
    /// A step of a decoder smoothing with `lag` steps.
    fn new(log_alpha: Vec<f64>, log_b: Vec<f64>, log_c: f64, lag: usize) -> Self {
        let ratio = if lag > 0 {
            log_b.iter().map(|lb| (lb - log_c).exp()).collect()
        } else {
            Vec::new()
        };
        Self {
            log_alpha,
            log_b,
            log_c,
            ratio,
        }
    }
}

impl OnlineDecoder {
    /// A decoder at the start of a stream, smoothing with `lag` steps (0: filtering only).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// let online = OnlineDecoder::new(m, 0); // filtering only
    /// assert_eq!((online.steps(), online.lag()), (0, 0));
    /// assert_eq!(online.filtered(), [0.5, 0.5]); // uniform before the first push
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn new(model: ClassModel, lag: usize) -> Self {
        let hmm = model.hmm();
        let (_, _, prob) = hmm.transitions().predecessor_layout();
        Self {
            log_start: hmm.start().iter().map(|p| p.ln()).collect(),
            log_pred_prob: prob.iter().map(|p| p.ln()).collect(),
            comps: vec![0.0; hmm.n_states() * hmm.emissions().n_mix()],
            model,
            lag,
            // The window grows as needed: a huge lag must not be an allocation up front.
            window: VecDeque::with_capacity(lag.saturating_add(1).min(1024)),
            steps: 0,
            log_likelihood: 0.0,
        }
    }

    /// The model.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// let online = OnlineDecoder::new(m.clone(), 3);
    /// assert_eq!(online.model(), &m);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn model(&self) -> &ClassModel {
        &self.model
    }

    /// Observations pushed so far.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// let mut online = OnlineDecoder::new(m, 0);
    /// online.push(&[1.0])?;
    /// online.push(&[2.0])?;
    /// assert_eq!(online.steps(), 2);
    /// assert!(online.push(&[f64::NAN]).is_err());
    /// assert_eq!(online.steps(), 2); // a refused observation changes nothing
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The smoothing lag.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// assert_eq!(OnlineDecoder::new(m, 5).lag(), 5);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn lag(&self) -> usize {
        self.lag
    }

    /// `ln P(o_1..o_t)` of the observations pushed so far.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// let mut online = OnlineDecoder::new(m.clone(), 0);
    /// let x = [-2.0, -1.5, 2.2];
    /// for v in x {
    ///     online.push(&[v])?;
    /// }
    /// // the stream's log-likelihood is the offline score of the same observations
    /// assert!((online.log_likelihood() - m.hmm().score(&x)?).abs() < 1e-9);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn log_likelihood(&self) -> f64 {
        self.log_likelihood
    }

    /// Forgets the stream and starts again.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// let mut online = OnlineDecoder::new(m, 1);
    /// online.push(&[2.0])?;
    /// online.reset();
    /// assert_eq!((online.steps(), online.log_likelihood()), (0, 0.0));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn reset(&mut self) {
        self.window.clear();
        self.steps = 0;
        self.log_likelihood = 0.0;
    }

    /// Pushes one observation (`F` values, before the transform). Returns the lagged
    /// decision about step `t - lag` once `lag` further observations have arrived.
    ///
    /// # Errors
    /// A wrong length, NaN, values outside `[0, 1]` with the logit transform, or an
    /// observation impossible under the model; the decoder is then unchanged.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// // probabilities in, as a SOGM path delivers them (logit transform)
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// let mut online = OnlineDecoder::new(m, 1);
    /// assert!(online.push(&[0.1])?.is_none());
    /// assert_eq!(online.push(&[0.12])?.map(|d| (d.step, d.class)), Some((0, 0)));
    /// assert!(online.push(&[1.3]).is_err()); // not a probability
    /// assert!(online.push(&[0.1, 0.2]).is_err()); // one feature expected
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn push(&mut self, x: &[f64]) -> Result<Option<LaggedDecision>, HmmError> {
        let hmm = self.model.hmm();
        let f = hmm.emissions().n_features();
        if x.len() != f {
            return Err(HmmError::LengthMismatch {
                argument: "x",
                expected: f,
                got: x.len(),
            });
        }
        let z = self.model.transform().apply(x)?;
        let n = hmm.n_states();
        let mut log_b = vec![0.0; n];
        hmm.emissions()
            .log_likelihoods_with(&z, &mut log_b, &mut self.comps);
        let mut log_alpha = match self.window.back() {
            None => self.log_start.clone(),
            Some(prev) => {
                let (offsets, from, _) = hmm.transitions().predecessor_layout();
                (0..n)
                    .map(|j| {
                        let r = offsets[j]..offsets[j + 1];
                        log_sum_exp(
                            from[r.clone()]
                                .iter()
                                .zip(&self.log_pred_prob[r])
                                .map(|(&i, lp)| prev.log_alpha[i] + lp),
                        )
                    })
                    .collect()
            }
        };
        log_alpha.iter_mut().zip(&log_b).for_each(|(a, b)| *a += b);
        // Normalise relative to the largest term first: subtracting it is exact for the
        // terms that matter, where `a - ln c` would lose the small logarithm of the sum
        // once |ln alpha| is huge (the filtered posterior then summed to 2).
        let top = log_alpha.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !(top > f64::NEG_INFINITY && top.is_finite()) || log_alpha.iter().any(|a| a.is_nan()) {
            return Err(HmmError::ImpossibleSequence { step: self.steps });
        }
        log_alpha.iter_mut().for_each(|a| *a -= top);
        let log_c_rel = log_sum_exp(log_alpha.iter().copied());
        log_alpha.iter_mut().for_each(|a| *a -= log_c_rel);
        let log_c = top + log_c_rel;
        self.log_likelihood += log_c;
        self.window
            .push_back(FilterStep::new(log_alpha, log_b, log_c, self.lag));
        if self.window.len() > self.lag.saturating_add(1) {
            self.window.pop_front();
        }
        self.steps += 1;
        if self.steps <= self.lag {
            return Ok(None);
        }
        let posterior = self.smoothed_oldest();
        Ok(Some(LaggedDecision {
            step: self.steps - 1 - self.lag,
            class: argmax(&posterior),
            posterior,
        }))
    }

    /// The filtered class posterior `P(w_t | o_1..o_t)` of the last step (uniform before
    /// the first push).
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// let mut online = OnlineDecoder::new(m.clone(), 0);
    /// let x = [-2.0, 1.9, 2.1];
    /// for v in x {
    ///     online.push(&[v])?;
    /// }
    /// // at the last step the filtered posterior is the offline posterior
    /// let (_, offline) = m.class_posteriors(&x)?;
    /// assert!(online.filtered().iter().zip(&offline[4..]).all(|(a, b)| (a - b).abs() < 1e-9));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn filtered(&self) -> Vec<f64> {
        let c = self.model.classes().len();
        match self.window.back() {
            None => vec![1.0 / c as f64; c],
            Some(last) => {
                let alpha: Vec<f64> = last.log_alpha.iter().map(|a| a.exp()).collect();
                self.model.to_classes(&alpha)
            }
        }
    }

    /// The most probable class of the last step under the filtered posterior.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::Identity)?;
    /// let mut online = OnlineDecoder::new(m, 0);
    /// online.push(&[2.1])?;
    /// assert_eq!(online.filtered_class(), 1);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn filtered_class(&self) -> usize {
        argmax(&self.filtered())
    }

    /// The class posterior of the oldest step in the window given all steps in it.
    fn smoothed_oldest(&self) -> Vec<f64> {
        let hmm = self.model.hmm();
        let n = hmm.n_states();
        let t = hmm.transitions();
        let log_alpha = &self.window[0].log_alpha;
        let alpha: Vec<f64> = log_alpha.iter().map(|a| a.exp()).collect();
        // Rabiner's scaled recursion over the window, with b_j / c = exp(ln b_j - ln c),
        // checked as in the offline pass (`backward`); in log space where it fails.
        let mut beta = vec![1.0; n];
        let mut next = vec![0.0; n];
        for k in (1..self.window.len()).rev() {
            let ratio = &self.window[k].ratio;
            for (i, bi) in next.iter_mut().enumerate() {
                *bi = t
                    .successors(i)
                    .map(|(j, p)| p * ratio[j] * beta[j])
                    .sum::<f64>();
            }
            std::mem::swap(&mut beta, &mut next);
        }
        let mut gamma: Vec<f64> = alpha.iter().zip(&beta).map(|(a, b)| a * b).collect();
        let s: f64 = gamma.iter().sum();
        if (s - 1.0).abs() < 1e-6 && beta.iter().all(|b| b.is_finite()) {
            gamma.iter_mut().for_each(|g| *g /= s);
        } else {
            let mut lbeta = vec![0.0; n];
            for k in (1..self.window.len()).rev() {
                let step = &self.window[k];
                for (i, lb) in next.iter_mut().enumerate() {
                    let terms = t
                        .row(i)
                        .map(|e| (t.targets()[e], t.probs()[e]))
                        .map(|(j, p)| p.ln() + step.log_b[j] + lbeta[j]);
                    *lb = log_sum_exp(terms) - step.log_c;
                }
                std::mem::swap(&mut lbeta, &mut next);
            }
            let lg: Vec<f64> = log_alpha.iter().zip(&lbeta).map(|(a, b)| a + b).collect();
            let total = log_sum_exp(lg.iter().copied());
            gamma = lg.iter().map(|l| (l - total).exp()).collect();
            let s: f64 = gamma.iter().sum();
            gamma.iter_mut().for_each(|g| *g /= s);
        }
        self.model.to_classes(&gamma)
    }
}

/// The `format` field of a stream checkpoint.
pub const STREAM_FORMAT: &str = "sogm.online_decoder";
/// The checkpoint version this library writes and the newest it reads.
pub const STREAM_VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StreamFile {
    format: String,
    version: u32,
    model: serde_json::Value,
    lag: usize,
    steps: usize,
    log_likelihood: f64,
    window: Vec<StepFile>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepFile {
    /// `None` for `-inf`.
    log_alpha: Vec<Option<f64>>,
    log_b: Vec<Option<f64>>,
    log_c: f64,
}

fn bad_stream(reason: impl Into<String>) -> HmmError {
    HmmError::InvalidArgument {
        argument: "stream checkpoint",
        expected: format!("a {STREAM_FORMAT} document of version <= {STREAM_VERSION}"),
        got: reason.into(),
    }
}

impl OnlineDecoder {
    /// The stream as a JSON checkpoint (see the [module docs](self)), to resume with
    /// [`Self::from_json`].
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-2.0, -2.0, 2.0, 2.0], vec![0.1; 4])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 2, 1, 0.2, e,
    ///     InputTransform::Identity)?;
    /// let mut online = OnlineDecoder::new(m, 1);
    /// online.push(&[-2.1])?;
    /// let mut resumed = OnlineDecoder::from_json(&online.to_json())?;
    /// assert_eq!(resumed.push(&[2.0])?, online.push(&[2.0])?);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn to_json(&self) -> String {
        let finite = |v: &[f64]| -> Vec<Option<f64>> {
            v.iter()
                .map(|&x| (x > f64::NEG_INFINITY).then_some(x))
                .collect()
        };
        let model = serde_json::from_str(&self.model.to_json(None)).unwrap_or_default();
        let file = StreamFile {
            format: STREAM_FORMAT.into(),
            version: STREAM_VERSION,
            model,
            lag: self.lag,
            steps: self.steps,
            log_likelihood: self.log_likelihood,
            window: self
                .window
                .iter()
                .map(|s| StepFile {
                    log_alpha: finite(&s.log_alpha),
                    log_b: finite(&s.log_b),
                    log_c: s.log_c,
                })
                .collect(),
        };
        serde_json::to_string(&file).unwrap_or_default()
    }

    /// Resumes a stream from a checkpoint written by [`Self::to_json`].
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform, OnlineDecoder};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![0.1; 2])?;
    /// let m = ClassModel::bakis(vec!["a".into(), "b".into()], 1, 1, 0.2, e,
    ///     InputTransform::Identity)?;
    /// let mut online = OnlineDecoder::new(m, 0);
    /// online.push(&[0.9])?;
    /// let resumed = OnlineDecoder::from_json(&online.to_json())?;
    /// assert_eq!((resumed.steps(), resumed.filtered()), (1, online.filtered()));
    /// assert!(OnlineDecoder::from_json("{}").is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    ///
    /// # Errors
    /// Another format, a newer version, unknown or missing fields, an invalid model, or a
    /// window that does not fit the model, the lag and the step count (wrong lengths,
    /// NaN, a filter that does not sum to one).
    pub fn from_json(text: &str) -> Result<Self, HmmError> {
        let f: StreamFile =
            serde_json::from_str(text).map_err(|e| bad_stream(format!("unreadable: {e}")))?;
        if f.format != STREAM_FORMAT {
            return Err(bad_stream(format!("format {:?}", f.format)));
        }
        if f.version > STREAM_VERSION || f.version == 0 {
            return Err(bad_stream(format!("version {}", f.version)));
        }
        let (model, _) = ClassModel::from_json(&f.model.to_string())?;
        let n = model.hmm().n_states();
        let want = f.steps.min(f.lag.saturating_add(1));
        if f.window.len() != want {
            return Err(bad_stream(format!(
                "{} window steps for {} steps with lag {} (expected {want})",
                f.window.len(),
                f.steps,
                f.lag
            )));
        }
        if !f.log_likelihood.is_finite() {
            return Err(bad_stream("a log-likelihood that is not finite"));
        }
        let mut decoder = Self::new(model, f.lag);
        for (k, step) in f.window.into_iter().enumerate() {
            let values = |v: Vec<Option<f64>>, what: &str| -> Result<Vec<f64>, HmmError> {
                if v.len() != n || v.iter().any(|x| x.is_some_and(|x| !x.is_finite())) {
                    return Err(bad_stream(format!(
                        "window step {k}: {what} of {} finite values or null expected",
                        n
                    )));
                }
                Ok(v.into_iter()
                    .map(|x| x.unwrap_or(f64::NEG_INFINITY))
                    .collect())
            };
            let log_alpha = values(step.log_alpha, "log_alpha")?;
            let log_b = values(step.log_b, "log_b")?;
            let total = log_sum_exp(log_alpha.iter().copied());
            if !(total.abs() < 1e-9 && step.log_c.is_finite()) {
                return Err(bad_stream(format!(
                    "window step {k}: a filter that sums to exp({total}) with log_c {}",
                    step.log_c
                )));
            }
            decoder
                .window
                .push_back(FilterStep::new(log_alpha, log_b, step.log_c, f.lag));
        }
        decoder.steps = f.steps;
        decoder.log_likelihood = f.log_likelihood;
        Ok(decoder)
    }
}
