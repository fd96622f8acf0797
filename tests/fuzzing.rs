//! The fuzz harnesses: one function per decoder, called by the `cargo fuzz` targets in `fuzz/`
//! and by `tests/tests/regression.rs` on every input the fuzzers ever found to crash (kept in
//! `tests/regression/<target>/`), so a fixed crash stays fixed in the normal, stable test suite.
//!
//! Each harness feeds arbitrary bytes to a decoder and checks what must hold whatever the bytes:
//! no panic (a panic is the crash the fuzzer reports), every error is one line naming the file,
//! and whatever decodes and validates can be used by the next stage without error. The payload
//! harnesses (`graph`, `bodies`, `joints`, `tracks`) wrap the fuzz input in a container with
//! correct checksums, so the fuzzer explores the payload decoder and the stage behind it instead
//! of stopping at the CRC; `container` fuzzes the raw file, header and checksums included.
//!
//! The harnesses are in this crate, not in `fuzz/`, because the regression test must run them on
//! stable without libFuzzer.

use articulate_cluster::{BodySet, HcsParams};
use articulate_format::{FormatError, Kind, Payload, HEADER_LEN, MAGIC};
use articulate_graph::DistanceGraph;
use articulate_joints::{JointParams, JointSet};
use articulate_model::{Model, ModelParams};
use articulate_traj::{TrajError, TRACKS_VERSION};

/// The name every harness gives its input; errors must start with it.
pub const FILE: &str = "fuzz-input";

/// A fuzz harness: arbitrary bytes in, a panic on a violated property.
pub type Harness = fn(&[u8]);

/// Every harness, by the name of its fuzz target (and of its folder in `tests/regression/`).
pub const TARGETS: [(&str, Harness); 7] = [
    ("container", container),
    ("tracks", tracks),
    ("graph", graph),
    ("bodies", bodies),
    ("joints", joints),
    ("edgelist", edgelist),
    ("y4m", y4m),
];

/// An error message must be one line that names the input.
fn check_message(msg: &str) {
    assert!(
        msg.starts_with(&format!("{FILE}: ")),
        "error does not name the file: {msg}"
    );
    assert!(!msg.contains('\n'), "error is not one line: {msg:?}");
}

fn check_format_error(e: &FormatError) {
    check_message(&e.to_string());
}

fn check_traj_error(e: &TrajError) {
    check_message(&e.to_string());
}

/// A container header for `payload` with correct checksums (the layout of `articulate-format`).
pub fn header(kind: Kind, version: u16, streamed: bool, payload: &[u8]) -> [u8; HEADER_LEN] {
    let mut b = [0u8; HEADER_LEN];
    b[0..8].copy_from_slice(&MAGIC);
    b[8..10].copy_from_slice(&(kind as u16).to_le_bytes());
    b[10..12].copy_from_slice(&version.to_le_bytes());
    b[12..16].copy_from_slice(&u32::from(streamed).to_le_bytes());
    let (len, crc) = if streamed {
        (u64::MAX, 0)
    } else {
        (payload.len() as u64, crc32fast::hash(payload))
    };
    b[16..24].copy_from_slice(&len.to_le_bytes());
    b[24..28].copy_from_slice(&crc.to_le_bytes());
    let hcrc = crc32fast::hash(&b[0..28]);
    b[28..32].copy_from_slice(&hcrc.to_le_bytes());
    b
}

/// A whole container of kind `T` around `payload`.
pub fn wrap<T: Payload>(payload: &[u8]) -> Vec<u8> {
    let mut v = header(T::KIND, T::VERSION, false, payload).to_vec();
    v.extend_from_slice(payload);
    v
}

/// Decode a payload wrapped as a `T` container; decoding errors are checked and give `None`.
fn decode_payload<T: Payload>(payload: &[u8]) -> Option<(T, Vec<u8>)> {
    let file = wrap::<T>(payload);
    match articulate_format::decode::<T, _>(&mut file.as_slice(), FILE) {
        Ok(v) => Some((v, file)),
        Err(e) => {
            check_format_error(&e);
            None
        }
    }
}

