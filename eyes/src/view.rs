//! One image of the stereo pair as EYES scans it (III D: "features ... are fusible on a line by
//! line basis only"): the network, a label map rebuilt from the regions' line intervals, and
//! each region's intervals found by line.

use protocol::{Interval, Region, RegionNetwork};

/// A touching region along whose interface arrows are conjured (see [`View::conjuring`]).
#[derive(Debug, Clone, Copy)]
pub struct Conjuring {
    pub region: u32,
    pub difference: f64,
    pub west: [u32; 2],
    pub above: [u32; 2],
}

pub struct View<'a> {
    pub network: &'a RegionNetwork,
    labels: Vec<u32>,
    /// For every pair of touching regions (a < b): the pixel edges between them, as
    /// [a west of b, b west of a, a above b, b above a], sorted by pair.
    interfaces: Vec<((u32, u32), [u32; 4])>,
    /// Per region p, `conjuring[conjuring_at[p]..conjuring_at[p + 1]]`: the touching regions q
    /// numbered above p whose mean intensity differs from p's by more than CONTRAST (the
    /// interfaces along which III D conjures arrows, see `evaluate`), in the order of p's
    /// outsiders then insiders, each with |I_p − I_q| and the pixel edges ([p west of q, q west
    /// of p], [p above q, q above p]).
    conjuring: Vec<Conjuring>,
    conjuring_at: Vec<u32>,
    /// When the network carries its intensity image: per line, prefix sums over the columns of
    /// I and of x·I (`(w + 1)` per line), for the line-by-line correlation of intensity.
    prefix: Option<Vec<[f64; 2]>>,
    /// When the network carries its intensity image: each pixel's ternary census signature
    /// (see [`census`]), row by row, for the photometric evidence of III D's line-by-line
    /// comparison; made on first use (a fusion without that evidence never needs it).
    census: std::sync::OnceLock<Option<Vec<u128>>>,
    /// This view's number, never given to another in the process: what is kept of its census
    /// rows elsewhere ([`crate::evaluate`]'s kept comparisons) is kept under it.
    id: u64,
}

/// The next view's number.
static VIEWS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// Half the side of the census window: 7×7, 48 neighbours, two bits each.
pub const CENSUS_RADIUS: i64 = 3;

/// The ternary census of an image (Zabih and Woodfill's census transform, with a dead band):
/// for each pixel p and each neighbour q of its 7×7 window (clamped at the image's edges), one
/// bit for I(q) > I(p) + t and one for I(q) < I(p) − t. It depends only on the order of
/// intensities, so a gain or an offset between the cameras changes nothing; within the dead
/// band t (half the CONTRAST that makes an arrow, about the noise) both bits are clear, so the
/// inside of a uniform region has an empty signature: no evidence, rather than noise.
pub fn census(image: &[u8], width: usize, height: usize, t: u8) -> Vec<u128> {
    const SIDE: usize = 2 * CENSUS_RADIUS as usize + 1;
    let r = CENSUS_RADIUS as usize;
    let mut out = vec![0u128; width * height];
    if width == 0 {
        return out;
    }
    let t = t as i16;
    // A line's signatures as their low and high 64 bits (a pair of bits never straddles them),
    // made neighbour by neighbour along the whole line, so that the comparisons vectorise.
    let (mut low, mut high) = (vec![0u64; width], vec![0u64; width]);
    // The line a neighbour's columns are read from: its own, clamped at the ends.
    let mut padded = vec![0u8; width + 2 * r];
    for (y, line) in out.chunks_exact_mut(width).enumerate() {
        low.fill(0);
        high.fill(0);
        let centre = &image[y * width..(y + 1) * width];
        let mut k = 0;
        for dy in 0..SIDE {
            let yy = (y + dy).saturating_sub(r).min(height - 1);
            let row = &image[yy * width..(yy + 1) * width];
            padded[r..r + width].copy_from_slice(row);
            padded[..r].fill(row[0]);
            padded[r + width..].fill(row[width - 1]);
            for dx in 0..SIDE {
                if dy == r && dx == r {
                    continue;
                }
                let (word, shift) = if k < 64 {
                    (&mut low, k)
                } else {
                    (&mut high, k - 64)
                };
                let neighbours = &padded[dx..dx + width];
                for ((bits, &p), &q) in word.iter_mut().zip(centre).zip(neighbours) {
                    let (p, q) = (p as i16, q as i16);
                    *bits |= (((q > p + t) as u64) | ((q < p - t) as u64) << 1) << shift;
                }
                k += 2;
            }
        }
        for ((out, &l), &h) in line.iter_mut().zip(&low).zip(&high) {
            *out = (h as u128) << 64 | l as u128;
        }
    }
    out
}

