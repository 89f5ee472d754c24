//! Where the hand may go: the reach-limited geometry of pick and place (a far destination's
//! rim grasp nearest the robot base, carries that move inwards first far out) and the height
//! at which the open hand passes over the objects near its way. Pure functions of positions.

/// The rim grasp nearest `base` of a hollow object with footprint centre `c` and rim radius
/// `r`: the grasp point (x, y) and the horizontal closing direction (base -> centre, unit).
pub fn near_base_rim(c: [f32; 2], r: f32, base: [f32; 2]) -> ([f32; 2], [f32; 2]) {
    let d = [c[0] - base[0], c[1] - base[1]];
    let n = d[0].hypot(d[1]).max(1e-6);
    let d = [d[0] / n, d[1] / n];
    ([c[0] - r * d[0], c[1] - r * d[1]], d)
}

/// A carry goal `goal` (x, y) for a site at `site`: a site farther than `far` from the
/// robot base and more than 2 cm farther out than the goal first moves straight towards the
/// base, to the goal's distance, and only then across. The reach shrinks as the site rises
/// (an object picked far out is lifted at the edge of the workspace), and a path across at
/// the far radius stretches the arm into its elbow-straight singularity, where it sticks.
pub fn inward(goal: [f32; 2], site: [f32; 2], base: [f32; 2], far: f32) -> [f32; 2] {
    let r = |p: [f32; 2]| (p[0] - base[0]).hypot(p[1] - base[1]);
    let (rg, rs) = (r(goal), r(site));
    if rs <= far || rs <= rg + 0.02 {
        return goal;
    }
    let k = rg / rs.max(1e-6);
    [
        base[0] + k * (site[0] - base[0]),
        base[1] + k * (site[1] - base[1]),
    ]
}

/// Lowest site height at which a hand whose finger tips reach `tips` below the site passes
/// 3 cm over every obstacle (world bounds) whose footprint comes within 6 cm of the straight
/// way from `from` to `to` (x, y): a bowl or mug just set down next to the next object.
pub fn pass_over(
    from: [f32; 2],
    to: [f32; 2],
    obstacles: &[([f32; 3], [f32; 3])],
    tips: f32,
) -> f32 {
    let near = |lo: [f32; 3], hi: [f32; 3]| {
        (0..=8).any(|k| {
            let t = k as f32 / 8.0;
            let p = [
                from[0] + t * (to[0] - from[0]),
                from[1] + t * (to[1] - from[1]),
            ];
            let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
            let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
            dx.hypot(dy) < 0.06
        })
    };
    obstacles
        .iter()
        .filter(|(lo, hi)| near(*lo, *hi))
        .map(|(_, hi)| hi[2] + 0.03 + tips)
        .fold(f32::NEG_INFINITY, f32::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_base_rim_is_on_the_base_side_and_closes_radially() {
        let (p, d) = near_base_rim([0.06, 0.0], 0.05, [-0.66, 0.0]);
        assert!((p[0] - 0.01).abs() < 1e-6 && p[1].abs() < 1e-6, "{p:?}");
        assert!((d[0] - 1.0).abs() < 1e-6 && d[1].abs() < 1e-6, "{d:?}");
        // Off the base's axis: the grasp lies on the base -> centre line, r short of it.
        let (p, d) = near_base_rim([0.0, 0.3], 0.05, [-0.4, 0.0]);
        assert!(
            (d[0] - 0.8).abs() < 1e-5 && (d[1] - 0.6).abs() < 1e-5,
            "{d:?}"
        );
        assert!(
            (p[0] + 0.04).abs() < 1e-5 && (p[1] - 0.27).abs() < 1e-5,
            "{p:?}"
        );
    }

    #[test]
    fn far_carries_move_inwards_first() {
        let base = [-0.66, 0.0];
        // Site 0.80 m out, goal 0.70 m out at another angle: first to 0.70 m along the site's
        // own ray.
        let site = [0.14, 0.0];
        let goal = [0.04, 0.0];
        let g = inward([0.0, 0.2], site, base, 0.62);
        let rg = (0.0f32 + 0.66).hypot(0.2);
        assert!(
            g[1].abs() < 1e-6 && (g[0] - (rg - 0.66)).abs() < 1e-5,
            "{g:?}"
        );
        // Within 2 cm of the goal's distance, or within reach: the goal itself.
        assert_eq!(inward(goal, [0.05, 0.0], base, 0.62), goal);
        assert_eq!(inward([0.2, 0.0], [-0.2, 0.1], base, 0.62), [0.2, 0.0]);
        // A goal farther out than the site is never pulled in.
        assert_eq!(inward([0.2, 0.0], [0.1, 0.0], base, 0.62), [0.2, 0.0]);
    }

    #[test]
    fn the_way_to_the_next_grasp_passes_over_objects_near_it() {
        // A mug (top at 0.55) just set down between the hand and the next object.
        let mug = ([0.10, -0.04, 0.44], [0.18, 0.04, 0.55]);
        let far_off = ([0.5, 0.5, 0.40], [0.6, 0.6, 0.90]);
        let z = pass_over([0.0, 0.0], [0.3, 0.0], &[mug, far_off], 0.009);
        assert!((z - (0.55 + 0.03 + 0.009)).abs() < 1e-6, "{z}");
        // Off to the side by more than 6 cm: no constraint.
        let z = pass_over([0.0, 0.2], [0.3, 0.2], &[mug], 0.009);
        assert_eq!(z, f32::NEG_INFINITY);
    }
}
