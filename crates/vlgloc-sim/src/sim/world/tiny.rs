//! `tiny`: a 6 m × 4 m room with four labeled boxes `a` … `d`, for tests.

use super::catalog::Env;
use super::model::{TrueWorld, labeled, object};
use super::shapes::{outer_walls, rect};
use vlgloc_core::geometry::Aabb;

pub(super) fn tiny() -> TrueWorld {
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
