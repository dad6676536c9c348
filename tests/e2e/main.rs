//! End-to-end tests: they start the real `swarmhunt` binary and read the run folders it writes.
//! One test binary for all of them, to save link time.

mod bad_input;
mod baseline;
mod batch;
mod bench_pso;
mod clutter;
mod faults;
mod hardening;
mod hosts;
mod hunt;
mod ipc;
mod latency;
mod learn_env;
mod needs;
mod profile;
mod python_agents;
mod replay;
mod report;
mod shards;
mod slurm;
mod support;
mod sweep;
mod uncertainty;
mod zenoh;
