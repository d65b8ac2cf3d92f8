//! The evaluation worlds of the paper, rebuilt: four simulated environments and the retail
//! store with its substituted-appearance variant.
//!
//! | env | geometry | appearance |
//! |---|---|---|
//! | `ug-ua` | 28 m × 28 m hall, 7 × 7 identical columns on a 4 m grid | every column is `column` |
//! | `ug-da` | the same hall, 5 × 5 identical bookshelves on a 5.25 m grid | each shelf has its own letter `A` … `Y` |
//! | `dg-ua` | 18 m × 12 m open-plan office, two short partitions, furniture placed irregularly | repeated items (`chair`, `desk`, `table`, `shelf`, …) |
//! | `dg-da` | 18 m × 12 m open-plan loft, two short partitions, furniture placed irregularly | mostly distinct items (`piano`, `fridge`, `bed`, …) |
//! | `retail` | 10 m × 7 m convenience store (the demo store's layout, [`store`]) plus unlabeled clutter | shelf faces `snack`, `gum`, `drink`, …, `microwave oven`, `staff-only door` |
//! | `retail-subst` | the same store | every labeled face a distinct alphanumeric tile (`A1`, `B2`, …) |
//! | `tiny` | 6 m × 4 m room with four boxes (for tests) | `a` … `d` |
//! | `supermarket` | 120 m × 84 m store ([`supermarket`]): 28 two-faced gondolas in two blocks, perimeter counters, produce islands, 12 checkouts, unlabeled pillars | 126 labels in families: faces in 3–4 m segments (`drinks` in three aisles), `promotion` on every end cap, 12 × `checkout` |
//!
//! A [`TrueWorld`] is the ground truth: walls and objects, each object a set of solid parts,
//! some labeled. The localizer never sees it; it gets
//! - the occupancy grid [`rasterize()`]d from the true geometry, as a SLAM map would be, and
//! - footprint annotations made by [`annotate`], deliberately imprecise: every object is
//!   offset, rotated and inflated a little, non-rectangular shapes are often simplified to
//!   their bounding box, and an object is occasionally not annotated at all.
//!
//! The irregular layouts (`dg-*`, and the supermarket's assignment of departments, segment
//! lengths and small offsets) are drawn from a layout seed fixed per environment
//! (`--layout-seed` overrides it), so `--seed` varies the annotation noise, the trajectory
//! and the sensors but not the world. The supermarket is not one of the paper's six
//! ([`Env::PAPER`]): the paper's tables never include it.
//!
//! Tables, chairs and desks stand on legs: cameras see them whole, but the low 2-D LiDAR —
//! and so the occupancy grid, which is what a SLAM map made with it would hold — sees only
//! their legs ([`LidarProfile::Legs`]). The robot's paths avoid their whole outline.
//!
//! By concern:
//! - [`catalog`]: the environments ([`Env`]: names, titles, layout seeds), which every builder
//!   and the true world name;
//! - [`env`](mod@env): [`generate`], which dispatches to each environment's builder (the one
//!   module that imports the builders, and no builder imports it);
//! - [`model`]: the true world — objects, parts, solids, what the LiDAR sees;
//! - [`shapes`]: rings of rectangles, rotated rectangles, round things, L shapes, walls;
//! - [`halls`], [`open_plan`], [`store`], [`tiny`], [`supermarket`]: the worlds (`ug-*`,
//!   `dg-*`, `retail*`, `tiny`, `supermarket`); [`store`] is also the demo store's layout;
//! - [`annotation`]: the imprecise footprint annotations;
//! - [`rasterize`](mod@rasterize): the occupancy grid of the true geometry.

pub mod annotation;
pub mod catalog;
pub mod env;
pub mod halls;
pub mod model;
pub mod open_plan;
pub mod rasterize;
pub mod shapes;
pub mod store;
pub mod supermarket;
pub mod tiny;

pub use annotation::{AnnotationNoise, annotate};
pub use catalog::Env;
pub use env::{generate, generate_with_layout};
pub use model::{LEG_M, LidarProfile, Part, Solid, TrueWorld, WorldObject, legs, on_floor};
pub use rasterize::{rasterize, rasterize_full};
pub use shapes::{oriented_rect, rect, round};
pub use store::tile;
