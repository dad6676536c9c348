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

/// `runs/<name>-<UTC time>/` under the current directory.
pub fn default_run_dir(name: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    PathBuf::from("runs").join(format!(
        "{name}-{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    ))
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
}
