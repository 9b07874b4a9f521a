//! IV, 3-SPACE FORM, end to end: order imposed, outlines stacked, surface scope refined,
//! polygons covered, points projected through the rig into the robot's 3-space.

use crate::order::{impose_order, OrderRule};
use crate::outline::{ladders, rungs_of, Rung, StereoVertex};
use crate::polygons::{cover, Covering, Polygon};
use crate::rig::Camera;
use crate::scope::{surface_scope, ScopeParams, ScopeStats};
use nalgebra::Point3;
use protocol::pfm::DisparityMap;
use protocol::{Fusion, Mesh, RigCamera, Span};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildParams {
    pub order: OrderRule,
    pub scope: ScopeParams,
    /// The "point is in current plane" tolerance, pixels of disparity.
    pub plane_tolerance_px: f64,
    /// See [`crate::polygons::Covering::gradient_limit`].
    pub gradient_limit: Option<f64>,
}

impl BuildParams {
    /// The defaults for a fusion of images block-averaged `block`×`block`: the surface scope's
    /// distances are the input images' ([`ScopeParams::at_block`]); the plane tolerance stays
    /// one fused pixel, the step of the disparities it absorbs.
    pub fn at_block(block: u32) -> Self {
        BuildParams {
            order: OrderRule::default(),
            scope: ScopeParams::at_block(block),
            plane_tolerance_px: 1.0,
            gradient_limit: Some(1.0),
        }
    }
}

impl Default for BuildParams {
    /// At the images' own size ([`BuildParams::at_block`] 1).
    fn default() -> Self {
        BuildParams::at_block(1)
    }
}

/// Counts of what 3-BUILD did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BuildStats {
    pub points_in: u32,
    pub points_kept: u32,
    /// Steregions with at least one point after ordering.
    pub matches_kept: u32,
    pub scope: ScopeStats,
    pub ladders: u32,
}

/// The partial mold of the visual surfaces.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub frame: u64,
    /// The left image the stereo coordinates refer to.
    pub width: u32,
    pub height: u32,
    /// Each vertex in stereo space and in the robot frame (metres).
    pub stereo: Vec<StereoVertex>,
    pub positions: Vec<Point3<f64>>,
    pub polygons: Vec<Polygon>,
    /// Rungs that stand alone (a part one line high): no area, but a place in space.
    pub edges: Vec<([u32; 2], u32)>,
    pub stats: BuildStats,
}

/// 3-BUILD of one fusion.
/// The mold's outline before its covering: order imposed, each kept match's points stacked as
/// rungs (with EYES's sub-pixel disparities where it located them), and the surface scope's
/// rungs added. Also the points kept of each steregion, and what the scope did.
pub struct Outline {
    pub rungs: Vec<Rung>,
    pub stereo: Vec<StereoVertex>,
    pub kept: Vec<u32>,
    pub scope: ScopeStats,
}

/// [`Outline`] of `fusion` (what [`build`] covers; diagnoses of the mold read it too).
pub fn outline(fusion: &Fusion, params: &BuildParams) -> Outline {
    let kept = impose_order(fusion, params.order);
    let mut stereo: Vec<StereoVertex> = Vec::new();
    let mut rungs = Vec::new();
    for (s, points) in kept.iter().enumerate() {
        // The kept points are an ordered subsequence of the steregion's: walked beside them,
        // each finds its sub-pixel disparity (issue 13) where EYES located one.
        let first = fusion.steregions[s].points.start as usize;
        let all = fusion.points_of(s);
        let mut at = 0;
        rungs.extend(rungs_of(s as u32, points, &mut |p| {
            while at < all.len() && all[at] != *p {
                at += 1;
            }
            let mut vertex = StereoVertex::of(p);
            if at < all.len() {
                vertex.disparity = fusion.disparity_of(first + at) as f64;
            }
            stereo.push(vertex);
            stereo.len() as u32 - 1
        }));
    }
    let size: Vec<u32> = kept.iter().map(|k| k.len() as u32).collect();
    let (rungs, stereo, scope) = surface_scope(&rungs, &stereo, &size, &params.scope);
    Outline {
        rungs,
        stereo,
        kept: size,
        scope,
    }
}

pub fn build(fusion: &Fusion, camera: &Camera, params: &BuildParams) -> Model {
    let Outline {
        rungs,
        stereo,
        kept: size,
        scope,
    } = outline(fusion, params);
    let ladders = ladders(&rungs);
    let (mut polygons, mut edges) = (Vec::new(), Vec::new());
    let covering = Covering {
        tolerance_px: params.plane_tolerance_px,
        gradient_limit: params.gradient_limit,
    };
    for ladder in &ladders {
        cover(
            ladder,
            &rungs,
            &stereo,
            &covering,
            &mut polygons,
            &mut edges,
        );
    }
    // Keep only the vertices in use, renumbered in order of first use.
    let mut index = vec![u32::MAX; stereo.len()];
    let mut used = Vec::new();
    let mut renumber = |v: &mut u32| {
        if index[*v as usize] == u32::MAX {
            index[*v as usize] = used.len() as u32;
            used.push(stereo[*v as usize]);
        }
        *v = index[*v as usize];
    };
    for p in &mut polygons {
        p.ring.iter_mut().for_each(&mut renumber);
        p.triangles.iter_mut().flatten().for_each(&mut renumber);
    }
    for (e, _) in &mut edges {
        e.iter_mut().for_each(&mut renumber);
    }
    let positions = used
        .iter()
        .map(|v| camera.robot_point(v.line, v.column_left, v.disparity))
        .collect();
    let stats = BuildStats {
        points_in: fusion.points.len() as u32,
        points_kept: size.iter().sum(),
        matches_kept: size.iter().filter(|&&n| n > 0).count() as u32,
        scope,
        ladders: ladders.len() as u32,
    };
    Model {
        frame: fusion.frame,
        width: fusion.width,
        height: fusion.height,
        stereo: used,
        positions,
        polygons,
        edges,
        stats,
    }
}

impl Model {
    /// The `Mesh` message of the model (polygons only; edges have no face), with the camera
    /// of the input images and the frame's disparity map.
    pub fn to_message(&self, camera: RigCamera, disparity: Option<(DisparityMap, u32)>) -> Mesh {
        let mut mesh = Mesh {
            frame: self.frame,
            vertices: self
                .positions
                .iter()
                .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                .collect(),
            polygons: Vec::with_capacity(self.polygons.len()),
            indices: Vec::new(),
            polygon_steregion: self.polygons.iter().map(|p| p.steregion).collect(),
            polygon_triangles: Vec::with_capacity(self.polygons.len()),
            triangles: Vec::new(),
            disparity,
            camera,
        };
        for p in &self.polygons {
            mesh.polygons.push(Span {
                start: mesh.indices.len() as u32,
                len: p.ring.len() as u32,
            });
            mesh.indices.extend(&p.ring);
            mesh.polygon_triangles.push(Span {
                start: mesh.triangles.len() as u32,
                len: p.triangles.len() as u32,
            });
            mesh.triangles.extend(&p.triangles);
        }
        mesh
    }
}
