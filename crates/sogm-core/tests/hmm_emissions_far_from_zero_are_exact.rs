//! Emission densities stay exact for features far from zero for their spread. The fast
//! diagonal evaluation expands `(x - mu)^2 / v` into `x^2 / v - 2 x mu / v + mu^2 / v`
//! and rounds off about `1e-16 mu^2 / v` nats: for a timestamp in
//! seconds (`mu = 1.7e9`, `v = 4`) that is some 70 nats, and for the means near `1e45`
//! that the `hmm_covariances` fuzz target found it made a log-density of `+7.9e28` and a
//! Viterbi path more probable than all paths together. Such models are evaluated
//! directly; every evaluation path must agree with the textbook formula.
use sogm_core::hmm::{CovarianceType, Gmm, Hmm, Transitions};

/// `ln N(x | mu, v)` of one feature, as the textbook writes it.
fn ln_normal(x: f64, mu: f64, v: f64) -> f64 {
    -0.5 * ((2.0 * std::f64::consts::PI * v).ln() + (x - mu) * (x - mu) / v)
}

fn ln_sum_exp(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    m + ((a - m).exp() + (b - m).exp()).ln()
}

#[test]
fn timestamps_in_seconds_get_their_exact_log_density() {
    let (t0, means, vars) = (1.7e9, [1.7e9, 1.7e9 + 5.0], [4.0, 9.0]);
    let g =
        Gmm::diag(2, 1, 1, vec![1.0, 1.0], means.to_vec(), vars.to_vec()).expect("a valid model");
    let xs = [t0 - 3.0, t0, t0 + 2.5, t0 + 10.0, t0 + 1000.0];
    let mut block = vec![0.0; xs.len() * 2];
    let mut comps = vec![0.0; xs.len() * 2];
    g.block_log_likelihoods_with(&xs, &mut block, &mut comps);
    for (t, &x) in xs.iter().enumerate() {
        let mut one = [0.0; 2];
        g.log_likelihoods(&[x], &mut one);
        let mut all = [0.0; 2];
        g.all_component_log_likelihoods(&[x], &mut all);
        for s in 0..2 {
            let want = ln_normal(x, means[s], vars[s]);
            for (how, got) in [
                ("one", one[s]),
                ("block", block[t * 2 + s]),
                ("all", all[s]),
            ] {
                assert!(
                    (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                    "x = {x}, state {s}, {how}: {got} instead of {want}"
                );
            }
        }
    }
}

#[test]
fn means_near_1e45_give_no_positive_log_density_and_no_path_above_the_total() {
    // The fuzz target's model: two states of two spherical components over two features.
    let w0 = 0.4000000074505806;
    let means = vec![
        0.1,
        1.1278055305604997e45,
        1.1278055297264741e45,
        1.1278055297264741e45,
        1.1278055297264741e45,
        -9.739918652085409e-33,
        1.2967244919455559e47,
        1.1278055297264741e45,
    ];
    let vars = vec![
        1.1278055297264732e45,
        1.1278055297264741e45,
        1.1278055297264741e45,
        1.1278055297264741e45,
    ];
    let weights = vec![w0, 1.0 - w0, 0.5, 0.5];
    let g = Gmm::new(
        CovarianceType::Spherical,
        2,
        2,
        2,
        weights.clone(),
        means.clone(),
        vars.clone(),
    )
    .expect("a valid model");
    let x = [
        1.1278055297235013e45,
        1.1278055297264741e45,
        1.1278055297264741e45,
        -2.9982787565261394e-182,
        -2.986512020327695e-182,
        1.127805529729732e45,
        1.1278055297264741e45,
        1.1278055297264741e45,
        1.1278055297264741e45,
        0.5,
    ];
    // Every log-density against the textbook mixture.
    let mut ll = vec![0.0; 5 * 2];
    g.block_log_likelihoods_with(&x, &mut ll, &mut [0.0; 5 * 4]);
    for t in 0..5 {
        for s in 0..2 {
            let comp = |k: usize| {
                let c = s * 2 + k;
                weights[c].ln()
                    + (0..2)
                        .map(|d| ln_normal(x[t * 2 + d], means[c * 2 + d], vars[c]))
                        .sum::<f64>()
            };
            let want = ln_sum_exp(comp(0), comp(1));
            let got = ll[t * 2 + s];
            assert!(got <= 0.0, "step {t}, state {s}: a log-density of {got}");
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "step {t}, state {s}: {got} instead of {want}"
            );
        }
    }
    // The best path is one of all paths: never more probable than their sum.
    let transitions =
        Transitions::from_edges(2, &[(0, 0, 0.3), (0, 1, 0.7), (1, 0, 0.5), (1, 1, 0.5)])
            .expect("a chain");
    let hmm = Hmm::new(vec![0.4, 0.6], transitions, g).expect("a valid HMM");
    let score = hmm.score(&x).expect("finite observations");
    let (best, _) = hmm.viterbi(&x).expect("finite observations");
    assert!(best <= score + 1e-9 * score.abs(), "{best} > {score}");
}

