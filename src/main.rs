//! The `graspbench` binary: parse the command line, run it, map the outcome to an exit code.

use clap::Parser;

fn main() -> std::process::ExitCode {
    graspbench::cli::run(graspbench::cli::Cli::parse())
}
