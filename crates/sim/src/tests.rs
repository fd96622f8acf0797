//! Crate-level tests: determinism, truth consistency, motion, texture, push API, I/O.

use super::*;
use image::RgbImage;

/// Exploration frames per test recording where the exact count does not matter.
const SHORT: usize = 12;

fn paper_spec(name: &str) -> SceneSpec {
    SceneSpec::paper(name).unwrap()
}

fn grey(img: &RgbImage) -> Vec<f64> {
    img.pixels()
        .map(|p| (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0)
        .collect()
}

/// Shi–Tomasi corners: local maxima (5×5) of the structure tensor's smaller eigenvalue over a
/// 5×5 window of central-difference gradients, at least `threshold` (grey² per px²).
fn corners(img: &RgbImage, threshold: f64) -> Vec<(usize, usize, f64)> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let g = grey(img);
    let mut gx = vec![0.0; w * h];
    let mut gy = vec![0.0; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            gx[y * w + x] = (g[y * w + x + 1] - g[y * w + x - 1]) * 0.5;
            gy[y * w + x] = (g[(y + 1) * w + x] - g[(y - 1) * w + x]) * 0.5;
        }
    }
    let mut lam = vec![0.0; w * h];
    for y in 3..h - 3 {
        for x in 3..w - 3 {
            let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
            for dy in -2i64..=2 {
                for dx in -2i64..=2 {
                    let i = (y as i64 + dy) as usize * w + (x as i64 + dx) as usize;
                    a += gx[i] * gx[i];
                    b += gx[i] * gy[i];
                    c += gy[i] * gy[i];
                }
            }
            let (a, b, c) = (a / 25.0, b / 25.0, c / 25.0);
            lam[y * w + x] = (a + c) * 0.5 - (((a - c) * 0.5).powi(2) + b * b).sqrt();
        }
    }
    let mut out = Vec::new();
    for y in 5..h - 5 {
        for x in 5..w - 5 {
            let v = lam[y * w + x];
            if v < threshold {
                continue;
            }
            let mut is_max = true;
            'n: for dy in -2i64..=2 {
                for dx in -2i64..=2 {
                    let u = lam[(y as i64 + dy) as usize * w + (x as i64 + dx) as usize];
                    if u > v || (u == v && (dy, dx) < (0, 0)) {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                out.push((x, y, v));
            }
        }
    }
    out
}

/// Link-interior test: the link is visible at the point and 3 px around it.
fn interior(truth: &GroundTruth, frame: usize, link: usize, x: f64, y: f64) -> bool {
    [(0.0, 0.0), (3.0, 0.0), (-3.0, 0.0), (0.0, 3.0), (0.0, -3.0)]
        .iter()
        .all(|(dx, dy)| truth.link_at(frame, x + dx, y + dy) == Some(link))
}

#[test]
fn same_seed_same_frames_for_any_thread_count() {
    let mut spec = paper_spec("scissors");
    spec.frames = SHORT;
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let a = one.install(|| simulate(&spec, 42).unwrap());
    let b = three.install(|| simulate(&spec, 42).unwrap());
    assert_eq!(a.truth, b.truth);
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        assert!(
            fa.as_raw() == fb.as_raw(),
            "frames differ between thread counts"
        );
    }
    let c = simulate(&spec, 43).unwrap();
    assert_ne!(
        a.frames[0].as_raw(),
        c.frames[0].as_raw(),
        "different seeds should differ"
    );
    // The stateful scene tells the same story.
    let mut scene = Scene::new(&spec, 42).unwrap();
    assert_eq!(scene.explore_truth().unwrap(), a.truth);
    assert!(scene.render_frame(SHORT - 1).unwrap().as_raw() == a.frames[SHORT - 1].as_raw());
}

