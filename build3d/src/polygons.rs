//! IV: "How is a match's dotted outline in 3-Space covered by polygons? 3-BUILD starts at the
//! top and moves down. The first three non-linear points ... define the plane for the first
//! polygon. Successive points are included if they are in the same plane. When a point is
//! encountered that fails the 'point is in current plane' test, the current polygon is
//! concluded and a new plane is defined ... by using the new point and the last two points of
//! the polygon just concluded."
//!
//! Readings. The test is made in stereo space (column, line, disparity): a plane in 3-space is
//! exactly a plane there (disparity is affine in the image over a 3-D plane), and the
//! tolerance is then in the unit the fusion measured, pixels of disparity — a tolerance in
//! metres would be far too strict near the robot and too loose far away. The current plane is
//! the least-squares plane of the polygon's points so far (the first three non-collinear
//! points define it exactly, as in the thesis; later points only steady it against the
//! one-pixel quantisation of disparity). Points are taken rung by rung, west then east; the
//! "last two points" of a concluded polygon are its last rung, which the next polygon shares,
//! so consecutive polygons of a ladder share an edge and leave no crack.

use crate::outline::{Rung, StereoVertex};
use nalgebra::{Matrix3, Vector3};

/// A planar polygon of the mold.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    /// Vertex ring, counter-clockwise seen from the cameras: down the east side, up the west.
    pub ring: Vec<u32>,
    /// The same surface as triangles (for rasterisation and views).
    pub triangles: Vec<[u32; 3]>,
    pub steregion: u32,
}

/// The running least-squares plane d = a·x + b·y + c of a polygon's points.
#[derive(Default)]
struct Plane {
    n: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
    sd: f64,
    sxd: f64,
    syd: f64,
    fit: Option<Vector3<f64>>,
}

impl Plane {
    fn add(&mut self, v: &StereoVertex) {
        let (x, y, d) = (v.column_left, v.line, v.disparity);
        self.n += 1.0;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.sxy += x * y;
        self.syy += y * y;
        self.sd += d;
        self.sxd += x * d;
        self.syd += y * d;
        // Non-collinear once the points' spread in the image has area.
        let cxx = self.sxx - self.sx * self.sx / self.n;
        let cyy = self.syy - self.sy * self.sy / self.n;
        let cxy = self.sxy - self.sx * self.sy / self.n;
        self.fit = if cxx * cyy - cxy * cxy > 1e-6 * self.n * self.n {
            let m = Matrix3::new(
                self.sxx, self.sxy, self.sx, self.sxy, self.syy, self.sy, self.sx, self.sy, self.n,
            );
            m.lu().solve(&Vector3::new(self.sxd, self.syd, self.sd))
        } else {
            None
        };
    }

    fn holds(&self, v: &StereoVertex, tolerance: f64) -> bool {
        match self.fit {
            None => true,
            Some(p) => (p.x * v.column_left + p.y * v.line + p.z - v.disparity).abs() <= tolerance,
        }
    }
}

/// How a ladder is covered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covering {
    /// The "point is in current plane" tolerance, pixels of disparity.
    pub tolerance_px: f64,
    /// The disparity gradient limit (disparity change per pixel of image distance) beyond
    /// which two points of an outline are not taken to be one surface; `None`: the thesis's
    /// covering, which spans every jump.
    pub gradient_limit: Option<f64>,
}

