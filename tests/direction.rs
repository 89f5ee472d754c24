//! The per-query d_t of the rollout glue equals the Frobenius cosine distance of the dense
//! ΔW_t = A B_t of every adapted layer (paper eq. 13), computed here from the factors.

mod common;
use burn::tensor::Tensor;
use phaselora::recording::DirectionTracker;
use phaselora_policy::analysis::update_direction::expert_updates;
use phaselora_policy::inference::policy::Policy;
use phaselora_policy::util::model_io::host_vec;

fn dense_distance(a: &Tensor<2>, bt: &Tensor<2>, bs: &Tensor<2>) -> f64 {
    let wt = host_vec(a.clone().matmul(bt.clone()));
    let ws = host_vec(a.clone().matmul(bs.clone()));
    let dot: f64 = wt.iter().zip(&ws).map(|(x, y)| *x as f64 * *y as f64).sum();
    let nt: f64 = wt.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    let ns: f64 = ws.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    1.0 - dot / (nt * ns)
}

#[test]
fn tracker_d_t_equals_the_dense_update_distance() {
    let dir = common::repo("runs/spatial_phaselora/ft_phaselora/checkpoint");
    let policy = Policy::load(&dir, &burn::tensor::Device::flex()).unwrap();
    let kind = policy.cfg.adapter.as_ref().unwrap().kind;
    let mut tracker = DirectionTracker::new(&policy);
    let names = tracker.layer_names();
    assert!(
        !names.is_empty() && names.len() <= policy.cfg.depth * 7,
        "{names:?}"
    );
    assert_eq!(
        tracker.query(Some(0.2), Some(0.9)),
        None,
        "no d_t at the first query"
    );
    let d = tracker.query(Some(0.7), Some(0.1)).unwrap();
    let layers = expert_updates(&policy.model);
    let mut max_d = 0.0f64;
    for ((_, u), got) in layers.iter().zip(&d) {
        let (a, bs) = u.factors(kind, 0.2, 0.9, false);
        let (_, bt) = u.factors(kind, 0.7, 0.1, false);
        let want = dense_distance(&a, &bt, &bs);
        assert!(
            (*got as f64 - want).abs() < 1e-4 + 1e-3 * want,
            "{got} vs {want}"
        );
        max_d = max_d.max(want);
    }
    assert!(
        max_d > 1e-4,
        "the descriptors change the direction: {max_d}"
    );
    // Same descriptors again: no change of direction.
    let same = tracker.query(Some(0.7), Some(0.1)).unwrap();
    assert!(same.iter().all(|v| v.abs() < 1e-4), "{same:?}");
    // A new episode starts without d_t.
    tracker.reset();
    assert_eq!(tracker.query(Some(0.7), Some(0.1)), None);
}
