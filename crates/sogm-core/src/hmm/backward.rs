//! The backward pass: smoothed state posteriors `gamma_t` and transition posteriors
//! `xi_t` of every step, from the forward lattice.
//!
//! The fast path is Rabiner's scaled recursion: `beta_t = (sum_j a_ij b'_{t+1}(j)
//! beta_{t+1}(j)) / c_{t+1}` with the forward pass's normalisers `c_t`, so that
//! `sum_i alpha_t(i) beta_t(i) = 1`. It fails when a state that the filter finds nearly
//! impossible explains the coming data far better than the likely ones: its `beta` grows
//! by `1 / c` a step and overflows (a chain entered by an almost-zero transition, many
//! steps of data that only it fits). Every step is checked (`sum alpha beta` within
//! `1e-6` of 1, which an infinite or NaN `beta` fails, and a bound on the transition
//! terms); on the first failure the caller is told to start over (`start_over`) and the
//! sequence is smoothed again with both recursions in log space: the backward one cannot
//! overflow there, and the forward one keeps the precision that the scaled forward
//! variables lose where they are subnormal.
//!
//! Both paths call back in the same order (last step first), so statistics summed in the
//! callback keep their order.

use super::infer::Lattice;
use super::topology::OffsetRun;
use super::{Hmm, Transitions};
use pulp::{Arch, Simd, WithSimd};

/// The transition posteriors `xi_t(i -> j)` of one step, added into per-edge sums by
/// [`Xi::add_to`].
pub(crate) enum Xi<'a> {
    /// From the scaled recursion: `alpha_t(i) / c * a_ij * b'_{t+1}(j) * beta_{t+1}(j)`.
    Scaled {
        alpha: &'a [f64],
        c: f64,
        b_next: &'a [f64],
        beta_next: &'a [f64],
        transitions: &'a Transitions,
    },
    /// Computed in log space, per edge.
    Log(&'a [f64]),
}

impl Xi<'_> {
    /// Adds `xi_t` of every edge to `sums` (in edge order).
    #[inline]
    pub(crate) fn add_to(&self, sums: &mut [f64]) {
        match self {
            Xi::Scaled {
                alpha,
                c,
                b_next,
                beta_next,
                transitions,
            } => {
                let (probs, targets) = (transitions.probs(), transitions.targets());
                for (i, &alpha_i) in alpha.iter().enumerate() {
                    let a = alpha_i / c;
                    if a == 0.0 {
                        continue;
                    }
                    for edge in transitions.row(i) {
                        let j = targets[edge];
                        sums[edge] += a * probs[edge] * b_next[j] * beta_next[j];
                    }
                }
            }
            Xi::Log(xi) => sums.iter_mut().zip(*xi).for_each(|(s, v)| *s += v),
        }
    }
}

/// The successor edges of the scaled backward step, `beta_t(i) = (sum_j a_ij b'_{t+1}(j)
/// beta_{t+1}(j)) / c_{t+1}`, and of the transition posteriors summed by
/// [`TransitionSums`]. Where no state has more than four successors (Bakis chains
/// have three), the lists are padded with edges of probability 0 to the state itself
/// (adding `+0`, which changes no sum) and cut into runs of fixed target offsets, so that
/// the states' sums read contiguous slices in vector lanes; each sum still adds its
/// terms in edge order, with the same products, so the values have the bits of the plain
/// walk over the successor lists.
struct SuccessorEdges {
    /// Slots per padded list (0: the lists as they are).
    width: usize,
    /// The padded probabilities slot-major, `[k n + i]`.
    prob_by_slot: Vec<f64>,
    runs: Vec<OffsetRun>,
}

impl SuccessorEdges {
    fn new(tr: &Transitions) -> Self {
        match tr.padded_successors(OffsetRun::SLOTS) {
            Some((width, to, prob)) => {
                let n = to.len() / width;
                Self {
                    width,
                    prob_by_slot: (0..n * width)
                        .map(|i| prob[(i % n) * width + i / n])
                        .collect(),
                    runs: OffsetRun::split(&to, width),
                }
            }
            None => Self {
                width: 0,
                prob_by_slot: Vec::new(),
                runs: Vec::new(),
            },
        }
    }

