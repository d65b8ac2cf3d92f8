//! The evaluation worlds of the paper, rebuilt: four simulated environments and the retail
//! store with its substituted-appearance variant.
//!
//! | env | geometry | appearance |
//! |---|---|---|
//! | `ug-ua` | 28 m × 28 m hall, 7 × 7 identical columns on a 4 m grid | every column is `column` |
//! | `ug-da` | the same hall, 5 × 5 identical bookshelves on a 5.25 m grid | each shelf has its own letter `A` … `Y` |
//! | `dg-ua` | 18 m × 12 m open-plan office, two short partitions, furniture placed irregularly | repeated items (`chair`, `desk`, `table`, `shelf`, …) |
//! | `dg-da` | 18 m × 12 m open-plan loft, two short partitions, furniture placed irregularly | mostly distinct items (`piano`, `fridge`, `bed`, …) |
//! | `retail` | 10 m × 7 m convenience store (the demo store's layout) plus unlabeled clutter | shelf faces `snack`, `gum`, `drink`, …, `microwave oven`, `staff-only door` |
//! | `retail-subst` | the same store | every labeled face a distinct alphanumeric tile (`A1`, `B2`, …) |
//! | `tiny` | 6 m × 4 m room with four boxes (for tests) | `a` … `d` |
//!
//! A [`TrueWorld`] is the ground truth: walls and objects, each object a set of solid parts,
//! some labeled. The localizer never sees it; it gets
//! - the occupancy grid [`rasterize`]d from the true geometry, as a SLAM map would be, and
//! - footprint annotations made by [`annotate`], deliberately imprecise: every object is
//!   offset, rotated and inflated a little, non-rectangular shapes are often simplified to
//!   their bounding box, and an object is occasionally not annotated at all.
//!
//! The irregular layouts (`dg-*`) are drawn from a layout seed fixed per environment, so
//! `--seed` varies the annotation noise, the trajectory and the sensors but not the world.
//!
//! Tables, chairs and desks stand on legs: cameras see them whole, but the low 2-D LiDAR —
//! and so the occupancy grid, which is what a SLAM map made with it would hold — sees only
//! their legs ([`LidarProfile::Legs`]). The robot's paths avoid their whole outline.

use crate::geometry::{Aabb, Pose2};
use crate::map::occupancy::UNKNOWN;
use crate::map::raster::{self, Coverage, GridCover, mark_free};
use crate::map::{Footprint, FootprintMap, OccupancyGrid, Polygon};
use crate::sim::sensors::standard_normal;
use crate::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The evaluation environments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "kebab-case")]
pub enum Env {
    /// Uniform geometry, uniform appearance: identical columns in a regular pattern.
    UgUa,
    /// Uniform geometry, distinct appearance: regular bookshelves, each with its own letter.
    UgDa,
    /// Distinct geometry, uniform appearance: irregular furniture, repeated items.
    DgUa,
    /// Distinct geometry, distinct appearance: many varied objects.
    DgDa,
    /// The convenience store.
    Retail,
    /// The store with every label replaced by a distinct alphanumeric tile.
    RetailSubst,
    /// A small room for tests.
    Tiny,
}

impl Env {
    pub const PAPER: [Env; 6] = [
        Env::UgUa,
        Env::UgDa,
        Env::DgUa,
        Env::DgDa,
        Env::Retail,
        Env::RetailSubst,
    ];

    /// The command-line name (`ug-ua`, …).
    pub fn name(self) -> &'static str {
        match self {
            Env::UgUa => "ug-ua",
            Env::UgDa => "ug-da",
            Env::DgUa => "dg-ua",
            Env::DgDa => "dg-da",
            Env::Retail => "retail",
            Env::RetailSubst => "retail-subst",
            Env::Tiny => "tiny",
        }
    }

    /// The paper's column heading.
    pub fn title(self) -> &'static str {
        match self {
            Env::UgUa => "UG/UA",
            Env::UgDa => "UG/DA",
            Env::DgUa => "DG/UA",
            Env::DgDa => "DG/DA",
            Env::Retail => "Retail",
            Env::RetailSubst => "Retail (subst.)",
            Env::Tiny => "Tiny",
        }
    }

    pub fn from_name(name: &str) -> Option<Env> {
        [Env::Tiny]
            .into_iter()
            .chain(Env::PAPER)
            .find(|e| e.name() == name)
    }

    /// The seed of the irregular layouts.
    pub fn default_layout_seed(self) -> u64 {
        match self {
            Env::DgUa => 11,
            Env::DgDa => 23,
            _ => 0,
        }
    }
}

