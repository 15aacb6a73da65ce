//! Referring expressions for one target in a rendered scene, RoboRefIt-like: category words and
//! synonyms, colours, spatial words (left / right / front / back), relations to another object
//! (next to, nearest to, left or right of), ordinals, each wrapped in an instruction form.
//!
//! An expression is generated only when it picks out the target alone among the visible
//! objects, with margins on the image positions that it compares (so that "the can on the left"
//! is never a near tie). Positions are in the image frame (pixels of the model's input): left
//! is smaller column, front is larger row (nearer the bottom of the image, where the robot is).

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::rng::TrialRng;

/// What an expression leans on to pick out its target.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExpressionKind {
    /// A name or synonym alone ("the coke can").
    Name,
    /// A colour and a name ("the red apple").
    ColourName,
    /// A colour alone ("the yellow thing").
    Colour,
    /// An extreme position among the objects of a name, or among all ("the leftmost can").
    Spatial,
    /// A relation to another, uniquely named object ("the cup next to the banana").
    Relation,
    /// A rank from one side ("the second can from the left").
    Ordinal,
}

impl ExpressionKind {
    /// Every kind, in a fixed order.
    pub const ALL: [ExpressionKind; 6] = [
        ExpressionKind::Name,
        ExpressionKind::ColourName,
        ExpressionKind::Colour,
        ExpressionKind::Spatial,
        ExpressionKind::Relation,
        ExpressionKind::Ordinal,
    ];

    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            ExpressionKind::Name => "name",
            ExpressionKind::ColourName => "colour_name",
            ExpressionKind::Colour => "colour",
            ExpressionKind::Spatial => "spatial",
            ExpressionKind::Relation => "relation",
            ExpressionKind::Ordinal => "ordinal",
        }
    }

    /// How often a kind is drawn, relative to the others, when it has candidates (a choice:
    /// spatial words and relations are what RoboRefIt's expressions lean on most).
    fn weight(self) -> f32 {
        match self {
            ExpressionKind::Name => 1.0,
            ExpressionKind::ColourName => 1.0,
            ExpressionKind::Colour => 0.5,
            ExpressionKind::Spatial => 1.5,
            ExpressionKind::Relation => 1.2,
            ExpressionKind::Ordinal => 0.6,
        }
    }
}

/// What the generator knows of one visible object.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectView {
    /// Names and synonyms, lowercase.
    pub names: Vec<String>,
    /// Colour words, lowercase.
    pub colours: Vec<String>,
    /// Centroid of its visible pixels, (column, row) in input pixels.
    pub centroid_px: [f32; 2],
}

/// One generated expression.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Expression {
    /// The words.
    pub text: String,
    /// What it leans on.
    pub kind: ExpressionKind,
    /// Whether its instruction form is one held out of training.
    pub held_out_phrasing: bool,
}

/// Least difference in pixels (of the 160-pixel-wide input) between the compared positions.
pub const MARGIN_PX: f32 = 8.0;

/// Instruction forms used in training and test A (`{}` is the noun phrase).
pub const TRAIN_FORMS: &[&str] = &[
    "{}",
    "{}",
    "grasp {}",
    "grasp {}",
    "pick up {}",
    "pick up {}",
    "hand me {}",
    "give me {}",
    "grab {}",
    "take {}",
    "get {}",
    "find {}",
    "please pick up {}",
    "please grasp {}",
    "can you grasp {}",
    "pick {} up",
];

/// Instruction forms held out of training (test B only).
pub const HELD_OUT_FORMS: &[&str] = &[
    "fetch {}",
    "bring me {}",
    "could you pass me {}",
    "i would like {}",
    "lift {}",
    "reach for {}",
    "{} please",
    "point to {}",
];

const THINGS: &[&str] = &["object", "thing", "item", "one"];
const ORDINALS: &[&str] = &["first", "second", "third"];

#[derive(Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
    Front,
    Back,
}

impl Side {
    const ALL: [Side; 4] = [Side::Left, Side::Right, Side::Front, Side::Back];

    /// The coordinate that grows toward this side.
    fn key(self, o: &ObjectView) -> f32 {
        match self {
            Side::Left => -o.centroid_px[0],
            Side::Right => o.centroid_px[0],
            Side::Front => o.centroid_px[1],
            Side::Back => -o.centroid_px[1],
        }
    }

    /// Noun phrases for the extreme object of a noun `n` on this side.
    fn phrases(self, n: &str) -> Vec<String> {
        match self {
            Side::Left => vec![
                format!("the {n} on the left"),
                format!("the leftmost {n}"),
                format!("the left {n}"),
                format!("the {n} on the left side"),
                format!("the {n} furthest to the left"),
            ],
            Side::Right => vec![
                format!("the {n} on the right"),
                format!("the rightmost {n}"),
                format!("the right {n}"),
                format!("the {n} on the right side"),
                format!("the {n} furthest to the right"),
            ],
            Side::Front => vec![
                format!("the {n} in front"),
                format!("the front {n}"),
                format!("the {n} at the front"),
                format!("the {n} closest to you"),
                format!("the nearest {n}"),
            ],
            Side::Back => vec![
                format!("the {n} at the back"),
                format!("the back {n}"),
                format!("the {n} in the back"),
                format!("the farthest {n}"),
                format!("the {n} furthest from you"),
            ],
        }
    }
}

