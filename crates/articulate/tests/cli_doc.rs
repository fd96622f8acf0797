//! `docs/cli.md` is the `--help` of every binary and subcommand, and is kept current by this test:
//! it renders the help of the built binaries and compares. `UPDATE_CLI_DOC=1 cargo test -p
//! articulate --test cli_doc` rewrites the file after a change to an option.
//!
//! Also: every binary and subcommand shows an example, `--version` works, and
//! `articulate completions` prints scripts the shells can load.

mod common;

use std::path::PathBuf;
use std::process::{Command, Stdio};

/// The binaries, in the order of the pipeline (umbrella first).
const BINARIES: [&str; 7] = [
    "articulate",
    "articulate-track",
    "articulate-graph",
    "articulate-cluster",
    "articulate-joints",
    "articulate-model",
    "articulate-traj",
];

/// Run a binary and return its stdout, panicking if it fails. Colours off, whatever the
/// environment says, so the text is the same everywhere.
fn output(name: &str, args: &[&str]) -> String {
    let out = Command::new(common::bin(name))
        .args(args)
        .env("NO_COLOR", "1")
        .env_remove("CLICOLOR_FORCE")
        .env_remove("CLICOLOR")
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .output()
        .expect("spawn");
    assert!(
        out.status.success(),
        "{name} {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 help")
}

/// The subcommands listed under `Commands:` in a help text (without `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| l.trim() != "Commands:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

/// Every command line documented: the binary alone, then each of its subcommands.
fn commands() -> Vec<(String, Vec<String>)> {
    let mut all = Vec::new();
    for b in BINARIES {
        let help = output(b, &["--help"]);
        all.push((b.to_string(), Vec::new()));
        for s in subcommands(&help) {
            all.push((b.to_string(), vec![s]));
        }
    }
    all
}

fn title(bin: &str, sub: &[String]) -> String {
    std::iter::once(bin.to_string())
        .chain(sub.iter().cloned())
        .collect::<Vec<_>>()
        .join(" ")
}

fn anchor(title: &str) -> String {
    title.replace(' ', "-")
}

fn render() -> String {
    let commands = commands();
    let mut md = String::from(
        "# Command-line reference\n\n\
         <!-- Generated from the clap definitions by crates/articulate/tests/cli_doc.rs; do not edit.\n     \
         After changing an option: UPDATE_CLI_DOC=1 cargo test -p articulate --test cli_doc -->\n\n\
         Every binary reads its input from a file or `-` (stdin) and writes its output to `-o PATH`\n\
         (written atomically) or stdout, so the stages compose as a shell pipe; see\n\
         [tutorial.md](tutorial.md) for a walk from a clip to a URDF and [formats.md](formats.md)\n\
         for the files.\n\n\
         Conventions shared by every binary:\n\n\
         - Exit codes: `0` success (also when the reader of stdout goes away, as with `| head`),\n  \
         `1` bad input or a failed stage (one line on stderr naming the file), `2` usage error.\n\
         - `-v`/`-vv`/`-vvv` log info/debug/trace on stderr; `-q` leaves only errors (no progress bar,\n  \
         no summary). `RUST_LOG` (e.g. `RUST_LOG=articulate=debug`) overrides both.\n\
         - Progress bars (tracking, `articulate eval`) are drawn only when stderr is a terminal.\n\
         - `--stats` (where offered) prints timings as one JSON line on stderr.\n\
         - `--version` prints the version; `--help` the text below.\n\
         - `articulate completions bash|zsh|fish|elvish|powershell` prints a completion script\n  \
         (`--bin articulate-track` for a stage binary, `--bin all` for every binary).\n\n",
    );
    for (bin, sub) in &commands {
        let t = title(bin, sub);
        let indent = if sub.is_empty() { "" } else { "  " };
        md += &format!("{indent}- [`{t}`](#{})\n", anchor(&t));
    }
    for (bin, sub) in &commands {
        let t = title(bin, sub);
        let mut args: Vec<&str> = sub.iter().map(String::as_str).collect();
        args.push("--help");
        let help = output(bin, &args);
        let level = if sub.is_empty() { "##" } else { "###" };
        md += &format!(
            "\n{level} <a id=\"{}\"></a>`{t}`\n\n```text\n{}\n```\n",
            anchor(&t),
            help.trim_end()
        );
    }
    md
}

fn doc_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md")
}

