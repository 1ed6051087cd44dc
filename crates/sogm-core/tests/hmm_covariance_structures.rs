//! Spherical and tied covariances: evaluated exactly as the diagonal and full mixtures
//! they stand for, trained under their constraint, saved and loaded, and refused when
//! malformed.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::hmm::{
    ClassModel, CovarianceType, Gmm, Hmm, HmmError, InputTransform, TrainOptions, Transitions,
};

const N: usize = 3;
const M: usize = 2;
const F: usize = 3;

fn dist(rng: &mut ChaCha8Rng, k: usize) -> Vec<f64> {
    let v: Vec<f64> = (0..k).map(|_| rng.random_range(0.1..1.0)).collect();
    let s: f64 = v.iter().sum();
    v.into_iter().map(|x| x / s).collect()
}

/// A random dense transition matrix over `N` states.
fn dense_transitions(rng: &mut ChaCha8Rng) -> Transitions {
    let mut edges = Vec::new();
    for i in 0..N {
        let p = dist(rng, N);
        edges.extend((0..N).zip(p).map(|(j, p)| (i, j, p)));
    }
    Transitions::from_edges(N, &edges).expect("transitions")
}

/// Start, transitions, weights and means of a random model (the same for every
/// structure built from the same seed).
fn parts(seed: u64) -> (Vec<f64>, Transitions, Vec<f64>, Vec<f64>, ChaCha8Rng) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = dense_transitions(&mut rng);
    let w: Vec<f64> = (0..N).flat_map(|_| dist(&mut rng, M)).collect();
    let mu: Vec<f64> = (0..N * M * F)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    (dist(&mut rng, N), t, w, mu, rng)
}

/// A random symmetric positive definite `F x F` matrix.
fn spd(rng: &mut ChaCha8Rng) -> Vec<f64> {
    let a: Vec<f64> = (0..F * F).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut c = vec![0.0; F * F];
    for i in 0..F {
        for j in 0..F {
            c[i * F + j] = (0..F).map(|k| a[i * F + k] * a[j * F + k]).sum::<f64>() / F as f64;
        }
        c[i * F + i] += 0.4;
    }
    c
}

fn hmm(start: &[f64], t: &Transitions, gmm: Gmm) -> Hmm {
    Hmm::new(start.to_vec(), t.clone(), gmm).expect("hmm")
}

fn observations(seed: u64, len: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..len * F).map(|_| rng.random_range(-3.0..3.0)).collect()
}

/// A spherical model and the diagonal model with its variances repeated per feature.
fn spherical_and_diag(seed: u64) -> (Hmm, Hmm) {
    let (start, t, w, mu, mut rng) = parts(seed);
    let var: Vec<f64> = (0..N * M).map(|_| rng.random_range(0.3..1.5)).collect();
    let repeated: Vec<f64> = var.iter().flat_map(|&v| [v; F]).collect();
    let kind = CovarianceType::Spherical;
    let sph = Gmm::new(kind, N, M, F, w.clone(), mu.clone(), var).expect("spherical");
    let diag = Gmm::diag(N, M, F, w, mu, repeated).expect("diag");
    (hmm(&start, &t, sph), hmm(&start, &t, diag))
}

/// A tied model and the full model with each state's matrix repeated per component.
fn tied_and_full(seed: u64) -> (Hmm, Hmm) {
    let (start, t, w, mu, mut rng) = parts(seed);
    let tied: Vec<f64> = (0..N).flat_map(|_| spd(&mut rng)).collect();
    let repeated: Vec<f64> = tied.chunks(F * F).flat_map(|c| c.repeat(M)).collect();
    let kind = CovarianceType::Tied;
    let tied = Gmm::new(kind, N, M, F, w.clone(), mu.clone(), tied).expect("tied");
    let full = Gmm::full(N, M, F, w, mu, repeated).expect("full");
    (hmm(&start, &t, tied), hmm(&start, &t, full))
}

#[test]
fn spherical_and_tied_mixtures_give_the_bits_of_their_expanded_forms() {
    for seed in 0..5 {
        let x = observations(100 + seed, 40);
        for (a, b) in [spherical_and_diag(seed), tied_and_full(seed)] {
            assert_eq!(
                a.emission_log_likelihoods(&x).expect("a"),
                b.emission_log_likelihoods(&x).expect("b")
            );
            assert_eq!(a.score(&x).expect("a"), b.score(&x).expect("b"));
            assert_eq!(a.viterbi(&x).expect("a"), b.viterbi(&x).expect("b"));
            assert_eq!(
                a.emissions().component_covars(),
                b.emissions().covars(),
                "{:?}",
                a.emissions().covariance_type()
            );
        }
    }
}

