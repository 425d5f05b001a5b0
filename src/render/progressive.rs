//! The progressive job: photon pass → coarse-to-fine prepass → accumulating final
//! passes. The window's render thread and the headless
//! `render` run this same code; each [`Job::step`] is one work unit, and parameter
//! changes enter between steps ([`Job::set_settings`]) keeping what they can.
//!
//! Two-pass rendering: the prepass visits the pixels on grids of spacing 16, 8, 4, 2
//! and 1 (each level only the pixels not on a coarser grid), follows the pixel centre's
//! ray to its first diffuse hit and makes a record wherever none is valid. The final
//! passes then mostly interpolate; they still create records where a jittered sample
//! finds none (counted as pass 5). This removes the order dependence of a single pass
//! and gives the preview: after each level a cheap interpolation-only image.

use super::ic::IcIntegrator;
pub use super::invalidation::{Built, Rebuild, invalidation};
pub use super::progress::{Progress, ProgressSnapshot, Stage};
use super::{Image, PathTracer, PhotonIntegrator, RenderOptions, RenderStats, render_cancellable};
use crate::irradiance::{
    Cache, Creator, Discriminator, FINAL_PASS, GatherCreator, HessianWeight, LookupStats, PREPASS_SPACINGS, PixelClamp,
    Record, Site, TabellionLamorlette, Ward, Weighting, cache::CacheBounce,
};
use crate::photon::gather::FinalGather;
use crate::photon::{PhotonMaps, PhotonStats};
use crate::sampling::Rng;
use crate::scene::Scene;
use crate::scene::bsdf::first_diffuse;
use crate::settings::{IntegratorKind, RenderSettings};
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Runs `$body` with `$d` bound to the weighting `$ic` selects, so each strategy's
/// lookup is compiled (and dispatched) statically. `$scene` (an `Arc<Scene>`) feeds
/// the Hessian strategy's leak test.
macro_rules! with_discriminator {
    ($ic:expr, $scene:expr, |$d:ident| $body:expr) => {
        match $ic.weighting {
            Weighting::Tl { k } => {
                let $d = TabellionLamorlette { k };
                $body
            }
            Weighting::Ward { a } => {
                let $d = Ward { a };
                $body
            }
            Weighting::Hessian { k } => {
                let $d = HessianWeight { k, scene: Some($scene.clone()) };
                $body
            }
        }
    };
}

/// Mirror and glass bounces a camera ray follows to its first diffuse hit.
pub const MAX_SPECULAR: u32 = 16;

/// Gather rays per pixel that one round of record refinement may spend (a final
/// pass traces about 3–4 rays per pixel: camera, light sample, MIS ray).
const REFINE_RAYS_PER_PIXEL: u64 = 2;

/// Cache statistics (flattened into the render's `--stats` JSON).
#[derive(Clone, Debug, Default, Serialize)]
pub struct IcStats {
    pub records: usize,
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
    depth: Vec<f32>,
    rays: u64,
    gather_rays: u64,
    discarded: u64,
    seconds: [f64; 3],
    /// Gathers merged into each record so far (record refinement; index = record's).
    gathers: Vec<u32>,
    /// The record the next refinement round starts at (round-robin).
    refine_next: usize,
    progress: Arc<Progress>,
    cancel: Arc<AtomicBool>,
}

impl Job {
    /// A job for `scene` with `settings` (validated by the caller); nothing is computed
    /// until the first [`Job::step`].
    pub fn new(scene: Arc<Scene>, settings: RenderSettings) -> Self {
        let n = (scene.camera.width * scene.camera.height) as usize;
        let mut job = Self {
            scene,
            settings,
            maps: None,
            cache: None,
            stage: Stage::Photons,
            sum: vec![Vec3A::ZERO; n],
            passes: 0,
            preview: None,
            make_previews: true,
            depth: Vec::new(),
            rays: 0,
            gather_rays: 0,
            discarded: 0,
            seconds: [0.0; 3],
            gathers: Vec::new(),
            refine_next: 0,
            progress: Arc::new(Progress::default()),
            cancel: Arc::new(AtomicBool::new(false)),
        };
        job.stage = job.first_stage();
        job
    }

    fn uses_photons(&self) -> bool {
        self.settings.integrator == IntegratorKind::Photon
    }

    fn uses_cache(&self) -> bool {
        self.uses_photons() && self.settings.ic.enabled
    }

    fn first_stage(&self) -> Stage {
        if self.uses_photons() && self.maps.is_none() {
            Stage::Photons
        } else if self.uses_cache() {
            Stage::Prepass(0)
        } else {
            Stage::Final(0)
        }
    }

