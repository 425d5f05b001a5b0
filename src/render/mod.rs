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
pub mod path;
pub mod photon;

pub use film::Image;
pub use path::PathTracer;
pub use photon::PhotonIntegrator;

use crate::sampling::Rng;
use crate::scene::Scene;
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

/// Per-sample state handed to an integrator: its random stream and the rays it traced.
pub struct SampleContext {
    pub rng: Rng,
    /// All rays traced for this sample.
    pub rays: u64,
    /// Of those, final-gather rays.
    pub gather_rays: u64,
}

impl SampleContext {
    pub fn new(rng: Rng) -> Self {
        Self { rng, rays: 0, gather_rays: 0 }
    }
}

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
}

/// Image-side settings of a render.
#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    pub spp: u32,
    pub seed: u64,
}

/// Tile edge in pixels.
const TILE: u32 = 16;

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
            let (x0, y0) = (tx * TILE, ty * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            let mut tile_rays = 0;
            let mut tile_discarded = 0;
            let mut tile_gather = 0;
            for y in y0..y1 {
                for x in x0..x1 {
                    let pixel = (y as u64) * (w as u64) + x as u64;
                    let mut ctx = SampleContext::new(Rng::new(opts.seed, pixel, 0));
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
    scene.geometry.add_rays(rays);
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
    };
    (image, stats)
}

/// Direct irradiance at a point from the area lights, by light sampling:
/// E(x) ≈ (1/N) Σ Le cos θ_s cos θ_l / (‖y − x‖² p_A(y)), with shadow rays.
/// `n` is the unit normal on the side that receives light; `p_err` the point's
/// error bound (zero for a point not on a surface).
pub fn direct_irradiance(scene: &Scene, p: Vec3A, p_err: Vec3A, n: Vec3A, samples: u32, rng: &mut Rng) -> Vec3A {
    let mut e = Vec3A::ZERO;
    for _ in 0..samples {
        let ls = scene.lights.sample(&scene.geometry, &scene.materials, rng.uniform(), rng.uniform2());
        let to = ls.p - p;
        let d2 = to.length_squared();
        let wi = to / d2.sqrt();
        let (cos_s, cos_l) = (n.dot(wi), -ls.n.dot(wi));
        if cos_s <= 0.0 || cos_l <= 0.0 || !(d2 > 0.0) {
            continue;
        }
        if scene.geometry.segment_occluded(p, p_err, n, ls.p, ls.p_err, ls.n) {
            continue;
        }
        e += ls.le * (cos_s * cos_l / (d2 * ls.pdf_area));
    }
    e / samples.max(1) as f32
}

/// Renders `scene` as its settings say (integrator, spp, seed), dispatching to the
/// concrete integrator once per render.
///
/// `progress(stage, done, total)` reports the photon pass (`"photons"`, photons
/// emitted) and the image (`"render"`, tiles).
pub fn render_scene(scene: &Scene, progress: &(dyn Fn(&str, u64, u64) + Sync)) -> (Image, RenderStats) {
    let s = &scene.settings;
    let opts = RenderOptions { spp: s.spp, seed: s.seed };
    let tiles = |d: usize, t: usize| progress("render", d as u64, t as u64);
    let (image, mut stats) = match s.integrator {
        crate::scene::IntegratorKind::Path => {
            let pt = PathTracer { max_depth: s.max_depth, ..PathTracer::default() };
            render(scene, &pt, opts, &tiles)
        }
        crate::scene::IntegratorKind::Photon => {
            let maps = crate::photon::PhotonMaps::build(scene, s.photons, s.seed, &|d, t| progress("photons", d, t));
            let integrator = PhotonIntegrator {
                maps: &maps,
                gather: crate::photon::gather::FinalGather::with_rays(s.gather_rays as usize, s.guided),
                direct_samples: s.direct_samples,
                max_specular: 16,
            };
            let (image, mut stats) = render(scene, &integrator, opts, &tiles);
            stats.seconds += maps.stats.seconds;
            stats.rays += maps.stats.rays;
            stats.gather_rays_per_gather = Some(integrator.gather.rays as u32);
            stats.photons = Some(maps.stats.clone());
            (image, stats)
        }
    };
    stats.integrator = s.integrator.name().to_string();
    (image, stats)
}
