//! The single integration-test binary (one binary links faster than many).
mod cli;
mod eval;
mod fuzz;
mod golden;
