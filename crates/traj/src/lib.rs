//! The trajectory store: feature tracks as the tracker makes them, on disk and in memory.
//!
//! Takes per-frame feature observations (id, position, status) and gives a streamed tracks file
//! (container kind [`Kind::Tracks`], see `articulate-format`) that is written frame by frame, so a
//! reader of a file cut off by a crash still gets every complete frame and is told it was cut off.
//! Reading gives a [`TrackSet`]: one [`Track`] per feature with its positions from the frame it was
//! detected to the last frame it was reliably tracked, and why it ended. Queries select the features
//! tracked through a frame range; [`export_csv`] and [`export_json`] convert for spreadsheets and numpy.
//!
//! A stream is: one [`TrackRecord::Header`] record, then one [`TrackRecord::Frame`] record per frame
//! listing every feature alive in that frame (status [`Status::Tracked`]) and every feature that ended
//! in it (any other status; such a feature never appears again; a re-detected point gets a new id).
//!
//! ```
//! use articulate_traj::*;
//! let header = TrackHeader::new(64, 48, "example");
//! let mut w = TrackStreamWriter::new(Vec::new(), &header).unwrap();
//! w.frame(&FrameRecord { frame: 0, points: vec![TrackPoint::tracked(0, 10.0, 20.0)] }).unwrap();
//! w.frame(&FrameRecord { frame: 1, points: vec![TrackPoint::tracked(0, 11.0, 20.5)] }).unwrap();
//! let bytes = w.finish().unwrap();
//! let read = read_tracks(&mut bytes.as_slice(), "example.tracks").unwrap();
//! assert!(!read.truncated);
//! let set = read.tracks;
//! assert_eq!(set.frames, 2);
//! assert_eq!(set.tracks[0].positions, vec![[10.0, 20.0], [11.0, 20.5]]);
//! assert_eq!(set.tracked_through(0, 1).len(), 1);
//! ```

use std::collections::BTreeMap;
use std::io::{Read, Write};

use articulate_format::{FormatError, Kind, Problem, StreamReader, StreamWriter};
use serde::{Deserialize, Serialize};

/// Layout version of the tracks stream.
pub const TRACKS_VERSION: u16 = 2;

/// Errors of the trajectory store.
#[derive(Debug, thiserror::Error)]
pub enum TrajError {
    /// The file could not be read or is not a valid tracks file.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// The content is inconsistent (frames out of order, non-finite coordinates...).
    #[error("{file}: {problem}")]
    Invalid { file: String, problem: String },
    /// Writing an export failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// How a feature stands in a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[repr(u8)]
pub enum Status {
    /// Tracked reliably in this frame.
    Tracked = 0,
    /// Left the image (or its window did), or moved onto a pixel the tracker's mask ignores.
    OutOfView = 1,
    /// Lucas–Kanade did not converge or its residual was too large (occlusion, appearance change),
    /// or its match was no better than a repeat of its texture.
    Diverged = 2,
    /// Failed the forward–backward consistency check.
    ForwardBackward = 3,
    /// Its window lost texture (minimum eigenvalue of the structure tensor too small).
    LowTexture = 4,
}

impl Status {
    /// Short lowercase name for exports.
    pub fn name(self) -> &'static str {
        match self {
            Status::Tracked => "tracked",
            Status::OutOfView => "out_of_view",
            Status::Diverged => "diverged",
            Status::ForwardBackward => "forward_backward",
            Status::LowTexture => "low_texture",
        }
    }
}

/// Provenance and geometry written once at the start of a stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackHeader {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Where the frames came from (folder, `-` for stdin).
    pub source: String,
    /// Tracker parameters, as JSON text (free-form, for provenance).
    pub params_json: String,
}

impl TrackHeader {
    /// A header with empty parameters.
    pub fn new(width: u32, height: u32, source: &str) -> Self {
        TrackHeader {
            width,
            height,
            source: source.to_string(),
            params_json: String::new(),
        }
    }
}