impl std::fmt::Display for Env {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A solid convex or simple polygon (counter-clockwise ring, not closed), optionally labeled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// `None` for unlabeled clutter: it occludes and is in the occupancy grid, but is never
    /// annotated or recognized.
    pub label: Option<String>,
    pub ring: Vec<[f64; 2]>,
    /// What a 2-D LiDAR mounted low sees of it: the whole outline, or only its legs (tables,
    /// chairs, desks: a leg at each corner, a pedestal for round tops).
    #[serde(default, skip_serializing_if = "is_solid")]
    pub lidar: LidarProfile,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LidarProfile {
    #[default]
    Solid,
    Legs,
}

fn is_solid(p: &LidarProfile) -> bool {
    *p == LidarProfile::Solid
}

/// Edge of a square leg, metres.
pub const LEG_M: f64 = 0.05;

/// The legs of a part: a square leg inset at each corner of a 4-vertex outline, else a
/// pedestal at the centroid.
pub fn legs(ring: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
    let n = ring.len() as f64;
    let c = [
        ring.iter().map(|p| p[0]).sum::<f64>() / n,
        ring.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    if ring.len() != 4 {
        return vec![round(c, 0.1, 8)];
    }
    ring.iter()
        .map(|p| {
            let (dx, dy) = (c[0] - p[0], c[1] - p[1]);
            let d = dx.hypot(dy).max(1e-9);
            let inset = (0.06 / d).min(0.4);
            let q = [p[0] + dx * inset, p[1] + dy * inset];
            rect(
                [q[0] - LEG_M / 2.0, q[1] - LEG_M / 2.0],
                [q[0] + LEG_M / 2.0, q[1] + LEG_M / 2.0],
            )
        })
        .collect()
}

/// One physical object: its parts share one annotation error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldObject {
    pub id: String,
    /// What it is (`column`, `gondola`, `chair`, …).
    pub kind: String,
    /// Whether its true outline is a rectangle (annotators reproduce those well).
    pub rectangular: bool,
    pub parts: Vec<Part>,
}

/// The ground truth of a simulated world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueWorld {
    pub env: Env,
    pub layout_seed: u64,
    /// The floor: free space is the floor minus every solid.
    pub floor: Aabb,
    /// Wall rectangles (outer walls lie outside the floor, interior walls on it).
    pub walls: Vec<Vec<[f64; 2]>>,
    pub objects: Vec<WorldObject>,
}

impl TrueWorld {
    /// Every solid as a footprint (walls labeled `wall`, clutter `clutter:<kind>`), for ray
    /// casting against the true geometry. Part `k` of the result is [`TrueWorld::solids`]`[k]`.
    pub fn solid_footprints(&self) -> FootprintMap {
        FootprintMap::new(
            self.solids()
                .into_iter()
                .enumerate()
                .map(|(i, s)| Footprint::new(format!("solid-{i}"), s.label, ring_polygon(s.ring)))
                .collect(),
        )
    }

    /// What the LiDAR sees: walls, solid parts, and the legs of legged parts.
    pub fn lidar_solids(&self) -> Vec<Vec<[f64; 2]>> {
        let mut out = self.walls.clone();
        for o in &self.objects {
            for p in &o.parts {
                match p.lidar {
                    LidarProfile::Solid => out.push(p.ring.clone()),
                    LidarProfile::Legs => out.extend(legs(&p.ring)),
                }
            }
        }
        out
    }

    /// Walls then object parts, with the label a recognizer could report (`None` for walls
    /// and clutter). Cameras see every part whole.
    pub fn solids(&self) -> Vec<Solid> {
        let mut out: Vec<Solid> = self
            .walls
            .iter()
            .map(|w| Solid {
                label: "wall".into(),
                recognizable: None,
                ring: w.clone(),
            })
            .collect();
        for o in &self.objects {
            for p in &o.parts {
                out.push(Solid {
                    label: p
                        .label
                        .clone()
                        .unwrap_or_else(|| format!("clutter:{}", o.kind)),
                    recognizable: p.label.clone(),
                    ring: p.ring.clone(),
                });
            }
        }
        out
    }

    /// The true labeled regions as a footprint map (for inspection; never given to the
    /// localizer).
    pub fn true_footprints(&self) -> FootprintMap {
        let mut fps = vec![];
        for o in &self.objects {
            for (k, p) in o.parts.iter().enumerate() {
                if let Some(l) = &p.label {
                    fps.push(Footprint::new(
                        part_id(o, k),
                        l.clone(),
                        ring_polygon(p.ring.clone()),
                    ));
                }
            }
        }
        FootprintMap::new(fps)
    }

    /// Distinct true labels, sorted.
    pub fn labels(&self) -> Vec<String> {
        let mut l: Vec<String> = self
            .objects
            .iter()
            .flat_map(|o| o.parts.iter().filter_map(|p| p.label.clone()))
            .collect();
        l.sort();
        l.dedup();
        l
    }

    /// Floor area minus solids, approximately (by the 5 cm raster).
    pub fn free_area_m2(&self) -> f64 {
        let g = rasterize(self, 0.05);
        g.count(OccupancyGrid::is_free_value) as f64 * 0.0025
    }
}

/// A solid of the true world.
#[derive(Clone, Debug, PartialEq)]
pub struct Solid {
    /// A name for the footprint built from it.
    pub label: String,
    /// The label a recognizer reports when it sees it (`None`: walls, clutter).
    pub recognizable: Option<String>,
    pub ring: Vec<[f64; 2]>,
}