fn one_step(model: &mut Hmm, x: &[f64]) {
    let opts = TrainOptions {
        n_iter: 1,
        min_covar: 1e-9,
        ..TrainOptions::default()
    };
    model.fit(&[x], &opts).expect("fit");
}

#[test]
fn a_spherical_variance_is_the_mean_of_the_diagonal_update() {
    for seed in 0..4 {
        let x = observations(200 + seed, 300);
        let (mut sph, mut diag) = spherical_and_diag(seed);
        one_step(&mut sph, &x);
        one_step(&mut diag, &x);
        // The same E-step (the models are the same), so the same means and weights.
        assert_eq!(sph.emissions().means(), diag.emissions().means());
        assert_eq!(sph.emissions().weights(), diag.emissions().weights());
        let got = sph.emissions().covars();
        assert_eq!(got.len(), N * M);
        for (c, v) in diag.emissions().covars().chunks(F).enumerate() {
            let want = v.iter().sum::<f64>() / F as f64;
            assert!(
                (got[c] - want).abs() <= 1e-12 * want,
                "{} vs {want}",
                got[c]
            );
        }
    }
}

#[test]
fn a_tied_matrix_pools_the_components_scatter_matrices() {
    for seed in 0..4 {
        let x = observations(300 + seed, 300);
        let (mut tied, mut full) = tied_and_full(seed);
        one_step(&mut tied, &x);
        one_step(&mut full, &x);
        assert_eq!(tied.emissions().means(), full.emissions().means());
        let w = full.emissions().weights();
        let got = tied.emissions().covars();
        assert_eq!(got.len(), N * F * F);
        // Weights (Dirichlet prior 1) are the components' shares R_ik / R_i, so the pooled
        // matrix sum_k R_ik C_ik / R_i is the weight-averaged full update.
        let full_c = full.emissions().covars();
        for s in 0..N {
            for e in 0..F * F {
                let want: f64 = (0..M)
                    .map(|k| w[s * M + k] * full_c[(s * M + k) * F * F + e])
                    .sum();
                let have = got[s * F * F + e];
                assert!(
                    (have - want).abs() <= 1e-10,
                    "state {s} entry {e}: {have} vs {want}"
                );
            }
        }
        // Every component of a state evaluates the state's matrix.
        let cc = tied.emissions().component_covars();
        for s in 0..N {
            for k in 0..M {
                let c = &cc[(s * M + k) * F * F..(s * M + k + 1) * F * F];
                assert_eq!(c, &got[s * F * F..(s + 1) * F * F]);
            }
        }
    }
}

#[test]
fn training_keeps_the_likelihood_rising_under_every_structure() {
    let x = observations(7, 400);
    let (sph, _) = spherical_and_diag(1);
    let (tied, _) = tied_and_full(1);
    for mut model in [sph, tied] {
        let opts = TrainOptions {
            n_iter: 15,
            tol: f64::NEG_INFINITY,
            ..TrainOptions::default()
        };
        let report = model.fit(&[&x], &opts).expect("fit");
        assert_eq!(report.history.len(), 15);
        assert!(
            report
                .history
                .windows(2)
                .all(|w| w[1] >= w[0] - 1e-9 * w[0].abs()),
            "{:?}",
            report.history
        );
    }
}

#[test]
fn spherical_and_tied_models_survive_a_file_round_trip_and_sample() {
    for (model, _) in [spherical_and_diag(2), tied_and_full(2)] {
        let kind = model.emissions().covariance_type();
        let classes = vec!["a".to_string(), "b".to_string()];
        let cm = ClassModel::new(model, classes, vec![0, 1, 1], InputTransform::Identity)
            .expect("class model");
        let text = cm.to_json(None);
        assert!(text.contains(&format!("\"{}\"", kind.as_str())));
        let (back, _) = ClassModel::from_json(&text).expect("load");
        assert_eq!(back.hmm().emissions(), cm.hmm().emissions());
        let (xs, states) = back.hmm().sample(50, 3).expect("sample");
        assert_eq!((xs.len(), states.len()), (50 * F, 50));
    }
}

