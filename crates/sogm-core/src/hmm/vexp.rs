//! Vectorised exponentials and log-sum-exp for the HMM's inner loops.
//!
//! Inference spends most of its time in one exponential per mixture component and one
//! logarithm per state and step. The kernels here are branch-free scalar code that the
//! compiler vectorises; `pulp` compiles each loop once more with AVX2 and picks that
//! version at run time where the CPU has it (safe code, no `unsafe` here).
//!
//! - `exp`: rounding to the nearest multiple of ln 2 (Cody–Waite split of ln 2),
//!   `e^r = 1 + r + r^2 q(r)` on `|r| <= ln 2 / 2` with `q` a degree-9 near-minimax
//!   polynomial (a Chebyshev fit, 2e-17 relative error), and the power of two built from
//!   the exponent bits; within 1 ulp of libm. Inputs below −708 (results under
//!   3.3e-308) and `-inf` give 0.
//! - `ln` on `[1, 2^1023)`: the exponent from the bits, the mantissa moved to
//!   `[sqrt(1/2), sqrt 2)`, then `ln m = 2 atanh(s)`, `s = (m−1)/(m+1)`, with
//!   `atanh(s) / s` a degree-6 near-minimax polynomial in `s^2`; within 2 ulp.
//!
//! Polynomials are evaluated by Estrin's scheme, whose short dependency chains keep the
//! vector units busy.
//!
//! Only additions, multiplications, divisions and bit operations are used, never fused
//! multiply-adds, so every value gets the same bits on every x86-64 CPU, whichever
//! instruction set runs, whatever the slice length, offset or thread count.

use pulp::{Arch, Simd, WithSimd};

const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// ln 2 split so that `k * LN2_HI` is exact for `|k| <= 2^11` (fdlibm's constants).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// 1.5 * 2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;
const EXP_MIN: f64 = -708.0;
const EXP_MAX: f64 = 709.0;

/// `a b + c`, the one place that says how products and sums combine in the kernels: a
/// product rounded, then a sum rounded. A fused multiply-add would be 6 % faster on the
/// AVX2 path but would give other bits than CPUs without FMA, or a slow software `fma`
/// there.
#[inline(always)]
fn madd(a: f64, b: f64, c: f64) -> f64 {
    a * b + c
}

/// `(e^r - 1 - r) / r^2` on `|r| <= ln 2 / 2`: a near-minimax polynomial of degree 9
/// (Chebyshev fit), 2e-17 relative error in `e^r`.
const EXP_Q: [f64; 10] = [
    0.5000000000000001,
    0.16666666666666669,
    0.04166666666662413,
    0.008333333333330062,
    0.0013888888917213717,
    0.00019841269863053618,
    2.4801521295954376e-05,
    2.7557268459997064e-06,
    2.7620088445409746e-07,
    2.510038549551032e-08,
];

/// `e^x` (see the module docs for range and accuracy).
#[inline(always)]
fn exp(x: f64) -> f64 {
    let (r, t) = exp_reduce(x.clamp(EXP_MIN - 1.0, EXP_MAX));
    let e = exp_near_zero(r) * power_of_two(t);
    if x < EXP_MIN { 0.0 } else { e }
}

/// The range reduction of `e^x`: `x = k ln 2 + r` with `k` the integer nearest to
/// `x / ln 2` and `|r| <= ln 2 / 2`, as `(r, t)`, `t` holding `k` in its low mantissa
/// bits (for [`power_of_two`]). `x` within `[-709, 709]`.
#[inline(always)]
fn exp_reduce(x: f64) -> (f64, f64) {
    let t = madd(x, LOG2_E, ROUND);
    let k = t - ROUND;
    (madd(-k, LN2_LO, madd(-k, LN2_HI, x)), t)
}

