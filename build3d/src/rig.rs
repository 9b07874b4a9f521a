//! III B, Geometry of binocularity, and IV (the transformation into the robot's 3-space): the
//! ideal stereo camera system — coplanar images with parallel edges, equal focal lengths,
//! square pixels — read from a rig file.
//!
//! Conventions. Pixel centres sit at integer coordinates; `cx`, `cy` (default: the image
//! centre) is where the optical axis meets the image. The rig frame has its origin midway
//! between the focal points (the thesis's choice), x right, y up, z forward; the left focal
//! point is at x = −B/2. A stereo point (line y, column_L xL, column_R xR) with disparity
//! d = xL − xR > 0 lies at Z = f·B/d, X = B·((xL + xR)/2 − cx)/d, Y = −B·(y − cy)/d.
//! Disparity 0 is the thesis's *pseudo-infinity* ("as determined by the system's
//! resolution"): the rays are parallel, so the point is placed at the depth of
//! [`PSEUDO_INFINITY_DISPARITY`], half a pixel, the smallest disparity that is not rounded to
//! 0 — never a division by zero. The robot frame is the rig frame moved by the rig's `pose`.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

/// The disparity (pixels) at which disparity 0 is placed: pseudo-infinity.
pub const PSEUDO_INFINITY_DISPARITY: f64 = 0.5;

/// The rig file as written (TOML).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RigFile {
    focal_px: f64,
    baseline_m: f64,
    cx: Option<f64>,
    cy: Option<f64>,
    max_disparity: Option<u32>,
    pose: Option<PoseFile>,
}

/// The pose of the rig on the robot: where the rig frame's origin is and how it is turned.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFile {
    #[serde(default)]
    translation_m: [f64; 3],
    /// Roll (about z), pitch (about x), yaw (about y), degrees; applied roll, then pitch, then yaw.
    #[serde(default)]
    rotation_deg: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    #[error("the rig file does not parse: {0}")]
    Parse(String),
    #[error("{field} must be a positive finite number, not {value}")]
    NotPositive { field: &'static str, value: f64 },
    #[error("{field} must be finite")]
    NotFinite { field: &'static str },
    #[error("max_disparity {max_disparity} is not below the image width {width}")]
    DisparityTooLarge { max_disparity: u32, width: u32 },
}

/// The validated stereo rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    pub focal_px: f64,
    pub baseline_m: f64,
    /// `None`: the image centre.
    pub cx: Option<f64>,
    pub cy: Option<f64>,
    pub max_disparity: Option<u32>,
    /// Rig frame → robot frame.
    pub pose: Isometry3<f64>,
    /// No rig file was given: focal length = image width, baseline 0.1 m.
    pub nominal: bool,
}

impl Rig {
    /// The nominal rig of an image `width` pixels wide: focal length = width, baseline 0.1 m,
    /// maximum disparity a quarter of the width.
    pub fn nominal(width: u32) -> Rig {
        Rig {
            focal_px: width.max(1) as f64,
            baseline_m: 0.1,
            cx: None,
            cy: None,
            max_disparity: Some(width / 4),
            pose: Isometry3::identity(),
            nominal: true,
        }
    }

    /// The rectified rig of a calibrated pair (issue 16): the projection matrices' focal length,
    /// baseline and principal point; its pose puts the model in the frame of the original,
    /// unrectified left camera.
    pub fn from_calibration(c: &protocol::camera::StereoCalibration) -> Rig {
        Rig {
            focal_px: c.focal_px,
            baseline_m: c.baseline_m,
            cx: Some(c.cx),
            cy: Some(c.cy),
            max_disparity: None,
            pose: c.pose,
            nominal: false,
        }
    }

    /// Parses and validates a rig file's text.
    pub fn from_toml(text: &str) -> Result<Rig, RigError> {
        let file: RigFile = toml::from_str(text).map_err(|e| RigError::Parse(e.to_string()))?;
        for (field, value) in [("focal_px", file.focal_px), ("baseline_m", file.baseline_m)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RigError::NotPositive { field, value });
            }
        }
        for (field, value) in [("cx", file.cx), ("cy", file.cy)] {
            if value.is_some_and(|v| !v.is_finite()) {
                return Err(RigError::NotFinite { field });
            }
        }
        let pose = match file.pose {
            None => Isometry3::identity(),
            Some(p) => {
                if p.translation_m
                    .iter()
                    .chain(&p.rotation_deg)
                    .any(|v| !v.is_finite())
                {
                    return Err(RigError::NotFinite { field: "pose" });
                }
                let [roll, pitch, yaw] = p.rotation_deg.map(f64::to_radians);
                let rotation = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw)
                    * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pitch)
                    * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
                let [x, y, z] = p.translation_m;
                Isometry3::from_parts(Translation3::new(x, y, z), rotation)
            }
        };
        Ok(Rig {
            focal_px: file.focal_px,
            baseline_m: file.baseline_m,
            cx: file.cx,
            cy: file.cy,
            max_disparity: file.max_disparity,
            pose,
            nominal: false,
        })
    }

    /// Checks the rig against the image it is used with.
    pub fn check_against(&self, width: u32) -> Result<(), RigError> {
        match self.max_disparity {
            Some(max_disparity) if max_disparity >= width => Err(RigError::DisparityTooLarge {
                max_disparity,
                width,
            }),
            _ => Ok(()),
        }
    }

    /// The rig of the images after k×k block averaging (L_EYE's `--block`): block pixel j
    /// covers pixels jk … jk+k−1, so a column u becomes (u − (k−1)/2)/k, and focal length and
    /// disparities shrink by k.
    pub fn block_averaged(&self, k: u32) -> Rig {
        let k = k.max(1) as f64;
        let shift = |c: f64| (c - (k - 1.0) / 2.0) / k;
        Rig {
            focal_px: self.focal_px / k,
            cx: self.cx.map(shift),
            cy: self.cy.map(shift),
            max_disparity: self.max_disparity.map(|d| (d as f64 / k).floor() as u32),
            ..self.clone()
        }
    }

    /// The camera of a `width`×`height` image under this rig.
    pub fn camera(&self, width: u32, height: u32) -> Camera {
        Camera {
            f: self.focal_px,
            b: self.baseline_m,
            cx: self.cx.unwrap_or((width as f64 - 1.0) / 2.0),
            cy: self.cy.unwrap_or((height as f64 - 1.0) / 2.0),
            pose: self.pose,
        }
    }
}

