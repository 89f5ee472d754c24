//! Tests of the expert's object geometry (rim points, bounds, grasp spans).

use super::*;

#[test]
fn a_tilted_bowls_rim_point_lies_on_its_tilted_rim() {
    let g = ObjectGeometry {
        points: ring_points(0.05, 0.04),
        hollow: true,
        wall: 0.008,
        rim: [0.0, 0.0, 0.05],
        ball: false,
        boxy: false,
        core: Vec::new(),
    };
    let at = [0.1, 0.2, 1.0];
    // Level, yawed a quarter turn: the rim's centre above the origin, the point along
    // the direction (radius - inset) out at the top's height.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let p = g.rim_point(at, [0.0, 0.0, h, h], [0.0, 1.0], 0.008);
    assert!(
        (p[0] - 0.1).abs() < 1e-5 && (p[1] - 0.242).abs() < 1e-5,
        "{p:?}"
    );
    assert!((p[2] - 1.04).abs() < 1e-5, "{p:?}");
    // Tilted 40 deg about x (its axis leans towards -y, its +y side up): the rim's centre
    // is 0.04 sin 40 to -y of the bottom's; the rim point along +y is higher than the one
    // along -y, not above the bounds' top, and nearer the centre horizontally (the tilted
    // circle seen from above).
    let (s, c) = (20f32.to_radians().sin(), 20f32.to_radians().cos());
    let q = [s, 0.0, 0.0, c];
    let rc = g.rim_centre(at, q);
    let lean = 0.04 * 40f32.to_radians().sin();
    assert!((rc[1] - (0.2 - lean)).abs() < 1e-5, "{rc:?}");
    let up = g.rim_point(at, q, [0.0, 1.0], 0.008);
    let down = g.rim_point(at, q, [0.0, -1.0], 0.008);
    let (_, hi) = g.world_bounds(at, q);
    assert!(
        up[2] > down[2] + 0.05 && up[2] <= hi[2] + 1e-5,
        "{up:?} {down:?} {hi:?}"
    );
    let r = 0.042 * 40f32.to_radians().cos();
    assert!((up[1] - rc[1] - r).abs() < 1e-4, "{up:?} {rc:?}");
    assert!((up[0] - 0.1).abs() < 1e-5, "{up:?}");
}

#[test]
fn rotate_quarter_turn_about_z() {
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let r = rotate([0.0, 0.0, h, h], [1.0, 0.0, 0.0]);
    assert!((r[0]).abs() < 1e-6 && (r[1] - 1.0).abs() < 1e-6, "{r:?}");
}

