//! Nothing is lost when a stage is killed: the previous output survives, the killed run's
//! partial file is never taken for the output, the tracker's stream is readable up to its last
//! complete frame, and `articulate-traj recover` turns it into a closed, valid tracks file.
//!
//! The kill is deterministic: the tracker reads a y4m stream from a pipe that the test feeds
//! `FED` frames and then stops feeding, so the tracker has written exactly those frames and is
//! blocked reading the next one when it gets SIGKILL. Nothing here depends on timing: the test
//! waits for the partial file to hold the fed frames (the tracker flushes every frame), however
//! long that takes.
#![cfg(unix)]

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Frames fed before the kill.
const FED: usize = 5;

/// A y4m (Cmono) stream of the simulated scene's frames: its header, and one chunk per frame.
fn y4m_frames(dir: &Path) -> (Vec<u8>, Vec<Vec<u8>>) {
    let mut frames = Vec::new();
    let mut size = (0, 0);
    for k in 0.. {
        let p = dir.join(articulate_sim::frame_file_name(k));
        if !p.exists() {
            break;
        }
        let img = image::open(&p).expect("frame").to_luma8();
        size = img.dimensions();
        let mut f = b"FRAME\n".to_vec();
        f.extend_from_slice(img.as_raw());
        frames.push(f);
    }
    let header = format!("YUV4MPEG2 W{} H{} F25:1 Cmono\n", size.0, size.1).into_bytes();
    (header, frames)
}

/// Complete records in a streamed container (`None` if its header is not there yet).
fn complete_records(path: &Path) -> Option<usize> {
    let bytes = std::fs::read(path).ok()?;
    if bytes.len() < 32 {
        return None;
    }
    let mut n = 0;
    let mut at = 32;
    while at + 8 <= bytes.len() {
        let len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        if len == 0 || at + 8 + len > bytes.len() {
            break;
        }
        n += 1;
        at += 8 + len;
    }
    Some(n)
}

