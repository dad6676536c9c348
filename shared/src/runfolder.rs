//! The run folder (SPEC §9): its writers, and its records typed both ways ([`RunEvent`] for
//! events.jsonl, the per-process stats and [`LatencyReport`] in `records`). Lines are written
//! whole and flushed at least once per simulated second, so a killed writer leaves only
//! complete lines.

mod events;
mod read;
mod records;
mod whole_lines;

use whole_lines::WholeLines;

pub use events::{Collision, EventRecord, RunEvent, is_event_line, read_events};
pub use read::{
    ReadError, Rows, TrajectoryRecord, Unreadable, parse_obstacles, parse_trajectory, read_bytes,
    read_obstacles, read_trajectory,
};
pub use records::{
    CoordinatorStats, HopLatency, HunterStats, LatencyReport, LostByLink, RejectedByPort,
    WorldStats, read_json, read_latency, read_stats, stats_path, write_stats,
};

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::clock::RunClock;

pub const SCENARIO_FILE: &str = "scenario.toml";
pub const TRAJECTORY_FILE: &str = "trajectory.csv";
pub const EVENTS_FILE: &str = "events.jsonl";
pub const SUMMARY_FILE: &str = "summary.json";
pub const PIDS_FILE: &str = "pids.json";
/// Where a program of the user's own running as an agent finds the run (`swarmhunt run --agent`).
pub const JOIN_FILE: &str = "join.json";
/// Each process's statistics, and the output of the programs of the user's own.
pub const AGENTS_DIR: &str = "agents";
pub const LATENCY_FILE: &str = "latency.json";
/// Where every obstacle is on each tick: moving obstacles make the pictures and the replay need
/// more than scenario.toml's starting places.
pub const OBSTACLES_FILE: &str = "obstacles.csv";
/// The vertex the capture check judged each hunter against, and how far it was: near the floor
/// or an obstacle that vertex is not `target + offset` of the assignment, so the report cannot
/// work it out from events.jsonl.
pub const VERTICES_FILE: &str = "vertices.csv";

pub const TRAJECTORY_HEADER: &str =
    "t,tick,agent,role,x,y,z,vx,vy,vz,roll,pitch,yaw,thrust,downwash_az,status";

pub const OBSTACLES_HEADER: &str = "t,tick,obstacle,kind,x,y,z,radius_m,height_m";

pub const VERTICES_HEADER: &str = "t,tick,agent,x,y,z,distance_m";

/// Status of a UAV in a trajectory row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UavStatus {
    Alive,
    Failsafe,
    Landed,
    Crashed,
}

impl UavStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            UavStatus::Alive => "alive",
            UavStatus::Failsafe => "failsafe",
            UavStatus::Landed => "landed",
            UavStatus::Crashed => "crashed",
        }
    }
}

/// One row of trajectory.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryRow {
    pub t: f64,
    pub tick: u64,
    pub agent: String,
    pub role: &'static str,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub attitude: [f64; 3],
    pub thrust_n: f64,
    pub downwash_az: f64,
    pub status: UavStatus,
}

/// A CSV file written a tick at a time, flushed once a simulated second has passed.
#[derive(Debug)]
struct TickFile {
    /// Whole lines only: a full disk leaves the file at its last whole row.
    out: WholeLines,
    last_flush_t: f64,
}

impl TickFile {
    fn create(path: &Path, header: &str) -> io::Result<Self> {
        let mut out = WholeLines::new(File::create(path)?);
        out.push(format!("{header}\n").as_bytes())?;
        out.flush()?;
        Ok(Self {
            out,
            last_flush_t: 0.0,
        })
    }

    fn push_tick(&mut self, t: f64, lines: &str) -> io::Result<()> {
        self.out.push(lines.as_bytes())?;
        if t - self.last_flush_t >= 1.0 - 1e-9 {
            self.last_flush_t = t;
            self.out.flush()?;
        }
        Ok(())
    }

