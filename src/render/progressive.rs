//! The progressive job: (first look →) photon pass → coarse-to-fine prepass →
//! accumulating final passes. The window's render thread and the headless
//! `render` run this same code; each [`Job::step`] is one work unit, and parameter
//! changes enter between steps ([`Job::set_settings`]) keeping what they can.
//!
//! Two-pass rendering: the prepass visits the pixels on grids of spacing 16, 8, 4, 2
//! and 1 (each level only the pixels not on a coarser grid), follows the pixel centre's
//! ray to its first diffuse hit and makes a record wherever none is valid. The final
//! passes then mostly interpolate; they still create records where a jittered sample
//! finds none (counted as pass 5). This removes the order dependence of a single pass
//! and gives the preview: after each level a cheap interpolation-only image.
//!
//! The window's jobs (with previews) begin with a first look: one path-traced sample
//! per pixel, so that a whole image is on screen before the photon pass and the
//! first prepass level have run (on a large scene those take longer than the first
//! look: `docs/defaults.md#first-look`); the first preview replaces it.

mod passes;
mod refine;

use super::estimate::{Estimate, EstimateMap, Estimator};
pub use super::invalidation::{Built, Rebuild, invalidation};
pub use super::progress::{Progress, ProgressSnapshot, Stage};
use super::{Image, PathTracer, PhotonIntegrator, RenderOptions, RenderStats, render_cancellable};
use crate::irradiance::{
    Cache, Creator, Discriminator, FINAL_PASS, GatherCreator, Lookup, LookupStats, PREPASS_SPACINGS, PixelClamp,
    Record, Site, cache::CacheBounce,
};
use crate::photon::gather::FinalGather;
use crate::photon::{PhotonMaps, PhotonStats};
use crate::sampling::Rng;
use crate::scene::Scene;
use crate::scene::bsdf::first_diffuse;
use crate::scene::distant::Distant;
use crate::settings::{IntegratorKind, RenderSettings};
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Mirror and glass bounces a camera ray follows to its first diffuse hit.
pub const MAX_SPECULAR: u32 = 16;

/// Gather samples per pixel that one round of record refinement spends: it gathers
/// again at pixels × this / samples-per-record records. A gather sample is a path
/// (about four rays on Šibenik with its light samples), a pass's camera sample about
/// three to four rays, so a round costs a few times a pass's own rays
/// ([figures](../../docs/results/speed-vs-error.md#refinement-where-the-noise-costs)).
const REFINE_SAMPLES_PER_PIXEL: u64 = 2;

/// Record refinement measures the records' costs on every this many passes' samples,
/// from the first final pass on: the measurement costs about a lookup per pixel,
/// which at a grown K is a pass's lookups again, and costs change slowly.
const USAGE_EVERY: u32 = 4;

/// Cache statistics (flattened into the render's `--stats` JSON).
#[derive(Clone, Debug, Default, Serialize)]
pub struct IcStats {
    /// All records, those loaded from a cache file included.
    pub records: usize,
    /// Of `records`, those loaded from a cache file ([`Job::preload`]).
    pub records_loaded: usize,
    /// Records made in each pass: prepass levels 16, 8, 4, 2, 1 px, then the final passes.
    pub records_per_pass: Vec<usize>,
    /// The cache's lookup counts.
    #[serde(flatten)]
    pub lookups: LookupStats,
    /// Wall seconds of each stage: photons, prepass, final passes.
    pub seconds_photons: f64,
    pub seconds_prepass: f64,
    pub seconds_final: f64,
}

/// The progressive render job.
pub struct Job {
    scene: Arc<Scene>,
    settings: RenderSettings,
    maps: Option<Arc<PhotonMaps>>,
    cache: Option<Cache>,
    stage: Stage,
    sum: Vec<Vec3A>,
    passes: u32,
    preview: Option<Image>,
    make_previews: bool,
    /// Whether the current image's first look ([`Stage::Glance`]) has been rendered.
    glanced: bool,
    depth: Vec<f32>,
    rays: u64,
    gather_rays: u64,
    discarded: u64,
    seconds: [f64; 3],
    /// Record refinement's counts, variances and usages per record.
    refinement: refine::Refinement,
    /// Records loaded from a cache file into the current cache.
    loaded: usize,
    /// What each pixel's lookup did in the latest cached pass (row-major; empty
    /// before one).
    lookups: Vec<Lookup>,
    /// Each pixel's sample of the latest cached pass around its irradiance (row-major;
    /// empty before one): what a change of K re-reads.
    shading: Vec<crate::render::cached_gather::Shading>,
    progress: Arc<Progress>,
    cancel: Arc<AtomicBool>,
    /// The scene's distant lights as its file gave them: `settings.lights` adjusts
    /// these ([`crate::scene::distant::adjust`]).
    base_lights: Vec<Distant>,
    /// The records still hold the light before a change of the lights: gather them
    /// again before the next prepass or final pass.
    relight_pending: bool,
    /// Relightings so far (a stream of random numbers each).
    relit: u32,
    /// The error estimate's halves and probes over the current image.
    estimator: Estimator,
}

