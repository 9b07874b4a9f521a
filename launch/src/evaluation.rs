//! `launch eval`: runs the pipeline on pairs with ground truth and scores `disparity.pfm` the
//! Middlebury way (`launch::eval`), writing the table as Markdown and JSON. One scene is given
//! by its files; a directory of scenes holds one subdirectory per scene in Middlebury's layout
//! (`im2.png` left, `im6.png` right, `disp2.png` left truth, optional `disp6.png` right truth).

use crate::run;
use anyhow::{bail, Context, Result};
use launch::eval::{non_occluded, score, upsample, Score};
use serde_json::json;
use std::path::{Path, PathBuf};

pub struct Scene {
    pub name: String,
    pub left: PathBuf,
    pub right: PathBuf,
    pub truth: PathBuf,
    pub truth_right: Option<PathBuf>,
}

/// The scenes of a directory, by sorted name.
pub fn scenes_in(dir: &Path) -> Result<Vec<Scene>> {
    let mut scenes = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the directory of scenes", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("im2.png").is_file())
        .collect();
    entries.sort();
    for d in entries {
        let truth = d.join("disp2.png");
        if !truth.is_file() {
            bail!("{}: no ground truth", truth.display());
        }
        let right_truth = d.join("disp6.png");
        scenes.push(Scene {
            name: d
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            left: d.join("im2.png"),
            right: d.join("im6.png"),
            truth,
            truth_right: right_truth.is_file().then_some(right_truth),
        });
    }
    if scenes.is_empty() {
        bail!(
            "{}: no scene directories (each with im2.png, im6.png, disp2.png)",
            dir.display()
        );
    }
    Ok(scenes)
}

pub struct Settings<'a> {
    pub out: &'a Path,
    pub scale: f32,
    pub block: &'a str,
    pub thesis: bool,
    pub levels: &'a str,
    /// 3-BUILD's per-pixel step (off: the mold).
    pub refine: bool,
    pub max_disparity: Option<u32>,
    pub rig: Option<PathBuf>,
    pub stages: &'a [String],
    pub timeout: Option<u64>,
}

fn truth_image(path: &Path) -> Result<image::GrayImage> {
    let image = image::open(path)
        .with_context(|| format!("{}: cannot read the ground truth", path.display()))?;
    Ok(image.into_luma8())
}

pub fn evaluate(scenes: &[Scene], settings: &Settings) -> Result<()> {
    let mut rows: Vec<(String, u32, Score)> = Vec::new();
    for scene in scenes {
        let out = settings.out.join(&scene.name);
        let mut plan = run::plan(
            vec![(scene.left.clone(), scene.right.clone())],
            false,
            out.clone(),
            settings.rig.clone(),
            (settings.block, settings.thesis, settings.levels),
            settings.max_disparity,
            None,
            settings.stages,
            settings.timeout,
        )?;
        plan.refine &= settings.refine;
        let truth = truth_image(&scene.truth)?;
        let truth_right = scene.truth_right.as_deref().map(truth_image).transpose()?;
        let (w, h) = truth.dimensions();
        if (w / plan.block, h / plan.block) != (plan.width, plan.height) {
            bail!(
                "{}: {w}×{h} does not match the images",
                scene.truth.display()
            );
        }
        run::run(&plan)?;
        let pfm = out.join("disparity.pfm");
        let bytes =
            std::fs::read(&pfm).with_context(|| format!("{}: cannot read", pfm.display()))?;
        let map = protocol::pfm::DisparityMap::from_pfm(&bytes)
            .with_context(|| format!("{}: bad disparity file", pfm.display()))?;
        // The per-pixel step writes the map at the images' own size; the mold at the fused one.
        let k = if map.width == w { 1 } else { plan.block };
        let estimate = upsample(&map, k, w, h);
        let s = score(
            &estimate,
            &non_occluded(&truth, truth_right.as_ref(), settings.scale),
        );
        eprintln!(
            "launch: {}: density {:.1} %, bad-1 {:.1} %, bad-2 {:.1} %",
            scene.name,
            100.0 * s.density,
            100.0 * s.bad1,
            100.0 * s.bad2
        );
        rows.push((scene.name.clone(), plan.block, s));
    }
    let mut md = String::from("| scene | block | non-occluded pixels | density | bad-1 | bad-2 | bad-1 among estimated | bad-2 among estimated |\n|---|---|---|---|---|---|---|---|\n");
    let pct = |v: f64| format!("{:.1} %", 100.0 * v);
    for (name, block, s) in &rows {
        md.push_str(&format!(
            "| {name} | {block} | {} | {} | {} | {} | {} | {} |\n",
            s.pixels,
            pct(s.density),
            pct(s.bad1),
            pct(s.bad2),
            pct(s.bad1_estimated),
            pct(s.bad2_estimated)
        ));
    }
    let table = json!(rows
        .iter()
        .map(|(name, block, s)| json!({ "scene": name, "block": block, "pixels": s.pixels, "density": s.density, "bad1": s.bad1, "bad2": s.bad2, "bad1_estimated": s.bad1_estimated, "bad2_estimated": s.bad2_estimated }))
        .collect::<Vec<_>>());
    std::fs::write(settings.out.join("eval.md"), &md)
        .with_context(|| format!("{}: cannot write", settings.out.display()))?;
    std::fs::write(
        settings.out.join("eval.json"),
        serde_json::to_string_pretty(&table)? + "\n",
    )
    .with_context(|| format!("{}: cannot write", settings.out.display()))?;
    print!("{md}");
    Ok(())
}
