//! EM's emission statistics keep the spread of data far from zero. Sums of `x` and `x^2`
//! about zero lose every digit of a spread of `1e-3` around `1e6` (the sum of squares of
//! 50 such steps is `5e13`, rounded to `2^-7`), so the E-step sums about each component's
//! mean instead: the covariances come out to their digits wherever the model's means lie,
//! in [`Hmm::fit`] and in [`Hmm::expectation`] with [`Hmm::maximize`] called by hand.
use sogm_core::hmm::{CovarianceType, Gmm, Hmm, ParamSet, TrainOptions, Transitions};

/// Fixed, portable numbers in `[-1, 1)`, from a small linear congruential generator.
fn noise(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Two features in blocks of 50 steps, alternating between `centres[0]` and `centres[1]`,
/// with a spread of about `1e-3` (correlated between the features), and which block each
/// step is in.
fn blocks(centres: [[f64; 2]; 2]) -> (Vec<f64>, Vec<usize>) {
    let mut u = noise(7);
    let mut x = Vec::new();
    let mut of = Vec::new();
    for t in 0..600 {
        let s = (t / 50) % 2;
        let (a, b) = (1e-3 * u(), 1e-3 * u());
        x.extend([centres[s][0] + a, centres[s][1] + 0.5 * a + b]);
        of.push(s);
    }
    (x, of)
}

/// The mean and the scatter matrix `(2 x 2)` per block, in two passes about the mean.
fn block_moments(x: &[f64], of: &[usize]) -> [([f64; 2], [f64; 4]); 2] {
    let mut out = [([0.0; 2], [0.0; 4]); 2];
    for (s, (mean, scatter)) in out.iter_mut().enumerate() {
        let rows: Vec<&[f64]> = x
            .chunks_exact(2)
            .zip(of)
            .filter(|&(_, &o)| o == s)
            .map(|(r, _)| r)
            .collect();
        let n = rows.len() as f64;
        for d in 0..2 {
            mean[d] = rows.iter().map(|r| r[d]).sum::<f64>() / n;
        }
        for r in &rows {
            for a in 0..2 {
                for b in 0..2 {
                    scatter[a * 2 + b] += (r[a] - mean[a]) * (r[b] - mean[b]) / n;
                }
            }
        }
    }
    out
}

/// Two states over the blocks, means a little off the blocks' and the given covariances.
fn model(kind: CovarianceType, centres: [[f64; 2]; 2], covars: Vec<f64>) -> Hmm {
    let means = vec![
        centres[0][0] + 2e-4,
        centres[0][1] - 1e-4,
        centres[1][0] - 3e-4,
        centres[1][1] + 2e-4,
    ];
    let g = Gmm::new(kind, 2, 1, 2, vec![1.0, 1.0], means, covars).expect("a model");
    let t = Transitions::from_edges(2, &[(0, 0, 0.9), (0, 1, 0.1), (1, 0, 0.1), (1, 1, 0.9)])
        .expect("a chain");
    Hmm::new(vec![0.5, 0.5], t, g).expect("an HMM")
}

fn close(got: f64, want: f64, rel: f64) -> bool {
    (got - want).abs() <= rel * want.abs()
}

#[test]
fn covariances_of_means_far_apart_come_out_to_their_digits() {
    // The blocks lie 1e6 apart with a spread of 1e-3: every step is certain of its
    // state, so one M-step gives each state its block's mean and scatter exactly. The
    // data's own mean (5e5) is not far from zero for their spread, so nothing moves them.
    let centres = [[0.0, 0.0], [1e6, -3e5]];
    let (x, of) = blocks(centres);
    let want = block_moments(&x, &of);
    let opts = TrainOptions {
        n_iter: 1,
        params: ParamSet::parse("mc").expect("letters"),
        min_covar: 1e-12,
        ..TrainOptions::default()
    };
    for (kind, covars) in [
        (CovarianceType::Diag, vec![1e-6; 4]),
        (
            CovarianceType::Full,
            vec![1e-6, 0.0, 0.0, 1e-6, 1e-6, 0.0, 0.0, 1e-6],
        ),
    ] {
        let mut hmm = model(kind, centres, covars);
        hmm.fit(&[&x], &opts).expect("a fit");
        let e = hmm.emissions();
        for (s, (mean, scatter)) in want.iter().enumerate() {
            for (d, (got, want)) in e.means()[s * 2..s * 2 + 2].iter().zip(mean).enumerate() {
                assert!(
                    (got - want).abs() <= 1e-9,
                    "{kind:?} state {s} mean {d}: {got} vs {want}"
                );
            }
            let got: Vec<f64> = match kind {
                CovarianceType::Diag => e.covars()[s * 2..s * 2 + 2].to_vec(),
                _ => e.covars()[s * 4..s * 4 + 4].to_vec(),
            };
            let want: Vec<f64> = match kind {
                CovarianceType::Diag => vec![scatter[0], scatter[3]],
                _ => scatter.to_vec(),
            };
            for (g, w) in got.iter().zip(&want) {
                // The off-diagonal terms are about half the variances: the same digits.
                assert!(
                    close(*g, *w, 1e-6),
                    "{kind:?} state {s}: covariance {g} vs {w}"
                );
            }
        }
    }
}

#[test]
fn expectation_and_maximize_by_hand_train_timestamps_as_about_zero() {
    // Stepping EM by hand does not move the data, so only statistics about the model's
    // means keep the digits of timestamps near 1.7e9. The tied case pools two states
    // whose means differ: their statistics are moved to one point before they are added.
    let t0 = 1.7e9;
    for (kind, covars, tie) in [
        (CovarianceType::Diag, vec![4e-6; 4], None),
        (CovarianceType::Spherical, vec![4e-6; 2], None),
        (
            CovarianceType::Full,
            vec![4e-6, 0.0, 0.0, 4e-6, 4e-6, 0.0, 0.0, 4e-6],
            None,
        ),
        (
            CovarianceType::Tied,
            vec![4e-6, 0.0, 0.0, 4e-6, 4e-6, 0.0, 0.0, 4e-6],
            None,
        ),
        (CovarianceType::Diag, vec![4e-6; 4], Some(vec![0, 0])),
    ] {
        let stepped = |shift: f64| {
            let centres = [[shift, shift + 0.01], [shift + 0.004, shift + 0.002]];
            let (x, _) = blocks(centres);
            let mut hmm = model(kind, centres, covars.clone());
            let opts = TrainOptions {
                min_covar: 1e-12,
                tie: tie.clone(),
                ..TrainOptions::default()
            };
            let mut history = Vec::new();
            for _ in 0..4 {
                let stats = hmm.expectation(&[&x]).expect("an E-step");
                history.push(stats.log_likelihood);
                hmm.maximize(&stats, &opts).expect("an M-step");
            }
            (hmm, history)
        };
        let (near, near_history) = stepped(0.0);
        let (far, far_history) = stepped(t0);
        let (a, b) = (near.emissions(), far.emissions());
        for (m0, m1) in a.means().iter().zip(b.means()) {
            // Timestamps near 1.7e9 are themselves rounded to 2^-22, about 2.4e-7.
            assert!(
                (m1 - t0 - m0).abs() < 1e-6,
                "{kind:?} {tie:?}: mean {m1} - t0 vs {m0}"
            );
        }
        for (c0, c1) in a.covars().iter().zip(b.covars()) {
            assert!(
                (c1 - c0).abs() < 1e-3 * a.covars()[0].abs(),
                "{kind:?} {tie:?}: covariance {c1} vs {c0}"
            );
        }
        for (l0, l1) in near_history.iter().zip(&far_history) {
            assert!(
                (l1 - l0).abs() < 1e-3 * l0.abs(),
                "{kind:?} {tie:?}: log-likelihood {l1} vs {l0}"
            );
        }
    }
}

#[test]
fn statistics_merged_from_models_with_other_means_are_moved_to_the_first() {
    // One state of one component: every step is certain, so the statistics of `y` under
    // a model with other means, merged into those of `x`, must be what the first model
    // gives for both sequences together, for diagonal and full sums.
    let (x, _) = blocks([[1e6, -2.0], [1e6 + 0.01, -2.0]]);
    let (y, _) = blocks([[1e6 + 0.02, -1.9], [1e6 + 0.03, -2.1]]);
    for (kind, covars) in [
        (CovarianceType::Diag, vec![1e-4, 1e-4]),
        (CovarianceType::Full, vec![1e-4, 0.0, 0.0, 1e-4]),
    ] {
        let one = |means: Vec<f64>| {
            let g = Gmm::new(kind, 1, 1, 2, vec![1.0], means, covars.clone()).expect("a model");
            let t = Transitions::from_edges(1, &[(0, 0, 1.0)]).expect("a chain");
            Hmm::new(vec![1.0], t, g).expect("an HMM")
        };
        let (a, b) = (one(vec![1e6, -2.0]), one(vec![1e6 + 0.025, -1.8]));
        let mut merged = a.sequence_stats(&x).expect("statistics");
        let theirs = b.sequence_stats(&y).expect("statistics");
        assert_ne!(theirs.means, merged.means);
        merged.merge(&theirs).expect("the same shape");
        let together = a.expectation(&[&x, &y]).expect("statistics");
        assert_eq!(merged.means, together.means);
        for (got, want) in merged.sum_x.iter().zip(&together.sum_x) {
            assert!((got - want).abs() < 1e-9, "{kind:?}: sum {got} vs {want}");
        }
        for (got, want) in merged.sum_xx.iter().zip(&together.sum_xx) {
            assert!(
                (got - want).abs() < 1e-9 * want.abs().max(1e-6),
                "{kind:?}: sum of squares {got} vs {want}"
            );
        }
        assert_eq!(merged.post, together.post);
    }
}

#[test]
fn maximize_refuses_statistics_of_another_shape_and_keeps_the_model() {
    let centres = [[0.0, 0.0], [1.0, 1.0]];
    let (x, _) = blocks(centres);
    let mut hmm = model(CovarianceType::Diag, centres, vec![0.1; 4]);
    let mut stats = hmm.expectation(&[&x]).expect("statistics");
    stats.sum_xx.pop();
    let before = hmm.clone();
    let err = hmm
        .maximize(&stats, &TrainOptions::default())
        .expect_err("a short sum_xx");
    let message = err.to_string();
    assert!(
        message.contains("stats") && message.contains("sum_xx of length 4"),
        "{message}"
    );
    assert_eq!(hmm, before);
}
