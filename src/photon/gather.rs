//! Final gathering (Jensen 2001, §9.3): the irradiance at a diffuse point from a
//! stratified hemisphere of gather rays whose radiance comes from the global photon
//! map. A reusable unit: the per-pixel photon integrator calls it, and the
//! irradiance cache creates its records from it (it needs each cell's radiance and
//! hit distance for gradients and the record radius).
//!
//! Stratification (M × N cells of equal projected solid angle):
//! θ_j = asin √((j + ξ)/M), φ_k = 2π (k + ξ′)/N, and E ≈ π/(MN) Σ_jk L_jk.
//!
//! Photon-guided importance sampling (Jensen 1995): the photons near x say through
//! which cells the flux arrives. Every cell keeps at least one ray; the extra rays
//! of the budget go to cells in proportion to their photon flux (mixed half and half
//! with a uniform share, so no cell the photons missed is starved). Each cell's
//! radiance is the mean of its own rays, so the estimate stays unbiased and the cell
//! structure (that gradients need) is unchanged; only the variance moves.

use super::PhotonMaps;
use crate::sampling::{Rng, SampleContext, basis, cosine_hemisphere, power_heuristic, to_world};
use crate::scene::bsdf::{facing_normals, scatter_specular};
use crate::scene::light::direct_diffuse;
use crate::scene::{Hit, Scene};
use glam::Vec3A;
use serde::{Deserialize, Serialize};
use std::f32::consts::{FRAC_1_PI, PI};

/// One cell of the gather hemisphere.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cell {
    /// Mean radiance of the cell's rays.
    pub l: Vec3A,
    /// Distance to the first surface hit along the cell's first ray (∞ on escape).
    pub dist: f32,
    /// The cell's first ray direction (world space, unit).
    pub dir: Vec3A,
    /// Unit normal of the surface the first ray hit, facing the ray (zero on escape).
    pub hit_n: Vec3A,
    /// Rays spent in the cell.
    pub rays: u32,
}

/// The result of one final gather.
#[derive(Clone, Debug, Default)]
pub struct Gather {
    /// Irradiance E = π/(MN) Σ L_jk.
    pub e: Vec3A,
    /// Cells, row-major: index j·N + k (j over θ, k over φ).
    pub cells: Vec<Cell>,
    pub m: usize,
    pub n: usize,
    /// Rays traced (gather rays and their specular continuations).
    pub rays: u64,
}

/// Final-gather parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FinalGather {
    /// Cells along θ.
    pub m: usize,
    /// Cells along φ.
    pub n: usize,
    /// Total gather rays (≥ m·n); with guiding, the extra rays follow the photons.
    pub rays: usize,
    pub guided: bool,
    /// Specular bounces a gather ray may take before it gives up.
    pub max_specular: u32,
    /// Where a gather ray's radiance comes from.
    pub radiance: GatherRadiance,
}

/// Where a gather ray's radiance comes from: how far from the gathering point the
/// global photon map is read (scene file `gather_radiance`, CLI `--gather-radiance`).
///
/// The map's density estimate is biased (k-nearest discs that grow wide in a large
/// scene lose energy at boundaries, corners and thin geometry: read at the gather
/// ray's hit it darkens real interiors, `docs/defaults.md#gather-radiance`). Each
/// diffuse bounce before the lookup multiplies that bias by an albedo and blurs it
/// over a hemisphere, so reading the map later leaves less of it (Jensen 2001, §9.3:
/// the map serves the secondary bounces).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum GatherRadiance {
    /// The map at the gather ray's first diffuse hit y: L(y) = ρ/π · E_map(y).
    Map,
    /// A secondary final gather of one ray: at y, direct light by light sampling plus
    /// one cosine-sampled bounce that reads the map at its hit z
    /// (L(y) = L_direct(y) + ρ(y) · L_map(z), MIS between them for emitters).
    Secondary,
    /// As `map` for long gather rays; a ray shorter than [`SHORT_RAY`] photon radii
    /// continues as `secondary` (YafaRay's `fg_min_pathlen`, LuxCore's usage
    /// threshold: near corners the map's disc is wider than the ray is long).
    Short,
    /// No map at all: the path continues from y by path tracing with next-event
    /// estimation and MIS, as the reference path tracer does (unbiased).
    #[default]
    Path,
}

