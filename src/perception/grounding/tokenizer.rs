//! The instruction tokenizer: WordPiece (BERT's normaliser and pre-tokenizer, `[CLS] ... [SEP]`)
//! trained with the `tokenizers` crate on the training expressions together with a general
//! English word list (`assets/text/common-english.txt`), so that words the generator never
//! uses still split into known pieces, and anything else becomes `[UNK]`.

use std::path::Path;

use anyhow::{Context, anyhow};
use candle_core::{Device, Tensor};
use tokenizers::decoders::wordpiece::WordPiece as WordPieceDecoder;
use tokenizers::models::wordpiece::{WordPiece, WordPieceTrainer};
use tokenizers::normalizers::bert::BertNormalizer;
use tokenizers::pre_tokenizers::bert::BertPreTokenizer;
use tokenizers::processors::bert::BertProcessing;
use tokenizers::{AddedToken, NormalizedString, Normalizer, TokenizerBuilder};

/// The special tokens, in id order: `[PAD]` is 0.
pub const SPECIAL_TOKENS: [&str; 5] = ["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]"];

/// Reads a word list: words separated by whitespace, `#` lines are comments.
pub fn read_word_list(path: &Path) -> anyhow::Result<Vec<String>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .flat_map(|l| l.split_whitespace().map(str::to_lowercase))
        .collect())
}

/// Trains a WordPiece tokenizer on `sentences` and `words` and writes it to `out` (JSON); the
/// same corpus gives the same file.
///
/// The `tokenizers` trainer numbers each continuing piece (`##x`) as it first meets it while
/// walking a hash map of the words, in an order that differs from run to run, and breaks ties
/// between equally frequent merges by those numbers, so that two runs on one corpus could
/// learn different pieces (huggingface/tokenizers#1794). Here every character's continuing
/// piece is numbered up front, in sorted order, as extra special tokens of the trainer, and
/// the file written keeps only the real special tokens as added tokens.
pub fn train_tokenizer(sentences: &[String], words: &[String], vocab_size: usize, out: &Path) -> anyhow::Result<()> {
    let normalizer = BertNormalizer::default();
    let mut alphabet = std::collections::BTreeSet::new();
    for text in sentences.iter().chain(words.iter()) {
        let mut n = NormalizedString::from(text.as_str());
        normalizer.normalize(&mut n).map_err(|e| anyhow!("normalising `{text}`: {e}"))?;
        alphabet.extend(n.get().chars().filter(|c| !c.is_whitespace()));
    }
    let specials = SPECIAL_TOKENS.iter().map(|t| t.to_string());
    let pieces = alphabet.iter().map(|c| format!("##{c}"));
    let mut trainer = WordPieceTrainer::builder()
        .vocab_size(vocab_size)
        .min_frequency(1)
        .show_progress(false)
        .special_tokens(specials.chain(pieces).map(|t| AddedToken::from(t, true)).collect())
        .build();
    let build = || {
        TokenizerBuilder::new()
            .with_model(WordPiece::default())
            .with_normalizer(Some(BertNormalizer::default()))
            .with_pre_tokenizer(Some(BertPreTokenizer))
            .with_post_processor(Some(BertProcessing::new(("[SEP]".into(), 3), ("[CLS]".into(), 2))))
            .with_decoder(Some(WordPieceDecoder::default()))
            .build()
            .map_err(|e| anyhow!("building the tokenizer: {e}"))
    };
    let mut trained = build()?;
    let corpus = sentences.iter().chain(words.iter());
    trained.train(&mut trainer, corpus).map_err(|e| anyhow!("training the tokenizer: {e}"))?;
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent)?;
    }
    // Written, then the continuing pieces dropped from the added tokens (they stay in the
    // model's vocabulary, where the trainer put them).
    let text = trained.to_string(false).map_err(|e| anyhow!("serialising the tokenizer: {e}"))?;
    let mut json: serde_json::Value = serde_json::from_str(&text)?;
    let added =
        json.get_mut("added_tokens").and_then(|a| a.as_array_mut()).context("the tokenizer has no added_tokens")?;
    added.retain(|t| t.get("content").and_then(|c| c.as_str()).is_some_and(|c| SPECIAL_TOKENS.contains(&c)));
    std::fs::write(out, serde_json::to_string(&json)?).with_context(|| format!("writing {}", out.display()))?;
    // The post-processor's ids must be those the trainer gave the special tokens.
    let check = TextTokenizer::load(out, 8)?;
    for (i, t) in SPECIAL_TOKENS.iter().enumerate() {
        anyhow::ensure!(check.inner.token_to_id(t) == Some(i as u32), "special token {t} is not id {i}");
    }
    Ok(())
}

