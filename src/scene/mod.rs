//! Scenes: geometry, materials, lights and the camera.
//!
//! Owns: loading (see [`load`]), validation of the input (degenerate triangles are
//! dropped and counted, non-finite data is an error naming the file and line), the
//! BVH wrapper ([`geometry`]), materials ([`material`]), textures and the sRGB
//! decode ([`texture`]), normal and bump maps ([`surface_map`]), displacement at load
//! ([`displace`]), area lights ([`light`]) and the camera ([`camera`]). A scene file's `[render]` table is read into a type the
//! caller names ([`RenderSection`], the settings module's), so this module knows
//! nothing of the settings. Must not touch: integrators, films, the window.

pub mod bsdf;
mod bvh_build;
pub mod camera;
pub mod displace;
pub mod distant;
pub mod geometry;
mod gltf;
pub mod light;
mod load;
pub mod material;
mod prepass;
pub mod punctual;
pub mod surface_map;
pub mod texture;
mod wide_bvh;

pub use camera::Camera;
pub use geometry::{AttributeTable, Attributes, BaseSurface, Geometry, Hit, Prim};
pub use light::{AreaSample, LightSample, Lights, luminance};
pub use material::{Bsdf, Material};
pub use punctual::Punctual;

use glam::{Vec2, Vec3A};
use std::path::{Path, PathBuf};

/// An error in a scene's input, naming the file and, where known, the line or field.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
    #[error("{path}:{line}: {msg}")]
    Line { path: PathBuf, line: usize, msg: String },
    #[error("{path}: field `{field}`: {msg}")]
    Field { path: PathBuf, field: String, msg: String },
}

impl SceneError {
    pub(crate) fn file(path: &Path, msg: impl Into<String>) -> Self {
        SceneError::File { path: path.to_path_buf(), msg: msg.into() }
    }
    pub(crate) fn line(path: &Path, line: usize, msg: impl Into<String>) -> Self {
        SceneError::Line { path: path.to_path_buf(), line, msg: msg.into() }
    }
    pub(crate) fn field(path: &Path, field: &str, msg: &str) -> Self {
        SceneError::Field { path: path.to_path_buf(), field: field.into(), msg: msg.into() }
    }
}

/// What a scene file's `[render]` table is read into: parsed with the file (so a
/// wrong type or an unknown key names the line) and checked before the geometry is
/// read (so a bad value fails at once, naming the field).
pub trait RenderSection: serde::de::DeserializeOwned + Default {
    /// Checks the values; on error the field's key within `[render]` (`spp`, `ic.k`)
    /// and the reason.
    fn check(&self) -> Result<(), (String, String)>;
}

/// The lights a scene has beside its emitting triangles: lights at infinity and
/// punctual lights. Each loader fills it; [`Scene::build_lit`] takes it.
#[derive(Clone, Debug, Default)]
pub struct SceneLights {
    pub distant: Vec<distant::Distant>,
    pub punctual: Vec<Punctual>,
}

impl SceneLights {
    /// Whether there is no light beside the triangles.
    pub fn is_empty(&self) -> bool {
        self.distant.is_empty() && self.punctual.is_empty()
    }
}

/// One input triangle before validation.
#[derive(Clone, Debug)]
pub struct TriangleInput {
    pub v: [Vec3A; 3],
    pub normals: Option<[Vec3A; 3]>,
    pub uvs: Option<[Vec2; 3]>,
    pub material: u32,
    /// The surface it was displaced from (set by displacement, `None` on input).
    pub base: Option<Box<BaseSurface>>,
}

/// Why a scene has no emitters, for the error: its emissive triangles (`used` of
/// the input's, all dropped) were all degenerate, or no triangle uses an emissive
/// material, or none is defined.
fn no_emitters(used: usize, materials: &[Material]) -> String {
    let emissive: Vec<&str> = materials.iter().filter(|m| m.ke.max_element() > 0.0).map(|m| m.name.as_str()).collect();
    if used > 0 {
        format!(
            "the scene has no emitters: the {used} triangle(s) with an emissive material ({}) are degenerate \
             (zero area at this scale) and were dropped",
            emissive.join(", ")
        )
    } else if !emissive.is_empty() {
        format!(
            "the scene has no emitters: no triangle uses an emissive material ({}); check the usemtl lines",
            emissive.join(", ")
        )
    } else {
        "the scene has no emitters: no material has a positive Ke, and no [[lights]] table gives a distant light"
            .to_string()
    }
}