/// Re-encoding what was decoded gives the same bytes (bincode with fixed-width integers has one
/// encoding per value), so a reader and a writer agree on every file.
fn check_reencode<T: Payload>(value: &T, file: &[u8]) {
    let mut again = Vec::new();
    articulate_format::encode(&mut again, value).expect("a decoded value encodes");
    assert!(again == file, "decode then encode changed the bytes");
}

/// Raw bytes as a whole file of every kind, and as a tracks stream.
pub fn container(data: &[u8]) {
    match articulate_format::decode::<DistanceGraph, _>(&mut &data[..], FILE) {
        Ok(g) => {
            let _ = g.validate();
        }
        Err(e) => check_format_error(&e),
    }
    match articulate_format::decode::<BodySet, _>(&mut &data[..], FILE) {
        Ok(b) => {
            let _ = b.validate();
        }
        Err(e) => check_format_error(&e),
    }
    match articulate_format::decode::<JointSet, _>(&mut &data[..], FILE) {
        Ok(j) => {
            let _ = j.validate();
        }
        Err(e) => check_format_error(&e),
    }
    match articulate_traj::read_tracks(&mut &data[..], FILE) {
        Ok(r) => assert_eq!(r.truncated, r.truncation.is_some()),
        Err(e) => check_traj_error(&e),
    }
}

/// The fuzz input as the records of a tracks stream: a flags byte (bit 0: close the stream with
/// its end marker; otherwise it is cut off after the last record), then records as `u16 LE
/// length, bytes`, each written with its correct length and CRC, so the fuzzer reaches the record
/// decoder and the track-set checks.
pub fn tracks_stream(data: &[u8]) -> Vec<u8> {
    let Some((&flags, mut rest)) = data.split_first() else {
        return header(Kind::Tracks, TRACKS_VERSION, true, &[]).to_vec();
    };
    let mut out = header(Kind::Tracks, TRACKS_VERSION, true, &[]).to_vec();
    while rest.len() >= 2 {
        let len = u16::from_le_bytes([rest[0], rest[1]]) as usize;
        let rec = &rest[2..(2 + len).min(rest.len())];
        rest = &rest[2 + rec.len()..];
        if rec.is_empty() {
            // A zero length is the end marker's; an empty record cannot be written.
            continue;
        }
        out.extend_from_slice(&(rec.len() as u32).to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(rec).to_le_bytes());
        out.extend_from_slice(rec);
    }
    if flags & 1 == 1 {
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&0xFFFF_FFFFu32.to_le_bytes());
    }
    out
}

/// The inverse of [`tracks_stream`] for seeds: a tracks file's records in the harness's layout.
/// Records longer than 65535 bytes do not fit and end the seed there.
pub fn tracks_seed(file: &[u8]) -> Vec<u8> {
    let mut out = vec![1u8];
    let mut at = HEADER_LEN;
    while at + 8 <= file.len() {
        let len = u32::from_le_bytes(file[at..at + 4].try_into().expect("4 bytes")) as usize;
        if len == 0 || len > u16::MAX as usize || at + 8 + len > file.len() {
            break;
        }
        out.extend_from_slice(&(len as u16).to_le_bytes());
        out.extend_from_slice(&file[at + 8..at + 8 + len]);
        at += 8 + len;
    }
    out
}

/// A tracks stream: read it; what reads must write back and read the same, and go through every
/// stage to a model.
pub fn tracks(data: &[u8]) {
    let file = tracks_stream(data);
    let read = match articulate_traj::read_tracks(&mut file.as_slice(), FILE) {
        Ok(r) => r,
        Err(e) => return check_traj_error(&e),
    };
    assert_eq!(read.truncated, read.truncation.is_some());
    let set = read.tracks;
    let bytes = set.write(Vec::new()).expect("a read track set writes");
    let back = articulate_traj::read_tracks(&mut bytes.as_slice(), "again")
        .expect("a written track set reads");
    assert!(!back.truncated);
    assert_eq!(back.tracks, set, "write then read changed the track set");
    // Every valid track set goes through every stage to a model, without an error: too little
    // data is an empty graph, and the model says so.
    let g = articulate_graph::build_graph(&set, &articulate_graph::GraphParams::default())
        .expect("the graph stage accepts every valid track set");
    g.validate().expect("the graph stage writes a valid graph");
    let b = articulate_cluster::cluster_graph(g, &HcsParams::default())
        .expect("the cluster stage accepts the graph stage's output");
    b.validate().expect("the cluster stage writes valid bodies");
    let j = articulate_joints::find_joints(b, &JointParams::default())
        .expect("the joint stage accepts the cluster stage's output");
    j.validate()
        .expect("the joint stage writes a valid joint set");
    let model = articulate_model::build_model(&j, &ModelParams::default());
    Model::from_json(&model.to_json_pretty()).expect("a built model reads back");
    if model.joints.is_empty() && model.bodies.len() < 2 {
        assert!(
            model.insufficient_evidence.is_some(),
            "a model without structure says why"
        );
    }
}

