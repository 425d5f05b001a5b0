//! The viewer's adapter over the engine's progressive job.
//!
//! Owns: the one place where the window meets the engine's job API — stepping,
//! live progress, the image, depth and record snapshots, statistics, and applying
//! the viewer's controls to [`RenderSettings`]. Everything else in `app` talks to
//! [`Engine`] and [`RecordView`] only, so a change in the engine's API is absorbed
//! here. Must not touch: the window, egui, wgpu; it runs on the render thread.

use icpreview::render::{self, Image};
use icpreview::scene::{Camera, RenderSettings, Scene};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// What the overlay and the inspector need of one irradiance record.
#[derive(Clone, Copy, Debug)]
pub struct RecordView {
    pub p: glam::Vec3A,
    pub n: glam::Vec3A,
    pub e: glam::Vec3A,
    pub r_i: f32,
    pub radius: f32,
    pub pixel_size: f32,
    pub pass: u8,
    pub gradient: f32,
}

/// The job's progress as the window shows it.
#[derive(Clone, Debug, Default)]
pub struct ProgressInfo {
    pub stage: String,
    pub level_or_pass: u32,
    pub done: u64,
    pub total: u64,
}

impl ProgressInfo {
    /// Fraction of the current stage done, in [0, 1].
    pub fn fraction(&self) -> f32 {
        if self.total == 0 { 0.0 } else { (self.done as f64 / self.total as f64).clamp(0.0, 1.0) as f32 }
    }
}

/// Reads the progress of a running step from another thread.
pub type ProgressReader = Arc<dyn Fn() -> ProgressInfo + Send + Sync>;

/// The irradiance-cache and photon controls the window offers; persisted between
/// runs. Enum choices are kept by name so a stored value that the engine no longer
/// knows falls back to the default instead of failing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Controls {
    pub ic_enabled: bool,
    pub k: f32,
    pub samples_per_record: u32,
    pub weighting: String,
    pub radius: String,
    pub min_px: f32,
    pub max_px: f32,
    pub neighbor_clamp: bool,
    pub gradients: String,
    pub photons: u32,
    pub caustic_photons: u32,
}

impl Default for Controls {
    fn default() -> Self {
        Self {
            ic_enabled: true,
            k: 1.0,
            samples_per_record: 256,
            weighting: "tl".into(),
            radius: "harmonic".into(),
            min_px: 1.5,
            max_px: 20.0,
            neighbor_clamp: true,
            gradients: "occlusion".into(),
            photons: 200_000,
            caustic_photons: 200_000,
        }
    }
}

/// The range the K slider covers (logarithmic).
pub const K_RANGE: (f32, f32) = (0.05, 8.0);

/// Choices offered for the enum-valued controls: (weighting, radius, gradients).
pub fn choices() -> (Vec<&'static str>, Vec<&'static str>, Vec<&'static str>) {
    (vec!["tl", "ward"], vec!["harmonic", "min"], vec!["none", "classic", "occlusion"])
}

impl Controls {
    /// Writes the controls into render settings; values out of range are clamped
    /// to what the engine accepts.
    pub fn apply(&self, s: &mut RenderSettings) {
        s.photons.photons = self.photons.max(1);
        s.photons.caustic_photons = self.caustic_photons;
    }
}

/// A progressive render of one scene, as the window drives it.
pub struct Engine {
    scene: Arc<Scene>,
    settings: RenderSettings,
    sum: Vec<glam::Vec3A>,
    passes: u32,
    rays: u64,
    seconds: f64,
    depth: Vec<f32>,
    cancel: Arc<AtomicBool>,
    live_done: Arc<AtomicU64>,
    live_total: Arc<AtomicU64>,
}

/// Samples per pixel of one accumulation pass.
const PASS_SPP: u32 = 1;
/// Passes after which the job counts as finished.
const MAX_PASSES: u32 = 1 << 16;

impl Engine {
    pub fn new(scene: Arc<Scene>, settings: RenderSettings) -> Self {
        let cam = &scene.camera;
        let depth = primary_depth(&scene);
        let n = cam.width as usize * cam.height as usize;
        Self {
            settings,
            sum: vec![glam::Vec3A::ZERO; n],
            passes: 0,
            rays: 0,
            seconds: 0.0,
            depth,
            cancel: Arc::new(AtomicBool::new(false)),
            live_done: Arc::new(AtomicU64::new(0)),
            live_total: Arc::new(AtomicU64::new(0)),
            scene,
        }
    }