/// The tangents of a triangle of material m (only where m has a normal or bump map):
/// from its UVs, or an arbitrary frame about `ng` where they are degenerate; none
/// without UVs. Counts the triangles without UVs (`faults[0]`) and with degenerate
/// ones (`faults[1]`).
fn tangents_for(
    m: &Material,
    t: &TriangleInput,
    ng: Vec3A,
    uvs: Option<[Vec2; 3]>,
    faults: &mut [usize; 2],
) -> Option<[Vec3A; 2]> {
    m.surface_map.as_ref()?;
    let Some(uv) = uvs else {
        faults[0] += 1;
        return None;
    };
    surface_map::tangents(&t.v, &uv).or_else(|| {
        faults[1] += 1;
        let (a, b) = crate::sampling::basis(ng);
        Some([a, b])
    })
}

/// The warnings for mapped triangles without UVs and with degenerate ones.
fn uv_warnings([no_uv, bad_uv]: [usize; 2]) -> Vec<String> {
    let mut w = Vec::new();
    if no_uv > 0 {
        w.push(format!(
            "{no_uv} triangle(s) of a normal- or bump-mapped material have no texture coordinates: \
             the map is not applied to them"
        ));
    }
    if bad_uv > 0 {
        w.push(format!(
            "{bad_uv} triangle(s) of a normal- or bump-mapped material have degenerate texture coordinates: \
             the map is applied in an arbitrary tangent frame there"
        ));
    }
    w
}

/// What loading found worth reporting.
#[derive(Clone, Debug, Default)]
pub struct LoadReport {
    pub triangles: usize,
    /// Degenerate (zero-area or non-finite) triangles that were dropped.
    pub dropped_degenerate: usize,
    pub emitters: usize,
    /// What the loader skipped or doubted (printed as warnings).
    pub warnings: Vec<String>,
    /// The load's stages in order, with the seconds each took.
    pub stages: Vec<(&'static str, f64)>,
}

/// The clock of a load's stages ([`LoadReport::stages`]).
pub(crate) struct Stages {
    pub list: Vec<(&'static str, f64)>,
    since: std::time::Instant,
}

impl Stages {
    pub fn start() -> Self {
        Self { list: Vec::new(), since: std::time::Instant::now() }
    }

    /// Ends the stage `name`, begun when the last one ended.
    pub fn done(&mut self, name: &'static str) {
        let now = std::time::Instant::now();
        self.list.push((name, (now - self.since).as_secs_f64()));
        self.since = now;
    }
}

/// A scene ready to render.
#[derive(Clone)]
pub struct Scene {
    pub name: String,
    /// The file the geometry came from.
    pub source: PathBuf,
    /// Shared: a scene relit ([`Scene::relit`]) keeps the same geometry.
    pub geometry: std::sync::Arc<Geometry>,
    pub materials: Vec<Material>,
    pub lights: Lights,
    pub camera: Camera,
    pub report: LoadReport,
    /// Axis-aligned bounds of all geometry.
    pub bounds: (Vec3A, Vec3A),
}

impl Scene {
    /// Loads a scene directory, a TOML scene file, or an OBJ with `camera.json` beside
    /// it, with the file's `[render]` table read into `R` (`R::default()` where there
    /// is none: a directory, an OBJ, or a TOML file without the table).
    pub fn load_with<R: RenderSection>(path: &Path) -> Result<(Self, R), SceneError> {
        load::load_path(path)
    }

    /// A camera file in the scene format (`camera.json`: eye, target, up, vfov_deg,
    /// width, height), to render the scene from another view. Errors name the file
    /// and the line or field.
    pub fn camera_from_file(path: &Path) -> Result<Camera, SceneError> {
        load::camera_file(path)
    }

    /// The built-in Cornell box (the files of `scenes/cornell-box/`, at 256 × 256).
    pub fn builtin_cornell_box() -> Self {
        let (root, source) = load::builtin_source();
        load::load_dir(&source, &root).expect("the built-in scene is valid")
    }

    /// Builds a scene from triangles: displaces the triangles of displaced materials
    /// ([`displace`], at the camera's pixel rate), drops degenerate ones (counted in
    /// the report), rejects non-finite data and scenes without emitters, and gives
    /// normal- or bump-mapped triangles their tangents (warning where UVs are missing
    /// or degenerate).
    pub fn build(
        name: String,
        source: PathBuf,
        input: Vec<TriangleInput>,
        materials: Vec<Material>,
        camera: Camera,
    ) -> Result<Self, SceneError> {
        Self::build_lit(name, source, input, materials, camera, SceneLights::default())
    }

