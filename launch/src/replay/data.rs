//! Reading a run folder into what the replay page draws, and packing it compactly.

use std::collections::HashMap;
use std::path::Path;

use serde_json::{Value, json};
use swarmhunt_shared::Scenario;
pub use swarmhunt_shared::runfolder::OBSTACLES_FILE;
use swarmhunt_shared::runfolder::{
    self, ObstacleKind, ObstacleRow, SCENARIO_FILE, TRAJECTORY_FILE, TrajectoryRecord, UavStatus,
};
use swarmhunt_shared::scenario::ObstacleSpec;

use super::ReplayError;
use super::timeline::{Epoch, Mark, timeline};

/// An obstacle's shape; its position lives in [`ReplayData::obstacle_xyz`].
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleShape {
    pub sphere: bool,
    pub radius_m: f64,
    /// Cylinders only (they stand on z = 0).
    pub height_m: f64,
}

/// A run folder as the page needs it. Per-tick arrays are agent-major (`[agent][tick]`) and
/// gaps (an agent without a row at a tick, a cut-off last tick) hold the last known value.
#[derive(Debug, Clone)]
pub struct ReplayData {
    pub scenario: Scenario,
    /// `(id, role)` in the order hunter-0, hunter-1, ..., then the rest.
    pub agents: Vec<(String, String)>,
    pub times: Vec<f64>,
    /// `[agent][tick][xyz]`.
    pub xyz: Vec<f32>,
    /// `[agent][tick]`: 0 alive, 1 failsafe, 2 landed, 3 crashed.
    pub status: Vec<u8>,
    /// `[agent][tick]`: the downwash acceleration (m/s²).
    pub downwash_az: Vec<f32>,
    pub obstacles: Vec<ObstacleShape>,
    /// `[obstacle][tick][xyz]`, with one tick only when the obstacles come from scenario.toml.
    pub obstacle_xyz: Vec<f32>,
    /// Whether `obstacle_xyz` holds every tick (obstacles.csv) or one (static fallback).
    pub obstacles_per_tick: bool,
    pub epochs: Vec<Epoch>,
    pub marks: Vec<Mark>,
    /// One line per file with malformed lines left out (the report's pictures leave out the
    /// same ones).
    pub warnings: Vec<String>,
}

/// Reads `run_dir`'s trajectory.csv, scenario.toml, events.jsonl and, when the run wrote one,
/// obstacles.csv (older run folders lack it: their obstacles are drawn where scenario.toml puts
/// them).
pub fn read_run(run_dir: &Path) -> Result<ReplayData, ReplayError> {
    if !run_dir.is_dir() {
        return Err(ReplayError::bad(run_dir, "not a folder"));
    }
    let scenario_path = run_dir.join(SCENARIO_FILE);
    let text = read_text(&scenario_path, "not a run folder")?;
    let scenario = swarmhunt_shared::scenario::parse(&text, &scenario_path.display().to_string())
        .map_err(|e| ReplayError::bad(&scenario_path, e.to_string()))?;

    let bytes = runfolder::read_bytes(run_dir, TRAJECTORY_FILE, "trajectory")?;
    let rows = runfolder::read_trajectory(run_dir, &bytes)?;
    let mut warnings: Vec<String> = rows
        .warning(&run_dir.join(TRAJECTORY_FILE))
        .into_iter()
        .collect();
    let trajectory = parse_trajectory(&rows.rows);

    let obstacles_path = run_dir.join(OBSTACLES_FILE);
    let (obstacles, obstacle_xyz, obstacles_per_tick) = if obstacles_path.exists() {
        let bytes = runfolder::read_bytes(run_dir, OBSTACLES_FILE, "obstacles")?;
        let rows = runfolder::read_obstacles(run_dir, &bytes)?;
        warnings.extend(rows.warning(&obstacles_path));
        let (shapes, xyz) = parse_obstacles(&rows.rows, &trajectory.tick_index)
            .map_err(|r| ReplayError::bad(&obstacles_path, r))?;
        (shapes, xyz, true)
    } else {
        let (shapes, xyz) = static_obstacles(&scenario);
        (shapes, xyz, false)
    };

    let index: HashMap<&str, usize> = trajectory
        .agents
        .iter()
        .enumerate()
        .map(|(i, (id, _))| (id.as_str(), i))
        .collect();
    let (epochs, marks) = timeline(run_dir, &index);
    Ok(ReplayData {
        scenario,
        agents: trajectory.agents,
        times: trajectory.times,
        xyz: trajectory.xyz,
        status: trajectory.status,
        downwash_az: trajectory.downwash_az,
        obstacles,
        obstacle_xyz,
        obstacles_per_tick,
        epochs,
        marks,
        warnings,
    })
}

