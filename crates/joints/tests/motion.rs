//! The direct classification of a relative motion (`articulate_joints::motion`): synthetic
//! motions with known answers, in metres.

use articulate_joints::motion::Observation;
use articulate_joints::synth::Noise;
use articulate_joints::{classify_path, classify_poses, JointsError, MotionParams, Relation};

/// A handle at `radius` from a hinge at `pivot`, turned from `a0` by `sweep` radians over
/// `frames` samples, with Gaussian noise `sigma` (m) on positions and `sigma_yaw` on yaw.
#[allow(clippy::too_many_arguments)]
fn door(
    pivot: [f64; 2],
    radius: f64,
    a0: f64,
    sweep: f64,
    frames: usize,
    sigma: f64,
    sigma_yaw: f64,
    seed: u64,
) -> Vec<[f64; 3]> {
    let mut n = Noise::new(seed);
    (0..frames)
        .map(|i| {
            let a = a0 + sweep * i as f64 / (frames - 1) as f64;
            [
                pivot[0] + radius * a.cos() + sigma * n.gauss(),
                pivot[1] + radius * a.sin() + sigma * n.gauss(),
                a + 0.3 + sigma_yaw * n.gauss(),
            ]
        })
        .collect()
}

/// A drawer pulled `length` along `dir` at a fixed yaw.
fn drawer(
    dir: f64,
    length: f64,
    frames: usize,
    sigma: f64,
    sigma_yaw: f64,
    seed: u64,
) -> Vec<[f64; 3]> {
    let mut n = Noise::new(seed);
    (0..frames)
        .map(|i| {
            let s = length * i as f64 / (frames - 1) as f64;
            [
                0.3 + s * dir.cos() + sigma * n.gauss(),
                -0.2 + s * dir.sin() + sigma * n.gauss(),
                1.1 + sigma_yaw * n.gauss(),
            ]
        })
        .collect()
}

fn path(poses: &[[f64; 3]]) -> Vec<[f64; 2]> {
    poses.iter().map(|p| [p[0], p[1]]).collect()
}

#[test]
fn doors_are_revolute_with_their_pivot() {
    let params = MotionParams::default();
    for seed in 0..5 {
        let poses = door([0.5, -0.2], 0.4, 0.2, 1.2, 200, 1e-3, 5e-3, seed);
        for fit in [
            classify_poses(&poses, &params).unwrap(),
            classify_path(&path(&poses), &params).unwrap(),
        ] {
            assert_eq!(fit.relation, Relation::Revolute, "{fit:?}");
            assert!(fit.confidence > 0.999);
            assert!(
                (fit.revolute.radius - 0.4).abs() < 3e-3,
                "{}",
                fit.revolute.radius
            );
            let c = fit.revolute.centre;
            assert!(
                (c[0] - 0.5).abs() < 3e-3 && (c[1] + 0.2).abs() < 3e-3,
                "{c:?}"
            );
            assert!((fit.revolute.angle_range_rad - 1.2).abs() < 0.02);
            // The derived noise is the simulated one.
            assert!((fit.noise / 1e-3 - 1.0).abs() < 0.25, "{}", fit.noise);
            assert!(fit.bic_margin > 100.0);
        }
    }
}

#[test]
fn drawers_are_prismatic_along_their_axis() {
    let params = MotionParams::default();
    for seed in 0..5 {
        let poses = drawer(0.7, 0.4, 200, 1e-3, 5e-3, seed);
        let fp = classify_poses(&poses, &params).unwrap();
        let fl = classify_path(&path(&poses), &params).unwrap();
        for fit in [&fp, &fl] {
            assert_eq!(fit.relation, Relation::Prismatic, "{fit:?}");
            let a = fit.prismatic.axis;
            assert!((a[0] - 0.7f64.cos()).abs() < 0.01 && (a[1] - 0.7f64.sin()).abs() < 0.01);
            assert!((fit.prismatic.range - 0.4).abs() < 0.01);
        }
        assert_eq!(fp.observation, Observation::Poses);
        assert_eq!(fl.observation, Observation::Path);
        // The yaw scale is the ratio of the simulated noises.
        let ell = fp.yaw_scale.unwrap();
        assert!((ell / 0.2 - 1.0).abs() < 0.25, "{ell}");
    }
}

#[test]
fn still_is_rigid() {
    let poses = drawer(0.0, 0.0, 100, 1e-3, 5e-3, 3);
    for fit in [
        classify_poses(&poses, &MotionParams::default()).unwrap(),
        classify_path(&path(&poses), &MotionParams::default()).unwrap(),
    ] {
        assert_eq!(fit.relation, Relation::Rigid, "{fit:?}");
        assert!(fit.confidence > 0.999);
    }
}