/// A dark two-link test object with white disk markers on both links.
fn marker_object() -> (ObjectSpec, [Point; 2]) {
    let dark = |v: f32| Material::Solid { color: [v, v, v] };
    let white = Material::Solid {
        color: [250.0, 250.0, 250.0],
    };
    let markers = [[-40.0, 0.0], [60.0, 2.0]];
    let object = ObjectSpec {
        name: "markers".into(),
        links: vec![
            LinkSpec::new(
                "base",
                0,
                vec![
                    Part::new(vec![rect(-60.0, -16.0, 60.0, 16.0)], dark(40.0)),
                    Part::new(vec![circle(markers[0], 3.5, 32)], white.clone()),
                ],
            ),
            LinkSpec::new(
                "arm",
                1,
                vec![
                    Part::new(vec![rect(-6.0, -9.0, 85.0, 9.0)], dark(55.0)),
                    Part::new(vec![circle(markers[1], 3.5, 32)], white),
                ],
            ),
        ],
        joints: vec![JointSpec {
            name: "hinge".into(),
            kind: JointKind::Revolute,
            parent: 0,
            child: 1,
            parent_from_joint: Pose2::new(50.0, 0.0, 0.0),
            limits: [-1.5, 1.5],
        }],
        texture_seed: 9,
    };
    (object, markers)
}

/// Brightness-weighted centroid of the marker near `guess`.
fn marker_centroid(img: &RgbImage, guess: Point) -> Point {
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    let (gx, gy) = (guess[0].round() as i64, guess[1].round() as i64);
    for y in gy - 6..=gy + 6 {
        for x in gx - 6..=gx + 6 {
            let inside_window = (x as f64 - guess[0]).hypot(y as f64 - guess[1]) <= 5.5;
            if !inside_window
                || x < 0
                || y < 0
                || x >= img.width() as i64
                || y >= img.height() as i64
            {
                continue;
            }
            let v = img.get_pixel(x as u32, y as u32)[0] as f64;
            // The links around the marker are darker than 70.
            let wgt = (v - 70.0).max(0.0);
            sx += wgt * x as f64;
            sy += wgt * y as f64;
            sw += wgt;
        }
    }
    [sx / sw, sy / sw]
}

#[test]
fn markers_appear_where_the_truth_says() {
    for camera_motion in [false, true] {
        let (object, markers) = marker_object();
        let mut spec = SceneSpec::new(vec![object]);
        spec.nuisances = Nuisances {
            camera_motion,
            blur: true,
            ..Nuisances::none()
        };
        spec.frames = 24;
        let rec = simulate(&spec, 5).unwrap();
        let truth = &rec.truth;
        let mut worst: f64 = 0.0;
        for (link, marker) in markers.iter().enumerate() {
            let p0 = truth.links[link].poses[0].apply(*marker);
            for (k, frame) in rec.frames.iter().enumerate() {
                let expected = truth.link_point_in_frame(link, p0, k).unwrap();
                let found = marker_centroid(frame, expected);
                worst = worst.max((found[0] - expected[0]).hypot(found[1] - expected[1]));
            }
            let last = truth
                .link_point_in_frame(link, p0, spec.frames - 1)
                .unwrap();
            assert!(
                (last[0] - p0[0]).hypot(last[1] - p0[1]) > 5.0,
                "marker {link} hardly moved"
            );
        }
        assert!(
            worst < 0.15,
            "marker off by {worst} px (camera motion {camera_motion})"
        );
        if camera_motion {
            let last = truth.background[spec.frames - 1];
            assert!(last != Pose2::IDENTITY && truth.background[0] == Pose2::IDENTITY);
        }
    }
}

/// Largest displacement of `link`'s outline vertices between frame 0 and any frame, measured in
/// the frame of `reference` (None: the image).
fn max_relative_motion(truth: &GroundTruth, link: usize, reference: Option<usize>) -> f64 {
    let l = &truth.links[link];
    let rel = |k: usize| match reference {
        Some(r) => truth.links[r].poses[k].inverse().compose(&l.poses[k]),
        None => l.poses[k],
    };
    let (r0, mut best) = (rel(0), 0.0f64);
    for k in 1..truth.frame_count {
        let rk = rel(k);
        for v in l.parts.iter().flatten().flatten() {
            let (a, b) = (r0.apply(*v), rk.apply(*v));
            best = best.max((a[0] - b[0]).hypot(a[1] - b[1]));
        }
    }
    best
}

