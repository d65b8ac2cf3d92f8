//! The exact squared Euclidean distance transform of a cell mask (Felzenszwalb &
//! Huttenlocher), behind the scan likelihood field, CBGL's ray-marching field and the
//! simulator's path clearance.

/// Squared distance meaning "no obstacle".
pub const INF_CELLS2: f32 = f32::INFINITY;

/// Exact squared Euclidean distance transform (Felzenszwalb & Huttenlocher), in cells²:
/// for each cell, the squared distance between its centre and the nearest `is_obstacle`
/// cell centre; [`INF_CELLS2`] when there is no obstacle at all.
pub fn squared_distance_transform(
    width: usize,
    height: usize,
    is_obstacle: impl Fn(usize) -> bool,
) -> Vec<f32> {
    let mut f: Vec<f32> = (0..width * height)
        .map(|i| if is_obstacle(i) { 0.0 } else { INF_CELLS2 })
        .collect();
    let mut line = vec![0f32; width.max(height)];
    let mut out = vec![0f32; width.max(height)];
    let (mut v, mut z) = (
        vec![0usize; width.max(height)],
        vec![0f32; width.max(height) + 1],
    );
    for col in 0..width {
        for row in 0..height {
            line[row] = f[row * width + col];
        }
        edt_1d(&line[..height], &mut out[..height], &mut v, &mut z);
        for row in 0..height {
            f[row * width + col] = out[row];
        }
    }
    for row in 0..height {
        line[..width].copy_from_slice(&f[row * width..(row + 1) * width]);
        edt_1d(&line[..width], &mut out[..width], &mut v, &mut z);
        f[row * width..(row + 1) * width].copy_from_slice(&out[..width]);
    }
    f
}

/// 1-D lower envelope of the parabolas (q − p)² + f(p) over the finite samples p.
/// Infinite samples are skipped rather than carried, so no precision is lost to them.
fn edt_1d(f: &[f32], d: &mut [f32], v: &mut [usize], z: &mut [f32]) {
    let n = f.len();
    let finite = |p: usize| f[p] < INF_CELLS2;
    let Some(first) = (0..n).find(|&p| finite(p)) else {
        d.fill(INF_CELLS2);
        return;
    };
    let intersection = |p: usize, q: usize| {
        ((f[q] + (q * q) as f32) - (f[p] + (p * p) as f32)) / (2.0 * (q as f32 - p as f32))
    };
    let mut k = 0usize;
    v[0] = first;
    z[0] = f32::NEG_INFINITY;
    z[1] = f32::INFINITY;
    for q in (first + 1..n).filter(|&q| finite(q)) {
        let mut s = intersection(v[k], q);
        while s <= z[k] {
            k -= 1;
            s = intersection(v[k], q);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f32::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f32 {
            k += 1;
        }
        let dx = q as f32 - v[k] as f32;
        *dq = dx * dx + f[v[k]];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_transform_matches_brute_force() {
        let (w, h) = (23, 17);
        let obstacles: Vec<bool> = (0..w * h).map(|i| (i * 7919) % 13 == 0).collect();
        let d = squared_distance_transform(w, h, |i| obstacles[i]);
        for (i, di) in d.iter().enumerate() {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            let brute = (0..w * h)
                .filter(|&j| obstacles[j])
                .map(|j| {
                    let (ox, oy) = ((j % w) as i64, (j / w) as i64);
                    ((ox - x).pow(2) + (oy - y).pow(2)) as f32
                })
                .fold(f32::INFINITY, f32::min);
            assert_eq!(*di, brute, "cell {i}");
        }
    }
}
