//! The thesis's pictures of chapter II (its "device plotting services"): the gradient-arrow
//! representation, and the region boundaries with point regions drawn as `+`.
//!
//! Both are drawn at `scale` screen pixels per image pixel. In the arrow picture each arrow is
//! a short stroke across the pixel edge, from the centre of the brighter pixel toward the
//! darker, with a head at the darker end. In the region picture each region is filled with
//! its mean intensity (lightened, so that lines stand out), region boundaries are black, and
//! point regions are red `+`s.

use crate::arrows::GradientArrows;
use crate::grouping::Grouping;
use image::{GrayImage, Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;
use protocol::{ArrowDirection, RegionNetwork, RegionType};

const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const RED: Rgb<u8> = Rgb([220, 30, 30]);

fn lighten(v: f32) -> u8 {
    (110.0 + v * 0.55).round().clamp(0.0, 255.0) as u8
}

/// The gradient-arrow representation of `image` (II B).
pub fn arrows_picture(image: &GrayImage, arrows: &GradientArrows, scale: u32) -> RgbImage {
    let s = scale.max(4);
    let (w, h) = (arrows.width as u32, arrows.height as u32);
    let mut out = RgbImage::from_fn(w * s, h * s, |x, y| {
        let v = lighten(image.get_pixel(x / s, y / s)[0] as f32);
        Rgb([v, v, v])
    });
    let half = s as f32 / 2.0;
    for y in 0..h {
        for x in 0..w {
            let cell = arrows.cell(x as usize, y as usize);
            let (cx, cy) = (x as f32 * s as f32 + half, y as f32 * s as f32 + half);
            // Draw each arrow once, from its brighter cell: the cell where it points out.
            for edge in ArrowDirection::ALL {
                if cell.0 & crate::arrows::ArrowCell::out_bit(edge) == 0 {
                    continue;
                }
                let (dy, dx) = edge.delta();
                let (ex, ey) = (
                    cx + dx as f32 * s as f32 * 0.9,
                    cy + dy as f32 * s as f32 * 0.9,
                );
                draw_line_segment_mut(&mut out, (cx, cy), (ex, ey), BLACK);
                // Arrowhead: two short strokes back from the tip.
                let head = s as f32 * 0.3;
                let (px, py) = (-(dy as f32), dx as f32);
                let (bx, by) = (ex - dx as f32 * head, ey - dy as f32 * head);
                draw_line_segment_mut(&mut out, (ex, ey), (bx + px * head, by + py * head), BLACK);
                draw_line_segment_mut(&mut out, (ex, ey), (bx - px * head, by - py * head), BLACK);
            }
        }
    }
    out
}

/// Region boundaries, with point regions as `+` (II C, "Pointless" region boundaries).
pub fn regions_picture(grouping: &Grouping, network: &RegionNetwork, scale: u32) -> RgbImage {
    let s = scale.max(3);
    let (w, h) = (grouping.width, grouping.height);
    let labels = &grouping.labels;
    let shade: Vec<u8> = network
        .regions
        .iter()
        .map(|r| lighten(r.intensity))
        .collect();
    let mut out = RgbImage::from_fn(w as u32 * s, h as u32 * s, |x, y| {
        let v = shade[labels[(y / s) as usize * w + (x / s) as usize] as usize];
        Rgb([v, v, v])
    });
    let (sw, sh) = (w as u32 * s, h as u32 * s);
    for y in 0..h {
        for x in 0..w {
            let l = labels[y * w + x];
            let (x0, y0) = (x as u32 * s, y as u32 * s);
            if x + 1 < w && labels[y * w + x + 1] != l {
                for k in 0..=s {
                    out.put_pixel((x0 + s).min(sw - 1), (y0 + k).min(sh - 1), BLACK);
                }
            }
            if y + 1 < h && labels[(y + 1) * w + x] != l {
                for k in 0..=s {
                    out.put_pixel((x0 + k).min(sw - 1), (y0 + s).min(sh - 1), BLACK);
                }
            }
        }
    }
    for region in &network.regions {
        if region.region_type != RegionType::Point {
            continue;
        }
        let (cx, cy) = (
            region.location.column * s + s / 2,
            region.location.line * s + s / 2,
        );
        let arm = (s / 2).max(1);
        for k in 0..=2 * arm {
            let (px, py) = ((cx + k).saturating_sub(arm), (cy + k).saturating_sub(arm));
            if px < sw {
                out.put_pixel(px, cy.min(sh - 1), RED);
            }
            if py < sh {
                out.put_pixel(cx.min(sw - 1), py, RED);
            }
        }
    }
    out
}
