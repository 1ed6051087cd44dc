//! Posteriors are probabilities whatever the model: under variances near the smallest
//! normal double and means near 1e130 (an input the `hmm_decode` fuzz target found), the
//! log-likelihoods reach -6e228, where a logarithm cannot hold the ln 2 between two equal
//! terms; every step's state and class posteriors must still sum to one.
use sogm_core::hmm::{ClassModel, Decoding, Gmm, InputTransform, OnlineDecoder};

fn extreme_model() -> ClassModel {
    let means = vec![
        -1.7272337110248784e-77,
        1.417050698020275e-105,
        2.2025178296796244e-106,
        1.4260258159703532e-105,
        -2.240969505718823e130,
        0.0,
        2.1800754380841732e-106,
        1.4260258159703532e-105,
    ];
    let vars = vec![
        1.4260258159703532e-105,
        1.4260258159703532e-105,
        4.3459837203108545e-307,
        1.867847166532762e283,
        2.5194700025415146e94,
        1.4260041935180407e-105,
        1.4260258159703532e-105,
        2.6739521274420975e-58,
    ];
    let emissions = Gmm::diag(4, 1, 2, vec![1.0; 4], means, vars).expect("valid, if absurd");
    let classes = vec!["ground".to_string(), "object".to_string()];
    ClassModel::bakis(classes, 2, 1, 4.9e-138, emissions, InputTransform::Identity)
        .expect("valid, if absurd")
}

const X: [f64; 12] = [
    -5.3437482486948965e-279,
    4.2337956762717815e-48,
    1.43067616964497e-105,
    4.537709085634e-310,
    3.1407417495972644e-115,
    1.4348328006011976e-105,
    1.4260258156404208e-105,
    -9.255963134884245e61,
    -9.255963134931783e61,
    -9.255963134931783e61,
    -9.255963134931783e61,
    -9.255963134931783e61,
];

fn assert_distributions(p: &[f64], width: usize) {
    for (t, step) in p.chunks(width).enumerate() {
        assert!(
            step.iter().all(|p| (0.0..=1.0).contains(p)),
            "step {t}: {step:?}"
        );
        let sum: f64 = step.iter().sum();
        assert!(
            (sum - 1.0).abs() < 1e-12,
            "step {t} sums to {sum}: {step:?}"
        );
    }
}

#[test]
fn state_and_class_posteriors_sum_to_one_at_every_step() {
    let model = extreme_model();
    let (log_likelihood, classes) = model.class_posteriors(&X).expect("a possible sequence");
    assert!(
        log_likelihood < -1e228,
        "the regime under test: {log_likelihood}"
    );
    assert_distributions(&classes, 2);
    let states = model.hmm().posteriors(&X).expect("a possible sequence");
    assert_distributions(&states.gamma, 4);
}

#[test]
fn posterior_decoding_agrees_with_the_class_posteriors() {
    let model = extreme_model();
    let (_, p) = model.class_posteriors(&X).expect("a possible sequence");
    let decoded = model.decode_classes(&X, Decoding::Map).expect("decodes");
    for (t, &c) in decoded.iter().enumerate() {
        assert!(p[2 * t + c] >= p[2 * t + 1 - c], "step {t}");
    }
}

#[test]
fn the_streaming_decoder_filters_to_distributions_too() {
    let mut online = OnlineDecoder::new(extreme_model(), 2);
    for step in X.chunks(2) {
        online.push(step).expect("a possible step");
        assert_distributions(&online.filtered(), 2);
    }
}