fn part_id(o: &WorldObject, k: usize) -> String {
    if o.parts.len() == 1 {
        o.id.clone()
    } else {
        format!("{}-{k}", o.id)
    }
}

fn ring_polygon(ring: Vec<[f64; 2]>) -> Polygon {
    Polygon {
        exterior: ring,
        holes: vec![],
    }
}

/// Counter-clockwise rectangle ring.
pub fn rect(min: [f64; 2], max: [f64; 2]) -> Vec<[f64; 2]> {
    vec![min, [max[0], min[1]], max, [min[0], max[1]]]
}

/// A rectangle of size `w × d` centred at `c`, rotated by `yaw`.
pub fn oriented_rect(c: [f64; 2], w: f64, d: f64, yaw: f64) -> Vec<[f64; 2]> {
    let (s, co) = yaw.sin_cos();
    [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]
        .iter()
        .map(|u| {
            let (x, y) = (u[0] * w, u[1] * d);
            [c[0] + co * x - s * y, c[1] + s * x + co * y]
        })
        .collect()
}

/// A regular n-gon approximating a circle of radius `r`.
pub fn round(c: [f64; 2], r: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let a = TAU * k as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}

/// An L-shaped ring (a corner sofa): `w × d` with a `leg × d2` leg at its +x end, rotated.
fn l_shape(c: [f64; 2], w: f64, d: f64, leg: f64, yaw: f64) -> Vec<[f64; 2]> {
    let (s, co) = yaw.sin_cos();
    let pts = [
        [-w / 2.0, -d / 2.0],
        [w / 2.0, -d / 2.0],
        [w / 2.0, d / 2.0 + leg],
        [w / 2.0 - d, d / 2.0 + leg],
        [w / 2.0 - d, d / 2.0],
        [-w / 2.0, d / 2.0],
    ];
    pts.iter()
        .map(|p| [c[0] + co * p[0] - s * p[1], c[1] + s * p[0] + co * p[1]])
        .collect()
}

fn object(id: String, kind: &str, rectangular: bool, parts: Vec<Part>) -> WorldObject {
    WorldObject {
        id,
        kind: kind.into(),
        rectangular,
        parts,
    }
}

fn labeled(label: &str, ring: Vec<[f64; 2]>) -> Part {
    Part {
        label: Some(label.into()),
        ring,
        lidar: LidarProfile::Solid,
    }
}

/// Furniture the LiDAR sees only the legs of.
fn on_legs(label: &str) -> bool {
    ["chair", "table", "desk"]
        .iter()
        .any(|k| label.ends_with(k))
        || label == "ironing board"
}

/// Outer walls of `thickness` around the floor rectangle, as four rectangles.
fn outer_walls(floor: Aabb, t: f64) -> Vec<Vec<[f64; 2]>> {
    let (x0, y0, x1, y1) = (floor.min[0], floor.min[1], floor.max[0], floor.max[1]);
    vec![
        rect([x0 - t, y0 - t], [x1 + t, y0]),
        rect([x0 - t, y1], [x1 + t, y1 + t]),
        rect([x0 - t, y0], [x0, y1]),
        rect([x1, y0], [x1 + t, y1]),
    ]
}

/// Generate the true world of `env` (its layout seed: [`Env::default_layout_seed`]).
pub fn generate(env: Env) -> TrueWorld {
    generate_with_layout(env, env.default_layout_seed())
}

pub fn generate_with_layout(env: Env, layout_seed: u64) -> TrueWorld {
    match env {
        Env::UgUa => hall(env, "column"),
        Env::UgDa => hall(env, "bookshelf"),
        Env::DgUa => offices(layout_seed),
        Env::DgDa => apartment(layout_seed),
        Env::Retail => store(false),
        Env::RetailSubst => store(true),
        Env::Tiny => tiny(),
    }
}

fn hall(env: Env, kind: &str) -> TrueWorld {
    let size = 28.0;
    let floor = Aabb {
        min: [0.0, 0.0],
        max: [size, size],
    };
    let mut objects = vec![];
    if kind == "column" {
        for i in 0..7 {
            for j in 0..7 {
                let c = [2.0 + 4.0 * i as f64, 2.0 + 4.0 * j as f64];
                objects.push(object(
                    format!("column-{i}-{j}"),
                    "column",
                    true,
                    vec![labeled(
                        "column",
                        rect([c[0] - 0.3, c[1] - 0.3], [c[0] + 0.3, c[1] + 0.3]),
                    )],
                ));
            }
        }
    } else {
        let mut letter = b'A';
        for j in (0..5).rev() {
            for i in 0..5 {
                let c = [3.5 + 5.25 * i as f64, 3.5 + 5.25 * j as f64];
                let l = (letter as char).to_string();
                letter += 1;
                objects.push(object(
                    format!("bookshelf-{l}"),
                    "bookshelf",
                    true,
                    vec![labeled(
                        &l,
                        rect([c[0] - 1.2, c[1] - 0.3], [c[0] + 1.2, c[1] + 0.3]),
                    )],
                ));
            }
        }
    }
    TrueWorld {
        env,
        layout_seed: 0,
        floor,
        walls: outer_walls(floor, 0.2),
        objects,
    }
}

