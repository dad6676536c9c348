//! `swarmhunt bench ...`: measurements that report, never assert. One JSON document with
//! `--json`, a table otherwise.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use serde::Serialize;
use swarmhunt_shared::latency::hop;
use swarmhunt_shared::runfolder::{self, TRAJECTORY_FILE};
use swarmhunt_shared::{Scenario, scenario};
use swarmhunt_world::metrics::MetricsSummary;

use crate::engine;
use crate::summary::{FaultKind, LatencyFigure};
use crate::swarm::{self, SwarmOptions};

/// A scenario with `n` hunters on a ring 8 m out, at three altitudes, around a target circling
/// slowly at 6 m: the load grows with n and nothing else changes.
pub fn ring_scenario(
    n: usize,
    duration_s: f64,
) -> Result<Scenario, swarmhunt_shared::ScenarioError> {
    let mut text = format!(
        "name = \"ring{n}\"\nseed = {n}\nduration_s = {duration_s}\n\
         [target]\nstart = [1.5, 0.0, 6.0]\n\
         behaviour = {{ kind = \"circle\", center = [0.0, 0.0, 6.0], radius_m = 1.5, speed_mps = 0.15 }}\n"
    );
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64 + 0.3;
        let z = [3.0, 6.0, 9.0][k % 3];
        text.push_str(&format!(
            "[[hunters]]\nstart = [{:.3}, {:.3}, {z}]\n",
            8.0 * a.cos(),
            8.0 * a.sin()
        ));
    }
    scenario::parse(&text, &format!("<ring{n}>"))
}

/// One row of `bench scale`.
#[derive(Debug, Clone, Serialize)]
pub struct ScaleRow {
    pub scenario: String,
    pub hunters: usize,
    pub ticks: u64,
    pub ipc_wall_s: f64,
    /// The world's tick loop alone (without process start-up and the start barrier).
    pub ipc_tick_loop_s: f64,
    pub inproc_wall_s: f64,
    /// ipc wall time / in-process wall time, measured side by side.
    pub ipc_over_inproc: f64,
    pub ticks_per_s: f64,
    pub real_time_factor: f64,
    pub tick_round_trip_p50_us: f64,
    pub tick_round_trip_p99_us: f64,
    pub captured: bool,
    pub identical_trajectory: bool,
    /// Per-hop aggregates of the multi-process run (µs): count, p50, p99, max.
    pub hops_us: BTreeMap<String, LatencyFigure>,
    /// The world's tick loop per tick (µs).
    pub tick_cost_us: f64,
}

