//! The simulator: rays against known geometry, scans, the robot's safety, ground truth,
//! determinism, and the sanity of the maps it makes.
use rand::SeedableRng;
use sogm_sim::amiro::{
    AmiroParams, Pose, check_path, coverage_path, follow, follow_for, segment_is_safe,
};
use sogm_sim::run::{MAX_RATE, MappingParams, scene_geometry, simulate_mapping, truth_raster};
use sogm_sim::scene::{CLASS_GROUND, CLASS_OBJECT, CLASS_TABLE, Object, Scene, SceneParams};
use sogm_sim::sensors::LaserParams;
use sogm_sim::texture::SurfaceTexture;
use sogm_sim::world::World;

mod common;

fn known_scene() -> Scene {
    common::table_with(vec![
        Object::Mug {
            center: [0.3, 0.0],
            radius: 0.05,
            height: 0.1,
        },
        Object::Box {
            center: [-0.3, 0.1],
            size: [0.1, 0.1, 0.1],
            yaw: 0.0,
        },
    ])
}

#[test]
fn single_rays_land_where_the_geometry_says() {
    let world = World::new(&known_scene());
    let h = world
        .cast([0.0, -0.2, 1.5], [0.0, 0.0, -1.0], 5.0)
        .expect("table");
    assert_eq!(h.class, CLASS_TABLE);
    assert!((h.point[2] - 0.72).abs() < 1e-4);
    let m = world
        .cast([0.0, 0.0, 0.75], [1.0, 0.0, 0.0], 5.0)
        .expect("mug");
    assert_eq!(m.class, CLASS_OBJECT);
    assert!((m.point[0] - 0.25).abs() < 1e-4);
    let f = world
        .cast([0.8, 0.0, 1.0], [0.0, 0.0, -1.0], 5.0)
        .expect("floor");
    assert_eq!(f.class, CLASS_GROUND);
    assert!(f.point[2].abs() < 1e-4);
    assert!(world.cast([0.0, 0.0, 1.5], [0.0, 0.0, 1.0], 5.0).is_none());
}

