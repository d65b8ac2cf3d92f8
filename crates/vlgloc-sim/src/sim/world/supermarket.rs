//! `supermarket`: a 120 m × 84 m store (about 8,400 m² free), built from a layout seed.
//!
//! # Layout
//!
//! Map frame in metres, x to the east, y to the north; walls 0.3 m thick outside the floor
//! [0, 120] × [0, 84]. The front (south) wall has the `entrance` (x ∈ [20, 24]) and the
//! `exit` (x ∈ [96, 100]) as closed doors flush with it.
//!
//! ```text
//!  y=84 ┌─[ bakery ]──[ meat | deli ]──[ frozen .............. ]─┐
//!       │p                                                       │d
//!       │r  ▭ ▭ ▭    ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║   block 1       │a
//!       │o  ▭ ▭ ▭    ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║                 │i
//!       │d  ▭ ▭ ▭    ·   ·   ·   cross-aisle, pillars   ·   ·    │r
//!       │u  ▭ ▭ ▭    ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║   block 0       │y
//!       │c  ▭ ▭ ▭    ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║ ║                 │
//!       │e           ·   ·   ·   front alley, pillars  ·   ·     │
//!       │ [desk]       ▯  ▯  ▯  ▯  ▯  ▯  ▯  ▯  ▯  ▯  ▯  ▯  [pharmacy]
//!  y=0  └──────[entrance]───── 12 checkouts ────────[exit]──────────┘
//!      x=0                                                     x=120
//! ```
//!
//! - **Gondolas**: 14 per block, two blocks (bodies y ∈ [14, 42] and [48.2, 76.2]) across a
//!   5 m cross-aisle; 1.4 m deep on a 5.5 m pitch (4.1 m aisles). Each face is labeled in
//!   3–4 m segments; every end cap is `promotion`. The faces are taken aisle by aisle
//!   (the two faces across an aisle are consecutive) by departments, each a family of
//!   labels its segments cycle through; the beverages sit in three fixed aisles far apart,
//!   so `drinks` recurs in three places, and the larger departments span several aisles,
//!   so aisles look alike.
//! - **Perimeter counters**, 1.2 m deep in 4 m segments: produce racks on the west wall,
//!   bakery, meat, deli and frozen on the north wall, dairy on the east wall.
//! - **Produce islands**: 3 × 6 islands of 4 m × 1.6 m, several of them `fruit` or
//!   `vegetables`.
//! - **Front**: 12 identical `checkout` counters, the `service desk`, the `pharmacy`, the
//!   `bottle return`, unlabeled cart corrals.
//! - **Pillars**: unlabeled 0.6 m squares on a 12 m grid along the front alley, the
//!   cross-aisle and the back alley, wherever they leave 1.2 m to every fixture.
//!
//! The layout seed shuffles which department takes which faces (the beverages' aisles are
//! fixed), each gondola's segment lengths, the islands' labels, and moves each gondola by up to
//! 0.15 m and each island by up to 0.3 m; the same seed gives the same world.

use super::catalog::Env;
use super::model::{LidarProfile, Part, TrueWorld, WorldObject, labeled, object};
use super::shapes::rect;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vlgloc_core::geometry::Aabb;

/// Interior width (east–west) and depth (south–north), metres.
pub const WIDTH_M: f64 = 120.0;
pub const DEPTH_M: f64 = 84.0;
const WALL_M: f64 = 0.3;
/// Gondolas per block, their depth and pitch, metres.
pub const GONDOLAS_PER_BLOCK: usize = 14;
const GONDOLA_DEPTH_M: f64 = 1.4;
const PITCH_M: f64 = 5.5;
const FIRST_GONDOLA_X_M: f64 = 38.0;
/// Each block's gondola bodies (y ranges, without the 0.6 m end caps).
const BLOCKS: [[f64; 2]; 2] = [[14.0, 42.0], [48.2, 76.2]];
const CAP_M: f64 = 0.6;
/// Counters along the walls are this deep.
const COUNTER_M: f64 = 1.2;
/// The doors in the front wall, x ranges.
const ENTRANCE_X_M: [f64; 2] = [20.0, 24.0];
const EXIT_X_M: [f64; 2] = [96.0, 100.0];
/// How many identical checkouts.
pub const CHECKOUTS: usize = 12;
/// The label of every end cap.
pub const END_CAP_LABEL: &str = "promotion";

