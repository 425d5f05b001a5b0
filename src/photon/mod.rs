//! Photon maps (Jensen 2001): the photon pass, the global and caustic maps, their
//! radiance estimates, and irradiance precomputed at photons (Christensen 1999).
//!
//! Owns: photon emission and tracing (this file), the maps with their k-nearest
//! search and density estimates ([`map`]), the pass's parameters ([`params`]). Must not touch: cameras, films, the irradiance
//! cache. The final gather that reads these maps lives in [`gather`].
//!
//! Photon pass. An emitter triangle k is chosen with probability P_k (by power), a
//! point on it uniformly, a direction cosine-distributed about its front normal; the
//! photon then carries Φ = π A_k Ke_k / (P_k N), so the N emitted photons sum in
//! expectation to the emitters' power. At every diffuse hit the photon is stored in
//! the global map and continues with probability q = mean albedo (Russian roulette),
//! its power scaled by albedo/q; mirrors reflect, glass reflects or refracts by
//! Fresnel. A separate caustic pass stores only photons whose path is L S⁺ D, at
//! their first diffuse hit.

pub mod gather;
mod map;
mod params;

pub use map::{IrradianceMap, Photon, PhotonMap, Precomputed};
pub use params::{
    MAX_PHOTONS, PROGRESSIVE_CAP, PROGRESSIVE_FROM, PhotonSettings, SCENE_RADIUS_PX, progressive_generation,
    scene_photons,
};

use crate::sampling::{Rng, cosine_hemisphere, to_world};
use crate::scene::Scene;
use crate::scene::bsdf::{facing_normals, scatter_specular};
use glam::Vec3A;
use obvhs::ray::Ray;
use rayon::prelude::*;
use serde::Serialize;
use std::f32::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
#[derive(Clone, Debug, Default, Serialize)]
pub struct PhotonStats {
    /// The progressive map generation these maps are (0: the first maps).
    pub generation: u32,
    pub emitted_global: u64,
    pub emitted_caustic: u64,
    pub stored_global: usize,
    pub stored_caustic: usize,
    pub precomputed: usize,
    /// Sum of the emitted photons' powers (global pass), RGB.
    pub emitted_power: [f64; 3],
    pub rays: u64,
    pub seconds: f64,
    /// Of `seconds`, the precomputation of irradiance (0 when it was not needed).
    pub seconds_irradiance: f64,
}

/// The photon maps of a scene.
pub struct PhotonMaps {
    pub global: PhotonMap,
    /// Whether `irradiance` was built (see [`PhotonMaps::build_with`]).
    pub has_irradiance: bool,
    /// Whether the global pass ran (`settings.photons` > 0).
    pub has_global: bool,
    pub caustic: PhotonMap,
    pub irradiance: IrradianceMap,
    pub settings: PhotonSettings,
    /// Largest density-estimation radius: a tenth of the scene's bounding radius.
    pub max_radius: f32,
    pub stats: PhotonStats,
}

#[derive(Clone, Copy, PartialEq)]
enum Pass {
    Global,
    Caustic,
}

/// Traces one photon path, appending the photons it stores to `out`.
fn trace_photon(
    scene: &Scene,
    pass: Pass,
    power: Vec3A,
    ray: Ray,
    rng: &mut Rng,
    max_depth: u32,
    out: &mut Vec<Photon>,
) -> u64 {
    let mut ray = ray;
    let mut power = power;
    let mut rays = 0;
    let mut specular_chain = true; // L S* so far (the emitter counts as the start)
    let mut bounced = false;
    for _ in 0..max_depth {
        rays += 1;
        let Some(hit) = scene.geometry.intersect(&ray) else { break };
        let d = ray.direction;
        let mat = scene.material(&hit);
        // Photons carry flux, not radiance: the 1/η² of a refraction is not applied.
        if let Some((wo, _)) = scatter_specular(mat.bsdf, &hit, d, rng) {
            ray = hit.spawn(wo);
        } else {
            let (n_g, n_s) = facing_normals(&hit, d);
            let photon = Photon { p: hit.p, wi: -d, power, n: n_g };
            match pass {
                Pass::Global => out.push(photon),
                Pass::Caustic => {
                    if specular_chain && bounced {
                        out.push(photon);
                    }
                    break;
                }
            }
            let albedo = mat.albedo(hit.uv);
            let q = (albedo.x + albedo.y + albedo.z) / 3.0;
            if !(rng.uniform() < q) {
                break;
            }
            power *= albedo / q;
            specular_chain = false;
            let wi = to_world(cosine_hemisphere(rng.uniform2()), n_s);
            if wi.dot(n_g) <= 0.0 {
                break;
            }
            ray = hit.spawn(wi);
        }
        if pass == Pass::Caustic && !specular_chain {
            break;
        }
        bounced = true;
    }
    rays
}