    fn finish(mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// trajectory.csv. Numbers are printed with fixed precision so equal runs give equal bytes.
#[derive(Debug)]
pub struct TrajectoryWriter {
    file: TickFile,
}

impl TrajectoryWriter {
    pub fn create(dir: &Path) -> io::Result<Self> {
        Ok(Self {
            file: TickFile::create(&dir.join(TRAJECTORY_FILE), TRAJECTORY_HEADER)?,
        })
    }

    /// Writes the rows of one tick; flushes once a simulated second has passed.
    pub fn write_tick(&mut self, rows: &[TrajectoryRow]) -> io::Result<()> {
        let mut lines = String::with_capacity(160 * rows.len());
        for r in rows {
            format_row(r, &mut lines);
        }
        match rows.first() {
            Some(r) => self.file.push_tick(r.t, &lines),
            None => Ok(()),
        }
    }

    pub fn finish(self) -> io::Result<()> {
        self.file.finish()
    }
}

/// The shape of an obstacle in obstacles.csv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObstacleKind {
    /// Standing on the ground: the row's x, y are its axis, z is 0.
    Cylinder { height_m: f64 },
    /// The row's x, y, z are its centre.
    Sphere,
}

/// One row of obstacles.csv: obstacle `index` (its place in scenario.toml) on one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleRow {
    pub t: f64,
    pub tick: u64,
    pub index: usize,
    pub kind: ObstacleKind,
    pub position: [f64; 3],
    pub radius_m: f64,
}

/// One row of vertices.csv: hunter `agent` (its trajectory.csv name) was judged against
/// `vertex` on one tick, at `distance_m` from it.
#[derive(Debug, Clone, PartialEq)]
pub struct VertexRow {
    pub t: f64,
    pub tick: u64,
    pub agent: String,
    pub vertex: [f64; 3],
    pub distance_m: f64,
}

/// A CSV row that rides on trajectory.csv's ticks (obstacles.csv, vertices.csv).
pub trait TickRow {
    /// The file's name in the run folder and its header line.
    const FILE: &'static str;
    const HEADER: &'static str;
    /// Appends the row as one line, with its newline.
    fn format(&self, line: &mut String);
}

impl TickRow for ObstacleRow {
    const FILE: &'static str = OBSTACLES_FILE;
    const HEADER: &'static str = OBSTACLES_HEADER;
    fn format(&self, line: &mut String) {
        format_obstacle_row(self, line);
    }
}

impl TickRow for VertexRow {
    const FILE: &'static str = VERTICES_FILE;
    const HEADER: &'static str = VERTICES_HEADER;
    fn format(&self, line: &mut String) {
        format_vertex_row(self, line);
    }
}

/// Writes one [`TickRow`] file on the same ticks as trajectory.csv, with `t` and `tick` printed
/// the same way, so readers can join the files on `tick`. obstacles.csv holds every obstacle
/// each tick; vertices.csv has no rows on a tick without a formation in force (none assigned
/// yet, a hunter out of its process's hands, the target down), as the capture check judged
/// nobody.
#[derive(Debug)]
pub struct TickRowWriter<R> {
    file: TickFile,
    rows: std::marker::PhantomData<R>,
}

impl<R: TickRow> TickRowWriter<R> {
    pub fn create(dir: &Path) -> io::Result<Self> {
        Ok(Self {
            file: TickFile::create(&dir.join(R::FILE), R::HEADER)?,
            rows: std::marker::PhantomData,
        })
    }

    /// Writes the rows of the tick at sim time `t` (there may be none).
    pub fn write_tick(&mut self, t: f64, rows: &[R]) -> io::Result<()> {
        let mut lines = String::with_capacity(80 * rows.len());
        for r in rows {
            r.format(&mut lines);
        }
        self.file.push_tick(t, &lines)
    }

    pub fn finish(self) -> io::Result<()> {
        self.file.finish()
    }
}

