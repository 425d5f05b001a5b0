//! Area lights: the emitting triangles of the scene.
//!
//! Owns: the list of emitters, the choice of an emitter by power and of a point on it
//! by area, and the densities of those choices (for multiple importance sampling and
//! for photon emission); next-event estimation at a Lambertian surface (a light
//! sample, its shadow ray, MIS against cosine sampling), which every estimator uses.
//! Must not touch: materials other than reading Ke and the albedo it is given.
//!
//! Each emitter triangle i has power Φᵢ = π Aᵢ Ke,ᵢ (a one-sided Lambertian emitter of
//! radiance Ke emits π·Ke per unit area); it is chosen with probability
//! Pᵢ = lum(Φᵢ)/Σ lum(Φ) and a point on it uniformly, so the area density of a light
//! sample at a point of triangle i is Pᵢ / Aᵢ.

use super::geometry::{Geometry, SubsetBvh, interpolation_error};
use super::material::Material;
use super::{Hit, Scene};
use crate::sampling::{Distribution1D, SampleContext, cosine_hemisphere, power_heuristic, to_world, uniform_triangle};
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use std::f32::consts::FRAC_1_PI;

/// Rec. 709 luminance of a linear RGB value.
#[inline]
pub fn luminance(c: Vec3A) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// A point sampled on an emitter.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub p: Vec3A,
    pub p_err: Vec3A,
    /// The emitter's unit front normal.
    pub n: Vec3A,
    /// Emitted radiance towards the front.
    pub le: Vec3A,
    /// Density with respect to area (probability of the triangle / its area).
    pub pdf_area: f32,
    /// The triangle, its index in the geometry.
    pub prim: u32,
}

/// All emitters of a scene.
#[derive(Clone, Debug)]
pub struct Lights {
    /// Emitting triangles (geometry indices).
    prims: Vec<u32>,
    distribution: Distribution1D,
    /// For each triangle of the scene: its area density as a light sample (0 for
    /// non-emitters).
    pdf_area: Vec<f32>,
    /// Total emitted power Σ π Aᵢ Ke,ᵢ (RGB).
    power: Vec3A,
    /// The emitters' own BVH: where a direction meets an emitter, at the cost of a
    /// few boxes instead of a closest hit through the scene.
    bvh: Option<SubsetBvh>,
}

impl Lights {
    /// Collects the emitters; `None` when nothing emits.
    pub fn new(geometry: &Geometry, materials: &[Material]) -> Option<Self> {
        let mut prims = Vec::new();
        let mut weights = Vec::new();
        let mut power = Vec3A::ZERO;
        for (i, prim) in geometry.prims().iter().enumerate() {
            let ke = materials[prim.material as usize].ke;
            if ke.max_element() > 0.0 && prim.area > 0.0 {
                let phi = std::f32::consts::PI * prim.area * ke;
                prims.push(i as u32);
                // Weight by luminance, but never zero for an emitter with any power.
                weights.push(luminance(phi).max(1e-6 * phi.max_element()));
                power += phi;
            }
        }
        let distribution = Distribution1D::new(&weights)?;
        let mut pdf_area = vec![0.0; geometry.len()];
        for (k, &p) in prims.iter().enumerate() {
            pdf_area[p as usize] = distribution.pdf(k) / geometry.prim(p).area;
        }
        let bvh = geometry.subset_bvh(&prims);
        Some(Self { prims, distribution, pdf_area, power, bvh })
    }

    /// Number of emitting triangles.
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    /// Whether there are no emitters (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }

    /// Total emitted power Φ = Σ π Aᵢ Ke,ᵢ.
    pub fn power(&self) -> Vec3A {
        self.power
    }

    /// Area density of sampling the point on triangle `prim` (0 for non-emitters).
    #[inline]
    pub fn pdf_area(&self, prim: u32) -> f32 {
        self.pdf_area[prim as usize]
    }

    /// The nearest emitter along `ray` whose front faces it, if nothing else is in
    /// the way: its triangle and the ray's t there. The emitters' BVH finds the
    /// nearest emitter triangle; one occlusion ray up to it then stands for the
    /// closest hit through the scene (the same answer: the first surface along the
    /// ray is that emitter exactly when nothing blocks the segment to it). Counts the
    /// occlusion ray it traces.
    #[inline]
    pub fn visible_emitter(&self, geometry: &Geometry, ray: &Ray, ctx: &mut SampleContext) -> Option<(u32, f32)> {
        let (prim, t) = geometry.closest_in(self.bvh.as_ref()?, ray)?;
        if ray.direction.dot(geometry.prim(prim).ng) >= 0.0 {
            return None;
        }
        ctx.rays += 1;
        let segment = Ray { tmax: t * (1.0 - 1e-5), ..*ray };
        (!geometry.occluded(&segment)).then_some((prim, t))
    }

