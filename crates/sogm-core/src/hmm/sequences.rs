//! Many sequences at once: scoring, posteriors and decoding of a batch of sequences, in
//! parallel over the sequences with the `rayon` feature.
//!
//! Each sequence is computed on its own, and the results come back in sequence order,
//! with the first error in sequence order, so they do not depend on the number of
//! threads.

use super::{ClassModel, Decoding, Hmm, HmmError, Posteriors};

/// `f` of every sequence, in sequence order (in parallel with the `rayon` feature).
pub(crate) fn each_sequence<T, F>(sequences: &[&[f64]], f: F) -> Result<Vec<T>, HmmError>
where
    T: Send,
    F: Fn(&[f64]) -> Result<T, HmmError> + Sync,
{
    // On one thread, on the calling thread: a pool's worker would take the work for no
    // gain (and was measured slower on this project's 2-core machine).
    #[cfg(feature = "rayon")]
    if rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        let per: Vec<Result<T, HmmError>> = sequences.par_iter().map(|x| f(x)).collect();
        return per.into_iter().collect();
    }
    sequences.iter().map(|x| f(x)).collect()
}

impl Hmm {
    /// [`Hmm::score`] of every sequence, in order.
    ///
    /// # Errors
    /// The first error of a sequence, in sequence order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(1, &[(0, 0, 1.0)])?;
    /// let hmm = Hmm::new(vec![1.0], t, Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0])?)?;
    /// let (a, b) = (vec![0.1, -0.2], vec![1.5]);
    /// let scores = hmm.score_sequences(&[&a, &b])?;
    /// assert_eq!(scores, vec![hmm.score(&a)?, hmm.score(&b)?]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn score_sequences(&self, sequences: &[&[f64]]) -> Result<Vec<f64>, HmmError> {
        each_sequence(sequences, |x| self.score(x))
    }

    /// [`Hmm::posteriors`] of every sequence, in order.
    ///
    /// # Errors
    /// The first error of a sequence, in sequence order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![0.5; 2])?)?;
    /// let (a, b) = (vec![-1.0, 1.0, 1.0], vec![-0.5]);
    /// let post = hmm.posteriors_sequences(&[&a, &b])?;
    /// assert_eq!((post[0].gamma.len(), post[1].gamma.len()), (6, 2)); // (T, n) each
    /// assert_eq!(post[1], hmm.posteriors(&b)?);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn posteriors_sequences(&self, sequences: &[&[f64]]) -> Result<Vec<Posteriors>, HmmError> {
        each_sequence(sequences, |x| self.posteriors(x))
    }

    /// [`Hmm::viterbi`] of every sequence, in order.
    ///
    /// # Errors
    /// The first error of a sequence, in sequence order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 1, 1.0)])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-1.0, 1.0], vec![0.5; 2])?)?;
    /// let (a, b) = (vec![-1.0, 1.0, 1.0], vec![-1.0, -1.2]);
    /// let paths = hmm.viterbi_sequences(&[&a, &b])?;
    /// assert_eq!((paths[0].1.as_slice(), paths[1].1.as_slice()), (&[0, 1, 1][..], &[0, 0][..]));
    /// // the first error in sequence order, whatever the thread count
    /// assert!(hmm.viterbi_sequences(&[&a, &[], &[f64::NAN]]).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn viterbi_sequences(
        &self,
        sequences: &[&[f64]],
    ) -> Result<Vec<(f64, Vec<usize>)>, HmmError> {
        each_sequence(sequences, |x| self.viterbi(x))
    }
}

impl ClassModel {
    /// [`ClassModel::class_posteriors`] of every sequence, in order.
    ///
    /// # Errors
    /// The first error of a sequence, in sequence order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// let out = m.class_posteriors_sequences(&[&[0.1, 0.9], &[0.9]])?;
    /// assert_eq!((out[0].1.len(), out[1].1.len()), (4, 2)); // (T, C) each
    /// assert_eq!(out[1], m.class_posteriors(&[0.9])?);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn class_posteriors_sequences(
        &self,
        sequences: &[&[f64]],
    ) -> Result<Vec<(f64, Vec<f64>)>, HmmError> {
        each_sequence(sequences, |x| self.class_posteriors(x))
    }

    /// [`ClassModel::decode_classes`] of every sequence, in order.
    ///
    /// # Errors
    /// The first error of a sequence, in sequence order.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{ClassModel, Decoding, Gmm, InputTransform};
    /// let e = Gmm::diag(2, 1, 1, vec![1.0; 2], vec![-2.0, 2.0], vec![0.5; 2])?;
    /// let m = ClassModel::bakis(vec!["free".into(), "object".into()], 1, 1, 0.1, e, InputTransform::logit())?;
    /// let paths = m.decode_classes_sequences(&[&[0.1, 0.1, 0.9], &[0.95, 0.9]], Decoding::Viterbi)?;
    /// assert_eq!(paths, [vec![0, 0, 1], vec![1, 1]]);
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn decode_classes_sequences(
        &self,
        sequences: &[&[f64]],
        decoding: Decoding,
    ) -> Result<Vec<Vec<usize>>, HmmError> {
        each_sequence(sequences, |x| self.decode_classes(x, decoding))
    }
}
