//! agents
pub mod assignment;
pub mod avoidance;
pub mod control;
pub mod coordinator;
pub mod formation;
pub mod gate;
pub mod hunter;
pub mod inbox;
pub mod planner;
pub mod process;
pub mod sensing;
pub mod timing;
