//! The agent processes of a swarm: which binary each one is, how it is started, and how it is
//! stopped. Below both the swarm (which supervises them) and the hosts (which start them on
//! another machine): a process on another host comes in through [`RemoteProcess`], the seam the
//! hosts implement, so neither module needs the other's insides.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use nix::sys::signal::{Signal, kill, killpg};
use nix::unistd::Pid;
use swarmhunt_shared::clock::RunClock;
use swarmhunt_shared::{AgentId, runfolder};

/// How long children get to stop on their own before they are killed.
pub(crate) const STOP_GRACE: Duration = Duration::from_millis(1500);

/// The binary that runs `agent`.
fn binary(agent: AgentId) -> &'static str {
    match agent {
        AgentId::World => "swarmhunt-world",
        AgentId::Coordinator => "swarmhunt-coordinator",
        AgentId::Hunter(_) => "swarmhunt-hunter",
    }
}

/// The launcher's `agent` subcommand that runs `agent`.
fn subcommand(agent: AgentId) -> &'static str {
    match agent {
        AgentId::World => "world",
        AgentId::Coordinator => "coordinator",
        AgentId::Hunter(_) => "hunter",
    }
}

/// The version an agent's binary of this very build says (`--version`).
fn version(agent: AgentId) -> &'static str {
    match agent {
        AgentId::World => swarmhunt_world::VERSION,
        AgentId::Coordinator | AgentId::Hunter(_) => swarmhunt_agents::VERSION,
    }
}

/// Whether the agent binary `bin` beside the launcher is of the launcher's own build: it says
/// the version the launcher was compiled with. `cargo run --release` relinks only `swarmhunt`,
/// so the binaries an earlier `cargo build --workspace` left beside it can be older than the
/// code the launcher would run. Asked once per launcher process (a run's respawns and a
/// batch's runs ask no more), every kind's binary in `bin`'s folder at once (each answer is an
/// exec of a large binary, 2–3 ms); a binary of another build is said once, on stderr.
fn of_this_build(bin: &Path) -> bool {
    static ASKED: std::sync::Mutex<std::collections::BTreeMap<PathBuf, bool>> =
        std::sync::Mutex::new(std::collections::BTreeMap::new());
    let mut asked = ASKED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(&same) = asked.get(bin) {
        return same;
    }
    let folder = bin.parent().unwrap_or(Path::new("."));
    let kinds = [AgentId::World, AgentId::Coordinator, AgentId::Hunter(0)];
    let asking: Vec<(AgentId, PathBuf, Option<Child>)> = kinds
        .into_iter()
        .map(|kind| (folder.join(binary(kind)), kind))
        .filter(|(path, _)| path.exists() && !asked.contains_key(path))
        .map(|(path, kind)| {
            let child = Command::new(&path)
                .arg("--version")
                .stdin(Stdio::null())
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .ok();
            (kind, path, child)
        })
        .collect();
    for (kind, path, child) in asking {
        let expected = format!("{} {}", binary(kind), version(kind));
        let said = child
            .and_then(|c| c.wait_with_output().ok())
            .filter(|out| out.status.success())
            .map(|out| String::from_utf8_lossy(&out.stdout).trim().to_string());
        let same = said.as_deref() == Some(expected.as_str());
        if !same {
            tracing::warn!(
                "{} is not of this build (it says {:?}, this launcher's is {:?}): its agents \
                 run as `swarmhunt agent {}` instead; `cargo build --release --workspace` \
                 rebuilds it",
                path.display(),
                said.unwrap_or_else(|| "nothing".into()),
                expected,
                subcommand(kind),
            );
        }
        asked.insert(path, same);
    }
    asked.get(bin).copied().unwrap_or(false)
}

