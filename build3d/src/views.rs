//! IV: "I used a hidden surface algorithm to display the results of 3-BUILD ... I give a
//! viewing position and direction, an image size, and a focal length ... Accompanying the
//! polygons that model the surfaces of the apparent scene, I could give the program a polygonal
//! model of the original stereo cameras" — the views of the apparent scene with the cameras,
//! rendered with a z-buffer.
//!
//! Reading of the thesis's views ("seen from the robot, rotated 23° and 90°"): the viewer
//! orbits the scene about a vertical axis through its centre (the median of the mold's
//! vertices) — 0° is the robot's own viewpoint (the rig's origin, so the cameras are behind
//! the viewer), 90° looks at the scene from the side, so depth shows as width. Turned, the
//! viewer backs off until the cameras and nine tenths of the mold fit. Surfaces are
//! coloured by disparity (the colours of `disparity.png`) and shaded by their angle to the
//! viewer; the cameras are grey boxes with their lenses toward the scene.

use crate::disparity::turbo;
use crate::model::Model;
use crate::raster;
use crate::rig::Camera;
use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Vector3};

/// A view's size and the viewer's field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewParams {
    pub width: u32,
    pub height: u32,
    pub field_of_view_deg: f64,
}

impl Default for ViewParams {
    fn default() -> Self {
        ViewParams {
            width: 640,
            height: 480,
            field_of_view_deg: 50.0,
        }
    }
}

/// A triangle to draw, in the robot frame, with its colour.
struct Face {
    corners: [Point3<f64>; 3],
    colour: [f64; 3],
}