/// Least-squares slope of log(cost) against log(n): per-tick cost grows as n^exponent.
pub fn scaling_exponent(rows: &[ScaleRow]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| {
            r.scenario.starts_with("ring") && r.tick_cost_us.is_finite() && r.tick_cost_us > 0.0
        })
        .map(|r| ((r.hunters as f64).ln(), r.tick_cost_us.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Runs each scenario in process and as a multi-process swarm, one after the other.
pub fn scale(scenarios: &[Scenario], out: &Path) -> anyhow::Result<Vec<ScaleRow>> {
    let mut rows = Vec::new();
    for cfg in scenarios {
        let inproc_dir = out.join(format!("{}-inproc", cfg.name));
        let ipc_dir = out.join(format!("{}-ipc", cfg.name));
        let t = Instant::now();
        engine::run_inproc(cfg, &inproc_dir, &mut |_, _| {})?;
        let inproc_wall = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let ipc = swarm::run_ipc(cfg, &ipc_dir, &SwarmOptions::default(), &mut |_, _| {})?;
        let ipc_wall = t.elapsed().as_secs_f64();
        let rtt = ipc.summary.hop(hop::TICK_ROUND_TRIP).copied();
        let identical = std::fs::read(inproc_dir.join(TRAJECTORY_FILE))
            .context("inproc trajectory")?
            == std::fs::read(ipc_dir.join(TRAJECTORY_FILE)).context("ipc trajectory")?;
        let ticks = cfg.ticks();
        let loop_s =
            runfolder::read_stats::<runfolder::WorldStats<MetricsSummary>>(&ipc_dir, "world")
                .map_or(f64::NAN, |w| w.wall_time_s);
        rows.push(ScaleRow {
            scenario: cfg.name.clone(),
            hunters: cfg.hunters.len(),
            ticks,
            ipc_wall_s: ipc_wall,
            ipc_tick_loop_s: loop_s,
            inproc_wall_s: inproc_wall,
            ipc_over_inproc: ipc_wall / inproc_wall.max(1e-9),
            ticks_per_s: ticks as f64 / ipc_wall.max(1e-9),
            real_time_factor: ipc.summary.real_time_factor,
            tick_round_trip_p50_us: rtt.map_or(f64::NAN, |h| h.p50),
            tick_round_trip_p99_us: rtt.map_or(f64::NAN, |h| h.p99),
            captured: ipc.summary.metrics.captured,
            identical_trajectory: identical,
            hops_us: ipc.summary.latency_us.clone(),
            tick_cost_us: loop_s * 1e6 / ticks.max(1) as f64,
        });
    }
    Ok(rows)
}

/// Per-hop p50/p99 (µs) of each row, for the hops that matter most.
pub fn scale_hops_table(rows: &[ScaleRow]) -> String {
    let hops = [
        hop::TICK_DELIVERY,
        hop::HUNTER_COMPUTE,
        hop::COMMAND_DELIVERY,
        hop::COORDINATOR_COMPUTE,
        hop::TICK_ROUND_TRIP,
        hop::TICK_OVERHEAD,
    ];
    let mut s = format!("{:<10} {:>7}", "scenario", "hunters");
    for h in hops {
        s.push_str(&format!(" {:>24}", format!("{h} p50/p99")));
    }
    s.push('\n');
    for r in rows {
        s.push_str(&format!("{:<10} {:>7}", r.scenario, r.hunters));
        for h in hops {
            let v = r.hops_us.get(h).and_then(LatencyFigure::hop);
            let (p50, p99) = v.map_or((f64::NAN, f64::NAN), |v| (v.p50, v.p99));
            s.push_str(&format!(" {:>24}", format!("{p50:.0}/{p99:.0}")));
        }
        s.push('\n');
    }
    s
}

pub fn scale_table(rows: &[ScaleRow]) -> String {
    let mut s = String::from(
        "scenario   hunters  ticks  ipc wall s  ipc loop s  inproc wall s  ipc/inproc  ticks/s  RTF     RTT p50 µs  RTT p99 µs  identical\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{:<10} {:>7} {:>6} {:>11.3} {:>11.3} {:>14.3} {:>11.2} {:>8.0} {:>7.0} {:>11.0} {:>11.0}  {}\n",
            r.scenario,
            r.hunters,
            r.ticks,
            r.ipc_wall_s,
            r.ipc_tick_loop_s,
            r.inproc_wall_s,
            r.ipc_over_inproc,
            r.ticks_per_s,
            r.real_time_factor,
            r.tick_round_trip_p50_us,
            r.tick_round_trip_p99_us,
            r.identical_trajectory
        ));
    }
    s
}

/// Percentiles of a small sample (nearest rank): enough for tens of faults.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    pub count: usize,
    pub p50: f64,
    pub max: f64,
}

pub fn spread(mut v: Vec<f64>) -> Spread {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    let p50 = if v.is_empty() {
        f64::NAN
    } else {
        v[(v.len() - 1) / 2]
    };
    Spread {
        count: v.len(),
        p50,
        max: v.last().copied().unwrap_or(f64::NAN),
    }
}

