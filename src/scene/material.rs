//! Materials: only what the scenes need.
//!
//! - Lambertian diffuse, f = Kd/π, `Kd` optionally textured by `map_Kd`;
//! - ideal mirror (`illum 3`), reflectance 1, no Fresnel;
//! - ideal dielectric (`illum 7`, index `Ni`), exact unpolarised Fresnel, no
//!   absorption;
//! - any material with non-zero `Ke` is also a one-sided emitter of radiance Ke
//!   (front = the side its winding faces), and still reflects with its Kd.
//!
//! Every other `illum` model is shaded as Lambertian with its `Kd` (specular
//! highlights `Ks` are ignored).
//!
//! A material may also carry a shading-normal map (`norm` or `bump`, see
//! [`super::surface_map`]) and a displacement map (`disp`, see [`super::displace`]).
//! Those maps are data (linear, not sRGB), decoded once at load.

use glam::{Vec2, Vec3A};
use std::sync::Arc;

/// How light scatters at a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    Diffuse,
    Mirror,
    Glass { ior: f32 },
}

/// A linear-RGB texture sampled with wrap-around and bilinear filtering.
#[derive(Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Linear RGB texels, row 0 at the top of the image (v = 1).
    pub texels: Vec<Vec3A>,
}

impl Texture {
    /// Converts 8-bit sRGB texels to linear RGB (IEC 61966-2-1 transfer curve).
    pub fn from_srgb8(width: u32, height: u32, rgb: &[u8]) -> Self {
        let lut: Vec<f32> = (0..256)
            .map(|i| {
                let c = i as f32 / 255.0;
                if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
            })
            .collect();
        let texels = rgb
            .chunks_exact(3)
            .map(|p| Vec3A::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]))
            .collect();
        Self { width, height, texels }
    }

    /// A texture of linear values (a normal or height map: data, not colour).
    pub fn from_linear(width: u32, height: u32, texels: Vec<Vec3A>) -> Self {
        assert_eq!(texels.len(), width as usize * height as usize, "one texel per pixel");
        Self { width, height, texels }
    }

    /// Bilinear lookup at texture coordinate `uv` (OBJ convention: v = 0 at the bottom).
    pub fn sample(&self, uv: Vec2) -> Vec3A {
        let x = uv.x.rem_euclid(1.0) * self.width as f32 - 0.5;
        let y = (1.0 - uv.y.rem_euclid(1.0)) * self.height as f32 - 0.5;
        let x0 = x.floor();
        let y0 = y.floor();
        let fx = x - x0;
        let fy = y - y0;
        let texel = |xi: f32, yi: f32| {
            let xi = (xi as i64).rem_euclid(self.width as i64) as usize;
            let yi = (yi as i64).rem_euclid(self.height as i64) as usize;
            self.texels[yi * self.width as usize + xi]
        };
        let top = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1.0, y0) * fx;
        let bottom = texel(x0, y0 + 1.0) * (1.0 - fx) + texel(x0 + 1.0, y0 + 1.0) * fx;
        let c = top * (1.0 - fy) + bottom * fy;
        if c.is_finite() { c } else { Vec3A::ZERO }
    }
}

/// A surface material.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub bsdf: Bsdf,
    /// Diffuse albedo (linear RGB), each channel in [0, 1].
    pub kd: Vec3A,
    pub kd_map: Option<Arc<Texture>>,
    /// Emitted radiance (linear RGB), zero for non-emitters.
    pub ke: Vec3A,
    /// A tangent-space normal map or a height bump map (`norm`, `bump`).
    pub surface_map: Option<super::surface_map::SurfaceMap>,
    /// A displacement map (`disp`), applied to the mesh at load.
    pub displacement: Option<super::displace::Displacement>,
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

    /// Whether the material emits light.
    #[inline]
    pub fn is_emitter(&self) -> bool {
        self.ke.max_element() > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_texture_is_linearised() {
        let t = Texture::from_srgb8(1, 1, &[255, 188, 0]);
        let c = t.sample(Vec2::new(0.3, 0.7));
        assert!((c.x - 1.0).abs() < 1e-6);
        assert!((c.y - 0.5).abs() < 5e-3, "sRGB 188 ≈ linear 0.5, got {}", c.y);
        assert_eq!(c.z, 0.0);
    }
}
