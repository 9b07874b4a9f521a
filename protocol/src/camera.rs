//! III B's ideal camera system made from two real cameras (issue 16): each camera's calibration
//! read from ROS `camera_info` YAML or OpenCV's stereo calibration (`cv::FileStorage` YAML), the
//! rectified rig the pair defines, and the map that rectifies an image.
//!
//! The thesis assumes coplanar images with parallel edges (III B). Real cameras are turned and
//! their lenses distort, so each image is first resampled as the ideal camera would have seen
//! it: a rectified pixel (u, v) is a ray through the rectified camera's intrinsics (the
//! projection matrix P), turned back into the real camera by the rectification rotation R
//! (R takes the real camera's coordinates to the rectified ones, as ROS and OpenCV define it),
//! bent by the plumb-bob distortion (k1, k2, p1, p2, k3) and projected by the real intrinsics K.
//!
//! Both rectified images use the left projection's principal point: a right projection with
//! another cx (OpenCV's stereoRectify without CALIB_ZERO_DISPARITY) is shifted onto it, so
//! disparities are the true ones, d = f·B/Z, which is what the rig's geometry assumes.

use crate::Side;
use nalgebra::{Isometry3, Matrix3, Matrix3x4, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// Largest calibration file read (bytes): a camera_info file is under 1 KiB.
pub const MAX_CALIBRATION_BYTES: u64 = 1 << 20;

/// One camera's calibration, as a ROS camera_info file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraModel {
    /// The image size it was calibrated at, when the file says.
    pub size: Option<(u32, u32)>,
    /// K: the real camera's intrinsics.
    pub k: Matrix3<f64>,
    /// Plumb bob: k1, k2, p1, p2, k3.
    pub distortion: [f64; 5],
    /// R: real camera coordinates → rectified camera coordinates.
    pub rectification: Matrix3<f64>,
    /// P: the rectified camera's projection.
    pub projection: Matrix3x4<f64>,
    /// The fields these came from, to name in errors.
    pub fields: Fields,
}

/// The names of a camera's fields in the file it was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fields {
    pub intrinsics: &'static str,
    pub rectification: &'static str,
    pub projection: &'static str,
    pub size: &'static str,
}

const ROS_FIELDS: Fields = Fields {
    intrinsics: "camera_matrix",
    rectification: "rectification_matrix",
    projection: "projection_matrix",
    size: "image_width",
};

/// A calibration file that cannot be used: the file and the field, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("{file}: cannot read: {message}")]
    Read { file: String, message: String },
    #[error("{file}: not YAML: {message}")]
    Yaml { file: String, message: String },
    #[error("{file}: {field}: {problem}")]
    Field {
        file: String,
        field: String,
        problem: String,
    },
    #[error("{file}: neither a ROS camera_info file (camera_matrix) nor an OpenCV stereo calibration (K1/M1, D1, K2/M2, D2 with R1, P1, R2, P2 or R, T)")]
    Unknown { file: String },
}

fn field_error(file: &Path, field: &str, problem: impl Into<String>) -> CalibrationError {
    CalibrationError::Field {
        file: file.display().to_string(),
        field: field.to_string(),
        problem: problem.into(),
    }
}