impl Job {
    /// A job for `scene` with `settings` (validated by the caller); nothing is computed
    /// until the first [`Job::step`].
    pub fn new(scene: Arc<Scene>, settings: RenderSettings) -> Self {
        let n = (scene.camera.width * scene.camera.height) as usize;
        let base_lights = scene.lights.distant().to_vec();
        let mut job = Self {
            scene,
            base_lights,
            relight_pending: false,
            relit: 0,
            estimator: Estimator::default(),
            settings,
            maps: None,
            cache: None,
            stage: Stage::Photons,
            sum: vec![Vec3A::ZERO; n],
            passes: 0,
            preview: None,
            make_previews: true,
            glanced: false,
            depth: Vec::new(),
            rays: 0,
            gather_rays: 0,
            discarded: 0,
            seconds: [0.0; 3],
            refinement: Default::default(),
            loaded: 0,
            lookups: Vec::new(),
            shading: Vec::new(),
            progress: Arc::new(Progress::default()),
            cancel: Arc::new(AtomicBool::new(false)),
        };
        job.relight_scene();
        job.stage = job.first_stage();
        job
    }

    /// The scene with its distant lights as the settings adjust them.
    fn relight_scene(&mut self) {
        let lights = crate::scene::distant::adjust(&self.base_lights, &self.settings.lights);
        if let Some(scene) = self.scene.relit(lights) {
            self.scene = Arc::new(scene);
        }
    }

    fn uses_photons(&self) -> bool {
        self.settings.integrator == IntegratorKind::Photon
    }

    fn uses_cache(&self) -> bool {
        self.uses_photons() && self.settings.ic.enabled
    }

    fn first_stage(&self) -> Stage {
        // A first look only where nothing else can show soon: no image yet and no
        // records loaded (a moved camera's first preview reads those at once).
        if self.make_previews && self.uses_photons() && !self.glanced && !self.has_image() && self.loaded == 0 {
            Stage::Glance
        } else if self.uses_photons() && self.maps.is_none() {
            Stage::Photons
        } else if self.uses_cache() {
            Stage::Prepass(0)
        } else {
            Stage::Final(0)
        }
    }

    /// Puts `records` (a cache file's, checked by
    /// [`crate::render::cache_file::load`]) into the cache before the first step, so
    /// the prepass makes records only where none of them is valid.
    pub fn preload(&mut self, records: Vec<Record>) {
        self.ensure_cache();
        let cache = self.cache.as_ref().expect("made above");
        self.loaded += records.len();
        for r in records {
            cache.insert(r);
        }
        if self.stage == Stage::Glance {
            self.stage = self.first_stage();
        }
    }

    /// Whether to render a first look and an interpolation-only preview after each
    /// prepass level (the window wants them; a headless render does not).
    pub fn set_preview(&mut self, on: bool) {
        self.make_previews = on;
        // Before any work (or at the first look), the first stage follows the choice.
        if self.stage == Stage::Glance || (self.maps.is_none() && !self.has_image()) {
            self.stage = self.first_stage();
        }
    }

    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    pub fn stage(&self) -> Stage {
        self.stage
    }

    pub fn finished(&self) -> bool {
        self.stage == Stage::Done
    }

    pub fn progress(&self) -> Arc<Progress> {
        self.progress.clone()
    }

    /// Setting this flag makes the running step return early (its partial work is
    /// dropped, except records already made). Cleared by the next step.
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    /// Final passes accumulated so far.
    pub fn passes_done(&self) -> u32 {
        self.passes
    }

    /// Per-pixel distance from the eye to the first surface along the pixel centre's
    /// ray (∞ on a miss); empty until the first step.
    pub fn depth(&self) -> &[f32] {
        &self.depth
    }

    /// The photon maps, once built.
    pub fn maps(&self) -> Option<&Arc<PhotonMaps>> {
        self.maps.as_ref()
    }