/// Covers one ladder (rung indices, top to bottom) with planar polygons. A ladder of a single
/// rung has no area: it comes back as an edge (or nothing, for a single point).
///
/// Refinement (not in the thesis): with a gradient limit, a ladder is first cut where its
/// outline jumps in depth — between consecutive rungs whose ends change disparity faster than
/// the limit allows over their distance in the image, and around a rung whose two ends do —
/// so that no polygon hangs a curtain across a depth discontinuity: a region's boundary that
/// was fused at two depths (half on a near surface, half on a far one) is not one surface.
/// The limit is Pollard, Mayhew and Frisby's disparity gradient limit (about 1 for surfaces
/// humans fuse).
pub fn cover(
    ladder: &[usize],
    rungs: &[Rung],
    vertices: &[StereoVertex],
    covering: &Covering,
    polygons: &mut Vec<Polygon>,
    edges: &mut Vec<([u32; 2], u32)>,
) {
    let Some(limit) = covering.gradient_limit else {
        cover_surface(
            ladder,
            rungs,
            vertices,
            covering.tolerance_px,
            polygons,
            edges,
        );
        return;
    };
    let v = |i: u32| &vertices[i as usize];
    let smooth = |a: &StereoVertex, b: &StereoVertex| {
        let distance = (a.column_left - b.column_left).hypot(a.line - b.line);
        (a.disparity - b.disparity).abs() <= limit * distance + covering.tolerance_px
    };
    let torn = |r: &Rung| !smooth(v(r.west), v(r.east));
    let mut start = 0;
    for i in 0..=ladder.len() {
        let cut = i == ladder.len()
            || torn(&rungs[ladder[i]])
            || (i > start && {
                let (a, b) = (&rungs[ladder[i - 1]], &rungs[ladder[i]]);
                !(smooth(v(a.west), v(b.west)) && smooth(v(a.east), v(b.east)))
            });
        if cut {
            if i > start {
                cover_surface(
                    &ladder[start..i],
                    rungs,
                    vertices,
                    covering.tolerance_px,
                    polygons,
                    edges,
                );
            }
            // A torn rung is left out; otherwise the next run starts here.
            start = if i < ladder.len() && torn(&rungs[ladder[i]]) {
                i + 1
            } else {
                i
            };
        }
    }
}

/// The thesis's covering of one run of rungs.
fn cover_surface(
    ladder: &[usize],
    rungs: &[Rung],
    vertices: &[StereoVertex],
    tolerance_px: f64,
    polygons: &mut Vec<Polygon>,
    edges: &mut Vec<([u32; 2], u32)>,
) {
    let owner = rungs[ladder[0]].owner;
    if ladder.len() == 1 {
        let r = &rungs[ladder[0]];
        if r.west != r.east {
            edges.push(([r.west, r.east], owner));
        }
        return;
    }
    let v = |i: u32| &vertices[i as usize];
    let mut plane = Plane::default();
    let mut start = 0;
    plane.add(v(rungs[ladder[0]].west));
    plane.add(v(rungs[ladder[0]].east));
    for i in 1..ladder.len() {
        let r = &rungs[ladder[i]];
        if !(plane.holds(v(r.west), tolerance_px) && plane.holds(v(r.east), tolerance_px)) {
            emit(&ladder[start..i], rungs, owner, polygons, edges);
            start = i - 1;
            plane = Plane::default();
            let last = &rungs[ladder[start]];
            plane.add(v(last.west));
            plane.add(v(last.east));
        }
        plane.add(v(r.west));
        plane.add(v(r.east));
    }
    emit(&ladder[start..], rungs, owner, polygons, edges);
}

