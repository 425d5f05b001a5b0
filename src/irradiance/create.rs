//! Record creation: one final gather at x, its gradients and R_i (or the Hessian's
//! two radii), then the radius control (translation-gradient limit, clamps in screen
//! pixels) and the leak test's corral. Neighbour clamping
//! needs the other records and happens in the cache on insertion.

use super::gradient::{self, WallDistance};
use super::hessian::{self, HessianKind};
use super::{CORRAL_SECTORS, Gradients, RadiusMode, Record};
use crate::photon::PhotonMaps;
use crate::photon::gather::{BounceCache, FinalGather, Gather, NoBounceCache};
use crate::sampling::{Rng, basis};
use crate::scene::Scene;
use glam::Vec3A;

/// Turns R_i into a validity radius.
pub trait RadiusClamp: Sync + Send {
    /// The clamped radius for a record whose unclamped radius is `r` at a point where
    /// one pixel spans `pixel_size` world units.
    fn clamp(&self, r: f32, pixel_size: f32) -> f32;
}

/// R± = clamp(R, min_px · s, max_px · s) with s the world size of a pixel at the
/// record (the screen-space clamp of pbrt-v2, Mitsuba 0.6 and YafaRay; the ranges in
/// use are [2.5, 15] and [3, 20] px).
#[derive(Clone, Copy, Debug)]
pub struct PixelClamp {
    pub min_px: f32,
    pub max_px: f32,
}

impl RadiusClamp for PixelClamp {
    #[inline]
    fn clamp(&self, r: f32, pixel_size: f32) -> f32 {
        let (lo, hi) = (self.min_px * pixel_size, self.max_px * pixel_size);
        if r.is_nan() { hi } else { r.clamp(lo, hi) }
    }
}

/// Where a record is to be made.
#[derive(Clone, Copy, Debug)]
pub struct Site {
    pub x: Vec3A,
    /// Error bound of x (for ray offsets).
    pub p_err: Vec3A,
    /// Unit normal of the hemisphere to gather.
    pub n: Vec3A,
    /// World size of one pixel at x.
    pub pixel_size: f32,
    /// The pass making it.
    pub pass: u8,
}

/// Makes records.
pub trait Creator: Sync {
    /// A record at `site`. Returns the record and the rays traced.
    fn create(&self, scene: &Scene, site: Site, rng: &mut Rng) -> (Record, u64);
}

/// Creates records from the photon-map final gather.
pub struct GatherCreator<'a, C: RadiusClamp, B: BounceCache = NoBounceCache> {
    pub maps: &'a PhotonMaps,
    pub gather: FinalGather,
    pub radius: RadiusMode,
    pub gradients: Gradients,
    pub clamp: C,
    /// Anisotropic radii from the irradiance Hessian (the `hessian` weighting)
    /// instead of the split-sphere R_i.
    pub hessian: bool,
    /// Where the gather's paths may end early on known irradiance (the cache
    /// itself, see [`super::IcSettings::bounce`]).
    pub bounce: B,
}

impl<C: RadiusClamp, B: BounceCache> Creator for GatherCreator<'_, C, B> {
    fn create(&self, scene: &Scene, site: Site, rng: &mut Rng) -> (Record, u64) {
        let g = self.gather.gather_reading(scene, self.maps, &self.bounce, site.x, site.p_err, site.n, rng);
        let rec = if self.hessian {
            record_from_gather_hessian(&g, &site, self.radius, self.gradients, &self.clamp, scene.radius())
        } else {
            record_from_gather(&g, &site, self.radius, self.gradients, &self.clamp)
        };
        (rec, g.rays)
    }
}

/// The gradients a record carries, from its gather.
fn gradients_of(g: &Gather, n: Vec3A, gradients: Gradients) -> ([Vec3A; 3], [Vec3A; 3]) {
    match gradients {
        Gradients::None => ([Vec3A::ZERO; 3], [Vec3A::ZERO; 3]),
        Gradients::Classic => (gradient::rotation(g, n), gradient::translation(g, n, WallDistance::Nearest)),
        Gradients::Occlusion => (gradient::rotation(g, n), gradient::translation(g, n, WallDistance::OcclusionAware)),
    }
}

/// Gather rays within this cosine of the horizon (θ > 70°) make the leak test's corral.
const CORRAL_COS: f32 = 0.35;

/// The leak test's corral (see [`Record::corral`]): the sectors, measured from `axis`,
/// of near-horizon gather rays that hit a surface closer than twice the record's
/// (major) radius, and the nearest such hit's distance along the tangent plane.
/// Each blocked ray marks the sectors its cell spans (±½ cell).
fn corral(g: &Gather, n: Vec3A, axis: Vec3A, radius: f32) -> (u32, f32) {
    let v = n.cross(axis);
    let half_cell = std::f32::consts::PI / g.n.max(1) as f32;
    let mut bits = 0u32;
    let mut nearest = f32::INFINITY;
    for c in &g.cells {
        if c.dir.dot(n) < CORRAL_COS && c.dist < 2.0 * radius {
            let cos = c.dir.dot(n);
            nearest = nearest.min(c.dist * (1.0 - cos * cos).max(0.0).sqrt());
            let phi = c.dir.dot(v).atan2(c.dir.dot(axis));
            for dphi in [-half_cell, 0.0, half_cell] {
                let a = (phi + dphi).rem_euclid(std::f32::consts::TAU);
                let s = ((a / std::f32::consts::TAU * CORRAL_SECTORS as f32) as u32).min(CORRAL_SECTORS - 1);
                bits |= 1 << s;
            }
        }
    }
    (bits, nearest)
}