#[test]
fn later_pushes_move_every_joint_again() {
    let mut spec = paper_spec("toy");
    spec.motion.pushes = 2;
    spec.frames = 2 * DEFAULT_FRAMES;
    for seed in 0..4 {
        let mut scene = Scene::new(&spec, seed).unwrap();
        let truth = scene.explore_truth().unwrap();
        for j in &truth.joints {
            let v = &j.values;
            let (mid, end) = (v[spec.frames / 2], v[spec.frames - 1]);
            assert!(
                (end - mid).abs() > 0.05,
                "seed {seed}: joint {} does not move in the second push",
                j.name
            );
            assert!(v
                .iter()
                .all(|q| *q >= j.limits[0] - 1e-9 && *q <= j.limits[1] + 1e-9));
        }
    }
    // The paper scenes are explored by one push.
    assert_eq!(paper_spec("toy").motion.pushes, 1);
}

#[test]
fn every_link_moves_relative_to_table_and_neighbours() {
    for name in PAPER_OBJECTS {
        for seed in 0..6 {
            let spec = paper_spec(name);
            let mut scene = Scene::new(&spec, seed).unwrap();
            let truth = scene.explore_truth().unwrap();
            assert_eq!(truth.frame_count, spec.frames);
            for link in 0..truth.links.len() {
                let m = max_relative_motion(&truth, link, None);
                assert!(
                    m >= 10.0,
                    "{name} seed {seed}: link {link} moves only {m:.1} px relative to the table"
                );
                for n in truth.neighbours(link) {
                    let r = max_relative_motion(&truth, link, Some(n));
                    assert!(
                        r >= 10.0,
                        "{name} seed {seed}: link {link} moves only {r:.1} px relative to link {n}"
                    );
                }
            }
            for j in &truth.joints {
                let travel = j
                    .values
                    .iter()
                    .fold(0.0f64, |m, v| m.max((v - j.values[0]).abs()));
                let min = match j.kind {
                    JointKind::Revolute => 20f64.to_radians() - 1e-9,
                    JointKind::Prismatic => 25.0 - 1e-9,
                };
                assert!(
                    travel >= min,
                    "{name} seed {seed}: joint {} moves only {travel}",
                    j.name
                );
                assert!(j
                    .values
                    .iter()
                    .all(|v| *v >= j.limits[0] - 1e-9 && *v <= j.limits[1] + 1e-9));
            }
            // Moderate motion (KLT can follow) and the object stays in view.
            let mut fastest: f64 = 0.0;
            for l in &truth.links {
                for k in 1..truth.frame_count {
                    for v in l.parts.iter().flatten().flatten() {
                        let (a, b) = (l.poses[k - 1].apply(*v), l.poses[k].apply(*v));
                        fastest = fastest.max((a[0] - b[0]).hypot(a[1] - b[1]));
                        assert!(
                            b[0] >= 0.0 && b[1] >= 0.0 && b[0] <= 640.0 && b[1] <= 480.0,
                            "{name} seed {seed} leaves the view"
                        );
                    }
                }
            }
            assert!(
                fastest < 6.5,
                "{name} seed {seed}: a point moves {fastest:.1} px in one frame"
            );
            // The fingertip is out of view at frame 0 and on the pushed link mid-push.
            let m0 = &truth.manipulators[0][0];
            assert!(m0.tip[0] < -5.0 || m0.tip[1] < -5.0 || m0.tip[0] > 645.0 || m0.tip[1] > 485.0);
            let mid = &truth.manipulators[truth.frame_count / 2][0];
            let link = mid.pushed_link.unwrap();
            let local = truth.links[link].poses[truth.frame_count / 2]
                .inverse()
                .apply(mid.tip);
            assert!(
                truth.links[link].contains_local(local),
                "{name} seed {seed}: fingertip off the link"
            );
        }
    }
}

