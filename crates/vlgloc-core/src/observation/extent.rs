//! Where in its camera's image a label was seen: a horizontal extent `[u0, u1]`, fractions of
//! the image width with 0 at the image's left edge (the counter-clockwise end of the field
//! of view) and 1 at its right edge. [`crate::likelihood::extent`] turns extents into the
//! bearings of the rig's rays.

use serde::{Deserialize, Serialize};

/// A horizontal extent `[u0, u1]` with 0 ≤ u0 ≤ u1 ≤ 1 (0 = the image's left edge, the
/// counter-clockwise end of the field of view). Written as a two-element array.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[f64; 2]", into = "[f64; 2]")]
pub struct Extent {
    pub u0: f64,
    pub u1: f64,
}

impl Extent {
    /// The extent `[u0, u1]`, or why it is not one: NaN or infinite ends, ends outside
    /// [0, 1], or u0 > u1.
    pub fn new(u0: f64, u1: f64) -> Result<Extent, String> {
        if !(u0.is_finite() && u1.is_finite()) {
            return Err(format!(
                "extent [{u0}, {u1}]: both ends must be finite numbers"
            ));
        }
        if !((0.0..=1.0).contains(&u0) && (0.0..=1.0).contains(&u1)) {
            return Err(format!(
                "extent [{u0}, {u1}]: both ends must lie in [0, 1] (fractions of the image width, 0 = left edge)"
            ));
        }
        if u0 > u1 {
            return Err(format!(
                "extent [{u0}, {u1}]: u0 must not exceed u1 (0 is the image's left edge)"
            ));
        }
        Ok(Extent { u0, u1 })
    }

    /// [`Extent::new`] for values that may be anything (e.g. built in code, not parsed).
    pub fn check(&self) -> Result<(), String> {
        Extent::new(self.u0, self.u1).map(|_| ())
    }

    /// The middle of the extent.
    pub fn centre(&self) -> f64 {
        0.5 * (self.u0 + self.u1)
    }

    pub fn width(&self) -> f64 {
        self.u1 - self.u0
    }
}

impl TryFrom<[f64; 2]> for Extent {
    type Error = String;
    fn try_from(v: [f64; 2]) -> Result<Extent, String> {
        Extent::new(v[0], v[1])
    }
}

impl From<Extent> for [f64; 2] {
    fn from(e: Extent) -> [f64; 2] {
        [e.u0, e.u1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_extents_say_why() {
        assert!(Extent::new(0.0, 1.0).is_ok());
        assert!(Extent::new(0.4, 0.4).is_ok());
        for (u0, u1, why) in [
            (f64::NAN, 0.5, "finite"),
            (-0.1, 0.5, "[0, 1]"),
            (0.2, 1.5, "[0, 1]"),
            (0.7, 0.2, "u0 must not exceed u1"),
        ] {
            let e = Extent::new(u0, u1).unwrap_err();
            assert!(e.contains(why), "{e}");
        }
        let e: Extent = serde_json::from_str("[0.25, 0.5]").unwrap();
        assert_eq!(serde_json::to_string(&e).unwrap(), "[0.25,0.5]");
        assert!(serde_json::from_str::<Extent>("[0.5, 0.25]").is_err());
    }
}
