//! MAP updates of the emissions: neutral priors give the maximum likelihood update,
//! strong ones pull the estimate to the prior, malformed ones are refused.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sogm_core::hmm::{
    CovarianceType, EmissionPriors, Gmm, Hmm, HmmError, TrainOptions, Transitions,
};

const N: usize = 3;
const M: usize = 2;
const F: usize = 2;

fn model(kind: CovarianceType, seed: u64) -> Hmm {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let edges: Vec<(usize, usize, f64)> = (0..N)
        .flat_map(|i| (0..N).map(move |j| (i, j, 1.0 / N as f64)))
        .collect();
    let t = Transitions::from_edges(N, &edges).expect("transitions");
    let mu: Vec<f64> = (0..N * M * F)
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let eye = [1.0, 0.0, 0.0, 1.0];
    let covars: Vec<f64> = match kind {
        CovarianceType::Spherical => vec![1.0; N * M],
        CovarianceType::Diag => vec![1.0; N * M * F],
        CovarianceType::Full => eye.repeat(N * M),
        CovarianceType::Tied => eye.repeat(N),
    };
    let gmm = Gmm::new(kind, N, M, F, vec![0.5; N * M], mu, covars).expect("gmm");
    Hmm::new(vec![1.0 / N as f64; N], t, gmm).expect("hmm")
}

fn neutral(hmm: &Hmm, w_m: f64) -> EmissionPriors {
    let e = hmm.emissions();
    let weights = if e.covariance_type() == CovarianceType::Tied {
        N
    } else {
        N * M
    };
    EmissionPriors {
        means_prior: vec![0.0; N * M * F],
        means_weight: vec![w_m; N * M],
        covars_prior: vec![0.0; e.covars().len()],
        covars_weight: vec![1.0; weights],
    }
}

fn data() -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    (0..400 * F).map(|_| rng.random_range(-3.0..3.0)).collect()
}

fn step(mut hmm: Hmm, priors: Option<EmissionPriors>) -> Hmm {
    let opts = TrainOptions {
        n_iter: 1,
        min_covar: 1e-9,
        priors,
        ..TrainOptions::default()
    };
    hmm.fit(&[&data()], &opts).expect("fit");
    hmm
}

#[test]
fn neutral_priors_give_the_maximum_likelihood_update() {
    for kind in CovarianceType::ALL {
        let hmm = model(kind, 1);
        let ml = step(hmm.clone(), None);
        let map = step(hmm.clone(), Some(neutral(&hmm, 0.0)));
        for (a, b) in [
            (ml.emissions().means(), map.emissions().means()),
            (ml.emissions().covars(), map.emissions().covars()),
        ] {
            assert!(
                a.iter()
                    .zip(b)
                    .all(|(x, y)| (x - y).abs() <= 1e-10 * (1.0 + x.abs())),
                "{kind:?}: {a:?} vs {b:?}"
            );
        }
    }
}

#[test]
fn a_heavy_mean_prior_holds_the_means_at_the_prior() {
    let hmm = model(CovarianceType::Diag, 2);
    let map = step(hmm.clone(), Some(neutral(&hmm, 1e9)));
    assert!(map.emissions().means().iter().all(|m| m.abs() < 1e-5));
    let ml = step(hmm, None);
    assert!(ml.emissions().means().iter().any(|m| m.abs() > 0.1));
}

/// Breaks one field of a set of priors.
type Spoil = fn(&mut EmissionPriors);

#[test]
fn malformed_priors_are_refused_and_the_model_kept() {
    let hmm = model(CovarianceType::Full, 3);
    let x = data();
    let cases: [(Spoil, &str); 3] = [
        (
            |p| p.covars_prior.pop().map(drop).unwrap_or(()),
            "covars_prior",
        ),
        (|p| p.means_weight[0] = -1.0, "means_weight"),
        (|p| p.means_prior[2] = f64::NAN, "means_prior"),
    ];
    for (spoil, name) in cases {
        let mut priors = neutral(&hmm, 1.0);
        spoil(&mut priors);
        let mut model = hmm.clone();
        let opts = TrainOptions {
            priors: Some(priors),
            ..TrainOptions::default()
        };
        let err = model.fit(&[&x], &opts).expect_err("refused");
        let argument = match err {
            HmmError::LengthMismatch { argument, .. }
            | HmmError::InvalidArgument { argument, .. }
            | HmmError::NonFinite { argument, .. } => argument,
            other => panic!("unexpected {other:?}"),
        };
        assert_eq!(argument, name);
        assert_eq!(model, hmm);
    }
}
