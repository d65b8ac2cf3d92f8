//! Whether a ring is a usable polygon boundary: at least three distinct points, non-zero
//! area, and no self-intersection, checked in O(n log n) by a Shamos–Hoey sweep with exact
//! orientation predicates (`robust`), so that a 65,000-vertex footprint validates in
//! milliseconds and no input can make validation quadratic.

use robust::{Coord, orient2d};
use std::cmp::Ordering;
use std::collections::BTreeSet;

/// A usable ring (open, without consecutive duplicates): ≥ 3 distinct points, non-zero
/// area, no self-intersection. Errors start with a verb phrase: "ring 0 `<error>`".
pub fn validate_ring(ring: &[[f64; 2]]) -> Result<(), String> {
    let distinct = count_distinct(ring);
    if distinct < 3 {
        return Err(format!(
            "has {distinct} distinct points, a polygon needs at least 3"
        ));
    }
    let scale = ring_scale(ring);
    let zero_area = super::footprints::signed_area(ring).abs() <= 1e-12 * scale * scale;
    if zero_area && all_collinear(ring, scale) {
        return Err("has zero area: its points are collinear".into());
    }
    if let Some((i, j)) = self_intersection(ring) {
        let n = ring.len();
        let edge = |k: usize| {
            format!(
                "({}, {}) → ({}, {})",
                ring[k][0],
                ring[k][1],
                ring[(k + 1) % n][0],
                ring[(k + 1) % n][1]
            )
        };
        return Err(format!(
            "self-intersects: edge {i} {} meets edge {j} {}",
            edge(i),
            edge(j)
        ));
    }
    if zero_area {
        return Err("has zero area".into());
    }
    Ok(())
}

fn count_distinct(ring: &[[f64; 2]]) -> usize {
    // `+ 0.0` turns −0 into +0 so that the two sort together.
    let mut points: Vec<[f64; 2]> = ring.iter().map(|p| [p[0] + 0.0, p[1] + 0.0]).collect();
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    points.len()
}

/// The larger side of the ring's bounding box, for relative tolerances.
fn ring_scale(ring: &[[f64; 2]]) -> f64 {
    let mut min = [f64::INFINITY; 2];
    let mut max = [f64::NEG_INFINITY; 2];
    for p in ring {
        for k in 0..2 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    (max[0] - min[0]).max(max[1] - min[1])
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn all_collinear(ring: &[[f64; 2]], scale: f64) -> bool {
    let origin = ring[0];
    let far = ring
        .iter()
        .copied()
        .max_by(|a, b| dist2(origin, *a).total_cmp(&dist2(origin, *b)))
        .expect("non-empty ring");
    let length = dist2(origin, far).sqrt();
    ring.iter()
        .all(|&p| cross(origin, far, p).abs() <= 1e-12 * length * scale)
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// The sign of the exact orientation of `c` relative to the directed line `a → b`:
/// positive when `c` is to the left (counter-clockwise).
fn orientation(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Ordering {
    let o = orient2d(
        Coord { x: a[0], y: a[1] },
        Coord { x: b[0], y: b[1] },
        Coord { x: c[0], y: c[1] },
    );
    o.partial_cmp(&0.0).unwrap_or(Ordering::Equal)
}

/// Whether closed segments `ab` and `cd` share any point (touching and collinear overlap
/// included), decided exactly.
pub fn segments_intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    use Ordering::*;
    let (d1, d2) = (orientation(a, b, c), orientation(a, b, d));
    let (d3, d4) = (orientation(c, d, a), orientation(c, d, b));
    let opposite = |x: Ordering, y: Ordering| matches!((x, y), (Less, Greater) | (Greater, Less));
    if opposite(d1, d2) && opposite(d3, d4) {
        return true;
    }
    (d1 == Equal && on_segment(a, b, c))
        || (d2 == Equal && on_segment(a, b, d))
        || (d3 == Equal && on_segment(c, d, a))
        || (d4 == Equal && on_segment(c, d, b))
}

/// For `p` collinear with `ab`: whether it lies within the segment's bounding box.
fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// A pair of edges (edge k runs from point k to point k+1) that meet, as (lower, higher)
/// index. Adjacent edges share a vertex by construction and only count when one folds
/// back over the other (a spike); those are found in one pass, every other pair by the
/// sweep.
pub fn self_intersection(ring: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = ring.len();
    for i in 0..n {
        // The spike test for the adjacent pair (i, i+1): a→b→c turning back by 180°.
        let (a, b, c) = (ring[i], ring[(i + 1) % n], ring[(i + 2) % n]);
        let back = (a[0] - b[0]) * (c[0] - b[0]) + (a[1] - b[1]) * (c[1] - b[1]);
        if orientation(a, b, c) == Ordering::Equal && back > 0.0 {
            let j = (i + 1) % n;
            return Some((i.min(j), i.max(j)));
        }
    }
    sweep(ring)
}

/// Lexicographic order of points: x, then y (a sweep line turned by an infinitesimal angle,
/// so vertical edges need no special case).
fn lex(a: [f64; 2], b: [f64; 2]) -> Ordering {
    a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1]))
}

