//! Mapping runs with sensor, robot or sensor-model settings that are not finite or out of
//! range are refused up front with an error that names the setting: never a map silently
//! emptied by an infinite noise, a run that never ends because the robot cannot move, or
//! a grid poisoned by a NaN log-odds.
use sogm_sim::SimError;
use sogm_sim::amiro::{AmiroParams, coverage_path, follow, follow_for};
use sogm_sim::ism::IsmParams;
use sogm_sim::run::{MappingParams, simulate_mapping};
use sogm_sim::scene::{Scene, SceneParams};
use sogm_sim::sensors::{CameraParams, LaserParams};
use sogm_sim::world::MAX_REACH;

/// A short run on a small scene, so that an accepted setting costs little.
fn short_run() -> MappingParams {
    MappingParams {
        resolution: 0.02,
        max_duration: 2.0,
        ..MappingParams::default()
    }
}

fn scene() -> Scene {
    let params = SceneParams {
        n_objects: 2,
        ..SceneParams::default()
    };
    Scene::random(5, &params).expect("scene")
}

/// The name the error gives to the refused setting.
fn refused_as(p: &MappingParams) -> String {
    match simulate_mapping(&scene(), p, &mut |_, _| {}) {
        Err(SimError::InvalidArgument { argument, .. }) => argument.to_string(),
        Err(SimError::Grid(e)) => format!("grid: {e}"),
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("accepted {p:?}"),
    }
}

#[test]
fn the_defaults_and_the_limits_themselves_are_accepted() {
    let s = scene();
    let mut p = short_run();
    simulate_mapping(&s, &p, &mut |_, _| {}).expect("defaults");
    p.laser.range_max = MAX_REACH;
    p.camera.range = MAX_REACH;
    p.camera_calibration_error = [MAX_REACH, -MAX_REACH];
    p.laser.noise = 0.0;
    p.camera.blur = 0.0;
    p.robot.safety_margin = 0.0;
    simulate_mapping(&s, &p, &mut |_, _| {}).expect("limits");
}

/// The name under which a short run is refused after `set` changes its settings.
fn refused_after(set: impl FnOnce(&mut MappingParams)) -> String {
    let mut p = short_run();
    set(&mut p);
    refused_as(&p)
}

/// A change of a run's settings.
type Setting = fn(&mut MappingParams);

