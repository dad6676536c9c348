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
