//! Rendering: integrators, the film, and the job that drives them over the image.
//!
//! Owns: the [`Integrator`] trait (one radiance estimate per camera ray), the
//! reference path tracer ([`path`]), the two photon-mapping integrators (a fresh
//! final gather at every sample, [`fresh_gather`]; the irradiance cache's gathers,
//! [`cached_gather`]), the film and image files ([`film`]), [`for_pixels`], the one
//! cancellable pixel loop that [`render`] and the job's passes run on a rayon pool,
//! the progressive job ([`progressive`]) with its progress and invalidation, and
//! the interactive session a window drives ([`session`]).
//! Must not touch: the window.
//!
//! Determinism: every pixel draws from its own RNG stream, keyed by (seed, pixel), so
//! the image is the same for a given seed whatever the number of threads or the
//! order in which tiles run.

pub mod cache_file;
pub mod cached_gather;
pub mod estimate;
pub mod film;
pub mod fresh_gather;
pub mod invalidation;
pub mod path;
pub mod progress;
pub mod progressive;
pub mod session;

pub use cached_gather::IcIntegrator;
pub use film::Image;
pub use fresh_gather::PhotonIntegrator;
pub use path::PathTracer;

/// The ε of the project's error metric, relMSE = mean over pixels and channels of
/// (t − r)² / (r² + ε): it keeps near-black pixels from dominating (`compare`,
/// `bench`, the window's `error` layer and the error estimate all use it).
pub const RELMSE_EPSILON: f64 = 0.01;

use crate::sampling::{Rng, Sobol};
use crate::scene::Scene;
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

pub use crate::sampling::SampleContext;

/// An estimator of the radiance arriving along a camera ray. Called once per sample
/// in the hot loop: implementors are concrete types and [`render`] is generic over
/// them, so the call is static.
pub trait Integrator: Sync {
    fn radiance(&self, scene: &Scene, ray: Ray, ctx: &mut SampleContext) -> Vec3A;
}

/// What one render did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RenderStats {
    pub seconds: f64,
    pub rays: u64,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub integrator: String,
    pub threads: usize,
    pub seed: u64,
    /// Samples whose estimate was NaN or infinite and was discarded (should be 0).
    pub discarded_samples: u64,
    /// The photon pass (photon integrator only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photons: Option<crate::photon::PhotonStats>,
    /// Final-gather rays traced (included in `rays`).
    pub gather_rays: u64,
    /// Rays per final gather (photon integrator only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gather_rays_per_gather: Option<u32>,
    /// The irradiance cache (`--ic on`).
    #[serde(skip_serializing_if = "Option::is_none", flatten)]
    pub ic: Option<progressive::IcStats>,
    /// The error estimate of the image without a reference ([`estimate`]): its
    /// relMSE against the truth, noise + bias² (null before two passes or with
    /// the estimate off).
    pub estimated_relmse: Option<f64>,
    pub estimated_noise: Option<f64>,
    pub estimated_bias2: Option<f64>,
    /// The target error the render stops at (0: none).
    pub target_error: f32,
    /// The estimate after each final pass (its probes, samples and cost beside it).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub estimates: Vec<estimate::Estimate>,
}

/// Image-side settings of a render.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    pub spp: u32,
    pub seed: u64,
    /// Which random stream of the seed (progressive passes use one each).
    pub stream: u64,
    /// This render's first sample in each pixel's [`Sobol`] sequence: its index (a
    /// progressive pass's number; 0 for a render of its own), and whether the
    /// sequence is two, in halves (what the progressive job's error estimate needs).
    pub first: SobolSample,
}

/// Where a pass's camera samples are in each pixel's [`Sobol`] sequence.
#[derive(Clone, Copy, Debug, Default)]
pub struct SobolSample {
    /// The sample's index (a progressive pass's number).
    pub index: u32,
    /// Two interleaved sequences ([`Sobol::halves`]) instead of one.
    pub halves: bool,
}

impl RenderOptions {
    pub fn new(spp: u32, seed: u64) -> Self {
        Self { spp, seed, stream: 0, first: SobolSample::default() }
    }
}

/// Tile edge in pixels.
const TILE: u32 = 16;

/// Worker threads a run may ask for per core. Beyond a few per core threads only
/// add start-up time and contention (`docs/defaults.md#threads`).
pub const THREADS_PER_CORE: usize = 4;

/// Checks a `--threads` value: at least 1, at most [`THREADS_PER_CORE`] per core.
pub fn check_threads(threads: usize) -> Result<(), String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let max = THREADS_PER_CORE * cores;
    match threads {
        0 => Err("must be at least 1".into()),
        t if t > max => {
            Err(format!("{t} is too many: at most {max} ({THREADS_PER_CORE} per core, {cores} cores here)"))
        }
        _ => Ok(()),
    }
}