/// A family of labels that shelves in one place of the store.
struct Department {
    labels: &'static [&'static str],
    /// Gondola faces it takes.
    faces: usize,
}

const fn dept(labels: &'static [&'static str], faces: usize) -> Department {
    Department { labels, faces }
}

/// The beverages, in three aisles of two faces each.
const BEVERAGES: &[&str] = &[
    "drinks",
    "water",
    "soft drinks",
    "juice",
    "energy drinks",
    "sports drinks",
];
/// The first face of each beverage aisle, over both blocks' faces in order (block 0's
/// aisles 0 and 11, block 1's aisle 6): far apart.
const BEVERAGE_FACES: [usize; 3] = [1, 23, 41];

/// The other aisle departments: 50 faces with the beverages' 6 make the 56 of 28 gondolas.
const DEPARTMENTS: [Department; 16] = [
    dept(&["beer", "wine", "spirits", "cider"], 2),
    dept(&["coffee", "tea", "cocoa", "coffee pods"], 2),
    dept(
        &["cereal", "muesli", "oatmeal", "jam", "honey", "spreads"],
        3,
    ),
    dept(&["pasta", "rice", "pasta sauce", "noodles", "grains"], 3),
    dept(
        &[
            "flour",
            "sugar",
            "baking mixes",
            "spices",
            "cooking oil",
            "vinegar",
        ],
        3,
    ),
    dept(
        &[
            "canned vegetables",
            "canned fish",
            "soup",
            "canned fruit",
            "beans",
        ],
        5,
    ),
    dept(
        &["asian food", "mexican food", "italian food", "indian food"],
        2,
    ),
    dept(&["crisps", "nuts", "crackers", "popcorn", "pretzels"], 5),
    dept(&["chocolate", "candy", "biscuits", "gum", "cookies"], 4),
    dept(&["baby food", "diapers", "baby care"], 2),
    dept(&["dog food", "cat food", "pet care", "cat litter"], 2),
    dept(
        &[
            "detergent",
            "dish soap",
            "cleaning",
            "paper towels",
            "toilet paper",
            "trash bags",
        ],
        5,
    ),
    dept(
        &[
            "shampoo",
            "toothpaste",
            "soap",
            "deodorant",
            "skin care",
            "razors",
        ],
        4,
    ),
    dept(&["vitamins", "first aid", "pain relief"], 2),
    dept(
        &[
            "kitchenware",
            "batteries",
            "light bulbs",
            "stationery",
            "party supplies",
        ],
        3,
    ),
    dept(
        &[
            "ketchup",
            "mustard",
            "mayonnaise",
            "dressings",
            "pickles",
            "olives",
        ],
        3,
    ),
];

const DAIRY: &[&str] = &["milk", "yogurt", "cheese", "butter", "cream", "eggs"];
const FROZEN: &[&str] = &[
    "frozen pizza",
    "ice cream",
    "frozen vegetables",
    "frozen meals",
    "frozen fish",
];
const MEAT: &[&str] = &["meat counter", "beef", "pork", "poultry", "sausages"];
const DELI: &[&str] = &["deli", "ham", "salami"];
const BAKERY: &[&str] = &["bread", "bakery", "cakes", "pastries"];
const PRODUCE_WALL: &[&str] = &["vegetables", "salad", "herbs", "mushrooms", "tomatoes"];
/// The islands' labels, one each (shuffled by the layout seed).
const ISLANDS: [&str; 18] = [
    "fruit",
    "fruit",
    "fruit",
    "fruit",
    "fruit",
    "fruit",
    "vegetables",
    "vegetables",
    "vegetables",
    "vegetables",
    "apples",
    "bananas",
    "citrus",
    "berries",
    "potatoes",
    "onions",
    "flowers",
    "tomatoes",
];

