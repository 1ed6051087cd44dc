//! The rapier world of any scene that passes its check (a table anywhere up to the scene
//! limit, objects of any valid size and any finite yaw, walls or none) against the
//! analytic ray tracer of the scene's solids that the integration tests use
//! (`crates/sogm-sim/tests/common/ray_oracle.rs`): rays from anywhere around the table,
//! and rays aimed at the edges, corners and rims of every solid, one by one and again in
//! a batch with directions of any length. Each hit must lie between the solids grown and
//! shrunk by a tenth of a millimetre, on a solid of its class; a miss only where no
//! shrunk solid lies in range.
#![no_main]

#[path = "../../crates/sogm-sim/tests/common/ray_oracle.rs"]
mod ray_oracle;

use libfuzzer_sys::fuzz_target;
use ray_oracle::{check_cast, solids};
use sogm_fuzz::{byte, numbers};
use sogm_sim::scene::{Object, Scene, Table};
use sogm_sim::world::World;

/// `[0, 1)` from any number.
fn fraction(raw: f64) -> f64 {
    if raw.is_finite() {
        raw.abs().fract()
    } else {
        0.5
    }
}

/// A raw number, or (selected by `mode`) a sensible one scaled by a fraction of it.
fn pick(mode: u8, raw: f64, sensible: f64) -> f64 {
    if mode % 4 == 0 {
        raw
    } else {
        sensible * (0.2 + 2.0 * fraction(raw))
    }
}

/// SplitMix64: the rays' numbers once the input's are used up.
struct Stream(u64);

impl Stream {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fuzz_target!(|data: &[u8]| {
    let (flags, modes, n_objects) = (byte(data, 0), byte(data, 1), byte(data, 2) as usize % 9);
    let mut next = numbers(data, 4, 0.3);
    let size = [pick(modes, next(), 1.0), pick(modes >> 1, next(), 0.8)];
    let table = Table {
        center: [
            pick(modes >> 2, next(), 0.5),
            pick(modes >> 2, next(), -0.5),
        ],
        size,
        height: pick(modes >> 3, next(), 0.7),
        thickness: pick(modes >> 4, next(), 0.03),
    };
    let margin = pick(modes >> 5, next(), 0.5);
    let mut objects = Vec::new();
    for i in 0..n_objects {
        let center = [
            table.center[0] + (fraction(next()) - 0.5) * size[0],
            table.center[1] + (fraction(next()) - 0.5) * size[1],
        ];
        let m = byte(data, 3) >> (i % 4);
        let dims = [
            pick(m, next(), 0.05),
            pick(m >> 1, next(), 0.08),
            pick(m >> 2, next(), 0.1),
        ];
        let yaw = next();
        objects.push(match (byte(data, 3) as usize + i) % 3 {
            0 => Object::Mug {
                center,
                radius: dims[0],
                height: dims[2],
            },
            1 => Object::Box {
                center,
                size: dims,
                yaw,
            },
            _ => Object::Book {
                center,
                size: [dims[0], dims[1], 0.2 * dims[2]],
                yaw,
            },
        });
    }
    let scene = Scene {
        floor: [size[0] + margin, size[1] + margin],
        walls: flags & 1 == 1,
        table,
        objects,
    };
    if scene.validate().is_err() {
        return;
    }
    let world = World::new(&scene);
    let solids = solids(&scene);
    let t = &scene.table;
    let mut stream = Stream(u64::from_le_bytes(
        [0, 1, 2, 3, 4, 5, 6, 7].map(|i| byte(data, i)),
    ));
    let reach = [0.5 * scene.floor[0] + 0.5, 0.5 * scene.floor[1] + 0.5];
    let mut batch = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..64 {
        let mut u = || stream.unit();
        let origin = [
            t.center[0] + (2.0 * u() - 1.0) * reach[0],
            t.center[1] + (2.0 * u() - 1.0) * reach[1],
            (1.3 * t.height + 0.3) * u(),
        ];
        let dir = if u() < 0.5 {
            // Somewhere.
            [2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0]
        } else {
            // At an edge, a corner or a rim, give or take rounding.
            let s = &solids[((u() * solids.len() as f64) as usize).min(solids.len() - 1)];
            let target = s.edge_point([u(), u(), u()]);
            [0, 1, 2].map(|k| target[k] + 2e-5 * (2.0 * u() - 1.0) - origin[k])
        };
        let n = dir.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(n > 1e-9) {
            continue;
        }
        let dir = dir.map(|x| x / n);
        let range = 0.01 + 3.0 * (t.height + t.size[0].max(t.size[1])) * u();
        let hit = world.cast(origin, dir, range);
        if let Err(e) = check_cast(&solids, hit, origin, dir, range, 1e-4) {
            panic!("ray from {origin:?} along {dir:?} up to {range} m in {scene:?}: {e}");
        }
        // The same ray again in a batch, its direction of any length from 1e-300 to
        // 1e300.
        let scale = 10f64.powi((u() * 600.0) as i32 - 300);
        batch.0.push(origin);
        batch.1.push(dir.map(|x| x * scale));
        batch.2.push(dir);
    }
    let (origins, scaled, units) = batch;
    let range = 2.0 * (t.height + t.size[0].max(t.size[1]));
    let hits = world
        .cast_rays(&origins, &scaled, range)
        .expect("rays of finite, non-zero directions from the scene's surroundings");
    assert_eq!(hits.len(), origins.len());
    for ((hit, o), d) in hits.into_iter().zip(origins).zip(units) {
        if let Err(e) = check_cast(&solids, hit, o, d, range, 1e-4) {
            panic!("batch ray from {o:?} along {d:?} up to {range} m in {scene:?}: {e}");
        }
    }
});
