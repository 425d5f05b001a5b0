//! glTF materials to the engine's: the metallic-roughness model mapped onto
//! Lambertian, mirror and glass (the mapping is listed in [`super`]'s doc), the
//! textures decoded once per image and use, and one count of what was approximated.
//!
//! Owns: the factors' checks (each error names the material and the field), the
//! images' bytes and formats (PNG and JPEG only), the sRGB colour textures and the
//! linear normal maps with glTF's `scale`. Must not touch: geometry.

use super::uri::{self, Resolved};
use super::{Ctx, accessor};
use crate::scene::SceneError;
use crate::scene::material::{Bsdf, Material};
use crate::scene::surface_map::SurfaceMap;
use crate::scene::texture::Texture;
use ::gltf::material::AlphaMode;
use ::gltf::texture::WrappingMode;
use glam::Vec3A;
use std::collections::HashMap;
use std::sync::Arc;

/// metallicFactor at or above which, with a roughness at or below [`SMOOTH`], a
/// material is a mirror.
const METALLIC: f32 = 0.9;
/// roughnessFactor at or below which a metal is a mirror and a transmissive
/// material clear glass.
const SMOOTH: f32 = 0.05;

/// The material extensions read (others are ignored and counted).
const READ_EXTENSIONS: &[&str] =
    &["KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"];

/// How a texture's texels are decoded: an sRGB colour, or a normal map with glTF's
/// `scale` (its f32 bits, for the cache key).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum Use {
    Colour,
    Normal(u32),
}

/// Converts the document's materials and the textures they use; the warning counts
/// the materials approximated and says how.
pub(super) struct Converter<'c> {
    cx: &'c Ctx<'c>,
    cache: HashMap<(usize, Use), Arc<Texture>>,
    approximated: usize,
    reasons: Vec<(String, usize)>,
}

impl<'c> Converter<'c> {
    pub fn new(cx: &'c Ctx<'c>) -> Self {
        Self { cx, cache: HashMap::new(), approximated: 0, reasons: Vec::new() }
    }

    /// Every material of the document, in order, with unique names (glTF's, or
    /// `material[i]`).
    pub fn convert_all(&mut self) -> Result<Vec<Material>, SceneError> {
        let docs: Vec<_> = self.cx.doc.materials().collect();
        docs.iter().map(|m| self.convert(m)).collect()
    }

    /// The warning: how many of `total` materials were approximated, and how.
    pub fn warning(&self, total: usize) -> Option<String> {
        (self.approximated > 0).then(|| {
            let how: Vec<String> = self.reasons.iter().map(|(r, n)| format!("{n} {r}")).collect();
            format!("{} of {total} materials approximated: {}", self.approximated, how.join(", "))
        })
    }

    fn note(&mut self, reasons: Vec<String>) {
        if reasons.is_empty() {
            return;
        }
        self.approximated += 1;
        for r in reasons {
            match self.reasons.iter_mut().find(|(k, _)| *k == r) {
                Some((_, n)) => *n += 1,
                None => self.reasons.push((r, 1)),
            }
        }
    }