/// What every agent of one run is started with.
#[derive(Debug)]
pub(crate) struct Spawner<'a> {
    pub run_id: swarmhunt_shared::RunId,
    pub run_dir: &'a Path,
    /// The resolved scenario, encoded: each agent reads it from its stdin.
    pub scenario: Vec<u8>,
    /// The world's lockstep deadline (ms).
    pub deadline_ms: u64,
    /// The agents' low-latency wait (µs of spin before a sleep; 0: off).
    pub spin_us: u64,
    /// `--transport zenoh`: the run's Zenoh router, which every agent connects to; else
    /// iceoryx2.
    pub router: Option<String>,
    /// The run's clock: every agent gets its origin, so event wall times count from it.
    pub clock: RunClock,
    /// Also keep each agent's output in `<dir>/<agent>.log` (a host does: its files go back to
    /// the launcher's run folder, while its stderr stays on its own machine).
    pub log_dir: Option<&'a Path>,
    /// Agents run by a program of the user's own (`--agent`, `[agents]`): its words, and the
    /// join file it finds the run through.
    pub foreign: Foreign,
}

/// The programs of the user's own that run in agents' slots, and what they are handed.
#[derive(Debug, Clone, Default)]
pub(crate) struct Foreign {
    /// Each such agent's command, split into words.
    pub commands: std::collections::BTreeMap<AgentId, Vec<String>>,
    /// The run's join file (`join.json`): where its shared memory is, the scenario, the wire.
    pub join_file: PathBuf,
}

/// The environment variables a program of the user's own is started with.
pub mod env {
    /// The path of the run's join file (JSON: run id, iceoryx2 prefix and root, scenario, wire).
    pub const JOIN: &str = "SWARMHUNT_JOIN";
    /// Which agent it is: `hunter-<i>` or `coordinator`.
    pub const AGENT: &str = "SWARMHUNT_AGENT";
    /// `1` when a coordinator is restarted: it resumes from the hunters' states.
    pub const RESUME: &str = "SWARMHUNT_RESUME";
}

impl Spawner<'_> {
    /// The command that starts `agent`: its own binary beside this one, or — when only
    /// `swarmhunt` was built, as `cargo run` does — this binary's hidden `agent` subcommand,
    /// which runs the same library code.
    fn command(&self, agent: AgentId, resume: bool) -> anyhow::Result<Command> {
        if let Some(words) = self.foreign.commands.get(&agent) {
            return Ok(self.foreign_command(agent, words, resume));
        }
        let me = std::env::current_exe().context("cannot find the launcher's own executable")?;
        let beside = me.parent().map(|d| d.join(binary(agent)));
        let mut cmd = match beside {
            Some(bin) if bin.exists() && of_this_build(&bin) => Command::new(bin),
            _ => {
                let mut c = Command::new(&me);
                c.args(["agent", subcommand(agent)]);
                c
            }
        };
        // Set whatever the launcher's own environment says: the run's options decide.
        cmd.env(swarmhunt_shared::ipc::SPIN_ENV, self.spin_us.to_string());
        cmd.arg("--run-id")
            .arg(self.run_id.as_str())
            .arg("--run-dir")
            .arg(self.run_dir);
        if let Some(locator) = &self.router {
            cmd.arg("--zenoh").arg(locator);
        }
        let origin = self.clock.origin_ns().to_string();
        match agent {
            AgentId::World => {
                cmd.arg("--deadline-ms").arg(self.deadline_ms.to_string());
                cmd.arg("--origin-ns").arg(origin);
            }
            AgentId::Coordinator => {
                cmd.arg("--origin-ns").arg(origin);
                if resume {
                    cmd.arg("--resume");
                }
            }
            AgentId::Hunter(i) => {
                cmd.arg("--id").arg(i.to_string());
            }
        }
        cmd.stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        Ok(cmd)
    }

    /// A program of the user's own as `agent`: its words, run without a shell, told where the
    /// run is through the environment; its stdin is closed.
    fn foreign_command(&self, agent: AgentId, words: &[String], resume: bool) -> Command {
        let mut cmd = Command::new(&words[0]);
        cmd.args(&words[1..])
            .env(env::JOIN, &self.foreign.join_file)
            .env(env::AGENT, agent.to_string());
        if resume {
            cmd.env(env::RESUME, "1");
        }
        // Its output goes to a pipe, which Python would buffer by the block: unbuffered, what
        // it prints is in agents/<agent>.log as it happens, and not lost when it is killed.
        cmd.env("PYTHONUNBUFFERED", "1");
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        // Its own process group, signalled whole: a command that is a wrapper (`uv run`, a
        // shell script) does not leave the program it started flying when it is killed.
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        cmd
    }

    /// Where `agent`'s output is kept besides the launcher's stderr: a host keeps every
    /// agent's, the launcher a program of the user's own's (`agents/<agent>.log`), whose
    /// output is the one record of what it did.
    fn log_of(&self, agent: AgentId) -> Option<PathBuf> {
        match self.log_dir {
            Some(d) => Some(d.join(format!("{agent}.log"))),
            None if self.foreign.commands.contains_key(&agent) => {
                let dir = self.run_dir.join(runfolder::AGENTS_DIR);
                let _ = std::fs::create_dir_all(&dir);
                Some(dir.join(format!("{agent}.log")))
            }
            None => None,
        }
    }

    /// Starts `agent`, hands it the scenario and relays its output.
    pub fn spawn(&self, agent: AgentId, resume: bool) -> anyhow::Result<Running> {
        let mut child = self
            .command(agent, resume)?
            .spawn()
            .with_context(|| format!("cannot start {agent}"))?;
        if let Some(mut stdin) = child.stdin.take() {
            // The resolved scenario, one encoded message; closing stdin ends it.
            stdin
                .write_all(&self.scenario)
                .with_context(|| format!("cannot send the scenario to {agent}"))?;
        }
        let log = self.log_of(agent);
        if let Some(out) = child.stdout.take() {
            relay(agent.to_string(), out, log.clone());
        }
        if let Some(err) = child.stderr.take() {
            relay(agent.to_string(), err, log);
        }
        let child = if self.foreign.commands.contains_key(&agent) {
            Proc::Group(child)
        } else {
            Proc::Local(child)
        };
        Ok(Running {
            agent,
            child,
            status: None,
            handled: false,
            started: std::time::Instant::now(),
        })
    }
}

