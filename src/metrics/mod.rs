//! Image error metrics against a reference.
//!
//! Owns: RMSE, relative MSE and per-channel mean ratios between two linear HDR
//! images. Must not touch: rendering, files other than through [`Image`].
//! Its submodules: references from two halves ([`reference`]), the mask of the
//! pixels away from edges ([`mask`]) and, with the `bench` feature (a default), the
//! speed-vs-error benchmark (`bench`, its plots `plot`) with its optional external
//! peer, Mitsuba 3 (`mitsuba`): tooling beside the engine, so the library without it
//! needs no plotting crate.
//!
//! Relative MSE follows Mitsuba's convention, used by the references:
//! relMSE = mean over pixels and channels of (t − r)² / (r² + 0.01).

#[cfg(feature = "bench")]
pub mod bench;
pub mod mask;
#[cfg(feature = "bench")]
pub mod mitsuba;
#[cfg(feature = "bench")]
pub mod plot;
pub mod reference;

use crate::error::{Error, Result};
use crate::render::{Image, RELMSE_EPSILON};
use serde::Serialize;

/// The errors of a test image against a reference.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub width: u32,
    pub height: u32,
    /// The pixels compared (all of them, or those of the mask).
    pub pixels: usize,
    /// √(mean over pixels and channels of (t − r)²).
    pub rmse: f64,
    /// Mean over pixels and channels of (t − r)² / (r² + 0.01).
    pub relmse: f64,
    /// Per channel: mean(t) / mean(r); 1 where both are all zero, `None`
    /// (undefined: JSON null) where only the reference's is.
    pub mean_ratio: [Option<f64>; 3],
    pub mean_test: [f64; 3],
    pub mean_reference: [f64; 3],
    /// Non-finite values found in the test image (counted as errors of size 0 in
    /// the sums above, so one bad pixel cannot hide the rest).
    pub non_finite: usize,
}

/// Compares `test` against `reference`; an error when the sizes differ or the
/// reference holds NaN or ∞ (it is the truth: nothing can be measured against it).
pub fn compare(test: &Image, reference: &Image) -> Result<Comparison> {
    compare_where(test, reference, None)
}

/// As [`compare`], over the pixels whose flag in `mask` (row-major, one per pixel) is
/// true; an error when the mask's length is not the images'. Means are over those
/// pixels too.
pub fn compare_where(test: &Image, reference: &Image, mask: Option<&[bool]>) -> Result<Comparison> {
    let bad = reference.pixels.iter().filter(|p| !p.is_finite()).count();
    if bad > 0 {
        return Err(Error::Images(format!("the reference has {bad} pixel(s) with NaN or infinite values")));
    }
    if test.width != reference.width || test.height != reference.height {
        return Err(Error::Images(format!(
            "image sizes differ: test is {}×{}, reference is {}×{}",
            test.width, test.height, reference.width, reference.height
        )));
    }
    if let Some(m) = mask
        && m.len() != reference.pixels.len()
    {
        return Err(Error::Images(format!(
            "the mask has {} pixels, the images {}×{}",
            m.len(),
            reference.width,
            reference.height
        )));
    }
    let mut se = 0.0f64;
    let mut rel = 0.0f64;
    let mut sum_t = [0.0f64; 3];
    let mut sum_r = [0.0f64; 3];
    let mut non_finite = 0;
    let mut n = 0usize;
    for (i, (t, r)) in test.pixels.iter().zip(&reference.pixels).enumerate() {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        n += 1;
        for c in 0..3 {
            let (t, r) = (t[c] as f64, r[c] as f64);
            if !t.is_finite() {
                non_finite += 1;
                continue;
            }
            let d = t - r;
            se += d * d;
            rel += d * d / (r * r + RELMSE_EPSILON);
            sum_t[c] += t;
            sum_r[c] += r;
        }
    }
    let pixels = n;
    let n = n.max(1) as f64;
    let samples = 3.0 * n;
    let ratio = |c: usize| {
        if sum_r[c] != 0.0 {
            Some(sum_t[c] / sum_r[c])
        } else if sum_t[c] == 0.0 {
            Some(1.0)
        } else {
            None
        }
    };
    Ok(Comparison {
        width: test.width,
        height: test.height,
        pixels,
        rmse: (se / samples).sqrt(),
        relmse: rel / samples,
        mean_ratio: [ratio(0), ratio(1), ratio(2)],
        mean_test: sum_t.map(|s| s / n),
        mean_reference: sum_r.map(|s| s / n),
        non_finite,
    })
}

