//! Weak proxy targets for the control descriptors (paper Sec. 3.3, eqs. 4-7, App. A.5).
//!
//! Per trajectory, with actions `a_t = [xyz(3), rot(3), g]` and gripper command `g_t`:
//!
//! - motion `m_t = ||a_t^xyz|| + 0.5 ||a_t^rot|| + 0.1 |g_t - g_{t-1}|` (eq. 4);
//! - jerk `j_t = ||a_t - 2 a_{t-1} + a_{t-2}||` over all 7 action dims (eq. 5);
//! - robust normalisation `ỹ = (y - median(y)) / (MAD(y) + 1e-6)` over the trajectory (eq. 6);
//! - `P_t = σ(-m̃_t)`, `E_t = σ(j̃_t)` with sigmoid inputs clipped to `[-60, 60]`, clamped to
//!   `[0, 1]` (eq. 7).
//!
//! **Boundary convention (t < 2).** The gripper change at `t = 0` is taken as 0 (`g_{-1} = g_0`).
//! Jerk is undefined for `t < 2`; those steps copy `j_2`, the first defined value, so the episode
//! start is neither an event nor a non-event by construction. Episodes shorter than 3 steps have
//! `j ≡ 0`, hence `E ≡ 0.5`. MAD is the median of `|y - median(y)|` (no 1.4826 factor); the median
//! of an even count is the mean of the two middle values.

/// Motion weights and constants of the weak targets.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct WeakTargetConfig {
    /// Rotation weight λ_r (paper 0.5).
    pub rot_weight: f32,
    /// Gripper-change weight λ_g (paper 0.1).
    pub gripper_weight: f32,
    /// MAD epsilon (paper 1e-6).
    pub mad_eps: f32,
    /// Sigmoid input clip (paper 60).
    pub clip: f32,
}

impl Default for WeakTargetConfig {
    fn default() -> Self {
        Self {
            rot_weight: 0.5,
            gripper_weight: 0.1,
            mad_eps: 1e-6,
            clip: 60.0,
        }
    }
}

/// Per-step weak targets of one trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct WeakTargets {
    /// Fine-control tendency `P_t ∈ [0, 1]`.
    pub p: Vec<f32>,
    /// Event/boundary intensity `E_t ∈ [0, 1]`.
    pub e: Vec<f32>,
}

fn norm(v: &[f32]) -> f32 {
    v.iter().map(|x| x * x).sum::<f32>().sqrt()
}

/// Median of a slice (mean of the two middle values for even counts); 0 for an empty slice.
pub fn median(values: &[f32]) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Robust normalisation `(y - median) / (MAD + eps)` (eq. 6).
pub fn robust_normalise(y: &[f32], eps: f32) -> Vec<f32> {
    let med = median(y);
    let dev: Vec<f32> = y.iter().map(|v| (v - med).abs()).collect();
    let mad = median(&dev);
    y.iter().map(|v| (v - med) / (mad + eps)).collect()
}

fn sigmoid_clipped(x: f32, clip: f32) -> f32 {
    let x = x.clamp(-clip, clip);
    (1.0 / (1.0 + (-x).exp())).clamp(0.0, 1.0)
}

/// Motion statistic `m_t` (eq. 4) for every step.
pub fn motion(actions: &[[f32; 7]], gripper: &[f32], cfg: &WeakTargetConfig) -> Vec<f32> {
    (0..actions.len())
        .map(|t| {
            let a = &actions[t];
            let dg = if t == 0 {
                0.0
            } else {
                (gripper[t] - gripper[t - 1]).abs()
            };
            norm(&a[0..3]) + cfg.rot_weight * norm(&a[3..6]) + cfg.gripper_weight * dg
        })
        .collect()
}

/// Jerk `j_t` (eq. 5) for every step, with the `t < 2` convention of the module docs.
pub fn jerk(actions: &[[f32; 7]]) -> Vec<f32> {
    let n = actions.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let mut j = vec![0.0; n];
    for t in 2..n {
        let d: Vec<f32> = (0..7)
            .map(|k| actions[t][k] - 2.0 * actions[t - 1][k] + actions[t - 2][k])
            .collect();
        j[t] = norm(&d);
    }
    j[0] = j[2];
    j[1] = j[2];
    j
}

