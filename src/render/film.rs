//! The film: a linear HDR image, how it is accumulated and how it is written.
//!
//! Files keep linear radiance: `.exr` (f32 RGB) and `.hdr` (Radiance RGBE); `.png` is
//! for looking and is tone-mapped (exposure, then the sRGB transfer curve, clipped).
//! Row 0 is the top row. Every file is written atomically ([`crate::output`]).

use crate::error::{Error, Result};
use glam::Vec3A;
use image::{ImageBuffer, Rgb};
use std::path::Path;

/// A linear RGB image, row 0 on top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3A>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, pixels: vec![Vec3A::ZERO; width as usize * height as usize] }
    }

    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3A {
        self.pixels[(y * self.width + x) as usize]
    }

    /// Mean over all pixels.
    pub fn mean(&self) -> Vec3A {
        let sum =
            self.pixels.iter().fold([0.0f64; 3], |a, p| [a[0] + p.x as f64, a[1] + p.y as f64, a[2] + p.z as f64]);
        let n = self.pixels.len().max(1) as f64;
        Vec3A::new((sum[0] / n) as f32, (sum[1] / n) as f32, (sum[2] / n) as f32)
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.pixels.iter().all(|p| p.is_finite())
    }

    /// Reads an image file (EXR, HDR or PNG).
    /// EXR and HDR hold linear values and are read as they are; 8- and 16-bit files
    /// (PNG, …) hold sRGB-encoded values and are decoded to linear
    /// ([`srgb_to_linear`]), so a PNG compares on the same scale as an EXR.
    pub fn load(path: &Path) -> Result<Self> {
        // The decoder's message already carries its causes: one error, said once.
        let img = image::open(path).map_err(|e| Error::file(path, format!("cannot read image: {e}")))?;
        let encoded = !matches!(img, image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_));
        let rgb = img.to_rgb32f();
        let (width, height) = rgb.dimensions();
        let decode = |v: f32| if encoded { srgb_to_linear(v) } else { v };
        let pixels = rgb.pixels().map(|p| Vec3A::new(decode(p[0]), decode(p[1]), decode(p[2]))).collect();
        Ok(Self { width, height, pixels })
    }

    /// Writes the image, the format chosen by the file extension (`.exr`, `.hdr`,
    /// `.png`); `exposure` (in stops) applies to PNG only.
    pub fn save(&self, path: &Path, exposure: f32) -> Result<()> {
        if !self.is_finite() {
            return Err(Error::file(path, "refusing to write an image with NaN or infinite values"));
        }
        let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
        let bytes = match ext.as_str() {
            "exr" => self.encode_exr(),
            "hdr" => self.encode_hdr(),
            "png" => self.encode_png(exposure),
            _ => return Err(Error::file(path, "unknown image format (use .exr, .hdr or .png)")),
        };
        let bytes = bytes.map_err(|e| Error::file(path, format!("cannot encode the image: {e}")))?;
        crate::output::write_atomic(path, &bytes)
    }

    fn encode_exr(&self) -> Result<Vec<u8>, String> {
        let buf: ImageBuffer<Rgb<f32>, Vec<f32>> =
            ImageBuffer::from_raw(self.width, self.height, self.pixels.iter().flat_map(|p| [p.x, p.y, p.z]).collect())
                .ok_or("image size")?;
        let mut out = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb32F(buf)
            .write_to(&mut out, image::ImageFormat::OpenExr)
            .map_err(|e| e.to_string())?;
        Ok(out.into_inner())
    }

    fn encode_hdr(&self) -> Result<Vec<u8>, String> {
        let px: Vec<Rgb<f32>> = self.pixels.iter().map(|p| Rgb([p.x.max(0.0), p.y.max(0.0), p.z.max(0.0)])).collect();
        let mut out = Vec::new();
        image::codecs::hdr::HdrEncoder::new(&mut out)
            .encode(&px, self.width as usize, self.height as usize)
            .map_err(|e| e.to_string())?;
        Ok(out)
    }

    /// The tone-mapped 8-bit sRGB pixels (exposure in stops, then the sRGB curve).
    pub fn to_srgb8(&self, exposure: f32) -> Vec<u8> {
        let scale = 2f32.powf(exposure);
        self.pixels
            .iter()
            .flat_map(|p| (*p * scale).to_array().map(|c| (linear_to_srgb(c) * 255.0 + 0.5) as u8))
            .collect()
    }

    fn encode_png(&self, exposure: f32) -> Result<Vec<u8>, String> {
        let buf: ImageBuffer<Rgb<u8>, Vec<u8>> =
            ImageBuffer::from_raw(self.width, self.height, self.to_srgb8(exposure)).ok_or("image size")?;
        let mut out = std::io::Cursor::new(Vec::new());
        buf.write_to(&mut out, image::ImageFormat::Png).map_err(|e| e.to_string())?;
        Ok(out.into_inner())
    }
}