/// One feature observation in one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackPoint {
    /// Feature id, unique within a stream, never reused.
    pub id: u32,
    /// Column in pixels (0 is the left edge of the first pixel; pixel centres at +0.5 are not used:
    /// pixel (i, j) has its centre at x = i, y = j, as in OpenCV).
    pub x: f32,
    /// Row in pixels.
    pub y: f32,
    /// Status in this frame.
    pub status: Status,
}

impl TrackPoint {
    /// A tracked observation.
    pub fn tracked(id: u32, x: f32, y: f32) -> Self {
        TrackPoint {
            id,
            x,
            y,
            status: Status::Tracked,
        }
    }
}

/// All observations of one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Frame index, starting at 0, consecutive.
    pub frame: u32,
    /// Features alive or ending in this frame.
    pub points: Vec<TrackPoint>,
}

/// A record of the tracks stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum TrackRecord {
    /// The first record.
    Header(TrackHeader),
    /// One per frame, in order.
    Frame(FrameRecord),
    /// A supplementary pass starts: the frames from 0 again, each holding only new features, all
    /// with ids from `first_id` on (the tracker's focus pass). It must cover every frame of the
    /// first pass; a reader of a stream cut off inside it keeps the first pass only.
    Pass {
        /// Smallest id of the pass's features.
        first_id: u32,
    },
}

/// Whether a tracked position is plausible in a `width` x `height` image: within the image
/// extended by its own size on every side. A tracker ends a feature that leaves the image, so a
/// position far outside is corrupt input; and bounding coordinates keeps every distance, square
/// and fit of the later stages finite (a coordinate of 1e30 is finite, its square is not).
pub fn plausible_position(width: u32, height: u32, x: f32, y: f32) -> bool {
    let (w, h) = (width as f32, height as f32);
    x.is_finite() && y.is_finite() && x >= -w && x <= 2.0 * w && y >= -h && y <= 2.0 * h
}

/// Writes a tracks stream frame by frame.
pub struct TrackStreamWriter<W: Write> {
    inner: StreamWriter<W>,
    next_frame: u32,
    /// Frames of the first pass, once a supplementary pass began.
    first_pass_frames: Option<u32>,
}

impl<W: Write> TrackStreamWriter<W> {
    /// Start a stream with its header.
    pub fn new(w: W, header: &TrackHeader) -> Result<Self, Problem> {
        let mut inner = StreamWriter::new(w, Kind::Tracks, TRACKS_VERSION)?;
        inner.record(&TrackRecord::Header(header.clone()))?;
        Ok(TrackStreamWriter {
            inner,
            next_frame: 0,
            first_pass_frames: None,
        })
    }
    /// Start a supplementary pass (see [`TrackRecord::Pass`]): frames from 0 again, holding only
    /// features with ids from `first_id` on. The previous pass must be complete.
    pub fn begin_pass(&mut self, first_id: u32) -> Result<(), Problem> {
        let first = *self.first_pass_frames.get_or_insert(self.next_frame);
        if self.next_frame != first {
            return Err(Problem::Invalid(format!(
                "a pass of {} frames ended before the first pass's {first}",
                self.next_frame
            )));
        }
        self.inner.record(&TrackRecord::Pass { first_id })?;
        self.next_frame = 0;
        Ok(())
    }
    /// Append the next frame (frames must be consecutive from 0).
    pub fn frame(&mut self, record: &FrameRecord) -> Result<(), Problem> {
        if record.frame != self.next_frame {
            return Err(Problem::Invalid(format!(
                "frame {} written after frame {}",
                record.frame,
                self.next_frame as i64 - 1
            )));
        }
        self.inner.record(&TrackRecord::Frame(record.clone()))?;
        self.next_frame += 1;
        Ok(())
    }
    /// Close the stream.
    pub fn finish(self) -> Result<W, Problem> {
        if let Some(first) = self.first_pass_frames {
            if self.next_frame != first {
                return Err(Problem::Invalid(format!(
                    "the last pass holds {} frames, the first pass {first}",
                    self.next_frame
                )));
            }
        }
        self.inner.finish()
    }
}