/// What `bench faults` reports.
#[derive(Debug, Clone, Serialize)]
pub struct FaultBench {
    pub scenario: String,
    pub runs: usize,
    pub kills: usize,
    pub detected: usize,
    pub recaptured: usize,
    /// Simulated seconds from the kill to the coordinator's detection (control period units:
    /// `control_dt_s`).
    pub detection_sim_s: Spread,
    pub detection_wall_ms: Spread,
    pub kill_to_recapture_s: Spread,
    pub control_dt_s: f64,
    pub collisions: u64,
}

/// `runs` runs of `base` with `kills_per_run` random hunter kills each (seeds 1..=runs).
pub fn faults(
    base: &str,
    runs: usize,
    kills_per_run: usize,
    respawn_after_s: Option<f64>,
    out: &Path,
) -> anyhow::Result<FaultBench> {
    let mut detection_sim = Vec::new();
    let mut detection_wall = Vec::new();
    let mut recapture = Vec::new();
    let (mut kills, mut detected, mut recaptured, mut collisions) = (0, 0, 0, 0);
    let mut dt = 0.1;
    for seed in 1..=runs as u64 {
        let mut cfg = scenario::load(base)?;
        cfg.seed = seed;
        dt = cfg.control_dt_s;
        crate::faults::add_kills(
            &mut cfg,
            &format!("random:{kills_per_run}"),
            respawn_after_s,
        )
        .map_err(anyhow::Error::msg)?;
        if let Some(r) = respawn_after_s {
            scenario::default_respawns(&mut cfg, r);
        }
        scenario::validate(&cfg, base)?;
        let dir = out.join(format!("{}-seed{seed}", cfg.name));
        let outcome = swarm::run_ipc(
            &cfg,
            &dir,
            &SwarmOptions {
                respawn_after_s,
                ..SwarmOptions::default()
            },
            &mut |_, _| {},
        )?;
        collisions += outcome.summary.metrics.collisions;
        for f in outcome
            .summary
            .faults
            .iter()
            .filter(|f| f.kind == FaultKind::PlannedKill)
        {
            kills += 1;
            if let Some(d) = f.detection_latency {
                detected += 1;
                detection_sim.push(d.sim_s);
                detection_wall.push(d.wall_ms);
            }
            if let Some(r) = f.kill_to_recapture_s {
                recaptured += 1;
                recapture.push(r);
            }
        }
    }
    Ok(FaultBench {
        scenario: base.to_string(),
        runs,
        kills,
        detected,
        recaptured,
        detection_sim_s: spread(detection_sim),
        detection_wall_ms: spread(detection_wall),
        kill_to_recapture_s: spread(recapture),
        control_dt_s: dt,
        collisions,
    })
}

/// A transport `bench transports` flies the scenario over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wire {
    Inproc,
    /// iceoryx2, every wait asleep on its event.
    Ipc,
    /// iceoryx2 with the low-latency wait: a spin of this many µs before each sleep.
    IpcSpin(u64),
    Zenoh,
}

impl Wire {
    pub fn name(self) -> &'static str {
        match self {
            Wire::Inproc => "inproc",
            Wire::Ipc => "ipc",
            Wire::IpcSpin(_) => "ipc-spin",
            Wire::Zenoh => "zenoh",
        }
    }
}

/// One row of `bench transports`: the medians of its runs.
#[derive(Debug, Clone, Serialize)]
pub struct TransportRow {
    pub transport: &'static str,
    /// The low-latency wait's spin (µs; 0: off).
    pub spin_us: u64,
    pub runs: usize,
    /// The whole run, start-up and shut-down included (s).
    pub wall_s: f64,
    /// The world's tick loop alone (s; none in process).
    pub tick_loop_s: Option<f64>,
    pub real_time_factor: f64,
    pub tick_round_trip_p50_us: Option<f64>,
    pub tick_round_trip_p99_us: Option<f64>,
    /// Every hop of the median run (µs): count, p50, p99, max.
    pub hops_us: BTreeMap<String, LatencyFigure>,
    /// Every run's trajectory.csv is the in-process one, byte for byte.
    pub identical_to_inproc: bool,
    pub captured: bool,
    /// This row's figure over iceoryx2's (event): how much more (or less) it costs.
    pub wall_over_ipc: f64,
    pub tick_loop_over_ipc: Option<f64>,
    pub round_trip_p50_over_ipc: Option<f64>,
    pub round_trip_p99_over_ipc: Option<f64>,
}