/// A loaded tokenizer with the model's longest instruction.
pub struct TextTokenizer {
    inner: tokenizers::Tokenizer,
    max_tokens: usize,
}

impl TextTokenizer {
    /// Loads a tokenizer JSON file.
    pub fn load(path: &Path, max_tokens: usize) -> anyhow::Result<Self> {
        let inner = tokenizers::Tokenizer::from_file(path).map_err(|e| anyhow!("reading {}: {e}", path.display()))?;
        Ok(Self { inner, max_tokens })
    }

    /// The vocabulary's size.
    pub fn vocab_size(&self) -> usize {
        self.inner.get_vocab_size(true)
    }

    /// Token ids of `text` with `[CLS]` and `[SEP]`, cut to the longest instruction (keeping
    /// `[SEP]` last).
    pub fn encode(&self, text: &str) -> anyhow::Result<Vec<u32>> {
        let enc = self.inner.encode(text, true).map_err(|e| anyhow!("tokenizing `{text}`: {e}"))?;
        let mut ids = enc.get_ids().to_vec();
        if ids.len() > self.max_tokens {
            ids.truncate(self.max_tokens - 1);
            ids.push(3);
        }
        Ok(ids)
    }

    /// The tokens of `text` as strings (for looking).
    pub fn tokens(&self, text: &str) -> anyhow::Result<Vec<String>> {
        let enc = self.inner.encode(text, true).map_err(|e| anyhow!("tokenizing `{text}`: {e}"))?;
        Ok(enc.get_tokens().to_vec())
    }

    /// A batch: ids (batch, longest) u32 padded with `[PAD]` and their validity (batch,
    /// longest) f32.
    pub fn batch(&self, texts: &[&str], device: &Device) -> anyhow::Result<(Tensor, Tensor)> {
        let encoded: Vec<Vec<u32>> = texts.iter().map(|t| self.encode(t)).collect::<anyhow::Result<_>>()?;
        let t = encoded.iter().map(Vec::len).max().unwrap_or(2);
        let mut ids = vec![0u32; texts.len() * t];
        let mut valid = vec![0f32; texts.len() * t];
        for (i, e) in encoded.iter().enumerate() {
            ids[i * t..i * t + e.len()].copy_from_slice(e);
            valid[i * t..i * t + e.len()].iter_mut().for_each(|v| *v = 1.0);
        }
        Ok((Tensor::from_vec(ids, (texts.len(), t), device)?, Tensor::from_vec(valid, (texts.len(), t), device)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A corpus with many equal pair counts, where the trainer's tie-breaking decides.
    fn corpus() -> (Vec<String>, Vec<String>) {
        let sentences =
            ["grasp the red apple", "pick up the blue mug", "hand me the grapefruit", "grasp the violet cup"];
        let words = ["because", "daughter", "husband", "government", "include", "violin", "granite", "apricot"];
        (sentences.iter().map(|s| s.to_string()).collect(), words.iter().map(|s| s.to_string()).collect())
    }

    #[test]
    fn training_twice_on_the_same_corpus_gives_the_same_tokenizer() {
        let (sentences, words) = corpus();
        let dir = tempfile::tempdir().unwrap();
        let texts: Vec<String> = (0..6)
            .map(|i| {
                let out = dir.path().join(format!("t{i}.json"));
                train_tokenizer(&sentences, &words, 90, &out).unwrap();
                std::fs::read_to_string(&out).unwrap()
            })
            .collect();
        assert!(texts.iter().all(|t| *t == texts[0]), "the trained vocabularies differ between runs");
        // Only the five special tokens are added tokens; the pieces are the model's.
        let t = TextTokenizer::load(&dir.path().join("t0.json"), 16).unwrap();
        assert_eq!(t.inner.get_added_tokens_decoder().len(), SPECIAL_TOKENS.len());
        assert_eq!(t.tokens("grasp the red apple").unwrap().first().map(String::as_str), Some("[CLS]"));
        // A word never seen splits into pieces or becomes [UNK], never fails.
        assert!(!t.encode("zebra").unwrap().is_empty());
    }
}
