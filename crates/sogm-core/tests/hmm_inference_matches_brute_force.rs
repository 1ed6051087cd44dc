//! Forward–backward, score and Viterbi against enumeration of every state path on small
//! random models with structural zeros.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::hmm::{Gmm, Hmm, HmmError, Transitions};

mod common;

fn random_distribution(rng: &mut ChaCha8Rng, k: usize) -> Vec<f64> {
    let v: Vec<f64> = (0..k).map(|_| rng.random_range(0.05..1.0)).collect();
    let s: f64 = v.iter().sum();
    v.into_iter().map(|x| x / s).collect()
}

fn random_model(rng: &mut ChaCha8Rng, n: usize, m: usize, f: usize) -> Hmm {
    let mut edges = Vec::new();
    for i in 0..n {
        // Each row keeps a random subset of targets (always itself): structural zeros.
        let targets: Vec<usize> = (0..n).filter(|&j| j == i || rng.random_bool(0.5)).collect();
        let p = random_distribution(rng, targets.len());
        edges.extend(targets.into_iter().zip(p).map(|(j, p)| (i, j, p)));
    }
    let t = Transitions::from_edges(n, &edges).expect("transitions");
    let weights: Vec<f64> = (0..n).flat_map(|_| random_distribution(rng, m)).collect();
    let means: Vec<f64> = (0..n * m * f)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let vars: Vec<f64> = (0..n * m * f).map(|_| rng.random_range(0.2..1.5)).collect();
    let e = Gmm::diag(n, m, f, weights, means, vars).expect("emissions");
    let mut start = random_distribution(rng, n);
    start[n - 1] = 0.0; // a structural zero in the start too
    let s: f64 = start.iter().sum();
    start.iter_mut().for_each(|p| *p /= s);
    Hmm::new(start, t, e).expect("model")
}

/// ln P(O, path) for every path, by enumeration.
fn all_paths(hmm: &Hmm, x: &[f64], t_len: usize) -> Vec<(Vec<usize>, f64)> {
    let n = hmm.n_states();
    let logb = hmm.emission_log_likelihoods(x).expect("emissions");
    let a = hmm.transitions().to_dense();
    let mut out = Vec::new();
    for code in 0..n.pow(t_len as u32) {
        let path: Vec<usize> = (0..t_len).map(|t| (code / n.pow(t as u32)) % n).collect();
        let mut lp = hmm.start()[path[0]].ln() + logb[path[0]];
        for t in 1..t_len {
            lp += a[path[t - 1] * n + path[t]].ln() + logb[t * n + path[t]];
        }
        out.push((path, lp));
    }
    out
}

#[test]
fn score_posteriors_and_viterbi_equal_enumeration() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..40 {
        let (n, m, f, t_len) = (4, 2, 2, 5);
        let hmm = random_model(&mut rng, n, m, f);
        let x: Vec<f64> = (0..t_len * f)
            .map(|_| rng.random_range(-3.0..3.0))
            .collect();
        let paths = all_paths(&hmm, &x, t_len);
        let max = paths.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let total = max + paths.iter().map(|p| (p.1 - max).exp()).sum::<f64>().ln();
        let score = hmm.score(&x).expect("score");
        assert!(
            (score - total).abs() <= 1e-10 * total.abs().max(1.0),
            "{score} vs {total}"
        );
        let post = hmm.posteriors(&x).expect("posteriors");
        assert!((post.log_likelihood - total).abs() <= 1e-10 * total.abs().max(1.0));
        for t in 0..t_len {
            let row = &post.gamma[t * n..(t + 1) * n];
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            for (i, g) in row.iter().enumerate() {
                let want: f64 = paths
                    .iter()
                    .filter(|p| p.0[t] == i)
                    .map(|p| (p.1 - total).exp())
                    .sum();
                assert!((g - want).abs() < 1e-10, "gamma[{t},{i}] {g} vs {want}");
            }
        }
        let (lp, path) = hmm.viterbi(&x).expect("viterbi");
        let best = paths
            .iter()
            .max_by(|a, b| a.1.partial_cmp(&b.1).expect("finite or -inf"))
            .expect("paths");
        assert!((lp - best.1).abs() <= 1e-10 * best.1.abs().max(1.0));
        assert_eq!(path, best.0);
    }
}