/// The file `program` names as a command would find it: a path (with a `/`) as it is, a bare
/// name on `PATH`; it must be an executable file.
pub(crate) fn find_program(program: &str) -> Result<PathBuf, String> {
    use std::os::unix::fs::PermissionsExt as _;
    let runnable = |p: &Path| {
        std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
    };
    if program.contains('/') {
        let path = PathBuf::from(program);
        return match std::fs::metadata(&path) {
            Err(e) => Err(format!("{e}")),
            Ok(_) if !runnable(&path) => Err("not an executable file".into()),
            Ok(_) => Ok(path),
        };
    }
    let paths = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&paths)
        .map(|d| d.join(program))
        .find(|p| runnable(p))
        .ok_or_else(|| "not found on PATH".to_string())
}

/// An agent's process: a child of this process, or a hunter's on another host.
#[derive(Debug)]
pub(crate) enum Proc {
    Local(Child),
    /// A child that leads its own process group (a program of the user's own): signals go to
    /// the whole group.
    Group(Child),
    Remote(Box<dyn RemoteProcess>),
}

/// An agent process that another host started and watches for the launcher (`hosts::remote`
/// implements it over Zenoh): what the supervisor does with any of its children.
pub(crate) trait RemoteProcess: std::fmt::Debug + Send {
    /// Its process id on its host.
    fn id(&self) -> u32;
    /// SIGKILL, and its status once its host has seen it end.
    fn kill_and_wait(&mut self) -> ExitStatus;
    /// SIGTERM (the only other signal that reaches another host).
    fn terminate(&self);
    /// Its exit status, if it has ended.
    fn try_wait(&mut self) -> Option<ExitStatus>;
}