/// Reads the calibration of the camera on `side` from `path`: a ROS camera_info file (one
/// camera; `side` only names it), or an OpenCV stereo calibration (both cameras; `side` picks
/// one).
pub fn read_camera(path: &Path, side: Side) -> Result<CameraModel, CalibrationError> {
    let file = path.display().to_string();
    let read_error = |message: String| CalibrationError::Read {
        file: file.clone(),
        message,
    };
    let length = std::fs::metadata(path)
        .map_err(|e| read_error(e.to_string()))?
        .len();
    if length > MAX_CALIBRATION_BYTES {
        return Err(read_error(format!(
            "{length} bytes, above the limit of {MAX_CALIBRATION_BYTES}"
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| read_error(e.to_string()))?;
    let text = String::from_utf8(bytes).map_err(|_| CalibrationError::Yaml {
        file: file.clone(),
        message: "not a text file".into(),
    })?;
    parse_camera(&text, path, side)
}

/// [`read_camera`] on a file's text (`path` names it in errors).
pub fn parse_camera(text: &str, path: &Path, side: Side) -> Result<CameraModel, CalibrationError> {
    // cv::FileStorage writes `%YAML:1.0`, a directive YAML parsers refuse; it says nothing.
    let text = match text.strip_prefix("%YAML:") {
        Some(rest) => rest.split_once('\n').map_or("", |(_, body)| body),
        None => text,
    };
    let docs = YamlLoader::load_from_str(text).map_err(|e| CalibrationError::Yaml {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    let doc = docs.into_iter().next().unwrap_or(Yaml::Null);
    let model = if !doc["camera_matrix"].is_badvalue() {
        ros_camera(&doc, path)?
    } else if ["K1", "M1", "K2", "M2"]
        .iter()
        .any(|k| !doc[*k].is_badvalue())
    {
        opencv_camera(&doc, path, side)?
    } else {
        return Err(CalibrationError::Unknown {
            file: path.display().to_string(),
        });
    };
    validate(&model, path)?;
    Ok(model)
}

fn number(y: &Yaml) -> Option<f64> {
    match y {
        Yaml::Real(_) => y.as_f64(),
        Yaml::Integer(i) => Some(*i as f64),
        // OpenCV writes non-finite values as .Inf / .Nan, which load as reals already.
        _ => None,
    }
}

/// The numbers of a matrix field (`rows`, `cols`, `data`, as both formats write it; a bare
/// list too), checked against `rows`×`cols` when given.
fn numbers(
    doc: &Yaml,
    field: &str,
    shape: Option<(usize, usize)>,
    path: &Path,
) -> Result<Vec<f64>, CalibrationError> {
    let node = &doc[field];
    if node.is_badvalue() {
        return Err(field_error(path, field, "missing"));
    }
    let data = match node {
        Yaml::Array(a) => a,
        Yaml::Hash(_) => match &node["data"] {
            Yaml::Array(a) => a,
            _ => return Err(field_error(path, field, "no `data` list")),
        },
        _ => return Err(field_error(path, field, "not a matrix (rows, cols, data)")),
    };
    let values = data
        .iter()
        .map(|v| number(v).filter(|v| v.is_finite()))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| field_error(path, field, "a value is not a finite number"))?;
    if let Some((rows, cols)) = shape {
        for (key, expected) in [("rows", rows), ("cols", cols)] {
            if let Some(n) = node[key].as_i64() {
                if n != expected as i64 {
                    return Err(field_error(
                        path,
                        field,
                        format!("{key} is {n}, expected {expected}"),
                    ));
                }
            }
        }
        if values.len() != rows * cols {
            return Err(field_error(
                path,
                field,
                format!("{} values, expected {rows}×{cols}", values.len()),
            ));
        }
    }
    Ok(values)
}

fn matrix3(doc: &Yaml, field: &str, path: &Path) -> Result<Matrix3<f64>, CalibrationError> {
    Ok(Matrix3::from_row_slice(&numbers(
        doc,
        field,
        Some((3, 3)),
        path,
    )?))
}

fn matrix3x4(doc: &Yaml, field: &str, path: &Path) -> Result<Matrix3x4<f64>, CalibrationError> {
    Ok(Matrix3x4::from_row_slice(&numbers(
        doc,
        field,
        Some((3, 4)),
        path,
    )?))
}

/// Plumb bob's five coefficients from 4, 5 or OpenCV's 8, 12 or 14 (whose further terms, the
/// rational, thin-prism and tilt models, must be zero: they are not modelled here).
fn distortion(doc: &Yaml, field: &str, path: &Path) -> Result<[f64; 5], CalibrationError> {
    let d = numbers(doc, field, None, path)?;
    match d.len() {
        4 => Ok([d[0], d[1], d[2], d[3], 0.0]),
        5 | 8 | 12 | 14 if d[5.min(d.len())..].iter().all(|&v| v == 0.0) => {
            Ok([d[0], d[1], d[2], d[3], d[4]])
        }
        5 | 8 | 12 | 14 => Err(field_error(
            path,
            field,
            "rational, thin-prism or tilt terms are not supported (plumb_bob: k1, k2, p1, p2, k3)",
        )),
        n => Err(field_error(
            path,
            field,
            format!("{n} coefficients; plumb_bob has 5 (k1, k2, p1, p2, k3)"),
        )),
    }
}

fn size_field(doc: &Yaml, key: &str, path: &Path) -> Result<Option<u32>, CalibrationError> {
    match &doc[key] {
        Yaml::BadValue => Ok(None),
        Yaml::Integer(n) if *n > 0 && *n <= u32::MAX as i64 => Ok(Some(*n as u32)),
        _ => Err(field_error(path, key, "not a positive whole number")),
    }
}

fn ros_camera(doc: &Yaml, path: &Path) -> Result<CameraModel, CalibrationError> {
    let width = size_field(doc, "image_width", path)?
        .ok_or_else(|| field_error(path, "image_width", "missing"))?;
    let height = size_field(doc, "image_height", path)?
        .ok_or_else(|| field_error(path, "image_height", "missing"))?;
    match doc["distortion_model"].as_str() {
        Some("plumb_bob") | None => {}
        Some(other) => {
            return Err(field_error(
                path,
                "distortion_model",
                format!("`{other}` is not supported (plumb_bob)"),
            ))
        }
    }
    Ok(CameraModel {
        size: Some((width, height)),
        k: matrix3(doc, "camera_matrix", path)?,
        distortion: distortion(doc, "distortion_coefficients", path)?,
        rectification: matrix3(doc, "rectification_matrix", path)?,
        projection: matrix3x4(doc, "projection_matrix", path)?,
        fields: ROS_FIELDS,
    })
}

/// An OpenCV stereo calibration's camera on `side`: K1 (or M1, as OpenCV's samples name it),
/// D1, and R1, P1 when stereoRectify's results are in the file; otherwise R and T
/// (stereoCalibrate's: x₂ = R·x₁ + T) are rectified here ([`stereo_rectify`]).
fn opencv_camera(doc: &Yaml, path: &Path, side: Side) -> Result<CameraModel, CalibrationError> {
    let n = match side {
        Side::Left => 0,
        Side::Right => 1,
    };
    // OpenCV's samples call the intrinsics M1, M2; its documentation K1, K2.
    let intrinsics_field = |n: usize| {
        let (k, m) = (["K1", "K2"][n], ["M1", "M2"][n]);
        if doc[k].is_badvalue() && !doc[m].is_badvalue() {
            m
        } else {
            k
        }
    };
    let intrinsics = |n: usize| matrix3(doc, intrinsics_field(n), path);
    let (d_field, r_field, p_field) = (["D1", "D2"][n], ["R1", "R2"][n], ["P1", "P2"][n]);
    // The size, when the file says: image_width and image_height, or imageSize: [w, h].
    let (size, size_name) = match (
        size_field(doc, "image_width", path)?,
        size_field(doc, "image_height", path)?,
    ) {
        (Some(w), Some(h)) => (Some((w, h)), "image_width"),
        _ => match &doc["imageSize"] {
            Yaml::Array(a) if a.len() == 2 => {
                let side = |y: &Yaml| {
                    y.as_i64()
                        .filter(|&n| n > 0 && n <= u32::MAX as i64)
                        .map(|n| n as u32)
                        .ok_or_else(|| {
                            field_error(path, "imageSize", "not two positive whole numbers")
                        })
                };
                (Some((side(&a[0])?, side(&a[1])?)), "imageSize")
            }
            _ => (None, "imageSize"),
        },
    };
    let k = intrinsics(n)?;
    let d = distortion(doc, d_field, path)?;
    let derived = doc[r_field].is_badvalue();
    let (rectification, projection) = if !derived {
        (matrix3(doc, r_field, path)?, matrix3x4(doc, p_field, path)?)
    } else {
        let r = matrix3(doc, "R", path)?;
        let t = numbers(doc, "T", Some((3, 1)), path)?;
        let (k1, k2) = (intrinsics(0)?, intrinsics(1)?);
        check_rotation(&r, path, "R")?;
        let rectified = stereo_rectify(&k1, &k2, &r, &Vector3::new(t[0], t[1], t[2]))
            .ok_or_else(|| field_error(path, "T", "the cameras are not side by side"))?;
        match side {
            Side::Left => (rectified.r1, rectified.p1),
            Side::Right => (rectified.r2, rectified.p2),
        }
    };
    let (r_field, p_field) = if derived {
        ("R", "T")
    } else {
        (r_field, p_field)
    };
    Ok(CameraModel {
        size,
        k,
        distortion: d,
        rectification,
        projection,
        fields: Fields {
            intrinsics: intrinsics_field(n),
            rectification: r_field,
            projection: p_field,
            size: size_name,
        },
    })
}

fn check_rotation(r: &Matrix3<f64>, path: &Path, field: &str) -> Result<(), CalibrationError> {
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    if off > 1e-4 || r.determinant() < 0.0 {
        return Err(field_error(
            path,
            field,
            format!(
                "not a rotation (RᵀR differs from I by {off:.2e}, det {:.4})",
                r.determinant()
            ),
        ));
    }
    Ok(())
}

fn validate(m: &CameraModel, path: &Path) -> Result<(), CalibrationError> {
    let k = &m.k;
    if k[(0, 0)] <= 0.0
        || k[(1, 1)] <= 0.0
        || k[(1, 0)] != 0.0
        || k[(2, 0)] != 0.0
        || k[(2, 1)] != 0.0
        || (k[(2, 2)] - 1.0).abs() > 1e-9
    {
        return Err(field_error(
            path,
            m.fields.intrinsics,
            "not a camera matrix [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0",
        ));
    }
    check_rotation(&m.rectification, path, m.fields.rectification)?;
    let p = &m.projection;
    let f = p[(0, 0)];
    let pf = m.fields.projection;
    let last_row = [p[(2, 0)], p[(2, 1)], p[(2, 2)], p[(2, 3)]];
    if f <= 0.0 || p[(0, 1)] != 0.0 || p[(1, 0)] != 0.0 || last_row != [0.0, 0.0, 1.0, 0.0] {
        return Err(field_error(
            path,
            pf,
            "not a rectified projection [f 0 cx Tx; 0 f cy Ty; 0 0 1 0]",
        ));
    }
    if (p[(1, 1)] - f).abs() > 1e-6 * f {
        return Err(field_error(
            path,
            pf,
            format!(
                "fx {f} and fy {} differ: the rectified pixels must be square",
                p[(1, 1)]
            ),
        ));
    }
    if let Some((w, h)) = m.size {
        if w < 2 || h < 2 {
            return Err(field_error(path, m.fields.size, "the image is below 2×2"));
        }
    }
    Ok(())
}

/// Rectification of a calibrated pair (OpenCV's stereoRectify, Bouguet's method, with the
/// principal point shared): each camera turned by half the rotation between them, then both so
/// that the baseline is the x axis; the new focal length is the smaller fy.
#[derive(Debug, Clone, PartialEq)]
pub struct Rectified {
    pub r1: Matrix3<f64>,
    pub r2: Matrix3<f64>,
    pub p1: Matrix3x4<f64>,
    pub p2: Matrix3x4<f64>,
}

/// [`Rectified`] from stereoCalibrate's R, T (x₂ = R·x₁ + T); `None` when the baseline is
/// zero or more vertical than horizontal (a rig stacked vertically is not supported).
pub fn stereo_rectify(
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
) -> Option<Rectified> {
    // R₁ = A·H and R₂ = A·H⁻¹ with H = R^½ make the cameras parallel (R₂·R·R₁ᵀ = I); the
    // baseline is then H⁻¹·t in both, which A turns onto the x axis.
    let half = Rotation3::from_matrix(r).powf(0.5);
    let t_half = half.inverse() * t;
    if t_half.norm() == 0.0 || t_half.x.abs() < t_half.y.abs() {
        return None;
    }
    // Turn the half-rotated frames so that the baseline lies along −x (the right camera is to
    // the right: its centre is at +x in the left camera's frame, so t points to −x).
    let target = Vector3::new(-t_half.norm(), 0.0, 0.0);
    let align = Rotation3::rotation_between(&t_half, &target).unwrap_or_else(Rotation3::identity);
    let r1 = (align * half).into_inner();
    let r2 = (align * half.inverse()).into_inner();
    let f = k1[(1, 1)].min(k2[(1, 1)]);
    let cx = (k1[(0, 2)] + k2[(0, 2)]) / 2.0;
    let cy = (k1[(1, 2)] + k2[(1, 2)]) / 2.0;
    let tx = (align * t_half).x;
    let p1 = Matrix3x4::new(f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0);
    let p2 = Matrix3x4::new(f, 0.0, cx, f * tx, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0);
    Some(Rectified { r1, r2, p1, p2 })
}

/// The ideal rig that two calibrated cameras become once rectified.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoCalibration {
    pub left: CameraModel,
    pub right: CameraModel,
    pub focal_px: f64,
    pub baseline_m: f64,
    /// The rectified principal point (both images: see the module's header).
    pub cx: f64,
    pub cy: f64,
    /// Rig frame (x right, y up, z forward, origin midway between the focal points) → the
    /// frame of the original, unrectified left camera, with the rig's axes (x right, y up, z
    /// forward; ROS's optical frame has y down).
    pub pose: Isometry3<f64>,
}

impl StereoCalibration {
    /// Both cameras' calibrations, checked for one rectified rig (`left_file`, `right_file`
    /// name them in errors).
    pub fn new(
        left: CameraModel,
        right: CameraModel,
        left_file: &Path,
        right_file: &Path,
    ) -> Result<Self, CalibrationError> {
        let (pl, pr) = (&left.projection, &right.projection);
        let f = pl[(0, 0)];
        let field = |m: &CameraModel| m.fields.projection;
        if pl[(0, 3)] != 0.0 || pl[(1, 3)] != 0.0 {
            return Err(field_error(
                left_file,
                field(&left),
                "the left camera's Tx and Ty must be 0 (it is the reference)",
            ));
        }
        if (pr[(0, 0)] - f).abs() > 1e-6 * f {
            return Err(field_error(
                right_file,
                field(&right),
                format!(
                    "focal length {} differs from the left camera's {f}: the rectified images must share one",
                    pr[(0, 0)]
                ),
            ));
        }
        if (pr[(1, 2)] - pl[(1, 2)]).abs() > 1e-6 * f {
            return Err(field_error(
                right_file,
                field(&right),
                format!(
                    "cy {} differs from the left camera's {}: the rectified lines would not align",
                    pr[(1, 2)],
                    pl[(1, 2)]
                ),
            ));
        }
        if pr[(1, 3)].abs() > 1e-9 * f {
            return Err(field_error(
                right_file,
                field(&right),
                "Ty is not 0: a vertical baseline is not supported",
            ));
        }
        let baseline = -pr[(0, 3)] / f;
        if baseline <= 0.0 || !baseline.is_finite() {
            return Err(field_error(
                right_file,
                field(&right),
                format!("Tx gives a baseline of {baseline} m: the right camera must be to the right of the left (Tx = −f·B < 0)"),
            ));
        }
        if let (Some(a), Some(b)) = (left.size, right.size) {
            if a != b {
                return Err(field_error(
                    right_file,
                    right.fields.size,
                    format!(
                        "{}×{} but the left camera's is {}×{}: a stereo pair has one size",
                        b.0, b.1, a.0, a.1
                    ),
                ));
            }
        }
        // Points in the rig frame → the rectified left camera (rig axes) → the original left
        // camera: flip y into the optical frame, undo R₁, flip back.
        let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        let turn = flip * left.rectification.transpose() * flip;
        let rotation = UnitQuaternion::from_matrix(&turn);
        let translation = rotation * Vector3::new(baseline / 2.0, 0.0, 0.0);
        Ok(StereoCalibration {
            cx: pl[(0, 2)],
            cy: pl[(1, 2)],
            focal_px: f,
            baseline_m: baseline,
            pose: Isometry3::from_parts(Translation3::from(translation), rotation),
            left,
            right,
        })
    }

    /// Reads both files ([`read_camera`]); one OpenCV stereo file may be given for both.
    pub fn read(left_file: &Path, right_file: &Path) -> Result<Self, CalibrationError> {
        let left = read_camera(left_file, Side::Left)?;
        let right = read_camera(right_file, Side::Right)?;
        Self::new(left, right, left_file, right_file)
    }

    /// The camera on `side`.
    pub fn camera(&self, side: Side) -> &CameraModel {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// For each pixel of the rectified `width`×`height` image on `side`, row by row: where it
    /// lies in the original image (column, line; pixel centres at integers).
    pub fn rectification_map(&self, side: Side, width: u32, height: u32) -> Vec<[f32; 2]> {
        let m = self.camera(side);
        let back = m.rectification.transpose();
        let [k1, k2, p1, p2, k3] = m.distortion;
        let k = &m.k;
        let mut map = Vec::with_capacity(width as usize * height as usize);
        for v in 0..height {
            for u in 0..width {
                let x = (u as f64 - self.cx) / self.focal_px;
                let y = (v as f64 - self.cy) / self.focal_px;
                let ray = back * Vector3::new(x, y, 1.0);
                let (x, y) = (ray.x / ray.z, ray.y / ray.z);
                let r2 = x * x + y * y;
                let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
                let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
                let column = k[(0, 0)] * xd + k[(0, 1)] * yd + k[(0, 2)];
                let line = k[(1, 1)] * yd + k[(1, 2)];
                // Behind the camera: nowhere in the image.
                map.push(if ray.z > 0.0 {
                    [column as f32, line as f32]
                } else {
                    [f32::NAN, f32::NAN]
                });
            }
        }
        map
    }

    /// Checks that images of `width`×`height` are the ones calibrated (when the files say).
    pub fn check_size(&self, width: u32, height: u32, file: &Path) -> Result<(), CalibrationError> {
        match self.left.size {
            Some((w, h)) if (w, h) != (width, height) => Err(field_error(
                file,
                self.left.fields.size,
                format!("the cameras were calibrated at {w}×{h}, the images are {width}×{height}"),
            )),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROS_LEFT: &str = "image_width: 640
image_height: 480
camera_name: narrow_stereo/left
camera_matrix:
  rows: 3
  cols: 3
  data: [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.1, 0.01, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [480.0, 0.0, 320.0, 0.0, 0.0, 480.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
";

    fn right_of(left: &str, tx: f64) -> String {
        left.replace(
            "[480.0, 0.0, 320.0, 0.0,",
            &format!("[480.0, 0.0, 320.0, {tx},"),
        )
    }

    #[test]
    fn a_ros_pair_gives_its_rig() {
        let p = Path::new("cam.yaml");
        let l = parse_camera(ROS_LEFT, p, Side::Left).unwrap();
        let r = parse_camera(&right_of(ROS_LEFT, -48.0), p, Side::Right).unwrap();
        assert_eq!(l.size, Some((640, 480)));
        assert_eq!(l.distortion, [-0.1, 0.01, 0.0, 0.0, 0.0]);
        let s = StereoCalibration::new(l, r, p, p).unwrap();
        assert_eq!((s.focal_px, s.cx, s.cy), (480.0, 320.0, 240.0));
        assert!((s.baseline_m - 0.1).abs() < 1e-12);
        // Identity rectification: the rig's origin is half a baseline right of the left camera.
        let origin = s.pose * nalgebra::Point3::origin();
        assert!((origin - nalgebra::Point3::new(0.05, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn bad_files_name_the_field() {
        let p = Path::new("cam.yaml");
        let err = |text: &str| parse_camera(text, p, Side::Left).unwrap_err().to_string();
        assert!(err(&ROS_LEFT.replace("image_width: 640\n", "")).contains("image_width: missing"));
        assert!(err(&ROS_LEFT.replace("plumb_bob", "equidistant")).contains("distortion_model"));
        assert!(
            err(&ROS_LEFT.replace("[1.0, 0.0, 0.0, 0.0, 1.0", "[2.0, 0.0, 0.0, 0.0, 1.0"))
                .contains("rectification_matrix: not a rotation")
        );
        assert!(
            err(&ROS_LEFT.replace("0.0, 480.0, 240.0", "0.0, 470.0, 240.0"))
                .contains("projection_matrix: fx 480 and fy 470 differ")
        );
        assert!(err(&ROS_LEFT.replace("  cols: 4\n", "  cols: 3\n"))
            .contains("projection_matrix: cols is 3, expected 4"));
        assert!(err("a: [1, 2").starts_with("cam.yaml: not YAML"));
        assert!(err("a: 1").contains("neither a ROS camera_info file"));
        let l = parse_camera(ROS_LEFT, p, Side::Left).unwrap();
        let wrong_way = parse_camera(&right_of(ROS_LEFT, 48.0), p, Side::Right).unwrap();
        let e = StereoCalibration::new(l, wrong_way, p, Path::new("right.yaml")).unwrap_err();
        assert!(e
            .to_string()
            .starts_with("right.yaml: projection_matrix: Tx gives a baseline"));
    }

    #[test]
    fn an_opencv_file_reads_as_the_ros_pair() {
        let text = "%YAML:1.0
---
K1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.0000000000000001e-01, 1.0000000000000000e-02, 0., 0., 0. ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.0000000000000001e-01, 1.0000000000000000e-02, 0., 0., 0. ]
R1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
R2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
P1: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 480., 0., 320., 0., 0., 480., 240., 0., 0., 0., 1., 0. ]
P2: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 480., 0., 320., -48., 0., 480., 240., 0., 0., 0., 1., 0. ]
";
        let p = Path::new("stereo.yml");
        let (l, r) = (
            parse_camera(text, p, Side::Left).unwrap(),
            parse_camera(text, p, Side::Right).unwrap(),
        );
        let ros = Path::new("cam.yaml");
        let (rl, rr) = (
            parse_camera(ROS_LEFT, ros, Side::Left).unwrap(),
            parse_camera(&right_of(ROS_LEFT, -48.0), ros, Side::Right).unwrap(),
        );
        assert_eq!(
            (l.k, l.distortion, l.projection),
            (rl.k, rl.distortion, rl.projection)
        );
        assert_eq!((r.k, r.projection), (rr.k, rr.projection));
        let a = StereoCalibration::new(l, r, p, p).unwrap();
        let b = StereoCalibration::new(rl, rr, ros, ros).unwrap();
        assert_eq!(
            a.rectification_map(Side::Right, 64, 48),
            b.rectification_map(Side::Right, 64, 48)
        );
    }

    /// stereoRectify's result makes every scene point fall on one line in both rectified
    /// images, with the disparity f·B/Z of the rectified frame.
    #[test]
    fn rectifying_r_and_t_aligns_the_lines() {
        let k = Matrix3::new(500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0);
        // The right camera turned a little and set 0.12 m to the right.
        let r = Rotation3::from_euler_angles(0.01, -0.03, 0.02).into_inner();
        let centre = Vector3::new(0.12, 0.004, -0.002);
        let t = -r * centre;
        let s = stereo_rectify(&k, &k, &r, &t).unwrap();
        for point in [
            Vector3::new(0.3, -0.2, 2.0),
            Vector3::new(-1.0, 0.5, 5.0),
            Vector3::new(0.0, 0.0, 1.0),
        ] {
            let left = s.r1 * point;
            let right = s.r2 * (r * point + t);
            let project = |p: &Matrix3x4<f64>, x: &Vector3<f64>| {
                let h = p * x.push(1.0);
                (h.x / h.z, h.y / h.z)
            };
            // P2 carries the baseline: project the right camera's own coordinates with P1.
            let (ul, vl) = project(&s.p1, &left);
            let (ur, vr) = project(&s.p1, &right);
            assert!((vl - vr).abs() < 1e-9, "{vl} vs {vr}");
            let baseline = -s.p2[(0, 3)] / s.p2[(0, 0)];
            assert!((baseline - centre.norm()).abs() < 1e-9);
            assert!(((ul - ur) - 500.0 * baseline / left.z).abs() < 1e-6);
        }
    }
}