/// A graph payload: decode, validate; a valid graph clusters into valid bodies.
pub fn graph(data: &[u8]) {
    let Some((g, file)) = decode_payload::<DistanceGraph>(data) else {
        return;
    };
    check_reencode(&g, &file);
    if g.validate().is_err() {
        return;
    }
    let bodies = articulate_cluster::cluster_graph(g, &HcsParams::default())
        .expect("the cluster stage accepts every valid graph");
    bodies
        .validate()
        .expect("the cluster stage writes valid bodies");
}

/// A bodies payload: decode, validate; valid bodies give a valid joint set.
pub fn bodies(data: &[u8]) {
    let Some((b, file)) = decode_payload::<BodySet>(data) else {
        return;
    };
    check_reencode(&b, &file);
    if b.validate().is_err() {
        return;
    }
    let joints = articulate_joints::find_joints(b, &JointParams::default())
        .expect("the joint stage accepts every valid body set");
    joints
        .validate()
        .expect("the joint stage writes a valid joint set");
}

/// A joints payload: decode, validate; a valid joint set gives a model that reads back, and its
/// URDF and DOT.
pub fn joints(data: &[u8]) {
    let Some((j, file)) = decode_payload::<JointSet>(data) else {
        return;
    };
    check_reencode(&j, &file);
    if j.validate().is_err() {
        return;
    }
    let model = articulate_model::build_model(&j, &ModelParams::default());
    let json = model.to_json_pretty();
    let back = Model::from_json(&json).expect("a built model reads back");
    assert_eq!(back.joints.len(), model.joints.len());
    let _ = articulate_model::to_urdf(&model, 0.001, "fuzz");
    let _ = articulate_model::to_dot(&model);
}

/// Largest graph the edge-list harness clusters (HCS is cubic; the parser is what is fuzzed).
const EDGE_LIST_MAX_VERTICES: u32 = 256;

/// An edge list: parse; errors name the line; what parses clusters.
pub fn edgelist(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let list = match articulate_cluster::parse_edge_list(text) {
        Ok(l) => l,
        Err(e) => {
            let m = e.to_string();
            assert!(m.starts_with("line "), "error does not name the line: {m}");
            assert!(!m.contains('\n'), "error is not one line: {m:?}");
            return;
        }
    };
    assert!(list.ids.windows(2).all(|w| w[0] < w[1]));
    if list.n() > EDGE_LIST_MAX_VERTICES {
        return;
    }
    let c = list
        .cluster(&HcsParams::default())
        .expect("every parsed edge list clusters");
    let _ = articulate_cluster::format_clusters(&c, &list.ids);
}

/// Largest frame the y4m harness reads (a header may claim up to 2^28 pixels, which the reader
/// allocates; reading such frames would only slow the fuzzer down).
const Y4M_MAX_PIXELS: u64 = 1 << 20;

/// A YUV4MPEG2 stream: parse the header, read every frame; errors name the stream.
pub fn y4m(data: &[u8]) {
    let mut src = match articulate_track::Y4mSource::new(data, FILE) {
        Ok(s) => s,
        Err(e) => return check_message(&e.to_string()),
    };
    let (w, h) = src.dimensions();
    assert!(w > 0 && h > 0);
    if w as u64 * h as u64 > Y4M_MAX_PIXELS {
        return;
    }
    loop {
        match src.read_frame() {
            Ok(Some(f)) => assert_eq!((f.width(), f.height()), (w, h)),
            Ok(None) => break,
            Err(e) => {
                check_message(&e.to_string());
                break;
            }
        }
    }
}
