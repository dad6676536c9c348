//! `replay.html`: one self-contained page per run folder that plays the run back in 3D (issue 12).
//!
//! Everything is drawn from the run folder after the run, so the simulator stays free of viewer
//! code. The page inlines three.js (vendored from npm under `launch/assets/replay/three/`, MIT)
//! and the run's data, so it opens offline from `file://` and can be mailed around as one file.
//!
//! The data are packed column-wise as little-endian typed arrays in base64 (positions agent-major,
//! so each trail is a zero-copy view the page hands to one line geometry): a 20-hunter, 200 s run
//! stays a few megabytes and the page allocates nothing per frame.

mod data;
mod timeline;

use std::path::{Path, PathBuf};

pub use data::{ReplayData, read_run};

/// The file written into the run folder.
pub const REPLAY_FILE: &str = "replay.html";

const TEMPLATE: &str = include_str!("../../assets/replay/replay.html");
const PAGE_JS: &str = include_str!("../../assets/replay/replay.js");
const THREE_CORE: &str = include_str!("../../assets/replay/three/three.core.min.js");
const THREE_MODULE: &str = include_str!("../../assets/replay/three/three.module.min.js");
const ORBIT_CONTROLS: &str = include_str!("../../assets/replay/three/OrbitControls.js");

/// Why a replay could not be written. Every variant names the file and the reason in one line.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The run folder or one of its files is missing or malformed (bad input).
    #[error("{}: {reason}", path.display())]
    BadInput { path: PathBuf, reason: String },
    /// Writing replay.html failed.
    #[error("{}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl From<swarmhunt_shared::runfolder::ReadError> for ReplayError {
    fn from(e: swarmhunt_shared::runfolder::ReadError) -> Self {
        ReplayError::BadInput {
            path: e.path,
            reason: e.reason.to_string(),
        }
    }
}

impl ReplayError {
    pub(crate) fn bad(path: &Path, reason: impl Into<String>) -> Self {
        ReplayError::BadInput {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }
}

/// What a replay wrote.
#[derive(Debug, Clone)]
pub struct Replayed {
    /// replay.html.
    pub path: PathBuf,
    /// One line per run-folder file with malformed lines left out of the page.
    pub warnings: Vec<String>,
}

/// Reads the run folder `run_dir` and writes `run_dir/replay.html`.
pub fn write_replay(run_dir: &Path) -> Result<Replayed, ReplayError> {
    let data = read_run(run_dir)?;
    let html = render(&data);
    let path = run_dir.join(REPLAY_FILE);
    // Whole file or nothing: a reader never sees half a page.
    let tmp = run_dir.join(".replay.html.tmp");
    std::fs::write(&tmp, html.as_bytes())
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|source| {
            let _ = std::fs::remove_file(&tmp);
            ReplayError::Write {
                path: path.clone(),
                source,
            }
        })?;
    Ok(Replayed {
        path,
        warnings: data.warnings,
    })
}

/// The page for `data`: the template with the scripts and the data inlined.
pub fn render(data: &ReplayData) -> String {
    // `</` inside a <script> element would end it; `<\/` means the same in JSON.
    let json = data.to_json().replace("</", "<\\/");
    TEMPLATE
        .replacen("/*@@THREE_CORE@@*/", THREE_CORE, 1)
        .replacen("/*@@THREE_MODULE@@*/", THREE_MODULE, 1)
        .replacen("/*@@ORBIT_CONTROLS@@*/", ORBIT_CONTROLS, 1)
        .replacen("/*@@REPLAY_JS@@*/", PAGE_JS, 1)
        .replacen("/*@@REPLAY_DATA@@*/", &json, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_template_has_each_slot_once_and_no_script_ends_early() {
        for slot in [
            "/*@@THREE_CORE@@*/",
            "/*@@THREE_MODULE@@*/",
            "/*@@ORBIT_CONTROLS@@*/",
            "/*@@REPLAY_JS@@*/",
            "/*@@REPLAY_DATA@@*/",
        ] {
            assert_eq!(TEMPLATE.matches(slot).count(), 1, "{slot}");
        }
        for (name, text) in [
            ("three.core", THREE_CORE),
            ("three.module", THREE_MODULE),
            ("OrbitControls", ORBIT_CONTROLS),
            ("replay.js", PAGE_JS),
        ] {
            assert!(!text.contains("</script"), "{name} would end its <script>");
        }
        // The page links the vendored modules by these import names.
        assert!(THREE_MODULE.contains("\"./three.core.min.js\""));
        assert!(ORBIT_CONTROLS.contains("from 'three'"));
    }
}
