//! A run's iceoryx2 namespace: its prefix and root, the config every process of the run builds
//! from them, its nodes, and the cleanup once every process has gone.

use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::name::RunId;
use crate::transport::TransportError;

/// Where a run's shared memory and files live: `/dev/shm/<prefix>*`, `<root>/`, and in the
/// runtime folder its lock and (on a host) its scratch folder. Every path is built from the
/// strict [`RunId`], so none leaves the runtime folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunIpc {
    pub run_id: RunId,
    pub hunters: usize,
}

impl RunIpc {
    pub fn new(run_id: &RunId, hunters: usize) -> Self {
        Self {
            run_id: run_id.clone(),
            hunters,
        }
    }

    /// Shared-memory file prefix. Short: root + prefix must stay under ~60 characters because
    /// listeners are Unix sockets named `<root>/<prefix><id>.event` (107-byte limit).
    pub fn prefix(&self) -> String {
        format!("sh_{}_", self.run_id)
    }

    /// `<runtime folder>/<run id>`: see [`runtime_dir`].
    pub fn root(&self) -> PathBuf {
        runtime_dir().join(self.run_id.as_str())
    }

    /// `<runtime folder>/<run id>.files`: a folder for the run's own files on a machine that is
    /// not the launcher's (a host's agents write their part of the run folder there). It goes
    /// with the rest of the run, so `swarmhunt clean` removes it after a host that died.
    pub fn scratch_dir(&self) -> PathBuf {
        runtime_dir().join(format!("{}.files", self.run_id))
    }

    /// Makes the scratch folder (mode 0700), empty.
    pub fn create_scratch_dir(&self) -> std::io::Result<PathBuf> {
        claim_runtime_dir()?;
        let dir = self.scratch_dir();
        remove_dir_if_there(&dir)?;
        std::fs::DirBuilder::new().mode(0o700).create(&dir)?;
        Ok(dir)
    }

    pub fn config(&self) -> Result<Config, TransportError> {
        let mut cfg = Config::default();
        cfg.global.prefix = FileName::new(self.prefix().as_bytes())
            .map_err(|e| TransportError::setup("prefix", e))?;
        let root = self.root();
        let root = root.to_string_lossy();
        cfg.global.set_root_path(
            &Path::new(root.as_bytes()).map_err(|e| TransportError::setup("root path", e))?,
        );
        // iceoryx2 looks for dead nodes (reading every node's details) each time a service is
        // opened and each time a node goes: at 20 hunters that is ~6,000 node reads and half the
        // CPU of a swarm's start. A run's root is its own, the launcher frees a dead agent's
        // resources before its successor starts (`clean_dead_nodes`), and the successor's own
        // node still looks once as it is made; the run's files go with the run.
        cfg.global.service.cleanup_dead_nodes_on_open = false;
        cfg.global.node.cleanup_dead_nodes_on_destruction = false;
        // Each subscriber keeps room for the connections of writers gone with samples still
        // unread: iceoryx2 makes room for 128, allocated and cleared as every subscriber is
        // made and scanned on every receive (a third of what the two lines above leave of a
        // 20-hunter start's CPU). No service of a run has more writers than the run has nodes,
        // so that many are room enough.
        cfg.defaults
            .publish_subscribe
            .subscriber_expired_connection_buffer = self.max_nodes();
        Ok(cfg)
    }

    /// Nodes per service: every agent, plus the launcher's monitor, the bridge between hosts and
    /// one spare (a respawned agent overlapping its dead predecessor, or a diagnostic tool). The bridge's
    /// stand-ins for agents on other hosts open no service.
    pub(crate) fn max_nodes(&self) -> usize {
        self.hunters + 5
    }

    /// Makes the run's root folder (mode 0700) inside the claimed runtime folder. Never
    /// `create_dir_all` a root by hand: on a fresh machine it would make the runtime folder
    /// world-readable, which every later claim then refuses.
    pub fn create_root(&self) -> std::io::Result<PathBuf> {
        claim_runtime_dir()?;
        let root = self.root();
        match std::fs::DirBuilder::new().mode(0o700).create(&root) {
            Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => Err(e),
            _ => Ok(root),
        }
    }

