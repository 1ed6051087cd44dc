//! A mapping run stops where its progress callback asks it to, and a run nobody stops
//! is the plain run to the bit.
use sogm_sim::SimError;
use sogm_sim::run::{MappingParams, simulate_mapping, simulate_mapping_cancellable};
use sogm_sim::scene::{Scene, SceneParams};
use std::ops::ControlFlow;

fn run_setup() -> (Scene, MappingParams) {
    let scene = Scene::random(
        4,
        &SceneParams {
            n_objects: 3,
            ..Default::default()
        },
    )
    .expect("scene");
    let params = MappingParams {
        resolution: 0.02,
        max_duration: 8.0,
        seed: 9,
        ..Default::default()
    };
    (scene, params)
}

#[test]
fn a_break_stops_the_run_at_that_step() {
    let (scene, params) = run_setup();
    let mut seen = Vec::new();
    let stopped = simulate_mapping_cancellable(&scene, &params, &mut |step, steps| {
        seen.push((step, steps));
        if step == 7 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    match stopped {
        Err(SimError::Stopped { step, steps }) => {
            assert_eq!(step, 7);
            assert_eq!(steps, 81, "8 s at 10 Hz and the first pose");
        }
        other => panic!("expected a stopped run, got {other:?}"),
    }
    // Called once per step, never after the break.
    assert_eq!(seen, (1..=7).map(|s| (s, 81)).collect::<Vec<_>>());
    let message = SimError::Stopped { step: 7, steps: 81 }.to_string();
    assert_eq!(message, "the mapping run was stopped after 7 of 81 steps");
}

#[test]
fn a_run_nobody_stops_is_the_plain_run() {
    let (scene, params) = run_setup();
    let mut calls = 0;
    let free = simulate_mapping_cancellable(&scene, &params, &mut |_, _| {
        calls += 1;
        ControlFlow::Continue(())
    })
    .expect("run");
    let plain = simulate_mapping(&scene, &params, &mut |_, _| {}).expect("run");
    assert_eq!(calls, free.poses.len());
    assert!(free.grid == plain.grid);
    assert_eq!(free.truth, plain.truth);
    assert_eq!(free.rays, plain.rays);
    assert_eq!(free.duration.to_bits(), plain.duration.to_bits());
}

#[test]
fn bad_settings_are_refused_before_the_callback_is_ever_called() {
    let (scene, mut params) = run_setup();
    params.rate = 0.0;
    let mut calls = 0;
    let refused = simulate_mapping_cancellable(&scene, &params, &mut |_, _| {
        calls += 1;
        ControlFlow::Break(())
    });
    assert!(matches!(
        refused,
        Err(SimError::InvalidArgument {
            argument: "rate",
            ..
        })
    ));
    assert_eq!(calls, 0);
}
