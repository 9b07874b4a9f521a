//! Issue 14, items 2–3: the per-pixel step, bounded by the steregions. The mold's disparity
//! (the steregions' surfaces rasterised, at the fused images' size) is carried to the input
//! images' own size, and each pixel's disparity is searched again on those images, only within
//! a band spanning the surfaces near it (`nearby`; a pixel no steregion covers is searched
//! among the surfaces around it): the fusion stays the decision-maker, the pixels only place
//! its surfaces. A pixel is kept where the right-referenced map, made the same way, agrees (the
//! left-right check); where it does not, or no surface is near, it is unknown, or filled from
//! its checked neighbours, the background first (see [`Fill`]).
//!
//! Connected pieces of checked pixels smaller than a thousandth of the image are speckles and
//! unknown too.
//!
//! Readings: the cost of a disparity at a pixel is the Hamming distance of census signatures
//! (7×7, one bit per neighbour darker than the centre) summed over a 5×5 box (both grow on
//! images wider than Middlebury's 450: [`default_box_radius`], [`default_census_stride`]), the
//! family of EYES's photometric evidence; the best integer disparity of the band is placed to a
//! fraction of a pixel by a parabola through its neighbours' costs. Each disparity costs the
//! least of its square box and its boxes slanted 1 (up to [`RefineParams::slant`]) pixels of
//! disparity a line, the ground's and floors' (session 19). After the fill, depth edges are
//! moved onto the intensity edges beside them by a weighted median (`median`). The right
//! image's surface is the left one's, each pixel moved by its disparity (the nearer surface
//! wins where two land on one pixel; gaps of a pixel or two left by rounding take the farther
//! side's). Where every
//! disparity of the band costs the same (a patch without texture), the pixel has no evidence
//! and no disparity.

use protocol::pfm::DisparityMap;
use protocol::GreyImage;

mod holes;
mod median;
mod nearby;
mod search;

use holes::{close_small_gaps, filled_with, remove_speckles};
use search::{census, searches, Band, Signatures};
pub use search::{default_box_radius, default_census_stride, MAX_BOX_RADIUS};

/// How the pixels without a checked disparity are given one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fill {
    /// Left unknown (+inf).
    None,
    /// From the nearest checked pixels west, east, north and south: the lower median of those
    /// found, so that of a west and an east one the farther (smaller-disparity) one, the surface
    /// an occluder hides being the background; with more, a vote that does not streak along
    /// the line. A pixel the right camera cannot see, west of its image's edge at the
    /// disparity of the surface east of it, or so near it that the signatures of the search's
    /// box are clipped by that edge, takes that surface.
    #[default]
    Background,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// Half the width of the band around the surface, in pixels of the input images.
    pub band: f32,
    /// How far from a pixel the surfaces its band spans may be, in pixels of the input images
    /// (half the side of a square; 0: the pixel's own surface alone; see `refine::nearby`);
    /// `None`: [`default_reach`] of the images' width.
    pub reach: Option<u32>,
    /// The radius of the box a disparity's cost sums over, in pixels of the input images, at
    /// most [`MAX_BOX_RADIUS`]; `None`: [`default_box_radius`] of the images' width.
    pub box_radius: Option<u32>,
    /// The spacing of the census window's samples, in pixels of the input images; `None`:
    /// [`default_census_stride`] of the images' width.
    pub census_stride: Option<u32>,
    /// The steepest slant of the boxes searched, in pixels of disparity a line: each disparity
    /// costs the least of its boxes of slant 0 (square), 1, …, this (see `search::Search`), so
    /// that a surface descending towards the camera (the ground, a floor) has boxes that lie
    /// on it. 0: the square box alone.
    pub slant: u32,
    /// The radius of the square whose weighted median a pixel near a depth edge may take after
    /// the fill (see `refine::median`), in pixels of the input images; 0: none; `None`:
    /// [`default_median_radius`] of the images' width.
    pub median_radius: Option<u32>,
    /// The largest disagreement of the left and right maps a pixel keeps.
    pub check: f32,
    /// Connected pieces of checked pixels (4-neighbours whose disparities differ by at most
    /// `check`) smaller than this share of the image are speckles, made unknown before the fill
    /// (as OpenCV's filterSpeckles; measured in ARCHITECTURE.md, "Seeing right").
    pub speckle_share: f64,
    pub fill: Fill,
    /// Threads: with two or more, the left and right images' census run side by side, and the
    /// searches share out the tiles' lines (the same result; issue 15).
    pub threads: usize,
}

