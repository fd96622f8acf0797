//! The ways to name frames and where to look in them, on `articulate-track` and `articulate run`:
//! a file-name pattern (`'frames/*.png'`, natural order), `--frames A..B` on `articulate run` as
//! on the tracker, a y4m stream on stdin, `--roi x,y,w,h` (detection inside a rectangle,
//! coordinates of the whole frame) and `--mask PNG` (nonzero pixels ignored: nothing detected
//! there, a feature tracked onto one is lost).

mod common;

use std::path::Path;

use articulate_traj::{ReadTracks, Status, TrackSet};
use common::{assert_ok, read_json, run, scissors_frames, temp_dir};

fn read(path: &Path) -> ReadTracks {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    articulate_traj::read_tracks(&mut &bytes[..], "test").expect("tracks")
}

fn track(args: &[&str]) -> TrackSet {
    let dir = temp_dir(&format!("inputs-track-{}", common::unique()));
    let out = dir.join("t.tracks");
    let mut a: Vec<&str> = args.to_vec();
    a.extend(["-o", out.to_str().unwrap()]);
    assert_ok(
        &run("articulate-track", &a, None),
        &format!("articulate-track {args:?}"),
    );
    let t = read(&out).tracks;
    std::fs::remove_dir_all(&dir).ok();
    t
}

/// The first frame's positions of a track set.
fn starts(t: &TrackSet) -> Vec<[f32; 2]> {
    t.tracks
        .iter()
        .filter(|t| t.first_frame == 0)
        .map(|t| t.positions[0])
        .collect()
}