/// Two-state data around `t0` in both features, with a spread of about 2.
fn offset_data(t0: f64) -> Vec<f64> {
    let mut state = 0u64;
    let mut noise = || {
        // A small linear congruential generator: fixed, portable numbers in [-2, 2).
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
    };
    (0..400)
        .flat_map(|t| {
            let (a, b) = if (t / 25) % 2 == 0 {
                (0.0, 10.0)
            } else {
                (4.0, 2.0)
            };
            [t0 + a + noise(), t0 + b + noise()]
        })
        .collect()
}

#[test]
fn training_on_timestamps_is_training_on_their_offsets_moved_back() {
    // EM commutes with translation: the model fitted to timestamps around 1.7e9 must be
    // the model fitted to the same data around 0, moved by 1.7e9. Sums of x^2 about zero
    // made the covariances thousands off.
    let t0 = 1.7e9;
    for kind in [
        CovarianceType::Spherical,
        CovarianceType::Diag,
        CovarianceType::Full,
        CovarianceType::Tied,
    ] {
        let fitted = |shift: f64| {
            let means = vec![shift, shift + 10.0, shift + 4.0, shift + 2.0];
            let covars = match kind {
                CovarianceType::Spherical => vec![4.0, 1.0],
                CovarianceType::Diag => vec![4.0, 9.0, 1.0, 2.0],
                CovarianceType::Full => vec![4.0, 0.0, 0.0, 9.0, 1.0, 0.0, 0.0, 2.0],
                CovarianceType::Tied => vec![4.0, 0.0, 0.0, 9.0, 4.0, 0.0, 0.0, 9.0],
            };
            let g = Gmm::new(kind, 2, 1, 2, vec![1.0, 1.0], means, covars).expect("a model");
            let t =
                Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 0, 0.2), (1, 1, 0.8)])
                    .expect("a chain");
            let mut hmm = Hmm::new(vec![0.6, 0.4], t, g).expect("an HMM");
            let x = offset_data(shift);
            let opts = sogm_core::hmm::TrainOptions {
                n_iter: 5,
                tol: f64::NEG_INFINITY,
                ..Default::default()
            };
            let report = hmm.fit(&[&x], &opts).expect("a fit");
            (hmm, report.history)
        };
        let (near, near_history) = fitted(0.0);
        let (far, far_history) = fitted(t0);
        let (a, b) = (near.emissions(), far.emissions());
        for (m0, m1) in a.means().iter().zip(b.means()) {
            assert!(
                (m1 - t0 - m0).abs() < 1e-5,
                "{kind:?}: mean {m1} - t0 vs {m0}"
            );
        }
        for (c0, c1) in a.covars().iter().zip(b.covars()) {
            assert!(
                (c1 - c0).abs() < 1e-5 * c0.abs().max(1.0),
                "{kind:?}: covariance {c1} vs {c0}"
            );
        }
        for (l0, l1) in near_history.iter().zip(&far_history) {
            assert!(
                (l1 - l0).abs() < 1e-6 * l0.abs(),
                "{kind:?}: log-likelihood {l1} vs {l0}"
            );
        }
        for (p0, p1) in near
            .transitions()
            .probs()
            .iter()
            .zip(far.transitions().probs())
        {
            assert!((p1 - p0).abs() < 1e-7, "{kind:?}: transition {p1} vs {p0}");
        }
    }
}

