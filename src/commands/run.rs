//! `graspbench run`: the trials of a scenario (with `--dry-run`, their plan).

use anyhow::bail;

use crate::cli::RunArgs;
use crate::harness::Harness;
use crate::scenario::select_trials;

/// Runs the command.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let harness = Harness::load(&args.scenario, args.selection.seed)?;
    let shard = super::resolve_shard(args.selection.shard.as_deref())?;
    let selected = select_trials(&harness.plans, args.selection.trials, shard);
    if !args.dry_run {
        bail!("trial execution is not built yet: use --dry-run to print the plan");
    }
    if args.json {
        for &i in &selected {
            println!("{}", serde_json::to_string(&harness.plans[i])?);
        }
        return Ok(());
    }
    let s = &harness.scenario.scenario;
    println!("{}: {} of {} trials, seed {}", s.name, selected.len(), harness.plans.len(), harness.seed);
    println!("{:>5}  {:<8} {:<9} {:<30} {:>20}  instruction", "trial", "group", "target", "distractors", "seed");
    for &i in &selected {
        let p = &harness.plans[i];
        println!(
            "{:>5}  {:<8} {:<9} {:<30} {:>20}  {}",
            p.index,
            p.group,
            p.target,
            p.distractors.join(","),
            p.seed,
            p.instruction
        );
    }
    Ok(())
}
