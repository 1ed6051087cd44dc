//! The onboard-controller path for decoding: load a model file (trained in Python with
//! `sogm.BakisHMM(...).fit(...).save(path)`) and decode a stream of SOGM observations one
//! step at a time, printing the filtered class and the fixed-lag decisions.
//!
//! `cargo run -p sogm-core --example online_decoder -- model.json`; without an argument it
//! writes a small hand-made model to a temporary file first and loads that.

use sogm_core::hmm::{ClassModel, Gmm, HmmError, InputTransform, OnlineDecoder};

fn hand_made_model(path: &std::path::Path) -> Result<(), HmmError> {
    // ground / table / object, 5 Bakis states each, layers (anomaly, corner, obstacle),
    // means on the logit of the probabilities.
    let classes = ["ground", "table", "object"];
    let class_means = [[-1.0, 1.0, 1.5], [-1.5, -1.5, -1.5], [1.5, 0.5, 2.0]];
    let j = 5;
    let means: Vec<f64> = (0..3 * j).flat_map(|s| class_means[s / j]).collect();
    let e = Gmm::diag(3 * j, 1, 3, vec![1.0; 3 * j], means, vec![0.5; 3 * j * 3])?;
    let model = ClassModel::bakis(
        classes.iter().map(|c| c.to_string()).collect(),
        j,
        2,
        0.1,
        e,
        InputTransform::logit(),
    )?;
    model.save(
        path,
        Some(serde_json::json!({"made_by": "examples/online_decoder.rs"})),
    )
}

fn main() -> Result<(), HmmError> {
    let path = match std::env::args().nth(1) {
        Some(p) => std::path::PathBuf::from(p),
        None => {
            let p = std::env::temp_dir().join("sogm-example-model.json");
            hand_made_model(&p)?;
            p
        }
    };
    let (model, metadata) = ClassModel::load(&path)?;
    println!(
        "loaded {} ({:?}), metadata {:?}",
        path.display(),
        model.classes(),
        metadata
    );
    let mut decoder = OnlineDecoder::new(model, 3);
    // A path that drives over the table (low everywhere), then meets an object.
    let stream: Vec<[f64; 3]> = (0..12)
        .map(|t| {
            if t < 7 {
                [0.2, 0.2, 0.15]
            } else {
                [0.85, 0.6, 0.9]
            }
        })
        .collect();
    for (t, obs) in stream.iter().enumerate() {
        let lagged = decoder.push(obs)?;
        let classes = decoder.model().classes();
        print!(
            "step {t:2}: filtered {:>6}",
            classes[decoder.filtered_class()]
        );
        if let Some(d) = lagged {
            print!("   step {} decided (lag 3): {}", d.step, classes[d.class]);
        }
        println!();
    }
    Ok(())
}
