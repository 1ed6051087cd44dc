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
