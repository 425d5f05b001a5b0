//! The layers the image view shows in place of the render (`view --layer`, the
//! Display panel): the per-pixel relative error against the loaded reference, the
//! estimated error without one, what each pixel's cache lookup did, and how many
//! records it used.
//!
//! Owns: the layer choice, each layer's colouring into 8-bit RGB (what the window
//! displays and a snapshot saves as `error.png`, `cache.png`, `records.png`) and
//! the legends' contents. The lookups come from the engine's latest cached pass
//! ([`icpreview::render::progressive::Job::lookups`]): one jittered sample per
//! pixel, so the cache and records layers show that pass, not an average.

use super::overlay::ramp;
use icpreview::irradiance::{Lookup, Outcome};
use icpreview::render::estimate::EstimateMap;
use icpreview::render::{Image, RELMSE_EPSILON};
use serde::{Deserialize, Serialize};

/// What the image view shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum Layer {
    /// The render.
    #[default]
    Image,
    /// Relative error against the reference, log scale.
    Error,
    /// The estimated relative error without a reference, log scale: each pixel's
    /// noise, and the probes' bias at their ringed pixels.
    Estimate,
    /// What each pixel's lookup did.
    Cache,
    /// The number of records each lookup used.
    Records,
}

impl Layer {
    pub const ALL: [Layer; 5] = [Layer::Image, Layer::Error, Layer::Estimate, Layer::Cache, Layer::Records];
    pub fn name(self) -> &'static str {
        match self {
            Layer::Image => "image",
            Layer::Error => "error",
            Layer::Estimate => "estimate",
            Layer::Cache => "cache",
            Layer::Records => "records",
        }
    }
}

/// The error layer's scale: relative errors from 10⁻³ (dark) to 1 (yellow), log.
pub const ERROR_DECADES: (f32, f32) = (-3.0, 0.0);

/// Per-pixel relative error, the square root of the pixel's relMSE term (the
/// metric of `icpreview compare`): e = sqrt(mean_c (t_c − r_c)² / (r_c² + 0.01)).
pub fn relative_error(t: glam::Vec3A, r: glam::Vec3A) -> f32 {
    let d = t - r;
    let terms = d * d / (r * r + glam::Vec3A::splat(RELMSE_EPSILON as f32));
    let e = (terms.element_sum() / 3.0).sqrt();
    if e.is_finite() { e } else { 0.0 }
}

/// Where value `v` falls on a log10 scale over `decades` (0 at the low end, 1 at the high).
fn log_position(v: f32, decades: (f32, f32)) -> f32 {
    let l = v.max(1e-30).log10();
    ((l - decades.0) / (decades.1 - decades.0)).clamp(0.0, 1.0)
}

fn rgb8(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
}

/// The error layer, or why there is none (no reference, or one of another size).
pub fn error_rgb8(image: &Image, reference: Option<&Image>) -> Result<Vec<u8>, String> {
    let r = reference.ok_or("the error layer needs a reference (--reference, or Load reference…)")?;
    if (r.width, r.height) != (image.width, image.height) {
        return Err(format!(
            "the reference is {}×{}, the image {}×{}: no error layer",
            r.width, r.height, image.width, image.height
        ));
    }
    Ok(image
        .pixels
        .iter()
        .zip(&r.pixels)
        .flat_map(|(t, r)| rgb8(ramp(log_position(relative_error(*t, *r), ERROR_DECADES))))
        .collect())
}

/// The estimate layer, or why there is none: each pixel's estimated noise
/// (√ of its relMSE term) on the error layer's ramp, darkened to half so that the
/// probes stand out: each probe's pixel in full colour, its bias (√ of its bias²
/// term) on the same ramp, ringed in white (3 × 3 pixels in all).
pub fn estimate_rgb8(map: Option<&EstimateMap>, w: u32, h: u32) -> Result<Vec<u8>, String> {
    let m = map.ok_or("no error estimate yet (it needs two final passes, and the estimate on)")?;
    if (m.width, m.height) != (w, h) || m.noise.len() != (w * h) as usize {
        return Err("the estimate is of another image size".into());
    }
    let mut rgb: Vec<u8> =
        m.noise.iter().flat_map(|&e| rgb8(ramp(log_position(e, ERROR_DECADES)).map(|c| 0.5 * c))).collect();
    let mut put = |x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
            let i = 3 * (y as usize * w as usize + x as usize);
            rgb[i..i + 3].copy_from_slice(&c);
        }
    };
    for &(x, y, b) in &m.probes {
        let (x, y) = (x as i64, y as i64);
        let c = rgb8(ramp(log_position(b, ERROR_DECADES)));
        for dy in -1..=1i64 {
            for dx in -1..=1i64 {
                let ring = dx != 0 || dy != 0;
                put(x + dx, y + dy, if ring { [255, 255, 255] } else { c });
            }
        }
    }
    Ok(rgb)
}

