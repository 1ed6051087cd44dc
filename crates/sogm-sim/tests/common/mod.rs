//! Scenes shared by the simulator's integration tests.
use sogm_sim::scene::{Object, Scene, Table};

/// A 1.2 m x 0.8 m table, 0.72 m high, centred on a 3 m x 3 m floor without walls,
/// carrying `objects`.
pub fn table_with(objects: Vec<Object>) -> Scene {
    Scene {
        floor: [3.0, 3.0],
        walls: false,
        table: Table {
            center: [0.0, 0.0],
            size: [1.2, 0.8],
            height: 0.72,
            thickness: 0.03,
        },
        objects,
    }
}
