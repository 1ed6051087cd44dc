//! Vectorised exponentials and log-sum-exp for the HMM's inner loops.
//!
//! Inference spends most of its time in one exponential per mixture component and one
//! logarithm per state and step. These helpers evaluate them four lanes at a time with
//! the `wide` crate's portable SIMD (`exp`: degree-13 polynomial after ln 2 range
//! reduction; `ln`: a rational approximation; both within a few ulp of libm over the
//! finite range). A slice's tail is padded into a full vector, so every value goes
//! through the same arithmetic wherever it sits: results depend on the build's target
//! features only, never on slice lengths, offsets or thread counts.
//!
//! Semantics: `exp(-inf) = 0`, values below about −745 flush to 0; a log-sum-exp over
//! components that are all `-inf` is `-inf`.

use wide::f64x4;

const LANES: usize = 4;

/// `v[i] = exp(v[i] - shift)` for every element.
pub(crate) fn exp_shifted_in_place(v: &mut [f64], shift: f64) {
    let s = f64x4::splat(shift);
    let mut chunks = v.chunks_exact_mut(LANES);
    for c in &mut chunks {
        let x = f64x4::new([c[0], c[1], c[2], c[3]]);
        c.copy_from_slice(&(x - s).exp().to_array());
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let mut pad = [f64::NEG_INFINITY; LANES];
        pad[..rest.len()].copy_from_slice(rest);
        let y = (f64x4::new(pad) - s).exp().to_array();
        rest.copy_from_slice(&y[..rest.len()]);
    }
}

/// Four states' `ln sum_k exp(c_k)` from their `m` components each (`c`: state-major,
/// `4 m` values).
#[inline]
fn log_sum_exp4(c: &[f64], m: usize) -> [f64; LANES] {
    let lane = |k: usize| f64x4::new([c[k], c[m + k], c[2 * m + k], c[3 * m + k]]);
    let neg_inf = f64x4::splat(f64::NEG_INFINITY);
    if m == 2 {
        let (a, b) = (lane(0), lane(1));
        let best = a.max(b);
        let r = best + (f64x4::ONE + (-(a - b).abs()).exp()).ln();
        return best.simd_eq(neg_inf).select(neg_inf, r).to_array();
    }
    let mut best = lane(0);
    for k in 1..m {
        best = best.max(lane(k));
    }
    let mut sum = f64x4::ZERO;
    for k in 0..m {
        sum += (lane(k) - best).exp();
    }
    let r = best + sum.ln();
    best.simd_eq(neg_inf).select(neg_inf, r).to_array()
}

/// `out[s] = ln sum_k exp(comps[s m + k])` for every state `s` (`m >= 2`).
pub(crate) fn log_sum_exp_rows(comps: &[f64], m: usize, out: &mut [f64]) {
    debug_assert!(m >= 2 && comps.len() == out.len() * m);
    let mut outs = out.chunks_exact_mut(LANES);
    let mut ins = comps.chunks_exact(LANES * m);
    for (o, c) in (&mut outs).zip(&mut ins) {
        o.copy_from_slice(&log_sum_exp4(c, m));
    }
    let rest = outs.into_remainder();
    if !rest.is_empty() {
        let mut pad = vec![f64::NEG_INFINITY; LANES * m];
        pad[..rest.len() * m].copy_from_slice(ins.remainder());
        let y = log_sum_exp4(&pad, m);
        rest.copy_from_slice(&y[..rest.len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(c: &[f64]) -> f64 {
        let best = c.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if best == f64::NEG_INFINITY {
            return best;
        }
        best + c.iter().map(|v| (v - best).exp()).sum::<f64>().ln()
    }

    #[test]
    fn exp_matches_libm_within_a_few_ulp_and_handles_the_edges() {
        let mut v: Vec<f64> = (0..1001).map(|i| -700.0 + 0.7 * i as f64).collect();
        v.extend([f64::NEG_INFINITY, -800.0, 0.0]);
        let want: Vec<f64> = v.iter().map(|x| (x - 1.5).exp()).collect();
        exp_shifted_in_place(&mut v, 1.5);
        for (g, w) in v.iter().zip(&want) {
            assert!((g - w).abs() <= 4.0 * f64::EPSILON * w.abs(), "{g} vs {w}");
        }
    }

    #[test]
    fn log_sum_exp_matches_the_scalar_reference_for_any_length_and_m() {
        for m in [2usize, 3, 5] {
            for n in [1usize, 3, 4, 7, 90] {
                let comps: Vec<f64> = (0..n * m)
                    .map(|i| match i % 11 {
                        0 => f64::NEG_INFINITY,
                        r => -(r as f64) * 3.7 + (i as f64 * 0.31).sin() * 40.0,
                    })
                    .collect();
                let mut out = vec![0.0; n];
                log_sum_exp_rows(&comps, m, &mut out);
                for (s, o) in out.iter().enumerate() {
                    let want = reference(&comps[s * m..(s + 1) * m]);
                    assert!(
                        (o - want).abs() <= 1e-13 * want.abs().max(1.0) || *o == want,
                        "m={m} n={n} s={s}: {o} vs {want}"
                    );
                }
            }
        }
        let mut out = [0.0; 2];
        log_sum_exp_rows(&[f64::NEG_INFINITY; 4], 2, &mut out);
        assert_eq!(out, [f64::NEG_INFINITY; 2]);
    }

    #[test]
    fn a_value_gets_the_same_bits_wherever_it_sits() {
        let base: Vec<f64> = (0..9).map(|i| -0.37 * i as f64).collect();
        let mut whole = base.clone();
        exp_shifted_in_place(&mut whole, 0.25);
        for start in 0..base.len() {
            let mut part = base[start..].to_vec();
            exp_shifted_in_place(&mut part, 0.25);
            assert_eq!(part, whole[start..]);
        }
    }
}
