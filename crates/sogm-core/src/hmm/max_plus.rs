//! The max-plus step of the Viterbi recursion over sparse transitions:
//! `delta'[j] = max_i (delta[i] + ln a_ij) + ln b_j` and its arg max, in one of two
//! forms chosen by the structure.
//!
//! - **Padded**: where no state has more than four predecessors (Bakis chains have
//!   three), each list is padded with `-inf` edges to a fixed length, so that the states'
//!   maxima run side by side instead of waiting on each other's loop exits.
//! - **General**: the predecessor lists as they are.
//!
//! Both forms give the same maxima (bit for bit) and the same arg max: the lowest
//! predecessor index among equal maxima. Back pointers are slots in a state's
//! predecessor list, decoded by [`MaxPlusEdges::predecessor`]. (A banded form, the
//! diagonals of a left-right model as whole rows in vector lanes, was measured slower
//! than the padded form on W-HMM: 29 ms against 25 ms for 20 000 steps.)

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
}

impl MaxPlusEdges {
    /// The longest predecessor list that is padded.
    const PADDED: usize = 4;

    pub(crate) fn new(transitions: &super::Transitions) -> Self {
        let widest = transitions.widest_predecessor_list();
        // Padding edges have probability 0: `-inf` here.
        if let Some((width, from, prob)) = transitions.padded_predecessors(Self::PADDED) {
            return Self {
                width,
                widest,
                offsets: Vec::new(),
                from,
                logp: prob.iter().map(|p| p.ln()).collect(),
            };
        }
        let (offsets, from, prob) = transitions.predecessor_layout();
        Self {
            width: 0,
            widest,
            offsets: offsets.to_vec(),
            from: from.iter().map(|&i| i as u32).collect(),
            logp: prob.iter().map(|p| p.ln()).collect(),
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

    /// One step: `next[j] = max_i (delta[i] + ln a_ij) + logb[j]` and the arg max, as its
    /// slot in `j`'s predecessor list.
    #[inline]
    pub(crate) fn step<B: BackPointer>(
        &self,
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
        &self,
        delta: &[f64],
        logb: &[f64],
        next: &mut [f64],
        back: &mut [B],
    ) {
        let rows = self.from.chunks_exact(P).zip(self.logp.chunks_exact(P));
        for (((from, logp), (o, b)), &lb) in
            rows.zip(next.iter_mut().zip(back.iter_mut())).zip(logb)
        {
            let mut best = f64::NEG_INFINITY;
            let mut arg = 0;
            for p in 0..P {
                let v = delta[from[p] as usize] + logp[p];
                if v > best {
                    best = v;
                    arg = p;
                }
            }
            *o = best + lb;
            *b = B::from_slot(arg);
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
        let bakis = Transitions::bakis(3, 7, 2, 0.25).expect("bakis");
        let ring: Vec<(usize, usize, f64)> = (0..9)
            .flat_map(|i| [(i, i, 0.5), (i, (i + 1) % 9, 0.25), (i, (i + 4) % 9, 0.25)])
            .collect();
        let dense: Vec<(usize, usize, f64)> = (0..6)
            .flat_map(|i| (0..6).map(move |j| (i, j, 1.0 / 6.0)))
            .collect();
        // Bakis chains and a ring (three predecessors each) take the padded form, a dense
        // model of six the general one.
        let cases = [
            (bakis, 3),
            (Transitions::from_edges(9, &ring).expect("ring"), 3),
            (Transitions::from_edges(6, &dense).expect("dense"), 0),
        ];
        for (t, width) in cases {
            let edges = MaxPlusEdges::new(&t);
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
