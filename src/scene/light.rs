//! The lights of a scene: its emitting triangles, its distant lights
//! ([`super::distant`]) and its punctual lights ([`super::punctual`]).
//!
//! Owns: the list of emitters, the choice of a light by power and of a point on a
//! triangle by area or a direction toward a distant light, and the densities of
//! those choices (for multiple importance sampling and for photon emission);
//! next-event estimation at a Lambertian surface (a light sample, its shadow ray,
//! MIS against cosine sampling), which every estimator uses.
//! Must not touch: materials other than reading Ke and the albedo it is given.
//!
//! Each emitter triangle i has power Φᵢ = π Aᵢ Ke,ᵢ (a one-sided Lambertian emitter of
//! radiance Ke emits π·Ke per unit area); it is chosen with probability
//! Pᵢ = lum(Φᵢ)/Σ lum(Φ) and a point on it uniformly, so the area density of a light
//! sample at a point of triangle i is Pᵢ / Aᵢ.
//!
//! Delta lights (points, spots, a sun of diameter 0) are reached by light sampling
//! alone: no BSDF-sampled ray meets them, so their samples carry MIS weight 1 and
//! the BSDF side never counts them. Up to [`PUNCTUAL_APART`] punctual lights are
//! each sampled at every light sample, beside the one light chosen by power among
//! the others: a spot's power is a thousandth of a sun's through the scene's disc,
//! so chosen by power it would be sampled once in a thousand times in its own pool
//! of light ([figures](../../docs/lights.md#sampled-apart)). More punctual lights
//! than that join the choice by power. Photons always choose by power.

use super::distant::Distant;
use super::distant::portal::Portals;
use super::geometry::{Geometry, SubsetBvh, interpolation_error, normal_and_area, offset_point};
use super::material::Material;
use super::punctual::Punctual;
use super::{Hit, Scene, SceneLights};
use crate::sampling::{Distribution1D, SampleContext, cosine_hemisphere, power_heuristic, to_world, uniform_triangle};
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use std::f32::consts::{FRAC_1_PI, PI};

/// The most punctual lights that are each sampled at every light sample.
pub const PUNCTUAL_APART: usize = 8;

pub use crate::sampling::luminance;

/// A point sampled on an emitting triangle.
#[derive(Clone, Copy, Debug)]
pub struct AreaSample {
    pub p: Vec3A,
    pub p_err: Vec3A,
    /// The emitter's unit front normal.
    pub n: Vec3A,
    /// Emitted radiance towards the front.
    pub le: Vec3A,
    /// Density with respect to area (the choice of the triangle, this group's
    /// included, over its area).
    pub pdf_area: f32,
    /// The triangle, its index in the geometry.
    pub prim: u32,
}

/// A light sample: a point on an emitter, a direction toward a distant light, or
/// a punctual light's position.
#[derive(Clone, Copy, Debug)]
pub enum LightSample {
    Area(AreaSample),
    /// `wi` toward the light, its radiance, and the solid-angle density of the
    /// choice of this light and of `wi` (0 for a direction that gives nothing).
    /// For a delta sun, `le` is its irradiance and `pdf` the choice's probability
    /// (`delta`: no MIS).
    Distant {
        wi: Vec3A,
        le: Vec3A,
        pdf: f32,
        delta: bool,
    },
    /// A punctual light at `p` whose intensity toward the shaded point is
    /// `intensity` (W/sr), chosen with probability `pdf`.
    Point {
        p: Vec3A,
        intensity: Vec3A,
        pdf: f32,
    },
}

/// The emitting triangles.
#[derive(Clone, Debug)]
struct AreaLights {
    /// Emitting triangles (geometry indices).
    prims: Vec<u32>,
    distribution: Distribution1D,
    /// For each triangle of the scene: its area density as a light sample, the
    /// group's probability included (0 for non-emitters).
    pdf_area: Vec<f32>,
    /// The emitters' own BVH: where a direction meets an emitter, at the cost of a
    /// few boxes instead of a closest hit through the scene.
    bvh: Option<SubsetBvh>,
    /// Total emitted power Σ π Aᵢ Ke,ᵢ (RGB).
    power: Vec3A,
}

