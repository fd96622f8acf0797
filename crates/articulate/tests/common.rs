//! Shared helpers for the binary tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;

/// A fresh temporary folder under the target directory.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("articulate-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Frames of a small scissors push (simulated once per test binary).
pub fn scissors_frames() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = temp_dir("scissors-frames");
        let spec = articulate_sim::SceneSpec::paper("scissors").expect("scissors");
        let rec = articulate_sim::simulate(&spec, 7).expect("simulate");
        articulate_sim::write_recording(&rec, &d).expect("write");
        d
    })
}

/// Path of one of this package's binaries.
pub fn bin(name: &str) -> PathBuf {
    let p = match name {
        "articulate" => env!("CARGO_BIN_EXE_articulate"),
        "articulate-track" => env!("CARGO_BIN_EXE_articulate-track"),
        "articulate-traj" => env!("CARGO_BIN_EXE_articulate-traj"),
        "articulate-graph" => env!("CARGO_BIN_EXE_articulate-graph"),
        "articulate-cluster" => env!("CARGO_BIN_EXE_articulate-cluster"),
        "articulate-joints" => env!("CARGO_BIN_EXE_articulate-joints"),
        "articulate-model" => env!("CARGO_BIN_EXE_articulate-model"),
        other => panic!("unknown binary {other}"),
    };
    PathBuf::from(p)
}

/// Run a binary with arguments and optional stdin bytes.
pub fn run(name: &str, args: &[&str], stdin: Option<&[u8]>) -> Output {
    let mut c = Command::new(bin(name));
    c.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
    c.stdin(if stdin.is_some() {
        Stdio::piped()
    } else {
        Stdio::null()
    });
    let mut child = c.spawn().expect("spawn");
    if let Some(bytes) = stdin {
        use std::io::Write;
        let mut si = child.stdin.take().expect("stdin");
        let bytes = bytes.to_vec();
        std::thread::spawn(move || {
            let _ = si.write_all(&bytes);
        });
    }
    child.wait_with_output().expect("wait")
}

/// Panics, with the exit code and stderr, unless `o` is a successful run of `what`.
pub fn assert_ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A JSON file (a model, a summary), parsed.
pub fn read_json(p: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `articulate run` on `frames`, writing the model to `out` and the stage files to `keep`;
/// panics with its stderr if it fails.
pub fn run_keep(frames: &Path, out: &Path, keep: &Path) {
    let run = run(
        "articulate",
        &[
            "run",
            frames.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--keep",
            keep.to_str().unwrap(),
        ],
        None,
    );
    assert_ok(&run, "articulate run");
}

/// The golden stage files (`fixtures/golden/`): small valid files of every kind.
pub fn golden(name: &str) -> Vec<u8> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/golden")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// CRC-32 (IEEE), as the container uses: the tests forge headers with valid checksums, so that
/// a reader's later checks (version, length, decoding) are what they exercise.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Recompute the header checksum (bytes 28..32) after editing header fields.
pub fn fix_header_crc(file: &mut [u8]) {
    let c = crc32(&file[0..28]);
    file[28..32].copy_from_slice(&c.to_le_bytes());
}

/// A copy of a container with its version field set to `version` (and a valid header checksum).
pub fn with_version(file: &[u8], version: u16) -> Vec<u8> {
    let mut v = file.to_vec();
    v[10..12].copy_from_slice(&version.to_le_bytes());
    fix_header_crc(&mut v);
    v
}

/// A copy of a container whose header claims a whole payload of `len` bytes (valid checksum).
pub fn with_payload_len(file: &[u8], len: u64) -> Vec<u8> {
    let mut v = file.to_vec();
    v[12..16].copy_from_slice(&0u32.to_le_bytes());
    v[16..24].copy_from_slice(&len.to_le_bytes());
    fix_header_crc(&mut v);
    v
}

/// The records of a streamed container: (offset of the record's 8-byte head, payload length).
pub fn records(file: &[u8]) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let mut at = 32;
    while at + 8 <= file.len() {
        let len = u32::from_le_bytes(file[at..at + 4].try_into().unwrap()) as usize;
        if len == 0 {
            break;
        }
        v.push((at, len));
        at += 8 + len;
    }
    v
}

/// A copy of a whole container with the u64 at `offset` of its payload set to `value`, and both
/// checksums fixed: a length prefix inside a valid file.
pub fn with_payload_u64(file: &[u8], offset: usize, value: u64) -> Vec<u8> {
    let mut v = file.to_vec();
    v[32 + offset..32 + offset + 8].copy_from_slice(&value.to_le_bytes());
    let c = crc32(&v[32..]);
    v[24..28].copy_from_slice(&c.to_le_bytes());
    fix_header_crc(&mut v);
    v
}

