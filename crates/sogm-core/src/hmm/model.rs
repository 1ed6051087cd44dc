//! The path decoder: an HMM whose states belong to classes (the paper's hierarchical
//! Bakis model), with its input transform — what a controller loads and runs.
//!
//! A [`ClassModel`] decodes the class of every step of a path: class posteriors
//! `P(w_t = c | O)` are sums of state posteriors over the class's states; the class path
//! is read off the Viterbi state path or the posteriors (MAP). It is the unit of the model
//! file ([`file`](super::file)) and of the [`OnlineDecoder`](super::OnlineDecoder).

use super::{Hmm, HmmError, InputTransform, Transitions};

/// How a class path is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decoding {
    /// The class of each state of the most probable state path.
    Viterbi,
    /// The most probable class at each step (marginal, from the class posteriors).
    Map,
}

/// An HMM over classes: states, their classes, and the transform of the observations.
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
    pub fn hmm(&self) -> &Hmm {
        &self.hmm
    }

    /// Class names.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// The class of every state.
    pub fn state_class(&self) -> &[usize] {
        &self.state_class
    }

    /// The input transform.
    pub fn transform(&self) -> InputTransform {
        self.transform
    }

    /// Index of a class by name.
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
