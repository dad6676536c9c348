//! The text of a run's report.md: the header with the replay link, the summary table, one
//! section per picture, and the notes on what the distance and latency pictures show.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::Scene;
use super::distance::distance_note;
use crate::report::cell;

/// summary.json as table rows: each scalar, and each scalar one level down as `key.sub`
/// (per-UAV maps deeper than that are left to the file).
fn summary_rows(summary: &serde_json::Value) -> Vec<(String, String)> {
    let show = |v: &serde_json::Value| -> Option<String> {
        match v {
            serde_json::Value::Null => Some("–".into()),
            serde_json::Value::Bool(b) => Some(b.to_string()),
            serde_json::Value::Number(n) => Some(match n.as_f64() {
                Some(f) if n.is_f64() => format!("{f:.3}"),
                _ => n.to_string(),
            }),
            serde_json::Value::String(s) => Some(s.clone()),
            _ => None,
        }
    };
    let mut rows = Vec::new();
    if let Some(map) = summary.as_object() {
        for (k, v) in map {
            if let Some(text) = show(v) {
                rows.push((k.clone(), text));
            } else if let Some(sub) = v.as_object() {
                for (k2, v2) in sub {
                    if let Some(text) = show(v2) {
                        rows.push((format!("{k}.{k2}"), text));
                    }
                }
            }
        }
    }
    rows
}

/// report.md for the run: everything the pictures do not show, and the pictures.
pub(super) fn markdown(
    scene: &Scene<'_>,
    pictures: &[(String, [PathBuf; 2])],
    dir: &Path,
) -> String {
    let run = scene.run;
    let mut md = String::new();
    let _ = writeln!(md, "# Run report: {}\n", run.name);
    let _ = writeln!(
        md,
        "Drawn by `swarmhunt report` from the run folder `{}`: {} hunter(s), {:.1} s simulated.\n",
        dir.display(),
        scene.hunters,
        run.end_time_s()
    );
    // `report` writes the replay right after this page.
    let _ = writeln!(
        md,
        "[Replay in 3D]({}) — open it in a browser (offline, one file).\n",
        crate::replay::REPLAY_FILE
    );
    if run.skipped_lines > 0 {
        let _ = writeln!(
            md,
            "*{} line(s) of trajectory.csv / obstacles.csv / vertices.csv were cut off or unreadable (a killed world) and are left out.*\n",
            run.skipped_lines
        );
    }
    md.push_str("## Summary\n\n");
    match &run.summary {
        Some(s) => {
            md.push_str("| metric | value |\n|---|---|\n");
            for (k, v) in summary_rows(s) {
                let _ = writeln!(md, "| {} | {} |", cell(&k), cell(&v));
            }
        }
        None => md.push_str("No summary.json (the run did not finish writing it).\n"),
    }
    md.push('\n');
    crate::report::picture_sections(&mut md, pictures);
    md.push_str(distance_note(run.judged.is_some()));
    if run.latency.is_some() {
        md.push_str(
            "The latency CDF joins the percentiles latency.json keeps (p50, p90, p99, p99.9, max); \
             between them it is an interpolation, not the measured distribution.\n",
        );
    } else {
        md.push_str("No latency.json in this run folder: no latency picture.\n");
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_rows_go_one_level_down() {
        let s = serde_json::json!({"captured": true, "capture_time_s": 12.5,
            "downwash": {"exposure_s": 0.0, "max": {"hunter-0": 1.0}}, "hunters": 4});
        let rows = summary_rows(&s);
        assert!(rows.contains(&("captured".into(), "true".into())));
        assert!(rows.contains(&("capture_time_s".into(), "12.500".into())));
        assert!(rows.contains(&("downwash.exposure_s".into(), "0.000".into())));
        assert!(rows.contains(&("hunters".into(), "4".into())));
        assert!(!rows.iter().any(|(k, _)| k.starts_with("downwash.max")));
    }
}