#[test]
fn boxes_have_a_narrow_side_and_are_solid() {
    let o: ObjectSpec = toml::from_str(
        "name = \"b\"\nshape = { type = \"box\", size = [0.04, 0.10, 0.05] }\nmass = 0.1\ncolor = [0.5, 0.5, 0.5]",
    )
    .expect("object");
    let g = ObjectGeometry::of(&o);
    assert!(!g.hollow);
    let Across { dir, width: w, .. } = g.closing_across([0.0, 0.0, 0.0, 1.0]).expect("narrow");
    assert!(
        (w - 0.04).abs() < 1e-6 && dir[0].abs() > 0.99,
        "{dir:?} {w}"
    );
    let (lo, hi) = g.world_bounds([1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
    assert!((lo[0] - 0.98).abs() < 1e-6 && (hi[2] - 0.05).abs() < 1e-6);
}

#[test]
fn square_boxes_have_side_faces_round_objects_none() {
    let spec = |shape: &str| -> ObjectSpec {
        toml::from_str(&format!(
            "name = \"o\"\nshape = {shape}\nmass = 0.05\ncolor = [0.5, 0.5, 0.5]"
        ))
        .expect("object")
    };
    let cube = ObjectGeometry::of(&spec("{ type = \"box\", size = [0.04, 0.04, 0.04] }"));
    // Yawed by 30 deg about z: no narrow side (square), but a side face at 30 or 120 deg.
    let (s, c) = (15f32.to_radians().sin(), 15f32.to_radians().cos());
    let q = [0.0, 0.0, s, c];
    let Across {
        dir: d,
        width: w,
        period,
    } = cube.closing_across(q).expect("a box has side faces");
    assert_eq!(
        period,
        std::f32::consts::FRAC_PI_2,
        "square: no narrow side"
    );
    let yaw = d[1].atan2(d[0]).to_degrees();
    let off = crate::scripted::wrap(yaw - 30.0, 90.0);
    assert!(off.abs() < 1e-3 && (w - 0.04).abs() < 1e-6, "{yaw} {w}");
    let can = ObjectGeometry::of(&spec(
        "{ type = \"cylinder\", radius = 0.03, height = 0.1 }",
    ));
    assert!(can.closing_across(q).is_none());
}

#[test]
fn a_cartons_body_is_under_its_roof_a_box_or_a_bottle_has_none() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenes/libero/libero_object/07_pick_up_the_milk_and_place_it_in_the_basket.toml"
    );
    let scene = crate::scene::Scene::load(path).expect("scene");
    let milk = scene
        .spec
        .objects
        .iter()
        .find(|o| o.name == "milk_1")
        .expect("milk");
    let g = ObjectGeometry::of(milk);
    // Standing as spawned (its body's long axis is the object's y, turned up).
    let q = wxyz_to_xyzw(milk.spawn_quat.expect("spawn quat"));
    let top = g
        .roofed_top([0.0, 0.0, 0.0], q)
        .expect("the gable covers the body");
    let (_, hi) = g.world_bounds([0.0, 0.0, 0.0], q);
    // The body's top (0.0398 in the object frame) is 2.2 cm under the ridge (0.0619).
    assert!((top - 0.0398).abs() < 1e-3, "{top}");
    assert!(hi[2] - top > 0.02, "{} {top}", hi[2]);
    let spec: ObjectSpec = toml::from_str(
        "name = \"b\"\nshape = { type = \"box\", size = [0.04, 0.10, 0.05] }\nmass = 0.1\ncolor = [0.5, 0.5, 0.5]",
    )
    .expect("object");
    assert!(
        ObjectGeometry::of(&spec)
            .roofed_top([0.0; 3], [0.0, 0.0, 0.0, 1.0])
            .is_none()
    );
    // A bottle: its shoulders, neck and cap are no roof (grasped at the neck as before).
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenes/libero/libero_object/04_pick_up_the_ketchup_and_place_it_in_the_basket.toml"
    );
    let scene = crate::scene::Scene::load(path).expect("scene");
    let ketchup = scene
        .spec
        .objects
        .iter()
        .find(|o| o.name == "ketchup_1")
        .expect("ketchup");
    let q = wxyz_to_xyzw(ketchup.spawn_quat.expect("spawn quat"));
    assert!(
        ObjectGeometry::of(ketchup)
            .roofed_top([0.0; 3], q)
            .is_none()
    );
}

#[test]
fn a_mugs_rim_is_centred_on_the_cup_not_on_its_handle() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenes/libero/libero_10/04_LIVING_ROOM_SCENE5_put_the_white_mug_on_the_left_plate_and_put_the_yellow_and_white_mug_on_the_right_plate.toml"
    );
    let scene = crate::scene::Scene::load(path).expect("scene");
    let mug = scene
        .spec
        .objects
        .iter()
        .find(|o| o.name == "porcelain_mug_1")
        .expect("mug");
    let g = ObjectGeometry::of(mug);
    assert!(g.hollow, "a mug is open at the top");
    let (lo, hi) = bounds(g.points.iter().copied());
    // The handle (local -x) moves the footprint's centre ~2 cm off the cup's axis; the
    // rim's centre is the cup's (its walls at about 4 cm around local x = 1.7 cm).
    assert!(0.5 * (lo[0] + hi[0]) < 0.0, "{lo:?} {hi:?}");
    assert!(
        (g.rim[0] - 0.017).abs() < 0.006 && g.rim[1].abs() < 0.005,
        "{:?}",
        g.rim
    );
    assert!((g.rim[2] - 0.042).abs() < 0.006, "{:?}", g.rim);
    // Yawed a quarter turn, the rim's world centre turns with it.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let c = g.rim_centre([1.0, 0.0, 0.0], [0.0, 0.0, h, h]);
    assert!(
        (c[0] - 1.0).abs() < 0.005 && (c[1] - g.rim[0]).abs() < 1e-5,
        "{c:?}"
    );
}