/// `e^r = 1 + r + r^2 q(r)` for `|r| <= ln 2 / 2`, `q` by Estrin's scheme (short
/// dependency chains).
#[inline(always)]
fn exp_near_zero(r: f64) -> f64 {
    const Q: [f64; 10] = EXP_Q;
    let (r2, r4) = (r * r, r * r * (r * r));
    let r8 = r4 * r4;
    let p = |i: usize| madd(Q[i + 1], r, Q[i]);
    let w0 = madd(madd(p(6), r2, p(4)), r4, madd(p(2), r2, p(0)));
    let q = madd(p(8), r8, w0);
    1.0 + madd(r2, q, r)
}

/// `2^k` from the integer `k` in the low mantissa bits of [`exp_reduce`]'s `t` (`k >=
/// -1022` wherever the result is kept).
#[inline(always)]
fn power_of_two(t: f64) -> f64 {
    let kbits = t.to_bits().wrapping_sub(ROUND.to_bits());
    f64::from_bits(kbits.wrapping_add(1023) << 52)
}

/// `ln y` for `1 <= y < 2^1023` (a sum of exponentials relative to their maximum).
#[inline(always)]
fn ln_at_least_one(y: f64) -> f64 {
    let bits = y.to_bits();
    // The biased exponent as a float without an integer conversion (none in AVX2):
    // 2^52 + u has the bits of 2^52 with u in the mantissa.
    let e =
        f64::from_bits(0x4330_0000_0000_0000 | (bits >> 52)) - (4_503_599_627_370_496.0 + 1023.0);
    let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52)); // [1, 2)
    ln_mantissa(m, e)
}

/// `ln y` for `1 <= y <= 2` in three steps, as the two-component kernel runs it:
/// [`ln_at_least_one`] without reading the exponent bits (it is 0, or 1 for `y = 2`) and
/// with the exponent's term added only where the mantissa was halved (`0 * ln 2 + v` is
/// `v`), giving the same bits there.
#[cfg(test)]
fn ln_one_to_two(y: f64) -> f64 {
    plus_ln2_if_halved(two_atanh(halved_atanh_arg(y)), y)
}

/// Whether `ln y` for `1 <= y <= 2` halves `y` to bring it under `sqrt 2`.
#[inline(always)]
fn is_halved(y: f64) -> bool {
    y > std::f64::consts::SQRT_2
}

/// The first step of `ln y` for `1 <= y <= 2`: `s = (m - 1) / (m + 1)` of `m`, which is
/// `y` or `y / 2`, whichever lies in `[sqrt(1/2), sqrt 2]`. Then `ln m = 2 atanh(s)`
/// ([`two_atanh`]).
#[inline(always)]
fn halved_atanh_arg(y: f64) -> f64 {
    atanh_arg(if is_halved(y) { 0.5 * y } else { y })
}

/// The last step of `ln y` for `1 <= y <= 2`: `ln m = v`, plus `ln 2` where `y` was
/// halved.
#[inline(always)]
fn plus_ln2_if_halved(v: f64, y: f64) -> f64 {
    if is_halved(y) {
        LN2_HI + (LN2_LO + v)
    } else {
        v
    }
}

/// `ln(m 2^e)` for `m` in `[1, 2]`: `m` moved to `[sqrt(1/2), sqrt 2)`, then
/// `ln m = 2 atanh((m - 1) / (m + 1))` by its series.
#[inline(always)]
fn ln_mantissa(m: f64, e: f64) -> f64 {
    // m in [sqrt(1/2), sqrt 2), so that s = (m - 1) / (m + 1) is at most 0.172 in size.
    let high = m > std::f64::consts::SQRT_2;
    let (m, e) = if high { (0.5 * m, e + 1.0) } else { (m, e) };
    e * LN2_HI + (e * LN2_LO + ln_near_one(m))
}

/// `ln m` for `m` in `[sqrt(1/2), sqrt 2]`.
#[inline(always)]
fn ln_near_one(m: f64) -> f64 {
    two_atanh(atanh_arg(m))
}

/// `s = (m - 1) / (m + 1)`, so that `ln m = 2 atanh(s)`; at most 0.172 in size for `m`
/// in `[sqrt(1/2), sqrt 2]`.
#[inline(always)]
fn atanh_arg(m: f64) -> f64 {
    (m - 1.0) / (m + 1.0)
}

