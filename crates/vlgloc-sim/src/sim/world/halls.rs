//! The uniform-geometry halls `ug-ua` and `ug-da`: 28 m × 28 m, 0.2 m outer walls, 7 × 7
//! identical columns on a 4 m grid (all `column`) or 5 × 5 identical bookshelves on a
//! 5.25 m grid (each its own letter `A` … `Y`).

use super::catalog::Env;
use super::model::{TrueWorld, labeled, object};
use super::shapes::{outer_walls, rect};
use vlgloc_core::geometry::Aabb;

/// The hall of `env` with `kind` `column` or `bookshelf`.
pub(super) fn hall(env: Env, kind: &str) -> TrueWorld {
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