/// Indices of the objects one of whose names is `name`.
fn matching(objects: &[ObjectView], name: &str) -> Vec<usize> {
    (0..objects.len()).filter(|&i| objects[i].names.iter().any(|n| n == name)).collect()
}

/// Whether `target` is the extreme of `set` toward `side` by at least the margin.
fn extreme(objects: &[ObjectView], set: &[usize], target: usize, side: Side) -> bool {
    let t = side.key(&objects[target]);
    set.iter().filter(|&&i| i != target).all(|&i| side.key(&objects[i]) + MARGIN_PX <= t)
}

fn distance(a: &ObjectView, b: &ObjectView) -> f32 {
    let d = [a.centroid_px[0] - b.centroid_px[0], a.centroid_px[1] - b.centroid_px[1]];
    (d[0] * d[0] + d[1] * d[1]).sqrt()
}

/// Every noun phrase that picks out `target`, by kind.
pub fn candidates(objects: &[ObjectView], target: usize) -> Vec<(ExpressionKind, String)> {
    let t = &objects[target];
    let all: Vec<usize> = (0..objects.len()).collect();
    let mut out = Vec::new();
    // Names alone.
    for n in &t.names {
        if matching(objects, n).len() == 1 {
            out.push((ExpressionKind::Name, format!("the {n}")));
        }
    }
    // Colour and name.
    for n in &t.names {
        for c in &t.colours {
            let both = matching(objects, n).into_iter().filter(|&i| objects[i].colours.contains(c)).count();
            if both == 1 {
                out.push((ExpressionKind::ColourName, format!("the {c} {n}")));
            }
        }
    }
    // Colour alone.
    for c in &t.colours {
        if objects.iter().filter(|o| o.colours.contains(c)).count() == 1 {
            for thing in THINGS {
                out.push((ExpressionKind::Colour, format!("the {c} {thing}")));
            }
        }
    }
    // Extremes among the objects of a name (when there are several), or among all.
    for side in Side::ALL {
        for n in &t.names {
            let set = matching(objects, n);
            if set.len() >= 2 && extreme(objects, &set, target, side) {
                for p in side.phrases(n) {
                    out.push((ExpressionKind::Spatial, p));
                }
            }
        }
        if objects.len() >= 2 && extreme(objects, &all, target, side) {
            for thing in &THINGS[..3] {
                for p in side.phrases(thing) {
                    out.push((ExpressionKind::Spatial, p));
                }
            }
        }
    }
    // Relations to a landmark that has a name of its own in the scene.
    for (l, landmark) in objects.iter().enumerate() {
        if l == target {
            continue;
        }
        let own_names: Vec<&String> = landmark.names.iter().filter(|m| matching(objects, m).len() == 1).collect();
        if own_names.is_empty() {
            continue;
        }
        let mut nouns: Vec<(String, Vec<usize>)> = t
            .names
            .iter()
            .map(|n| (n.clone(), matching(objects, n).into_iter().filter(|&i| i != l).collect()))
            .collect();
        nouns.push(("object".into(), all.iter().copied().filter(|&i| i != l).collect()));
        for (n, set) in &nouns {
            // Nearest to the landmark, by a margin.
            let d_t = distance(t, landmark);
            let nearest =
                set.iter().filter(|&&i| i != target).all(|&i| distance(&objects[i], landmark) >= d_t + MARGIN_PX);
            // Alone on one side of the landmark.
            let du = t.centroid_px[0] - landmark.centroid_px[0];
            let left_of = du <= -MARGIN_PX / 2.0
                && set
                    .iter()
                    .filter(|&&i| i != target)
                    .all(|&i| objects[i].centroid_px[0] >= landmark.centroid_px[0] + MARGIN_PX / 2.0);
            let right_of = du >= MARGIN_PX / 2.0
                && set
                    .iter()
                    .filter(|&&i| i != target)
                    .all(|&i| objects[i].centroid_px[0] <= landmark.centroid_px[0] - MARGIN_PX / 2.0);
            // "the object next to X" needs a real neighbour; a name alone in the scene needs no relation
            // but may still carry one.
            for m in &own_names {
                if nearest {
                    for p in ["next to", "near", "closest to", "nearest to", "beside"] {
                        out.push((ExpressionKind::Relation, format!("the {n} {p} the {m}")));
                    }
                }
                if left_of && set.len() >= 2 {
                    out.push((ExpressionKind::Relation, format!("the {n} to the left of the {m}")));
                    out.push((ExpressionKind::Relation, format!("the {n} left of the {m}")));
                }
                if right_of && set.len() >= 2 {
                    out.push((ExpressionKind::Relation, format!("the {n} to the right of the {m}")));
                    out.push((ExpressionKind::Relation, format!("the {n} right of the {m}")));
                }
            }
        }
    }
    // Ranks from the left or the right, among the objects of a name or among all.
    let mut nouns: Vec<(String, Vec<usize>)> = t.names.iter().map(|n| (n.clone(), matching(objects, n))).collect();
    nouns.push(("object".into(), all.clone()));
    for (n, set) in &nouns {
        if set.len() < 3 {
            continue;
        }
        for (side, word) in [(Side::Left, "left"), (Side::Right, "right")] {
            let mut order = set.clone();
            order.sort_by(|&a, &b| side.key(&objects[b]).total_cmp(&side.key(&objects[a])));
            let Some(rank) = order.iter().position(|&i| i == target) else { continue };
            if rank == 0 || rank >= ORDINALS.len() {
                continue;
            }
            // Every gap up to the one after the target clears the margin.
            let last = (rank + 1).min(order.len() - 1);
            let clear = (0..last).all(|k| side.key(&objects[order[k]]) - side.key(&objects[order[k + 1]]) >= MARGIN_PX);
            if clear {
                out.push((ExpressionKind::Ordinal, format!("the {} {n} from the {word}", ORDINALS[rank])));
            }
        }
    }
    out
}

