//! States that share a mixture (tied emissions) get each distinct mixture's value once
//! per step, copied: the values must have the bits of the same mixtures evaluated one by
//! one, for any number of components and both diagonal structures; and the forward pass,
//! which copies each distinct mixture's component densities, must score and give the
//! posteriors of the mixtures evaluated alone.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::hmm::{CovarianceType, Gmm};

/// `distinct` random mixtures, and `n` states where state `s` has mixture `tie[s]`.
fn mixtures(
    rng: &mut ChaCha8Rng,
    kind: CovarianceType,
    distinct: usize,
    m: usize,
    f: usize,
    tie: &[usize],
) -> (Gmm, Gmm) {
    let cov_per_mix = if kind == CovarianceType::Spherical {
        1
    } else {
        f
    };
    let w: Vec<Vec<f64>> = (0..distinct)
        .map(|_| {
            let v: Vec<f64> = (0..m).map(|_| rng.random_range(0.1..1.0)).collect();
            let s: f64 = v.iter().sum();
            v.into_iter().map(|x| x / s).collect()
        })
        .collect();
    let mu: Vec<Vec<f64>> = (0..distinct)
        .map(|_| (0..m * f).map(|_| rng.random_range(-2.0..2.0)).collect())
        .collect();
    let var: Vec<Vec<f64>> = (0..distinct)
        .map(|_| {
            (0..m * cov_per_mix)
                .map(|_| rng.random_range(0.2..1.5))
                .collect()
        })
        .collect();
    let build = |states: &[usize]| {
        Gmm::new(
            kind,
            states.len(),
            m,
            f,
            states.iter().flat_map(|&i| w[i].clone()).collect(),
            states.iter().flat_map(|&i| mu[i].clone()).collect(),
            states.iter().flat_map(|&i| var[i].clone()).collect(),
        )
        .expect("mixtures")
    };
    (build(&(0..distinct).collect::<Vec<_>>()), build(tie))
}

#[test]
fn tied_states_get_the_bits_of_their_mixture_evaluated_alone() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let f = 3;
    for kind in [CovarianceType::Diag, CovarianceType::Spherical] {
        for m in 1..=3 {
            // Three classes of ten tied states; a quarter of the states distinct (the
            // threshold: at most half); and ties in no order.
            let ties: Vec<(usize, Vec<usize>)> = vec![
                (3, (0..30).map(|s| s / 10).collect()),
                (5, (0..10).map(|s| s % 5).collect()),
                (4, vec![2, 0, 3, 3, 1, 0, 2, 1, 1]),
            ];
            for (distinct, tie) in ties {
                let (alone, tied) = mixtures(&mut rng, kind, distinct, m, f, &tie);
                let n = tie.len();
                let steps = 70;
                let x: Vec<f64> = (0..steps * f)
                    .map(|_| rng.random_range(-4.0..4.0))
                    .collect();
                let mut out = vec![0.0; steps * n];
                let mut comps = vec![0.0; steps * n * m];
                tied.block_log_likelihoods_with(&x, &mut out, &mut comps);
                let mut one = vec![0.0; distinct];
                for t in 0..steps {
                    alone.log_likelihoods(&x[t * f..(t + 1) * f], &mut one);
                    for (s, &i) in tie.iter().enumerate() {
                        assert_eq!(
                            out[t * n + s].to_bits(),
                            one[i].to_bits(),
                            "{kind:?}, M = {m}, step {t}, state {s}"
                        );
                    }
                }
            }
        }
    }
}

/// `ln sum exp` of `v` (`-inf` when all are).
fn log_sum_exp(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = v.clone().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        m
    } else {
        m + v.map(|a| (a - m).exp()).sum::<f64>().ln()
    }
}

#[test]
fn the_forward_pass_with_tied_states_scores_as_their_mixtures_evaluated_alone() {
    use sogm_core::hmm::{Hmm, Transitions};
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let f = 3;
    for kind in [CovarianceType::Diag, CovarianceType::Spherical] {
        for m in 1..=3 {
            // Three chains of ten states sharing one mixture each; each state moves to
            // itself, the next and a random other state, so the prediction step mixes.
            let n = 30;
            let tie: Vec<usize> = (0..n).map(|s| s / 10).collect();
            let (alone, tied) = mixtures(&mut rng, kind, 3, m, f, &tie);
            let mut edges = Vec::new();
            for i in 0..n {
                // Neither itself nor the next state.
                let other = (i + 2 + rng.random_range(0..n - 2)) % n;
                let targets = [i, (i + 1) % n, other];
                let w: Vec<f64> = (0..3).map(|_| rng.random_range(0.1..1.0)).collect();
                let total: f64 = w.iter().sum();
                for (j, wj) in targets.iter().zip(&w) {
                    edges.push((i, *j, wj / total));
                }
            }
            let transitions = Transitions::from_edges(n, &edges).expect("transitions");
            let start: Vec<f64> = (0..n)
                .map(|s| if s % 10 == 0 { 1.0 / 3.0 } else { 0.0 })
                .collect();
            let hmm = Hmm::new(start.clone(), transitions.clone(), tied).expect("model");
            let steps = 60;
            let x: Vec<f64> = (0..steps * f)
                .map(|_| rng.random_range(-3.0..3.0))
                .collect();
            // The reference: the forward-backward recursions in log space, with each
            // state's emission from its mixture evaluated alone.
            let mut logb = vec![0.0; steps * n];
            let mut one = vec![0.0; 3];
            for t in 0..steps {
                alone.log_likelihoods(&x[t * f..(t + 1) * f], &mut one);
                for s in 0..n {
                    logb[t * n + s] = one[tie[s]];
                }
            }
            let dense = transitions.to_dense();
            let la_of =
                |la: &[f64], j: usize| log_sum_exp((0..n).map(|i| la[i] + dense[i * n + j].ln()));
            let mut la = vec![f64::NEG_INFINITY; steps * n];
            for s in 0..n {
                la[s] = start[s].ln() + logb[s];
            }
            for t in 1..steps {
                let prev = la[(t - 1) * n..t * n].to_vec();
                for j in 0..n {
                    la[t * n + j] = la_of(&prev, j) + logb[t * n + j];
                }
            }
            let mut lb = vec![0.0; steps * n];
            for t in (0..steps - 1).rev() {
                for i in 0..n {
                    lb[t * n + i] = log_sum_exp((0..n).map(|j| {
                        dense[i * n + j].ln() + logb[(t + 1) * n + j] + lb[(t + 1) * n + j]
                    }));
                }
            }
            let total = log_sum_exp(la[(steps - 1) * n..].iter().copied());
            let what = format!("{kind:?}, M = {m}");
            let score = hmm.score(&x).expect("score");
            assert!(
                (score - total).abs() <= 1e-10 * total.abs(),
                "{what}: {score} vs {total}"
            );
            let post = hmm.posteriors(&x).expect("posteriors");
            for (i, g) in post.gamma.iter().enumerate() {
                let want = (la[i] + lb[i] - total).exp();
                assert!((g - want).abs() <= 1e-10, "{what}, cell {i}: {g} vs {want}");
            }
        }
    }
}