/// Formats one vertices.csv line (with its newline).
pub fn format_vertex_row(r: &VertexRow, line: &mut String) {
    use std::fmt::Write as _;
    let [x, y, z] = r.vertex;
    let _ = writeln!(
        line,
        "{:.3},{},{},{:.6},{:.6},{:.6},{:.6}",
        r.t, r.tick, r.agent, x, y, z, r.distance_m
    );
}

/// Formats one obstacles.csv line (with its newline); a sphere's height is left empty.
pub fn format_obstacle_row(r: &ObstacleRow, line: &mut String) {
    use std::fmt::Write as _;
    let [x, y, z] = r.position;
    let (kind, height) = match r.kind {
        ObstacleKind::Cylinder { height_m } => ("cylinder", format!("{height_m:.6}")),
        ObstacleKind::Sphere => ("sphere", String::new()),
    };
    let _ = writeln!(
        line,
        "{:.3},{},{},{},{:.6},{:.6},{:.6},{:.6},{}",
        r.t, r.tick, r.index, kind, x, y, z, r.radius_m, height
    );
}

/// Formats one CSV line (with its newline).
pub fn format_row(r: &TrajectoryRow, line: &mut String) {
    use std::fmt::Write as _;
    let [x, y, z] = r.position;
    let [vx, vy, vz] = r.velocity;
    let [roll, pitch, yaw] = r.attitude;
    let _ = writeln!(
        line,
        "{:.3},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{}",
        r.t,
        r.tick,
        r.agent,
        r.role,
        x,
        y,
        z,
        vx,
        vy,
        vz,
        roll,
        pitch,
        yaw,
        r.thrust_n,
        r.downwash_az,
        r.status.as_str()
    );
}

/// events.jsonl, opened for appending so that several processes can share it: each event is
/// one `write` of one whole line, under the file's lock, and a write cut short (a full disk, a
/// file-size limit) is cut back to the line before it, so the file holds whole lines only.
#[derive(Debug)]
pub struct EventWriter {
    file: File,
}

impl EventWriter {
    pub fn open(dir: &Path) -> io::Result<Self> {
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(dir.join(EVENTS_FILE))?;
        Ok(Self { file })
    }

    /// Appends `{"t":..,"wall_s":..,"event":kind, ...fields}`.
    pub fn write(&mut self, event: &Event) -> io::Result<()> {
        let mut line = serde_json::to_string(event).map_err(io::Error::other)?;
        line.push('\n');
        self.append(line.as_bytes())
    }

    /// Appends one line another process wrote as it is (the launcher, for an agent on another
    /// host): the caller has checked it is an event.
    pub fn write_line(&mut self, line: &str) -> io::Result<()> {
        let mut line = line.trim_end().to_string();
        line.push('\n');
        self.append(line.as_bytes())
    }

    /// One whole line at the end, or none. The lock (advisory, taken by every writer) keeps
    /// another process's line from landing after a short write and being cut back with it.
    fn append(&mut self, line: &[u8]) -> io::Result<()> {
        self.file.lock()?;
        let written = self.file.metadata().and_then(|m| {
            let end = m.len();
            self.file.write_all(line).inspect_err(|_| {
                let _ = self.file.set_len(end);
            })
        });
        let _ = self.file.unlock();
        written
    }
}

/// One line of events.jsonl.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Simulated time (s).
    pub t: f64,
    /// Wall time since the run started (s), filled in by the process that writes it.
    pub wall_s: f64,
    pub event: String,
    #[serde(flatten)]
    pub fields: serde_json::Map<String, serde_json::Value>,
}

impl Event {
    pub fn new(t: f64, event: &str) -> Self {
        Self {
            t,
            wall_s: 0.0,
            event: event.to_string(),
            fields: serde_json::Map::new(),
        }
    }

    pub fn with(mut self, key: &str, value: impl Into<serde_json::Value>) -> Self {
        self.fields.insert(key.to_string(), value.into());
        self
    }
}

