//! Baum–Welch: expected statistics against enumeration, monotone likelihood, structural
//! zeros, tying, and states without responsibility.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::hmm::{Gmm, Hmm, ParamSet, TrainOptions, Transitions};
use std::ops::ControlFlow;

fn dist(rng: &mut ChaCha8Rng, k: usize) -> Vec<f64> {
    let v: Vec<f64> = (0..k).map(|_| rng.random_range(0.1..1.0)).collect();
    let s: f64 = v.iter().sum();
    v.into_iter().map(|x| x / s).collect()
}

fn model(rng: &mut ChaCha8Rng, n: usize, m: usize, f: usize) -> Hmm {
    let mut edges = Vec::new();
    for i in 0..n {
        let targets: Vec<usize> = (0..n).filter(|&j| j == i || rng.random_bool(0.6)).collect();
        let p = dist(rng, targets.len());
        edges.extend(targets.into_iter().zip(p).map(|(j, p)| (i, j, p)));
    }
    let t = Transitions::from_edges(n, &edges).expect("transitions");
    let w: Vec<f64> = (0..n).flat_map(|_| dist(rng, m)).collect();
    let mu: Vec<f64> = (0..n * m * f)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let var: Vec<f64> = (0..n * m * f).map(|_| rng.random_range(0.3..1.5)).collect();
    Hmm::new(
        dist(rng, n),
        t,
        Gmm::diag(n, m, f, w, mu, var).expect("gmm"),
    )
    .expect("hmm")
}

#[test]
fn expected_transition_counts_equal_enumeration() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (n, t_len) = (3, 5);
    let hmm = model(&mut rng, n, 2, 1);
    let x: Vec<f64> = (0..t_len).map(|_| rng.random_range(-2.0..2.0)).collect();
    let stats = hmm.sequence_stats(&x).expect("stats");
    let logb = hmm.emission_log_likelihoods(&x).expect("ll");
    let a = hmm.transitions().to_dense();
    let mut joint = Vec::new();
    for code in 0..n.pow(t_len as u32) {
        let p: Vec<usize> = (0..t_len).map(|t| (code / n.pow(t as u32)) % n).collect();
        let mut lp = hmm.start()[p[0]].ln() + logb[p[0]];
        for t in 1..t_len {
            lp += a[p[t - 1] * n + p[t]].ln() + logb[t * n + p[t]];
        }
        joint.push((p, lp.exp()));
    }
    let total: f64 = joint.iter().map(|j| j.1).sum();
    assert!((stats.log_likelihood - total.ln()).abs() < 1e-10);
    for (e, (i, j)) in hmm.transitions().edges().enumerate() {
        let want: f64 = joint
            .iter()
            .map(|(p, w)| w * p.windows(2).filter(|s| s[0] == i && s[1] == j).count() as f64)
            .sum::<f64>()
            / total;
        assert!((stats.trans[e] - want).abs() < 1e-10, "edge {i}->{j}");
    }
    for i in 0..n {
        let want: f64 = joint
            .iter()
            .filter(|(p, _)| p[0] == i)
            .map(|j| j.1)
            .sum::<f64>()
            / total;
        assert!((stats.start[i] - want).abs() < 1e-10);
    }
    let post_sum: f64 = stats.post.iter().sum();
    assert!((post_sum - t_len as f64).abs() < 1e-10);
}

#[test]
fn em_never_decreases_the_likelihood_and_keeps_structural_zeros() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..10 {
        let mut hmm = model(&mut rng, 5, 2, 2);
        let zeros: Vec<(usize, usize)> = (0..5)
            .flat_map(|i| (0..5).map(move |j| (i, j)))
            .filter(|&(i, j)| hmm.transitions().prob(i, j) == 0.0)
            .collect();
        let seqs: Vec<Vec<f64>> = (0..4)
            .map(|k| {
                (0..2 * (30 + 7 * k))
                    .map(|_| rng.random_range(-3.0..3.0))
                    .collect()
            })
            .collect();
        let refs: Vec<&[f64]> = seqs.iter().map(|s| s.as_slice()).collect();
        let opts = TrainOptions {
            n_iter: 25,
            tol: f64::NEG_INFINITY,
            ..TrainOptions::default()
        };
        let report = hmm.fit(&refs, &opts).expect("fit");
        assert_eq!(report.history.len(), 25);
        assert!(!report.converged);
        for w in report.history.windows(2) {
            assert!(w[1] >= w[0] - 1e-9 * w[0].abs(), "{} -> {}", w[0], w[1]);
        }
        for (i, j) in zeros {
            assert_eq!(hmm.transitions().prob(i, j), 0.0);
        }
        assert!(
            hmm.emissions()
                .covars()
                .iter()
                .all(|v| *v >= 1e-3 && v.is_finite())
        );
    }
}

