//! Stereo movies to measure a movie's latency, throughput and accuracy on (issue 15, item 4).
//!
//! - [`synthetic`]: the rig moving sideways past a textured ground with shaded rocks and a near
//!   post that crosses the view, with exact ground truth per frame. Construction: the scene is
//!   fixed in the world and the rig moves `step` baselines to the right per frame, so a surface
//!   of disparity d moves d·step pixels to the left between frames (motion parallax: the post,
//!   nearest, fastest). Each frame is rendered as [`crate::scenes`] renders a scene (the left
//!   image samples the right through the disparity field), so its truth is exact by
//!   construction; textures are attached to the world (a surface's texture column is its right
//!   image column plus d times the rig's offset in baselines).
//! - [`sliding`]: a real pair (Middlebury's layout) seen through a window that slides across
//!   it, with the window of the ground truth.
//!
//! Everything is seeded: same arguments, same movie.

use crate::scenes::{dots, render_sized, Random, Scene};
use image::GrayImage;

/// One frame of a movie: both images and the left-referenced truth (`None`: occluded or
/// unknown).
pub struct Frame {
    pub left: GrayImage,
    pub right: GrayImage,
    pub truth: Vec<Option<f32>>,
}

impl From<Scene> for Frame {
    fn from(s: Scene) -> Frame {
        Frame {
            left: s.left,
            right: s.right,
            truth: s.truth,
        }
    }
}

/// A rock: an ellipsoid standing on the ground, in the left image of frame 0.
#[derive(Debug, Clone, Copy)]
struct Rock {
    cx: f32,
    /// The line of its base (where it meets the ground).
    base: f32,
    rx: f32,
    ry: f32,
    /// Its height above the ground, in disparity.
    relief: f32,
}

/// The synthetic movie's largest disparity (the post's).
pub const SYNTHETIC_MAX_DISPARITY: u32 = 40;