/// Emits `n` photon paths in parallel (deterministic: photon i always draws from
/// stream (seed, i)), returning the stored photons, the emitted power and the rays.
fn photon_pass(
    scene: &Scene,
    pass: Pass,
    n: u32,
    seed: u64,
    max_depth: u32,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> (Vec<Photon>, Vec3A, u64) {
    const CHUNK: u32 = 4096;
    let chunks = n.div_ceil(CHUNK);
    let done = AtomicU64::new(0);
    let stream = match pass {
        Pass::Global => 1,
        Pass::Caustic => 2,
    };
    let results: Vec<(Vec<Photon>, Vec3A, u64)> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            let mut emitted = Vec3A::ZERO;
            let mut rays = 0;
            let lo = c * CHUNK;
            let hi = (lo + CHUNK).min(n);
            for i in lo..hi {
                let mut rng = Rng::new(seed, i as u64, stream);
                let u0 = rng.uniform();
                let (a, b) = (rng.uniform2(), rng.uniform2());
                let u = [u0, a.x, a.y, b.x, b.y];
                let (o, dir, power) = scene.lights.emit(&scene.geometry, &scene.materials, u, n);
                emitted += power;
                let ray = Ray::new(o, dir, 0.0, f32::INFINITY);
                rays += trace_photon(scene, pass, power, ray, &mut rng, max_depth, &mut out);
            }
            progress(done.fetch_add((hi - lo) as u64, Ordering::Relaxed) + (hi - lo) as u64, n as u64);
            (out, emitted, rays)
        })
        .collect();
    let mut photons = Vec::new();
    let mut emitted = Vec3A::ZERO;
    let mut rays = 0;
    for (p, e, r) in results {
        photons.extend(p);
        emitted += e;
        rays += r;
    }
    (photons, emitted, rays)
}

impl PhotonMaps {
    /// Runs both photon passes and builds the maps, with the precomputed irradiance.
    /// `progress(done, total)` counts emitted photons over both passes.
    pub fn build(scene: &Scene, settings: PhotonSettings, seed: u64, progress: &(dyn Fn(u64, u64) + Sync)) -> Self {
        Self::build_with(scene, settings, seed, true, progress)
    }