/// What one run of one transport measured.
#[derive(Debug, Clone)]
struct TransportRun {
    wall_s: f64,
    tick_loop_s: Option<f64>,
    rtf: f64,
    rtt: Option<(f64, f64)>,
    hops: BTreeMap<String, LatencyFigure>,
    identical: bool,
    captured: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    v.get(v.len().saturating_sub(1) / 2)
        .copied()
        .unwrap_or(f64::NAN)
}

fn fly_over(cfg: &Scenario, wire: Wire, dir: &Path) -> anyhow::Result<crate::run_dir::RunOutcome> {
    let opts = |spin_us, over_zenoh| SwarmOptions {
        spin_us,
        over_zenoh,
        ..SwarmOptions::default()
    };
    match wire {
        Wire::Inproc => engine::run_inproc(cfg, dir, &mut |_, _| {}),
        Wire::Ipc => swarm::run_ipc(cfg, dir, &opts(0, false), &mut |_, _| {}),
        Wire::IpcSpin(us) => swarm::run_ipc(cfg, dir, &opts(us, false), &mut |_, _| {}),
        Wire::Zenoh => swarm::run_ipc(cfg, dir, &opts(0, true), &mut |_, _| {}),
    }
}

/// Flies `cfg` over every wire of `wires`, `runs` rounds of one run each, one after the
/// other (a round has every wire, so a machine that slows down slows all of them); the
/// first wire must be in process, the reference the others' trajectories are held to.
pub fn transports(
    cfg: &Scenario,
    wires: &[Wire],
    runs: usize,
    out: &Path,
) -> anyhow::Result<Vec<TransportRow>> {
    anyhow::ensure!(
        wires.first() == Some(&Wire::Inproc),
        "the in-process run comes first: it is the reference"
    );
    let mut done: Vec<Vec<TransportRun>> = vec![Vec::new(); wires.len()];
    for round in 0..runs.max(1) {
        let mut reference = None;
        for (w, &wire) in wires.iter().enumerate() {
            let dir = out.join(format!("{}-{}-{round}", cfg.name, wire.name()));
            let t = Instant::now();
            let outcome = fly_over(cfg, wire, &dir)?;
            let wall_s = t.elapsed().as_secs_f64();
            let trajectory = std::fs::read(dir.join(TRAJECTORY_FILE))
                .with_context(|| format!("{} trajectory", wire.name()))?;
            let identical = match &reference {
                None => {
                    reference = Some(trajectory);
                    true
                }
                Some(r) => *r == trajectory,
            };
            let s = &outcome.summary;
            let tick_loop_s = (wire != Wire::Inproc)
                .then(|| {
                    runfolder::read_stats::<runfolder::WorldStats<MetricsSummary>>(&dir, "world")
                        .map(|w| w.wall_time_s)
                })
                .flatten();
            done[w].push(TransportRun {
                wall_s,
                tick_loop_s,
                rtf: s.real_time_factor,
                rtt: s.hop(hop::TICK_ROUND_TRIP).map(|h| (h.p50, h.p99)),
                hops: s.latency_us.clone(),
                identical,
                captured: s.metrics.captured,
            });
        }
    }
    let mut rows: Vec<TransportRow> = wires
        .iter()
        .zip(&done)
        .map(|(&wire, runs)| transport_row(wire, runs))
        .collect();
    let ipc = rows.iter().find(|r| r.transport == "ipc").cloned();
    if let Some(ipc) = ipc {
        let over = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a / b.max(1e-12));
        for r in &mut rows {
            r.wall_over_ipc = r.wall_s / ipc.wall_s.max(1e-12);
            r.tick_loop_over_ipc = over(r.tick_loop_s, ipc.tick_loop_s);
            r.round_trip_p50_over_ipc = over(r.tick_round_trip_p50_us, ipc.tick_round_trip_p50_us);
            r.round_trip_p99_over_ipc = over(r.tick_round_trip_p99_us, ipc.tick_round_trip_p99_us);
        }
    }
    Ok(rows)
}

