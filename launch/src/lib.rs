//! The `swarmhunt` launcher as a library: the command line, the in-process engine, the run
//! folder and the summary. `main.rs` only parses and calls [`cli::main`].
//!
//! Layers, each using only the ones below it:
//! - [`cli`]: the command line;
//! - [`bench`], [`bench_ipc`], [`bench_pso`], [`batch`], [`sweep`], [`soak`]: what runs many
//!   runs (or many plans); a sweep is one batch per value of a key; the soak runs `swarmhunt
//!   run` as a child process per round and faults it from outside;
//! - [`report`], [`replay`]: pictures and the 3D replay drawn from a run, batch or sweep folder
//!   after the fact (a batch's report reads the batch's records);
//! - [`swarm`] (multi-process) and [`engine`] (in process): one run;
//! - [`hosts`]: agents on other machines, for the swarm, and the `swarmhunt host` daemon;
//! - `agent_process`: an agent's process, local or (through the seam `RemoteProcess`, which
//!   [`hosts`] implements) on another host, for both the swarm and a host;
//! - [`summary`], [`run_dir`], [`faults`]: the run folder's records and the fault plan.

pub(crate) mod agent_process;
pub mod batch;
pub mod bench;
pub mod bench_ipc;
pub mod bench_pso;
pub mod cli;
pub mod engine;
pub mod faults;
pub mod hosts;
pub mod replay;
pub mod report;
pub mod run_dir;
pub mod soak;
pub mod summary;
pub mod swarm;
pub mod sweep;

/// Exit code for bad input (scenario or arguments).
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code for a run that failed.
pub const EXIT_FAILED: i32 = 1;
/// Exit code for a run cut short by Ctrl-C or SIGTERM (128 + SIGINT, as shells report it); its
/// summary.json says `"interrupted": true` and what was done until then.
pub const EXIT_INTERRUPTED: i32 = 130;