fn read_text(path: &Path, missing: &str) -> Result<String, ReplayError> {
    std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            ReplayError::bad(path, format!("missing ({missing})"))
        } else {
            ReplayError::bad(path, e.to_string())
        }
    })
}

struct Trajectory {
    agents: Vec<(String, String)>,
    times: Vec<f64>,
    tick_index: HashMap<u64, usize>,
    xyz: Vec<f32>,
    status: Vec<u8>,
    downwash_az: Vec<f32>,
}

/// Sort key: hunters by their number, then everyone else in first-seen order.
fn agent_key(id: &str, first_seen: usize) -> (u8, usize) {
    match id.strip_prefix("hunter-").and_then(|n| n.parse().ok()) {
        Some(n) => (0, n),
        None => (1, first_seen),
    }
}

/// The rows (at least one, as [`runfolder::read_trajectory`] gives them) on one time axis.
fn parse_trajectory(rows: &[TrajectoryRecord<'_>]) -> Trajectory {
    let mut seen: Vec<(&str, &str)> = Vec::new();
    let mut times = Vec::new();
    let mut tick_index = HashMap::new();
    for r in rows {
        if !seen.iter().any(|(id, _)| *id == r.agent) {
            seen.push((r.agent, r.role));
        }
        tick_index.entry(r.tick).or_insert_with(|| {
            times.push(r.t);
            times.len() - 1
        });
    }
    let mut order: Vec<usize> = (0..seen.len()).collect();
    order.sort_by_key(|&i| agent_key(seen[i].0, i));
    let agents: Vec<(String, String)> = order
        .iter()
        .map(|&i| (seen[i].0.to_string(), seen[i].1.to_string()))
        .collect();
    let slot: HashMap<&str, usize> = order
        .iter()
        .enumerate()
        .map(|(k, &i)| (seen[i].0, k))
        .collect();

    let (n_agents, n_ticks) = (agents.len(), times.len());
    let mut xyz = vec![0f32; n_agents * n_ticks * 3];
    let mut status = vec![0u8; n_agents * n_ticks];
    let mut downwash_az = vec![0f32; n_agents * n_ticks];
    let mut filled = vec![false; n_agents * n_ticks];
    for r in rows {
        let k = slot[r.agent] * n_ticks + tick_index[&r.tick];
        xyz[3 * k..3 * k + 3].copy_from_slice(&r.position.map(|v| v as f32));
        status[k] = match r.status {
            UavStatus::Alive => 0,
            UavStatus::Failsafe => 1,
            UavStatus::Landed => 2,
            UavStatus::Crashed => 3,
        };
        downwash_az[k] = r.downwash_az as f32;
        filled[k] = true;
    }
    for a in 0..n_agents {
        let base = a * n_ticks;
        fill_gaps(&filled[base..base + n_ticks], |from, to| {
            let (f, t) = (base + from, base + to);
            xyz.copy_within(3 * f..3 * f + 3, 3 * t);
            status[t] = status[f];
            downwash_az[t] = downwash_az[f];
        });
    }
    Trajectory {
        agents,
        times,
        tick_index,
        xyz,
        status,
        downwash_az,
    }
}

/// Calls `copy(from, to)` for each unfilled slot: from the last filled one before it, or for a
/// leading gap from the first filled one.
fn fill_gaps(filled: &[bool], mut copy: impl FnMut(usize, usize)) {
    let Some(first) = filled.iter().position(|f| *f) else {
        return;
    };
    for to in 0..first {
        copy(first, to);
    }
    let mut last = first;
    for (i, f) in filled.iter().enumerate().skip(first + 1) {
        if *f {
            last = i;
        } else {
            copy(last, i);
        }
    }
}

/// obstacles.csv on the trajectory's ticks (rows of other ticks are left out).
fn parse_obstacles(
    rows: &[ObstacleRow],
    tick_index: &HashMap<u64, usize>,
) -> Result<(Vec<ObstacleShape>, Vec<f32>), String> {
    let count = rows.iter().map(|r| r.index + 1).max().unwrap_or(0);
    if count > 10_000 {
        return Err(format!(
            "{count} obstacles: an obstacle index is implausible"
        ));
    }
    let mut shapes: Vec<Option<ObstacleShape>> = vec![None; count];
    let n_ticks = tick_index.len();
    let mut xyz = vec![0f32; count * n_ticks * 3];
    let mut filled = vec![false; count * n_ticks];
    for r in rows {
        let (shape, z) = match r.kind {
            ObstacleKind::Sphere => (
                ObstacleShape {
                    sphere: true,
                    radius_m: r.radius_m,
                    height_m: 0.0,
                },
                r.position[2],
            ),
            ObstacleKind::Cylinder { height_m } => (
                ObstacleShape {
                    sphere: false,
                    radius_m: r.radius_m,
                    height_m,
                },
                0.0,
            ),
        };
        shapes[r.index].get_or_insert(shape);
        if let Some(&k) = tick_index.get(&r.tick) {
            let k = r.index * n_ticks + k;
            let [x, y, _] = r.position;
            xyz[3 * k..3 * k + 3].copy_from_slice(&[x as f32, y as f32, z as f32]);
            filled[k] = true;
        }
    }
    for o in 0..count {
        let base = o * n_ticks;
        fill_gaps(&filled[base..base + n_ticks], |from, to| {
            let (f, t) = (base + from, base + to);
            xyz.copy_within(3 * f..3 * f + 3, 3 * t);
        });
    }
    let shapes = shapes
        .into_iter()
        .enumerate()
        .map(|(i, s)| s.ok_or_else(|| format!("obstacle {i} has no row")))
        .collect::<Result<_, _>>()?;
    Ok((shapes, xyz))
}

/// The obstacles where scenario.toml puts them at the start, one "tick".
fn static_obstacles(scenario: &Scenario) -> (Vec<ObstacleShape>, Vec<f32>) {
    let mut shapes = Vec::new();
    let mut xyz = Vec::new();
    for o in &scenario.obstacles {
        match o {
            ObstacleSpec::Cylinder(c) => {
                shapes.push(ObstacleShape {
                    sphere: false,
                    radius_m: c.radius_m,
                    height_m: c.height_m,
                });
                xyz.extend([c.center[0] as f32, c.center[1] as f32, 0.0]);
            }
            ObstacleSpec::Sphere(s) => {
                shapes.push(ObstacleShape {
                    sphere: true,
                    radius_m: s.radius_m,
                    height_m: 0.0,
                });
                xyz.extend(s.center.map(|v| v as f32));
            }
        }
    }
    (shapes, xyz)
}

/// Little-endian bytes of `values` in base64 (the page reads them as typed arrays).
fn b64_f32(values: &[f32]) -> String {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    base64(&bytes)
}

fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if i <= chunk.len() {
                out.push(ABC[((n >> shift) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

impl ReplayData {
    /// The JSON the page reads (`DATA` in replay.js).
    pub fn to_json(&self) -> String {
        let s = &self.scenario;
        let times: Vec<f32> = self.times.iter().map(|t| *t as f32).collect();
        let obstacles: Vec<Value> = self
            .obstacles
            .iter()
            .map(|o| {
                json!({
                    "kind": if o.sphere { "sphere" } else { "cylinder" },
                    "radius": o.radius_m,
                    "height": o.height_m,
                })
            })
            .collect();
        let epochs: Vec<Value> = self
            .epochs
            .iter()
            .map(|e| {
                json!({
                    "t": e.t, "epoch": e.epoch, "shape": e.shape, "live": e.live,
                    "offsets": e.offsets.iter().flatten().collect::<Vec<_>>(),
                })
            })
            .collect();
        let marks: Vec<Value> = self
            .marks
            .iter()
            .map(|m| json!([m.t, m.kind, m.agent.map_or(-1, |a| a as i64), m.label]))
            .collect();
        json!({
            "version": 1,
            "name": s.name,
            "seed": s.seed,
            "bounds": { "min": s.bounds.min, "max": s.bounds.max },
            "r_sens": s.avoidance.r_sens_m,
            "h_sens": s.avoidance.h_sens_m,
            "body_radius": s.vehicle.body_radius_m,
            "floor": s.bounds.min[2] + s.formation.ground_margin_m,
            "agents": self.agents.iter().map(|(id, role)| json!({"id": id, "role": role})).collect::<Vec<_>>(),
            "ticks": self.times.len(),
            "times": b64_f32(&times),
            "xyz": b64_f32(&self.xyz),
            "status": base64(&self.status),
            "downwash_az": b64_f32(&self.downwash_az),
            "obstacles": obstacles,
            "obstacle_ticks": if self.obstacles_per_tick { self.times.len() } else { 1 },
            "obstacle_xyz": b64_f32(&self.obstacle_xyz),
            "epochs": epochs,
            "marks": marks,
        })
        .to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::runfolder::{OBSTACLES_HEADER, TRAJECTORY_HEADER};

    fn row(t: f64, agent: &str, role: &str, x: f64) -> String {
        format!(
            "{t:.2},{},{agent},{role},{x:.3},0.000,5.000,0,0,0,0,0,0,9.8,0.1,alive\n",
            (t * 10.0).round() as u64
        )
    }

    fn run_folder(tag: &str, trajectory: &str, obstacles: Option<&str>) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("swarmhunt-replay-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let scenario = swarmhunt_shared::scenario::load("scenario1").unwrap();
        std::fs::write(dir.join(SCENARIO_FILE), scenario.to_toml()).unwrap();
        std::fs::write(dir.join(TRAJECTORY_FILE), trajectory).unwrap();
        if let Some(o) = obstacles {
            std::fs::write(dir.join(OBSTACLES_FILE), o).unwrap();
        }
        dir
    }

    use std::path::PathBuf;

    fn trajectory(ticks: usize) -> String {
        let mut text = format!("{TRAJECTORY_HEADER}\n");
        for k in 0..ticks {
            let t = k as f64 * 0.1;
            text += &row(t, "target", "target", 1.0);
            text += &row(t, "hunter-1", "hunter", t);
            text += &row(t, "hunter-0", "hunter", -t);
        }
        text
    }

    #[test]
    fn a_cut_off_last_line_is_dropped_and_its_tick_filled() {
        let mut text = trajectory(3);
        // A killed world: the last tick has the target's row and half of hunter-1's.
        text += &row(0.3, "target", "target", 1.5);
        text += "0.30,3,hunter-1,hun";
        let dir = run_folder("cut", &text, None);
        let data = read_run(&dir).expect("a cut-off line is tolerated");
        assert_eq!(data.times.len(), 4);
        let ids: Vec<&str> = data.agents.iter().map(|(id, _)| id.as_str()).collect();
        assert_eq!(ids, ["hunter-0", "hunter-1", "target"]);
        // hunter-1 at tick 3 holds its tick-2 position; the target has its own.
        let at = |agent: usize, tick: usize| data.xyz[3 * (agent * 4 + tick)];
        assert!((at(1, 3) - 0.2).abs() < 1e-6);
        assert!((at(2, 3) - 1.5).abs() < 1e-6);
        assert!((at(0, 2) + 0.2).abs() < 1e-6);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_malformed_line_inside_the_file_is_left_out_with_one_warning() {
        let mut text = trajectory(2);
        text.insert_str(TRAJECTORY_HEADER.len() + 1, "garbage\n");
        let dir = run_folder("bad", &text, None);
        let data = read_run(&dir).expect("the other rows are replayed");
        assert_eq!(data.times.len(), 2);
        assert_eq!(data.warnings.len(), 1, "{:?}", data.warnings);
        let w = &data.warnings[0];
        assert!(w.contains("trajectory.csv") && w.contains("line 2"), "{w}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_empty_or_random_trajectory_is_refused_as_the_report_refuses_it() {
        let junk: Vec<u8> = (0..2048u32).map(|i| (i * 31 % 253) as u8 | 0x80).collect();
        for (tag, bytes) in [("empty", Vec::new()), ("junk", junk)] {
            let dir = run_folder(tag, "", None);
            std::fs::write(dir.join(TRAJECTORY_FILE), &bytes).unwrap();
            let replay = read_run(&dir).unwrap_err().to_string();
            let report = crate::report::data::read_run(&dir).unwrap_err().to_string();
            assert_eq!(replay, report);
            assert!(replay.starts_with(&dir.join(TRAJECTORY_FILE).display().to_string()));
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    #[test]
    fn without_obstacles_csv_the_scenarios_obstacles_stand_still() {
        let dir = run_folder("static", &trajectory(3), None);
        let data = read_run(&dir).unwrap();
        assert!(!data.obstacles_per_tick);
        // scenario1: one cylinder at (2.5, 2.5).
        assert_eq!(data.obstacles.len(), 1);
        assert!(!data.obstacles[0].sphere);
        assert_eq!(data.obstacle_xyz, vec![2.5, 2.5, 0.0]);
        assert!(data.to_json().contains("\"obstacle_ticks\":1"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn obstacles_csv_moves_the_obstacles_per_tick_and_tolerates_a_cut_off_line() {
        let mut obs = format!("{OBSTACLES_HEADER}\n");
        for k in 0..3 {
            let t = k as f64 * 0.1;
            obs += &format!("{t:.2},{k},0,cylinder,{:.3},1.000,0.000,0.500,8.000\n", t);
            obs += &format!("{t:.2},{k},1,sphere,2.000,{:.3},3.000,0.400,\n", -t);
        }
        obs += "0.30,3,0,cyl";
        let dir = run_folder("moving", &trajectory(3), Some(&obs));
        let data = read_run(&dir).unwrap();
        assert!(data.obstacles_per_tick);
        assert_eq!(data.obstacles.len(), 2);
        assert!(data.obstacles[1].sphere && !data.obstacles[0].sphere);
        assert_eq!(data.obstacles[0].height_m, 8.0);
        let at = |o: usize, tick: usize, c: usize| data.obstacle_xyz[3 * (o * 3 + tick) + c];
        assert!((at(0, 2, 0) - 0.2).abs() < 1e-6);
        assert!((at(1, 2, 1) + 0.2).abs() < 1e-6);
        assert_eq!(at(1, 0, 2), 3.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_without_a_trajectory_is_refused_naming_the_file() {
        let dir = run_folder("none", "", None);
        std::fs::remove_file(dir.join(TRAJECTORY_FILE)).unwrap();
        let e = read_run(&dir).unwrap_err().to_string();
        assert!(e.contains("trajectory.csv: missing"), "{e}");
        let e = read_run(&dir.join("nope")).unwrap_err().to_string();
        assert!(e.contains("not a folder"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn base64_matches_the_rfc_vectors() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }
}