impl GatherRadiance {
    pub const ALL: &'static [GatherRadiance] =
        &[GatherRadiance::Map, GatherRadiance::Secondary, GatherRadiance::Short, GatherRadiance::Path];

    pub fn name(self) -> &'static str {
        match self {
            GatherRadiance::Map => "map",
            GatherRadiance::Secondary => "secondary",
            GatherRadiance::Short => "short",
            GatherRadiance::Path => "path",
        }
    }

    /// Whether gathers read the map's radiance (and so need its precomputed
    /// irradiance); `path` reads only the photons' directions, for guiding.
    pub fn reads_map(self) -> bool {
        self != GatherRadiance::Path
    }

    /// The diffuse vertex of the continuation (1 = the gather ray's hit) whose
    /// outgoing radiance the map supplies; None: never (path tracing).
    fn map_vertex(self, short: bool) -> Option<u32> {
        match self {
            GatherRadiance::Map => Some(1),
            GatherRadiance::Secondary => Some(2),
            GatherRadiance::Short => Some(if short { 2 } else { 1 }),
            GatherRadiance::Path => None,
        }
    }
}

/// The indirect irradiance already known at a diffuse point of a gather path: the
/// irradiance cache's records, read where they are valid (Ward, Rubinstein & Clear
/// 1988: Radiance's ambient bounces read the one cache they fill). A path that
/// reaches such a point ends there with L = L_direct + L_caustic + ρ/π · E_known
/// (so the caustic map must hold the scene's caustics: see
/// [`PhotonMaps::caustics_mapped`]). The trait
/// keeps the photon module below the cache (the irradiance module implements it).
pub trait BounceCache: Sync {
    /// Indirect irradiance at the hit (geometric normal `n_g`, shading normal `n_s`,
    /// both facing the arriving ray), or None where nothing valid is known.
    fn indirect(&self, hit: &Hit, n_g: Vec3A, n_s: Vec3A) -> Option<Vec3A>;
}

impl<B: BounceCache> BounceCache for Option<B> {
    #[inline]
    fn indirect(&self, hit: &Hit, n_g: Vec3A, n_s: Vec3A) -> Option<Vec3A> {
        self.as_ref().and_then(|b| b.indirect(hit, n_g, n_s))
    }
}

/// Nothing is known: every gather path is traced to its end.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoBounceCache;

impl BounceCache for NoBounceCache {
    #[inline]
    fn indirect(&self, _: &Hit, _: Vec3A, _: Vec3A) -> Option<Vec3A> {
        None
    }
}

/// A gather ray shorter than this many photon-search radii (the density estimate's
/// radius at the nearest precomputed point) counts as short for
/// [`GatherRadiance::Short`]: there the map's disc spans more than the ray's length,
/// across the corner the ray came from.
pub const SHORT_RAY: f32 = 2.0;

impl FinalGather {
    /// M × N cells for about `rays` rays, with N ≈ π M as in Jensen's hemisphere
    /// (cells roughly square in solid angle): M = round(√(rays/π)). Radiance from
    /// the map at the first hit ([`GatherRadiance::Map`]); set `radiance` for others.
    pub fn with_rays(rays: usize, guided: bool) -> Self {
        let rays = rays.max(1);
        let m = ((rays as f32 / PI).sqrt().round() as usize).max(1);
        let n = (rays / m).max(1);
        Self { m, n, rays: rays.max(m * n), guided, max_specular: 8, radiance: GatherRadiance::Map }
    }