/// One feature's trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Feature id.
    pub id: u32,
    /// Frame of the first position.
    pub first_frame: u32,
    /// Positions in consecutive frames from `first_frame`, while tracked.
    pub positions: Vec<[f32; 2]>,
    /// Why the track ended (`None`: still tracked in the last frame).
    pub end: Option<(u32, Status)>,
}

impl Track {
    /// Last frame with a tracked position.
    pub fn last_frame(&self) -> u32 {
        self.first_frame + self.positions.len() as u32 - 1
    }
    /// Whether tracked in every frame of `first..=last`.
    pub fn covers(&self, first: u32, last: u32) -> bool {
        !self.positions.is_empty() && self.first_frame <= first && self.last_frame() >= last
    }
    /// Position in `frame`, if tracked then.
    pub fn at(&self, frame: u32) -> Option<[f32; 2]> {
        frame
            .checked_sub(self.first_frame)
            .and_then(|i| self.positions.get(i as usize).copied())
    }
}

/// Tracks of a whole sequence, in memory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackSet {
    /// The stream's header.
    pub header: TrackHeader,
    /// Number of frames.
    pub frames: u32,
    /// Tracks in order of id.
    pub tracks: Vec<Track>,
}

impl TrackSet {
    /// Tracks tracked in every frame from `first` to `last` inclusive.
    pub fn tracked_through(&self, first: u32, last: u32) -> Vec<&Track> {
        self.tracks
            .iter()
            .filter(|t| t.covers(first, last))
            .collect()
    }
    /// Tracks tracked in every frame of the sequence.
    pub fn complete(&self) -> Vec<&Track> {
        if self.frames == 0 {
            return Vec::new();
        }
        self.tracked_through(0, self.frames - 1)
    }
    /// Count of tracks by how they ended (`"tracked"` for those alive at the end).
    pub fn end_counts(&self) -> BTreeMap<&'static str, usize> {
        let mut m = BTreeMap::new();
        for t in &self.tracks {
            *m.entry(t.end.map_or("tracked", |(_, s)| s.name()))
                .or_insert(0) += 1;
        }
        m
    }

    /// Build the stream records of this set (inverse of reading).
    pub fn to_records(&self) -> Vec<FrameRecord> {
        let mut frames: Vec<FrameRecord> = (0..self.frames)
            .map(|f| FrameRecord {
                frame: f,
                points: Vec::new(),
            })
            .collect();
        for t in &self.tracks {
            for (i, p) in t.positions.iter().enumerate() {
                let f = t.first_frame as usize + i;
                if let Some(fr) = frames.get_mut(f) {
                    fr.points.push(TrackPoint::tracked(t.id, p[0], p[1]));
                }
            }
            if let Some((f, s)) = t.end {
                if let Some(fr) = frames.get_mut(f as usize) {
                    let last = t.positions.last().copied().unwrap_or([f32::NAN; 2]);
                    fr.points.push(TrackPoint {
                        id: t.id,
                        x: last[0],
                        y: last[1],
                        status: s,
                    });
                }
            }
        }
        for fr in &mut frames {
            fr.points.sort_by_key(|p| p.id);
        }
        frames
    }

    /// Write this set as a stream.
    pub fn write<W: Write>(&self, w: W) -> Result<W, Problem> {
        let mut s = TrackStreamWriter::new(w, &self.header)?;
        for fr in self.to_records() {
            s.frame(&fr)?;
        }
        s.finish()
    }
}

