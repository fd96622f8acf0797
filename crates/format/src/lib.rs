//! The intermediate-file container every articulate stage reads and writes.
//!
//! Takes a serde value (a stage's output) and gives bytes on disk or on a pipe; and back. Every file
//! starts with a fixed 32-byte header so that a reader can tell, before decoding anything, whether the
//! file is an articulate file at all, which stage wrote it, whether this build understands its version,
//! and whether it is complete and uncorrupted:
//!
//! | offset | size | field                                                         |
//! |--------|------|---------------------------------------------------------------|
//! | 0      | 8    | magic `b"ARTICLT\x1a"`                                        |
//! | 8      | 2    | payload kind (u16 LE, see [`Kind`])                           |
//! | 10     | 2    | format version of that kind (u16 LE)                          |
//! | 12     | 4    | flags (u32 LE; bit 0: streamed)                               |
//! | 16     | 8    | payload length in bytes (u64 LE; `u64::MAX` when streamed)    |
//! | 24     | 4    | CRC-32 of the payload (0 when streamed)                       |
//! | 28     | 4    | CRC-32 of bytes 0..28 (catches a damaged header)              |
//!
//! A *whole* file is followed by exactly `payload length` bytes of bincode 2 (serde, fixed-width
//! little-endian integers). A *streamed* file (the tracker's output, written while frames arrive) is
//! followed by records, each `u32 length, u32 CRC-32, bytes`, and closed by an end marker (length 0,
//! CRC `0xFFFF_FFFF`), so a reader of a file cut off by a crash still gets every complete record and is
//! told the file was cut off ([`Problem::Truncated`]).
//!
//! The bincode codec is confined to the private `codec` module, so it can be swapped without touching
//! a stage.
//!
//! ```
//! use articulate_format::{Kind, Payload, decode, encode};
//! #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
//! struct Numbers(Vec<u32>);
//! impl Payload for Numbers { const KIND: Kind = Kind::Graph; const VERSION: u16 = 1; }
//!
//! let mut bytes = Vec::new();
//! encode(&mut bytes, &Numbers(vec![1, 2, 3])).unwrap();
//! let back: Numbers = decode(&mut bytes.as_slice(), "memory").unwrap();
//! assert_eq!(back, Numbers(vec![1, 2, 3]));
//! // Another stage's reader refuses it, naming what it found.
//! #[derive(serde::Serialize, serde::Deserialize, Debug)]
//! struct Other;
//! impl Payload for Other { const KIND: Kind = Kind::Tracks; const VERSION: u16 = 1; }
//! let err = decode::<Other, _>(&mut bytes.as_slice(), "memory").unwrap_err();
//! assert_eq!(err.to_string(), "memory: wrong kind of file: this is a graph file (from articulate-graph), expected a tracks file (from articulate-track)");
//! ```

mod atomic;
mod codec;

use std::fmt;
use std::io::{self, Read, Write};

pub use atomic::{write_atomic, AtomicFile};

/// The eight magic bytes at the start of every articulate intermediate file.
pub const MAGIC: [u8; 8] = *b"ARTICLT\x1a";
/// Size of the fixed header in bytes.
pub const HEADER_LEN: usize = 32;
/// Largest payload or record this build will read (1 GiB): a header claiming more is refused before
/// any allocation, so a corrupt length of 2^60 cannot exhaust memory.
pub const MAX_PAYLOAD_LEN: u64 = 1 << 30;
/// Largest single streamed record (64 MiB).
pub const MAX_RECORD_LEN: u32 = 64 << 20;
const FLAG_STREAMED: u32 = 1;
const STREAMED_LEN: u64 = u64::MAX;
const END_CRC: u32 = 0xFFFF_FFFF;

/// What a file holds: which stage wrote it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum Kind {
    /// Feature tracks from `articulate-track` (streamed).
    Tracks = 1,
    /// The distance graph from `articulate-graph`.
    Graph = 2,
    /// Rigid bodies from `articulate-cluster`.
    Bodies = 3,
    /// Joints between bodies from `articulate-joints`.
    Joints = 4,
}

