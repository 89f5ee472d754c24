//! The hand's palm above a top-down grasp: where it would meet a neighbouring object, and how
//! far along a box's long side the grasp moves to keep it clear. Pure functions of positions.
//!
//! The Panda hand (`assets/robots/panda/meshes/hand.stl`, in the grasp site's frame) is 20.8
//! cm long along the closing axis and 6.4 cm deep across it, but only from 7.7 cm behind the
//! site; its lower part, from 3.1 cm behind the site (where the fingers leave it), is 20 cm
//! long and 4.4 cm deep. A flat box on the floor (LIBERO-Object's cream cheese, 1.8 cm tall) is
//! grasped with the site 1.1 cm above the floor, so the palm comes down to 4.2 cm: next to a
//! can lying 1.5 cm beside it and 7 cm along the closing axis (7.3 cm tall) the palm sits on
//! the can and the fingers stop 3 cm above the box. The long side of the box leaves room: the
//! grasp moves along it, away from the neighbour.

/// One horizontal slab of the palm: from `bottom` above the site upwards, `half_along` along
/// the closing axis and `half_across` across it (m).
#[derive(Debug, Clone, Copy)]
struct Slab {
    bottom: f32,
    half_along: f32,
    half_across: f32,
}

const SLABS: [Slab; 2] = [
    Slab {
        bottom: 0.031,
        half_along: 0.1004,
        half_across: 0.022,
    },
    Slab {
        bottom: 0.077,
        half_along: 0.104,
        half_across: 0.032,
    },
];

/// Gap the palm keeps from a neighbour's bounding box before the grasp moves (m).
pub const PALM_MARGIN: f32 = 0.005;
/// How far the grasp stays inside the box's end (m): a finger pad's half width (1 cm) and 1.5
/// cm more, so that the squeezed box does not turn out of the pads (with 1.6 cm the flat
/// cream cheese on a table slipped out past the pads' edge, LIBERO-goal 6).
const PAD_INSET: f32 = 0.025;
/// Largest move of the grasp along the long side (m): a held object stays within the
/// expert's hold radius of the site once the offset is dropped (lifted clear).
const MAX_SHIFT: f32 = 0.025;

/// Smallest gap (m, negative = overlap) between the palm of a top-down grasp with the site at
/// `grasp`, closing along the unit horizontal `dir`, and the world bounds of `obstacles`
/// whose tops rise above the palm's slabs; `f32::INFINITY` when none does.
pub fn palm_gap(grasp: [f32; 3], dir: [f32; 2], obstacles: &[([f32; 3], [f32; 3])]) -> f32 {
    let perp = [-dir[1], dir[0]];
    let mut gap = f32::INFINITY;
    for (lo, hi) in obstacles {
        // The box's corners in the palm's frame (along, across), relative to the site.
        let corners = [
            [lo[0], lo[1]],
            [lo[0], hi[1]],
            [hi[0], lo[1]],
            [hi[0], hi[1]],
        ];
        let (mut a0, mut a1, mut c0, mut c1) = (
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        );
        for p in corners {
            let d = [p[0] - grasp[0], p[1] - grasp[1]];
            let a = d[0] * dir[0] + d[1] * dir[1];
            let c = d[0] * perp[0] + d[1] * perp[1];
            (a0, a1, c0, c1) = (a0.min(a), a1.max(a), c0.min(c), c1.max(c));
        }
        for s in SLABS.iter().filter(|s| hi[2] > grasp[2] + s.bottom) {
            let g = (a0 - s.half_along)
                .max(-s.half_along - a1)
                .max(c0 - s.half_across)
                .max(-s.half_across - c1);
            gap = gap.min(g);
        }
    }
    gap
}

