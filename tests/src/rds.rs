//! Random-dot stereograms with exact ground truth (Julesz): a square raised over a background,
//! made of 2×2-pixel dots; and the per-pixel score of a fusion against it.

use image::{GrayImage, Luma};

/// A stereogram and its truth.
pub struct Stereogram {
    pub left: GrayImage,
    pub right: GrayImage,
    pub size: u32,
    /// Disparity of the background and of the square.
    pub background: u32,
    pub square: u32,
}

impl Stereogram {
    /// `density`: per cent of the dot cells that are dark; `seed`: of the texture.
    pub fn new(size: u32, density: u64, seed: u64) -> Self {
        let (background, square) = (2u32, 6u32);
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            state >> 33
        };
        let cells = size / 2 + 8;
        let texture: Vec<bool> = (0..cells * cells).map(|_| next() % 100 < density).collect();
        let dot = |x: i64, y: i64| -> bool {
            let (cx, cy) = (
                x.div_euclid(2).rem_euclid(cells as i64),
                y.div_euclid(2).rem_euclid(cells as i64),
            );
            texture[(cy as u32 * cells + cx as u32) as usize]
        };
        let mut sg = Stereogram {
            left: GrayImage::new(size, size),
            right: GrayImage::new(size, size),
            size,
            background,
            square,
        };
        let shade = |on: bool| Luma([if on { 40 } else { 210 }]);
        sg.right = GrayImage::from_fn(size, size, |x, y| shade(dot(x as i64, y as i64)));
        let truth: Vec<u32> = (0..size * size)
            .map(|i| sg.truth(i % size, i / size))
            .collect();
        sg.left = GrayImage::from_fn(size, size, |x, y| {
            shade(dot(
                x as i64 - truth[(y * size + x) as usize] as i64,
                y as i64,
            ))
        });
        sg
    }

    fn inside(&self, x: u32, y: u32) -> bool {
        let s = self.size;
        x >= s / 4 && x < 3 * s / 4 && y >= s / 4 && y < 3 * s / 4
    }

    /// The true disparity of left pixel (x, y).
    pub fn truth(&self, x: u32, y: u32) -> u32 {
        if self.inside(x, y) {
            self.square
        } else {
            self.background
        }
    }

    /// Left pixels whose right counterpart is hidden (background uncovered east of the square)
    /// or beyond the right image's west edge.
    pub fn occluded(&self, x: u32, y: u32) -> bool {
        let s = self.size;
        let band = !self.inside(x, y)
            && y >= s / 4
            && y < 3 * s / 4
            && x >= 3 * s / 4
            && x < 3 * s / 4 + (self.square - self.background);
        band || x < self.square
    }

    /// (share of non-occluded pixels with a disparity, share within 1 px of the truth), given a
    /// left-referenced disparity per pixel.
    pub fn score(&self, disparity: &[Option<f32>]) -> (f64, f64) {
        let (mut total, mut dense, mut good) = (0u64, 0u64, 0u64);
        for y in 0..self.size {
            for x in 0..self.size {
                if self.occluded(x, y) {
                    continue;
                }
                total += 1;
                if let Some(d) = disparity[(y * self.size + x) as usize] {
                    dense += 1;
                    good += ((d - self.truth(x, y) as f32).abs() <= 1.0) as u64;
                }
            }
        }
        (dense as f64 / total as f64, good as f64 / total as f64)
    }
}

/// A left-referenced disparity per pixel from a fusion: each pixel of a matched left part takes
/// the disparity of the nearest fused boundary point of its match on its line (the match's
/// minimum disparity where its line has none). 3-BUILD's mesh will interpolate properly; this is
/// the measure EYES can be held to on its own.
pub fn disparity_of(fusion: &eyes::Fusion, left: &protocol::RegionNetwork) -> Vec<Option<f32>> {
    let w = left.width as usize;
    let mut disparity = vec![None; w * left.height as usize];
    for s in &fusion.steregions {
        for &p in &s.left_parts {
            for iv in left.intervals_of(p as usize) {
                let start = s.points.partition_point(|q| q.line < iv.line);
                let on_line: Vec<&eyes::FusedPoint> = s.points[start..]
                    .iter()
                    .take_while(|q| q.line == iv.line)
                    .collect();
                for x in iv.start..=iv.end {
                    let nearest = on_line
                        .iter()
                        .min_by_key(|q| (q.column_left as i64 - x as i64).abs());
                    let d = nearest.map_or(s.minimum_disparity as f32, |q| {
                        q.column_left as f32 - q.column_right as f32
                    });
                    disparity[iv.line as usize * w + x as usize] = Some(d);
                }
            }
        }
    }
    disparity
}

/// Extracts both images with the default parameters, fuses them (maximum disparity 10) and
/// scores the result: (share with a disparity, share within 1 px), the left regions and the
/// steregions.
pub fn fuse_and_score(sg: &Stereogram) -> ((f64, f64), usize, usize) {
    let (ln, fusion) = crate::fuse_images(&sg.left, &sg.right, 10);
    (
        sg.score(&disparity_of(&fusion, &ln)),
        ln.regions.len(),
        fusion.steregions.len(),
    )
}
