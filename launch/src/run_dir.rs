//! A run folder from the launcher's side: where it goes by default, its static files, and what
//! a finished run hands back. Both engines (in process and multi-process) use it.

use std::path::{Path, PathBuf};

use anyhow::Context;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::runfolder;

use crate::summary::Summary;

/// What a finished run hands back.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub dir: PathBuf,
    pub summary: Summary,
}

/// Called after each tick with (tick, ticks in all): for progress bars.
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64);

/// Writes the run folder's static files: the resolved scenario.
pub fn prepare_run_folder(cfg: &Scenario, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create run folder {}", dir.display()))?;
    let path = dir.join(runfolder::SCENARIO_FILE);
    runfolder::write_atomic(&path, cfg.to_toml().as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// `runs/<name>-<UTC time>/` under the current directory, with `-2`, `-3`, … added when a run
/// of the same second already has that folder. The name is the scenario's, sanitised: it cannot
/// leave `runs/`.
pub fn default_run_dir(name: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    let stem = format!(
        "{}-{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        folder_name(name),
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    );
    let runs = PathBuf::from("runs");
    let mut dir = runs.join(&stem);
    for n in 2.. {
        if !dir.exists() {
            break;
        }
        dir = runs.join(format!("{stem}-{n}"));
    }
    dir
}

/// `name` as one safe path component: letters, digits, `-`, `_` and `.` kept, anything else
/// (a slash, `..`, a space) turned into `_`, no leading dot.
pub(crate) fn folder_name(name: &str) -> String {
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let safe = safe.trim_start_matches('.');
    if safe.is_empty() {
        "run".into()
    } else {
        safe.into()
    }
}

/// Makes `dir` ready for a new run: a run folder holds one run, so a folder with files in it is
/// refused, unless `force`, which clears it first — but only if it looks like a run folder (it
/// has a scenario.toml, events.jsonl or summary.json), so a mistyped `--out ~` loses nothing.
pub fn claim_run_folder(dir: &Path, force: bool) -> Result<(), String> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e.count(),
        Err(_) => return Ok(()),
    };
    if entries == 0 {
        return Ok(());
    }
    let looks_like_a_run = [
        runfolder::SCENARIO_FILE,
        runfolder::EVENTS_FILE,
        runfolder::SUMMARY_FILE,
    ]
    .iter()
    .any(|f| dir.join(f).exists());
    match (force, looks_like_a_run) {
        (false, _) => Err(format!(
            "--out {}: the folder is not empty (a run folder holds one run); pass --force to clear it, or choose another",
            dir.display()
        )),
        (true, false) => Err(format!(
            "--out {}: the folder is not empty and is not a run folder; not clearing it",
            dir.display()
        )),
        (true, true) => std::fs::remove_dir_all(dir)
            .map_err(|e| format!("--out {}: cannot clear it: {e}", dir.display())),
    }
}

/// Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm): a date for a
/// folder name does not justify a time-zone crate.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    #[test]
    fn dates() {
        assert_eq!(super::civil_from_days(0), (1970, 1, 1));
        assert_eq!(super::civil_from_days(20_437), (2025, 12, 15));
    }

    #[test]
    fn a_scenario_name_cannot_leave_the_runs_folder() {
        assert_eq!(super::folder_name("../../x"), "_.._x");
        assert_eq!(super::folder_name("a b/c"), "a_b_c");
        assert_eq!(super::folder_name("..."), "run");
        assert_eq!(super::folder_name("clutter-move03"), "clutter-move03");
    }
}
