//! The thesis's fusion plots (III E, "Sample 1-to-1 matches", "Sample matches"): the two
//! images side by side with their region boundaries, and each match drawn as a dotted link
//! from its left features to its right features (every left part to every right part, so a
//! many-to-many match shows as a fan). Each match has its own colour.

use crate::control::Fusion;
use crate::view::View;
use image::{Rgb, RgbImage};

const GAP: u32 = 8;

fn colour(k: usize) -> Rgb<u8> {
    // A fixed sequence of well-separated hues.
    let h = (k as f32 * 0.618_034) % 1.0;
    let (r, g, b) = hsv(h, 0.85, 0.9);
    Rgb([r, g, b])
}

fn hsv(h: f32, s: f32, v: f32) -> (u8, u8, u8) {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let (r, g, b) = match i as i32 % 6 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    ((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

/// The centroid of a region, in image pixels.
fn centroid(view: &View, r: u32) -> (f32, f32) {
    let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0.0f64);
    for iv in view.network.intervals_of(r as usize) {
        let len = iv.len() as f64;
        sx += len * (iv.start as f64 + iv.end as f64) / 2.0;
        sy += len * iv.line as f64;
        n += len;
    }
    ((sx / n) as f32, (sy / n) as f32)
}

/// The fusion plot of `fusion` at `scale` screen pixels per image pixel.
pub fn fusion_picture(left: &View, right: &View, fusion: &Fusion, scale: u32) -> RgbImage {
    let s = scale.max(2);
    let (w, h) = (left.width(), left.height());
    let (wr, hr) = (right.width(), right.height());
    let mut out = RgbImage::from_pixel((w + wr) * s + GAP, h.max(hr) * s, Rgb([255, 255, 255]));
    for (view, x0) in [(left, 0), (right, w * s + GAP)] {
        let net = view.network;
        for y in 0..view.height() * s {
            for x in 0..view.width() * s {
                let (ix, iy) = (x / s, y / s);
                let v = match &net.intensity_image {
                    Some(image) => image[(iy * view.width() + ix) as usize] as f32,
                    None => {
                        view.region(view.region_at(iy as i64, ix as i64).expect("inside"))
                            .intensity
                    }
                };
                let v = (120.0 + v * 0.5) as u8;
                let label = view.region_at(iy as i64, ix as i64);
                let edge = (x % s == s - 1
                    && view
                        .region_at(iy as i64, ix as i64 + 1)
                        .is_some_and(|q| Some(q) != label))
                    || (y % s == s - 1
                        && view
                            .region_at(iy as i64 + 1, ix as i64)
                            .is_some_and(|q| Some(q) != label));
                out.put_pixel(
                    x0 + x,
                    y,
                    if edge { Rgb([0, 0, 0]) } else { Rgb([v, v, v]) },
                );
            }
        }
    }
    let offset = (w * s + GAP) as f32;
    let half = s as f32 / 2.0;
    for (k, st) in fusion.steregions.iter().enumerate() {
        let c = colour(k);
        for &l in &st.left_parts {
            let (lx, ly) = centroid(left, l);
            for &r in &st.right_parts {
                let (rx, ry) = centroid(right, r);
                let (ax, ay) = (lx * s as f32 + half, ly * s as f32 + half);
                let (bx, by) = (offset + rx * s as f32 + half, ry * s as f32 + half);
                // Dotted: every other stretch of three screen pixels.
                let steps = ((bx - ax).hypot(by - ay) / 1.0).ceil().max(1.0) as u32;
                for t in 0..=steps {
                    if (t / 3) % 2 == 1 {
                        continue;
                    }
                    let f = t as f32 / steps as f32;
                    let (px, py) = (ax + f * (bx - ax), ay + f * (by - ay));
                    if px >= 0.0
                        && py >= 0.0
                        && (px as u32) < out.width()
                        && (py as u32) < out.height()
                    {
                        out.put_pixel(px as u32, py as u32, c);
                    }
                }
            }
        }
    }
    out
}
