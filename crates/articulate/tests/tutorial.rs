//! Every command of `docs/tutorial.md` works as written: the `sh` blocks are run in order, in a
//! fresh folder, with the built binaries first on `PATH`. Skipped: lines needing ffmpeg (not
//! installed where the tests run; the y4m input it writes is tested in `bad_input.rs` and the
//! track crate), `cargo` (installing), and lines using a tool (jq) that is not installed.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};

/// The command lines of the tutorial's ```sh blocks, comments and blanks dropped.
fn commands(md: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in md.lines() {
        let t = line.trim_end();
        if !in_sh && t == "```sh" {
            in_sh = true;
        } else if in_sh && t == "```" {
            in_sh = false;
        } else if in_sh && !t.trim().is_empty() && !t.trim_start().starts_with('#') {
            out.push(t.to_string());
        }
    }
    out
}

fn installed(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn tutorial_commands_work() {
    let md = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/tutorial.md"),
    )
    .expect("docs/tutorial.md");
    let cmds = commands(&md);
    assert!(cmds.len() >= 15, "the tutorial's commands: {cmds:?}");
    let bin_dir = common::bin("articulate").parent().unwrap().to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let dir = common::temp_dir("tutorial");
    let jq = installed("jq");
    let mut ran = 0;
    for cmd in &cmds {
        let first = cmd.split_whitespace().next().unwrap_or("");
        if cmd.contains("ffmpeg") || first == "cargo" || (cmd.contains("jq ") && !jq) {
            eprintln!("skipped: {cmd}");
            continue;
        }
        let out = Command::new("bash")
            .args(["-e", "-o", "pipefail", "-c", cmd])
            .current_dir(&dir)
            .env("PATH", &path)
            .env_remove("RUST_LOG")
            .stdin(Stdio::null())
            .output()
            .expect("bash");
        assert!(
            out.status.success(),
            "tutorial command failed: {cmd}\nstdout: {}\nstderr: {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        ran += 1;
    }
    assert!(ran >= 12, "only {ran} commands ran");
    for f in [
        "model.json",
        "model.urdf",
        "model.dot",
        "overlay.png",
        "trails.png",
        "clip.urdf",
        "tracks.csv",
        "stages/joints.bin",
    ] {
        assert!(dir.join(f).is_file(), "the tutorial should make {f}");
    }
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("model.json")).unwrap()).unwrap();
    assert!(
        model["joints"]
            .as_array()
            .is_some_and(|j| j.iter().any(|j| j["kind"] == "revolute")),
        "the tutorial's scissors have a revolute joint: {model}"
    );
}
