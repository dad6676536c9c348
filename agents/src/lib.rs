//! agents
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
pub mod planner;
pub mod sensing;
mod tick_loop;
pub mod timing;