    /// Cell index of a local direction (z = normal) in this M × N layout.
    #[inline]
    pub fn cell_of(&self, local: Vec3A) -> usize {
        let sin2 = (1.0 - local.z * local.z).clamp(0.0, 1.0);
        let j = ((sin2 * self.m as f32) as usize).min(self.m - 1);
        let phi = local.y.atan2(local.x).rem_euclid(2.0 * PI);
        let k = ((phi / (2.0 * PI) * self.n as f32) as usize).min(self.n - 1);
        j * self.n + k
    }

    /// Rays per cell: one each, the rest by photon flux when guided (largest
    /// remainder rounding, so the total is exact), uniformly otherwise.
    fn allocation(&self, maps: &PhotonMaps, x: Vec3A, n: Vec3A) -> Vec<u32> {
        let cells = self.m * self.n;
        let extra = self.rays.saturating_sub(cells);
        let mut share = vec![1.0 / cells as f32; cells];
        if self.guided && extra > 0 {
            let (photons, _) = maps.global.nearest(x, n, maps.settings.k_nearest as usize, maps.max_radius);
            let (t, b) = basis(n);
            let mut flux = vec![0.0f32; cells];
            let mut total = 0.0;
            for p in photons {
                let local = Vec3A::new(p.wi.dot(t), p.wi.dot(b), p.wi.dot(n));
                if local.z > 0.0 {
                    let f = crate::scene::luminance(p.power).max(0.0);
                    flux[self.cell_of(local)] += f;
                    total += f;
                }
            }
            if total > 0.0 {
                for (s, f) in share.iter_mut().zip(&flux) {
                    *s = 0.5 / cells as f32 + 0.5 * f / total;
                }
            }
        }
        let want: Vec<f32> = share.iter().map(|s| s * extra as f32).collect();
        let mut alloc: Vec<u32> = want.iter().map(|w| 1 + *w as u32).collect();
        let given: usize = alloc.iter().map(|a| *a as usize - 1).sum();
        let mut order: Vec<usize> = (0..cells).collect();
        order.sort_by(|&a, &b| (want[b] - want[b].floor()).total_cmp(&(want[a] - want[a].floor())));
        for &i in order.iter().take(extra.saturating_sub(given)) {
            alloc[i] += 1;
        }
        alloc
    }

    /// Gathers irradiance at x (normal n facing the hemisphere to gather; `p_err` the
    /// point's error bound for ray offsets), radiance from the global photon map.
    pub fn gather(&self, scene: &Scene, maps: &PhotonMaps, x: Vec3A, p_err: Vec3A, n: Vec3A, rng: &mut Rng) -> Gather {
        self.gather_reading(scene, maps, &NoBounceCache, x, p_err, n, rng)
    }