#[test]
fn a_scan_from_a_known_pose_sees_the_mug_and_the_floor_beyond_the_edge() {
    let world = World::new(&known_scene());
    let laser = LaserParams {
        noise: 0.0,
        ..LaserParams::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    // Facing the mug from 0.15 m: the straight-ahead beam hits it.
    let beams = laser.scan(
        &world,
        Pose {
            x: 0.1,
            y: 0.0,
            yaw: 0.0,
        },
        0.72,
        &SurfaceTexture::default(),
        &mut rng,
    );
    assert_eq!(beams[683 / 2].hit.expect("hit").class, CLASS_OBJECT);
    // At an angle to the edge: the scan line (0.18 m ahead) crosses it, so some beams
    // land on the table and the others drop past the edge to the floor.
    let pose = Pose {
        x: 0.0,
        y: -0.3,
        yaw: -std::f64::consts::FRAC_PI_2 + 0.6,
    };
    let beams = laser.scan(&world, pose, 0.72, &SurfaceTexture::default(), &mut rng);
    let on_table = beams
        .iter()
        .filter(|b| b.hit.is_some_and(|h| h.class == CLASS_TABLE))
        .count();
    assert!(on_table > 0);
    assert!(
        beams
            .iter()
            .filter(|b| b.hit.is_some_and(|h| h.class == CLASS_GROUND))
            .count()
            > 10
    );
}

#[test]
fn the_robot_never_leaves_the_table_nor_enters_an_object() {
    let params = AmiroParams::default();
    for seed in 0..5 {
        let scene = Scene::random(seed, &SceneParams::default()).expect("scene");
        let path = coverage_path(&scene, &params, 0.12).expect("path");
        assert!(path.len() > 10);
        check_path(&scene, &params, &path).expect("safe");
        let r = 0.5 * params.diameter;
        for pose in follow(&params, &path, 0.1).expect("valid robot") {
            assert!(scene.on_table(pose.x, pose.y, r));
            for o in &scene.objects {
                let c = o.center();
                let d = ((pose.x - c[0]).powi(2) + (pose.y - c[1]).powi(2)).sqrt();
                assert!(d > o.footprint_radius() + r);
            }
        }
    }
    let scene = known_scene();
    assert!(!segment_is_safe(&scene, &params, [0.0, 0.0], [0.5, 0.0]));
    assert!(!segment_is_safe(&scene, &params, [0.0, 0.0], [0.0, 0.39]));
    assert!(check_path(&scene, &params, &[[0.0, -0.2], [0.0, 0.5]]).is_err());
}

#[test]
fn a_table_of_sixty_metres_is_covered_row_by_row_around_its_objects() {
    // Each detour's search once cleared an array over the whole table: minutes of a
    // debug build here. The path must still be safe and reach across the table.
    let params = AmiroParams::default();
    let p = SceneParams {
        n_objects: 20,
        table_size: [60.0, 60.0],
        floor_margin: 0.3,
        ..SceneParams::default()
    };
    let scene = Scene::random(2, &p).expect("scene");
    let path = coverage_path(&scene, &params, 0.12).expect("path");
    check_path(&scene, &params, &path).expect("safe");
    let t = &scene.table;
    let reach = |axis: usize| {
        let (lo, hi) = path.iter().fold((f64::MAX, f64::MIN), |(lo, hi), w| {
            (lo.min(w[axis]), hi.max(w[axis]))
        });
        (hi - lo) / t.size[axis]
    };
    assert!(
        reach(0) > 0.99 && reach(1) > 0.99,
        "{} {}",
        reach(0),
        reach(1)
    );
    // 60 m at 0.12 m between rows: two waypoints a row, more around the objects
    assert!(path.len() >= 2 * 500, "{}", path.len());
}

#[test]
fn the_truth_raster_matches_the_footprints() {
    let scene = known_scene();
    let g = scene_geometry(&scene, 0.01).expect("geometry");
    let truth = truth_raster(&scene, &g);
    let at = |x: f64, y: f64| {
        let (ix, iy) = g.world_to_cell(x, y).expect("inside");
        truth[iy * g.width + ix]
    };
    assert_eq!(at(0.3, 0.0), CLASS_OBJECT);
    assert_eq!(at(-0.3, 0.1), CLASS_OBJECT);
    assert_eq!(at(0.0, 0.0), CLASS_TABLE);
    assert_eq!(at(0.65, 0.0), CLASS_GROUND);
    let objects = truth.iter().filter(|&&c| c == CLASS_OBJECT).count() as f64 * 1e-4;
    let area = std::f64::consts::PI * 0.05 * 0.05 + 0.01;
    assert!((objects - area).abs() < 0.15 * area);
}

#[test]
fn same_seed_same_grid_other_seeds_other_scenes() {
    let sp = SceneParams {
        n_objects: 3,
        ..Default::default()
    };
    let scene = Scene::random(7, &sp).expect("scene");
    let p = MappingParams {
        resolution: 0.02,
        max_duration: 20.0,
        ..Default::default()
    };
    let a = simulate_mapping(&scene, &p, &mut |_, _| {}).expect("run");
    let b = simulate_mapping(&scene, &p, &mut |_, _| {}).expect("run");
    assert_eq!(a.grid, b.grid);
    let other = MappingParams { seed: 1, ..p };
    let c = simulate_mapping(&scene, &other, &mut |_, _| {}).expect("run");
    assert_ne!(a.grid, c.grid);
    assert_ne!(scene, Scene::random(8, &sp).expect("scene"));
}

#[test]
fn maps_are_sane() {
    let scene = Scene::random(2, &SceneParams::default()).expect("scene");
    let m = simulate_mapping(&scene, &MappingParams::default(), &mut |_, _| {}).expect("run");
    let g = *m.grid.geometry();
    let probs = m.grid.probabilities();
    let counts = m.grid.counts();
    let mean = |layer: usize, pick: &dyn Fn(usize) -> bool| {
        let (mut s, mut n) = (0.0, 0.0);
        for c in 0..g.n_cells() {
            if pick(c) && counts[c * 3 + layer] > 0 {
                s += probs[c * 3 + layer];
                n += 1.0;
            }
        }
        s / f64::max(n, 1.0)
    };
    for class in [CLASS_GROUND, CLASS_TABLE, CLASS_OBJECT] {
        assert!(m.truth.contains(&class));
    }
    let on_objects = mean(2, &|c| m.truth[c] == CLASS_OBJECT);
    let on_table = mean(2, &|c| m.truth[c] == CLASS_TABLE);
    assert!(on_objects > 0.6, "{on_objects}");
    assert!(on_table < 0.3 && on_objects > on_table + 0.3, "{on_table}");
    let t = &scene.table;
    let border = |c: usize| {
        let p = g.cell_center((c % g.width) as i64, (c / g.width) as i64);
        let dx = 0.5 * t.size[0] - (p[0] - t.center[0]).abs();
        let dy = 0.5 * t.size[1] - (p[1] - t.center[1]).abs();
        dx.min(dy).abs() < 0.02 && dx > -0.02 && dy > -0.02
    };
    let interior = |c: usize| m.truth[c] == CLASS_TABLE && !border(c);
    let (corner_border, corner_inside) = (mean(1, &border), mean(1, &interior));
    assert!(
        corner_border > corner_inside + 0.1,
        "{corner_border} vs {corner_inside}"
    );
    let anomaly_objects = mean(0, &|c| m.truth[c] == CLASS_OBJECT);
    assert!(anomaly_objects > mean(0, &interior) + 0.2);
}

#[test]
fn walls_stand_along_the_floor_border() {
    let mut scene = known_scene();
    assert!(
        World::new(&scene)
            .cast([0.0, 0.0, 0.2], [1.0, 0.0, 0.0], 5.0)
            .is_none()
    );
    scene.walls = true;
    let hit = World::new(&scene)
        .cast([0.0, 0.0, 0.2], [1.0, 0.0, 0.0], 5.0)
        .expect("wall");
    assert_eq!(hit.class, CLASS_GROUND);
    assert!((hit.point[0] - 1.5).abs() < 1e-4);
    let text = scene.to_json();
    assert_eq!(Scene::from_json(&text).expect("round trip"), scene);
    assert!(Scene::from_json(&text.replace("\"walls\": true,", "")).is_err());
}

#[test]
fn a_bounded_run_stops_early_and_absurd_runs_are_refused() {
    let params = AmiroParams::default();
    let scene = Scene::random(2, &SceneParams::default()).expect("scene");
    let path = coverage_path(&scene, &params, 0.12).expect("path");
    let all = follow(&params, &path, 0.1).expect("valid robot");
    for max in [0, 1, 7, all.len() - 1, all.len(), all.len() + 5] {
        let some = follow_for(&params, &path, 0.1, max).expect("valid robot");
        assert_eq!(some.len(), max.min(all.len()));
        assert!(some.iter().zip(&all).all(|(a, b)| a == b));
    }
    // Rows a nanometre apart, a gigahertz rate: refused before anything is allocated.
    assert!(coverage_path(&scene, &params, 1e-9).is_err());
    let run = |p: MappingParams| simulate_mapping(&scene, &p, &mut |_, _| {});
    let base = MappingParams {
        resolution: 0.05,
        max_duration: 2.0,
        ..MappingParams::default()
    };
    assert!(
        run(MappingParams {
            rate: MAX_RATE * 10.0,
            ..base.clone()
        })
        .is_err()
    );
    assert!(
        run(MappingParams {
            odometry_noise: f64::INFINITY,
            ..base.clone()
        })
        .is_err()
    );
    // An unbounded duration drives the coverage path once.
    let done = run(MappingParams {
        max_duration: f64::INFINITY,
        ..base
    })
    .expect("run");
    assert_eq!(done.poses, all);
}

#[test]
fn the_truth_of_every_point_follows_the_footprints_definitions() {
    // Rotated boxes and books, mugs, and points on a fine lattice around every object
    // (corners and rims included): the truth raster and `classes_at` against the
    // footprints computed here from their definitions.
    let p = SceneParams {
        n_objects: 25,
        table_size: [1.6, 2.0],
        clearance: 0.02,
        ..SceneParams::default()
    };
    for seed in 0..4 {
        let scene = Scene::random(seed, &p).expect("scene");
        let inside = |x: f64, y: f64| {
            scene.objects.iter().any(|o| match o {
                Object::Mug { center, radius, .. } => {
                    (x - center[0]).powi(2) + (y - center[1]).powi(2) <= radius * radius
                }
                Object::Box { center, size, yaw } | Object::Book { center, size, yaw } => {
                    let (dx, dy) = (x - center[0], y - center[1]);
                    let (u, v) = (
                        yaw.cos() * dx + yaw.sin() * dy,
                        -yaw.sin() * dx + yaw.cos() * dy,
                    );
                    u.abs() <= 0.5 * size[0] && v.abs() <= 0.5 * size[1]
                }
            })
        };
        let t = &scene.table;
        let reference = |x: f64, y: f64| {
            if inside(x, y) {
                CLASS_OBJECT
            } else if (x - t.center[0]).abs() <= 0.5 * t.size[0]
                && (y - t.center[1]).abs() <= 0.5 * t.size[1]
            {
                CLASS_TABLE
            } else {
                CLASS_GROUND
            }
        };
        let mut points = Vec::new();
        for o in &scene.objects {
            let (c, r) = (o.center(), o.footprint_radius());
            for i in 0..=40 {
                for j in 0..=40 {
                    points.push([
                        c[0] + r * (i as f64 / 20.0 - 1.0) * 1.05,
                        c[1] + r * (j as f64 / 20.0 - 1.0) * 1.05,
                    ]);
                }
            }
        }
        let classes = scene.classes_at(&points);
        for (p, &class) in points.iter().zip(&classes) {
            assert_eq!(class, reference(p[0], p[1]), "seed {seed} at {p:?}");
            assert_eq!(class, scene.class_at(p[0], p[1]));
        }
        assert!(classes.contains(&CLASS_OBJECT) && classes.contains(&CLASS_TABLE));
        let g = scene_geometry(&scene, 0.01).expect("geometry");
        let truth = truth_raster(&scene, &g);
        for iy in (0..g.height).step_by(3) {
            for ix in 0..g.width {
                let c = g.cell_center(ix as i64, iy as i64);
                assert_eq!(truth[iy * g.width + ix], reference(c[0], c[1]));
            }
        }
    }
}
