//! Bresenham lines between grid cells, for mapping with known poses (a beam lowers the
//! log-odds of the cells it crosses and raises its end cell's, `dataset::carmen`).

/// Visit the cells of the Bresenham line from cell `a` to cell `b` (both included) in
/// order, as `visit(col, row, is_last)`. Cells may lie outside any grid; the caller bounds
/// them.
pub fn bresenham(a: (i64, i64), b: (i64, i64), mut visit: impl FnMut(i64, i64, bool)) {
    let (mut x, mut y) = a;
    let dx = (b.0 - a.0).abs();
    let dy = -(b.1 - a.1).abs();
    let sx = if a.0 < b.0 { 1 } else { -1 };
    let sy = if a.1 < b.1 { 1 } else { -1 };
    let mut err = dx + dy;
    loop {
        let last = x == b.0 && y == b.1;
        visit(x, y, last);
        if last {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(a: (i64, i64), b: (i64, i64)) -> Vec<(i64, i64, bool)> {
        let mut out = vec![];
        bresenham(a, b, |c, r, last| out.push((c, r, last)));
        out
    }

    #[test]
    fn lines_visit_every_step_and_end_at_b() {
        assert_eq!(line((2, 3), (2, 3)), [(2, 3, true)]);
        assert_eq!(
            line((0, 0), (3, 1)),
            [(0, 0, false), (1, 0, false), (2, 1, false), (3, 1, true)]
        );
        assert_eq!(
            line((1, 1), (-1, -2)),
            [(1, 1, false), (0, 0, false), (0, -1, false), (-1, -2, true)]
        );
    }
}
