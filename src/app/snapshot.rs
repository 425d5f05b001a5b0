//! Snapshots: the displayed state of a job written side by side into a new folder.
//!
//! Owns: the folder naming (timestamped, never reusing an existing folder) and the
//! files of a snapshot — `image.png` (as displayed: exposure and transfer curve),
//! `image.exr` and `image.hdr` (linear), `records.csv`, `parameters.json`,
//! `stats.json`, the layers that can be shown (`error.png` with a reference,
//! `cache.png` and `records.png` with the cache: [`super::layers`]), and `view.png`
//! (the window's image area with the overlay, written by the window from its
//! capture). Every file is written atomically. Must not touch: the window or
//! the render thread; it works on a copy of a published frame.

use super::layers::Layer;
use anyhow::{Context, Result};
use icpreview::irradiance::Record;
use icpreview::output::write_atomic;
use icpreview::render::Image;
use icpreview::render::session::Frame;
use std::path::{Path, PathBuf};

/// Everything a snapshot holds.
pub struct Snapshot<'a> {
    pub image: &'a Image,
    pub records: &'a [Record],
    /// What each pixel's lookup did (the cache and records layers; empty without).
    pub lookups: &'a [icpreview::irradiance::Lookup],
    /// The reference the error layer is measured against.
    pub reference: Option<&'a Image>,
    /// The error estimate's map (the estimate layer; none before two passes).
    pub estimate: Option<&'a icpreview::render::estimate::EstimateMap>,
    /// Display transform of the PNG.
    pub exposure: f32,
    pub srgb: bool,
    pub parameters: serde_json::Value,
    pub stats: serde_json::Value,
}

/// The parameters written into a snapshot of `frame` (`parameters.json`), with
/// the display transform it was shown with.
pub fn parameters(frame: &Frame, exposure: f32, srgb: bool) -> serde_json::Value {
    serde_json::json!({
        "scene": frame.source.label(),
        "settings": frame.settings,
        "camera": {
            "eye": frame.camera.eye.to_array(),
            "target": frame.camera.target.to_array(),
            "up": frame.camera.up.to_array(),
            "vfov_deg": frame.camera.vfov_deg,
            "width": frame.camera.width,
            "height": frame.camera.height,
        },
        "display": { "exposure": exposure, "srgb": srgb },
        "passes_done": frame.passes_done,
    })
}

/// `YYYYMMDD-HHMMSS` (UTC) of a Unix time.
pub fn timestamp(unix_secs: u64) -> String {
    let days = (unix_secs / 86_400) as i64;
    let rem = unix_secs % 86_400;
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, rem / 60 % 60, rem % 60)
}

/// Creates a new folder `parent/snapshot-TIMESTAMP[-N]`; an existing folder is
/// never reused (creation is the existence test, so two writers cannot share one).
pub fn new_folder(parent: &Path, unix_secs: u64) -> Result<PathBuf> {
    std::fs::create_dir_all(parent).with_context(|| format!("{}: cannot create the folder", parent.display()))?;
    let base = format!("snapshot-{}", timestamp(unix_secs));
    for n in 0..10_000 {
        let name = if n == 0 { base.clone() } else { format!("{base}-{n}") };
        let dir = parent.join(name);
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e).with_context(|| format!("{}: cannot create the folder", dir.display())),
        }
    }
    anyhow::bail!("{}: too many snapshots with the same time stamp", parent.display())
}

