//! One image of the stereo pair as EYES scans it (III D: "features ... are fusible on a line by
//! line basis only"): the network, a label map rebuilt from the regions' line intervals, and
//! each region's intervals found by line.

use protocol::{Interval, Region, RegionNetwork};

pub struct View<'a> {
    pub network: &'a RegionNetwork,
    labels: Vec<u32>,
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
        View { network, labels }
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
