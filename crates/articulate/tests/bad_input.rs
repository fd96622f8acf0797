//! The bad-input matrix: every binary on every kind of bad input, as one table (input x binary ->
//! expected outcome), so a new binary or a new input is one more row or column.
//!
//! What must hold everywhere: no panic (exit code 101 never appears); a bad input gives exit code
//! 1 and exactly one line on stderr naming the file and the problem, and leaves no output behind;
//! a malformed option value (`--roi 1,2,3`) is a usage error (exit 2) that writes nothing;
//! a cut-off tracks stream is read up to its last complete frame and the user is told; a scene
//! with too little evidence (one frame, blank frames, nothing moving) is not an error: it gives a
//! model whose `insufficient_evidence` says why. The inputs are small (the stage files this build
//! makes from the golden tracks, a 12-frame simulated push, tiny images), so the whole matrix
//! runs in seconds.
//!
//! `cargo test -p articulate --test bad_input -- --nocapture` prints the matrix.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

/// What a binary must do with an input.
#[derive(Clone, Debug)]
enum Expect {
    /// Exit 1; one stderr line naming `file` and containing one of `problem`.
    Fail {
        file: String,
        problem: &'static [&'static str],
    },
    /// Exit 0; the input was a cut-off tracks stream: the output (stdout or stderr) names `file`
    /// and says it was cut off.
    CutOff { file: String },
    /// Exit 0; the model (at `model`, or stdout when `None`) has `insufficient_evidence`
    /// containing `why`.
    Insufficient {
        model: Option<PathBuf>,
        why: &'static str,
    },
    /// Exit 0 and the output file `out` exists.
    Ok { out: Option<PathBuf> },
    /// Exit 2 (usage error); stderr contains one of `problem`.
    Usage { problem: &'static [&'static str] },
}

impl Expect {
    fn code(&self) -> i32 {
        match self {
            Expect::Fail { .. } => 1,
            Expect::Usage { .. } => 2,
            _ => 0,
        }
    }
    fn label(&self) -> &'static str {
        match self {
            Expect::Fail { .. } => "1",
            Expect::CutOff { .. } => "0 cut",
            Expect::Insufficient { .. } => "0 model",
            Expect::Ok { .. } => "0",
            Expect::Usage { .. } => "2",
        }
    }
}

/// One cell of the matrix.
struct Case {
    /// The input (row).
    input: String,
    /// The binary and subcommand (column).
    binary: &'static str,
    /// Program and arguments.
    program: &'static str,
    args: Vec<String>,
    stdin: Option<Vec<u8>>,
    /// Output paths that must not exist after a failure.
    outputs: Vec<PathBuf>,
    expect: Expect,
}

const CORRUPT: &[&str] = &["bad magic", "damaged", "corrupt"];
const TRUNCATED: &[&str] = &["truncated"];

/// The arguments a binary takes for an input path and an output path.
type ArgsFor = Box<dyn Fn(&str, &Path) -> Vec<String>>;

