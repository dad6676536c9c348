//! What every agent process does the same way: take the scenario from the launcher, die with
//! the launcher, stop on SIGINT/SIGTERM, and leave its statistics in the run folder.

use std::io::Read;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::Scenario;
use crate::codec;

#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    #[error("reading the scenario from stdin: {0}")]
    Stdin(#[from] std::io::Error),
    #[error("decoding the scenario from the launcher: {0}")]
    Decode(#[from] codec::ScenarioWireError),
}

/// The resolved scenario, sent by the launcher on stdin as one encoded message.
pub fn scenario_from_stdin() -> Result<Scenario, ProcessError> {
    let mut bytes = Vec::new();
    std::io::stdin().lock().read_to_end(&mut bytes)?;
    Ok(codec::decode_scenario(&bytes)?)
}

/// Asks the kernel to kill this process when its parent (the launcher) dies, so a killed
/// launcher leaves no agent behind. SIGKILL, not SIGTERM: a stopped agent (SIGSTOP, a debugger)
/// would hold a SIGTERM pending and stay behind; with its launcher gone no one reads what it
/// would write on the way out, and the next run removes its shared memory.
pub fn die_with_parent() {
    let _ = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGKILL);
}

/// A flag set by SIGINT or SIGTERM.
#[derive(Debug, Clone)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    pub fn install() -> Self {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
        }
        Self(flag)
    }

    pub fn stopped(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// What is logged unless `RUST_LOG` says otherwise: warnings, but none of Zenoh's own (its
/// failures reach the user once, as our error line; `RUST_LOG=zenoh=debug` shows them).
pub const DEFAULT_LOG_FILTER: &str = "warn,zenoh=off";

/// One tracing subscriber per process, on stderr; `RUST_LOG` wins over the default
/// ([`DEFAULT_LOG_FILTER`]). Every binary of the project calls this once.
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT_LOG_FILTER));
    // Colours only on a terminal: an agent's stderr is a pipe to the launcher (or a host),
    // which keeps its lines in logs.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
}

/// The body of every process main: tracing installed, tied to the launcher's life, `body` run;
/// returns the exit code (1 after printing `who: <error chain>` on stderr).
pub fn run_process<E: std::fmt::Display>(who: &str, body: impl FnOnce() -> Result<(), E>) -> i32 {
    init_tracing();
    die_with_parent();
    match body() {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("{who}: {e:#}");
            1
        }
    }
}