fn tiny() -> TrueWorld {
    let floor = Aabb {
        min: [0.0, 0.0],
        max: [6.0, 4.0],
    };
    let boxes = [
        ("a", [0.0, 0.0], [1.0, 0.6]),
        ("b", [5.0, 0.0], [6.0, 1.2]),
        ("c", [2.4, 3.4], [3.8, 4.0]),
        ("d", [2.6, 1.6], [3.4, 2.2]),
    ];
    TrueWorld {
        env: Env::Tiny,
        layout_seed: 0,
        floor,
        walls: outer_walls(floor, 0.15),
        objects: boxes
            .iter()
            .map(|(l, a, b)| {
                object(
                    format!("box-{l}"),
                    "box",
                    true,
                    vec![labeled(l, rect(*a, *b))],
                )
            })
            .collect(),
    }
}

/// The convenience store: the demo store's layout (see `sim::demo_store`) plus unlabeled
/// clutter (a bin, a basket stack, a cart), with the gondolas as single objects of two
/// labeled faces. `subst` replaces every label by a distinct tile `A1`, `B2`, ….
fn store(subst: bool) -> TrueWorld {
    let floor = Aabb {
        min: [0.0, 0.0],
        max: [10.0, 7.0],
    };
    let t = 0.15;
    let walls = vec![
        rect([-t, 7.0], [10.0 + t, 7.0 + t]),
        rect([-t, -t], [0.0, 7.0 + t]),
        rect([10.0, -t], [10.0 + t, 7.0 + t]),
        rect([-t, -t], [4.2, 0.0]),
        rect([5.8, -t], [10.0 + t, 0.0]),
    ];
    let gondola = |id: &str, min: [f64; 2], max: [f64; 2], south: &str, north: &str| {
        let mid = 0.5 * (min[1] + max[1]);
        object(
            id.into(),
            "gondola",
            true,
            vec![
                labeled(south, rect(min, [max[0], mid])),
                labeled(north, rect([min[0], mid], max)),
            ],
        )
    };
    let single = |id: &str, kind: &str, label: &str, min: [f64; 2], max: [f64; 2]| {
        object(id.into(), kind, true, vec![labeled(label, rect(min, max))])
    };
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
    let mut objects = vec![
        gondola("gondola-1", [3.2, 1.5], [7.6, 2.3], "gum", "chocolate"),
        gondola("gondola-2", [2.6, 3.2], [8.0, 4.0], "snack", "cup noodle"),
        gondola("gondola-3", [2.6, 4.9], [8.0, 5.7], "snack", "bread"),
        single(
            "rice-ball-case",
            "case",
            "rice ball",
            [2.6, 6.5],
            [7.0, 7.0],
        ),
        single("drink-fridge-1", "fridge", "drink", [9.3, 1.2], [10.0, 3.9]),
        single("drink-fridge-2", "fridge", "drink", [9.3, 3.9], [10.0, 6.6]),
        single("register", "counter", "register", [1.0, 0.8], [1.6, 3.4]),
        single(
            "microwave-oven",
            "appliance",
            "microwave oven",
            [1.0, 3.4],
            [1.6, 3.9],
        ),
        single(
            "staff-only-door",
            "door",
            "staff-only door",
            [0.2, 6.9],
            [1.1, 7.0],
        ),
        single("entrance", "door", "entrance", [4.2, -t], [5.8, 0.0]),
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
    ];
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

/// A furniture item to place.
#[derive(Clone, Copy)]
struct Item {
    label: &'static str,
    /// Width (along the wall for wall items) and depth, metres.
    w: f64,
    d: f64,
    shape: Shape,
    place: Place,
    /// Chairs around it (tables).
    chairs: usize,
    chair_label: &'static str,
}

#[derive(Clone, Copy, PartialEq)]
enum Shape {
    Rect,
    Round,
    /// Corner sofa: leg length.
    L(f64),
}

#[derive(Clone, Copy, PartialEq)]
enum Place {
    Wall,
    Island,
    /// Island at any rotation.
    Free,
}

const fn it(label: &'static str, w: f64, d: f64, place: Place) -> Item {
    Item {
        label,
        w,
        d,
        shape: Shape::Rect,
        place,
        chairs: 0,
        chair_label: "chair",
    }
}

const fn rnd(label: &'static str, r: f64, place: Place) -> Item {
    Item {
        label,
        w: 2.0 * r,
        d: 2.0 * r,
        shape: Shape::Round,
        place,
        chairs: 0,
        chair_label: "chair",
    }
}

const fn table(label: &'static str, w: f64, d: f64, chairs: usize, chair: &'static str) -> Item {
    Item {
        label,
        w,
        d,
        shape: Shape::Rect,
        place: Place::Island,
        chairs,
        chair_label: chair,
    }
}

struct Room {
    min: [f64; 2],
    max: [f64; 2],
    items: Vec<Item>,
}

/// Interior wall segments (thin rectangles) and their door gaps.
struct Interior {
    walls: Vec<Vec<[f64; 2]>>,
    /// Keep-out zones in front of doors.
    doors: Vec<Aabb>,
}

fn interior_wall(from: [f64; 2], to: [f64; 2], gaps: &[(f64, f64)], t: f64, out: &mut Interior) {
    // Axis-aligned: horizontal when y is constant.
    let horizontal = (from[1] - to[1]).abs() < 1e-9;
    let (a0, a1) = if horizontal {
        (from[0].min(to[0]), from[0].max(to[0]))
    } else {
        (from[1].min(to[1]), from[1].max(to[1]))
    };
    let mut cuts = vec![a0];
    for &(g0, g1) in gaps {
        cuts.push(g0);
        cuts.push(g1);
        let door = if horizontal {
            Aabb {
                min: [g0 - 0.2, from[1] - 1.2],
                max: [g1 + 0.2, from[1] + 1.2],
            }
        } else {
            Aabb {
                min: [from[0] - 1.2, g0 - 0.2],
                max: [from[0] + 1.2, g1 + 0.2],
            }
        };
        out.doors.push(door);
    }
    cuts.push(a1);
    for seg in cuts.chunks(2) {
        let (s0, s1) = (seg[0], seg[1]);
        if s1 - s0 < 1e-6 {
            continue;
        }
        out.walls.push(if horizontal {
            rect([s0, from[1] - t / 2.0], [s1, from[1] + t / 2.0])
        } else {
            rect([from[0] - t / 2.0, s0], [from[0] + t / 2.0, s1])
        });
    }
}

/// Place the rooms' furniture by rejection sampling: wall items against a random wall,
/// islands at least `ISLAND_GAP_M` from everything so the robot can pass.
fn furnish(rooms: &[Room], interior: &Interior, seed: u64) -> Vec<WorldObject> {
    const ISLAND_GAP_M: f64 = 0.85;
    const WALL_GAP_M: f64 = 0.1;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // (box including chairs, is wall item); partitions keep islands and wall items away.
    let mut placed: Vec<(Aabb, bool)> = interior
        .walls
        .iter()
        .map(|w| (Aabb::of_points(w), false))
        .collect();
    let mut objects = vec![];
    let mut counter = std::collections::BTreeMap::<&str, usize>::new();
    for (ri, room) in rooms.iter().enumerate() {
        for item in &room.items {
            for _attempt in 0..400 {
                let Some((centre, yaw)) = propose(&mut rng, room, item) else {
                    break;
                };
                let mut parts = vec![(item.label, item_ring(item, centre, yaw))];
                parts.extend(chairs(item, centre, yaw));
                let mut bb = Aabb::empty();
                for (_, r) in &parts {
                    bb = bb.union(&Aabb::of_points(r));
                }
                // Inside the room with a margin.
                let inside = bb.min[0] >= room.min[0] + 0.04
                    && bb.min[1] >= room.min[1] + 0.04
                    && bb.max[0] <= room.max[0] - 0.04
                    && bb.max[1] <= room.max[1] - 0.04;
                if !inside {
                    continue;
                }
                let wall_item = item.place == Place::Wall;
                let clear = placed.iter().all(|(other, other_wall)| {
                    let gap = if wall_item && *other_wall {
                        WALL_GAP_M
                    } else {
                        ISLAND_GAP_M
                    };
                    !overlaps(&bb, other, gap)
                }) && interior.doors.iter().all(|d| !overlaps(&bb, d, 0.0));
                // Wall items leave a passage in front of them.
                let front_clear = !wall_item
                    || placed
                        .iter()
                        .filter(|(_, w)| !*w)
                        .all(|(other, _)| !overlaps(&bb, other, ISLAND_GAP_M));
                if !(clear && front_clear) {
                    continue;
                }
                placed.push((bb, wall_item));
                let n = counter.entry(item.label).or_insert(0);
                *n += 1;
                let id = format!("{}-{}-{}", item.label.replace(' ', "-"), ri, n);
                let chair_parts: Vec<WorldObject> = parts
                    .iter()
                    .skip(1)
                    .enumerate()
                    .map(|(k, (l, r))| {
                        let mut p = labeled(l, r.clone());
                        p.lidar = LidarProfile::Legs;
                        object(format!("{id}-chair-{k}"), "chair", true, vec![p])
                    })
                    .collect();
                let mut main = labeled(item.label, parts[0].1.clone());
                if on_legs(item.label) {
                    main.lidar = LidarProfile::Legs;
                }
                objects.push(object(
                    id,
                    item.label,
                    item.shape == Shape::Rect,
                    vec![main],
                ));
                objects.extend(chair_parts);
                break;
            }
        }
    }
    objects
}

fn overlaps(a: &Aabb, b: &Aabb, gap: f64) -> bool {
    a.min[0] < b.max[0] + gap
        && a.max[0] + gap > b.min[0]
        && a.min[1] < b.max[1] + gap
        && a.max[1] + gap > b.min[1]
}

/// A candidate centre and yaw for `item` in `room`.
fn propose(rng: &mut ChaCha8Rng, room: &Room, item: &Item) -> Option<([f64; 2], f64)> {
    let (w, h) = (room.max[0] - room.min[0], room.max[1] - room.min[1]);
    match item.place {
        Place::Wall => {
            // Side 0: south wall (item faces north), 1: east, 2: north, 3: west.
            let side = rng.random_range(0..4);
            let along = if side % 2 == 0 { w } else { h };
            if item.w + 0.2 > along {
                return None;
            }
            let s = rng.random_range(item.w / 2.0 + 0.05..along - item.w / 2.0 - 0.05);
            let off = item.d / 2.0 + 0.05;
            Some(match side {
                0 => ([room.min[0] + s, room.min[1] + off], 0.0),
                1 => ([room.max[0] - off, room.min[1] + s], FRAC_PI_2),
                2 => ([room.min[0] + s, room.max[1] - off], PI),
                _ => ([room.min[0] + off, room.min[1] + s], -FRAC_PI_2),
            })
        }
        Place::Island | Place::Free => {
            let m = 1.0;
            if w <= 2.0 * m || h <= 2.0 * m {
                return None;
            }
            let c = [
                rng.random_range(room.min[0] + m..room.max[0] - m),
                rng.random_range(room.min[1] + m..room.max[1] - m),
            ];
            let yaw = if item.place == Place::Free {
                rng.random_range(-PI..PI)
            } else if rng.random::<bool>() {
                0.0
            } else {
                FRAC_PI_2
            };
            Some((c, yaw))
        }
    }
}

fn item_ring(item: &Item, c: [f64; 2], yaw: f64) -> Vec<[f64; 2]> {
    match item.shape {
        Shape::Rect => oriented_rect(c, item.w, item.d, yaw),
        Shape::Round => round(c, item.w / 2.0, 12),
        Shape::L(leg) => l_shape(c, item.w, item.d, leg, yaw),
    }
}

/// Chairs around a table: alternately on its two long sides.
fn chairs(item: &Item, c: [f64; 2], yaw: f64) -> Vec<(&'static str, Vec<[f64; 2]>)> {
    let (s, co) = yaw.sin_cos();
    (0..item.chairs)
        .map(|k| {
            let side = if k % 2 == 0 { -1.0 } else { 1.0 };
            let per_side = item.chairs.div_ceil(2);
            let slot = (k / 2) as f64;
            let along = (slot + 0.5) / per_side as f64 - 0.5;
            let local = [along * item.w, side * (item.d / 2.0 + 0.3)];
            let p = [
                c[0] + co * local[0] - s * local[1],
                c[1] + s * local[0] + co * local[1],
            ];
            (item.chair_label, oriented_rect(p, 0.45, 0.45, yaw))
        })
        .collect()
}

/// `dg-ua`: an open-plan office of 18 m × 12 m with two short partitions and repeated
/// items (tables with chairs, desks, shelves, cabinets, sofas, plants).
fn offices(seed: u64) -> TrueWorld {
    use Place::*;
    let desk = it("desk", 1.4, 0.7, Wall);
    let shelf = it("shelf", 1.8, 0.45, Wall);
    let cabinet = it("cabinet", 0.9, 0.5, Wall);
    let plant = rnd("plant", 0.25, Wall);
    let chair = it("chair", 0.45, 0.45, Free);
    let items = vec![
        table("table", 2.4, 1.1, 6, "chair"),
        table("table", 1.6, 0.9, 4, "chair"),
        table("table", 1.6, 0.9, 4, "chair"),
        it("sofa", 2.0, 0.85, Wall),
        it("sofa", 2.0, 0.85, Wall),
        rnd("table", 0.45, Island),
        desk,
        desk,
        desk,
        desk,
        shelf,
        shelf,
        shelf,
        shelf,
        cabinet,
        cabinet,
        cabinet,
        plant,
        plant,
        plant,
        plant,
        chair,
        chair,
        chair,
    ];
    let partitions = [([6.0, 0.0], [6.0, 3.5]), ([12.0, 12.0], [12.0, 8.0])];
    open_plan(Env::DgUa, seed, partitions, items)
}

/// `dg-da`: an open-plan loft of 18 m × 12 m with two short partitions and mostly distinct
/// items (living, kitchen, bedroom and utility furniture).
fn apartment(seed: u64) -> TrueWorld {
    use Place::*;
    let corner_sofa = Item {
        shape: Shape::L(1.0),
        ..it("sofa", 2.6, 0.9, Wall)
    };
    let items = vec![
        it("bed", 1.6, 2.0, Wall),
        table("dining table", 1.6, 0.9, 4, "dining chair"),
        corner_sofa,
        it("treadmill", 0.8, 1.6, Wall),
        it("piano", 1.5, 0.6, Wall),
        it("tv stand", 1.6, 0.45, Wall),
        it("bookcase", 1.2, 0.35, Wall),
        it("wardrobe", 1.2, 0.6, Wall),
        it("sink", 1.2, 0.6, Wall),
        it("fireplace", 1.4, 0.4, Wall),
        it("aquarium", 1.0, 0.4, Wall),
        it("cupboard", 1.0, 0.45, Wall),
        it("desk", 1.2, 0.6, Wall),
        table("coffee table", 1.1, 0.6, 0, "chair"),
        it("armchair", 0.85, 0.85, Free),
        it("fridge", 0.7, 0.7, Wall),
        it("stove", 0.6, 0.6, Wall),
        it("dishwasher", 0.6, 0.6, Wall),
        it("washing machine", 0.6, 0.6, Wall),
        it("shoe rack", 0.9, 0.35, Wall),
        it("nightstand", 0.45, 0.4, Wall),
        it("ironing board", 1.2, 0.35, Free),
        it("office chair", 0.5, 0.5, Free),
        it("coat stand", 0.4, 0.4, Wall),
        it("trash can", 0.4, 0.4, Wall),
        rnd("floor lamp", 0.2, Wall),
        rnd("plant", 0.3, Wall),
        rnd("plant", 0.3, Wall),
    ];
    let partitions = [([7.0, 12.0], [7.0, 8.0]), ([12.0, 0.0], [12.0, 3.5])];
    open_plan(Env::DgDa, seed, partitions, items)
}

/// An open-plan floor of 18 m × 12 m with 0.2 m outer walls, two 0.12 m partitions (each
/// from its first point to its second) and `items` placed by [`furnish`].
fn open_plan(
    env: Env,
    seed: u64,
    partitions: [([f64; 2], [f64; 2]); 2],
    items: Vec<Item>,
) -> TrueWorld {
    let floor = Aabb {
        min: [0.0, 0.0],
        max: [18.0, 12.0],
    };
    let mut interior = Interior {
        walls: vec![],
        doors: vec![],
    };
    for (a, b) in partitions {
        interior_wall(a, b, &[], 0.12, &mut interior);
    }
    let rooms = [Room {
        min: floor.min,
        max: floor.max,
        items,
    }];
    let objects = furnish(&rooms, &interior, seed);
    let mut walls = outer_walls(floor, 0.2);
    walls.extend(interior.walls);
    TrueWorld {
        env,
        layout_seed: seed,
        floor,
        walls,
        objects,
    }
}

/// How imprecise the footprint annotations are. Each object gets one error: a translation
/// (Gaussian, truncated), a rotation about its centroid, a scale about its centroid
/// (uniform in `[scale_min, scale_max]`); a non-rectangular object is replaced by its
/// bounding box with probability `simplify_prob`; an object is left out with probability
/// `missing_prob`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnnotationNoise {
    pub offset_sigma_m: f64,
    pub offset_max_m: f64,
    pub rotation_sigma_deg: f64,
    pub scale_min: f64,
    pub scale_max: f64,
    pub simplify_prob: f64,
    pub missing_prob: f64,
}