    /// One work unit; false when finished or cancelled.
    pub fn step(&mut self) -> bool {
        if self.cancel.load(Ordering::Relaxed) || self.finished() {
            return false;
        }
        let start = Instant::now();
        let opts = render::RenderOptions {
            spp: PASS_SPP,
            seed: self.settings.seed.wrapping_add(self.passes as u64 * 0x9e37_79b9),
        };
        let (done, total) = (self.live_done.clone(), self.live_total.clone());
        let pt = render::PathTracer { max_depth: self.settings.max_depth, ..render::PathTracer::default() };
        let (img, stats) = render::render(&self.scene, &pt, opts, &move |d, t| {
            done.store(d as u64, Ordering::Relaxed);
            total.store(t as u64, Ordering::Relaxed);
        });
        for (a, p) in self.sum.iter_mut().zip(&img.pixels) {
            *a += *p;
        }
        self.passes += 1;
        self.rays += stats.rays;
        self.seconds += start.elapsed().as_secs_f64();
        !self.finished()
    }

    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    pub fn progress_reader(&self) -> ProgressReader {
        let (done, total) = (self.live_done.clone(), self.live_total.clone());
        let passes = self.passes;
        Arc::new(move || ProgressInfo {
            stage: "final".into(),
            level_or_pass: passes,
            done: done.load(Ordering::Relaxed),
            total: total.load(Ordering::Relaxed),
        })
    }

    /// Whether the step about to run is part of the photon pass (not counted as a
    /// pass by `--exit-after-passes`).
    pub fn in_photon_stage(&self) -> bool {
        false
    }

    pub fn image(&self) -> Image {
        let cam = &self.scene.camera;
        let inv = 1.0 / self.passes.max(1) as f32;
        let mut img = Image::new(cam.width, cam.height);
        for (o, s) in img.pixels.iter_mut().zip(&self.sum) {
            let v = *s * inv;
            *o = if v.is_finite() { v } else { glam::Vec3A::ZERO };
        }
        img
    }

    pub fn records(&self) -> Vec<RecordView> {
        Vec::new()
    }

    pub fn depth(&self) -> Vec<f32> {
        self.depth.clone()
    }

    pub fn camera(&self) -> &Camera {
        &self.scene.camera
    }

    /// The job's statistics as JSON (written into snapshots) and the few numbers
    /// the window shows: (seconds, rays, records).
    pub fn stats(&self) -> (serde_json::Value, f64, u64, usize) {
        let v = serde_json::json!({
            "seconds": self.seconds,
            "rays": self.rays,
            "passes_done": self.passes,
            "records": 0,
            "width": self.scene.camera.width,
            "height": self.scene.camera.height,
        });
        (v, self.seconds, self.rays, 0)
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Applies new settings between steps; returns the name of what was rebuilt.
    pub fn set_settings(&mut self, s: RenderSettings) -> &'static str {
        if s == self.settings {
            return "nothing";
        }
        self.settings = s;
        self.sum.iter_mut().for_each(|p| *p = glam::Vec3A::ZERO);
        self.passes = 0;
        "restart"
    }

    pub fn finished(&self) -> bool {
        self.passes >= MAX_PASSES
    }
}

/// Distance from the eye to the primary hit through each pixel centre
/// (`f32::INFINITY` where the ray escapes).
fn primary_depth(scene: &Scene) -> Vec<f32> {
    use rayon::prelude::*;
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    (0..w * h)
        .into_par_iter()
        .map(|i| {
            let raster = glam::Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            let ray = obvhs::ray::Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
            scene.geometry.intersect(&ray).map_or(f32::INFINITY, |h| h.t)
        })
        .collect()
}

/// Writes the records as CSV (atomically).
pub fn write_records_csv(path: &Path, records: &[RecordView]) -> anyhow::Result<()> {
    let mut s = String::from("px,py,pz,nx,ny,nz,er,eg,eb,r_i,radius,pixel_size,pass,gradient\n");
    for r in records {
        use std::fmt::Write;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.p.x,
            r.p.y,
            r.p.z,
            r.n.x,
            r.n.y,
            r.n.z,
            r.e.x,
            r.e.y,
            r.e.z,
            r.r_i,
            r.radius,
            r.pixel_size,
            r.pass,
            r.gradient
        );
    }
    render::film::write_atomic(path, s.as_bytes())
}