    fn convert(&mut self, m: &::gltf::Material) -> Result<Material, SceneError> {
        let label = material_label(m);
        let err = |f: &str, msg: String| SceneError::file(self.cx.path, format!("{label}: {f}: {msg}"));
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _alpha] = pbr.base_color_factor();
        let kd = finite(Vec3A::new(r, g, b), false).map_err(|e| err("pbrMetallicRoughness.baseColorFactor", e))?;
        let mut reasons = Vec::new();
        let bsdf = bsdf_of(m, kd, &mut reasons).map_err(|(f, e)| err(f, e))?;
        let ke = emission_of(m).map_err(|(f, e)| err(f, e))?;
        reasons.extend(ignored(m));
        let kd_map = self.colour_texture(&label, "baseColorTexture", pbr.base_color_texture(), &mut reasons)?;
        let ke_map = self.colour_texture(&label, "emissiveTexture", m.emissive_texture(), &mut reasons)?;
        let surface_map = self.normal_map(&label, m, &mut reasons)?;
        self.note(reasons);
        let name = m.name().map(str::to_string).unwrap_or_else(|| format!("material[{}]", m.index().unwrap_or(0)));
        let kd = kd.clamp(Vec3A::ZERO, Vec3A::ONE);
        Ok(Material { name, bsdf, kd, kd_map, ke, ke_map, surface_map, displacement: None })
    }

    /// An sRGB colour texture (alpha ignored); `None`, with a reason, where it reads
    /// a texture coordinate set other than 0.
    fn colour_texture(
        &mut self,
        label: &str,
        field: &str,
        info: Option<::gltf::texture::Info>,
        reasons: &mut Vec<String>,
    ) -> Result<Option<Arc<Texture>>, SceneError> {
        let Some(info) = info else { return Ok(None) };
        texture_reasons(&info.texture(), info.extension_value("KHR_texture_transform").is_some(), reasons);
        if info.tex_coord() != 0 {
            reasons.push(TEXCOORD.into());
            return Ok(None);
        }
        self.texture(label, field, &info.texture(), Use::Colour).map(Some)
    }

    /// The tangent-space normal map with its `scale`.
    fn normal_map(
        &mut self,
        label: &str,
        m: &::gltf::Material,
        reasons: &mut Vec<String>,
    ) -> Result<Option<SurfaceMap>, SceneError> {
        let Some(nt) = m.normal_texture() else { return Ok(None) };
        texture_reasons(&nt.texture(), nt.extension_value("KHR_texture_transform").is_some(), reasons);
        if nt.tex_coord() != 0 {
            reasons.push(TEXCOORD.into());
            return Ok(None);
        }
        if !nt.scale().is_finite() {
            let msg = format!("normalTexture.scale must be finite, got {}", nt.scale());
            return Err(SceneError::file(self.cx.path, format!("{label}: {msg}")));
        }
        let tex = self.texture(label, "normalTexture", &nt.texture(), Use::Normal(nt.scale().to_bits()))?;
        Ok(Some(SurfaceMap::Normal(tex)))
    }

    /// A texture decoded for `how`, once per image and use.
    fn texture(&mut self, label: &str, field: &str, t: &::gltf::Texture, how: Use) -> Result<Arc<Texture>, SceneError> {
        let image = t.source().index();
        if let Some(tex) = self.cache.get(&(image, how)) {
            return Ok(tex.clone());
        }
        let what = format!("{label}: {field}: texture #{}, {}", t.index(), image_label(self.cx, image));
        let img = decode(self.cx, image).map_err(|e| SceneError::file(self.cx.path, format!("{what}: {e}")))?;
        if img.width() == 0 || img.height() == 0 {
            return Err(SceneError::file(self.cx.path, format!("{what}: the image has no texels")));
        }
        let tex = Arc::new(match how {
            Use::Colour => {
                let rgb = img.to_rgb8();
                Texture::from_srgb8(rgb.width(), rgb.height(), rgb.as_raw())
            }
            Use::Normal(bits) => normal_texels(&img, f32::from_bits(bits)),
        });
        self.cache.insert((image, how), tex.clone());
        Ok(tex)
    }
}

/// `material #2 'Wood'`, or `material #2`.
fn material_label(m: &::gltf::Material) -> String {
    uri::label("material", m.index().unwrap_or(0), m.name())
}

/// `image #1 'wood'` (from the JSON: the crate's image accessor unwraps).
fn image_label(cx: &Ctx, image: usize) -> String {
    uri::label("image", image, cx.doc.as_json().images.get(image).and_then(|i| i.name.as_deref()))
}

const TEXCOORD: &str = "with a texture on TEXCOORD_1 or above (dropped: only TEXCOORD_0 is read)";

/// The reasons a texture is approximated: a texture transform, a sampler that
/// does not repeat.
fn texture_reasons(t: &::gltf::Texture, transformed: bool, reasons: &mut Vec<String>) {
    if transformed {
        reasons.push("with a texture transform (KHR_texture_transform, ignored)".into());
    }
    let s = t.sampler();
    if s.wrap_s() != WrappingMode::Repeat || s.wrap_t() != WrappingMode::Repeat {
        reasons.push("with a clamping or mirroring sampler (sampled with repeat)".into());
    }
}

/// A colour of finite components (and non-negative ones where `non_negative`).
fn finite(c: Vec3A, non_negative: bool) -> Result<Vec3A, String> {
    if !c.is_finite() || (non_negative && c.min_element() < 0.0) {
        let what = if non_negative { "three finite numbers ≥ 0" } else { "finite numbers" };
        return Err(format!("must be {what}, got {:?}", c.to_array()));
    }
    Ok(c)
}