impl Kind {
    /// The kind with this on-disk code, if any.
    pub fn from_code(code: u16) -> Option<Kind> {
        Some(match code {
            1 => Kind::Tracks,
            2 => Kind::Graph,
            3 => Kind::Bodies,
            4 => Kind::Joints,
            _ => return None,
        })
    }
    /// The lowercase name used in messages and docs.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Tracks => "tracks",
            Kind::Graph => "graph",
            Kind::Bodies => "bodies",
            Kind::Joints => "joints",
        }
    }
    /// The binary that writes this kind, for hints in error messages.
    pub fn producer(self) -> &'static str {
        match self {
            Kind::Tracks => "articulate-track",
            Kind::Graph => "articulate-graph",
            Kind::Bodies => "articulate-cluster",
            Kind::Joints => "articulate-joints",
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A value that can be stored in a container: it names its kind and the version of its layout.
pub trait Payload: serde::Serialize + serde::de::DeserializeOwned {
    /// The kind written in the header.
    const KIND: Kind;
    /// The layout version written in the header; readers refuse any other version (newer: upgrade;
    /// older: the stage must run again).
    const VERSION: u16;
}

/// What went wrong with a file, without its name (see [`FormatError`]).
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// Reading or writing failed.
    #[error("{0}")]
    Io(#[from] io::Error),
    /// The file is empty.
    #[error("file is empty, expected an articulate {expected} file")]
    Empty { expected: Kind },
    /// The magic bytes are wrong: not an articulate file.
    #[error("not an articulate intermediate file (bad magic bytes); expected a {expected} file from {}", expected.producer())]
    BadMagic { expected: Kind },
    /// The header checksum does not match: the header is damaged.
    #[error("header is damaged (header checksum mismatch)")]
    HeaderChecksum,
    /// The file is of another kind.
    #[error("wrong kind of file: this is {}, expected a {expected} file (from {})", describe_kind(*found), expected.producer())]
    WrongKind { expected: Kind, found: u16 },
    /// The file was written by a newer version of the format.
    #[error("{kind} format version {found} is newer than this build supports (up to {supported}); upgrade articulate")]
    NewerVersion {
        kind: Kind,
        found: u16,
        supported: u16,
    },
    /// The file was written by an older version of the format, whose layout this build does not
    /// read.
    #[error("{kind} format version {found} is older than this build reads ({supported}); run the stage that wrote it again")]
    OlderVersion {
        kind: Kind,
        found: u16,
        supported: u16,
    },
    /// The header is inconsistent (flags, lengths).
    #[error("invalid header: {0}")]
    BadHeader(String),
    /// The payload claims to be larger than any file this build reads.
    #[error(
        "payload length {0} bytes exceeds the limit of {MAX_PAYLOAD_LEN} bytes (corrupt header?)"
    )]
    TooLarge(u64),
    /// A streamed record claims to be larger than any record this build reads.
    #[error("record length {0} bytes exceeds the limit of {MAX_RECORD_LEN} bytes (corrupt file?)")]
    RecordTooLarge(u64),
    /// The file ends early.
    #[error("file is truncated: {0}")]
    Truncated(String),
    /// The payload checksum does not match: the data is corrupt.
    #[error(
        "payload is corrupt (checksum mismatch: stored {stored:08x}, computed {computed:08x})"
    )]
    Checksum { stored: u32, computed: u32 },
    /// The payload does not decode as the expected type.
    #[error("payload does not decode: {0}")]
    Decode(String),
    /// The value could not be encoded.
    #[error("could not encode: {0}")]
    Encode(String),
    /// The payload decodes but its content is invalid (stage-specific check).
    #[error("invalid content: {0}")]
    Invalid(String),
}

fn describe_kind(code: u16) -> String {
    match Kind::from_code(code) {
        Some(k) => format!("a {k} file (from {})", k.producer()),
        None => format!("a file of unknown kind {code}"),
    }
}

/// A [`Problem`] with the name of the file it concerns (`-` or `<stdin>` for a pipe).
#[derive(Debug, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct FormatError {
    /// The file, as the user named it.
    pub file: String,
    /// What is wrong with it.
    pub problem: Problem,
}