/// The displayed 8-bit pixels: exposure, then sRGB or a plain clip ("linear").
pub fn display_rgb8(image: &Image, exposure: f32, srgb: bool) -> Vec<u8> {
    if srgb {
        return image.to_srgb8(exposure);
    }
    let scale = 2f32.powf(exposure);
    image
        .pixels
        .iter()
        .flat_map(|p| {
            (*p * scale).to_array().map(|c| if c.is_nan() { 0 } else { (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8 })
        })
        .collect()
}

/// A new snapshot folder under `parent`, named by the current time.
pub fn create(parent: &Path) -> Result<PathBuf> {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    new_folder(parent, now)
}

/// Writes the snapshot into a new folder under `parent`; returns the folder.
pub fn write(parent: &Path, snap: &Snapshot<'_>) -> Result<PathBuf> {
    let dir = create(parent)?;
    write_into(&dir, snap)?;
    Ok(dir)
}

/// Writes the snapshot's files into `dir`.
pub fn write_into(dir: &Path, snap: &Snapshot<'_>) -> Result<()> {
    let (w, h) = (snap.image.width, snap.image.height);
    write_png(&dir.join("image.png"), w, h, display_rgb8(snap.image, snap.exposure, snap.srgb))?;
    let sources = super::layers::Sources {
        image: snap.image,
        reference: snap.reference,
        lookups: snap.lookups,
        estimate: snap.estimate,
    };
    for layer in [Layer::Error, Layer::Estimate, Layer::Cache, Layer::Records] {
        // A layer that cannot be shown (no reference, no cache) is not written.
        if let Ok(r) = super::layers::render(layer, sources) {
            write_png(&dir.join(format!("{}.png", layer.name())), w, h, r.rgb)?;
        }
    }
    snap.image.save(&dir.join("image.exr"), 0.0)?;
    snap.image.save(&dir.join("image.hdr"), 0.0)?;
    icpreview::irradiance::write_records_csv(&dir.join("records.csv"), snap.records)?;
    write_atomic(&dir.join("parameters.json"), &serde_json::to_vec_pretty(&snap.parameters)?)?;
    write_atomic(&dir.join("stats.json"), &serde_json::to_vec_pretty(&snap.stats)?)?;
    Ok(())
}

/// Writes 8-bit RGB pixels as a PNG (atomically).
pub fn write_png(path: &Path, w: u32, h: u32, rgb: Vec<u8>) -> Result<()> {
    let png = image::RgbImage::from_raw(w, h, rgb).context("image size")?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    png.write_to(&mut bytes, image::ImageFormat::Png).context("PNG encoding")?;
    Ok(write_atomic(path, bytes.get_ref())?)
}

/// A rectangle in points as whole pixels: [x, y, width, height].
pub fn image_rect_px(rect: eframe::egui::Rect, ppp: f32) -> [u32; 4] {
    let px = |v: f32| (v * ppp).round().max(0.0) as u32;
    [px(rect.min.x), px(rect.min.y), px(rect.width()), px(rect.height())]
}

/// Writes the part `rect_px` (x, y, width, height in pixels) of a window capture
/// as `path` (PNG, atomically).
pub fn write_capture(path: &Path, capture: &eframe::egui::ColorImage, rect_px: [u32; 4]) -> Result<()> {
    let [cw, ch] = capture.size;
    let [x0, y0, w, h] = rect_px;
    let (x1, y1) = ((x0 + w).min(cw as u32), (y0 + h).min(ch as u32));
    anyhow::ensure!(x1 > x0 && y1 > y0, "{}: the image is not on screen", path.display());
    let mut rgb = Vec::with_capacity(((x1 - x0) * (y1 - y0) * 3) as usize);
    for y in y0..y1 {
        for x in x0..x1 {
            let c = capture.pixels[y as usize * cw + x as usize];
            rgb.extend([c.r(), c.g(), c.b()]);
        }
    }
    write_png(path, x1 - x0, y1 - y0, rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The files a snapshot folder holds.
    const FILES: [&str; 6] = ["image.png", "image.exr", "image.hdr", "records.csv", "parameters.json", "stats.json"];

    #[test]
    fn timestamps_are_civil_utc() {
        assert_eq!(timestamp(0), "19700101-000000");
        // 2000-02-29 12:34:56 UTC
        assert_eq!(timestamp(951_827_696), "20000229-123456");
    }

    #[test]
    fn snapshots_never_overwrite_and_hold_all_files() {
        let parent = std::env::temp_dir().join(format!("icpreview-snap-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&parent);
        let a = new_folder(&parent, 1000).unwrap();
        let b = new_folder(&parent, 1000).unwrap();
        assert_ne!(a, b);
        assert!(b.file_name().unwrap().to_string_lossy().ends_with("-1"));
        let mut img = Image::new(4, 3);
        img.pixels[5] = glam::Vec3A::new(2.0, 0.5, 0.25);
        let snap = Snapshot {
            image: &img,
            records: &[],
            lookups: &[],
            reference: None,
            estimate: None,
            exposure: 0.0,
            srgb: true,
            parameters: serde_json::json!({"k": 1.0}),
            stats: serde_json::json!({"rays": 3}),
        };
        let dir = write(&parent, &snap).unwrap();
        for f in FILES {
            assert!(dir.join(f).is_file(), "{f} missing");
        }
        assert_eq!(Image::load(&dir.join("image.exr")).unwrap(), img);
        let png = image::open(dir.join("image.png")).unwrap().to_rgb8();
        assert_eq!(png.get_pixel(1, 1).0, [255, 188, 137]);
        for layer in ["error.png", "estimate.png", "cache.png", "records.png"] {
            assert!(!dir.join(layer).exists(), "{layer}: no reference, no estimate, no lookups, no layer");
        }
        // With a reference, an estimate and the lookups of a cached pass, each
        // layer is saved.
        let lookups = vec![icpreview::irradiance::Lookup::default(); 12];
        let map = icpreview::render::estimate::EstimateMap {
            width: 4,
            height: 3,
            noise: vec![0.01; 12],
            probes: vec![(1, 1, 0.1)],
        };
        let with_layers = Snapshot { lookups: &lookups, reference: Some(&img), estimate: Some(&map), ..snap };
        let dir = write(&parent, &with_layers).unwrap();
        for layer in ["error.png", "estimate.png", "cache.png", "records.png"] {
            let png = image::open(dir.join(layer)).unwrap_or_else(|e| panic!("{layer}: {e}")).to_rgb8();
            assert_eq!(png.dimensions(), (4, 3), "{layer}");
        }
        let _ = std::fs::remove_dir_all(&parent);
    }
}