    /// Removes every shared-memory file, the root folder and the scratch folder of this run, and
    /// its lock file. Call only when no process of the run is alive (a live process would lose
    /// its resources), and hold the run's lock, or know that no one does.
    pub fn remove_all(&self) -> std::io::Result<usize> {
        let removed = self.remove_resources()?;
        // A launcher that still holds the lock keeps it (on the inode).
        let _ = std::fs::remove_file(self.lock_path());
        Ok(removed)
    }

    /// [`Self::remove_all`] but the lock file: what a new holder of the lock clears first.
    pub fn remove_resources(&self) -> std::io::Result<usize> {
        let mut removed = 0;
        for name in self.leftovers().0 {
            if std::fs::remove_file(std::path::Path::new("/dev/shm").join(name)).is_ok() {
                removed += 1;
            }
        }
        remove_dir_if_there(&self.root())?;
        remove_dir_if_there(&self.scratch_dir())?;
        Ok(removed)
    }

    /// Files of this run left in /dev/shm and whether the root folder exists.
    pub fn leftovers(&self) -> (Vec<String>, bool) {
        let prefix = self.prefix();
        let files = std::fs::read_dir("/dev/shm")
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().to_string())
                    .filter(|n| n.starts_with(&prefix))
                    .collect()
            })
            .unwrap_or_default();
        (files, self.root().exists())
    }

    /// This process's node in the run, named `name` (what the others see of its liveness).
    /// The runtime folder is made (or checked) first, and the run's shared memory is closed to
    /// other users after.
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, TransportError> {
        set_log_level_from_env_or(LogLevel::Error);
        claim_runtime_dir().map_err(|e| TransportError::setup("runtime folder", e))?;
        let cfg = self.config()?;
        let name = NodeName::new(name).map_err(|e| TransportError::setup("node name", e))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&cfg)
            .create::<ipc::Service>()
            .map_err(|e| TransportError::setup("node", e))?;
        self.restrict_shared_memory();
        Ok(node)
    }

    /// iceoryx2 makes one file of the run (its node-id management) writable by everyone, for
    /// sharing among users; a run is one user's, and another user who wrote into it could stop
    /// every new agent from starting. Whichever process gets here first closes it.
    fn restrict_shared_memory(&self) {
        for name in self.leftovers().0 {
            let path = std::path::Path::new("/dev/shm").join(name);
            // Files only: never the folder itself, whatever a name turns out to be.
            if let Ok(meta) = std::fs::symlink_metadata(&path)
                && meta.is_file()
                && meta.permissions().mode() & 0o077 != 0
            {
                let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600));
            }
        }
    }

    /// The run's nodes and whether each is alive. Dead entries without details (a known
    /// iceoryx2 leftover) are skipped.
    pub fn nodes(&self) -> Result<NodeStates, TransportError> {
        let cfg = self.config()?;
        let mut out = Vec::new();
        Node::<ipc::Service>::list(&cfg, |state| {
            let seen = match &state {
                NodeState::Alive(v) => v.details().as_ref().map(|d| (d.name().to_string(), true)),
                NodeState::Dead(v) => v.details().as_ref().map(|d| (d.name().to_string(), false)),
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => None,
            };
            out.extend(seen);
            CallbackProgression::Continue
        })
        .map_err(|e| TransportError::setup("node list", e))?;
        Ok(NodeStates(out))
    }

    /// Cleans up the resources of dead nodes; returns how many were cleaned. Failures on the
    /// known phantom entries are tolerated.
    pub fn clean_dead_nodes(&self) -> usize {
        let Ok(cfg) = self.config() else { return 0 };
        let mut cleaned = 0;
        let _ = Node::<ipc::Service>::list(&cfg, |state| {
            if let NodeState::Dead(d) = state
                && d.details().is_some()
                && d.blocking_remove_stale_resources(Duration::from_millis(200))
                    .is_ok()
            {
                cleaned += 1;
            }
            CallbackProgression::Continue
        });
        cleaned
    }
}