impl FormatError {
    /// Attach a file name to a problem.
    pub fn new(file: impl Into<String>, problem: Problem) -> Self {
        FormatError {
            file: file.into(),
            problem,
        }
    }
    /// True when the file was cut off (the complete part may still be usable).
    pub fn is_truncated(&self) -> bool {
        matches!(self.problem, Problem::Truncated(_))
    }
}

/// The parsed fixed header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Kind code as stored (may be unknown to this build).
    pub kind: u16,
    /// Layout version.
    pub version: u16,
    /// Whether records follow instead of one payload.
    pub streamed: bool,
    /// Payload length (meaningless when streamed).
    pub payload_len: u64,
    /// Payload CRC-32 (0 when streamed).
    pub payload_crc: u32,
}

impl Header {
    fn to_bytes(self) -> [u8; HEADER_LEN] {
        let mut b = [0u8; HEADER_LEN];
        b[0..8].copy_from_slice(&MAGIC);
        b[8..10].copy_from_slice(&self.kind.to_le_bytes());
        b[10..12].copy_from_slice(&self.version.to_le_bytes());
        let flags = if self.streamed { FLAG_STREAMED } else { 0 };
        b[12..16].copy_from_slice(&flags.to_le_bytes());
        b[16..24].copy_from_slice(&self.payload_len.to_le_bytes());
        b[24..28].copy_from_slice(&self.payload_crc.to_le_bytes());
        let crc = crc32fast::hash(&b[0..28]);
        b[28..32].copy_from_slice(&crc.to_le_bytes());
        b
    }
}

/// Read as many bytes as available up to `buf.len()`; returns the count (short only at end of file).
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// Read and validate the header of a file expected to hold `T`.
pub fn read_header<T: Payload, R: Read>(r: &mut R) -> Result<Header, Problem> {
    read_header_for(r, T::KIND, T::VERSION)
}

/// Read and validate a header against an expected kind and supported version.
pub fn read_header_for<R: Read>(
    r: &mut R,
    expected: Kind,
    supported: u16,
) -> Result<Header, Problem> {
    let mut b = [0u8; HEADER_LEN];
    let n = read_full(r, &mut b)?;
    if n == 0 {
        return Err(Problem::Empty { expected });
    }
    if n < 8 || b[0..8] != MAGIC {
        // A few bytes that start like the magic are a cut-off file; anything else is not ours.
        if n < 8 && MAGIC.starts_with(&b[..n]) {
            return Err(Problem::Truncated(format!(
                "{n} of {HEADER_LEN} header bytes"
            )));
        }
        return Err(Problem::BadMagic { expected });
    }
    if n < HEADER_LEN {
        return Err(Problem::Truncated(format!(
            "{n} of {HEADER_LEN} header bytes"
        )));
    }
    let stored = u32::from_le_bytes(b[28..32].try_into().expect("4 bytes"));
    if crc32fast::hash(&b[0..28]) != stored {
        return Err(Problem::HeaderChecksum);
    }
    let kind = u16::from_le_bytes([b[8], b[9]]);
    let version = u16::from_le_bytes([b[10], b[11]]);
    let flags = u32::from_le_bytes(b[12..16].try_into().expect("4 bytes"));
    let payload_len = u64::from_le_bytes(b[16..24].try_into().expect("8 bytes"));
    let payload_crc = u32::from_le_bytes(b[24..28].try_into().expect("4 bytes"));
    if kind != expected as u16 {
        return Err(Problem::WrongKind {
            expected,
            found: kind,
        });
    }
    if version > supported {
        return Err(Problem::NewerVersion {
            kind: expected,
            found: version,
            supported,
        });
    }
    if version == 0 {
        return Err(Problem::BadHeader("version 0 does not exist".into()));
    }
    // A build decodes exactly its own layout of each kind: an older layout is not misread.
    if version < supported {
        return Err(Problem::OlderVersion {
            kind: expected,
            found: version,
            supported,
        });
    }
    if flags & !FLAG_STREAMED != 0 {
        return Err(Problem::BadHeader(format!("unknown flags {flags:#x}")));
    }
    let streamed = flags & FLAG_STREAMED != 0;
    if streamed != (payload_len == STREAMED_LEN) {
        return Err(Problem::BadHeader(
            "streamed flag and payload length disagree".into(),
        ));
    }
    if !streamed && payload_len > MAX_PAYLOAD_LEN {
        return Err(Problem::TooLarge(payload_len));
    }
    Ok(Header {
        kind,
        version,
        streamed,
        payload_len,
        payload_crc,
    })
}

