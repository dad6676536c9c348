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

/// The process's flag for SIGINT and SIGTERM. Its handlers are registered once, by whoever
/// asks first (a run, a batch, a soak, a host, an agent): a command that flies many runs
/// (`compare`, `bench faults`) does not pile them up, and a Ctrl-C stops all of them, not only
/// the run it came in.
#[derive(Debug, Clone)]
pub struct StopFlag(Arc<AtomicBool>);

/// The one flag, and whether a second signal ends the process.
static STOP: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
static SECOND_SIGNAL_EXITS: std::sync::Once = std::sync::Once::new();

/// What [`StopFlag::exit_on_second_signal`] exits with: 128 + SIGINT, as a shell reports it.
pub const EXIT_ON_SECOND_SIGNAL: i32 = 130;

impl StopFlag {
    /// The process's flag, its handlers registered on first use.
    pub fn install() -> Self {
        let flag = STOP.get_or_init(|| {
            let flag = Arc::new(AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
            }
            flag
        });
        Self(Arc::clone(flag))
    }

    /// The process's flag, and from now on a second signal after the first ends the process at
    /// once with [`EXIT_ON_SECOND_SIGNAL`] (a user who presses Ctrl-C twice means it): for the
    /// commands whose work is recorded as it goes (a batch, a sweep), not for agents.
    pub fn exit_on_second_signal() -> Self {
        let stop = Self::install();
        SECOND_SIGNAL_EXITS.call_once(|| {
            // Signals seen since this call: the shutdown is checked before this signal is
            // counted (handlers run in the order registered), so only a second one exits.
            let seen = Arc::new(AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                let _ = signal_hook::flag::register_conditional_shutdown(
                    sig,
                    EXIT_ON_SECOND_SIGNAL,
                    Arc::clone(&seen),
                );
                let _ = signal_hook::flag::register(sig, Arc::clone(&seen));
            }
        });
        stop
    }

    /// The flag itself, for code that takes an `AtomicBool` (the batch runner).
    pub fn shared(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.0)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// One flag per process, whoever asks: before, every run of `compare` or `bench faults`
    /// registered two more handlers that were never removed.
    #[test]
    fn the_stop_flag_is_one_per_process() {
        let (a, b) = (StopFlag::install(), StopFlag::install());
        assert!(Arc::ptr_eq(&a.0, &b.0));
        assert!(Arc::ptr_eq(&a.0, &StopFlag::exit_on_second_signal().0));
    }
}