impl<'a> View<'a> {
    /// `network` must have passed `check()` (every decoded message has).
    pub fn new(network: &'a RegionNetwork) -> Self {
        let (w, h) = (network.width as usize, network.height as usize);
        let mut labels = vec![u32::MAX; w * h];
        for r in 0..network.regions.len() {
            for iv in network.intervals_of(r) {
                let row = iv.line as usize * w;
                labels[row + iv.start as usize..=row + iv.end as usize].fill(r as u32);
            }
        }
        let mut edges: std::collections::HashMap<(u32, u32), [u32; 4]> = Default::default();
        let mut count = |first: u32, second: u32, across: usize| {
            if first != second && first != u32::MAX && second != u32::MAX {
                let (pair, k) = if first < second {
                    ((first, second), across)
                } else {
                    ((second, first), across + 1)
                };
                edges.entry(pair).or_default()[k] += 1;
            }
        };
        for y in 0..h {
            for x in 0..w {
                let here = labels[y * w + x];
                if x + 1 < w {
                    count(here, labels[y * w + x + 1], 0);
                }
                if y + 1 < h {
                    count(here, labels[(y + 1) * w + x], 2);
                }
            }
        }
        let mut interfaces: Vec<((u32, u32), [u32; 4])> = edges.into_iter().collect();
        interfaces.sort_unstable_by_key(|&(pair, _)| pair);
        let prefix = network.intensity_image.as_ref().map(|image| {
            let mut prefix = Vec::with_capacity((w + 1) * h);
            for row in image.chunks(w) {
                let mut sum = [0.0f64; 2];
                prefix.push(sum);
                for (x, &v) in row.iter().enumerate() {
                    sum[0] += v as f64;
                    sum[1] += x as f64 * v as f64;
                    prefix.push(sum);
                }
            }
            prefix
        });
        let mut view = View {
            network,
            labels,
            interfaces,
            conjuring: Vec::new(),
            conjuring_at: Vec::with_capacity(network.regions.len() + 1),
            prefix,
            census: std::sync::OnceLock::new(),
            id: VIEWS.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        };
        let contrast = network.params.contrast as f64;
        for p in 0..network.regions.len() as u32 {
            view.conjuring_at.push(view.conjuring.len() as u32);
            let ip = view.region(p).intensity as f64;
            let touching = touching(network, p);
            for q in touching.filter(|&q| q > p) {
                let difference = (ip - view.region(q).intensity as f64).abs();
                if difference > contrast {
                    let (west, above) = view.interface(p, q);
                    view.conjuring.push(Conjuring {
                        region: q,
                        difference,
                        west,
                        above,
                    });
                }
            }
        }
        view.conjuring_at.push(view.conjuring.len() as u32);
        view
    }