/// Accumulates frame records into a [`TrackSet`], validating them.
#[derive(Debug)]
pub struct TrackSetBuilder {
    header: TrackHeader,
    frames: u32,
    index: BTreeMap<u32, usize>,
    tracks: Vec<Track>,
    /// A supplementary pass in progress: its smallest id and its own tracks.
    pass: Option<(u32, Box<TrackSetBuilder>)>,
}

impl TrackSetBuilder {
    /// Start from a header.
    pub fn new(header: TrackHeader) -> Self {
        TrackSetBuilder {
            header,
            frames: 0,
            index: BTreeMap::new(),
            tracks: Vec::new(),
            pass: None,
        }
    }

    /// Start a supplementary pass (see [`TrackRecord::Pass`]), closing the previous one.
    pub fn begin_pass(&mut self, first_id: u32) -> Result<(), String> {
        self.close_pass()?;
        self.pass = Some((
            first_id,
            Box::new(TrackSetBuilder::new(self.header.clone())),
        ));
        Ok(())
    }

    /// Merge a complete supplementary pass into the first.
    fn close_pass(&mut self) -> Result<(), String> {
        let Some((first_id, pass)) = self.pass.take() else {
            return Ok(());
        };
        if pass.frames != self.frames {
            return Err(format!(
                "a supplementary pass holds {} frames, the first pass {}",
                pass.frames, self.frames
            ));
        }
        for t in pass.tracks {
            if t.id < first_id || self.index.contains_key(&t.id) {
                return Err(format!(
                    "feature {} of the pass from id {first_id} is not a new feature",
                    t.id
                ));
            }
            self.index.insert(t.id, self.tracks.len());
            self.tracks.push(t);
        }
        Ok(())
    }

    /// Add the next frame (of the supplementary pass, when one began).
    pub fn push(&mut self, rec: &FrameRecord) -> Result<(), String> {
        if let Some((_, pass)) = self.pass.as_mut() {
            return pass.push(rec);
        }
        if rec.frame != self.frames {
            return Err(format!(
                "frame {} follows frame {} (frames must be consecutive from 0)",
                rec.frame,
                self.frames as i64 - 1
            ));
        }
        let mut seen = std::collections::BTreeSet::new();
        for p in &rec.points {
            if !seen.insert(p.id) {
                return Err(format!(
                    "feature {} appears twice in frame {}",
                    p.id, rec.frame
                ));
            }
            let tracked = p.status == Status::Tracked;
            if tracked && !(p.x.is_finite() && p.y.is_finite()) {
                return Err(format!(
                    "feature {} has a non-finite position ({}, {}) in frame {}",
                    p.id, p.x, p.y, rec.frame
                ));
            }
            if tracked && !plausible_position(self.header.width, self.header.height, p.x, p.y) {
                // `{:?}`: Display writes 1e30 as 31 digits.
                return Err(format!(
                    "feature {} is at ({:?}, {:?}) in frame {}, far outside the {}x{} image",
                    p.id, p.x, p.y, rec.frame, self.header.width, self.header.height
                ));
            }
            match self.index.get(&p.id) {
                None => {
                    if !tracked {
                        return Err(format!(
                            "feature {} first appears in frame {} already ended",
                            p.id, rec.frame
                        ));
                    }
                    self.index.insert(p.id, self.tracks.len());
                    self.tracks.push(Track {
                        id: p.id,
                        first_frame: rec.frame,
                        positions: vec![[p.x, p.y]],
                        end: None,
                    });
                }
                Some(&i) => {
                    let t = &mut self.tracks[i];
                    if t.end.is_some() {
                        return Err(format!(
                            "feature {} reappears in frame {} after it ended",
                            p.id, rec.frame
                        ));
                    }
                    if t.last_frame() + 1 != rec.frame {
                        return Err(format!(
                            "feature {} skips from frame {} to frame {}",
                            p.id,
                            t.last_frame(),
                            rec.frame
                        ));
                    }
                    if tracked {
                        t.positions.push([p.x, p.y]);
                    } else {
                        t.end = Some((rec.frame, p.status));
                    }
                }
            }
        }
        // A feature alive in the previous frame and absent here without an end status is invalid.
        for t in &self.tracks {
            if t.end.is_none() && t.last_frame() + 1 == rec.frame && rec.frame > 0 {
                return Err(format!(
                    "feature {} vanishes in frame {} without an end status",
                    t.id, rec.frame
                ));
            }
        }
        self.frames += 1;
        Ok(())
    }
    /// Finish a complete stream: a supplementary pass must cover every frame.
    pub fn finish(mut self) -> Result<TrackSet, String> {
        self.close_pass()?;
        Ok(self.build())
    }