/// A binary that reads a stage file, and how to call it on `input` writing into `out`.
struct Reader {
    binary: &'static str,
    program: &'static str,
    /// The kind of file it reads.
    reads: &'static str,
    /// Arguments for an input path and an output path.
    args: ArgsFor,
    /// Whether it writes `out` (checked absent after a failure).
    writes: bool,
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

/// The readers of stage files; `articulate render` draws on the frames in `frames`.
fn readers(frames: &Path) -> Vec<Reader> {
    let with_out = || Box::new(|f: &str, o: &Path| s(&[f, "-o", o.to_str().unwrap()]));
    let frames = frames.to_str().unwrap().to_string();
    vec![
        Reader {
            binary: "articulate-graph",
            program: "articulate-graph",
            reads: "tracks.bin",
            args: with_out(),
            writes: true,
        },
        Reader {
            binary: "articulate-traj info",
            program: "articulate-traj",
            reads: "tracks.bin",
            args: Box::new(|f, _| s(&["info", f])),
            writes: false,
        },
        Reader {
            binary: "articulate-traj export",
            program: "articulate-traj",
            reads: "tracks.bin",
            args: Box::new(|f, o| s(&["export", f, "-o", o.to_str().unwrap()])),
            writes: true,
        },
        Reader {
            binary: "articulate-traj recover",
            program: "articulate-traj",
            reads: "tracks.bin",
            args: Box::new(|f, o| s(&["recover", f, "-o", o.to_str().unwrap()])),
            writes: true,
        },
        Reader {
            binary: "articulate-cluster",
            program: "articulate-cluster",
            reads: "graph.bin",
            args: with_out(),
            writes: true,
        },
        Reader {
            binary: "articulate-joints",
            program: "articulate-joints",
            reads: "bodies.bin",
            args: with_out(),
            writes: true,
        },
        Reader {
            binary: "articulate-model",
            program: "articulate-model",
            reads: "joints.bin",
            args: with_out(),
            writes: true,
        },
        Reader {
            binary: "articulate plan",
            program: "articulate",
            reads: "joints.bin",
            args: Box::new(|f, _| s(&["plan", "--joints", f, "--angle", "90"])),
            writes: false,
        },
        Reader {
            binary: "articulate render",
            program: "articulate",
            reads: "joints.bin",
            args: Box::new(move |f, o| {
                s(&["render", &frames, "--joints", f, "-o", o.to_str().unwrap()])
            }),
            writes: true,
        },
    ]
}

/// Hand-written tracks files (through the stream writer, which does not validate).
fn tracks_file(points: &[(f32, f32)]) -> Vec<u8> {
    use articulate_traj::{FrameRecord, TrackHeader, TrackPoint, TrackStreamWriter};
    let mut w = TrackStreamWriter::new(Vec::new(), &TrackHeader::new(64, 48, "hand-written"))
        .expect("writer");
    for f in 0..3u32 {
        let pts = points
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| TrackPoint::tracked(i as u32, x + f as f32, y))
            .collect();
        w.frame(&FrameRecord {
            frame: f,
            points: pts,
        })
        .expect("frame");
    }
    w.finish().expect("finish")
}

/// Bad files for a reader of `good` (a valid file of the kind it reads), each with its expected
/// outcome given the path it will be written to.
fn bad_files(good: &[u8], streamed: bool) -> Vec<(String, Vec<u8>, Expectation)> {
    let mut v: Vec<(String, Vec<u8>, Expectation)> = Vec::new();
    let fail = |p: &'static [&'static str]| Expectation::Fail(p);
    v.push(("empty file".into(), Vec::new(), fail(&["empty"])));
    let len = good.len();
    let recs = if streamed {
        common::records(good)
    } else {
        Vec::new()
    };
    // Where the first (header) record of a stream ends: a cut before it is an error, a cut after
    // it leaves complete frames (maybe none) and is reported as cut off.
    let header_end = recs.first().map_or(0, |&(at, l)| at + 8 + l);
    let mut cuts = vec![1, 4, 8, 12, 16, 24, 28, 31, 32, 33, 40];
    cuts.extend([len / 4, len / 2, 3 * len / 4, len - 9, len - 8, len - 1]);
    if let Some(&(at, l)) = recs.get(1) {
        cuts.extend([header_end, at + 8 + l / 2, at + 8 + l]);
    }
    cuts.sort_unstable();
    cuts.dedup();
    for cut in cuts {
        let e = if streamed && cut >= header_end {
            Expectation::CutOff
        } else {
            fail(TRUNCATED)
        };
        v.push((format!("truncated at byte {cut}"), good[..cut].to_vec(), e));
    }
    // Bits in every header field, and in payload bytes (for a stream, inside records, not in
    // their length fields: see docs/reliability.md for why a length flip can read as a cut).
    let mut bits = vec![
        0,
        8 * 8,
        8 * 10 + 1,
        8 * 12 + 2,
        8 * 16 + 3,
        8 * 24,
        8 * 28 + 7,
    ];
    if streamed {
        for &(at, l) in recs.iter().take(2).chain(recs.last()) {
            bits.extend([8 * (at + 8 + l / 2), 8 * (at + 8 + l - 1) + 7]);
        }
    } else {
        bits.extend([8 * 40, 8 * (len / 2) + 5, 8 * (len - 1) + 7]);
    }
    bits.sort_unstable();
    bits.dedup();
    for bit in bits {
        let mut b = good.to_vec();
        b[bit / 8] ^= 1 << (bit % 8);
        v.push((format!("bit {bit} flipped"), b, fail(CORRUPT)));
    }
    v.push((
        "newer format version".into(),
        common::with_version(good, 99),
        fail(&["newer"]),
    ));
    v.push((
        "header claims a 2^60-byte payload".into(),
        common::with_payload_len(good, 1 << 60),
        fail(&["exceeds the limit"]),
    ));
    if streamed {
        // The first record's length field, with a valid header: the record limit stops it.
        let mut b = good.to_vec();
        b[32..36].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        v.push((
            "record claims 4 GiB".into(),
            b,
            fail(&["exceeds the limit"]),
        ));
        // The header record's source string claims 2^60 bytes (record CRC valid).
        v.push((
            "length prefix of 2^60 inside a record".into(),
            common::with_record_u64(good, 0, 12, 1 << 60),
            fail(&["does not decode"]),
        ));
    } else {
        // The graph's (first) vector of vertices claims 2^60 entries (payload CRC valid).
        v.push((
            "length prefix of 2^60 inside the payload".into(),
            common::with_payload_u64(good, 12, 1 << 60),
            fail(&["does not decode"]),
        ));
    }
    v
}

