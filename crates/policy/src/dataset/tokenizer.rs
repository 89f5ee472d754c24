//! A deterministic word-level tokenizer shipped with every checkpoint (`tokenizer.json`).
//!
//! Text is lower-cased and split on non-alphanumeric characters. Known words map to their
//! vocabulary id; unknown words hash (FNV-1a) into a fixed number of buckets, so instructions
//! unseen at pretraining still get stable ids. Sequences are `BOS w1 … wn`, truncated or padded
//! (with PAD, masked out) to `max_len`.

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
/// Maximum instruction length in tokens for training datasets.
pub const DEFAULT_MAX_LEN: usize = 12;

impl Tokenizer {
    /// The tokenizer a training run ships with its checkpoint: built from every episode's
    /// instruction with the default limits.
    pub fn for_dataset(ds: &crate::dataset::EpisodeDataset) -> Self {
        Self::build(
            ds.episodes
                .iter()
                .map(|e| e.header.meta.instruction.as_str()),
            DEFAULT_VOCAB_LIMIT,
            DEFAULT_OOV_BUCKETS,
            DEFAULT_MAX_LEN,
        )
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

    /// Token ids (length `max_len`) and validity mask.
    pub fn encode(&self, text: &str) -> (Vec<usize>, Vec<bool>) {
        let mut ids = vec![BOS];
        ids.extend(words(text).map(|w| self.word_id(&w)));
        ids.truncate(self.max_len);
        let mut mask = vec![true; ids.len()];
        ids.resize(self.max_len, PAD);
        mask.resize(self.max_len, false);
        (ids, mask)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let (ids, mask) = a.encode("pick the red zebra cube now");
        assert_eq!(ids.len(), 6);
        assert_eq!(ids[0], BOS);
        assert!(mask.iter().all(|&m| m));
        // Unknown word lands in a bucket.
        assert!(ids[4] >= 2 && ids[4] < 10);
        let (ids2, mask2) = a.encode("pick");
        assert_eq!(ids2[2], PAD);
        assert_eq!(mask2, vec![true, true, false, false, false, false]);
    }
}
