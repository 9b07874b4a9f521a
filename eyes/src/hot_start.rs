//! Issue 15, item 3 (thesis V, stereo movies; III E, "from known to unknown"): each frame of a
//! movie fused from an earlier frame's fusion.
//!
//! A reading: frame k inherits what frame k − lag's fusion knows (a lag of 2 by default, so
//! that the frames fall in chains, one frame of each fused at once), as a [`Prior`] at
//! the finest level: each pixel's disparities, for the motion between frames widened by a
//! window and spread over the pixels within the window (what moves by up to that many pixels
//! still finds its disparity). The frame is fused at its finest level alone, every region's
//! opposing regions narrowed to what its pixels inherit; a region that inherits nothing (new
//! in view, or left unfused) searches the full range, as III E does, and III E's breaking and
//! growth decide the rest as ever.
//!
//! Before that, the inheritance is *confirmed* on the new pair: a textured pixel that inherited
//! a range fits when some disparity of it brings its census signature onto the right image's
//! within a quarter of its bits. The share of such pixels on the new pair, over the same share on
//! the pair the fusion was made of, is the share confirmed. Too little (a scene cut, a jolt of
//! the rig) and the frame is fused from nothing, the coarse-to-fine way; so is every
//! `refresh`-th frame, so that an error inherited cannot live for ever.

use crate::control::Fusion;
use crate::prior::Prior;
use crate::view::View;

/// Full fusion every this many frames (ARCHITECTURE.md, session 11, "Movies").
pub const DEFAULT_REFRESH: u32 = 10;

/// Frame k inherits frame k − 2's fusion, so that two frames (of two chains) can be fused at
/// once: on two cores a movie's throughput rose by 37–59 %, its bad-1 by at most 0.3 points
/// (ARCHITECTURE.md, session 11, "Movies").
pub const DEFAULT_LAG: u64 = 2;

/// A frame starts hot when at least this share of what it inherits is confirmed (measured:
/// ARCHITECTURE.md, session 11, "Movies").
pub const DEFAULT_CONFIRM: f64 = 0.8;

/// What the next frame inherits, and the rule for when it inherits nothing.
#[derive(Debug, Clone)]
pub struct HotStart {
    /// Frames after a full fusion before the next one; 0: hot start off (every frame full).
    pub refresh: u32,
    pub confirm: f64,
    /// The motion between frames the prior allows, in pixels of the finest level: its window
    /// of disparity, and its spread in the image ([`Prior::spread`]).
    pub window: u32,
    /// Frame k inherits frame k − `lag`'s fusion: with a lag of L, L frames in a row inherit
    /// from L chains of their own, and may be fused at once.
    pub lag: u64,
    /// Per chain (frame modulo `lag`), the newest fusion.
    last: Vec<Option<Last>>,
}

#[derive(Debug, Clone)]
struct Last {
    frame: u64,
    prior: Prior,
    /// How well `prior` fits the pair it was made of ([`fit`]).
    fit: Option<f64>,
    since_full: u32,
}

/// How a frame was started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// From nothing: the first frame, the refresh, a gap in the frames, a new image size, or
    /// hot start off.
    Full,
    /// From the previous frame, confirmed at this share.
    Hot { confirmed: f64 },
    /// From nothing: the previous frame's fusion was confirmed at this share only.
    Cut { confirmed: f64 },
}

impl Start {
    /// `full`, `hot` or `cut`, as the log says.
    pub fn name(&self) -> &'static str {
        match self {
            Start::Full => "full",
            Start::Hot { .. } => "hot",
            Start::Cut { .. } => "cut",
        }
    }
}

impl HotStart {
    pub fn new(refresh: u32, confirm: f64, window: u32, lag: u64) -> Self {
        let lag = lag.max(1);
        HotStart {
            refresh,
            confirm,
            window,
            lag,
            last: (0..lag).map(|_| None).collect(),
        }
    }