/// The steepest slant searched unless asked otherwise: 1 pixel of disparity a line. On
/// Teddy's floor (0.8 a line) square boxes left 87 % of its bottom ten lines wrong, slanted
/// ones 19 %; a slant of 2 as well, no better (ARCHITECTURE.md, "Session 19").
pub const DEFAULT_SLANT: u32 = 1;

/// The radius of the weighted median's square unless asked otherwise: 5 pixels (11 × 11), or a
/// 90th of the images' width where that is more, as the box grows with it. 4 to 6 measured
/// alike on Cones and Teddy, 3 less well (ARCHITECTURE.md, "Session 19").
pub fn default_median_radius(width: u32) -> u32 {
    ((width as f32 / 90.0).round() as u32).clamp(5, MAX_MEDIAN_RADIUS)
}

/// The largest radius of the weighted median's square.
pub const MAX_MEDIAN_RADIUS: u32 = 32;

/// The steepest slant accepted.
pub const MAX_SLANT: u32 = 4;

/// The reach of a pixel's band unless asked otherwise: 16 pixels, or a 28th of the images'
/// width where that is more (from 462 pixels wide). What it must reach across (a gap the
/// polygons cover, a strip along a depth edge) is a part of the scene, so on larger images it
/// grows with them: on Cones upsampled to 900 wide, 16 scored bad-1 10.1 %, 32 8.1 %. It does
/// not shrink below the 16 measured at 450: at half that size 8 and 16 score alike, and on the
/// 64-pixel synthetic scenes a reach of 2 lost seven points (ARCHITECTURE.md, "Session 18").
pub fn default_reach(width: u32) -> u32 {
    ((width as f32 / 28.0).round() as u32).max(16)
}

impl RefineParams {
    /// The reach searching images `width` pixels wide: as given, else [`default_reach`].
    pub fn reach_for(&self, width: u32) -> u32 {
        self.reach.unwrap_or_else(|| default_reach(width))
    }

    /// The box's radius searching images `width` pixels wide: as given, else
    /// [`default_box_radius`]; at most [`MAX_BOX_RADIUS`].
    pub fn box_radius_for(&self, width: u32) -> u32 {
        self.box_radius
            .unwrap_or_else(|| default_box_radius(width))
            .min(MAX_BOX_RADIUS)
    }

    /// The weighted median's radius for images `width` pixels wide: as given, else
    /// [`default_median_radius`]; at most [`MAX_MEDIAN_RADIUS`].
    pub fn median_radius_for(&self, width: u32) -> u32 {
        self.median_radius
            .unwrap_or_else(|| default_median_radius(width))
            .min(MAX_MEDIAN_RADIUS)
    }

    /// The census window's spacing searching images `width` pixels wide: as given, else
    /// [`default_census_stride`].
    pub fn census_stride_for(&self, width: u32) -> u32 {
        self.census_stride
            .unwrap_or_else(|| default_census_stride(width))
    }

    /// How far from the right image's edge a partner's box is clipped, its census and all,
    /// searching images `width` pixels wide.
    pub fn edge_margin(&self, width: u32) -> i64 {
        let (radius, stride) = (self.box_radius_for(width), self.census_stride_for(width));
        (radius + search::CENSUS_RADIUS as u32 * stride) as i64
    }
}

impl Default for RefineParams {
    fn default() -> Self {
        RefineParams {
            band: 2.0,
            reach: None,
            box_radius: None,
            census_stride: None,
            slant: DEFAULT_SLANT,
            median_radius: None,
            check: 1.0,
            speckle_share: 0.001,
            fill: Fill::Background,
            threads: 1,
        }
    }
}

/// The map `surface` of block-`block` images carried to the images' own `w`×`h` (its
/// disparities times the block): each fused pixel stands for a k×k block, bilinear between the
/// fused pixels' centres where all four are known and within a pixel of each other (not across
/// a jump between surfaces), the fused pixel's own value elsewhere.
pub fn carried(surface: &DisparityMap, block: u32, w: u32, h: u32) -> DisparityMap {
    let mut values = Vec::new();
    carried_into(surface, block, (w, h), &mut values, 1);
    DisparityMap {
        width: w,
        height: h,
        values,
    }
}

