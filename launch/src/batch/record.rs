//! One seed's result: what progress.jsonl stores and batch.csv shows.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use swarmhunt_world::metrics::CollisionCounts;

use crate::summary::Summary;

/// A run with more downwash exposure than this (s) is a failure (SPEC §12).
pub const MAX_EXPOSURE_S: f64 = 0.5;

/// The columns of batch.csv. Wall time is the only one that is not deterministic: it is last,
/// so a comparison can cut it off.
pub const CSV_HEADER: &str = "seed,success,captured,capture_time_s,collisions_hunter_hunter,\
collisions_hunter_target,collisions_hunter_obstacle,collisions_hunter_ground,collisions_target,\
collisions_downed_obstacle,min_separation_m,min_obstacle_clearance_m,exposure_s,path_length_m,wall_time_s";

/// The figures of one finished run that the batch keeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedMetrics {
    pub captured: bool,
    pub capture_time_s: Option<f64>,
    pub collisions: CollisionCounts,
    /// `None` only if it was not finite (nothing to measure).
    pub min_separation_m: Option<f64>,
    pub min_obstacle_clearance_m: Option<f64>,
    pub exposure_s: f64,
    pub path_length_m: f64,
}

/// One seed's result, as progress.jsonl stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedRecord {
    pub seed: u64,
    pub success: bool,
    /// Why it failed: `not captured`, `hunter collision`, `exposure 0.73 s`, `error: ...`.
    pub reasons: Vec<String>,
    /// `None` when the run errored.
    pub metrics: Option<SeedMetrics>,
    /// Wall time of the run when it first ran (a resume keeps it).
    pub wall_time_s: f64,
}

impl SeedRecord {
    pub fn from_summary(seed: u64, s: &Summary) -> Self {
        let m = &s.metrics;
        let metrics = SeedMetrics {
            captured: m.captured,
            capture_time_s: m.capture_time_s,
            collisions: m.collisions_by_kind,
            min_separation_m: Some(m.min_separation_m).filter(|v| v.is_finite()),
            min_obstacle_clearance_m: m.min_obstacle_clearance_m.filter(|v| v.is_finite()),
            exposure_s: m.downwash.exposure_s,
            path_length_m: m.path_length_m.total,
        };
        let mut reasons = Vec::new();
        if !metrics.captured {
            reasons.push("not captured".to_string());
        }
        if metrics.collisions.hunter() > 0 {
            reasons.push("hunter collision".to_string());
        }
        if metrics.exposure_s > MAX_EXPOSURE_S {
            reasons.push(format!("exposure {:.2} s", metrics.exposure_s));
        }
        Self {
            seed,
            success: reasons.is_empty(),
            reasons,
            metrics: Some(metrics),
            wall_time_s: s.wall_time_s,
        }
    }

    pub fn error(seed: u64, message: &str, wall_time_s: f64) -> Self {
        Self {
            seed,
            success: false,
            reasons: vec![format!("error: {message}")],
            metrics: None,
            wall_time_s,
        }
    }

    pub fn errored(&self) -> bool {
        self.metrics.is_none()
    }

    /// One line of batch.csv (no newline).
    pub fn csv_row(&self) -> String {
        let f3 = |v: f64| format!("{v:.3}");
        let o3 = |v: Option<f64>| v.map(f3).unwrap_or_default();
        let mut cols = vec![self.seed.to_string(), self.success.to_string()];
        match &self.metrics {
            Some(m) => {
                let c = &m.collisions;
                cols.extend([
                    m.captured.to_string(),
                    o3(m.capture_time_s),
                    c.hunter_hunter.to_string(),
                    c.hunter_target.to_string(),
                    c.hunter_obstacle.to_string(),
                    c.hunter_ground.to_string(),
                    c.target().to_string(),
                    c.downed_obstacle.to_string(),
                    o3(m.min_separation_m),
                    o3(m.min_obstacle_clearance_m),
                    f3(m.exposure_s),
                    f3(m.path_length_m),
                ]);
            }
            None => {
                cols.push("false".into());
                cols.extend(std::iter::repeat_n(String::new(), 11));
            }
        }
        cols.push(f3(self.wall_time_s));
        cols.join(",")
    }
}

/// batch.csv: the header and one row per record, in seed order (a `BTreeMap` is sorted).
pub fn csv(records: &BTreeMap<u64, SeedRecord>) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in records.values() {
        s.push_str(&r.csv_row());
        s.push('\n');
    }
    s
}
/// Round-trips a record through its progress.jsonl line. A fresh result goes through the same
/// text as a resumed one, so the two format identically in batch.csv whatever the float parser
/// does with the last digit.
pub(super) fn through_line(rec: &SeedRecord) -> anyhow::Result<(String, SeedRecord)> {
    let line = serde_json::to_string(rec)?;
    let back = serde_json::from_str(&line)?;
    Ok((line, back))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(seed: u64, captured: bool, exposure: f64, hh: u64) -> SeedRecord {
        let metrics = SeedMetrics {
            captured,
            capture_time_s: captured.then_some(12.25),
            collisions: CollisionCounts {
                hunter_hunter: hh,
                ..Default::default()
            },
            min_separation_m: Some(0.8),
            min_obstacle_clearance_m: None,
            exposure_s: exposure,
            path_length_m: 40.0,
        };
        let mut reasons = Vec::new();
        if !captured {
            reasons.push("not captured".into());
        }
        if hh > 0 {
            reasons.push("hunter collision".into());
        }
        if exposure > MAX_EXPOSURE_S {
            reasons.push(format!("exposure {exposure:.2} s"));
        }
        SeedRecord {
            seed,
            success: reasons.is_empty(),
            reasons,
            metrics: Some(metrics),
            wall_time_s: 1.5,
        }
    }

    #[test]
    fn csv_rows_are_sorted_and_fixed() {
        let mut m = BTreeMap::new();
        for r in [rec(3, true, 0.1, 0), rec(1, false, 0.73, 1)] {
            m.insert(r.seed, r);
        }
        m.insert(2, SeedRecord::error(2, "boom", 0.25));
        let text = csv(&m);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(
            lines[1],
            "1,false,false,,1,0,0,0,0,0,0.800,,0.730,40.000,1.500"
        );
        assert_eq!(lines[2], "2,false,false,,,,,,,,,,,,0.250");
        assert_eq!(
            lines[3],
            "3,true,true,12.250,0,0,0,0,0,0,0.800,,0.100,40.000,1.500"
        );
        let cols = CSV_HEADER.split(',').count();
        assert!(lines.iter().all(|l| l.split(',').count() == cols));
    }

    #[test]
    fn records_survive_their_line() {
        let r = rec(5, true, 0.123_456_789_012_345_6, 0);
        let (line, back) = through_line(&r).expect("round trip");
        assert!(!line.contains('\n'));
        // The same line always gives the same record (what a resume relies on)...
        assert_eq!(
            serde_json::from_str::<SeedRecord>(&line).expect("parse"),
            back
        );
        // ... and, to the precision of batch.csv, the record that was written.
        assert_eq!(back.csv_row(), r.csv_row());
    }
}
