//! The paper's Sec. 5 / Table 4 statistics on per-episode sequences: Spearman correlations of
//! the timestep score with descriptor changes, and the enrichment of high-d_t timesteps near
//! gripper-command transitions.

use serde::Serialize;

/// One episode on the chosen time axis.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sequence {
    /// Timestep score (median of d_t over layers); `None` where undefined (first query).
    pub score: Vec<Option<f64>>,
    /// |ΔP̂_t|, `None` where undefined.
    pub dp: Vec<Option<f64>>,
    /// |ΔÊ_t|, `None` where undefined.
    pub de: Vec<Option<f64>>,
    /// Timesteps of gripper-command transitions.
    pub transitions: Vec<usize>,
}

/// Average ranks (1-based), ties sharing the mean of their positions.
pub fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

/// Pearson correlation; `None` with fewer than 2 samples or a constant input.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len();
    if n < 2 || y.len() != n {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return None;
    }
    Some(sxy / (sxx * syy).sqrt())
}

/// Spearman's rho with average ranks for ties (Pearson correlation of the ranks).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    pearson(&ranks(x), &ranks(y))
}

/// Table 4 statistics of one group of episodes (a suite, or all suites).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct GroupStats {
    /// Episodes.
    pub episodes: usize,
    /// Valid timesteps (defined score).
    pub valid_steps: usize,
    /// Spearman rho(score, |ΔP̂|) over steps where both are defined.
    pub rho_p: Option<f64>,
    /// Spearman rho(score, |ΔÊ|).
    pub rho_e: Option<f64>,
    /// Samples used for the correlations.
    pub rho_samples: usize,
    /// The score of the k-th largest step, k = ceil(top * valid_steps); steps at or above it
    /// are high-d_t (ties at the threshold included). `None` when the score is constant.
    pub threshold: Option<f64>,
    /// High-d_t steps.
    pub high_steps: usize,
    /// Gripper-command transitions.
    pub transitions: usize,
    /// Valid steps within ±window of a transition.
    pub near_steps: usize,
    /// Valid steps outside every neighbourhood.
    pub outside_steps: usize,
    /// Share of near steps that are high-d_t.
    pub high_near: Option<f64>,
    /// Share of outside steps that are high-d_t.
    pub high_outside: Option<f64>,
    /// `high_near / high_outside`.
    pub enrichment: Option<f64>,
    /// Median of the valid timestep scores (their scale: float32 rounding is ~1e-7).
    pub score_median: Option<f64>,
    /// Largest valid timestep score.
    pub score_max: Option<f64>,
}

/// Parameters of the enrichment analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Params {
    /// Fraction of steps that are high-d_t (0.1).
    pub top: f64,
    /// Neighbourhood half-width in timesteps (5).
    pub window: usize,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            top: 0.1,
            window: 5,
        }
    }
}

/// The k-th largest value, k = ceil(top * n) clamped to [1, n]; `None` for empty or constant input.
pub fn top_threshold(values: &[f64], top: f64) -> Option<f64> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mut s = values.to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    if s[0] == s[n - 1] {
        return None;
    }
    let k = ((top * n as f64).ceil() as usize).clamp(1, n);
    Some(s[k - 1])
}

/// Statistics of the episodes of one group; the high-d_t threshold is computed within the
/// group (the paper: top 10% of timesteps within each suite).
pub fn group_stats(seqs: &[&Sequence], p: Params) -> GroupStats {
    let threshold = {
        let all: Vec<f64> = seqs
            .iter()
            .flat_map(|s| s.score.iter().flatten().copied())
            .collect();
        top_threshold(&all, p.top)
    };
    group_stats_with(seqs, p, |_| threshold)
}

/// Statistics of several groups pooled: each sequence's high-d_t threshold is the one of its
/// own group (`group_of[i]` indexes `thresholds`), the counts and correlation samples pooled.
pub fn pooled_stats(
    seqs: &[&Sequence],
    group_of: &[usize],
    thresholds: &[Option<f64>],
    p: Params,
) -> GroupStats {
    group_stats_with(seqs, p, |i| thresholds[group_of[i]])
}