    /// Finish a stream cut off anywhere: a supplementary pass in progress is dropped (its tracks
    /// do not reach the last frame).
    pub fn build(mut self) -> TrackSet {
        self.pass = None;
        self.tracks.sort_by_key(|t| t.id);
        TrackSet {
            header: self.header,
            frames: self.frames,
            tracks: self.tracks,
        }
    }
}

/// A tracks file read back, with a flag if it was cut off.
#[derive(Clone, Debug)]
pub struct ReadTracks {
    /// Every complete frame.
    pub tracks: TrackSet,
    /// True when the stream ended without its end marker (a crash, a kill, a full disk).
    pub truncated: bool,
    /// The truncation message, when truncated.
    pub truncation: Option<String>,
}

/// Read a tracks stream; a cut-off stream gives its complete frames with `truncated` set.
pub fn read_tracks<R: Read>(r: &mut R, file: &str) -> Result<ReadTracks, TrajError> {
    let fe = |p: Problem| TrajError::Format(FormatError::new(file, p));
    let inv = |problem: String| TrajError::Invalid {
        file: file.to_string(),
        problem,
    };
    let mut s = StreamReader::new(r, Kind::Tracks, TRACKS_VERSION).map_err(fe)?;
    let header = match s.next::<TrackRecord>() {
        Ok(Some(TrackRecord::Header(h))) => h,
        Ok(Some(_)) => return Err(inv("stream starts with a frame, not its header".into())),
        Ok(None) => return Err(inv("stream has no header record".into())),
        Err(p) => return Err(fe(p)),
    };
    if header.width == 0 || header.height == 0 || header.width > 1 << 16 || header.height > 1 << 16
    {
        return Err(inv(format!(
            "implausible image size {}x{}",
            header.width, header.height
        )));
    }
    let mut b = TrackSetBuilder::new(header);
    loop {
        match s.next::<TrackRecord>() {
            Ok(Some(TrackRecord::Frame(f))) => b.push(&f).map_err(inv)?,
            Ok(Some(TrackRecord::Pass { first_id })) => b.begin_pass(first_id).map_err(inv)?,
            Ok(Some(TrackRecord::Header(_))) => {
                return Err(inv("a second header record inside the stream".into()))
            }
            Ok(None) => {
                return Ok(ReadTracks {
                    tracks: b.finish().map_err(inv)?,
                    truncated: false,
                    truncation: None,
                })
            }
            Err(Problem::Truncated(m)) => {
                let m = if b.pass.is_some() {
                    format!("{m}; the unfinished supplementary pass is dropped")
                } else {
                    m
                };
                return Ok(ReadTracks {
                    tracks: b.build(),
                    truncated: true,
                    truncation: Some(m),
                });
            }
            Err(p) => return Err(fe(p)),
        }
    }
}

/// Write tracks as CSV: `id,frame,x,y,status`, one row per observation.
pub fn export_csv<W: Write>(set: &TrackSet, mut w: W) -> std::io::Result<()> {
    writeln!(w, "id,frame,x,y,status")?;
    for fr in set.to_records() {
        for p in fr.points {
            writeln!(
                w,
                "{},{},{},{},{}",
                p.id,
                fr.frame,
                p.x,
                p.y,
                p.status.name()
            )?;
        }
    }
    w.flush()
}

