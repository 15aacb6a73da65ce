//! `graspbench train grounding [--preset dyt|prenorm|postnorm] [--minutes M] [--data DIR]`:
//! trains the grounding model on the CPU (resuming its work folder), then writes the weights,
//! their configuration and the tokenizer into the models folder.

use anyhow::Context;

use crate::cli::{TrainArgs, TrainTarget};
use crate::perception::grounding::grounder::ModelFile;
use crate::perception::grounding::train::{TrainOptions, train};

/// Runs the command.
pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    match args.target {
        TrainTarget::Grounding => grounding(args),
    }
}

fn grounding(args: &TrainArgs) -> anyhow::Result<()> {
    let work = args
        .work
        .clone()
        .unwrap_or_else(|| std::path::PathBuf::from("results/train").join(format!("grounding-{}", args.preset.name())));
    let mut opts = TrainOptions::new(args.preset, args.data.clone(), work.clone());
    opts.minutes = if args.steps.is_some() { None } else { Some(args.minutes) };
    opts.steps = args.steps;
    opts.batch = args.batch;
    opts.lr = args.lr;
    opts.seed = args.seed;
    let mut cfg = crate::perception::grounding::GroundingConfig::preset(args.preset, 0, 0);
    cfg.dyt_gamma_init = args.dyt_gamma;
    opts.config = Some(cfg);
    let trained = train(&opts)?;
    std::fs::create_dir_all(&args.out).with_context(|| args.out.display().to_string())?;
    let stem = format!("grounding-{}", args.preset.name());
    let weights = args.out.join(format!("{stem}.safetensors"));
    trained.vars.save(&weights).with_context(|| weights.display().to_string())?;
    let meta = ModelFile { config: trained.state.config.clone(), classes: trained.classes.names.clone() };
    std::fs::write(args.out.join(format!("{stem}.json")), serde_json::to_string_pretty(&meta)?)?;
    let tokenizer = args.out.join("tokenizer.json");
    if tokenizer != trained.tokenizer_path {
        std::fs::copy(&trained.tokenizer_path, &tokenizer)
            .with_context(|| format!("copying {} to {}", trained.tokenizer_path.display(), tokenizer.display()))?;
    }
    let s = &trained.state;
    std::fs::copy(&work.join("state.json"), args.out.join(format!("{stem}.state.json")))?;
    println!(
        "trained {}: {} steps, {} epochs started, {:.1} min; wrote {} (loss curve: {})",
        args.preset.name(),
        s.step,
        s.epoch + 1,
        s.elapsed_s / 60.0,
        weights.display(),
        work.join("loss.csv").display()
    );
    Ok(())
}
