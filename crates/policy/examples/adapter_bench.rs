//! Dev aid (not a benchmark): forward + backward time of one adapted action-expert projection
//! (batch 32 x 10 tokens, 64 -> 128, rank 16) per formulation: dense, LoRA, PhaseLoRA stacked
//! as composed ops, the fused PhaseLoRA op, and a per-sample `B_t`; then the fused host kernel
//! alone, per formulation (`-- --kernel-only`: only that). `cargo run --release -p
//! phaselora-policy --example adapter_bench`.
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor};
use phaselora_policy::util::model_io::host_vec;
use phaselora_policy::util::rng::SeededRng;
use std::time::Instant;

/// A named way to compute one adapted projection.
type Variant<'a> = (&'static str, Box<dyn Fn() -> Tensor<3> + 'a>);

fn med(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    phaselora_policy::util::threads::pin_global_pool();
    let dev = Device::flex().autodiff();
    let mut rng = SeededRng::new(0);
    let (b, t, din, dout, r) = (32, 10, 64, 128, 16);
    let x = rng.normal_tensor([b, t, din], 1.0, &dev).require_grad();
    let w = rng.normal_tensor([din, dout], 0.1, &dev);
    let a = rng.normal_tensor([din, r], 0.1, &dev).require_grad();
    let bs: Vec<Tensor<2>> = (0..4)
        .map(|_| rng.normal_tensor([r, dout], 0.1, &dev).require_grad())
        .collect();
    let c: Vec<Tensor<3>> = (0..3)
        .map(|_| rng.normal_tensor([b, 1, 1], 0.5, &dev))
        .collect();
    let stacked = Tensor::cat(
        vec![c[0].ones_like(), c[0].clone(), c[1].clone(), c[2].clone()],
        2,
    )
    .reshape([b, 1, 4, 1]);
    let variants: Vec<Variant> = vec![
        ("dense", Box::new(|| linear(x.clone(), w.clone(), None))),
        (
            "lora",
            Box::new(|| {
                linear(x.clone(), w.clone(), None)
                    + linear(linear(x.clone(), a.clone(), None), bs[0].clone(), None)
            }),
        ),
        (
            "stacked",
            Box::new(|| {
                let h = linear(x.clone(), a.clone(), None);
                let hk = h
                    .reshape([b, t, 1, r])
                    .mul(stacked.clone())
                    .reshape([b, t, 4 * r]);
                linear(x.clone(), w.clone(), None) + linear(hk, Tensor::cat(bs.clone(), 0), None)
            }),
        ),
        (
            "fused",
            Box::new(|| {
                let cc = stacked.clone().reshape([b, 4]);
                linear(x.clone(), w.clone(), None)
                    + phaselora_policy::kernels::phaselora_op::fused_delta(
                        x.clone(),
                        a.clone(),
                        cc,
                        [0, 1, 2, 3].map(|i| Some(bs[i].clone())),
                    )
                    .unwrap()
            }),
        ),
        (
            "per_sample",
            Box::new(|| {
                let h = linear(x.clone(), a.clone(), None);
                let bt = bs[0].clone().reshape([1, r, dout])
                    + bs[1].clone().reshape([1, r, dout]).mul(c[0].clone())
                    + bs[2].clone().reshape([1, r, dout]).mul(c[1].clone())
                    + bs[3].clone().reshape([1, r, dout]).mul(c[2].clone());
                linear(x.clone(), w.clone(), None) + h.matmul(bt)
            }),
        ),
    ];
    kernel_only();
    if std::env::args().any(|a| a == "--kernel-only") {
        return;
    }
    for round in 0..2 {
        for (name, f) in &variants {
            let (mut fw, mut bw) = (vec![], vec![]);
            for _ in 0..200 {
                let t0 = Instant::now();
                let y = f();
                let s = y.sum();
                let _ = host_vec(s.clone());
                fw.push(t0.elapsed().as_secs_f64() * 1e6);
                let t0 = Instant::now();
                let g = s.backward();
                let _ = host_vec(x.grad(&g).unwrap().slice([0..1, 0..1, 0..1]).reshape([1]));
                bw.push(t0.elapsed().as_secs_f64() * 1e6);
            }
            if round == 1 {
                println!("{name:<12} fwd {:7.1} us bwd {:7.1} us", med(fw), med(bw));
            }
        }
    }
}

/// The fused host kernel alone at the expert's 64 -> 128 shape, per formulation
/// (`KernelMode`), forward and backward: median and minimum over 300 calls (the minimum is the
/// least disturbed by other load on a shared host).
#[allow(dead_code)]
pub fn kernel_only() {
    use phaselora_policy::kernels::phaselora_kernel::{
        DeltaDims, DeltaInputs, KernelMode, backward, forward, set_mode,
    };
    let d = DeltaDims {
        batch: 32,
        tokens: 10,
        d_in: 64,
        rank: 16,
        terms: 4,
        d_out: 128,
    };
    let f = |n: usize| {
        (0..n)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5)
            .collect::<Vec<f32>>()
    };
    let (x, a, b, c, dout) = (
        f(320 * 64),
        f(64 * 16),
        f(64 * 128),
        f(32 * 4),
        f(320 * 128),
    );
    let b: Vec<&[f32]> = b.chunks_exact(16 * 128).collect();
    let inp = DeltaInputs {
        x: &x,
        a: &a,
        b: &b,
        c: &c,
    };
    let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    for mode in [
        KernelMode::Stacked,
        KernelMode::PerSample,
        KernelMode::Stacked,
        KernelMode::PerSample,
    ] {
        set_mode(mode);
        let (mut fw, mut bw) = (vec![], vec![]);
        for _ in 0..300 {
            let t0 = Instant::now();
            let (_, tape) = forward(d, inp, true);
            fw.push(t0.elapsed().as_secs_f64() * 1e6);
            let t0 = Instant::now();
            let _ = backward(d, &tape.unwrap(), inp, &dout, [true; 4]);
            bw.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        println!(
            "kernel {mode:<16?} fwd median {:6.1} min {:6.1} us, bwd median {:6.1} min {:6.1} us",
            med(fw.clone()),
            min(&fw),
            med(bw.clone()),
            min(&bw)
        );
    }
    set_mode(KernelMode::PerSample);
}
