//! The one clock the processes share: CLOCK_MONOTONIC, system-wide on Linux, so a send stamp
//! taken in one process and a receive stamp taken in another give the one-way latency.
//! Only adapters read it; algorithm code never does.

/// Nanoseconds on CLOCK_MONOTONIC.
pub fn monotonic_ns() -> u64 {
    match nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC) {
        Ok(ts) => (ts.tv_sec() as u64)
            .saturating_mul(1_000_000_000)
            .saturating_add(ts.tv_nsec() as u64),
        Err(_) => 0,
    }
}

/// The run's clock: wall time since the run's origin on CLOCK_MONOTONIC. The launcher takes
/// the origin when it starts a run and hands it to every agent (`--origin-ns`), so every line
/// of events.jsonl, whoever writes it, counts its `wall_s` from the same instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunClock {
    origin_ns: u64,
}

impl RunClock {
    /// A run that starts now.
    pub fn start() -> Self {
        Self::from_origin(monotonic_ns())
    }

    /// The run that started at `origin_ns` on CLOCK_MONOTONIC.
    pub fn from_origin(origin_ns: u64) -> Self {
        Self { origin_ns }
    }

    /// The run started at `origin_ns` if it is given, else now (an agent started by hand).
    pub fn from_arg(origin_ns: Option<u64>) -> Self {
        origin_ns.map_or_else(Self::start, Self::from_origin)
    }

    /// The origin on CLOCK_MONOTONIC (ns), as handed to the agents.
    pub fn origin_ns(self) -> u64 {
        self.origin_ns
    }

    /// Wall time since the origin (s).
    pub fn wall_s(self) -> f64 {
        monotonic_ns().saturating_sub(self.origin_ns) as f64 / 1e9
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_time_counts_from_the_origin() {
        let origin = monotonic_ns().saturating_sub(2_000_000_000);
        let w = RunClock::from_origin(origin).wall_s();
        assert!((2.0..3.0).contains(&w), "{w}");
        assert_eq!(RunClock::from_arg(Some(origin)).origin_ns(), origin);
        assert!(RunClock::start().wall_s() < 1.0);
    }
}
