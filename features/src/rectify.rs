//! III B's ideal cameras from real ones (issue 16): an image resampled as the rectified camera
//! would have seen it, by a map from `protocol::camera` (where each rectified pixel lies in the
//! original image), bilinear between the original's pixels.

use image::GrayImage;

/// Resamples `image` by `map` (one original position per pixel, row by row, the image's own
/// size), bilinear and rounded. A position outside the original takes the nearest pixel of its
/// border: the rectified image's corners then continue the border along their rays instead of
/// drawing a black edge that the eyes would take for a region boundary at different places in
/// the two images. Positions behind the camera (NaN) are black. (imageproc's warp truncates
/// rather than rounds and cannot sample the last column, so the interpolation is here.)
///
/// # Panics
/// When `map` does not have one position per pixel of `image`.
pub fn rectify(image: &GrayImage, map: &[[f32; 2]]) -> GrayImage {
    let (width, height) = image.dimensions();
    assert_eq!(
        map.len(),
        width as usize * height as usize,
        "a rectification map has one position per pixel"
    );
    let (w, h) = (width as usize, height as usize);
    let pixels = image.as_raw();
    let at = |x: usize, y: usize| pixels[y * w + x] as f32;
    let out = map
        .iter()
        .map(|&[column, line]| {
            if column.is_nan() || line.is_nan() {
                return 0;
            }
            let x = column.clamp(0.0, (w - 1) as f32);
            let y = line.clamp(0.0, (h - 1) as f32);
            let (x0, y0) = (x.floor() as usize, y.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
            let (fx, fy) = (x - x0 as f32, y - y0 as f32);
            let top = at(x0, y0) + fx * (at(x1, y0) - at(x0, y0));
            let bottom = at(x0, y1) + fx * (at(x1, y1) - at(x0, y1));
            (top + fy * (bottom - top)).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    GrayImage::from_raw(width, height, out).expect("one value per pixel")
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn the_identity_map_keeps_the_image_and_a_shift_clamps_at_the_border() {
        let image = GrayImage::from_fn(6, 4, |x, y| Luma([(10 * x + 50 * y) as u8]));
        let at = |dx: f32| -> Vec<[f32; 2]> {
            (0..4)
                .flat_map(|y| (0..6).map(move |x| [x as f32 + dx, y as f32]))
                .collect()
        };
        assert_eq!(rectify(&image, &at(0.0)).as_raw(), image.as_raw());
        let shifted = rectify(&image, &at(0.5));
        assert_eq!(shifted.get_pixel(0, 1).0[0], 55);
        // Beyond the last column: the border pixel.
        assert_eq!(shifted.get_pixel(5, 1).0[0], 100);
    }
}