/// Write tracks as JSON: `{"width":..,"height":..,"frames":..,"tracks":[{"id":..,"first_frame":..,
/// "positions":[[x,y],..],"end":{"frame":..,"status":".."}|null}]}`.
pub fn export_json<W: Write>(set: &TrackSet, mut w: W) -> std::io::Result<()> {
    let tracks: Vec<serde_json::Value> = set
        .tracks
        .iter()
        .map(|t| {
            serde_json::json!({
                "id": t.id,
                "first_frame": t.first_frame,
                "positions": t.positions,
                "end": t.end.map(|(f, s)| serde_json::json!({"frame": f, "status": s.name()})),
            })
        })
        .collect();
    let v = serde_json::json!({
        "format": "articulate-tracks",
        "version": TRACKS_VERSION,
        "width": set.header.width,
        "height": set.header.height,
        "source": set.header.source,
        "frames": set.frames,
        "tracks": tracks,
    });
    serde_json::to_writer(&mut w, &v)?;
    writeln!(w)?;
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three frames of features 0 and 1, then a supplementary pass with feature 2 over `pass`
    /// frames; the stream closed when `close`.
    fn two_passes(pass: u32, close: bool) -> Vec<u8> {
        let mut bytes = Vec::new();
        let mut w = TrackStreamWriter::new(&mut bytes, &TrackHeader::new(100, 80, "t")).unwrap();
        for k in 0..3u32 {
            let x = k as f32;
            w.frame(&FrameRecord {
                frame: k,
                points: vec![
                    TrackPoint::tracked(0, x, 1.0),
                    TrackPoint::tracked(1, x, 9.0),
                ],
            })
            .unwrap();
        }
        w.begin_pass(2).unwrap();
        for k in 0..pass {
            w.frame(&FrameRecord {
                frame: k,
                points: vec![TrackPoint::tracked(2, 50.0 + k as f32, 5.0)],
            })
            .unwrap();
        }
        if close {
            w.finish().unwrap();
        }
        // Unclosed: what a killed writer leaves, everything written so far and no end marker.
        bytes
    }

    #[test]
    fn a_supplementary_pass_adds_tracks_over_the_same_frames() {
        let bytes = two_passes(3, true);
        let read = read_tracks(&mut &bytes[..], "t").unwrap();
        assert!(!read.truncated);
        let set = read.tracks;
        assert_eq!(set.frames, 3);
        assert_eq!(set.tracks.len(), 3);
        assert_eq!(
            set.tracks[2].positions,
            vec![[50.0, 5.0], [51.0, 5.0], [52.0, 5.0]]
        );
        assert_eq!(set.tracked_through(0, 2).len(), 3);
    }

    #[test]
    fn a_stream_cut_in_its_supplementary_pass_keeps_the_first() {
        let bytes = two_passes(2, false);
        let read = read_tracks(&mut &bytes[..], "t").unwrap();
        assert!(read.truncated);
        assert!(read
            .truncation
            .unwrap()
            .contains("supplementary pass is dropped"));
        assert_eq!(read.tracks.frames, 3);
        assert_eq!(read.tracks.tracks.len(), 2);
    }

    #[test]
    fn a_short_supplementary_pass_is_refused() {
        let mut w = TrackStreamWriter::new(Vec::new(), &TrackHeader::new(100, 80, "t")).unwrap();
        w.frame(&FrameRecord {
            frame: 0,
            points: vec![TrackPoint::tracked(0, 1.0, 1.0)],
        })
        .unwrap();
        w.frame(&FrameRecord {
            frame: 1,
            points: vec![TrackPoint::tracked(0, 1.0, 1.0)],
        })
        .unwrap();
        w.begin_pass(1).unwrap();
        w.frame(&FrameRecord {
            frame: 0,
            points: vec![TrackPoint::tracked(1, 3.0, 1.0)],
        })
        .unwrap();
        assert!(w.finish().is_err());
        // A reader meets the same stream closed by hand.
        let mut b = TrackSetBuilder::new(TrackHeader::new(100, 80, "t"));
        b.push(&FrameRecord {
            frame: 0,
            points: vec![TrackPoint::tracked(0, 1.0, 1.0)],
        })
        .unwrap();
        b.begin_pass(0).unwrap();
        b.push(&FrameRecord {
            frame: 0,
            points: vec![TrackPoint::tracked(0, 3.0, 1.0)],
        })
        .unwrap();
        assert!(b.finish().unwrap_err().contains("not a new feature"));
    }

    fn sample() -> TrackSet {
        let mut b = TrackSetBuilder::new(TrackHeader::new(100, 80, "t"));
        b.push(&FrameRecord {
            frame: 0,
            points: vec![
                TrackPoint::tracked(0, 1.0, 2.0),
                TrackPoint::tracked(1, 5.0, 5.0),
            ],
        })
        .unwrap();
        b.push(&FrameRecord {
            frame: 1,
            points: vec![
                TrackPoint::tracked(0, 1.5, 2.0),
                TrackPoint {
                    id: 1,
                    x: 5.0,
                    y: 5.0,
                    status: Status::OutOfView,
                },
                TrackPoint::tracked(2, 9.0, 9.0),
            ],
        })
        .unwrap();
        b.push(&FrameRecord {
            frame: 2,
            points: vec![
                TrackPoint::tracked(0, 2.0, 2.0),
                TrackPoint::tracked(2, 9.5, 9.0),
            ],
        })
        .unwrap();
        b.build()
    }

    #[test]
    fn round_trip_and_queries() {
        let s = sample();
        let bytes = s.write(Vec::new()).unwrap();
        let r = read_tracks(&mut bytes.as_slice(), "t").unwrap();
        assert!(!r.truncated);
        assert_eq!(r.tracks, s);
        assert_eq!(s.complete().len(), 1);
        assert_eq!(s.tracked_through(1, 2).len(), 2);
        assert_eq!(s.tracks[1].end, Some((1, Status::OutOfView)));
    }

    #[test]
    fn cut_stream_keeps_complete_frames() {
        let s = sample();
        let bytes = s.write(Vec::new()).unwrap();
        let mut best = 0;
        for cut in 40..bytes.len() {
            match read_tracks(&mut &bytes[..cut], "t") {
                Ok(r) => {
                    if cut < bytes.len() {
                        assert!(r.truncated, "cut {cut}");
                    }
                    assert!(r.tracks.frames >= best);
                    best = r.tracks.frames;
                }
                Err(e) => assert!(e.to_string().starts_with("t: "), "{e}"),
            }
        }
        assert_eq!(best, 3);
    }

    #[test]
    fn rejects_nan_and_gaps() {
        let mut b = TrackSetBuilder::new(TrackHeader::new(10, 10, "t"));
        assert!(b
            .push(&FrameRecord {
                frame: 0,
                points: vec![TrackPoint::tracked(0, f32::NAN, 1.0)]
            })
            .unwrap_err()
            .contains("non-finite"));
        let mut b = TrackSetBuilder::new(TrackHeader::new(10, 10, "t"));
        b.push(&FrameRecord {
            frame: 0,
            points: vec![TrackPoint::tracked(0, 1.0, 1.0)],
        })
        .unwrap();
        assert!(b
            .push(&FrameRecord {
                frame: 1,
                points: vec![]
            })
            .unwrap_err()
            .contains("vanishes"));
    }

    #[test]
    fn csv_export() {
        let mut out = Vec::new();
        export_csv(&sample(), &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("id,frame,x,y,status\n0,0,1,2,tracked\n"));
        assert!(text.contains("1,1,5,5,out_of_view"));
    }
}