#[test]
fn malformed_spherical_and_tied_covariances_are_refused() {
    let (_, _, w, mu, _) = parts(0);
    let sph = |c: Vec<f64>| Gmm::new(CovarianceType::Spherical, N, M, F, w.clone(), mu.clone(), c);
    assert!(matches!(
        sph(vec![1.0; N * M * F]),
        Err(HmmError::LengthMismatch { argument: "covars", expected, .. }) if expected == N * M
    ));
    let mut bad = vec![1.0; N * M];
    bad[3] = 0.0;
    assert!(matches!(
        sph(bad),
        Err(HmmError::InvalidArgument {
            argument: "covars",
            ..
        })
    ));
    let tied = |c: Vec<f64>| Gmm::new(CovarianceType::Tied, N, M, F, w.clone(), mu.clone(), c);
    assert!(matches!(
        tied(vec![1.0; N * M * F * F]),
        Err(HmmError::LengthMismatch { argument: "covars", expected, .. }) if expected == N * F * F
    ));
    let mut eye: Vec<f64> = (0..N)
        .flat_map(|_| (0..F * F).map(|e| if e % (F + 1) == 0 { 1.0 } else { 0.0 }))
        .collect();
    eye[F * F + 1] = 2.0; // state 1 is not symmetric
    match tied(eye) {
        Err(HmmError::InvalidArgument { argument, got, .. }) => {
            assert_eq!(argument, "covars");
            assert!(got.contains("state 1"), "{got}");
        }
        other => panic!("expected an error, got {other:?}"),
    }
    assert!(CovarianceType::parse("banana").is_err());
    for kind in CovarianceType::ALL {
        assert_eq!(CovarianceType::parse(kind.as_str()).expect("parse"), kind);
    }
}

/// A full model with one Gaussian per state, every state's covariance the same matrix.
fn gaussian_full(seed: u64) -> Hmm {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = dense_transitions(&mut rng);
    let mu: Vec<f64> = (0..N * F).map(|_| rng.random_range(-2.0..2.0)).collect();
    let c = spd(&mut rng).repeat(N);
    let gmm = Gmm::full(N, 1, F, vec![1.0; N], mu, c).expect("full");
    hmm(&dist(&mut rng, N), &t, gmm)
}

#[test]
fn a_shared_covariance_pools_every_states_scatter_matrix() {
    for seed in 0..3 {
        let x = observations(500 + seed, 300);
        let model = gaussian_full(seed);
        let stats = model.expectation(&[&x]).expect("stats");
        let (mut shared, mut own) = (model.clone(), model);
        let opts = TrainOptions {
            n_iter: 1,
            min_covar: 1e-9,
            ..TrainOptions::default()
        };
        own.fit(&[&x], &opts).expect("fit");
        let shared_opts = TrainOptions {
            shared_covariance: true,
            ..opts
        };
        shared.fit(&[&x], &shared_opts).expect("fit");
        assert_eq!(shared.emissions().means(), own.emissions().means());
        let (c, r) = (own.emissions().covars(), &stats.post);
        let total: f64 = r.iter().sum();
        let got = shared.emissions().covars();
        for s in 0..N {
            for e in 0..F * F {
                let want: f64 = (0..N).map(|i| r[i] * c[i * F * F + e]).sum::<f64>() / total;
                let have = got[s * F * F + e];
                assert!((have - want).abs() <= 1e-10, "{have} vs {want}");
            }
        }
    }
}

#[test]
fn a_shared_covariance_is_refused_where_it_has_no_meaning() {
    let x = observations(1, 50);
    let shared = TrainOptions {
        shared_covariance: true,
        ..TrainOptions::default()
    };
    let refused = |mut model: Hmm, opts: &TrainOptions, what: &str| {
        let before = model.clone();
        match model.fit(&[&x], opts) {
            Err(HmmError::InvalidArgument { argument, got, .. }) => {
                assert_eq!(argument, "shared_covariance");
                assert!(got.contains(what), "{got}");
            }
            other => panic!("expected an error, got {other:?}"),
        }
        assert_eq!(model, before);
    };
    refused(spherical_and_diag(0).1, &shared, "diag covariances");
    refused(tied_and_full(0).1, &shared, "differ between states");
    let tied_groups = TrainOptions {
        tie: Some(vec![0; N]),
        ..shared.clone()
    };
    refused(gaussian_full(0), &tied_groups, "tie groups");
}
