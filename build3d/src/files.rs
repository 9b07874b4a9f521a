//! The files of one frame (DESIGN.md, outputs), each written to a temporary name and renamed,
//! so that a crash never leaves a half-written file.

use anyhow::{Context, Result};
use build3d::{disparity, export, views, Camera, Model};
use std::path::Path;

/// Fails early, naming the directory, when the output directory cannot be created or written.
pub fn check_writable(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the output directory", dir.display()))?;
    let probe = dir.join(".build3d.probe");
    std::fs::write(&probe, b"")
        .with_context(|| format!("{}: cannot write into the output directory", dir.display()))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

fn write_atomically(target: &Path, bytes: &[u8]) -> Result<()> {
    protocol::process::write_atomically(target, bytes).map_err(anyhow::Error::msg)
}

fn png(picture: &image::RgbImage) -> Result<Vec<u8>> {
    let mut encoded = Vec::new();
    picture
        .write_to(
            &mut std::io::Cursor::new(&mut encoded),
            image::ImageFormat::Png,
        )
        .context("encoding a picture")?;
    Ok(encoded)
}

/// Writes mesh.ply, mesh.obj, disparity.pfm, disparity.png, cloud.ply (when given) and (with
/// `views`) the views plots/view_{0,23,90}.png into `dir`.
/// `map` is the disparity map to write (the mold's, or its per-pixel refinement at the input
/// images' size), `max_disparity` in its pixels and in those of the views' model; `views`, the
/// model and camera the views are rendered from (the refined surfaces where there are some).
pub fn write_frame(
    dir: &Path,
    model: &Model,
    map: &disparity::DisparityMap,
    (max_disparity, view_max_disparity): (u32, u32),
    views: Option<(&Model, &Camera)>,
    cloud: Option<&[u8]>,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    if let Some(cloud) = cloud {
        write_atomically(&dir.join("cloud.ply"), cloud)?;
    }
    write_atomically(&dir.join("mesh.ply"), &export::ply(model))?;
    write_atomically(&dir.join("mesh.obj"), export::obj(model).as_bytes())?;
    write_atomically(&dir.join("disparity.pfm"), &export::pfm(map))?;
    write_atomically(
        &dir.join("disparity.png"),
        &png(&disparity::disparity_picture(map, max_disparity))?,
    )?;
    if let Some((view_model, view_camera)) = views {
        let plots = dir.join("plots");
        std::fs::create_dir_all(&plots)
            .with_context(|| format!("{}: cannot create", plots.display()))?;
        for yaw in [0.0, 23.0, 90.0] {
            let picture = views::view(
                view_model,
                view_camera,
                view_max_disparity,
                yaw,
                &views::ViewParams::default(),
            );
            write_atomically(&plots.join(format!("view_{yaw}.png")), &png(&picture)?)?;
        }
    }
    Ok(())
}
