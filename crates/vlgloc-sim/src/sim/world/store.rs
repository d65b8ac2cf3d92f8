//! The convenience store, laid out once for
//! - the bundled demo store ([`crate::sim::demo_store`]): these walls and labeled
//!   rectangles as exact footprints, its own occupancy grid and hand-placed sample frames;
//! - the retail worlds of the evaluation (`retail`, `retail-subst`, `store`): the same
//!   store as a true world, gondolas as single objects of two labeled faces, plus unlabeled
//!   clutter (a bin, a basket stack, a cart).
//!
//! # Layout
//!
//! Map frame in metres, x to the east, y to the north. The interior is the rectangle
//! [0, 10] × [0, 7]; walls of thickness t surround it on the outside. The front (south)
//! wall has a 1.6 m opening at x ∈ [4.2, 5.8] holding the closed automatic door, which is
//! the `entrance`: it fills the door frame flush with the wall, so rays from inside hit it
//! and no hypothesis can stand in it, while the floor in front of it stays free.
//!
//! ```text
//!  y=7 ┌─[staff]───────[ rice ball case ]────────────────────┐
//!      │                                                     │
//!      │          [ bread       gondola 3         ]      ┌───┤
//!      │          [ snack                         ]      │   │
//!      │  ┌──┐                                           │ d │
//!      │  │mw│    [ cup noodle  gondola 2         ]      │ r │
//!      │  ├──┤    [ snack                         ]      │ i │
//!      │  │  │                                           │ n │
//!      │  │re│        [ chocolate gondola 1  ]           │ k │
//!      │  │g │        [ gum                  ]           │   │
//!      │  └──┘                                           └───┤
//!  y=0 └──────────────────────[entrance]─────────────────────┘
//!     x=0                                                  x=10
//! ```
//!
//! | id | label | rectangle (min corner – max corner) |
//! |----|-------|-------------------------|
//! | `gondola-1` south / north face | `gum` / `chocolate` | [3.2, 1.5] – [7.6, 2.3], split at y = 1.9 |
//! | `gondola-2` south / north face | `snack` / `cup noodle` | [2.6, 3.2] – [8.0, 4.0], split at y = 3.6 |
//! | `gondola-3` south / north face | `snack` / `bread` | [2.6, 4.9] – [8.0, 5.7], split at y = 5.3 |
//! | `rice-ball-case` | `rice ball` | [2.6, 6.5] – [7.0, 7.0] (open chilled case on the back wall) |
//! | `drink-fridge-1`, `-2` | `drink` | [9.3, 1.2] – [10.0, 3.9], [9.3, 3.9] – [10.0, 6.6] |
//! | `register` | `register` | [1.0, 0.8] – [1.6, 3.4] (staff space behind it, to the west) |
//! | `microwave-oven` | `microwave oven` | [1.0, 3.4] – [1.6, 3.9] (end of the register counter) |
//! | `staff-only-door` | `staff-only door` | [0.2, 6.9] – [1.1, 7.0] (on the back wall) |
//! | `entrance` | `entrance` | [4.2, −t] – [5.8, 0.0] (the door in the front wall) |
//!
//! Each gondola has two labeled faces, split along its long axis, so a camera in an aisle
//! sees the label of the face turned towards it. Aisles are 0.8–1.0 m wide.

use super::catalog::Env;
use super::model::{LidarProfile, Part, TrueWorld, WorldObject, labeled, object};
use super::shapes::{oriented_rect, rect, round};
use vlgloc_core::geometry::Aabb;

/// Interior width (east–west), metres.
pub const INTERIOR_WIDTH_M: f64 = 10.0;
/// Interior depth (south–north), metres.
pub const INTERIOR_DEPTH_M: f64 = 7.0;
/// The opening in the front (south) wall, x range in metres; the `entrance` fills it.
pub const ENTRANCE_X_M: [f64; 2] = [4.2, 5.8];
/// Thickness of the outer walls of the retail worlds (and the demo store's default).
pub const WALL_THICKNESS_M: f64 = 0.15;

/// A gondola shelf with two labeled faces: `south` on [`min`, (max x, `split_y`)], `north`
/// on [(min x, `split_y`), `max`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gondola {
    pub id: &'static str,
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub split_y: f64,
    pub south: &'static str,
    pub north: &'static str,
}

/// A labeled fixture that is one rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixture {
    pub id: &'static str,
    /// What it is in the retail worlds (`case`, `fridge`, …).
    pub kind: &'static str,
    pub label: &'static str,
    pub min: [f64; 2],
    pub max: [f64; 2],
}

pub const GONDOLAS: [Gondola; 3] = [
    Gondola {
        id: "gondola-1",
        min: [3.2, 1.5],
        max: [7.6, 2.3],
        split_y: 1.9,
        south: "gum",
        north: "chocolate",
    },
    Gondola {
        id: "gondola-2",
        min: [2.6, 3.2],
        max: [8.0, 4.0],
        split_y: 3.6,
        south: "snack",
        north: "cup noodle",
    },
    Gondola {
        id: "gondola-3",
        min: [2.6, 4.9],
        max: [8.0, 5.7],
        split_y: 5.3,
        south: "snack",
        north: "bread",
    },
];

const fn fixture(
    id: &'static str,
    kind: &'static str,
    label: &'static str,
    min: [f64; 2],
    max: [f64; 2],
) -> Fixture {
    Fixture {
        id,
        kind,
        label,
        min,
        max,
    }
}

