//! System tools some tests need beyond Rust: Chromium, Slurm, network namespaces, Python. Where one is
//! missing the test is skipped with a one-line notice that names the tool and how to get it,
//! and the run's last line lists every skip — unless `SWARMHUNT_REQUIRE_ALL=1` (as `.ci/run`
//! sets), where a missing tool fails the test instead, so CI runs every test.

use std::io::Write as _;
use std::process::{Command, Stdio};
use std::sync::Mutex;

/// The environment variable that turns a missing tool from a skip into a failure.
pub const REQUIRE_ALL: &str = "SWARMHUNT_REQUIRE_ALL";

/// A tool some tests need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    /// Headless Chromium: the replay tests open replay.html in it.
    Chromium,
    /// Slurm's daemons and clients with munge, and root to start them: the Slurm test runs a
    /// one-node cluster of its own.
    Slurm,
    /// Network namespaces (iproute2's `ip`, and root): the tests across hosts.
    NetworkNamespaces,
    /// Python 3.11 or later with venv and pip: the tests of agents in Python make a venv and
    /// install the real `iceoryx2` from PyPI into it.
    Python,
}

impl Tool {
    fn name(self) -> &'static str {
        match self {
            Tool::Chromium => "Chromium",
            Tool::Slurm => "Slurm",
            Tool::NetworkNamespaces => "network namespaces",
            Tool::Python => "Python 3.11+ with venv and pip",
        }
    }

    fn install(self) -> &'static str {
        match self {
            Tool::Chromium => "apt-get install -y chromium",
            Tool::Slurm => "apt-get install -y slurm-wlm munge, and run the tests as root",
            Tool::NetworkNamespaces => "apt-get install -y iproute2, and run the tests as root",
            Tool::Python => "apt-get install -y python3 python3-venv python3-pip",
        }
    }

    /// What of the tool is missing here, if anything.
    fn missing(self) -> Option<String> {
        let missing_commands = |commands: &[&str]| {
            let gone: Vec<&str> = commands.iter().copied().filter(|c| !on_path(c)).collect();
            (!gone.is_empty()).then(|| format!("`{}` not found", gone.join("`, `")))
        };
        match self {
            Tool::Chromium => (chromium().is_none()).then(|| "`chromium` not found".to_string()),
            Tool::Slurm => {
                missing_commands(&["munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo"])
                    .or_else(not_root)
            }
            Tool::NetworkNamespaces => missing_commands(&["ip"]).or_else(not_root),
            Tool::Python => missing_commands(&["python3"]).or_else(python_lacks),
        }
    }
}

/// Chromium's executable on PATH.
pub fn chromium() -> Option<std::path::PathBuf> {
    let paths = std::env::var_os("PATH")?;
    std::env::split_paths(&paths)
        .flat_map(|d| [d.join("chromium"), d.join("chromium-browser")])
        .find(|p| p.is_file())
}

fn on_path(command: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {command}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// What the `python3` on PATH lacks of what the Python tests need: 3.11 (tomllib), venv with
/// ensurepip (Debian splits it into python3-venv).
fn python_lacks() -> Option<String> {
    let probe = "import sys, venv, ensurepip, tomllib; assert sys.version_info >= (3, 11)";
    let ok = Command::new("python3")
        .args(["-c", probe])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    (!ok).then(|| "python3 is older than 3.11 or has no venv/ensurepip".to_string())
}

fn not_root() -> Option<String> {
    use std::os::unix::fs::MetadataExt as _;
    let root = std::fs::metadata("/proc/self").is_ok_and(|m| m.uid() == 0);
    (!root).then(|| "not root".to_string())
}

/// What to do with a test whose tool has `missing` (if anything is).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    Run,
    /// Skip, with this notice.
    Skip(String),
    /// Fail, with this message.
    Fail(String),
}

