//! `swarmhunt soak`: a swarm flown for minutes or hours in real time while random hunters and
//! the coordinator are killed (SIGKILL) and paused (SIGSTOP, SIGCONT), the scenario started
//! again each time it ends. Each round is a real `swarmhunt run` in its own process and
//! folder, faulted from outside as a user would; the soak then reads what the round left:
//! whether every fault was noticed, whether records were lost, whether the world stalled, and
//! whether any process (or /dev/shm) grew.

mod audit;
mod chaos;
mod probe;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use swarmhunt_shared::ipc::RunIpc;
use swarmhunt_shared::runfolder::{PIDS_FILE, RunEvent, TRAJECTORY_FILE, read_events};

pub use audit::{Outcome, RoundAudit};
pub use chaos::{FaultKind, Rates};
pub use probe::{Growth, Sample};

use chaos::Chaos;

/// Resources are sampled this often (wall time), from this long after a round ticks: until
/// then its processes are still opening their connections (the world gains ~30 files in its
/// first seconds, then stays flat through any number of kills and respawns).
const SAMPLE_EVERY: Duration = Duration::from_secs(1);
const WARM_UP: Duration = Duration::from_secs(5);
/// A process counts as long-lived when watched this long (s).
const LONG_LIVED_S: f64 = 10.0;
/// Open files a long-lived process may gain over a round before it counts as a leak. They rise
/// and fall by about 8 per peer as peers die and come back (the world's stayed within 53–104
/// through 10 minutes of 30 kills a minute); a leak grows past that and keeps growing.
pub const FD_GROWTH_LIMIT: i64 = 24;
/// Resident memory a long-lived process may gain over a round (kB): its histograms and
/// buffers fill in the first minutes; steady growth beyond this is a leak.
pub const RSS_GROWTH_LIMIT_KB: i64 = 64 * 1024;
/// How long a round may take to write pids.json and its first tick.
const START_LIMIT: Duration = Duration::from_secs(60);

/// What to soak, and how hard.
#[derive(Debug, Clone)]
pub struct SoakPlan {
    pub scenario: String,
    pub total: Duration,
    /// Each round's simulated length; `None`: the scenario's.
    pub round_s: Option<f64>,
    pub rates: Rates,
    pub respawn_after_s: f64,
    pub seed: u64,
    /// `--set` of every round's `swarmhunt run`.
    pub set: Vec<swarmhunt_shared::scenario::Override>,
    pub out: PathBuf,
}

/// One round: its folder, what it did and how its processes grew.
#[derive(Debug, Clone, Serialize)]
pub struct Round {
    pub dir: PathBuf,
    pub exit_code: Option<i32>,
    #[serde(flatten)]
    pub audit: RoundAudit,
    pub growth: Vec<Growth>,
    pub shm_files_max: usize,
    /// Files of the round left in /dev/shm (and its runtime folder) after it ended.
    pub shm_left: usize,
    pub first_sample: Option<Sample>,
    pub last_sample: Option<Sample>,
}

/// The whole soak.
#[derive(Debug, Clone, Serialize)]
pub struct SoakReport {
    pub wall_s: f64,
    pub rounds: Vec<Round>,
    pub ticks: u64,
    pub stalls: u64,
    pub lost_records: u64,
    pub kills: usize,
    pub pauses: usize,
    pub undetected: Vec<Outcome>,
    pub detection_ms_p50: Option<f64>,
    pub detection_ms_max: Option<f64>,
    pub recaptures: usize,
    /// Everything that should not have happened, one line each; empty: the soak passed.
    pub problems: Vec<String>,
}

/// Runs rounds of `plan.scenario` until `plan.total` is spent (or `stop` is set), the last one
/// cut short with SIGTERM; `exe` is the swarmhunt binary. `progress` hears of each round as it
/// ends.
pub fn soak(
    plan: &SoakPlan,
    exe: &Path,
    hunters: usize,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(&Round),
) -> anyhow::Result<SoakReport> {
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("cannot create {}", plan.out.display()))?;
    let start = Instant::now();
    let end = start + plan.total;
    let mut rng = ChaCha8Rng::seed_from_u64(plan.seed);
    let mut rounds = Vec::new();
    while Instant::now() < end && !stop.load(Ordering::Relaxed) {
        let dir = plan.out.join(format!("round-{:03}", rounds.len()));
        let round = run_round(plan, exe, hunters, &dir, (end, stop), &mut rng)?;
        progress(&round);
        rounds.push(round);
    }
    Ok(report(rounds, start.elapsed().as_secs_f64()))
}

