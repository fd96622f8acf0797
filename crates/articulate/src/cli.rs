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
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Only errors on stderr: no progress bar, no summary, no log below error.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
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