/// An edge in the sweep's status structure, left (lexicographically smaller) end first.
/// Its order is the vertical order at the later of two left ends, decided exactly; it is
/// a consistent total order of the active edges as long as none of them cross left of the
/// sweep line, which holds because the sweep stops at the first intersection.
#[derive(Clone, Copy, Debug)]
struct Active {
    left: [f64; 2],
    right: [f64; 2],
    edge: usize,
}

impl Active {
    /// `self` compared with `other` whose left end is not before `self`'s.
    fn cmp_later(&self, other: &Active) -> Ordering {
        match orientation(self.left, self.right, other.left) {
            // `other` starts above `self`.
            Ordering::Greater => Ordering::Less,
            Ordering::Less => Ordering::Greater,
            Ordering::Equal => match orientation(self.left, self.right, other.right) {
                Ordering::Greater => Ordering::Less,
                Ordering::Less => Ordering::Greater,
                Ordering::Equal => self.edge.cmp(&other.edge),
            },
        }
    }
}

impl PartialEq for Active {
    fn eq(&self, other: &Active) -> bool {
        self.edge == other.edge
    }
}

impl Eq for Active {}

impl PartialOrd for Active {
    fn partial_cmp(&self, other: &Active) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Active {
    fn cmp(&self, other: &Active) -> Ordering {
        if self.edge == other.edge {
            Ordering::Equal
        } else if lex(self.left, other.left) != Ordering::Greater {
            self.cmp_later(other)
        } else {
            other.cmp_later(self).reverse()
        }
    }
}

/// Shamos–Hoey: sweep the edge end points in lexicographic order, keeping the edges that
/// span the sweep line ordered; only neighbours in that order can meet first. At one
/// point, edges starting there are inserted before edges ending there are removed, so
/// that two edges meeting at a shared end point are compared.
fn sweep(ring: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = ring.len();
    let edges: Vec<Active> = (0..n)
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            let (left, right) = if lex(a, b) == Ordering::Greater {
                (b, a)
            } else {
                (a, b)
            };
            Active {
                left,
                right,
                edge: i,
            }
        })
        .collect();
    // (point, 0 = insert / 1 = remove, edge)
    let mut events: Vec<([f64; 2], u8, usize)> = Vec::with_capacity(2 * n);
    for e in &edges {
        events.push((e.left, 0, e.edge));
        events.push((e.right, 1, e.edge));
    }
    events.sort_by(|a, b| lex(a.0, b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let adjacent = |i: usize, j: usize| (i + 1) % n == j || (j + 1) % n == i;
    let meet = |a: &Active, b: &Active| {
        (!adjacent(a.edge, b.edge) && segments_intersect(a.left, a.right, b.left, b.right))
            .then(|| (a.edge.min(b.edge), a.edge.max(b.edge)))
    };
    let mut status: BTreeSet<Active> = BTreeSet::new();
    for (_, kind, edge) in events {
        let e = edges[edge];
        if kind == 0 {
            let below = status.range(..e).next_back().copied();
            let above = status.range(e..).next().copied();
            for other in below.iter().chain(above.iter()) {
                if let Some(hit) = meet(&e, other) {
                    return Some(hit);
                }
            }
            status.insert(e);
        } else {
            let below = status.range(..e).next_back().copied();
            let above = status.range(e..).find(|a| a.edge != edge).copied();
            if !status.remove(&e) {
                // Cannot happen with exact predicates; never trust a broken order.
                return brute_force(ring);
            }
            if let (Some(b), Some(a)) = (below, above)
                && let Some(hit) = meet(&b, &a)
            {
                return Some(hit);
            }
        }
    }
    None
}

/// Every pair of non-adjacent edges, O(n²): the reference the sweep is tested against.
pub fn brute_force(ring: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = ring.len();
    let edge = |k: usize| (ring[k], ring[(k + 1) % n]);
    for i in 0..n {
        let (a, b) = edge(i);
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            let (c, d) = edge(j);
            if segments_intersect(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_intersection_cases() {
        assert!(segments_intersect(
            [0.0, 0.0],
            [2.0, 2.0],
            [0.0, 2.0],
            [2.0, 0.0]
        ));
        assert!(segments_intersect(
            [0.0, 0.0],
            [2.0, 0.0],
            [1.0, 0.0],
            [3.0, 0.0]
        ));
        assert!(segments_intersect(
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 0.0],
            [3.0, 1.0]
        ));
        assert!(!segments_intersect(
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [3.0, 0.0]
        ));
        assert!(!segments_intersect(
            [0.0, 0.0],
            [1.0, 1.0],
            [1.0, 0.0],
            [2.0, -1.0]
        ));
    }

    /// A tiny deterministic generator, so the comparison runs without extra crates.
    fn lcg(seed: &mut u64) -> u64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *seed >> 33
    }

    #[test]
    fn the_sweep_agrees_with_every_pair_on_degenerate_rings() {
        // Small integer grids make touching vertices, collinear edges, vertical edges and
        // repeated points common.
        let mut seed = 7;
        let mut found = 0;
        for case in 0..20_000 {
            let n = 3 + (lcg(&mut seed) % 8) as usize;
            let side = 2 + (case % 4) as u64;
            let mut ring: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    [
                        (lcg(&mut seed) % side) as f64,
                        (lcg(&mut seed) % side) as f64,
                    ]
                })
                .collect();
            ring.dedup();
            while ring.len() > 1 && ring.first() == ring.last() {
                ring.pop();
            }
            if ring.len() < 3 {
                continue;
            }
            let fast = self_intersection(&ring).is_some();
            let n = ring.len();
            let spike = (0..n).any(|i| {
                let (a, b, c) = (ring[i], ring[(i + 1) % n], ring[(i + 2) % n]);
                let back = (a[0] - b[0]) * (c[0] - b[0]) + (a[1] - b[1]) * (c[1] - b[1]);
                cross(a, b, c) == 0.0 && back > 0.0
            });
            let slow = spike || brute_force(&ring).is_some();
            assert_eq!(fast, slow, "{ring:?}");
            found += usize::from(slow);
        }
        assert!(found > 1000, "the cases exercise intersections ({found})");
    }

    #[test]
    fn a_large_ring_validates_fast() {
        let n = 200_000;
        let ring: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                // A star: long edges whose boxes overlap, the case an R-tree would not save.
                let r = if i % 2 == 0 { 10.0 } else { 0.5 };
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let t = std::time::Instant::now();
        assert_eq!(validate_ring(&ring), Ok(()));
        assert!(t.elapsed().as_secs_f64() < 10.0, "{:?}", t.elapsed());
    }
}
