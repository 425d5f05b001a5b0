//! The photon pass's parameters ([`PhotonSettings`], the scene file's
//! `[render.photons]`), the global photon count derived from a scene
//! ([`scene_photons`]) and the schedule of progressive photon maps. Each
//! parameter's range, flag and what a change invalidates are declared in the
//! settings table (`crate::settings::table`).

use super::{Pass, photon_pass};
use crate::scene::Scene;
use obvhs::ray::Ray;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhotonSettings {
    /// Photon paths emitted for the global map.
    pub photons: u32,
    /// Photon paths emitted for the caustic map (only L S⁺ D paths are stored).
    pub caustic_photons: u32,
    /// Photons per density estimate.
    pub k_nearest: u32,
    /// Irradiance is precomputed at every `precompute_every`-th global photon.
    pub precompute_every: u32,
    /// Maximum bounces of a photon path.
    pub max_depth: u32,
    /// Progressive photon mapping in the final passes (see
    /// [`progressive_generation`]): the maps are rebuilt, independent of the last,
    /// with more photons and a smaller estimate radius, so the map's
    /// density-estimation bias keeps falling with the passes. Only where the gather
    /// reads the map.
    pub progressive: bool,
    /// Derive the global photon count from the scene ([`scene_photons`]) instead of
    /// taking `photons`.
    pub from_scene: bool,
}

impl Default for PhotonSettings {
    fn default() -> Self {
        Self {
            photons: 200_000,
            caustic_photons: 200_000,
            k_nearest: 64,
            precompute_every: 4,
            max_depth: 64,
            progressive: false,
            from_scene: false,
        }
    }
}

/// The largest photon count accepted per map (memory: ~50 bytes per stored photon,
/// several stored per path).
pub const MAX_PHOTONS: u32 = 50_000_000;

/// The k-nearest radius, in pixels at the median primary-hit depth, that
/// [`scene_photons`] sizes the global map for.
pub const SCENE_RADIUS_PX: f32 = 4.0;

/// The global photon paths to emit so that a k-nearest estimate on a visible surface
/// reaches about [`SCENE_RADIUS_PX`] pixels: with B photons stored per emitted path
/// (from a pilot pass of 4096 paths) spread over the scene's area A, the density is
/// ρ = N B / A, and π r² ρ = k gives N = k A / (B π r²), r the radius wanted, from the
/// pixel footprint at the median depth of a 32 × 24 grid of primary rays. Clamped to
/// [20 000, [`MAX_PHOTONS`] / 10]. Uniform density is a coarse model: lit areas get
/// more, shadowed ones fewer.
pub fn scene_photons(scene: &Scene, k: u32, seed: u64) -> u32 {
    let cam = &scene.camera;
    let mut depths: Vec<f32> = (0..32 * 24)
        .filter_map(|i| {
            let raster = glam::Vec2::new((i % 32) as f32 + 0.5, (i / 32) as f32 + 0.5)
                * glam::Vec2::new(cam.width as f32 / 32.0, cam.height as f32 / 24.0);
            let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
            scene.geometry.intersect(&ray).map(|h| h.t)
        })
        .collect();
    if depths.is_empty() {
        return 20_000;
    }
    depths.sort_by(f32::total_cmp);
    let r = SCENE_RADIUS_PX * cam.pixel_size_at(depths[depths.len() / 2]);
    let pilot = 4096;
    let (stored, _, _) = photon_pass(scene, Pass::Global, pilot, seed ^ 0x5eed, 64, &|_, _| {});
    let b = (stored.len() as f64 / pilot as f64).max(0.05);
    let area: f64 = (0..scene.geometry.len() as u32).map(|i| scene.geometry.normal_and_area(i).1 as f64).sum();
    let n = k as f64 * area / (b * std::f64::consts::PI * (r as f64).powi(2));
    n.clamp(20_000.0, (MAX_PHOTONS / 10) as f64) as u32
}

/// The final pass before which progressive photon mapping builds its first new map;
/// the next ones come before passes 2×, 4×, 8×… this one, so the time spent on maps
/// stays a fixed share of the passes.
pub const PROGRESSIVE_FROM: u32 = 8;
/// The largest multiple of the first map's photon count a progressive map has.
pub const PROGRESSIVE_CAP: u32 = 16;

/// The map generation due before final pass `pass` (1 for the first rebuild), or
/// `None` where no new map is due.
pub fn progressive_generation(pass: u32) -> Option<u32> {
    (pass >= PROGRESSIVE_FROM && pass.is_power_of_two()).then(|| (pass / PROGRESSIVE_FROM).ilog2() + 1)
}

impl PhotonSettings {
    /// The photon pass of progressive map generation `g` (0: these settings).
    ///
    /// Progressive photon mapping (Hachisuka, Ogaki & Jensen 2008; in the
    /// probabilistic form of Knaus & Zwicker 2011, with independent maps whose
    /// estimates are averaged over the passes) with k-nearest estimates: a k-nearest
    /// estimate's radius satisfies π r² ρ = k for photon density ρ ∝ N, so its bias,
    /// which grows with r², falls as k / N. Each generation doubles the photons and
    /// grows k by 2^{1/3}: r² shrinks by 2^{-2/3} while the estimate's own noise
    /// (∝ 1/k) falls too. Past [`PROGRESSIVE_CAP`] × the first count (memory), N
    /// stays and k shrinks by 2^{-1/3} per generation, down to 16, as Knaus and
    /// Zwicker shrink the radius.
    pub fn generation(&self, g: u32) -> PhotonSettings {
        let cap = PROGRESSIVE_CAP.ilog2();
        let grow = g.min(cap);
        let scale = |n: u32| (n as u64 * (1u64 << grow)).min(MAX_PHOTONS as u64) as u32;
        let k_exp = grow as f32 / 3.0 - g.saturating_sub(cap) as f32 / 3.0;
        let k = (self.k_nearest as f32 * k_exp.exp2()).round() as u32;
        PhotonSettings {
            photons: scale(self.photons),
            caustic_photons: scale(self.caustic_photons),
            k_nearest: k.clamp(16.min(self.k_nearest), 1024),
            ..*self
        }
    }
}