/// The supermarket of `layout_seed`.
pub(super) fn supermarket(layout_seed: u64) -> TrueWorld {
    let mut rng = ChaCha8Rng::seed_from_u64(layout_seed ^ 0x5u64.rotate_left(40));
    let floor = Aabb {
        min: [0.0, 0.0],
        max: [WIDTH_M, DEPTH_M],
    };
    let mut objects = gondolas(&mut rng);
    objects.extend(perimeter());
    objects.extend(islands(&mut rng));
    objects.extend(front());
    let pillars = pillars(&objects);
    objects.extend(pillars);
    TrueWorld {
        env: Env::Supermarket,
        layout_seed,
        floor,
        walls: walls(),
        objects,
    }
}

/// The outer walls, the front one on both sides of each door.
fn walls() -> Vec<Vec<[f64; 2]>> {
    let (t, w, d) = (WALL_M, WIDTH_M, DEPTH_M);
    vec![
        rect([-t, d], [w + t, d + t]),
        rect([-t, -t], [0.0, d]),
        rect([w, -t], [w + t, d]),
        rect([-t, -t], [ENTRANCE_X_M[0], 0.0]),
        rect([ENTRANCE_X_M[1], -t], [EXIT_X_M[0], 0.0]),
        rect([EXIT_X_M[1], -t], [w + t, 0.0]),
    ]
}

/// `list` in an order drawn from `rng` (Fisher–Yates).
fn shuffle<T>(list: &mut [T], rng: &mut impl Rng) {
    for i in (1..list.len()).rev() {
        list.swap(i, rng.random_range(0..=i));
    }
}

/// The department of each gondola face, over both blocks (face 2g is gondola g's west face,
/// 2g + 1 its east face): the beverages at [`BEVERAGE_FACES`], the others in a shuffled
/// order filling the rest in turn.
fn face_departments(rng: &mut impl Rng) -> Vec<&'static [&'static str]> {
    let n = 2 * 2 * GONDOLAS_PER_BLOCK;
    let mut faces: Vec<Option<&'static [&'static str]>> = vec![None; n];
    for f in BEVERAGE_FACES {
        faces[f] = Some(BEVERAGES);
        faces[f + 1] = Some(BEVERAGES);
    }
    let mut order: Vec<&Department> = DEPARTMENTS.iter().collect();
    shuffle(&mut order, rng);
    let mut rest = order
        .iter()
        .flat_map(|d| std::iter::repeat_n(d.labels, d.faces));
    faces
        .into_iter()
        .map(|f| {
            f.or_else(|| rest.next())
                .expect("the departments fill every face")
        })
        .collect()
}

/// Segment lengths of a face of `length_m` (28 m): 3 and 4 m pieces in a drawn order.
fn segments(length_m: f64, rng: &mut impl Rng) -> Vec<f64> {
    // 28 = 7 × 4 = 4 × 4 + 4 × 3 = 1 × 4 + 8 × 3.
    let fours = [7usize, 4, 1][rng.random_range(0..3)];
    let threes = ((length_m - 4.0 * fours as f64) / 3.0).round() as usize;
    let mut s: Vec<f64> = [vec![4.0; fours], vec![3.0; threes]].concat();
    shuffle(&mut s, rng);
    s
}

