//! The polygons of 3-BUILD (thesis IV), as sent on `stereopsis/mesh`: the partial mold of the
//! visual surfaces in the robot's 3-space (metres; x right, y up, z forward; origin midway
//! between the focal points unless the rig file gives a pose).

use crate::network::Span;
use serde::{Deserialize, Serialize};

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
        for (k, span) in self.polygons.iter().enumerate() {
            if !span.within(self.indices.len()) || span.len < 3 {
                return Err(format!("polygon {k}: ring {span:?} invalid"));
            }
        }
        if let Some(i) = self
            .indices
            .iter()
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
        Ok(())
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