    /// Whether to render an interpolation-only preview after each prepass level (the
    /// window wants them; a headless render does not).
    pub fn set_preview(&mut self, on: bool) {
        self.make_previews = on;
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

    /// A copy of the cache's records (empty with the cache off).
    pub fn records(&self) -> Vec<Record> {
        self.cache.as_ref().map(|c| c.records()).unwrap_or_default()
    }

    /// Cache statistics (records per pass, lookups, …).
    pub fn ic_stats(&self) -> Option<IcStats> {
        let cache = self.cache.as_ref()?;
        let per_pass = cache.records_per_pass(FINAL_PASS as usize + 1);
        Some(IcStats {
            records: per_pass.iter().sum(),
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
        self.sum.iter_mut().for_each(|p| *p = Vec3A::ZERO);
        self.passes = 0;
        self.preview = None;
    }

    /// Applies new settings between steps and says what had to be rebuilt.
    pub fn set_settings(&mut self, s: RenderSettings) -> Rebuild {
        let built = self.maps.as_ref().map(|m| Built { irradiance: m.has_irradiance, global: m.has_global });
        let rebuild = invalidation(&self.settings, &s, built);
        self.settings = s;
        match rebuild {
            Rebuild::Photons => {
                self.maps = None;
                self.cache = None;
            }
            Rebuild::Records => self.cache = None,
            Rebuild::Reinterpolate => {
                if let Some(c) = &self.cache {
                    c.set_reach(self.settings.ic.reach());
                }
            }
            Rebuild::Restart => {}
            Rebuild::Nothing => {
                // Only the sample count may have changed: go on, or stop earlier.
                if matches!(self.stage, Stage::Final(_) | Stage::Done) {
                    self.stage = if self.passes >= self.settings.spp { Stage::Done } else { Stage::Final(self.passes) };
                }
                return rebuild;
            }
        }
        self.reset_image();
        self.stage = self.first_stage();
        rebuild
    }

    /// Runs one work unit. Returns false when the job is finished (or the step was
    /// cancelled).
    pub fn step(&mut self) -> bool {
        self.cancel.store(false, Ordering::Relaxed);
        let start = Instant::now();
        let stage = self.stage;
        let ok = match stage {
            Stage::Done => return false,
            Stage::Photons => self.photon_step(),
            Stage::Prepass(level) => self.prepass_step(level),
            Stage::Final(pass) => self.final_step(pass),
        };
        let slot = match stage {
            Stage::Photons => 0,
            Stage::Prepass(_) => 1,
            _ => 2,
        };
        self.seconds[slot] += start.elapsed().as_secs_f64();
        if !ok {
            return false;
        }
        self.stage = match stage {
            Stage::Photons => self.first_stage(),
            Stage::Prepass(l) if (l as usize) + 1 < PREPASS_SPACINGS.len() => Stage::Prepass(l + 1),
            Stage::Prepass(_) => Stage::Final(self.passes),
            Stage::Final(_) if self.passes < self.settings.spp => Stage::Final(self.passes),
            _ => Stage::Done,
        };
        self.progress.set(self.stage, 0);
        self.stage != Stage::Done
    }

    fn ensure_depth(&mut self) {
        if !self.depth.is_empty() {
            return;
        }
        let cam = &self.scene.camera;
        let (w, h) = (cam.width, cam.height);
        let scene = &self.scene;
        self.depth = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let raster = Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
                let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
                scene.geometry.intersect(&ray).map_or(f32::INFINITY, |hit| hit.t)
            })
            .collect();
        self.rays += (w * h) as u64;
    }

    fn photon_step(&mut self) -> bool {
        let photons = self.settings.photon_pass();
        let total = photons.photons as u64 + photons.caustic_photons as u64;
        self.progress.set(Stage::Photons, total);
        let p = self.progress.clone();
        let precompute = self.settings.gather_radiance.reads_map();
        let maps = PhotonMaps::build_with(&self.scene, photons, self.settings.seed, precompute, &|d, _| {
            p.set_done(d);
        });
        self.maps = Some(Arc::new(maps));
        self.ensure_depth();
        true
    }

    fn ensure_cache(&mut self) {
        if self.cache.is_none() {
            self.gathers.clear();
            self.refine_next = 0;
            let ic = &self.settings.ic;
            self.cache = Some(Cache::new(self.scene.bounds, ic.reach(), ic.neighbor_clamp));
        }
    }

    fn prepass_step(&mut self, level: u8) -> bool {
        self.ensure_depth();
        self.ensure_cache();
        let ic = self.settings.ic;
        let ok = with_discriminator!(ic, self.scene, |d| self.prepass_level(d, level));
        if ok && self.make_previews && !self.cancel.load(Ordering::Relaxed) {
            self.preview = with_discriminator!(ic, self.scene, |d| self.ic_pass(d, false, 500 + level as u64));
        }
        ok
    }

    /// The record creator; with [`crate::irradiance::IcSettings::bounce`] its gather
    /// paths end on the cache's own records, read with weighting `d`.
    fn creator<D: Discriminator>(&self, d: D) -> GatherCreator<'_, PixelClamp, Option<CacheBounce<'_, D>>> {
        let ic = &self.settings.ic;
        let cache = self.cache.as_ref().expect("the cache exists before records are made");
        let maps = self.maps.as_deref().expect("photon maps are built before the prepass");
        let bounce = ic.bounce && maps.caustics_mapped(&self.scene);
        GatherCreator {
            maps,
            gather: self.record_gather(),
            radius: ic.radius,
            gradients: ic.gradients,
            clamp: PixelClamp { min_px: ic.min_px, max_px: ic.max_px },
            hessian: ic.weighting.hessian_radii(),
            bounce: bounce.then(|| cache.as_bounce(d)),
        }
    }

    fn integrator<'a, D: Discriminator>(
        &'a self,
        creator: &'a GatherCreator<'a, PixelClamp, Option<CacheBounce<'a, D>>>,
        d: D,
        create: bool,
        pass: u8,
    ) -> IcIntegrator<'a, D, GatherCreator<'a, PixelClamp, Option<CacheBounce<'a, D>>>> {
        IcIntegrator {
            maps: self.maps.as_deref().expect("photon maps are built before the cache is used"),
            cache: self.cache.as_ref().expect("the cache exists before it is used"),
            creator,
            weighting: d,
            direct_samples: self.settings.direct_samples,
            max_specular: MAX_SPECULAR,
            create,
            pass,
        }
    }

    /// One prepass level: every pixel centre on this level's grid (and not on a coarser
    /// one) gets a record at its first diffuse hit unless one is already valid there.
    fn prepass_level<D: Discriminator>(&mut self, d: D, level: u8) -> bool {
        let cam = &self.scene.camera;
        let (w, h) = (cam.width, cam.height);
        let s = PREPASS_SPACINGS[level as usize];
        let coarser = if level > 0 { Some(PREPASS_SPACINGS[level as usize - 1]) } else { None };
        let pixels: Vec<(u32, u32)> = (0..h)
            .step_by(s as usize)
            .flat_map(|y| (0..w).step_by(s as usize).map(move |x| (x, y)))
            .filter(|&(x, y)| coarser.is_none_or(|c| x % c != 0 || y % c != 0))
            .collect();
        self.progress.set(Stage::Prepass(level), pixels.len() as u64);
        let creator = self.creator(d.clone());
        let integrator = self.integrator(&creator, d, true, level);
        let scene = &*self.scene;
        let progress = &*self.progress;
        let tick = |n: usize| progress.add(n as u64);
        let run = super::for_pixels(
            w,
            &pixels,
            64,
            self.settings.seed,
            100 + level as u64,
            &self.cancel,
            &tick,
            |x, y, ctx| {
                let ray =
                    Ray::new(cam.eye, cam.direction(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)), 0.0, f32::INFINITY);
                if let (Some(dh), _) = first_diffuse(scene, ray, integrator.max_specular, ctx) {
                    integrator.irradiance(scene, &dh, ctx);
                }
            },
        );
        let Some(run) = run else { return false };
        self.rays += run.rays;
        self.gather_rays += run.gather_rays;
        true
    }

    /// One sample per pixel with the cached integrator (`create`: make missing records).
    fn ic_pass<D: Discriminator>(&mut self, d: D, create: bool, stream: u64) -> Option<Image> {
        let cam = &self.scene.camera;
        let total = (cam.width * cam.height) as u64;
        let tiles = total.div_ceil(256).max(1);
        let pass = if create { FINAL_PASS } else { 0 };
        let creator = self.creator(d.clone());
        let integrator = self.integrator(&creator, d, create, pass);
        let progress = &*self.progress;
        let opts = RenderOptions { spp: 1, seed: self.settings.seed, stream };
        let out = render_cancellable(&self.scene, &integrator, opts, &|_, _| progress.add(total / tiles), &self.cancel);
        let (image, stats) = out?;
        self.rays += stats.rays;
        self.gather_rays += stats.gather_rays;
        self.discarded += stats.discarded_samples;
        Some(image)
    }

    /// One round of record refinement (see [`crate::irradiance::IcSettings::refine`]):
    /// a fresh gather at the next records in turn, each averaged in as
    /// E ← (c·E + E′)/(c + 1) with c the gathers already merged into it (gradients
    /// alike). A round spends about as many gather rays as the pass has camera-path
    /// rays ([`REFINE_RAYS_PER_PIXEL`] per pixel), so refinement at most about
    /// doubles a pass. Radii stay: they set where a record is used, and changing them
    /// under a running image would move seams. False when cancelled (nothing is
    /// merged then).
    fn refine_records<D: Discriminator>(&mut self, d: D, pass: u32) -> bool {
        let cache = self.cache.as_ref().expect("the cache exists in a final pass");
        let records = cache.records();
        if records.is_empty() {
            return true;
        }
        self.gathers.resize(records.len(), 1);
        let cam = &self.scene.camera;
        let spr = self.settings.ic.samples_per_record.max(1) as u64;
        let budget = (REFINE_RAYS_PER_PIXEL * (cam.width * cam.height) as u64).div_ceil(spr) as usize;
        let ids: Vec<usize> =
            (0..budget.clamp(1, records.len())).map(|j| (self.refine_next + j) % records.len()).collect();
        let creator = self.creator(d);
        let scene = &*self.scene;
        let seed = self.settings.seed;
        let cancel = &*self.cancel;
        let gathers = &self.gathers;
        let out: Vec<Option<(crate::irradiance::cache::RecordValues, u64)>> = ids
            .par_iter()
            .map(|&i| {
                if cancel.load(Ordering::Relaxed) {
                    return None;
                }
                let r = &records[i];
                let mut rng = Rng::new(seed, i as u64, 1_000_000 + pass as u64);
                let p_err = r.p.abs() * 1e-5;
                let site = Site { x: r.p, p_err, n: r.n, pixel_size: r.pixel_size, pass: r.pass };
                let (new, rays) = creator.create(scene, site, &mut rng);
                let c = gathers[i] as f32;
                let mix = |old: Vec3A, new: Vec3A| (old * c + new) / (c + 1.0);
                let grad = |old: [Vec3A; 3], new: [Vec3A; 3]| std::array::from_fn(|k| mix(old[k], new[k]));
                Some(((i, mix(r.e, new.e), grad(r.grad_r, new.grad_r), grad(r.grad_t, new.grad_t)), rays))
            })
            .collect();
        if cancel.load(Ordering::Relaxed) || out.iter().any(Option::is_none) {
            return false;
        }
        let (updates, rays): (Vec<_>, Vec<u64>) = out.into_iter().flatten().unzip();
        let rays: u64 = rays.iter().sum();
        self.rays += rays;
        self.gather_rays += rays;
        cache.update_values(&updates);
        for &i in &ids {
            self.gathers[i] += 1;
        }
        self.refine_next = (self.refine_next + ids.len()) % records.len();
        true
    }

    fn final_step(&mut self, pass: u32) -> bool {
        let cam = &self.scene.camera;
        self.progress.set(Stage::Final(pass), (cam.width * cam.height) as u64);
        let stream = 1000 + pass as u64;
        let image = if self.uses_cache() {
            self.ensure_cache();
            let ic = self.settings.ic;
            let image = with_discriminator!(ic, self.scene, |d| self.ic_pass(d, true, stream));
            let refine = image.is_some() && ic.refine && pass >= crate::irradiance::REFINE_FROM;
            if refine && !with_discriminator!(ic, self.scene, |d| self.refine_records(d, pass)) {
                return false;
            }
            image
        } else {
            let total = (cam.width * cam.height) as u64;
            let tiles = total.div_ceil(256).max(1);
            let progress = &*self.progress;
            let opts = RenderOptions { spp: 1, seed: self.settings.seed, stream };
            let tick = |_: usize, _: usize| progress.add(total / tiles);
            let out = if self.uses_photons() {
                let integrator = PhotonIntegrator {
                    maps: self.maps.as_deref().expect("photon maps are built before the final passes"),
                    gather: self.gather(),
                    direct_samples: self.settings.direct_samples,
                    max_specular: MAX_SPECULAR,
                };
                render_cancellable(&self.scene, &integrator, opts, &tick, &self.cancel)
            } else {
                let pt = PathTracer { max_depth: self.settings.max_depth, ..PathTracer::default() };
                render_cancellable(&self.scene, &pt, opts, &tick, &self.cancel)
            };
            out.map(|(image, stats)| {
                self.rays += stats.rays;
                self.gather_rays += stats.gather_rays;
                self.discarded += stats.discarded_samples;
                image
            })
        };
        let Some(image) = image else { return false };
        for (s, p) in self.sum.iter_mut().zip(&image.pixels) {
            *s += *p;
        }
        self.passes += 1;
        true
    }
}