/// Weak targets (P_t, E_t) of one trajectory (eqs. 4-7).
///
/// `gripper[t]` is the gripper command `g_t`; it must have the same length as `actions`.
pub fn weak_targets(actions: &[[f32; 7]], gripper: &[f32], cfg: &WeakTargetConfig) -> WeakTargets {
    assert_eq!(
        actions.len(),
        gripper.len(),
        "one gripper command per action"
    );
    let m = robust_normalise(&motion(actions, gripper, cfg), cfg.mad_eps);
    let j = robust_normalise(&jerk(actions), cfg.mad_eps);
    WeakTargets {
        p: m.iter().map(|&x| sigmoid_clipped(-x, cfg.clip)).collect(),
        e: j.iter().map(|&x| sigmoid_clipped(x, cfg.clip)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn act(xyz: [f32; 3], rot: [f32; 3], g: f32) -> [f32; 7] {
        [xyz[0], xyz[1], xyz[2], rot[0], rot[1], rot[2], g]
    }

    #[test]
    fn hand_computed_trajectory() {
        // Five steps moving along x with speeds 0,1,2,3,4 and a gripper flip at t = 3.
        let acts: Vec<[f32; 7]> = (0..5)
            .map(|t| {
                act(
                    [t as f32, 0.0, 0.0],
                    [0.0; 3],
                    if t >= 3 { 1.0 } else { -1.0 },
                )
            })
            .collect();
        let g: Vec<f32> = acts.iter().map(|a| a[6]).collect();
        let cfg = WeakTargetConfig::default();
        let m = motion(&acts, &g, &cfg);
        // m_3 = 3 + 0.1 * |1 - (-1)| = 3.2
        assert_eq!(m, vec![0.0, 1.0, 2.0, 3.2, 4.0]);
        // median 2, |dev| = [2,1,0,1.2,2] -> MAD 1.2
        let t = weak_targets(&acts, &g, &cfg);
        for (k, &mk) in m.iter().enumerate() {
            let z = (mk - 2.0) / (1.2 + 1e-6);
            let want = 1.0 / (1.0 + z.exp());
            assert!((t.p[k] - want).abs() < 1e-6, "P_{k}: {} vs {want}", t.p[k]);
        }
        // jerk: second differences of x are 0, gripper second differences: t=3: 1-2(-1)+(-1)=2,
        // t=4: 1-2+(-1)... = 1 - 2*1 + (-1) = -2 -> |2|; t=2: -1+2-1 = 0.
        let j = jerk(&acts);
        assert_eq!(j, vec![0.0, 0.0, 0.0, 2.0, 2.0]);
        // j = [0,0,0,2,2]: median 0, MAD 0 -> huge positive -> clipped -> sigma(60) = 1.
        assert!((t.e[3] - 1.0).abs() < 1e-6 && (t.e[4] - 1.0).abs() < 1e-6);
        assert!((t.e[0] - 0.5).abs() < 1e-6 && (t.e[2] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn boundary_t_below_two_copies_first_defined_jerk() {
        let acts = vec![
            act([0.0; 3], [0.0; 3], 0.0),
            act([5.0, 0.0, 0.0], [0.0; 3], 0.0),
            act([1.0, 0.0, 0.0], [0.0; 3], 0.0),
            act([1.0, 0.0, 0.0], [0.0; 3], 0.0),
        ];
        let j = jerk(&acts);
        // j_2 = |1 - 10 + 0| = 9, j_3 = |1 - 2 + 5| = 4
        assert_eq!(j, vec![9.0, 9.0, 9.0, 4.0]);
        assert_eq!(jerk(&acts[..2]), vec![0.0, 0.0]);
        let short = weak_targets(&acts[..2], &[0.0, 0.0], &WeakTargetConfig::default());
        assert_eq!(short.e, vec![0.5, 0.5]);
    }

    #[test]
    fn constant_motion_has_zero_mad_and_neutral_targets() {
        let acts = vec![act([0.3, 0.0, 0.0], [0.0, 0.2, 0.0], 1.0); 8];
        let g = vec![1.0; 8];
        let t = weak_targets(&acts, &g, &WeakTargetConfig::default());
        assert!(t.p.iter().all(|&p| (p - 0.5).abs() < 1e-6), "{:?}", t.p);
        assert!(t.e.iter().all(|&e| (e - 0.5).abs() < 1e-6), "{:?}", t.e);
        // One outlier with MAD = 0 saturates through the clip, never NaN.
        let mut acts2 = acts.clone();
        acts2[5] = act([1.0, 0.0, 0.0], [0.0, 0.2, 0.0], 1.0);
        let t2 = weak_targets(&acts2, &g, &WeakTargetConfig::default());
        assert!(t2.p[5] < 1e-20 && t2.p[5] >= 0.0);
        assert!(
            t2.p.iter()
                .chain(&t2.e)
                .all(|v| v.is_finite() && (0.0..=1.0).contains(v))
        );
    }
}
