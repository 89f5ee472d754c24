//! Quantile normalisation statistics (q01/q99 per dimension, as openpi does for π0.5).
//!
//! `x' = (x − q01) / (q99 − q01 + 1e-6) · 2 − 1`, inverse applied at inference. Quantiles are exact
//! (sorted values, linear interpolation), computed over every step of the training set.
//!
//! **Constant dimensions** (`q99 − q01 < CONSTANT_SPAN`, e.g. rotation actions that are always 0):
//! openpi's formula un-normalises any model output to `q01 + (v + 1)/2 · 1e-6`, about 5e-7 for
//! `q01 = 0`, not 0; under robosuite's goal-update rule a non-zero rotation delta re-anchors the
//! orientation goal every step, so the policy would control a different system than the data's.
//! With `exact_constant` (the default for statistics computed here; checkpoints written before
//! it load with it off, unchanged) such a dimension normalises to 0 and un-normalises to exactly
//! `q01`. `exact_constant = false` is openpi's behaviour.

use serde::{Deserialize, Serialize};

/// Per-dimension q01/q99 of one signal.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct QuantileStats {
    /// 1 % quantile per dimension.
    pub q01: Vec<f32>,
    /// 99 % quantile per dimension.
    pub q99: Vec<f32>,
    /// Constant dimensions map to exactly their value (see the module docs; false = openpi).
    #[serde(default)]
    pub exact_constant: bool,
}

/// Quantile span below which a dimension counts as constant.
pub const CONSTANT_SPAN: f32 = 1e-6;

/// Normalisation statistics saved with every checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct NormStats {
    /// Stats of the 7-D action.
    pub action: QuantileStats,
    /// Stats of the proprioceptive state.
    pub state: QuantileStats,
}

impl NormStats {
    /// These statistics with [`QuantileStats::exact_constant`] set to `on` for both signals.
    pub fn with_exact_constant(mut self, on: bool) -> Self {
        self.action.exact_constant = on;
        self.state.exact_constant = on;
        self
    }

