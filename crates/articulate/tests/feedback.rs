//! Feedback on long work: progress bars only on a terminal, `-v`/`-q`/`RUST_LOG` logging, and
//! `--stats` unchanged (one JSON line on stderr).

mod common;

use std::path::Path;
use std::process::{Command, Stdio};

/// What a progress bar leaves in a stream: carriage returns and terminal escape codes.
fn has_progress_codes(text: &[u8]) -> bool {
    text.contains(&b'\r') || text.windows(2).any(|w| w == b"\x1b[")
}

fn stderr_of(name: &str, args: &[&str], env: &[(&str, &str)]) -> String {
    let mut c = Command::new(common::bin(name));
    c.args(args)
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().expect("spawn");
    assert!(
        out.status.success(),
        "{name} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !has_progress_codes(&out.stderr),
        "{name} {args:?} drew progress into a pipe: {:?}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stderr).expect("utf-8")
}

#[test]
fn no_progress_in_a_pipe() {
    let frames = common::scissors_frames().to_str().unwrap();
    let dir = common::temp_dir("feedback-pipe");
    let tracks = dir.join("t.tracks");
    let err = stderr_of(
        "articulate-track",
        &[frames, "-o", tracks.to_str().unwrap()],
        &[],
    );
    assert_eq!(err, "", "articulate-track says nothing by default");
    let model = dir.join("m.json");
    let err = stderr_of(
        "articulate",
        &["run", frames, "-o", model.to_str().unwrap()],
        &[],
    );
    assert!(err.contains("joint 0:"), "run's summary: {err}");
    let err = stderr_of(
        "articulate",
        &["eval", "--objects", "scissors", "--seeds", "1"],
        &[],
    );
    assert!(!err.contains("trials"), "{err}");
}

#[test]
fn quiet_verbose_and_rust_log() {
    let frames = common::scissors_frames().to_str().unwrap();
    let dir = common::temp_dir("feedback-log");
    let model = dir.join("m.json");
    let model = model.to_str().unwrap();
    let quiet = stderr_of("articulate", &["run", "-q", frames, "-o", model], &[]);
    assert_eq!(quiet, "", "-q leaves nothing but errors");
    let verbose = stderr_of("articulate", &["-v", "run", frames, "-o", model], &[]);
    assert!(verbose.contains("INFO"), "-v logs info: {verbose}");
    assert!(!verbose.contains("DEBUG"), "-v is not -vv: {verbose}");
    let debug = stderr_of(
        "articulate",
        &["run", frames, "-o", model],
        &[("RUST_LOG", "debug")],
    );
    assert!(debug.contains("DEBUG"), "RUST_LOG=debug: {debug}");
    let tracks = dir.join("t.tracks");
    let track = stderr_of(
        "articulate-track",
        &["-v", frames, "-o", tracks.to_str().unwrap()],
        &[],
    );
    assert!(
        track.contains("INFO") && track.contains("tracked"),
        "{track}"
    );
    // -q and -v together are a usage error.
    let both = common::run("articulate-graph", &["-q", "-v", "-"], None);
    assert_eq!(both.status.code(), Some(2));
}

#[test]
fn stats_is_one_json_line() {
    let frames = common::scissors_frames().to_str().unwrap();
    let dir = common::temp_dir("feedback-stats");
    let tracks = dir.join("t.tracks");
    let err = stderr_of(
        "articulate-track",
        &[frames, "-o", tracks.to_str().unwrap(), "--stats"],
        &[],
    );
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    let v: serde_json::Value = serde_json::from_str(lines[0]).expect("json");
    assert_eq!(v["program"], "articulate-track");
}

/// On a terminal the bar is drawn. `script` (util-linux) gives the binary a pseudo-terminal;
/// where it is missing the test says so and passes.
#[test]
fn progress_on_a_terminal() {
    if Command::new("script")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map_or(true, |s| !s.success())
    {
        eprintln!("progress_on_a_terminal: no `script` here; not checked");
        return;
    }
    let frames = common::scissors_frames();
    let dir = common::temp_dir("feedback-tty");
    let tracks = dir.join("t.tracks");
    let cmd = format!(
        "{} {} -o {}",
        shell_quote(&common::bin("articulate-track")),
        shell_quote(frames),
        shell_quote(&tracks)
    );
    let out = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .stdin(Stdio::null())
        .output()
        .expect("script");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let n = std::fs::read_dir(frames)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    assert!(
        text.contains("tracking") && text.contains(&format!("/{n}")),
        "no progress bar on a terminal: {text:?}"
    );
    assert!(tracks.exists());
}

fn shell_quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}
