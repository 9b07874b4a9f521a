//! The `Fusion` message of a finished fusion (DESIGN.md, Messages): the libraries build it,
//! only binaries serialize it.

use crate::control::Fusion;
use protocol::{Span, SteregionRecord};

impl Fusion {
    /// The message for `frame`, of a fusion of networks of a `width`×`height` left image.
    pub fn to_message(
        &self,
        frame: u64,
        width: u32,
        height: u32,
        max_disparity: u32,
    ) -> protocol::Fusion {
        let mut message = protocol::Fusion {
            frame,
            width,
            height,
            max_disparity,
            steregions: Vec::with_capacity(self.steregions.len()),
            parts: Vec::new(),
            points: Vec::new(),
            unfused_left: self.unfused_left.clone(),
            unfused_right: self.unfused_right.clone(),
            subpixel: Vec::new(),
            images: None,
            block: 1,
        };
        let span = |start: usize, end: usize| Span {
            start: start as u32,
            len: (end - start) as u32,
        };
        for s in &self.steregions {
            let a = message.parts.len();
            message.parts.extend_from_slice(&s.left_parts);
            let b = message.parts.len();
            message.parts.extend_from_slice(&s.right_parts);
            let c = message.parts.len();
            let p = message.points.len();
            message.points.extend_from_slice(&s.points);
            message.steregions.push(SteregionRecord {
                left_parts: span(a, b),
                right_parts: span(b, c),
                local_doubt: s.local_doubt as f32,
                total_doubt: s.total_doubt as f32,
                minimum_disparity: s.minimum_disparity,
                points: span(p, message.points.len()),
            });
        }
        message
    }
}
