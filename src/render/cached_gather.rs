//! The photon-mapping integrator whose final gathers are cached ([`IcIntegrator`]):
//! the indirect diffuse light comes from the irradiance cache of
//! [`crate::irradiance`] (`--integrator photon --ic on`).
//!
//! Per camera ray, as [`super::fresh_gather`]'s [`super::PhotonIntegrator`], except that at the first diffuse
//! hit the indirect irradiance comes from the cache:
//! L(x) = L_direct + L_caustic + ρ/π · E_cache(x),
//! and where no record is valid a new one is made by a final gather (`create`) or, in
//! a preview pass, the loosest K the slider allows fills the hole until the prepass
//! reaches it. Lookups and new records use the cache's key of the hit
//! ([`Cache::key`]: the base surface of a mapped or displaced hit); the gather
//! happens at the hit itself, about its geometric normal.

use super::{Integrator, SampleContext};
use crate::irradiance::{
    Batch, Cache, Creator, Discriminator, GatherSite, Lookup, Outcome, Site, TabellionLamorlette, Tally,
};
use crate::photon::PhotonMaps;
use crate::scene::Scene;
use crate::scene::bsdf::{DiffuseHit, first_diffuse};
use crate::scene::light::direct_diffuse_mis;
use glam::Vec3A;
use obvhs::ray::Ray;
use std::f32::consts::FRAC_1_PI;

/// A camera sample's radiance around its cached irradiance: L = rest + weight · E,
/// with E the cache's estimate at the key (x, n), carried to the shading normal n_s.
/// Everything but E is independent of K, so a change of K re-reads E alone
/// ([`IcIntegrator::reread`]) instead of tracing the sample again. `weight` is zero
/// where the sample met no diffuse surface.
#[derive(Clone, Copy, Debug, Default)]
pub struct Shading {
    pub rest: Vec3A,
    pub weight: Vec3A,
    pub x: Vec3A,
    pub n: Vec3A,
    pub n_s: Vec3A,
}

/// The cached integrator.
pub struct IcIntegrator<'a, D: Discriminator, C: Creator> {
    pub maps: &'a PhotonMaps,
    pub cache: &'a Cache,
    pub creator: &'a C,
    pub weighting: D,
    pub direct_samples: u32,
    pub max_specular: u32,
    /// Make records where none is valid (false in preview passes).
    pub create: bool,
    /// The pass new records are tagged with.
    pub pass: u8,
}

impl<D: Discriminator, C: Creator> IcIntegrator<'_, D, C> {
    /// The loosest K the slider allows: a preview's holes are filled at it.
    const LOOSE: TabellionLamorlette = TabellionLamorlette { k: crate::irradiance::K_RANGE.0 };

    /// The cached irradiance at a diffuse hit, making a record if needed (and
    /// allowed), and what the lookup did.
    pub fn irradiance(&self, scene: &Scene, dh: &DiffuseHit, ctx: &mut SampleContext) -> (Vec3A, Lookup) {
        let (x, n) = self.cache.key(&dh.hit, dh.n_g, dh.n_s);
        let (e, lookup) = self.cache.lookup(&self.weighting, x, n, dh.n_s);
        if let Some(e) = e {
            return (e, lookup);
        }
        if !self.create {
            return self.hole_filled(e, lookup, x, n);
        }
        let pixel = scene.camera.pixel_size_at(dh.path_length);
        let (p, p_err) = (dh.hit.p, dh.hit.p_err);
        let site = Site { x: p, p_err, n: dh.n_g, pixel_size: pixel, pass: self.pass };
        let (rec, rays) = self.creator.create(scene, site, &mut ctx.rng);
        ctx.rays += rays;
        ctx.gather_rays += rays;
        let rec = rec.keyed(x, n);
        let e = crate::irradiance::weight::extrapolate(&rec, x, dh.n_s).0;
        self.cache.insert_gathered(rec, GatherSite { x: p, p_err, n: dh.n_g });
        (e, lookup)
    }

    /// A lookup's estimate `e` where it has one; else (no record made here) the
    /// loosest K the slider allows fills the hole until the prepass reaches it.
    fn hole_filled(&self, e: Option<Vec3A>, mut lookup: Lookup, x: Vec3A, n: Vec3A) -> (Vec3A, Lookup) {
        if let Some(e) = e {
            return (e, lookup);
        }
        if lookup.outcome == Outcome::Created {
            lookup.outcome = Outcome::Fallback;
        }
        (self.cache.interpolate_nearby(&Self::LOOSE, x, n).unwrap_or(Vec3A::ZERO), lookup)
    }

    /// A sample's radiance from its [`Shading`] under this integrator's weighting,
    /// without tracing: L = rest + weight · E(x, n → n_s), holes filled as in a
    /// preview. No records are made: the lookups read `batch` (the cache, locked
    /// once for all of them) and return their counts.
    pub fn reread(&self, batch: &Batch<'_>, s: &Shading) -> (Vec3A, Lookup, Tally) {
        if s.weight == Vec3A::ZERO {
            return (s.rest, Lookup::default(), Tally::default());
        }
        let (e, mut lookup, mut tally) = batch.lookup(&self.weighting, s.x, s.n, s.n_s);
        let e = e.unwrap_or_else(|| {
            if lookup.outcome == Outcome::Created {
                lookup.outcome = Outcome::Fallback;
            }
            let (e, t) = batch.interpolate_nearby(&Self::LOOSE, s.x, s.n);
            tally = tally + t;
            e.unwrap_or(Vec3A::ZERO)
        });
        (s.rest + s.weight * e, lookup, tally)
    }

    /// [`Integrator::radiance`], also saying what the first diffuse hit's lookup
    /// did ([`Outcome::None`] where the ray finds no diffuse surface).
    pub fn radiance_traced(&self, scene: &Scene, primary: Ray, ctx: &mut SampleContext) -> (Vec3A, Lookup) {
        let (l, lookup, _) = self.radiance_shaded(scene, primary, ctx);
        (l, lookup)
    }

    /// [`IcIntegrator::radiance_traced`], also giving the sample's [`Shading`].
    pub fn radiance_shaded(&self, scene: &Scene, primary: Ray, ctx: &mut SampleContext) -> (Vec3A, Lookup, Shading) {
        let (dh, emitted) = first_diffuse(scene, primary, self.max_specular, ctx);
        let Some(dh) = dh else {
            return (emitted, Lookup::default(), Shading { rest: emitted, ..Shading::default() });
        };
        let mat = scene.material(&dh.hit);
        let albedo = mat.albedo(dh.hit.uv);
        let mut direct = Vec3A::ZERO;
        for _ in 0..self.direct_samples {
            direct += direct_diffuse_mis(scene, &dh.hit, dh.n_g, dh.n_s, albedo, ctx);
        }
        let direct = direct / self.direct_samples.max(1) as f32;
        let caustic = self.maps.caustic_radiance(dh.hit.p, dh.n_g, albedo);
        let (e, lookup) = self.irradiance(scene, &dh, ctx);
        let (x, n) = self.cache.key(&dh.hit, dh.n_g, dh.n_s);
        let shading = Shading {
            rest: dh.emitted + dh.beta * (direct + caustic),
            weight: dh.beta * albedo * FRAC_1_PI,
            x,
            n,
            n_s: dh.n_s,
        };
        (shading.rest + shading.weight * e, lookup, shading)
    }
}

impl<D: Discriminator, C: Creator> Integrator for IcIntegrator<'_, D, C> {
    fn radiance(&self, scene: &Scene, primary: Ray, ctx: &mut SampleContext) -> Vec3A {
        self.radiance_traced(scene, primary, ctx).0
    }
}
