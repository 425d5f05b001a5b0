//! Materials: only what the scenes need.
//!
//! - Lambertian diffuse, f = Kd/π, `Kd` optionally textured by `map_Kd`;
//! - ideal mirror (`illum 3`), reflectance 1, no Fresnel;
//! - ideal dielectric (`illum 7`, index `Ni`), exact unpolarised Fresnel, no
//!   absorption;
//! - any material with non-zero `Ke` is also a one-sided emitter of radiance Ke
//!   (front = the side its winding faces), optionally textured (glTF's
//!   `emissiveTexture`, sRGB), and still reflects with its Kd.
//!
//! Every other `illum` model is shaded as Lambertian with its `Kd` (specular
//! highlights `Ks` are ignored).
//!
//! A material may also carry a shading-normal map (`norm` or `bump`, see
//! [`super::surface_map`]) and a displacement map (`disp`, see [`super::displace`]).
//! Those maps are data (linear, not sRGB), decoded once at load; the colour map
//! `map_Kd` is sRGB, decoded by [`Texture::from_srgb8`].

use super::displace::Displacement;
use super::surface_map::SurfaceMap;
use super::texture::Texture;
use glam::{Vec2, Vec3A};
use std::sync::Arc;

/// How light scatters at a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    Diffuse,
    Mirror,
    Glass { ior: f32 },
}

/// A surface material.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub bsdf: Bsdf,
    /// Diffuse albedo (linear RGB), each channel in [0, 1].
    pub kd: Vec3A,
    pub kd_map: Option<Arc<Texture>>,
    /// Emitted radiance (linear RGB), zero for non-emitters; the emission
    /// texture's factor where there is one.
    pub ke: Vec3A,
    /// An emission texture (sRGB), multiplying `ke`.
    pub ke_map: Option<Arc<Texture>>,
    /// A tangent-space normal map or a height bump map (`norm`, `bump`).
    pub surface_map: Option<SurfaceMap>,
    /// A displacement map (`disp`), applied to the mesh at load.
    pub displacement: Option<Displacement>,
}

impl Material {
    /// The grey Lambertian material used for faces without a material.
    pub fn default_diffuse() -> Self {
        Self {
            name: "default".into(),
            bsdf: Bsdf::Diffuse,
            kd: Vec3A::splat(0.8),
            kd_map: None,
            ke: Vec3A::ZERO,
            ke_map: None,
            surface_map: None,
            displacement: None,
        }
    }

    /// Diffuse albedo at texture coordinate `uv` (Kd × map_Kd where a map is given).
    #[inline]
    pub fn albedo(&self, uv: Option<Vec2>) -> Vec3A {
        match (&self.kd_map, uv) {
            (Some(map), Some(uv)) => self.kd * map.sample(uv),
            _ => self.kd,
        }
    }

    /// Emitted radiance at texture coordinate `uv` (Ke × the emission texture where
    /// one is given).
    #[inline]
    pub fn emission(&self, uv: Option<Vec2>) -> Vec3A {
        match (&self.ke_map, uv) {
            (Some(map), Some(uv)) => self.ke * map.sample(uv),
            _ => self.ke,
        }
    }

    /// Whether the material emits light.
    #[inline]
    pub fn is_emitter(&self) -> bool {
        self.ke.max_element() > 0.0
    }
}