    /// How frame `frame`, of `left` and `right` at the finest level, starts: hot from the fusion
    /// of frame `frame − lag` (its prior returned) when that was the last of its chain, has its
    /// size, is before the refresh and is confirmed; else from nothing.
    pub fn start(&self, frame: u64, left: &View, right: &View) -> (Start, Option<&Prior>) {
        let chain = &self.last[(frame % self.lag) as usize];
        let Some(last) = chain.as_ref().filter(|last| {
            self.refresh > 0
                && (last.since_full as u64 + 1) * self.lag < self.refresh as u64
                && frame == last.frame + self.lag
                && (last.prior.width, last.prior.height) == (left.width(), left.height())
        }) else {
            return (Start::Full, None);
        };
        let confirmed = match (last.fit, fit(&last.prior, left, right)) {
            (Some(before), Some(now)) if before > 0.0 => now / before,
            // Without intensity images there is nothing to confirm by; trusted as it stands.
            _ => 1.0,
        };
        if confirmed >= self.confirm {
            (Start::Hot { confirmed }, Some(&last.prior))
        } else {
            (Start::Cut { confirmed }, None)
        }
    }

    /// What `fusion` (at the finest level, of `left` and `right`) leaves its chain's next frame:
    /// its prior, and how well that fits the pair it was made of. Reads only, so that frames
    /// of different chains may work it out at once.
    pub fn inheritance(&self, fusion: &Fusion, left: &View, right: &View) -> (Prior, Option<f64>) {
        let prior = Prior::of_fusion(fusion, left, right, self.window).spread(self.window);
        let fit = fit(&prior, left, right);
        (prior, fit)
    }

    /// Remembers what frame `frame` leaves its chain ([`HotStart::inheritance`]); `full` when
    /// it was fused from nothing.
    pub fn remember(&mut self, frame: u64, (prior, fit): (Prior, Option<f64>), full: bool) {
        if self.refresh == 0 {
            return;
        }
        let chain = &mut self.last[(frame % self.lag) as usize];
        let since_full = match (&*chain, full) {
            (Some(last), false) => last.since_full + 1,
            _ => 0,
        };
        *chain = Some(Last {
            frame,
            fit,
            prior,
            since_full,
        });
    }

    /// Frame `frame`'s chain inherits nothing (its fusion failed).
    pub fn forget(&mut self, frame: u64) {
        self.last[(frame % self.lag) as usize] = None;
    }
}

/// The signature bits a pixel needs to count as textured: a quarter of the 96 of the 7×7 window
/// (an empty or near-empty signature, the inside of a uniform region, fits anywhere).
const TEXTURED_BITS: u32 = 24;

/// The share of the textured pixels of `left` that `prior` knows and that fit: at some disparity
/// of their known range (widened by its window) the right image's census signature differs from
/// theirs in at most a quarter of their set bits. `None` without intensity images.
pub fn fit(prior: &Prior, left: &View, right: &View) -> Option<f64> {
    let (w, h) = (left.width(), left.height());
    if (prior.width, prior.height) != (w, h) || (right.width(), right.height()) != (w, h) {
        return None;
    }
    let (mut textured, mut fitting) = (0u64, 0u64);
    for y in 0..h {
        let (l, r) = (left.census_row(y)?, right.census_row(y)?);
        let known = &prior.known[0][(y * w) as usize..((y + 1) * w) as usize];
        for (x, (&c, k)) in l.iter().zip(known).enumerate() {
            let (Some((lo, hi)), bits) = (*k, c.count_ones()) else {
                continue;
            };
            if bits < TEXTURED_BITS {
                continue;
            }
            textured += 1;
            let x = x as u32;
            let lo = lo.saturating_sub(prior.window);
            let hi = (hi + prior.window).min(x);
            if (lo..=hi).any(|d| (c ^ r[(x - d) as usize]).count_ones() * 4 <= bits) {
                fitting += 1;
            }
        }
    }
    Some(if textured == 0 {
        0.0
    } else {
        fitting as f64 / textured as f64
    })
}
