//! The `swarmhunt` launcher as a library: the command line, the in-process engine, the run
//! folder and the summary. `main.rs` only parses and calls [`cli::main`].

pub mod batch;
pub mod bench;
pub mod bench_ipc;
pub mod cli;
pub mod engine;
pub mod faults;
pub mod summary;
pub mod swarm;

/// Exit code for bad input (scenario or arguments).
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code for a run that failed.
pub const EXIT_FAILED: i32 = 1;
