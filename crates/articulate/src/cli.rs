//! What every articulate binary shares: inputs (a path or `-` for stdin), outputs (`-o PATH`,
//! written atomically, or stdout), and the mapping from errors to exit codes.
//!
//! Exit codes: 0 success (a closed pipe downstream, as with `| head`, is success too), 1 bad input or
//! a failed stage, 2 usage error (clap's own code).

use std::fs::File;
use std::io::{self, BufReader, BufWriter, IsTerminal, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use articulate_format::AtomicFile;

/// An error a binary reports: one line on stderr and an exit code.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input or a stage failure (exit 1). The message names the file and the problem.
    #[error("{0}")]
    Input(String),
    /// Misuse of the command line (exit 2).
    #[error("{0}")]
    Usage(String),
    /// The reader of our output went away (exit 0).
    #[error("broken pipe")]
    BrokenPipe,
}

impl CliError {
    /// An input error from anything displayable.
    pub fn input(e: impl std::fmt::Display) -> Self {
        CliError::Input(e.to_string())
    }
    /// An I/O error on `what` (a file name or "stdout").
    pub fn io(what: &str, e: io::Error) -> Self {
        if e.kind() == io::ErrorKind::BrokenPipe {
            CliError::BrokenPipe
        } else {
            CliError::Input(format!("{what}: {e}"))
        }
    }
}

/// Run a binary's body and turn its result into an exit code, printing errors as
/// `PROGRAM: error: MESSAGE`.
pub fn finish(program: &str, result: Result<(), CliError>) -> ExitCode {
    match result {
        Ok(()) | Err(CliError::BrokenPipe) => ExitCode::SUCCESS,
        Err(CliError::Input(m)) => {
            let _ = writeln!(io::stderr(), "{program}: error: {m}");
            ExitCode::from(1)
        }
        Err(CliError::Usage(m)) => {
            let _ = writeln!(io::stderr(), "{program}: usage error: {m}");
            ExitCode::from(2)
        }
    }
}

/// The display name of an input path (`-` is stdin).
pub fn input_name(path: &str) -> String {
    if path == "-" {
        "<stdin>".to_string()
    } else {
        path.to_string()
    }
}

/// Open an input: a file, or stdin for `-`.
pub fn open_input(path: &str) -> Result<Box<dyn Read>, CliError> {
    if path == "-" {
        let stdin = io::stdin();
        if stdin.is_terminal() {
            return Err(CliError::Usage(
                "no input: give a file, or pipe the previous stage's output into this one".into(),
            ));
        }
        Ok(Box::new(BufReader::with_capacity(1 << 16, stdin)))
    } else {
        let f =
            File::open(path).map_err(|e| CliError::Input(format!("{path}: cannot open: {e}")))?;
        Ok(Box::new(BufReader::with_capacity(1 << 16, f)))
    }
}

/// Where a binary writes its main output.
pub enum Output {
    /// A file, written atomically.
    File(PathBuf),
    /// Standard output.
    Stdout,
}

impl Output {
    /// From an optional `-o` value (`None` or `-` is stdout).
    pub fn from_arg(arg: Option<&Path>) -> Output {
        match arg {
            Some(p) if p != Path::new("-") => Output::File(p.to_path_buf()),
            _ => Output::Stdout,
        }
    }
    /// The name used in messages.
    pub fn name(&self) -> String {
        match self {
            Output::File(p) => p.display().to_string(),
            Output::Stdout => "<stdout>".into(),
        }
    }
    /// Refuse to write binary data to a terminal.
    pub fn refuse_binary_on_terminal(&self) -> Result<(), CliError> {
        if matches!(self, Output::Stdout) && io::stdout().is_terminal() {
            return Err(CliError::Usage(
                "refusing to write a binary file to the terminal: give -o PATH or pipe into the next stage".into(),
            ));
        }
        Ok(())
    }
    /// Write everything with `fill`; a file appears only when complete.
    pub fn write_with<F>(&self, fill: F) -> Result<(), CliError>
    where
        F: FnOnce(&mut dyn Write) -> Result<(), CliError>,
    {
        match self {
            Output::File(p) => {
                let mut f =
                    AtomicFile::create(p).map_err(|e| CliError::io(&p.display().to_string(), e))?;
                fill(&mut f)?;
                f.commit()
                    .map_err(|e| CliError::io(&p.display().to_string(), e))
            }
            Output::Stdout => {
                let stdout = io::stdout();
                let mut w = BufWriter::with_capacity(1 << 16, stdout.lock());
                fill(&mut w)?;
                w.flush().map_err(|e| CliError::io("<stdout>", e))
            }
        }
    }
}

