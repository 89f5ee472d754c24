//! The update-direction analysis of the paper's Sec. 5 (Table 4, Fig. 3) on rollout records.
//!
//! Time axis. ΔW_t changes only when the policy is queried (one descriptor pair per predicted
//! chunk, of which `execute_steps` = 5 actions run), so the default axis is the **policy query**:
//! t indexes the queries of an episode, d_t compares query t with query t-1, a gripper
//! transition at control step s belongs to the query whose chunk produced the action at s, and
//! the ±5 neighbourhood spans ±5 queries. On the **control-step** axis (`--axis steps`) d_t is
//! the query's value at the steps where one is issued and exactly 0 in between (ΔW_t =
//! ΔW_{t-1}); four of five steps are then structural zeros, which tie in the Spearman ranks and
//! shrink the neighbourhoods to ±5 control steps (one query either side).

pub mod plot;
pub mod stats;

use crate::records::{RunMeta, StepRecord};
use serde::Serialize;
use stats::{GroupStats, Params, Sequence, group_stats, pooled_stats, top_threshold};
use std::collections::BTreeMap;

/// Which timesteps the statistics run over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// One timestep per policy query (default).
    Queries,
    /// One timestep per control step.
    Steps,
}

/// Median of the finite values; `None` for none.
pub fn median(v: &[f32]) -> Option<f64> {
    let mut s: Vec<f64> = v
        .iter()
        .filter(|x| x.is_finite())
        .map(|&x| x as f64)
        .collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

/// Timestep score of a query record: the across-layer median of d_t; 0 for a static adapter
/// (empty d_t); `None` at an episode's first query.
fn score_of(r: &StepRecord) -> Option<f64> {
    match &r.d_t {
        Some(d) if d.is_empty() => Some(0.0),
        Some(d) => median(d),
        None => None,
    }
}

/// One episode's records, in step order.
pub fn episodes(steps: &[StepRecord]) -> Vec<Vec<&StepRecord>> {
    let mut by: BTreeMap<u32, Vec<&StepRecord>> = BTreeMap::new();
    for s in steps {
        by.entry(s.episode).or_default().push(s);
    }
    by.into_values()
        .map(|mut v| {
            v.sort_by_key(|r| r.step);
            v
        })
        .collect()
}

fn is_transition(r: &StepRecord) -> bool {
    r.events
        .iter()
        .any(|e| e == "gripper_close" || e == "gripper_open")
}

/// The episode as a [`Sequence`] on `axis`.
pub fn sequence(ep: &[&StepRecord], axis: Axis) -> Sequence {
    let queries: Vec<&StepRecord> = ep.iter().copied().filter(|r| r.query_step).collect();
    let delta = |a: Option<f32>, b: Option<f32>| match (a, b) {
        (Some(a), Some(b)) => Some((a as f64 - b as f64).abs()),
        _ => None,
    };
    match axis {
        Axis::Queries => {
            let mut s = Sequence::default();
            for (q, r) in queries.iter().enumerate() {
                s.score.push(score_of(r));
                let prev = q.checked_sub(1).map(|p| queries[p]);
                s.dp.push(prev.and_then(|p| delta(r.p_hat, p.p_hat)));
                s.de.push(prev.and_then(|p| delta(r.e_hat, p.e_hat)));
            }
            let mut seen = std::collections::BTreeSet::new();
            for r in ep.iter().filter(|r| is_transition(r)) {
                if let Some(q) = r.query
                    && seen.insert(q)
                {
                    s.transitions.push(q as usize);
                }
            }
            s
        }
        Axis::Steps => {
            let mut s = Sequence::default();
            let mut started = false;
            let mut last: (Option<f32>, Option<f32>) = (None, None);
            for r in ep {
                if r.query_step {
                    let defined = started;
                    started = true;
                    s.score.push(if defined { score_of(r) } else { None });
                    s.dp.push(delta(r.p_hat, last.0));
                    s.de.push(delta(r.e_hat, last.1));
                    last = (r.p_hat, r.e_hat);
                } else if started {
                    // Same ΔW as the previous step: d_t = 0, no descriptor change.
                    let zero = |v: Option<f32>| v.map(|_| 0.0);
                    s.score.push(Some(0.0).filter(|_| r.query.is_some()));
                    s.dp.push(zero(last.0));
                    s.de.push(zero(last.1));
                } else {
                    s.score.push(None);
                    s.dp.push(None);
                    s.de.push(None);
                }
                if is_transition(r) {
                    s.transitions.push(r.step as usize);
                }
            }
            s
        }
    }
}

/// Results of one policy (label): per suite and overall.
#[derive(Debug, Clone, Serialize)]
pub struct PolicyResult {
    /// Label.
    pub label: String,
    /// Adapter kind.
    pub adapter: String,
    /// Adapted layers.
    pub layers: usize,
    /// Per suite.
    pub suites: BTreeMap<String, GroupStats>,
    /// All suites pooled (each suite keeps its own high-d_t threshold).
    pub overall: GroupStats,
    /// Episodes that reached the goal.
    pub successes: usize,
}

/// The whole analysis.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// Time axis.
    pub axis: Axis,
    /// Parameters.
    pub params: Params,
    /// One entry per policy label, in input order.
    pub policies: Vec<PolicyResult>,
}