/// Renders the scene's camera view with `integrator`: `spp` jittered samples per
/// pixel averaged with a box filter (each pixel is the mean radiance over its
/// square). Calls `progress(done_tiles, total_tiles)` as tiles finish. Runs on the
/// current rayon pool.
pub fn render<I: Integrator>(
    scene: &Scene,
    integrator: &I,
    opts: RenderOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> (Image, RenderStats) {
    render_cancellable(scene, integrator, opts, progress, &AtomicBool::new(false)).expect("never cancelled")
}

/// What [`for_pixels`] returns: one value per pixel, in the order given, and the
/// rays the pixels traced.
pub struct PixelRun<T> {
    pub values: Vec<T>,
    pub rays: u64,
    pub gather_rays: u64,
}

/// The one cancellable pixel loop (the final passes and the prepass both run on it):
/// `f(x, y, ctx)` for every pixel of `pixels`, in parallel chunks of `chunk`, each
/// pixel with its own stream `Rng::new(seed, y·width + x, stream)` so a result does
/// not depend on the thread that made it, and, with `sample`, the camera sample's
/// first dimensions from sample `sample` of the pixel's [`Sobol`] sequence (which
/// depends on the seed and pixel alone, so successive passes continue one
/// sequence). `tick(pixels done)` after each chunk.
/// `None` once `cancel` is set (chunks not yet started are skipped).
#[expect(clippy::too_many_arguments, reason = "the loop's inputs: pixels, layout, streams, cancel, progress, body")]
pub fn for_pixels<T: Send>(
    width: u32,
    pixels: &[(u32, u32)],
    chunk: usize,
    seed: u64,
    stream: u64,
    sample: Option<SobolSample>,
    cancel: &AtomicBool,
    tick: &(dyn Fn(usize) + Sync),
    f: impl Fn(u32, u32, &mut SampleContext) -> T + Sync,
) -> Option<PixelRun<T>> {
    let rays = AtomicU64::new(0);
    let gather = AtomicU64::new(0);
    let chunks: Vec<Option<Vec<T>>> = pixels
        .par_chunks(chunk.max(1))
        .map(|px| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let (mut r, mut g) = (0, 0);
            let out = px
                .iter()
                .map(|&(x, y)| {
                    let pixel = y as u64 * width as u64 + x as u64;
                    let sobol = sample.and_then(|s| {
                        if s.halves { Sobol::halves(seed, pixel, s.index) } else { Sobol::new(seed, pixel, s.index) }
                    });
                    let mut ctx = SampleContext::new(Rng::new(seed, pixel, stream)).with_sobol(sobol);
                    let v = f(x, y, &mut ctx);
                    r += ctx.rays;
                    g += ctx.gather_rays;
                    v
                })
                .collect();
            rays.fetch_add(r, Ordering::Relaxed);
            gather.fetch_add(g, Ordering::Relaxed);
            tick(px.len());
            Some(out)
        })
        .collect();
    if cancel.load(Ordering::Relaxed) {
        return None;
    }
    let values = chunks.into_iter().collect::<Option<Vec<_>>>()?.into_iter().flatten().collect();
    Some(PixelRun { values, rays: rays.into_inner(), gather_rays: gather.into_inner() })
}

/// The pixels of a w × h image tile by tile (TILE × TILE, for coherence), the order
/// the passes render them in: chunks of [`TILE_CHUNK`] pixels are a tile where the
/// image is a whole number of tiles wide.
pub fn tile_order(w: u32, h: u32) -> Vec<(u32, u32)> {
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for ty in 0..h.div_ceil(TILE) {
        for tx in 0..w.div_ceil(TILE) {
            let (x0, y0) = (tx * TILE, ty * TILE);
            pixels.extend((y0..(y0 + TILE).min(h)).flat_map(|y| (x0..(x0 + TILE).min(w)).map(move |x| (x, y))));
        }
    }
    pixels
}

/// Pixels per parallel chunk of a pass: one tile.
pub const TILE_CHUNK: usize = (TILE * TILE) as usize;

