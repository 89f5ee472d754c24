use crate::router::Router;
use crate::util::model_io::host_vec;
use crate::util::rng::SeededRng;
use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};

/// Values and every gradient (router parameters, the pool, and a deep "prefix" chain that the
/// overlapped op takes as its ordering parent) of `router` with and without the overlap.
/// `big`: the `small` preset's shapes (batch 32, 30 steps, hidden 128: the input products are
/// large enough to run on several threads in the plain op, serially on the helper thread).
/// `router_only`: the loss reads only the router (as its supervision alone): the ordering parent
/// is then reached only through the op.
fn run(
    overlap: bool,
    dropout: bool,
    pool_grad: bool,
    big: bool,
    router_only: bool,
) -> Vec<Vec<f32>> {
    let dev = Device::flex().autodiff();
    let mut rng = SeededRng::new(11);
    let (b, t, h, dp) = if big {
        (32, 30, 128, 128)
    } else {
        (20, 7, 24, 16)
    };
    let router = Router::new(dp, None, h, &mut rng, &dev);
    let mut pool = rng.normal_tensor([b, dp], 1.0, &dev);
    if pool_grad {
        pool = pool.require_grad();
    }
    let feats = rng.normal_tensor([b, t, 23], 1.0, &dev);
    let mask = dropout.then(|| {
        let m = rng.keep_mask(b * t * h, 0.9);
        Tensor::<3>::from_data(TensorData::new(m, [b, t, h]), &dev)
    });
    // A chain of ops deeper than the router, standing in for the prefix transformer.
    let x = rng.normal_tensor([b, 2, 3, 4], 1.0, &dev).require_grad();
    let started = router.start(pool.clone(), None, feats, mask, overlap);
    let mut y = x.clone();
    for _ in 0..12 {
        y = y.mul_scalar(1.01).add_scalar(0.1).tanh();
    }
    let out = started.finish(Some(y.clone()));
    let w = rng.normal_tensor([b], 1.0, &dev);
    let mut loss =
        (out.p.clone().mul(w.clone()) + out.e.clone()).sum() + out.e_logit.clone().square().sum();
    if !router_only {
        loss = loss + y.clone().square().sum();
    }
    let g = loss.backward();
    let mut v = vec![host_vec(out.p), host_vec(out.e)];
    let mut grads = vec![];
    struct Collect<'a>(&'a burn::tensor::Gradients, &'a mut Vec<Vec<f32>>);
    impl burn::module::ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
            self.1
                .push(p.val().grad(self.0).map(host_vec).expect("router gradient"));
        }
    }
    router.visit(&mut Collect(&g, &mut grads));
    v.extend(grads);
    if !router_only {
        v.push(host_vec(x.grad(&g).expect("chain gradient")));
    }
    if pool_grad {
        v.push(host_vec(pool.grad(&g).expect("pool gradient")));
    }
    v
}

#[test]
fn overlapped_router_equals_the_plain_op_bitwise() {
    let cases = [
        (true, false, true, false),
        (false, true, false, false),
        (true, false, false, true),
    ];
    for (dropout, pool_grad, big, router_only) in cases {
        let before = super::deferred_runs();
        let o = run(true, dropout, pool_grad, big, router_only);
        assert!(
            super::deferred_runs() > before,
            "the backward ran on the helper thread"
        );
        let p = run(false, dropout, pool_grad, big, router_only);
        assert_eq!(o.len(), p.len());
        for (i, (a, b)) in o.iter().zip(&p).enumerate() {
            assert_eq!(a, b, "output/gradient {i} (dropout {dropout})");
        }
    }
}

#[test]
fn composed_ops_mode_runs_the_composed_router() {
    let o = crate::kernels::with_composed_ops(|| run(true, true, true, false, false));
    let p = run(false, true, true, false, false);
    for (a, b) in o.iter().zip(&p) {
        for (u, v) in a.iter().zip(b) {
            assert!((u - v).abs() < 2e-5 * (1.0 + v.abs()), "{u} vs {v}");
        }
    }
}
