//! The single integration-test binary (one binary links faster than many).
mod app;
mod cli;
mod coverage;
mod dds;
mod eval;
mod extremes;
mod failover;
mod fuzz;
mod golden;
mod interior;
mod oracle;
mod plan;
mod support;
mod waves;
