//! The film: a linear HDR image, how it is accumulated and how it is written.
//!
//! Files keep linear radiance: `.exr` (f32 RGB) and `.hdr` (Radiance RGBE); `.png` is
//! for looking and is tone-mapped (exposure, then the sRGB transfer curve, clipped).
//! Row 0 is the top row. Every file is written atomically ([`crate::output`]).

use crate::error::{Error, Result};
use crate::scene::texture::srgb_to_linear;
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

    /// The tone-mapped 8-bit sRGB pixels (exposure in stops, then the sRGB curve,
    /// encoded by [`srgb8`]).
    pub fn to_srgb8(&self, exposure: f32) -> Vec<u8> {
        let scale = 2f32.powf(exposure);
        self.pixels.iter().flat_map(|p| (*p * scale).to_array().map(srgb8)).collect()
    }

    fn encode_png(&self, exposure: f32) -> Result<Vec<u8>, String> {
        let buf: ImageBuffer<Rgb<u8>, Vec<u8>> =
            ImageBuffer::from_raw(self.width, self.height, self.to_srgb8(exposure)).ok_or("image size")?;
        let mut out = std::io::Cursor::new(Vec::new());
        buf.write_to(&mut out, image::ImageFormat::Png).map_err(|e| e.to_string())?;
        Ok(out.into_inner())
    }
}

/// The 8-bit sRGB code of a linear value: ⌊255 · [`linear_to_srgb`](c) + ½⌋, found
/// by table instead of a power per channel, since the window re-encodes every new
/// image (three channels a pixel; the times: `docs/defaults.md#srgb-table`). Code k
/// begins at the linear value t_k = srgb_to_linear((k − ½)/255). The table maps the
/// top bits of c (its exponent and 7 mantissa bits, c ≥ 2⁻¹³) to the code at the
/// start of that bucket; a bucket spans a relative width of 2⁻⁷ = 0.78 %, less than
/// the relative gap between consecutive t_k (0.89 % at c = 1, more below), so it
/// holds at most one t_k and one comparison with the next threshold finishes.
/// Below 2⁻¹³ the code is 0 (t_1 = 1.52e-4). Agrees with the formula except within
/// rounding of a threshold, and there by one code (the test below checks both).
#[inline]
pub fn srgb8(c: f32) -> u8 {
    let t = srgb8_table();
    // NaN fails both comparisons and is black, as in `linear_to_srgb`.
    if !(c >= SRGB8_LOW) {
        return 0;
    }
    if c >= 1.0 {
        return 255;
    }
    let code = t.bucket[((c.to_bits() - SRGB8_LOW.to_bits()) >> 16) as usize];
    code + u8::from(c >= t.threshold[code as usize + 1])
}

/// 2⁻¹³: below it every value encodes to 0.
const SRGB8_LOW: f32 = 1.0 / 8192.0;

/// [`srgb8`]'s tables: the thresholds t_k (t_0 = 0, t_256 = ∞) and the code at the
/// start of each bucket of [2⁻¹³, 1).
struct Srgb8Table {
    threshold: [f32; 257],
    bucket: Vec<u8>,
}

fn srgb8_table() -> &'static Srgb8Table {
    static TABLE: std::sync::OnceLock<Srgb8Table> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut threshold = [f32::INFINITY; 257];
        threshold[0] = 0.0;
        for (k, t) in threshold.iter_mut().enumerate().take(256).skip(1) {
            *t = srgb_to_linear((k as f32 - 0.5) / 255.0);
        }
        let buckets = ((1.0f32.to_bits() - SRGB8_LOW.to_bits()) >> 16) as usize;
        let bucket = (0..buckets)
            .map(|b| {
                let start = f32::from_bits(SRGB8_LOW.to_bits() + ((b as u32) << 16));
                threshold.partition_point(|&t| t <= start).saturating_sub(1) as u8
            })
            .collect();
        Srgb8Table { threshold, bucket }
    })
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
    fn the_srgb8_table_matches_the_curve() {
        // Every value the window can meet: a dense sweep over [0, 1.2] plus every
        // seventh float of three decades (13 M values). The table's code equals the
        // formula's except where the formula's own rounding puts a value on the other
        // side of a threshold (within a few ulps of it), and then by one.
        let formula = |c: f32| (linear_to_srgb(c) * 255.0 + 0.5) as u8;
        let mut off = 0;
        let mut check = |c: f32| {
            let (a, b) = (srgb8(c), formula(c));
            if a != b {
                off += 1;
                assert!(a.abs_diff(b) == 1, "{c}: table {a}, formula {b}");
                let near = (1..=255).any(|k| {
                    let t = srgb_to_linear((k as f32 - 0.5) / 255.0);
                    (c - t).abs() <= 4.0 * f32::EPSILON * t
                });
                assert!(near, "{c}: table {a}, formula {b}, not at a threshold");
            }
        };
        for i in 0..=1_200_000 {
            check(i as f32 * 1e-6);
        }
        for bits in 0.001f32.to_bits()..=1.0f32.to_bits() {
            if bits % 7 == 0 {
                check(f32::from_bits(bits));
            }
        }
        assert!(off < 200, "{off} values off by one");
        for (c, code) in [(f32::NAN, 0), (-1.0, 0), (0.0, 0), (1.0, 255), (f32::INFINITY, 255), (0.18, 118)] {
            assert_eq!(srgb8(c), code, "{c}");
        }
    }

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
