//! Reference visibility: exact ray casting against every boundary segment of the scene,
//! with parry2d's BVH over a single segment soup.

use super::scene::Scene;
use super::{HIT_NONE, HitCode, Visibility};
use parry2d::math::Vector;
use parry2d::query::{Ray, RayCast};
use parry2d::shape::Polyline;

/// One ray's exact result: what it hit and how far away.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayCastResult {
    pub hit: HitCode,
    /// Distance to the hit, or the max range when nothing was hit.
    pub distance_m: f32,
}

pub struct ExactVisibility {
    /// `None` when the scene has no segment at all.
    shape: Option<Polyline>,
    owners: Vec<HitCode>,
}

impl ExactVisibility {
    pub fn new(scene: &Scene) -> ExactVisibility {
        let mut vertices = Vec::with_capacity(scene.segments.len() * 2);
        let mut indices = Vec::with_capacity(scene.segments.len());
        let mut owners = Vec::with_capacity(scene.segments.len());
        for s in &scene.segments {
            let i = vertices.len() as u32;
            vertices.push(Vector::new(s.a[0] as f32, s.a[1] as f32));
            vertices.push(Vector::new(s.b[0] as f32, s.b[1] as f32));
            indices.push([i, i + 1]);
            owners.push(s.owner);
        }
        let shape = (!indices.is_empty()).then(|| Polyline::new(vertices, Some(indices)));
        ExactVisibility { shape, owners }
    }

    /// Heap bytes, approximately: two f32 vertices, an index pair and an owner per segment,
    /// and parry's bounding-volume tree (about one 64-byte node per segment).
    pub fn memory_bytes(&self) -> usize {
        self.owners.len() * (16 + 8 + std::mem::size_of::<HitCode>() + 64)
    }

    pub fn cast(&self, origin: [f32; 2], angle_rad: f32, max_range_m: f32) -> RayCastResult {
        let miss = RayCastResult {
            hit: HIT_NONE,
            distance_m: max_range_m,
        };
        let Some(shape) = &self.shape else {
            return miss;
        };
        let (s, c) = angle_rad.sin_cos();
        let ray = Ray::new(Vector::new(origin[0], origin[1]), Vector::new(c, s));
        match shape.cast_local_ray_and_get_normal(&ray, max_range_m, false) {
            Some(hit) => RayCastResult {
                hit: self.owners[hit.subshape as usize],
                distance_m: hit.time_of_impact,
            },
            None => miss,
        }
    }
}

impl Visibility for ExactVisibility {
    fn first_hit(&self, origin: [f32; 2], angle_rad: f32, max_range_m: f32) -> HitCode {
        self.cast(origin, angle_rad, max_range_m).hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{Footprint, FootprintMap, Polygon};

    #[test]
    fn nearest_boundary_wins_and_range_limits() {
        let map = FootprintMap::new(vec![
            Footprint::new("near", "a", Polygon::rectangle([2.0, -1.0], [3.0, 1.0])),
            Footprint::new("far", "b", Polygon::rectangle([5.0, -1.0], [6.0, 1.0])),
        ]);
        let v = ExactVisibility::new(&Scene::from_footprints(&map).unwrap());
        let r = v.cast([0.0, 0.0], 0.0, 10.0);
        assert_eq!(r.hit, 0);
        assert!((r.distance_m - 2.0).abs() < 1e-5);
        assert_eq!(v.cast([0.0, 0.0], 0.0, 1.5).hit, HIT_NONE);
        assert_eq!(v.cast([4.0, 0.0], 0.0, 10.0).hit, 1);
        assert_eq!(v.cast([0.0, 0.0], std::f32::consts::PI, 10.0).hit, HIT_NONE);
    }
}