#[test]
fn shared_mixtures_far_from_zero_score_and_decode_as_about_zero() {
    // Four states, two of each mixture: the path that evaluates each distinct mixture
    // once, in the forward pass and in Viterbi, with the expanded forms taken about the
    // means' middle. Densities are translation invariant, so moving the data and the
    // means by 1.7e9 changes nothing but the rounding of the data themselves.
    let run = |shift: f64| {
        let means = vec![
            shift,
            shift + 3.0,
            shift,
            shift + 3.0,
            shift + 8.0,
            shift,
            shift + 8.0,
            shift,
        ];
        let vars = vec![1.0, 2.0, 1.0, 2.0, 4.0, 1.0, 4.0, 1.0];
        let g = Gmm::diag(4, 1, 2, vec![1.0; 4], means, vars).expect("a model");
        let t = Transitions::from_edges(
            4,
            &[
                (0, 0, 0.8),
                (0, 1, 0.2),
                (1, 1, 0.7),
                (1, 2, 0.3),
                (2, 2, 0.9),
                (2, 3, 0.1),
                (3, 3, 1.0),
            ],
        )
        .expect("a chain");
        let hmm = Hmm::new(vec![1.0, 0.0, 0.0, 0.0], t, g).expect("an HMM");
        let x: Vec<f64> = offset_data(0.0).iter().map(|v| v + shift).collect();
        let score = hmm.score(&x).expect("finite observations");
        let (best, path) = hmm.viterbi(&x).expect("finite observations");
        (score, best, path)
    };
    let (near, near_best, near_path) = run(0.0);
    let (far, far_best, far_path) = run(1.7e9);
    assert!(
        (far - near).abs() < 1e-6 * near.abs(),
        "score {far} vs {near}"
    );
    assert!(
        (far_best - near_best).abs() < 1e-6 * near_best.abs(),
        "Viterbi {far_best} vs {near_best}"
    );
    assert_eq!(far_path, near_path);
}

/// A textbook mixture log-density: `ln sum_k w_k prod_d N(x_d | mu_kd, v_kd)`.
fn ln_mixture(x: &[f64], w: &[f64], mu: &[f64], v: &[f64]) -> f64 {
    let f = x.len();
    let comps: Vec<f64> = (0..w.len())
        .map(|k| {
            w[k].ln()
                + (0..f)
                    .map(|d| ln_normal(x[d], mu[k * f + d], v[k * f + d]))
                    .sum::<f64>()
        })
        .collect();
    let m = comps.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    m + comps.iter().map(|c| (c - m).exp()).sum::<f64>().ln()
}

