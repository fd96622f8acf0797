//! Joint-type decisions on real trajectories: the Sturm et al. articulation logs in
//! `../shared/data/external/sturm_articulation_logs` (not in a fresh clone: that test then skips,
//! saying so). Held to what `cargo run --release -p articulate --example sturm` measures (see
//! docs/results.md): every door, cabinet, dishwasher and microwave revolute but one short cabinet
//! opening, with the radii the upstream README reports; about half of the drawers prismatic (the
//! others are bowed paths fitted by circles of metres of radius). The counts are floors: a better
//! classifier raises them. The reader's error handling and the projection are tested on
//! synthetic input, always.

use std::path::Path;

use articulate::sturm::{self, Label, NoiseRule};
use articulate_joints::{classify_poses, MotionParams, Relation};

#[test]
fn bad_lines_are_errors_naming_file_and_line() {
    let cases = [
        (
            "1 2 3\n4 5\n",
            "f.log:2:",
            "2 columns, the file's first line has 3",
        ),
        ("\n1 2 3 4 5\n", "f.log:2:", "5 columns: expected 3"),
        (
            "1 2 3\n1 NaN 3\n",
            "f.log:2:",
            "column 2: 'NaN' is not a finite number",
        ),
        (
            "1 2 3\n\n1 2 inf\n",
            "f.log:3:",
            "column 3: 'inf' is not a finite number",
        ),
        ("1 2 x3\n", "f.log:1:", "column 3: 'x3' is not a number"),
        ("1 2 3 0 0 0 0\n", "f.log:1:", "the quaternion is zero"),
        ("\n\n", "f.log", "no samples"),
    ];
    for (text, place, what) in cases {
        let e = sturm::parse_log(text, "f.log").unwrap_err().to_string();
        assert!(e.starts_with(place) && e.contains(what), "{text:?}: {e}");
    }
    // Through a file: the message names the path.
    let dir = std::env::temp_dir().join(format!("articulate-sturm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.log");
    std::fs::write(&file, "0 0 0\n0 0 0\n0 0\n").unwrap();
    let e = sturm::read_log(&file).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:3:", file.display())), "{e}");
    let e = sturm::read_log(&dir.join("missing.log"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.log"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
    // Good lines of every layout.
    let log = sturm::parse_log("1 2 3 0 0 0 2 0.4 0.5\n1 2 3 0 0 0 1 0.4 0.5\n", "g").unwrap();
    assert_eq!(log.columns, 9);
    assert_eq!(log.orientations.unwrap()[0], [0.0, 0.0, 0.0, 1.0]);
}

/// Rotation matrix about the unit axis `n` by `a`, applied to `v` (Rodrigues).
fn rotate(n: [f64; 3], a: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = a.sin_cos();
    let d = n[0] * v[0] + n[1] * v[1] + n[2] * v[2];
    let x = [
        n[1] * v[2] - n[2] * v[1],
        n[2] * v[0] - n[0] * v[2],
        n[0] * v[1] - n[1] * v[0],
    ];
    [0, 1, 2].map(|k| v[k] * c + x[k] * s + n[k] * d * (1.0 - c))
}

#[test]
fn projection_gives_consistent_planar_poses() {
    // A door turning 70° about a tilted hinge axis through (0.2, −0.1, 1.5), its marker 0.45 m
    // from the hinge, in a sensor frame where the door is seen at an angle; the marker's frame is
    // tilted against the door by a fixed rotation. Quaternion of a rotation `a` about `n`.
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / l)
    };
    let axis = norm([0.2, 0.9, -0.3]);
    let hinge = [0.2, -0.1, 1.5];
    let arm = {
        // Perpendicular to the axis.
        let t = norm([1.0, 0.0, 0.5]);
        let d = t[0] * axis[0] + t[1] * axis[1] + t[2] * axis[2];
        norm([0, 1, 2].map(|k| t[k] - d * axis[k]))
    };
    let quat = |n: [f64; 3], a: f64| {
        let (s, c) = (a / 2.0).sin_cos();
        [n[0] * s, n[1] * s, n[2] * s, c]
    };
    let mul = |p: [f64; 4], q: [f64; 4]| {
        let [x1, y1, z1, w1] = p;
        let [x2, y2, z2, w2] = q;
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    };
    let tilt = quat(norm([1.0, -2.0, 0.5]), 0.8);
    let mut text = String::new();
    for i in 0..40 {
        let a = 1.2 * i as f64 / 39.0;
        let p = rotate(axis, a, arm.map(|c| 0.45 * c));
        let q = mul(quat(axis, a), tilt);
        text.push_str(&format!(
            "{} {} {} {} {} {} {}\n",
            hinge[0] + p[0],
            hinge[1] + p[1],
            hinge[2] + p[2],
            q[0],
            q[1],
            q[2],
            q[3]
        ));
    }
    let log = sturm::parse_log(&text, "door").unwrap();
    let planar = sturm::project(&log);
    let n = planar.basis[2];
    let along = (n[0] * axis[0] + n[1] * axis[1] + n[2] * axis[2]).abs();
    assert!((along - 1.0).abs() < 1e-9, "normal {n:?}");
    assert!(planar.spread[2] < 1e-9);
    let yaw = planar.yaw.as_ref().unwrap();
    assert!((yaw[39].abs() - 1.2).abs() < 1e-9, "{}", yaw[39]);
    // Positions and yaw turn the same way: the pose revolute model fits exactly.
    let poses: Vec<[f64; 3]> = planar
        .positions
        .iter()
        .zip(yaw)
        .map(|(p, &a)| [p[0], p[1], a])
        .collect();
    let fit = classify_poses(&poses, &MotionParams::default()).unwrap();
    assert_eq!(fit.relation, Relation::Revolute);
    assert!((fit.revolute.radius - 0.45).abs() < 1e-6, "{fit:?}");
    assert!(fit.revolute.rms < 1e-9);
}

/// A labelled set: name, decisions measured to agree with the label (a floor), files, and the
/// range of the median fitted radius of its revolute decisions (metres).
type Measured = (&'static str, usize, usize, Option<(f64, f64)>);

const MEASURED: &[Measured] = &[
    ("articulation_models/data/door.txt", 1, 1, None),
    ("articulation_models/data/drawer.txt", 1, 1, None),
    ("cabinet_one", 10, 10, Some((0.36, 0.42))),
    ("cabinet_two", 9, 10, None),
    ("drawer_one", 4, 10, None),
    ("mechanisms_iros_2010/dishwasher", 8, 8, Some((0.64, 0.67))),
    ("mechanisms_iros_2010/drawer", 5, 8, None),
    ("mechanisms_iros_2010/left_door", 7, 7, Some((0.33, 0.36))),
    ("mechanisms_iros_2010/right_door", 7, 7, Some((0.37, 0.40))),
    ("microwave", 2, 2, None),
    ("second_set/dishwasher", 7, 7, Some((0.64, 0.67))),
    ("second_set/drawer", 5, 8, None),
    ("second_set/left_door", 7, 7, Some((0.33, 0.36))),
    ("second_set/right_door", 7, 7, Some((0.37, 0.40))),
    ("second_set/sliding_cabinet", 3, 8, None),
];

#[test]
fn sturm_articulation_logs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/external/sturm_articulation_logs");
    if !root.is_dir() {
        eprintln!(
            "skipped: {} is absent (real data lives outside the repository)",
            root.display()
        );
        return;
    }
    let results =
        sturm::evaluate_all(&root, &MotionParams::default(), NoiseRule::BestFit).expect("evaluate");
    let rows = sturm::summarize(&results);
    for &(set, floor, files, radius) in MEASURED {
        let r = rows
            .iter()
            .find(|r| r.set == set)
            .unwrap_or_else(|| panic!("no set {set}"));
        assert_eq!(r.files, files, "{set}");
        let correct = r.correct.expect("labelled");
        assert!(
            correct >= floor,
            "{set}: {correct}/{files} agree with the label {}, measured {floor}",
            r.label.name()
        );
        if let Some((lo, hi)) = radius {
            let m = r.median_radius.expect("revolute decisions");
            assert!((lo..=hi).contains(&m), "{set}: median radius {m:.3} m");
        }
    }
    // Every labelled real set is in the list above.
    for r in &rows {
        if matches!(r.label, Label::Prismatic | Label::Revolute) {
            assert!(
                MEASURED.iter().any(|m| m.0 == r.set),
                "unexpected set {}",
                r.set
            );
        }
    }
    // Revolute sets: all but one of 52 distinct files.
    let distinct = |label: Label| {
        results
            .iter()
            .filter(|r| r.copy_of.is_none() && r.label == label)
            .collect::<Vec<_>>()
    };
    let rev = distinct(Label::Revolute);
    let ok = rev
        .iter()
        .filter(|r| r.fit.relation == Relation::Revolute)
        .count();
    assert_eq!(rev.len(), 52);
    assert!(ok >= 51, "{ok}/52 revolute");
    let pri = distinct(Label::Prismatic);
    let ok = pri
        .iter()
        .filter(|r| r.fit.relation == Relation::Prismatic)
        .count();
    assert_eq!(pri.len(), 27);
    assert!(ok >= 13, "{ok}/27 prismatic");
    // The kitchen's marker poses (unlabelled): doors and drawers, positions alone agreeing.
    let kitchen = rows.iter().find(|r| r.set == "kitchen").expect("kitchen");
    assert_eq!((kitchen.files, kitchen.test), (23, "poses"));
    assert_eq!(kitchen.prismatic + kitchen.revolute, 23);
    assert!(kitchen.path_agrees.unwrap() >= 22);
    // Every decision is a joint or no motion, with a probability.
    for r in &results {
        assert!(
            matches!(
                r.fit.relation,
                Relation::Revolute | Relation::Prismatic | Relation::Rigid
            ),
            "{}: {:?}",
            r.file,
            r.fit.relation
        );
        assert!((0.0..=1.0).contains(&r.fit.confidence));
    }
}
