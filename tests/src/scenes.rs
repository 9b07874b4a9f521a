//! Synthetic stereo scenes with exact ground truth (issue 6): a random-dot wedding cake, a
//! slanted plane, a random bar stereogram, and shaded ellipsoid "rocks" on a textured ground.
//!
//! Construction. The right image is the scene's texture as the right camera sees it,
//! R(x, y) = T(x, y); the left image samples it through the left-referenced disparity,
//! L(x, y) = T(x − D(x, y), y) (nearest pixel). A left pixel is occluded when the right pixel
//! it maps to shows a nearer surface (another left pixel with a larger disparity maps there),
//! or falls outside the right image. Everything is seeded: same arguments, same scene.

use image::{GrayImage, Luma};

pub struct Scene {
    pub name: &'static str,
    pub left: GrayImage,
    pub right: GrayImage,
    /// Left-referenced disparity, `None` where occluded.
    pub truth: Vec<Option<f32>>,
    pub max_disparity: u32,
}

/// A seeded generator (a 64-bit LCG's high bits).
pub(crate) struct Random(pub(crate) u64);

impl Random {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
}

/// A random-dot texture of `dot`×`dot` cells, `density` per cent dark.
pub(crate) fn dots(size: u32, dot: u32, density: u64, seed: u64) -> impl Fn(i64, i64) -> u8 {
    let mut r = Random(seed);
    let cells = (size / dot + 16) as i64;
    let texture: Vec<bool> = (0..cells * cells)
        .map(|_| r.next() % 100 < density)
        .collect();
    move |x, y| {
        let (cx, cy) = (
            (x.div_euclid(dot as i64)).rem_euclid(cells),
            (y.div_euclid(dot as i64)).rem_euclid(cells),
        );
        if texture[(cy * cells + cx) as usize] {
            40
        } else {
            210
        }
    }
}

fn render(
    name: &'static str,
    size: u32,
    max_disparity: u32,
    disparity: impl Fn(u32, u32) -> f32,
    texture: impl Fn(i64, i64, f32) -> u8,
) -> Scene {
    render_sized(name, (size, size), max_disparity, disparity, texture)
}

/// A `width`×`height` scene of a left-referenced `disparity` field and a `texture` (in the
/// right image's columns, given the disparity of the surface seen there).
pub(crate) fn render_sized(
    name: &'static str,
    (width, height): (u32, u32),
    max_disparity: u32,
    disparity: impl Fn(u32, u32) -> f32,
    texture: impl Fn(i64, i64, f32) -> u8,
) -> Scene {
    let d: Vec<f32> = (0..width * height)
        .map(|i| disparity(i % width, i / width))
        .collect();
    let right = GrayImage::from_fn(width, height, |x, y| {
        // The right camera's view: the nearest surface whose left pixel maps here.
        let mut best: Option<f32> = None;
        for xl in x..(x + max_disparity + 2).min(width) {
            let dl = d[(y * width + xl) as usize];
            if (xl as f32 - dl).round() as i64 == x as i64 && best.is_none_or(|b| dl > b) {
                best = Some(dl);
            }
        }
        Luma([texture(x as i64, y as i64, best.unwrap_or(0.0))])
    });
    let left = GrayImage::from_fn(width, height, |x, y| {
        let dl = d[(y * width + x) as usize];
        Luma([texture((x as f32 - dl).round() as i64, y as i64, dl)])
    });
    let mut truth = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        let row = &d[(y * width) as usize..((y + 1) * width) as usize];
        let mut nearest = vec![f32::NEG_INFINITY; width as usize];
        for (x, &dl) in row.iter().enumerate() {
            let xr = (x as f32 - dl).round() as i64;
            if xr >= 0 && xr < width as i64 {
                nearest[xr as usize] = nearest[xr as usize].max(dl);
            }
        }
        for (x, &dl) in row.iter().enumerate() {
            let xr = (x as f32 - dl).round() as i64;
            let visible = xr >= 0 && xr < width as i64 && dl >= nearest[xr as usize] - 0.5;
            truth.push(visible.then_some(dl));
        }
    }
    Scene {
        name,
        left,
        right,
        truth,
        max_disparity,
    }
}