/// The apparent scene viewed after orbiting `yaw_deg` about its centre.
pub fn view(
    model: &Model,
    camera: &Camera,
    max_disparity: u32,
    yaw_deg: f64,
    params: &ViewParams,
) -> RgbImage {
    let mut faces = Vec::new();
    let scale = max_disparity.max(1) as f64;
    for polygon in &model.polygons {
        for t in &polygon.triangles {
            let d = t
                .iter()
                .map(|&i| model.stereo[i as usize].disparity)
                .sum::<f64>()
                / 3.0;
            let Rgb(c) = turbo(d / scale);
            faces.push(Face {
                corners: t.map(|i| model.positions[i as usize]),
                colour: c.map(|v| v as f64 / 255.0),
            });
        }
    }
    let rig_up = camera.pose * Vector3::y();
    let rig_forward = camera.pose * Vector3::z();
    cameras(camera, &mut faces);
    // The scene centre: median of the mold's vertices (robust to a few far points), else ahead.
    let centre = if model.positions.is_empty() {
        camera.pose * Point3::new(0.0, 0.0, 10.0 * camera.b)
    } else {
        let median = |axis: usize| {
            let mut v: Vec<f64> = model.positions.iter().map(|p| p[axis]).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        Point3::new(median(0), median(1), median(2))
    };
    let origin = camera.pose * Point3::origin();
    // The radius to fit: the cameras, and most of the mold (a few far points, at
    // pseudo-infinity or mismatched, would otherwise shrink the scene to a dot).
    let mut distances: Vec<f64> = model
        .positions
        .iter()
        .map(|p| (p - centre).norm())
        .collect();
    distances.sort_by(f64::total_cmp);
    let radius = distances
        .get(distances.len() * 9 / 10)
        .copied()
        .unwrap_or(0.0)
        .max((origin - centre).norm() + camera.b)
        .max(1e-6);
    let half_fov = (params.field_of_view_deg.to_radians() / 2.0).min(1.5);
    // At 0° the viewer is the robot itself (the rig's origin): the scene as the cameras saw it,
    // each ray a point. Turned, it backs off until the cameras and the mold fit.
    let distance = if yaw_deg == 0.0 {
        (centre - origin).norm()
    } else {
        ((centre - origin).norm()).max(radius / half_fov.sin())
    };
    // Orbit: the viewer starts on the rig's side of the centre and turns about the rig's up axis.
    let back = (origin - centre)
        .try_normalize(1e-12)
        .unwrap_or(-rig_forward);
    let turn = nalgebra::UnitQuaternion::from_axis_angle(
        &nalgebra::Unit::new_normalize(rig_up),
        yaw_deg.to_radians(),
    );
    let eye = centre + turn * back * distance;
    let world_to_view = Isometry3::look_at_rh(&eye, &centre, &rig_up);
    render(&faces, &world_to_view, half_fov, params)
}

/// The two cameras as boxes with a lens, in the robot frame.
fn cameras(camera: &Camera, faces: &mut Vec<Face>) {
    let s = camera.b * 0.3;
    for focal in camera.focal_points() {
        let to_robot =
            |x: f64, y: f64, z: f64| focal + camera.pose.rotation * Vector3::new(x, y, z);
        let corners: Vec<Point3<f64>> = (0..8)
            .map(|k| {
                let (x, y, z) = ((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64);
                to_robot((x - 0.5) * s, (y - 0.5) * s, -z * 1.5 * s)
            })
            .collect();
        const QUADS: [[usize; 4]; 6] = [
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ];
        for q in QUADS {
            for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                faces.push(Face {
                    corners: t.map(|i| corners[i]),
                    colour: [0.6, 0.6, 0.62],
                });
            }
        }
        // The lens: a short pyramid toward the scene.
        let tip = to_robot(0.0, 0.0, 0.6 * s);
        let r = 0.3 * s;
        let rim = [(-r, -r), (r, -r), (r, r), (-r, r)].map(|(x, y)| to_robot(x, y, 0.0));
        for k in 0..4 {
            faces.push(Face {
                corners: [rim[k], rim[(k + 1) % 4], tip],
                colour: [0.25, 0.25, 0.3],
            });
        }
    }
}

fn render(
    faces: &[Face],
    world_to_view: &Isometry3<f64>,
    half_fov: f64,
    params: &ViewParams,
) -> RgbImage {
    let (w, h) = (params.width, params.height);
    let focal = (w as f64 / 2.0) / half_fov.tan();
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let mut image = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let mut depth = vec![0.0f64; (w * h) as usize]; // inverse depth; 0 = nothing
    for face in faces {
        // View space: the viewer looks down −z (right-handed look_at).
        let v = face.corners.map(|p| world_to_view * p);
        if v.iter().any(|p| -p.z <= 1e-9) {
            continue;
        }
        let normal = (v[1] - v[0]).cross(&(v[2] - v[0]));
        let Some(normal) = normal.try_normalize(1e-18) else {
            continue;
        };
        let toward = (Point3::origin() - v[0]).normalize();
        let shade = 0.35 + 0.65 * normal.dot(&toward).abs();
        // The robot frame (x right, y up, z forward) is left-handed and the view right-handed:
        // the view's x runs to the robot's left, so the screen's column runs against it (else
        // every view is the scene mirrored).
        let screen = v.map(|p| [cx - focal * p.x / -p.z, cy - focal * p.y / -p.z]);
        let inverse = v.map(|p| 1.0 / -p.z);
        let colour = Rgb(face
            .colour
            .map(|c| (c * shade * 255.0).round().clamp(0.0, 255.0) as u8));
        raster::triangle(w, h, screen, |x, y, l| {
            let z = l[0] * inverse[0] + l[1] * inverse[1] + l[2] * inverse[2];
            let slot = &mut depth[(y * w + x) as usize];
            if z > *slot {
                *slot = z;
                image.put_pixel(x, y, colour);
            }
        });
    }
    image
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The columns and lines a view covers with something other than the background.
    fn drawn(image: &RgbImage) -> (Vec<u32>, Vec<u32>) {
        let white = Rgb([255, 255, 255]);
        let (mut columns, mut lines) = (Vec::new(), Vec::new());
        for (x, y, p) in image.enumerate_pixels() {
            if *p != white {
                columns.push(x);
                lines.push(y);
            }
        }
        (columns, lines)
    }

    #[test]
    fn a_view_from_the_robot_is_not_mirrored() {
        // A triangle up and to the right of the rig, ahead of it, seen from the rig's origin:
        // it is drawn in the view's upper right quarter, as the cameras saw it.
        let face = Face {
            corners: [
                Point3::new(1.0, 1.0, 5.0),
                Point3::new(1.5, 1.0, 5.0),
                Point3::new(1.0, 1.5, 5.0),
            ],
            colour: [0.5, 0.5, 0.5],
        };
        let world_to_view = Isometry3::look_at_rh(
            &Point3::origin(),
            &Point3::new(0.0, 0.0, 1.0),
            &Vector3::y(),
        );
        let params = ViewParams::default();
        let image = render(&[face], &world_to_view, 0.4, &params);
        let (columns, lines) = drawn(&image);
        assert!(!columns.is_empty());
        assert!(columns.iter().all(|&x| x > params.width / 2), "{columns:?}");
        assert!(lines.iter().all(|&y| y < params.height / 2), "{lines:?}");
    }
}
