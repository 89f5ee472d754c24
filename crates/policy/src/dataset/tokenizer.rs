//! A deterministic word-level tokenizer shipped with every checkpoint (`tokenizer.json`).
//!
//! Text is lower-cased and split on non-alphanumeric characters. Known words map to their
//! vocabulary id; unknown words hash (FNV-1a) into a fixed number of buckets, so instructions
//! unseen at pretraining still get stable ids. Sequences are `BOS w1 … wn`, padded (with PAD,
//! masked out) to `max_len`. Text is **never truncated**: a training tokenizer sizes `max_len`
//! from the longest instruction of its dataset ([`Tokenizer::for_dataset`]), a dataset whose
//! instructions do not fit a given tokenizer is refused when it is opened, and [`Tokenizer::encode`]
//! fails with an error naming the instruction if it is longer than `max_len`.

use crate::error::{PolicyError, Result};
use serde::{Deserialize, Serialize};

/// Padding id.
pub const PAD: usize = 0;
/// Beginning-of-sequence id.
pub const BOS: usize = 1;

/// Word-level tokenizer with hashed out-of-vocabulary buckets.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Tokenizer {
    /// Known words; word `i` has id `2 + oov_buckets + i`.
    pub vocab: Vec<String>,
    /// Number of hash buckets for unknown words (ids `2 .. 2 + oov_buckets`).
    pub oov_buckets: usize,
    /// Sequence length (BOS included).
    pub max_len: usize,
    /// Legacy checkpoints only: cut texts longer than `max_len` instead of refusing them, the
    /// behaviour their model was trained with (tokenizers written before this field existed;
    /// [`crate::checkpoint::load_meta`] sets it for them). Never set for new tokenizers.
    #[serde(default)]
    pub truncate: bool,
}

fn words(text: &str) -> impl Iterator<Item = String> + '_ {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(|w| w.to_lowercase())
}

/// Vocabulary limit used for training datasets.
pub const DEFAULT_VOCAB_LIMIT: usize = 4096;
/// Hash buckets for out-of-vocabulary words in training datasets.
pub const DEFAULT_OOV_BUCKETS: usize = 64;
/// Smallest `max_len` of a training tokenizer (BOS included): datasets with shorter instructions
/// still get 12 positions, so that a later fine-tuning set with somewhat longer instructions fits
/// the pretrained model; longer instructions raise it ([`Tokenizer::for_dataset`]).
pub const DEFAULT_MAX_LEN: usize = 12;

impl Tokenizer {
    /// The tokenizer a training run ships with its checkpoint: built from every episode's
    /// instruction with the default vocabulary limits, and `max_len` the larger of
    /// [`DEFAULT_MAX_LEN`] and the longest instruction (BOS included), so no instruction of the
    /// dataset is truncated.
    pub fn for_dataset(ds: &crate::dataset::EpisodeDataset) -> Self {
        let texts = || {
            ds.episodes
                .iter()
                .map(|e| e.header.meta.instruction.as_str())
        };
        let max_len = DEFAULT_MAX_LEN.max(Self::required_len(texts()));
        Self::build(texts(), DEFAULT_VOCAB_LIMIT, DEFAULT_OOV_BUCKETS, max_len)
    }

    /// Tokens (BOS included) of a text.
    pub fn token_count(text: &str) -> usize {
        1 + words(text).count()
    }

