//! The visibility table's cell size for a dataset's free area, shared by the evaluation
//! (`run`) and tracking (`drives`) from below both.

/// Table cell size for a free area: 2.5 cm up to about 60 m², then coarser so the table
/// stays near 100,000 cells (a 750 m² hall gets about 9 cm).
pub fn auto_table_cell_m(free_area_m2: f64) -> f64 {
    let c = (free_area_m2 / 1e5).sqrt().max(0.025);
    (c * 200.0).round() / 200.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cell_grows_with_the_free_area() {
        assert_eq!(auto_table_cell_m(50.0), 0.025);
        assert!((auto_table_cell_m(766.0) - 0.09).abs() < 1e-9);
    }
}