/// [`carried`], into `s_left`, its lines shared out among `threads`.
fn carried_into(
    surface: &DisparityMap,
    block: u32,
    (w, h): (u32, u32),
    s_left: &mut Vec<f32>,
    threads: usize,
) {
    let k = block.max(1);
    let (w, h) = (w as usize, h as usize);
    s_left.clear();
    s_left.resize(w * h, f32::INFINITY);
    let (sw, sh) = (surface.width as usize, surface.height as usize);
    if sw == 0 || sh == 0 {
        return;
    }
    // Per column (and likewise per line): its fused pixel, the two fused pixels whose centres
    // it lies between (clamped at the edges), and how far along; made once, not per pixel.
    let place = |x: usize, n: usize| {
        let fx = (x as f32 + 0.5) / k as f32 - 0.5;
        let x0 = fx.floor() as i64;
        let clamp = |x: i64| x.clamp(0, n as i64 - 1) as usize;
        let own = (x / k as usize).min(n - 1);
        (own, clamp(x0), clamp(x0 + 1), fx - x0 as f32)
    };
    let columns: Vec<_> = (0..w).map(|x| place(x, sw)).collect();
    let values = &surface.values;
    by_lines(s_left, w, threads, |first, lines| {
        for (y, out) in (first..).zip(lines.chunks_exact_mut(w)) {
            carry_line(out, place(y, sh), &columns, (values, sw), k);
        }
    });
}

/// One line of [`carried`]: `out`, given its place among the fused lines and each column's.
fn carry_line(
    out: &mut [f32],
    (sy, y0, y1, ty): (usize, usize, usize, f32),
    columns: &[(usize, usize, usize, f32)],
    (values, sw): (&[f32], usize),
    k: u32,
) {
    let (own, above, below) = (
        &values[sy * sw..][..sw],
        &values[y0 * sw..][..sw],
        &values[y1 * sw..][..sw],
    );
    for (o, &(sx, x0, x1, tx)) in out.iter_mut().zip(columns) {
        let d = own[sx];
        if !d.is_finite() {
            continue;
        }
        // Between the fused pixels' centres, bilinearly where all four are known.
        let q = [above[x0], above[x1], below[x0], below[x1]];
        // (Not across a jump: a neighbour more than a pixel away is another surface.)
        let v = if q.iter().all(|v| v.is_finite() && (v - d).abs() <= 1.0) {
            (q[0] * (1.0 - tx) + q[1] * tx) * (1.0 - ty) + (q[2] * (1.0 - tx) + q[3] * tx) * ty
        } else {
            d
        };
        *o = v * k as f32;
    }
}

/// The mold's map `surface` (the fused images' size, their pixels as units) refined on the
/// input `images` (`block` times larger), each disparity within `max_disparity` (pixels of the
/// input images). Returns the refined map at the images' size. (One refinement; a run of
/// frames keeps a [`Refiner`].)
pub fn refine(
    surface: &DisparityMap,
    block: u32,
    images: (&GreyImage, &GreyImage),
    max_disparity: u32,
    params: &RefineParams,
) -> DisparityMap {
    Refiner::default().refine(surface, block, images, max_disparity, params)
}

/// `map` with its unknown pixels filled from the background (see [`Fill`]).
pub fn filled(map: &DisparityMap) -> DisparityMap {
    Refiner::default().filled(map)
}

/// The per-pixel step's working arrays, kept from one frame to the next. Made afresh for each
/// frame, a full-size frame's dozen arrays are pages the kernel must find and clear every time:
/// on Cones that cost a fifth of the step (ARCHITECTURE.md, session 16).
#[derive(Default)]
pub struct Refiner {
    surfaces: [Vec<f32>; 2],
    /// The left image's census, then the right image's of each slant.
    padded: Vec<Vec<u8>>,
    signatures: Vec<Vec<u64>>,
    bands: [Vec<Band>; 2],
    /// Each image's least and greatest surface near each pixel.
    spans: [[Vec<f32>; 2]; 2],
    nearby: [nearby::Scratch; 2],
    found: [Vec<f32>; 2],
    runs: Vec<(usize, usize)>,
    parents: Vec<u32>,
    above: Vec<u32>,
    south: Vec<f32>,
    lines: Vec<f32>,
}

