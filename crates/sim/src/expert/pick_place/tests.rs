//! `decide` at the edge of the workspace, with a bowl held by its thin rim.

use super::*;

const BASE: [f32; 2] = [-0.66, 0.0];
const FAR_REACH: f32 = 0.62;

/// An observation of the hand at `site`, fingers at `opening`, gripper command `command`,
/// arm joints moving at `speed` rad/s.
fn obs(site: [f32; 3], opening: f32, command: f32, speed: f32) -> Observation {
    Observation {
        joint_positions: vec![0.0; 7],
        joint_velocities: vec![speed; 7],
        grasp_site_position: site,
        grasp_site_quaternion: [1.0, 0.0, 0.0, 0.0],
        grasp_site_axis_angle: [0.0; 3],
        finger_positions: vec![opening, -opening],
        gripper_command: command,
        objects: Vec::new(),
        images: Vec::new(),
    }
}

/// A bowl 12 cm across and 5.5 cm tall standing at `centre` (x, y) on a table at 0.90, its
/// rim grasp 5 cm along +y from the centre.
fn bowl(centre: [f32; 2], bottom: f32) -> ObjectView {
    ObjectView {
        lo: [centre[0] - 0.06, centre[1] - 0.06, bottom],
        hi: [centre[0] + 0.06, centre[1] + 0.06, bottom + 0.055],
        grasp: [centre[0], centre[1] + 0.05, bottom + 0.033],
        yaw_error: 0.0,
        clearance: 0.028,
        ball: false,
        rim: true,
        base: [centre[0], centre[1], bottom],
        pass_z: f32::NEG_INFINITY,
    }
}

/// A plate at `xy` on the table (set down onto it).
fn plate(xy: [f32; 2], stretched: bool) -> PlaceTarget {
    PlaceTarget {
        xy,
        release_bottom: 0.915,
        carry_bottom: 0.97,
        tolerance: 0.012,
        set_down: true,
        surface: 0.92,
        stretched,
        base: BASE,
        far_reach: FAR_REACH,
    }
}

#[test]
fn a_rim_grasp_stalled_short_at_the_reach_edge_closes() {
    // The bowl 0.80 m out (LIBERO-Spatial 6): the site stopped 1.2 cm short of the rim grasp
    // along x, at its height, arm at rest.
    let o = bowl([0.14, -0.08], 0.90);
    let site = [o.grasp[0] - 0.012, o.grasp[1], o.grasp[2]];
    let (phase, _, gripper) = decide(
        &obs(site, 0.039, -1.0, 0.0),
        0.0,
        &o,
        &plate([0.05, 0.2], true),
    );
    assert_eq!((phase, gripper), (Phase::Close, 1.0));
    // The same miss 0.45 m from the base, where the arm still moves: it descends, closing
    // only within 8 mm.
    let o = bowl([-0.21, -0.08], 0.90);
    let site = [o.grasp[0] - 0.012, o.grasp[1], o.grasp[2]];
    let (phase, _, gripper) = decide(
        &obs(site, 0.039, -1.0, 0.0),
        0.0,
        &o,
        &plate([0.05, 0.2], false),
    );
    assert_eq!((phase, gripper), (Phase::Descend, -1.0));
}

#[test]
fn a_held_bowl_near_its_place_at_the_reach_edge_is_lowered_while_the_arm_rocks() {
    // Held (fingers 1.7 mm apart on the thin rim), 1.5 cm off the plate, at the carry height,
    // the arm rocking (not settled).
    let held = |centre: [f32; 2], plate_xy: [f32; 2]| {
        let o = bowl(centre, 0.97);
        let site = o.grasp;
        decide(
            &obs(site, 0.0017, 1.0, 0.2),
            0.0,
            &o,
            &plate(plate_xy, true),
        )
        .0
    };
    // 0.77 m out (Spatial 6 state 25): set down.
    assert_eq!(held([0.06, 0.22], [0.055, 0.206]), Phase::Lower);
    // 0.45 m out: carried on until within 1 cm.
    assert_eq!(held([-0.21, 0.0], [-0.205, -0.014]), Phase::Carry);
}

#[test]
fn a_thin_rim_squeezed_to_one_and_a_half_millimetres_is_still_held() {
    // A tilting bowl's rim slides to its thin edge while lifted (Spatial 4 state 32): the
    // fingers 1.4 mm apart still hold it, 0.5 mm is an empty close.
    let o = bowl([-0.21, 0.0], 0.92);
    let lift = |opening: f32| {
        decide(
            &obs(o.grasp, opening, 1.0, 0.2),
            0.0,
            &o,
            &plate([-0.1, 0.2], false),
        )
        .0
    };
    assert_eq!(lift(0.0014), Phase::Lift);
    assert_eq!(lift(0.0005), Phase::Release);
}
