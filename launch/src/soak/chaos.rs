//! The soak's faults: SIGKILL and SIGSTOP/SIGCONT of random hunters and the coordinator, at
//! seeded random moments (exponential gaps: a Poisson process of the asked rate).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use swarmhunt_shared::runfolder::{self, PIDS_FILE};

/// What the soak did to an agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    Kill,
    Pause,
}

/// One fault, with its times since the round's launcher started (s).
#[derive(Debug, Clone, Serialize)]
pub struct Injected {
    pub kind: FaultKind,
    pub agent: String,
    pub pid: u32,
    pub at_s: f64,
    /// When a pause ended (SIGCONT).
    pub until_s: Option<f64>,
}

/// How often, and for how long.
#[derive(Debug, Clone, Copy)]
pub struct Rates {
    /// Mean kills and pauses per minute; 0: none.
    pub kills_per_min: f64,
    pub pauses_per_min: f64,
    pub pause: Duration,
}

/// The faults of one round, as they happen.
#[derive(Debug)]
pub struct Chaos {
    rates: Rates,
    origin: Instant,
    next_kill: Option<Instant>,
    next_pause: Option<Instant>,
    /// Pauses in progress: index into `done`, and when they end.
    paused: Vec<(usize, Instant)>,
    pub done: Vec<Injected>,
}

impl Chaos {
    /// Faults from now on; `origin` is when the round's launcher started.
    pub fn new(rates: Rates, origin: Instant, rng: &mut ChaCha8Rng) -> Self {
        let now = Instant::now();
        Self {
            rates,
            origin,
            next_kill: gap(rng, rates.kills_per_min).map(|g| now + g),
            next_pause: gap(rng, rates.pauses_per_min).map(|g| now + g),
            paused: Vec::new(),
            done: Vec::new(),
        }
    }

    /// Does whatever is due: ends pauses, then kills and pauses a random live agent.
    pub fn step(&mut self, run_dir: &Path, rng: &mut ChaCha8Rng) {
        let now = Instant::now();
        self.end_pauses(now, false);
        if self.next_kill.is_some_and(|t| now >= t) {
            self.next_kill = gap(rng, self.rates.kills_per_min).map(|g| now + g);
            if let Some((agent, pid)) = self.victim(run_dir, rng)
                && kill(Pid::from_raw(pid as i32), Signal::SIGKILL).is_ok()
            {
                self.note(FaultKind::Kill, agent, pid, now);
            }
        }
        if self.next_pause.is_some_and(|t| now >= t) {
            self.next_pause = gap(rng, self.rates.pauses_per_min).map(|g| now + g);
            if let Some((agent, pid)) = self.victim(run_dir, rng)
                && kill(Pid::from_raw(pid as i32), Signal::SIGSTOP).is_ok()
            {
                self.paused.push((self.done.len(), now + self.rates.pause));
                self.note(FaultKind::Pause, agent, pid, now);
            }
        }
    }

    /// Ends the pauses that are due (all of them with `all`): nothing is left stopped.
    pub fn end_pauses(&mut self, now: Instant, all: bool) {
        let origin = self.origin;
        let done = &mut self.done;
        self.paused.retain(|&(i, until)| {
            if !all && now < until {
                return true;
            }
            let _ = kill(Pid::from_raw(done[i].pid as i32), Signal::SIGCONT);
            done[i].until_s = Some(now.duration_since(origin).as_secs_f64());
            false
        });
    }

    fn note(&mut self, kind: FaultKind, agent: String, pid: u32, now: Instant) {
        self.done.push(Injected {
            kind,
            agent,
            pid,
            at_s: now.duration_since(self.origin).as_secs_f64(),
            until_s: None,
        });
    }

    /// A hunter or the coordinator that is alive and not paused, from pids.json (which the
    /// launcher rewrites after each respawn).
    fn victim(&self, run_dir: &Path, rng: &mut ChaCha8Rng) -> Option<(String, u32)> {
        let pids: BTreeMap<String, u32> =
            runfolder::read_json(&run_dir.join(PIDS_FILE)).unwrap_or_default();
        let struck = |pid: u32| {
            self.done
                .iter()
                .any(|f| f.pid == pid && (f.kind == FaultKind::Kill || f.until_s.is_none()))
        };
        let candidates: Vec<(String, u32)> = pids
            .into_iter()
            .filter(|(agent, pid)| {
                (agent.starts_with("hunter-") || agent == "coordinator")
                    && !struck(*pid)
                    && kill(Pid::from_raw(*pid as i32), None).is_ok()
            })
            .collect();
        if candidates.is_empty() {
            return None;
        }
        let i = rng.random_range(0..candidates.len());
        candidates.into_iter().nth(i)
    }
}

/// The wait until the next event of a Poisson process of `per_min` a minute.
fn gap(rng: &mut ChaCha8Rng, per_min: f64) -> Option<Duration> {
    if per_min <= 0.0 {
        return None;
    }
    let u: f64 = rng.random_range(f64::EPSILON..1.0);
    Some(Duration::from_secs_f64(-u.ln() * 60.0 / per_min))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn gaps_average_to_the_rate_and_none_means_never() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 4000;
        let mean: f64 = (0..n)
            .map(|_| gap(&mut rng, 30.0).expect("rate").as_secs_f64())
            .sum::<f64>()
            / f64::from(n);
        assert!((mean - 2.0).abs() < 0.1, "mean gap {mean:.3} s at 30/min");
        assert_eq!(gap(&mut rng, 0.0), None);
    }
}