/// The sRGB decoding curve (IEC 61966-2-1), the inverse of [`linear_to_srgb`]:
/// c/12.92 up to 0.04045, ((c + 0.055)/1.055)^2.4 above.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// The sRGB transfer curve (IEC 61966-2-1), input clipped to [0, 1].
#[inline]
pub fn linear_to_srgb(c: f32) -> f32 {
    // NaN is black; +∞ (an extreme exposure) saturates like any value above 1.
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_is_read_back_through_the_srgb_curve() {
        for c in [0.0f32, 0.002, 0.01, 0.18, 0.5, 1.0] {
            assert!((srgb_to_linear(linear_to_srgb(c)) - c).abs() < 1e-5, "{c}");
        }
        let dir = std::env::temp_dir().join(format!("icpreview-film-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut img = Image::new(2, 1);
        img.pixels = vec![Vec3A::splat(0.18), Vec3A::splat(0.5)];
        img.save(&dir.join("a.png"), 0.0).unwrap();
        let back = Image::load(&dir.join("a.png")).unwrap();
        // 8 bits of sRGB: under 1 % of the value at mid-grey.
        for (a, b) in back.pixels.iter().zip(&img.pixels) {
            assert!(((*a - *b).abs() / *b).max_element() < 0.01, "{a} vs {b}");
        }
    }

    #[test]
    fn exr_and_hdr_round_trip_linear_values() {
        let dir = std::env::temp_dir().join(format!("icpreview-film-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut img = Image::new(3, 2);
        img.pixels[0] = Vec3A::new(18.62, 14.08, 6.79);
        img.pixels[4] = Vec3A::new(0.001, 0.5, 2.0);
        img.save(&dir.join("a.exr"), 0.0).unwrap();
        let back = Image::load(&dir.join("a.exr")).unwrap();
        assert_eq!(back, img, "EXR keeps f32 exactly, row 0 on top");
        img.save(&dir.join("a.hdr"), 0.0).unwrap();
        let back = Image::load(&dir.join("a.hdr")).unwrap();
        // RGBE keeps an 8-bit mantissa per channel relative to the largest channel:
        // relative error ≤ 2⁻⁸ of the pixel's maximum.
        for (a, b) in back.pixels.iter().zip(&img.pixels) {
            assert!((*a - *b).abs().max_element() <= b.max_element() / 128.0 + 1e-6, "{a} vs {b}");
        }
        let mut bad = img.clone();
        bad.pixels[1].x = f32::NAN;
        assert!(bad.save(&dir.join("b.exr"), 0.0).is_err());
        assert!(!dir.join("b.exr").exists());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn srgb_curve_endpoints() {
        assert_eq!(linear_to_srgb(0.0), 0.0);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
        assert!((linear_to_srgb(0.214) - 0.5).abs() < 2e-3);
        assert_eq!(linear_to_srgb(f32::NAN), 0.0);
    }
}