#[test]
fn tied_states_share_one_mixture_and_untrained_groups_stay() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let t = Transitions::bakis(2, 3, 2, 0.2).expect("bakis");
    let means = vec![-1.2, -1.0, -0.8, 0.8, 1.0, 1.2];
    let e = Gmm::diag(6, 1, 1, vec![1.0; 6], means, vec![0.1; 6]).expect("gmm");
    let mut start = vec![0.0; 6];
    start[0] = 0.5;
    start[3] = 0.5;
    let mut hmm = Hmm::new(start.clone(), t, e).expect("hmm");
    let x: Vec<f64> = (0..300)
        .map(|i| if (i / 50) % 2 == 0 { -1.0 } else { 1.0 } + rng.random_range(-0.3..0.3))
        .collect();
    let before_trans = hmm.transitions().probs().to_vec();
    let opts = TrainOptions {
        params: ParamSet::parse("mc").expect("params"),
        tie: Some(vec![0, 0, 0, 1, 1, 1]),
        ..TrainOptions::default()
    };
    hmm.fit(&[&x], &opts).expect("fit");
    let mu = hmm.emissions().means();
    assert_eq!(mu[0], mu[1]);
    assert_eq!(mu[1], mu[2]);
    assert_eq!(mu[3], mu[5]);
    assert!((mu[0] + 1.0).abs() < 0.1 && (mu[3] - 1.0).abs() < 0.1);
    // Start and transitions were not in `params`.
    assert_eq!(hmm.start(), &start[..]);
    assert_eq!(hmm.transitions().probs(), &before_trans[..]);
}

#[test]
fn a_state_without_responsibility_keeps_its_parameters() {
    // State 1 is unreachable: start 0 and no edge into it.
    let t = Transitions::from_edges(2, &[(0, 0, 1.0), (1, 0, 0.5), (1, 1, 0.5)]).expect("t");
    let e = Gmm::diag(2, 1, 1, vec![1.0, 1.0], vec![0.0, 5.0], vec![1.0, 2.0]).expect("gmm");
    let mut hmm = Hmm::new(vec![1.0, 0.0], t, e).expect("hmm");
    let x = [0.1, -0.2, 0.3, 0.0];
    hmm.fit(&[&x], &TrainOptions::default()).expect("fit");
    assert_eq!(hmm.emissions().means()[1], 5.0);
    assert_eq!(hmm.emissions().covars()[1], 2.0);
    assert_eq!(hmm.transitions().prob(1, 0), 0.5);
    assert!(hmm.emissions().means().iter().all(|m| m.is_finite()));
}

#[test]
fn training_start_and_transitions_only_equals_the_full_e_step() {
    // Without `m`, `c` or `w`, fit skips the emission statistics; every parameter and
    // log-likelihood must be what the full E-step and the same M-step give.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (m, letters) in [(1, "st"), (2, "t"), (2, "s")] {
        let hmm = model(&mut rng, 4, m, 2);
        let seqs: Vec<Vec<f64>> = (0..3)
            .map(|k| {
                (0..2 * (40 + 7 * k))
                    .map(|_| rng.random_range(-2.0..2.0))
                    .collect()
            })
            .collect();
        let seqs: Vec<&[f64]> = seqs.iter().map(Vec::as_slice).collect();
        let opts = TrainOptions {
            params: ParamSet::parse(letters).expect("letters"),
            n_iter: 4,
            tol: f64::NEG_INFINITY,
            ..TrainOptions::default()
        };
        let mut fitted = hmm.clone();
        let report = fitted.fit(&seqs, &opts).expect("fit");
        let mut stepped = hmm.clone();
        for k in 0..4 {
            let stats = stepped.expectation(&seqs).expect("e-step");
            assert!(stats.post.iter().sum::<f64>() > 0.0);
            assert_eq!(stats.log_likelihood.to_bits(), report.history[k].to_bits());
            stepped.maximize(&stats, &opts).expect("m-step");
        }
        assert_eq!(fitted, stepped, "{letters}");
    }
}