impl Refiner {
    /// See [`refine`].
    pub fn refine(
        &mut self,
        surface: &DisparityMap,
        block: u32,
        (left, right): (&GreyImage, &GreyImage),
        max_disparity: u32,
        params: &RefineParams,
    ) -> DisparityMap {
        let (w, h) = (left.width, left.height);
        if w == 0 || h == 0 {
            return DisparityMap {
                width: w,
                height: h,
                values: Vec::new(),
            };
        }
        let [s_left, s_right] = &mut self.surfaces;
        let threads = params.threads;
        carried_into(surface, block, (w, h), s_left, threads);
        // The right image's surface: each left pixel moved by its disparity, nearer winning.
        // (Unknown is −inf while the nearer is taken, so that it is a plain max; +inf after.)
        s_right.clear();
        s_right.resize((w * h) as usize, f32::NEG_INFINITY);
        let w_ = w as usize;
        let s_left = &*s_left;
        by_lines(s_right, w_, threads, |first, lines| {
            let from = s_left[first * w_..].chunks_exact(w_);
            for (from, to) in from.zip(lines.chunks_exact_mut(w_)) {
                for (x, &d) in from.iter().enumerate() {
                    let xr = (x as f32 - d).round();
                    // (xr is NaN or −inf where d is unknown.)
                    if xr >= 0.0 {
                        let v = &mut to[xr as usize];
                        *v = v.max(d);
                    }
                }
                close_small_gaps(to, 2);
            }
        });
        let parallel = params.threads > 1;
        let stride = params.census_stride_for(w);
        let slants = params.slant.min(MAX_SLANT) as usize + 1;
        self.padded.resize_with(1 + slants, Vec::new);
        self.signatures.resize_with(1 + slants, Vec::new);
        // (Image and slant of each census: the left's square, then the right's.)
        let jobs: Vec<_> = self
            .padded
            .iter_mut()
            .zip(self.signatures.iter_mut())
            .enumerate()
            .map(|(k, (padded, bits))| {
                let (image, slant) = if k == 0 { (left, 0) } else { (right, k - 1) };
                move || census(image, (stride, slant as u32), padded, bits)
            })
            .collect();
        if parallel {
            std::thread::scope(|scope| {
                for job in jobs {
                    scope.spawn(job);
                }
            });
        } else {
            jobs.into_iter().for_each(|mut job| job());
        }
        let sig = |bits| Signatures {
            bits,
            w: w as i64,
            h: h as i64,
        };
        let cl = sig(&self.signatures[0][..]);
        let rights: Vec<Signatures> = self.signatures[1..].iter().map(|b| sig(&b[..])).collect();
        // Each pixel's band: from the nearest to the farthest surface within `reach` of it
        // (`nearby`), `band` beyond, whether or not a steregion covers the pixel itself;
        // empty (lo > hi) where no surface is that near.
        // (Through i32, which runs as vectors: a band lies within 0..=max_disparity.)
        let (half, most) = (params.band, max_disparity.min(i32::MAX as u32) as f32);
        let reach = params.reach_for(w) as usize;
        let ([[ll, lg], [rl, rg]], [left_scratch, right_scratch]) =
            (&mut self.spans, &mut self.nearby);
        both(
            parallel,
            || nearby::spans(s_left, w_, reach, (ll, lg), left_scratch),
            || nearby::spans(s_right, w_, reach, (rl, rg), right_scratch),
        );
        let [left_bands, right_bands] = &mut self.bands;
        let images = [
            (&mut *left_bands, &self.spans[0]),
            (&mut *right_bands, &self.spans[1]),
        ];
        for (bands, [least, greatest]) in images {
            bands.resize(least.len(), (1, 0));
            by_lines(bands, w_, threads, |first, lines| {
                let nearby = least[first * w_..].iter().zip(&greatest[first * w_..]);
                for (band, (&a, &b)) in lines.iter_mut().zip(nearby) {
                    let lo = (a - half).ceil().max(0.0);
                    let hi = (b + half).floor().min(most);
                    *band = if lo <= hi {
                        (lo as i32 as u32, hi as i32 as u32)
                    } else {
                        (1, 0)
                    };
                }
            });
        }
        let [d_left, d_right] = &mut self.found;
        searches(
            (&cl, &rights),
            (left_bands, right_bands),
            max_disparity,
            (params.box_radius_for(w), params.threads),
            (d_left, d_right),
        );
        // The check: each left pixel's disparity kept where the right pixel it lands on
        // (rounded) found one within `check` of it.
        let mut values = vec![f32::INFINITY; (w * h) as usize];
        let (d_left, d_right) = (&*d_left, &*d_right);
        by_lines(&mut values, w_, threads, |first, lines| {
            for (y, line) in (first..).zip(lines.chunks_exact_mut(w_)) {
                let (from, to) = (&d_left[y * w_..][..w_], &d_right[y * w_..][..w_]);
                for (x, (value, &d)) in line.iter_mut().zip(from).enumerate() {
                    if !d.is_finite() {
                        continue;
                    }
                    let xr = (x as f32 - d).round();
                    if xr < 0.0 {
                        continue;
                    }
                    let e = to[xr as usize];
                    if e.is_finite() && (d - e).abs() <= params.check {
                        *value = d;
                    }
                }
            }
        });
        // Speckles: pieces too small to be a surface a robot would care about, and mostly wrong
        // (a scatter of pixels whose band's best happened to agree), are unknown, to be filled.
        let smallest = ((w as f64 * h as f64) * params.speckle_share).round() as usize;
        let buffers = (&mut self.runs, &mut self.parents, &mut self.above);
        remove_speckles(
            &mut values,
            (w as usize, h as usize),
            smallest,
            params.check,
            buffers,
        );
        let checked = DisparityMap {
            width: w,
            height: h,
            values,
        };
        match params.fill {
            Fill::None => checked,
            Fill::Background => self.filled_to_intensity_edges(&checked, left, params),
        }
    }