/// Removes `dir` and what is in it; a folder that is not there is no error.
fn remove_dir_if_there(dir: &std::path::Path) -> std::io::Result<()> {
    match std::fs::remove_dir_all(dir) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// The run's nodes as one listing saw them: `(name, alive)`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NodeStates(pub Vec<(String, bool)>);

impl NodeStates {
    /// Is the node called `name` there and alive?
    pub fn is_alive(&self, name: &str) -> bool {
        self.0.iter().any(|(n, alive)| n == name && *alive)
    }
}

/// The folder that holds every run's root: `$XDG_RUNTIME_DIR/swarmhunt` when the session has one
/// (per user, mode 0700, emptied at logout), else `/dev/shm/swarmhunt-<uid>`, else
/// `/tmp/swarmhunt-<uid>`. Per user so that no one else can create it first and move a run's
/// files away. In memory where it can be: iceoryx2 makes and syncs a file for every port of every
/// node, and on a disk (`/tmp` on ext4) those syncs made a 20-hunter swarm's start 2-6× slower.
pub fn runtime_dir() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        Some(dir) if dir.is_absolute() && dir.is_dir() => dir.join("swarmhunt"),
        _ if std::path::Path::new("/dev/shm").is_dir() => {
            PathBuf::from(format!("/dev/shm/swarmhunt-{}", my_uid()))
        }
        _ => PathBuf::from(format!("/tmp/swarmhunt-{}", my_uid())),
    }
}

/// This process's effective user id: the owner of its own /proc entry (no libc call needed).
fn my_uid() -> u32 {
    std::fs::metadata("/proc/self").map_or(u32::MAX, |m| m.uid())
}

/// Makes the runtime folder (mode 0700), or checks that the one there is this user's and closed
/// to others: a folder someone else made first is refused, not used.
pub fn claim_runtime_dir() -> std::io::Result<PathBuf> {
    let dir = runtime_dir();
    match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
        Ok(()) => return Ok(dir),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(e),
    }
    let meta = std::fs::symlink_metadata(&dir)?;
    let me = my_uid();
    if !meta.is_dir() || meta.uid() != me || meta.mode() & 0o077 != 0 {
        return Err(std::io::Error::other(format!(
            "{} is not a folder of this user's closed to others (owner uid {}, mode {:o}): remove it",
            dir.display(),
            meta.uid(),
            meta.mode() & 0o7777
        )));
    }
    Ok(dir)
}

/// A launcher's hold on its run: an exclusive lock on `<runtime folder>/<run id>.lock` for as
/// long as the launcher lives. The kernel lets go of it when the launcher dies, however it dies,
/// which is how a later run tells a dead run's leftovers from a live run.
#[derive(Debug)]
pub struct RunLock {
    _file: std::fs::File,
}

impl RunIpc {
    fn lock_path(&self) -> PathBuf {
        runtime_dir().join(format!("{}.lock", self.run_id))
    }

    /// Takes the run's lock (see [`RunLock`]).
    pub fn lock(&self) -> std::io::Result<RunLock> {
        claim_runtime_dir()?;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .mode(0o600)
            .open(self.lock_path())?;
        file.try_lock().map_err(std::io::Error::other)?;
        Ok(RunLock { _file: file })
    }
}

