//! The disparity file of a run (DESIGN.md, outputs), written by build3d and read by the
//! launcher's evaluation: PFM as Middlebury uses it — "Pf" (grey), width and height, a scale
//! whose sign gives the byte order (negative: little-endian), then float32 rows from the
//! bottom line up; unknown disparity is +inf.

/// A left-referenced disparity map, row-major from the top line; +inf = unknown.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DisparityMap {
    pub width: u32,
    pub height: u32,
    pub values: Vec<f32>,
}

impl DisparityMap {
    pub fn get(&self, x: u32, y: u32) -> f32 {
        self.values[(y * self.width + x) as usize]
    }

    /// Pixels with a disparity.
    pub fn known(&self) -> usize {
        self.values.iter().filter(|v| v.is_finite()).count()
    }

    /// The PFM file (little-endian).
    pub fn to_pfm(&self) -> Vec<u8> {
        let mut out = format!("Pf\n{} {}\n-1\n", self.width, self.height).into_bytes();
        out.reserve(self.values.len() * 4);
        for y in (0..self.height).rev() {
            for x in 0..self.width {
                out.extend(self.get(x, y).to_le_bytes());
            }
        }
        out
    }

    /// Reads a grey PFM of either byte order.
    pub fn from_pfm(bytes: &[u8]) -> Result<DisparityMap, PfmError> {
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
        let parsed = (
            tokens[1].parse::<u32>(),
            tokens[2].parse::<u32>(),
            tokens[3].parse::<f64>(),
        );
        let (width, height, scale) = match (tokens[0].as_str(), parsed) {
            ("Pf", (Ok(w), Ok(h), Ok(s))) if w > 0 && h > 0 && s != 0.0 && s.is_finite() => {
                (w, h, s)
            }
            _ => return Err(PfmError::Header(tokens.join(" "))),
        };
        // One whitespace byte ends the header.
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
        for (k, c) in data[..needed].chunks_exact(4).enumerate() {
            let raw = [c[0], c[1], c[2], c[3]];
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
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PfmError {
    #[error("not a grey PFM file (header {0:?})")]
    Header(String),
    #[error("a PFM of {width}×{height} needs {needed} bytes of data, has {actual}")]
    Truncated {
        width: u32,
        height: u32,
        needed: usize,
        actual: usize,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_unknown_as_infinity_and_rows_in_order() {
        let map = DisparityMap {
            width: 3,
            height: 2,
            values: vec![1.0, 2.5, f32::INFINITY, 0.0, -1.0, 7.25],
        };
        assert_eq!(DisparityMap::from_pfm(&map.to_pfm()).unwrap(), map);
        assert!(DisparityMap::from_pfm(b"Pf\n4 4\n-1\n\0\0").is_err());
        assert!(DisparityMap::from_pfm(b"P6\n4 4\n255\n").is_err());
        assert!(DisparityMap::from_pfm(b"").is_err());
    }
}
