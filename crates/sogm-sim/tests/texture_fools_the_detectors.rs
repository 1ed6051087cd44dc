//! Table-top texture: laser returns and camera detections on a patch are misread every
//! time, so the patches stand out in the map while the ground truth says table.
use rand::SeedableRng;
use sogm_sim::amiro::Pose;
use sogm_sim::run::{MappingParams, simulate_mapping};
use sogm_sim::scene::{CLASS_TABLE, Scene, SceneParams};
use sogm_sim::sensors::{CameraParams, LaserParams};
use sogm_sim::texture::SurfaceTexture;
use sogm_sim::world::World;

mod common;

fn bare_table() -> Scene {
    common::table_with(vec![])
}

/// Every lattice square a patch.
fn everywhere() -> SurfaceTexture {
    SurfaceTexture {
        fraction: 1.0,
        ..SurfaceTexture::default()
    }
}

#[test]
fn returns_off_a_patch_read_short_and_rise_above_the_table() {
    let world = World::new(&bare_table());
    let laser = LaserParams {
        noise: 0.0,
        ..LaserParams::default()
    };
    let pose = Pose {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let plain = laser.scan(&world, pose, 0.72, &SurfaceTexture::default(), &mut rng);
    let textured = laser.scan(&world, pose, 0.72, &everywhere(), &mut rng);
    let mid = 683 / 2;
    let (a, b) = (
        plain[mid].hit.expect("table"),
        textured[mid].hit.expect("table"),
    );
    assert_eq!(a.class, CLASS_TABLE);
    assert!((a.distance - b.distance - 0.03).abs() < 1e-9);
    assert!((a.point[2] - 0.72).abs() < 1e-6);
    assert!(b.point[2] > 0.72 + 0.01, "{}", b.point[2]);
}

#[test]
fn the_detector_fires_on_patches_at_the_texture_rate() {
    let world = World::new(&bare_table());
    let camera = CameraParams {
        false_positive_rate: 0.0,
        ..CameraParams::default()
    };
    let pose = Pose {
        x: -0.3,
        y: 0.0,
        yaw: 0.0,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let plain = camera.detect(&world, pose, 0.72, &SurfaceTexture::default(), &mut rng);
    assert!(!plain.is_empty() && plain.iter().all(|d| !d.anomalous));
    let texture = SurfaceTexture {
        anomaly_rate: 0.8,
        ..everywhere()
    };
    let (mut fired, mut on_table) = (0usize, 0usize);
    for _ in 0..20 {
        for d in camera.detect(&world, pose, 0.72, &texture, &mut rng) {
            // Rays that reach past the table edge see the floor, which has no texture.
            if d.point[0].abs() < 0.55 && d.point[1].abs() < 0.35 {
                on_table += 1;
                fired += usize::from(d.anomalous);
            }
        }
    }
    let rate = fired as f64 / on_table as f64;
    assert!((rate - 0.8).abs() < 0.05, "{rate}");
}

#[test]
fn patches_stand_out_in_the_map_and_persist() {
    let scene = Scene::random(5, &SceneParams::default()).expect("scene");
    let texture = SurfaceTexture {
        fraction: 0.15,
        seed: 11,
        ..SurfaceTexture::default()
    };
    let params = MappingParams {
        texture: texture.clone(),
        max_duration: 120.0,
        ..MappingParams::default()
    };
    let m = simulate_mapping(&scene, &params, &mut |_, _| {}).expect("run");
    let g = *m.grid.geometry();
    let probs = m.grid.probabilities();
    let counts = m.grid.counts();
    // Mean obstacle and anomaly probability on observed table cells, on and off patches
    // (away from a patch's border, where the pulled-in end points smear).
    let (mut on, mut off) = ([0.0f64; 3], [0.0f64; 3]);
    for c in 0..g.n_cells() {
        if m.truth[c] != CLASS_TABLE || counts[c * 3 + 2] == 0 || counts[c * 3] == 0 {
            continue;
        }
        let p = g.cell_center((c % g.width) as i64, (c / g.width) as i64);
        let s = 0.01;
        let inner = [(-s, -s), (s, s), (-s, s), (s, -s)]
            .iter()
            .all(|(dx, dy)| texture.is_patch(p[0] + dx, p[1] + dy));
        let clear = [(-s, -s), (s, s), (-s, s), (s, -s), (0.0, 0.0)]
            .iter()
            .all(|(dx, dy)| !texture.is_patch(p[0] + 2.0 * dx, p[1] + 2.0 * dy));
        let acc = if inner {
            &mut on
        } else if clear {
            &mut off
        } else {
            continue;
        };
        acc[0] += probs[c * 3];
        acc[1] += probs[c * 3 + 2];
        acc[2] += 1.0;
    }
    assert!(on[2] > 100.0 && off[2] > 1000.0, "{on:?} {off:?}");
    let (anomaly_on, anomaly_off) = (on[0] / on[2], off[0] / off[2]);
    assert!(
        anomaly_on > anomaly_off + 0.2,
        "{anomaly_on} vs {anomaly_off}"
    );
    // The obstacle classifier fires where the end points land: short of the patch, so
    // the cells inside a patch still read higher than clear table.
    let (obstacle_on, obstacle_off) = (on[1] / on[2], off[1] / off[2]);
    assert!(
        obstacle_on > obstacle_off + 0.1,
        "{obstacle_on} vs {obstacle_off}"
    );
    // Same parameters, same map: the texture is seeded, not drawn per run.
    let again = simulate_mapping(&scene, &params, &mut |_, _| {}).expect("run");
    assert_eq!(again.grid.log_odds(), m.grid.log_odds());
}
