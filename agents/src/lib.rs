//! agents
pub mod assignment;
pub mod formation;
pub mod gate;
pub mod control;
pub mod planner;
pub mod avoidance;
pub mod sensing;
pub mod timing;
pub mod hunter;
pub mod coordinator;
