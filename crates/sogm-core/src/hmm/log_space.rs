//! The exact forward pass in log space, for the sequences the scaled one cannot hold.
//!
//! The scaled forward pass keeps every forward variable as a double relative to the
//! step's best reachable emission and normalises each step. A state whose share falls
//! below the smallest normal double (`2.2e-308`) is kept as 0, or with few digits. That
//! is harmless unless the data later turn to that state. Then the dropped path can come
//! to outweigh everything kept, and the score and posteriors are wrong without any sign:
//! for example, a chain that must pass a state the data at one step fit 5000 nats worse
//! than a dead end.
//!
//! [`LostMass`] bounds, step by step and state by state, the forward mass the scaled
//! pass has dropped, relative to what it keeps. Each reachable state whose scaled value
//! underflows adds at most `3.4e-308` (a scaled emission below `e^-708` reads 0). What
//! was dropped before moves on with the model's own transitions and emissions, as the
//! kept mass does. A state that receives any of it keeps at least the smallest normal
//! double, so that the bound stays a bound where an emission underflowed (transition
//! probabilities below `1e-300` are the one way a bound can still vanish). Where the kept mass stays ahead, the bound stays negligible. A
//! sequence whose bound passes `1e-13` of the kept mass is computed again here: log
//! emissions, log forward variables and the per-step log normalisers, which [`Lattice`]
//! carries to the log-space backward pass and to EM's component responsibilities.

use super::backward::log_sum_exp;
use super::infer::{Lattice, LogLattice};
use super::{Hmm, HmmError};

/// A bound on the forward mass the scaled pass has dropped, per state, relative to the
/// kept (normalised) forward variables. [`Hmm::forward_step`] carries it along with the
/// forward variables (one more product per transition, and only after a first loss).
/// The bound is held multiplied by `2^1000`, so that its values, which start near the
/// smallest normal double, stay clear of subnormal arithmetic (many times slower) and
/// of underflow when they move along an edge (of probability `1e-300` or more).
#[derive(Debug, Clone)]
pub(crate) struct LostMass {
    /// The bound at the last step.
    pub(crate) lost: Vec<f64>,
    /// The bound carried to this step by the transitions (filled by the forward step).
    pub(crate) carried: Vec<f64>,
    /// Whether anything was dropped yet (until then the bound is 0 and not carried).
    pub(crate) active: bool,
    within: bool,
}

impl LostMass {
    /// The most one underflowing state can hold: a scaled emission of at most `e^-708`
    /// times a predicted probability of at most 1.
    const PER_STATE: f64 = 3.4e-308 * Self::UNIT;
    /// The relative loss beyond which a sequence is computed in log space.
    const TOLERANCE: f64 = 1e-13 * Self::UNIT;
    /// The smallest value the bound of a state is rounded up to (never below what it
    /// bounds).
    const FLOOR: f64 = f64::MIN_POSITIVE * Self::UNIT;
    /// The scale the bound is held in: `2^1000`.
    const UNIT: f64 = 1.0715086071862673e301;

    pub(crate) fn new(n: usize) -> Self {
        Self {
            lost: vec![0.0; n],
            carried: vec![0.0; n],
            active: false,
            within: true,
        }
    }

    /// A new sequence: nothing dropped.
    pub(crate) fn reset(&mut self) {
        self.lost.fill(0.0);
        self.active = false;
        self.within = true;
    }

    /// Whether the bound is still within the tolerance (for good once it is not).
    pub(crate) fn within_tolerance(&self) -> bool {
        self.within
    }