/// Runs the analysis over record files (one run = meta + steps each); runs with the same label
/// are one policy, their suites taken from the metas.
pub fn analyse(runs: &[(RunMeta, Vec<StepRecord>)], axis: Axis, params: Params) -> Analysis {
    let mut order: Vec<String> = Vec::new();
    let mut by_label: BTreeMap<String, Vec<&(RunMeta, Vec<StepRecord>)>> = BTreeMap::new();
    for run in runs {
        if !by_label.contains_key(&run.0.label) {
            order.push(run.0.label.clone());
        }
        by_label.entry(run.0.label.clone()).or_default().push(run);
    }
    let mut policies = Vec::new();
    for label in order {
        let runs = &by_label[&label];
        let mut suites: BTreeMap<String, Vec<Sequence>> = BTreeMap::new();
        let mut successes = 0;
        for (meta, steps) in runs.iter().map(|r| (&r.0, &r.1)) {
            for ep in episodes(steps) {
                successes += ep.iter().any(|r| r.success) as usize;
                suites
                    .entry(meta.suite.clone())
                    .or_default()
                    .push(sequence(&ep, axis));
            }
        }
        let mut per_suite = BTreeMap::new();
        let mut all: Vec<&Sequence> = Vec::new();
        let mut group_of = Vec::new();
        let mut thresholds = Vec::new();
        for (gi, (name, seqs)) in suites.iter().enumerate() {
            let refs: Vec<&Sequence> = seqs.iter().collect();
            per_suite.insert(name.clone(), group_stats(&refs, params));
            let scores: Vec<f64> = seqs
                .iter()
                .flat_map(|s| s.score.iter().flatten().copied())
                .collect();
            thresholds.push(top_threshold(&scores, params.top));
            all.extend(refs);
            group_of.extend(std::iter::repeat_n(gi, seqs.len()));
        }
        let overall = pooled_stats(&all, &group_of, &thresholds, params);
        let first = &runs[0].0;
        policies.push(PolicyResult {
            label,
            adapter: first.adapter.clone(),
            layers: first.layers.len(),
            suites: per_suite,
            overall,
            successes,
        });
    }
    Analysis {
        axis,
        params,
        policies,
    }
}

fn fmt_rho(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.3}")).unwrap_or_else(|| "n/a".into())
}

fn fmt_pct(v: Option<f64>) -> String {
    v.map(|x| format!("{:.1}%", 100.0 * x))
        .unwrap_or_else(|| "n/a".into())
}

fn fmt_ratio(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.2}×"))
        .unwrap_or_else(|| "n/a".into())
}

