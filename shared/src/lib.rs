//! What every swarmhunt process shares: the messages and their validation, the domain types
//! the algorithms read and write (parsed from the messages at each task), the scenario schema,
//! geometry helpers, seeded RNG streams, the run-folder writers and the transport traits with
//! their in-process implementation.

pub mod agent;
pub mod clock;
pub mod clutter;
pub mod codec;
pub mod dodge;
pub mod domain;
pub mod geometry;
pub mod ipc;
pub mod latency;
pub mod messages;
pub mod name;
pub mod process;
pub mod runfolder;
pub mod scenario;
pub mod seeding;
pub mod transport;

pub use agent::AgentId;
pub use name::RunId;
pub use scenario::{MAX_HUNTERS, MAX_SENSED_OBSTACLES, Scenario, ScenarioError};

/// Gravity (m/s²).
pub const GRAVITY: f64 = 9.81;