impl Default for AnnotationNoise {
    fn default() -> Self {
        AnnotationNoise {
            offset_sigma_m: 0.06,
            offset_max_m: 0.15,
            rotation_sigma_deg: 2.0,
            scale_min: 0.97,
            scale_max: 1.12,
            simplify_prob: 0.6,
            missing_prob: 0.03,
        }
    }
}

impl AnnotationNoise {
    /// Exact annotations.
    pub fn none() -> Self {
        AnnotationNoise {
            offset_sigma_m: 0.0,
            offset_max_m: 0.0,
            rotation_sigma_deg: 0.0,
            scale_min: 1.0,
            scale_max: 1.0,
            simplify_prob: 0.0,
            missing_prob: 0.0,
        }
    }

    pub fn validate(&self) -> Result<()> {
        let ok = self.offset_sigma_m >= 0.0
            && self.offset_max_m >= 0.0
            && self.rotation_sigma_deg >= 0.0
            && self.scale_min > 0.0
            && self.scale_max >= self.scale_min
            && (0.0..=1.0).contains(&self.simplify_prob)
            && (0.0..=1.0).contains(&self.missing_prob);
        if ok {
            Ok(())
        } else {
            Err(Error::invalid(format!(
                "annotation noise out of range: {self:?}"
            )))
        }
    }
}

