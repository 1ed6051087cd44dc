//! W-SIM, the ray-casting part: laser scans from poses all over the table of a scene with
//! 20 objects, one thread; prints rays per second (and a JSON line).
//!
//! `cargo run --release -p sogm-sim --example ray_throughput`

use rand::SeedableRng;
use sogm_sim::amiro::Pose;
use sogm_sim::scene::{Scene, SceneParams};
use sogm_sim::sensors::LaserParams;
use sogm_sim::texture::SurfaceTexture;
use sogm_sim::world::World;
use std::time::Instant;

fn main() -> Result<(), sogm_sim::SimError> {
    let params = SceneParams {
        n_objects: 20,
        table_size: [1.8, 2.2],
        clearance: 0.1,
        ..SceneParams::default()
    };
    let scene = Scene::random(0, &params)?;
    let world = World::new(&scene);
    let laser = LaserParams::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let texture = SurfaceTexture::default();
    let h = scene.table.height;
    let t = &scene.table;
    let poses: Vec<Pose> = (0..400)
        .map(|i| {
            let f = i as f64 / 400.0;
            Pose {
                x: t.center[0] + 0.4 * t.size[0] * (7.0 * f).sin(),
                y: t.center[1] + 0.4 * t.size[1] * (5.0 * f).cos(),
                yaw: 13.0 * f,
            }
        })
        .collect();
    // Warm up, then time.
    let _ = laser.scan(&world, poses[0], h, &texture, &mut rng);
    let start = Instant::now();
    let mut rays = 0usize;
    let mut hits = 0usize;
    for &pose in &poses {
        let beams = laser.scan(&world, pose, h, &texture, &mut rng);
        rays += beams.len();
        hits += beams.iter().filter(|b| b.hit.is_some()).count();
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{} objects: {rays} rays ({hits} returns) in {secs:.3} s = {:.2} M rays/s on one thread",
        scene.objects.len(),
        rays as f64 / secs / 1e6
    );
    println!(
        "{{\"workload\": \"W-SIM rays\", \"objects\": {}, \"rays_per_second\": {}}}",
        scene.objects.len(),
        rays as f64 / secs
    );
    Ok(())
}