/// How far to move a box's grasp point along its long side (m, along `[-dir[1], dir[0]]`) so
/// that the palm clears the neighbours: 0 when it clears them where it is (by
/// [`PALM_MARGIN`]) or the box is too short; else the smallest of the candidate moves (a
/// quarter, half, three quarters or all of the room the box's length leaves, either way)
/// that clears them by the margin, or, if none does, the one with the largest gap (the
/// smaller move when two are within 2 mm). `half_long` is half the box's extent along its
/// long side. A function of the poses at this step; the candidates are fixed, so the choice
/// does not drift while the hand moves.
pub fn long_side_shift(
    grasp: [f32; 3],
    dir: [f32; 2],
    half_long: f32,
    obstacles: &[([f32; 3], [f32; 3])],
) -> f32 {
    let room = (half_long - PAD_INSET).min(MAX_SHIFT);
    let perp = [-dir[1], dir[0]];
    let at = |t: f32| {
        palm_gap(
            [grasp[0] + t * perp[0], grasp[1] + t * perp[1], grasp[2]],
            dir,
            obstacles,
        )
    };
    let g0 = at(0.0);
    if g0 >= PALM_MARGIN || room < 0.005 {
        return 0.0;
    }
    let mut best = (0.0, g0);
    for k in 1..=4 {
        for sign in [1.0, -1.0] {
            let t = sign * room * k as f32 / 4.0;
            let g = at(t);
            if g >= PALM_MARGIN {
                return t;
            }
            if g > best.1 + 0.002 {
                best = (t, g);
            }
        }
    }
    best.0
}

/// Gap the palm keeps above a fixture (a drawer's walls) under a rim grasp before the grasp
/// rises (m).
pub const PALM_FIXTURE_MARGIN: f32 = 0.005;
/// Step and largest rise of a rim grasp whose palm would sit on a fixture (m): the pads (from
/// 11.6 mm behind the site to 4.4 mm past it) still hold the top 1.2 cm of the wall.
const RISE_STEP: f32 = 0.002;
const MAX_RISE: f32 = 0.014;

/// Points of the bottom face of the palm's lower slab for a top-down grasp with the site at
/// `grasp` closing along the unit horizontal `dir`: 21 along by 5 across, 1 cm apart, so that
/// a wall 5 mm thick under the palm lies at most 3 mm beside one of them.
pub fn palm_bottom(grasp: [f32; 3], dir: [f32; 2]) -> impl Iterator<Item = [f32; 3]> {
    let s = SLABS[0];
    let perp = [-dir[1], dir[0]];
    (0..21).flat_map(move |i| {
        let a = s.half_along * (i as f32 / 10.0 - 1.0);
        [-1.0f32, -0.5, 0.0, 0.5, 1.0].into_iter().map(move |k| {
            let c = k * s.half_across;
            [
                grasp[0] + a * dir[0] + c * perp[0],
                grasp[1] + a * dir[1] + c * perp[1],
                grasp[2] + s.bottom,
            ]
        })
    })
}