/// The fixtures other than the gondolas and the entrance (whose rectangle depends on the
/// wall thickness, [`entrance`]).
pub const FIXTURES: [Fixture; 6] = [
    // Open chilled case for rice balls against the back wall.
    fixture(
        "rice-ball-case",
        "case",
        "rice ball",
        [2.6, 6.5],
        [7.0, 7.0],
    ),
    // Walk-in drink refrigerators against the east wall, two door banks.
    fixture("drink-fridge-1", "fridge", "drink", [9.3, 1.2], [10.0, 3.9]),
    fixture("drink-fridge-2", "fridge", "drink", [9.3, 3.9], [10.0, 6.6]),
    // Register counter with staff space behind it, the microwave oven on its north end.
    fixture("register", "counter", "register", [1.0, 0.8], [1.6, 3.4]),
    fixture(
        "microwave-oven",
        "appliance",
        "microwave oven",
        [1.0, 3.4],
        [1.6, 3.9],
    ),
    // Door in the back wall, flush with its inner face.
    fixture(
        "staff-only-door",
        "door",
        "staff-only door",
        [0.2, 6.9],
        [1.1, 7.0],
    ),
];

/// The closed door filling the opening of a front wall `wall_thickness_m` thick.
pub fn entrance(wall_thickness_m: f64) -> Fixture {
    fixture(
        "entrance",
        "door",
        "entrance",
        [ENTRANCE_X_M[0], -wall_thickness_m],
        [ENTRANCE_X_M[1], 0.0],
    )
}

/// The wall rectangles (min, max) outside the interior: back, west, east, and the front
/// wall on both sides of the entrance.
pub fn walls(wall_thickness_m: f64) -> [([f64; 2], [f64; 2]); 5] {
    let (w, x1, y1) = (wall_thickness_m, INTERIOR_WIDTH_M, INTERIOR_DEPTH_M);
    [
        ([-w, y1], [x1 + w, y1 + w]),
        ([-w, -w], [0.0, y1 + w]),
        ([x1, -w], [x1 + w, y1 + w]),
        ([-w, -w], [ENTRANCE_X_M[0], 0.0]),
        ([ENTRANCE_X_M[1], -w], [x1 + w, 0.0]),
    ]
}

/// The retail world: the store with walls [`WALL_THICKNESS_M`] thick and its clutter.
/// `subst` replaces every label by a distinct tile `A1`, `B2`, ….
pub(super) fn store(subst: bool) -> TrueWorld {
    let floor = Aabb {
        min: [0.0, 0.0],
        max: [INTERIOR_WIDTH_M, INTERIOR_DEPTH_M],
    };
    let t = WALL_THICKNESS_M;
    let walls = walls(t).iter().map(|(min, max)| rect(*min, *max)).collect();
    let gondolas = GONDOLAS.iter().map(|g| {
        // The true faces meet at the computed middle of the shelf. For gondola 3 that is
        // 5.300000000000001, one ulp above the demo store's `split_y`; the retail datasets
        // were generated with it, so it stays.
        let mid = 0.5 * (g.min[1] + g.max[1]);
        object(
            g.id.into(),
            "gondola",
            true,
            vec![
                labeled(g.south, rect(g.min, [g.max[0], mid])),
                labeled(g.north, rect([g.min[0], mid], g.max)),
            ],
        )
    });
    let fixtures = FIXTURES.iter().copied().chain([entrance(t)]).map(|f| {
        object(
            f.id.into(),
            f.kind,
            true,
            vec![labeled(f.label, rect(f.min, f.max))],
        )
    });
    let clutter = |id: &str, kind: &str, ring: Vec<[f64; 2]>, rectangular: bool| {
        object(
            id.into(),
            kind,
            rectangular,
            vec![Part {
                label: None,
                ring,
                lidar: LidarProfile::Solid,
            }],
        )
    };
    let mut objects: Vec<WorldObject> = gondolas.chain(fixtures).collect();
    objects.extend([
        clutter("bin", "bin", round([3.4, 0.45], 0.2, 10), false),
        clutter(
            "baskets",
            "basket stack",
            rect([6.3, 0.15], [6.75, 0.55]),
            true,
        ),
        clutter(
            "cart",
            "cart",
            oriented_rect([8.7, 6.55], 0.8, 0.45, 0.2),
            true,
        ),
    ]);
    if subst {
        let mut k = 0;
        for o in &mut objects {
            for p in &mut o.parts {
                if p.label.is_some() {
                    p.label = Some(tile(k));
                    k += 1;
                }
            }
        }
    }
    TrueWorld {
        env: if subst { Env::RetailSubst } else { Env::Retail },
        layout_seed: 0,
        floor,
        walls,
        objects,
    }
}

/// The k-th alphanumeric tile: `A1`, `B2`, …, `Z8`, `A9`, … (letter and digit both advance,
/// so no two tiles share both).
pub fn tile(k: usize) -> String {
    let letter = (b'A' + (k % 26) as u8) as char;
    let digit = 1 + (k % 9);
    format!("{letter}{digit}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_are_distinct() {
        let t: Vec<String> = (0..30).map(tile).collect();
        let mut u = t.clone();
        u.sort();
        u.dedup();
        assert_eq!(u.len(), t.len());
    }

    #[test]
    fn the_faces_split_each_gondola_in_the_middle() {
        for g in GONDOLAS {
            let mid = 0.5 * (g.min[1] + g.max[1]);
            assert!((g.split_y - mid).abs() < 1e-12, "{}", g.id);
        }
    }
}