fn run_round(
    plan: &SoakPlan,
    exe: &Path,
    hunters: usize,
    dir: &Path,
    (end, stop): (Instant, &AtomicBool),
    rng: &mut ChaCha8Rng,
) -> anyhow::Result<Round> {
    let mut child = launch(plan, exe, dir)?;
    let origin = Instant::now();
    let run = match wait_until_ticking(&mut child, dir) {
        Ok(run) => run,
        Err(e) => {
            let _ = child.kill();
            let _ = child.wait();
            return Err(e);
        }
    };
    let mut chaos = Chaos::new(plan.rates, origin, rng);
    let mut samples = Vec::new();
    let mut next_sample = Instant::now() + WARM_UP;
    let mut stopping = false;
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        let now = Instant::now();
        if (now >= end || stop.load(Ordering::Relaxed)) && !stopping {
            // Time is up: end the round as a user would, with SIGTERM to the launcher.
            chaos.end_pauses(now, true);
            let _ = kill(Pid::from_raw(child.id() as i32), Signal::SIGTERM);
            stopping = true;
        }
        if !stopping {
            chaos.step(dir, rng);
        }
        if now >= next_sample {
            let at = now.duration_since(origin).as_secs_f64();
            samples.push(probe::sample(dir, Some(&run), at));
            next_sample += SAMPLE_EVERY;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    chaos.end_pauses(Instant::now(), true);
    let audit = audit::audit(dir, hunters, &chaos.done);
    let (left, root_left) = run.leftovers();
    Ok(Round {
        dir: dir.to_path_buf(),
        exit_code: status.code(),
        audit,
        growth: probe::growth(&samples, WARM_UP.as_secs_f64(), LONG_LIVED_S),
        shm_files_max: samples.iter().map(|s| s.shm_files).max().unwrap_or(0),
        shm_left: left.len() + usize::from(root_left),
        first_sample: samples.first().cloned(),
        last_sample: samples.last().cloned(),
    })
}

/// `swarmhunt run` for one round, in real time, killed hunters coming back.
fn launch(plan: &SoakPlan, exe: &Path, dir: &Path) -> anyhow::Result<Child> {
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(&plan.scenario)
        .args(["--mode", "realtime", "-q", "--force", "--respawn-after"])
        .arg(plan.respawn_after_s.to_string())
        .arg("--out")
        .arg(dir);
    if let Some(s) = plan.round_s {
        cmd.arg("--duration").arg(s.to_string());
    }
    for o in &plan.set {
        cmd.arg("--set").arg(o.to_string());
    }
    let log = std::fs::File::create(dir.with_extension("log"))
        .with_context(|| format!("cannot create {}.log", dir.display()))?;
    cmd.stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .with_context(|| format!("cannot start {}", exe.display()))
}

/// Waits until the round's world ticks (faults before that only delay its start); returns the
/// run's namespace, for its /dev/shm files.
fn wait_until_ticking(child: &mut Child, dir: &Path) -> anyhow::Result<RunIpc> {
    let since = Instant::now();
    loop {
        if let Some(status) = child.try_wait()? {
            anyhow::bail!(
                "the round in {} ended with {status} before it began",
                dir.display()
            );
        }
        let ticking = dir.join(PIDS_FILE).exists()
            && std::fs::metadata(dir.join(TRAJECTORY_FILE)).is_ok_and(|m| m.len() > 0);
        let run_id = read_events(dir).into_iter().find_map(|e| match e.event {
            RunEvent::Start {
                run_id, hunters, ..
            } => Some((run_id?, hunters)),
            _ => None,
        });
        if let (true, Some((id, hunters))) = (ticking, run_id) {
            let id = id
                .parse()
                .with_context(|| format!("the run id in {}'s events.jsonl", dir.display()))?;
            return Ok(RunIpc::new(&id, hunters));
        }
        anyhow::ensure!(
            since.elapsed() < START_LIMIT,
            "the round in {} did not start within {} s",
            dir.display(),
            START_LIMIT.as_secs()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn report(rounds: Vec<Round>, wall_s: f64) -> SoakReport {
    let outcomes: Vec<&Outcome> = rounds.iter().flat_map(|r| &r.audit.outcomes).collect();
    let of = |k: FaultKind| outcomes.iter().filter(|o| o.fault.kind == k).count();
    let mut latencies: Vec<f64> = outcomes.iter().filter_map(|o| o.detection_ms).collect();
    latencies.sort_by(f64::total_cmp);
    let undetected: Vec<Outcome> = outcomes
        .iter()
        .filter(|o| o.judged && o.noticed_by.is_none())
        .map(|o| (*o).clone())
        .collect();
    let mut problems = Vec::new();
    for r in &rounds {
        problems.extend(round_problems(r));
    }
    for o in &undetected {
        problems.push(format!(
            "{:?} of {} (pid {}) at {:.1} s in a round was never noticed",
            o.fault.kind, o.fault.agent, o.fault.pid, o.fault.at_s
        ));
    }
    SoakReport {
        wall_s,
        ticks: rounds.iter().map(|r| r.audit.ticks).sum(),
        stalls: rounds.iter().map(|r| r.audit.stalls).sum(),
        lost_records: rounds.iter().map(|r| r.audit.lost_records).sum(),
        kills: of(FaultKind::Kill),
        pauses: of(FaultKind::Pause),
        undetected,
        detection_ms_p50: latencies.get(latencies.len() / 2).copied(),
        detection_ms_max: latencies.last().copied(),
        recaptures: rounds.iter().map(|r| r.audit.recaptures).sum(),
        problems,
        rounds,
    }
}

/// What went wrong in round `r`, one line each.
fn round_problems(r: &Round) -> Vec<String> {
    let name = r.dir.display();
    let mut p = Vec::new();
    // 0: the round ran out; 130: the soak's time ran out and SIGTERM ended it.
    if !matches!(r.exit_code, Some(0 | 130)) {
        p.push(format!("{name}: the run ended with code {:?}", r.exit_code));
    }
    if r.audit.stalls > 0 {
        p.push(format!("{name}: {} stalled ticks", r.audit.stalls));
    }
    if r.audit.lost_records > 0 {
        p.push(format!("{name}: {} lost records", r.audit.lost_records));
    }
    for g in r.growth.iter().filter(|g| g.fds > FD_GROWTH_LIMIT) {
        p.push(format!(
            "{name}: {} (pid {}) gained {} open files in {:.0} s",
            g.agent, g.pid, g.fds, g.watched_s
        ));
    }
    for g in r.growth.iter().filter(|g| g.rss_kb > RSS_GROWTH_LIMIT_KB) {
        p.push(format!(
            "{name}: {} (pid {}) gained {} kB of resident memory in {:.0} s",
            g.agent, g.pid, g.rss_kb, g.watched_s
        ));
    }
    if r.shm_left > 0 {
        p.push(format!("{name}: {} files left in /dev/shm", r.shm_left));
    }
    p
}
