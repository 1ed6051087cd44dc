//! The simulator as Python reaches it: a random scene from hostile parameters (any
//! doubles for the table's sizes and height, the floor margin and the clearance; up to 255
//! objects), a short mapping run over it with hostile sensor, odometry and surface-texture
//! parameters (and, as Rust callers reach them, hostile robot, sensor-geometry and
//! sensor-model parameters), and random evaluation paths. Each is refused with an error or gives what
//! its documentation says: a scene that passes its own check; a grid of the scene's
//! geometry with finite log-odds, the ground truth of every cell, true poses on the table
//! top, the run's length within its limit, and the same map for the same seed; paths that
//! start on the table, stay on the floor and are at most 0.9 m long. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_fuzz::{byte, numbers};
use sogm_sim::run::{MappingParams, random_paths, scene_geometry, simulate_mapping, truth_raster};
use sogm_sim::scene::{Scene, SceneParams};
use sogm_sim::texture::SurfaceTexture;

/// A raw number, or (selected by `mode`) a sensible one offset by a small amount of it.
fn pick(mode: u8, raw: f64, sensible: f64) -> f64 {
    if mode % 4 == 0 {
        raw
    } else if raw.is_finite() {
        sensible * (1.0 + 0.5 * (raw.abs() % 1.0))
    } else {
        sensible
    }
}

fuzz_target!(|data: &[u8]| {
    let flags = byte(data, 0);
    let modes = byte(data, 1);
    let mut next = numbers(data, 4, 0.0);
    let params = SceneParams {
        n_objects: byte(data, 2) as usize % 12
            + if modes & 1 == 0 {
                0
            } else {
                byte(data, 3) as usize
            },
        table_size: {
            let a = pick(modes, next(), 0.4);
            let b = pick(modes >> 1, next(), 0.6);
            [a, b]
        },
        table_height: pick(modes >> 2, next(), 0.72),
        floor_margin: pick(modes >> 3, next(), 0.2),
        clearance: pick(modes >> 4, next(), 0.1),
        walls: flags & 1 == 1,
    };
    let Ok(scene) = Scene::random(u64::from(byte(data, 3)), &params) else {
        return;
    };
    scene
        .validate()
        .expect("a random scene passes its own check");
    let raw = [
        next(),
        next(),
        next(),
        next(),
        next(),
        next(),
        next(),
        next(),
    ];
    let sensible = modes >> 5;
    let mut p = MappingParams {
        resolution: pick(sensible, raw[0], 0.04),
        row_spacing: pick(sensible >> 1, raw[1], 0.15),
        odometry_noise: pick(sensible >> 2, raw[2], 0.005),
        heading_noise: pick(sensible, raw[3], 0.002),
        camera_calibration_error: [
            pick(sensible >> 1, raw[4], 0.01),
            pick(sensible >> 2, raw[5], -0.01),
        ],
        seed: u64::from(flags),
        ..MappingParams::default()
    };
    p.laser.beams = 1 + byte(data, 2) as usize * 4;
    p.laser.noise = pick(sensible, raw[6], 0.01);
    p.camera.hit_rate = pick(sensible >> 1, raw[7], 0.5);
    p.camera.false_positive_rate = pick(sensible >> 2, next(), 0.03);
    if flags & 2 == 2 {
        p.texture = SurfaceTexture {
            fraction: pick(sensible, next(), 0.3),
            patch_size: pick(sensible >> 1, next(), 0.04),
            anomaly_rate: pick(sensible >> 2, next(), 0.6),
            range_bias: pick(sensible, next(), 0.03),
            seed: u64::from(byte(data, 3)),
        };
    }
    if flags & 4 == 4 {
        // The settings only Rust reaches: the robot, the sensors' geometry, the models.
        p.robot.max_speed = pick(sensible, next(), 0.15);
        p.robot.max_turn_rate = pick(sensible >> 1, next(), 2.0);
        p.robot.safety_margin = pick(sensible >> 2, next(), 0.04);
        p.laser.range_max = pick(sensible, next(), 5.0);
        p.laser.pitch = pick(sensible >> 1, next(), 0.8);
        p.camera.range = pick(sensible >> 2, next(), 1.5);
        p.camera.blur = pick(sensible, next(), 0.01);
        p.ism.corner_jump = pick(sensible >> 1, next(), 0.05);
        p.ism.obstacle_height = pick(sensible >> 2, next(), 0.01);
    }
    // A short run (longer ones repeat the same steps and would only slow the fuzzer).
    let duration = next();
    p.max_duration = if duration.is_finite() && duration >= 0.0 {
        duration.min(1.5)
    } else {
        duration
    };
    if let Ok(g) = scene_geometry(&scene, p.resolution)
        && g.n_cells() > 1 << 18
    {
        return;
    }
    if let Ok(m) = simulate_mapping(&scene, &p, &mut |_, _| {}) {
        let g = scene_geometry(&scene, p.resolution).expect("a run's geometry");
        assert_eq!(m.grid.geometry(), &g);
        assert_eq!(m.grid.layer_names(), ["anomaly", "corner", "obstacle"]);
        assert!(m.grid.log_odds().iter().all(|v| v.is_finite()));
        assert_eq!(m.truth, truth_raster(&scene, &g));
        assert!(
            m.duration >= 0.0 && m.duration <= p.max_duration + 1e-9,
            "{}",
            m.duration
        );
        assert!(!m.poses.is_empty());
        for pose in &m.poses {
            assert!(
                pose.yaw.is_finite() && scene.on_table(pose.x, pose.y, 0.0),
                "the robot left the table: {pose:?} on {:?}",
                scene.table
            );
        }
        let again = simulate_mapping(&scene, &p, &mut |_, _| {}).expect("the same run twice");
        assert_eq!(again.grid, m.grid, "the same seed, the same map");
    }
    let n = byte(data, 2) as usize % 16;
    let paths = random_paths(&scene, n, u64::from(flags)).expect("a few paths");
    assert_eq!(paths.len(), n);
    let c = scene.table.center;
    let (fx, fy) = (0.5 * scene.floor[0], 0.5 * scene.floor[1]);
    for [a, b] in &paths {
        assert!(
            scene.on_table(a[0], a[1], 0.0),
            "a path starts off the table: {a:?}"
        );
        assert!(
            (b[0] - c[0]).abs() <= fx && (b[1] - c[1]).abs() <= fy,
            "{b:?} off the floor"
        );
        let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        assert!(length <= 0.9 + 1e-12, "a path of {length} m");
    }
});
