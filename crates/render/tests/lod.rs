//! The level of detail (`Renderer::set_lod_pixels`) changes few pixels: a thin box's edge faces
//! are left out only where they are narrower than the threshold on screen. LIBERO scenes at
//! init state 0, both cameras, with the default threshold against every triangle drawn.

mod common;

use common::{imported, renderer};
use phaselora_render::DEFAULT_LOD_PIXELS;

#[test]
fn default_level_of_detail_changes_few_pixels() {
    let Some(r) = renderer() else { return };
    let mut changed_somewhere = false;
    for suite in ["libero_spatial", "libero_goal", "libero_object"] {
        let env = imported(suite);
        let world = env.world().unwrap();
        r.set_lod_pixels(0.0);
        let exact = r.render_batch(&[world]).unwrap().remove(0);
        r.set_lod_pixels(DEFAULT_LOD_PIXELS);
        let lod = r.render_batch(&[world]).unwrap().remove(0);
        assert_eq!(exact.len(), 2, "{suite}: agentview and wrist");
        for ((name, a), (_, b)) in exact.iter().zip(&lod) {
            let pixels = a.data.len() / 3;
            let differ = a
                .data
                .chunks(3)
                .zip(b.data.chunks(3))
                .filter(|(p, q)| p != q)
                .count();
            // At most 1.5 % of the image (measured 2026-12-21: 113 of 16,384 agentview
            // pixels on libero_spatial_00, 99 on libero_goal_00; 45 and 58 of the wrist's).
            assert!(
                differ * 200 <= 3 * pixels,
                "{suite} {name}: {differ} of {pixels} pixels differ"
            );
            changed_somewhere |= differ > 0;
        }
    }
    // The thin boxes of these scenes (bowl walls, cabinet panels) are left out somewhere.
    assert!(changed_somewhere, "the level of detail left nothing out");
}