/// The rig bound to an image size: the transformations between stereo and robot space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub f: f64,
    pub b: f64,
    pub cx: f64,
    pub cy: f64,
    pub pose: Isometry3<f64>,
}

impl Camera {
    /// Stereo coordinates (line, column_L, disparity) → the point in the rig frame.
    pub fn rig_point(&self, line: f64, column_left: f64, disparity: f64) -> Point3<f64> {
        let d = disparity.max(PSEUDO_INFINITY_DISPARITY);
        let column_mid = column_left - d / 2.0;
        Point3::new(
            self.b * (column_mid - self.cx) / d,
            -self.b * (line - self.cy) / d,
            self.f * self.b / d,
        )
    }

    /// Stereo coordinates → the point in the robot frame.
    pub fn robot_point(&self, line: f64, column_left: f64, disparity: f64) -> Point3<f64> {
        self.pose * self.rig_point(line, column_left, disparity)
    }

    /// A robot-frame point seen by the left camera: (column, line, disparity), or `None` behind
    /// the cameras.
    pub fn to_left_image(&self, point: &Point3<f64>) -> Option<[f64; 3]> {
        let p = self.pose.inverse_transform_point(point);
        if p.z <= 0.0 {
            return None;
        }
        let x = self.cx + self.f * (p.x + self.b / 2.0) / p.z;
        let y = self.cy - self.f * p.y / p.z;
        Some([x, y, self.f * self.b / p.z])
    }

    /// The camera as the `Mesh` message carries it, for `width`×`height` images.
    pub fn to_message(&self, width: u32, height: u32) -> protocol::RigCamera {
        let q = self.pose.rotation.quaternion();
        let t = self.pose.translation.vector;
        protocol::RigCamera {
            width,
            height,
            focal_px: self.f,
            baseline_m: self.b,
            cx: self.cx,
            cy: self.cy,
            rotation: [q.i, q.j, q.k, q.w],
            translation: [t.x, t.y, t.z],
        }
    }

    /// The focal points of the left and right cameras in the robot frame.
    pub fn focal_points(&self) -> [Point3<f64>; 2] {
        [-0.5, 0.5].map(|s| self.pose * Point3::new(s * self.b, 0.0, 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Rig::from_toml("focal_px = 500.0\nbaseline_m = 0.2\n")
            .unwrap()
            .camera(101, 81)
    }

    #[test]
    fn a_fronto_parallel_point_lies_at_f_b_over_d() {
        let c = camera();
        for d in [1.0, 2.0, 7.0, 40.0] {
            let p = c.robot_point(10.0, 60.0, d);
            assert_eq!(p.z, 500.0 * 0.2 / d);
        }
    }

    #[test]
    fn the_optical_centre_maps_to_the_midpoint_line() {
        let c = camera();
        // Left column cx + d/2 and right column cx − d/2 straddle the midpoint's axis.
        let p = c.robot_point(40.0, 50.0 + 5.0, 10.0);
        assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12);
    }

    #[test]
    fn projection_into_the_left_image_inverts_the_stereo_transformation() {
        let mut rig = Rig::from_toml(
            "focal_px = 500.0\nbaseline_m = 0.2\n[pose]\ntranslation_m = [0.1, 1.0, -0.3]\nrotation_deg = [3.0, -12.0, 20.0]\n",
        )
        .unwrap();
        rig.cx = Some(47.5);
        let c = rig.camera(101, 81);
        for (y, x, d) in [(3.0, 80.0, 12.0), (70.0, 5.0, 1.0), (40.0, 50.0, 33.5)] {
            let [x2, y2, d2] = c.to_left_image(&c.robot_point(y, x, d)).unwrap();
            assert!((x2 - x).abs() < 1e-9 && (y2 - y).abs() < 1e-9 && (d2 - d).abs() < 1e-9);
        }
    }

    #[test]
    fn disparity_zero_is_pseudo_infinity_not_a_division_by_zero() {
        let p = camera().robot_point(10.0, 20.0, 0.0);
        assert!(p.iter().all(|v| v.is_finite()));
        assert_eq!(p.z, 500.0 * 0.2 / PSEUDO_INFINITY_DISPARITY);
    }

    #[test]
    fn bad_rig_files_are_named_errors() {
        assert!(matches!(
            Rig::from_toml("focal_px = 1.0"),
            Err(RigError::Parse(_))
        ));
        assert_eq!(
            Rig::from_toml("focal_px = -3.0\nbaseline_m = 0.1"),
            Err(RigError::NotPositive {
                field: "focal_px",
                value: -3.0
            })
        );
        assert!(matches!(
            Rig::from_toml("focal_px = 3.0\nbaseline_m = 0.1\nfocal = 2"),
            Err(RigError::Parse(_))
        ));
        let rig = Rig::from_toml("focal_px = 3.0\nbaseline_m = 0.1\nmax_disparity = 90").unwrap();
        assert!(rig.check_against(90).is_err() && rig.check_against(91).is_ok());
    }
}