    /// Uses photon maps built elsewhere (for the same scene, seed and photon
    /// settings), skipping the photon pass: the benchmark builds them once for a sweep.
    pub fn use_maps(&mut self, maps: Arc<PhotonMaps>) {
        self.maps = Some(maps);
        if self.stage == Stage::Photons {
            self.ensure_depth();
            self.stage = self.first_stage();
        }
    }

    /// The current image: the mean of the final passes, else the latest preview, else black.
    pub fn image(&self) -> Image {
        let cam = &self.scene.camera;
        if self.passes > 0 {
            let inv = 1.0 / self.passes as f32;
            Image { width: cam.width, height: cam.height, pixels: self.sum.iter().map(|p| *p * inv).collect() }
        } else if let Some(p) = &self.preview {
            p.clone()
        } else {
            Image::new(cam.width, cam.height)
        }
    }

    /// What each pixel's cache lookup did in the latest cached pass, final or
    /// preview (row-major, `width × height`; empty before one and with the cache
    /// off): the viewer's `cache` and `records` layers.
    pub fn lookups(&self) -> &[Lookup] {
        &self.lookups
    }

    /// Whether [`Job::image`] holds an image yet (a final pass or a preview), not black.
    pub fn has_image(&self) -> bool {
        self.passes > 0 || self.preview.is_some()
    }

    /// A copy of the cache's records (empty with the cache off).
    pub fn records(&self) -> Vec<Record> {
        self.cache.as_ref().map(|c| c.records()).unwrap_or_default()
    }

    /// Whether another final pass is due: fewer than `spp`, and the estimate not yet
    /// at the target error where one is set.
    fn more_passes(&self) -> bool {
        let target = self.settings.target_error as f64;
        let reached = target > 0.0 && self.estimate().is_some_and(|e| e.relmse <= target);
        self.passes < self.settings.spp && !reached
    }

    /// The error estimate after the latest even number of final passes (None
    /// before two, or with the estimate off).
    pub fn estimate(&self) -> Option<&Estimate> {
        self.estimator.latest()
    }

    /// The estimate after each final pass of the current image.
    pub fn estimates(&self) -> &[Estimate] {
        self.estimator.history()
    }

    /// Where the latest estimate's error is, per pixel (the window's `estimate`
    /// layer), made with the estimate; None where there is no estimate.
    pub fn estimate_map(&self) -> Option<std::sync::Arc<EstimateMap>> {
        self.estimator.latest_map()
    }

    /// The time to reach the target error (or `target`), from the estimates so far:
    /// [`super::estimate::eta`].
    pub fn eta(&self, target: f64) -> Option<f64> {
        super::estimate::eta(self.estimator.history(), target)
    }

    /// All rays traced so far, the photon pass's included.
    fn all_rays(&self) -> u64 {
        self.rays + self.maps.as_ref().map_or(0, |m| m.stats.rays)
    }

    /// Cache statistics (records per pass, lookups, …).
    pub fn ic_stats(&self) -> Option<IcStats> {
        let cache = self.cache.as_ref()?;
        let per_pass = cache.records_per_pass(FINAL_PASS as usize + 1);
        Some(IcStats {
            records: per_pass.iter().sum(),
            records_loaded: self.loaded,
            records_per_pass: per_pass,
            lookups: cache.stats(),
            seconds_photons: self.seconds[0],
            seconds_prepass: self.seconds[1],
            seconds_final: self.seconds[2],
        })
    }

    /// Statistics in the headless render's format.
    pub fn render_stats(&self) -> RenderStats {
        let cam = &self.scene.camera;
        let photons: Option<PhotonStats> = self.maps.as_ref().map(|m| m.stats.clone());
        RenderStats {
            seconds: self.seconds.iter().sum(),
            rays: self.rays + photons.as_ref().map_or(0, |p| p.rays),
            width: cam.width,
            height: cam.height,
            spp: self.passes,
            integrator: self.settings.integrator.name().to_string(),
            threads: rayon::current_num_threads(),
            seed: self.settings.seed,
            discarded_samples: self.discarded,
            photons,
            gather_rays: self.gather_rays,
            gather_rays_per_gather: self.uses_photons().then(|| self.gather().rays as u32),
            ic: if self.uses_cache() { self.ic_stats() } else { None },
            estimated_relmse: self.estimate().map(|e| e.relmse),
            estimated_noise: self.estimate().map(|e| e.noise),
            estimated_bias2: self.estimate().map(|e| e.bias2),
            target_error: self.settings.target_error,
            estimates: self.estimates().to_vec(),
        }
    }

