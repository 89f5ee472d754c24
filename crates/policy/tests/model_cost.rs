//! The forward-cost switches of the model give the same values and gradients as the full
//! computation: trimming the last prefix layer's unread work (queries, attention, output
//! projection, MLP) changes neither the prefix keys/values nor any gradient.

mod common;
use burn::module::Module;
use burn::tensor::Device;
use common::*;
use phaselora_policy::adapters::{AdapterCtx, AdapterKind};
use phaselora_policy::model::VlaModel;
use phaselora_policy::train::optim::collect_grads;
use phaselora_policy::util::model_io::{PathMapper, host_vec};
use phaselora_policy::util::rng::SeededRng;

#[test]
fn trimmed_last_prefix_layer_gives_identical_keys_values_and_gradients() {
    let (_d, set) = synth("trim", 4, 12);
    let dev = Device::flex().autodiff();
    for kind in [AdapterKind::Lora, AdapterKind::Phaselora] {
        let cfg = with_adapter(&tiny(&set), kind);
        let model = VlaModel::new(&tiny(&set), 1, &dev)
            .attach_adapters(&cfg, 1, &dev)
            .map(&mut PathMapper::new(Randomise(SeededRng::new(4))));
        let idx: Vec<(usize, usize)> = (0..6).map(|i| set.index[i * 5]).collect();
        let batch = set.batch(&cfg, &idx, None, &dev).unwrap();
        let run = |trim: bool| {
            let mut ctx = AdapterCtx::plain(false);
            let emb = model.embed_prefix(&batch.input);
            let cache = model.encode_embedded_with(emb, &batch.input, &mut ctx, trim);
            // A loss that reads every layer's keys and values with distinct weights.
            let mut loss = None;
            let mut kv_host = Vec::new();
            for (i, (k, v)) in cache.kv.iter().enumerate() {
                kv_host.push((
                    host_vec(k.clone().flatten::<1>(0, 3)),
                    host_vec(v.clone().flatten::<1>(0, 3)),
                ));
                let term = k.clone().sin().sum().mul_scalar(1.0 + i as f32)
                    + v.clone().square().sum().mul_scalar(0.5 + i as f32);
                loss = Some(match loss {
                    None => term,
                    Some(l) => l + term,
                });
            }
            let grads = loss.unwrap().backward();
            let g: Vec<(String, Vec<f32>)> = collect_grads(&model, &grads)
                .into_iter()
                .map(|(p, t)| (p, host_vec(t)))
                .collect();
            (kv_host, g)
        };
        let (kv_full, g_full) = run(false);
        let (kv_trim, g_trim) = run(true);
        assert_eq!(kv_full.len(), kv_trim.len());
        for (a, b) in kv_full.iter().zip(&kv_trim) {
            assert!(a.0 == b.0 && a.1 == b.1, "{kind:?}: keys/values differ");
        }
        assert!(!g_full.is_empty(), "no gradients");
        assert_eq!(
            g_full.iter().map(|g| &g.0).collect::<Vec<_>>(),
            g_trim.iter().map(|g| &g.0).collect::<Vec<_>>(),
            "{kind:?}: different sets of parameters get gradients"
        );
        for (a, b) in g_full.iter().zip(&g_trim) {
            assert!(a.1 == b.1, "{kind:?}: gradient of {} differs", a.0);
        }
        // The last layer's unread projections get no gradient in either mode, its k/v do.
        let last = cfg.depth - 1;
        let has = |name: &str| {
            g_full.iter().any(|g| {
                g.0.starts_with(&format!("prefix_layers.{last}.proj.{name}."))
            })
        };
        assert!(has("k") && has("v") && !has("q") && !has("down"));
    }
}
