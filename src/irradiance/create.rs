//! Record creation: one final gather at x, its gradients and R_i, then the radius
//! control (translation-gradient limit, clamps in screen pixels). Neighbour clamping
//! needs the other records and happens in the cache on insertion.

use super::gradient::{self, WallDistance};
use super::{Gradients, RadiusMode, Record};
use crate::photon::PhotonMaps;
use crate::photon::gather::{FinalGather, Gather};
use crate::sampling::Rng;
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
pub struct GatherCreator<'a, C: RadiusClamp> {
    pub maps: &'a PhotonMaps,
    pub gather: FinalGather,
    pub radius: RadiusMode,
    pub gradients: Gradients,
    pub clamp: C,
}

impl<C: RadiusClamp> Creator for GatherCreator<'_, C> {
    fn create(&self, scene: &Scene, site: Site, rng: &mut Rng) -> (Record, u64) {
        let g = self.gather.gather(scene, self.maps, site.x, site.p_err, site.n, rng);
        (record_from_gather(&g, &site, self.radius, self.gradients, &self.clamp), g.rays)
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
    let (grad_r, mut grad_t) = match gradients {
        Gradients::None => ([Vec3A::ZERO; 3], [Vec3A::ZERO; 3]),
        Gradients::Classic => (gradient::rotation(g, n), gradient::translation(g, n, WallDistance::Nearest)),
        Gradients::Occlusion => (gradient::rotation(g, n), gradient::translation(g, n, WallDistance::OcclusionAware)),
    };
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
    let finite = |v: Vec3A| if v.is_finite() { v } else { Vec3A::ZERO };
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
    }
}