/// One running agent process.
#[derive(Debug)]
pub(crate) struct Running {
    pub agent: AgentId,
    pub child: Proc,
    pub status: Option<ExitStatus>,
    /// Its death has been dealt with.
    pub handled: bool,
    /// When it was started (how long it lived, when it dies).
    pub started: std::time::Instant,
}

impl Running {
    /// A process on another host, started there.
    pub fn remote(agent: AgentId, child: Box<dyn RemoteProcess>) -> Self {
        Self {
            agent,
            child: Proc::Remote(child),
            status: None,
            handled: false,
            started: Instant::now(),
        }
    }

    pub fn pid(&self) -> u32 {
        match &self.child {
            Proc::Local(c) | Proc::Group(c) => c.id(),
            Proc::Remote(c) => c.id(),
        }
    }

    /// SIGKILL now, and wait for it.
    pub fn kill_now(&mut self) {
        self.status = match &mut self.child {
            Proc::Local(c) => {
                let _ = c.kill();
                c.wait().ok()
            }
            Proc::Group(c) => {
                let _ = killpg(Pid::from_raw(c.id() as i32), Signal::SIGKILL);
                c.wait().ok()
            }
            Proc::Remote(c) => Some(c.kill_and_wait()),
        };
    }

    pub fn signal(&self, sig: Signal) {
        if self.status.is_some() {
            return;
        }
        match &self.child {
            Proc::Local(c) => {
                let _ = kill(Pid::from_raw(c.id() as i32), sig);
            }
            Proc::Group(c) => {
                let _ = killpg(Pid::from_raw(c.id() as i32), sig);
            }
            Proc::Remote(c) if sig == Signal::SIGTERM => c.terminate(),
            Proc::Remote(_) => tracing::warn!("only SIGTERM and SIGKILL reach another host"),
        }
    }

    /// Its exit status, if it has ended.
    fn try_wait(&mut self) -> Option<ExitStatus> {
        match &mut self.child {
            Proc::Local(c) | Proc::Group(c) => c.try_wait().ok().flatten(),
            Proc::Remote(c) => c.try_wait(),
        }
    }
}

/// Relays a child's output, line by line, with its name in front; and appends it to `log`.
fn relay(name: String, stream: impl std::io::Read + Send + 'static, log: Option<PathBuf>) {
    let mut file = log.and_then(|p| {
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&p)
            .map_err(|e| tracing::warn!("cannot keep {name}'s output in {}: {e}", p.display()))
            .ok()
    });
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines().map_while(Result::ok) {
            let _ = writeln!(std::io::stderr(), "[{name}] {line}");
            if let Some(f) = file.as_mut() {
                let _ = writeln!(f, "{line}");
            }
        }
    });
}

/// Notes the exit status of every child that has ended.
pub(crate) fn reap(children: &mut [Running]) {
    for r in children.iter_mut().filter(|r| r.status.is_none()) {
        if let Some(s) = r.try_wait() {
            r.status = Some(s);
        }
    }
}

/// Waits up to `limit` for every child to end on its own.
pub(crate) fn wait_all(children: &mut [Running], limit: Duration) {
    let start = Instant::now();
    while start.elapsed() < limit {
        reap(children);
        if children.iter().all(|r| r.status.is_some()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Asks every child to stop, waits up to the grace period, then kills what is left.
pub(crate) fn stop_all(children: &mut [Running]) {
    children.iter().for_each(|r| r.signal(Signal::SIGTERM));
    wait_all(children, STOP_GRACE);
    for r in children.iter_mut().filter(|r| r.status.is_none()) {
        r.kill_now();
    }
}

/// pids.json: the launcher's and every child's process id.
pub(crate) fn write_pids(dir: &Path, children: &[Running]) -> anyhow::Result<()> {
    let mut pids = serde_json::Map::new();
    pids.insert("launcher".into(), std::process::id().into());
    for r in children {
        pids.insert(r.agent.to_string(), r.pid().into());
    }
    runfolder::write_json(dir, runfolder::PIDS_FILE, &pids).context("cannot write pids.json")
}
