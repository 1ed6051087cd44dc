//! The E-step's emission statistics of diagonal mixtures, step by step from the scaled
//! forward pass.
//!
//! At step `t`, state `i` with posterior `g = gamma_t(i)` gives component `k` the
//! responsibility `r = g (e_ik / b_i)` (`e_ik` the component's scaled density kept by the
//! forward pass, `b_i` their sum), which adds `r` to `R_ik`, `r z` to the sums of
//! `z = x_t - mu_ik` (about the component's mean, see [`SufficientStats::means`]) and
//! `r z^2` (as `(r z) z`) to the sums of squares. States with `g = 0` add nothing.
//!
//! The sums are held feature-major, `(F, n M)`, so that a step's updates run over whole
//! rows of components in vector lanes (compiled for the best instruction set the CPU has)
//! instead of component by component; each sum still adds its terms in step order, so
//! every value has the bits of the component-by-component loop on any CPU. [`finish`]
//! writes them into the `(n, M, F)` layout of [`SufficientStats`].
//!
//! [`finish`]: DiagEmissionStats::finish

use super::train::SufficientStats;
use pulp::{Arch, Simd, WithSimd};

/// Running sums of one sequence's emission statistics (see the [module docs](self)).
pub(crate) struct DiagEmissionStats {
    n: usize,
    m: usize,
    f: usize,
    /// `sum_t gamma_t(i)`, `(n,)`.
    post: Vec<f64>,
    /// `R_ik`, `(n M)`.
    post_mix: Vec<f64>,
    /// `sum_t r z`, `z = x_t[d] - mu[d]`, `(F, n M)`.
    sum_x: Vec<f64>,
    /// `sum_t (r z) z`, `(F, n M)`.
    sum_xx: Vec<f64>,
    /// The components' means the sums are taken about, `(F, n M)`.
    mu: Vec<f64>,
    /// One step's responsibilities, `(n M)`.
    r: Vec<f64>,
}

impl DiagEmissionStats {
    /// Zero sums for `n` states of `m` components over `f` features, about the
    /// components' `means` `(n, M, F)`.
    pub(crate) fn new(n: usize, m: usize, f: usize, means: &[f64]) -> Self {
        let k = n * m;
        let mut mu = vec![0.0; f * k];
        for idx in 0..k {
            for d in 0..f {
                mu[d * k + idx] = means[idx * f + d];
            }
        }
        Self {
            n,
            m,
            f,
            post: vec![0.0; n],
            post_mix: vec![0.0; n * m],
            sum_x: vec![0.0; f * n * m],
            sum_xx: vec![0.0; f * n * m],
            r: vec![0.0; n * m],
            mu,
        }
    }

    /// All sums back to zero.
    pub(crate) fn clear(&mut self) {
        for v in [
            &mut self.post,
            &mut self.post_mix,
            &mut self.sum_x,
            &mut self.sum_xx,
        ] {
            v.fill(0.0);
        }
    }

