//! Textures: images sampled over a surface's texture coordinates, and the sRGB
//! decoding curve.
//!
//! Owns: a linear-RGB texel grid, its bilinear wrap-around lookup, and the decoding
//! of 8-bit sRGB texels to linear values ([`srgb_to_linear`], also what the film
//! decodes PNG files with). Colour maps (`map_Kd`) are sRGB-encoded and decoded at
//! load; normal, bump and displacement maps are data, read as linear values. Must not
//! touch: what a texel means (materials, surface maps and displacement decide).

use glam::{Vec2, Vec3A};

/// A linear-RGB texture sampled with wrap-around and bilinear filtering.
#[derive(Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// Linear RGB texels, row 0 at the top of the image (v = 1).
    pub texels: Vec<Vec3A>,
}

impl Texture {
    /// Converts 8-bit sRGB texels to linear RGB ([`srgb_to_linear`]).
    pub fn from_srgb8(width: u32, height: u32, rgb: &[u8]) -> Self {
        let lut: Vec<f32> = (0..256).map(|i| srgb_to_linear(i as f32 / 255.0)).collect();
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

    /// The mean texel.
    pub fn mean(&self) -> Vec3A {
        self.texels.iter().copied().sum::<Vec3A>() / self.texels.len().max(1) as f32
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

/// The sRGB decoding curve (IEC 61966-2-1), from an encoded value c ∈ [0, 1] to a
/// linear one: c/12.92 up to 0.04045, ((c + 0.055)/1.055)^2.4 above. The inverse of
/// the encoding curve the film writes PNG files with.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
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
