//! The path decoder: an HMM whose states belong to classes (the paper's hierarchical
//! Bakis model), with its input transform — what a controller loads and runs.
//!
//! A [`ClassModel`] decodes the class of every step of a path: class posteriors
//! `P(w_t = c | O)` are sums of state posteriors over the class's states; the class path
//! is read off the Viterbi state path or the posteriors (MAP). It is the unit of the model
//! file ([`file`](super::file)) and of the [`OnlineDecoder`](super::OnlineDecoder).

use super::{Hmm, HmmError, InputTransform, Transitions};

/// How a class path is decoded.
///
/// # Example
/// ```
/// use sogm_core::hmm::{ClassModel, Decoding, Gmm, InputTransform};
/// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-2.0, -2.0, 2.0, 2.0], vec![0.5; 4])?;
/// let m = ClassModel::bakis(vec!["ground".into(), "table".into()], 2, 1, 0.05, e, InputTransform::logit())?;
/// let x = [0.1, 0.1, 0.55, 0.1, 0.1]; // one ambiguous step inside a ground stretch
/// // Viterbi keeps the whole path consistent; MAP decides each step from its marginal
/// assert_eq!(m.decode_classes(&x, Decoding::Viterbi)?, [0, 0, 0, 0, 0]);
/// assert_eq!(m.decode_classes(&x, Decoding::Map)?.len(), 5);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decoding {
    /// The class of each state of the most probable state path.
    Viterbi,
    /// The most probable class at each step (marginal, from the class posteriors).
    Map,
}

/// An HMM over classes: states, their classes, and the transform of the observations.
///
/// # Example
/// ```
/// use sogm_core::hmm::{ClassModel, Decoding, Gmm, Hmm, InputTransform, Transitions};
/// // by hand: three states, the first two are "free", the last "object"
/// let t = Transitions::from_edges(3, &[(0, 0, 0.8), (0, 1, 0.2), (1, 1, 0.8), (1, 2, 0.2), (2, 2, 1.0)])?;
/// let e = Gmm::diag(3, 1, 1, vec![1.0; 3], vec![-2.0, -1.0, 2.0], vec![0.3; 3])?;
/// let hmm = Hmm::new(vec![1.0, 0.0, 0.0], t, e)?;
/// let m = ClassModel::new(hmm, vec!["free".into(), "object".into()], vec![0, 0, 1], InputTransform::logit())?;
/// assert_eq!(m.decode_classes(&[0.12, 0.3, 0.88, 0.9], Decoding::Viterbi)?, [0, 0, 1, 1]);
/// # Ok::<(), sogm_core::hmm::HmmError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ClassModel {
    hmm: Hmm,
    classes: Vec<String>,
    state_class: Vec<usize>,
    transform: InputTransform,
}