/// `2 atanh(s)` for `|s| <= 0.172` by its series.
#[inline(always)]
fn two_atanh(s: f64) -> f64 {
    // (atanh(s) / s - 1) / s^2 as a polynomial in z = s^2 on [0, (3 - 2 sqrt 2)^2]: a
    // near-minimax fit of degree 6 (Chebyshev), 5e-18 relative error in ln m.
    const TAIL: [f64; 7] = [
        0.3333333333333335,
        0.19999999999949722,
        0.14285714313001635,
        0.11111105565129939,
        0.09091444727837474,
        0.07665855309105386,
        0.07308292712444311,
    ];
    let z = s * s;
    let (z2, z4) = (z * z, z * z * (z * z));
    // The series without its leading 1, added last to the (nearly exact) 2 s.
    let q = |i: usize| madd(TAIL[i + 1], z, TAIL[i]);
    let tail = madd(madd(TAIL[6], z2, q(4)), z4, madd(q(2), z2, q(0)));
    let t = 2.0 * s;
    t + t * (z * tail)
}

/// `v[i] = exp(v[i] - shift)` for every element: [`exp`] in two loops over blocks of
/// [`BLOCK`] values, the range reduction, then the polynomial and the power of two, each
/// a short dependency chain (one loop for the whole chain was 12 % slower in the forward
/// pass: too few of its iterations overlap). The same bits as [`exp`].
pub(crate) fn exp_shifted_in_place(v: &mut [f64], shift: f64) {
    struct Op<'a>(&'a mut [f64], f64);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) {
            let Op(v, shift) = self;
            // `t` of exp_reduce, or where exp gives 0 (below EXP_MIN, or -inf) the `t` of
            // k = -1023, whose power of two is +0.
            const ZERO_T: f64 = ROUND - 1023.0;
            let mut ts = [0.0f64; BLOCK];
            for v in v.chunks_mut(BLOCK) {
                let ts = &mut ts[..v.len()];
                for (x, t) in v.iter_mut().zip(ts.iter_mut()) {
                    let y = *x - shift;
                    let (r, ty) = exp_reduce(y.clamp(EXP_MIN - 1.0, EXP_MAX));
                    *x = r;
                    *t = if y < EXP_MIN { ZERO_T } else { ty };
                }
                for (x, &t) in v.iter_mut().zip(ts.iter()) {
                    *x = exp_near_zero(*x) * power_of_two(t);
                }
            }
        }
    }
    Arch::new().dispatch(Op(v, shift));
}

/// States per block: the loops below run over contiguous stack arrays of this length,
/// which the compiler vectorises.
const BLOCK: usize = 64;

/// `out[s] = ln sum_k exp(comps[s m + k])` for every state `s` (`comps` state-major,
/// `m >= 2` components per state); `-inf` where every component is `-inf`.
pub(crate) fn log_sum_exp_rows(comps: &[f64], m: usize, out: &mut [f64]) {
    debug_assert!(m >= 2 && comps.len() == out.len() * m);
    struct Op<'a>(&'a [f64], usize, &'a mut [f64]);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) {
            let Op(comps, m, out) = self;
            let mut best = [0.0f64; BLOCK];
            let mut sum = [0.0f64; BLOCK];
            for (o, c) in out.chunks_mut(BLOCK).zip(comps.chunks(BLOCK * m)) {
                let len = o.len();
                let (best, sum) = (&mut best[..len], &mut sum[..len]);
                if m == 2 {
                    // exp(c0 - best) + exp(c1 - best) = 1 + exp(-|c0 - c1|).
                    for (s, (b, v)) in best.iter_mut().zip(sum.iter_mut()).enumerate() {
                        let (a0, a1) = (c[2 * s], c[2 * s + 1]);
                        *b = a0.max(a1);
                        *v = -(a0 - a1).abs();
                    }
                    for v in sum.iter_mut() {
                        *v = 1.0 + exp(*v);
                    }
                } else {
                    for (s, b) in best.iter_mut().enumerate() {
                        *b = c[s * m..(s + 1) * m]
                            .iter()
                            .fold(f64::NEG_INFINITY, |a, &v| a.max(v));
                    }
                    sum.fill(0.0);
                    for k in 0..m {
                        for (s, v) in sum.iter_mut().enumerate() {
                            *v += exp(c[s * m + k] - best[s]);
                        }
                    }
                }
                for ((o, &b), &v) in o.iter_mut().zip(best.iter()).zip(sum.iter()) {
                    let r = b + ln_at_least_one(v);
                    *o = if b == f64::NEG_INFINITY { b } else { r };
                }
            }
        }
    }
    Arch::new().dispatch(Op(comps, m, out));
}

