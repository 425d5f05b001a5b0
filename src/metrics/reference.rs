//! References made from two independent halves of a converged render.
//!
//! Owns: merging the halves A and B (different seeds) into their mean and the noise
//! that mean still carries. Per pixel and channel the halves differ by
//! A − B with E[(A − B)²] = 2σ², and the mean (A + B)/2 has variance σ²/2, so
//! σ_mean² = (A − B)²/4: the reference's RMSE against the truth is
//! √(mean (A − B)²)/2 and its relative MSE mean((A − B)²/(r² + 0.01))/4.

use super::noise_relmse;
use crate::error::{Error, Result};
use crate::render::Image;
use serde::Serialize;
use std::path::Path;

/// What a merged reference carries beside its pixels.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceInfo {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel of the mean (both halves together).
    pub spp: u32,
    /// Expected RMSE of the mean against the converged truth.
    pub noise_rmse: f64,
    /// Expected relative MSE of the mean against the converged truth.
    pub noise_relmse: f64,
    /// Mean RGB of the reference.
    pub mean: [f64; 3],
    /// Per-channel mean of half A over half B (1 ± a few 1e-4 for converged halves).
    pub halves_ratio: [f64; 3],
    /// How the halves were made.
    pub made_with: String,
}

/// The mean of two halves and its noise estimate; the halves must match in size
/// and be finite.
pub fn merge(a: &Image, b: &Image, spp_per_half: u32, made_with: &str) -> Result<(Image, ReferenceInfo)> {
    if a.width != b.width || a.height != b.height {
        let msg = format!("the halves' sizes differ: {}×{} and {}×{}", a.width, a.height, b.width, b.height);
        return Err(Error::Images(msg));
    }
    if !a.is_finite() || !b.is_finite() {
        return Err(Error::Images("a half holds NaN or infinite pixels".into()));
    }
    let mut mean = a.clone();
    for (m, q) in mean.pixels.iter_mut().zip(&b.pixels) {
        *m = 0.5 * (*m + *q);
    }
    let mut se = 0.0f64;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        se += (*p - *q).to_array().iter().map(|d| (*d as f64) * (*d as f64)).sum::<f64>();
    }
    let samples = 3.0 * a.pixels.len().max(1) as f64;
    let (ma, mb, m) = (a.mean(), b.mean(), mean.mean());
    let ratio = |x: f32, y: f32| if y != 0.0 { x as f64 / y as f64 } else { 1.0 };
    let info = ReferenceInfo {
        width: a.width,
        height: a.height,
        spp: 2 * spp_per_half,
        noise_rmse: (se / samples).sqrt() / 2.0,
        noise_relmse: noise_relmse(a, b, &mean)?,
        mean: [m.x as f64, m.y as f64, m.z as f64],
        halves_ratio: [ratio(ma.x, mb.x), ratio(ma.y, mb.y), ratio(ma.z, mb.z)],
        made_with: made_with.to_string(),
    };
    Ok((mean, info))
}

/// The reference's own noise (`noise_relmse`, its relative MSE against the truth)
/// from the JSON beside it (same name, `.json`: the one [`merge`]'s caller writes,
/// or any that states `noise_relmse`); None where there is no such file. A JSON that
/// is there must parse, hold a finite `noise_relmse` ≥ 0, and, where it states a
/// `width` or `height`, state `image`'s.
pub fn noise_beside(path: &Path, image: &Image) -> Result<Option<f64>> {
    let json = path.with_extension("json");
    let text = match std::fs::read_to_string(&json) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&json, "cannot read the reference's JSON", e)),
    };
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::file(&json, e.to_string()))?;
    let field = |k: &str| v.get(k).and_then(serde_json::Value::as_f64);
    let Some(noise) = field("noise_relmse").filter(|n| n.is_finite() && *n >= 0.0) else {
        return Err(Error::file(&json, "noise_relmse: missing or not a finite number ≥ 0"));
    };
    for (key, want) in [("width", image.width), ("height", image.height)] {
        if v.get(key).is_some_and(|w| w.as_f64() != Some(want as f64)) {
            let msg = format!("{key}: not the reference's {}×{}", image.width, image.height);
            return Err(Error::file(&json, msg));
        }
    }
    Ok(Some(noise))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn merged_noise_of_two_known_halves() {
        // Halves 1 ± 0.1 in every channel: the mean is exactly 1, its error
        // estimate (A − B)/2 = 0.1, so RMSE 0.1 and relMSE 0.01/1.01.
        let mut a = Image::new(4, 1);
        a.pixels.iter_mut().for_each(|p| *p = Vec3A::splat(1.1));
        let mut b = Image::new(4, 1);
        b.pixels.iter_mut().for_each(|p| *p = Vec3A::splat(0.9));
        let (m, info) = merge(&a, &b, 8, "test").unwrap();
        assert!(m.pixels.iter().all(|p| (*p - Vec3A::ONE).abs().max_element() < 1e-6));
        assert!((info.noise_rmse - 0.1).abs() < 1e-6);
        assert!((info.noise_relmse - 0.01 / 1.01).abs() < 1e-6);
        assert_eq!(info.spp, 16);
        assert!(merge(&a, &Image::new(3, 1), 8, "").is_err());
    }

    #[test]
    fn noise_beside_reads_what_is_there_and_refuses_what_is_wrong() {
        let dir = std::env::temp_dir().join(format!("icpreview-noise-beside-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let exr = dir.join("ref.exr");
        let image = Image::new(4, 2);
        let write = |text: &str| std::fs::write(dir.join("ref.json"), text).unwrap();
        // No JSON: no noise, and no error.
        assert!(noise_beside(&exr, &image).unwrap().is_none());
        // A JSON without width/height (as Mitsuba-made references carry) is read.
        write(r#"{"res": 4, "noise_relmse": 2.5e-4}"#);
        assert_eq!(noise_beside(&exr, &image).unwrap(), Some(2.5e-4));
        write(r#"{"width": 4, "height": 2, "noise_relmse": 1e-3}"#);
        assert_eq!(noise_beside(&exr, &image).unwrap(), Some(1e-3));
        // A stated size that is not the image's, a missing or negative noise, bad JSON.
        for bad in [r#"{"width": 5, "noise_relmse": 1e-3}"#, r#"{"width": 4}"#, r#"{"noise_relmse": -1}"#, "{"] {
            write(bad);
            let err = noise_beside(&exr, &image).unwrap_err().to_string();
            assert!(err.contains("ref.json"), "{bad}: {err}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