/// The verdict for `test`, which needs `tool`, of which `missing` is missing.
pub fn verdict(test: &str, tool: Tool, missing: Option<String>, require_all: bool) -> Verdict {
    let Some(what) = missing else {
        return Verdict::Run;
    };
    let line = format!("{test} needs {} ({what}): {}", tool.name(), tool.install());
    if require_all {
        Verdict::Fail(format!("{line}; {REQUIRE_ALL}=1 makes this a failure"))
    } else {
        Verdict::Skip(format!("skipped: {line}"))
    }
}

/// The tests skipped in this run, for the line at its end.
static SKIPPED: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Whether the running test can run here: `tool` is there. If not, the test is skipped with a
/// notice on stderr, or — with `SWARMHUNT_REQUIRE_ALL=1` — fails naming the tool.
pub fn have(tool: Tool) -> bool {
    // The harness runs each test on a thread named after it.
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("a test");
    let require_all = std::env::var(REQUIRE_ALL).is_ok_and(|v| v == "1");
    match verdict(test, tool, tool.missing(), require_all) {
        Verdict::Run => true,
        Verdict::Fail(message) => panic!("{message}"),
        Verdict::Skip(notice) => {
            // Straight to stderr: the test harness shows a passing test's own output only
            // with --nocapture, and a skip should be seen.
            let _ = writeln!(std::io::stderr(), "{notice}");
            SKIPPED
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(format!("{test} ({})", tool.name()));
            false
        }
    }
}

/// The line at the end of the run: every test skipped and for want of what. Run as the test
/// binary exits (after the harness's own summary), since the harness has no hook there.
#[ctor::dtor]
#[allow(unsafe_code)]
unsafe fn say_what_was_skipped() {
    let skipped = SKIPPED.lock().unwrap_or_else(|p| p.into_inner());
    if !skipped.is_empty() {
        let _ = writeln!(
            std::io::stderr(),
            "{} test(s) skipped for want of a system tool: {}",
            skipped.len(),
            skipped.join(", ")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// This very binary, run for the replay test with no Chromium on its PATH: it skips, says
    /// so and lists the skip at the end; with `SWARMHUNT_REQUIRE_ALL=1` it fails naming Chromium.
    #[test]
    fn a_test_without_its_tool_is_skipped_and_said_or_fails_when_all_are_required() {
        let test = "replay::replay_of_scenario2_plays_in_headless_chromium";
        let run = |require_all: &str| {
            Command::new(std::env::current_exe().expect("this test binary"))
                .args(["--exact", test])
                .env("PATH", "/nonexistent")
                .env(REQUIRE_ALL, require_all)
                .stdin(Stdio::null())
                .output()
                .expect("run the test binary")
        };
        let skipped = run("0");
        let err = String::from_utf8_lossy(&skipped.stderr);
        assert!(skipped.status.success(), "{err}");
        assert!(
            err.contains(&format!("skipped: {test} needs Chromium")),
            "{err}"
        );
        assert_eq!(
            err.lines().last(),
            Some(
                format!("1 test(s) skipped for want of a system tool: {test} (Chromium)").as_str()
            ),
            "{err}"
        );
        let failed = run("1");
        let out = String::from_utf8_lossy(&failed.stdout);
        assert!(!failed.status.success(), "{out}");
        assert!(
            out.contains("needs Chromium") && out.contains(REQUIRE_ALL),
            "{out}"
        );
    }

    #[test]
    fn a_missing_tool_skips_with_a_notice_or_fails_when_all_are_required() {
        let missing = Some("`chromium` not found".to_string());
        assert_eq!(verdict("replay", Tool::Chromium, None, true), Verdict::Run);
        assert_eq!(verdict("replay", Tool::Chromium, None, false), Verdict::Run);
        let Verdict::Skip(notice) = verdict("replay", Tool::Chromium, missing.clone(), false)
        else {
            panic!("not a skip");
        };
        assert!(
            notice.starts_with("skipped: replay needs Chromium")
                && notice.contains("apt-get install -y chromium")
                && !notice.contains('\n'),
            "{notice}"
        );
        let Verdict::Fail(message) = verdict("replay", Tool::Chromium, missing, true) else {
            panic!("not a failure");
        };
        assert!(
            message.contains("Chromium") && message.contains(REQUIRE_ALL),
            "{message}"
        );
    }
}