/// The expanded quadratic forms of `n` diagonal mixtures of `m` components over `f`
/// features, component-major with each component's row padded to `stride` states (a
/// multiple of 4, the padding finite): `ln(w N(x))` of component `k` of state `s` is
/// `konst[k stride + s] + sum_d (quad[(d m + k) stride + s] x_d + lin[(d m + k) stride
/// + s]) x_d` (Horner's form: no `inf - inf` for huge `x`, see `gmm::diag_forms`); with
/// `direct`, `konst + sum_d (quad z) z` with `z = x_d + lin` (`lin = -mu`).
pub(crate) struct DiagForms<'a> {
    /// Components per mixture.
    pub m: usize,
    /// Whether the forms are direct rather than expanded.
    pub direct: bool,
    /// States per padded row.
    pub stride: usize,
    /// `(m, stride)`.
    pub konst: &'a [f64],
    /// `(f, m, stride)`.
    pub quad: &'a [f64],
    /// `(f, m, stride)`.
    pub lin: &'a [f64],
}

/// Component `k`'s log-densities `ln(w N(x))` of the states `start..start + a.len()` into
/// `a`.
#[inline(always)]
fn component_forms(x: &[f64], forms: &DiagForms<'_>, k: usize, start: usize, a: &mut [f64]) {
    match (x.len(), forms.direct) {
        (1, false) => component_forms_of::<1, false>(x, forms, k, start, a),
        (2, false) => component_forms_of::<2, false>(x, forms, k, start, a),
        (3, false) => component_forms_of::<3, false>(x, forms, k, start, a),
        (4, false) => component_forms_of::<4, false>(x, forms, k, start, a),
        (1, true) => component_forms_of::<1, true>(x, forms, k, start, a),
        (2, true) => component_forms_of::<2, true>(x, forms, k, start, a),
        (3, true) => component_forms_of::<3, true>(x, forms, k, start, a),
        (4, true) => component_forms_of::<4, true>(x, forms, k, start, a),
        (_, direct) => {
            let (len, stride) = (a.len(), forms.stride);
            a.copy_from_slice(&forms.konst[k * stride + start..k * stride + start + len]);
            for (d, &xd) in x.iter().enumerate() {
                let row = (d * forms.m + k) * stride + start;
                add_feature_terms(
                    a,
                    &forms.quad[row..row + len],
                    &forms.lin[row..row + len],
                    xd,
                    direct,
                );
            }
        }
    }
}

/// Adds one feature's terms of the forms of `out.len()` components (their `quad` and
/// `lin` rows) at the value `xd` to `out`: expanded, or direct where `direct`.
#[inline(always)]
pub(crate) fn add_feature_terms(out: &mut [f64], quad: &[f64], lin: &[f64], xd: f64, direct: bool) {
    let len = out.len();
    let (quad, lin) = (&quad[..len], &lin[..len]);
    if direct {
        for i in 0..len {
            out[i] += form::<true>(quad[i], lin[i], xd);
        }
    } else {
        for i in 0..len {
            out[i] += form::<false>(quad[i], lin[i], xd);
        }
    }
}

/// One feature's term of a form: `(q x + l) x` expanded, `(q z) z` with `z = x + l`
/// direct.
#[inline(always)]
fn form<const DIRECT: bool>(q: f64, l: f64, x: f64) -> f64 {
    if DIRECT {
        let z = x + l;
        (q * z) * z
    } else {
        (q * x + l) * x
    }
}

