//! The rapier world against an independent analytic ray tracer of the scene's solids
//! (`common/ray_oracle.rs`): random rays from everywhere, the rays the robot's sensors
//! cast, and rays aimed at the edges, corners and rims where rounding decides.
mod common;
#[path = "common/ray_oracle.rs"]
mod ray_oracle;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use ray_oracle::{check_cast, solids};
use sogm_sim::scene::{CLASS_GROUND, CLASS_OBJECT, CLASS_TABLE, Object, Scene, SceneParams};
use sogm_sim::world::World;

/// Grown and shrunk by a tenth of a millimetre: far above the `f32` rounding of a table
/// top's coordinates, far below anything the 1 cm grid could see.
const TOLERANCE: f64 = 1e-4;

fn unit(rng: &mut ChaCha8Rng) -> [f64; 3] {
    loop {
        let v: [f64; 3] = [0, 1, 2].map(|_| rng.sample(StandardNormal));
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 1e-6 {
            return v.map(|x| x / n);
        }
    }
}

fn towards(from: [f64; 3], to: [f64; 3]) -> [f64; 3] {
    let v = [0, 1, 2].map(|k| to[k] - from[k]);
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.map(|x| x / n)
}

/// Scenes of every kind the simulator makes: small and large tables, crowded and empty,
/// with and without walls.
fn scenes() -> Vec<Scene> {
    (0..10)
        .map(|seed| {
            let small = seed % 2 == 0;
            let p = SceneParams {
                n_objects: if small { [0, 3, 6] } else { [10, 15, 25] }[(seed as usize / 2) % 3],
                table_size: if small { [0.5, 0.9] } else { [1.2, 2.0] },
                clearance: 0.02,
                walls: seed % 3 != 0,
                ..SceneParams::default()
            };
            Scene::random(seed, &p).expect("scene")
        })
        .collect()
}

/// Casts every ray in the world and checks it; returns how many hit each class.
fn check_all(scene: &Scene, world: &World, rays: &[([f64; 3], [f64; 3], f64)]) -> [usize; 4] {
    let solids = solids(scene);
    let mut counts = [0; 4];
    for &(o, d, range) in rays {
        let hit = world.cast(o, d, range);
        if let Err(e) = check_cast(&solids, hit, o, d, range, TOLERANCE) {
            panic!("ray from {o:?} along {d:?} up to {range} m in {scene:?}: {e}");
        }
        counts[hit.map_or(3, |h| h.class as usize)] += 1;
    }
    counts
}

/// A ray to check: origin, unit direction, range.
type TestRay = ([f64; 3], [f64; 3], f64);

/// Checks the rays that `draw` makes for each of [`scenes`] from one seeded stream;
/// returns how many hit the ground, the table and an object, and how many missed.
fn check_in_every_scene(
    seed: u64,
    mut draw: impl FnMut(&Scene, &mut ChaCha8Rng) -> Vec<TestRay>,
) -> [usize; 4] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut total = [0; 4];
    for scene in scenes() {
        let rays = draw(&scene, &mut rng);
        let counts = check_all(&scene, &World::new(&scene), &rays);
        for (t, c) in total.iter_mut().zip(counts) {
            *t += c;
        }
    }
    total
}

#[test]
fn random_rays_from_anywhere_hit_the_solids_the_scene_describes() {
    let total = check_in_every_scene(11, |scene, rng| {
        let [cx, cy] = scene.table.center;
        let (fx, fy) = (0.5 * scene.floor[0] + 0.2, 0.5 * scene.floor[1] + 0.2);
        (0..2000)
            .map(|_| {
                let o = [
                    cx + rng.random_range(-fx..fx),
                    cy + rng.random_range(-fy..fy),
                    rng.random_range(0.001..1.2),
                ];
                (o, unit(rng), rng.random_range(0.05..6.0))
            })
            .collect()
    });
    // Every class, and misses, among them: the rays went everywhere.
    assert!(total.iter().all(|&n| n > 50), "{total:?}");
}