    /// Ends one scaled forward step, after `carried` holds the previous bound moved by
    /// the transitions: the predicted probabilities `pred`, the scaled emissions of every
    /// state `b_t` (finite, of the unreachable ones too) and the normalised `alpha_t` with
    /// their normaliser `c`.
    #[inline(always)]
    pub(crate) fn finish_step(&mut self, pred: &[f64], b_t: &[f64], alpha_t: &[f64], c: f64) {
        let fresh = |p: f64, a: f64| p > 0.0 && a * c < f64::MIN_POSITIVE;
        // A subnormal normaliser has lost its relative precision (a start probability of
        // 5.4e-323 holds 11 units of the last place, and times a scaled emission of 1.21
        // it rounds 1.8 % off): no bound on dropped states can vouch for it.
        if c < f64::MIN_POSITIVE {
            self.within = false;
        }
        if !self.active {
            // Nothing carried: only new losses can start the bound.
            if !pred.iter().zip(alpha_t).any(|(&p, &a)| fresh(p, a)) {
                return;
            }
            self.carried.fill(0.0);
            self.active = true;
        }
        let (inv_c, per_state) = (1.0 / c, Self::PER_STATE / c);
        // Branch-free, one pass: the moved bound and a new loss. A state that received
        // any bound keeps at least the floor: its emission may have underflowed to 0 in
        // the scaled pass (below `e^-708`, not 0), and the bound must not vanish with it.
        let mut total = 0.0;
        for (((l, &b), &p), &a) in self.carried.iter_mut().zip(b_t).zip(pred).zip(alpha_t) {
            let new = fresh(p, a);
            let v = *l * b * inv_c + if new { per_state } else { 0.0 };
            *l = v.max(if *l > 0.0 || new { Self::FLOOR } else { 0.0 });
            total += *l;
        }
        std::mem::swap(&mut self.lost, &mut self.carried);
        // NaN (infinite emissions times nothing) fails too.
        self.within &= total <= Self::TOLERANCE;
    }
}

impl Hmm {
    /// The forward pass in log space (see the [module docs](self)), with every
    /// component's log density relative to the step's offset when `keep`.
    pub(crate) fn log_lattice(&self, x: &[f64], keep: bool) -> Result<Lattice, HmmError> {
        let t_len = self.check(x)?;
        let n = self.n_states();
        let e = self.emissions();
        let (m, f) = (e.n_mix(), e.n_features());
        let tr = self.transitions();
        let log_start: Vec<f64> = self.start().iter().map(|p| p.ln()).collect();
        let mut log_b = vec![0.0; t_len * n];
        let mut log_c = vec![0.0; t_len];
        let mut log_comp = if keep {
            vec![0.0; t_len * n * m]
        } else {
            Vec::new()
        };
        let mut offset = 0.0;
        let mut comps = vec![0.0; n * m];
        let mut lb = vec![0.0; n];
        let mut prior = vec![0.0; n];
        let mut log_alpha = vec![f64::NEG_INFINITY; n];
        for t in 0..t_len {
            e.all_component_log_likelihoods(&x[t * f..(t + 1) * f], &mut comps);
            for (j, l) in lb.iter_mut().enumerate() {
                *l = log_sum_exp(comps[j * m..(j + 1) * m].iter().copied());
            }
            for (j, p) in prior.iter_mut().enumerate() {
                *p = if t == 0 {
                    log_start[j]
                } else {
                    let (from, prob) = tr.predecessor_slices(j);
                    log_sum_exp(from.iter().zip(prob).map(|(&i, p)| log_alpha[i] + p.ln()))
                };
            }
            let top = prior
                .iter()
                .zip(&lb)
                .filter(|(p, _)| **p > f64::NEG_INFINITY)
                .map(|(_, l)| *l)
                .fold(f64::NEG_INFINITY, f64::max);
            if top == f64::NEG_INFINITY {
                return Err(HmmError::ImpossibleSequence { step: t });
            }
            let row = &mut log_b[t * n..(t + 1) * n];
            for ((r, l), (a, p)) in row
                .iter_mut()
                .zip(&lb)
                .zip(log_alpha.iter_mut().zip(&prior))
            {
                *r = l - top;
                *a = p + *r;
            }
            if keep {
                for (o, c) in log_comp[t * n * m..(t + 1) * n * m].iter_mut().zip(&comps) {
                    *o = c - top;
                }
            }
            let lc = log_sum_exp(log_alpha.iter().copied());
            if lc == f64::NEG_INFINITY {
                return Err(HmmError::ImpossibleSequence { step: t });
            }
            log_alpha.iter_mut().for_each(|a| *a -= lc);
            log_c[t] = lc;
            offset += top;
        }
        Ok(Lattice {
            n,
            b: Vec::new(),
            alpha: Vec::new(),
            scale: Vec::new(),
            offset,
            comp_exp: Vec::new(),
            log: Some(LogLattice {
                log_b,
                log_c,
                log_comp,
            }),
        })
    }
}
