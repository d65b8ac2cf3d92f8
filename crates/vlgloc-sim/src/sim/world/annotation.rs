//! Footprint annotations as a person would draw them from the true world, deliberately
//! imprecise.

use super::model::{Part, TrueWorld, part_id, ring_polygon};
use super::shapes::rect;
use crate::sim::noise::standard_normal;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use vlgloc_core::geometry::Aabb;
use vlgloc_core::map::{Footprint, FootprintMap};
use vlgloc_core::{Error, Result};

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::world::{Env, generate};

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
