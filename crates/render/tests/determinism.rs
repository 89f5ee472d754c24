//! Same state, same pixels: repeated renders, twin envs, batched and single renders agree.

mod common;

use common::{env, renderer};
use phaselora_gym::Env;

#[test]
fn same_state_gives_identical_pixels() {
    let Some(r) = renderer() else { return };
    let mut a = env("libero_spatial_0.toml", 3);
    let mut b = env("libero_spatial_0.toml", 3);
    for _ in 0..3 {
        a.step(&[0.3, -0.2, 0.1, 0.0, 0.0, 0.1, 1.0]).unwrap();
        b.step(&[0.3, -0.2, 0.1, 0.0, 0.0, 0.1, 1.0]).unwrap();
    }
    let (wa, wb) = (a.world().unwrap(), b.world().unwrap());
    assert_eq!(wa.state_hash(), wb.state_hash());
    let first = r.render_batch(&[wa]).unwrap();
    let again = r.render_batch(&[wa]).unwrap();
    let twin = r.render_batch(&[wb]).unwrap();
    assert_eq!(first, again, "re-rendering the same world");
    assert_eq!(first, twin, "a twin world with the same state");
    // In a batch with another scene's world the images do not change either.
    let other = env("piper_red_cube.toml", 1);
    let batch = r.render_batch(&[other.world().unwrap(), wa]).unwrap();
    assert_eq!(batch[1], first[0], "rendered in a batch");
    // A different state gives a different picture.
    let c = env("libero_spatial_0.toml", 3);
    assert_ne!(r.render_batch(&[c.world().unwrap()]).unwrap(), first);
}
