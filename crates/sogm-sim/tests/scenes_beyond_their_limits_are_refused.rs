//! Scenes and mapping runs the simulator cannot make sense of are refused with an error,
//! never a panic, a hang or an empty map: infinite or absurdly large scene parameters,
//! and tables whose objects leave the robot nowhere to drive. (Found by the `mapping_run`
//! fuzz target.)
use sogm_sim::SimError;
use sogm_sim::amiro::{AmiroParams, coverage_path};
use sogm_sim::run::{MappingParams, simulate_mapping};
use sogm_sim::scene::{MAX_EXTENT, Object, Scene, SceneParams};

mod common;

#[test]
fn random_scenes_refuse_infinite_parameters() {
    let inf = f64::INFINITY;
    let defaults = SceneParams::default();
    let cases = [
        SceneParams {
            table_size: [1.0, inf],
            ..defaults.clone()
        },
        SceneParams {
            table_size: [inf, inf],
            ..defaults.clone()
        },
        SceneParams {
            table_height: inf,
            ..defaults.clone()
        },
        SceneParams {
            floor_margin: inf,
            ..defaults.clone()
        },
        SceneParams {
            clearance: inf,
            ..defaults.clone()
        },
        SceneParams {
            clearance: f64::NAN,
            ..defaults.clone()
        },
    ];
    for p in cases {
        let got = std::panic::catch_unwind(|| Scene::random(0, &p));
        assert!(
            matches!(got, Ok(Err(SimError::InvalidScene(_)))),
            "{p:?} gave {got:?}"
        );
    }
}

#[test]
fn random_scene_refusals_name_the_parameter_and_what_came() {
    let defaults = SceneParams::default();
    let cases = [
        (
            SceneParams {
                table_size: [1.0, f64::INFINITY],
                ..defaults.clone()
            },
            "table_size: expected side lengths (min, max) with 0 < min <= max <= 100 m, \
             got (1.0, inf)",
        ),
        (
            SceneParams {
                table_size: [1.5, 1.2],
                ..defaults.clone()
            },
            "table_size: expected side lengths (min, max) with 0 < min <= max <= 100 m, \
             got (1.5, 1.2)",
        ),
        (
            SceneParams {
                table_height: 0.05,
                ..defaults.clone()
            },
            "table_height: expected a height in (0.05, 100] m, got 0.05",
        ),
        (
            SceneParams {
                floor_margin: -0.1,
                ..defaults.clone()
            },
            "floor_margin: expected a margin >= 0 m that keeps the floor (the largest table \
             side, 1.8 m, and twice the margin) within 100 m, got -0.1",
        ),
        (
            SceneParams {
                floor_margin: 49.2,
                ..defaults.clone()
            },
            "floor_margin: expected a margin >= 0 m that keeps the floor (the largest table \
             side, 1.8 m, and twice the margin) within 100 m, got 49.2",
        ),
        (
            SceneParams {
                table_height: 1e300,
                ..defaults.clone()
            },
            "table_height: expected a height in (0.05, 100] m, got 1e300",
        ),
        (
            SceneParams {
                clearance: f64::NAN,
                ..defaults.clone()
            },
            "clearance: expected a finite gap >= 0 m, got NaN",
        ),
        (
            SceneParams {
                n_objects: 65,
                ..defaults.clone()
            },
            "n_objects: expected at most 64 objects, got 65",
        ),
    ];
    for (p, said) in cases {
        let err = Scene::random(0, &p).expect_err("out of range");
        assert!(matches!(err, SimError::InvalidScene(_)), "{err:?}");
        assert_eq!(err.to_string(), format!("invalid scene: {said}"));
    }
}

#[test]
fn random_scenes_refuse_tables_beyond_the_largest_extent() {
    for p in [
        SceneParams {
            table_size: [1e228, 1e229],
            n_objects: 0,
            ..SceneParams::default()
        },
        SceneParams {
            table_height: 1e300,
            ..SceneParams::default()
        },
        SceneParams {
            floor_margin: 2.0 * MAX_EXTENT,
            ..SceneParams::default()
        },
    ] {
        assert!(
            matches!(Scene::random(0, &p), Err(SimError::InvalidScene(_))),
            "{p:?}"
        );
    }
    // The largest extent itself is a valid world.
    let p = SceneParams {
        table_size: [1.0, 1.0],
        floor_margin: 0.5 * (MAX_EXTENT - 1.0),
        n_objects: 1,
        ..SceneParams::default()
    };
    let scene = Scene::random(0, &p).expect("a floor of MAX_EXTENT");
    assert!((scene.floor[0] - MAX_EXTENT).abs() < 1e-9);
}

#[test]
fn checks_refuse_infinite_or_huge_heights_and_objects() {
    let mug = |radius: f64, height: f64| Object::Mug {
        center: [0.0, 0.0],
        radius,
        height,
    };
    let mut scenes = Vec::new();
    for height in [f64::INFINITY, 1e300, 2.0 * MAX_EXTENT] {
        let mut s = common::table_with(vec![]);
        s.table.height = height;
        scenes.push(s);
    }
    let mut huge_floor = common::table_with(vec![]);
    huge_floor.floor = [1e300, 3.0];
    scenes.push(huge_floor);
    scenes.push(common::table_with(vec![mug(0.05, f64::INFINITY)]));
    scenes.push(common::table_with(vec![mug(0.05, 1e300)]));
    scenes.push(common::table_with(vec![Object::Box {
        center: [0.0, 0.0],
        size: [0.1, 0.1, 1e300],
        yaw: 0.0,
    }]));
    for scene in scenes {
        assert!(
            matches!(scene.validate(), Err(SimError::InvalidScene(_))),
            "{scene:?}"
        );
        let p = MappingParams {
            resolution: 1e200,
            max_duration: 1.0,
            ..MappingParams::default()
        };
        assert!(simulate_mapping(&scene, &p, &mut |_, _| {}).is_err());
        assert!(Scene::from_json(&scene.to_json()).is_err());
    }
}

#[test]
fn a_table_with_no_free_stretch_is_refused_not_mapped_empty() {
    // A 0.5 m table under one wide mug: every row of the coverage path is blocked.
    let mut scene = common::table_with(vec![Object::Mug {
        center: [0.0, 0.0],
        radius: 0.2,
        height: 0.1,
    }]);
    scene.table.size = [0.5, 0.5];
    scene.validate().expect("the mug is on the table");
    let robot = AmiroParams::default();
    assert!(matches!(
        coverage_path(&scene, &robot, 0.12),
        Err(SimError::UnsafePath(_))
    ));
    let p = MappingParams {
        resolution: 0.02,
        max_duration: 1.0,
        ..MappingParams::default()
    };
    assert!(matches!(
        simulate_mapping(&scene, &p, &mut |_, _| {}),
        Err(SimError::UnsafePath(_))
    ));
    // A smaller mug leaves room: the run maps.
    scene.objects = vec![Object::Mug {
        center: [0.0, 0.0],
        radius: 0.04,
        height: 0.1,
    }];
    let m = simulate_mapping(&scene, &p, &mut |_, _| {}).expect("room to drive");
    assert!(!m.poses.is_empty());
}