/// Everything recorded of one tick, so the world process and the in-process engine hand the
/// [`Recorder`] one value and cannot write the files out of step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickRecords {
    /// For trajectory.csv: one per UAV. A tick without UAVs is not written at all.
    pub trajectory: Vec<TrajectoryRow>,
    /// For obstacles.csv.
    pub obstacles: Vec<ObstacleRow>,
    /// For vertices.csv: the hunters the capture check judged (often none).
    pub vertices: Vec<VertexRow>,
}

/// What the process that owns the physics writes while a run goes: trajectory rows and events
/// with their wall time on the run's clock.
#[derive(Debug)]
pub struct Recorder {
    trajectory: TrajectoryWriter,
    obstacles: TickRowWriter<ObstacleRow>,
    vertices: TickRowWriter<VertexRow>,
    events: EventWriter,
    clock: RunClock,
}

impl Recorder {
    pub fn create(dir: &Path, clock: RunClock) -> io::Result<Self> {
        Ok(Self {
            trajectory: TrajectoryWriter::create(dir)?,
            obstacles: TickRowWriter::create(dir)?,
            vertices: TickRowWriter::create(dir)?,
            events: EventWriter::open(dir)?,
            clock,
        })
    }

    /// Writes one tick: the UAVs to trajectory.csv, the obstacles to obstacles.csv and the
    /// judged vertices to vertices.csv, together so the files always hold the same ticks.
    pub fn rows(&mut self, tick: &TickRecords) -> io::Result<()> {
        self.trajectory.write_tick(&tick.trajectory)?;
        if let Some(r) = tick.trajectory.first() {
            self.obstacles.write_tick(r.t, &tick.obstacles)?;
            self.vertices.write_tick(r.t, &tick.vertices)?;
        }
        Ok(())
    }

    pub fn event(&mut self, mut e: Event) -> io::Result<()> {
        e.wall_s = self.clock.wall_s();
        self.events.write(&e)
    }

    pub fn events(&mut self, events: Vec<Event>) -> io::Result<()> {
        events.into_iter().try_for_each(|e| self.event(e))
    }

    pub fn finish(self) -> io::Result<()> {
        self.trajectory.finish()?;
        self.obstacles.finish()?;
        self.vertices.finish()
    }
}

/// Writes `value` as pretty JSON to `dir/name`, through a temporary file so readers never see
/// half a document.
pub fn write_json<T: Serialize>(dir: &Path, name: &str, value: &T) -> io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(io::Error::other)?;
    write_atomic(&dir.join(name), text.as_bytes())
}

