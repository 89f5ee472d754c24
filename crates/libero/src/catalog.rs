//! LIBERO's object kinds as data: where each class's asset lives, the articulation thresholds
//! of its fixture class (`envs/objects/articulated_objects.py`), and the colour our cameras
//! give it. LIBERO's visual meshes and textures are not imported, so colours come from this
//! table (chosen to match the textures' dominant colour), falling back to the MJCF material.

use std::path::{Path, PathBuf};

/// Asset folders searched for `<class>/<class>.xml`, in LIBERO's order of object families.
const FAMILIES: [&str; 3] = [
    "stable_hope_objects",
    "stable_scanned_objects",
    "turbosquid_objects",
];

/// The asset file of an object or fixture class under `assets` (LIBERO's `assets/`), if any.
pub fn asset_path(assets: &Path, class: &str) -> Option<PathBuf> {
    let articulated = assets
        .join("articulated_objects")
        .join(format!("{class}.xml"));
    if articulated.is_file() {
        return Some(articulated);
    }
    FAMILIES
        .iter()
        .map(|f| assets.join(f).join(class).join(format!("{class}.xml")))
        .find(|p| p.is_file())
}

/// One threshold test on a joint position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Test {
    /// `q < value`.
    Below(f64),
    /// `q > value`.
    Above(f64),
    /// `q >= value`.
    AtLeast(f64),
}

/// LIBERO's articulation predicates of a fixture class: (open, close, turn_on, turn_off).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Thresholds {
    /// `Open` holds for a joint when this holds (any joint of the site).
    pub open: Option<Test>,
    /// `Close` holds when this holds for every joint.
    pub close: Option<Test>,
    /// `TurnOn` (any joint).
    pub turn_on: Option<Test>,
    /// `TurnOff` (every joint).
    pub turn_off: Option<Test>,
}

/// Thresholds per class, from `articulated_objects.py` (`is_open`: `q < max(open_ranges)` or
/// `q > min(open_ranges)` depending on the class, etc.).
pub fn thresholds(class: &str) -> Thresholds {
    use Test::*;
    match class {
        "wooden_cabinet" | "white_cabinet" => Thresholds {
            open: Some(Below(-0.14)),
            close: Some(Above(0.0)),
            ..Default::default()
        },
        "microwave" => Thresholds {
            open: Some(Below(-1.3)),
            close: Some(Above(-0.005)),
            ..Default::default()
        },
        "short_cabinet" => Thresholds {
            open: Some(Above(0.10)),
            close: Some(Below(0.0)),
            ..Default::default()
        },
        "short_fridge" => Thresholds {
            open: Some(Above(2.0)),
            close: Some(Below(0.0)),
            ..Default::default()
        },
        "flat_stove" => Thresholds {
            turn_on: Some(AtLeast(0.5)),
            turn_off: Some(Below(0.0)),
            ..Default::default()
        },
        _ => Thresholds::default(),
    }
}

/// Linear RGB colour of a class (documented table; `None` = use the MJCF material).
pub fn color(class: &str) -> Option<[f64; 3]> {
    Some(match class {
        "akita_black_bowl" => [0.05, 0.05, 0.05],
        "plate" => [0.93, 0.93, 0.90],
        "glazed_rim_porcelain_ramekin" => [0.90, 0.86, 0.78],
        "cookies" => [0.80, 0.22, 0.15],
        "white_bowl" => [0.95, 0.95, 0.95],
        "red_bowl" => [0.75, 0.10, 0.10],
        "basket" => [0.55, 0.40, 0.22],
        "alphabet_soup" => [0.85, 0.15, 0.10],
        "tomato_sauce" => [0.70, 0.10, 0.08],
        "cream_cheese" => [0.85, 0.88, 0.95],
        "butter" => [0.95, 0.85, 0.30],
        "chocolate_pudding" => [0.40, 0.22, 0.10],
        "ketchup" => [0.80, 0.05, 0.05],
        "milk" => [0.95, 0.95, 0.98],
        "orange_juice" => [0.98, 0.60, 0.10],
        "bbq_sauce" => [0.35, 0.15, 0.08],
        "salad_dressing" | "new_salad_dressing" => [0.85, 0.80, 0.50],
        "macaroni_and_cheese" => [0.20, 0.40, 0.85],
        "popcorn" => [0.95, 0.90, 0.60],
        "wine_bottle" => [0.10, 0.25, 0.12],
        "moka_pot" => [0.70, 0.70, 0.72],
        "porcelain_mug" => [0.96, 0.96, 0.96],
        "red_coffee_mug" => [0.80, 0.10, 0.10],
        "white_yellow_mug" => [0.98, 0.90, 0.40],
        "chefmate_8_frypan" => [0.15, 0.15, 0.15],
        "black_book" => [0.08, 0.08, 0.10],
        "yellow_book" => [0.95, 0.80, 0.20],
        "wooden_cabinet" | "wooden_shelf" | "wooden_two_layer_shelf" | "wooden_tray" => {
            [0.45, 0.27, 0.14]
        }
        "white_cabinet" | "white_storage_box" => [0.90, 0.90, 0.88],
        "flat_stove" => [0.25, 0.25, 0.27],
        "microwave" => [0.30, 0.30, 0.32],
        "wine_rack" => [0.50, 0.32, 0.18],
        "desk_caddy" => [0.60, 0.45, 0.30],
        "dining_set_group" | "bowl_drainer" | "simple_rack" => [0.75, 0.75, 0.78],
        _ => return None,
    })
}

/// Workspace (table) classes: the arena, not an asset.
pub fn is_workspace(class: &str) -> bool {
    matches!(
        class,
        "table" | "kitchen_table" | "living_room_table" | "study_table" | "floor"
    )
}

/// Object masses (kg) as LIBERO's MuJoCo model has them (the sum of the object's body masses
/// measured in the running LIBERO env, `shared/reference/libero.md` section 2). MuJoCo's
/// default `inertiagrouprange` counts the visual mesh geoms too (density 100 x mesh volume),
/// and those meshes are not vendored, so the collision geoms alone under-count (the bowl:
/// 0.0056 kg against 0.015); this table takes precedence, the collision-geom derivation is
/// the fallback for classes not measured.
pub fn measured_mass(class: &str) -> Option<f64> {
    Some(match class {
        "akita_black_bowl" => 0.015,
        "plate" => 0.030,
        "glazed_rim_porcelain_ramekin" => 0.038,
        "cookies" => 0.019,
        "basket" => 0.163,
        "alphabet_soup" | "tomato_sauce" => 0.054,
        "cream_cheese" => 0.012,
        "butter" => 0.010,
        "chocolate_pudding" => 0.022,
        "ketchup" => 0.049,
        "milk" => 0.069,
        "orange_juice" => 0.068,
        "bbq_sauce" => 0.024,
        "salad_dressing" => 0.045,
        "wine_bottle" => 0.051,
        "moka_pot" => 0.131,
        "porcelain_mug" | "red_coffee_mug" | "white_yellow_mug" => 0.12,
        "chefmate_8_frypan" => 0.203,
        "black_book" => 0.156,
        _ => return None,
    })
}