#[test]
fn truth_points_stay_on_their_link() {
    let mut spec = paper_spec("toy");
    spec.frames = 30;
    let mut scene = Scene::new(&spec, 11).unwrap();
    let truth = scene.explore_truth().unwrap();
    let (mut agree, mut total) = (0, 0);
    for y in (0..480).step_by(7) {
        for x in (0..640).step_by(7) {
            let (xf, yf) = (x as f64, y as f64);
            let Some(link) = truth.link_at(0, xf, yf) else {
                continue;
            };
            if !interior(&truth, 0, link, xf, yf) {
                continue;
            }
            for k in [10, 20, 29] {
                let q = truth.track_point(0, [xf, yf], k).unwrap();
                match truth.body_at(k, q[0], q[1]) {
                    Body::Link(l) if l == link => agree += 1,
                    Body::Link(l) => assert!(
                        truth.draw_order.iter().position(|&d| d == l)
                            > truth.draw_order.iter().position(|&d| d == link)
                    ),
                    Body::Manipulator => {}
                    Body::Table => panic!("a point of link {link} fell on the table"),
                }
                total += 1;
            }
        }
    }
    assert!(total > 300 && agree * 10 > total * 8, "{agree} of {total}");
    // Table points stay put without camera motion.
    let q = truth.track_point(0, [1.0, 1.0], 29).unwrap();
    assert_eq!(q, [1.0, 1.0]);
}

/// The `count` strongest corners at least `min_distance` apart (like goodFeaturesToTrack).
fn best_corners(img: &RgbImage, count: usize, min_distance: f64) -> Vec<(usize, usize, f64)> {
    let mut sorted = corners(img, 1.0);
    sorted.sort_by(|a, b| b.2.total_cmp(&a.2));
    let mut chosen: Vec<(usize, usize, f64)> = Vec::new();
    for c in sorted {
        if chosen.len() >= count {
            break;
        }
        let far = |d: &(usize, usize, f64)| {
            (d.0 as f64 - c.0 as f64).hypot(d.1 as f64 - c.1 as f64) >= min_distance
        };
        if chosen.iter().all(far) {
            chosen.push(c);
        }
    }
    chosen
}

#[test]
fn every_link_has_enough_corners() {
    for name in PAPER_OBJECTS {
        for (nuisances, label) in [
            (Nuisances::none(), "clean"),
            (
                Nuisances {
                    manipulator: false,
                    ..Nuisances::default()
                },
                "default",
            ),
        ] {
            let mut spec = paper_spec(name);
            spec.nuisances = nuisances;
            let scene = Scene::new(&spec, 3).unwrap();
            let truth = scene.truth();
            let img = scene.render_current();
            // Corners on the link's surface (1.5 px inside its outline).
            let mut per_link = vec![0usize; truth.links.len()];
            let mut table = 0;
            for &(x, y, _) in &corners(&img, 10.0) {
                let (x, y) = (x as f64, y as f64);
                match truth.link_at(0, x, y) {
                    Some(l) => {
                        let around = [(1.5, 0.0), (-1.5, 0.0), (0.0, 1.5), (0.0, -1.5)];
                        if around
                            .iter()
                            .all(|(dx, dy)| truth.link_at(0, x + dx, y + dy) == Some(l))
                        {
                            per_link[l] += 1;
                        }
                    }
                    None => table += 1,
                }
            }
            // And among the image's 500 best features, as a KLT tracker would pick them.
            let mut best_per_link = vec![0usize; truth.links.len()];
            for &(x, y, _) in &best_corners(&img, 500, 7.0) {
                if let Some(l) = truth.link_at(0, x as f64, y as f64) {
                    best_per_link[l] += 1;
                }
            }
            eprintln!("{name} ({label}): corners per link {per_link:?}, among the best 500 {best_per_link:?}, table {table}");
            for l in 0..truth.links.len() {
                assert!(
                    per_link[l] >= 10,
                    "{name} ({label}): link {l} has only {} corners",
                    per_link[l]
                );
                assert!(
                    best_per_link[l] >= 8,
                    "{name} ({label}): link {l} has only {} of the best 500 features",
                    best_per_link[l]
                );
            }
            assert!(table >= 300, "{name} ({label}): only {table} table corners");
        }
    }
}