/// Three tiers of a random-dot cake, each square nearer than the one below.
pub fn wedding_cake(size: u32, seed: u64) -> Scene {
    let t = dots(size, 2, 50, seed);
    let s = size as f32;
    render(
        "wedding cake",
        size,
        12,
        |x, y| {
            let r = (x as f32 - s / 2.0).abs().max((y as f32 - s / 2.0).abs());
            if r < s / 8.0 {
                9.0
            } else if r < s / 4.0 {
                6.0
            } else if r < 3.0 * s / 8.0 {
                4.0
            } else {
                2.0
            }
        },
        move |x, y, _| t(x, y),
    )
}

/// A random-dot plane slanted in depth: disparity from 2 on the west edge to 8 on the east.
pub fn slanted_plane(size: u32, seed: u64) -> Scene {
    let t = dots(size, 2, 50, seed);
    let s = size as f32;
    render(
        "slanted plane",
        size,
        10,
        |x, _| 2.0 + 6.0 * x as f32 / (s - 1.0),
        move |x, y, _| t(x, y),
    )
}

/// Julesz's random bar stereogram: vertical bars (each column dark or light, constant down the
/// image) with a raised square: the texture says nothing along a line's vertical, so only the
/// context of neighbouring matches can tell the bars apart.
pub fn random_bar(size: u32, seed: u64) -> Scene {
    let mut r = Random(seed);
    let columns: Vec<bool> = (0..size + 64).map(|_| r.next().is_multiple_of(2)).collect();
    let s = size as f32;
    render(
        "random bar",
        size,
        10,
        |x, y| {
            let inside =
                (x as f32 - s / 2.0).abs() < s / 4.0 && (y as f32 - s / 2.0).abs() < s / 4.0;
            if inside {
                6.0
            } else {
                2.0
            }
        },
        move |x, _, _| {
            if columns[(x + 32).clamp(0, columns.len() as i64 - 1) as usize] {
                50
            } else {
                200
            }
        },
    )
}

/// Shaded ellipsoid rocks on a textured ground plane that recedes toward the top of the image.
pub fn rocks(size: u32, seed: u64) -> Scene {
    let ground = dots(size, 3, 40, seed);
    let s = size as f32;
    // (centre x, centre y, radius x, radius y, disparity at the base, height in disparity)
    let rocks = [
        (0.3 * s, 0.65 * s, 0.14 * s, 0.1 * s, 3.0),
        (0.7 * s, 0.45 * s, 0.1 * s, 0.08 * s, 2.0),
    ];
    let ground_d = move |y: f32| 2.0 + 6.0 * y / s;
    let rock_at = move |x: f32, y: f32| {
        rocks.iter().find_map(|&(cx, cy, rx, ry, h)| {
            let (u, v) = ((x - cx) / rx, (y - cy) / ry);
            let q = 1.0 - u * u - v * v;
            (q > 0.0).then(|| (ground_d(cy + ry) + h * q.sqrt(), u, v, q.sqrt()))
        })
    };
    render(
        "rocks",
        size,
        14,
        move |x, y| rock_at(x as f32, y as f32).map_or(ground_d(y as f32), |r| r.0),
        move |x, y, d| {
            // Rocks: Lambertian shading of the ellipsoid's normal, light from the upper left.
            let xl = x as f32 + d;
            match rock_at(xl, y as f32) {
                Some((_, u, v, w)) => {
                    let n = (u * u + v * v + w * w).sqrt();
                    let lambert = ((-0.5 * u - 0.5 * v + 0.7 * w) / n).max(0.0);
                    (60.0 + 170.0 * lambert) as u8
                }
                None => ground(x, y),
            }
        },
    )
}

impl Scene {
    /// (share of non-occluded pixels with a disparity, share within 1 px of the truth).
    pub fn score(&self, disparity: &[f32]) -> (f64, f64) {
        let (mut total, mut dense, mut good) = (0u64, 0u64, 0u64);
        for (e, t) in disparity.iter().zip(&self.truth) {
            let Some(t) = t else { continue };
            total += 1;
            if e.is_finite() {
                dense += 1;
                good += ((e - t).abs() <= 1.0) as u64;
            }
        }
        (
            dense as f64 / total.max(1) as f64,
            good as f64 / total.max(1) as f64,
        )
    }
}