/// Map a container problem while writing to `what`.
pub fn write_problem(what: &str, p: articulate_format::Problem) -> CliError {
    match p {
        articulate_format::Problem::Io(e) => CliError::io(what, e),
        other => CliError::Input(format!("{what}: {other}")),
    }
}

/// Write a payload container to an output.
pub fn write_payload<T: articulate_format::Payload>(
    out: &Output,
    value: &T,
) -> Result<(), CliError> {
    out.refuse_binary_on_terminal()?;
    let name = out.name();
    out.write_with(|w| articulate_format::encode(w, value).map_err(|p| write_problem(&name, p)))
}

/// Read a payload container from an input path (or `-`).
pub fn read_payload<T: articulate_format::Payload>(path: &str) -> Result<T, CliError> {
    let mut r = open_input(path)?;
    articulate_format::decode::<T, _>(&mut r, &input_name(path)).map_err(CliError::input)
}

/// Read a payload container and check its invariants (`check`, e.g. `DistanceGraph::validate`):
/// a file is input, and a decoded file with indices out of range is as bad as a corrupt one.
/// `what` names the kind in the message ("graph", "bodies", "joints").
pub fn read_checked<T: articulate_format::Payload>(
    path: &str,
    what: &str,
    check: impl FnOnce(&T) -> Result<(), String>,
) -> Result<T, CliError> {
    let value: T = read_payload(path)?;
    check(&value)
        .map_err(|m| CliError::Input(format!("{}: invalid {what}: {m}", input_name(path))))?;
    Ok(value)
}

/// Write text atomically to a file.
pub fn write_text_file(path: &Path, text: &str) -> Result<(), CliError> {
    articulate_format::write_atomic(path, |w| w.write_all(text.as_bytes()))
        .map_err(|e| CliError::io(&path.display().to_string(), e))
}

/// Print `--stats` JSON on stderr.
pub fn print_stats(program: &str, stats: &serde_json::Value) {
    let _ = writeln!(
        io::stderr(),
        "{}",
        serde_json::json!({ "program": program, "stats": stats })
    );
}

/// `-v`/`-q`, shared by every binary (flatten it into the arguments).
#[derive(Clone, Copy, Debug, Default, clap::Args)]
pub struct Verbosity {
    /// More log output on stderr (-v info, -vv debug, -vvv trace); `RUST_LOG` overrides it.
    // Listed last (before `--help`) in every command's help: clap would otherwise place a global
    // option among a subcommand's own after its eighth.
    #[arg(short, long, action = clap::ArgAction::Count, global = true, display_order = 900)]
    pub verbose: u8,
    /// Only errors on stderr: no progress bar, no summary, no log below error.
    #[arg(
        short,
        long,
        global = true,
        conflicts_with = "verbose",
        display_order = 901
    )]
    pub quiet: bool,
}

impl Verbosity {
    /// The log filter these flags ask for (`RUST_LOG` syntax).
    pub fn filter(&self) -> &'static str {
        match (self.quiet, self.verbose) {
            (true, _) => "error",
            (false, 0) => "warn",
            (false, 1) => "info",
            (false, 2) => "debug",
            _ => "trace",
        }
    }

    /// Start logging to stderr: `RUST_LOG` if set (e.g. `RUST_LOG=articulate=debug`), else the
    /// level of `-v`/`-q`. Call once, first thing in `main`.
    pub fn init_logging(&self) {
        use tracing_subscriber::EnvFilter;
        let filter = match std::env::var("RUST_LOG") {
            Ok(v) if !v.trim().is_empty() => {
                EnvFilter::try_new(&v).unwrap_or_else(|_| EnvFilter::new(self.filter()))
            }
            _ => EnvFilter::new(self.filter()),
        };
        let _ = tracing_subscriber::fmt()
            .with_env_filter(filter)
            .with_writer(io::stderr)
            .with_ansi(false)
            .without_time()
            .try_init();
    }

    /// Whether a progress bar may be drawn: stderr is a terminal and `-q` is not given.
    pub fn progress_allowed(&self) -> bool {
        !self.quiet && io::stderr().is_terminal()
    }

    /// A progress bar of `len` steps (0: unknown length, a spinner) with `message`, on stderr;
    /// hidden (drawing nothing) when stderr is not a terminal or with `-q`.
    pub fn progress(&self, len: u64, message: &str) -> indicatif::ProgressBar {
        if !self.progress_allowed() {
            return indicatif::ProgressBar::hidden();
        }
        let pb = if len == 0 {
            indicatif::ProgressBar::new_spinner().with_style(
                indicatif::ProgressStyle::with_template("{msg} {spinner} {pos} {elapsed}")
                    .expect("template"),
            )
        } else {
            indicatif::ProgressBar::new(len).with_style(
                indicatif::ProgressStyle::with_template(
                    "{msg} [{bar:30}] {pos}/{len} {elapsed} (eta {eta})",
                )
                .expect("template")
                .progress_chars("=> "),
            )
        };
        pb.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        pb.with_message(message.to_string())
    }
}

