//! The world of swarmhunt: it owns the physics. Quadrotor dynamics with the attitude inner
//! loop, downwash between drones, obstacles, the target's own flight, collisions, failsafe for
//! drones whose controller is gone, and the run's metrics.
//!
//! [`World`] is pure (state and inputs in, state and outputs out, no clock, no IO);
//! [`task::WorldTask`] adapts it to a transport; [`world_process`] is the `swarmhunt-world`
//! process around it (its liveness rules in `liveness.rs`).

/// This build's version as its agent binaries' `--version` says it (`swarmhunt-… 0.1.0 (build
/// <id>)`): the launcher starts a binary beside it only when the binary says this, its own
/// (`build.rs`).
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (build ",
    env!("SWARMHUNT_BUILD_ID"),
    ")"
);

/// The build id inside [`VERSION`]: a hash of the sources this crate's binaries are built from.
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
