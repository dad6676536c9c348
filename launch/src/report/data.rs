//! A run folder read back for pictures. trajectory.csv and obstacles.csv are read by
//! [`runfolder::read_trajectory`] and [`runfolder::read_obstacles`], the replay's readers too, so
//! both follow one rule: a cut-off last line is dropped, a malformed line is left out and
//! counted. vertices.csv (the report's alone) follows the same rule.

use std::collections::BTreeMap;
use std::path::Path;

use swarmhunt_shared::Scenario;
use swarmhunt_shared::scenario::ObstacleSpec;

use swarmhunt_shared::runfolder::{
    self, EventRecord, LatencyReport, OBSTACLES_FILE, ObstacleKind, ObstacleRow, RunEvent,
    SCENARIO_FILE, SUMMARY_FILE, TRAJECTORY_FILE, TrajectoryRecord, VERTICES_FILE, VERTICES_HEADER,
};

use super::ReportError;

/// One UAV's rows, in tick order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Track {
    pub name: String,
    pub is_target: bool,
    pub tick: Vec<u64>,
    pub t: Vec<f64>,
    pub p: Vec<[f64; 3]>,
    pub downwash_az: Vec<f64>,
}

impl Track {
    /// The sample at or just before `t` (the first one before the track starts).
    pub fn at(&self, t: f64) -> Option<[f64; 3]> {
        let i = self.t.partition_point(|&s| s <= t + 1e-9);
        self.p.get(i.saturating_sub(1)).copied()
    }
}

/// The shape of an obstacle, as obstacles.csv or scenario.toml gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Cylinder { height_m: f64 },
    Sphere,
}

/// One obstacle's places over time (one place if it is known only from scenario.toml).
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleTrack {
    pub shape: Shape,
    pub radius_m: f64,
    pub t: Vec<f64>,
    /// Cylinder: axis at the base (z = 0); sphere: centre.
    pub p: Vec<[f64; 3]>,
}

impl ObstacleTrack {
    pub fn at(&self, t: f64) -> [f64; 3] {
        let i = self.t.partition_point(|&s| s <= t + 1e-9);
        self.p[i.saturating_sub(1).min(self.p.len() - 1)]
    }
}

/// What the pictures are drawn from.
#[derive(Debug, Clone)]
pub struct RunData {
    pub name: String,
    /// Hunters by index, then the target (if it has rows).
    pub tracks: Vec<Track>,
    pub obstacles: Vec<ObstacleTrack>,
    pub events: Vec<EventRecord>,
    pub summary: Option<serde_json::Value>,
    pub latency: Option<LatencyReport>,
    /// Each hunter's distance to the vertex the capture check judged it against, (t, m) in
    /// tick order, by agent name: vertices.csv, absent in run folders from before it.
    pub judged: Option<BTreeMap<String, Vec<(f64, f64)>>>,
    /// `downwash.tolerance_mps2` of scenario.toml.
    pub tolerance_mps2: Option<f64>,
    /// `formation.capture_tolerance_m` of scenario.toml.
    pub capture_tolerance_m: Option<f64>,
    /// Lines of trajectory.csv, obstacles.csv and vertices.csv left out (cut off or unreadable).
    pub skipped_lines: usize,
    /// One line per file with malformed lines left out (trajectory.csv, obstacles.csv): the
    /// replay leaves out the same lines, so `report` says it once for both.
    pub warnings: Vec<String>,
}

impl RunData {
    pub fn hunters(&self) -> impl Iterator<Item = &Track> {
        self.tracks.iter().filter(|t| !t.is_target)
    }

    pub fn target(&self) -> Option<&Track> {
        self.tracks.iter().find(|t| t.is_target)
    }

    /// The capture time: the summary's, else the first `capture` event's.
    pub fn capture_time_s(&self) -> Option<f64> {
        self.summary
            .as_ref()
            .and_then(|s| s.get("capture_time_s"))
            .and_then(serde_json::Value::as_f64)
            .or_else(|| {
                self.events.iter().find_map(|e| match e.event {
                    RunEvent::Capture { capture_time_s, .. } => Some(capture_time_s),
                    _ => None,
                })
            })
    }

    /// The last sim time with rows.
    pub fn end_time_s(&self) -> f64 {
        self.tracks
            .iter()
            .filter_map(|t| t.t.last())
            .fold(0.0, |a, &b| a.max(b))
    }
}