#[test]
fn the_sensors_rays_over_the_table_top_hit_the_solids_the_scene_describes() {
    // From a robot's height above the top: nearly horizontal laser rays and downward
    // camera rays, from around every object.
    let total = check_in_every_scene(12, |scene, rng| {
        let t = &scene.table;
        let mut rays = Vec::new();
        for _ in 0..1500 {
            let o = [
                t.center[0] + rng.random_range(-0.5..0.5) * t.size[0],
                t.center[1] + rng.random_range(-0.5..0.5) * t.size[1],
                t.height + rng.random_range(0.005..0.12),
            ];
            let yaw = rng.random_range(0.0..std::f64::consts::TAU);
            let laser_tilt: f64 = rng.random_range(-0.05..0.05);
            let (s, c) = yaw.sin_cos();
            rays.push((
                o,
                [c * laser_tilt.cos(), s * laser_tilt.cos(), laser_tilt.sin()],
                rng.random_range(0.1..2.0),
            ));
            let down: f64 = rng.random_range(0.3..1.5);
            rays.push((o, [c * down.cos(), s * down.cos(), -down.sin()], 1.0));
        }
        rays
    });
    assert!(
        total[CLASS_OBJECT as usize] > 500 && total[CLASS_TABLE as usize] > 500,
        "{total:?}"
    );
    assert!(total[CLASS_GROUND as usize] > 50, "{total:?}");
}