/// Wait until `path` holds `records` complete records, or the child exits (a failure).
fn wait_for_records(child: &mut Child, path: &Path, records: usize) {
    // Not a timing assertion: a generous bound so a broken tracker fails the test instead of
    // hanging it.
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        if complete_records(path).is_some_and(|n| n >= records) {
            return;
        }
        if let Some(status) = child.try_wait().expect("try_wait") {
            panic!("the tracker exited ({status}) before writing {records} records");
        }
        assert!(
            Instant::now() < deadline,
            "{} never held {records} records",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn traj(args: &[&str]) -> std::process::Output {
    common::run("articulate-traj", args, None)
}

fn info_json(path: &Path) -> serde_json::Value {
    let out = traj(&["info", "--json", path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "info {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("info JSON")
}

fn partial_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().contains(".partial-"))
        .collect();
    v.sort();
    v
}

#[test]
fn killed_tracker_keeps_previous_output_and_its_stream_recovers() {
    let scene = common::small_scene("scissors", 3);
    let dir = common::temp_dir("kill-tracker");
    let out = dir.join("scene.tracks");
    // The previous output: a complete tracks file from an earlier run.
    let previous = common::golden("tracks.bin");
    std::fs::write(&out, &previous).unwrap();

    let (header, frames) = y4m_frames(&scene);
    assert!(frames.len() > FED, "the scene has {} frames", frames.len());
    let mut child = Command::new(common::bin("articulate-track"))
        .args(["-", "-o", out.to_str().unwrap()])
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn articulate-track");
    let partial = dir.join(format!(".scene.tracks.partial-{}", child.id()));
    let mut stdin = child.stdin.take().expect("stdin");
    stdin.write_all(&header).unwrap();
    for f in &frames[..FED] {
        stdin.write_all(f).unwrap();
    }
    stdin.flush().unwrap();
    // The stream header record and one record per fed frame; then the tracker blocks on stdin.
    wait_for_records(&mut child, &partial, 1 + FED);
    child.kill().expect("SIGKILL");
    let status = child.wait().expect("wait");
    assert!(!status.success(), "the tracker was killed: {status}");
    drop(stdin);

    // The previous output is intact, and the only other file is the hidden partial one.
    assert_eq!(
        std::fs::read(&out).unwrap(),
        previous,
        "previous output changed"
    );
    assert_eq!(partial_files(&dir), vec![partial.clone()]);
    let name = partial.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.starts_with('.'),
        "{name}: a partial file is hidden, so no glob takes it for output"
    );
    // The next stage reading the output sees the previous, complete file.
    let prev = info_json(&out);
    assert_eq!(prev["truncated"], false);
    assert_eq!(prev["frames"], 12);

    // The partial stream reads up to its last complete frame, and says it was cut off.
    let cut = info_json(&partial);
    assert_eq!(cut["truncated"], true, "{cut}");
    assert_eq!(cut["frames"], FED as u64, "{cut}");
    assert!(cut["truncation"]
        .as_str()
        .is_some_and(|m| m.contains("without its end marker")));
    let text = traj(&["info", partial.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("CUT OFF"));
    // The graph stage uses the complete frames and warns.
    let g = common::run(
        "articulate-graph",
        &[
            partial.to_str().unwrap(),
            "-o",
            dir.join("g.bin").to_str().unwrap(),
        ],
        None,
    );
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    assert!(String::from_utf8_lossy(&g.stderr).contains("was cut off"));

    // Recovery writes a closed, valid file with every complete frame.
    let recovered = dir.join("recovered.tracks");
    let r = traj(&[
        "recover",
        partial.to_str().unwrap(),
        "-o",
        recovered.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        msg.contains("was cut off") && msg.contains(&format!("recovered {FED} complete frames")),
        "{msg}"
    );
    let rec = info_json(&recovered);
    assert_eq!(rec["truncated"], false, "{rec}");
    assert_eq!(rec["frames"], FED as u64);
    assert_eq!(rec["features"], cut["features"]);
    assert_eq!(rec["ended"], cut["ended"]);
    // The recovered file goes through the rest of the pipeline.
    let g = common::run(
        "articulate-graph",
        &[
            recovered.to_str().unwrap(),
            "-o",
            dir.join("g2.bin").to_str().unwrap(),
        ],
        None,
    );
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    assert!(!String::from_utf8_lossy(&g.stderr).contains("cut off"));

    // The tracks of the killed run are the first frames of a complete run on the same input.
    let full = dir.join("full.tracks");
    let mut all = header.clone();
    for f in &frames {
        all.extend_from_slice(f);
    }
    let t = common::run(
        "articulate-track",
        &["-", "-o", full.to_str().unwrap()],
        Some(&all),
    );
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let head = dir.join("full-head.csv");
    let cut_csv = dir.join("cut.csv");
    for (src, dst) in [(&full, &head), (&partial, &cut_csv)] {
        let e = traj(&["export", src.to_str().unwrap(), "-o", dst.to_str().unwrap()]);
        assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    }
    let rows_before = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| {
                // The CSV header has no frame number, and is kept.
                match l.split(',').nth(1).and_then(|f| f.parse::<usize>().ok()) {
                    Some(f) => f < FED,
                    None => true,
                }
            })
            .map(str::to_string)
            .collect()
    };
    assert_eq!(rows_before(&head), rows_before(&cut_csv));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn killed_whole_file_stages_keep_previous_output() {
    // A whole-file stage reads its input, computes, then writes a temporary file and renames it.
    // Killed while its input is still arriving, it must leave the previous output as it was and
    // no file behind; the same for every stage.
    let dir = common::temp_dir("kill-stages");
    for (bin, input) in [
        ("articulate-graph", "tracks.bin"),
        ("articulate-cluster", "graph.bin"),
        ("articulate-joints", "bodies.bin"),
        ("articulate-model", "joints.bin"),
    ] {
        let out = dir.join(format!("{bin}.out"));
        let old = format!("the previous output of {bin}\n").into_bytes();
        std::fs::write(&out, &old).unwrap();
        let mut child = Command::new(common::bin(bin))
            .args(["-", "-o", out.to_str().unwrap()])
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        let mut stdin = child.stdin.take().unwrap();
        let bytes = common::stage_file(input);
        stdin.write_all(&bytes[..bytes.len() / 2]).unwrap();
        stdin.flush().unwrap();
        child.kill().expect("SIGKILL");
        let status = child.wait().unwrap();
        assert!(!status.success(), "{bin} was killed: {status}");
        drop(stdin);
        assert_eq!(
            std::fs::read(&out).unwrap(),
            old,
            "{bin}: previous output changed"
        );
        // And it does complete when left alone, replacing the output.
        let done = common::run(bin, &["-", "-o", out.to_str().unwrap()], Some(&bytes));
        assert!(
            done.status.success(),
            "{bin}: {}",
            String::from_utf8_lossy(&done.stderr)
        );
        assert_ne!(
            std::fs::read(&out).unwrap(),
            old,
            "{bin}: output not replaced"
        );
    }
    assert!(partial_files(&dir).is_empty(), "{:?}", partial_files(&dir));
    std::fs::remove_dir_all(&dir).ok();
}