/// The footprint annotations a person would draw for `world`, with `noise`.
pub fn annotate(world: &TrueWorld, noise: &AnnotationNoise, seed: u64) -> FootprintMap {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xA77A_7A7E);
    let mut fps = vec![];
    for o in &world.objects {
        // Every object draws the same number of values, so one object's outcome never
        // shifts another's.
        let (gx, gy) = (standard_normal(&mut rng), standard_normal(&mut rng));
        let rot = standard_normal(&mut rng) * noise.rotation_sigma_deg.to_radians();
        let u_scale: f64 = rng.random();
        let u_simplify: f64 = rng.random();
        let u_missing: f64 = rng.random();
        let labeled_parts: Vec<(usize, &Part)> = o
            .parts
            .iter()
            .enumerate()
            .filter(|(_, p)| p.label.is_some())
            .collect();
        if labeled_parts.is_empty() || u_missing < noise.missing_prob {
            continue;
        }
        let mut off = [gx * noise.offset_sigma_m, gy * noise.offset_sigma_m];
        let n = off[0].hypot(off[1]);
        if n > noise.offset_max_m && n > 0.0 {
            off = [
                off[0] * noise.offset_max_m / n,
                off[1] * noise.offset_max_m / n,
            ];
        }
        let scale = noise.scale_min + u_scale * (noise.scale_max - noise.scale_min);
        let simplify = !o.rectangular && u_simplify < noise.simplify_prob;
        // The object's centroid (of all its parts' vertices).
        let all: Vec<[f64; 2]> = o
            .parts
            .iter()
            .flat_map(|p| p.ring.iter().copied())
            .collect();
        let c = [
            all.iter().map(|p| p[0]).sum::<f64>() / all.len() as f64,
            all.iter().map(|p| p[1]).sum::<f64>() / all.len() as f64,
        ];
        let (s, co) = rot.sin_cos();
        let tf = |p: [f64; 2]| {
            let (dx, dy) = ((p[0] - c[0]) * scale, (p[1] - c[1]) * scale);
            [
                c[0] + co * dx - s * dy + off[0],
                c[1] + s * dx + co * dy + off[1],
            ]
        };
        for (k, p) in labeled_parts {
            let ring: Vec<[f64; 2]> = if simplify {
                let bb = Aabb::of_points(&p.ring);
                rect(bb.min, bb.max)
            } else {
                p.ring.clone()
            };
            let mut f = Footprint::new(
                part_id(o, k),
                p.label.clone().expect("labeled"),
                ring_polygon(ring.into_iter().map(tf).map(round_mm).collect()),
            );
            f.properties.insert("kind".into(), o.kind.clone().into());
            fps.push(f);
        }
    }
    let mut map = FootprintMap::new(fps);
    map.extra
        .insert("name".into(), format!("{} (annotated)", world.env).into());
    map
}

