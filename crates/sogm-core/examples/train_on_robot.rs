//! The onboard-controller path for training: a Bakis class model trained unsupervised
//! (Baum–Welch) on the robot's own SOGM paths, within a time budget, each EM iteration
//! reported as it ends, then saved for the decoder (`examples/online_decoder.rs` loads
//! the file).
//!
//! `cargo run -p sogm-core --example train_on_robot -- [budget_ms] [model.json]`; by
//! default a budget of 500 ms and a file in the temporary directory. The training paths
//! here are sampled from a hand-made "true" model, so that the run needs no map.

use sogm_core::hmm::{ClassModel, Gmm, HmmError, InputTransform, ParamSet, TrainOptions};
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

/// Three classes of `j` Bakis states each over the layers (anomaly, corner, obstacle),
/// with the given class means on the logit of the probabilities.
fn bakis_model(class_means: [[f64; 3]; 3], j: usize, var: f64) -> Result<ClassModel, HmmError> {
    let classes = ["ground", "table", "object"].map(String::from).to_vec();
    let means: Vec<f64> = (0..3 * j).flat_map(|s| class_means[s / j]).collect();
    let e = Gmm::diag(3 * j, 1, 3, vec![1.0; 3 * j], means, vec![var; 3 * j * 3])?;
    ClassModel::bakis(classes, j, 2, 0.1, e, InputTransform::logit())
}

fn main() -> Result<(), HmmError> {
    let mut args = std::env::args().skip(1);
    let budget = match args.next() {
        None => Duration::from_millis(500),
        Some(ms) => match ms.parse() {
            Ok(ms) => Duration::from_millis(ms),
            Err(_) => {
                eprintln!("budget_ms: expected a whole number of milliseconds, got {ms:?}");
                std::process::exit(2);
            }
        },
    };
    let path = args.next().map_or_else(
        || std::env::temp_dir().join("sogm-trained-on-robot.json"),
        std::path::PathBuf::from,
    );

    // Twenty paths of 400 steps, in probability space as the SOGM gives them.
    let truth = bakis_model(
        [[-1.2, 1.1, 1.4], [-1.6, -1.4, -1.7], [1.4, 0.4, 1.9]],
        8,
        0.3,
    )?;
    let transform = truth.transform();
    let paths: Vec<Vec<f64>> = (0..20)
        .map(|seed| {
            let (mut z, _states) = truth.hmm().sample(400, seed)?;
            transform.invert(&mut z); // logits -> probabilities
            Ok(z)
        })
        .collect::<Result<_, HmmError>>()?;

    // The model to train: the hand-chosen class means, the paper's variance of 0.1, and
    // the protocol's parameters ("st": start and transitions).
    let model = bakis_model(
        [[-1.0, 1.0, 1.5], [-1.5, -1.5, -1.5], [1.5, 0.5, 2.0]],
        10,
        0.1,
    )?;
    let logits: Vec<Vec<f64>> = paths
        .iter()
        .map(|p| Ok(model.transform().apply(p)?.into_owned()))
        .collect::<Result<_, HmmError>>()?;
    let sequences: Vec<&[f64]> = logits.iter().map(Vec::as_slice).collect();
    let opts = TrainOptions {
        n_iter: 100,
        tol: 1e-3,
        params: ParamSet::parse("st")?,
        ..TrainOptions::default()
    };

    // Baum–Welch, stopped by the budget if it has not converged by then.
    let started = Instant::now();
    let mut hmm = model.hmm().clone();
    let report = hmm.fit_observed(&sequences, &opts, |iteration, log_likelihood| {
        let elapsed = started.elapsed();
        println!("iteration {iteration:3}: log-likelihood {log_likelihood:14.4} ({elapsed:.1?})");
        if elapsed > budget {
            println!("time budget of {budget:?} spent: stopping");
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    println!(
        "{} iterations, {}",
        report.history.len(),
        if report.converged {
            "converged"
        } else {
            "not converged"
        }
    );

    let trained = model.with_hmm(hmm)?;
    trained.save(
        &path,
        Some(serde_json::json!({"made_by": "examples/train_on_robot.rs"})),
    )?;
    println!("saved {}", path.display());
    Ok(())
}