impl AreaLights {
    /// Collects the emitters; `None` when no triangle emits.
    fn new(geometry: &Geometry, materials: &[Material]) -> Option<Self> {
        let mut prims = Vec::new();
        let mut weights = Vec::new();
        let mut power = Vec3A::ZERO;
        for i in 0..geometry.len() as u32 {
            let ke = materials[geometry.material(i) as usize].ke;
            let area = if ke.max_element() > 0.0 { geometry.normal_and_area(i).1 } else { 0.0 };
            if area > 0.0 {
                let phi = std::f32::consts::PI * area * ke;
                prims.push(i);
                // Weight by luminance, but never zero for an emitter with any power.
                weights.push(luminance(phi).max(1e-6 * phi.max_element()));
                power += phi;
            }
        }
        let distribution = Distribution1D::new(&weights)?;
        let bvh = geometry.subset_bvh(&prims);
        Some(Self { prims, distribution, pdf_area: Vec::new(), bvh, power })
    }
}

/// A light chosen by power ([`Lights::pick`]).
enum Picked<'a> {
    /// The emitting triangles, and the choosing number rescaled to pick among them.
    Area(&'a AreaLights, f32),
    /// A distant light, the probability of its choice and its index in the choice.
    Distant(&'a Distant, f32, usize),
    /// A punctual light and the probability of its choice.
    Punctual(&'a Punctual, f32),
}

/// All lights of a scene: its emitting triangles, its distant lights and its
/// punctual lights, one of them chosen per light sample with probability
/// proportional to its power's luminance.
#[derive(Clone, Debug)]
pub struct Lights {
    area: Option<AreaLights>,
    distant: Vec<Distant>,
    punctual: Vec<Punctual>,
    /// The choice of a photon's light among the groups: the triangles (if any),
    /// then each distant light, then each punctual light.
    choice: Distribution1D,
    /// The choice of a light sample's light: the same groups, but for the
    /// punctual lights when they are sampled apart (`None` when nothing else is
    /// left to choose).
    nee: Option<Distribution1D>,
    /// Whether every punctual light is sampled at every light sample.
    apart: bool,
    /// The probability of each distant light's choice for a light sample.
    p_distant: Vec<f32>,
    /// The triangles' probability as a photon's light over theirs as a light
    /// sample's (photon powers scale the light samples' area densities by it).
    area_emit_ratio: f32,
    /// The sphere bounding the scene (centre, radius): distant lights' photons
    /// start on a disc of its radius.
    sphere: (Vec3A, f32),
    /// Total emitted power: the triangles' Σ π A Ke, each distant light's power
    /// through the disc, π R² ∫ L dω, and each punctual light's.
    power: Vec3A,
    /// Where the environments are sampled through, when there are any.
    portals: Portals,
}

impl Lights {
    /// Collects the emitting triangles and takes the distant and punctual lights
    /// of a scene bounded by `sphere`; `None` when nothing emits.
    pub fn new(geometry: &Geometry, materials: &[Material], extra: SceneLights, sphere: (Vec3A, f32)) -> Option<Self> {
        let SceneLights { distant, punctual } = extra;
        let mut area = AreaLights::new(geometry, materials);
        let disc = std::f32::consts::PI * sphere.1 * sphere.1;
        let mut weights = Vec::new();
        let mut power = Vec3A::ZERO;
        if let Some(a) = &area {
            weights.push(luminance(a.power).max(1e-6 * a.power.max_element()));
            power += a.power;
        }
        for d in &distant {
            let phi = d.radiant_intensity() * disc;
            weights.push(luminance(phi).max(1e-6 * phi.max_element()));
            power += phi;
        }
        for l in &punctual {
            let phi = l.power();
            weights.push(luminance(phi).max(1e-6 * phi.max_element()));
            power += phi;
        }
        let choice = Distribution1D::new(&weights)?;
        let apart = punctual.len() <= PUNCTUAL_APART;
        let nee =
            if apart { Distribution1D::new(&weights[..weights.len() - punctual.len()]) } else { Some(choice.clone()) };
        let first = usize::from(area.is_some());
        let p_nee = |k: usize| nee.as_ref().map_or(0.0, |d| d.pdf(k));
        let p_distant = (0..distant.len()).map(|j| p_nee(first + j)).collect();
        let mut area_emit_ratio = 1.0;
        if let Some(a) = &mut area {
            let p_group = p_nee(0);
            area_emit_ratio = choice.pdf(0) / p_group;
            a.pdf_area = vec![0.0; geometry.len()];
            for (k, &p) in a.prims.iter().enumerate() {
                a.pdf_area[p as usize] = p_group * a.distribution.pdf(k) / geometry.normal_and_area(p).1;
            }
        }
        let portals = Portals::default();
        Some(Self { area, distant, punctual, choice, nee, apart, p_distant, area_emit_ratio, sphere, power, portals })
    }

    /// Samples the environments through `portals` from now on.
    pub fn set_portals(&mut self, portals: Portals) {
        self.portals = portals;
    }

    /// The portals.
    pub fn portals(&self) -> &Portals {
        &self.portals
    }

    /// The density with which distant light `light` samples `d` from `x`: an
    /// environment through the portals where there are any.
    #[inline]
    fn distant_pdf(&self, light: &Distant, x: Vec3A, d: Vec3A) -> f32 {
        match light {
            Distant::Environment(_) if !self.portals.is_empty() => self.portals.pdf(x, d),
            _ => light.pdf(d),
        }
    }

    /// Number of emitting triangles.
    pub fn len(&self) -> usize {
        self.area.as_ref().map_or(0, |a| a.prims.len())
    }

    /// Whether there are no emitting triangles (there may be distant lights).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The distant lights.
    pub fn distant(&self) -> &[Distant] {
        &self.distant
    }

    /// The punctual lights.
    pub fn punctual(&self) -> &[Punctual] {
        &self.punctual
    }

    /// The punctual lights each light sample samples besides its chosen light
    /// (all of them, or none when there are more than [`PUNCTUAL_APART`]).
    #[inline]
    pub fn punctual_apart(&self) -> &[Punctual] {
        if self.apart { &self.punctual } else { &[] }
    }

    /// Whether any light is at infinity (a ray that leaves the scene may see one).
    #[inline]
    pub fn has_distant(&self) -> bool {
        !self.distant.is_empty()
    }

    /// Total emitted power (RGB), distant lights' through the scene's disc.
    pub fn power(&self) -> Vec3A {
        self.power
    }

    /// Area density of sampling the point on triangle `prim` (0 for non-emitters).
    #[inline]
    pub fn pdf_area(&self, prim: u32) -> f32 {
        self.area.as_ref().map_or(0.0, |a| a.pdf_area[prim as usize])
    }

    /// Radiance from the distant lights in direction `d`, seen with nothing in the
    /// way (a camera ray, or one after a specular bounce).
    #[inline]
    pub fn distant_le(&self, d: Vec3A) -> Vec3A {
        self.distant.iter().map(|l| l.le(d)).sum()
    }

    /// Radiance from the distant lights along a ray from `x` leaving the scene in
    /// direction `d` after a diffuse bounce of solid-angle density `pdf_bsdf`: each
    /// light's radiance weighted by the power heuristic against its own light
    /// sampling from x (Veach 1997), Σⱼ Lⱼ(d) · w(p_bsdf, Pⱼ pⱼ(x, d)).
    #[inline]
    pub fn distant_mis(&self, x: Vec3A, d: Vec3A, pdf_bsdf: f32) -> Vec3A {
        let mut l = Vec3A::ZERO;
        for (light, &p) in self.distant.iter().zip(&self.p_distant) {
            let le = light.le(d);
            if le != Vec3A::ZERO {
                l += le * power_heuristic(pdf_bsdf, p * self.distant_pdf(light, x, d));
            }
        }
        l
    }

    /// The nearest emitter along `ray` whose front faces it, if nothing else is in
    /// the way: its triangle and the ray's t there. The emitters' BVH finds the
    /// nearest emitter triangle; one occlusion ray up to it then stands for the
    /// closest hit through the scene (the same answer: the first surface along the
    /// ray is that emitter exactly when nothing blocks the segment to it). Counts the
    /// occlusion ray it traces.
    #[inline]
    pub fn visible_emitter(&self, geometry: &Geometry, ray: &Ray, ctx: &mut SampleContext) -> Option<(u32, f32)> {
        let (prim, t) = geometry.closest_in(self.area.as_ref()?.bvh.as_ref()?, ray)?;
        if ray.direction.dot(geometry.normal_and_area(prim).0) >= 0.0 {
            return None;
        }
        ctx.rays += 1;
        let segment = Ray { tmax: t * (1.0 - 1e-5), ..*ray };
        (!geometry.occluded(&segment)).then_some((prim, t))
    }

    /// Chooses a light by power (u), then a point on a triangle by area or a
    /// direction toward a distant light (uv), seen from `x` (an environment is
    /// sampled through the portals from there, where there are any). The
    /// punctual lights sampled apart are not among the choices; when nothing else
    /// is, the sample gives nothing.
    #[inline]
    pub fn sample(&self, geometry: &Geometry, materials: &[Material], x: Vec3A, u: f32, uv: Vec2) -> LightSample {
        let Some(nee) = &self.nee else {
            return LightSample::Distant { wi: Vec3A::Y, le: Vec3A::ZERO, pdf: 0.0, delta: false };
        };
        match self.pick(nee, u) {
            Picked::Area(a, u) => LightSample::Area(area_sample(a, geometry, materials, u, uv)),
            Picked::Distant(Distant::Environment(e), pk, k) if !self.portals.is_empty() => {
                // u's offset within this light's share picks the portal.
                let (at, _, _) = nee.sample_continuous(u);
                let du = (at * nee.len() as f32 - k as f32).clamp(0.0, 1.0 - f32::EPSILON / 2.0);
                match self.portals.sample(x, du, uv) {
                    Some((wi, pdf)) => LightSample::Distant { wi, le: e.le(wi), pdf: pdf * pk, delta: false },
                    None => LightSample::Distant { wi: Vec3A::Y, le: Vec3A::ZERO, pdf: 0.0, delta: false },
                }
            }
            Picked::Distant(light, pk, _) => {
                let (wi, le, pdf) = light.sample(uv);
                LightSample::Distant { wi, le, pdf: pdf * pk, delta: light.is_delta() }
            }
            Picked::Punctual(l, pk) => {
                let w = (x - l.position).normalize_or_zero();
                LightSample::Point { p: l.position, intensity: l.intensity_toward(w), pdf: pk }
            }
        }
    }

    /// The light `u` chooses by power with `choice` (either of the two).
    #[inline]
    fn pick<'a>(&'a self, choice: &Distribution1D, u: f32) -> Picked<'a> {
        let (k, pk) = choice.sample(u);
        if let (Some(a), 0) = (&self.area, k) {
            // Reuse u within the group: its offset in the group's share.
            return Picked::Area(a, (u / pk).min(1.0 - f32::EPSILON / 2.0));
        }
        let j = k - usize::from(self.area.is_some());
        match self.distant.get(j) {
            Some(d) => Picked::Distant(d, pk, k),
            None => Picked::Punctual(&self.punctual[j - self.distant.len()], pk),
        }
    }

    /// A photon's start: a light chosen by power, a point and a direction on it,
    /// and the photon's power for one of `n` photons. Triangles emit cosine-weighted
    /// from a point by area. A distant light's photons cross a disc of the bounding
    /// sphere's radius R, centred on the sphere and facing the sampled direction ω,
    /// from outside it (Jensen 2001 §5.1; pbrt-v3 §16.2.2): Φ = L(ω) π R² / (P p(ω) n);
    /// where there are portals they start on them instead (a point uniform over
    /// their area A, the winding's normal n pointing out):
    /// Φ = L(ω) (ω·n) A / (P p(ω) n), so every photon that carries power enters.
    /// A punctual light's photons leave its position in a direction ω of density
    /// p(ω) over its sphere or cone: Φ = I a(ω) / (P p(ω) n).
    /// `u` holds five uniform numbers. Returns origin, direction, power.
    pub fn emit(&self, geometry: &Geometry, materials: &[Material], u: [f32; 5], n: u32) -> (Vec3A, Vec3A, Vec3A) {
        let (uv, st) = (Vec2::new(u[1], u[2]), Vec2::new(u[3], u[4]));
        let (light, pk) = match self.pick(&self.choice, u[0]) {
            Picked::Area(a, u) => {
                let ls = area_sample(a, geometry, materials, u, uv);
                // Φ = Le π A / (P_k N): ls.pdf_area · ratio = P_k / A, and cosine
                // emission has density cos θ / π, so Le cos θ / (p_A p_ω) = π Le / p_A.
                let power = ls.le * (PI / (ls.pdf_area * self.area_emit_ratio * n as f32));
                let dir = to_world(cosine_hemisphere(st), ls.n);
                return (offset_point(ls.p, ls.p_err, ls.n, dir), dir, power);
            }
            Picked::Distant(light, pk, _) => (light, pk),
            Picked::Punctual(l, pk) => {
                let (dir, pdf) = l.sample_emission(st);
                return (l.position, dir, l.intensity_toward(dir) / (pdf * pk * n as f32));
            }
        };
        let (wi, le, pdf) = light.sample(uv);
        let (c, r) = self.sphere;
        if !(pdf > 0.0) {
            return (c, -wi, Vec3A::ZERO);
        }
        if !self.portals.is_empty() {
            let Some((q, normal, area)) = self.portals.point(st) else { return (c, -wi, Vec3A::ZERO) };
            let cos = wi.dot(normal);
            if cos <= 0.0 {
                // A direction from the portal's inside: this photon carries nothing.
                return (q, -wi, Vec3A::ZERO);
            }
            let o = offset_point(q, q.abs() * 1e-6, normal, -wi);
            return (o, -wi, le * (cos * area / (pdf * pk * n as f32)));
        }
        let (a, b) = crate::sampling::basis(wi);
        let (rho, phi) = (r * st.x.sqrt(), 2.0 * PI * st.y);
        let o = c + wi * (1.01 * r) + (a * phi.cos() + b * phi.sin()) * rho;
        (o, -wi, le * (PI * r * r / (pdf * pk * n as f32)))
    }
}