    /// `beta` from `beta_next`, `b_next` and `c`; returns the largest `beta`.
    fn step(
        &self,
        tr: &Transitions,
        b_next: &[f64],
        beta_next: &[f64],
        c: f64,
        beta: &mut [f64],
    ) -> f64 {
        struct Op<'a>(
            &'a SuccessorEdges,
            &'a Transitions,
            &'a [f64],
            &'a [f64],
            f64,
            &'a mut [f64],
        );
        impl WithSimd for Op<'_> {
            type Output = f64;
            #[inline(always)]
            fn with_simd<S: Simd>(self, _: S) -> f64 {
                let Op(edges, tr, b_next, beta_next, c, beta) = self;
                match edges.width {
                    1 => edges.padded::<1>(b_next, beta_next, c, beta),
                    2 => edges.padded::<2>(b_next, beta_next, c, beta),
                    3 => edges.padded::<3>(b_next, beta_next, c, beta),
                    4 => edges.padded::<4>(b_next, beta_next, c, beta),
                    _ => {
                        let (probs, targets) = (tr.probs(), tr.targets());
                        for (i, bi) in beta.iter_mut().enumerate() {
                            let mut sum = 0.0;
                            for e in tr.row(i) {
                                let j = targets[e];
                                sum += probs[e] * b_next[j] * beta_next[j];
                            }
                            *bi = sum / c;
                        }
                    }
                }
                beta.iter().fold(0.0f64, |m, &b| m.max(b))
            }
        }
        Arch::new().dispatch(Op(self, tr, b_next, beta_next, c, beta))
    }

    #[inline(always)]
    fn padded<const W: usize>(&self, b_next: &[f64], beta_next: &[f64], c: f64, beta: &mut [f64]) {
        let n = beta.len();
        for run in &self.runs {
            let (a, len) = (run.start, run.len);
            let mut rows_b: [&[f64]; W] = [&[]; W];
            let mut rows_beta: [&[f64]; W] = [&[]; W];
            let mut rows_p: [&[f64]; W] = [&[]; W];
            for k in 0..W {
                let to = a.wrapping_add_signed(run.offset[k]);
                rows_b[k] = &b_next[to..to + len];
                rows_beta[k] = &beta_next[to..to + len];
                rows_p[k] = &self.prob_by_slot[k * n + a..k * n + a + len];
            }
            for (i, out) in beta[a..a + len].iter_mut().enumerate() {
                let mut sum = 0.0;
                for k in 0..W {
                    sum += rows_p[k][i] * rows_b[k][i] * rows_beta[k][i];
                }
                *out = sum / c;
            }
        }
    }
}

/// Per-edge sums of the transition posteriors `xi_t` over the steps of a sequence (EM's
/// transition statistics). Scaled steps are added in the padded successor layout, run by
/// run in vector lanes; every sum still adds its terms in step order with the products
/// of [`Xi::add_to`], so [`Self::finish`] gives the bits of adding `xi_t` edge by edge.
pub(crate) struct TransitionSums<'a> {
    transitions: &'a Transitions,
    edges: SuccessorEdges,
    /// Sums of the padded slots, `[k n + i]`.
    by_slot: Vec<f64>,
    /// Sums of the steps added edge by edge (log-space steps, unpadded models).
    by_edge: Vec<f64>,
    /// One step's `alpha_t(i) / c`, `(n)`.
    a_over_c: Vec<f64>,
}

impl<'a> TransitionSums<'a> {
    pub(crate) fn new(transitions: &'a Transitions) -> Self {
        let edges = SuccessorEdges::new(transitions);
        let n = transitions.n_states();
        Self {
            transitions,
            by_slot: vec![0.0; edges.width * n],
            by_edge: vec![0.0; transitions.n_edges()],
            a_over_c: vec![0.0; n],
            edges,
        }
    }

    /// All sums back to zero.
    pub(crate) fn clear(&mut self) {
        self.by_slot.fill(0.0);
        self.by_edge.fill(0.0);
    }

