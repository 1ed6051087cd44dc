//! States that share a mixture (tied emissions) get each distinct mixture's value once
//! per step, copied: the values must have the bits of the same mixtures evaluated one by
//! one, for any number of components and both diagonal structures.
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