    /// The `max_len` needed to encode every text without truncation.
    pub fn required_len<'a>(texts: impl Iterator<Item = &'a str>) -> usize {
        texts.map(Self::token_count).max().unwrap_or(1)
    }

    /// Checks that `text` fits `max_len`; the error names the text and both lengths.
    pub fn check_fits(&self, text: &str) -> Result<()> {
        let n = Self::token_count(text);
        if n > self.max_len && !self.truncate {
            return Err(PolicyError::config(
                "max_text_len",
                format!(
                    "instruction `{text}` has {n} tokens (BOS included) but the tokenizer and model take at most {} (the text is never truncated: pretrain with a dataset whose longest instruction is at least this long, or shorten the instruction)",
                    self.max_len
                ),
            ));
        }
        Ok(())
    }

    /// Builds a vocabulary from instructions, limited to `vocab_limit` words (sorted, so the
    /// result does not depend on the order of the instructions).
    pub fn build<'a>(
        texts: impl Iterator<Item = &'a str>,
        vocab_limit: usize,
        oov_buckets: usize,
        max_len: usize,
    ) -> Self {
        let mut set = std::collections::BTreeSet::new();
        for t in texts {
            set.extend(words(t));
        }
        Self {
            vocab: set.into_iter().take(vocab_limit).collect(),
            oov_buckets,
            max_len,
            truncate: false,
        }
    }

    /// Embedding-table size needed for this tokenizer.
    pub fn vocab_size(&self) -> usize {
        2 + self.oov_buckets + self.vocab.len()
    }

    fn word_id(&self, w: &str) -> usize {
        match self.vocab.binary_search_by(|v| v.as_str().cmp(w)) {
            Ok(i) => 2 + self.oov_buckets + i,
            Err(_) => {
                let mut h: u64 = 0xcbf2_9ce4_8422_2325;
                for b in w.bytes() {
                    h ^= b as u64;
                    h = h.wrapping_mul(0x100_0000_01b3);
                }
                2 + (h % self.oov_buckets.max(1) as u64) as usize
            }
        }
    }

    /// Token ids (length `max_len`) and validity mask; an error if `text` is longer than
    /// `max_len` tokens (it is never truncated).
    pub fn encode(&self, text: &str) -> Result<(Vec<usize>, Vec<bool>)> {
        self.check_fits(text)?;
        let mut ids = vec![BOS];
        ids.extend(words(text).map(|w| self.word_id(&w)));
        ids.truncate(self.max_len);
        let mut mask = vec![true; ids.len()];
        ids.resize(self.max_len, PAD);
        mask.resize(self.max_len, false);
        Ok((ids, mask))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legacy_tokenizers_truncate_new_ones_refuse() {
        let mut t = Tokenizer::build(["a b c d e"].into_iter(), 100, 8, 4);
        assert!(t.encode("a b c d e").is_err());
        t.truncate = true;
        let (ids, mask) = t.encode("a b c d e").unwrap();
        assert_eq!(ids, t.encode("a b c").unwrap().0);
        assert_eq!(mask, vec![true; 4]);
        let json = serde_json::to_value(Tokenizer::build(["a"].into_iter(), 1, 1, 2)).unwrap();
        assert_eq!(
            json["truncate"],
            serde_json::Value::Bool(false),
            "written explicitly"
        );
    }

    #[test]
    fn deterministic_and_order_independent() {
        let a = Tokenizer::build(
            ["Pick the red cube", "put it in the bowl"].into_iter(),
            100,
            8,
            6,
        );
        let b = Tokenizer::build(
            ["put it in the bowl", "pick the RED cube"].into_iter(),
            100,
            8,
            6,
        );
        assert_eq!(a, b);
        let (ids, mask) = a.encode("pick the red zebra cube").unwrap();
        assert_eq!(ids.len(), 6);
        assert_eq!(ids[0], BOS);
        assert!(mask.iter().all(|&m| m));
        // Unknown word lands in a bucket.
        assert!(ids[4] >= 2 && ids[4] < 10);
        let (ids2, mask2) = a.encode("pick").unwrap();
        assert_eq!(ids2[2], PAD);
        assert_eq!(mask2, vec![true, true, false, false, false, false]);
    }

    #[test]
    fn never_truncates() {
        let a = Tokenizer::build(["pick the cube"].into_iter(), 100, 8, 4);
        assert!(a.encode("pick the cube").is_ok()); // BOS + 3 words
        let err = a.encode("pick the red cube now").unwrap_err().to_string();
        assert!(
            err.contains("pick the red cube now")
                && err.contains("6 tokens")
                && err.contains("at most 4"),
            "{err}"
        );
        // A dataset tokenizer is sized from its longest instruction.
        let long = "put the black bowl at the front of the table on the top of the wooden cabinet";
        assert_eq!(Tokenizer::token_count(long), 18);
        assert_eq!(Tokenizer::required_len(["pick", long].into_iter()), 18);
        let t = Tokenizer::build(
            [long].into_iter(),
            100,
            8,
            Tokenizer::required_len([long].into_iter()),
        );
        let (ids, mask) = t.encode(long).unwrap();
        assert_eq!((ids.len(), mask.iter().filter(|&&m| m).count()), (18, 18));
    }
}
