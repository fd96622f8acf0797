//! `articulate render --rrd` (built with `--features rerun`): a learned scene as a Rerun
//! recording. Not in the default build, so not in `cargo test --workspace`; run with
//! `cargo test --release -p articulate --features rerun --test rrd`.
#![cfg(feature = "rerun")]

mod common;

use common::{assert_ok, run, run_keep, scissors_frames, temp_dir};

#[test]
fn a_learned_scene_is_written_as_a_rerun_recording() {
    let dir = temp_dir("rrd");
    let frames = scissors_frames();
    let (model, keep) = (dir.join("model.json"), dir.join("stages"));
    run_keep(frames, &model, &keep);
    let rrd = dir.join("scene.rrd");
    let o = run(
        "articulate",
        &[
            "render",
            frames.to_str().unwrap(),
            "--joints",
            keep.join("joints.bin").to_str().unwrap(),
            "--rrd",
            rrd.to_str().unwrap(),
        ],
        None,
    );
    assert_ok(&o, "articulate render --rrd");
    let bytes = std::fs::read(&rrd).unwrap();
    // Rerun's file magic, and the 60 JPEG frames (some tens of kB each) in it.
    assert_eq!(&bytes[..4], b"RRF2");
    assert!(bytes.len() > 60 * 10_000, "{} bytes", bytes.len());
    // Written atomically at the end: nothing else is left.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains("partial")), "{names:?}");
    // A scene longer than the frames given is refused.
    let short = dir.join("short");
    std::fs::create_dir_all(&short).unwrap();
    for name in ["frame_0000.png", "frame_0001.png"] {
        std::fs::copy(frames.join(name), short.join(name)).unwrap();
    }
    let o = run(
        "articulate",
        &[
            "render",
            short.to_str().unwrap(),
            "--joints",
            keep.join("joints.bin").to_str().unwrap(),
            "--rrd",
            dir.join("short.rrd").to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(1));
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains("short.rrd")), "{names:?}");
}