/// A progress bar over tracking: one step per frame, restarted for the tracker's focus pass (the
/// frames read again). Feed it every frame's [`articulate_track::FrameStats`]; it clears itself
/// when dropped.
pub struct TrackProgress {
    bar: indicatif::ProgressBar,
    seen: u64,
    pass: u32,
}

impl TrackProgress {
    /// A bar over `frames` frames (`None`: a stream of unknown length, a spinner).
    pub fn new(verbosity: &Verbosity, frames: Option<usize>) -> Self {
        TrackProgress {
            bar: verbosity.progress(frames.map_or(0, |n| n as u64), "tracking"),
            seen: 0,
            pass: 1,
        }
    }

    /// One tracked frame.
    pub fn frame(&mut self, s: &articulate_track::FrameStats) {
        if s.frame == 0 && self.seen > 0 {
            self.pass += 1;
            tracing::debug!(frames = self.seen, "tracking: first pass done, focus pass");
            self.bar.set_message("tracking (focus pass)");
            self.bar.set_position(0);
        }
        self.seen += 1;
        tracing::trace!(
            frame = s.frame,
            pass = self.pass,
            alive = s.alive,
            ended = s.ended,
            detected = s.detected,
            "tracked frame"
        );
        self.bar.set_position(u64::from(s.frame) + 1);
    }
}

impl Drop for TrackProgress {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// A range of source frames, `start..end` (end exclusive; `None`: to the end), as `--frames A..B`
/// gives it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    /// First frame (0-based).
    pub start: usize,
    /// One past the last frame; `None`: to the end of the source.
    pub end: Option<usize>,
}

impl std::fmt::Display for FrameRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.end {
            Some(e) => write!(f, "{}..{e}", self.start),
            None => write!(f, "{}..", self.start),
        }
    }
}

/// Parse `--frames A..B` (or `A..`; 0-based, `B` exclusive, `A < B`).
pub fn parse_range(text: &str) -> Result<FrameRange, String> {
    let bad = || format!("{text:?} is not a frame range A..B (or A..) with A < B");
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let start: usize = a.trim().parse().map_err(|_| bad())?;
    let end = match b.trim() {
        "" => None,
        b => Some(b.parse::<usize>().map_err(|_| bad())?),
    };
    if end.is_some_and(|e| e <= start) {
        return Err(bad());
    }
    Ok(FrameRange { start, end })
}

/// Parse `--roi x,y,w,h` (non-negative integers, image pixels; `w` and `h` at least 1).
pub fn parse_roi(text: &str) -> Result<articulate_track::Rect, String> {
    let bad = |why: &str| {
        format!("{text:?} is not a region of interest x,y,w,h in pixels (four whole numbers{why})")
    };
    let v: Vec<&str> = text.split(',').map(str::trim).collect();
    if v.len() != 4 {
        return Err(bad(""));
    }
    let mut n = [0u32; 4];
    for (k, s) in v.iter().enumerate() {
        n[k] = s.parse().map_err(|_| bad(""))?;
    }
    if n[2] == 0 || n[3] == 0 {
        return Err(bad(", w and h at least 1: this one is empty"));
    }
    Ok(articulate_track::Rect::new(n[0], n[1], n[2], n[3]))
}

/// The help of `--roi`.
pub const ROI_HELP: &str =
    "Detect features only inside this rectangle, in image pixels: `x,y,w,h` \
     (columns x to x+w-1, rows y to y+h-1). Tracks keep the coordinates of the whole frame, and a \
     feature may be followed out of the rectangle";

/// The help of `--mask`.
pub const MASK_HELP: &str = "Ignore the NONZERO pixels of this mask (a grey or binary PNG of the \
     frames' size; zero, black, pixels are used): no feature is detected on them, and a feature \
     tracked onto one is lost (out of view) from that frame on. Paint the robot base or arm white \
     on black";