    /// The checked `map` (of the left `image`) filled from the background
    /// ([`Refiner::filled_as`]), then its depth edges moved onto the intensity edges beside
    /// them ([`Refiner::edges_to_intensity`]): what [`refine`] gives with [`Fill::Background`].
    pub fn filled_to_intensity_edges(
        &mut self,
        map: &DisparityMap,
        image: &GreyImage,
        params: &RefineParams,
    ) -> DisparityMap {
        let filled = self.filled_as(map, params);
        self.edges_to_intensity(&filled, image, params)
    }

    /// `map` (of the left `image`) with its depth edges moved onto the intensity edges beside
    /// them: each known pixel within [`RefineParams::median_radius_for`] of a depth edge whose
    /// own surface holds less than half of its square's weight takes the square's weighted
    /// median (see `refine::median`). (A map of another size than the image is returned as it
    /// is.)
    pub fn edges_to_intensity(
        &mut self,
        map: &DisparityMap,
        image: &GreyImage,
        params: &RefineParams,
    ) -> DisparityMap {
        let radius = params.median_radius_for(map.width);
        if radius == 0 || map.width != image.width || map.height != image.height {
            return map.clone();
        }
        let w = map.width as usize;
        // Near a depth edge: within the square of a pixel whose 4-neighbour is more than the
        // check from it.
        let [[jumps, near], [ignored, _]] = &mut self.spans;
        median::edges(&map.values, w, params.check, jumps);
        nearby::spans(
            &jumps[..],
            w,
            radius as usize,
            (ignored, near),
            &mut self.nearby[0],
        );
        let weights = median::Weights::new(radius);
        let mut values = vec![f32::INFINITY; map.values.len()];
        let near = &near[..];
        by_lines(&mut values, w, params.threads, |first, lines| {
            let mut scratch = median::Scratch::default();
            median::medians_into(
                (&map.values, image),
                (near, params.check),
                &weights,
                (first, lines),
                &mut scratch,
            );
        });
        DisparityMap {
            width: map.width,
            height: map.height,
            values,
        }
    }

    /// See [`filled`].
    pub fn filled(&mut self, map: &DisparityMap) -> DisparityMap {
        self.filled_as(map, &RefineParams::default())
    }

