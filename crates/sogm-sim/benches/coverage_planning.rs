//! Criterion bench of the coverage planner: the boustrophedon path with its detours
//! around 20 objects, on a table of the experiment's size and on tables of tens of metres
//! (where each detour once cleared an array over the whole table).
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use sogm_sim::amiro::{AmiroParams, coverage_path};
use sogm_sim::scene::{Scene, SceneParams};
use std::hint::black_box;

fn table(side: f64) -> Scene {
    let params = SceneParams {
        n_objects: 20,
        table_size: [side, side],
        clearance: 0.1,
        floor_margin: 0.3,
        ..SceneParams::default()
    };
    Scene::random(1, &params).expect("scene")
}

fn coverage(c: &mut Criterion) {
    let robot = AmiroParams::default();
    let mut group = c.benchmark_group("coverage_path");
    group.sample_size(10);
    for side in [1.8, 20.0, 60.0] {
        let scene = table(side);
        group.bench_function(format!("{side} m table, 20 objects"), |b| {
            b.iter(|| coverage_path(black_box(&scene), &robot, 0.12).expect("path"))
        });
    }
    group.finish();
}

criterion_group!(benches, coverage);
criterion_main!(benches);