/// Write `value` as a whole (non-streamed) container.
pub fn encode<T: Payload, W: Write + ?Sized>(w: &mut W, value: &T) -> Result<(), Problem> {
    let payload = codec::to_bytes(value)?;
    let header = Header {
        kind: T::KIND as u16,
        version: T::VERSION,
        streamed: false,
        payload_len: payload.len() as u64,
        payload_crc: crc32fast::hash(&payload),
    };
    w.write_all(&header.to_bytes())?;
    w.write_all(&payload)?;
    w.flush()?;
    Ok(())
}

/// Read a whole container holding `T`; `file` names the source in errors.
pub fn decode<T: Payload, R: Read>(r: &mut R, file: &str) -> Result<T, FormatError> {
    decode_problem(r).map_err(|p| FormatError::new(file, p))
}

fn decode_problem<T: Payload, R: Read>(r: &mut R) -> Result<T, Problem> {
    let h = read_header::<T, R>(r)?;
    if h.streamed {
        return Err(Problem::BadHeader(format!(
            "this {} file is a stream of records; read it with the stream reader",
            T::KIND
        )));
    }
    // `take` + `read_to_end` grows the buffer as bytes arrive, so a lying length costs nothing.
    let mut payload = Vec::new();
    r.take(h.payload_len).read_to_end(&mut payload)?;
    if (payload.len() as u64) < h.payload_len {
        return Err(Problem::Truncated(format!(
            "payload has {} of {} bytes",
            payload.len(),
            h.payload_len
        )));
    }
    let computed = crc32fast::hash(&payload);
    if computed != h.payload_crc {
        return Err(Problem::Checksum {
            stored: h.payload_crc,
            computed,
        });
    }
    let mut extra = [0u8; 1];
    if read_full(r, &mut extra)? != 0 {
        return Err(Problem::BadHeader(
            "trailing bytes after the payload".into(),
        ));
    }
    codec::from_bytes(&payload)
}

/// Writes a streamed container: a header, then one record per [`StreamWriter::record`] call, then an
/// end marker on [`StreamWriter::finish`]. Each record is flushed so a reader (or a crash) sees whole
/// records only.
pub struct StreamWriter<W: Write> {
    inner: W,
    records: u64,
}

impl<W: Write> StreamWriter<W> {
    /// Start a stream of kind `kind`, version `version`.
    pub fn new(mut inner: W, kind: Kind, version: u16) -> Result<Self, Problem> {
        let header = Header {
            kind: kind as u16,
            version,
            streamed: true,
            payload_len: STREAMED_LEN,
            payload_crc: 0,
        };
        inner.write_all(&header.to_bytes())?;
        Ok(StreamWriter { inner, records: 0 })
    }
    /// Append one record.
    pub fn record<T: serde::Serialize>(&mut self, value: &T) -> Result<(), Problem> {
        let bytes = codec::to_bytes(value)?;
        if bytes.len() as u64 > MAX_RECORD_LEN as u64 {
            return Err(Problem::Encode(format!(
                "record of {} bytes exceeds the limit",
                bytes.len()
            )));
        }
        // One write per record keeps a killed writer from leaving a half header on most systems;
        // the reader tolerates a half record either way.
        let mut buf = Vec::with_capacity(8 + bytes.len());
        buf.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
        buf.extend_from_slice(&crc32fast::hash(&bytes).to_le_bytes());
        buf.extend_from_slice(&bytes);
        self.inner.write_all(&buf)?;
        self.inner.flush()?;
        self.records += 1;
        Ok(())
    }
    /// Number of records written so far.
    pub fn records(&self) -> u64 {
        self.records
    }
    /// Write the end marker and return the inner writer.
    pub fn finish(mut self) -> Result<W, Problem> {
        self.inner.write_all(&0u32.to_le_bytes())?;
        self.inner.write_all(&END_CRC.to_le_bytes())?;
        self.inner.flush()?;
        Ok(self.inner)
    }
}