#[test]
fn a_million_steps_score_finite_on_a_bakis_model() {
    let t = Transitions::bakis(3, 4, 2, 0.2).expect("topology");
    let n = t.n_states();
    let means: Vec<f64> = (0..n).map(|s| (s / 4) as f64 - 1.0).collect();
    let e = Gmm::diag(n, 1, 1, vec![1.0; n], means, vec![0.1; n]).expect("emissions");
    let mut start = vec![0.0; n];
    for c in 0..3 {
        start[c * 4] = 1.0 / 3.0;
    }
    let hmm = Hmm::new(start, t, e).expect("model");
    let x: Vec<f64> = (0..1_000_000)
        .map(|i| (((i / 5000) % 3) as f64) - 1.0)
        .collect();
    let score = hmm.score(&x).expect("score");
    assert!(score.is_finite() && score < 0.0 + 1e9);
    let (lp, path) = hmm.viterbi(&x).expect("viterbi");
    assert!(lp.is_finite() && lp <= score);
    // The decoded class follows the data's blocks.
    assert_eq!(path[2500] / 4, 0);
    assert_eq!(path[7500] / 4, 1);
    assert_eq!(path[12500] / 4, 2);
}

#[test]
fn bad_models_and_sequences_are_refused() {
    assert!(matches!(
        Transitions::from_edges(2, &[(0, 0, 0.5), (1, 1, 1.0)]),
        Err(HmmError::NotStochastic { row: 0, .. })
    ));
    assert!(Transitions::from_edges(2, &[(0, 2, 1.0), (1, 1, 1.0)]).is_err());
    assert!(Transitions::from_edges(1, &[(0, 0, 0.5), (0, 0, 0.5)]).is_err());
    assert!(Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![0.0]).is_err());
    assert!(Gmm::diag(1, 2, 1, vec![0.5, 0.6], vec![0.0, 0.0], vec![1.0, 1.0]).is_err());
    let t = Transitions::from_edges(1, &[(0, 0, 1.0)]).expect("transitions");
    let e = Gmm::diag(1, 1, 1, vec![1.0], vec![0.0], vec![1.0]).expect("emissions");
    assert!(Hmm::new(vec![0.5], t.clone(), e.clone()).is_err());
    let hmm = Hmm::new(vec![1.0], t, e).expect("model");
    assert!(matches!(hmm.score(&[]), Err(HmmError::EmptySequence)));
    assert!(matches!(
        hmm.score(&[0.0, f64::NAN]),
        Err(HmmError::NonFinite { index: 1, .. })
    ));
}

/// `(n, T, ln b (T, n), ln A (n, n) dense)` of a model and a sequence.
fn dense_log_model(hmm: &Hmm, x: &[f64]) -> (usize, usize, Vec<f64>, Vec<f64>) {
    let n = hmm.n_states();
    let t_len = x.len() / hmm.emissions().n_features();
    let logb = hmm.emission_log_likelihoods(x).expect("emissions");
    let loga = hmm
        .transitions()
        .to_dense()
        .iter()
        .map(|p| p.ln())
        .collect();
    (n, t_len, logb, loga)
}

/// Log-space Viterbi over the dense transition matrix, `O(T n^2)`: the textbook recursion.
fn dense_viterbi(hmm: &Hmm, x: &[f64]) -> (f64, Vec<usize>) {
    let (n, t_len, logb, loga) = dense_log_model(hmm, x);
    let mut delta: Vec<f64> = (0..n).map(|i| hmm.start()[i].ln() + logb[i]).collect();
    let mut back = vec![0usize; t_len * n];
    for t in 1..t_len {
        let mut next = vec![f64::NEG_INFINITY; n];
        for j in 0..n {
            for i in 0..n {
                let v = delta[i] + loga[i * n + j];
                if v > next[j] {
                    next[j] = v;
                    back[t * n + j] = i;
                }
            }
            next[j] += logb[t * n + j];
        }
        delta = next;
    }
    let mut state = (0..n).fold(0, |b, i| if delta[i] > delta[b] { i } else { b });
    let best = delta[state];
    let mut path = vec![0; t_len];
    for t in (0..t_len).rev() {
        path[t] = state;
        state = back[t * n + state];
    }
    (best, path)
}