/// How far a rim grasp at `grasp` closing along `dir` rises so that the bottom of the palm
/// clears the fixtures below it by [`PALM_FIXTURE_MARGIN`] (`fixture_free`: the distance from
/// a point to the nearest fixture collider): a bowl in an open drawer, whose 20 cm palm lies on
/// the drawer's walls 1 cm above the bowl's rim. 0 when it clears them, or when no rise up to
/// `max_rise` (at most 1.4 cm) does (a fixture beside the palm, not below it). A function of
/// the poses at this step.
pub fn fixture_rise(
    grasp: [f32; 3],
    dir: [f32; 2],
    max_rise: f32,
    fixture_free: &dyn Fn([f32; 3]) -> f32,
) -> f32 {
    let gap = |dz: f32| {
        palm_bottom([grasp[0], grasp[1], grasp[2] + dz], dir)
            .map(fixture_free)
            .fold(f32::INFINITY, f32::min)
    };
    if gap(0.0) >= PALM_FIXTURE_MARGIN {
        return 0.0;
    }
    let max_rise = max_rise.min(MAX_RISE);
    (1..)
        .map(|k| k as f32 * RISE_STEP)
        .take_while(|dz| *dz <= max_rise + 1e-6)
        .find(|dz| gap(*dz) >= PALM_FIXTURE_MARGIN)
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tomato-sauce can lying beside the cream cheese in LIBERO-Object 1, state 1
    /// (bounds relative to the box's centre): 1.5 cm off along the box's long side (x), 7 to
    /// 13 cm along the closing axis (y), 7.3 cm tall.
    fn can() -> ([f32; 3], [f32; 3]) {
        ([0.0145, -0.131, 0.0], [0.0765, -0.069, 0.073])
    }

    #[test]
    fn the_palm_over_a_flat_box_meets_a_tall_neighbour_along_its_length() {
        let grasp = [0.0, 0.0, 0.011];
        let g = palm_gap(grasp, [0.0, 1.0], &[can()]);
        assert!(g < 0.0, "{g}");
        // A low neighbour (under the palm's bottom) never meets it.
        let low = ([0.07, -0.135, 0.0], [0.13, -0.065, 0.03]);
        assert_eq!(palm_gap(grasp, [0.0, 1.0], &[low]), f32::INFINITY);
        // Turned 90 degrees (closing along x) the palm, 4.4 cm deep down there, passes beside it.
        assert!(palm_gap(grasp, [1.0, 0.0], &[can()]) > 0.04);
    }

    #[test]
    fn the_grasp_moves_along_the_long_side_away_from_the_neighbour() {
        // The cream cheese: 8.1 cm long along x, closing across y.
        let grasp = [0.0, 0.0, 0.011];
        let t = long_side_shift(grasp, [0.0, 1.0], 0.0406, &[can()]);
        // perp of (0, 1) is (-1, 0): a positive shift moves towards -x, away from the can.
        assert!(t > 0.015 && t <= 0.025, "{t}");
        let moved = [grasp[0] - t, grasp[1], grasp[2]];
        assert!(palm_gap(moved, [0.0, 1.0], &[can()]) >= PALM_MARGIN);
        // The can on the other side: the other way.
        let other = ([-0.0765, -0.131, 0.0], [-0.0145, -0.069, 0.073]);
        let t = long_side_shift(grasp, [0.0, 1.0], 0.0406, &[other]);
        assert!(t < -0.015, "{t}");
        // Nothing near, or a box too short to move along: no move.
        assert_eq!(long_side_shift(grasp, [0.0, 1.0], 0.0406, &[]), 0.0);
        assert_eq!(long_side_shift(grasp, [0.0, 1.0], 0.018, &[can()]), 0.0);
    }

    #[test]
    fn a_rim_grasp_rises_until_the_palm_clears_the_walls_below_it() {
        // A drawer wall 6 mm thick at x = 0.09, top at 0.035: the palm (bottom 3.1 cm above
        // the site, 10 cm along x) sits 4 mm lower than the wall's top.
        let wall = |p: [f32; 3]| {
            let dx = (p[0] - 0.093).max(0.087 - p[0]).max(0.0);
            let dz = (p[2] - 0.035).max(0.0);
            dx.hypot(dz)
        };
        let dz = fixture_rise([0.0, 0.0, 0.0], [1.0, 0.0], 0.014, &wall);
        assert!((dz - 0.01).abs() < 1e-4, "{dz}");
        // Closing across it (the palm 2.2 cm deep along x): nothing below, no rise.
        assert_eq!(fixture_rise([0.0, 0.0, 0.0], [0.0, 1.0], 0.014, &wall), 0.0);
        // A wall too high to clear within the allowed rise: no rise.
        let tall = |p: [f32; 3]| wall([p[0], p[1], p[2] - 0.05]);
        assert_eq!(fixture_rise([0.0, 0.0, 0.0], [1.0, 0.0], 0.014, &tall), 0.0);
    }
}
