//! The max-plus step of the Viterbi recursion over sparse transitions:
//! `delta'[j] = max_i (delta[i] + ln a_ij) + ln b_j` and its arg max, in one of two
//! forms chosen by the structure.
//!
//! - **Padded**: where no state has more than four predecessors (Bakis chains have
//!   three), each list is padded with `-inf` edges to a fixed length. The states are cut
//!   into runs over which each slot's predecessor is the state plus a fixed offset (a
//!   Bakis chain is three runs: its first state, its second, the rest), so that a run
//!   reads `delta` contiguously and its states' maxima run side by side in vector lanes,
//!   with no gather (W-HMM Viterbi 22.8 -> 20.5 ms for 20 000 steps; gathering the
//!   predecessors slot by slot first gained nothing).
//! - **General**: the predecessor lists as they are.
//!
//! Both forms give the same maxima (bit for bit) and the same arg max: the lowest
//! predecessor slot among equal maxima. Back pointers are slots in a state's
//! predecessor list, decoded by [`MaxPlusEdges::predecessor`]. The steps of a block of
//! emissions run in one dispatch to the best instruction set the CPU has (AVX2 where
//! present; only additions and comparisons, so the same bits on any).

use super::topology::OffsetRun;
use pulp::{Arch, Simd, WithSimd};

/// The edges of the Viterbi recursion, by target (see the [module docs](self)). In the
/// padded form, padding edges come from the state itself with `-inf` and never win (a
/// maximum moves only on a strictly larger value).
pub(crate) struct MaxPlusEdges {
    /// Predecessors per state after padding (0: unpadded, use `offsets`).
    width: usize,
    /// The most candidates of one state (its largest slot plus one).
    pub(crate) widest: usize,
    offsets: Vec<usize>,
    from: Vec<u32>,
    logp: Vec<f64>,
    /// The padded form's log-probabilities slot-major, `[p n + j]`: slot `p` of every
    /// state side by side, so that the maxima over the states vectorise.
    logp_by_slot: Vec<f64>,
    /// The padded form's states in runs over which each slot's predecessor is the state
    /// plus a fixed offset: a run reads contiguous `delta`, no gather.
    runs: Vec<OffsetRun>,
}

impl MaxPlusEdges {
    /// The longest predecessor list that is padded.
    const PADDED: usize = 4;

    pub(crate) fn new(transitions: &super::Transitions) -> Self {
        let widest = transitions.widest_predecessor_list();
        // Padding edges have probability 0: `-inf` here.
        if let Some((width, from, prob)) = transitions.padded_predecessors(Self::PADDED) {
            let n = from.len() / width;
            let by_slot = |j_p: usize| (j_p % n) * width + j_p / n;
            let logp: Vec<f64> = prob.iter().map(|p| p.ln()).collect();
            return Self {
                width,
                widest,
                offsets: Vec::new(),
                logp_by_slot: (0..n * width).map(|i| logp[by_slot(i)]).collect(),
                runs: OffsetRun::split(&from, width),
                from,
                logp,
            };
        }
        let (offsets, from, prob) = transitions.predecessor_layout();
        Self {
            width: 0,
            widest,
            offsets: offsets.to_vec(),
            from: from.iter().map(|&i| i as u32).collect(),
            logp: prob.iter().map(|p| p.ln()).collect(),
            logp_by_slot: Vec::new(),
            runs: Vec::new(),
        }
    }

    /// The predecessor in slot `slot` of state `j`'s list.
    pub(crate) fn predecessor(&self, j: usize, slot: usize) -> usize {
        let first = if self.width == 0 {
            self.offsets[j]
        } else {
            j * self.width
        };
        self.from[first + slot] as usize
    }