fn group_stats_with(
    seqs: &[&Sequence],
    p: Params,
    threshold_of: impl Fn(usize) -> Option<f64>,
) -> GroupStats {
    let mut g = GroupStats {
        episodes: seqs.len(),
        ..GroupStats::default()
    };
    let (mut xs, mut ps, mut es) = (Vec::new(), Vec::new(), Vec::new());
    let mut any_threshold = false;
    let (mut hn, mut ho) = (0usize, 0usize);
    let mut scores = Vec::new();
    for (i, s) in seqs.iter().enumerate() {
        let thr = threshold_of(i);
        any_threshold |= thr.is_some();
        g.transitions += s.transitions.len();
        let near = |t: usize| s.transitions.iter().any(|&c| t.abs_diff(c) <= p.window);
        for (t, score) in s.score.iter().enumerate() {
            let Some(x) = *score else { continue };
            g.valid_steps += 1;
            scores.push(x);
            if let (Some(dp), Some(de)) = (
                s.dp.get(t).copied().flatten(),
                s.de.get(t).copied().flatten(),
            ) {
                xs.push(x);
                ps.push(dp);
                es.push(de);
            }
            let high = thr.is_some_and(|h| x >= h);
            g.high_steps += high as usize;
            if near(t) {
                g.near_steps += 1;
                hn += high as usize;
            } else {
                g.outside_steps += 1;
                ho += high as usize;
            }
        }
    }
    scores.sort_by(f64::total_cmp);
    g.score_max = scores.last().copied();
    g.score_median = (!scores.is_empty()).then(|| {
        let n = scores.len();
        0.5 * (scores[(n - 1) / 2] + scores[n / 2])
    });
    g.rho_samples = xs.len();
    g.rho_p = spearman(&xs, &ps);
    g.rho_e = spearman(&xs, &es);
    if seqs.len() == 1 || !any_threshold {
        g.threshold = threshold_of(0);
    }
    if any_threshold {
        let share = |h: usize, n: usize| (n > 0).then(|| h as f64 / n as f64);
        g.high_near = share(hn, g.near_steps);
        g.high_outside = share(ho, g.outside_steps);
        g.enrichment = match (g.high_near, g.high_outside) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        };
    } else {
        g.high_steps = 0;
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn ranks_average_ties() {
        assert_eq!(ranks(&[10.0, 20.0, 20.0, 5.0]), vec![2.0, 3.5, 3.5, 1.0]);
        assert_eq!(ranks(&[1.0, 1.0, 1.0]), vec![2.0, 2.0, 2.0]);
    }

    #[test]
    fn spearman_known_values() {
        // Monotone: +1 / -1 whatever the spacing.
        assert!(close(
            spearman(&[1.0, 2.0, 3.0, 4.0], &[1.0, 10.0, 100.0, 1e4]).unwrap(),
            1.0
        ));
        assert!(close(
            spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap(),
            -1.0
        ));
        // Without ties rho = 1 - 6 Σd² / (n(n²-1)): ranks of y (2,1,4,3,5): Σd² = 4, n = 5.
        let r = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0]).unwrap();
        assert!(close(r, 1.0 - 6.0 * 4.0 / 120.0), "{r}");
        // Ties: x ranks (1, 2.5, 2.5, 4), y ranks (1, 2, 3, 4): Pearson of the ranks by hand is
        // 4.5 / sqrt(4.5 * 5) = 0.9486832980505138.
        let r = spearman(&[1.0, 2.0, 2.0, 3.0], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!(close(r, 4.5 / (4.5f64 * 5.0).sqrt()), "{r}");
        // Constant input: undefined.
        assert_eq!(spearman(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), None);
        assert_eq!(spearman(&[1.0], &[1.0]), None);
    }

    #[test]
    fn threshold_takes_the_kth_largest_and_rejects_constants() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(top_threshold(&v, 0.1), Some(19.0)); // k = 2
        assert_eq!(top_threshold(&v[..15], 0.1), Some(14.0)); // k = ceil(1.5) = 2
        assert_eq!(top_threshold(&[0.0; 8], 0.1), None);
        assert_eq!(top_threshold(&[], 0.1), None);
    }

    /// 20 valid steps, transitions at t = 10 with window 2 -> near = 8..=12 (5 steps), 15
    /// outside. The two largest scores (k = 2) sit at t = 9 and t = 17: one near, one
    /// outside -> shares 1/5 and 1/15, enrichment 3.
    #[test]
    fn enrichment_counts_shares_near_and_outside() {
        let mut score: Vec<Option<f64>> = (0..21).map(|t| Some(t as f64 * 0.01)).collect();
        score[0] = None; // first query: no d_t
        for v in score.iter_mut().skip(1) {
            *v = Some(v.unwrap() % 0.05);
        }
        score[9] = Some(1.0);
        score[17] = Some(0.9);
        let s = Sequence {
            score,
            dp: vec![None; 21],
            de: vec![None; 21],
            transitions: vec![10],
        };
        let g = group_stats(
            &[&s],
            Params {
                top: 0.1,
                window: 2,
            },
        );
        assert_eq!(g.valid_steps, 20);
        assert_eq!(g.threshold, Some(0.9));
        assert_eq!(g.high_steps, 2);
        assert_eq!((g.near_steps, g.outside_steps), (5, 15));
        assert!(close(g.high_near.unwrap(), 0.2));
        assert!(close(g.high_outside.unwrap(), 1.0 / 15.0));
        assert!(close(g.enrichment.unwrap(), 3.0));
        assert_eq!(g.rho_p, None); // no descriptor changes given
        assert_eq!(g.score_max, Some(1.0));
    }

    /// Ties at the threshold are all high: scores 1, 1, 1 and seventeen 0s with top 10%
    /// (k = 2) -> three high steps.
    #[test]
    fn ties_at_the_threshold_are_included() {
        let mut score = vec![Some(0.0); 20];
        for t in [3, 4, 15] {
            score[t] = Some(1.0);
        }
        let s = Sequence {
            score,
            dp: vec![None; 20],
            de: vec![None; 20],
            transitions: vec![4],
        };
        let g = group_stats(
            &[&s],
            Params {
                top: 0.1,
                window: 1,
            },
        );
        assert_eq!(g.high_steps, 3);
        assert_eq!((g.score_median, g.score_max), (Some(0.0), Some(1.0)));
        // near = 3, 4, 5 (2 high of 3), outside 17 steps (1 high).
        assert!(close(g.high_near.unwrap(), 2.0 / 3.0));
        assert!(close(g.high_outside.unwrap(), 1.0 / 17.0));
        assert!(close(g.enrichment.unwrap(), 34.0 / 3.0));
    }

    #[test]
    fn constant_scores_give_no_enrichment_and_correlations_use_defined_steps() {
        let s = Sequence {
            score: vec![None, Some(0.0), Some(0.0), Some(0.0)],
            dp: vec![None, Some(0.1), Some(0.2), Some(0.3)],
            de: vec![None, Some(0.1), Some(0.2), Some(0.3)],
            transitions: vec![2],
        };
        let g = group_stats(&[&s], Params::default());
        assert_eq!(g.threshold, None);
        assert_eq!(g.enrichment, None);
        assert_eq!(g.high_steps, 0);
        assert_eq!(g.rho_samples, 3);
        assert_eq!(g.rho_p, None); // constant score
        let s2 = Sequence {
            score: vec![None, Some(0.3), Some(0.1), Some(0.2)],
            dp: vec![None, Some(3.0), Some(1.0), Some(2.0)],
            de: vec![None, Some(1.0), Some(3.0), Some(2.0)],
            transitions: vec![],
        };
        let g = group_stats(&[&s2], Params::default());
        assert!(close(g.rho_p.unwrap(), 1.0));
        assert!(close(g.rho_e.unwrap(), -1.0));
        assert_eq!(g.near_steps, 0);
        assert_eq!(g.high_near, None);
    }

    /// Pooling keeps each group's own threshold.
    #[test]
    fn pooled_uses_per_group_thresholds() {
        let a = Sequence {
            score: vec![Some(1.0), Some(2.0)],
            dp: vec![None; 2],
            de: vec![None; 2],
            transitions: vec![1],
        };
        let b = Sequence {
            score: vec![Some(10.0), Some(20.0)],
            dp: vec![None; 2],
            de: vec![None; 2],
            transitions: vec![],
        };
        let g = pooled_stats(
            &[&a, &b],
            &[0, 1],
            &[Some(2.0), Some(20.0)],
            Params {
                top: 0.5,
                window: 0,
            },
        );
        assert_eq!(g.high_steps, 2);
        assert_eq!((g.near_steps, g.outside_steps), (1, 3));
        assert!(close(g.high_near.unwrap(), 1.0));
        assert!(close(g.high_outside.unwrap(), 1.0 / 3.0));
    }
}
