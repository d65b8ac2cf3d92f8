//! Ray codes and the rig's rays: what one ray hits (a footprint index, a wall, nothing) and
//! every camera's ray yaws, also as fixed-point turns for the table.

use crate::geometry::Pose2f;
use crate::map::FootprintIndex;
use crate::rig::Rig;

/// What one ray hits, encoded for hot loops: a footprint index, [`HIT_WALL`] or [`HIT_NONE`].
/// Codes use 15 bits, leaving the high bit free for the table's flags.
pub type HitCode = u16;
pub const HIT_NONE: HitCode = 0x7FFF;
pub const HIT_WALL: HitCode = 0x7FFE;
/// The largest number of footprints a map may have (indices must stay below the codes above).
pub const MAX_FOOTPRINTS: usize = HIT_WALL as usize;

/// What one ray sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", content = "footprint", rename_all = "lowercase")]
pub enum RayHit {
    Nothing,
    Wall,
    Footprint(u16),
}

impl RayHit {
    pub fn from_code(code: HitCode) -> RayHit {
        match code {
            HIT_NONE => RayHit::Nothing,
            HIT_WALL => RayHit::Wall,
            i => RayHit::Footprint(i),
        }
    }

    pub fn footprint(self) -> Option<FootprintIndex> {
        match self {
            RayHit::Footprint(i) => Some(FootprintIndex(i)),
            _ => None,
        }
    }
}

/// A camera's rays in the robot frame, precomputed for scoring.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraRays {
    pub offset_m: [f32; 2],
    /// Ray yaws relative to the robot heading, radians.
    pub yaws_rad: Vec<f32>,
    /// Each yaw as a fraction of a turn in units of 2⁻³² ([`angle_to_turns`]), so angle sums
    /// wrap for free in integer arithmetic.
    pub yaw_turns: Vec<u32>,
    pub max_range_m: f32,
}

impl CameraRays {
    pub fn new(offset_m: [f32; 2], yaws_rad: Vec<f32>, max_range_m: f32) -> CameraRays {
        let yaw_turns = yaws_rad.iter().map(|&y| angle_to_turns(y as f64)).collect();
        CameraRays {
            offset_m,
            yaws_rad,
            yaw_turns,
            max_range_m,
        }
    }

    pub fn origin(&self, pose: Pose2f) -> [f32; 2] {
        if self.offset_m == [0.0, 0.0] {
            return [pose.x, pose.y];
        }
        let (s, c) = pose.theta.sin_cos();
        [
            pose.x + c * self.offset_m[0] - s * self.offset_m[1],
            pose.y + s * self.offset_m[0] + c * self.offset_m[1],
        ]
    }
}

/// An angle as a fraction of a turn in units of 2⁻³², wrapped: 0 is 0 rad, 2³¹ is π.
#[inline]
pub fn angle_to_turns(angle_rad: f64) -> u32 {
    const TURNS_PER_RAD: f64 = 4_294_967_296.0 / std::f64::consts::TAU;
    (angle_rad * TURNS_PER_RAD).round() as i64 as u32
}

/// (cos, sin) of an angle given in turns (2⁻³²), without calling into libm: a 1024-entry
/// table plus a third-order correction, accurate to f32 rounding.
#[inline]
pub fn turns_to_dir(turns: u32) -> [f32; 2] {
    const COARSE_BITS: u32 = 10;
    static COARSE: std::sync::LazyLock<Vec<[f64; 2]>> = std::sync::LazyLock::new(|| {
        (0..1u32 << COARSE_BITS)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / (1u32 << COARSE_BITS) as f64;
                [a.cos(), a.sin()]
            })
            .collect()
    });
    let [c0, s0] = COARSE[(turns >> (32 - COARSE_BITS)) as usize];
    const RAD_PER_TURN: f64 = std::f64::consts::TAU / 4_294_967_296.0;
    let d = (turns & ((1 << (32 - COARSE_BITS)) - 1)) as f64 * RAD_PER_TURN;
    // |d| < 2π/1024: the dropped terms are below 1e-10.
    let (cd, sd) = (1.0 - d * d * 0.5, d - d * d * d / 6.0);
    [(c0 * cd - s0 * sd) as f32, (s0 * cd + c0 * sd) as f32]
}

/// The rig's rays, one [`CameraRays`] per camera in rig order.
#[derive(Clone, Debug, PartialEq)]
pub struct RigRays {
    pub cameras: Vec<CameraRays>,
}

impl From<&Rig> for RigRays {
    fn from(rig: &Rig) -> Self {
        RigRays {
            cameras: rig
                .cameras
                .iter()
                .map(|c| {
                    CameraRays::new(
                        [c.offset_m[0] as f32, c.offset_m[1] as f32],
                        // Wrapped to (−π, π] so hot loops can assume a bounded yaw.
                        c.ray_yaws_rad()
                            .into_iter()
                            .map(|y| crate::geometry::wrap_angle(y) as f32)
                            .collect(),
                        c.max_range_m as f32,
                    )
                })
                .collect(),
        }
    }
}

impl RigRays {
    pub fn total_rays(&self) -> usize {
        self.cameras.iter().map(|c| c.yaws_rad.len()).sum()
    }

    /// Split a rig-ordered slice of per-ray values into one slice per camera.
    pub fn per_camera<'a, T>(&'a self, values: &'a [T]) -> impl Iterator<Item = &'a [T]> + 'a {
        let mut start = 0;
        self.cameras.iter().map(move |c| {
            let s = &values[start..start + c.yaws_rad.len()];
            start += c.yaws_rad.len();
            s
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_round_trip_to_directions() {
        for i in 0..10_000 {
            let a = -7.0 + i as f64 * 14.0 / 10_000.0;
            let [c, s] = turns_to_dir(angle_to_turns(a));
            let err = (c as f64 - a.cos()).abs().max((s as f64 - a.sin()).abs());
            assert!(err < 2e-7, "{a}: {err}");
        }
        assert_eq!(angle_to_turns(std::f64::consts::PI), 1 << 31);
        assert_eq!(angle_to_turns(-std::f64::consts::FRAC_PI_2), 3 << 30);
    }
}