fn round_mm(p: [f64; 2]) -> [f64; 2] {
    [(p[0] * 1e3).round() / 1e3, (p[1] * 1e3).round() / 1e3]
}

/// The occupancy grid of the true geometry at `resolution_m`, as a SLAM map would give it:
/// a cell is occupied when any of 4 × 4 sample points in it, or a vertex of a solid, lies in
/// a solid; free when its centre is on the floor and it is not occupied; unknown elsewhere.
/// The grid covers the floor and walls plus a 0.5 m margin.
pub fn rasterize(world: &TrueWorld, resolution_m: f64) -> OccupancyGrid {
    rasterize_rings(world, &world.lidar_solids(), resolution_m)
}

/// The grid of the full geometry (legged furniture whole), for planning the robot's path.
pub fn rasterize_full(world: &TrueWorld, resolution_m: f64) -> OccupancyGrid {
    let rings: Vec<Vec<[f64; 2]>> = world.solids().into_iter().map(|s| s.ring).collect();
    rasterize_rings(world, &rings, resolution_m)
}

fn rasterize_rings(
    world: &TrueWorld,
    solids: &[Vec<[f64; 2]>],
    resolution_m: f64,
) -> OccupancyGrid {
    let mut bb = world.floor;
    for s in solids {
        bb = bb.union(&Aabb::of_points(s));
    }
    let mut grid = GridCover::around(&bb, 0.5, resolution_m, 0.0).filled(UNKNOWN);
    mark_free(&mut grid, |c| world.floor.contains(c));
    for s in solids {
        raster::fill(&mut grid, s, Coverage::Samples { per_axis: 4 });
    }
    grid
}