/// Points on the edges, corners and rims of every solid, 40 each.
fn edge_points(scene: &Scene, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    solids(scene)
        .iter()
        .flat_map(|s| {
            (0..40)
                .map(|_| s.edge_point([0, 1, 2].map(|_| rng.random::<f64>())))
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn rays_aimed_at_edges_corners_and_rims_hit_the_solids_the_scene_describes() {
    // Where rounding decides whether a ray touches a solid: the check brackets each
    // solid between itself shrunk and grown by the tolerance, so a grazing ray may go
    // either way, but never through the solid's inside nor onto nothing.
    let total = check_in_every_scene(13, |scene, rng| {
        let t = &scene.table;
        edge_points(scene, rng)
            .into_iter()
            .map(|target| {
                let o = [
                    t.center[0] + rng.random_range(-0.7..0.7) * t.size[0],
                    t.center[1] + rng.random_range(-0.7..0.7) * t.size[1],
                    rng.random_range(0.02..1.0),
                ];
                // A little past the target, or short of it, or straight through.
                let jitter = [0, 1, 2].map(|k| target[k] + 1e-4 * rng.random_range(-2.0..2.0));
                let d = towards(o, jitter);
                (o, d, rng.random_range(0.1..4.0))
            })
            .collect()
    });
    assert!(total.iter().all(|&n| n > 50), "{total:?}");
}

#[test]
fn the_check_finds_a_world_of_slightly_different_solids() {
    // The check has teeth: the world of a scene whose objects stand 2 mm away from where
    // the scene says, and whose mugs are 2 mm wider, fails it.
    let scene = scenes().swap_remove(3);
    assert!(scene.objects.len() >= 10);
    let mut moved = scene.clone();
    for o in &mut moved.objects {
        match o {
            Object::Mug { center, radius, .. } => {
                center[0] += 0.002;
                *radius += 0.002;
            }
            Object::Box { center, .. } | Object::Book { center, .. } => center[1] += 0.002,
        }
    }
    let world = World::new(&moved);
    let solids = solids(&scene);
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let mut wrong = 0;
    let points = edge_points(&scene, &mut rng);
    for target in &points {
        let o = [target[0] * 0.3, target[1] * 0.3, scene.table.height + 0.3];
        let d = towards(o, *target);
        if check_cast(&solids, world.cast(o, d, 3.0), o, d, 3.0, TOLERANCE).is_err() {
            wrong += 1;
        }
    }
    assert!(wrong > 100, "{wrong} of {} rays", points.len());
}

#[test]
fn boxes_turned_by_any_finite_angle_stand_where_the_scene_says() {
    // A yaw is any finite number of radians; the world turns by the same angle, not by
    // its `f32` rounding (at 1e6 rad that is off by up to 0.03 rad).
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    for yaw in [0.3, -2.0, 1e3 + 0.1, 1e6 + 0.4, -3e7, 1e15] {
        let scene = common::table_with(vec![Object::Box {
            center: [0.1, -0.05],
            size: [0.3, 0.1, 0.08],
            yaw,
        }]);
        let world = World::new(&scene);
        let rays: Vec<_> = edge_points(&scene, &mut rng)
            .into_iter()
            .map(|target| {
                let o = [0.0, 0.0, scene.table.height + 0.4];
                (o, towards(o, target), 2.0)
            })
            .collect();
        check_all(&scene, &world, &rays);
    }
}

#[test]
fn a_batch_of_rays_answers_as_each_ray_alone_and_refuses_what_is_no_ray() {
    let scene = scenes().swap_remove(5);
    let world = World::new(&scene);
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let t = &scene.table;
    let mut origins = Vec::new();
    let mut units = Vec::new();
    let mut directions = Vec::new();
    for _ in 0..300 {
        origins.push([
            t.center[0] + rng.random_range(-0.5..0.5) * t.size[0],
            t.center[1] + rng.random_range(-0.5..0.5) * t.size[1],
            t.height + rng.random_range(0.01..0.3),
        ]);
        let u = unit(&mut rng);
        // Any length: from 1e-200 to 1e200.
        let scale = 10f64.powi(rng.random_range(-200..200));
        units.push(u);
        directions.push(u.map(|c| c * scale));
    }
    let batch = world.cast_rays(&origins, &directions, 3.0).expect("rays");
    assert_eq!(batch.len(), 300);
    let alone = |i: usize, o: [f64; 3]| world.cast(o, units[i], 3.0);
    let same = |a: Option<sogm_sim::world::Hit>, b: Option<sogm_sim::world::Hit>| match (a, b) {
        (Some(a), Some(b)) => a.class == b.class && (a.distance - b.distance).abs() < 1e-5,
        (None, None) => true,
        _ => false,
    };
    for (i, &o) in origins.iter().enumerate() {
        assert!(same(batch[i], alone(i, o)), "ray {i}");
    }
    assert!(batch.iter().filter(|h| h.is_some()).count() > 100); // the upward rays miss
    // One origin for every ray.
    let from_one = world
        .cast_rays(&origins[..1], &directions, 3.0)
        .expect("rays");
    assert_eq!(from_one.len(), 300);
    for (i, &hit) in from_one.iter().enumerate() {
        assert!(same(hit, alone(i, origins[0])), "ray {i} from one origin");
    }
    let o = [origins[0]];
    let d = [[0.0, 0.0, -1.0]];
    for (origins, directions, range) in [
        (&origins[..2], &directions[..3], 3.0),
        (&[[f64::NAN, 0.0, 1.0]][..], &d[..], 3.0),
        (&[[0.0, 2e3, 1.0]][..], &d[..], 3.0),
        (&o[..], &[[0.0; 3]][..], 3.0),
        (&o[..], &[[f64::INFINITY, 0.0, -1.0]][..], 3.0),
        (&o[..], &[[0.0, f64::NAN, -1.0]][..], 3.0),
        (&o[..], &d[..], 0.0),
        (&o[..], &d[..], -1.0),
        (&o[..], &d[..], f64::NAN),
        (&o[..], &d[..], f64::INFINITY),
        (&o[..], &d[..], 2e3),
    ] {
        let err = world
            .cast_rays(origins, directions, range)
            .expect_err("not a ray");
        assert!(
            matches!(err, sogm_sim::SimError::InvalidArgument { .. }),
            "{err}"
        );
    }
}
