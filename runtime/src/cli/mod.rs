//! The subcommands of `teleop`.

pub mod bench;
pub mod config;
pub mod plot;
pub mod replay;
pub mod run;
pub mod sim;
