//! Criterion bench of W-SIM's ray casting: laser scans over a 20-object table, rays aimed
//! at mugs (the closed-form cylinder) against rays aimed at boxes (parry's cuboid),
//! building the world, and a short mapping run.
#![allow(missing_docs)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sogm_sim::amiro::Pose;
use sogm_sim::run::{MappingParams, simulate_mapping};
use sogm_sim::scene::{Object, Scene, SceneParams};
use sogm_sim::sensors::LaserParams;
use sogm_sim::texture::SurfaceTexture;
use sogm_sim::world::World;
use std::hint::black_box;

fn scene() -> Scene {
    let params = SceneParams {
        n_objects: 20,
        table_size: [1.8, 2.2],
        clearance: 0.1,
        ..SceneParams::default()
    };
    Scene::random(0, &params).expect("scene")
}

/// 1 000 rays from 15 cm above the table top at the centres of the objects `pick` keeps.
fn rays_at(scene: &Scene, pick: fn(&Object) -> bool) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let targets: Vec<[f64; 2]> = scene
        .objects
        .iter()
        .filter(|o| pick(o))
        .map(Object::center)
        .collect();
    let h = scene.table.height;
    (0..1000)
        .map(|i| {
            let [x, y] = targets[i % targets.len()];
            let a = i as f64 * 0.731;
            let o = [x + 0.3 * a.cos(), y + 0.3 * a.sin(), h + 0.15];
            (o, [x - o[0], y - o[1], h + 0.04 - o[2]])
        })
        .unzip()
}

fn is_mug(o: &Object) -> bool {
    matches!(o, Object::Mug { .. })
}

fn is_box(o: &Object) -> bool {
    !is_mug(o)
}

fn bench_rays(c: &mut Criterion) {
    let scene = scene();
    let world = World::new(&scene);
    let laser = LaserParams::default();
    let texture = SurfaceTexture::default();
    let t = &scene.table;
    let pose = Pose {
        x: t.center[0] + 0.2 * t.size[0],
        y: t.center[1] - 0.1 * t.size[1],
        yaw: 0.7,
    };
    let mut group = c.benchmark_group("w_sim");
    group.throughput(Throughput::Elements(laser.beams as u64));
    group.bench_function("laser_scan_683_beams_20_objects", |b| {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        b.iter(|| black_box(laser.scan(&world, pose, t.height, &texture, &mut rng)))
    });
    group.throughput(Throughput::Elements(1000));
    for (name, pick) in [
        ("1000_rays_at_mugs", is_mug as fn(&Object) -> bool),
        ("1000_rays_at_boxes", is_box),
    ] {
        let (origins, directions) = rays_at(&scene, pick);
        group.bench_function(name, |b| {
            b.iter(|| black_box(world.cast_rays(&origins, &directions, 1.0).expect("rays")))
        });
    }
    group.throughput(Throughput::Elements(scene.objects.len() as u64 + 5));
    group.bench_function("build_world_20_objects", |b| {
        b.iter(|| black_box(World::new(&scene)))
    });
    group.sample_size(10);
    group.throughput(Throughput::Elements(1));
    let run = MappingParams {
        max_duration: 10.0,
        ..MappingParams::default()
    };
    group.bench_function("mapping_run_10_simulated_seconds", |b| {
        b.iter(|| black_box(simulate_mapping(&scene, &run, &mut |_, _| {}).expect("run")))
    });
    group.finish();
}

criterion_group!(benches, bench_rays);
criterion_main!(benches);