#[test]
fn push_turns_a_revolute_joint_by_lever_rule() {
    let spec = paper_spec("scissors");
    for seed in 0..4 {
        let mut scene = Scene::new(&spec, seed).unwrap();
        let q0 = scene.joint_value(0).unwrap();
        let base0 = scene.link_pose(0).unwrap();
        let pose = scene.link_pose(1).unwrap();
        let contact = pose.apply([55.0, -3.0]);
        let lever = [contact[0] - pose.x, contact[1] - pose.y];
        let r = lever[0].hypot(lever[1]);
        // Push perpendicular to the lever, opening unless nearly fully open.
        let sign = if q0 < 1.2 { 1.0 } else { -1.0 };
        let dir = [-lever[1] * sign, lever[0] * sign];
        let length = 20.0;
        let frames = scene.push(1, contact, dir, length, 12).unwrap();
        assert_eq!(frames.len(), 12);
        assert_eq!(scene.frame_count(), 13);
        let nominal = sign * length / r;
        let actual = scene.joint_value(0).unwrap() - q0;
        let rel = (actual - nominal).abs() / nominal.abs();
        assert!(
            actual * nominal > 0.0 && (0.04..0.16).contains(&rel),
            "seed {seed}: nominal {nominal}, actual {actual}"
        );
        let base1 = scene.link_pose(0).unwrap();
        assert!(
            (base1.x - base0.x).hypot(base1.y - base0.y) < 2.5
                && (base1.theta - base0.theta).abs() < 0.02
        );
        // The fingertip rests on the contact point, which moved with the link.
        let tip = scene.manipulator_tip().unwrap();
        let now = scene.truth();
        assert_eq!(now.link_at(now.frame_count - 1, tip[0], tip[1]), None);
        assert_eq!(now.link_under(now.frame_count - 1, tip[0], tip[1]), Some(1));
        let moved = scene.link_pose(1).unwrap().apply([55.0, -3.0]);
        assert!((tip[0] - moved[0]).hypot(tip[1] - moved[1]) < 1e-6);
        // A huge push stops at the limit.
        let pose = scene.link_pose(1).unwrap();
        let contact = pose.apply([55.0, -3.0]);
        let lever = [contact[0] - pose.x, contact[1] - pose.y];
        scene
            .push(1, contact, [-lever[1], lever[0]], 1000.0, 6)
            .unwrap();
        assert_eq!(
            scene.joint_value(0).unwrap(),
            spec.objects[0].joints[0].limits[1]
        );
        let truth = scene.truth();
        assert_eq!(truth.frame_count, 19);
        assert_eq!(truth.joints[0].values.len(), 19);
    }
}

#[test]
fn closed_loop_reaches_a_right_angle() {
    for name in ["scissors", "shears", "pliers", "stapler"] {
        let spec = paper_spec(name);
        let mut scene = Scene::new(&spec, 21).unwrap();
        scene.explore_truth().unwrap();
        let target = std::f64::consts::FRAC_PI_2;
        for _ in 0..6 {
            let q = scene.joint_value(0).unwrap();
            if (q - target).abs() < 0.01 {
                break;
            }
            let pose = scene.link_pose(1).unwrap();
            let local = truth_contact(&spec.objects[0]);
            let contact = pose.apply(local);
            let lever = [contact[0] - pose.x, contact[1] - pose.y];
            let r = lever[0].hypot(lever[1]);
            let turn = target - q;
            scene
                .push(
                    1,
                    contact,
                    [-lever[1] * turn.signum(), lever[0] * turn.signum()],
                    turn.abs() * r,
                    8,
                )
                .unwrap();
        }
        let q = scene.joint_value(0).unwrap();
        assert!((q - target).abs() < 0.01, "{name}: ended at {q}");
    }
}