/// [`render`] that gives up (returns `None`) soon after `cancel` is set: tiles not
/// yet started are skipped.
pub fn render_cancellable<I: Integrator>(
    scene: &Scene,
    integrator: &I,
    opts: RenderOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Option<(Image, RenderStats)> {
    let start = Instant::now();
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let pixels = tile_order(w, h);
    let chunk = TILE_CHUNK;
    let chunks = pixels.len().div_ceil(chunk);
    let done = AtomicUsize::new(0);
    let tick = |_: usize| progress(done.fetch_add(1, Ordering::Relaxed) + 1, chunks);
    let run = for_pixels(w, &pixels, chunk, opts.seed, opts.stream, Some(opts.first), cancel, &tick, |x, y, ctx| {
        let mut sum = Vec3A::ZERO;
        let mut discarded = 0u64;
        for s in 0..opts.spp {
            ctx.start_sample(opts.first.index.saturating_add(s));
            let raster = Vec2::new(x as f32, y as f32) + ctx.sample_2d();
            let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
            let l = integrator.radiance(scene, ray, ctx);
            if l.is_finite() {
                sum += l;
            } else {
                discarded += 1;
            }
        }
        (sum / opts.spp as f32, discarded)
    })?;
    let mut image = Image::new(w, h);
    let mut discarded = 0;
    for (&(x, y), &(p, d)) in pixels.iter().zip(&run.values) {
        image.pixels[(y * w + x) as usize] = p;
        discarded += d;
    }
    let rays = run.rays;
    let stats = RenderStats {
        seconds: start.elapsed().as_secs_f64(),
        rays,
        width: w,
        height: h,
        spp: opts.spp,
        integrator: String::new(),
        threads: rayon::current_num_threads(),
        seed: opts.seed,
        discarded_samples: discarded,
        photons: None,
        gather_rays: run.gather_rays,
        gather_rays_per_gather: None,
        ic: None,
        estimated_relmse: None,
        estimated_noise: None,
        estimated_bias2: None,
        target_error: 0.0,
        estimates: Vec::new(),
    };
    Some((image, stats))
}

/// What a headless render produced.
pub struct Rendered {
    pub image: Image,
    pub stats: RenderStats,
    /// The cache's records (empty with the cache off).
    pub records: Vec<crate::irradiance::Record>,
}

/// Renders `scene` as `settings` say, with the same progressive job the window
/// runs ([`progressive::Job`]), to completion.
///
/// `progress(stage, done, total)` reports the photon pass (`"photons"`, photons
/// emitted), the prepass (`"prepass"`, pixels) and the final passes (`"final"`,
/// pixel samples).
pub fn render_scene(
    scene: std::sync::Arc<Scene>,
    settings: crate::settings::RenderSettings,
    progress: &(dyn Fn(&str, u64, u64) + Sync),
) -> Rendered {
    render_scene_from(scene, settings, Vec::new(), progress)
}

/// [`render_scene`] with the cache starting from `records` (a cache file's,
/// [`cache_file::load`]): the prepass fills only the holes they leave.
pub fn render_scene_from(
    scene: std::sync::Arc<Scene>,
    settings: crate::settings::RenderSettings,
    records: Vec<crate::irradiance::Record>,
    progress: &(dyn Fn(&str, u64, u64) + Sync),
) -> Rendered {
    let mut job = progressive::Job::new(scene, settings);
    if !records.is_empty() {
        job.preload(records);
    }
    job.set_preview(false);
    let p = job.progress();
    reporting(&p, progress, || while job.step() {});
    Rendered { image: job.image(), stats: job.render_stats(), records: job.records() }
}

/// Runs `work` while a second thread reports `p`'s snapshots to `progress` every
/// 50 ms. The reporter stops when `work` ends, by a panic too (which then goes on to
/// the caller), so a failed job ends the command instead of leaving it waiting on
/// its reporter.
fn reporting<T>(p: &progressive::Progress, progress: &(dyn Fn(&str, u64, u64) + Sync), work: impl FnOnce() -> T) -> T {
    /// Sets the flag when dropped: at the end of `work` or while its panic unwinds.
    struct Done<'a>(&'a AtomicBool);
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    let done = AtomicBool::new(false);
    std::thread::scope(|s| {
        s.spawn(|| {
            while !done.load(Ordering::Relaxed) {
                let snap = p.snapshot();
                progress(&snap.stage, snap.done, snap.total);
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
        });
        let _done = Done(&done);
        work()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_job_ends_its_reporter_and_goes_on_to_the_caller() {
        // Before the guard the reporter's loop waited for a flag the panic never
        // set, and the command hung. Run on a thread with a deadline so a
        // regression fails instead of hanging the suite.
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let p = progressive::Progress::default();
            let reports = AtomicUsize::new(0);
            let report = |_: &str, _: u64, _: u64| _ = reports.fetch_add(1, Ordering::Relaxed);
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                reporting(&p, &report, || -> u32 {
                    std::thread::sleep(std::time::Duration::from_millis(120));
                    panic!("a step failed")
                })
            }));
            let ok = reporting(&p, &report, || 7);
            _ = tx.send((r.is_err(), ok, reports.load(Ordering::Relaxed)));
        });
        let (panicked, ok, reports) =
            rx.recv_timeout(std::time::Duration::from_secs(30)).expect("the panicking job's reporter stopped");
        assert!(panicked, "the panic reaches the caller");
        assert_eq!(ok, 7, "a job that ends returns its value");
        assert!(reports >= 1, "the reporter ran while the job did");
    }
}