/// An expected outcome before the input has a path.
#[derive(Clone, Copy)]
enum Expectation {
    Fail(&'static [&'static str]),
    CutOff,
}

fn check(case: &Case, out: &Output) -> Result<(), String> {
    let err = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let code = out.status.code();
    if code == Some(101) || err.contains("panicked") {
        return Err(format!("PANIC (exit {code:?}): {err}"));
    }
    if code != Some(case.expect.code()) {
        return Err(format!(
            "exit {code:?}, want {}; stderr: {err}",
            case.expect.code()
        ));
    }
    match &case.expect {
        Expect::Fail { file, problem } => {
            let lines = err.trim_end().lines().count();
            if lines != 1 {
                return Err(format!("want one stderr line, got {lines}: {err}"));
            }
            if !err.contains(file.as_str()) {
                return Err(format!("message does not name {file}: {err}"));
            }
            if !problem.iter().any(|p| err.contains(p)) {
                return Err(format!("message does not say {problem:?}: {err}"));
            }
            for o in &case.outputs {
                if o.exists() {
                    return Err(format!(
                        "output {} written despite the failure",
                        o.display()
                    ));
                }
                let dir = o.parent().unwrap();
                let name = o.file_name().unwrap().to_string_lossy().into_owned();
                let partial = std::fs::read_dir(dir)
                    .unwrap()
                    .filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .find(|n| n.starts_with(&format!(".{name}.partial-")));
                if let Some(p) = partial {
                    return Err(format!("temporary file {p} left behind"));
                }
            }
        }
        Expect::CutOff { file } => {
            let all = format!("{stdout}{err}");
            if !(all.contains(file.as_str()) && all.to_lowercase().contains("cut off")) {
                return Err(format!(
                    "does not say that {file} was cut off: {}",
                    all.trim_end()
                ));
            }
        }
        Expect::Insufficient { model, why } => {
            let text = match model {
                Some(p) => std::fs::read_to_string(p)
                    .map_err(|e| format!("no model at {}: {e}", p.display()))?,
                None => stdout.into_owned(),
            };
            let v: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| format!("model is not JSON: {e}"))?;
            match v["insufficient_evidence"].as_str() {
                Some(m) if m.contains(why) => {}
                other => {
                    return Err(format!(
                        "model's insufficient_evidence is {other:?}, want it to say {why:?}"
                    ))
                }
            }
        }
        Expect::Ok { out } => {
            if let Some(o) = out {
                if !o.exists() {
                    return Err(format!("no output at {}", o.display()));
                }
            }
        }
        Expect::Usage { problem } => {
            if !problem.iter().any(|p| err.contains(p)) {
                return Err(format!("message does not say {problem:?}: {err}"));
            }
            for o in &case.outputs {
                if o.exists() {
                    return Err(format!(
                        "output {} written despite the usage error",
                        o.display()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Frames folders: (row, folder); built from a 12-frame simulated scissors push.
fn frame_folders(dir: &Path) -> BTreeMap<&'static str, PathBuf> {
    let scene = common::small_scene("scissors", 0);
    let first = scene.join(articulate_sim::frame_file_name(0));
    let mut m = BTreeMap::new();
    let mut folder = |name: &'static str, fill: &dyn Fn(&Path)| {
        let d = dir.join(name.replace(' ', "-"));
        std::fs::create_dir_all(&d).unwrap();
        fill(&d);
        m.insert(name, d);
    };
    folder("frames: empty folder", &|_| {});
    folder("frames: one frame", &|d| {
        std::fs::copy(&first, d.join("f0.png")).unwrap();
    });
    folder("frames: mixed image sizes", &|d| {
        std::fs::copy(&first, d.join("a0.png")).unwrap();
        common::flat_png(&d.join("a1.png"), 32, 24, 128);
    });
    folder("frames: a non-image", &|d| {
        std::fs::write(d.join("frame_0000.png"), b"hello, not a picture").unwrap();
    });
    folder("frames: corrupt PNG", &|d| {
        std::fs::copy(&first, d.join("a0.png")).unwrap();
        let mut b = std::fs::read(&first).unwrap();
        b.truncate(b.len() / 3);
        std::fs::write(d.join("a1.png"), b).unwrap();
    });
    folder("frames: all black", &|d| {
        for k in 0..6 {
            common::flat_png(&d.join(format!("f{k}.png")), 64, 48, 0);
        }
    });
    folder("frames: all white", &|d| {
        for k in 0..6 {
            common::flat_png(&d.join(format!("f{k}.png")), 64, 48, 255);
        }
    });
    folder("frames: nothing moves", &|d| {
        for k in 0..6 {
            std::fs::copy(&first, d.join(format!("f{k}.png"))).unwrap();
        }
    });
    m
}

fn y4m(width: u32, height: u32, frames: usize, cut: usize) -> Vec<u8> {
    let mut v = format!("YUV4MPEG2 W{width} H{height} F25:1 Cmono\n").into_bytes();
    for f in 0..frames {
        v.extend_from_slice(b"FRAME\n");
        v.extend((0..width * height).map(|i| (i as usize * 31 + f * 7) as u8));
    }
    v.truncate(v.len() - cut);
    v
}

fn build_cases(dir: &Path) -> Vec<Case> {
    let mut cases = Vec::new();
    let files = dir.join("files");
    let outs = dir.join("out");
    std::fs::create_dir_all(&files).unwrap();
    std::fs::create_dir_all(&outs).unwrap();
    let kinds = ["tracks.bin", "graph.bin", "bodies.bin", "joints.bin"];

    // Stage files: every reader on every damaged variant of the file it reads.
    let scene = common::small_scene("scissors", 0);
    for (ri, r) in readers(&scene).into_iter().enumerate() {
        let good = common::stage_file(r.reads);
        let streamed = r.reads == "tracks.bin";
        let mut inputs: Vec<(String, Vec<u8>, Expectation)> = bad_files(&good, streamed);
        for other in kinds.iter().filter(|k| **k != r.reads) {
            inputs.push((
                format!("wrong kind: {other}"),
                common::stage_file(other),
                Expectation::Fail(&["wrong kind"]),
            ));
        }
        if streamed {
            for (what, pts, problem) in [
                (
                    "tracks with a NaN coordinate",
                    vec![(10.0, 10.0), (f32::NAN, 12.0)],
                    &["non-finite"][..],
                ),
                (
                    "tracks with an infinite coordinate",
                    vec![(f32::INFINITY, 10.0), (20.0, 12.0)],
                    &["non-finite"][..],
                ),
                (
                    "tracks with a coordinate of 1e30",
                    vec![(10.0, 10.0), (20.0, 1e30)],
                    &["far outside"][..],
                ),
            ] {
                let problem: &'static [&'static str] = problem;
                inputs.push((what.into(), tracks_file(&pts), Expectation::Fail(problem)));
            }
        }
        for (k, (what, bytes, e)) in inputs.into_iter().enumerate() {
            let path = files.join(format!("r{ri}-{k}.bin"));
            std::fs::write(&path, &bytes).unwrap();
            let out = outs.join(format!("r{ri}-{k}.out"));
            let name = path.to_str().unwrap().to_string();
            cases.push(Case {
                input: what,
                binary: r.binary,
                program: r.program,
                args: (r.args)(&name, &out),
                stdin: None,
                outputs: if r.writes { vec![out] } else { Vec::new() },
                expect: match e {
                    Expectation::Fail(problem) => Expect::Fail {
                        file: name,
                        problem,
                    },
                    Expectation::CutOff => Expect::CutOff { file: name },
                },
            });
        }
        let out = outs.join(format!("r{ri}-stdin.out"));
        cases.push(Case {
            input: "text on stdin".into(),
            binary: r.binary,
            program: r.program,
            args: (r.args)("-", &out),
            stdin: Some(b"not an articulate file at all, just text......".to_vec()),
            outputs: if r.writes { vec![out] } else { Vec::new() },
            expect: Expect::Fail {
                file: "<stdin>".into(),
                problem: &["bad magic"],
            },
        });
        let missing = files.join("missing.bin");
        let out = outs.join(format!("r{ri}-missing.out"));
        cases.push(Case {
            input: "missing file".into(),
            binary: r.binary,
            program: r.program,
            args: (r.args)(missing.to_str().unwrap(), &out),
            stdin: None,
            outputs: if r.writes { vec![out] } else { Vec::new() },
            expect: Expect::Fail {
                file: missing.display().to_string(),
                problem: &["cannot open"],
            },
        });
    }

    // Frames: the tracker, `articulate run`, and the stage pipe (for scenes that must give a model).
    let folders = frame_folders(&dir.join("frames"));
    for (row, d) in &folders {
        let name = d.display().to_string();
        let file_in = |f: &str| d.join(f).display().to_string();
        // (tracker, run) expectations; `None` for the pipe means it is not run on this row.
        let (track, run, pipe): (Expect, Expect, Option<&'static str>) = match *row {
            "frames: empty folder" => {
                let e = Expect::Fail {
                    file: name.clone(),
                    problem: &["no PNG or JPEG frames"],
                };
                (e.clone(), e, None)
            }
            "frames: mixed image sizes" => {
                let e = Expect::Fail {
                    file: file_in("a1.png"),
                    problem: &["earlier frames are"],
                };
                (e.clone(), e, None)
            }
            "frames: a non-image" => {
                let e = Expect::Fail {
                    file: file_in("frame_0000.png"),
                    problem: &["cannot decode"],
                };
                (e.clone(), e, None)
            }
            "frames: corrupt PNG" => {
                let e = Expect::Fail {
                    file: file_in("a1.png"),
                    problem: &["cannot decode"],
                };
                (e.clone(), e, None)
            }
            "frames: one frame" => (Expect::Ok { out: None }, ins("1 frame"), Some("1 frame")),
            "frames: all black" | "frames: all white" => (
                Expect::Ok { out: None },
                ins("no feature"),
                Some("no feature"),
            ),
            "frames: nothing moves" => (
                Expect::Ok { out: None },
                ins("nothing moved"),
                Some("nothing moved"),
            ),
            other => panic!("no expectation for {other}"),
        };
        let k = common::unique();
        let tracks_out = outs.join(format!("track-{k}.tracks"));
        let track = match track {
            Expect::Ok { .. } => Expect::Ok {
                out: Some(tracks_out.clone()),
            },
            e => e,
        };
        cases.push(Case {
            input: row.to_string(),
            binary: "articulate-track",
            program: "articulate-track",
            args: s(&[&name, "-o", tracks_out.to_str().unwrap()]),
            stdin: None,
            outputs: vec![tracks_out],
            expect: track,
        });
        let model = outs.join(format!("run-{k}.json"));
        let run = match run {
            Expect::Insufficient { why, .. } => Expect::Insufficient {
                model: Some(model.clone()),
                why,
            },
            e => e,
        };
        cases.push(Case {
            input: row.to_string(),
            binary: "articulate run",
            program: "articulate",
            args: s(&["run", &name, "-o", model.to_str().unwrap()]),
            stdin: None,
            outputs: vec![model],
            expect: run,
        });
        if let Some(why) = pipe {
            // The pipe is five processes; it is checked separately (see `pipe_cases`).
            cases.push(Case {
                input: row.to_string(),
                binary: "stage pipe",
                program: "",
                args: vec![name.clone()],
                stdin: None,
                outputs: Vec::new(),
                expect: Expect::Insufficient { model: None, why },
            });
        }
    }
    // Valid stage files of scenes with too little evidence: the later stages pass them on, the
    // model says why, and what needs a joint or a frame (plan, render) says what is missing.
    let evidence = dir.join("evidence");
    std::fs::create_dir_all(&evidence).unwrap();
    let stage = |bin: &str, input: &Path, output: &Path| {
        let out = common::run(
            bin,
            &[input.to_str().unwrap(), "-o", output.to_str().unwrap()],
            None,
        );
        assert!(
            out.status.success(),
            "{bin}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    // A tracks stream cut right after its header record: no complete frame.
    let tracks = common::stage_file("tracks.bin");
    let (at, len) = common::records(&tracks)[0];
    let empty = evidence.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("tracks.bin"), &tracks[..at + 8 + len]).unwrap();
    // A scene where nothing moves, through `articulate run --keep`.
    let still = evidence.join("still");
    let run = common::run(
        "articulate",
        &[
            "run",
            folders["frames: nothing moves"].to_str().unwrap(),
            "-o",
            evidence.join("still.json").to_str().unwrap(),
            "--keep",
            still.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for (row, d, why) in [
        (
            "stage files of a scene cut off before its first frame",
            &empty,
            "0 frame",
        ),
        (
            "stage files of a scene where nothing moves",
            &still,
            "nothing moved",
        ),
    ] {
        if d == &empty {
            stage(
                "articulate-graph",
                &d.join("tracks.bin"),
                &d.join("graph.bin"),
            );
            stage(
                "articulate-cluster",
                &d.join("graph.bin"),
                &d.join("bodies.bin"),
            );
            stage(
                "articulate-joints",
                &d.join("bodies.bin"),
                &d.join("joints.bin"),
            );
        }
        for r in readers(&scene) {
            let input = d.join(r.reads).display().to_string();
            let out = d.join(format!("{}.out", r.binary.replace(' ', "-")));
            let expect = match (r.binary, d == &empty) {
                // The tracks readers: the cut stream, with no frame.
                (
                    "articulate-graph"
                    | "articulate-traj info"
                    | "articulate-traj export"
                    | "articulate-traj recover",
                    true,
                ) => Expect::CutOff {
                    file: input.clone(),
                },
                ("articulate-model", _) => Expect::Insufficient {
                    model: Some(out.clone()),
                    why,
                },
                ("articulate plan", _) => Expect::Fail {
                    file: input.clone(),
                    problem: &["no revolute joint"],
                },
                ("articulate render", true) => Expect::Fail {
                    file: input.clone(),
                    problem: &["no frame to draw on"],
                },
                (_, _) => Expect::Ok {
                    out: r.writes.then(|| out.clone()),
                },
            };
            cases.push(Case {
                input: row.into(),
                binary: r.binary,
                program: r.program,
                args: (r.args)(&input, &out),
                stdin: None,
                outputs: if matches!(expect, Expect::Fail { .. }) && r.writes {
                    vec![out]
                } else {
                    Vec::new()
                },
                expect,
            });
        }
    }

    // Missing and wrong frames paths.
    let missing = dir.join("no-such-frames");
    let m = missing.display().to_string();
    for (binary, program, args) in [
        ("articulate-track", "articulate-track", s(&[&m])),
        ("articulate run", "articulate", s(&["run", &m])),
    ] {
        cases.push(Case {
            input: "frames: missing folder".into(),
            binary,
            program,
            args,
            stdin: None,
            outputs: Vec::new(),
            expect: Expect::Fail {
                file: m.clone(),
                problem: &["no such", "No such"],
            },
        });
    }
    let a_file = folders["frames: one frame"].join("f0.png");
    let f = a_file.display().to_string();
    // A file that is not a folder is read as a y4m file, by both.
    for (binary, program, args) in [
        ("articulate-track", "articulate-track", s(&[&f])),
        ("articulate run", "articulate", s(&["run", &f])),
    ] {
        cases.push(Case {
            input: "frames: a file, not a folder".into(),
            binary,
            program,
            args,
            stdin: None,
            outputs: Vec::new(),
            expect: Expect::Fail {
                file: f.clone(),
                problem: &["not a YUV4MPEG2 stream"],
            },
        });
    }

    // Detection region, frame patterns and frame ranges: the same options, the same answers, from
    // the tracker and `articulate run`.
    detection_cases(
        &mut cases,
        &files,
        &outs,
        &common::small_scene("scissors", 0),
    );

    // YUV4MPEG2 on stdin (the tracker and `articulate run`).
    let y4m_out = outs.join("y4m.tracks");
    let y4m_model = outs.join("y4m.json");
    for (what, bytes, problem) in [
        ("y4m: empty stdin", Vec::new(), &["empty stream"][..]),
        (
            "y4m: text on stdin",
            b"hello\n".to_vec(),
            &["not a YUV4MPEG2 stream"][..],
        ),
        (
            "y4m: header claims 1000000x1000000",
            b"YUV4MPEG2 W1000000 H1000000 Cmono\nFRAME\n".to_vec(),
            &["too large"][..],
        ),
        (
            "y4m: header without a width",
            b"YUV4MPEG2 H48 Cmono\n".to_vec(),
            &["no width"][..],
        ),
        (
            "y4m: last frame truncated",
            y4m(64, 48, 3, 100),
            &["truncated"][..],
        ),
        (
            "y4m: garbage instead of a FRAME marker",
            [y4m(64, 48, 1, 0), b"GARBAGE\n".to_vec()].concat(),
            &["FRAME marker"][..],
        ),
    ] {
        let problem: &'static [&'static str] = problem;
        cases.push(Case {
            input: what.into(),
            binary: "articulate-track",
            program: "articulate-track",
            args: s(&["-", "-o", y4m_out.to_str().unwrap()]),
            stdin: Some(bytes.clone()),
            outputs: vec![y4m_out.clone()],
            expect: Expect::Fail {
                file: "<stdin>".into(),
                problem,
            },
        });
        cases.push(Case {
            input: what.into(),
            binary: "articulate run",
            program: "articulate",
            args: s(&["run", "-", "-o", y4m_model.to_str().unwrap()]),
            stdin: Some(bytes),
            outputs: vec![y4m_model.clone()],
            expect: Expect::Fail {
                file: "<stdin>".into(),
                problem,
            },
        });
    }

    // Edge lists (`articulate-cluster --edge-list`).
    for (k, (what, text, problem)) in [
        (
            "edge list: not numbers",
            &b"1 2\nx y\n"[..],
            &["line 2"][..],
        ),
        ("edge list: negative id", &b"1 -2\n"[..], &["line 1"][..]),
        (
            "edge list: too many fields",
            &b"1 2 3 4\n"[..],
            &["line 1"][..],
        ),
        (
            "edge list: not UTF-8",
            &b"1 2\n\xff\xfe\n"[..],
            &["UTF-8"][..],
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let path = files.join(format!("edges-{k}.txt"));
        std::fs::write(&path, text).unwrap();
        let p = path.display().to_string();
        let problem: &'static [&'static str] = problem;
        cases.push(Case {
            input: what.into(),
            binary: "articulate-cluster --edge-list",
            program: "articulate-cluster",
            args: s(&["--edge-list", &p]),
            stdin: None,
            outputs: Vec::new(),
            expect: Expect::Fail { file: p, problem },
        });
    }
    cases
}

/// Bad `--roi`, `--mask`, `--frames` and frame patterns, for `articulate-track` and `articulate
/// run` on the frames of `scene` (640x480).
fn detection_cases(cases: &mut Vec<Case>, files: &Path, outs: &Path, scene: &Path) {
    let frames = scene.display().to_string();
    let small = files.join("mask-small.png");
    common::flat_png(&small, 320, 240, 0);
    let full = files.join("mask-full.png");
    common::flat_png(&full, 640, 480, 255);
    let text = files.join("mask-text.png");
    std::fs::write(&text, b"not a picture").unwrap();
    let missing = files.join("mask-missing.png");
    let p = |q: &Path| q.display().to_string();
    let no_match = format!("{frames}/*.jpg");
    let dir_glob = format!("{}/*/frame_*.png", scene.parent().unwrap().display());
    // (row, options after the frames, input instead of the frames, expectation)
    let rows: Vec<(&str, Vec<String>, Option<String>, Expect)> = vec![
        (
            "--roi: outside the frames",
            s(&["--roi", "600,400,100,100"]),
            None,
            Expect::Fail {
                file: frames.clone(),
                problem: &["does not fit"],
            },
        ),
        (
            "--roi: empty (w = 0)",
            s(&["--roi", "10,10,0,5"]),
            None,
            Expect::Usage {
                problem: &["--roi", "empty"],
            },
        ),
        (
            "--roi: three numbers",
            s(&["--roi", "10,10,5"]),
            None,
            Expect::Usage {
                problem: &["--roi"],
            },
        ),
        (
            "--roi: not numbers",
            s(&["--roi", "a,b,c,d"]),
            None,
            Expect::Usage {
                problem: &["--roi"],
            },
        ),
        (
            "--roi: negative",
            s(&["--roi", "-1,0,10,10"]),
            None,
            Expect::Usage {
                problem: &["--roi"],
            },
        ),
        (
            "--mask: another size than the frames",
            s(&["--mask", &p(&small)]),
            None,
            Expect::Fail {
                file: p(&small),
                problem: &["the mask is 320x240"],
            },
        ),
        (
            "--mask: ignores every pixel",
            s(&["--mask", &p(&full)]),
            None,
            Expect::Fail {
                file: p(&full),
                problem: &["ignores every pixel"],
            },
        ),
        (
            "--mask: not an image",
            s(&["--mask", &p(&text)]),
            None,
            Expect::Fail {
                file: p(&text),
                problem: &["cannot decode"],
            },
        ),
        (
            "--mask: missing file",
            s(&["--mask", &p(&missing)]),
            None,
            Expect::Fail {
                file: p(&missing),
                problem: &["No such", "no such"],
            },
        ),
        (
            "--mask: no file given",
            s(&["--mask"]),
            None,
            Expect::Usage {
                problem: &["--mask"],
            },
        ),
        (
            "--frames: past the end",
            s(&["--frames", "100.."]),
            None,
            Expect::Fail {
                file: frames.clone(),
                problem: &["selects none"],
            },
        ),
        (
            "--frames: B before A",
            s(&["--frames", "9..3"]),
            None,
            Expect::Usage {
                problem: &["frame range"],
            },
        ),
        (
            "pattern: matches nothing",
            Vec::new(),
            Some(no_match.clone()),
            Expect::Fail {
                file: no_match,
                problem: &["no PNG or JPEG file matches"],
            },
        ),
        (
            "pattern: a wildcard in a folder name",
            Vec::new(),
            Some(dir_glob.clone()),
            Expect::Fail {
                file: dir_glob,
                problem: &["file name only"],
            },
        ),
    ];
    for (row, opts, input, expect) in rows {
        let input = input.unwrap_or_else(|| frames.clone());
        let k = common::unique();
        let tracks = outs.join(format!("det-{k}.tracks"));
        let model = outs.join(format!("det-{k}.json"));
        let mut track_args = s(&[&input, "-o", tracks.to_str().unwrap()]);
        track_args.extend(opts.iter().cloned());
        let mut run_args = s(&["run", &input, "-o", model.to_str().unwrap()]);
        run_args.extend(opts.iter().cloned());
        for (binary, program, args, out) in [
            ("articulate-track", "articulate-track", track_args, tracks),
            ("articulate run", "articulate", run_args, model),
        ] {
            cases.push(Case {
                input: row.into(),
                binary,
                program,
                args,
                stdin: None,
                outputs: vec![out],
                expect: expect.clone(),
            });
        }
    }
}

/// Rows that differ only by offset or bit are one row of the printed summary.
fn summary_row(input: &str) -> String {
    if input.starts_with("truncated at byte") {
        "truncated (at 17 to 20 offsets)".into()
    } else if input.starts_with("bit ") && input.ends_with(" flipped") {
        "a bit flipped (in every header field and in the payload)".into()
    } else {
        input.to_string()
    }
}

fn ins(why: &'static str) -> Expect {
    Expect::Insufficient { model: None, why }
}

#[test]
fn bad_input_matrix() {
    let dir = common::temp_dir("bad-input-matrix");
    let cases = build_cases(&dir);
    let mut failures = Vec::new();
    // row -> column -> outcome, for the printed summary.
    let mut matrix: BTreeMap<String, BTreeMap<&'static str, &'static str>> = BTreeMap::new();
    let mut columns: Vec<&'static str> = Vec::new();
    for case in &cases {
        let result = if case.binary == "stage pipe" {
            let run = common::pipe(Path::new(&case.args[0]), &[]);
            if run.codes.iter().any(|c| *c != Some(0)) || run.stderr.contains("panicked") {
                Err(format!("exit codes {:?}: {}", run.codes, run.stderr))
            } else {
                let out = Output {
                    status: std::process::ExitStatus::default(),
                    stdout: run.stdout,
                    stderr: Vec::new(),
                };
                check(case, &out)
            }
        } else {
            let args: Vec<&str> = case.args.iter().map(|a| a.as_str()).collect();
            let out = common::run(case.program, &args, case.stdin.as_deref());
            check(case, &out)
        };
        if let Err(m) = result {
            failures.push(format!("{} | {}: {m}", case.input, case.binary));
        }
        if !columns.contains(&case.binary) {
            columns.push(case.binary);
        }
        let row = summary_row(&case.input);
        let cell = matrix
            .entry(row)
            .or_default()
            .entry(case.binary)
            .or_insert("");
        let label = case.expect.label();
        if cell.is_empty() || *cell == label {
            *cell = label;
        } else {
            *cell = "1 / 0 cut";
        }
    }
    let mut table = format!("| input | {} |\n|---|", columns.join(" | "));
    table += &"---|".repeat(columns.len());
    table.push('\n');
    for (row, cells) in &matrix {
        table += &format!("| {row} |");
        for c in &columns {
            table += &format!(" {} |", cells.get(c).copied().unwrap_or(""));
        }
        table.push('\n');
    }
    eprintln!("{} cases\n{table}", cases.len());
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    std::fs::remove_dir_all(&dir).ok();
}
