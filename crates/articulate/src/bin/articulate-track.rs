//! `articulate-track`: frames in, feature tracks out (streamed as frames arrive).

use std::io::{self, IsTerminal, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use articulate::cli::{self, CliError};
use articulate_format::AtomicFile;
use articulate_track::{
    FocusSummary, FolderSource, GrayImage, TrackError, TrackSummary, TrackerParams, Y4mSource,
};
use articulate_traj::TrackStreamWriter;
use clap::Parser;

/// Track the most distinctive features of a frame sequence with pyramidal Lucas–Kanade.
///
/// FRAMES is a folder of PNG/JPEG frames (natural name order), a `.y4m` file, or `-` for a y4m
/// stream on stdin (as `ffmpeg -f yuv4mpegpipe -` writes it). The tracks stream is written frame
/// by frame; with `-o PATH` it is written to a hidden partial file beside PATH and renamed when
/// complete (a killed run leaves the partial file, which `articulate-traj recover` reads).
#[derive(Parser)]
#[command(name = "articulate-track", version, about, long_about, after_help = EXAMPLES)]
struct Args {
    /// Frames folder, `.y4m` file, or `-` (y4m on stdin).
    frames: String,
    /// Output tracks file (default: stdout).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Number of features to detect.
    #[arg(long, default_value_t = TrackerParams::default().max_features)]
    max_features: usize,
    /// Re-detect features where they were lost (new ids), every 10 frames.
    #[arg(long)]
    redetect: bool,
    /// Track only the scene's features, without the focus pass that adds features where the
    /// first pass saw motion (the focus pass reads the frames twice, so stdin never has it).
    #[arg(long)]
    no_focus: bool,
    /// Track only frames A to B-1 of the source (`A..B`, or `A..` to the end; 0-based). Frame 0
    /// of the tracks is frame A of the source.
    #[arg(long = "frames", value_name = "A..B", value_parser = parse_range)]
    range: Option<FrameRange>,
    /// Print timings per step as JSON on stderr.
    #[arg(long)]
    stats: bool,
    #[command(flatten)]
    verbosity: cli::Verbosity,
}

/// A range of source frames, `start..end` (end exclusive, `None`: to the end).
#[derive(Clone, Copy, Debug)]
struct FrameRange {
    start: usize,
    end: Option<usize>,
}

fn parse_range(text: &str) -> Result<FrameRange, String> {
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

/// The frames of a source within a range: the frames before it are read and dropped (a stream
/// cannot seek), the ones after it are not read.
struct Ranged {
    source: Source,
    skip: usize,
    left: Option<usize>,
}

impl Ranged {
    fn new(source: Source, range: Option<FrameRange>) -> Ranged {
        let r = range.unwrap_or(FrameRange {
            start: 0,
            end: None,
        });
        Ranged {
            source,
            skip: r.start,
            left: r.end.map(|e| e - r.start),
        }
    }
    fn len(&self) -> Option<usize> {
        self.source.len().map(|n| {
            let n = n.saturating_sub(self.skip);
            self.left.map_or(n, |l| n.min(l))
        })
    }
}

impl Iterator for Ranged {
    type Item = Result<GrayImage, TrackError>;
    fn next(&mut self) -> Option<Self::Item> {
        while self.skip > 0 {
            self.skip -= 1;
            if let Err(e) = self.source.next()? {
                return Some(Err(e));
            }
        }
        match &mut self.left {
            Some(0) => None,
            Some(n) => {
                *n -= 1;
                self.source.next()
            }
            None => self.source.next(),
        }
    }
}

const EXAMPLES: &str = "Examples:
  articulate-track frames/ -o scissors.tracks
  ffmpeg -i clip.mp4 -f yuv4mpegpipe - | articulate-track - -o clip.tracks
  articulate-track frames/ | articulate-graph | articulate-cluster | articulate-joints | articulate-model > model.json";

enum Source {
    Folder(FolderSource),
    Y4m(Y4mSource<Box<dyn Read>>),
}

impl Iterator for Source {
    type Item = Result<GrayImage, TrackError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self {
            Source::Folder(f) => f.next(),
            Source::Y4m(y) => y.read_frame().transpose(),
        }
    }
}

impl Source {
    /// Number of frames, when known before reading them (a folder).
    fn len(&self) -> Option<usize> {
        match self {
            Source::Folder(f) => Some(f.len()),
            Source::Y4m(_) => None,
        }
    }
}

fn open_source(frames: &str) -> Result<(Source, u32, u32), CliError> {
    if frames == "-" {
        if io::stdin().is_terminal() {
            return Err(CliError::Usage(
                "FRAMES is `-` but stdin is a terminal: pipe a y4m stream in".into(),
            ));
        }
        let y = Y4mSource::new(
            Box::new(io::BufReader::new(io::stdin())) as Box<dyn Read>,
            "<stdin>",
        )
        .map_err(CliError::input)?;
        let (w, h) = y.dimensions();
        return Ok((Source::Y4m(y), w, h));
    }
    let p = Path::new(frames);
    if p.is_dir() {
        let f = FolderSource::open(p).map_err(CliError::input)?;
        let (w, h) = f.dimensions().map_err(CliError::input)?;
        return Ok((Source::Folder(f), w, h));
    }
    if !p.exists() {
        return Err(CliError::Input(format!("{frames}: no such folder or file")));
    }
    let file = std::fs::File::open(p)
        .map_err(|e| CliError::Input(format!("{frames}: cannot open: {e}")))?;
    let y = Y4mSource::new(Box::new(io::BufReader::new(file)) as Box<dyn Read>, frames)
        .map_err(CliError::input)?;
    let (w, h) = y.dimensions();
    Ok((Source::Y4m(y), w, h))
}

/// Track `source` into a tracks stream on `w` (reopening `args.frames` for the focus pass); a failure
/// to write names the output (a closed pipe is success, see `cli`), any other failure is the
/// input's.
fn track_into<W: Write>(
    w: W,
    source: Ranged,
    args: &Args,
    params: &TrackerParams,
    header: &articulate_traj::TrackHeader,
    out_name: &str,
) -> Result<(W, TrackSummary, FocusSummary), CliError> {
    let problem = |p| cli::write_problem(out_name, p);
    let mut progress = cli::TrackProgress::new(&args.verbosity, source.len());
    let mut on_frame = |s: &articulate_track::FrameStats| progress.frame(s);
    let mut stream = TrackStreamWriter::new(w, header).map_err(problem)?;
    let mut first = Some(source);
    let open = || match first.take() {
        Some(s) => Ok(s),
        None => open_source(&args.frames)
            .map(|(s, _, _)| Ranged::new(s, args.range))
            .map_err(|e| TrackError::Image(e.to_string())),
    };
    let (summary, focus) =
        articulate_track::track_frames_focused(open, params, &mut stream, Some(&mut on_frame))
            .map_err(|e| match e {
                TrackError::Write(p) => cli::write_problem(out_name, p),
                other => CliError::input(other),
            })?;
    Ok((stream.finish().map_err(problem)?, summary, focus))
}

fn run(args: Args) -> Result<(), CliError> {
    let mut params = TrackerParams {
        max_features: args.max_features,
        redetect: args.redetect,
        ..TrackerParams::default()
    };
    // A stream on stdin can be read once only.
    params.focus.enabled = !args.no_focus && args.frames != "-";
    params
        .validate()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let (source, w, h) = open_source(&args.frames)?;
    let source = Ranged::new(source, args.range);
    if source.len() == Some(0) {
        return Err(CliError::Input(format!(
            "{}: --frames selects none of its frames",
            args.frames
        )));
    }
    tracing::info!(
        source = %args.frames,
        width = w,
        height = h,
        frames = ?source.len(),
        focus = params.focus.enabled,
        "tracking"
    );
    let source_name = match args.range {
        Some(r) => format!(
            "{} [frames {}..{}]",
            args.frames,
            r.start,
            r.end.map_or(String::new(), |e| e.to_string())
        ),
        None => args.frames.clone(),
    };
    let header = articulate_track::tracks_header(w, h, &source_name, &params);
    let out_name = args
        .output
        .as_ref()
        .map_or("<stdout>".to_string(), |p| p.display().to_string());
    let (summary, focus) = match args.output.as_deref().filter(|p| *p != Path::new("-")) {
        Some(path) => {
            let file = AtomicFile::create(path).map_err(|e| CliError::io(&out_name, e))?;
            let (file, s, f) = track_into(file, source, &args, &params, &header, &out_name)?;
            file.commit().map_err(|e| CliError::io(&out_name, e))?;
            (s, f)
        }
        None => {
            if io::stdout().is_terminal() {
                return Err(CliError::Usage("refusing to write binary tracks to the terminal: give -o PATH or pipe into articulate-graph".into()));
            }
            let stdout = io::stdout();
            let (mut w, s, f) = track_into(
                io::BufWriter::new(stdout.lock()),
                source,
                &args,
                &params,
                &header,
                &out_name,
            )?;
            w.flush().map_err(|e| CliError::io(&out_name, e))?;
            (s, f)
        }
    };
    tracing::info!(
        frames = summary.frames,
        detected = summary.features_detected,
        kept_to_end = summary.kept_to_end,
        focus_added = focus.added,
        "tracked"
    );
    if args.stats {
        cli::print_stats(
            "articulate-track",
            &serde_json::json!({ "tracking": summary, "focus": focus }),
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    args.verbosity.init_logging();
    cli::finish("articulate-track", run(args))
}
