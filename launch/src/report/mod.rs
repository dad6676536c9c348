//! `swarmhunt report`: pictures drawn from a run, batch or sweep folder after the fact, so
//! the simulator itself carries no viewer code. Each picture is written as PNG and SVG into
//! `report/` beside a `report.md` that shows them all.
//!
//! Modules: [`data`] reads a run folder (tolerating a cut-off last line), [`geometry`] the
//! formation vertices and distances, [`draw`] the plotting helpers and the embedded font,
//! [`run`], [`batch`] and [`sweep`] the three kinds of report.

pub mod batch;
pub mod data;
pub mod draw;
pub mod geometry;
pub mod run;
pub mod sweep;

use std::path::{Path, PathBuf};

/// The folder (inside the run or batch folder) the pictures go to.
pub const PICTURES_DIR: &str = "report";
/// The page that shows them.
pub const REPORT_FILE: &str = "report.md";

/// Why no report could be made. Each names the file and says why in one line.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The input is not something a report can be made of (exit 2).
    #[error("{}: {reason}", path.display())]
    BadInput { path: PathBuf, reason: String },
    /// Drawing or writing a picture failed (exit 1).
    #[error("{}: {reason}", path.display())]
    Write { path: PathBuf, reason: String },
}

impl From<swarmhunt_shared::runfolder::ReadError> for ReportError {
    fn from(e: swarmhunt_shared::runfolder::ReadError) -> Self {
        ReportError::BadInput {
            path: e.path,
            reason: e.reason.to_string(),
        }
    }
}

impl ReportError {
    pub(crate) fn bad(path: &Path, reason: impl Into<String>) -> Self {
        ReportError::BadInput {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    pub(crate) fn write(path: &Path, reason: impl std::fmt::Display) -> Self {
        ReportError::Write {
            path: path.to_path_buf(),
            reason: reason.to_string(),
        }
    }
}

/// What a report wrote.
#[derive(Debug, Clone)]
pub struct Written {
    /// report.md.
    pub page: PathBuf,
    /// Every picture file, PNG and SVG.
    pub pictures: Vec<PathBuf>,
    /// One line per run-folder file with malformed lines left out (of the pictures and of the
    /// replay alike): the command prints them, the report is still written.
    pub warnings: Vec<String>,
}

/// Writes the report of `dir`: a sweep folder if it holds sweep.json, a batch folder if it holds
/// batch.json, else a run folder (whose report comes with its replay.html, see
/// [`crate::replay`]).
pub fn report(dir: &Path) -> Result<Written, ReportError> {
    if !dir.is_dir() {
        return Err(ReportError::bad(dir, "not a folder"));
    }
    if dir.join(crate::sweep::JSON_FILE).is_file() {
        sweep::report(dir)
    } else if dir.join(crate::batch::JSON_FILE).is_file() {
        batch::report(dir)
    } else {
        // The pictures check the folder first (their errors name what is wrong with it).
        let written = run::report(dir)?;
        // The replay reads trajectory.csv and obstacles.csv as the pictures did: its warnings are
        // those already in `written`.
        crate::replay::write_replay(dir).map_err(|e| match e {
            crate::replay::ReplayError::BadInput { path, reason } => {
                ReportError::BadInput { path, reason }
            }
            crate::replay::ReplayError::Write { path, source } => ReportError::write(&path, source),
        })?;
        Ok(written)
    }
}

/// Creates `dir/report/` and returns it.
pub(crate) fn pictures_dir(dir: &Path) -> Result<PathBuf, ReportError> {
    let out = dir.join(PICTURES_DIR);
    std::fs::create_dir_all(&out).map_err(|e| ReportError::write(&out, e))?;
    Ok(out)
}

/// One section per picture in report.md: the PNG shown, the SVG linked (paths relative to the
/// page, so a folder can be moved).
pub(crate) fn picture_sections(md: &mut String, pictures: &[(String, [PathBuf; 2])]) {
    use std::fmt::Write as _;
    let rel = |p: &PathBuf| {
        format!(
            "{PICTURES_DIR}/{}",
            p.file_name().unwrap_or_default().to_string_lossy()
        )
    };
    for (title, [png, svg]) in pictures {
        let _ = writeln!(
            md,
            "## {title}\n\n![{title}]({})\n\n[SVG]({})\n",
            rel(png),
            rel(svg)
        );
    }
}

/// A Markdown table cell: no `|` or newline may break the row.
pub(crate) fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}
