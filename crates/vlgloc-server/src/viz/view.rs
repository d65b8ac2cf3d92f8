//! The map frame in Rerun's 2-D views.

/// Map-frame metres (y up) to Rerun 2-D view coordinates (y down). The only y flip.
#[inline]
pub fn to_view(p: [f64; 2]) -> [f32; 2] {
    [p[0] as f32, -(p[1] as f32)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_flips_y_only() {
        assert_eq!(to_view([1.5, 2.0]), [1.5, -2.0]);
    }
}
