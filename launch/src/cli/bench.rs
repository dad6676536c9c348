use std::path::PathBuf;

use clap::{Args, Subcommand};

use swarmhunt_shared::latency::hop;

use super::CliError;
use crate::bench;
use crate::run_dir::default_run_dir;

/// What `swarmhunt bench --help` ends with.
const EXAMPLES: &str = "\
Examples:
  # the paper's Table 1 and Fig. 9: PSO* against the standard PSO
  swarmhunt bench pso
  # the raw transport, then the swarm's tick overhead, as one JSON document
  swarmhunt bench ipc --samples 5000 --json";

/// What `swarmhunt bench pso --help` ends with.
const PSO_EXAMPLES: &str = "\
Examples:
  # the tables with 10 seeds per case instead of 30
  swarmhunt bench pso --seeds 10
  # the standard PSO stepped 1 m at a time, as one JSON document
  swarmhunt bench pso --step 1 --json";

/// What `swarmhunt bench ipc --help` ends with.
const IPC_EXAMPLES: &str = "\
Examples:
  # 5000 exchanges per wire and size
  swarmhunt bench ipc --samples 5000
  # two payload sizes only, as one JSON document
  swarmhunt bench ipc --sizes 64,65536 --json";

/// What `swarmhunt bench faults --help` ends with.
const FAULTS_EXAMPLES: &str = "\
Examples:
  # three runs of scenario2, one random kill each, restarted 5 s later
  swarmhunt bench faults --runs 3 --kills 1
  # kills that are never restarted, as one JSON document
  swarmhunt bench faults --respawn-after 0 --json";

/// What `swarmhunt bench realtime --help` ends with.
const REALTIME_EXAMPLES: &str = "\
Examples:
  # team-8 and team-20 in real time, 30 s each: how late their ticks start
  swarmhunt bench realtime
  # one scenario for 10 s, as one JSON document
  swarmhunt bench realtime --scenarios team-8 --duration 10 --json";

/// What `swarmhunt bench scale --help` ends with.
const SCALE_EXAMPLES: &str = "\
Examples:
  # rings of 4 and 8 hunters for 10 simulated seconds, and scenario2
  swarmhunt bench scale --hunters 4,8 --duration 10
  # the default sizes, as one JSON document
  swarmhunt bench scale --json";

/// What `swarmhunt bench transports --help` ends with.
const TRANSPORTS_EXAMPLES: &str = "\
Examples:
  # scenario2 over every transport, three rounds, the medians
  swarmhunt bench transports
  # a ring of 12 hunters for 10 simulated seconds, one round, as one JSON document
  swarmhunt bench transports --hunters 12 --duration 10 --runs 1 --json";

#[derive(Debug, Args)]
#[command(after_help = EXAMPLES)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub which: BenchKind,
}

#[derive(Debug, Subcommand)]
pub enum BenchKind {
    /// The raw transport between two processes (busy-poll, event-woken, Unix socket), then the
    /// swarm's own tick overhead beside it.
    Ipc(IpcArgs),
    /// Multi-process against in-process for growing hunter counts, side by side.
    Scale(ScaleArgs),
    /// Random hunter kills across runs: detection latency and time to re-capture.
    Faults(FaultsArgs),
    /// The paper's Table 1 and Fig. 9: PSO* (one optimisation per path) against the standard
    /// PSO stepped to the goal, with a sweep of the step.
    Pso(PsoArgs),
    /// One scenario over every transport, one after the other: in process, iceoryx2 (event),
    /// iceoryx2 (low-latency wait), Zenoh; wall time, round trips, every hop, real-time
    /// factor, identical trajectories, and each beside iceoryx2.
    Transports(TransportsArgs),
    /// Real time on this machine: each scenario flown by the multi-process swarm in real time,
    /// one after the other, and how late its ticks started (tick_jitter), with the load average.
    Realtime(RealtimeArgs),
}

