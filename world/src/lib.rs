//! The world of swarmhunt: it owns the physics. Quadrotor dynamics with the attitude inner
//! loop, downwash between drones, obstacles, the target's own flight, collisions, failsafe for
//! drones whose controller is gone, and the run's metrics.
//!
//! [`World`] is pure (state and inputs in, state and outputs out, no clock, no IO);
//! [`task::WorldTask`] adapts it to a transport; [`world_process`] is the `swarmhunt-world`
//! process around it (its liveness rules in `liveness.rs`).

/// What this crate's binaries say in `--version`, and the source hash in it (`build.rs`): the
/// launcher starts a binary beside it only when the binary says its own.
pub const VERSION: &str = env!("SWARMHUNT_VERSION");
pub const BUILD_ID: &str = env!("SWARMHUNT_BUILD_ID");

pub mod autopilot;
pub mod downwash;
pub mod metrics;
pub mod obstacles;
pub mod target;
pub mod vehicle;
mod world;

pub use world::{Judged, Pilot, Uav, World};
mod liveness;
pub mod task;
pub mod world_process;