/// Reads a streamed container record by record.
pub struct StreamReader<R: Read> {
    inner: R,
    /// Version found in the header.
    pub version: u16,
    records: u64,
    done: bool,
}

impl<R: Read> StreamReader<R> {
    /// Open a stream expected to be of `kind`, supporting versions up to `supported`.
    pub fn new(mut inner: R, kind: Kind, supported: u16) -> Result<Self, Problem> {
        let h = read_header_for(&mut inner, kind, supported)?;
        if !h.streamed {
            return Err(Problem::BadHeader(format!(
                "expected a streamed {kind} file, found a whole one"
            )));
        }
        Ok(StreamReader {
            inner,
            version: h.version,
            records: 0,
            done: false,
        })
    }
    /// The next record, `Ok(None)` at the end marker, `Err(Problem::Truncated)` if the file was cut off
    /// (after every complete record has been returned).
    // Not `Iterator::next`: the record type is chosen per call, and the end is `Ok(None)`, so a
    // reader can mix record kinds and still tell a clean end from a truncated file.
    #[allow(clippy::should_implement_trait)]
    pub fn next<T: serde::de::DeserializeOwned>(&mut self) -> Result<Option<T>, Problem> {
        if self.done {
            return Ok(None);
        }
        let mut head = [0u8; 8];
        let n = read_full(&mut self.inner, &mut head)?;
        if n < 8 {
            self.done = true;
            return Err(Problem::Truncated(format!(
                "stream ends after {} complete records without its end marker",
                self.records
            )));
        }
        let len = u32::from_le_bytes(head[0..4].try_into().expect("4 bytes"));
        let crc = u32::from_le_bytes(head[4..8].try_into().expect("4 bytes"));
        if len == 0 {
            self.done = true;
            if crc != END_CRC {
                return Err(Problem::BadHeader("damaged end marker".into()));
            }
            let mut extra = [0u8; 1];
            if read_full(&mut self.inner, &mut extra)? != 0 {
                return Err(Problem::BadHeader(
                    "trailing bytes after the end marker".into(),
                ));
            }
            return Ok(None);
        }
        if len > MAX_RECORD_LEN {
            self.done = true;
            // Not `TooLarge`: that names the 1 GiB payload limit, and a user reading the message
            // would look for the wrong number.
            return Err(Problem::RecordTooLarge(len as u64));
        }
        let mut bytes = Vec::new();
        (&mut self.inner).take(len as u64).read_to_end(&mut bytes)?;
        if bytes.len() < len as usize {
            self.done = true;
            return Err(Problem::Truncated(format!(
                "record {} has {} of {} bytes; {} complete records precede it",
                self.records + 1,
                bytes.len(),
                len,
                self.records
            )));
        }
        let computed = crc32fast::hash(&bytes);
        if computed != crc {
            self.done = true;
            return Err(Problem::Checksum {
                stored: crc,
                computed,
            });
        }
        self.records += 1;
        codec::from_bytes(&bytes)
            .map(Some)
            .inspect_err(|_| self.done = true)
    }
    /// Complete records read so far.
    pub fn records(&self) -> u64 {
        self.records
    }
}

