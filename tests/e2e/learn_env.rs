//! The learn-to-hunt environment (`swarmhunt.env`, docs/guide/12-learning-to-hunt.md): the
//! compiled part built by maturin from PyPI into a venv of its own, the package's Python sources
//! and the wheel of the compiled part installed, and its pytest suite (agents/python/tests) run against this build's `swarmhunt`
//! binary; a failing suite fails the test with pytest's report.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::needs::{Tool, have};
use crate::support::swarmhunt;

/// PyPI pins of the environment's stack (the versions the docs name).
const PACKAGES: &[&str] = &[
    "maturin==1.16.*",
    "pettingzoo==1.27.*",
    "gymnasium==1.4.*",
    "numpy>=1.24",
    "pytest>=8",
    "iceoryx2==0.10.*",
];

/// The build and the suite together, on a loaded 2-core machine: a cold build of the extension
/// is most of it, and it compiles zenoh too since `shared` depends on it.
const LIMIT: Duration = Duration::from_secs(2100);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `cmd` to the end (killed at `deadline`); its output, or what went wrong.
fn run(cmd: &mut Command, what: &str, deadline: Instant) -> Result<String, String> {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("{what}: {e}"))?;
    // Read both pipes on threads so a chatty build cannot fill one and stall.
    let take = |r: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            if let Some(mut r) = r {
                let _ = r.read_to_string(&mut s);
            }
            s
        })
    };
    let out = take(child.stdout.take().map(|s| Box::new(s) as _));
    let err = take(child.stderr.take().map(|s| Box::new(s) as _));
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| format!("{what}: {e}"))? {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("{what}: still running at the deadline, killed"));
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let (out, err) = (
        out.join().unwrap_or_default(),
        err.join().unwrap_or_default(),
    );
    if status.success() {
        Ok(out)
    } else {
        Err(format!("{what} failed ({status}):\n{out}\n{err}"))
    }
}

/// The venv (kept under target/tmp between runs) with the stack from PyPI and the package
/// built from this checkout.
fn venv_with_the_extension(deadline: Instant) -> Result<PathBuf, String> {
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let dir = tmp.join("learn-venv");
    let py = dir.join("bin").join("python");
    if !py.exists() {
        run(
            Command::new("python3").args(["-m", "venv"]).arg(&dir),
            "python3 -m venv",
            deadline,
        )?;
    }
    run(
        Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(PACKAGES),
        "pip install the environment's stack",
        deadline,
    )?;
    // A target folder of its own: `cargo test` may hold the workspace's while the tests run,
    // and the extension is its own workspace (agents/python/native/Cargo.toml). Kept between
    // runs, so a second run only relinks what changed. The dev profile, as the workspace's.
    let wheels = tmp.join("learn-wheels");
    let _ = std::fs::remove_dir_all(&wheels);
    let maturin = dir.join("bin").join("maturin");
    run(
        Command::new(&maturin)
            .args(["build", "--profile", "dev", "--quiet", "-m"])
            .arg(repo().join("agents/python/native/Cargo.toml"))
            .arg("--out")
            .arg(&wheels)
            .args(["--interpreter"])
            .arg(&py)
            .env("CARGO_TARGET_DIR", tmp.join("learn-native-target")),
        "maturin build agents/python/native",
        deadline,
    )?;
    // The Python sources (the pure-Python distribution), then the compiled module into them.
    let package = repo().join("agents/python");
    run(
        pip_reinstall(&py).arg(&package),
        "pip install agents/python",
        deadline,
    )?;
    let wheel = std::fs::read_dir(&wheels)
        .map_err(|e| format!("{}: {e}", wheels.display()))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .ok_or("maturin build left no wheel")?;
    run(
        pip_reinstall(&py).arg(&wheel),
        "pip install the wheel",
        deadline,
    )?;
    Ok(py)
}

/// PettingZoo's API and seed tests for scenario2, a clutter family and a 20-hunter team,
/// Gymnasium's `check_env` of the one-hunter wrapper, the built-in hunters' episode equal to
/// `swarmhunt run --transport inproc` row for row, the same observations from two processes,
/// and bad arguments named: agents/python/tests/test_env.py.
#[test]
fn the_learn_to_hunt_environment_passes_its_pytest_suite() {
    if !have(Tool::Python) {
        return;
    }
    let deadline = Instant::now() + LIMIT;
    let py = venv_with_the_extension(deadline).unwrap_or_else(|e| panic!("{e}"));
    let tests = repo().join("agents/python/tests");
    // From a folder with no `swarmhunt/` in it: the installed package is the one tested.
    let cwd = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let report = run(
        Command::new(&py)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(&tests)
            .current_dir(cwd)
            .env("SWARMHUNT_BIN", swarmhunt()),
        "pytest agents/python/tests",
        deadline,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    // pytest's last line ("37 passed, 3 warnings in 9.1s"), for the test log.
    println!("pytest: {}", report.lines().last().unwrap_or_default());
    assert!(report.contains("passed"), "{report}");
    assert!(!report.contains("skipped"), "a test was skipped:\n{report}");
}

/// `pip install` into the venv of `py`, over whatever an earlier run installed, without touching
/// the dependencies the venv already has.
fn pip_reinstall(py: &Path) -> Command {
    let mut pip = Command::new(py);
    pip.args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
        "--no-deps",
        "--force-reinstall",
    ]);
    pip
}
