//! trajectory.csv and obstacles.csv read back, by `swarmhunt report` and `swarmhunt replay`
//! alike: one reader and one rule, so the same file gets the same answer from both.
//!
//! The rule: a last line without its newline that does not parse was cut off by a killed writer
//! and is dropped silently; any other line that does not parse (bad text, wrong field count, a
//! number that is not one) is left out and counted, so the caller can say so and still draw the
//! rest. A file that is empty, or whose first line is not the header, is an error naming the file.

use std::path::{Path, PathBuf};

use super::{
    OBSTACLES_FILE, OBSTACLES_HEADER, ObstacleKind, ObstacleRow, TRAJECTORY_FILE,
    TRAJECTORY_HEADER, UavStatus,
};

/// Why a run-folder file could not be read at all.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Unreadable {
    #[error("missing (the run wrote no {0})")]
    Missing(&'static str),
    #[error("{0}")]
    Io(String),
    #[error("empty (no header)")]
    Empty,
    #[error("not a {file} (its first line is not the header `{header}`)")]
    NotHeader {
        file: &'static str,
        header: &'static str,
    },
    #[error("no rows")]
    NoRows,
}

/// A run-folder file that could not be read, in one line: the file, then why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {reason}", path.display())]
pub struct ReadError {
    pub path: PathBuf,
    pub reason: Unreadable,
}

/// The rows that parsed, and what was left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Rows<T> {
    pub rows: Vec<T>,
    /// Line numbers (1-based, the header is line 1) of the malformed lines left out.
    pub malformed: Vec<usize>,
    /// Whether a cut-off last line was dropped.
    pub cut_off: bool,
}

impl<T> Rows<T> {
    /// Every line left out, malformed or cut off.
    pub fn left_out(&self) -> usize {
        self.malformed.len() + usize::from(self.cut_off)
    }

    /// The one warning line about the malformed lines of `path`, if any (a cut-off last line
    /// is what a killed run leaves, and not worth one).
    pub fn warning(&self, path: &Path) -> Option<String> {
        let n = self.malformed.len();
        if n == 0 {
            return None;
        }
        let mut which: Vec<String> = self
            .malformed
            .iter()
            .take(3)
            .map(usize::to_string)
            .collect();
        if n > 3 {
            which.push("...".into());
        }
        let which = format!("line{} {}", if n == 1 { "" } else { "s" }, which.join(", "));
        Some(format!(
            "{}: {n} malformed line(s) left out ({which})",
            path.display()
        ))
    }
}

/// One row of trajectory.csv as the pictures and the replay need it, borrowing its names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRecord<'a> {
    pub t: f64,
    pub tick: u64,
    pub agent: &'a str,
    pub role: &'a str,
    pub position: [f64; 3],
    pub downwash_az: f64,
    pub status: UavStatus,
}

/// The bytes of `dir/name`; `Missing` names `what` the run should have written.
pub fn read_bytes(dir: &Path, name: &str, what: &'static str) -> Result<Vec<u8>, ReadError> {
    let path = dir.join(name);
    std::fs::read(&path).map_err(|e| ReadError {
        reason: if e.kind() == std::io::ErrorKind::NotFound {
            Unreadable::Missing(what)
        } else {
            Unreadable::Io(e.to_string())
        },
        path,
    })
}

/// Reads `dir`'s trajectory.csv; at least one row must parse.
pub fn read_trajectory<'a>(
    dir: &Path,
    bytes: &'a [u8],
) -> Result<Rows<TrajectoryRecord<'a>>, ReadError> {
    parse_trajectory(bytes).map_err(|reason| ReadError {
        path: dir.join(TRAJECTORY_FILE),
        reason,
    })
}

/// Reads `dir`'s obstacles.csv (no rows is no obstacles, not an error).
pub fn read_obstacles(dir: &Path, bytes: &[u8]) -> Result<Rows<ObstacleRow>, ReadError> {
    parse_obstacles(bytes).map_err(|reason| ReadError {
        path: dir.join(OBSTACLES_FILE),
        reason,
    })
}

const TRAJECTORY_COLUMNS: [&str; 9] = [
    "t",
    "tick",
    "agent",
    "role",
    "x",
    "y",
    "z",
    "downwash_az",
    "status",
];