/// `--roi` and `--mask`, shared by `articulate-track` and `articulate run`.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct DetectionArgs {
    /// Rectangle of interest (`--roi`).
    // A negative number reaches the parser (and its message) instead of reading as an option.
    #[arg(
        long,
        value_name = "X,Y,W,H",
        value_parser = parse_roi,
        allow_hyphen_values = true,
        help = ROI_HELP
    )]
    pub roi: Option<articulate_track::Rect>,
    /// Mask of ignored pixels (`--mask`).
    #[arg(long, value_name = "PNG", help = MASK_HELP)]
    pub mask: Option<PathBuf>,
}

impl DetectionArgs {
    /// The detection region these options give for frames of `width x height` from `frames`
    /// (named in the message when the rectangle does not fit); reads the mask. Every failure is
    /// an input error naming the file.
    pub fn region(
        &self,
        frames: &str,
        width: u32,
        height: u32,
    ) -> Result<articulate_track::DetectionRegion, CliError> {
        let mut region = articulate_track::DetectionRegion::default();
        if let Some(r) = self.roi {
            region = region.with_rect(r);
        }
        if let Some(p) = &self.mask {
            region = region.with_mask(articulate_track::Mask::open(p).map_err(CliError::input)?);
        }
        region
            .check(width, height, frames)
            .map_err(CliError::input)?;
        Ok(region)
    }
}

/// The FRAMES a command line names: one recording, or several recordings of one scene that
/// continue one another (each starts where the previous one left the scene, seen by the same
/// camera), tracked as one sequence. Shown joined by ` + `.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Inputs(pub Vec<String>);

impl Inputs {
    /// Whether the frames are a stream on stdin (read once only).
    pub fn is_stdin(&self) -> bool {
        self.0.iter().any(|i| i == "-")
    }
}

impl std::fmt::Display for Inputs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0.join(" + "))
    }
}

/// Where frames come from: a folder (or the files a pattern matches), a y4m stream, or several
/// of those one after the other.
pub enum FrameSource {
    /// Image files, in natural order.
    Files(articulate_track::FolderSource),
    /// A YUV4MPEG2 file or stdin.
    Y4m(articulate_track::Y4mSource<Box<dyn Read>>),
    /// Recordings read one after the other.
    Chain(Chain),
}

/// Several frame sources read one after the other (see [`Inputs`]).
pub struct Chain {
    parts: std::collections::VecDeque<FrameSource>,
    /// Every frame file, when every part is files.
    files: Option<Vec<PathBuf>>,
    /// Number of frames, when every part knows its own.
    len: Option<usize>,
}

impl Iterator for FrameSource {
    type Item = Result<articulate_track::GrayImage, articulate_track::TrackError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self {
            FrameSource::Files(f) => f.next(),
            FrameSource::Y4m(y) => y.read_frame().transpose(),
            FrameSource::Chain(c) => loop {
                let part = c.parts.front_mut()?;
                match part.next() {
                    Some(Err(e)) => {
                        // Stop after an error: the sequence is broken.
                        c.parts.clear();
                        return Some(Err(e));
                    }
                    Some(frame) => return Some(frame),
                    None => {
                        c.parts.pop_front();
                    }
                }
            },
        }
    }
}

impl FrameSource {
    /// Number of frames, when known before reading them (files).
    pub fn len(&self) -> Option<usize> {
        match self {
            FrameSource::Files(f) => Some(f.len()),
            FrameSource::Y4m(_) => None,
            FrameSource::Chain(c) => c.len,
        }
    }
    /// Whether it is known to hold no frame (never for an opened folder or pattern: those are
    /// refused empty).
    pub fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }
    /// The frame files, for files.
    pub fn files(&self) -> Option<&[PathBuf]> {
        match self {
            FrameSource::Files(f) => Some(f.files()),
            FrameSource::Y4m(_) => None,
            FrameSource::Chain(c) => c.files.as_deref(),
        }
    }
}

