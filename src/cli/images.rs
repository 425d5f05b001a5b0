//! `icpreview compare` and `icpreview reference`: error metrics of an image
//! against a reference, and a reference merged from two independent halves.

use anyhow::{Context, Result};
use icpreview::metrics;
use icpreview::render::Image;
use icpreview::scene::Scene;
use std::path::Path;

/// Merges two halves into a reference and its JSON.
pub fn reference(a: &Path, b: &Path, out: &Path, spp_per_half: u32, made_with: &str) -> Result<()> {
    let (ia, ib) = (Image::load(a)?, Image::load(b)?);
    let (mean, info) = metrics::reference::merge(&ia, &ib, spp_per_half, made_with)
        .with_context(|| format!("{} and {}", a.display(), b.display()))?;
    icpreview::output::check_files(&[("-o", out), ("-o (its .json)", &out.with_extension("json"))])?;
    mean.save(out, 0.0)?;
    let json = serde_json::to_vec_pretty(&info)?;
    icpreview::output::write_atomic(&out.with_extension("json"), &json)?;
    println!(
        "{}: {} spp, noise RMSE {:.3e}, relMSE {:.3e}, mean {:.4} / {:.4} / {:.4}, halves A/B {:.4} / {:.4} / {:.4}",
        out.display(),
        info.spp,
        info.noise_rmse,
        info.noise_relmse,
        info.mean[0],
        info.mean[1],
        info.mean[2],
        info.halves_ratio[0],
        info.halves_ratio[1],
        info.halves_ratio[2]
    );
    Ok(())
}

/// Prints the comparison of `test` against `reference`, over the pixels away from
/// the edges of `mask_scene`'s camera (with its margin in pixels) where one is given
/// (written to `save_mask` as an image where that is given).
pub fn compare(
    test: &Path,
    reference: &Path,
    json: bool,
    mask_scene: Option<(&Scene, u32)>,
    save_mask: Option<&Path>,
) -> Result<()> {
    let t = Image::load(test)?;
    let r = Image::load(reference)?;
    let mask = match mask_scene {
        Some((scene, margin)) => {
            let cam = &scene.camera;
            if (cam.width, cam.height) != (r.width, r.height) {
                anyhow::bail!(
                    "{}: {}×{}, but the scene's camera for --away-from-edges is {}×{}",
                    reference.display(),
                    r.width,
                    r.height,
                    cam.width,
                    cam.height
                );
            }
            Some(metrics::mask::away_from_edges(scene, margin))
        }
        None => None,
    };
    if let (Some(m), Some(out)) = (&mask, save_mask) {
        icpreview::output::check_files(&[("--save-mask", out)])?;
        let mut img = Image::new(m.width, m.height);
        for (p, &inside) in img.pixels.iter_mut().zip(&m.inside) {
            *p = glam::Vec3A::splat(if inside { 1.0 } else { 0.0 });
        }
        img.save(out, 0.0)?;
    }
    let c = metrics::compare_where(&t, &r, mask.as_ref().map(|m| m.inside.as_slice()))
        .with_context(|| format!("{} vs {}", test.display(), reference.display()))?;
    if json {
        let mut v = serde_json::to_value(&c)?;
        if let Some(m) = &mask {
            v["mask_fraction"] = serde_json::json!(m.fraction());
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("size        {}×{}", c.width, c.height);
        if let Some(m) = &mask {
            println!("compared    {} pixels ({:.1} % away from edges)", c.pixels, 100.0 * m.fraction());
        }
        println!("rmse        {:.6}", c.rmse);
        println!("relmse      {:.6e}", c.relmse);
        let r = c.mean_ratio.map(|r| r.map_or("undefined".to_string(), |v| format!("{v:.4}")));
        println!("mean ratio  {} {} {}", r[0], r[1], r[2]);
        if c.non_finite > 0 {
            println!("non-finite  {}", c.non_finite);
        }
    }
    Ok(())
}
