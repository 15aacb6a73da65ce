//! `graspbench dataset grounding --out DIR [--seed S] [--size small|full] [--recolour P]`: renders the
//! RoboRefIt-like grounding data set and trains the tokenizer on its training expressions.

use std::time::Instant;

use crate::cli::GroundingDatasetArgs;
use crate::dataset::grounding::{GroundingSplit, generate};
use crate::harness::Harness;
use crate::perception::grounding::tokenizer::{read_word_list, train_tokenizer};

/// Runs the command.
pub fn run(args: &GroundingDatasetArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let harness = Harness::load(&args.scenario, Some(args.seed))?;
    let manifest = generate(&harness, &args.out, args.seed, args.size, args.recolour)?;
    let train = GroundingSplit::load(&args.out.join("train"))?;
    let sentences: Vec<String> = train.expressions.iter().map(|e| e.text.clone()).collect();
    let words = read_word_list(&args.words)?;
    let tokenizer = args.out.join("tokenizer.json");
    train_tokenizer(&sentences, &words, args.vocab, &tokenizer)?;
    for (name, c) in &manifest.splits {
        println!("{name}: {} images, {} expressions", c.images, c.expressions);
    }
    println!(
        "wrote {} (seed {}, {}, {}x{}) and {} in {:.0} s",
        args.out.display(),
        manifest.seed,
        manifest.size,
        manifest.width,
        manifest.height,
        tokenizer.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