#[test]
fn the_streaming_filter_stays_normalised_when_its_log_likelihood_is_huge() {
    // The second input the fuzz target found: variances of 1e-105 against observations of
    // 0.5 make ln alpha about -1e104 at the second step, where `ln alpha - ln c` rounded
    // the filtered posterior to [1, 2].
    let v = 1.4260258159703532e-105;
    let means = vec![7.716e-320, v, v, v, v, 2.08e-322, 0.0, v];
    let vars = vec![v, v, 2.202517391123275e-106, v, v, v, v, v];
    let emissions = Gmm::diag(4, 1, 2, vec![1.0; 4], means, vars).expect("valid, if absurd");
    let classes = vec!["ground".to_string(), "object".to_string()];
    let model = ClassModel::bakis(classes, 2, 1, 2.9e-300, emissions, InputTransform::Identity)
        .expect("valid, if absurd");
    let x = [
        0.0,
        0.0,
        2.0473943764e-314,
        0.5,
        0.5,
        0.5,
        0.5,
        0.5,
        0.5,
        0.5,
    ];
    let mut online = OnlineDecoder::new(model.clone(), 2);
    for step in x.chunks(2) {
        online.push(step).expect("a possible step");
        assert_distributions(&online.filtered(), 2);
    }
    assert!(online.log_likelihood() < -1e104, "the regime under test");
    let (log_likelihood, offline) = model.class_posteriors(&x).expect("a possible sequence");
    assert_distributions(&offline, 2);
    // Which of the tied states wins is below the rounding of a number of 1e104 (its last
    // bit is worth 1e88), so the filtered and the smoothed posteriors need not agree here;
    // the log-likelihoods agree to the precision they have.
    assert!(((online.log_likelihood() - log_likelihood) / log_likelihood).abs() < 1e-12);
}

#[test]
fn gaussians_that_doubles_cannot_evaluate_are_refused_at_construction() {
    // The third input the fuzz target found: a subnormal variance, whose reciprocal
    // overflows, made an emission log-likelihood NaN (the streaming filter then gave NaN).
    let refused = |mean: f64, var: f64| {
        let e = Gmm::diag(1, 1, 1, vec![1.0], vec![mean], vec![var]);
        match e {
            Err(sogm_core::hmm::HmmError::InvalidArgument { argument, got, .. }) => {
                assert_eq!(argument, "covars");
                assert!(got.contains("state 0, mix 0, feature 0"), "{got}");
                true
            }
            Err(other) => panic!("expected InvalidArgument, got {other:?}"),
            Ok(_) => false,
        }
    };
    assert!(refused(0.0, 8.94733284096e-313)); // 1 / v = inf
    assert!(!refused(1e130, 2.5e94)); // absurd, but every term is finite
    // mean^2 / v = inf: refused while the densities were expanded about zero; taken
    // about the means' centre now, or kept direct where the means are far apart too.
    assert!(!refused(1e160, 1e-3));
    let g = Gmm::diag(1, 2, 1, vec![0.5, 0.5], vec![0.0, 1e160], vec![1e-3, 1e-3])
        .expect("evaluable directly");
    let near = |x: f64| {
        let mut out = [0.0];
        g.log_likelihoods(&[x], &mut out);
        out[0]
    };
    let ln_peak = 0.5f64.ln() - 0.5 * (2.0 * std::f64::consts::PI * 1e-3).ln();
    for x in [0.0, 1e160] {
        assert!((near(x) - ln_peak).abs() < 1e-12, "x = {x}: {}", near(x));
    }
    let half_way = near(5e159);
    assert!(half_way == f64::NEG_INFINITY, "{half_way}"); // (5e159)^2 / 1e-3 overflows
    assert!(!refused(0.0, f64::MIN_POSITIVE)); // the smallest normal variance, centred
    // Zero-weight components stay allowed (EM produces them): their log-weight is -inf.
    assert!(Gmm::diag(1, 2, 1, vec![1.0, 0.0], vec![0.0, 1.0], vec![1.0, 1.0]).is_ok());
}