#[test]
fn scores_follow_the_pipeline_conventions() {
    let poses = door([0.0, 0.0], 0.4, 0.0, 1.0, 50, 1e-3, 5e-3, 1);
    let fit = classify_poses(&poses, &MotionParams::default()).unwrap();
    let p = fit.parameters;
    assert_eq!((p.rigid, p.prismatic, p.revolute, p.free), (3, 53, 54, 150));
    assert_eq!(fit.observations, 150);
    assert!(fit.bic.stationary.is_infinite() && fit.posterior.stationary == 0.0);
    let s2 = fit.noise * fit.noise;
    let ln_n = 150f64.ln();
    let expect = fit.rss.prismatic / s2 + 53.0 * ln_n;
    assert!((fit.bic.prismatic - expect).abs() < 1e-9 * expect);
    let expect = fit.rss.revolute / s2 + 54.0 * ln_n + fit.revolute.prior_penalty;
    assert!((fit.bic.revolute - expect).abs() < 1e-9 * expect);
    let total: f64 = fit.posterior.to_array().iter().sum();
    assert!((total - 1.0).abs() < 1e-12);
    let fit = classify_path(&path(&poses), &MotionParams::default()).unwrap();
    let p = fit.parameters;
    assert_eq!((p.rigid, p.prismatic, p.revolute, p.free), (2, 52, 53, 100));
    assert_eq!(fit.observations, 100);
}

#[test]
fn decisions_do_not_depend_on_the_unit() {
    let poses = door([0.1, 0.0], 0.9, 0.0, 0.25, 80, 2e-3, 4e-3, 9);
    let mm: Vec<[f64; 3]> = poses
        .iter()
        .map(|p| [1e3 * p[0], 1e3 * p[1], p[2]])
        .collect();
    for (a, b) in [
        (
            classify_poses(&poses, &MotionParams::default()).unwrap(),
            classify_poses(&mm, &MotionParams::default()).unwrap(),
        ),
        (
            classify_path(&path(&poses), &MotionParams::default()).unwrap(),
            classify_path(&path(&mm), &MotionParams::default()).unwrap(),
        ),
    ] {
        assert_eq!(a.relation, b.relation);
        assert!((a.bic_margin - b.bic_margin).abs() < 1e-6 * a.bic_margin.max(1.0));
        assert!((1e3 * a.revolute.radius / b.revolute.radius - 1.0).abs() < 1e-6);
        assert!((1e3 * a.noise / b.noise - 1.0).abs() < 1e-9);
    }
}

#[test]
fn a_straight_arc_is_a_slide() {
    // A 10 m radius swept over 5 cm: sagitta 31 µm, far below the 1 mm noise; the turn, 0.005 rad
    // at the yaw scale (about 0.2 m), is 1 mm, below 3σ.
    let a0 = std::f64::consts::FRAC_PI_2 - 0.0025;
    let poses = door([0.0, -10.0], 10.0, a0, 0.005, 100, 1e-3, 5e-3, 4);
    for fit in [
        classify_path(&path(&poses), &MotionParams::default()).unwrap(),
        classify_poses(&poses, &MotionParams::default()).unwrap(),
    ] {
        assert_eq!(fit.relation, Relation::Prismatic, "{fit:?}");
        assert!(fit.straight_arc.is_some(), "{fit:?}");
        assert_eq!(fit.posterior.revolute, 0.0);
        assert!(fit.note.starts_with("revolute set aside"));
    }
}

#[test]
fn a_fixed_noise_is_used() {
    let poses = door([0.0, 0.0], 0.4, 0.0, 1.0, 50, 1e-3, 5e-3, 2);
    let params = MotionParams {
        noise: Some(0.01),
        ..MotionParams::default()
    };
    let fit = classify_path(&path(&poses), &params).unwrap();
    assert_eq!(fit.noise, 0.01);
}

#[test]
fn bad_input_is_an_error() {
    let p = MotionParams::default();
    let short = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
    assert!(matches!(
        classify_path(&short, &p),
        Err(JointsError::InvalidInput(_))
    ));
    let nan = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, f64::NAN, 0.0],
        [3.0, 0.0, 0.0],
    ];
    let e = classify_poses(&nan, &p).unwrap_err().to_string();
    assert!(e.contains("sample 2"), "{e}");
    let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.1]];
    for bad in [
        MotionParams {
            noise: Some(0.0),
            ..p.clone()
        },
        MotionParams {
            penalty: f64::NAN,
            ..p.clone()
        },
        MotionParams {
            pivot_prior_scale: -1.0,
            ..p.clone()
        },
        MotionParams {
            max_iterations: 0,
            ..p.clone()
        },
    ] {
        assert!(matches!(
            classify_path(&line, &bad),
            Err(JointsError::BadParams(_))
        ));
    }
    // Exact data (zero residual) still gives a decision.
    let exact: Vec<[f64; 2]> = (0..10).map(|i| [i as f64, 2.0 * i as f64]).collect();
    let fit = classify_path(&exact, &p).unwrap();
    assert_eq!(fit.relation, Relation::Prismatic);
    let same = [[1.0, 1.0]; 6];
    let fit = classify_path(&same, &p).unwrap();
    assert_eq!(fit.relation, Relation::Rigid);
    assert!((0.0..=1.0).contains(&fit.confidence), "{fit:?}");
    let still = [[1.0, 1.0, 0.5]; 6];
    let fit = classify_poses(&still, &p).unwrap();
    assert_eq!(fit.relation, Relation::Rigid);
    assert!((0.0..=1.0).contains(&fit.confidence), "{fit:?}");
}