    /// The per-pixel gather (cache off).
    fn gather(&self) -> FinalGather {
        FinalGather {
            radiance: self.settings.gather_radiance,
            ..FinalGather::with_rays(self.settings.gather_rays as usize, self.settings.guided)
        }
    }

    /// The record gather (cache on): M × N from the samples per record.
    fn record_gather(&self) -> FinalGather {
        FinalGather {
            radiance: self.settings.gather_radiance,
            ..FinalGather::with_rays(self.settings.ic.samples_per_record as usize, self.settings.guided)
        }
    }

    fn reset_image(&mut self) {
        self.estimator.reset();
        self.sum.iter_mut().for_each(|p| *p = Vec3A::ZERO);
        self.passes = 0;
        self.preview = None;
        self.glanced = false;
        self.lookups.clear();
    }

    /// Applies new settings between steps and says what had to be rebuilt.
    pub fn set_settings(&mut self, s: RenderSettings) -> Rebuild {
        let built = self.maps.as_ref().map(|m| Built { irradiance: m.has_irradiance, global: m.has_global });
        // Without distant lights the lights' settings change nothing here.
        let seen = if self.base_lights.is_empty() {
            RenderSettings { lights: self.settings.lights, ..s.clone() }
        } else {
            s.clone()
        };
        let rebuild = invalidation(&self.settings, &seen, built);
        self.settings = s;
        match rebuild {
            Rebuild::Photons => {
                self.maps = None;
                self.cache = None;
            }
            Rebuild::Records => self.cache = None,
            Rebuild::Relight => {
                self.relight_scene();
                // Photons carry the old light; records with Hessian radii have
                // radii that depend on the irradiance: both are made again.
                self.maps = None;
                if self.settings.ic.weighting.hessian_radii() {
                    self.cache = None;
                }
                self.relight_pending = self.cache.as_ref().is_some_and(|c| !c.is_empty());
            }
            Rebuild::Reinterpolate => {
                if let Some(c) = &self.cache {
                    c.set_reach(self.settings.ic.reach());
                }
            }
            Rebuild::Restart => {}
            Rebuild::Nothing => {
                // Only the sample count may have changed: go on, or stop earlier.
                if matches!(self.stage, Stage::Final(_) | Stage::Done) {
                    self.stage = if self.more_passes() { Stage::Final(self.passes) } else { Stage::Done };
                }
                return rebuild;
            }
        }
        self.reset_image();
        if rebuild == Rebuild::Reinterpolate {
            self.reinterpolated_preview();
        } else {
            // The kept samples belong to the records or the settings just replaced.
            self.shading.clear();
        }
        // After the re-interpolated preview: an image on screen needs no first look.
        self.stage = self.first_stage();
        rebuild
    }

    /// Runs one work unit. Returns false when the job is finished (or the step was
    /// cancelled).
    pub fn step(&mut self) -> bool {
        self.cancel.store(false, Ordering::Relaxed);
        let start = Instant::now();
        let stage = self.stage;
        if self.relight_pending && matches!(stage, Stage::Prepass(_) | Stage::Final(_)) {
            if !self.relight_step() {
                return false;
            }
            self.relight_pending = false;
        }
        let ok = match stage {
            Stage::Done => return false,
            Stage::Glance => self.glance_step(),
            Stage::Photons => self.photon_step(),
            Stage::Prepass(level) => self.prepass_step(level),
            Stage::Final(pass) => self.final_step(pass),
        };
        let slot = match stage {
            Stage::Photons => 0,
            Stage::Glance | Stage::Prepass(_) => 1,
            _ => 2,
        };
        self.seconds[slot] += start.elapsed().as_secs_f64();
        if !ok {
            return false;
        }
        if slot == 2 {
            self.record_estimate();
        }
        self.stage = match stage {
            Stage::Glance | Stage::Photons => self.first_stage(),
            Stage::Prepass(l) if (l as usize) + 1 < PREPASS_SPACINGS.len() => Stage::Prepass(l + 1),
            Stage::Prepass(_) => Stage::Final(self.passes),
            Stage::Final(_) if self.more_passes() => Stage::Final(self.passes),
            _ => Stage::Done,
        };
        self.progress.set(self.stage, 0);
        self.stage != Stage::Done
    }
}