/// The cache layer's colours, one per outcome, with the legend's names.
pub const OUTCOMES: [(Outcome, &str, [u8; 3]); 6] = [
    (Outcome::None, "no lookup (no diffuse hit)", [24, 24, 24]),
    (Outcome::Interpolated, "interpolated", [58, 110, 165]),
    (Outcome::NegativeClamped, "extrapolation clamped at 0", [240, 196, 25]),
    (Outcome::Created, "new record made", [224, 60, 49]),
    (Outcome::LeakLost, "record lost to the leak test", [217, 95, 217]),
    (Outcome::Fallback, "hole (preview: loosest K)", [150, 150, 150]),
];

fn outcome_rgb8(o: Outcome) -> [u8; 3] {
    OUTCOMES.iter().find(|(k, _, _)| *k == o).map_or([0, 0, 0], |e| e.2)
}

/// The lookups, or why there are none to show (`w × h` of them are expected).
fn lookups_of(lookups: &[Lookup], w: u32, h: u32) -> Result<&[Lookup], String> {
    if lookups.len() == (w * h) as usize {
        Ok(lookups)
    } else {
        Err("no cached pass yet (the cache and records layers need the irradiance cache)".into())
    }
}

/// The outcomes that occur, each named with its share of the pixels.
fn outcome_shares(lookups: &[Lookup]) -> Vec<(String, [u8; 3])> {
    let n = lookups.len().max(1) as f64;
    OUTCOMES
        .iter()
        .filter_map(|&(o, name, c)| {
            let k = lookups.iter().filter(|l| l.outcome == o).count();
            (k > 0).then(|| (format!("{name}: {:.1} %", 100.0 * k as f64 / n), c))
        })
        .collect()
}

/// The cache layer.
pub fn cache_rgb8(lookups: &[Lookup], w: u32, h: u32) -> Result<Vec<u8>, String> {
    Ok(lookups_of(lookups, w, h)?.iter().flat_map(|l| outcome_rgb8(l.outcome)).collect())
}

/// The records layer and its scale's top: records used, linear from 0 (dark) to the
/// most any pixel used (yellow); pixels without a lookup black.
pub fn records_rgb8(lookups: &[Lookup], w: u32, h: u32) -> Result<(Vec<u8>, u16), String> {
    let l = lookups_of(lookups, w, h)?;
    let max = l.iter().map(|l| l.records).max().unwrap_or(0).max(1);
    let rgb = l
        .iter()
        .flat_map(|l| match l.outcome {
            Outcome::None => [0, 0, 0],
            _ => rgb8(ramp(l.records as f32 / max as f32)),
        })
        .collect();
    Ok((rgb, max))
}

/// A layer's pixels (8-bit RGB, row-major) and its legend, or why it cannot be shown.
pub struct Rendered {
    pub rgb: Vec<u8>,
    pub legend: Legend,
}

/// What a layer's legend shows.
#[derive(Clone, Debug, PartialEq)]
pub enum Legend {
    None,
    /// A colour ramp from `lo` to `hi` (labels), log or linear.
    Ramp {
        title: &'static str,
        labels: Vec<String>,
    },
    /// Named colours.
    Swatches(Vec<(String, [u8; 3])>),
}

/// What the layers are coloured from.
#[derive(Clone, Copy)]
pub struct Sources<'a> {
    pub image: &'a Image,
    pub reference: Option<&'a Image>,
    pub lookups: &'a [Lookup],
    pub estimate: Option<&'a EstimateMap>,
}

