//! The command line: clap definitions and dispatch to the commands.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// graspbench: physics-simulated benchmark of language-guided 6-DoF grasping.
#[derive(Debug, Parser)]
#[command(name = "graspbench", version, about, long_about = None)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {}

/// Runs a parsed command line and maps the outcome to the exit code (0 ok, 1 check failed, 2 error).
pub fn run(cli: Cli) -> ExitCode {
    match cli.command {}
}