    /// [`Refiner::filled`] of a map searched with `params` (whose box and census window say
    /// how near the right image's edge a partner is clipped).
    pub fn filled_as(&mut self, map: &DisparityMap, params: &RefineParams) -> DisparityMap {
        let margin = params.edge_margin(map.width);
        filled_with(map, margin, &mut self.south, &mut self.lines)
    }
}

/// `f(first line, lines)` over the lines (of `w`) of `data`, shared out among `threads` in
/// bands of whole lines: each line is made by one call, so the result is the same however
/// many.
fn by_lines<T: Send>(data: &mut [T], w: usize, threads: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    let h = data.len() / w.max(1);
    let threads = threads.clamp(1, h.max(1));
    if threads == 1 {
        return f(0, data);
    }
    let lines = h.div_ceil(threads);
    std::thread::scope(|scope| {
        let f = &f;
        let mut parts = data.chunks_mut(lines * w).enumerate();
        let mine = parts.next();
        for (k, part) in parts {
            scope.spawn(move || f(k * lines, part));
        }
        if let Some((_, part)) = mine {
            f(0, part);
        }
    });
}

/// `a` and `b`, on two threads when `parallel`.
fn both<A: Send, B: Send>(
    parallel: bool,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if !parallel {
        return (a(), b());
    }
    std::thread::scope(|scope| {
        let b = scope.spawn(b);
        let a = a();
        (a, b.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
    })
}

/// The refined surfaces as a model, for the views a person looks at (issue 14; given the map
/// before any fill, so that only what the pixels confirmed is drawn): a vertex every
/// `step` pixels of `map` where its disparity is known, two triangles per grid square whose four
/// corners are known and lie within `step` pixels of disparity of each other (a disparity
/// gradient of 1, as the mold's covering cuts; steeper is a jump between surfaces, not a
/// surface). `camera` is the camera of the map's images.
pub fn surface_model(
    map: &DisparityMap,
    camera: &crate::rig::Camera,
    step: u32,
    frame: u64,
) -> crate::model::Model {
    use crate::outline::StereoVertex;
    let step = step.max(1);
    let (gw, gh) = (map.width.div_ceil(step), map.height.div_ceil(step));
    let mut index = vec![u32::MAX; (gw * gh) as usize];
    let mut stereo = Vec::new();
    for gy in 0..gh {
        for gx in 0..gw {
            let (x, y) = (
                (gx * step).min(map.width - 1),
                (gy * step).min(map.height - 1),
            );
            let d = map.get(x, y);
            if d.is_finite() {
                index[(gy * gw + gx) as usize] = stereo.len() as u32;
                stereo.push(StereoVertex {
                    line: y as f64,
                    column_left: x as f64,
                    disparity: d as f64,
                });
            }
        }
    }
    let mut polygons = Vec::new();
    for gy in 0..gh.saturating_sub(1) {
        for gx in 0..gw.saturating_sub(1) {
            let at = |dx: u32, dy: u32| index[((gy + dy) * gw + gx + dx) as usize];
            let corners = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)];
            if corners.contains(&u32::MAX) {
                continue;
            }
            let d = corners.map(|c| stereo[c as usize].disparity);
            let spread = d.iter().copied().fold(f64::MIN, f64::max)
                - d.iter().copied().fold(f64::MAX, f64::min);
            if spread > step as f64 {
                continue;
            }
            let [a, b, c, e] = corners;
            polygons.push(crate::polygons::Polygon {
                ring: vec![a, e, c, b],
                triangles: vec![[a, e, c], [a, c, b]],
                steregion: u32::MAX,
            });
        }
    }
    let positions = stereo
        .iter()
        .map(|v| camera.robot_point(v.line, v.column_left, v.disparity))
        .collect();
    crate::model::Model {
        frame,
        width: map.width,
        height: map.height,
        stereo,
        positions,
        polygons,
        edges: Vec::new(),
        stats: Default::default(),
    }
}

/// What the tests of the per-pixel step share.
#[cfg(test)]
mod testing {
    use protocol::pfm::DisparityMap;