/// Both blocks of gondolas, one object per gondola: its west face's segments, its east
/// face's, then its two end caps. Both faces of a gondola are cut at the same places, and
/// each end cap has a vertex where the faces meet it, so that the parts of one gondola share
/// whole edges: an annotation's millimetre rounding then leaves them touching, never
/// overlapping.
fn gondolas(rng: &mut impl Rng) -> Vec<WorldObject> {
    let depts = face_departments(rng);
    let mut objects = vec![];
    // Where each department's label cycle stands: it continues while faces in a row belong
    // to it, and restarts where another department intervenes.
    let (mut prev, mut k): (Option<&[&str]>, usize) = (None, 0);
    let half = GONDOLA_DEPTH_M / 2.0;
    for (b, [y0, y1]) in BLOCKS.iter().copied().enumerate() {
        for g in 0..GONDOLAS_PER_BLOCK {
            let x = FIRST_GONDOLA_X_M + PITCH_M * g as f64 + rng.random_range(-0.15..=0.15);
            let cuts = segments(y1 - y0, rng);
            let mut parts = vec![];
            for (side, [xa, xb]) in [[x - half, x], [x, x + half]].into_iter().enumerate() {
                let labels = depts[b * 2 * GONDOLAS_PER_BLOCK + 2 * g + side];
                if prev != Some(labels) {
                    (prev, k) = (Some(labels), 0);
                }
                let mut y = y0;
                for len in &cuts {
                    let label = labels[k % labels.len()];
                    parts.push(labeled(label, rect([xa, y], [xb, y + len])));
                    (y, k) = (y + len, k + 1);
                }
            }
            let (xa, xb) = (x - half, x + half);
            let south = vec![
                [xa, y0 - CAP_M],
                [xb, y0 - CAP_M],
                [xb, y0],
                [x, y0],
                [xa, y0],
            ];
            let north = vec![
                [xa, y1],
                [x, y1],
                [xb, y1],
                [xb, y1 + CAP_M],
                [xa, y1 + CAP_M],
            ];
            parts.push(labeled(END_CAP_LABEL, south));
            parts.push(labeled(END_CAP_LABEL, north));
            objects.push(object(
                format!("gondola-{b}-{g:02}"),
                "gondola",
                true,
                parts,
            ));
        }
    }
    objects
}

/// A run of counters along a wall: `n` segments of `len` from `start` in direction `dir`
/// (unit x or y), each `COUNTER_M` deep towards the inside, labels cycling; one object per
/// four segments (an annotator draws a bay at a time).
fn counter_run(
    id: &str,
    kind: &str,
    labels: &[&str],
    start: [f64; 2],
    dir: [f64; 2],
    depth: [f64; 2],
    (n, len): (usize, f64),
) -> Vec<WorldObject> {
    let seg = |i: usize| {
        let a = [
            start[0] + dir[0] * len * i as f64,
            start[1] + dir[1] * len * i as f64,
        ];
        let b = [
            a[0] + dir[0] * len + depth[0] * COUNTER_M,
            a[1] + dir[1] * len + depth[1] * COUNTER_M,
        ];
        let (min, max) = (
            [a[0].min(b[0]), a[1].min(b[1])],
            [a[0].max(b[0]), a[1].max(b[1])],
        );
        labeled(labels[i % labels.len()], rect(min, max))
    };
    (0..n)
        .collect::<Vec<_>>()
        .chunks(4)
        .enumerate()
        .map(|(j, c)| {
            object(
                format!("{id}-{j}"),
                kind,
                true,
                c.iter().map(|&i| seg(i)).collect(),
            )
        })
        .collect()
}

/// The counters along the west, north and east walls.
fn perimeter() -> Vec<WorldObject> {
    let (w, d) = (WIDTH_M, DEPTH_M);
    let north = [0.0, d];
    let at = |x: f64| [x, north[1]];
    let down = [0.0, -1.0];
    [
        counter_run(
            "produce-wall",
            "rack",
            PRODUCE_WALL,
            [0.0, 14.0],
            [0.0, 1.0],
            [1.0, 0.0],
            (16, 3.875),
        ),
        counter_run(
            "bakery",
            "counter",
            BAKERY,
            at(2.0),
            [1.0, 0.0],
            down,
            (7, 4.0),
        ),
        counter_run(
            "meat",
            "counter",
            MEAT,
            at(34.0),
            [1.0, 0.0],
            down,
            (7, 4.0),
        ),
        counter_run(
            "deli",
            "counter",
            DELI,
            at(62.0),
            [1.0, 0.0],
            down,
            (3, 4.0),
        ),
        counter_run(
            "frozen",
            "freezer",
            FROZEN,
            at(78.0),
            [1.0, 0.0],
            down,
            (10, 4.0),
        ),
        counter_run(
            "dairy",
            "case",
            DAIRY,
            [w, 14.0],
            [0.0, 1.0],
            [-1.0, 0.0],
            (16, 4.0),
        ),
    ]
    .concat()
}