/// Open the frames of every recording `inputs` names ([`open_one`] each), one after the other.
/// Several recordings must have one frame size (an error names the one that differs), and stdin
/// (`-`) can only be the one input. Returns the source and the frame size.
pub fn open_frames(inputs: &Inputs) -> Result<(FrameSource, u32, u32), CliError> {
    match inputs.0.as_slice() {
        [] => Err(CliError::Usage("no FRAMES given".into())),
        [one] => open_one(one),
        several => {
            if inputs.is_stdin() {
                return Err(CliError::Usage(
                    "stdin (`-`) can only be the one FRAMES, not one of several recordings".into(),
                ));
            }
            let mut parts = std::collections::VecDeque::new();
            let mut size = None;
            for input in several {
                let (part, w, h) = open_one(input)?;
                match size {
                    None => size = Some((w, h)),
                    Some((ew, eh)) if (ew, eh) != (w, h) => {
                        return Err(CliError::Input(format!(
                            "{input}: frames of {w}x{h}, but the first recording's are {ew}x{eh}: \
                             several recordings must come from one camera"
                        )))
                    }
                    Some(_) => {}
                }
                parts.push_back(part);
            }
            let (w, h) = size.expect("several inputs");
            let len = parts.iter().map(FrameSource::len).sum();
            let files = parts
                .iter()
                .map(|p| p.files().map(<[PathBuf]>::to_vec))
                .collect::<Option<Vec<_>>>()
                .map(|v| v.concat());
            Ok((FrameSource::Chain(Chain { parts, files, len }), w, h))
        }
    }
}

/// Open the frames of one recording: `-` (a y4m stream on stdin), a folder of PNG/JPEG files
/// (natural order), a file-name pattern with `*` or `?` in its last component (`'frames/*.png'`,
/// quoted so that the shell leaves it alone), or a `.y4m` file. Returns the source and the frame
/// size.
pub fn open_one(input: &str) -> Result<(FrameSource, u32, u32), CliError> {
    use articulate_track::{FolderSource, Y4mSource};
    if input == "-" {
        if io::stdin().is_terminal() {
            return Err(CliError::Usage(
                "FRAMES is `-` but stdin is a terminal: pipe a y4m stream in".into(),
            ));
        }
        let y = Y4mSource::new(
            Box::new(BufReader::new(io::stdin())) as Box<dyn Read>,
            "<stdin>",
        )
        .map_err(CliError::input)?;
        let (w, h) = y.dimensions();
        return Ok((FrameSource::Y4m(y), w, h));
    }
    let p = Path::new(input);
    let folder = |f: FolderSource| -> Result<(FrameSource, u32, u32), CliError> {
        let (w, h) = f.dimensions().map_err(CliError::input)?;
        Ok((FrameSource::Files(f), w, h))
    };
    if p.is_dir() {
        return folder(FolderSource::open(p).map_err(CliError::input)?);
    }
    if !p.exists() {
        if articulate_track::source::is_pattern(input) {
            return folder(FolderSource::open_pattern(input).map_err(CliError::input)?);
        }
        return Err(CliError::Input(format!("{input}: no such folder or file")));
    }
    let file = File::open(p).map_err(|e| CliError::Input(format!("{input}: cannot open: {e}")))?;
    let y = Y4mSource::new(Box::new(BufReader::new(file)) as Box<dyn Read>, input)
        .map_err(CliError::input)?;
    let (w, h) = y.dimensions();
    Ok((FrameSource::Y4m(y), w, h))
}

/// The name of a (ranged) source in the tracks header: the inputs, and the range when given.
pub fn frames_name(input: &Inputs, range: Option<FrameRange>) -> String {
    match range {
        Some(r) => format!("{input} [frames {r}]"),
        None => input.to_string(),
    }
}

/// The frames of a source within a range: the frames before it are read and dropped (a stream
/// cannot seek), the ones after it are not read.
pub struct RangedFrames {
    source: FrameSource,
    skip: usize,
    left: Option<usize>,
    /// Where to keep a copy of the last frame read (see [`RangedFrames::keep_last`]).
    last: Option<std::rc::Rc<std::cell::RefCell<Option<articulate_track::GrayImage>>>>,
}

impl RangedFrames {
    /// The frames of `source` in `range` (all of them for `None`).
    pub fn new(source: FrameSource, range: Option<FrameRange>) -> RangedFrames {
        let r = range.unwrap_or(FrameRange {
            start: 0,
            end: None,
        });
        RangedFrames {
            source,
            skip: r.start,
            left: r.end.map(|e| e - r.start),
            last: None,
        }
    }
    /// Keep a copy of every frame read in `slot`, replacing the previous one (a stream read once
    /// still has its last frame afterwards).
    pub fn keep_last(
        mut self,
        slot: std::rc::Rc<std::cell::RefCell<Option<articulate_track::GrayImage>>>,
    ) -> Self {
        self.last = Some(slot);
        self
    }
    /// Number of frames, when known before reading them.
    pub fn len(&self) -> Option<usize> {
        self.source.len().map(|n| {
            let n = n.saturating_sub(self.skip);
            self.left.map_or(n, |l| n.min(l))
        })
    }
    /// Whether the range is known to select no frame.
    pub fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }
}