    /// A `width`×`height` map, pixel (x, y) `d(x, y)`.
    pub fn map(width: u32, height: u32, d: impl Fn(u32, u32) -> f32) -> DisparityMap {
        let values = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| d(x, y))
            .collect();
        DisparityMap {
            width,
            height,
            values,
        }
    }

    /// A seeded xorshift generator of random-looking numbers.
    pub fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testing::map;
    use super::*;

    #[test]
    fn an_empty_pair_refines_to_an_empty_map() {
        let empty = GreyImage {
            width: 0,
            height: 0,
            pixels: Vec::new(),
        };
        let surface = map(0, 0, |_, _| 0.0);
        for threads in [1, 2] {
            let params = RefineParams {
                threads,
                ..RefineParams::default()
            };
            let refined = refine(&surface, 4, (&empty, &empty), 16, &params);
            assert!(refined.values.is_empty());
            assert!(filled(&refined).values.is_empty());
        }
    }

    #[test]
    fn surfaces_are_covered_and_jumps_are_not() {
        let camera = crate::rig::Rig::nominal(16).camera(16, 8);
        // A slanted plane on the west half, a step of 6 px to the east half.
        let m = map(
            16,
            8,
            |x, _| if x < 8 { 4.0 + 0.25 * x as f32 } else { 12.0 },
        );
        let model = surface_model(&m, &camera, 2, 0);
        assert_eq!(model.stereo.len(), 8 * 4);
        // 7 × 3 grid squares, of which the column across the step is not covered.
        assert_eq!(model.polygons.len(), 6 * 3);
        assert!(model.polygons.iter().all(|p| p.triangles.len() == 2));
    }

    /// A textured `w`×`h` pair whose right image is the left one shifted by `shift` px: the
    /// left pixels' disparity is `shift`.
    fn shifted_pair(w: u32, h: u32, shift: i64) -> (GreyImage, GreyImage) {
        let texture = |x: i64, y: i64| ((x * 37 + y * 11) % 23 * 11) as u8;
        let image = |shift: i64| GreyImage {
            width: w,
            height: h,
            pixels: (0..h as i64)
                .flat_map(|y| (0..w as i64).map(move |x| texture(x + shift, y)))
                .collect(),
        };
        (image(0), image(shift))
    }

    #[test]
    fn the_search_grows_with_images_wider_than_450_and_never_shrinks() {
        let at = |w| {
            (
                default_reach(w),
                default_box_radius(w),
                default_census_stride(w),
            )
        };
        // What was measured at Middlebury's 450, and kept on smaller images.
        for w in [1, 64, 225, 450] {
            assert_eq!(at(w), (16, 2, 1), "{w} wide");
        }
        // Twice as wide: twice the reach, box and window.
        assert_eq!(at(900), (32, 4, 2));
        // Never smaller on a larger image.
        for w in 450..3000 {
            let (a, b) = (at(w), at(w + 1));
            assert!(
                b.0 >= a.0 && b.1 >= a.1 && b.2 >= a.2,
                "{w} wide: {a:?} then {b:?}"
            );
        }
    }

    #[test]
    fn a_band_reaches_the_surfaces_near_a_pixel_covered_or_not() {
        // A textured pair shifted by 5 px. The surface is 5 but for a wrong strip (12) and a
        // hole no steregion covers: within 16 px of the right surface, both are found at 5;
        // with the band about the pixel's own surface alone, neither is.
        let (w, h) = (64u32, 32u32);
        let (left, right) = shifted_pair(w, h, 5);
        let surface = map(w, h, |x, y| match (x, y) {
            (20..=27, 8..=23) => 12.0,
            (40..=47, 8..=23) => f32::NAN,
            _ => 5.0,
        });
        let params = |reach| RefineParams {
            fill: Fill::None,
            reach,
            ..RefineParams::default()
        };
        let near = refine(&surface, 1, (&left, &right), 20, &params(Some(16)));
        let own = refine(&surface, 1, (&left, &right), 20, &params(Some(0)));
        for (x, y) in [(23, 15), (24, 16), (43, 15), (44, 16)] {
            let found = near.get(x, y);
            assert!((found - 5.0).abs() < 0.25, "({x}, {y}): {found}");
            let alone = own.get(x, y);
            let at_five = (alone - 5.0).abs() < 0.25;
            assert!(!at_five, "({x}, {y}) found at 5 by its own band: {alone}");
        }
    }

    #[test]
    fn a_floor_descending_a_pixel_a_line_is_found_with_slanted_boxes_and_not_without() {
        // Random texture on a surface whose disparity is 6 + y (the ground before the camera),
        // the mold exact: square boxes see a sheared window, slanted ones the same points.
        let (w, h) = (128u32, 32u32);
        let mut next = testing::xorshift(0x2545_f491_4f6c_dd1d);
        let texture: Vec<u8> = (0..w * h).map(|_| next() as u8).collect();
        let truth = |y: u32| 6.0 + y as f32;
        let left = GreyImage {
            width: w,
            height: h,
            pixels: texture.clone(),
        };
        // Right pixel (x, y) is left pixel (x + d(y), y), edge-clamped.
        let right = GreyImage {
            width: w,
            height: h,
            pixels: (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| texture[(y * w + (x + truth(y) as u32).min(w - 1)) as usize])
                .collect(),
        };
        let surface = map(w, h, |_, y| truth(y));
        let found = |slant| {
            let params = RefineParams {
                fill: Fill::None,
                slant,
                ..RefineParams::default()
            };
            let refined = refine(&surface, 1, (&left, &right), 64, &params);
            // The pixels whose boxes and windows lie inside both images.
            let inner: Vec<(u32, u32)> = (5..h - 5)
                .flat_map(|y| (48..w - 8).map(move |x| (x, y)))
                .collect();
            let right_ones = inner
                .iter()
                .filter(|&&(x, y)| (refined.get(x, y) - truth(y)).abs() <= 0.5)
                .count();
            right_ones as f64 / inner.len() as f64
        };
        let (square, slanted) = (found(0), found(1));
        assert!(slanted > 0.95, "slanted boxes found {slanted}");
        assert!(square < 0.5, "square boxes found {square}");
    }

    #[test]
    fn tiny_and_narrow_images_refine_without_fault_at_every_slant() {
        // Every size up to 9 × 9 (boxes, census windows, slanted boxes and the median's
        // square all larger than the image), random texture and surfaces, some unknown.
        let mut next = testing::xorshift(0x1234_5678_9abc_def1);
        for (w, h) in (1..=9u32).flat_map(|w| (1..=9u32).map(move |h| (w, h))) {
            let texture = |next: &mut dyn FnMut() -> u64| GreyImage {
                width: w,
                height: h,
                pixels: (0..w * h).map(|_| next() as u8).collect(),
            };
            let (left, right) = (texture(&mut next), texture(&mut next));
            let values = (0..w * h)
                .map(|_| match next() % 4 {
                    0 => f32::INFINITY,
                    _ => (next() % 6) as f32,
                })
                .collect();
            let surface = DisparityMap {
                width: w,
                height: h,
                values,
            };
            for slant in 0..=2 {
                let params = RefineParams {
                    slant,
                    threads: 1 + (w as usize % 2),
                    ..RefineParams::default()
                };
                let map = refine(&surface, 1, (&left, &right), 5, &params);
                assert_eq!((map.width, map.height), (w, h));
                assert!(
                    map.values
                        .iter()
                        .all(|v| v.is_infinite() || (-1.0..=6.0).contains(v)),
                    "{w}×{h}, slant {slant}: {:?}",
                    map.values
                );
            }
        }
    }

    #[test]
    fn a_pixel_is_found_within_its_band_and_checked() {
        // A textured pair shifted by 5 px; a surface of 4 px: the band (±2) holds 5.
        let (w, h) = (48u32, 24u32);
        let (left, right) = shifted_pair(w, h, 5);
        let surface = map(w, h, |_, _| 4.0);
        let params = RefineParams {
            fill: Fill::None,
            ..RefineParams::default()
        };
        let refined = refine(&surface, 1, (&left, &right), 16, &params);
        let inner = refined.get(24, 12);
        assert!((inner - 5.0).abs() < 0.25, "{inner}");
        // Two threads give the same map.
        let two = RefineParams {
            threads: 2,
            ..params
        };
        let again = refine(&surface, 1, (&left, &right), 16, &two);
        assert_eq!(
            refined
                .values
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            again.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
