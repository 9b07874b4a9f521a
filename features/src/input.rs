//! Thesis I C: the digital image as EYES's predecessors saw it: 8-bit intensities, a window
//! of the original image, optionally reduced by averaging square blocks of pixels ("when the
//! entire original image was used, a 5x5 square group of pixels was averaged").
//!
//! Conventions: colour becomes luma (Rec. 601, as `image` computes it), 16-bit samples are
//! scaled to 8 bits; a window is cut before block averaging; a window side that is not a
//! multiple of the factor k drops its last `side mod k` pixels.

use image::{DynamicImage, GrayImage, ImageDecoder, ImageReader};
use protocol::Window;
use std::io::{BufRead, Seek};

/// The largest image accepted: 64 megapixels, checked from the header before decoding.
pub const MAX_PIXELS: u64 = 64 << 20;
/// The smallest image the eyes extract from (after window and averaging), per side.
pub const MIN_SIDE: u32 = 2;

/// How to turn a file into the intensity array.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InputOptions {
    pub window: Option<Window>,
    /// Block averaging factor k ≥ 1.
    pub block: u32,
}

#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("not a supported image (PNG, PGM/PPM, JPEG, TIFF): {0}")]
    UnknownFormat(String),
    #[error("image does not decode: {0}")]
    Decode(String),
    #[error("image of {width}×{height} exceeds the limit of {MAX_PIXELS} pixels")]
    TooLarge { width: u32, height: u32 },
    #[error("image of {width}×{height} is too small: at least {MIN_SIDE}×{MIN_SIDE} needed")]
    TooSmall { width: u32, height: u32 },
    #[error("window {window:?} does not lie inside the {width}×{height} image")]
    WindowOutside {
        window: Window,
        width: u32,
        height: u32,
    },
    #[error("block averaging factor {block} is invalid: it must be at least 1")]
    BadBlock { block: u32 },
}

/// Decodes an image from `reader` and returns the windowed, block-averaged 8-bit intensities.
pub fn load(reader: impl BufRead + Seek, options: InputOptions) -> Result<GrayImage, InputError> {
    let reader = ImageReader::new(reader)
        .with_guessed_format()
        .map_err(|e| InputError::Decode(e.to_string()))?;
    if reader.format().is_none() {
        return Err(InputError::UnknownFormat("format not recognised".into()));
    }
    let decoder = reader.into_decoder().map_err(|e| match e {
        image::ImageError::Unsupported(u) => InputError::UnknownFormat(u.to_string()),
        other => InputError::Decode(other.to_string()),
    })?;
    let (width, height) = decoder.dimensions();
    if width as u64 * height as u64 > MAX_PIXELS {
        return Err(InputError::TooLarge { width, height });
    }
    let image =
        DynamicImage::from_decoder(decoder).map_err(|e| InputError::Decode(e.to_string()))?;
    prepare(&image.into_luma8(), options)
}