#[test]
fn cli_doc_is_current() {
    let want = render();
    let path = doc_path();
    if std::env::var_os("UPDATE_CLI_DOC").is_some() {
        std::fs::write(&path, &want).expect("write docs/cli.md");
        return;
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    if have != want {
        let line = have
            .lines()
            .zip(want.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| have.lines().count().min(want.lines().count()));
        panic!(
            "docs/cli.md is out of date (first difference at line {}); regenerate it with\n  \
             UPDATE_CLI_DOC=1 cargo test -p articulate --test cli_doc",
            line + 1
        );
    }
}

#[test]
fn every_command_shows_an_example() {
    for (bin, sub) in commands() {
        let mut args: Vec<&str> = sub.iter().map(String::as_str).collect();
        args.push("--help");
        let help = output(&bin, &args);
        let t = title(&bin, &sub);
        let examples = help
            .split_once("\nExample")
            .unwrap_or_else(|| panic!("`{t} --help` shows no example:\n{help}"))
            .1;
        assert!(
            examples
                .lines()
                .skip(1)
                .any(|l| l.trim_start().contains(&bin)),
            "`{t} --help`: the example section has no command line:\n{help}"
        );
    }
}

#[test]
fn every_binary_has_version() {
    for b in BINARIES {
        let v = output(b, &["--version"]);
        assert_eq!(
            v.trim(),
            format!("{b} {}", env!("CARGO_PKG_VERSION")),
            "{b} --version"
        );
    }
}

#[test]
fn completions_load_in_their_shells() {
    let bash = output("articulate", &["completions", "bash"]);
    assert!(
        bash.contains("complete -F _articulate") && bash.contains("articulate"),
        "not a bash completion script:\n{bash}"
    );
    for sub in ["run", "eval", "completions"] {
        assert!(bash.contains(sub), "bash completion lacks {sub}");
    }
    // Where bash is installed, the script must also parse and register the completion.
    if let Ok(out) = Command::new("bash")
        .arg("-c")
        .arg("source /dev/stdin && complete -p articulate")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            use std::io::Write;
            c.stdin.take().unwrap().write_all(bash.as_bytes())?;
            c.wait_with_output()
        })
    {
        assert!(
            out.status.success(),
            "bash could not source the script: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(String::from_utf8_lossy(&out.stdout).contains("_articulate"));
    }
    let zsh = output("articulate", &["completions", "zsh"]);
    assert!(zsh.starts_with("#compdef articulate"), "zsh: {zsh}");
    let fish = output("articulate", &["completions", "fish"]);
    assert!(fish.contains("complete -c articulate"), "fish: {fish}");
    // An unknown shell is a usage error.
    let bad = common::run("articulate", &["completions", "tcsh"], None);
    assert_eq!(bad.status.code(), Some(2));
}

/// Load a bash completion script and list the commands it registered (`None` without bash).
fn bash_registers(script: &str, commands: &[&str]) -> Option<String> {
    let probe = commands
        .iter()
        .map(|c| format!("complete -p {c}"))
        .collect::<Vec<_>>()
        .join(" && ");
    let out = Command::new("bash")
        .arg("-c")
        .arg(format!("source /dev/stdin && {probe}"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            use std::io::Write;
            c.stdin.take().unwrap().write_all(script.as_bytes())?;
            c.wait_with_output()
        })
        .ok()?;
    assert!(
        out.status.success(),
        "bash could not load the completions of {commands:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn completions_of_the_stage_binaries() {
    // One stage binary: its own options.
    let track = output(
        "articulate",
        &["completions", "bash", "--bin", "articulate-track"],
    );
    for opt in [
        "--roi",
        "--mask",
        "--frames",
        "--no-focus",
        "--max-features",
    ] {
        assert!(
            track.contains(opt),
            "articulate-track completion lacks {opt}"
        );
    }
    assert!(!track.contains("completions"), "not the umbrella's script");
    if let Some(registered) = bash_registers(&track, &["articulate-track"]) {
        assert!(registered.contains("articulate-track"), "{registered}");
    }
    let traj = output(
        "articulate",
        &["completions", "zsh", "--bin", "articulate-traj"],
    );
    assert!(traj.starts_with("#compdef articulate-traj"), "zsh: {traj}");
    assert!(traj.contains("recover") && traj.contains("export"));
    let fish = output(
        "articulate",
        &["completions", "fish", "--bin", "articulate-cluster"],
    );
    assert!(fish.contains("complete -c articulate-cluster") && fish.contains("edge-list"));
    // All binaries at once: every one registered.
    let all = output("articulate", &["completions", "bash", "--bin", "all"]);
    if let Some(registered) = bash_registers(&all, &BINARIES) {
        for b in BINARIES {
            assert!(registered.contains(b), "{b} not registered: {registered}");
        }
    }
    // `--bin` completes too, and an unknown binary is a usage error.
    let umbrella = output("articulate", &["completions", "bash"]);
    assert!(umbrella.contains("--bin"));
    let bad = common::run(
        "articulate",
        &["completions", "bash", "--bin", "articulate-nope"],
        None,
    );
    assert_eq!(bad.status.code(), Some(2));
}
