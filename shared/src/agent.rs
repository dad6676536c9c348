//! Who an agent is: the world, the coordinator or hunter `i`. The one place that spells the
//! names the run folder, the node list and the fault plan use (`world`, `coordinator`,
//! `hunter-<i>`) and parses them back.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One agent of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum AgentId {
    World,
    Coordinator,
    /// Hunter `i` (0-based, below the scenario's hunter count).
    Hunter(usize),
}

impl AgentId {
    /// The agent called `name` in a swarm of `hunters` hunters: `None` for an unknown name or
    /// a hunter index out of range.
    pub fn in_swarm(name: &str, hunters: usize) -> Option<AgentId> {
        name.parse::<AgentId>()
            .ok()
            .filter(|a| a.hunter().is_none_or(|i| i < hunters))
    }

    /// The hunter index, if this is a hunter.
    pub fn hunter(self) -> Option<usize> {
        match self {
            AgentId::Hunter(i) => Some(i),
            _ => None,
        }
    }

    /// Is this a hunter?
    pub fn is_hunter(self) -> bool {
        self.hunter().is_some()
    }
}

impl fmt::Display for AgentId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AgentId::World => f.write_str("world"),
            AgentId::Coordinator => f.write_str("coordinator"),
            AgentId::Hunter(i) => write!(f, "hunter-{i}"),
        }
    }
}

/// A name that is not `world`, `coordinator` or `hunter-<i>`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{0}' is not world, coordinator or hunter-<i>")]
pub struct NotAnAgent(pub String);

impl FromStr for AgentId {
    type Err = NotAnAgent;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "world" => Ok(AgentId::World),
            "coordinator" => Ok(AgentId::Coordinator),
            _ => name
                .strip_prefix("hunter-")
                .and_then(|i| i.parse::<usize>().ok())
                .map(AgentId::Hunter)
                // Only the canonical spelling: `usize::from_str` also takes "01" and "+1".
                .filter(|a| a.to_string() == name)
                .ok_or_else(|| NotAnAgent(name.to_string())),
        }
    }
}

impl Serialize for AgentId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for AgentId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for a in [
            AgentId::World,
            AgentId::Coordinator,
            AgentId::Hunter(0),
            AgentId::Hunter(12),
        ] {
            assert_eq!(a.to_string().parse::<AgentId>(), Ok(a));
            let json = serde_json::to_string(&a).unwrap();
            assert_eq!(json, format!("\"{a}\""));
            assert_eq!(serde_json::from_str::<AgentId>(&json).unwrap(), a);
        }
        assert_eq!(AgentId::Hunter(3).to_string(), "hunter-3");
    }

    #[test]
    fn only_canonical_names_in_range_are_agents() {
        for bad in [
            "hunter-01",
            "hunter-+1",
            "hunter-",
            "hunter-x",
            "target",
            "World",
            "",
        ] {
            assert!(bad.parse::<AgentId>().is_err(), "{bad}");
        }
        assert_eq!(AgentId::in_swarm("hunter-2", 3), Some(AgentId::Hunter(2)));
        assert_eq!(AgentId::in_swarm("hunter-3", 3), None);
        assert_eq!(AgentId::in_swarm("world", 0), Some(AgentId::World));
        assert_eq!(
            AgentId::in_swarm("coordinator", 1),
            Some(AgentId::Coordinator)
        );
    }
}