/// Colours `layer` (not [`Layer::Image`], which the caller displays itself).
pub fn render(layer: Layer, src: Sources<'_>) -> Result<Rendered, String> {
    let Sources { image, reference, lookups, estimate } = src;
    let (w, h) = (image.width, image.height);
    match layer {
        Layer::Image => Err("the image is not a layer".into()),
        Layer::Estimate => {
            let labels = (ERROR_DECADES.0 as i32..=ERROR_DECADES.1 as i32).map(|d| format!("1e{d}")).collect();
            Ok(Rendered {
                rgb: estimate_rgb8(estimate, w, h)?,
                legend: Legend::Ramp { title: "estimated error (dim: noise; ringed pixels: probes' bias)", labels },
            })
        }
        Layer::Error => {
            let labels = (ERROR_DECADES.0 as i32..=ERROR_DECADES.1 as i32).map(|d| format!("1e{d}")).collect();
            Ok(Rendered {
                rgb: error_rgb8(image, reference)?,
                legend: Legend::Ramp { title: "relative error", labels },
            })
        }
        Layer::Cache => {
            let rgb = cache_rgb8(lookups, w, h)?;
            Ok(Rendered { rgb, legend: Legend::Swatches(outcome_shares(lookups)) })
        }
        Layer::Records => {
            let (rgb, max) = records_rgb8(lookups, w, h)?;
            let labels = vec!["0".into(), format!("{}", max / 2), format!("{max}")];
            Ok(Rendered { rgb, legend: Legend::Ramp { title: "records used", labels } })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn the_error_scale_is_the_compare_metric_on_a_log_ramp() {
        let r = Vec3A::splat(0.5);
        // 10 % too bright everywhere: (0.05)² / (0.25 + 0.01) per channel.
        let e = relative_error(Vec3A::splat(0.55), r);
        assert!((e - (0.0025f32 / 0.26).sqrt()).abs() < 1e-6, "{e}");
        assert_eq!(relative_error(r, r), 0.0);
        assert_eq!(log_position(1e-3, ERROR_DECADES), 0.0);
        assert!((log_position(1e-2, ERROR_DECADES) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(log_position(5.0, ERROR_DECADES), 1.0);
        let mut img = Image::new(2, 1);
        img.pixels = vec![r, Vec3A::splat(1.5)];
        let reference = Image { width: 2, height: 1, pixels: vec![r, r] };
        let rgb = error_rgb8(&img, Some(&reference)).unwrap();
        assert_eq!(&rgb[0..3], &rgb8(ramp(0.0)), "exact: the low end");
        assert_eq!(&rgb[3..6], &rgb8(ramp(1.0)), "off by 1/0.51: the top");
        assert!(error_rgb8(&img, None).is_err());
        assert!(error_rgb8(&img, Some(&Image::new(3, 1))).unwrap_err().contains("3×1"));
    }

    #[test]
    fn the_estimate_layer_dims_the_noise_and_rings_the_probes() {
        let map = EstimateMap { width: 5, height: 5, noise: vec![1e-3; 25], probes: vec![(2, 2, 1.0)] };
        let rgb = estimate_rgb8(Some(&map), 5, 5).unwrap();
        let px = |x: usize, y: usize| [rgb[3 * (5 * y + x)], rgb[3 * (5 * y + x) + 1], rgb[3 * (5 * y + x) + 2]];
        assert_eq!(px(0, 0), rgb8(ramp(0.0).map(|c| 0.5 * c)), "noise at the low end, dimmed");
        assert_eq!(px(2, 2), rgb8(ramp(1.0)), "the probe's bias at the top, full colour");
        assert_eq!(px(1, 2), [255, 255, 255], "its ring");
        assert_eq!(px(4, 4), px(0, 0), "outside the ring: the noise");
        assert!(estimate_rgb8(None, 5, 5).unwrap_err().contains("two final passes"));
        assert!(estimate_rgb8(Some(&map), 4, 5).is_err(), "a map of another size is refused");
    }

    #[test]
    fn the_cache_and_records_layers_show_each_lookup() {
        let l = |outcome, records| Lookup { outcome, records };
        let lookups =
            [l(Outcome::None, 0), l(Outcome::Interpolated, 4), l(Outcome::Created, 0), l(Outcome::LeakLost, 8)];
        let rgb = cache_rgb8(&lookups, 2, 2).unwrap();
        assert_eq!(&rgb[0..3], &outcome_rgb8(Outcome::None));
        assert_eq!(&rgb[6..9], &[224, 60, 49]);
        let colours: std::collections::HashSet<_> = OUTCOMES.iter().map(|o| o.2).collect();
        assert_eq!(colours.len(), OUTCOMES.len(), "every outcome has its own colour");
        let (rgb, max) = records_rgb8(&lookups, 2, 2).unwrap();
        assert_eq!(max, 8);
        assert_eq!(&rgb[0..3], &[0, 0, 0]);
        assert_eq!(&rgb[3..6], &rgb8(ramp(0.5)));
        assert_eq!(&rgb[9..12], &rgb8(ramp(1.0)));
        assert!(cache_rgb8(&lookups, 3, 2).is_err(), "lookups of another size are refused");
        let shares = outcome_shares(&lookups);
        assert_eq!(shares.len(), 4, "only the outcomes that occur: {shares:?}");
        assert_eq!(shares[1].0, "interpolated: 25.0 %");
    }
}