/// The BSDF: a smooth metal is a mirror, a smooth transmissive material glass,
/// anything else Lambertian (with the reason it is approximated, where it is).
fn bsdf_of(m: &::gltf::Material, kd: Vec3A, reasons: &mut Vec<String>) -> Result<Bsdf, (&'static str, String)> {
    let pbr = m.pbr_metallic_roughness();
    let (metallic, rough) = (pbr.metallic_factor(), pbr.roughness_factor());
    for (f, v) in [("pbrMetallicRoughness.metallicFactor", metallic), ("pbrMetallicRoughness.roughnessFactor", rough)] {
        if !(0.0..=1.0).contains(&v) {
            return Err((f, format!("must be between 0 and 1, got {v}")));
        }
    }
    let transmission = m.transmission().map(|t| t.transmission_factor()).unwrap_or(0.0);
    if !(0.0..=1.0).contains(&transmission) {
        let f = "KHR_materials_transmission.transmissionFactor";
        return Err((f, format!("must be between 0 and 1, got {transmission}")));
    }
    if metallic >= METALLIC && rough <= SMOOTH {
        if kd.min_element() < 0.999 || pbr.base_color_texture().is_some() {
            reasons.push("tinted mirror(s) reflecting untinted".into());
        }
        return Ok(Bsdf::Mirror);
    }
    if metallic > 0.0 {
        reasons.push("metal(s), not mirror-smooth, shaded as Lambertian with their base colour".into());
    } else if transmission > 0.0 && rough <= SMOOTH {
        let ior = m.ior().unwrap_or(1.5);
        if !(ior >= 1.0 && ior.is_finite()) {
            return Err(("KHR_materials_ior.ior", format!("must be a finite number ≥ 1, got {ior}")));
        }
        if transmission < 1.0 {
            reasons.push("partly transmissive material(s) rendered as clear glass".into());
        }
        return Ok(Bsdf::Glass { ior });
    } else if transmission > 0.0 {
        reasons.push("rough transmissive material(s) shaded as Lambertian with their base colour".into());
    }
    Ok(Bsdf::Diffuse)
}

/// Ke = emissiveFactor × emissiveStrength.
fn emission_of(m: &::gltf::Material) -> Result<Vec3A, (&'static str, String)> {
    let factor = finite(Vec3A::from(m.emissive_factor()), true).map_err(|e| ("emissiveFactor", e))?;
    let strength = m.emissive_strength().unwrap_or(1.0);
    if !(strength >= 0.0 && strength.is_finite()) {
        let f = "KHR_materials_emissive_strength.emissiveStrength";
        return Err((f, format!("must be a finite number ≥ 0, got {strength}")));
    }
    Ok(factor * strength)
}

/// The extension that scales a dielectric's specular layer.
const SPECULAR: &str = "KHR_materials_specular";

/// Whether a `KHR_materials_specular` object turns the specular layer off
/// (`specularFactor` 0 or `specularColorFactor` black, as Blender writes a
/// Principled BSDF of specular 0): what is left is the diffuse layer the engine
/// shades, so nothing is approximated.
fn no_specular(v: &serde_json::Value) -> bool {
    let factor = v.get("specularFactor").and_then(|f| f.as_f64());
    let colour = v.get("specularColorFactor").and_then(|c| c.as_array());
    factor == Some(0.0) || colour.is_some_and(|c| c.len() == 3 && c.iter().all(|x| x.as_f64() == Some(0.0)))
}

/// What a material has that the engine does not use.
fn ignored(m: &::gltf::Material) -> Vec<String> {
    let mut r = Vec::new();
    let pbr = m.pbr_metallic_roughness();
    if pbr.metallic_roughness_texture().is_some() {
        r.push("with a metallicRoughnessTexture (ignored)".into());
    }
    if m.occlusion_texture().is_some() {
        r.push("with an occlusionTexture (ignored)".into());
    }
    if m.transmission().is_some_and(|t| t.transmission_texture().is_some()) {
        r.push("with a transmissionTexture (ignored)".into());
    }
    if m.alpha_mode() != AlphaMode::Opaque {
        r.push("alpha-blended or masked material(s) rendered opaque".into());
    }
    let others: Vec<&str> = m
        .extensions()
        .map(|e| {
            e.iter()
                .filter(|(k, v)| !(READ_EXTENSIONS.contains(&k.as_str()) || k.as_str() == SPECULAR && no_specular(v)))
                .map(|(k, _)| k.as_str())
                .collect()
        })
        .unwrap_or_default();
    if !others.is_empty() {
        r.push(format!("with extensions the renderer ignores ({})", others.join(", ")));
    }
    r
}

