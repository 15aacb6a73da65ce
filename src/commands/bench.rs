//! `graspbench bench physics|... [--runs N] [--json]`: medians over repeated runs, in one
//! run beside the peers' figures measured on this kind of machine (shared/DESIGN.md).

use std::path::Path;

use crate::bench::physics::{bench_paper_grasp, bench_peer};
use crate::bench::{BenchRow, markdown_table};
use crate::cli::{BenchArgs, BenchTarget};
use crate::harness::Harness;
use crate::robot::Robot;

/// The peers' medians on this kind of machine (2 cores, no GPU), ms: pybullet, MuJoCo.
const PEERS_PHYSICS: [(&str, f64, f64); 2] =
    [("480 physics steps, 4 objects", 11.2, 7.0), ("480 physics steps, 4 objects + 7-DoF arm", 28.8, 9.4)];

/// Runs the command.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let warmup = 3;
    let rows: Vec<BenchRow> = match args.target {
        BenchTarget::Physics => {
            let robot = Robot::load(Path::new("assets/robots/kr5_ag95.toml"))?;
            let mut rows = bench_peer(&robot, warmup, args.runs);
            let harness = Harness::load(Path::new("scenarios/paper-table4.toml"), None)?;
            rows.push(bench_paper_grasp(&harness, 0, 1, args.runs.min(7)));
            rows
        }
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    print!("{}", markdown_table(&rows));
    if args.target == BenchTarget::Physics {
        println!("\npeers on this kind of machine (shared/DESIGN.md), median ms:");
        for (what, pybullet, mujoco) in PEERS_PHYSICS {
            println!("  {what}: pybullet {pybullet}, MuJoCo {mujoco}");
        }
    }
    Ok(())
}