/// The noise part of the relative MSE of the average of two independent renders
/// A and B: E[(A − B)²] = 2σ² and the average has variance σ²/2, so its expected
/// relMSE against the truth is mean((A − B)² / (r² + 0.01)) / 4, with r the
/// reference (a noisy image in the denominator would inflate the estimate).
pub fn noise_relmse(a: &Image, b: &Image, reference: &Image) -> Result<f64> {
    if a.width != b.width || a.height != b.height {
        return Err(Error::Images("image sizes differ".into()));
    }
    compare(a, reference)?;
    let mut sum = 0.0f64;
    for ((p, q), r) in a.pixels.iter().zip(&b.pixels).zip(&reference.pixels) {
        for c in 0..3 {
            let d = (p[c] - q[c]) as f64;
            let r = r[c] as f64;
            sum += d * d / (r * r + RELMSE_EPSILON);
        }
    }
    Ok(sum / (3.0 * a.pixels.len().max(1) as f64) / 4.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn metrics_of_a_known_difference() {
        let mut r = Image::new(2, 1);
        r.pixels = vec![Vec3A::splat(1.0), Vec3A::splat(0.0)];
        let mut t = r.clone();
        t.pixels[0] = Vec3A::splat(1.1);
        let c = compare(&t, &r).unwrap();
        // One pixel off by 0.1 in all channels out of two pixels.
        assert!((c.rmse - (0.01f64 / 2.0).sqrt()).abs() < 1e-6);
        assert!((c.relmse - 0.01 / 1.01 / 2.0).abs() < 1e-6);
        assert!((c.mean_ratio[0].unwrap() - 1.1).abs() < 1e-6);
        assert!(compare(&Image::new(3, 1), &r).is_err());
        // Against a black reference the ratio is undefined, and a reference with
        // NaN is refused.
        let black = Image::new(2, 1);
        assert_eq!(compare(&t, &black).unwrap().mean_ratio, [None; 3]);
        assert_eq!(compare(&black, &black).unwrap().mean_ratio, [Some(1.0); 3]);
        let mut nan = r.clone();
        nan.pixels[1].y = f32::NAN;
        assert!(compare(&t, &nan).unwrap_err().to_string().contains("NaN"));
    }

    #[test]
    fn a_mask_keeps_only_its_pixels() {
        let mut r = Image::new(3, 1);
        r.pixels = vec![Vec3A::splat(1.0), Vec3A::splat(2.0), Vec3A::splat(0.5)];
        let mut t = r.clone();
        t.pixels[1] = Vec3A::splat(3.0);
        // Without the differing pixel the images agree exactly.
        let c = compare_where(&t, &r, Some(&[true, false, true])).unwrap();
        assert_eq!((c.pixels, c.rmse, c.relmse), (2, 0.0, 0.0));
        assert!((c.mean_reference[0] - 0.75).abs() < 1e-9);
        // With it, its error is averaged over the two pixels kept.
        let c = compare_where(&t, &r, Some(&[false, true, true])).unwrap();
        assert!((c.rmse - 0.5f64.sqrt()).abs() < 1e-6, "{}", c.rmse);
        assert_eq!(compare(&t, &r).unwrap().pixels, 3);
        let e = compare_where(&t, &r, Some(&[true])).unwrap_err().to_string();
        assert!(e.contains("mask has 1 pixels"), "{e}");
    }
}