/// The runs whose launcher died without cleaning up (killed with SIGKILL, say): every run id in
/// the runtime folder with a lock file that no one holds. Their shared memory, root folder and
/// lock file are removed; their ids come back. Runs without a lock file (tools and tests that
/// open a run namespace by hand) are never touched.
pub fn remove_stale_runs() -> Vec<RunId> {
    let Ok(entries) = std::fs::read_dir(runtime_dir()) else {
        return Vec::new();
    };
    // A lock file whose name is no run id is not swarmhunt's: it is left alone.
    let mut ids: Vec<RunId> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name();
            name.to_str()?.strip_suffix(".lock")?.parse().ok()
        })
        .collect();
    ids.sort();
    ids.retain(|id| {
        let run = RunIpc::new(id, 1);
        let path = run.lock_path();
        let Ok(file) = std::fs::OpenOptions::new().write(true).open(&path) else {
            return false;
        };
        // Held: its launcher lives. Free: it is dead, and this process now holds the lock
        // while it removes the run (the lock file with it).
        file.try_lock().is_ok() && run.remove_all().is_ok()
    });
    ids
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run namespace with a root folder, removed when dropped (pass or fail).
    struct FakeRun(RunIpc);

    impl Drop for FakeRun {
        fn drop(&mut self) {
            let _ = self.0.remove_all();
        }
    }

    impl std::ops::Deref for FakeRun {
        type Target = RunIpc;
        fn deref(&self) -> &RunIpc {
            &self.0
        }
    }

    fn fake_run(id: &str) -> FakeRun {
        let run = RunIpc::new(&id.parse().expect("a run id"), 1);
        run.create_root().expect("root");
        FakeRun(run)
    }

    #[test]
    fn only_runs_whose_lock_is_free_are_stale() {
        let pid = std::process::id();
        let (dead, live, bare) = (
            fake_run(&format!("t{pid}dead")),
            fake_run(&format!("t{pid}live")),
            fake_run(&format!("t{pid}bare")),
        );
        drop(dead.lock().expect("lock")); // its launcher died: the lock file stays, free
        let held = live.lock().expect("lock");
        // A host's files of each: the dead run's go with it.
        dead.create_scratch_dir().expect("scratch");
        live.create_scratch_dir().expect("scratch");
        let removed = remove_stale_runs();
        assert!(removed.contains(&dead.run_id), "{removed:?}");
        assert!(!dead.root().exists() && !dead.lock_path().exists());
        assert!(
            !dead.scratch_dir().exists(),
            "the dead run's scratch folder is left"
        );
        assert!(live.root().exists() && bare.root().exists(), "{removed:?}");
        assert!(
            live.scratch_dir().exists(),
            "a live run's files were removed"
        );
        drop(held);
    }

    #[test]
    fn a_lock_file_that_names_no_run_is_left_alone() {
        claim_runtime_dir().expect("runtime folder");
        let odd = runtime_dir().join(format!("t{} odd.lock", std::process::id()));
        std::fs::write(&odd, b"").expect("lock file");
        let removed = remove_stale_runs();
        assert!(odd.exists(), "{removed:?}");
        let _ = std::fs::remove_file(&odd);
    }

    #[test]
    fn removing_a_run_that_left_nothing_is_no_error() {
        let run = RunIpc::new(&format!("t{}none", std::process::id()).parse().unwrap(), 1);
        assert_eq!(run.remove_all().expect("nothing to remove"), 0);
        assert_eq!(run.remove_resources().expect("nothing to remove"), 0);
    }

    #[test]
    fn a_scratch_folder_is_made_closed_and_empty() {
        let run = fake_run(&format!("t{}scr", std::process::id()));
        let dir = run.create_scratch_dir().expect("scratch");
        std::fs::write(dir.join("old"), b"x").expect("a file");
        let dir = run.create_scratch_dir().expect("again");
        assert_eq!(std::fs::read_dir(&dir).expect("read").count(), 0);
        let mode = std::fs::metadata(&dir).expect("metadata").mode();
        assert_eq!(mode & 0o077, 0, "{mode:o}");
        assert!(dir.starts_with(runtime_dir()));
        run.remove_all().expect("remove");
        assert!(!dir.exists());
    }

    #[test]
    fn a_run_root_is_made_closed_inside_the_claimed_folder() {
        let run = fake_run(&format!("t{}root", std::process::id()));
        let dir = runtime_dir();
        for path in [&dir, &run.root()] {
            let mode = std::fs::metadata(path).expect("metadata").mode();
            assert_eq!(mode & 0o077, 0, "{} {mode:o}", path.display());
        }
    }

    #[test]
    fn the_runtime_folder_is_this_users_and_closed() {
        let dir = claim_runtime_dir().expect("runtime folder");
        let meta = std::fs::metadata(&dir).expect("metadata");
        assert_eq!(meta.uid(), my_uid());
        assert_eq!(meta.mode() & 0o077, 0, "{:o}", meta.mode());
    }
}
