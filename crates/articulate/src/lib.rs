//! The articulate command-line tools: the umbrella `articulate` binary (demo, run, sim, eval,
//! plan, render) and one thin binary per pipeline stage (`src/bin/`).
//!
//! This crate owns the process: argument parsing, exit codes, terminal output. The work is done by
//! the stage libraries (`articulate-track`, `-graph`, `-cluster`, `-joints`, `-model`, `-plan`) and
//! the simulator (`articulate-sim`); see `docs/architecture.md`.

pub mod args;
pub mod cli;
pub mod eval;
pub mod explore;
pub mod hopkins;
pub mod link_area;
pub mod pipeline;
pub mod render;
#[cfg(feature = "rerun")]
pub mod rrd;
pub mod score;
pub mod sturm;
pub mod task;
