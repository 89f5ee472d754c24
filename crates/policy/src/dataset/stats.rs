//! Quantile normalisation statistics (q01/q99 per dimension, as openpi does for π0.5).
//!
//! `x' = (x − q01) / (q99 − q01 + 1e-6) · 2 − 1`, inverse applied at inference. Quantiles are exact
//! (sorted values, linear interpolation), computed over every step of the training set.

use serde::{Deserialize, Serialize};

/// Per-dimension q01/q99 of one signal.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct QuantileStats {
    /// 1 % quantile per dimension.
    pub q01: Vec<f32>,
    /// 99 % quantile per dimension.
    pub q99: Vec<f32>,
}

/// Normalisation statistics saved with every checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct NormStats {
    /// Stats of the 7-D action.
    pub action: QuantileStats,
    /// Stats of the proprioceptive state.
    pub state: QuantileStats,
}

/// Linear-interpolated quantile of sorted values.
fn quantile_sorted(v: &[f32], q: f32) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let pos = q * (v.len() - 1) as f32;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    let w = pos - lo as f32;
    v[lo] * (1.0 - w) + v[hi] * w
}

impl QuantileStats {
    /// Computes q01/q99 of `rows` (each of length `dim`).
    pub fn from_rows<'a>(rows: impl Iterator<Item = &'a [f32]>, dim: usize) -> Self {
        let mut cols: Vec<Vec<f32>> = vec![Vec::new(); dim];
        for r in rows {
            for (c, v) in cols.iter_mut().zip(r) {
                c.push(*v);
            }
        }
        let mut q01 = Vec::with_capacity(dim);
        let mut q99 = Vec::with_capacity(dim);
        for mut c in cols {
            c.sort_by(|a, b| a.total_cmp(b));
            q01.push(quantile_sorted(&c, 0.01));
            q99.push(quantile_sorted(&c, 0.99));
        }
        Self { q01, q99 }
    }

    /// Identity-like stats mapping `[-1, 1]` to itself.
    pub fn unit(dim: usize) -> Self {
        Self {
            q01: vec![-1.0; dim],
            q99: vec![1.0; dim],
        }
    }

    /// Normalises in place (dimensions beyond the stats are left unchanged).
    pub fn normalise(&self, x: &mut [f32]) {
        for (i, v) in x.iter_mut().enumerate().take(self.q01.len()) {
            *v = (*v - self.q01[i]) / (self.q99[i] - self.q01[i] + 1e-6) * 2.0 - 1.0;
        }
    }

    /// Inverse of [`normalise`](Self::normalise).
    pub fn unnormalise(&self, x: &mut [f32]) {
        for (i, v) in x.iter_mut().enumerate().take(self.q01.len()) {
            *v = (*v + 1.0) / 2.0 * (self.q99[i] - self.q01[i] + 1e-6) + self.q01[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalise_roundtrip_and_range() {
        let rows: Vec<Vec<f32>> = (0..101)
            .map(|i| vec![i as f32, -(i as f32) * 2.0])
            .collect();
        let s = QuantileStats::from_rows(rows.iter().map(|r| r.as_slice()), 2);
        assert!((s.q01[0] - 1.0).abs() < 1e-5 && (s.q99[0] - 99.0).abs() < 1e-5);
        let mut x = vec![50.0, -100.0];
        s.normalise(&mut x);
        assert!(x[0].abs() < 1e-5, "{x:?}");
        s.unnormalise(&mut x);
        assert!((x[0] - 50.0).abs() < 1e-4 && (x[1] + 100.0).abs() < 1e-4);
    }
}