/// Cuts the window and averages k×k blocks.
pub fn prepare(image: &GrayImage, options: InputOptions) -> Result<GrayImage, InputError> {
    let (width, height) = image.dimensions();
    if width < MIN_SIDE || height < MIN_SIDE {
        return Err(InputError::TooSmall { width, height });
    }
    let block = options.block;
    if block == 0 {
        return Err(InputError::BadBlock { block });
    }
    let window = options.window.unwrap_or(Window {
        x: 0,
        y: 0,
        width,
        height,
    });
    let inside = window.width > 0
        && window.height > 0
        && window.x as u64 + window.width as u64 <= width as u64
        && window.y as u64 + window.height as u64 <= height as u64;
    if !inside {
        return Err(InputError::WindowOutside {
            window,
            width,
            height,
        });
    }
    let (out_w, out_h) = (window.width / block, window.height / block);
    if out_w < MIN_SIDE || out_h < MIN_SIDE {
        return Err(InputError::TooSmall {
            width: out_w,
            height: out_h,
        });
    }
    let n = block * block;
    let mut out = GrayImage::new(out_w, out_h);
    for (ox, oy, pixel) in out.enumerate_pixels_mut() {
        let mut sum = 0u32;
        for dy in 0..block {
            for dx in 0..block {
                sum += image.get_pixel(window.x + ox * block + dx, window.y + oy * block + dy)[0]
                    as u32;
            }
        }
        pixel[0] = ((sum + n / 2) / n) as u8;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{ImageBuffer, Luma, Rgb};
    use std::io::Cursor;

    fn png_bytes(image: &DynamicImage) -> Vec<u8> {
        let mut bytes = Vec::new();
        image
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)
            .unwrap();
        bytes
    }

    #[test]
    fn block_averaging_rounds_the_mean_and_drops_the_remainder() {
        let image = GrayImage::from_fn(5, 4, |x, y| Luma([(x + 10 * y) as u8]));
        let out = prepare(
            &image,
            InputOptions {
                window: None,
                block: 2,
            },
        )
        .unwrap();
        assert_eq!(out.dimensions(), (2, 2));
        // block (0,0): 0,1,10,11 → 5.5 → 6
        assert_eq!(out.get_pixel(0, 0)[0], 6);
        assert_eq!(out.get_pixel(1, 1)[0], 28);
    }

    #[test]
    fn a_window_is_cut_before_averaging() {
        let image = GrayImage::from_fn(8, 8, |x, y| Luma([(x + 8 * y) as u8]));
        let window = Some(Window {
            x: 2,
            y: 3,
            width: 4,
            height: 2,
        });
        let out = prepare(&image, InputOptions { window, block: 1 }).unwrap();
        assert_eq!(out.dimensions(), (4, 2));
        assert_eq!(out.get_pixel(0, 0)[0], 26);
        let outside = Some(Window {
            x: 6,
            y: 0,
            width: 4,
            height: 2,
        });
        assert!(matches!(
            prepare(
                &image,
                InputOptions {
                    window: outside,
                    block: 1
                }
            ),
            Err(InputError::WindowOutside { .. })
        ));
        assert!(matches!(
            prepare(
                &image,
                InputOptions {
                    window: None,
                    block: 0
                }
            ),
            Err(InputError::BadBlock { .. })
        ));
        assert!(matches!(
            prepare(
                &image,
                InputOptions {
                    window: None,
                    block: 5
                }
            ),
            Err(InputError::TooSmall { .. })
        ));
    }

    #[test]
    fn colour_and_sixteen_bit_images_become_eight_bit_luma() {
        let rgb = DynamicImage::ImageRgb8(ImageBuffer::from_pixel(3, 3, Rgb([200u8, 200, 200])));
        let out = load(
            Cursor::new(png_bytes(&rgb)),
            InputOptions {
                window: None,
                block: 1,
            },
        )
        .unwrap();
        assert_eq!(out.get_pixel(1, 1)[0], 200);
        let wide = DynamicImage::ImageLuma16(ImageBuffer::from_pixel(3, 3, Luma([65535u16])));
        let out = load(
            Cursor::new(png_bytes(&wide)),
            InputOptions {
                window: None,
                block: 1,
            },
        )
        .unwrap();
        assert_eq!(out.get_pixel(0, 0)[0], 255);
    }

    #[test]
    fn garbage_and_tiny_images_are_errors() {
        let garbage = Cursor::new(b"this is not an image at all".to_vec());
        assert!(matches!(
            load(
                garbage,
                InputOptions {
                    window: None,
                    block: 1
                }
            ),
            Err(InputError::UnknownFormat(_))
        ));
        let tiny = DynamicImage::ImageLuma8(GrayImage::new(1, 1));
        assert!(matches!(
            load(
                Cursor::new(png_bytes(&tiny)),
                InputOptions {
                    window: None,
                    block: 1
                }
            ),
            Err(InputError::TooSmall { .. })
        ));
        let mut truncated = png_bytes(&DynamicImage::ImageLuma8(GrayImage::new(40, 40)));
        truncated.truncate(truncated.len() / 2);
        assert!(load(
            Cursor::new(truncated),
            InputOptions {
                window: None,
                block: 1
            }
        )
        .is_err());
    }
}

#[cfg(test)]
mod limit_tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn an_oversized_image_is_refused_from_its_header() {
        // A PGM header claiming 10 000 × 10 000 pixels, with no pixel data behind it.
        let header = b"P5\n10000 10000\n255\n".to_vec();
        assert!(matches!(
            load(
                Cursor::new(header),
                InputOptions {
                    window: None,
                    block: 1
                }
            ),
            Err(InputError::TooLarge {
                width: 10000,
                height: 10000
            })
        ));
    }
}
