//! The agents of swarmhunt: the hunters and the coordinator, each an OS process of its own.
//!
//! The algorithms are pure (state and inputs in, decisions out, no clock, no IO):
//! - a hunter ([`hunter::Hunter`]) runs [`sensing`] → goal ([`gate`]) → [`planner`] (PSO*) →
//!   [`avoidance`] (flocking in the downwash cylinder) → [`control`] (cascade PI), once per tick;
//! - the coordinator ([`coordinator::Coordinator`]) decides who is live, lays out the
//!   [`formation`] for the live count, gives each hunter its vertex ([`assignment`]) and opens the
//!   gate (Algorithm 1).
//!
//! [`leader_follower`] is the paper's §7 baseline, flown by the same hunter tasks instead of the
//! paper's method when `planner.kind = "leader_follower"`.
//!
//! [`hunter::HunterTask`] and [`coordinator::CoordinatorTask`] adapt them to a transport: they
//! validate what arrives, keep the newest neighbour states ([`inbox`]) and time the stages
//! ([`timing`]). [`hunter_process`] and [`coordinator_process`] are the `swarmhunt-hunter` and
//! `swarmhunt-coordinator` processes around them, both driven by one tick loop (`tick_loop.rs`).

/// What this crate's binaries say in `--version`, and the source hash in it (`build.rs`): the
/// launcher starts a binary beside it only when the binary says its own.
pub const VERSION: &str = env!("SWARMHUNT_VERSION");
pub const BUILD_ID: &str = env!("SWARMHUNT_BUILD_ID");

pub mod assignment;
pub mod avoidance;
pub mod control;
pub mod coordinator;
pub mod coordinator_process;
pub mod formation;
pub mod gate;
pub mod hunter;
pub mod hunter_process;
pub mod inbox;
pub mod leader_follower;
pub mod links;
pub mod planner;
pub mod sensing;
mod tick_loop;
pub mod timing;
