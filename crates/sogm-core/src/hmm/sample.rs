//! Drawing sequences from a model, reproducibly from a seed (ChaCha8).

use super::{Hmm, HmmError};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Index drawn from the distribution `p` (entries summing to one) by inversion.
fn categorical(rng: &mut ChaCha8Rng, p: impl Iterator<Item = (usize, f64)>) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    let mut last = 0;
    for (i, w) in p {
        if w <= 0.0 {
            continue;
        }
        acc += w;
        last = i;
        if u < acc {
            return i;
        }
    }
    last
}

impl Hmm {
    /// Draws `n` observations (`(n, F)` row-major, in the emissions' feature space) and
    /// their states. The same seed gives the same sequence on every platform.
    ///
    /// # Errors
    /// [`HmmError::InvalidArgument`] (argument `n_samples`) when the `(n, F)` array and
    /// the `n` states cannot be allocated; nothing is drawn then.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 1, 1.0), (1, 0, 1.0)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-5.0, 5.0], vec![0.01, 0.01])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, e)?;
    /// let (x, states) = hmm.sample(4, 7)?;
    /// assert_eq!(states, vec![0, 1, 0, 1]);
    /// assert!(x[0] < 0.0 && x[1] > 0.0);
    /// assert_eq!(hmm.sample(4, 7)?, (x, states));
    /// assert!(hmm.sample(usize::MAX / 2, 7).is_err()); // refused, not an abort
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn sample(&self, n: usize, seed: u64) -> Result<(Vec<f64>, Vec<usize>), HmmError> {
        self.sample_from(n, seed, None)
    }

    /// [`Hmm::sample`] with the first state given (`Some`, hmmlearn's `currstate`) instead
    /// of drawn from the start probabilities.
    ///
    /// # Errors
    /// As [`Hmm::sample`], and [`HmmError::InvalidArgument`] (argument `currstate`) for a
    /// state that does not exist.
    ///
    /// # Example
    /// ```
    /// use sogm_core::hmm::{Gmm, Hmm, Transitions};
    /// let t = Transitions::from_edges(2, &[(0, 1, 1.0), (1, 0, 1.0)])?;
    /// let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![-5.0, 5.0], vec![0.01, 0.01])?;
    /// let hmm = Hmm::new(vec![1.0, 0.0], t, e)?;
    /// assert_eq!(hmm.sample_from(3, 7, Some(1))?.1, vec![1, 0, 1]);
    /// assert!(hmm.sample_from(3, 7, Some(2)).is_err());
    /// # Ok::<(), sogm_core::hmm::HmmError>(())
    /// ```
    pub fn sample_from(
        &self,
        n: usize,
        seed: u64,
        first: Option<usize>,
    ) -> Result<(Vec<f64>, Vec<usize>), HmmError> {
        if let Some(s) = first.filter(|&s| s >= self.n_states()) {
            return Err(HmmError::InvalidArgument {
                argument: "currstate",
                expected: format!("a state below {}", self.n_states()),
                got: format!("{s}"),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let e = self.emissions();
        let (m, f) = (e.n_mix(), e.n_features());
        let too_many = || HmmError::InvalidArgument {
            argument: "n_samples",
            expected: "a number of samples whose observations and states fit in memory".into(),
            got: format!("{n} samples of {f} features"),
        };
        let mut x: Vec<f64> = Vec::new();
        let mut states: Vec<usize> = Vec::new();
        x.try_reserve_exact(n.checked_mul(f).ok_or_else(too_many)?)
            .map_err(|_| too_many())?;
        states.try_reserve_exact(n).map_err(|_| too_many())?;
        let mut s = match first {
            Some(s) => s,
            None => categorical(&mut rng, self.start().iter().copied().enumerate()),
        };
        for t in 0..n {
            if t > 0 {
                s = categorical(&mut rng, self.transitions().successors(s));
            }
            states.push(s);
            let k = categorical(
                &mut rng,
                e.weights()[s * m..(s + 1) * m].iter().copied().enumerate(),
            );
            let idx = s * m + k;
            let l = e.cholesky_factor(idx);
            let z: Vec<f64> = (0..f).map(|_| rng.sample(StandardNormal)).collect();
            for d in 0..f {
                let lz: f64 = (0..=d).map(|j| l[d * f + j] * z[j]).sum();
                x.push(e.means()[idx * f + d] + lz);
            }
        }
        Ok((x, states))
    }
}