fn emit(
    part: &[usize],
    rungs: &[Rung],
    owner: u32,
    polygons: &mut Vec<Polygon>,
    edges: &mut Vec<([u32; 2], u32)>,
) {
    let west: Vec<u32> = part.iter().map(|&i| rungs[i].west).collect();
    let east: Vec<u32> = part.iter().map(|&i| rungs[i].east).collect();
    let mut ring: Vec<u32> = Vec::with_capacity(2 * part.len());
    ring.push(west[0]);
    ring.extend(&east);
    ring.extend(west[1..].iter().rev());
    ring.dedup();
    while ring.len() > 1 && ring.first() == ring.last() {
        ring.pop();
    }
    let mut triangles = Vec::with_capacity(2 * part.len());
    for i in 0..part.len() - 1 {
        for t in [
            [west[i], east[i], east[i + 1]],
            [west[i], east[i + 1], west[i + 1]],
        ] {
            if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                triangles.push(t);
            }
        }
    }
    if ring.len() >= 3 && !triangles.is_empty() {
        polygons.push(Polygon {
            ring,
            triangles,
            steregion: owner,
        });
    } else if ring.len() == 2 {
        edges.push(([ring[0], ring[1]], owner));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ladder of `lines` rungs from column 0 to 10 with disparity `d(x, y)`.
    fn ladder(lines: u32, d: impl Fn(f64, f64) -> f64) -> (Vec<Rung>, Vec<StereoVertex>) {
        let mut vertices = Vec::new();
        let mut rungs = Vec::new();
        for y in 0..lines {
            for x in [0.0, 10.0] {
                vertices.push(StereoVertex {
                    line: y as f64,
                    column_left: x,
                    disparity: d(x, y as f64),
                });
            }
            rungs.push(Rung {
                line: y,
                west: 2 * y,
                east: 2 * y + 1,
                west_column: 0,
                east_column: 10,
                owner: 3,
                partner: None,
            });
        }
        (rungs, vertices)
    }

    fn run(rungs: &[Rung], vertices: &[StereoVertex]) -> Vec<Polygon> {
        let (mut polygons, mut edges) = (Vec::new(), Vec::new());
        let all: Vec<usize> = (0..rungs.len()).collect();
        let covering = Covering {
            tolerance_px: 1.0,
            gradient_limit: None,
        };
        cover(&all, rungs, vertices, &covering, &mut polygons, &mut edges);
        polygons
    }

    #[test]
    fn a_plane_is_one_polygon() {
        let (rungs, vertices) = ladder(20, |x, y| 5.0 + 0.3 * x + 0.2 * y);
        let polygons = run(&rungs, &vertices);
        assert_eq!(polygons.len(), 1);
        assert_eq!(polygons[0].ring.len(), 40);
        assert_eq!(polygons[0].triangles.len(), 38);
        assert_eq!(polygons[0].ring[..3], [0, 1, 3]);
    }

    #[test]
    fn a_crease_starts_a_new_plane_sharing_the_last_rung() {
        // A roof: disparity rises to line 10, then falls.
        let (rungs, vertices) = ladder(21, |_, y| 20.0 - 3.0 * (y - 10.0).abs());
        let polygons = run(&rungs, &vertices);
        assert_eq!(polygons.len(), 2);
        let shared: Vec<&u32> = polygons[0]
            .ring
            .iter()
            .filter(|v| polygons[1].ring.contains(v))
            .collect();
        assert_eq!(shared.len(), 2);
    }

    #[test]
    fn a_depth_jump_is_cut_under_the_gradient_limit() {
        let (rungs, vertices) = ladder(20, |_, y| if y < 10.0 { 3.0 } else { 12.0 });
        // The thesis's covering hangs a curtain polygon across the jump.
        assert_eq!(run(&rungs, &vertices).len(), 3);
        let (mut polygons, mut edges) = (Vec::new(), Vec::new());
        let covering = Covering {
            tolerance_px: 1.0,
            gradient_limit: Some(1.0),
        };
        let all: Vec<usize> = (0..rungs.len()).collect();
        cover(
            &all,
            &rungs,
            &vertices,
            &covering,
            &mut polygons,
            &mut edges,
        );
        assert_eq!(polygons.len(), 2);
        assert!(polygons
            .iter()
            .all(|p| p.ring.iter().all(|&v| vertices[v as usize].line < 10.0)
                || p.ring.iter().all(|&v| vertices[v as usize].line >= 10.0)));
    }

    #[test]
    fn quantised_disparity_on_a_slant_stays_one_polygon() {
        let (rungs, vertices) = ladder(40, |x, y| (3.0 + 0.17 * x + 0.31 * y).round());
        assert_eq!(run(&rungs, &vertices).len(), 1);
    }
}