/// Reads the run folder `dir`. Refused (bad input): a folder without trajectory.csv, or one whose
/// trajectory.csv or obstacles.csv [`runfolder::read_trajectory`] cannot read.
pub fn read_run(dir: &Path) -> Result<RunData, ReportError> {
    let traj_path = dir.join(TRAJECTORY_FILE);
    if !traj_path.exists() && !dir.join(SCENARIO_FILE).is_file() {
        return Err(ReportError::bad(
            &traj_path,
            "missing (not a run folder: no trajectory.csv, no scenario.toml; nor a batch folder: no batch.json)",
        ));
    }
    let bytes = runfolder::read_bytes(dir, TRAJECTORY_FILE, "trajectory")?;
    let rows = runfolder::read_trajectory(dir, &bytes)?;
    let mut warnings: Vec<String> = rows.warning(&traj_path).into_iter().collect();
    let mut skipped = rows.left_out();
    let tracks = tracks(&rows.rows);
    let scenario = read_scenario(dir, &mut warnings);
    let obstacles = match runfolder::read_bytes(dir, OBSTACLES_FILE, "obstacles") {
        Ok(bytes) => {
            let rows = runfolder::read_obstacles(dir, &bytes)?;
            skipped += rows.left_out();
            warnings.extend(rows.warning(&dir.join(OBSTACLES_FILE)));
            obstacle_tracks(&rows.rows)
        }
        // An older run folder: the obstacles where scenario.toml starts them.
        Err(_) => scenario
            .as_ref()
            .map(|s| obstacles_from_scenario(&s.obstacles))
            .unwrap_or_default(),
    };
    // Without vertices.csv (an older run) the report falls back to the raw vertices.
    let judged = read_text(&dir.join(VERTICES_FILE)).ok().map(|text| {
        let (v, s) = parse_vertices(&text);
        skipped += s;
        v
    });
    let tolerance_mps2 = scenario.as_ref().map(|s| s.downwash.tolerance_mps2);
    let capture_tolerance_m = scenario.as_ref().map(|s| s.formation.capture_tolerance_m);
    let name = scenario
        .as_ref()
        .map(|s| s.name.clone())
        .unwrap_or_else(|| {
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
    let summary = std::fs::read_to_string(dir.join(SUMMARY_FILE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    Ok(RunData {
        name,
        tracks,
        obstacles,
        events: runfolder::read_events(dir),
        summary,
        latency: runfolder::read_latency(dir),
        judged,
        tolerance_mps2,
        capture_tolerance_m,
        skipped_lines: skipped,
        warnings,
    })
}

fn read_text(path: &Path) -> Result<String, ReportError> {
    let bytes = std::fs::read(path).map_err(|e| ReportError::bad(path, e.to_string()))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// The run's resolved scenario.toml, parsed as the replay and every run parse it; without one
/// (a folder of trajectories alone) the report goes on without its name and tolerances, and
/// with one it cannot read it says so in a warning line.
fn read_scenario(dir: &Path, warnings: &mut Vec<String>) -> Option<Scenario> {
    let path = dir.join(SCENARIO_FILE);
    let text = std::fs::read_to_string(&path).ok()?;
    swarmhunt_shared::scenario::parse(&text, &path.display().to_string())
        .map_err(|e| warnings.push(format!("{e}; the report goes on without it")))
        .ok()
}

/// The whole lines of `text` after its header: a last line without a newline was cut off by a
/// killed writer and is left out (counted in the second value).
fn whole_lines(text: &str) -> (Vec<&str>, usize) {
    let mut lines: Vec<&str> = text.split('\n').collect();
    // After a final newline the last piece is empty; otherwise it is a cut-off line.
    let cut = match lines.pop() {
        Some("") | None => 0,
        Some(_) => 1,
    };
    (lines, cut)
}

/// The columns of `header` that a reader needs, by name.
fn columns(header: &str, names: &[&str]) -> Option<Vec<usize>> {
    let cols: Vec<&str> = header.trim_end_matches('\r').split(',').collect();
    names
        .iter()
        .map(|n| cols.iter().position(|c| c == n))
        .collect()
}

/// One track per agent (hunters by index, then the target).
fn tracks(rows: &[TrajectoryRecord<'_>]) -> Vec<Track> {
    let mut by_agent: BTreeMap<&str, Track> = BTreeMap::new();
    for r in rows {
        let track = by_agent.entry(r.agent).or_insert_with(|| Track {
            name: r.agent.to_string(),
            is_target: r.role == "target",
            ..Track::default()
        });
        track.tick.push(r.tick);
        track.t.push(r.t);
        track.p.push(r.position);
        track.downwash_az.push(r.downwash_az);
    }
    let mut tracks: Vec<Track> = by_agent.into_values().collect();
    tracks.sort_by_key(|t| (t.is_target, hunter_index(&t.name), t.name.clone()));
    tracks
}

/// `hunter-12` → 12, so hunters sort by number rather than by text.
pub fn hunter_index(name: &str) -> usize {
    name.rsplit('-')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(usize::MAX)
}

/// One track per obstacle (by index).
fn obstacle_tracks(rows: &[ObstacleRow]) -> Vec<ObstacleTrack> {
    let mut by_index: BTreeMap<usize, ObstacleTrack> = BTreeMap::new();
    for r in rows {
        let o = by_index.entry(r.index).or_insert_with(|| ObstacleTrack {
            shape: match r.kind {
                ObstacleKind::Cylinder { height_m } => Shape::Cylinder { height_m },
                ObstacleKind::Sphere => Shape::Sphere,
            },
            radius_m: r.radius_m,
            t: Vec::new(),
            p: Vec::new(),
        });
        o.t.push(r.t);
        o.p.push(r.position);
    }
    by_index.into_values().collect()
}

/// vertices.csv into each hunter's (t, distance) series, by agent, and the number of lines left
/// out. A header without the needed columns leaves every row out rather than failing the report.
pub fn parse_vertices(text: &str) -> (BTreeMap<String, Vec<(f64, f64)>>, usize) {
    let (lines, mut skipped) = whole_lines(text);
    let mut by_agent: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    let Some((header, rows)) = lines.split_first() else {
        return (by_agent, skipped);
    };
    let names: Vec<&str> = VERTICES_HEADER.split(',').collect();
    let Some(col) = columns(header, &names) else {
        return (by_agent, skipped + rows.len());
    };
    let width = header.split(',').count();
    for line in rows {
        let f: Vec<&str> = line.split(',').collect();
        let parsed = (f.len() == width)
            .then(|| {
                let num = |i: usize| f[col[i]].parse::<f64>().ok().filter(|v| v.is_finite());
                // x, y, z must parse too: a mangled line is not half used.
                num(3)?;
                num(4)?;
                num(5)?;
                f[col[1]].parse::<u64>().ok()?;
                Some((num(0)?, num(6)?))
            })
            .flatten();
        match parsed {
            Some(point) => by_agent
                .entry(f[col[2]].to_string())
                .or_default()
                .push(point),
            None => skipped += 1,
        }
    }
    (by_agent, skipped)
}

/// The obstacles of a resolved scenario where they start (run folders from before
/// obstacles.csv).
fn obstacles_from_scenario(specs: &[ObstacleSpec]) -> Vec<ObstacleTrack> {
    specs
        .iter()
        .map(|o| {
            let (shape, radius_m, p) = match o {
                ObstacleSpec::Cylinder(c) => (
                    Shape::Cylinder {
                        height_m: c.height_m,
                    },
                    c.radius_m,
                    [c.center[0], c.center[1], 0.0],
                ),
                ObstacleSpec::Sphere(s) => (Shape::Sphere, s.radius_m, s.center),
            };
            ObstacleTrack {
                shape,
                radius_m,
                t: vec![0.0],
                p: vec![p],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::runfolder::{OBSTACLES_HEADER, TRAJECTORY_HEADER};

    const HEAD: &str = TRAJECTORY_HEADER;

    fn row(t: f64, tick: u64, agent: &str, role: &str, x: f64) -> String {
        format!(
            "{t:.3},{tick},{agent},{role},{x:.6},0.000000,5.000000,0,0,0,0,0,0,14.7,-0.100000,alive\n"
        )
    }

    /// The tracks of `text`, and the lines left out.
    fn parse(text: &str) -> (Vec<Track>, usize) {
        let rows = runfolder::parse_trajectory(text.as_bytes()).expect("parses");
        (tracks(&rows.rows), rows.left_out())
    }

    #[test]
    fn a_cut_off_last_line_is_left_out() {
        let mut text = format!("{HEAD}\n");
        for (tick, t) in [(0, 0.0), (1, 0.1)] {
            text += &row(t, tick, "hunter-0", "hunter", 1.0);
            text += &row(t, tick, "target", "target", 0.0);
        }
        let whole = row(0.2, 2, "hunter-0", "hunter", 2.0);
        text += &whole[..whole.len() - 12];
        let (tracks, skipped) = parse(&text);
        assert_eq!(skipped, 1);
        assert_eq!(tracks.len(), 2);
        assert_eq!(tracks[0].name, "hunter-0");
        assert_eq!(tracks[0].t, vec![0.0, 0.1]);
        assert!(tracks[1].is_target);
    }

    #[test]
    fn hunters_sort_by_number_and_the_target_comes_last() {
        let mut text = format!("{HEAD}\n");
        for a in ["target", "hunter-10", "hunter-2"] {
            let role = if a == "target" { "target" } else { "hunter" };
            text += &row(0.0, 0, a, role, 0.0);
        }
        let (tracks, _) = parse(&text);
        let names: Vec<&str> = tracks.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["hunter-2", "hunter-10", "target"]);
    }

    #[test]
    fn obstacles_become_one_track_each() {
        let text = format!(
            "{OBSTACLES_HEADER}\n\
             0.000,0,0,cylinder,1.000000,2.000000,0.000000,0.500000,10.000000\n\
             0.000,0,1,sphere,3.000000,4.000000,5.000000,0.400000,\n\
             0.100,1,0,cylinder,1.030000,2.000000,0.000000,0.500000,10.000000\n"
        );
        let rows = runfolder::parse_obstacles(text.as_bytes()).expect("parses");
        let obs = obstacle_tracks(&rows.rows);
        assert_eq!(obs.len(), 2);
        assert_eq!(obs[0].shape, Shape::Cylinder { height_m: 10.0 });
        assert_eq!(obs[0].p.len(), 2);
        assert_eq!(obs[0].at(0.05), [1.0, 2.0, 0.0]);
        assert_eq!(obs[0].at(9.0), [1.03, 2.0, 0.0]);
        assert_eq!(obs[1].shape, Shape::Sphere);
        assert_eq!(obs[1].p, vec![[3.0, 4.0, 5.0]]);
    }

    #[test]
    fn vertices_parse_by_agent_and_drop_a_cut_line() {
        let text = format!(
            "{VERTICES_HEADER}\n\
             0.100,1,hunter-0,1.000000,2.000000,1.000000,0.250000\n\
             0.100,1,hunter-1,3.000000,2.000000,1.000000,0.500000\n\
             0.200,2,hunter-0,1.000000,2.000000,1.000000,0.125000\n\
             0.200,2,hunter-1,x,2.000000,1.000000,0.400000\n\
             0.300,3,hunter-0,1.0000"
        );
        let (v, skipped) = parse_vertices(&text);
        assert_eq!(skipped, 2, "the mangled line and the cut one");
        assert_eq!(v["hunter-0"], vec![(0.1, 0.25), (0.2, 0.125)]);
        assert_eq!(v["hunter-1"], vec![(0.1, 0.5)]);
        // A header alone (nothing judged yet) is no series, and no error.
        assert_eq!(
            parse_vertices(&format!("{VERTICES_HEADER}\n")),
            (BTreeMap::new(), 0)
        );
        let (v, skipped) = parse_vertices("a,b\n1,2\n");
        assert!(v.is_empty());
        assert_eq!(skipped, 1);
    }

    #[test]
    fn scenario_obstacles_are_the_fallback() {
        let s = swarmhunt_shared::scenario::parse(
            r#"
            name = "t"
            [[hunters]]
            start = [0.0, 0.0, 0.0]
            [target]
            start = [5.0, 5.0, 5.0]
            [[obstacles]]
            kind = "cylinder"
            center = [2.5, 2.5]
            radius_m = 0.5
            height_m = 10.0
            [[obstacles]]
            kind = "sphere"
            center = [1, 2, 3]
            radius_m = 0.3
        "#,
            "t.toml",
        )
        .expect("scenario");
        let obs = obstacles_from_scenario(&s.obstacles);
        assert_eq!(obs.len(), 2);
        assert_eq!(obs[0].p[0], [2.5, 2.5, 0.0]);
        assert_eq!(obs[1].p[0], [1.0, 2.0, 3.0]);
    }
}