    /// [`Scene::build`] with distant and punctual lights beside the emitting
    /// triangles: a scene lit by them alone needs no emitter.
    pub fn build_lit(
        name: String,
        source: PathBuf,
        input: Vec<TriangleInput>,
        materials: Vec<Material>,
        camera: Camera,
        extra: SceneLights,
    ) -> Result<Self, SceneError> {
        let mut stages = Stages::start();
        let displacements: Vec<_> = materials.iter().map(|m| m.displacement.as_ref()).collect();
        let (input, mut warnings) = displace::displace(input, &displacements, &camera, displace::TRIANGLE_BUDGET);
        let mut uv_faults = [0usize; 2];
        let mut tris = Vec::with_capacity(input.len());
        let mut attrs = AttributeTable::default();
        let mut dropped = 0;
        let mut lo = Vec3A::splat(f32::INFINITY);
        let mut hi = Vec3A::splat(f32::NEG_INFINITY);
        let emits = |m: u32| materials[m as usize].ke.max_element() > 0.0;
        // Triangles with an emissive material, degenerate ones included: why nothing
        // emits, if nothing does.
        let mut emissive_input = 0;
        // Each input triangle is dropped as it is read: one pass over the soup.
        for (i, t) in input.into_iter().enumerate() {
            if t.v.iter().any(|v| !v.is_finite()) {
                return Err(SceneError::file(&source, format!("triangle {} has a non-finite vertex", i + 1)));
            }
            if t.material as usize >= materials.len() {
                return Err(SceneError::file(&source, format!("triangle {} uses an unknown material", i + 1)));
            }
            emissive_input += emits(t.material) as usize;
            let n = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            let len = n.length();
            // Zero area, or an area lost to rounding (|n| below the precision of the
            // edge products): no well-defined normal, never hit reliably.
            let edge2 = (t.v[1] - t.v[0]).length_squared().max((t.v[2] - t.v[0]).length_squared());
            if !(len > 0.0) || !len.is_finite() || len <= edge2 * 1e-7 {
                dropped += 1;
                continue;
            }
            let ng = n / len;
            let normals = t.normals.and_then(|ns| {
                let ns = ns.map(|v| v.normalize_or_zero());
                ns.iter().all(|v| v.is_finite() && *v != Vec3A::ZERO).then_some(ns)
            });
            let uvs = t.uvs.filter(|uv| uv.iter().all(|v| v.is_finite()));
            let tangents = tangents_for(&materials[t.material as usize], &t, ng, uvs, &mut uv_faults);
            for v in &t.v {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            tris.push(obvhs::triangle::Triangle { v0: t.v[0], v1: t.v[1], v2: t.v[2] });
            let base = t.base.map(|b| *b);
            attrs.push(Attributes { normals, uvs, material: t.material, tangents, base });
        }
        if tris.is_empty() {
            return Err(SceneError::file(&source, "the scene has no (non-degenerate) triangles"));
        }
        warnings.extend(uv_warnings(uv_faults));
        // Why nothing emits, from what the loop counted (the input is gone).
        let dark = (extra.is_empty() && !attrs.materials().iter().any(|&m| emits(m)))
            .then(|| no_emitters(emissive_input, &materials));
        stages.done("validate");
        let maps = materials.iter().map(|m| m.surface_map.clone()).collect();
        let geometry = Geometry::new(tris, attrs).with_surface_maps(maps);
        stages.done("bvh");
        let sphere = (0.5 * (lo + hi), 0.5 * (hi - lo).length());
        let lights = Lights::new(&geometry, &materials, extra, sphere).ok_or_else(|| {
            let why = dark.unwrap_or_else(|| "the scene has no emitters".to_string());
            SceneError::file(&source, why)
        })?;
        stages.done("lights");
        let report = LoadReport {
            triangles: geometry.len(),
            dropped_degenerate: dropped,
            emitters: lights.len(),
            warnings,
            stages: stages.list,
        };
        Ok(Self {
            name,
            source,
            geometry: std::sync::Arc::new(geometry),
            materials,
            lights,
            camera,
            report,
            bounds: (lo, hi),
        })
    }

    /// This scene with its distant lights replaced by `distant` (the emitting
    /// triangles and the punctual lights stay); the geometry is shared. `None` when
    /// nothing would emit.
    pub fn relit(&self, distant: Vec<distant::Distant>) -> Option<Self> {
        let sphere = (0.5 * (self.bounds.0 + self.bounds.1), self.radius());
        let extra = SceneLights { distant, punctual: self.lights.punctual().to_vec() };
        let mut lights = Lights::new(&self.geometry, &self.materials, extra, sphere)?;
        lights.set_portals(self.lights.portals().clone());
        Some(Self { lights, ..self.clone() })
    }

    /// The material of a hit.
    #[inline]
    pub fn material(&self, hit: &Hit) -> &Material {
        &self.materials[hit.material as usize]
    }

    /// The radius of a sphere bounding the scene.
    pub fn radius(&self) -> f32 {
        0.5 * (self.bounds.1 - self.bounds.0).length()
    }

    /// Whether any material is a mirror or glass: only then can light take a
    /// caustic path (L S⁺ D).
    pub fn has_specular(&self) -> bool {
        self.materials.iter().any(|m| !matches!(m.bsdf, Bsdf::Diffuse))
    }
}
