//! The photon-mapping integrator without the cache ([`PhotonIntegrator`]): a fresh
//! final gather at every pixel sample (`--integrator photon --ic off`, the cache's
//! baseline). It reads the photon maps of [`crate::photon`]; the cached counterpart
//! is [`super::cached_gather`].
//!
//! Per camera ray (Jensen 2001, ch. 9): emission seen directly or through mirrors and
//! glass; at the first diffuse hit x,
//! L(x) = L_direct (light and cosine sampling, MIS) + L_caustic (caustic map, ρ/π · E_c)
//!        + ρ/π · E_indirect (final gather over the global map).
//! Gather rays exclude emitters and caustic paths are only counted through the
//! caustic map, so every light path is counted exactly once. The gather's
//! hemisphere is the geometric normal's; its irradiance is carried to the shading
//! normal (smooth, or from a normal or bump map) by the gather's rotation gradient,
//! E(n_s) ≈ E + (n_g × n_s)·∇r E (Ward & Heckbert 1992), as the cache's records are.

use super::{Integrator, SampleContext};
use crate::photon::PhotonMaps;
use crate::photon::gather::FinalGather;
use crate::scene::Scene;
use crate::scene::bsdf::first_diffuse;
use crate::scene::light::direct_diffuse_mis;
use glam::Vec3A;
use obvhs::ray::Ray;
use std::f32::consts::FRAC_1_PI;

/// The photon-mapping integrator.
pub struct PhotonIntegrator<'a> {
    pub maps: &'a PhotonMaps,
    pub gather: FinalGather,
    /// Light samples per diffuse hit for direct illumination.
    pub direct_samples: u32,
    /// Mirror/glass bounces followed from the camera.
    pub max_specular: u32,
}

impl Integrator for PhotonIntegrator<'_> {
    fn radiance(&self, scene: &Scene, primary: Ray, ctx: &mut SampleContext) -> Vec3A {
        let (dh, emitted) = first_diffuse(scene, primary, self.max_specular, ctx);
        let Some(dh) = dh else { return emitted };
        let albedo = scene.material(&dh.hit).albedo(dh.hit.uv);
        let mut direct = Vec3A::ZERO;
        for _ in 0..self.direct_samples {
            direct += direct_diffuse_mis(scene, &dh.hit, dh.n_g, dh.n_s, albedo, ctx);
        }
        let direct = direct / self.direct_samples.max(1) as f32;
        let caustic = self.maps.caustic_radiance(dh.hit.p, dh.n_g, albedo);
        let g = self.gather.gather(scene, self.maps, dh.hit.p, dh.hit.p_err, dh.n_g, &mut ctx.rng);
        ctx.rays += g.rays;
        ctx.gather_rays += g.rays;
        let mut e = g.e;
        if dh.n_s != dh.n_g {
            let (rot, grad) = (dh.n_g.cross(dh.n_s), crate::irradiance::gradient::rotation(&g, dh.n_g));
            for c in 0..3 {
                e[c] += rot.dot(grad[c]);
            }
        }
        dh.emitted + dh.beta * (direct + caustic + albedo * FRAC_1_PI * e.max(Vec3A::ZERO))
    }
}
