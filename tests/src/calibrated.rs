//! Issue 16's calibrated pair: a rectified stereo pair (Middlebury's) made into what two real
//! cameras would have taken — each lens with its own plumb-bob distortion and intrinsics, the
//! right camera turned a little — with the ROS camera_info files and the OpenCV stereo file
//! that describe them. Rectifying the made pair with those files must give back the original.

use image::GrayImage;
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::path::{Path, PathBuf};

/// One real camera of the made rig.
#[derive(Debug, Clone, Copy)]
pub struct RealCamera {
    /// fx, fy, cx, cy.
    pub intrinsics: [f64; 4],
    /// k1, k2, p1, p2, k3.
    pub distortion: [f64; 5],
    /// Roll (about z), pitch (about x), yaw (about y), degrees: how the real camera is turned
    /// from the rectified one.
    pub turn_deg: [f64; 3],
}

impl RealCamera {
    /// R of the camera_info file: real camera coordinates → rectified ones.
    pub fn rectification(&self) -> Matrix3<f64> {
        let [roll, pitch, yaw] = self.turn_deg.map(f64::to_radians);
        let turn = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
        turn.into_inner()
    }

    /// The normalised, undistorted coordinates of a distorted pixel (plumb bob, inverted by
    /// fixed-point iteration, as OpenCV's undistortPoints does).
    fn undistort(&self, column: f64, line: f64) -> (f64, f64) {
        let [fx, fy, cx, cy] = self.intrinsics;
        let [k1, k2, p1, p2, k3] = self.distortion;
        let (xd, yd) = ((column - cx) / fx, (line - cy) / fy);
        let (mut x, mut y) = (xd, yd);
        for _ in 0..30 {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            let dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
            let dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
            x = (xd - dx) / radial;
            y = (yd - dy) / radial;
        }
        (x, y)
    }
}

/// The made rig: the rectified cameras' focal length and principal point, the baseline, and
/// the two real cameras.
#[derive(Debug, Clone, Copy)]
pub struct MadeRig {
    pub focal_px: f64,
    pub cx: f64,
    pub cy: f64,
    pub baseline_m: f64,
    pub left: RealCamera,
    pub right: RealCamera,
}

impl MadeRig {
    /// A rig for `width`×`height` images: lenses with a few pixels of barrel distortion at the
    /// corners, intrinsics a little off the rectified ones, the right camera turned by about
    /// a degree about each axis.
    pub fn typical(width: u32, height: u32) -> MadeRig {
        let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
        let f = width as f64;
        MadeRig {
            focal_px: f,
            cx,
            cy,
            baseline_m: 0.1,
            left: RealCamera {
                intrinsics: [f * 1.02, f * 1.02, cx + 3.0, cy - 2.0],
                distortion: [-0.08, 0.02, 0.001, -0.0005, 0.0],
                turn_deg: [0.0, 0.0, 0.0],
            },
            right: RealCamera {
                intrinsics: [f * 0.99, f * 0.99, cx - 2.0, cy + 1.5],
                distortion: [-0.05, 0.01, -0.0008, 0.0006, 0.0],
                turn_deg: [0.8, -0.6, 1.2],
            },
        }
    }

    /// What the real camera (left or right) takes of the rectified `ideal` image: each real
    /// pixel's ray, undistorted and turned into the rectified camera, samples `ideal`
    /// (bilinear, its border continued, as [`features::rectify::rectify`] samples).
    pub fn take(&self, ideal: &GrayImage, right: bool) -> GrayImage {
        let camera = if right { &self.right } else { &self.left };
        let turn = camera.rectification();
        let (w, h) = ideal.dimensions();
        let map: Vec<[f32; 2]> = (0..h)
            .flat_map(|v| (0..w).map(move |u| (u, v)))
            .map(|(u, v)| {
                let (x, y) = camera.undistort(u as f64, v as f64);
                let ray = turn * Vector3::new(x, y, 1.0);
                let column = self.cx + self.focal_px * ray.x / ray.z;
                let line = self.cy + self.focal_px * ray.y / ray.z;
                [column as f32, line as f32]
            })
            .collect();
        features::rectify::rectify(ideal, &map)
    }

    fn projection(&self, right: bool) -> [f64; 12] {
        let tx = if right {
            -self.focal_px * self.baseline_m
        } else {
            0.0
        };
        let (f, cx, cy) = (self.focal_px, self.cx, self.cy);
        [f, 0.0, cx, tx, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    }

    fn k(camera: &RealCamera) -> [f64; 9] {
        let [fx, fy, cx, cy] = camera.intrinsics;
        [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    }

    /// The ROS camera_info file of one camera, as the ROS camera calibrator writes it.
    pub fn camera_info(&self, right: bool, width: u32, height: u32) -> String {
        let camera = if right { &self.right } else { &self.left };
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let r: Vec<f64> = camera.rectification().transpose().iter().copied().collect();
        format!(
            "image_width: {width}\nimage_height: {height}\ncamera_name: {name}\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{k}]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [{d}]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [{r}]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [{p}]\n",
            name = if right { "stereo/right" } else { "stereo/left" },
            k = list(&Self::k(camera)),
            d = list(&camera.distortion),
            // nalgebra stores columns first: the transpose's columns are the rows.
            r = list(&r),
            p = list(&self.projection(right)),
        )
    }

    /// The same calibration as one OpenCV stereo file (cv::FileStorage YAML, with
    /// stereoRectify's R1, P1, R2, P2).
    pub fn opencv_stereo(&self) -> String {
        let matrix = |name: &str, rows: usize, cols: usize, v: &[f64]| {
            let data = v
                .iter()
                .map(|x| format!("{x:e}"))
                .collect::<Vec<_>>()
                .join(", ");
            format!("{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ {data} ]\n")
        };
        let r = |c: &RealCamera| -> Vec<f64> {
            c.rectification().transpose().iter().copied().collect()
        };
        [
            "%YAML:1.0\n---\n".to_string(),
            matrix("K1", 3, 3, &Self::k(&self.left)),
            matrix("D1", 1, 5, &self.left.distortion),
            matrix("K2", 3, 3, &Self::k(&self.right)),
            matrix("D2", 1, 5, &self.right.distortion),
            matrix("R1", 3, 3, &r(&self.left)),
            matrix("R2", 3, 3, &r(&self.right)),
            matrix("P1", 3, 4, &self.projection(false)),
            matrix("P2", 3, 4, &self.projection(true)),
        ]
        .concat()
    }

    /// Makes the pair from the rectified `left` and `right` into `dir`, with its calibration:
    /// `left.png`, `right.png`, `left.yaml`, `right.yaml` (ROS) and `stereo.yml` (OpenCV).
    pub fn write(&self, left: &GrayImage, right: &GrayImage, dir: &Path) -> [PathBuf; 5] {
        let (w, h) = left.dimensions();
        let paths = [
            "left.png",
            "right.png",
            "left.yaml",
            "right.yaml",
            "stereo.yml",
        ]
        .map(|name| dir.join(name));
        self.take(left, false).save(&paths[0]).expect("left image");
        self.take(right, true).save(&paths[1]).expect("right image");
        std::fs::write(&paths[2], self.camera_info(false, w, h)).expect("left camera_info");
        std::fs::write(&paths[3], self.camera_info(true, w, h)).expect("right camera_info");
        std::fs::write(&paths[4], self.opencv_stereo()).expect("OpenCV stereo file");
        paths
    }
}