/// Draws up to `count` different expressions for `target`: a kind at random among those with
/// candidates (weighted), then a candidate of it, then an instruction form (a held-out one with
/// probability `held_out_rate`).
pub fn draw_expressions(
    objects: &[ObjectView],
    target: usize,
    count: usize,
    held_out_rate: f32,
    rng: &mut TrialRng,
) -> Vec<Expression> {
    let mut pool = candidates(objects, target);
    let mut out: Vec<Expression> = Vec::new();
    let mut tries = 0;
    while out.len() < count && !pool.is_empty() && tries < 8 * count {
        tries += 1;
        let kinds: Vec<ExpressionKind> =
            ExpressionKind::ALL.into_iter().filter(|k| pool.iter().any(|(pk, _)| pk == k)).collect();
        let total: f32 = kinds.iter().map(|k| k.weight()).sum();
        let mut pick = rng.random_range(0.0..total);
        let mut kind = kinds[kinds.len() - 1];
        for k in &kinds {
            if pick < k.weight() {
                kind = *k;
                break;
            }
            pick -= k.weight();
        }
        let of_kind: Vec<usize> = (0..pool.len()).filter(|&i| pool[i].0 == kind).collect();
        let (_, phrase) = pool.swap_remove(of_kind[rng.random_range(0..of_kind.len())]);
        let held_out = rng.random_range(0.0..1.0f32) < held_out_rate;
        let forms = if held_out { HELD_OUT_FORMS } else { TRAIN_FORMS };
        let text = forms[rng.random_range(0..forms.len())].replace("{}", &phrase);
        if out.iter().all(|e| e.text != text) {
            out.push(Expression { text, kind, held_out_phrasing: held_out });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, trial_rng};

    fn view(names: &[&str], colours: &[&str], u: f32, v: f32) -> ObjectView {
        ObjectView {
            names: names.iter().map(|s| s.to_string()).collect(),
            colours: colours.iter().map(|s| s.to_string()).collect(),
            centroid_px: [u, v],
        }
    }

    fn scene() -> Vec<ObjectView> {
        vec![
            view(&["cola can", "can"], &["red"], 20.0, 60.0),
            view(&["soup can", "can"], &["red", "white"], 80.0, 60.0),
            view(&["apple"], &["red"], 140.0, 30.0),
        ]
    }

    #[test]
    fn names_shared_by_two_objects_are_never_alone() {
        let c = candidates(&scene(), 0);
        assert!(c.contains(&(ExpressionKind::Name, "the cola can".into())));
        assert!(!c.iter().any(|(_, p)| p == "the can"));
        assert!(!c.iter().any(|(_, p)| p == "the red can"));
        assert!(c.contains(&(ExpressionKind::Spatial, "the can on the left".into())));
        assert!(c.contains(&(ExpressionKind::Spatial, "the leftmost object".into())));
    }

    #[test]
    fn relations_and_ordinals_respect_the_margins() {
        let c = candidates(&scene(), 1);
        assert!(c.contains(&(ExpressionKind::Ordinal, "the second object from the left".into())));
        assert!(c.contains(&(ExpressionKind::Relation, "the can next to the apple".into())));
        assert!(c.contains(&(ExpressionKind::Colour, "the white thing".into())));
        // Too close to call: no spatial word between two objects 4 px apart.
        let mut s = scene();
        s[1].centroid_px[0] = s[0].centroid_px[0] + 4.0;
        let c = candidates(&s, 0);
        assert!(!c.iter().any(|(_, p)| p == "the can on the left"));
    }

    #[test]
    fn draws_are_repeatable_and_distinct() {
        let a = draw_expressions(&scene(), 2, 4, 0.0, &mut trial_rng(1, 2, Stream::Instruction));
        let b = draw_expressions(&scene(), 2, 4, 0.0, &mut trial_rng(1, 2, Stream::Instruction));
        assert_eq!(a, b);
        assert_eq!(a.len(), 4);
        for (i, e) in a.iter().enumerate() {
            assert!(a[..i].iter().all(|o| o.text != e.text));
            assert!(!e.held_out_phrasing);
        }
    }
}