    /// The steps of a block of emissions (`logb` `n` values per step, `back` likewise):
    /// [`Self::step`] after step, `delta` holding the last step's values at the end; one
    /// dispatch to the best instruction set the CPU has for the whole block (the same
    /// bits on any: only additions and comparisons).
    pub(crate) fn steps<B: BackPointer>(
        &mut self,
        delta: &mut Vec<f64>,
        next: &mut Vec<f64>,
        logb: &[f64],
        back: &mut [B],
    ) {
        struct Op<'a, B>(
            &'a mut MaxPlusEdges,
            &'a mut Vec<f64>,
            &'a mut Vec<f64>,
            &'a [f64],
            &'a mut [B],
        );
        impl<B: BackPointer> WithSimd for Op<'_, B> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: Simd>(self, _: S) {
                let Op(edges, delta, next, logb, back) = self;
                let n = delta.len();
                for (lb, bk) in logb.chunks_exact(n).zip(back.chunks_exact_mut(n)) {
                    edges.step(delta, lb, next, bk);
                    std::mem::swap(delta, next);
                }
            }
        }
        Arch::new().dispatch(Op(self, delta, next, logb, back));
    }

    /// One step: `next[j] = max_i (delta[i] + ln a_ij) + logb[j]` and the arg max, as its
    /// slot in `j`'s predecessor list.
    #[inline(always)]
    pub(crate) fn step<B: BackPointer>(
        &mut self,
        delta: &[f64],
        logb: &[f64],
        next: &mut [f64],
        back: &mut [B],
    ) {
        match self.width {
            1 => self.padded_step::<1, B>(delta, logb, next, back),
            2 => self.padded_step::<2, B>(delta, logb, next, back),
            3 => self.padded_step::<3, B>(delta, logb, next, back),
            4 => self.padded_step::<4, B>(delta, logb, next, back),
            _ => {
                for j in 0..next.len() {
                    let mut best = f64::NEG_INFINITY;
                    let mut arg = 0;
                    let r = self.offsets[j]..self.offsets[j + 1];
                    for (slot, (&i, &lp)) in
                        self.from[r.clone()].iter().zip(&self.logp[r]).enumerate()
                    {
                        let v = delta[i as usize] + lp;
                        if v > best {
                            best = v;
                            arg = slot;
                        }
                    }
                    next[j] = best + logb[j];
                    back[j] = B::from_slot(arg);
                }
            }
        }
    }

    #[inline(always)]
    fn padded_step<const P: usize, B: BackPointer>(
        &mut self,
        delta: &[f64],
        logb: &[f64],
        next: &mut [f64],
        back: &mut [B],
    ) {
        let n = next.len();
        let (delta, logb, back) = (&delta[..n], &logb[..n], &mut back[..n]);
        for run in &self.runs {
            let (a, len) = (run.start, run.len);
            if len == 1 {
                // A run of one state (a chain's first or second): the same comparisons
                // without the set-up of the rows.
                let mut best = delta[a.wrapping_add_signed(run.offset[0])] + self.logp_by_slot[a];
                let mut arg = 0u32;
                for p in 1..P {
                    let v =
                        delta[a.wrapping_add_signed(run.offset[p])] + self.logp_by_slot[p * n + a];
                    let better = v > best;
                    best = if better { v } else { best };
                    arg = if better { p as u32 } else { arg };
                }
                next[a] = best + logb[a];
                back[a] = B::from_slot(arg as usize);
                continue;
            }
            let mut rows_d: [&[f64]; P] = [&[]; P];
            let mut rows_lp: [&[f64]; P] = [&[]; P];
            for p in 0..P {
                let from = a.wrapping_add_signed(run.offset[p]);
                rows_d[p] = &delta[from..from + len];
                rows_lp[p] = &self.logp_by_slot[p * n + a..p * n + a + len];
            }
            let (next, back, logb) = (
                &mut next[a..a + len],
                &mut back[a..a + len],
                &logb[a..a + len],
            );
            // Branch-free, so that the states run side by side in vector lanes.
            for j in 0..len {
                let mut best = rows_d[0][j] + rows_lp[0][j];
                let mut arg = 0u32;
                for p in 1..P {
                    let v = rows_d[p][j] + rows_lp[p][j];
                    let better = v > best;
                    best = if better { v } else { best };
                    arg = if better { p as u32 } else { arg };
                }
                next[j] = best + logb[j];
                back[j] = B::from_slot(arg as usize);
            }
        }
    }
}

/// A Viterbi back pointer: the winning slot in the target state's predecessor list.
pub(crate) trait BackPointer: Copy + Default {
    /// `slot` as a pointer (it fits: the caller chose the type by the longest list).
    fn from_slot(slot: usize) -> Self;
    /// The slot.
    fn slot(self) -> usize;
}

impl BackPointer for u8 {
    #[inline(always)]
    fn from_slot(slot: usize) -> Self {
        slot as u8
    }
    #[inline(always)]
    fn slot(self) -> usize {
        self as usize
    }
}

impl BackPointer for u32 {
    #[inline(always)]
    fn from_slot(slot: usize) -> Self {
        slot as u32
    }
    #[inline(always)]
    fn slot(self) -> usize {
        self as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::Transitions;

    /// `max_i delta[i] + ln a_ij` and its lowest arg max, from the predecessor lists.
    fn reference(t: &Transitions, delta: &[f64], j: usize) -> (f64, usize) {
        let (from, prob) = t.predecessor_slices(j);
        let mut best = (f64::NEG_INFINITY, 0);
        for (&i, &p) in from.iter().zip(prob) {
            let v = delta[i] + p.ln();
            if v > best.0 {
                best = (v, i);
            }
        }
        best
    }

    #[test]
    fn every_form_gives_the_maximum_and_the_lowest_predecessor_on_ties() {
        // Bakis chains and a ring (three predecessors each) take the padded form, a dense
        // model of six the general one.
        let cases = crate::hmm::topology::layout_test_topologies();
        for (t, width) in cases {
            let mut edges = MaxPlusEdges::new(&t);
            assert_eq!(edges.width, width);
            let n = t.n_states();
            // Few distinct values: many exact ties among the candidates.
            for pattern in 0..4 {
                let delta: Vec<f64> = (0..n)
                    .map(|i| match (i + pattern) % 5 {
                        4 => f64::NEG_INFINITY,
                        r => -((r % 2) as f64),
                    })
                    .collect();
                let logb: Vec<f64> = (0..n).map(|i| -0.5 * (i % 3) as f64).collect();
                let (mut next, mut back) = (vec![0.0; n], vec![0u8; n]);
                edges.step(&delta, &logb, &mut next, &mut back);
                for j in 0..n {
                    let (v, i) = reference(&t, &delta, j);
                    assert_eq!(next[j].to_bits(), (v + logb[j]).to_bits(), "state {j}");
                    if v > f64::NEG_INFINITY {
                        assert_eq!(edges.predecessor(j, back[j].slot()), i, "state {j}");
                    }
                }
            }
        }
    }
}