impl Iterator for RangedFrames {
    type Item = Result<articulate_track::GrayImage, articulate_track::TrackError>;
    fn next(&mut self) -> Option<Self::Item> {
        while self.skip > 0 {
            self.skip -= 1;
            if let Err(e) = self.source.next()? {
                return Some(Err(e));
            }
        }
        let next = match &mut self.left {
            Some(0) => None,
            Some(n) => {
                *n -= 1;
                self.source.next()
            }
            None => self.source.next(),
        };
        if let (Some(slot), Some(Ok(f))) = (&self.last, &next) {
            *slot.borrow_mut() = Some(f.clone());
        }
        next
    }
}

/// The frame source `open` of [`articulate_track::track_frames_focused`] wants: `first` (already
/// opened, to learn the frame size) the first time, `input` opened again (within `range`) after
/// that, for the focus pass.
pub fn reopener(
    input: &Inputs,
    range: Option<FrameRange>,
    first: RangedFrames,
) -> impl FnMut() -> Result<RangedFrames, articulate_track::TrackError> + '_ {
    let mut first = Some(first);
    move || match first.take() {
        Some(s) => Ok(s),
        None => open_frames(input)
            .map(|(s, _, _)| RangedFrames::new(s, range))
            .map_err(|e| articulate_track::TrackError::Image(e.to_string())),
    }
}

/// Frame `k` of the frames `input` names within `range`, for drawing on: in colour from an image
/// file, grey from a y4m stream. An input error names the source when it has no such frame.
pub fn frame_rgb(
    input: &Inputs,
    range: Option<FrameRange>,
    k: usize,
) -> Result<image::RgbImage, CliError> {
    let (source, _, _) = open_frames(input)?;
    let index = range.map_or(0, |r| r.start) + k;
    let missing = || CliError::Input(format!("{input}: has no frame {index}"));
    if let Some(files) = source.files() {
        let file = files.get(index).ok_or_else(missing)?;
        return Ok(image::open(file)
            .map_err(|e| CliError::Input(format!("{}: {e}", file.display())))?
            .to_rgb8());
    }
    let grey = RangedFrames::new(source, range)
        .nth(k)
        .ok_or_else(missing)?
        .map_err(CliError::input)?;
    Ok(grey_to_rgb(&grey))
}

/// The frames `input` names within `range`, in order, for drawing on: in colour from image
/// files, grey from a y4m stream. Reads one frame at a time.
pub fn frames_rgb(
    input: &Inputs,
    range: Option<FrameRange>,
) -> Result<Box<dyn Iterator<Item = Result<image::RgbImage, CliError>>>, CliError> {
    let (source, _, _) = open_frames(input)?;
    if let Some(files) = source.files() {
        let start = range.map_or(0, |r| r.start);
        let end = range
            .and_then(|r| r.end)
            .unwrap_or(files.len())
            .min(files.len());
        let files: Vec<PathBuf> = files.get(start..end).unwrap_or(&[]).to_vec();
        return Ok(Box::new(files.into_iter().map(|file| {
            image::open(&file)
                .map(|i| i.to_rgb8())
                .map_err(|e| CliError::Input(format!("{}: {e}", file.display())))
        })));
    }
    Ok(Box::new(RangedFrames::new(source, range).map(|g| {
        g.map(|g| grey_to_rgb(&g)).map_err(CliError::input)
    })))
}

/// Refuse `--root` ids that name no body of `js` (input error naming `input`).
pub fn check_roots(
    input: &str,
    params: &articulate_model::ModelParams,
    js: &articulate_joints::JointSet,
) -> Result<(), CliError> {
    let unknown = params.unknown_roots(js);
    if unknown.is_empty() {
        return Ok(());
    }
    Err(CliError::Input(format!(
        "{input}: --root {unknown:?}: no such body (the scene has {} bodies, ids {:?})",
        js.bodies.bodies.len(),
        js.bodies.bodies.iter().map(|b| b.id).collect::<Vec<_>>()
    )))
}

/// A grey frame as an RGB image (for drawing on).
pub fn grey_to_rgb(grey: &articulate_track::GrayImage) -> image::RgbImage {
    image::DynamicImage::ImageLuma8(grey.to_luma8()).to_rgb8()
}