    /// Adds one step's `xi_t`.
    pub(crate) fn add(&mut self, xi: &Xi<'_>) {
        match xi {
            Xi::Scaled {
                alpha,
                c,
                b_next,
                beta_next,
                ..
            } if self.edges.width > 0 => {
                struct Op<'s, 'a>(
                    &'s mut TransitionSums<'a>,
                    &'s [f64],
                    f64,
                    &'s [f64],
                    &'s [f64],
                );
                impl WithSimd for Op<'_, '_> {
                    type Output = ();
                    #[inline(always)]
                    fn with_simd<S: Simd>(self, _: S) {
                        let Op(sums, alpha, c, b_next, beta_next) = self;
                        match sums.edges.width {
                            1 => sums.add_padded::<1>(alpha, c, b_next, beta_next),
                            2 => sums.add_padded::<2>(alpha, c, b_next, beta_next),
                            3 => sums.add_padded::<3>(alpha, c, b_next, beta_next),
                            _ => sums.add_padded::<4>(alpha, c, b_next, beta_next),
                        }
                    }
                }
                Arch::new().dispatch(Op(self, alpha, *c, b_next, beta_next));
            }
            other => other.add_to(&mut self.by_edge),
        }
    }

    #[inline(always)]
    fn add_padded<const W: usize>(
        &mut self,
        alpha: &[f64],
        c: f64,
        b_next: &[f64],
        beta_next: &[f64],
    ) {
        let n = self.a_over_c.len();
        for (a, &alpha) in self.a_over_c.iter_mut().zip(&alpha[..n]) {
            *a = alpha / c;
        }
        let (a_over_c, prob) = (&self.a_over_c, &self.edges.prob_by_slot);
        for run in &self.edges.runs {
            let (s, len) = (run.start, run.len);
            let a = &a_over_c[s..s + len];
            for k in 0..W {
                let to = s.wrapping_add_signed(run.offset[k]);
                let (b, beta) = (&b_next[to..to + len], &beta_next[to..to + len]);
                let p = &prob[k * n + s..k * n + s + len];
                let sums = &mut self.by_slot[k * n + s..k * n + s + len];
                for i in 0..len {
                    // A source without forward mass adds nothing (its terms are not even
                    // formed edge by edge).
                    let v = a[i] * p[i] * b[i] * beta[i];
                    sums[i] += if a[i] == 0.0 { 0.0 } else { v };
                }
            }
        }
    }

    /// Adds the per-edge sums into `out` (in edge order).
    pub(crate) fn finish(&self, out: &mut [f64]) {
        let tr = self.transitions;
        let n = tr.n_states();
        for i in 0..n {
            for (k, e) in tr.row(i).enumerate() {
                let padded = if self.edges.width > 0 {
                    self.by_slot[k * n + i]
                } else {
                    0.0
                };
                out[e] += padded + self.by_edge[e];
            }
        }
    }
}

/// The scaled recursion failed; smooth in log space instead.
#[derive(Debug)]
pub(crate) struct ScaledOverflow;

/// `ln sum_k exp(v_k)` over the values given, `-inf` for none or all `-inf`.
pub(crate) fn log_sum_exp(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let top = v.clone().fold(f64::NEG_INFINITY, f64::max);
    if top == f64::NEG_INFINITY {
        return top;
    }
    top + v.map(|a| (a - top).exp()).sum::<f64>().ln()
}

