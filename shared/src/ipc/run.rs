//! A run's iceoryx2 namespace: its prefix and root, the config every process of the run builds
//! from them, its nodes, and the cleanup once every process has gone.

use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::transport::TransportError;

/// Where a run's shared memory and files live: `/dev/shm/<prefix>*` and `<root>/`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunIpc {
    pub run_id: String,
    pub hunters: usize,
}

impl RunIpc {
    pub fn new(run_id: &str, hunters: usize) -> Self {
        Self {
            run_id: run_id.to_string(),
            hunters,
        }
    }

    /// Shared-memory file prefix. Short: root + prefix must stay under ~60 characters because
    /// listeners are Unix sockets named `<root>/<prefix><id>.event` (107-byte limit).
    pub fn prefix(&self) -> String {
        format!("sh_{}_", self.run_id)
    }

    pub fn root(&self) -> PathBuf {
        PathBuf::from(format!("/tmp/swarmhunt/{}", self.run_id))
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
        Ok(cfg)
    }

    /// Nodes per service: every agent, plus the launcher's monitor and one spare (a respawned
    /// agent overlapping its dead predecessor, or a diagnostic tool).
    pub(crate) fn max_nodes(&self) -> usize {
        self.hunters + 4
    }

    /// Removes every shared-memory file and the root folder of this run. Call only when no
    /// process of the run is alive (a live process would lose its resources).
    pub fn remove_all(&self) -> std::io::Result<usize> {
        let mut removed = 0;
        for name in self.leftovers().0 {
            if std::fs::remove_file(std::path::Path::new("/dev/shm").join(name)).is_ok() {
                removed += 1;
            }
        }
        match std::fs::remove_dir_all(self.root()) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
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
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, TransportError> {
        set_log_level_from_env_or(LogLevel::Error);
        let cfg = self.config()?;
        let name = NodeName::new(name).map_err(|e| TransportError::setup("node name", e))?;
        NodeBuilder::new()
            .name(&name)
            .config(&cfg)
            .create::<ipc::Service>()
            .map_err(|e| TransportError::setup("node", e))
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

/// The run's nodes as one listing saw them: `(name, alive)`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NodeStates(pub Vec<(String, bool)>);

impl NodeStates {
    /// Is the node called `name` there and alive?
    pub fn is_alive(&self, name: &str) -> bool {
        self.0.iter().any(|(n, alive)| n == name && *alive)
    }
}