pub fn parse_trajectory(bytes: &[u8]) -> Result<Rows<TrajectoryRecord<'_>>, Unreadable> {
    let rows = parse_rows(
        bytes,
        TRAJECTORY_FILE,
        TRAJECTORY_HEADER,
        &TRAJECTORY_COLUMNS,
        |f| {
            let num = |i: usize| number(f[i]);
            let status = match f[8] {
                "alive" => UavStatus::Alive,
                "failsafe" => UavStatus::Failsafe,
                "landed" => UavStatus::Landed,
                "crashed" => UavStatus::Crashed,
                _ => return None,
            };
            Some(TrajectoryRecord {
                t: num(0)?,
                tick: f[1].parse().ok()?,
                agent: f[2],
                role: f[3],
                position: [num(4)?, num(5)?, num(6)?],
                downwash_az: num(7)?,
                status,
            })
        },
    )?;
    if rows.rows.is_empty() {
        return Err(Unreadable::NoRows);
    }
    Ok(rows)
}

const OBSTACLE_COLUMNS: [&str; 9] = [
    "t", "tick", "obstacle", "kind", "x", "y", "z", "radius_m", "height_m",
];

pub fn parse_obstacles(bytes: &[u8]) -> Result<Rows<ObstacleRow>, Unreadable> {
    parse_rows(
        bytes,
        OBSTACLES_FILE,
        OBSTACLES_HEADER,
        &OBSTACLE_COLUMNS,
        |f| {
            let num = |i: usize| number(f[i]);
            let kind = match f[3] {
                "cylinder" => ObstacleKind::Cylinder { height_m: num(8)? },
                "sphere" => ObstacleKind::Sphere,
                _ => return None,
            };
            Some(ObstacleRow {
                t: num(0)?,
                tick: f[1].parse().ok()?,
                index: f[2].parse().ok()?,
                kind,
                position: [num(4)?, num(5)?, num(6)?],
                radius_m: num(7)?,
            })
        },
    )
}

