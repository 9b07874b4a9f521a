//! The super-network of steregions (thesis III D, III E) that EYES passes to 3-BUILD: for every
//! steregion its parts, doubts, minimum disparity and fused boundary points, line by line, so
//! that 3-BUILD needs no network again. Lists are spans of shared pools, as in `RegionNetwork`.

use crate::network::Span;
use serde::{Deserialize, Serialize};

/// One fused boundary point: the same boundary at `column_left` in the left image and
/// `column_right` in the right, on `line`; disparity = column_left − column_right ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FusedPoint {
    pub line: u32,
    pub column_left: u32,
    pub column_right: u32,
    /// An east boundary of the match (else a west one).
    pub east: bool,
}

/// STEREGION, as sent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SteregionRecord {
    /// Spans of [`Fusion::parts`]: left regions, then right regions.
    pub left_parts: Span,
    pub right_parts: Span,
    pub local_doubt: f32,
    pub total_doubt: f32,
    pub minimum_disparity: u32,
    /// Span of [`Fusion::points`], by line then west to east.
    pub points: Span,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fusion {
    pub frame: u64,
    /// The size of the left image (the reference of the disparities).
    pub width: u32,
    pub height: u32,
    pub max_disparity: u32,
    pub steregions: Vec<SteregionRecord>,
    pub parts: Vec<u32>,
    pub points: Vec<FusedPoint>,
    /// Regions left unmatched.
    pub unfused_left: Vec<u32>,
    pub unfused_right: Vec<u32>,
    /// Per point of [`Fusion::points`], its disparity to a fraction of a pixel (issue 13: EYES
    /// locates each point again on the intensity images); empty when it was not located, and
    /// then a point's disparity is `column_left − column_right`.
    pub subpixel: Vec<f32>,
    /// Both input images at their own size (the originals of block-averaged networks), when
    /// the eyes sent them: for 3-BUILD's per-pixel step (issue 14).
    pub images: Option<(crate::GreyImage, crate::GreyImage)>,
    /// The block factor the fused images were averaged from `images` by (1 without them).
    pub block: u32,
}

/// How far a point's sub-pixel disparity may lie from its integer one, in pixels of the fused
/// image: EYES's search and descent (`eyes::subpixel::FULL_SIZE_DESCENT`, 16 full-size pixels,
/// at block 1 as many fused ones) and half a pixel of interpolation.
pub const MAX_SUBPIXEL_SHIFT: f32 = 16.5;

impl Fusion {
    pub fn left_parts_of(&self, s: usize) -> &[u32] {
        &self.parts[self.steregions[s].left_parts.range()]
    }

    pub fn right_parts_of(&self, s: usize) -> &[u32] {
        &self.parts[self.steregions[s].right_parts.range()]
    }

    pub fn points_of(&self, s: usize) -> &[FusedPoint] {
        &self.points[self.steregions[s].points.range()]
    }

    /// The disparity of point `k` of [`Fusion::points`]: its sub-pixel one where located.
    pub fn disparity_of(&self, k: usize) -> f32 {
        match self.subpixel.get(k) {
            Some(&d) => d,
            None => (self.points[k].column_left - self.points[k].column_right) as f32,
        }
    }

    /// Every span inside its pool, every point inside the image with a disparity in range.
    pub fn check(&self) -> Result<(), String> {
        for (k, s) in self.steregions.iter().enumerate() {
            // Doubts lie in [0, 20] (local in [0, 10]); NaN would disorder every ranking.
            let doubt = |v: f32, most: f32| (0.0..=most).contains(&v);
            if !doubt(s.local_doubt, 10.0) || !doubt(s.total_doubt, 20.0) {
                return Err(format!(
                    "steregion {k}: doubts {} / {} outside [0, 10] / [0, 20]",
                    s.local_doubt, s.total_doubt
                ));
            }
            for (span, pool, name) in [
                (s.left_parts, self.parts.len(), "left parts"),
                (s.right_parts, self.parts.len(), "right parts"),
                (s.points, self.points.len(), "points"),
            ] {
                if !span.within(pool) {
                    return Err(format!(
                        "steregion {k}: {name} span {span:?} outside its pool of {pool}"
                    ));
                }
            }
        }
        if let Some((l, r)) = &self.images {
            l.check().map_err(|p| format!("left image: {p}"))?;
            r.check().map_err(|p| format!("right image: {p}"))?;
            let (k, kh) = (l.width / self.width.max(1), l.height / self.height.max(1));
            if (l.width, l.height) != (r.width, r.height)
                || k == 0
                || k != kh
                || l.width / k != self.width
                || l.height / k != self.height
            {
                return Err(format!(
                    "images of {}×{} and {}×{} for a fusion of {}×{}",
                    l.width, l.height, r.width, r.height, self.width, self.height
                ));
            }
        }
        if !self.subpixel.is_empty() && self.subpixel.len() != self.points.len() {
            return Err(format!(
                "{} sub-pixel disparities for {} points",
                self.subpixel.len(),
                self.points.len()
            ));
        }
        for (k, &d) in self.subpixel.iter().enumerate() {
            let p = &self.points[k];
            let integer = p.column_left as f32 - p.column_right as f32;
            let ok = d.is_finite()
                && (0.0..=self.max_disparity as f32).contains(&d)
                && (d - integer).abs() <= MAX_SUBPIXEL_SHIFT;
            if !ok {
                return Err(format!(
                    "point {k}: sub-pixel disparity {d} outside [0, {}] or far from its integer one",
                    self.max_disparity
                ));
            }
        }
        for p in &self.points {
            let ok = p.line < self.height
                && p.column_left < self.width
                && p.column_right <= p.column_left
                && p.column_left - p.column_right <= self.max_disparity;
            if !ok {
                return Err(format!(
                    "fused point {p:?} outside the image or the disparity range"
                ));
            }
        }
        Ok(())
    }
}

impl crate::Message for Fusion {
    const KIND: crate::MessageKind = crate::MessageKind::Fusion;

    fn frame(&self) -> u64 {
        self.frame
    }

    fn validate(&self) -> Result<(), String> {
        self.check()
    }
}