    /// Chooses an emitter by power (u) and a point on it by area (uv).
    #[inline]
    pub fn sample(&self, geometry: &Geometry, materials: &[Material], u: f32, uv: Vec2) -> LightSample {
        let (k, pk) = self.distribution.sample(u);
        let prim = self.prims[k];
        let v = geometry.vertices(prim);
        let info = geometry.prim(prim);
        let (b0, b1, b2) = uniform_triangle(uv);
        let p = v[0] * b0 + v[1] * b1 + v[2] * b2;
        LightSample {
            p,
            p_err: interpolation_error(&v, [b0, b1, b2]),
            n: info.ng,
            le: materials[info.material as usize].ke,
            pdf_area: pk / info.area,
            prim,
        }
    }
}

/// Light-sampling estimate of direct radiance scattered by a Lambertian surface,
/// MIS-weighted against cosine sampling:
/// L = f Le cos θ_s cos θ_l / (d² p_A) · w_light, with f = albedo/π.
/// `n_g`, `n_s` face the viewer. Counts the shadow ray.
#[inline]
pub fn direct_diffuse(
    scene: &Scene,
    hit: &Hit,
    n_g: Vec3A,
    n_s: Vec3A,
    albedo: Vec3A,
    ctx: &mut SampleContext,
    mis: bool,
) -> Vec3A {
    // The emitter's choice, then the point on it: a pair that
    // [`SampleContext::sample_2d`] keeps within one Sobol set.
    let u = ctx.sample_1d();
    let ls = scene.lights.sample(&scene.geometry, &scene.materials, u, ctx.sample_2d());
    let to = ls.p - hit.p;
    let dist2 = to.length_squared();
    if !(dist2 > 0.0) {
        return Vec3A::ZERO;
    }
    let dist = dist2.sqrt();
    let wi = to / dist;
    let cos_l = -ls.n.dot(wi);
    let cos_s = n_s.dot(wi);
    if cos_l <= 0.0 || cos_s <= 0.0 || n_g.dot(wi) <= 0.0 {
        return Vec3A::ZERO;
    }
    ctx.rays += 1;
    if scene.geometry.segment_occluded(hit.p, hit.p_err, n_g, ls.p, ls.p_err, ls.n) {
        return Vec3A::ZERO;
    }
    let pdf_light = ls.pdf_area * dist2 / cos_l;
    let w = if mis { power_heuristic(pdf_light, cos_s * FRAC_1_PI) } else { 1.0 };
    albedo * FRAC_1_PI * ls.le * (cos_s * w / pdf_light)
}

/// Direct light at a Lambertian surface by both strategies, combined with the power
/// heuristic (Veach 1997; pbrt's direct-lighting integrator): one light sample (see
/// [`direct_diffuse`]) and one cosine-sampled ray that counts the emitter it hits
/// with weight w_bsdf = p_bsdf²/(p_bsdf² + p_light²) and throughput f cos/p = albedo.
/// Robust where an emitter is large or close (its light-sampling estimate alone has
/// unbounded variance near the emitter's edge). The cosine-sampled direction is
/// looked up in the emitters' BVH first ([`Lights::visible_emitter`]): most miss
/// every emitter and cost no ray through the scene. Counts the rays traced.
pub fn direct_diffuse_mis(
    scene: &Scene,
    hit: &Hit,
    n_g: Vec3A,
    n_s: Vec3A,
    albedo: Vec3A,
    ctx: &mut SampleContext,
) -> Vec3A {
    let mut l = direct_diffuse(scene, hit, n_g, n_s, albedo, ctx, true);
    let wi = to_world(cosine_hemisphere(ctx.sample_2d()), n_s);
    if wi.dot(n_g) <= 0.0 {
        return l;
    }
    if let Some((prim, t)) = scene.lights.visible_emitter(&scene.geometry, &hit.spawn(wi), ctx) {
        let info = scene.geometry.prim(prim);
        let cos_l = -wi.dot(info.ng);
        let pdf_light = scene.lights.pdf_area(prim) * t * t / cos_l;
        let ke = scene.materials[info.material as usize].ke;
        l += albedo * ke * power_heuristic(wi.dot(n_s) * FRAC_1_PI, pdf_light);
    }
    l
}
