//! The files of a run (DESIGN.md, outputs): `mesh.ply` (binary little-endian, metres, robot
//! frame, faces as vertex index lists with their steregion, lone rungs as edges), `mesh.obj`,
//! and `disparity.pfm` (Middlebury's convention: float32, rows bottom to top, negative scale
//! for little-endian, unknown = +inf). Writers produce bytes; the binary writes the files.

use crate::disparity::DisparityMap;
use crate::model::Model;
use std::fmt::Write as _;

/// `mesh.ply`: vertices (float x, y, z), faces (uint-counted int lists, int steregion), edges.
pub fn ply(model: &Model) -> Vec<u8> {
    let mut header = String::new();
    header.push_str("ply\nformat binary_little_endian 1.0\n");
    let _ = writeln!(header, "comment stereopsis 3-BUILD frame {}", model.frame);
    header.push_str("comment metres, robot frame: x right, y up, z forward\n");
    let _ = writeln!(header, "element vertex {}", model.positions.len());
    header.push_str("property float x\nproperty float y\nproperty float z\n");
    let _ = writeln!(header, "element face {}", model.polygons.len());
    header.push_str("property list uint int vertex_indices\nproperty int steregion\n");
    let _ = writeln!(header, "element edge {}", model.edges.len());
    header.push_str(
        "property int vertex1\nproperty int vertex2\nproperty int steregion\nend_header\n",
    );
    let mut out = header.into_bytes();
    for p in &model.positions {
        for c in [p.x, p.y, p.z] {
            out.extend((c as f32).to_le_bytes());
        }
    }
    for polygon in &model.polygons {
        out.extend((polygon.ring.len() as u32).to_le_bytes());
        for &v in &polygon.ring {
            out.extend((v as i32).to_le_bytes());
        }
        out.extend((polygon.steregion as i32).to_le_bytes());
    }
    for ([a, b], s) in &model.edges {
        for v in [*a, *b, *s] {
            out.extend((v as i32).to_le_bytes());
        }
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
    let mut out = format!("Pf\n{} {}\n-1\n", map.width, map.height).into_bytes();
    out.reserve(map.values.len() * 4);
    for y in (0..map.height).rev() {
        for x in 0..map.width {
            out.extend(map.get(x, y).to_le_bytes());
        }
    }
    out
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PfmError {
    #[error("not a grey PFM file (header {0:?})")]
    Header(String),
    #[error("PFM of {width}×{height} needs {needed} bytes of data, has {actual}")]
    Truncated {
        width: u32,
        height: u32,
        needed: usize,
        actual: usize,
    },
}

/// Reads a grey PFM (either byte order), as Middlebury's ground truth files are.
pub fn read_pfm(bytes: &[u8]) -> Result<DisparityMap, PfmError> {
    // Three whitespace-separated header tokens after the magic, one whitespace byte after the last.
    let mut tokens = Vec::new();
    let mut at = 0;
    while tokens.len() < 4 {
        while at < bytes.len() && bytes[at].is_ascii_whitespace() {
            at += 1;
        }
        let start = at;
        while at < bytes.len() && !bytes[at].is_ascii_whitespace() {
            at += 1;
        }
        if start == at || at - start > 32 {
            return Err(PfmError::Header(
                String::from_utf8_lossy(&bytes[..at.min(64)]).into(),
            ));
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..at]).into_owned());
    }
    let bad = || PfmError::Header(tokens.join(" "));
    let (width, height, scale): (u32, u32, f64) = match (
        tokens[0].as_str(),
        tokens[1].parse(),
        tokens[2].parse(),
        tokens[3].parse(),
    ) {
        ("Pf", Ok(w), Ok(h), Ok(s)) if w > 0 && h > 0 && s != 0.0 => (w, h, s),
        _ => return Err(bad()),
    };
    let data = &bytes[(at + 1).min(bytes.len())..];
    let needed = width as usize * height as usize * 4;
    if data.len() < needed {
        return Err(PfmError::Truncated {
            width,
            height,
            needed,
            actual: data.len(),
        });
    }
    let mut values = vec![0f32; width as usize * height as usize];
    for (k, chunk) in data[..needed].chunks_exact(4).enumerate() {
        let raw = [chunk[0], chunk[1], chunk[2], chunk[3]];
        let v = if scale < 0.0 {
            f32::from_le_bytes(raw)
        } else {
            f32::from_be_bytes(raw)
        };
        let (x, y) = (k % width as usize, k / width as usize);
        values[(height as usize - 1 - y) * width as usize + x] = v;
    }
    Ok(DisparityMap {
        width,
        height,
        values,
    })
}