#[test]
fn means_far_apart_for_their_variances_are_evaluated_directly_on_every_path() {
    // Means spread over [0, 1] with variances of 1e-7: (mu - centre)^2 / v reaches 2.5e6,
    // beyond the expanded forms' limit about zero and about the centre alike. Feature
    // counts 1 to 4 run the kernel's unrolled loops, 5 its general one; three
    // components its step-by-step log-sum-exp.
    for f in 1..=5usize {
        for m in 1..=3usize {
            let n = 6;
            let k = n * m;
            let val = |i: usize, s: f64| (((i * 7 + f * 3 + m) as f64) * 0.731).sin().abs() * s;
            let w: Vec<f64> = (0..n).flat_map(|_| vec![1.0 / m as f64; m]).collect();
            let mu: Vec<f64> = (0..k * f).map(|i| val(i, 1.0)).collect();
            let v: Vec<f64> = (0..k * f).map(|i| 1e-7 * (1.0 + val(i + 5, 1.0))).collect();
            let g = Gmm::diag(n, m, f, w.clone(), mu.clone(), v.clone()).expect("a valid model");
            // Observations near some component of some state, and between them.
            let steps = 7;
            let x: Vec<f64> = (0..steps * f)
                .map(|i| mu[(i * 5) % (k * f)] + if i % 3 == 0 { 3e-4 } else { -1e-4 })
                .collect();
            let mut block = vec![0.0; steps * n];
            let mut comps = vec![0.0; steps * k];
            g.block_log_likelihoods_with(&x, &mut block, &mut comps);
            for t in 0..steps {
                let xt = &x[t * f..(t + 1) * f];
                let mut one = vec![0.0; n];
                g.log_likelihoods(xt, &mut one);
                let mut all = vec![0.0; k];
                g.all_component_log_likelihoods(xt, &mut all);
                for s in 0..n {
                    let (ws, mus, vs) = (
                        &w[s * m..(s + 1) * m],
                        &mu[s * m * f..(s + 1) * m * f],
                        &v[s * m * f..(s + 1) * m * f],
                    );
                    let want = ln_mixture(xt, ws, mus, vs);
                    for (how, got) in [("one", one[s]), ("block", block[t * n + s])] {
                        assert!(
                            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                            "f {f}, m {m}, step {t}, state {s}, {how}: {got} instead of {want}"
                        );
                    }
                    for j in 0..m {
                        let c = s * m + j;
                        let want = ln_mixture(
                            xt,
                            &[w[c]],
                            &mu[c * f..(c + 1) * f],
                            &v[c * f..(c + 1) * f],
                        );
                        let got = all[c];
                        assert!(
                            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                            "f {f}, m {m}, step {t}, component {c}: {got} instead of {want}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn shared_mixtures_far_apart_for_their_variances_score_and_decode_as_the_textbook() {
    // Six states sharing two mixtures (the path that evaluates each distinct mixture
    // once), with variances that force the direct forms: the forward pass and Viterbi
    // against brute force over all 6^4 paths.
    let (n, m, f) = (6usize, 2usize, 2usize);
    let mix_w = [[0.3, 0.7], [0.5, 0.5]];
    let mix_mu = [[0.0, 1.0, 0.2, 0.9], [0.5, 0.1, 0.8, 0.6]];
    let mix_v = [[1e-7, 2e-7, 3e-7, 1e-7], [2e-7, 1e-7, 1e-7, 4e-7]];
    let of_state = [0usize, 0, 0, 1, 1, 1];
    let w: Vec<f64> = of_state.iter().flat_map(|&i| mix_w[i]).collect();
    let mu: Vec<f64> = of_state.iter().flat_map(|&i| mix_mu[i]).collect();
    let v: Vec<f64> = of_state.iter().flat_map(|&i| mix_v[i]).collect();
    let g = Gmm::diag(n, m, f, w.clone(), mu.clone(), v.clone()).expect("a valid model");
    let mut edges = Vec::new();
    for i in 0..n {
        edges.push((i, i, 0.5));
        edges.push((i, (i + 1) % n, 0.3));
        edges.push((i, (i + 3) % n, 0.2));
    }
    let hmm = Hmm::new(
        vec![1.0 / n as f64; n],
        Transitions::from_edges(n, &edges).expect("a chain"),
        g,
    )
    .expect("a valid HMM");
    let x = [
        0.0003, 0.9998, 0.5001, 0.1002, 0.7999, 0.6001, 0.2001, 0.8999,
    ];
    let steps = x.len() / f;
    let ll: Vec<Vec<f64>> = (0..steps)
        .map(|t| {
            (0..n)
                .map(|s| {
                    let c = s * m;
                    ln_mixture(
                        &x[t * f..(t + 1) * f],
                        &w[c..c + m],
                        &mu[c * f..(c + m) * f],
                        &v[c * f..(c + m) * f],
                    )
                })
                .collect()
        })
        .collect();
    let a = hmm.transitions().to_dense();
    let (mut total, mut best) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for code in 0..n.pow(steps as u32) {
        let p: Vec<usize> = (0..steps).map(|t| (code / n.pow(t as u32)) % n).collect();
        let mut lp = (1.0 / n as f64).ln() + ll[0][p[0]];
        for t in 1..steps {
            lp += a[p[t - 1] * n + p[t]].ln() + ll[t][p[t]];
        }
        total = ln_sum_exp(total, lp);
        best = best.max(lp);
    }
    let score = hmm.score(&x).expect("finite observations");
    let (viterbi, _) = hmm.viterbi(&x).expect("finite observations");
    assert!(
        (score - total).abs() <= 1e-9 * total.abs(),
        "{score} instead of {total}"
    );
    assert!(
        (viterbi - best).abs() <= 1e-9 * best.abs(),
        "{viterbi} instead of {best}"
    );
}