#[test]
fn a_pattern_reads_the_matching_frames_in_natural_order() {
    let frames = scissors_frames();
    let dir = temp_dir("inputs-pattern");
    // The frames renamed without zero padding (`f1.png` ... `f60.png`: plain order would put
    // f10 before f2), with decoys the pattern must leave out.
    let mut n = 0;
    for k in 0.. {
        let src = frames.join(articulate_sim::frame_file_name(k));
        if !src.exists() {
            break;
        }
        std::fs::copy(&src, dir.join(format!("f{}.png", k + 1))).unwrap();
        n += 1;
    }
    assert!(n >= 20, "{n} frames");
    common::flat_png(&dir.join("g1.png"), 32, 24, 128);
    std::fs::write(dir.join("f_notes.txt"), "not a frame").unwrap();
    let pattern = format!("{}/f*.png", dir.display());
    let from_pattern = track(&[&pattern, "--no-focus"]);
    let from_folder = track(&[frames.to_str().unwrap(), "--no-focus"]);
    assert_eq!(from_pattern.frames as usize, n);
    assert_eq!(from_pattern.tracks, from_folder.tracks);
    assert_eq!(from_pattern.header.source, pattern);
    // `?` is one character: f1.png .. f9.png, the first nine frames.
    let nine = track(&[&format!("{}/f?.png", dir.display()), "--no-focus"]);
    let range = track(&[frames.to_str().unwrap(), "--no-focus", "--frames", "0..9"]);
    assert_eq!(nine.frames, 9);
    assert_eq!(nine.tracks, range.tracks);
    // `articulate run` takes the same pattern and gives the model of the folder.
    let model = |input: &str| {
        let out = dir.join(format!("m{}.json", common::unique()));
        assert_ok(
            &run(
                "articulate",
                &["run", input, "-o", out.to_str().unwrap()],
                None,
            ),
            "articulate run",
        );
        let v: serde_json::Value = read_json(&out);
        v
    };
    let (a, b) = (model(&pattern), model(frames.to_str().unwrap()));
    assert_eq!(a["joints"], b["joints"]);
    assert_eq!(a["bodies"], b["bodies"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_frames_is_a_range_as_in_the_tracker() {
    let frames = scissors_frames();
    let dir = temp_dir("inputs-run-range");
    let keep = dir.join("keep");
    let model = dir.join("model.json");
    let o = run(
        "articulate",
        &[
            "run",
            frames.to_str().unwrap(),
            "--frames",
            "10..40",
            "-o",
            model.to_str().unwrap(),
            "--keep",
            keep.to_str().unwrap(),
            "--overlay",
            dir.join("overlay.png").to_str().unwrap(),
        ],
        None,
    );
    assert_ok(&o, "articulate run --frames 10..40");
    let kept = read(&keep.join("tracks.bin")).tracks;
    assert_eq!(kept.frames, 30);
    assert!(kept.header.source.ends_with("[frames 10..40]"));
    // The same tracks as the tracker's on the same range.
    let tracked = track(&[frames.to_str().unwrap(), "--frames", "10..40"]);
    assert_eq!(kept.tracks, tracked.tracks);
    let v: serde_json::Value = read_json(&model);
    assert_eq!(v["frames"], 30);
    assert!(dir.join("overlay.png").is_file());
    // render takes the same range: frame 0 of the scene is frame 10 of the folder.
    let o = run(
        "articulate",
        &[
            "render",
            frames.to_str().unwrap(),
            "--frames",
            "10..40",
            "--joints",
            keep.join("joints.bin").to_str().unwrap(),
            "--frame",
            "0",
            "-o",
            dir.join("render.png").to_str().unwrap(),
        ],
        None,
    );
    assert_ok(&o, "articulate render --frames 10..40");
    // Malformed ranges are usage errors, a range past the end bad input; nothing is written.
    for (range, code) in [("40..10", 2), ("x..3", 2), ("100..", 1)] {
        let out = dir.join("bad.json");
        let o = run(
            "articulate",
            &[
                "run",
                frames.to_str().unwrap(),
                "--frames",
                range,
                "-o",
                out.to_str().unwrap(),
            ],
            None,
        );
        assert_eq!(o.status.code(), Some(code), "{range}");
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The scissors frames as a grey y4m stream.
fn y4m(frames: &Path) -> Vec<u8> {
    let mut out = Vec::new();
    for k in 0.. {
        let p = frames.join(articulate_sim::frame_file_name(k));
        if !p.exists() {
            break;
        }
        let img = image::open(&p).unwrap().to_luma8();
        if k == 0 {
            out.extend(
                format!("YUV4MPEG2 W{} H{} F30:1 Cmono\n", img.width(), img.height()).bytes(),
            );
        }
        out.extend(b"FRAME\n");
        out.extend(img.as_raw());
    }
    out
}

#[test]
fn run_reads_y4m_files_and_stdin() {
    let frames = scissors_frames();
    let dir = temp_dir("inputs-y4m");
    let stream = y4m(frames);
    let file = dir.join("clip.y4m");
    std::fs::write(&file, &stream).unwrap();
    let from_stdin = dir.join("stdin.json");
    let o = run(
        "articulate",
        &[
            "run",
            "-",
            "-o",
            from_stdin.to_str().unwrap(),
            "--overlay",
            dir.join("stdin.png").to_str().unwrap(),
        ],
        Some(&stream),
    );
    assert_ok(&o, "articulate run - (y4m on stdin)");
    assert!(dir.join("stdin.png").is_file(), "the overlay of a stream");
    let from_file = dir.join("file.json");
    let o = run(
        "articulate",
        &[
            "run",
            file.to_str().unwrap(),
            "--frames",
            "5..",
            "-o",
            from_file.to_str().unwrap(),
        ],
        None,
    );
    assert_ok(&o, "articulate run clip.y4m");
    let frames_of = |p: &Path| {
        let v: serde_json::Value = read_json(p);
        v["frames"].as_u64().unwrap()
    };
    let n = read_frame_count(frames);
    assert_eq!(frames_of(&from_stdin), n);
    assert_eq!(frames_of(&from_file), n - 5);
    std::fs::remove_dir_all(&dir).ok();
}

fn read_frame_count(frames: &Path) -> u64 {
    (0..)
        .take_while(|&k| frames.join(articulate_sim::frame_file_name(k)).exists())
        .count() as u64
}

#[test]
fn roi_detects_inside_the_rectangle_in_frame_coordinates() {
    let frames = scissors_frames();
    let f = frames.to_str().unwrap();
    let (x, y, w, h) = (120u32, 60u32, 300u32, 220u32);
    let roi = format!("{x},{y},{w},{h}");
    let inside = |p: [f32; 2]| {
        p[0] >= x as f32 && p[0] < (x + w) as f32 && p[1] >= y as f32 && p[1] < (y + h) as f32
    };
    for focus in [true, false] {
        let mut args = vec![f, "--roi", &roi];
        if !focus {
            args.push("--no-focus");
        }
        let t = track(&args);
        assert!(t.tracks.len() > 50, "{} features", t.tracks.len());
        // Every feature, of the first pass and of the focus pass, starts inside.
        for tr in &t.tracks {
            assert!(
                inside(tr.positions[0]),
                "feature {} at {:?}",
                tr.id,
                tr.positions[0]
            );
        }
        if focus {
            let first_pass = track(&[f, "--roi", &roi, "--no-focus"]);
            assert!(
                t.tracks.len() > first_pass.tracks.len(),
                "the focus pass added features"
            );
        }
    }
    // Coordinates are the frame's: a detection in the rectangle of the cropped frame's best
    // corners is also one of the whole frame's (same pixel, not shifted by the rectangle's
    // origin).
    let all = starts(&track(&[f, "--no-focus", "--max-features", "2000"]));
    let roi_starts = starts(&track(&[f, "--no-focus", "--roi", &roi]));
    let common_points = roi_starts.iter().filter(|p| all.contains(p)).count();
    assert!(
        common_points * 2 > roi_starts.len(),
        "{common_points} of {} ROI features are whole-frame detections",
        roi_starts.len()
    );
    // `articulate run --roi` around the scissors still finds their pivot.
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(frames.join(articulate_sim::TRUTH_FILE)).unwrap(),
    )
    .unwrap();
    let pivot = [
        truth["joints"][0]["position"][0].as_f64().unwrap(),
        truth["joints"][0]["position"][1].as_f64().unwrap(),
    ];
    let dir = temp_dir("inputs-roi-run");
    let model = dir.join("m.json");
    let (rx, ry) = ((pivot[0] - 200.0).max(0.0), (pivot[1] - 150.0).max(0.0));
    let roi = format!(
        "{},{},{},{}",
        rx as u32,
        ry as u32,
        (400.0f64).min(640.0 - rx) as u32,
        (300.0f64).min(480.0 - ry) as u32
    );
    assert_ok(
        &run(
            "articulate",
            &["run", f, "--roi", &roi, "-o", model.to_str().unwrap()],
            None,
        ),
        "articulate run --roi",
    );
    let v: serde_json::Value = read_json(&model);
    let near = v["joints"].as_array().unwrap().iter().any(|j| {
        j["kind"] == "revolute"
            && (j["position"][0].as_f64().unwrap() - pivot[0])
                .hypot(j["position"][1].as_f64().unwrap() - pivot[1])
                < 5.0
    });
    assert!(
        near,
        "no revolute joint near the pivot {pivot:?} with --roi {roi}: {}",
        v["joints"]
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Write a grey PNG where `ignored(x, y)` pixels are 255 and the rest 0.
fn mask_png(path: &Path, w: u32, h: u32, ignored: impl Fn(u32, u32) -> bool) {
    image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([if ignored(x, y) { 255 } else { 0 }])
    })
    .save(path)
    .unwrap();
}

#[test]
fn mask_keeps_features_off_ignored_pixels_and_loses_those_that_enter_them() {
    let frames = scissors_frames();
    let f = frames.to_str().unwrap();
    let dir = temp_dir("inputs-mask");
    // Where features go: the unmasked run's features that moved more than 12 px; the mask is a
    // disc of 4 px around each one's last position (away from where it started).
    let free = track(&[f, "--no-focus"]);
    let last = free.frames - 1;
    let ends: Vec<[f32; 2]> = free
        .tracks
        .iter()
        .filter(|t| t.first_frame == 0 && t.end.is_none())
        .filter_map(|t| {
            let (a, b) = (t.positions[0], t.positions[t.positions.len() - 1]);
            ((b[0] - a[0]).hypot(b[1] - a[1]) > 12.0).then_some(b)
        })
        .collect();
    assert!(ends.len() >= 5, "{} features moved", ends.len());
    let r = 4.0f32;
    let ignored = |x: u32, y: u32| {
        ends.iter()
            .any(|e| (x as f32 - e[0]).hypot(y as f32 - e[1]) <= r)
    };
    let mask = dir.join("mask.png");
    mask_png(&mask, free.header.width, free.header.height, ignored);
    let on_mask = |p: [f32; 2]| ignored(p[0].round() as u32, p[1].round() as u32);
    for focus in [false, true] {
        let mut args = vec![f, "--mask", mask.to_str().unwrap()];
        if !focus {
            args.push("--no-focus");
        }
        let t = track(&args);
        let mut lost = 0;
        for tr in &t.tracks {
            assert!(
                !on_mask(tr.positions[0]),
                "feature {} detected on the mask",
                tr.id
            );
            // A feature is never tracked on a masked pixel.
            for p in &tr.positions {
                assert!(
                    !on_mask(*p),
                    "feature {} tracked onto the mask at {p:?}",
                    tr.id
                );
            }
            if matches!(tr.end, Some((_, Status::OutOfView))) {
                lost += 1;
            }
        }
        let free_lost = free
            .tracks
            .iter()
            .filter(|t| matches!(t.end, Some((_, Status::OutOfView))))
            .count();
        assert!(
            lost > free_lost,
            "masked features are lost (out of view): {lost}, {free_lost} without the mask"
        );
        assert!(t
            .tracks
            .iter()
            .any(|tr| tr.end.is_none() && tr.last_frame() == last));
    }
    // `articulate run --mask` runs through the pipeline.
    let model = dir.join("m.json");
    assert_ok(
        &run(
            "articulate",
            &[
                "run",
                f,
                "--mask",
                mask.to_str().unwrap(),
                "-o",
                model.to_str().unwrap(),
            ],
            None,
        ),
        "articulate run --mask",
    );
    assert!(model.is_file());
    std::fs::remove_dir_all(&dir).ok();
}