    /// [`FinalGather::gather`] whose paths end where `known` has the indirect
    /// irradiance (used with [`GatherRadiance::Path`]; the map modes end at the map).
    #[expect(
        clippy::too_many_arguments,
        reason = "the gather's inputs: scene, maps, cache, point, bound, normal, stream"
    )]
    pub fn gather_reading<B: BounceCache>(
        &self,
        scene: &Scene,
        maps: &PhotonMaps,
        known: &B,
        x: Vec3A,
        p_err: Vec3A,
        n: Vec3A,
        rng: &mut Rng,
    ) -> Gather {
        let alloc = self.allocation(maps, x, n);
        self.gather_with(&alloc, x, p_err, n, rng, |o, dir, rng| self.trace(scene, maps, known, o, dir, rng))
    }

    /// The stratified gather with any radiance oracle: `trace(origin, dir, rng)`
    /// returns (radiance, first-hit distance, first-hit normal facing the ray, rays).
    /// `alloc` gives the rays per cell (see [`FinalGather::uniform_allocation`]).
    /// Tests use it with analytic scenes; the cache's gradients only see the cells.
    pub fn gather_with<F>(&self, alloc: &[u32], x: Vec3A, p_err: Vec3A, n: Vec3A, rng: &mut Rng, mut trace: F) -> Gather
    where
        F: FnMut(Vec3A, Vec3A, &mut Rng) -> (Vec3A, f32, Vec3A, u64),
    {
        let (t, b) = basis(n);
        let mut cells = vec![Cell::default(); self.m * self.n];
        let mut rays = 0u64;
        let mut e = Vec3A::ZERO;
        for j in 0..self.m {
            for k in 0..self.n {
                let c = j * self.n + k;
                let count = alloc[c].max(1);
                let mut sum = Vec3A::ZERO;
                for s in 0..count {
                    let u = rng.uniform2();
                    // θ_j = asin √((j+ξ)/M), φ_k = 2π(k+ξ′)/N.
                    let sin2 = (j as f32 + u.x) / self.m as f32;
                    let (sin_t, cos_t) = (sin2.sqrt(), (1.0 - sin2).max(0.0).sqrt());
                    let phi = 2.0 * PI * (k as f32 + u.y) / self.n as f32;
                    let dir = (t * (sin_t * phi.cos()) + b * (sin_t * phi.sin()) + n * cos_t).normalize();
                    let o = crate::scene::geometry::offset_point(x, p_err, n, dir);
                    let (l, dist, hit_n, r) = trace(o, dir, rng);
                    rays += r;
                    sum += l;
                    if s == 0 {
                        cells[c].dist = dist;
                        cells[c].dir = dir;
                        cells[c].hit_n = hit_n;
                    }
                }
                cells[c].l = sum / count as f32;
                cells[c].rays = count;
                e += cells[c].l;
            }
        }
        Gather { e: e * (PI / (self.m * self.n) as f32), cells, m: self.m, n: self.n, rays }
    }

    /// One ray per cell plus the extra rays spread evenly.
    pub fn uniform_allocation(&self) -> Vec<u32> {
        let cells = self.m * self.n;
        let extra = self.rays.saturating_sub(cells);
        (0..cells).map(|c| 1 + (extra / cells + usize::from(c < extra % cells)) as u32).collect()
    }

    /// Radiance along one gather ray, emission excluded (direct light and caustics
    /// are computed separately): through mirrors and glass to the first diffuse
    /// surface y, then as [`GatherRadiance`] says. Returns (radiance, first-hit
    /// distance, first-hit normal, rays).
    fn trace<B: BounceCache>(
        &self,
        scene: &Scene,
        maps: &PhotonMaps,
        known: &B,
        o: Vec3A,
        dir: Vec3A,
        rng: &mut Rng,
    ) -> (Vec3A, f32, Vec3A, u64) {
        let mut ray = obvhs::ray::Ray::new(o, dir, 0.0, f32::INFINITY);
        let mut first = f32::INFINITY;
        let mut first_n = Vec3A::ZERO;
        let mut weight = Vec3A::ONE;
        let mut rays = 0;
        for bounce in 0..=self.max_specular {
            rays += 1;
            let Some(hit) = scene.geometry.intersect(&ray) else { break };
            if bounce == 0 {
                first = hit.t;
                first_n = if hit.ng.dot(ray.direction) < 0.0 { hit.ng } else { -hit.ng };
            }
            let d = ray.direction;
            let mat = scene.material(&hit);
            let Some((wo, scale)) = scatter_specular(mat.bsdf, &hit, d, rng) else {
                let short = self.radiance == GatherRadiance::Short && {
                    let n_g = facing_normals(&hit, d).0;
                    maps.irradiance.nearest(hit.p, n_g, maps.max_radius).is_some_and(|q| first < SHORT_RAY * q.r)
                };
                let (l, r) = continue_path(scene, maps, known, &hit, d, self.radiance.map_vertex(short), rng);
                return (weight * l, first, first_n, rays + r);
            };
            weight *= scale;
            ray = hit.spawn(wo);
        }
        (Vec3A::ZERO, first, first_n, rays)
    }
}

/// Bounces of a continuation after which Russian roulette starts.
const RR_DEPTH: u32 = 2;
/// Hard cap on a continuation's bounces.
const MAX_DEPTH: u32 = 256;