#[derive(Debug, Args)]
#[command(after_help = REALTIME_EXAMPLES)]
pub struct RealtimeArgs {
    /// The scenarios (built-in names or files), flown one after the other.
    #[arg(long, value_delimiter = ',', default_values_t = ["team-8".to_string(), "team-20".to_string()])]
    pub scenarios: Vec<String>,
    /// How long each flies (s, simulated and so wall time).
    #[arg(long, default_value_t = 30.0)]
    pub duration: f64,
    /// Print one JSON document instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Where the runs go (default: runs/bench-realtime-<UTC time>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(after_help = PSO_EXAMPLES)]
pub struct PsoArgs {
    /// Seeds per case (0..seeds), interleaved across the planners.
    #[arg(long, default_value_t = 30)]
    pub seeds: usize,
    /// The standard PSO's maximum step V_rmax (m); default v_max·dt = 5 m/s × 0.1 s.
    #[arg(long, default_value_t = crate::bench_pso::default_step_m())]
    pub step: f64,
    /// The steps of the sweep (m).
    #[arg(long, value_delimiter = ',', default_values_t = crate::bench_pso::SWEEP_M)]
    pub sweep: Vec<f64>,
    /// Print one JSON document instead of the tables.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
#[command(after_help = IPC_EXAMPLES)]
pub struct IpcArgs {
    /// Payload sizes (bytes).
    #[arg(long, value_delimiter = ',', default_values_t = [64, 1024, 16384, 65536])]
    pub sizes: Vec<usize>,
    /// Exchanges per wire and size (after a warm-up of 500).
    #[arg(long, default_value_t = 10_000)]
    pub samples: usize,
    /// The swarm is flown twice: sleeping on events, then with the low-latency wait.
    #[command(flatten)]
    pub spin: SpinArg,
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(after_help = FAULTS_EXAMPLES)]
pub struct FaultsArgs {
    /// The scenario the kills are made in.
    #[arg(long, default_value = "scenario2")]
    pub scenario: String,
    /// Runs (seeds 1..=runs).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Random hunter kills per run.
    #[arg(long, default_value_t = 2)]
    pub kills: usize,
    /// Restart killed hunters after this many simulated seconds (default 5; 0 = never).
    #[arg(long, default_value_t = 5.0)]
    pub respawn_after: f64,
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(after_help = SCALE_EXAMPLES)]
pub struct ScaleArgs {
    /// Hunter counts of the ring scenarios.
    #[arg(long, value_delimiter = ',', default_values_t = [4, 8, 12, 20])]
    pub hunters: Vec<usize>,
    /// Simulated seconds per run.
    #[arg(long, default_value_t = 30.0)]
    pub duration: f64,
    /// Also run these scenarios (built-in names or files).
    #[arg(long, value_delimiter = ',', default_values_t = ["scenario2".to_string()])]
    pub scenarios: Vec<String>,
    /// Print one JSON document instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Where the runs go (default: runs/bench-scale-<UTC time>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The low-latency wait a bench flies its spinning run with.
#[derive(Debug, Args)]
pub struct SpinArg {
    /// The spinning run's low-latency wait: µs of spin before each sleep (`swarmhunt run
    /// --spin-us`).
    #[arg(long, value_name = "US", default_value_t = 50,
          value_parser = clap::value_parser!(u64).range(1..=swarmhunt_shared::ipc::MAX_SPIN_US))]
    pub spin_us: u64,
}

#[derive(Debug, Args)]
#[command(after_help = TRANSPORTS_EXAMPLES)]
pub struct TransportsArgs {
    /// A built-in scenario name or a TOML file (lockstep).
    #[arg(default_value = "scenario2", conflicts_with = "hunters")]
    pub scenario: String,
    /// Fly the ring scenario of this many hunters instead (as `bench scale` does).
    #[arg(long)]
    pub hunters: Option<usize>,
    /// Simulated seconds of the ring scenario, or of the scenario if given.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Rounds over every transport: each figure is the median of its rounds.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=50))]
    pub runs: u64,
    /// The iceoryx2 (low-latency) row's wait.
    #[command(flatten)]
    pub spin: SpinArg,
    /// Print one JSON document instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Where the runs go (default: runs/bench-transports-<UTC time>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn transports(a: TransportsArgs) -> Result<(), CliError> {
    if let Some(d) = a.duration
        && !(d.is_finite() && d > 0.0 && d <= 3600.0)
    {
        return Err(CliError::BadInput(format!(
            "--duration: seconds, more than 0 and at most 3600, got {d}"
        )));
    }
    let mut cfg = match a.hunters {
        Some(n) if n == 0 || n > swarmhunt_shared::MAX_HUNTERS => {
            return Err(CliError::BadInput(format!(
                "--hunters: {n} is not within 1..={}",
                swarmhunt_shared::MAX_HUNTERS
            )));
        }
        Some(n) => bench::ring_scenario(n, a.duration.unwrap_or(30.0))?,
        None => swarmhunt_shared::scenario::load(&a.scenario)?,
    };
    if let Some(d) = a.duration {
        cfg.duration_s = d;
    }
    if cfg.mode != swarmhunt_shared::scenario::Mode::Lockstep {
        return Err(CliError::BadInput(format!(
            "{}: bench transports flies lockstep, the mode whose trajectories can be compared",
            a.scenario
        )));
    }
    let wires = [
        bench::Wire::Inproc,
        bench::Wire::Ipc,
        bench::Wire::IpcSpin(a.spin.spin_us),
        bench::Wire::Zenoh,
    ];
    let out = a.out.unwrap_or_else(|| default_run_dir("bench-transports"));
    let rows = bench::transports(&cfg, &wires, a.runs as usize, &out)?;
    if a.json {
        let doc = serde_json::json!({
            "bench": "transports", "scenario": cfg.name, "hunters": cfg.hunters.len(),
            "ticks": cfg.ticks(), "mode": "lockstep", "runs": a.runs, "rows": rows, "out": out,
        });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!(
            "{} ({} hunters, {} ticks), lockstep, medians of {} rounds",
            cfg.name,
            cfg.hunters.len(),
            cfg.ticks(),
            a.runs
        );
        say!("{}", bench::transports_table(&rows));
        say!("{}", bench::transports_hops_table(&rows));
        say!("runs in {}", out.display());
    }
    Ok(())
}

pub fn bench(args: BenchArgs) -> Result<(), CliError> {
    match args.which {
        BenchKind::Transports(a) => transports(a),
        BenchKind::Scale(a) => scale(a),
        BenchKind::Faults(a) => faults(a),
        BenchKind::Ipc(a) => ipc(a),
        BenchKind::Pso(a) => pso(a),
        BenchKind::Realtime(a) => realtime(a),
    }
}

fn realtime(a: RealtimeArgs) -> Result<(), CliError> {
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 3600.0) {
        return Err(CliError::BadInput(format!(
            "--duration: seconds, more than 0 and at most 3600, got {}",
            a.duration
        )));
    }
    let mut scenarios = Vec::new();
    for name in &a.scenarios {
        let mut cfg = swarmhunt_shared::scenario::load(name)?;
        cfg.mode = swarmhunt_shared::scenario::Mode::Realtime;
        cfg.duration_s = a.duration;
        scenarios.push(cfg);
    }
    let out = a.out.unwrap_or_else(|| default_run_dir("bench-realtime"));
    let mut rows = Vec::new();
    for (i, cfg) in scenarios.iter().enumerate() {
        let dir = out.join(format!("{i}-{}", crate::run_dir::folder_name(&cfg.name)));
        let load_before = load_average();
        let opts = crate::swarm::SwarmOptions::default();
        crate::swarm::run_ipc(cfg, &dir, &opts, &mut |_, _| {})?;
        let load_after = load_average();
        let latency = std::fs::read_to_string(dir.join("latency.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .unwrap_or_default();
        let jitter = latency["hops"][hop::TICK_JITTER]["aggregate"].clone();
        rows.push(serde_json::json!({
            "scenario": cfg.name, "hunters": cfg.hunters.len(), "duration_s": cfg.duration_s,
            "control_dt_s": cfg.control_dt_s, "tick_jitter_us": jitter,
            "load_before": load_before, "load_after": load_after,
        }));
    }
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    if a.json {
        let doc = serde_json::json!({
            "bench": "realtime", "cores": cores, "rows": rows, "out": out,
        });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!("real time on {cores} cores: tick_jitter (a tick's start, actual minus scheduled)");
        say!(
            "scenario      hunters    period    p50 ms    p90 ms    p99 ms    max ms   ticks   load average before → after"
        );
        for r in &rows {
            let j = &r["tick_jitter_us"];
            let ms = |k: &str| j[k].as_f64().map_or(f64::NAN, |us| us / 1000.0);
            let load = |k: &str| {
                r[k].as_array().map_or(String::from("?"), |l| {
                    l.iter()
                        .map(|v| format!("{:.2}", v.as_f64().unwrap_or(f64::NAN)))
                        .collect::<Vec<_>>()
                        .join(" ")
                })
            };
            say!(
                "{:<12} {:>8} {:>6.0} ms {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>7}   {} → {}",
                r["scenario"].as_str().unwrap_or("?"),
                r["hunters"].as_u64().unwrap_or(0),
                r["control_dt_s"].as_f64().unwrap_or(f64::NAN) * 1000.0,
                ms("p50"),
                ms("p90"),
                ms("p99"),
                ms("max"),
                j["count"].as_u64().unwrap_or(0),
                load("load_before"),
                load("load_after")
            );
        }
        say!("runs in {}", out.display());
    }
    Ok(())
}

/// The machine's load average over 1, 5 and 15 minutes (empty where /proc/loadavg is not).
fn load_average() -> Vec<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .map(|t| {
            t.split_whitespace()
                .take(3)
                .filter_map(|v| v.parse().ok())
                .collect()
        })
        .unwrap_or_default()
}

fn pso(a: PsoArgs) -> Result<(), CliError> {
    if a.seeds == 0 || a.seeds > 10_000 {
        return Err(CliError::BadInput(
            "--seeds: must be within 1..=10000".into(),
        ));
    }
    let ok = |s: f64| s.is_finite() && (0.01..=10.0).contains(&s);
    if !ok(a.step) || !a.sweep.iter().all(|s| ok(*s)) {
        return Err(CliError::BadInput(
            "--step and --sweep: steps must be within 0.01..=10 m".into(),
        ));
    }
    let cfg = swarmhunt_shared::scenario::PlannerCfg::default();
    let b = crate::bench_pso::run(&cfg, a.step, &a.sweep, a.seeds);
    if a.json {
        let doc = serde_json::json!({ "bench": "pso", "result": b });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!("{}", crate::bench_pso::table(&b));
        say!("{}", crate::bench_pso::sweep_table(&b));
    }
    Ok(())
}

fn ipc(a: IpcArgs) -> Result<(), CliError> {
    if a.samples == 0 || a.sizes.iter().any(|s| *s == 0 || *s > 1 << 20) {
        return Err(CliError::BadInput(
            "--samples must be > 0 and --sizes within 1..=1048576".into(),
        ));
    }
    let rows = crate::bench_ipc::raw(&a.sizes, a.samples)?;
    // The swarm's own tick, measured right after on the same machine.
    let out = a.out.unwrap_or_else(|| default_run_dir("bench-ipc"));
    let mut cfg = swarmhunt_shared::scenario::load("scenario2")?;
    cfg.duration_s = 30.0;
    let fly = |dir: &str, spin_us: u64| {
        let opts = crate::swarm::SwarmOptions {
            spin_us,
            ..crate::swarm::SwarmOptions::default()
        };
        let t0 = std::time::Instant::now();
        let cpu0 = children_cpu_s();
        let run = crate::swarm::run_ipc(&cfg, &out.join(dir), &opts, &mut |_, _| {});
        run.map(|r| (r, t0.elapsed().as_secs_f64(), children_cpu_s() - cpu0))
    };
    let (run, event_wall_s, event_cpu_s) = fly("scenario2", 0)?;
    let (spun, spun_wall_s, spun_cpu_s) = fly("scenario2-spin", a.spin.spin_us)?;
    let p50 = |name: &str| run.summary.hop(name).map_or(f64::NAN, |h| h.p50);
    let p99 = |name: &str| run.summary.hop(name).map_or(f64::NAN, |h| h.p99);
    let spun_p = |name: &str| {
        spun.summary
            .hop(name)
            .map_or((f64::NAN, f64::NAN), |h| (h.p50, h.p99))
    };
    let (spin_rtt_p50, spin_rtt_p99) = spun_p(hop::TICK_ROUND_TRIP);
    let same = std::fs::read(out.join("scenario2/trajectory.csv")).ok()
        == std::fs::read(out.join("scenario2-spin/trajectory.csv")).ok();
    let low_latency = serde_json::json!({
        "spin_us": a.spin.spin_us,
        "tick_round_trip_p50_us": spin_rtt_p50,
        "tick_round_trip_p99_us": spin_rtt_p99,
        "tick_overhead_p50_us": spun_p(hop::TICK_OVERHEAD).0,
        "round_trip_p50_over_event": spin_rtt_p50 / p50(hop::TICK_ROUND_TRIP),
        "cpu_s": spun_cpu_s, "wall_s": spun_wall_s,
        "event_cpu_s": event_cpu_s, "event_wall_s": event_wall_s,
        "trajectory_identical": same,
    });
    let event_rtt = rows
        .iter()
        .find(|r| r.wire == crate::bench_ipc::Wire::Event)
        .map_or(f64::NAN, |r| r.round_trip_us.p50);
    let overhead = p50(hop::TICK_OVERHEAD);
    let swarm = serde_json::json!({
        "scenario": "scenario2", "hunters": 4, "duration_s": 30.0,
        "tick_round_trip_p50_us": p50(hop::TICK_ROUND_TRIP),
        "tick_round_trip_p99_us": p99(hop::TICK_ROUND_TRIP),
        "tick_overhead_p50_us": overhead,
        "tick_overhead_p99_us": p99(hop::TICK_OVERHEAD),
        "event_round_trip_p50_us": event_rtt,
        "overhead_over_event_round_trip": overhead / event_rtt,
        "low_latency_wait": low_latency,
    });
    if a.json {
        let doc = serde_json::json!({ "bench": "ipc", "raw": rows, "swarm": swarm, "out": out });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!("{}", crate::bench_ipc::table(&rows));
        say!(
            "swarm (scenario2, 4 hunters, lockstep): tick round trip p50 {:.1} µs, overhead (minus the slowest hunter's compute) p50 {:.1} µs = {:.2} × the event-woken raw round trip ({:.1} µs)",
            p50(hop::TICK_ROUND_TRIP),
            overhead,
            overhead / event_rtt,
            event_rtt
        );
        say!(
            "low-latency wait (spin {} µs, then sleep): tick round trip p50 {:.1} µs, p99 {:.1} µs ({:.2} × sleeping on events); the agents' CPU {:.2} s in {:.2} s against {:.2} s in {:.2} s; trajectory {}",
            a.spin.spin_us,
            spin_rtt_p50,
            spin_rtt_p99,
            spin_rtt_p50 / p50(hop::TICK_ROUND_TRIP),
            spun_cpu_s,
            spun_wall_s,
            event_cpu_s,
            event_wall_s,
            if same { "identical" } else { "DIFFERENT" }
        );
    }
    Ok(())
}

/// CPU time (user + system, s) of this process's children that have ended and been waited for:
/// the agents of the runs so far.
fn children_cpu_s() -> f64 {
    use nix::sys::resource::{UsageWho, getrusage};
    getrusage(UsageWho::RUSAGE_CHILDREN).map_or(f64::NAN, |u| {
        let s = |t: nix::sys::time::TimeVal| t.tv_sec() as f64 + t.tv_usec() as f64 * 1e-6;
        s(u.user_time()) + s(u.system_time())
    })
}

fn faults(a: FaultsArgs) -> Result<(), CliError> {
    if a.runs == 0 || a.kills == 0 {
        return Err(CliError::BadInput(
            "--runs and --kills: must be at least 1".into(),
        ));
    }
    if !(a.respawn_after.is_finite() && a.respawn_after >= 0.0) {
        return Err(CliError::BadInput(format!(
            "--respawn-after: must be >= 0, got {}",
            a.respawn_after
        )));
    }
    swarmhunt_shared::scenario::load(&a.scenario)?;
    let respawn = (a.respawn_after > 0.0).then_some(a.respawn_after);
    let out = a.out.unwrap_or_else(|| default_run_dir("bench-faults"));
    let r = bench::faults(&a.scenario, a.runs, a.kills, respawn, &out)?;
    if a.json {
        let doc = serde_json::json!({ "bench": "faults", "result": r, "out": out });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!(
            "{} kills in {} runs of {} (control period {} s)",
            r.kills,
            r.runs,
            r.scenario,
            r.control_dt_s
        );
        say!(
            "detection          {}/{}  p50 {:.3} s  max {:.3} s simulated  (wall p50 {:.1} ms, max {:.1} ms)",
            r.detected,
            r.kills,
            r.detection_sim_s.p50,
            r.detection_sim_s.max,
            r.detection_wall_ms.p50,
            r.detection_wall_ms.max
        );
        say!(
            "kill to re-capture {}/{}  p50 {:.1} s  max {:.1} s simulated",
            r.recaptured,
            r.kills,
            r.kill_to_recapture_s.p50,
            r.kill_to_recapture_s.max
        );
        say!("collisions         {}", r.collisions);
        say!("runs in {}", out.display());
    }
    Ok(())
}

fn scale(a: ScaleArgs) -> Result<(), CliError> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(CliError::BadInput(format!(
            "--duration: must be a positive number of seconds, got {}",
            a.duration
        )));
    }
    let mut scenarios = Vec::new();
    for &n in &a.hunters {
        if n == 0 || n > swarmhunt_shared::MAX_HUNTERS {
            return Err(CliError::BadInput(format!(
                "--hunters: {n} is not within 1..={}",
                swarmhunt_shared::MAX_HUNTERS
            )));
        }
        scenarios.push(bench::ring_scenario(n, a.duration)?);
    }
    for name in &a.scenarios {
        scenarios.push(swarmhunt_shared::scenario::load(name)?);
    }
    let out = a.out.unwrap_or_else(|| default_run_dir("bench-scale"));
    let rows = bench::scale(&scenarios, &out)?;
    if a.json {
        let doc =
            serde_json::json!({ "bench": "scale", "mode": "lockstep", "rows": rows, "out": out });
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    } else {
        say!("{}", bench::scale_table(&rows));
        say!("{}", bench::scale_hops_table(&rows));
        match bench::scaling_exponent(&rows) {
            Some(e) => say!("per-tick cost of the ring scenarios grows as N^{e:.2}"),
            None => say!("(too few ring scenarios to fit a scaling exponent)"),
        }
        say!("runs in {}", out.display());
    }
    Ok(())
}
