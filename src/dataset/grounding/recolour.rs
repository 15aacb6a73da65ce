//! Appearance randomisation of training scenes: an object drawn in another named colour, its
//! colour words changed with it, so that a model learns an object's class from its shape and
//! its colour words from its pixels rather than from one fixed look per object.
//!
//! A recoloured object keeps its catalogue name, class and geometry; only the render and the
//! colour words of its expressions change. The colour replaced is the one its first colour word
//! names: a can's label band (the aluminium or white of the rest stays, and so does a second
//! word such as the soup can's `white`), otherwise the base colour (and every word with it: a
//! grey-black mouse drawn blue is `blue` only).

use rand::RngExt;

use crate::geometry::{Material, Texture};
use crate::rng::TrialRng;

/// A colour of the palette: its instruction word and linear RGB.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaletteColour {
    /// The colour word, as the catalogue spells it.
    pub word: &'static str,
    /// Linear RGB 0..1.
    pub rgb: [f32; 3],
}

/// The palette: the colour words of the catalogue's seen objects (a choice: no word that the
/// tokenizer and the expressions do not already know), in the catalogue's shades.
pub const PALETTE: [PaletteColour; 8] = [
    PaletteColour { word: "red", rgb: [0.78, 0.08, 0.08] },
    PaletteColour { word: "green", rgb: [0.15, 0.6, 0.18] },
    PaletteColour { word: "yellow", rgb: [0.95, 0.85, 0.2] },
    PaletteColour { word: "orange", rgb: [0.98, 0.5, 0.06] },
    PaletteColour { word: "blue", rgb: [0.12, 0.25, 0.75] },
    PaletteColour { word: "white", rgb: [0.9, 0.9, 0.88] },
    PaletteColour { word: "black", rgb: [0.07, 0.07, 0.08] },
    PaletteColour { word: "grey", rgb: [0.4, 0.4, 0.42] },
];

/// The material and colour words of an object drawn in a palette colour that none of its
/// `words` names, each channel of the colour scaled by 0.85-1.15 (clamped to 0..1).
pub fn recolour(material: Material, words: &[String], rng: &mut TrialRng) -> (Material, Vec<String>, &'static str) {
    let choices: Vec<&PaletteColour> = PALETTE.iter().filter(|c| !words.iter().any(|w| w == c.word)).collect();
    let colour = choices[rng.random_range(0..choices.len())];
    let rgb = colour.rgb.map(|c| (c * rng.random_range(0.85..1.15f32)).clamp(0.0, 1.0));
    let mut material = material;
    let words = match &mut material.texture {
        Texture::Band { colour: band, .. } => {
            *band = rgb;
            std::iter::once(colour.word.to_string()).chain(words.iter().skip(1).cloned()).collect()
        }
        _ => {
            material.rgb = rgb;
            vec![colour.word.to_string()]
        }
    };
    (material, words, colour.word)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, trial_rng};

    fn words(w: &[&str]) -> Vec<String> {
        w.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_plain_object_changes_its_base_colour_and_every_word() {
        let base = Material::plain([0.1, 0.1, 0.1]);
        for i in 0..50 {
            let mut rng = trial_rng(1, i, Stream::Recolour);
            let (m, w, word) = recolour(base, &words(&["black", "grey"]), &mut rng);
            assert_eq!(w, vec![word.to_string()]);
            assert!(word != "black" && word != "grey");
            let palette = PALETTE.iter().find(|c| c.word == word).unwrap();
            for (got, want) in m.rgb.iter().zip(palette.rgb) {
                assert!(*got >= (want * 0.85 - 1e-6).min(1.0) && *got <= (want * 1.15).min(1.0) + 1e-6);
            }
            assert_eq!(m.texture, Texture::Plain);
        }
    }

    #[test]
    fn a_can_changes_its_band_and_first_word_only() {
        let band = Texture::Band { colour: [0.75, 0.08, 0.08], z_min_m: 0.05, z_max_m: 0.098 };
        let base = Material { texture: band, ..Material::plain([0.9, 0.9, 0.88]) };
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..200 {
            let mut rng = trial_rng(2, i, Stream::Recolour);
            let (m, w, word) = recolour(base, &words(&["red", "white"]), &mut rng);
            assert_eq!(w, vec![word.to_string(), "white".to_string()]);
            assert_eq!(m.rgb, [0.9, 0.9, 0.88]);
            let Texture::Band { colour, z_min_m, z_max_m } = m.texture else { panic!("still a band") };
            assert_eq!((z_min_m, z_max_m), (0.05, 0.098));
            assert_ne!(colour, [0.75, 0.08, 0.08]);
            seen.insert(word);
        }
        // Every colour but the two it has is drawn.
        assert_eq!(seen.len(), PALETTE.len() - 2);
        assert!(!seen.contains("red") && !seen.contains("white"));
    }

    #[test]
    fn the_same_stream_gives_the_same_colour() {
        let base = Material::plain([0.75, 0.08, 0.08]);
        let a = recolour(base, &words(&["red"]), &mut trial_rng(3, 9, Stream::Recolour));
        let b = recolour(base, &words(&["red"]), &mut trial_rng(3, 9, Stream::Recolour));
        assert_eq!(a, b);
    }
}