#[test]
fn viterbi_equals_the_dense_recursion_for_long_predecessor_lists() {
    // 7 states keep lists longer than the padded form's; 300 states with about 290
    // predecessors each need back pointers wider than a byte. The last 30 states explain
    // the data best, so that the best path runs through the far ends of the lists.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (n, t_len) in [(7, 60), (300, 12)] {
        let mut edges = Vec::new();
        for i in 0..n {
            let targets: Vec<usize> = (0..n)
                .filter(|&j| j == i || rng.random_bool(0.97))
                .collect();
            let p = random_distribution(&mut rng, targets.len());
            edges.extend(targets.into_iter().zip(p).map(|(j, p)| (i, j, p)));
        }
        let t = Transitions::from_edges(n, &edges).expect("transitions");
        let means: Vec<f64> = (0..n * 2)
            .map(|i| {
                let spread = if i / 2 + 30 >= n { 1.0 } else { 4.0 };
                spread * rng.random_range(-1.0..1.0)
            })
            .collect();
        let e = Gmm::diag(n, 1, 2, vec![1.0; n], means, vec![0.5; n * 2]).expect("emissions");
        let hmm = Hmm::new(random_distribution(&mut rng, n), t, e).expect("model");
        let x: Vec<f64> = (0..t_len * 2)
            .map(|_| rng.random_range(-3.0..3.0))
            .collect();
        let (lp, path) = hmm.viterbi(&x).expect("viterbi");
        let (want_lp, want_path) = dense_viterbi(&hmm, &x);
        assert!(
            (lp - want_lp).abs() <= 1e-10 * want_lp.abs(),
            "n={n}: {lp} vs {want_lp}"
        );
        assert_eq!(path, want_path, "n={n}");
    }
}

/// State posteriors and the log-likelihood by the forward-backward recursions in log
/// space over the dense matrix: no scaling, so nothing can overflow or underflow.
fn log_space_posteriors(hmm: &Hmm, x: &[f64]) -> (Vec<f64>, f64) {
    let (n, t_len, logb, loga) = dense_log_model(hmm, x);
    let lse = |v: &[f64]| {
        let m = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        if m == f64::NEG_INFINITY {
            m
        } else {
            m + v.iter().map(|a| (a - m).exp()).sum::<f64>().ln()
        }
    };
    let mut la = vec![f64::NEG_INFINITY; t_len * n];
    let mut lb = vec![0.0; t_len * n];
    for i in 0..n {
        la[i] = hmm.start()[i].ln() + logb[i];
    }
    for t in 1..t_len {
        for j in 0..n {
            let terms: Vec<f64> = (0..n)
                .map(|i| la[(t - 1) * n + i] + loga[i * n + j])
                .collect();
            la[t * n + j] = lse(&terms) + logb[t * n + j];
        }
    }
    for t in (0..t_len - 1).rev() {
        for i in 0..n {
            let terms: Vec<f64> = (0..n)
                .map(|j| loga[i * n + j] + logb[(t + 1) * n + j] + lb[(t + 1) * n + j])
                .collect();
            lb[t * n + i] = lse(&terms);
        }
    }
    let total = lse(&la[(t_len - 1) * n..]);
    let gamma = la
        .iter()
        .zip(&lb)
        .map(|(a, b)| (a + b - total).exp())
        .collect();
    (gamma, total)
}

#[test]
fn posteriors_stay_exact_when_a_nearly_impossible_state_explains_the_data() {
    // Two chains of 30. The first k steps fit the early states of chain 0 (mean 1; its
    // later states have mean 6, so the filter stays early and cannot leave the chain)
    // and cost chain 1 (mean -1) about e^-19 a step; the next 45 steps fit chain 1
    // only. For k = 37 chain 1's forward mass is subnormal (below 2e-308) when the
    // data turns, while the smoothed posterior is almost all there: Rabiner's scaled
    // backward variables of chain 1 overflow, and the forward variables have lost their
    // precision. From k = 38 chain 1's forward mass is below the smallest double: the
    // scaled forward pass keeps it as 0 (it gave a score hundreds of nats too low and the
    // posteriors of chain 0), and its bound on the dropped mass sends the sequence to
    // the log-space pass. Posteriors and score must equal the log-space recursion's.
    let t = Transitions::bakis(2, 30, 2, 0.1).expect("topology");
    let n = t.n_states();
    let e = common::ruled_out_emissions();
    let mut start = vec![0.0; n];
    start[0] = 0.5;
    start[30] = 0.5;
    let hmm = Hmm::new(start, t, e).expect("model");
    for k in (30..45).chain([60, 100]) {
        let x: Vec<f64> = (0..k + 45)
            .map(|i| if i < k { 1.0 } else { -1.0 })
            .collect();
        let post = hmm.posteriors(&x).expect("posteriors");
        let (want, log_likelihood) = log_space_posteriors(&hmm, &x);
        assert!(
            (post.log_likelihood - log_likelihood).abs() < 1e-9 * log_likelihood.abs(),
            "k={k}: {} vs {log_likelihood}",
            post.log_likelihood
        );
        for (i, (g, w)) in post.gamma.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() < 1e-9,
                "k={k} gamma[{}, {}]: {g} vs {w}",
                i / n,
                i % n
            );
        }
        assert!((post.log_likelihood - hmm.score(&x).expect("score")).abs() < 1e-9);
        // The E-step reads the same posteriors: finite statistics whose state
        // occupancies sum to the sequence length.
        let stats = hmm.sequence_stats(&x).expect("statistics");
        assert!((stats.post.iter().sum::<f64>() - (k + 45) as f64).abs() < 1e-9);
        assert!(
            stats
                .trans
                .iter()
                .chain(&stats.sum_x)
                .all(|v| v.is_finite())
        );
    }
}

