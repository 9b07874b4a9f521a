//! The files of a run (DESIGN.md, outputs): `mesh.ply` (binary little-endian, metres, robot
//! frame, triangles with their steregion and polygon), `mesh.obj` (polygons, lone rungs as lines),
//! and `disparity.pfm` (Middlebury's convention: float32, rows bottom to top, negative scale
//! for little-endian, unknown = +inf). Writers produce bytes; the binary writes the files.

use crate::disparity::DisparityMap;
use crate::model::Model;
use std::fmt::Write as _;

/// `mesh.ply`: vertices (float x, y, z) and triangles (uchar-counted int lists of 3) with the
/// steregion and the polygon (of the thesis's covering, numbered in the model's order) each
/// belongs to, so that trimesh, Open3D and MeshLab open it (issue 14). Lone rungs have no face:
/// they are in `mesh.obj` as lines.
pub fn ply(model: &Model) -> Vec<u8> {
    let triangles: usize = model.polygons.iter().map(|p| p.triangles.len()).sum();
    let mut header = String::new();
    header.push_str("ply\nformat binary_little_endian 1.0\n");
    let _ = writeln!(header, "comment stereopsis 3-BUILD frame {}", model.frame);
    header.push_str("comment metres, robot frame: x right, y up, z forward\n");
    let _ = writeln!(header, "element vertex {}", model.positions.len());
    header.push_str("property float x\nproperty float y\nproperty float z\n");
    let _ = writeln!(header, "element face {triangles}");
    header.push_str(
        "property list uchar int vertex_indices\nproperty int steregion\nproperty int polygon\nend_header\n",
    );
    let mut out = header.into_bytes();
    for p in &model.positions {
        for c in [p.x, p.y, p.z] {
            out.extend((c as f32).to_le_bytes());
        }
    }
    for (k, polygon) in model.polygons.iter().enumerate() {
        for t in &polygon.triangles {
            out.push(3);
            for &v in t {
                out.extend((v as i32).to_le_bytes());
            }
            out.extend((polygon.steregion as i32).to_le_bytes());
            out.extend((k as i32).to_le_bytes());
        }
    }
    out
}

/// `cloud.ply` (issue 16): one point per pixel of `map` with a finite disparity, in metres in
/// the robot frame of `camera` (the camera of the map's images), coloured from `left` (the left
/// image at the map's size; grey 128 without one). Binary little-endian, float x, y, z and uchar
/// red, green, blue: what trimesh, Open3D and PCL read. Points are in the map's line order.
pub fn cloud(
    map: &DisparityMap,
    camera: &crate::rig::Camera,
    left: Option<&protocol::GreyImage>,
) -> Vec<u8> {
    let left = left.filter(|i| i.width == map.width && i.height == map.height);
    let known = map.values.iter().filter(|d| d.is_finite()).count();
    let mut header = String::new();
    header.push_str("ply\nformat binary_little_endian 1.0\n");
    header.push_str("comment stereopsis 3-BUILD: metres, robot frame: x right, y up, z forward\n");
    let _ = writeln!(header, "element vertex {known}");
    header.push_str("property float x\nproperty float y\nproperty float z\n");
    header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n");
    let mut out = header.into_bytes();
    out.reserve(known * 15);
    for (i, &d) in map.values.iter().enumerate() {
        if !d.is_finite() {
            continue;
        }
        let (x, y) = (i as u32 % map.width, i as u32 / map.width);
        let p = camera.robot_point(y as f64, x as f64, d as f64);
        for c in [p.x, p.y, p.z] {
            out.extend((c as f32).to_le_bytes());
        }
        let grey = left.map_or(128, |l| l.pixels[i]);
        out.extend([grey; 3]);
    }
    out
}

/// `mesh.obj`: one group per steregion (`g steregion_N`), faces and lines 1-based.
pub fn obj(model: &Model) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# stereopsis 3-BUILD frame {}; metres, robot frame: x right, y up, z forward",
        model.frame
    );
    for p in &model.positions {
        let _ = writeln!(out, "v {} {} {}", p.x as f32, p.y as f32, p.z as f32);
    }
    let mut group = None;
    let mut start = |out: &mut String, s: u32| {
        if group != Some(s) {
            let _ = writeln!(out, "g steregion_{s}");
            group = Some(s);
        }
    };
    for polygon in &model.polygons {
        start(&mut out, polygon.steregion);
        out.push('f');
        for &v in &polygon.ring {
            let _ = write!(out, " {}", v + 1);
        }
        out.push('\n');
    }
    for ([a, b], s) in &model.edges {
        start(&mut out, *s);
        let _ = writeln!(out, "l {} {}", a + 1, b + 1);
    }
    out
}

/// `disparity.pfm`.
pub fn pfm(map: &DisparityMap) -> Vec<u8> {
    map.to_pfm()
}

/// Reads a grey PFM (either byte order), as Middlebury's ground truth files are.
pub fn read_pfm(bytes: &[u8]) -> Result<DisparityMap, protocol::pfm::PfmError> {
    DisparityMap::from_pfm(bytes)
}