/// A copy of a streamed container with the u64 at `offset` of record `index` set to `value`, and
/// the record's checksum fixed.
pub fn with_record_u64(file: &[u8], index: usize, offset: usize, value: u64) -> Vec<u8> {
    let (at, len) = records(file)[index];
    let mut v = file.to_vec();
    let body = at + 8;
    v[body + offset..body + offset + 8].copy_from_slice(&value.to_le_bytes());
    let c = crc32(&v[body..body + len]);
    v[at + 4..at + 8].copy_from_slice(&c.to_le_bytes());
    v
}

/// Stage stderr files of a pipe run.
pub struct PipeRun {
    /// Exit code of every stage, in order (`None`: killed by a signal).
    pub codes: Vec<Option<i32>>,
    /// The model JSON the last stage printed.
    pub stdout: Vec<u8>,
    /// Every stage's stderr, concatenated.
    pub stderr: String,
}

/// The stage binaries as a shell pipe on a frames folder (or y4m file):
/// `articulate-track FRAMES | articulate-graph | articulate-cluster | articulate-joints | articulate-model`,
/// with extra environment variables for every stage.
pub fn pipe(frames: &Path, env: &[(&str, &str)]) -> PipeRun {
    let stages = [
        "articulate-track",
        "articulate-graph",
        "articulate-cluster",
        "articulate-joints",
        "articulate-model",
    ];
    let errs = temp_dir(&format!("pipe-stderr-{}", unique()));
    let mut children = Vec::new();
    let mut prev: Option<std::process::ChildStdout> = None;
    for (k, name) in stages.iter().enumerate() {
        let mut c = Command::new(bin(name));
        if k == 0 {
            c.arg(frames);
            c.stdin(Stdio::null());
        } else {
            c.stdin(prev.take().expect("previous stdout"));
        }
        for (key, value) in env {
            c.env(key, value);
        }
        let err = std::fs::File::create(errs.join(name)).expect("stderr file");
        c.stdout(Stdio::piped()).stderr(err);
        let mut child = c.spawn().expect("spawn");
        prev = child.stdout.take();
        children.push(child);
    }
    let mut stdout = Vec::new();
    std::io::Read::read_to_end(&mut prev.expect("last stdout"), &mut stdout).expect("read model");
    let codes = children
        .iter_mut()
        .map(|c| c.wait().expect("wait").code())
        .collect();
    let stderr = stages
        .iter()
        .map(|n| std::fs::read_to_string(errs.join(n)).unwrap_or_default())
        .collect::<String>();
    let _ = std::fs::remove_dir_all(&errs);
    PipeRun {
        codes,
        stdout,
        stderr,
    }
}

/// A number unique within this test process (for folder names).
pub fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

/// Write an 8-bit grey PNG of one value.
pub fn flat_png(path: &Path, width: u32, height: u32, value: u8) {
    image::GrayImage::from_pixel(width, height, image::Luma([value]))
        .save(path)
        .expect("write png");
}

/// Frames of a small simulated push (12 frames, 640x480) of `object`, written once per test
/// binary and name.
pub fn small_scene(object: &str, seed: u64) -> PathBuf {
    static DIRS: OnceLock<std::sync::Mutex<std::collections::BTreeMap<(String, u64), PathBuf>>> =
        OnceLock::new();
    let dirs = DIRS.get_or_init(Default::default);
    let mut dirs = dirs.lock().expect("lock");
    dirs.entry((object.to_string(), seed))
        .or_insert_with(|| {
            let d = temp_dir(&format!("scene-{object}-{seed}"));
            let mut spec = articulate_sim::SceneSpec::paper(object).expect("paper object");
            spec.frames = 12;
            let rec = articulate_sim::simulate(&spec, seed).expect("simulate");
            articulate_sim::write_recording(&rec, &d).expect("write");
            d
        })
        .clone()
}

/// Valid stage files of this build: the golden tracks (`fixtures/golden/tracks.bin`) through the
/// stage binaries, so they follow any change of a later stage's format. Returns the folder
/// holding `tracks.bin`, `graph.bin`, `bodies.bin` and `joints.bin`.
pub fn stage_files() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = temp_dir("stage-files");
        std::fs::write(d.join("tracks.bin"), golden("tracks.bin")).expect("write tracks");
        for (bin, input, output) in [
            ("articulate-graph", "tracks.bin", "graph.bin"),
            ("articulate-cluster", "graph.bin", "bodies.bin"),
            ("articulate-joints", "bodies.bin", "joints.bin"),
        ] {
            let out = run(
                bin,
                &[
                    d.join(input).to_str().unwrap(),
                    "-o",
                    d.join(output).to_str().unwrap(),
                ],
                None,
            );
            assert!(
                out.status.success(),
                "{bin}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        d
    })
}

/// A valid stage file of this build (see [`stage_files`]).
pub fn stage_file(name: &str) -> Vec<u8> {
    let p = stage_files().join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}