/// Markdown tables in the layout of the paper's Table 4, one per policy.
pub fn markdown(a: &Analysis) -> String {
    let mut out = String::new();
    let axis = match a.axis {
        Axis::Queries => "policy queries",
        Axis::Steps => "control steps",
    };
    out.push_str(&format!(
        "Time axis: {axis}; high-d_t = top {:.0}% of valid timesteps within each suite (ties at \
         the threshold included); neighbourhoods = ±{} timesteps around gripper-command \
         transitions.\n\n",
        100.0 * a.params.top,
        a.params.window
    ));
    for p in &a.policies {
        let cols: Vec<(&str, &GroupStats)> = p
            .suites
            .iter()
            .map(|(k, v)| (k.as_str(), v))
            .chain((p.suites.len() > 1).then_some(("overall", &p.overall)))
            .collect();
        out.push_str(&format!(
            "### {} (`{}`, {} adapted layers)\n\n",
            p.label, p.adapter, p.layers
        ));
        out.push_str("| Analysis | Statistic |");
        for (name, _) in &cols {
            out.push_str(&format!(" {name} |"));
        }
        out.push_str("\n|---|---|");
        out.push_str(&"---|".repeat(cols.len()));
        out.push('\n');
        let row = |out: &mut String, a: &str, s: &str, f: &dyn Fn(&GroupStats) -> String| {
            out.push_str(&format!("| {a} | {s} |"));
            for (_, g) in &cols {
                out.push_str(&format!(" {} |", f(g)));
            }
            out.push('\n');
        };
        row(
            &mut out,
            "Descriptor alignment",
            "Spearman ρ(d_t, \\|ΔP̂_t\\|)",
            &|g| fmt_rho(g.rho_p),
        );
        row(&mut out, "", "Spearman ρ(d_t, \\|ΔÊ_t\\|)", &|g| {
            fmt_rho(g.rho_e)
        });
        row(
            &mut out,
            "Transition enrichment",
            "High-d_t near transitions",
            &|g| fmt_pct(g.high_near),
        );
        row(&mut out, "", "High-d_t outside transitions", &|g| {
            fmt_pct(g.high_outside)
        });
        row(
            &mut out,
            "",
            "Enrichment",
            &|g| match (g.high_near, g.high_outside) {
                // Every high-d_t timestep is near a transition: the ratio is unbounded.
                (Some(n), Some(o)) if n > 0.0 && o == 0.0 => "∞ (none outside)".into(),
                _ => fmt_ratio(g.enrichment),
            },
        );
        row(
            &mut out,
            "Scale",
            "median / max timestep score",
            &|g| match (g.score_median, g.score_max) {
                (Some(a), Some(b)) => format!("{a:.2e} / {b:.2e}"),
                _ => "n/a".into(),
            },
        );
        row(&mut out, "Counts", "episodes / valid timesteps", &|g| {
            format!("{} / {}", g.episodes, g.valid_steps)
        });
        row(
            &mut out,
            "",
            "transitions / near / outside timesteps",
            &|g| format!("{} / {} / {}", g.transitions, g.near_steps, g.outside_steps),
        );
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(step: u32, query: u32, query_step: bool, d: Option<f32>, p: f32) -> StepRecord {
        StepRecord {
            step,
            query: Some(query),
            query_step,
            p_hat: query_step.then_some(p),
            e_hat: query_step.then_some(p),
            d_t: if query_step {
                d.map(|v| vec![v, v + 1.0, v - 1.0])
            } else {
                None
            },
            ..StepRecord::default()
        }
    }

    /// Two queries of 5 steps: the second has median d_t 0.5; a gripper transition at step 7
    /// belongs to query 1.
    #[test]
    fn query_and_step_axes_place_values_and_transitions() {
        let mut steps: Vec<StepRecord> = (0..10)
            .map(|s| {
                rec(
                    s,
                    s / 5,
                    s % 5 == 0,
                    (s == 5).then_some(0.5),
                    s as f32 * 0.1,
                )
            })
            .collect();
        steps[7].events = vec!["gripper_close".into()];
        let eps = episodes(&steps);
        let q = sequence(&eps[0], Axis::Queries);
        assert_eq!(q.score, vec![None, Some(0.5)]);
        assert_eq!(q.transitions, vec![1]);
        assert!((q.dp[1].unwrap() - 0.5).abs() < 1e-6);
        let s = sequence(&eps[0], Axis::Steps);
        assert_eq!(s.score.len(), 10);
        assert_eq!(s.score[0], None);
        assert_eq!(s.score[3], Some(0.0));
        assert_eq!(s.score[5], Some(0.5));
        assert_eq!(s.dp[3], Some(0.0));
        assert_eq!(s.transitions, vec![7]);
    }

    /// End to end from records: 21 queries of 5 steps; scores (q mod 4) / 8 with ties, 1.0 at
    /// query 9 and 0.875 at query 17; a gripper transition at step 52 (query 10). Window 2:
    /// near = queries 8..=12 (5), outside 15; top 10 % of 20 valid = the 2 largest, one near,
    /// one outside: shares 1/5 and 1/15, enrichment 3. |ΔP̂| = 2 score (same ranks, ties
    /// included: ρ = 1), |ΔÊ| = 4 - score (ρ = -1). Dyadic values keep every sum exact in f32.
    #[test]
    fn records_give_known_spearman_and_enrichment() {
        let score = |q: u32| match q {
            9 => 1.0,
            17 => 0.875,
            _ => (q % 4) as f32 / 8.0,
        };
        let (mut p, mut e) = (0.0f32, 0.0f32);
        let mut steps = Vec::new();
        for s in 0..105u32 {
            let q = s / 5;
            let mut r = rec(s, q, s % 5 == 0, (q > 0).then(|| score(q)), 0.0);
            if r.query_step {
                if q > 0 {
                    p += 2.0 * score(q);
                    e += 4.0 - score(q);
                }
                r.p_hat = Some(p);
                r.e_hat = Some(e);
            }
            if s == 52 {
                r.events = vec!["gripper_close".into(), "grasp:bowl".into()];
            }
            steps.push(r);
        }
        let meta = RunMeta {
            label: "synthetic".into(),
            suite: "spatial".into(),
            scene: "libero_spatial_0".into(),
            policy: None,
            adapter: "phaselora".into(),
            layers: vec!["a".into(), "b".into(), "c".into()],
            execute_steps: 5,
        };
        let params = Params {
            top: 0.1,
            window: 2,
        };
        let a = analyse(&[(meta, steps)], Axis::Queries, params);
        let g = &a.policies[0].suites["spatial"];
        assert_eq!(g.valid_steps, 20);
        assert_eq!(g.rho_samples, 20);
        assert!((g.rho_p.unwrap() - 1.0).abs() < 1e-12, "{:?}", g.rho_p);
        assert!((g.rho_e.unwrap() + 1.0).abs() < 1e-12, "{:?}", g.rho_e);
        assert_eq!(g.threshold, Some(0.875));
        assert_eq!(g.transitions, 1);
        assert_eq!((g.near_steps, g.outside_steps, g.high_steps), (5, 15, 2));
        assert!((g.high_near.unwrap() - 0.2).abs() < 1e-12);
        assert!((g.high_outside.unwrap() - 1.0 / 15.0).abs() < 1e-12);
        assert!((g.enrichment.unwrap() - 3.0).abs() < 1e-12);
        assert_eq!(a.policies[0].overall, *g, "one suite: overall = the suite");
    }

    #[test]
    fn markdown_has_the_paper_rows() {
        let meta = RunMeta {
            label: "x".into(),
            suite: "spatial".into(),
            scene: "libero_spatial_0".into(),
            policy: None,
            adapter: "phaselora".into(),
            layers: vec!["a".into(), "b".into(), "c".into()],
            execute_steps: 5,
        };
        let steps: Vec<StepRecord> = (0..50)
            .map(|s| {
                rec(
                    s,
                    s / 5,
                    s % 5 == 0,
                    (s >= 5).then_some((s % 7) as f32),
                    s as f32,
                )
            })
            .collect();
        let a = analyse(&[(meta, steps)], Axis::Queries, Params::default());
        let md = markdown(&a);
        for needle in ["Spearman ρ(d_t, \\|ΔP̂_t\\|)", "Enrichment", "| spatial |"] {
            assert!(md.contains(needle), "{md}");
        }
        assert_eq!(a.policies[0].overall.valid_steps, 9);
    }
}