impl ClassModel {
    /// Checks and builds a model.
    ///
    /// # Errors
    /// No or duplicate class names, a state map of the wrong length or naming a class
    /// that does not exist, a class without states, an invalid transform.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, Hmm, InputTransform, Transitions};
    /// let hmm = || -> Result<Hmm, sogm_core::hmm::HmmError> {
    ///     Hmm::new(vec![1.0, 0.0], Transitions::bakis(1, 2, 1, 0.0)?, Gmm::diag(2, 1, 1, vec![1.0; 2], vec![0.0; 2], vec![1.0; 2])?)
    /// };
    /// assert!(ClassModel::new(hmm()?, vec!["a".into(), "b".into()], vec![0, 1], InputTransform::Identity).is_ok());
    /// // every class needs a state, and names must be unique
    /// assert!(ClassModel::new(hmm()?, vec!["a".into(), "b".into()], vec![0, 0], InputTransform::Identity).is_err());
    /// assert!(ClassModel::new(hmm()?, vec!["a".into(), "a".into()], vec![0, 1], InputTransform::Identity).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn new(
        hmm: Hmm,
        classes: Vec<String>,
        state_class: Vec<usize>,
        transform: InputTransform,
    ) -> Result<Self, HmmError> {
        if classes.is_empty() {
            return Err(HmmError::InvalidArgument {
                argument: "classes",
                expected: "at least one class".into(),
                got: "none".into(),
            });
        }
        for (i, c) in classes.iter().enumerate() {
            if classes[..i].contains(c) {
                return Err(HmmError::InvalidArgument {
                    argument: "classes",
                    expected: "unique class names".into(),
                    got: format!("{c:?} twice"),
                });
            }
        }
        if state_class.len() != hmm.n_states() {
            return Err(HmmError::LengthMismatch {
                argument: "state_class",
                expected: hmm.n_states(),
                got: state_class.len(),
            });
        }
        if let Some(&c) = state_class.iter().find(|&&c| c >= classes.len()) {
            return Err(HmmError::InvalidArgument {
                argument: "state_class",
                expected: format!("class indices below {}", classes.len()),
                got: format!("{c}"),
            });
        }
        for (c, name) in classes.iter().enumerate() {
            if !state_class.contains(&c) {
                return Err(HmmError::InvalidArgument {
                    argument: "state_class",
                    expected: "every class with at least one state".into(),
                    got: format!("no state for class {name:?}"),
                });
            }
        }
        transform.validate()?;
        Ok(Self {
            hmm,
            classes,
            state_class,
            transform,
        })
    }

    /// The paper's model with default parameters: `classes.len()` Bakis chains of
    /// `n_per_class` states ([`Transitions::bakis`]) and the given emissions; start
    /// uniform over the chains' first states.
    ///
    /// # Errors
    /// No classes, no states per class, an exit probability outside `[0, 1)` (0 with one
    /// class), or emissions with another number of states than `classes.len() *
    /// n_per_class`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// // Two classes of two states each; the first class emits logits near -2, the second near 2.
    /// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-2.0, -2.0, 2.0, 2.0], vec![0.1; 4])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "table".into()], 2, 1, 0.2, e,
    ///     InputTransform::Logit { eps: 1e-6 })?;
    /// assert_eq!(m.state_class(), &[0, 0, 1, 1]);
    /// assert_eq!(m.hmm().transitions().prob(1, 2), 0.2); // the first chain's exit
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn bakis(
        classes: Vec<String>,
        n_per_class: usize,
        max_jump: usize,
        exit: f64,
        emissions: super::Gmm,
        transform: InputTransform,
    ) -> Result<Self, HmmError> {
        let c = classes.len();
        let transitions = Transitions::bakis(c, n_per_class, max_jump, exit)?;
        let mut start = vec![0.0; c * n_per_class];
        for k in 0..c {
            start[k * n_per_class] = 1.0 / c as f64;
        }
        let hmm = Hmm::new(start, transitions, emissions)?;
        let state_class = (0..c * n_per_class).map(|s| s / n_per_class).collect();
        Self::new(hmm, classes, state_class, transform)
    }

    /// The HMM.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(6, 1, 1, vec![1.0; 6], vec![0.0; 6], vec![1.0; 6])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "table".into(), "object".into()], 2, 1, 0.1, e, InputTransform::logit())?;
    /// assert_eq!(m.hmm().n_states(), 6);
    /// assert_eq!(m.hmm().start(), [1.0 / 3.0, 0.0, 1.0 / 3.0, 0.0, 1.0 / 3.0, 0.0]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn hmm(&self) -> &Hmm {
        &self.hmm
    }

    /// Class names.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![0.0; 2], vec![1.0; 2])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "table".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// assert_eq!(m.classes(), ["ground", "table"]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// The class of every state.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(6, 1, 1, vec![1.0; 6], vec![0.0; 6], vec![1.0; 6])?;
    /// let m = ClassModel::bakis(vec!["a".into(), "b".into()], 3, 1, 0.1, e, InputTransform::logit())?;
    /// assert_eq!(m.state_class(), [0, 0, 0, 1, 1, 1]); // state c * J + s belongs to class c
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn state_class(&self) -> &[usize] {
        &self.state_class
    }

    /// The input transform.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![0.0; 2], vec![1.0; 2])?;
    /// let m = ClassModel::bakis(vec!["a".into(), "b".into()], 1, 1, 0.1, e, InputTransform::Logit { eps: 1e-3 })?;
    /// assert_eq!(m.transform(), InputTransform::Logit { eps: 1e-3 });
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn transform(&self) -> InputTransform {
        self.transform
    }

    /// Index of a class by name.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![0.0; 2], vec![1.0; 2])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "table".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// assert_eq!(m.class_index("table")?, 1);
    /// assert!(m.class_index("object").unwrap_err().to_string().contains("ground"));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn class_index(&self, name: &str) -> Result<usize, HmmError> {
        self.classes
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| HmmError::InvalidArgument {
                argument: "class",
                expected: format!("one of {:?}", self.classes),
                got: format!("{name:?}"),
            })
    }

    /// Sums state probabilities `(T, n)` into class probabilities `(T, C)`.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// // Two classes of two states each; the first class emits logits near -2, the second near 2.
    /// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-2.0, -2.0, 2.0, 2.0], vec![0.1; 4])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "table".into()], 2, 1, 0.2, e,
    ///     InputTransform::Logit { eps: 1e-6 })?;
    /// assert_eq!(m.to_classes(&[0.25, 0.25, 0.5, 0.0]), vec![0.5, 0.5]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn to_classes(&self, state_probs: &[f64]) -> Vec<f64> {
        let (n, c) = (self.hmm.n_states(), self.classes.len());
        let mut out = vec![0.0; state_probs.len() / n * c];
        for (row, o) in state_probs.chunks_exact(n).zip(out.chunks_exact_mut(c)) {
            for (s, p) in row.iter().enumerate() {
                o[self.state_class[s]] += p;
            }
        }
        out
    }

    /// Log-likelihood and class posteriors `(T, C)` of one sequence of observations
    /// (before the transform, `(T, F)` row-major).
    ///
    /// # Errors
    /// Observations the transform refuses (outside `[0, 1]` for the logit), and the
    /// errors of [`Hmm::posteriors`].
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// // Two classes of two states each; the first class emits logits near -2, the second near 2.
    /// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-2.0, -2.0, 2.0, 2.0], vec![0.1; 4])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "table".into()], 2, 1, 0.2, e,
    ///     InputTransform::Logit { eps: 1e-6 })?;
    /// let (log_likelihood, p) = m.class_posteriors(&[0.1, 0.1, 0.9, 0.9])?; // (T, C) = (4, 2)
    /// assert!(log_likelihood.is_finite() && p[0] > 0.9 && p[7] > 0.9);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn class_posteriors(&self, x: &[f64]) -> Result<(f64, Vec<f64>), HmmError> {
        let z = self.transform.apply(x)?;
        let p = self.hmm.posteriors(&z)?;
        Ok((p.log_likelihood, self.to_classes(&p.gamma)))
    }

    /// The class of every step of one sequence.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Decoding, Gmm, InputTransform};
    /// let e = Gmm::diag(4, 1, 1, vec![1.0; 4], vec![-2.0, -2.0, 2.0, 2.0], vec![0.1; 4])?;
    /// let m = ClassModel::bakis(vec!["ground".into(), "table".into()], 2, 1, 0.2, e,
    ///     InputTransform::Logit { eps: 1e-6 })?;
    /// // Probabilities 0.1 (logit -2.2) then 0.9 (logit 2.2).
    /// let classes = m.decode_classes(&[0.1, 0.12, 0.1, 0.9, 0.88, 0.9], Decoding::Viterbi)?;
    /// assert_eq!(classes, vec![0, 0, 0, 1, 1, 1]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn decode_classes(&self, x: &[f64], decoding: Decoding) -> Result<Vec<usize>, HmmError> {
        match decoding {
            Decoding::Viterbi => {
                let z = self.transform.apply(x)?;
                let (_, path) = self.hmm.viterbi(&z)?;
                Ok(path.into_iter().map(|s| self.state_class[s]).collect())
            }
            Decoding::Map => {
                let (_, post) = self.class_posteriors(x)?;
                let c = self.classes.len();
                Ok(post.chunks_exact(c).map(argmax).collect())
            }
        }
    }

    /// Replaces the HMM (after training), keeping classes and transform.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, Hmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![1.0; 2])?;
    /// let m = ClassModel::bakis(vec!["a".into(), "b".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// // new emissions, e.g. after training, with the same classes and transform
    /// let e2 = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let hmm = Hmm::new(m.hmm().start().to_vec(), m.hmm().transitions().clone(), e2)?;
    /// let trained = m.with_hmm(hmm)?;
    /// assert_eq!((trained.classes(), trained.hmm().emissions().means()), (m.classes(), &[-2.0, 2.0][..]));
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn with_hmm(&self, hmm: Hmm) -> Result<Self, HmmError> {
        Self::new(
            hmm,
            self.classes.clone(),
            self.state_class.clone(),
            self.transform,
        )
    }
}

/// Index of the largest value (the first on ties).
pub(crate) fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best
}
