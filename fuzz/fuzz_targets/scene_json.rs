//! Scene files: any text is refused with an error or read into a scene that writes back
//! to the same scene, builds its colliders, answers ray casts inside their range and
//! rasterises its ground truth. Never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sogm_sim::run::{scene_geometry, truth_raster};
use sogm_sim::scene::Scene;
use sogm_sim::world::World;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(scene) = Scene::from_json(text) else {
        return;
    };
    assert_eq!(
        Scene::from_json(&scene.to_json()).expect("a written scene reads"),
        scene
    );
    let world = World::new(&scene);
    let c = scene.table.center;
    for (i, dir) in [
        [0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.6, 0.8, -0.1],
        [0.0, -1.0, 0.0],
    ]
    .into_iter()
    .enumerate()
    {
        let origin = [c[0], c[1], 0.05 + 0.5 * i as f64];
        if let Some(hit) = world.cast(origin, dir, 10.0) {
            assert!((0.0..=10.0).contains(&hit.distance), "{hit:?}");
            assert!(hit.class <= 2);
        }
    }
    // A coarse raster, so that a legitimately large floor stays small here.
    if let Ok(g) = scene_geometry(&scene, 0.25)
        && g.n_cells() <= 1 << 22
    {
        let truth = truth_raster(&scene, &g);
        assert_eq!(truth.len(), g.n_cells());
        assert!(truth.iter().all(|&class| class <= 2));
    }
});