    /// The regions touching `p`: its outsiders, then its insiders.
    pub fn touching(&self, p: u32) -> impl Iterator<Item = u32> + '_ {
        touching(self.network, p)
    }

    /// The touching regions numbered above `p` whose intensity differs from p's by more than
    /// CONTRAST, in the order of p's outsiders then insiders.
    pub fn conjuring(&self, p: u32) -> &[Conjuring] {
        let (a, b) = (
            self.conjuring_at[p as usize],
            self.conjuring_at[p as usize + 1],
        );
        &self.conjuring[a as usize..b as usize]
    }

    /// Whether the network carried its intensity image.
    pub fn has_intensity(&self) -> bool {
        self.prefix.is_some()
    }

    /// The intensity image the network carries, row by row.
    pub fn intensity(&self) -> Option<&[u8]> {
        self.network.intensity_image.as_deref()
    }

    /// The census signatures of the intensity image (dead band CONTRAST/2), row by row, if the
    /// network carries it; made once.
    pub fn census(&self) -> Option<&[u128]> {
        let (w, h) = (self.network.width as usize, self.network.height as usize);
        let contrast = self.network.params.contrast;
        self.census
            .get_or_init(|| {
                self.network
                    .intensity_image
                    .as_ref()
                    .map(|image| census(image, w, h, contrast / 2))
            })
            .as_deref()
    }

    /// This view's number, unique in the process.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The census signatures of `line`, if the network carries its intensity image.
    pub fn census_row(&self, line: u32) -> Option<&[u128]> {
        let w = self.network.width as usize;
        Some(&self.census()?[line as usize * w..(line as usize + 1) * w])
    }

    /// The sums of I and of x·I over columns `start..=end` of `line` of the intensity image,
    /// if the network carries it.
    pub fn intensity_sums(&self, line: u32, start: u32, end: u32) -> Option<[f64; 2]> {
        let prefix = self.prefix.as_ref()?;
        let row = line as usize * (self.network.width as usize + 1);
        let (a, b) = (prefix[row + start as usize], prefix[row + end as usize + 1]);
        Some([b[0] - a[0], b[1] - a[1]])
    }

    /// The pixel edges between regions `a` and `b`: ([a west of b, b west of a], [a above b,
    /// b above a]); zeros when they do not touch.
    pub fn interface(&self, a: u32, b: u32) -> ([u32; 2], [u32; 2]) {
        let (pair, swap) = if a < b {
            ((a, b), false)
        } else {
            ((b, a), true)
        };
        let c = match self.interfaces.binary_search_by_key(&pair, |&(p, _)| p) {
            Ok(i) => self.interfaces[i].1,
            Err(_) => [0; 4],
        };
        if swap {
            ([c[1], c[0]], [c[3], c[2]])
        } else {
            ([c[0], c[1]], [c[2], c[3]])
        }
    }

    pub fn width(&self) -> u32 {
        self.network.width
    }

    pub fn height(&self) -> u32 {
        self.network.height
    }

    pub fn region(&self, r: u32) -> &Region {
        &self.network.regions[r as usize]
    }

    /// The regions of `line`'s pixels, west to east.
    pub fn labels_on(&self, line: u32) -> &[u32] {
        let w = self.width() as usize;
        &self.labels[line as usize * w..(line as usize + 1) * w]
    }

    /// The region at (line, column), `None` outside the image.
    pub fn region_at(&self, line: i64, column: i64) -> Option<u32> {
        let (w, h) = (self.width() as i64, self.height() as i64);
        if line < 0 || column < 0 || line >= h || column >= w {
            return None;
        }
        Some(self.labels[(line * w + column) as usize])
    }

    /// The intervals of region `r` on `line`, west to east.
    pub fn intervals_on(&self, r: u32, line: u32) -> &[Interval] {
        let all = self.network.intervals_of(r as usize);
        let start = all.partition_point(|iv| iv.line < line);
        let end = start + all[start..].partition_point(|iv| iv.line == line);
        &all[start..end]
    }
}

/// The regions touching `p` in `network`: its outsiders, then its insiders.
fn touching(network: &RegionNetwork, p: u32) -> impl Iterator<Item = u32> + '_ {
    network
        .outsiders_of(p as usize)
        .iter()
        .map(|o| o.region)
        .chain(network.insiders_of(p as usize).iter().copied())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The census as its definition reads: pixel by pixel, every neighbour clamped.
    fn census_by_definition(image: &[u8], w: i64, h: i64, t: i16) -> Vec<u128> {
        let mut out = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let p = image[(y * w + x) as usize] as i16;
                let (mut bits, mut k) = (0u128, 0);
                for dy in -CENSUS_RADIUS..=CENSUS_RADIUS {
                    for dx in -CENSUS_RADIUS..=CENSUS_RADIUS {
                        if dx == 0 && dy == 0 {
                            continue;
                        }
                        let (yy, xx) = ((y + dy).clamp(0, h - 1), (x + dx).clamp(0, w - 1));
                        let q = image[(yy * w + xx) as usize] as i16;
                        bits |= ((q > p + t) as u128) << k | ((q < p - t) as u128) << (k + 1);
                        k += 2;
                    }
                }
                out.push(bits);
            }
        }
        out
    }

    #[test]
    fn the_census_is_its_definition_at_the_edges_too() {
        for (w, h) in [(1, 1), (2, 5), (5, 2), (13, 11), (40, 9)] {
            let image: Vec<u8> = (0..w * h)
                .map(|i| ((i as u32).wrapping_mul(2_654_435_761) >> 24) as u8)
                .collect();
            for t in [0, 4] {
                assert_eq!(
                    census(&image, w, h, t),
                    census_by_definition(&image, w as i64, h as i64, t as i16),
                    "{w}×{h}, dead band {t}"
                );
            }
        }
    }
}
