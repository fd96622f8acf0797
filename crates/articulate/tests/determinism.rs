//! The same input gives byte-identical outputs whatever the thread count: `articulate run` (model,
//! URDF, DOT and every kept stage file) and the stage binaries (each stage's file, and the model
//! at the end of the shell pipe), with RAYON_NUM_THREADS=1 and 2.

mod common;

use std::path::Path;
use std::process::Command;

fn run_with_threads(threads: &str, program: &str, args: &[&str]) {
    let out = Command::new(common::bin(program))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("spawn");
    assert!(
        out.status.success(),
        "{program} {args:?} with {threads} thread(s): {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn same_files(a: &Path, b: &Path, names: &[&str]) {
    for n in names {
        let (x, y) = (a.join(n), b.join(n));
        let (x, y) = (
            std::fs::read(&x).unwrap_or_else(|e| panic!("{}: {e}", x.display())),
            std::fs::read(&y).unwrap_or_else(|e| panic!("{}: {e}", y.display())),
        );
        assert!(
            x == y,
            "{n} differs between 1 and 2 threads ({} vs {} bytes)",
            x.len(),
            y.len()
        );
    }
}

#[test]
fn run_is_identical_for_one_and_two_threads() {
    let frames = common::small_scene("scissors", 1);
    let dir = common::temp_dir("determinism-run");
    for threads in ["1", "2"] {
        let d = dir.join(threads);
        std::fs::create_dir_all(&d).unwrap();
        let p = |n: &str| d.join(n).to_str().unwrap().to_string();
        run_with_threads(
            threads,
            "articulate",
            &[
                "run",
                frames.to_str().unwrap(),
                "-o",
                &p("model.json"),
                "--keep",
                &p("keep"),
                "--urdf",
                &p("model.urdf"),
                "--dot",
                &p("model.dot"),
            ],
        );
    }
    let (a, b) = (dir.join("1"), dir.join("2"));
    same_files(&a, &b, &["model.json", "model.urdf", "model.dot"]);
    same_files(
        &a.join("keep"),
        &b.join("keep"),
        &["tracks.bin", "graph.bin", "bodies.bin", "joints.bin"],
    );
    // Not vacuous: the scene gives a structure with a joint.
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("model.json")).unwrap()).unwrap();
    assert!(
        !v["joints"].as_array().unwrap().is_empty(),
        "no joint found: {v}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn stages_are_identical_for_one_and_two_threads() {
    let frames = common::small_scene("scissors", 1);
    let dir = common::temp_dir("determinism-stages");
    for threads in ["1", "2"] {
        let d = dir.join(threads);
        std::fs::create_dir_all(&d).unwrap();
        let p = |n: &str| d.join(n).to_str().unwrap().to_string();
        run_with_threads(
            threads,
            "articulate-track",
            &[frames.to_str().unwrap(), "-o", &p("tracks.bin")],
        );
        for (bin, input, output) in [
            ("articulate-graph", "tracks.bin", "graph.bin"),
            ("articulate-cluster", "graph.bin", "bodies.bin"),
            ("articulate-joints", "bodies.bin", "joints.bin"),
            ("articulate-model", "joints.bin", "model.json"),
        ] {
            run_with_threads(threads, bin, &[&p(input), "-o", &p(output)]);
        }
    }
    same_files(
        &dir.join("1"),
        &dir.join("2"),
        &[
            "tracks.bin",
            "graph.bin",
            "bodies.bin",
            "joints.bin",
            "model.json",
        ],
    );
    // The shell pipe: the same model for 1 and 2 threads, and the same as the stage files gave.
    let one = common::pipe(&frames, &[("RAYON_NUM_THREADS", "1")]);
    let two = common::pipe(&frames, &[("RAYON_NUM_THREADS", "2")]);
    for r in [&one, &two] {
        assert!(
            r.codes.iter().all(|c| *c == Some(0)),
            "pipe failed {:?}: {}",
            r.codes,
            r.stderr
        );
    }
    assert!(one.stdout == two.stdout, "the pipe's model differs");
    assert_eq!(
        one.stdout,
        std::fs::read(dir.join("1").join("model.json")).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
}
