//! Instruction wording: a template filled with one of the target's names and colour words.

use rand::RngExt;

use super::plan::PlanObject;
use super::spec::Instructions;
use crate::rng::TrialRng;

/// Words an instruction for `target`: a random template, a random name (or the first, with
/// `first_name_only`) and a random colour word. A template's `{colour}` is dropped when the
/// object has no colour words. Whitespace is normalised.
pub fn word_instruction(spec: &Instructions, target: &PlanObject, rng: &mut TrialRng) -> String {
    let template = &spec.templates[rng.random_range(0..spec.templates.len())];
    let name = if spec.first_name_only || target.names.len() == 1 {
        target.names[0].as_str()
    } else {
        target.names[rng.random_range(0..target.names.len())].as_str()
    };
    let colour = if target.colour_words.is_empty() {
        ""
    } else {
        target.colour_words[rng.random_range(0..target.colour_words.len())].as_str()
    };
    let filled = template.replace("{name}", name).replace("{colour}", colour);
    filled.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, trial_rng};

    fn apple() -> PlanObject {
        PlanObject { footprint_radius_m: 0.04, names: vec!["apple".into()], colour_words: vec!["red".into()] }
    }

    #[test]
    fn fills_name_and_colour() {
        let spec = Instructions { templates: vec!["grasp the {colour} {name}".into()], first_name_only: false };
        let mut rng = trial_rng(1, 1, Stream::Instruction);
        assert_eq!(word_instruction(&spec, &apple(), &mut rng), "grasp the red apple");
    }

    #[test]
    fn drops_missing_colour_cleanly() {
        let spec = Instructions { templates: vec!["grasp the {colour} {name}".into()], first_name_only: false };
        let mut o = apple();
        o.colour_words.clear();
        let mut rng = trial_rng(1, 1, Stream::Instruction);
        assert_eq!(word_instruction(&spec, &o, &mut rng), "grasp the apple");
    }
}
