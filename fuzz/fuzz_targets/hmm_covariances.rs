//! Every covariance structure on hostile numbers: a two-state, two-component HMM over two
//! features whose covariances (spherical, diagonal, full or tied), means, weights,
//! transitions and observations come from the input. Construction refuses what is
//! invalid; whatever it accepts gives state posteriors that are distributions, a Viterbi
//! path of existing states no more probable than the total, and EM steps, under any
//! Dirichlet priors, emission priors and tie map, that keep the parameters finite and the
//! distributions distributions; statistics merged from two halves of the sequence give
//! an M-step too. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_core::hmm::{CovarianceType, EmissionPriors, Gmm, Hmm, TrainOptions, Transitions};
use sogm_fuzz::numbers;

fuzz_target!(|data: &[u8]| {
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    let kind = [
        CovarianceType::Spherical,
        CovarianceType::Diag,
        CovarianceType::Full,
        CovarianceType::Tied,
    ][kind as usize % 4];
    let mut next = numbers(rest, 0, 0.5);
    let (n, m, f) = (2, 2, 2);
    let w0 = next();
    let weights = vec![w0, 1.0 - w0, 0.5, 0.5];
    let means: Vec<f64> = (0..n * m * f).map(|_| next()).collect();
    let Some(len) = kind.covars_len(n, m, f) else {
        return;
    };
    let covars: Vec<f64> = (0..len).map(|_| next()).collect();
    let Ok(emissions) = Gmm::new(kind, n, m, f, weights, means, covars) else {
        return;
    };
    let (stay, start) = (next(), next());
    let Ok(transitions) = Transitions::from_edges(
        2,
        &[(0, 0, stay), (0, 1, 1.0 - stay), (1, 0, 0.5), (1, 1, 0.5)],
    ) else {
        return;
    };
    let Ok(hmm) = Hmm::new(vec![start, 1.0 - start], transitions, emissions) else {
        return;
    };
    let x: Vec<f64> = (0..5 * f).map(|_| next()).collect();
    let score = hmm.score(&x);
    if let Ok(score) = score {
        assert!(!score.is_nan() && score < f64::INFINITY, "{score}");
    }
    if let Ok(p) = hmm.posteriors(&x) {
        for step in p.gamma.chunks(n) {
            assert!(
                step.iter().all(|g| (0.0..=1.0 + 1e-9).contains(g)),
                "{step:?}"
            );
            assert!((step.iter().sum::<f64>() - 1.0).abs() < 1e-6, "{step:?}");
        }
    }
    if let Ok((log_p, path)) = hmm.viterbi(&x) {
        assert_eq!(path.len(), 5);
        assert!(path.iter().all(|&s| s < n));
        if let Ok(score) = score {
            assert!(
                log_p <= score + 1e-6 * score.abs().max(1.0),
                "{log_p} > {score}"
            );
        }
    }
    let mut trained = hmm.clone();
    // Dirichlet concentrations from the input: any finite value > 0 is legal, up to
    // f64::MAX, where the MAP sums would overflow.
    let mut prior = || {
        let v = next().abs();
        if v.is_finite() && v > 0.0 { v } else { 1.0 }
    };
    let (startprob_prior, transmat_prior, weights_prior) = (prior(), prior(), prior());
    // Both states in one tie group (their statistics pooled about one point), and MAP
    // emission priors, each where the input says so.
    let tie = (next() > 0.0).then(|| vec![0, 0]);
    let priors = (next() > 0.0).then(|| EmissionPriors {
        means_prior: (0..n * m * f).map(|_| next()).collect(),
        means_weight: (0..n * m).map(|_| next().abs()).collect(),
        covars_prior: hmm.emissions().covars().to_vec(),
        covars_weight: (0..if kind == CovarianceType::Tied {
            n
        } else {
            n * m
        })
            .map(|_| next().abs())
            .collect(),
    });
    let opts = TrainOptions {
        n_iter: 2,
        startprob_prior,
        transmat_prior,
        weights_prior,
        tie,
        priors,
        ..TrainOptions::default()
    };
    // An E-step split in two and merged is an E-step of the whole.
    if let (Ok(mut a), Ok(b)) = (
        hmm.sequence_stats(&x[..2 * f]),
        hmm.sequence_stats(&x[2 * f..]),
    ) {
        a.merge(&b).expect("statistics of the same model");
        let mut stepped = hmm.clone();
        let _ = stepped.maximize(&a, &opts);
    }
    if trained.fit(&[&x], &opts).is_ok() {
        let e = trained.emissions();
        assert!(e.means().iter().chain(e.covars()).all(|v| v.is_finite()));
        let sums_to_one = |p: &[f64]| {
            p.iter().all(|v| v.is_finite() && *v >= 0.0)
                && (p.iter().sum::<f64>() - 1.0).abs() < 1e-9
        };
        assert!(sums_to_one(trained.start()), "{:?}", trained.start());
        for w in e.weights().chunks(m) {
            assert!(sums_to_one(w), "{w:?}");
        }
        let a = trained.transitions().to_dense();
        for row in a.chunks(n) {
            assert!(sums_to_one(row), "{row:?}");
        }
    }
});