/// [`component_forms`] for `F` features known at compile time: the features unrolled, so
/// that the loop over states vectorises and each sum stays in a register. The same
/// additions in the same order as the general loop.
#[inline(always)]
fn component_forms_of<const F: usize, const DIRECT: bool>(
    x: &[f64],
    forms: &DiagForms<'_>,
    k: usize,
    start: usize,
    a: &mut [f64],
) {
    let (len, stride) = (a.len(), forms.stride);
    let konst = &forms.konst[k * stride + start..k * stride + start + len];
    let mut quad: [&[f64]; F] = [&[]; F];
    let mut lin: [&[f64]; F] = [&[]; F];
    let mut xs = [0.0; F];
    for d in 0..F {
        let row = (d * forms.m + k) * stride + start;
        quad[d] = &forms.quad[row..row + len];
        lin[d] = &forms.lin[row..row + len];
        xs[d] = x[d];
    }
    for (s, o) in a.iter_mut().enumerate() {
        let mut v = konst[s];
        for d in 0..F {
            v += form::<DIRECT>(quad[d][s], lin[d][s], xs[d]);
        }
        *o = v;
    }
}

/// `out[t n + s] = ln sum_k w_sk N(x_t | mu_sk, diag var_sk)` for every state `s` of
/// every step `t` of a block (`x` holds the steps' `F` features one after the other,
/// `out` `n` values per step): the quadratic forms, the log-sum-exp over the components
/// and the logarithm run over whole rows of states, and with two components over the
/// whole block at once, which vectorise without a remainder per step. `scratch` holds at
/// least `2 out.len()` values (one component's forms and a stage's values); more than
/// two components run step
/// by step, block by block over small stack arrays. The same bits as summing the forms
/// component by component and calling [`log_sum_exp_rows`], step by step.
pub(crate) fn diag_mixture_log_likelihoods(
    x: &[f64],
    forms: &DiagForms<'_>,
    n: usize,
    out: &mut [f64],
    scratch: &mut [f64],
) {
    struct Op<'a>(
        &'a [f64],
        &'a DiagForms<'a>,
        usize,
        &'a mut [f64],
        &'a mut [f64],
    );
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _: S) {
            let Op(x, forms, n, out, scratch) = self;
            let m = forms.m;
            let steps = out.len() / n;
            let f = x.len() / steps.max(1);
            let step_x = |t: usize| &x[t * f..(t + 1) * f];
            match m {
                1 => {
                    for (t, o) in out.chunks_exact_mut(n).enumerate() {
                        component_forms(step_x(t), forms, 0, 0, o);
                    }
                }
                2 => {
                    let len = steps * n;
                    let (a1, a2) = scratch[..2 * len].split_at_mut(len);
                    let a0 = &mut *out;
                    for (t, (o0, o1)) in a0
                        .chunks_exact_mut(n)
                        .zip(a1.chunks_exact_mut(n))
                        .enumerate()
                    {
                        component_forms(step_x(t), forms, 0, 0, o0);
                        component_forms(step_x(t), forms, 1, 0, o1);
                    }
                    // ln(e^c0 + e^c1) = max + ln(1 + e^-|c0 - c1|) in five loops over
                    // the block, each a short dependency chain, the stages' values kept
                    // in `a0`, `a1`, `a2`. One loop for the exponential and one for the
                    // logarithm (chains of about 50 cycles each) measured 20 % slower:
                    // too few of their iterations fit in the out-of-order window of a
                    // CPU that splits each 256-bit operation in two (Zen 1) to overlap.
                    // Where both components are -inf, the difference is NaN, raised to
                    // -708 by the `max`: the sum is 1 + e^-708, its logarithm finite,
                    // and -inf + finite keeps -inf.
                    for ((c0, c1), t) in a0.iter_mut().zip(a1.iter_mut()).zip(a2.iter_mut()) {
                        let d = -(*c0 - *c1).abs();
                        // One `maxpd` each: NaN compares false and gives EXP_MIN.
                        *c0 = if *c0 > *c1 { *c0 } else { *c1 };
                        (*c1, *t) = exp_reduce(if d > EXP_MIN { d } else { EXP_MIN });
                    }
                    for r in a1.iter_mut() {
                        *r = exp_near_zero(*r);
                    }
                    // The sum y = 1 + e^-|c0 - c1| in `a1`, the logarithm's s in `a2`.
                    for (e, t) in a1.iter_mut().zip(a2.iter_mut()) {
                        *e = 1.0 + *e * power_of_two(*t);
                        *t = halved_atanh_arg(*e);
                    }
                    for s in a2.iter_mut() {
                        *s = two_atanh(*s);
                    }
                    for ((b, &y), &v) in a0.iter_mut().zip(a1.iter()).zip(a2.iter()) {
                        *b += plus_ln2_if_halved(v, y);
                    }
                }
                _ => {
                    let (mut best, mut sum, mut a1) =
                        ([0.0f64; BLOCK], [0.0f64; BLOCK], [0.0f64; BLOCK]);
                    for (t, out) in out.chunks_exact_mut(n).enumerate() {
                        let x = step_x(t);
                        let mut start = 0;
                        while start < n {
                            let len = BLOCK.min(n - start);
                            let (best, sum, a1) =
                                (&mut best[..len], &mut sum[..len], &mut a1[..len]);
                            best.fill(f64::NEG_INFINITY);
                            for k in 0..m {
                                component_forms(x, forms, k, start, a1);
                                for (b, &c) in best.iter_mut().zip(a1.iter()) {
                                    *b = b.max(c);
                                }
                            }
                            sum.fill(0.0);
                            for k in 0..m {
                                component_forms(x, forms, k, start, a1);
                                for ((v, &c), &b) in sum.iter_mut().zip(a1.iter()).zip(best.iter())
                                {
                                    *v += exp(c - b);
                                }
                            }
                            let o = &mut out[start..start + len];
                            for ((o, &b), &v) in o.iter_mut().zip(best.iter()).zip(sum.iter()) {
                                let r = b + ln_at_least_one(v);
                                *o = if b == f64::NEG_INFINITY { b } else { r };
                            }
                            start += len;
                        }
                    }
                }
            }
        }
    }
    Arch::new().dispatch(Op(x, forms, n, out, scratch));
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
    fn exp_is_within_two_ulp_of_libm_and_handles_the_edges() {
        let mut v: Vec<f64> = (0..20_001).map(|i| -706.0 + 0.0706 * i as f64).collect();
        let want: Vec<f64> = v.iter().map(|x| (x - 1.5).exp()).collect();
        exp_shifted_in_place(&mut v, 1.5);
        for (g, w) in v.iter().zip(&want) {
            assert!((g - w).abs() <= 2.0 * f64::EPSILON * w.abs(), "{g} vs {w}");
        }
        let mut edges = [f64::NEG_INFINITY, -800.0, -708.5, 0.0, 1.0];
        exp_shifted_in_place(&mut edges, 0.0);
        assert_eq!(edges[..3], [0.0, 0.0, 0.0]);
        assert_eq!(edges[3], 1.0);
        assert!((edges[4] - std::f64::consts::E).abs() <= f64::EPSILON * 3.0);
    }

    #[test]
    fn ln_is_within_two_ulp_of_libm() {
        for i in 0..100_000 {
            let y = 1.0 + i as f64 * 0.000_37 + (i as f64).powi(3) * 1e-9;
            let (g, w) = (ln_at_least_one(y), y.ln());
            let ulp = f64::from_bits(w.to_bits() + 1) - w;
            assert!((g - w).abs() <= 2.0 * ulp, "{y}: {g} vs {w}");
        }
        assert_eq!(ln_at_least_one(1.0), 0.0);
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
                        (o - want).abs() <= 1e-14 * want.abs().max(1.0) || *o == want,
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
    fn the_fused_diagonal_kernel_gives_the_bits_of_forms_then_log_sum_exp_step_by_step() {
        for (m, direct) in [1usize, 2, 3]
            .into_iter()
            .flat_map(|m| [(m, false), (m, true)])
        {
            for f in [1usize, 2, 3, 4, 6] {
                for n in [1usize, 5, 64, 65, 90, 131] {
                    let stride = n.next_multiple_of(4);
                    let v = |i: usize, scale: f64| ((i as f64) * 0.613).sin() * scale;
                    let konst: Vec<f64> = (0..m * stride).map(|i| v(i, 3.0) - 2.0).collect();
                    let quad: Vec<f64> = (0..f * m * stride).map(|i| -v(i, 0.7).abs()).collect();
                    let lin: Vec<f64> = (0..f * m * stride).map(|i| v(i + 7, 1.3)).collect();
                    let x: Vec<f64> = (0..f).map(|d| v(d + 3, 2.5)).collect();
                    let forms = DiagForms {
                        m,
                        direct,
                        stride,
                        konst: &konst,
                        quad: &quad,
                        lin: &lin,
                    };
                    let (mut out, mut scratch) = (vec![0.0; n], vec![0.0; 2 * n]);
                    diag_mixture_log_likelihoods(&x, &forms, n, &mut out, &mut scratch);
                    // The reference: each component's form summed feature by feature,
                    // state-major, then the log-sum-exp over the components.
                    let mut comps = vec![0.0; n * m];
                    for s in 0..n {
                        for k in 0..m {
                            let mut c = konst[k * stride + s];
                            for (d, &xd) in x.iter().enumerate() {
                                let at = (d * m + k) * stride + s;
                                c += if direct {
                                    quad[at] * (xd + lin[at]) * (xd + lin[at])
                                } else {
                                    (quad[at] * xd + lin[at]) * xd
                                };
                            }
                            comps[s * m + k] = c;
                        }
                    }
                    let mut want = vec![0.0; n];
                    if m == 1 {
                        want.copy_from_slice(&comps);
                    } else {
                        log_sum_exp_rows(&comps, m, &mut want);
                    }
                    for (s, (o, w)) in out.iter().zip(&want).enumerate() {
                        assert_eq!(o.to_bits(), w.to_bits(), "m={m} f={f} n={n} s={s} {direct}");
                    }
                    // A block of steps: each step's row as the step alone.
                    let steps = 5;
                    let xs: Vec<f64> = (0..steps * f).map(|i| v(i + 11, 2.5)).collect();
                    let mut block = vec![0.0; steps * n];
                    let mut scratch = vec![0.0; 2 * steps * n];
                    diag_mixture_log_likelihoods(&xs, &forms, n, &mut block, &mut scratch);
                    for t in 0..steps {
                        let mut one = vec![0.0; n];
                        let xt = &xs[t * f..(t + 1) * f];
                        diag_mixture_log_likelihoods(xt, &forms, n, &mut one, &mut scratch);
                        let row = &block[t * n..(t + 1) * n];
                        for (s, (o, w)) in row.iter().zip(&one).enumerate() {
                            assert_eq!(o.to_bits(), w.to_bits(), "m={m} f={f} n={n} t={t} s={s}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn ln_one_to_two_gives_the_bits_of_the_general_logarithm() {
        for i in 0..=100_000 {
            let y = 1.0 + i as f64 / 100_000.0;
            assert_eq!(
                ln_one_to_two(y).to_bits(),
                ln_at_least_one(y).to_bits(),
                "{y}"
            );
        }
    }

    #[test]
    fn the_dispatched_kernels_give_the_bits_of_the_plain_scalar_code() {
        let base: Vec<f64> = (0..37)
            .map(|i| -0.37 * i as f64 + (i as f64).sin())
            .collect();
        let mut fast = base.clone();
        exp_shifted_in_place(&mut fast, 0.25);
        for (start, want) in fast.iter().enumerate() {
            assert_eq!(exp(base[start] - 0.25).to_bits(), want.to_bits());
        }
        let mut out = vec![0.0; 18];
        log_sum_exp_rows(&base[..36], 2, &mut out);
        for (s, o) in out.iter().enumerate() {
            let (a, b) = (base[2 * s], base[2 * s + 1]);
            let want = a.max(b) + ln_at_least_one(1.0 + exp(-(a - b).abs()));
            assert_eq!(o.to_bits(), want.to_bits());
        }
    }
}