    /// As [`PhotonMaps::build`]; the irradiance is precomputed only when `precompute`
    /// is set (a gather that never reads the map's radiance, only its photons'
    /// directions for guiding, does not need it).
    pub fn build_with(
        scene: &Scene,
        settings: PhotonSettings,
        seed: u64,
        precompute: bool,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Self {
        let start = Instant::now();
        // Caustic paths (L S⁺ D) need a mirror or glass: without one the caustic pass
        // would trace its photons to their first diffuse hit and store none.
        let mut settings = settings;
        if !scene.has_specular() {
            settings.caustic_photons = 0;
        }
        let total = settings.photons as u64 + settings.caustic_photons as u64;
        // The two passes and their trees run side by side on the pool (each tree's
        // build is one thread's work); the progress counts both. Each pass's count
        // and the sum last shown are kept under one lock, and the sum is reported
        // only when it grows, so the bar never steps back when the two passes (or
        // one pass's chunks, out of order) report at once.
        let counts = std::sync::Mutex::new(([0u64; 2], 0u64));
        let pass = |p: Pass, n: u32, slot: usize| {
            let (photons, emitted, rays) = photon_pass(scene, p, n, seed, settings.max_depth, &|d, _| {
                let mut guard = counts.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                let (done, shown) = &mut *guard;
                done[slot] = done[slot].max(d);
                let sum = done[0] + done[1];
                if sum > *shown {
                    *shown = sum;
                    progress(sum, total);
                }
            });
            (PhotonMap::new(photons), emitted, rays)
        };
        let ((global, emitted, rays_g), (caustic, _, rays_c)) = rayon::join(
            || pass(Pass::Global, settings.photons, 0),
            || pass(Pass::Caustic, settings.caustic_photons, 1),
        );
        let max_radius = 0.1 * scene.radius();
        let t_irr = Instant::now();
        let irradiance = if precompute {
            IrradianceMap::new(&global, settings.precompute_every as usize, settings.k_nearest as usize, max_radius)
        } else {
            IrradianceMap { points: Vec::new(), tree: None }
        };
        let seconds_irradiance = t_irr.elapsed().as_secs_f64();
        let stats = PhotonStats {
            generation: 0,
            emitted_global: settings.photons as u64,
            emitted_caustic: settings.caustic_photons as u64,
            stored_global: global.len(),
            stored_caustic: caustic.len(),
            precomputed: irradiance.len(),
            emitted_power: [emitted.x as f64, emitted.y as f64, emitted.z as f64],
            rays: rays_g + rays_c,
            seconds: start.elapsed().as_secs_f64(),
            seconds_irradiance,
        };
        Self {
            global,
            has_irradiance: precompute,
            has_global: settings.photons > 0,
            caustic,
            irradiance,
            settings,
            max_radius,
            stats,
        }
    }

    /// Outgoing radiance of a Lambertian surface of albedo ρ from the global map, via
    /// the precomputed irradiance: L = ρ/π · E at the nearest precomputed point on
    /// the same surface, if nothing stands between them.
    ///
    /// The visibility test keeps the lookup on this side of thin geometry: a wall
    /// thinner than the distance to the nearest point (a closed room with no photons
    /// of its own, beside a lit one) would otherwise hand over the other side's light.
    /// Both ends are lifted off their surfaces by 1 % of their distance, so the
    /// segment does not graze the surface it runs along. Costs one occlusion ray.
    #[inline]
    pub fn global_radiance(&self, scene: &Scene, x: Vec3A, p_err: Vec3A, n: Vec3A, albedo: Vec3A) -> Vec3A {
        let Some(&Precomputed { p: q, n: qn, e, .. }) = self.irradiance.nearest(x, n, self.max_radius) else {
            return Vec3A::ZERO;
        };
        let lift = 0.01 * (q - x).length();
        let (a, b) = (x + n * lift, q + qn * lift);
        if scene.geometry.segment_occluded(a, p_err, n, b, p_err, qn) {
            return Vec3A::ZERO;
        }
        albedo * (1.0 / PI) * e
    }

    /// Whether the caustic map holds the scene's caustics: it has photons, or the
    /// scene has no mirror or glass to make any. A path may end at a diffuse point
    /// on known indirect irradiance only when this holds (the caustic there, light
    /// through specular surfaces straight to it, comes from the map).
    pub fn caustics_mapped(&self, scene: &Scene) -> bool {
        !self.caustic.is_empty() || !scene.has_specular()
    }

    /// Caustic radiance at a Lambertian surface: L = ρ/π · E_caustic(x), with a k
    /// nearest estimate over the caustic map.
    #[inline]
    pub fn caustic_radiance(&self, x: Vec3A, n: Vec3A, albedo: Vec3A) -> Vec3A {
        if self.caustic.is_empty() {
            return Vec3A::ZERO;
        }
        albedo * (1.0 / PI) * self.caustic.irradiance(x, n, self.settings.k_nearest as usize, self.max_radius)
    }
}

#[cfg(test)]
mod tests {
    use super::map::{TREE_ROTATION, on_surface};
    use super::*;

    #[test]
    fn the_tree_frame_is_the_stated_rotation() {
        let a = Vec3A::new(1.0, 2.0, 3.0).normalize();
        let (c, s) = (1.0f32.cos(), 1.0f32.sin());
        let r = glam::Mat3A::from_cols_array(&TREE_ROTATION);
        for e in [Vec3A::X, Vec3A::Y, Vec3A::Z] {
            // Rodrigues: R v = v cos θ + (a × v) sin θ + a (a·v)(1 − cos θ).
            let want = e * c + a.cross(e) * s + a * a.dot(e) * (1.0 - c);
            assert!((r * e - want).length() < 1e-6, "{e}");
        }
        assert!((r.determinant() - 1.0).abs() < 1e-6);
    }