/// A normal map's texels (linear), with glTF's scale applied to each:
/// n = normalize((2t − 1)·(s, s, 1)) stored back as (n + 1)/2, since the engine's
/// [`SurfaceMap::Normal`] has no strength of its own.
///
/// glTF normal maps are +Y up in the image (OpenGL's convention, glTF 2.0 §3.9.3),
/// and glTF's v runs down from the image's top. The loader stores v′ = 1 − v, so
/// +v′ points up the image, which is where the engine's bitangent points (it
/// follows ∂p/∂v′) and where the map's +Y (green) points: the green channel is
/// taken as it is, as Blender's importer does. (The OBJ path reads `norm` maps the
/// same way: OBJ's v is already up the image.)
fn normal_texels(img: &image::DynamicImage, scale: f32) -> Texture {
    let rgb = img.to_rgb32f();
    let texels = rgb
        .pixels()
        .map(|p| {
            let t = Vec3A::from(p.0);
            if scale == 1.0 {
                return t;
            }
            let n = ((2.0 * t - Vec3A::ONE) * Vec3A::new(scale, scale, 1.0)).normalize_or_zero();
            0.5 * (n + Vec3A::ONE)
        })
        .collect();
    Texture::from_linear(rgb.width(), rgb.height(), texels)
}

/// Decodes image `index` (PNG or JPEG: from a buffer view, a data URI or a file
/// beside the glTF file).
fn decode(cx: &Ctx, index: usize) -> Result<image::DynamicImage, String> {
    let img = cx.doc.as_json().images.get(index).ok_or("no such image")?;
    let declared = img.mime_type.as_ref().map(|m| m.0.clone());
    let (bytes, mime, name) = match (&img.buffer_view, &img.uri) {
        (Some(v), _) => {
            let view = cx.doc.views().nth(v.value()).ok_or("no such buffer view")?;
            let bytes = accessor::view_bytes(&cx.buffers, &view)?.to_vec();
            (bytes, declared.or(Some(String::new())), None)
        }
        (None, Some(u)) => match uri::resolve(cx.dir, u)? {
            Resolved::Data { mime, bytes } => (bytes, declared.or(mime), None),
            Resolved::File(file) => (uri::read_file(&file)?, declared, Some(u.to_ascii_lowercase())),
        },
        (None, None) => return Err("has neither a uri nor a bufferView".into()),
    };
    let format = image_format(mime.as_deref(), name.as_deref(), &bytes)?;
    image::load_from_memory_with_format(&bytes, format).map_err(|e| format!("cannot decode: {e}"))
}

/// PNG or JPEG, by the MIME type where one is given, else by the file's extension
/// or its first bytes. An empty MIME type (an image in a buffer view without one)
/// is refused.
fn image_format(mime: Option<&str>, file: Option<&str>, bytes: &[u8]) -> Result<image::ImageFormat, String> {
    use image::ImageFormat::{Jpeg, Png};
    match mime {
        Some("image/png") => return Ok(Png),
        Some("image/jpeg") => return Ok(Jpeg),
        Some("") => return Err("an image in a buffer view needs a mimeType (image/png or image/jpeg)".into()),
        Some(other) => return Err(format!("has MIME type '{other}': only image/png and image/jpeg are read")),
        None => {}
    }
    let by_name = file.and_then(|f| match f.rsplit('.').next() {
        Some("png") => Some(Png),
        Some("jpg" | "jpeg") => Some(Jpeg),
        _ => None,
    });
    match by_name.or_else(|| image::guess_format(bytes).ok()) {
        Some(f @ (Png | Jpeg)) => Ok(f),
        _ => Err("is neither PNG nor JPEG (no mimeType, and neither its name nor its bytes say)".into()),
    }
}