    /// [`QuantileStats::with_moving_dims_of`] on the action and the state; returns the merged
    /// statistics and the changed (action, state) dimensions.
    pub fn with_moving_dims_of(&self, data: &NormStats) -> (Self, Vec<usize>, Vec<usize>) {
        let (action, a) = self.action.with_moving_dims_of(&data.action);
        let (state, s) = self.state.with_moving_dims_of(&data.state);
        (Self { action, state }, a, s)
    }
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
        Self {
            q01,
            q99,
            exact_constant: true,
        }
    }

    /// Whether dimension `i` is treated as constant.
    pub fn is_constant(&self, i: usize) -> bool {
        self.exact_constant && (self.q99[i] - self.q01[i]).abs() < CONSTANT_SPAN
    }

    /// Identity-like stats mapping `[-1, 1]` to itself.
    pub fn unit(dim: usize) -> Self {
        Self {
            q01: vec![-1.0; dim],
            q99: vec![1.0; dim],
            exact_constant: true,
        }
    }

    /// Normalises in place (dimensions beyond the stats are left unchanged).
    pub fn normalise(&self, x: &mut [f32]) {
        for (i, v) in x.iter_mut().enumerate().take(self.q01.len()) {
            *v = if self.is_constant(i) {
                0.0
            } else {
                (*v - self.q01[i]) / (self.q99[i] - self.q01[i] + 1e-6) * 2.0 - 1.0
            };
        }
    }

    /// These statistics, except that a dimension constant here (value `c`) but moving in `data`
    /// gets the range `c ± m`, `m` the larger distance of `data`'s q01 / q99 from `c`; returns
    /// the dimensions that changed. For a fine-tune that keeps a frozen base's scales: a
    /// dimension the pretraining set never moved (e.g. the yaw of a base pretrained without
    /// yawing demonstrations) is otherwise pinned to its constant for ever, whatever the
    /// fine-tuning data do. Centring the range on `c` keeps what the base predicts there (0,
    /// normalised: it was trained on constant targets) un-normalising to `c`, not to the middle
    /// of the data's range (with `data`'s own q01 / q99 a zero-mean yaw would start as a constant
    /// turn).
    pub fn with_moving_dims_of(&self, data: &QuantileStats) -> (Self, Vec<usize>) {
        let mut out = self.clone();
        let mut changed = Vec::new();
        for i in 0..self.q01.len().min(data.q01.len()) {
            let moving = (data.q99[i] - data.q01[i]).abs() >= CONSTANT_SPAN;
            if self.is_constant(i) && moving {
                let c = self.q01[i];
                let m = (data.q99[i] - c).abs().max((data.q01[i] - c).abs());
                out.q01[i] = c - m;
                out.q99[i] = c + m;
                changed.push(i);
            }
        }
        (out, changed)
    }

    /// Inverse of [`normalise`](Self::normalise).
    pub fn unnormalise(&self, x: &mut [f32]) {
        for (i, v) in x.iter_mut().enumerate().take(self.q01.len()) {
            *v = if self.is_constant(i) {
                self.q01[i]
            } else {
                (*v + 1.0) / 2.0 * (self.q99[i] - self.q01[i] + 1e-6) + self.q01[i]
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_stats_keep_the_base_but_free_its_constant_dims() {
        let base = QuantileStats {
            q01: vec![-1.0, 0.0, 0.5],
            q99: vec![1.0, 0.0, 0.5],
            exact_constant: true,
        };
        let data = QuantileStats {
            q01: vec![-0.2, -0.3, 0.5],
            q99: vec![0.4, 0.5, 0.5],
            exact_constant: true,
        };
        let (m, changed) = base.with_moving_dims_of(&data);
        assert_eq!(changed, vec![1]);
        // Moving in the base: its scale stays; constant in both: stays constant.
        assert_eq!((m.q01[0], m.q99[0]), (-1.0, 1.0));
        assert!(m.is_constant(2) && !m.is_constant(1));
        // Centred on the base's constant 0, wide enough for the data's -0.3 .. 0.5.
        assert_eq!((m.q01[1], m.q99[1]), (-0.5, 0.5));
        // The freed dimension now passes a model output through instead of pinning it, and the
        // base's prediction for it (0, normalised) still means the constant.
        let mut y = vec![0.0, 1.0, 0.0];
        m.unnormalise(&mut y);
        assert!((y[1] - 0.5).abs() < 1e-5, "{y:?}");
        let mut y = vec![0.0, 0.0, 0.0];
        m.unnormalise(&mut y);
        assert!(y[1].abs() < 1e-6, "{y:?}");
        let mut y = vec![0.0, 1.0, 0.0];
        base.unnormalise(&mut y);
        assert_eq!(y[1], 0.0);
    }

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

    #[test]
    fn constant_dimensions_come_out_exactly_constant() {
        let rows: Vec<Vec<f32>> = (0..50).map(|i| vec![i as f32 * 0.01, 0.0, 0.25]).collect();
        let mut s = QuantileStats::from_rows(rows.iter().map(|r| r.as_slice()), 3);
        assert!(s.exact_constant && !s.is_constant(0) && s.is_constant(1) && s.is_constant(2));
        let mut x = vec![0.2, 0.0, 0.25];
        s.normalise(&mut x);
        assert_eq!(&x[1..], &[0.0, 0.0]);
        // Any model output un-normalises to the constant itself, bit for bit.
        for v in [-1.0f32, -0.3, 0.0, 0.7, 1.0] {
            let mut y = vec![v, v, v];
            s.unnormalise(&mut y);
            assert_eq!(y[1], 0.0);
            assert_eq!(y[2], 0.25);
        }
        // openpi's formula leaks about 5e-7 (the behaviour of old checkpoints).
        s.exact_constant = false;
        let mut y = vec![0.0, 0.0, 0.0];
        s.unnormalise(&mut y);
        assert!(y[1] > 4e-7 && y[1] < 6e-7, "{y:?}");
        // Stats written before the field existed load with openpi's behaviour.
        let old: QuantileStats = serde_json::from_str(r#"{"q01":[0.0],"q99":[0.0]}"#).unwrap();
        assert!(!old.exact_constant);
    }
}
