//! The prediction step of the forward recursion over sparse transitions:
//! `pred[j] = sum_i alpha[i] a_ij`, with the same products and sums as a walk over each
//! state's predecessor list.
//!
//! Where no state has more than four predecessors (Bakis chains have three), each list
//! is padded to a fixed length with edges of probability 0 from the state itself, so
//! that the states' sums run side by side instead of waiting on each other's loop exits
//! (as [`max_plus`](super::max_plus) does for Viterbi). A padding edge adds `+0`, which
//! leaves every sum as it was. The same step can carry a second vector along the same
//! edges (the forward pass's bound on the mass it dropped).

/// The edges of the prediction step, by target (see the [module docs](self)).
#[derive(Debug, Clone)]
pub(crate) struct SumProductEdges {
    /// Predecessors per state after padding (0: unpadded, use `offsets`).
    width: usize,
    offsets: Vec<usize>,
    from: Vec<u32>,
    prob: Vec<f64>,
}

impl SumProductEdges {
    /// The longest predecessor list that is padded.
    const PADDED: usize = 4;

    pub(crate) fn new(transitions: &super::Transitions) -> Self {
        if let Some((width, from, prob)) = transitions.padded_predecessors(Self::PADDED) {
            return Self {
                width,
                offsets: Vec::new(),
                from,
                prob,
            };
        }
        let (offsets, from, prob) = transitions.predecessor_layout();
        Self {
            width: 0,
            offsets: offsets.to_vec(),
            from: from.iter().map(|&i| i as u32).collect(),
            prob: prob.to_vec(),
        }
    }

    /// `pred[j] = sum_i alpha[i] a_ij`.
    #[inline(always)]
    pub(crate) fn predict(&self, alpha: &[f64], pred: &mut [f64]) {
        match self.width {
            1 => self.padded::<1, false>(alpha, pred, &[], &mut []),
            2 => self.padded::<2, false>(alpha, pred, &[], &mut []),
            3 => self.padded::<3, false>(alpha, pred, &[], &mut []),
            4 => self.padded::<4, false>(alpha, pred, &[], &mut []),
            _ => self.general::<false>(alpha, pred, &[], &mut []),
        }
    }

    /// [`predict`](Self::predict) for `alpha` into `pred` and for `other` into
    /// `other_pred` along the same edges.
    #[inline(always)]
    pub(crate) fn predict_both(
        &self,
        alpha: &[f64],
        pred: &mut [f64],
        other: &[f64],
        other_pred: &mut [f64],
    ) {
        match self.width {
            1 => self.padded::<1, true>(alpha, pred, other, other_pred),
            2 => self.padded::<2, true>(alpha, pred, other, other_pred),
            3 => self.padded::<3, true>(alpha, pred, other, other_pred),
            4 => self.padded::<4, true>(alpha, pred, other, other_pred),
            _ => self.general::<true>(alpha, pred, other, other_pred),
        }
    }

    #[inline(always)]
    fn padded<const W: usize, const BOTH: bool>(
        &self,
        alpha: &[f64],
        pred: &mut [f64],
        other: &[f64],
        other_pred: &mut [f64],
    ) {
        let rows = self.from.chunks_exact(W).zip(self.prob.chunks_exact(W));
        for (j, (from, prob)) in rows.enumerate().take(pred.len()) {
            let (mut a, mut o) = (0.0, 0.0);
            for k in 0..W {
                let i = from[k] as usize;
                a += alpha[i] * prob[k];
                if BOTH {
                    o += other[i] * prob[k];
                }
            }
            pred[j] = a;
            if BOTH {
                other_pred[j] = o;
            }
        }
    }

    #[inline(always)]
    fn general<const BOTH: bool>(
        &self,
        alpha: &[f64],
        pred: &mut [f64],
        other: &[f64],
        other_pred: &mut [f64],
    ) {
        for j in 0..pred.len() {
            let r = self.offsets[j]..self.offsets[j + 1];
            let (mut a, mut o) = (0.0, 0.0);
            for (&i, &p) in self.from[r.clone()].iter().zip(&self.prob[r]) {
                a += alpha[i as usize] * p;
                if BOTH {
                    o += other[i as usize] * p;
                }
            }
            pred[j] = a;
            if BOTH {
                other_pred[j] = o;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::Transitions;

    /// The padded and the general form give the bits of a plain walk over each state's
    /// predecessor list, for a Bakis topology (padded) and a dense one (general).
    #[test]
    fn both_forms_give_the_sums_of_the_predecessor_lists() {
        let bakis = Transitions::bakis(3, 7, 2, 0.2).expect("bakis");
        let n = 6;
        let edges: Vec<(usize, usize, f64)> = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j, 1.0 / n as f64)))
            .collect();
        let dense = Transitions::from_edges(n, &edges).expect("dense");
        for (tr, padded) in [(bakis, true), (dense, false)] {
            let edges = SumProductEdges::new(&tr);
            assert_eq!(edges.width > 0, padded);
            let n = tr.n_states();
            let alpha: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.77).sin().abs()).collect();
            let other: Vec<f64> = (0..n).map(|i| 1e-300 * (i + 1) as f64).collect();
            let (mut pred, mut other_pred, mut alone) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            edges.predict_both(&alpha, &mut pred, &other, &mut other_pred);
            edges.predict(&alpha, &mut alone);
            for j in 0..n {
                let (from, prob) = tr.predecessor_slices(j);
                let want: f64 = from.iter().zip(prob).map(|(&i, p)| alpha[i] * p).sum();
                let want_other: f64 = from.iter().zip(prob).map(|(&i, p)| other[i] * p).sum();
                assert_eq!(pred[j].to_bits(), want.to_bits(), "state {j}");
                assert_eq!(alone[j].to_bits(), want.to_bits(), "state {j}");
                assert_eq!(other_pred[j].to_bits(), want_other.to_bits(), "state {j}");
            }
        }
    }
}