/// The medians of one wire's runs; the hops of the run whose wall time is the median.
fn transport_row(wire: Wire, runs: &[TransportRun]) -> TransportRow {
    let wall_s = median(runs.iter().map(|r| r.wall_s).collect());
    let some = |v: Vec<f64>| Some(median(v)).filter(|m| m.is_finite());
    let middle = runs.iter().min_by(|a, b| {
        (a.wall_s - wall_s)
            .abs()
            .total_cmp(&(b.wall_s - wall_s).abs())
    });
    TransportRow {
        transport: wire.name(),
        spin_us: match wire {
            Wire::IpcSpin(us) => us,
            _ => 0,
        },
        runs: runs.len(),
        wall_s,
        tick_loop_s: some(runs.iter().filter_map(|r| r.tick_loop_s).collect()),
        real_time_factor: median(runs.iter().map(|r| r.rtf).collect()),
        tick_round_trip_p50_us: some(runs.iter().filter_map(|r| r.rtt.map(|x| x.0)).collect()),
        tick_round_trip_p99_us: some(runs.iter().filter_map(|r| r.rtt.map(|x| x.1)).collect()),
        hops_us: middle.map(|r| r.hops.clone()).unwrap_or_default(),
        identical_to_inproc: runs.iter().all(|r| r.identical),
        captured: runs.iter().all(|r| r.captured),
        wall_over_ipc: f64::NAN,
        tick_loop_over_ipc: None,
        round_trip_p50_over_ipc: None,
        round_trip_p99_over_ipc: None,
    }
}

/// The table of `bench transports`: one row per transport, the ratios to iceoryx2 beside.
pub fn transports_table(rows: &[TransportRow]) -> String {
    let opt = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |v| format!("{v:.p$}"));
    let mut s = String::from(
        "transport  wall s  loop s  RTF    RTT p50 µs  RTT p99 µs  wall ×ipc  loop ×ipc  p50 ×ipc  p99 ×ipc  identical\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{:<9} {:>7.3} {:>7} {:>5.0} {:>11} {:>11} {:>10.2} {:>10} {:>9} {:>9}  {}\n",
            r.transport,
            r.wall_s,
            opt(r.tick_loop_s, 3),
            r.real_time_factor,
            opt(r.tick_round_trip_p50_us, 0),
            opt(r.tick_round_trip_p99_us, 0),
            r.wall_over_ipc,
            opt(r.tick_loop_over_ipc, 2),
            opt(r.round_trip_p50_over_ipc, 2),
            opt(r.round_trip_p99_over_ipc, 2),
            r.identical_to_inproc
        ));
    }
    s
}

/// Per-hop p50/p99 (µs) of each transport's median run.
pub fn transports_hops_table(rows: &[TransportRow]) -> String {
    let mut hops: Vec<&String> = rows.iter().flat_map(|r| r.hops_us.keys()).collect();
    hops.sort();
    hops.dedup();
    let mut s = format!("{:<26}", "hop p50/p99 µs");
    for r in rows {
        s.push_str(&format!(" {:>14}", r.transport));
    }
    s.push('\n');
    for h in hops {
        s.push_str(&format!("{h:<26}"));
        for r in rows {
            let v = r.hops_us.get(h).and_then(LatencyFigure::hop);
            let cell = v.map_or("-".to_string(), |v| format!("{:.0}/{:.0}", v.p50, v.p99));
            s.push_str(&format!(" {cell:>14}"));
        }
        s.push('\n');
    }
    s
}