/// A point well inside the moving link of a one-joint tool, away from the pivot.
fn truth_contact(object: &ObjectSpec) -> Point {
    let link = &object.links[1];
    let far = link.vertices().fold([0.0, 0.0], |b: Point, v| {
        if v[0].hypot(v[1]) > b[0].hypot(b[1]) {
            v
        } else {
            b
        }
    });
    for t in (2..=7).rev() {
        let p = [far[0] * t as f64 / 10.0, far[1] * t as f64 / 10.0];
        if link.signed_distance(p) < -2.0 {
            return p;
        }
    }
    panic!("no contact point on {}", object.name);
}

#[test]
fn push_slides_a_prismatic_joint_and_moves_a_base() {
    let spec = paper_spec("toy");
    let mut scene = Scene::new(&spec, 2).unwrap();
    let q0 = scene.joint_value(0).unwrap();
    let block = scene.link_pose(1).unwrap();
    let axis = block.rotate([1.0, 0.0]);
    let sign = if q0 > 0.0 { -1.0 } else { 1.0 };
    let before = scene.joint_values(0).unwrap().to_vec();
    scene
        .push(
            1,
            block.apply([10.0, -10.0]),
            [axis[0] * sign, axis[1] * sign],
            30.0,
            10,
        )
        .unwrap();
    let after = scene.joint_values(0).unwrap().to_vec();
    let moved = after[0] - q0;
    assert!(
        moved * sign > 0.0 && ((moved.abs() - 30.0).abs() / 30.0) < 0.16,
        "slid {moved}"
    );
    assert_eq!(before[1..], after[1..], "other joints stay put");
    // Pushing the board slides the whole toy.
    let board = scene.link_pose(0).unwrap();
    scene
        .push(0, board.apply([0.0, 0.0]), [1.0, 0.0], 25.0, 10)
        .unwrap();
    let board1 = scene.link_pose(0).unwrap();
    assert!(((board1.x - board.x) - 25.0).abs() < 25.0 * 0.16 + 1e-9);
    assert_eq!(scene.joint_values(0).unwrap(), after.as_slice());
    let out = scene.withdraw(5);
    assert_eq!(out.len(), 5);
    assert!(scene.manipulator_tip().is_none());
    assert_eq!(scene.wait(2).len(), 2);
    assert!(scene.push(99, [0.0, 0.0], [1.0, 0.0], 1.0, 1).is_err());
    assert!(scene.push(0, [0.0, 0.0], [0.0, 0.0], 1.0, 1).is_err());
}

#[test]
fn two_objects_share_a_scene() {
    let mut spec = SceneSpec::new(vec![
        paper_object("scissors").unwrap(),
        paper_object("pliers").unwrap(),
    ]);
    spec.frames = 40;
    let mut scene = Scene::new(&spec, 8).unwrap();
    let truth = scene.explore_truth().unwrap();
    assert_eq!(truth.objects.len(), 2);
    assert_eq!((truth.links.len(), truth.joints.len()), (4, 2));
    assert_eq!(truth.objects[1].links, vec![2, 3]);
    assert_eq!(truth.manipulators[20].len(), 2);
    for link in 0..4 {
        assert!(max_relative_motion(&truth, link, None) > 8.0);
    }
    // Both objects are visible in frame 0.
    let mut seen = [false; 4];
    for y in (0..480).step_by(3) {
        for x in (0..640).step_by(3) {
            if let Some(l) = truth.link_at(0, x as f64, y as f64) {
                seen[l] = true;
            }
        }
    }
    assert!(seen.iter().all(|&s| s), "{seen:?}");
    assert_eq!(scene.render_frame(20).unwrap().dimensions(), (640, 480));
}