#[test]
fn dirichlet_priors_near_the_largest_float_give_the_uniform_estimate() {
    // A concentration of 1e308 outweighs any count: the MAP estimates are uniform over
    // each row's entries. The sums of such terms overflow; they must not turn into zeros.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (n, m) = (3, 2);
    let mut hmm = model(&mut rng, n, m, 1);
    let x: Vec<f64> = (0..200).map(|_| rng.random_range(-2.0..2.0)).collect();
    let opts = TrainOptions {
        n_iter: 2,
        startprob_prior: 1e308,
        transmat_prior: 1e308,
        weights_prior: f64::MAX,
        ..TrainOptions::default()
    };
    hmm.fit(&[&x], &opts).expect("fit");
    for &w in hmm.emissions().weights() {
        assert!((w - 0.5).abs() < 1e-12, "weight {w}");
    }
    for &p in hmm.start() {
        assert!((p - 1.0 / n as f64).abs() < 1e-12, "start {p}");
    }
    let a = hmm.transitions().to_dense();
    for i in 0..n {
        let row = &a[i * n..(i + 1) * n];
        let support = row.iter().filter(|&&p| p > 0.0).count() as f64;
        for &p in row.iter().filter(|&&p| p > 0.0) {
            assert!((p - 1.0 / support).abs() < 1e-12, "row {i}: {row:?}");
        }
    }
}

#[test]
fn an_observer_sees_every_iteration_and_stopping_it_equals_a_shorter_fit() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let start = model(&mut rng, 3, 2, 2);
    let seqs: Vec<Vec<f64>> = (0..4)
        .map(|_| (0..120).map(|_| rng.random_range(-3.0..3.0)).collect())
        .collect();
    let seqs: Vec<&[f64]> = seqs.iter().map(Vec::as_slice).collect();
    let opts = TrainOptions {
        n_iter: 9,
        tol: f64::NEG_INFINITY,
        ..TrainOptions::default()
    };
    // Watching changes nothing: the same history, the same model.
    let mut plain = start.clone();
    let report = plain.fit(&seqs, &opts).expect("fit");
    let mut watched = start.clone();
    let mut seen = Vec::new();
    let watched_report = watched
        .fit_observed(&seqs, &opts, |i, ll| {
            seen.push((i, ll));
            ControlFlow::Continue(())
        })
        .expect("fit");
    assert_eq!(watched_report, report);
    assert_eq!(watched, plain);
    assert_eq!(
        seen.iter().map(|s| s.0).collect::<Vec<_>>(),
        (1..=9).collect::<Vec<_>>()
    );
    assert_eq!(seen.iter().map(|s| s.1).collect::<Vec<_>>(), report.history);
    // Stopped after 4 iterations: the fit of n_iter = 4, not converged.
    let mut stopped = start.clone();
    let stopped_report = stopped
        .fit_observed(&seqs, &opts, |i, _| {
            if i == 4 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .expect("fit");
    let mut short = start.clone();
    let short_report = short
        .fit(
            &seqs,
            &TrainOptions {
                n_iter: 4,
                ..opts.clone()
            },
        )
        .expect("fit");
    assert_eq!(stopped, short);
    assert_eq!(stopped_report.history, short_report.history);
    assert!(!stopped_report.converged);
    // Data far from zero fit as the same data about zero, moved back (the statistics
    // are sums about the component means), and the observer still sees each iteration.
    let far: Vec<Vec<f64>> = seqs
        .iter()
        .map(|s| s.iter().map(|v| v + 1.7e9).collect())
        .collect();
    let far: Vec<&[f64]> = far.iter().map(Vec::as_slice).collect();
    let e = start.emissions();
    let moved_means: Vec<f64> = e.means().iter().map(|m| m + 1.7e9).collect();
    let emissions = Gmm::diag(
        3,
        2,
        2,
        e.weights().to_vec(),
        moved_means,
        e.covars().to_vec(),
    );
    let mut far_model = Hmm::new(
        start.start().to_vec(),
        start.transitions().clone(),
        emissions.expect("gmm"),
    )
    .expect("hmm");
    let mut calls = 0;
    let far_report = far_model
        .fit_observed(&far, &opts, |_, _| {
            calls += 1;
            ControlFlow::Continue(())
        })
        .expect("fit");
    assert_eq!(calls, 9);
    assert_eq!(far_report.history.len(), 9);
    for (m, want) in far_model
        .emissions()
        .means()
        .iter()
        .zip(plain.emissions().means())
    {
        assert!(
            (m - 1.7e9 - want).abs() < 1e-5,
            "{m} against {want} + 1.7e9"
        );
    }
}
