//! The distinct-geometry floors `dg-ua` (an office) and `dg-da` (a loft): 18 m × 12 m open
//! plan, two short partitions, furniture placed irregularly by rejection sampling from a
//! layout seed.

use super::catalog::Env;
use super::model::{LidarProfile, TrueWorld, WorldObject, labeled, object};
use super::shapes::{l_shape, oriented_rect, outer_walls, rect, round};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};
use vlgloc_core::geometry::Aabb;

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
pub(super) fn offices(seed: u64) -> TrueWorld {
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
pub(super) fn apartment(seed: u64) -> TrueWorld {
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

/// Furniture the LiDAR sees only the legs of.
fn on_legs(label: &str) -> bool {
    ["chair", "table", "desk"]
        .iter()
        .any(|k| label.ends_with(k))
        || label == "ironing board"
}