#[test]
fn nuisances_show() {
    let mut spec = paper_spec("stapler");
    spec.frames = 2;
    let scene = Scene::new(&spec, 4).unwrap();
    let img = scene.render_current();
    let saturated = img
        .pixels()
        .filter(|p| p[0] == 255 && p[1] == 255 && p[2] == 255)
        .count();
    assert!(
        saturated > 20,
        "highlights should saturate, got {saturated} white pixels"
    );
    let clean_spec = SceneSpec {
        nuisances: Nuisances {
            highlights: false,
            lighting_drift: false,
            ..Nuisances::default()
        },
        ..spec.clone()
    };
    let noisy = Scene::new(&clean_spec, 4).unwrap().render_current();
    let quiet_spec = SceneSpec {
        nuisances: Nuisances {
            sensor_noise: false,
            ..clean_spec.nuisances
        },
        ..spec
    };
    let quiet = Scene::new(&quiet_spec, 4).unwrap().render_current();
    let (mut s, mut s2, mut n) = (0.0, 0.0, 0.0);
    for (a, b) in noisy.as_raw().iter().zip(quiet.as_raw()) {
        if *b > 5 && *b < 250 {
            let d = *a as f64 - *b as f64;
            s += d;
            s2 += d * d;
            n += 1.0;
        }
    }
    let sd = (s2 / n - (s / n).powi(2)).sqrt();
    assert!((sd - 2.0).abs() < 0.3, "noise sd {sd}");
}

#[test]
fn recording_round_trips_through_disk() {
    let mut spec = paper_spec("pliers");
    spec.width = 400;
    spec.height = 300;
    spec.frames = 3;
    let rec = simulate(&spec, 1).unwrap();
    let dir = std::env::temp_dir().join(format!("articulate-sim-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    write_recording(&rec, &dir).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        vec![
            "frame_0000.png",
            "frame_0001.png",
            "frame_0002.png",
            "truth.json"
        ]
    );
    let truth = read_truth(&dir.join(TRUTH_FILE)).unwrap();
    assert_eq!(truth, rec.truth);
    let frame = image::open(dir.join(frame_file_name(2))).unwrap().to_rgb8();
    assert!(frame.as_raw() == rec.frames[2].as_raw());
    std::fs::remove_dir_all(&dir).unwrap();
    // I/O failures are errors naming the path, not panics.
    let blocked = std::env::temp_dir().join(format!("articulate-sim-file-{}", std::process::id()));
    std::fs::write(&blocked, b"x").unwrap();
    let err = write_recording(&rec, &blocked.join("sub")).unwrap_err();
    assert!(err.to_string().contains("articulate-sim-file"), "{err}");
    std::fs::remove_file(&blocked).unwrap();
    assert!(read_truth(&dir.join("missing.json")).is_err());
}

#[test]
fn invalid_specs_are_rejected() {
    assert!(simulate(&SceneSpec::default(), 0).is_err());
    let mut bad = paper_object("scissors").unwrap();
    bad.joints[0].child = 0;
    assert!(simulate(&SceneSpec::new(vec![bad]), 0).is_err());
    let mut cyclic = paper_object("toy").unwrap();
    cyclic.joints[0].parent = 3;
    assert!(matches!(
        simulate(&SceneSpec::new(vec![cyclic]), 0),
        Err(SimError::InvalidSpec(_))
    ));
    let spec: SceneSpec =
        serde_json::from_str(r#"{"width": 320, "height": 240, "frames": 3, "objects": []}"#)
            .unwrap();
    assert_eq!(spec.nuisances, Nuisances::default());
}