    /// Adds step `t`: the state posteriors `gamma` `(n)`, the kept component densities
    /// `comp_exp` `(n M)`, their sums `b` `(n)` and the observation `x` `(F)`.
    pub(crate) fn add_step(&mut self, gamma: &[f64], comp_exp: &[f64], b: &[f64], x: &[f64]) {
        struct Op<'a>(
            &'a mut DiagEmissionStats,
            &'a [f64],
            &'a [f64],
            &'a [f64],
            &'a [f64],
        );
        impl WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: Simd>(self, _: S) {
                let Op(s, gamma, comp_exp, b, x) = self;
                match s.m {
                    1 => s.add_step_of::<1>(gamma, comp_exp, b, x),
                    2 => s.add_step_of::<2>(gamma, comp_exp, b, x),
                    3 => s.add_step_of::<3>(gamma, comp_exp, b, x),
                    4 => s.add_step_of::<4>(gamma, comp_exp, b, x),
                    _ => s.add_step_any(gamma, comp_exp, b, x),
                }
            }
        }
        Arch::new().dispatch(Op(self, gamma, comp_exp, b, x));
    }

    /// [`Self::add_step`] for `M` components known at compile time.
    #[inline(always)]
    fn add_step_of<const M: usize>(
        &mut self,
        gamma: &[f64],
        comp_exp: &[f64],
        b: &[f64],
        x: &[f64],
    ) {
        let n = self.n;
        let (gamma, b) = (&gamma[..n], &b[..n]);
        let r = &mut self.r[..n * M];
        let comp_exp = &comp_exp[..n * M];
        for (((p, &g), &bi), (rs, es)) in self
            .post
            .iter_mut()
            .zip(gamma)
            .zip(b)
            .zip(r.chunks_exact_mut(M).zip(comp_exp.chunks_exact(M)))
        {
            *p += g;
            for k in 0..M {
                // One component: its responsibility is the posterior itself.
                let rk = if M == 1 { g } else { g * (es[k] / bi) };
                rs[k] = if g == 0.0 { 0.0 } else { rk };
            }
        }
        self.add_responsibilities(x);
    }

    /// [`Self::add_step`] for any number of components.
    fn add_step_any(&mut self, gamma: &[f64], comp_exp: &[f64], b: &[f64], x: &[f64]) {
        let m = self.m;
        for (i, &g) in gamma.iter().enumerate().take(self.n) {
            self.post[i] += g;
            for k in 0..m {
                let idx = i * m + k;
                self.r[idx] = if g == 0.0 {
                    0.0
                } else {
                    g * (comp_exp[idx] / b[i])
                };
            }
        }
        self.add_responsibilities(x);
    }

    /// Adds this step's responsibilities `r` and their products with `x` about the means.
    #[inline(always)]
    fn add_responsibilities(&mut self, x: &[f64]) {
        let k = self.n * self.m;
        let r = &self.r[..k];
        self.post_mix[..k]
            .iter_mut()
            .zip(r)
            .for_each(|(s, &r)| *s += r);
        for (d, &xd) in x.iter().enumerate().take(self.f) {
            let (sx, sxx, mu) = (
                &mut self.sum_x[d * k..(d + 1) * k],
                &mut self.sum_xx[d * k..(d + 1) * k],
                &self.mu[d * k..(d + 1) * k],
            );
            for (((sx, sxx), &r), &mu) in sx.iter_mut().zip(sxx.iter_mut()).zip(r).zip(mu) {
                let z = xd - mu;
                let rz = r * z;
                *sx += rz;
                *sxx += rz * z;
            }
        }
    }

    /// Adds the sums into `stats` (`post`, `post_mix`, `sum_x`, `sum_xx` in their
    /// `(n, M, F)` layout).
    pub(crate) fn finish(&self, stats: &mut SufficientStats) {
        let (k, f) = (self.n * self.m, self.f);
        stats
            .post
            .iter_mut()
            .zip(&self.post)
            .for_each(|(s, v)| *s += v);
        stats
            .post_mix
            .iter_mut()
            .zip(&self.post_mix)
            .for_each(|(s, v)| *s += v);
        for idx in 0..k {
            for d in 0..f {
                stats.sum_x[idx * f + d] += self.sum_x[d * k + idx];
                stats.sum_xx[idx * f + d] += self.sum_xx[d * k + idx];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One step's posteriors, kept densities, their sums and observation.
    type Step = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

    /// The component-by-component loop of the E-step about the `means`, skipping states
    /// of posterior 0.
    fn reference(steps: &[Step], means: &[f64], n: usize, m: usize, f: usize) -> [Vec<f64>; 4] {
        let (mut post, mut post_mix) = (vec![0.0; n], vec![0.0; n * m]);
        let (mut sum_x, mut sum_xx) = (vec![0.0; n * m * f], vec![0.0; n * m * f]);
        for (gamma, ce, b, x) in steps {
            for (i, &g) in gamma.iter().enumerate() {
                if g == 0.0 {
                    continue;
                }
                post[i] += g;
                for k in 0..m {
                    let idx = i * m + k;
                    let rk = if m == 1 { 1.0 } else { ce[idx] / b[i] };
                    let r = g * rk;
                    post_mix[idx] += r;
                    for d in 0..f {
                        let z = x[d] - means[idx * f + d];
                        sum_x[idx * f + d] += r * z;
                        sum_xx[idx * f + d] += r * z * z;
                    }
                }
            }
        }
        [post, post_mix, sum_x, sum_xx]
    }

    #[test]
    fn gives_the_bits_of_the_component_by_component_loop() {
        let v = |i: usize, s: f64| ((i as f64) * 0.731).sin() * s;
        for m in 1..=5 {
            for (n, f) in [(1, 1), (7, 3), (90, 3), (13, 5)] {
                let steps: Vec<_> = (0..6)
                    .map(|t| {
                        // Every third state has posterior 0, with a density that would
                        // give NaN (0 / 0) if it were used.
                        let gamma: Vec<f64> = (0..n)
                            .map(|i| {
                                if (i + t) % 3 == 0 {
                                    0.0
                                } else {
                                    v(i + t, 1.0).abs()
                                }
                            })
                            .collect();
                        let ce: Vec<f64> = (0..n * m)
                            .map(|c| {
                                if (c / m + t) % 3 == 0 {
                                    0.0
                                } else {
                                    v(c + 5 * t, 2.0).abs()
                                }
                            })
                            .collect();
                        let b: Vec<f64> = (0..n)
                            .map(|i| ce[i * m..(i + 1) * m].iter().sum())
                            .collect();
                        let x: Vec<f64> = (0..f).map(|d| v(d + 3 * t, 4.0)).collect();
                        (gamma, ce, b, x)
                    })
                    .collect();
                let means: Vec<f64> = (0..n * m * f).map(|c| v(c + 11, 3.0)).collect();
                let mut acc = DiagEmissionStats::new(n, m, f, &means);
                for (g, ce, b, x) in &steps {
                    acc.add_step(g, ce, b, x);
                }
                let mut stats = SufficientStats {
                    log_likelihood: 0.0,
                    start: vec![0.0; n],
                    trans: Vec::new(),
                    post: vec![0.0; n],
                    post_mix: vec![0.0; n * m],
                    sum_x: vec![0.0; n * m * f],
                    sum_xx: vec![0.0; n * m * f],
                    means: means.clone(),
                };
                acc.finish(&mut stats);
                let want = reference(&steps, &means, n, m, f);
                let got = [&stats.post, &stats.post_mix, &stats.sum_x, &stats.sum_xx];
                for (w, g) in want.iter().zip(got) {
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(w), bits(g), "m={m} n={n} f={f}");
                }
            }
        }
    }
}