/// Radiance leaving the diffuse hit y (reached along `d`) back along −d, y's own
/// emission excluded, by path tracing as the reference path tracer does: at each
/// diffuse vertex one light sample and one cosine-sampled continuation, the emitter a
/// continuation hits weighted by the power heuristic (Veach 1997); Russian roulette
/// after [`RR_DEPTH`] bounces. At diffuse vertex `map_at` (1 = y) the path ends with
/// the map's estimate of that vertex's whole outgoing radiance, L = ρ/π · E_map.
/// At a diffuse vertex where `known` holds the indirect irradiance E_known, the path
/// ends with L = L_direct + L_caustic + ρ/π · E_known (the light sample then carries
/// all of the direct light: there is no continuation to share it with; the caustic
/// comes from the caustic map, as at the camera's first hit).
/// Returns the radiance and the rays traced (a map lookup's visibility test counts).
fn continue_path<B: BounceCache>(
    scene: &Scene,
    maps: &PhotonMaps,
    known: &B,
    y: &Hit,
    d: Vec3A,
    map_at: Option<u32>,
    rng: &mut Rng,
) -> (Vec3A, u64) {
    let mut ctx = SampleContext::new(std::mem::replace(rng, Rng::new(0, 0, 0)));
    let mut l = Vec3A::ZERO;
    let mut beta = Vec3A::ONE;
    let mut hit = *y;
    let mut d = d;
    let mut vertex = 1;
    for depth in 0..MAX_DEPTH {
        let mat = scene.material(&hit);
        let mut pdf_bsdf = None;
        let wi = if let Some((wo, scale)) = scatter_specular(mat.bsdf, &hit, d, &mut ctx.rng) {
            beta *= scale;
            wo
        } else {
            let (n_g, n_s) = facing_normals(&hit, d);
            let albedo = mat.albedo(hit.uv);
            if map_at == Some(vertex) {
                ctx.rays += 1;
                l += beta * maps.global_radiance(scene, hit.p, hit.p_err, n_g, albedo);
                break;
            }
            if let Some(e) = known.indirect(&hit, n_g, n_s) {
                let direct = direct_diffuse(scene, &hit, n_g, n_s, albedo, &mut ctx, false);
                let caustic = maps.caustic_radiance(hit.p, n_g, albedo);
                l += beta * (direct + caustic + albedo * FRAC_1_PI * e);
                break;
            }
            l += beta * direct_diffuse(scene, &hit, n_g, n_s, albedo, &mut ctx, true);
            let wi = to_world(cosine_hemisphere(ctx.rng.uniform2()), n_s);
            if wi.dot(n_g) <= 0.0 {
                break;
            }
            // f cos θ / p = albedo.
            beta *= albedo;
            vertex += 1;
            pdf_bsdf = Some(wi.dot(n_s) * FRAC_1_PI);
            wi
        };
        if depth >= RR_DEPTH {
            let q = beta.max_element().min(0.95);
            if !(ctx.rng.uniform() < q) {
                break;
            }
            beta /= q;
        }
        let ray = hit.spawn(wi);
        ctx.rays += 1;
        let Some(next) = scene.geometry.intersect(&ray) else {
            // Leaving the scene: the distant lights, shared with the last diffuse
            // vertex's light sample as emitters are.
            if scene.lights.has_distant() {
                let le = match pdf_bsdf {
                    Some(p) => scene.lights.distant_mis(ray.origin, wi, p),
                    None => scene.lights.distant_le(wi),
                };
                l += beta * le;
            }
            break;
        };
        let m = scene.material(&next);
        if next.front && m.is_emitter() {
            // Emission after a diffuse bounce is shared with that vertex's light
            // sample (MIS); after a specular one it has no other estimator.
            let w = pdf_bsdf.map_or(1.0, |p| {
                let cos_l = -wi.dot(next.ng);
                power_heuristic(p, scene.lights.pdf_area(next.prim) * next.t * next.t / cos_l)
            });
            l += beta * m.emission(next.uv) * w;
        }
        hit = next;
        d = wi;
    }
    *rng = ctx.rng;
    (l, ctx.rays)
}