impl Hmm {
    /// Smoothed posteriors of every step, last step first: `f(t, gamma_t, xi_t)` with
    /// `xi_t` for `t < T - 1` when `with_xi`, else `None`.
    /// Rabiner's scaling first, then log space if it fails (the callbacks of the failed
    /// attempt are to be discarded: see [`Hmm::smooth_scaled`]).
    pub(crate) fn smooth(
        &self,
        lattice: &Lattice,
        with_xi: bool,
        mut start_over: impl FnMut(),
        mut f: impl FnMut(usize, &[f64], Option<Xi<'_>>),
    ) {
        if let Some(log) = &lattice.log {
            self.smooth_log(lattice.n, &log.log_b, &log.log_c, with_xi, &mut f);
        } else if self.smooth_scaled(lattice, with_xi, &mut f).is_err() {
            start_over();
            let log_b: Vec<f64> = lattice.b.iter().map(|b| b.ln()).collect();
            let log_c: Vec<f64> = lattice.scale.iter().map(|c| c.ln()).collect();
            self.smooth_log(lattice.n, &log_b, &log_c, with_xi, &mut f);
        }
    }

    /// The scaled recursion; `Err` at the first step that fails its check (after the
    /// callbacks of the later steps).
    fn smooth_scaled(
        &self,
        lattice: &Lattice,
        with_xi: bool,
        f: &mut impl FnMut(usize, &[f64], Option<Xi<'_>>),
    ) -> Result<(), ScaledOverflow> {
        let n = lattice.n;
        let t_len = lattice.scale.len();
        let tr = self.transitions();
        let edges = SuccessorEdges::new(tr);
        let mut beta_next = vec![1.0; n];
        let mut beta = vec![1.0; n];
        let (mut beta_max, mut beta_next_max) = (1.0f64, 1.0f64);
        let mut gamma = vec![0.0; n];
        for t in (0..t_len).rev() {
            if t + 1 < t_len {
                std::mem::swap(&mut beta, &mut beta_next);
                let c = lattice.scale[t + 1];
                let b_next = &lattice.b[(t + 1) * n..(t + 2) * n];
                beta_next_max = beta_max;
                beta_max = edges.step(tr, b_next, &beta_next, c, &mut beta);
            }
            let alpha = &lattice.alpha[t * n..(t + 1) * n];
            gamma
                .iter_mut()
                .zip(alpha.iter().zip(&beta))
                .for_each(|(g, (a, b))| *g = a * b);
            let norm: f64 = gamma.iter().sum();
            // An infinite or NaN beta makes the sum infinite or NaN (0 * inf is NaN).
            let healthy = (norm - 1.0).abs() < 1e-6;
            if !healthy {
                return Err(ScaledOverflow);
            }
            gamma.iter_mut().for_each(|g| *g /= norm);
            let xi_t = if with_xi && t + 1 < t_len {
                let b_next = &lattice.b[(t + 1) * n..(t + 2) * n];
                let c = lattice.scale[t + 1] * norm;
                // alpha, a_ij and b' are at most 1, so every product a * p * b' * beta
                // is at most this bound: finite.
                let bound = beta_next_max / c;
                if bound.is_nan() || bound >= 1e300 {
                    return Err(ScaledOverflow);
                }
                Some(Xi::Scaled {
                    alpha,
                    c,
                    b_next,
                    beta_next: &beta_next,
                    transitions: tr,
                })
            } else {
                None
            };
            f(t, &gamma, xi_t);
        }
        Ok(())
    }

    /// The same posteriors in log space, from the logarithms of the scaled emissions,
    /// `log_b` `(T, n)`, and of the normalisers, `log_c`:
    /// - `ln alpha_t(j) = lse_i(ln alpha_{t-1}(i) + ln a_ij) + ln b'_t(j) - ln c_t`;
    /// - `ln beta_t(i) = lse_j(ln a_ij + ln b'_{t+1}(j) + ln beta_{t+1}(j)) - ln c_{t+1}`;
    /// - `gamma_t(i) ∝ exp(ln alpha_t(i) + ln beta_t(i))`;
    /// - `xi_t(i -> j) ∝ exp(ln alpha_t(i) + ln a_ij + ln b'_{t+1}(j) + ln beta_{t+1}(j) -
    ///   ln c_{t+1})`, normalised by the same sum as `gamma_t`.
    fn smooth_log(
        &self,
        n: usize,
        log_b: &[f64],
        log_c: &[f64],
        with_xi: bool,
        f: &mut impl FnMut(usize, &[f64], Option<Xi<'_>>),
    ) {
        let t_len = log_c.len();
        let tr = self.transitions();
        let log_p: Vec<f64> = tr.probs().iter().map(|p| p.ln()).collect();
        let targets = tr.targets();
        // ln alpha again, in log space: the scaled forward variables lose their precision
        // where they are subnormal, which is where this path is needed.
        let mut log_alpha = vec![f64::NEG_INFINITY; t_len * n];
        for t in 0..t_len {
            let log_c = log_c[t];
            for j in 0..n {
                let prior = if t == 0 {
                    self.start()[j].ln()
                } else {
                    let (from, prob) = tr.predecessor_slices(j);
                    let prev = &log_alpha[(t - 1) * n..t * n];
                    log_sum_exp(from.iter().zip(prob).map(|(&i, p)| prev[i] + p.ln()))
                };
                log_alpha[t * n + j] = prior + log_b[t * n + j] - log_c;
            }
        }
        let mut lbeta_next = vec![0.0; n];
        let mut lbeta = vec![0.0; n];
        let mut lg = vec![0.0; n];
        let mut gamma = vec![0.0; n];
        let mut xi = vec![0.0; if with_xi { log_p.len() } else { 0 }];
        for t in (0..t_len).rev() {
            if t + 1 < t_len {
                std::mem::swap(&mut lbeta, &mut lbeta_next);
                let log_b_next = &log_b[(t + 1) * n..(t + 2) * n];
                let log_c = log_c[t + 1];
                for (i, lb) in lbeta.iter_mut().enumerate() {
                    let terms = tr
                        .row(i)
                        .map(|e| log_p[e] + log_b_next[targets[e]] + lbeta_next[targets[e]]);
                    *lb = log_sum_exp(terms) - log_c;
                }
            }
            let log_alpha_t = &log_alpha[t * n..(t + 1) * n];
            // A state the chain cannot be in at t has no posterior mass and its beta
            // matters nowhere; but where its own (relative) emissions are huge, its beta
            // would overflow to infinity, and inf - inf poison the sums of the steps
            // before with NaN (found by fuzzing). Pinned to -inf.
            for (lb, &a) in lbeta.iter_mut().zip(log_alpha_t) {
                if a == f64::NEG_INFINITY {
                    *lb = f64::NEG_INFINITY;
                }
            }
            for ((l, a), b) in lg.iter_mut().zip(log_alpha_t).zip(&lbeta) {
                *l = a + b;
            }
            // Normalised relative to the largest term: `l - ln(sum)` would lose the small
            // logarithm of the sum where |ln P| is huge (~1e200 under absurd variances),
            // and gamma summed to 2; divided by the sum, it is a distribution whatever the
            // model.
            let top = lg.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for (g, l) in gamma.iter_mut().zip(&lg) {
                *g = (l - top).exp();
            }
            let inv_sum = gamma.iter().sum::<f64>().recip();
            gamma.iter_mut().for_each(|g| *g *= inv_sum);
            let xi_t = if with_xi && t + 1 < t_len {
                let log_b_next = &log_b[(t + 1) * n..(t + 2) * n];
                let log_c = log_c[t + 1];
                xi.fill(0.0);
                for (i, &log_alpha_i) in log_alpha_t.iter().enumerate() {
                    if log_alpha_i == f64::NEG_INFINITY {
                        continue;
                    }
                    let la = log_alpha_i - log_c - top;
                    for edge in tr.row(i) {
                        let j = targets[edge];
                        xi[edge] =
                            (la + log_p[edge] + log_b_next[j] + lbeta_next[j]).exp() * inv_sum;
                    }
                }
                Some(Xi::Log(&xi))
            } else {
                None
            };
            f(t, &gamma, xi_t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The padded step (Bakis chains, a ring with wrapping successors) and the general
    /// one (a dense model) give the bits of the plain walk over the successor lists.
    #[test]
    fn the_backward_step_and_the_transition_sums_give_the_bits_of_the_successor_lists() {
        let cases = crate::hmm::topology::layout_test_topologies();
        for (tr, width) in cases {
            let edges = SuccessorEdges::new(&tr);
            assert_eq!(edges.width, width);
            let n = tr.n_states();
            let b: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.77).sin().abs()).collect();
            let beta_next: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 * 1.3).cos()).collect();
            let mut beta = vec![0.0; n];
            let most = edges.step(&tr, &b, &beta_next, 0.37, &mut beta);
            let mut want_most = 0.0f64;
            for (i, &got) in beta.iter().enumerate() {
                let mut sum = 0.0;
                for (j, p) in tr.successors(i) {
                    sum += p * b[j] * beta_next[j];
                }
                let want = sum / 0.37;
                want_most = want_most.max(want);
                assert_eq!(got.to_bits(), want.to_bits(), "state {i}");
            }
            assert_eq!(most, want_most);
            // Transition posteriors of a few steps, summed: the bits of adding them edge
            // by edge (a source without mass included).
            let mut sums = TransitionSums::new(&tr);
            let mut want = vec![0.0; tr.n_edges()];
            for step in 0..3 {
                let alpha: Vec<f64> = (0..n)
                    .map(|i| {
                        if (i + step) % 4 == 0 {
                            0.0
                        } else {
                            b[(i + step) % n]
                        }
                    })
                    .collect();
                let xi = Xi::Scaled {
                    alpha: &alpha,
                    c: 0.61,
                    b_next: &b,
                    beta_next: &beta_next,
                    transitions: &tr,
                };
                sums.add(&xi);
                xi.add_to(&mut want);
            }
            let mut got = vec![0.0; tr.n_edges()];
            sums.finish(&mut got);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want));
        }
    }
}