    /// Photons on two axis-aligned walls meeting at a corner (every photon of a wall
    /// shares one coordinate exactly, the case the tree frame is for): the k nearest
    /// within the radius are those a scan of every photon finds.
    #[test]
    fn nearest_photons_on_axis_aligned_walls_match_a_scan() {
        let mut rng = Rng::from_seed(11);
        let photon = |p: Vec3A, n: Vec3A| Photon { p, wi: n, power: Vec3A::ONE, n };
        let mut photons = Vec::new();
        for _ in 0..5000 {
            let (u, v) = (rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0);
            photons.push(photon(Vec3A::new(u, -1.0, v), Vec3A::Y));
            photons.push(photon(Vec3A::new(-1.0, u, v), Vec3A::X));
        }
        let map = PhotonMap::new(photons.clone());
        for _ in 0..200 {
            let (u, v) = (rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0);
            let (x, n) = if rng.uniform() < 0.5 {
                (Vec3A::new(u, -1.0, v), Vec3A::Y)
            } else {
                (Vec3A::new(-1.0, u, v), Vec3A::X)
            };
            let (k, max_r) = (16, 0.3);
            let (found, r2) = map.nearest(x, n, k, max_r);
            let mut d2: Vec<f32> = photons.iter().map(|p| (p.p - x).length_squared()).collect();
            d2.sort_by(f32::total_cmp);
            let want_r2 = if d2[k - 1] <= max_r * max_r { d2[k - 1] } else { max_r * max_r };
            // The k-th distance agrees to rounding (the tree measures in its frame).
            assert!((r2 - want_r2).abs() <= 1e-5 * want_r2.max(1e-3), "{r2} vs {want_r2}");
            let want = photons
                .iter()
                .filter(|p| (p.p - x).length_squared() <= want_r2 * (1.0 - 1e-5) && on_surface(x, n, p.p, p.n))
                .count();
            assert!(found.len() >= want && found.len() <= want + 1, "{} vs {want}", found.len());
        }
    }

    /// The schedule: new maps before passes 8, 16, 32, …; photons double up to the
    /// cap while k grows by 2^{1/3}, so k / N (∝ the estimate's r², its bias) falls
    /// by 2^{-2/3} per generation; past the cap k falls by 2^{-1/3}.
    #[test]
    fn progressive_maps_shrink_the_estimate_radius() {
        let due: Vec<(u32, u32)> = (0..300).filter_map(|p| progressive_generation(p).map(|g| (p, g))).collect();
        assert_eq!(due, vec![(8, 1), (16, 2), (32, 3), (64, 4), (128, 5), (256, 6)]);
        let base = PhotonSettings::default();
        let r2 = |g: u32| {
            let s = base.generation(g);
            s.k_nearest as f64 / s.photons as f64
        };
        assert_eq!(base.generation(0), base);
        for g in 1..=4 {
            let s = base.generation(g);
            assert_eq!(s.photons, base.photons << g);
            assert!((r2(g) / r2(g - 1) - 0.63).abs() < 0.02, "generation {g}: {}", r2(g) / r2(g - 1));
        }
        assert_eq!(base.generation(6).photons, 16 * base.photons, "capped");
        assert!(r2(6) < r2(5) && r2(5) < r2(4));
        assert!(base.generation(40).k_nearest >= 16 && base.generation(40).photons <= MAX_PHOTONS);
    }

    fn photon(p: Vec3A, n: Vec3A) -> Photon {
        Photon { p, wi: n, power: Vec3A::ONE, n }
    }

    #[test]
    fn a_density_estimate_ignores_photons_off_its_surface() {
        // A floor y = 0 with photons on a 1 cm grid, and a step 3 cm high over x > 0
        // with photons of the same normal. A lookup on the floor 1 cm from the step
        // finds the step's photons among its 64 nearest (the nearest are 3.6 cm
        // away, the disc reaches about 5 cm): the flattened disc must leave them
        // out, or the step's light would count as the floor's.
        let mut photons = Vec::new();
        for i in -30..30 {
            for j in -30..30 {
                let (x, z) = (i as f32 * 0.01, j as f32 * 0.01);
                let y = if x > 0.0 { 0.03 } else { 0.0 };
                photons.push(photon(Vec3A::new(x, y, z), Vec3A::Y));
            }
        }
        let map = PhotonMap::new(photons);
        let x = Vec3A::new(-0.01, 0.0, 0.0);
        let (found, r2) = map.nearest(x, Vec3A::Y, 64, 1.0);
        assert!(r2.sqrt() > 0.04, "the disc reaches the step's photons: r = {}", r2.sqrt());
        assert!(found.len() > 32 && found.len() < 64, "{} of 64 used", found.len());
        assert!(found.iter().all(|p| p.p.y == 0.0), "a photon of the step was used on the floor");
        // A query on the step itself uses only the step.
        let (found, _) = map.nearest(Vec3A::new(0.1, 0.03, 0.0), Vec3A::Y, 64, 1.0);
        assert!(!found.is_empty() && found.iter().all(|p| p.p.y == 0.03));
    }
}
