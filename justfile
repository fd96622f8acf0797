# Everyday recipes. `just` is a convenience: every recipe is a plain cargo command.

# Run the demo: simulate scissors, learn the model, open the blades to 90 degrees.
demo:
    cargo run --release -- demo

# The test suite (what CI runs).
test:
    cargo test --workspace

# Criterion benchmarks.
bench:
    cargo bench -p articulate-benches

# Evaluate on the paper's five objects, 30 seeds each (writes out/eval/).
eval:
    cargo run --release -- eval --seeds 30

# Evaluate the closed-loop 90-degree task.
eval-task:
    cargo run --release -- eval --task --seeds 30

# Build the API docs.
docs:
    RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

# Regenerate docs/cli.md from the binaries' --help (a test checks it is current).
cli-doc:
    UPDATE_CLI_DOC=1 cargo test -p articulate --test cli_doc

# Run the tutorial's commands (docs/tutorial.md) as a new user would.
tutorial:
    cargo test -p articulate --test tutorial

# Lints.
lint:
    cargo fmt --all --check
    cargo clippy --workspace --all-targets
