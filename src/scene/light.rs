//! Area lights: the emitting triangles of the scene.
//!
//! Owns: the list of emitters, the choice of an emitter by power and of a point on it
//! by area, and the densities of those choices (for multiple importance sampling and
//! for photon emission). Must not touch: ray queries, materials other than reading Ke.
//!
//! Each emitter triangle i has power Φᵢ = π Aᵢ Ke,ᵢ (a one-sided Lambertian emitter of
//! radiance Ke emits π·Ke per unit area); it is chosen with probability
//! Pᵢ = lum(Φᵢ)/Σ lum(Φ) and a point on it uniformly, so the area density of a light
//! sample at a point of triangle i is Pᵢ / Aᵢ.

use super::geometry::{Geometry, interpolation_error};
use super::material::Material;
use crate::sampling::{Distribution1D, uniform_triangle};
use glam::{Vec2, Vec3A};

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
    /// The triangle, in BVH order.
    pub prim: u32,
}

/// All emitters of a scene.
#[derive(Clone, Debug)]
pub struct Lights {
    /// Emitting triangles (BVH order).
    prims: Vec<u32>,
    distribution: Distribution1D,
    /// For each triangle of the scene: its area density as a light sample (0 for
    /// non-emitters).
    pdf_area: Vec<f32>,
    /// Total emitted power Σ π Aᵢ Ke,ᵢ (RGB).
    power: Vec3A,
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
        Some(Self { prims, distribution, pdf_area, power })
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
