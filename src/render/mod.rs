//! Rendering: integrators, the film, and the job that drives them over the image.
//!
//! Owns: the [`Integrator`] trait (one radiance estimate per camera ray), the
//! reference path tracer ([`path`]), the film and image files ([`film`]), and
//! [`render`], which splits the image into tiles and renders them on a rayon pool.
//! Must not touch: the window; scene loading.
//!
//! Determinism: every pixel draws from its own RNG stream, keyed by (seed, pixel), so
//! the image is the same for a given seed whatever the number of threads or the
//! order in which tiles run.

pub mod film;
pub mod ic;
pub mod path;
pub mod photon;
pub mod progressive;

pub use film::Image;
pub use ic::IcIntegrator;
pub use path::PathTracer;
pub use photon::PhotonIntegrator;

use crate::sampling::Rng;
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
}

/// Image-side settings of a render.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    pub spp: u32,
    pub seed: u64,
    /// Which random stream of the seed (progressive passes use one each).
    pub stream: u64,
}

impl RenderOptions {
    pub fn new(spp: u32, seed: u64) -> Self {
        Self { spp, seed, stream: 0 }
    }
}

/// Tile edge in pixels.
const TILE: u32 = 16;

/// Worker threads a run may ask for per core. Beyond a few per core threads only
/// add start-up time and contention (a pool of 10 000 took 42 s to start).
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
    let tiles: Vec<(u32, u32)> =
        (0..h.div_ceil(TILE)).flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx, ty))).collect();
    let done = AtomicUsize::new(0);
    let rays = AtomicU64::new(0);
    let discarded = AtomicU64::new(0);
    let gather = AtomicU64::new(0);
    let results: Vec<(u32, u32, Vec<Vec3A>)> = tiles
        .par_iter()
        .map(|&(tx, ty)| {
            if cancel.load(Ordering::Relaxed) {
                return (tx, ty, Vec::new());
            }
            let (x0, y0) = (tx * TILE, ty * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            let mut tile_rays = 0;
            let mut tile_discarded = 0;
            let mut tile_gather = 0;
            for y in y0..y1 {
                for x in x0..x1 {
                    let pixel = (y as u64) * (w as u64) + x as u64;
                    let mut ctx = SampleContext::new(Rng::new(opts.seed, pixel, opts.stream));
                    let mut sum = Vec3A::ZERO;
                    for _ in 0..opts.spp {
                        let raster = Vec2::new(x as f32, y as f32) + ctx.rng.uniform2();
                        let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
                        let l = integrator.radiance(scene, ray, &mut ctx);
                        if l.is_finite() {
                            sum += l;
                        } else {
                            tile_discarded += 1;
                        }
                    }
                    tile_rays += ctx.rays;
                    tile_gather += ctx.gather_rays;
                    out.push(sum / opts.spp as f32);
                }
            }
            rays.fetch_add(tile_rays, Ordering::Relaxed);
            discarded.fetch_add(tile_discarded, Ordering::Relaxed);
            gather.fetch_add(tile_gather, Ordering::Relaxed);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, tiles.len());
            (tx, ty, out)
        })
        .collect();
    if cancel.load(Ordering::Relaxed) {
        return None;
    }
    let mut image = Image::new(w, h);
    for (tx, ty, px) in results {
        let (x0, y0) = (tx * TILE, ty * TILE);
        let tw = (x0 + TILE).min(w) - x0;
        for (i, p) in px.into_iter().enumerate() {
            let (x, y) = (x0 + i as u32 % tw, y0 + i as u32 / tw);
            image.pixels[(y * w + x) as usize] = p;
        }
    }
    let rays = rays.into_inner();
    let stats = RenderStats {
        seconds: start.elapsed().as_secs_f64(),
        rays,
        width: w,
        height: h,
        spp: opts.spp,
        integrator: String::new(),
        threads: rayon::current_num_threads(),
        seed: opts.seed,
        discarded_samples: discarded.into_inner(),
        photons: None,
        gather_rays: gather.into_inner(),
        gather_rays_per_gather: None,
        ic: None,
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

/// Renders `scene` as its settings say, with the same progressive job the window
/// runs ([`progressive::Job`]), to completion.
///
/// `progress(stage, done, total)` reports the photon pass (`"photons"`, photons
/// emitted), the prepass (`"prepass"`, pixels) and the final passes (`"final"`,
/// pixel samples).
pub fn render_scene(scene: std::sync::Arc<Scene>, progress: &(dyn Fn(&str, u64, u64) + Sync)) -> Rendered {
    let settings = scene.settings.clone();
    let mut job = progressive::Job::new(scene, settings);
    job.set_preview(false);
    let p = job.progress();
    let done = AtomicBool::new(false);
    let done_ref = &done;
    std::thread::scope(|s| {
        s.spawn(move || {
            while !done_ref.load(Ordering::Relaxed) {
                let snap = p.snapshot();
                progress(&snap.stage, snap.done, snap.total);
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
        });
        while job.step() {}
        done.store(true, Ordering::Relaxed);
    });
    Rendered { image: job.image(), stats: job.render_stats(), records: job.records() }
}
