//! Scan conversion shared by the disparity map and the rendered views: triangles and line
//! segments onto a pixel grid whose pixel centres are at integer coordinates.
//!
//! A pixel is covered when its centre lies inside the triangle or on its edges (closed
//! triangles: neighbouring polygons that share an edge both cover it, and the depth test
//! decides). Callers receive barycentric weights, with which any quantity affine in screen
//! space — disparity, inverse depth — interpolates exactly.

/// Calls `plot(x, y, weights)` for every pixel centre of the `width`×`height` grid inside the
/// closed triangle `t` (screen coordinates).
pub fn triangle(
    width: u32,
    height: u32,
    t: [[f64; 2]; 3],
    mut plot: impl FnMut(u32, u32, [f64; 3]),
) {
    let [a, b, c] = t;
    let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    if !area.is_finite() || area.abs() < 1e-12 {
        return;
    }
    let lo = |i: usize| {
        t.iter()
            .map(|p| p[i])
            .fold(f64::INFINITY, f64::min)
            .ceil()
            .max(0.0)
    };
    let hi = |i: usize, n: u32| {
        t.iter()
            .map(|p| p[i])
            .fold(f64::NEG_INFINITY, f64::max)
            .floor()
            .min(n as f64 - 1.0)
    };
    let (x0, x1, y0, y1) = (lo(0), hi(0, width), lo(1), hi(1, height));
    if x0 > x1 || y0 > y1 {
        return;
    }
    let eps = 1e-9;
    for y in y0 as u32..=y1 as u32 {
        for x in x0 as u32..=x1 as u32 {
            let (px, py) = (x as f64, y as f64);
            let w0 = ((b[0] - px) * (c[1] - py) - (c[0] - px) * (b[1] - py)) / area;
            let w1 = ((c[0] - px) * (a[1] - py) - (a[0] - px) * (c[1] - py)) / area;
            let w2 = 1.0 - w0 - w1;
            if w0 >= -eps && w1 >= -eps && w2 >= -eps {
                plot(x, y, [w0, w1, w2]);
            }
        }
    }
}

/// Calls `plot(x, y, t)` for the pixels of the segment from `a` to `b` (t = 0 at `a`, 1 at
/// `b`), one per step of the longer axis.
pub fn segment(
    width: u32,
    height: u32,
    a: [f64; 2],
    b: [f64; 2],
    mut plot: impl FnMut(u32, u32, f64),
) {
    let steps = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil();
    if !steps.is_finite() || steps > 1e6 {
        return;
    }
    let n = steps as u32;
    for k in 0..=n {
        let t = if n == 0 { 0.0 } else { k as f64 / n as f64 };
        let (x, y) = (
            (a[0] + t * (b[0] - a[0])).round(),
            (a[1] + t * (b[1] - a[1])).round(),
        );
        if x >= 0.0 && y >= 0.0 && x < width as f64 && y < height as f64 {
            plot(x as u32, y as u32, t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_triangles_of_a_square_cover_it_closed() {
        let mut hits = vec![0u32; 100];
        let square = [[2.0, 2.0], [6.0, 2.0], [6.0, 5.0], [2.0, 5.0]];
        for t in [
            [square[0], square[1], square[2]],
            [square[0], square[2], square[3]],
        ] {
            triangle(10, 10, t, |x, y, _| hits[(y * 10 + x) as usize] += 1);
        }
        let covered = hits.iter().filter(|&&h| h > 0).count();
        assert_eq!(covered, 5 * 4);
    }

    #[test]
    fn weights_interpolate_an_affine_quantity() {
        let t = [[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]];
        let value = |p: [f64; 2]| 3.0 + 0.5 * p[0] - 0.25 * p[1];
        triangle(10, 10, t, |x, y, w| {
            let v: f64 = (0..3).map(|i| w[i] * value(t[i])).sum();
            assert!((v - value([x as f64, y as f64])).abs() < 1e-9);
        });
    }
}