/// A pose inside the floor, for sanity checks of generated trajectories.
pub fn on_floor(world: &TrueWorld, p: &Pose2) -> bool {
    world.floor.contains([p.x, p.y])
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
    fn worlds_are_deterministic_and_furnished() {
        for env in Env::PAPER {
            let a = generate(env);
            assert_eq!(a, generate(env), "{env}");
            assert!(a.objects.len() >= 10, "{env}: {} objects", a.objects.len());
        }
        let dg = generate(Env::DgDa);
        assert!(dg.labels().len() >= 20, "{:?}", dg.labels());
    }

    #[test]
    fn annotation_noise_moves_but_keeps_labels() {
        let w = generate(Env::Retail);
        let truth = w.true_footprints();
        let exact = annotate(&w, &AnnotationNoise::none(), 1);
        // Annotations are rounded to millimetres.
        let mm = |v: f64| (v * 1e3).round() as i64;
        let shapes = |m: &FootprintMap| {
            m.footprints
                .iter()
                .map(|f| {
                    let rings: Vec<Vec<[i64; 2]>> = f
                        .polygons
                        .iter()
                        .map(|p| p.exterior.iter().map(|q| [mm(q[0]), mm(q[1])]).collect())
                        .collect();
                    (f.id.clone(), f.label.clone(), rings)
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(shapes(&exact), shapes(&truth));
        let noisy = annotate(&w, &AnnotationNoise::default(), 1);
        assert_ne!(noisy.footprints[0].polygons, exact.footprints[0].polygons);
        assert_eq!(noisy.footprints[0].label, exact.footprints[0].label);
    }
}