/// Zero for anything not finite (a record never carries NaN or ∞ into the image).
fn finite(v: Vec3A) -> Vec3A {
    if v.is_finite() { v } else { Vec3A::ZERO }
}

/// Builds a record with the Hessian strategy's anisotropic radii (Schwarzhaupt,
/// Jensen & Jarosz 2012): the occlusion-aware irradiance Hessian of the gather
/// ([`hessian::hessian`]; its geometric variant where the surroundings are black),
/// R_k = (C s² E / |λ_k|)^¼ along the eigenvectors ([`hessian::radii`], 2:1 at most),
/// then per axis u_k
/// 1. the translation-gradient limit R_k ≤ E_c / |∇t E_c · u_k| (as Radiance caps its
///    Hessian radii),
/// 2. the pixel clamps,
/// 3. the gradient cap: the gradient's component along u_k scaled by R_k / R±_k
///    where the clamp raised the radius.
pub fn record_from_gather_hessian<C: RadiusClamp>(
    g: &Gather,
    site: &Site,
    radius: RadiusMode,
    gradients: Gradients,
    clamp: &C,
    scene_radius: f32,
) -> Record {
    let (x, n, pixel_size, pass) = (site.x, site.n, site.pixel_size, site.pass);
    let (grad_r, grad_t) = gradients_of(g, n, gradients);
    let r_i = gradient::distance(g, radius);
    let e_lum = crate::scene::luminance(g.e) as f64;
    let (h, e) = if e_lum > 0.0 && e_lum.is_finite() {
        (hessian::hessian(g, x, n, HessianKind::Radiance), e_lum)
    } else {
        // Black surroundings: the geometry's own curvature, relative to the
        // irradiance π of a unit-radiance hemisphere.
        (hessian::hessian(g, x, n, HessianKind::Geometric), std::f64::consts::PI)
    };
    let (major, minor, (c, s)) = hessian::radii(h, e, scene_radius as f64);
    let (t, b) = basis(n);
    let mut axis = (t * c as f32 + b * s as f32).normalize_or(t);
    let mut r = [major as f32, minor as f32];
    let mut dirs = [axis, n.cross(axis)];
    for (k, u) in dirs.iter().enumerate() {
        for (ch, gt) in grad_t.iter().enumerate() {
            let along = gt.dot(*u).abs();
            if along > 0.0 && g.e[ch] > 0.0 {
                r[k] = r[k].min(g.e[ch] / along);
            }
        }
    }
    // The gradient limit may have made the minor axis the longer one.
    if r[1] > r[0] {
        r.swap(0, 1);
        dirs.swap(0, 1);
        axis = dirs[0];
    }
    r[0] = r[0].min(2.0 * r[1]);
    let clamped = r.map(|rk| clamp.clamp(rk, pixel_size));
    let mut grad_t = grad_t;
    for k in 0..2 {
        if clamped[k] > r[k] && r[k] > 0.0 {
            let f = r[k] / clamped[k] - 1.0;
            grad_t = grad_t.map(|gv| gv + dirs[k] * (gv.dot(dirs[k]) * f));
        }
    }
    let (corral, corral_dist) = corral(g, n, axis, clamped[0]);
    Record {
        p: x,
        n,
        e: finite(g.e).max(Vec3A::ZERO),
        grad_r: grad_r.map(finite),
        grad_t: grad_t.map(finite),
        r_i,
        radius: clamped[0],
        pixel_size,
        pass,
        radius2: clamped[1],
        axis,
        corral,
        corral_dist,
    }
}

/// Builds a record from a finished gather: gradients, R_i, then
/// 1. the translation-gradient limit R ≤ E_c / ‖∇t E_c‖ per channel (Ward & Heckbert
///    1992: a record may not span a change larger than its own value);
/// 2. the pixel clamps;
/// 3. if the clamp raised the radius, the translation gradient is scaled by
///    R_before / R± (Radiance's and Mitsuba's gradient cap) so extrapolation over the
///    larger disc cannot overshoot.
pub fn record_from_gather<C: RadiusClamp>(
    g: &Gather,
    site: &Site,
    radius: RadiusMode,
    gradients: Gradients,
    clamp: &C,
) -> Record {
    let (x, n, pixel_size, pass) = (site.x, site.n, site.pixel_size, site.pass);
    let (grad_r, mut grad_t) = gradients_of(g, n, gradients);
    let r_i = gradient::distance(g, radius);
    let mut r = r_i;
    for (c, gt) in grad_t.iter().enumerate() {
        let len = gt.length();
        if len > 0.0 && g.e[c] > 0.0 {
            r = r.min(g.e[c] / len);
        }
    }
    let clamped = clamp.clamp(r, pixel_size);
    if clamped > r && r > 0.0 {
        let s = r / clamped;
        grad_t = grad_t.map(|v| v * s);
    }
    let axis = basis(n).0;
    let (corral, corral_dist) = corral(g, n, axis, clamped);
    Record {
        p: x,
        n,
        e: finite(g.e).max(Vec3A::ZERO),
        grad_r: grad_r.map(finite),
        grad_t: grad_t.map(finite),
        r_i,
        radius: clamped,
        pixel_size,
        pass,
        radius2: clamped,
        axis,
        corral,
        corral_dist,
    }
}