/// A setting's name and a change that puts a value into it.
type NamedField<T> = (&'static str, fn(&mut T, f64));

/// A setting's name and a change that puts it out of range.
type NamedChange<T> = (&'static str, fn(&mut T));

/// Values no finite setting may take.
const NOT_FINITE: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

/// Checks that a run is refused under each field's own name whenever the field is not
/// finite, and for every `out_of_range` change.
fn refuses_each<T>(
    part: fn(&mut MappingParams) -> &mut T,
    fields: &[NamedField<T>],
    out_of_range: &[NamedChange<T>],
) {
    for (name, set) in fields {
        for v in NOT_FINITE {
            let why = refused_after(|p| set(part(p), v));
            assert_eq!(why, *name, "{v}");
        }
    }
    for (name, set) in out_of_range {
        assert_eq!(refused_after(|p| set(part(p))), *name);
    }
}

#[test]
fn laser_settings_that_are_not_finite_or_out_of_range_are_refused_by_name() {
    refuses_each::<LaserParams>(
        |p| &mut p.laser,
        &[
            ("laser.noise", |l, v| l.noise = v),
            ("laser.fov", |l, v| l.fov = v),
            ("laser.range_min", |l, v| l.range_min = v),
            ("laser.range_max", |l, v| l.range_max = v),
            ("laser.height", |l, v| l.height = v),
            ("laser.pitch", |l, v| l.pitch = v),
            ("laser.forward", |l, v| l.forward = v),
        ],
        &[
            ("laser.range_max", |l| l.range_max = 2.0 * MAX_REACH),
            ("laser.height", |l| l.height = 2.0 * MAX_REACH),
            ("laser.noise", |l| l.noise = -0.01),
            ("laser.beams", |l| l.beams = 0),
        ],
    );
}

#[test]
fn camera_settings_that_are_not_finite_or_out_of_range_are_refused_by_name() {
    refuses_each::<CameraParams>(
        |p| &mut p.camera,
        &[
            ("camera.hfov", |c, v| c.hfov = v),
            ("camera.vfov", |c, v| c.vfov = v),
            ("camera.tilt", |c, v| c.tilt = v),
            ("camera.height", |c, v| c.height = v),
            ("camera.range", |c, v| c.range = v),
            ("camera.blur", |c, v| c.blur = v),
            ("camera.hit_rate", |c, v| c.hit_rate = v),
            ("camera.false_positive_rate", |c, v| {
                c.false_positive_rate = v
            }),
        ],
        // ray counts whose product overflows, a field of view past straight down and up
        &[
            ("camera.rays", |c| c.rays = [usize::MAX, 2]),
            ("camera.vfov", |c| c.vfov = 4.0),
            ("camera.hit_rate", |c| c.hit_rate = 1.5),
        ],
    );
}

#[test]
fn a_refused_setting_is_told_with_what_it_must_be_and_what_it_was() {
    let mut p = short_run();
    p.camera.hit_rate = 1.5;
    let said = simulate_mapping(&scene(), &p, &mut |_, _| {})
        .expect_err("refused")
        .to_string();
    assert_eq!(
        said,
        "invalid camera.hit_rate: expected a probability in [0, 1], got 1.5"
    );
}

#[test]
fn a_calibration_error_that_is_not_finite_is_refused() {
    for e in [
        [f64::INFINITY, 0.0],
        [0.0, f64::NAN],
        [2.0 * MAX_REACH, 0.0],
    ] {
        let why = refused_after(|p| p.camera_calibration_error = e);
        assert_eq!(why, "camera_calibration_error", "{e:?}");
    }
}

#[test]
fn a_robot_that_cannot_move_is_refused_even_without_a_time_limit() {
    // Without a time limit, a robot that never turns would follow its path for ever.
    let cases: Vec<NamedChange<AmiroParams>> = vec![
        ("robot.max_turn_rate", |r| r.max_turn_rate = 0.0),
        ("robot.max_speed", |r| r.max_speed = 0.0),
        ("robot.max_speed", |r| r.max_speed = f64::NAN),
        ("robot.max_speed", |r| r.max_speed = f64::INFINITY),
        ("robot.diameter", |r| r.diameter = -0.1),
        ("robot.wheel_separation", |r| r.wheel_separation = f64::NAN),
        ("robot.height", |r| r.height = 0.0),
        ("robot.safety_margin", |r| r.safety_margin = f64::INFINITY),
    ];
    for (k, (name, set)) in cases.iter().enumerate() {
        let mut p = MappingParams {
            max_duration: f64::INFINITY,
            ..short_run()
        };
        set(&mut p.robot);
        assert_eq!(refused_as(&p), *name, "case {k}");
        assert!(coverage_path(&scene(), &p.robot, 0.12).is_err(), "case {k}");
        let path = [[0.0, 0.0], [0.0, 0.3], [0.3, 0.3]];
        assert!(follow(&p.robot, &path, 0.1).is_err(), "case {k}");
    }
}

#[test]
fn following_a_path_refuses_time_steps_and_waypoints_it_cannot_drive() {
    let robot = AmiroParams::default();
    let path = [[0.0, 0.0], [0.3, 0.0]];
    for dt in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert!(follow_for(&robot, &path, dt, 10).is_err(), "dt {dt}");
    }
    for far in [f64::INFINITY, f64::NAN, 2.0 * MAX_REACH] {
        let err = follow(&robot, &[[0.0, 0.0], [far, 0.0]], 0.1).expect_err("refused");
        assert!(err.to_string().contains("index 1"), "{err}");
    }
    // what is accepted drives to the last waypoint
    let poses = follow(&robot, &path, 0.1).expect("valid");
    let last = poses.last().expect("poses");
    assert!((last.x - 0.3).abs() < 1e-9 && last.y.abs() < 1e-12);
}

#[test]
fn sensor_models_that_are_not_finite_are_refused() {
    let pairs: Vec<fn(&mut IsmParams)> = vec![
        |m| m.obstacle.0 = f32::NAN,
        |m| m.corner.1 = f32::INFINITY,
        |m| m.anomaly.0 = -f32::INFINITY,
    ];
    for (k, set) in pairs.iter().enumerate() {
        let why = refused_after(|p| set(&mut p.ism));
        assert!(why.starts_with("grid: "), "case {k}: {why}");
    }
    let cases: Vec<NamedChange<IsmParams>> = vec![
        ("ism.obstacle_height", |m| m.obstacle_height = f64::NAN),
        ("ism.corner_jump", |m| m.corner_jump = -0.05),
        ("ism.corner_jump", |m| m.corner_jump = f64::INFINITY),
    ];
    for (name, set) in cases {
        assert_eq!(refused_after(|p| set(&mut p.ism)), name);
    }
}

#[test]
fn run_settings_out_of_range_are_refused_by_name() {
    let cases: Vec<(Setting, &str)> = vec![
        (|p| p.rate = 0.0, "rate"),
        (|p| p.rate = 1e6, "rate"),
        (|p| p.rate = f64::NAN, "rate"),
        (|p| p.max_duration = -1.0, "max_duration"),
        (|p| p.max_duration = f64::NAN, "max_duration"),
        (|p| p.odometry_noise = f64::INFINITY, "odometry_noise"),
        (|p| p.odometry_noise = -0.1, "odometry_noise"),
        (|p| p.heading_noise = f64::NAN, "heading_noise"),
    ];
    for (set, name) in cases {
        assert_eq!(refused_after(set), name);
    }
}

#[test]
fn a_resolution_too_fine_for_the_floor_and_a_bad_row_spacing_are_named() {
    // 1 µm cells over a 2.6 m floor would be 10^13 values: refused as the resolution,
    // not as an anonymous grid that is too large.
    assert_eq!(refused_after(|p| p.resolution = 1e-6), "resolution");
    assert_eq!(refused_after(|p| p.resolution = 5e-324), "resolution");
    for spacing in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-9] {
        assert_eq!(refused_after(|p| p.row_spacing = spacing), "row_spacing");
    }
    let mut p = short_run();
    p.resolution = 1e-6;
    let message = simulate_mapping(&scene(), &p, &mut |_, _| {})
        .expect_err("too fine")
        .to_string();
    assert!(message.starts_with("invalid resolution: "), "{message}");
    assert!(message.contains("larger than the limit"), "{message}");
}