/// `frames` frames of `width`×`height` of the rig moving `step` baselines per frame past a
/// ground (disparity 4 at the top line to 24 at the bottom), rocks on it, and a post
/// (disparity 36) that crosses the view, seeded by `seed`.
pub fn synthetic(width: u32, height: u32, frames: u32, step: f32, seed: u64) -> Vec<Frame> {
    let (w, h) = (width as f32, height as f32);
    let ground_d = move |y: f32| 4.0 + 20.0 * y / (h - 1.0).max(1.0);
    let mut r = Random(seed ^ 0x005e_ed0f_0dd5);
    let mut unit = move || (r.next() % 10_000) as f32 / 10_000.0;
    // Rocks spread over the width the movie travels: the nearer ones leave sooner.
    let travel = step * frames as f32 * 24.0;
    let rocks: Vec<Rock> = (0..7)
        .map(|_| {
            let base = h * (0.45 + 0.5 * unit());
            let rx = w * (0.05 + 0.07 * unit());
            Rock {
                cx: (w + travel) * unit(),
                base,
                rx,
                ry: rx * (0.5 + 0.4 * unit()),
                relief: 2.0 + 4.0 * unit(),
            }
        })
        .collect();
    let post = (w * 0.9, w * 0.06, 36.0f32);
    let ground = dots(2 * width + travel as u32 + 64, 3, 40, seed);
    let post_texture = dots(2 * height + 64, 2, 50, seed.wrapping_add(1));
    (0..frames)
        .map(|k| {
            let offset = k as f32 * step;
            // What the left image shows at (x, y) of this frame: (disparity, surface).
            let surface = |x: f32, y: f32| -> (f32, Surface) {
                let px = post.0 - offset * post.2;
                if x >= px && x < px + post.1 {
                    return (post.2, Surface::Post(x - px));
                }
                let mut best: Option<(f32, Surface)> = None;
                for rock in &rocks {
                    let d0 = ground_d(rock.base);
                    let cx = rock.cx - offset * d0;
                    let cy = rock.base - rock.ry;
                    let (u, v) = ((x - cx) / rock.rx, (y - cy) / rock.ry);
                    let q = 1.0 - u * u - v * v;
                    if q > 0.0 {
                        let d = d0 + rock.relief * q.sqrt();
                        if best.is_none_or(|(b, _)| d > b) {
                            best = Some((d, Surface::Rock(u, v, q.sqrt())));
                        }
                    }
                }
                best.unwrap_or((ground_d(y), Surface::Ground))
            };
            render_sized(
                "movie",
                (width, height),
                SYNTHETIC_MAX_DISPARITY,
                |x, y| surface(x as f32, y as f32).0,
                |x, y, d| match surface(x as f32 + d, y as f32).1 {
                    // The post darker than the ground, so that a person sees it cross.
                    Surface::Post(along) => post_texture(along as i64, y) / 2 + 10,
                    Surface::Rock(u, v, w) => {
                        // Lambertian shading, light from the upper left, and a faint grain
                        // attached to the rock.
                        let n = (u * u + v * v + w * w).sqrt();
                        let lambert = ((-0.5 * u - 0.5 * v + 0.7 * w) / n).max(0.0);
                        let grain = ground((x as f32 + offset * d) as i64 + 7, y + 11) / 10;
                        (40.0 + 170.0 * lambert) as u8 + grain
                    }
                    Surface::Ground => ground((x as f32 + offset * d).round() as i64 + 32, y),
                },
            )
            .into()
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
enum Surface {
    Ground,
    /// Ellipsoid coordinates (u, v, w) of the rock's surface point.
    Rock(f32, f32, f32),
    /// Columns from the post's west edge.
    Post(f32),
}

/// `frames` windows of `width`×`height` of a real pair sliding `step` pixels to the right per
/// frame from the west edge (and down by `step / 4`, so that lines move too), with the window of
/// its ground truth (`truth`, in `scale` grey levels per pixel of disparity; 0 unknown).
pub fn sliding(
    (left, right, truth): (&GrayImage, &GrayImage, &GrayImage),
    scale: f32,
    (width, height): (u32, u32),
    frames: u32,
    step: u32,
) -> Result<Vec<Frame>, String> {
    let last = (
        frames.saturating_sub(1) * step,
        frames.saturating_sub(1) * step / 4,
    );
    if left.dimensions() != right.dimensions() || left.dimensions() != truth.dimensions() {
        return Err("the images and the ground truth differ in size".into());
    }
    if last.0 + width > left.width() || last.1 + height > left.height() {
        return Err(format!(
            "{frames} windows of {width}×{height} sliding {step} px do not fit a {}×{} pair",
            left.width(),
            left.height()
        ));
    }
    Ok((0..frames)
        .map(|k| {
            let (x, y) = (k * step, k * step / 4);
            let crop = |i: &GrayImage| image::imageops::crop_imm(i, x, y, width, height).to_image();
            Frame {
                left: crop(left),
                right: crop(right),
                truth: launch::eval::non_occluded(&crop(truth), None, scale),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_synthetic_movie_is_seeded_and_its_truth_consistent() {
        let a = synthetic(120, 90, 4, 0.5, 3);
        let b = synthetic(120, 90, 4, 0.5, 3);
        assert_eq!(a.len(), 4);
        for (f, g) in a.iter().zip(&b) {
            assert_eq!(f.left, g.left);
            assert_eq!(f.truth, g.truth);
        }
        for f in &a {
            // A visible left pixel shows what the right image shows at x − d (but where two
            // surfaces within half a pixel of disparity land on one right pixel: the truth
            // counts both visible, the right pixel shows the nearer).
            let (mut same, mut visible) = (0, 0);
            for (i, t) in f.truth.iter().enumerate() {
                let Some(d) = t else { continue };
                let (x, y) = (i as u32 % 120, i as u32 / 120);
                let xr = (x as f32 - d).round() as u32;
                visible += 1;
                same += (f.left.get_pixel(x, y) == f.right.get_pixel(xr, y)) as u32;
            }
            assert!(visible > 120 * 90 / 2, "{visible} visible");
            assert!(same as f64 >= 0.99 * visible as f64, "{same} of {visible}");
        }
    }

    #[test]
    fn the_ground_moves_by_its_disparity_times_the_step() {
        // Between frames the rig moves one baseline: the ground at disparity d moves d px west.
        let m = synthetic(160, 100, 2, 1.0, 9);
        let y = 99;
        let d = m[0].truth[(y * 160 + 100) as usize].unwrap();
        assert_eq!(d, 24.0);
        // The left images' row, 24 px apart, away from the rocks and the post.
        let row = |f: &Frame, x: u32| f.left.get_pixel(x, y).0[0];
        let matches = (40..70)
            .filter(|&x| row(&m[0], x + 24) == row(&m[1], x))
            .count();
        assert!(matches >= 28, "{matches} of 30");
    }

    #[test]
    fn a_window_too_large_is_refused_by_name() {
        let i = GrayImage::new(50, 40);
        let e = sliding((&i, &i, &i), 4.0, (40, 30), 5, 4).err().unwrap();
        assert!(e.contains("do not fit"), "{e}");
        assert_eq!(sliding((&i, &i, &i), 4.0, (40, 30), 3, 4).unwrap().len(), 3);
    }
}