/// A finite number, or nothing.
fn number(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// The rows of a CSV whose header holds `columns` (by name, so a column added later does not
/// break an older reader); `parse` gets each row's fields in the order of `columns`.
fn parse_rows<'a, T>(
    bytes: &'a [u8],
    file: &'static str,
    header: &'static str,
    columns: &[&str],
    parse: impl Fn(&[&'a str]) -> Option<T>,
) -> Result<Rows<T>, Unreadable> {
    let mut lines = bytes.split(|&b| b == b'\n');
    let not_header = Unreadable::NotHeader { file, header };
    let head = match lines.next() {
        Some([]) | None => return Err(Unreadable::Empty),
        Some(h) => std::str::from_utf8(h).map_err(|_| not_header.clone())?,
    };
    let names: Vec<&str> = head.trim_end_matches('\r').split(',').collect();
    let col: Vec<usize> = columns
        .iter()
        .map(|c| names.iter().position(|n| n == c))
        .collect::<Option<_>>()
        .ok_or(not_header)?;
    let lines: Vec<&[u8]> = lines.collect();
    let last = lines.len().saturating_sub(1);
    let mut out = Rows {
        rows: Vec::with_capacity(lines.len()),
        malformed: Vec::new(),
        cut_off: false,
    };
    let mut fields = Vec::with_capacity(columns.len());
    for (i, line) in lines.iter().enumerate() {
        let row = std::str::from_utf8(line).ok().and_then(|line| {
            let f: Vec<&str> = line.trim_end_matches('\r').split(',').collect();
            if f.len() != names.len() {
                return None;
            }
            fields.clear();
            fields.extend(col.iter().map(|&c| f[c]));
            parse(&fields)
        });
        match row {
            Some(r) => out.rows.push(r),
            // After the final newline: nothing.
            None if i == last && line.is_empty() => {}
            // A last line without its newline: cut off by a killed writer.
            None if i == last => out.cut_off = true,
            None => out.malformed.push(i + 2),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(tick: u64, agent: &str, x: f64) -> String {
        let role = if agent == "target" {
            "target"
        } else {
            "hunter"
        };
        format!(
            "{:.3},{tick},{agent},{role},{x:.6},0.000000,5.000000,0,0,0,0,0,0,14.7,-0.100000,alive\n",
            tick as f64 / 10.0
        )
    }

    fn trajectory(ticks: u64) -> String {
        let mut text = format!("{TRAJECTORY_HEADER}\n");
        for k in 0..ticks {
            text += &row(k, "hunter-0", k as f64);
            text += &row(k, "target", 0.0);
        }
        text
    }

    #[test]
    fn rows_parse_by_column_name() {
        let text = trajectory(2);
        let rows = parse_trajectory(text.as_bytes()).expect("parses");
        assert_eq!(rows.rows.len(), 4);
        assert_eq!(rows.left_out(), 0);
        let r = rows.rows[2];
        assert_eq!((r.tick, r.agent, r.role), (1, "hunter-0", "hunter"));
        assert_eq!(r.position, [1.0, 0.0, 5.0]);
        assert_eq!((r.downwash_az, r.status), (-0.1, UavStatus::Alive));
    }

    #[test]
    fn a_cut_off_last_line_is_dropped_without_a_warning() {
        let mut text = trajectory(2);
        text += "0.200,2,hunter-0,hun";
        let rows = parse_trajectory(text.as_bytes()).expect("parses");
        assert_eq!(rows.rows.len(), 4);
        assert!(rows.cut_off && rows.malformed.is_empty());
        assert_eq!(rows.warning(Path::new("trajectory.csv")), None);
        // A whole last line that only lacks its newline is kept.
        let text = trajectory(2);
        let rows = parse_trajectory(text.trim_end().as_bytes()).expect("parses");
        assert_eq!((rows.rows.len(), rows.cut_off), (4, false));
    }

    #[test]
    fn a_malformed_middle_line_is_left_out_and_named_in_one_warning() {
        let mut lines: Vec<String> = trajectory(3).lines().map(str::to_string).collect();
        lines[3] = "garbage".into();
        lines[5] = "0.200,2,hunter-0,hunter,\u{fffd}".into();
        let mut bytes = (lines.join("\n") + "\n").into_bytes();
        // A byte that is not UTF-8 in a row is that row's fault, not the file's.
        let at = bytes.len() - 3;
        bytes[at] = 0xff;
        let rows = parse_trajectory(&bytes).expect("the rest is read");
        assert_eq!(rows.malformed, vec![4, 6, 7]);
        assert_eq!(rows.rows.len(), 3);
        assert_eq!(
            rows.warning(Path::new("run/trajectory.csv")).as_deref(),
            Some("run/trajectory.csv: 3 malformed line(s) left out (lines 4, 6, 7)")
        );
    }

    /// The messages `report` and `replay` print (both format a [`ReadError`]).
    fn message(bytes: &[u8]) -> String {
        read_trajectory(Path::new("run"), bytes)
            .expect_err("refused")
            .to_string()
    }

    #[test]
    fn an_empty_file_and_random_bytes_are_one_line_each() {
        assert_eq!(message(b""), "run/trajectory.csv: empty (no header)");
        let junk: Vec<u8> = (0..4096u32)
            .map(|i| (i * 7919 % 251) as u8 | 0x80)
            .collect();
        let want = format!(
            "run/trajectory.csv: not a trajectory.csv (its first line is not the header `{TRAJECTORY_HEADER}`)"
        );
        assert_eq!(message(&junk), want);
        assert_eq!(message(b"a,b,c\n1,2,3\n"), want);
        assert_eq!(
            message(format!("{TRAJECTORY_HEADER}\n").as_bytes()),
            "run/trajectory.csv: no rows"
        );
    }

    #[test]
    fn obstacles_parse_both_kinds() {
        let text = format!(
            "{OBSTACLES_HEADER}\n\
             0.000,0,0,cylinder,1.000000,2.000000,0.000000,0.500000,10.000000\n\
             0.000,0,1,sphere,3.000000,4.000000,5.000000,0.400000,\n\
             0.100,1,1,sphe"
        );
        let rows = parse_obstacles(text.as_bytes()).expect("parses");
        assert_eq!(rows.rows.len(), 2);
        assert!(rows.cut_off);
        assert_eq!(rows.rows[0].kind, ObstacleKind::Cylinder { height_m: 10.0 });
        assert_eq!(rows.rows[1].kind, ObstacleKind::Sphere);
        assert_eq!(rows.rows[1].position, [3.0, 4.0, 5.0]);
        assert_eq!(
            parse_obstacles(format!("{OBSTACLES_HEADER}\n").as_bytes())
                .expect("no obstacles")
                .rows,
            vec![]
        );
    }
}