/// The produce islands, 3 columns × 6 rows, labels shuffled.
fn islands(rng: &mut impl Rng) -> Vec<WorldObject> {
    let mut labels = ISLANDS;
    shuffle(&mut labels, rng);
    let mut out = vec![];
    for (i, label) in labels.iter().enumerate() {
        let (col, row) = (i % 3, i / 3);
        let c = [
            8.0 + 8.0 * col as f64 + rng.random_range(-0.3..=0.3),
            20.0 + 10.0 * row as f64 + rng.random_range(-0.3..=0.3),
        ];
        out.push(object(
            format!("island-{i:02}"),
            "island",
            true,
            vec![labeled(
                label,
                rect([c[0] - 2.0, c[1] - 0.8], [c[0] + 2.0, c[1] + 0.8]),
            )],
        ));
    }
    out
}

fn unlabeled(id: String, kind: &str, ring: Vec<[f64; 2]>) -> WorldObject {
    object(
        id,
        kind,
        true,
        vec![Part {
            label: None,
            ring,
            lidar: LidarProfile::Solid,
        }],
    )
}

/// The front of the store: doors, checkouts, desks, cart corrals.
fn front() -> Vec<WorldObject> {
    let one = |id: &str, kind: &str, label: &str, min: [f64; 2], max: [f64; 2]| {
        object(id.into(), kind, true, vec![labeled(label, rect(min, max))])
    };
    let mut out = vec![
        one(
            "entrance",
            "door",
            "entrance",
            [ENTRANCE_X_M[0], -WALL_M],
            [ENTRANCE_X_M[1], 0.0],
        ),
        one(
            "exit",
            "door",
            "exit",
            [EXIT_X_M[0], -WALL_M],
            [EXIT_X_M[1], 0.0],
        ),
        one(
            "service-desk",
            "counter",
            "service desk",
            [4.0, 5.0],
            [12.0, 6.2],
        ),
        one(
            "pharmacy",
            "counter",
            "pharmacy",
            [108.0, 5.0],
            [116.0, 6.2],
        ),
        one(
            "bottle-return",
            "machine",
            "bottle return",
            [0.0, 2.0],
            [1.0, 5.0],
        ),
    ];
    for k in 0..CHECKOUTS {
        let x = 36.0 + 5.0 * k as f64;
        out.push(one(
            &format!("checkout-{k:02}"),
            "checkout",
            "checkout",
            [x - 0.5, 3.5],
            [x + 0.5, 8.0],
        ));
    }
    out.push(unlabeled(
        "carts-0".into(),
        "cart corral",
        rect([25.5, 1.0], [29.5, 2.2]),
    ));
    out.push(unlabeled(
        "carts-1".into(),
        "cart corral",
        rect([91.5, 1.0], [94.5, 2.2]),
    ));
    out
}

/// Pillars on a 12 m grid in the front alley, the cross-aisle and the back alley, where
/// they leave 1.2 m to every object already placed and to the walls.
fn pillars(objects: &[WorldObject]) -> Vec<WorldObject> {
    const HALF: f64 = 0.3;
    const CLEAR: f64 = 1.2;
    let boxes: Vec<Aabb> = objects
        .iter()
        .flat_map(|o| o.parts.iter().map(|p| Aabb::of_points(&p.ring)))
        .collect();
    let rows = [10.7, 0.5 * (BLOCKS[0][1] + BLOCKS[1][0]), 79.8];
    let mut out = vec![];
    for y in rows {
        for i in 1..10 {
            let x = 12.0 * i as f64;
            let r = HALF + CLEAR;
            let clear = boxes.iter().all(|b| {
                x + r <= b.min[0] || x - r >= b.max[0] || y + r <= b.min[1] || y - r >= b.max[1]
            });
            if clear && y - r >= 0.0 && y + r <= DEPTH_M {
                out.push(unlabeled(
                    format!("pillar-{}", out.len()),
                    "pillar",
                    rect([x - HALF, y - HALF], [x + HALF, y + HALF]),
                ));
            }
        }
    }
    out
}