#[test]
fn observations_too_large_for_the_quadratic_form_have_density_zero_not_nan() {
    // Found by the `hmm_covariances` fuzz target: with a variance of 9e-308 (normal, and
    // accepted) an observation of 7.6e20 overflowed both `quad x^2` and `lin x`, whose
    // sum `-inf + inf` was a NaN log-likelihood and a NaN score.
    let e = Gmm::new(
        sogm_core::hmm::CovarianceType::Spherical,
        1,
        2,
        2,
        vec![0.4, 0.6],
        vec![0.1, 0.2, 1.0, 2.0],
        vec![0.5, 9.005004792068614e-308],
    )
    .expect("valid, if absurd");
    for x in [[7.6e20, 7.5e20], [-7.6e20, 0.0], [1e300, -1e300]] {
        let mut out = vec![0.0];
        e.log_likelihoods(&x, &mut out);
        assert!(!out[0].is_nan(), "x = {x:?}: {}", out[0]);
        assert!(out[0] < -1e40, "x = {x:?}: {}", out[0]);
    }
    // The HMM's block kernels, two steps at a time: the wide component (variance 0.5)
    // still gives the far step a density, and the score is that finite number.
    let t = sogm_core::hmm::Transitions::from_edges(1, &[(0, 0, 1.0)]).expect("one state");
    let hmm = sogm_core::hmm::Hmm::new(vec![1.0], t, e).expect("model");
    let x = [0.1, 0.2, 7.6e20, 7.5e20];
    let lls = hmm.emission_log_likelihoods(&x).expect("finite input");
    assert!(lls.iter().all(|l| !l.is_nan()), "{lls:?}");
    let score = hmm.score(&x).expect("a possible sequence");
    assert!(score.is_finite() && score < -1e40, "{score}");
}

/// Found by fuzzing: a state the chain cannot be in (its start probability is 0) whose
/// emissions are 3.8e307 above the reachable states' at every step. Its log beta grew by
/// that much per step, overflowed to infinity, and inf - inf made every posterior of the
/// first step NaN. The posteriors must be distributions, with no mass on that state.
#[test]
fn an_unreachable_state_with_huge_emissions_leaves_the_posteriors_alone() {
    let means = vec![
        7.716e-320,
        1.4260258154352954e-105,
        1.4260258159703532e-105,
        1.4260258159703532e-105,
        7.277300384294141e-308,
        1.4260256789955504e-105,
        1.4260258159703532e-105,
        1.4260258159703532e-105,
    ];
    let vars = vec![
        1.4260258159682713e-105,
        7.277300384298441e-308,
        1.4260258154352954e-105,
        7.74889039106801e-304,
        7.748604185489348e-304,
        7.748604185489348e-304,
        7.748604185489348e-304,
        7.748604185489348e-304,
    ];
    let emissions = Gmm::diag(4, 1, 2, vec![1.0; 4], means, vars).expect("valid, if absurd");
    let classes = vec!["ground".to_string(), "object".to_string()];
    let transform = InputTransform::Logit {
        eps: 1.426025815968313e-105,
    };
    let model = ClassModel::bakis(classes, 2, 1, 7.748604185489348e-304, emissions, transform)
        .expect("valid, if absurd");
    let x = [
        1.4260258159703565e-105,
        2.202517391123275e-106,
        2.961055403844915e-105,
        3.49505189e-315,
        1.4260257055191245e-105,
        1.4260258159703532e-105,
        1.4260258159703532e-105,
        1.4170841003063361e-105,
        1.4296450818343602e-105,
        1.4260258159703532e-105,
        2.2905172072868e-310,
        0.0,
    ];
    let z = model.transform().apply(&x).expect("transform");
    let p = model.hmm().posteriors(&z).expect("a possible sequence");
    assert_distributions(&p.gamma, 4);
    // Only the object chain can start (start probabilities 0.5 on states 0 and 2, and
    // state 0 cannot emit the first observation): state 2 at the first step for sure.
    assert_eq!(model.hmm().start(), [0.5, 0.0, 0.5, 0.0]);
    assert_eq!(&p.gamma[..4], [0.0, 0.0, 1.0, 0.0]);
    assert!(p.gamma.chunks(4).all(|g| g[0] == 0.0 && g[1] == 0.0));
    let (_, classes) = model.class_posteriors(&x).expect("a possible sequence");
    assert_distributions(&classes, 2);
    assert_eq!(
        model.decode_classes(&x, Decoding::Map).expect("decode"),
        [1; 6]
    );
}