/// A point on an emitting triangle: the triangle by power (u), the point by area (uv).
#[inline]
fn area_sample(a: &AreaLights, geometry: &Geometry, materials: &[Material], u: f32, uv: Vec2) -> AreaSample {
    let (k, _) = a.distribution.sample(u);
    let prim = a.prims[k];
    let v = geometry.vertices(prim);
    let (b0, b1, b2) = uniform_triangle(uv);
    let p = v[0] * b0 + v[1] * b1 + v[2] * b2;
    let uv = geometry.uvs(prim).map(|t| t[0] * b0 + t[1] * b1 + t[2] * b2);
    AreaSample {
        p,
        p_err: interpolation_error(&v, [b0, b1, b2]),
        n: normal_and_area(&v).0,
        le: materials[geometry.material(prim) as usize].emission(uv),
        pdf_area: a.pdf_area[prim as usize],
        prim,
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
    // The punctual lights sampled apart, each with probability 1.
    let mut apart = Vec3A::ZERO;
    for l in scene.lights.punctual_apart() {
        let w = (hit.p - l.position).normalize_or_zero();
        apart += direct_point(scene, hit, n_g, n_s, albedo, ctx, (l.position, l.intensity_toward(w), 1.0));
    }
    apart + chosen_light(scene, hit, n_g, n_s, albedo, ctx, mis)
}

/// [`direct_diffuse`]'s sample of the one light chosen by power.
#[inline]
fn chosen_light(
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
    let ls = match scene.lights.sample(&scene.geometry, &scene.materials, hit.p, u, ctx.sample_2d()) {
        LightSample::Area(ls) => ls,
        LightSample::Distant { wi, le, pdf, delta } => {
            return direct_distant(scene, hit, n_g, n_s, albedo, ctx, mis && !delta, (wi, le, pdf));
        }
        LightSample::Point { p, intensity, pdf } => {
            return direct_point(scene, hit, n_g, n_s, albedo, ctx, (p, intensity, pdf));
        }
    };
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
    lambert_light(albedo, ls.le, cos_s, ls.pdf_area * dist2 / cos_l, mis)
}

/// A light sample's contribution at a Lambertian surface: f Le cos θ_s / p · w,
/// f = albedo/π, p the sample's solid-angle density, w the power heuristic against
/// cosine sampling (or 1 without MIS).
#[inline]
fn lambert_light(albedo: Vec3A, le: Vec3A, cos_s: f32, pdf: f32, mis: bool) -> Vec3A {
    let w = if mis { power_heuristic(pdf, cos_s * FRAC_1_PI) } else { 1.0 };
    albedo * FRAC_1_PI * le * (cos_s * w / pdf)
}

/// [`direct_diffuse`] for a direction `wi` toward a distant light (radiance `le`,
/// solid-angle density `pdf`, the light's choice included): unshadowed when the
/// ray from the hit leaves the scene. Counts the shadow ray.
#[allow(clippy::too_many_arguments)]
#[inline]
fn direct_distant(
    scene: &Scene,
    hit: &Hit,
    n_g: Vec3A,
    n_s: Vec3A,
    albedo: Vec3A,
    ctx: &mut SampleContext,
    mis: bool,
    (wi, le, pdf): (Vec3A, Vec3A, f32),
) -> Vec3A {
    let cos_s = n_s.dot(wi);
    if !(pdf > 0.0) || cos_s <= 0.0 || n_g.dot(wi) <= 0.0 || le == Vec3A::ZERO {
        return Vec3A::ZERO;
    }
    ctx.rays += 1;
    if scene.geometry.occluded(&hit.spawn(wi)) {
        return Vec3A::ZERO;
    }
    lambert_light(albedo, le, cos_s, pdf, mis)
}

/// [`direct_diffuse`] for a punctual light at `p` of intensity `intensity` toward
/// the hit, chosen with probability `pk`: E = I cos θ / d², so
/// L = f I cos θ_s / (d² P), no MIS (no other strategy reaches it). Counts the
/// shadow ray.
#[inline]
fn direct_point(
    scene: &Scene,
    hit: &Hit,
    n_g: Vec3A,
    n_s: Vec3A,
    albedo: Vec3A,
    ctx: &mut SampleContext,
    (p, intensity, pk): (Vec3A, Vec3A, f32),
) -> Vec3A {
    let to = p - hit.p;
    let dist2 = to.length_squared();
    if !(dist2 > 0.0 && pk > 0.0) || intensity == Vec3A::ZERO {
        return Vec3A::ZERO;
    }
    let wi = to / dist2.sqrt();
    let cos_s = n_s.dot(wi);
    if cos_s <= 0.0 || n_g.dot(wi) <= 0.0 {
        return Vec3A::ZERO;
    }
    ctx.rays += 1;
    // The light is a point: nothing to offset at its end.
    if scene.geometry.segment_occluded(hit.p, hit.p_err, n_g, p, Vec3A::ZERO, -wi) {
        return Vec3A::ZERO;
    }
    albedo * FRAC_1_PI * intensity * (cos_s / (dist2 * pk))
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
    let pdf_bsdf = wi.dot(n_s) * FRAC_1_PI;
    let ray = hit.spawn(wi);
    if let Some((prim, t)) = scene.lights.visible_emitter(&scene.geometry, &ray, ctx) {
        let cos_l = -wi.dot(scene.geometry.normal_and_area(prim).0);
        let pdf_light = scene.lights.pdf_area(prim) * t * t / cos_l;
        let ke = scene.materials[scene.geometry.material(prim) as usize].ke;
        return l + albedo * ke * power_heuristic(pdf_bsdf, pdf_light);
    }
    if scene.lights.has_distant() {
        // Only a direction with light costs a ray: whether it leaves the scene.
        let le = scene.lights.distant_mis(ray.origin, wi, pdf_bsdf);
        if le != Vec3A::ZERO {
            ctx.rays += 1;
            if !scene.geometry.occluded(&ray) {
                l += albedo * le;
            }
        }
    }
    l
}