/// Writes `bytes` to `path` through `path` with the extension `tmp`, renamed over it: readers
/// see the old file or the new one, whole. If writing or renaming fails (a full disk), the
/// temporary file is removed and `path` is left as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp: PathBuf = path.with_extension("tmp");
    let written = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        // Best effort: the error to report is the write's, not this one.
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder for one test.
    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("swarmhunt-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create scratch folder");
        dir
    }

    #[test]
    fn an_atomic_write_replaces_the_file_whole() {
        let dir = scratch("atomic-ok");
        let path = dir.join(SUMMARY_FILE);
        std::fs::write(&path, "old").expect("write");
        write_atomic(&path, b"new").expect("atomic write");
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "new");
        assert!(!dir.join("summary.tmp").exists());
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn a_failed_atomic_write_leaves_no_tmp_file() {
        // The rename fails: a non-empty folder stands where the file should go (as a full disk
        // fails the write before it, through the same clean-up).
        let dir = scratch("atomic-fail");
        let path = dir.join(SUMMARY_FILE);
        std::fs::create_dir_all(path.join("inside")).expect("create");
        assert!(write_atomic(&path, b"{}").is_err());
        assert!(!dir.join("summary.tmp").exists(), "a stray summary.tmp");
        assert!(path.join("inside").is_dir(), "the old entry was touched");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }

    #[test]
    fn rows_are_fixed_precision_lines() {
        let r = TrajectoryRow {
            t: 0.1,
            tick: 1,
            agent: "hunter-0".into(),
            role: "hunter",
            position: [1.0, 2.0, 3.0],
            velocity: [0.0; 3],
            attitude: [0.0; 3],
            thrust_n: 14.715,
            downwash_az: -0.5,
            status: UavStatus::Alive,
        };
        let mut s = String::new();
        format_row(&r, &mut s);
        assert_eq!(
            s,
            "0.100,1,hunter-0,hunter,1.000000,2.000000,3.000000,0.000000,0.000000,0.000000,\
             0.000000,0.000000,0.000000,14.715000,-0.500000,alive\n"
        );
        assert_eq!(s.split(',').count(), TRAJECTORY_HEADER.split(',').count());
    }

    #[test]
    fn obstacle_rows_leave_a_sphere_height_empty() {
        let cyl = ObstacleRow {
            t: 0.1,
            tick: 1,
            index: 0,
            kind: ObstacleKind::Cylinder { height_m: 10.0 },
            position: [2.5, 2.5, 0.0],
            radius_m: 0.5,
        };
        let sphere = ObstacleRow {
            index: 1,
            kind: ObstacleKind::Sphere,
            position: [1.0, -1.0, 4.0],
            ..cyl
        };
        let mut s = String::new();
        format_obstacle_row(&cyl, &mut s);
        format_obstacle_row(&sphere, &mut s);
        assert_eq!(
            s,
            "0.100,1,0,cylinder,2.500000,2.500000,0.000000,0.500000,10.000000\n\
             0.100,1,1,sphere,1.000000,-1.000000,4.000000,0.500000,\n"
        );
        for line in s.lines() {
            assert_eq!(line.split(',').count(), OBSTACLES_HEADER.split(',').count());
        }
    }

    #[test]
    fn vertex_rows_are_fixed_precision_lines() {
        let r = VertexRow {
            t: 0.1,
            tick: 1,
            agent: "hunter-2".into(),
            vertex: [1.0, -2.5, 0.75],
            distance_m: 0.0123456789,
        };
        let mut s = String::new();
        format_vertex_row(&r, &mut s);
        assert_eq!(s, "0.100,1,hunter-2,1.000000,-2.500000,0.750000,0.012346\n");
        assert_eq!(s.split(',').count(), VERTICES_HEADER.split(',').count());
    }

    #[test]
    fn the_recorder_writes_vertices_on_the_ticks_of_the_trajectory() {
        let dir = scratch("recorder-vertices");
        let mut rec = Recorder::create(&dir, RunClock::start()).expect("create");
        let uav = |tick: u64| TrajectoryRow {
            t: tick as f64 * 0.1,
            tick,
            agent: "hunter-0".into(),
            role: "hunter",
            position: [0.0; 3],
            velocity: [0.0; 3],
            attitude: [0.0; 3],
            thrust_n: 0.0,
            downwash_az: 0.0,
            status: UavStatus::Alive,
        };
        let vertex = VertexRow {
            t: 0.1,
            tick: 1,
            agent: "hunter-0".into(),
            vertex: [0.0, 0.0, 1.0],
            distance_m: 1.0,
        };
        // Tick 0: no formation yet; tick 1: one judged; a tick without UAVs writes nothing.
        rec.rows(&TickRecords {
            trajectory: vec![uav(0)],
            ..TickRecords::default()
        })
        .expect("tick 0");
        rec.rows(&TickRecords {
            trajectory: vec![uav(1)],
            obstacles: Vec::new(),
            vertices: vec![vertex.clone()],
        })
        .expect("tick 1");
        rec.rows(&TickRecords {
            vertices: vec![vertex],
            ..TickRecords::default()
        })
        .expect("no UAVs");
        rec.finish().expect("finish");
        let text = std::fs::read_to_string(dir.join(VERTICES_FILE)).expect("read");
        assert_eq!(
            text,
            format!("{VERTICES_HEADER}\n0.100,1,hunter-0,0.000000,0.000000,1.000000,1.000000\n")
        );
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