/// Encode a serde value with the container's codec, without a header (for hashing, tests, tools).
pub fn to_codec_bytes<T: serde::Serialize>(value: &T) -> Result<Vec<u8>, Problem> {
    codec::to_bytes(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug, Clone)]
    struct P {
        a: Vec<u32>,
        b: f32,
    }
    impl Payload for P {
        const KIND: Kind = Kind::Bodies;
        const VERSION: u16 = 2;
    }

    fn sample() -> Vec<u8> {
        let mut v = Vec::new();
        encode(
            &mut v,
            &P {
                a: vec![1, 2, 3, 400_000],
                b: 1.5,
            },
        )
        .unwrap();
        v
    }

    #[test]
    fn round_trip() {
        let v = sample();
        let p: P = decode(&mut v.as_slice(), "x").unwrap();
        assert_eq!(
            p,
            P {
                a: vec![1, 2, 3, 400_000],
                b: 1.5
            }
        );
    }

    #[test]
    fn every_truncation_is_an_error() {
        let v = sample();
        for cut in 0..v.len() {
            let e = decode::<P, _>(&mut &v[..cut], "x").unwrap_err();
            let msg = e.to_string();
            assert!(msg.starts_with("x: "), "{msg}");
            if cut == 0 {
                assert!(msg.contains("empty"), "{msg}");
            } else {
                assert!(e.is_truncated(), "cut {cut}: {msg}");
            }
        }
    }

    #[test]
    fn every_bit_flip_is_caught() {
        let v = sample();
        for i in 0..v.len() * 8 {
            let mut w = v.clone();
            w[i / 8] ^= 1 << (i % 8);
            assert!(
                decode::<P, _>(&mut w.as_slice(), "x").is_err(),
                "flip {i} accepted"
            );
        }
    }

    #[test]
    fn wrong_kind_and_other_versions() {
        #[derive(serde::Serialize, serde::Deserialize, Debug)]
        struct Q;
        impl Payload for Q {
            const KIND: Kind = Kind::Graph;
            const VERSION: u16 = 1;
        }
        let v = sample();
        let e = decode::<Q, _>(&mut v.as_slice(), "f.bodies")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("wrong kind") && e.contains("bodies") && e.contains("graph"),
            "{e}"
        );
        #[derive(serde::Serialize, serde::Deserialize, Debug)]
        struct Old;
        impl Payload for Old {
            const KIND: Kind = Kind::Bodies;
            const VERSION: u16 = 1;
        }
        let e = decode::<Old, _>(&mut v.as_slice(), "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("newer"), "{e}");
        // And a reader of a newer layout refuses the older file instead of misreading it.
        #[derive(serde::Serialize, serde::Deserialize, Debug)]
        struct Newer;
        impl Payload for Newer {
            const KIND: Kind = Kind::Bodies;
            const VERSION: u16 = 3;
        }
        let e = decode::<Newer, _>(&mut v.as_slice(), "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("older") && e.contains("again"), "{e}");
    }

    #[test]
    fn huge_length_does_not_allocate() {
        let h = Header {
            kind: Kind::Bodies as u16,
            version: P::VERSION,
            streamed: false,
            payload_len: 1 << 60,
            payload_crc: 0,
        };
        let e = decode::<P, _>(&mut &h.to_bytes()[..], "x").unwrap_err();
        assert!(matches!(e.problem, Problem::TooLarge(_)));
        let h = Header {
            kind: Kind::Bodies as u16,
            version: P::VERSION,
            streamed: false,
            payload_len: MAX_PAYLOAD_LEN,
            payload_crc: 0,
        };
        let e = decode::<P, _>(&mut &h.to_bytes()[..], "x").unwrap_err();
        assert!(e.is_truncated());
    }

    #[test]
    fn not_articulate() {
        let e = decode::<P, _>(
            &mut &b"\x89PNG\r\n\x1a\n0000000000000000000000000000"[..],
            "a.png",
        )
        .unwrap_err();
        assert!(e.to_string().contains("bad magic"), "{e}");
    }

    #[test]
    fn stream_round_trip_and_cut() {
        let mut w = StreamWriter::new(Vec::new(), Kind::Tracks, 1).unwrap();
        for i in 0..5u32 {
            w.record(&vec![i; i as usize + 1]).unwrap();
        }
        let bytes = w.finish().unwrap();
        let mut r = StreamReader::new(bytes.as_slice(), Kind::Tracks, 1).unwrap();
        let mut got = Vec::new();
        while let Some(v) = r.next::<Vec<u32>>().unwrap() {
            got.push(v);
        }
        assert_eq!(got.len(), 5);
        // Cut anywhere after the header: all complete records come back, then Truncated.
        for cut in HEADER_LEN..bytes.len() - 8 {
            let mut r = StreamReader::new(&bytes[..cut], Kind::Tracks, 1).unwrap();
            let mut n = 0;
            loop {
                match r.next::<Vec<u32>>() {
                    Ok(Some(_)) => n += 1,
                    Ok(None) => panic!("cut {cut} read as complete"),
                    Err(Problem::Truncated(_)) => break,
                    Err(e) => panic!("cut {cut}: {e}"),
                }
            }
            assert!(n <= 5);
        }
    }
}
