//! The polygons of 3-BUILD (thesis IV), as sent on `stereopsis/mesh`: the partial mold of the
//! visual surfaces in the robot's 3-space (metres; x right, y up, z forward; origin midway
//! between the focal points unless the rig file gives a pose), with what a viewer needs beside
//! it (protocol version 3, issue 16): the polygons as triangles, the frame's disparity map at
//! the input's size and the camera the model was projected through.

use crate::network::Span;
use crate::pfm::DisparityMap;
use serde::{Deserialize, Serialize};

/// The rectified rig bound to the disparity map's images (the input images at their own size,
/// unless 3-BUILD worked on the fused, block-averaged ones alone), as 3-BUILD used it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigCamera {
    /// The images' size (the disparity map's).
    pub width: u32,
    pub height: u32,
    /// Focal length and principal point in those images' pixels; baseline in metres.
    pub focal_px: f64,
    pub baseline_m: f64,
    pub cx: f64,
    pub cy: f64,
    /// The rig frame (origin midway between the focal points, x right, y up, z forward) in
    /// the robot frame: a unit quaternion [x, y, z, w], then a translation in metres.
    pub rotation: [f64; 4],
    pub translation: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    pub frame: u64,
    /// Vertex positions in metres.
    pub vertices: Vec<[f32; 3]>,
    /// Each polygon is a span of [`Mesh::indices`]: its vertex ring, counter-clockwise as seen
    /// from the cameras.
    pub polygons: Vec<Span>,
    pub indices: Vec<u32>,
    /// The steregion (index in the `Fusion` message) each polygon models.
    pub polygon_steregion: Vec<u32>,
    /// Each polygon's triangles (a span of [`Mesh::triangles`] per polygon): the same surface
    /// as the ring, for viewers that draw triangles.
    pub polygon_triangles: Vec<Span>,
    pub triangles: Vec<[u32; 3]>,
    /// The frame's disparity map at the input images' size (what `disparity.pfm` holds), and
    /// the largest disparity its colours are scaled to; `None` when the stage sends no map.
    pub disparity: Option<(DisparityMap, u32)>,
    /// The camera of the disparity map (the vertices are in the same robot frame).
    pub camera: RigCamera,
}

impl Mesh {
    pub fn ring_of(&self, polygon: usize) -> &[u32] {
        &self.indices[self.polygons[polygon].range()]
    }

    /// Every span inside the index pool, every index a vertex, every vertex finite, one
    /// steregion per polygon.
    pub fn check(&self) -> Result<(), String> {
        if self.polygon_steregion.len() != self.polygons.len() {
            return Err(format!(
                "{} polygons but {} polygon steregions",
                self.polygons.len(),
                self.polygon_steregion.len()
            ));
        }
        if self.polygon_triangles.len() != self.polygons.len() {
            return Err(format!(
                "{} polygons but {} polygon triangle spans",
                self.polygons.len(),
                self.polygon_triangles.len()
            ));
        }
        for (k, span) in self.polygons.iter().enumerate() {
            if !span.within(self.indices.len()) || span.len < 3 {
                return Err(format!("polygon {k}: ring {span:?} invalid"));
            }
            if !self.polygon_triangles[k].within(self.triangles.len()) {
                return Err(format!(
                    "polygon {k}: triangles {:?} invalid",
                    self.polygon_triangles[k]
                ));
            }
        }
        if let Some(i) = self
            .indices
            .iter()
            .chain(self.triangles.iter().flatten())
            .find(|&&i| i as usize >= self.vertices.len())
        {
            return Err(format!(
                "vertex index {i} of {} vertices",
                self.vertices.len()
            ));
        }
        if let Some(v) = self
            .vertices
            .iter()
            .find(|v| v.iter().any(|c| !c.is_finite()))
        {
            return Err(format!("vertex {v:?} not finite"));
        }
        if let Some((map, _)) = &self.disparity {
            let n = map.width as u64 * map.height as u64;
            if n > crate::MAX_IMAGE_PIXELS || map.values.len() as u64 != n {
                return Err(format!(
                    "a {}×{} disparity map of {} values",
                    map.width,
                    map.height,
                    map.values.len()
                ));
            }
        }
        let c = &self.camera;
        let numbers = [c.focal_px, c.baseline_m, c.cx, c.cy];
        if numbers
            .iter()
            .chain(&c.rotation)
            .chain(&c.translation)
            .any(|v| !v.is_finite())
            || c.focal_px <= 0.0
            || c.baseline_m <= 0.0
        {
            return Err(format!("camera {c:?} invalid"));
        }
        let norm = c.rotation.iter().map(|q| q * q).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(format!(
                "camera rotation {:?} is not a unit quaternion",
                c.rotation
            ));
        }
        Ok(())
    }

    /// The triangles of polygon `polygon`.
    pub fn triangles_of(&self, polygon: usize) -> &[[u32; 3]] {
        &self.triangles[self.polygon_triangles[polygon].range()]
    }
}

impl crate::Message for Mesh {
    const KIND: crate::MessageKind = crate::MessageKind::Mesh;

    fn frame(&self) -> u64 {
        self.frame
    }

    fn validate(&self) -> Result<(), String> {
        self.check()
    }
}
