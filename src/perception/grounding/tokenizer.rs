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
use tokenizers::{AddedToken, TokenizerBuilder};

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

/// Trains a WordPiece tokenizer on `sentences` and `words` and writes it to `out` (JSON).
pub fn train_tokenizer(sentences: &[String], words: &[String], vocab_size: usize, out: &Path) -> anyhow::Result<()> {
    let mut trainer = WordPieceTrainer::builder()
        .vocab_size(vocab_size)
        .min_frequency(1)
        .show_progress(false)
        .special_tokens(SPECIAL_TOKENS.iter().map(|t| AddedToken::from(t.to_string(), true)).collect())
        .build();
    let mut tokenizer = TokenizerBuilder::new()
        .with_model(WordPiece::default())
        .with_normalizer(Some(BertNormalizer::default()))
        .with_pre_tokenizer(Some(BertPreTokenizer))
        .with_post_processor(Some(BertProcessing::new(("[SEP]".into(), 3), ("[CLS]".into(), 2))))
        .with_decoder(Some(WordPieceDecoder::default()))
        .build()
        .map_err(|e| anyhow!("building the tokenizer: {e}"))?;
    let corpus = sentences.iter().chain(words.iter());
    tokenizer.train(&mut trainer, corpus).map_err(|e| anyhow!("training the tokenizer: {e}"))?;
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent)?;
    }
    tokenizer.save(out, false).map_err(|e| anyhow!("writing {}: {e}", out.display()))?;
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