#[test]
fn viterbi_on_bakis_chains_equals_the_dense_recursion_ties_included() {
    // Bakis chains put most edges on three diagonals (self, next, skip), the chain-to-chain
    // edges off them. Random emissions, and emissions equal within each class (a tied
    // model: many exactly equal candidates, where the lowest predecessor must win).
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (classes, per_class, jump) in [(3, 30, 2), (2, 5, 1), (4, 7, 3), (3, 1, 2)] {
        let t = Transitions::bakis(classes, per_class, jump, 0.2).expect("topology");
        let n = t.n_states();
        for tied in [false, true] {
            let means: Vec<f64> = (0..n * 2)
                .map(|i| {
                    if tied {
                        ((i / 2) / per_class) as f64 - 1.0 + 0.3 * (i % 2) as f64
                    } else {
                        rng.random_range(-2.0..2.0)
                    }
                })
                .collect();
            let e = Gmm::diag(n, 1, 2, vec![1.0; n], means, vec![0.6; n * 2]).expect("gmm");
            let mut start = vec![0.0; n];
            for c in 0..classes {
                start[c * per_class] = 1.0 / classes as f64;
            }
            let hmm = Hmm::new(start, t.clone(), e).expect("model");
            // Constant data on the tied model: equal paths everywhere.
            let x: Vec<f64> = (0..2 * 120)
                .map(|_| {
                    if tied {
                        0.25
                    } else {
                        rng.random_range(-2.5..2.5)
                    }
                })
                .collect();
            let (lp, path) = hmm.viterbi(&x).expect("viterbi");
            let (want_lp, want_path) = dense_viterbi(&hmm, &x);
            assert_eq!(
                lp.to_bits(),
                want_lp.to_bits(),
                "{classes}x{per_class} tied={tied}"
            );
            assert_eq!(path, want_path, "{classes}x{per_class} tied={tied}");
        }
    }
}

#[test]
fn a_subnormal_start_probability_scores_as_enumeration_does() {
    // Found by the `hmm_covariances` fuzz target: a start probability of 5.4e-323 (11
    // units of the last place) times a scaled emission of 1.21 rounds 1.8 % off, and the
    // scaled forward pass, whose bound only covers states that underflow, scored the
    // sequence 0.025 below its single possible path. A subnormal normaliser now sends the
    // sequence to log space.
    let t = Transitions::from_edges(
        2,
        &[
            (0, 0, 1.52e-47),
            (0, 1, 1.0 - 1.52e-47),
            (1, 0, 0.5),
            (1, 1, 0.5),
        ],
    )
    .expect("transitions");
    let e = Gmm::new(
        sogm_core::hmm::CovarianceType::Spherical,
        2,
        2,
        2,
        vec![0.4, 0.6, 0.5, 0.5],
        vec![0.0, 0.1, 0.0, 0.8, 0.9, 0.0, 0.0, 1.0],
        vec![2.0, 0.5, 3.5e-46, 1.5e-47],
    )
    .expect("emissions");
    let x = [0.5; 10];
    for start in [5.4e-323, 1e-310, 2.3e-308, 1e-300, 0.3] {
        let hmm = Hmm::new(vec![start, 1.0 - start], t.clone(), e.clone()).expect("model");
        let paths = all_paths(&hmm, &x, 5);
        let top = paths.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let total = top + paths.iter().map(|p| (p.1 - top).exp()).sum::<f64>().ln();
        let score = hmm.score(&x).expect("a possible sequence");
        assert!(
            (score - total).abs() < 1e-9 * total.abs(),
            "start {start:e}: {score} vs {total}"
        );
        let (best, _) = hmm.viterbi(&x).expect("a possible sequence");
        assert!(
            best <= score + 1e-9 * score.abs(),
            "start {start:e}: {best} > {score}"
        );
        let posteriors = hmm.posteriors(&x).expect("a possible sequence");
        assert!((posteriors.log_likelihood - total).abs() < 1e-9 * total.abs());
    }
}
