//! Scenes: geometry, materials, lights, the camera and the render settings a scene
//! file carries.
//!
//! Owns: loading (see [`load`]), validation of the input (degenerate triangles are
//! dropped and counted, non-finite data is an error naming the file and line), the
//! BVH wrapper ([`geometry`]), materials ([`material`]), area lights ([`light`]) and
//! the camera ([`camera`]). Must not touch: integrators, films, the window.

pub mod bsdf;
pub mod camera;
pub mod geometry;
pub mod light;
mod load;
pub mod material;
mod prepass;

pub use camera::Camera;
pub use geometry::{Geometry, Hit, Prim};
pub use light::{LightSample, Lights, luminance};
pub use material::{Bsdf, Material};

use glam::{Vec2, Vec3A};
use serde::{Deserialize, Serialize};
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

/// Which integrator renders the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// The brute-force reference path tracer.
    Path,
    /// Photon mapping: direct light, caustic map, final gather over the global map.
    Photon,
}

impl IntegratorKind {
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Path => "path",
            IntegratorKind::Photon => "photon",
        }
    }
}

/// Render settings a scene file may carry (`[render]` in TOML); the CLI overrides them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    pub integrator: IntegratorKind,
    /// Samples per pixel.
    pub spp: u32,
    pub seed: u64,
    /// Hard cap on path length; Russian roulette ends paths long before it in any
    /// scene of albedo below one.
    pub max_depth: u32,
    /// The irradiance cache (`[render.ic]`; `photon` integrator only). With it off,
    /// a fresh final gather is made at every pixel sample.
    pub ic: crate::irradiance::IcSettings,
    /// Final-gather rays per gather (`photon` integrator): M × N cells, M = round(√(rays/π)).
    pub gather_rays: u32,
    /// Photon-guided importance sampling of the gather (Jensen 1995). Off by
    /// default: with path-traced gather rays it needs a global photon pass of its
    /// own, which on Šibenik (200 × 150, 16 spp) cost 5 s of 32 for no gain
    /// (relMSE 8.55e-3 guided, 8.48e-3 not). It pays where the light arrives
    /// through a small opening (`tests/photon.rs`: variance × 0.26).
    pub guided: bool,
    /// Where a gather ray's radiance comes from (`map`, `secondary`, `short`, `path`).
    pub gather_radiance: crate::photon::gather::GatherRadiance,
    /// Light samples per diffuse hit for direct light (`photon` integrator).
    pub direct_samples: u32,
    /// The photon pass (`[render.photons]`).
    pub photons: crate::photon::PhotonSettings,
}

/// A switch on the command line (`--ic`, `--refine`, `--overlay`, …): on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum OnOff {
    Off,
    On,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            integrator: IntegratorKind::Path,
            spp: 16,
            seed: 0,
            max_depth: 256,
            ic: crate::irradiance::IcSettings::default(),
            gather_rays: 64,
            guided: false,
            gather_radiance: crate::photon::gather::GatherRadiance::default(),
            direct_samples: 1,
            photons: crate::photon::PhotonSettings::default(),
        }
    }
}

/// The largest samples-per-pixel count accepted.
pub const MAX_SPP: u32 = 1 << 20;

impl RenderSettings {
    /// Whether the photon integrator needs the global photon map: to read radiance
    /// from it, or to guide the gather by its photons' directions. Without either the
    /// global photon pass is skipped (the caustic map is built where the scene has
    /// mirrors or glass).
    pub fn needs_global_map(&self) -> bool {
        self.gather_radiance.reads_map() || self.guided
    }

    /// The photon pass these settings need: `photons` with no global photons when
    /// nothing reads or is guided by the global map ([`Self::needs_global_map`]).
    pub fn photon_pass(&self) -> crate::photon::PhotonSettings {
        let mut p = self.photons;
        if !self.needs_global_map() {
            p.photons = 0;
        }
        p
    }

    /// Checks the values; on error returns the field name and the reason.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.spp == 0 || self.spp > MAX_SPP {
            return Err(("spp", format!("must be between 1 and {MAX_SPP}")));
        }
        if self.max_depth == 0 || self.max_depth > 100_000 {
            return Err(("max_depth", "must be between 1 and 100000".into()));
        }
        if self.gather_rays == 0 || self.gather_rays > 65_536 {
            return Err(("gather_rays", "must be between 1 and 65536".into()));
        }
        if self.direct_samples == 0 || self.direct_samples > 4096 {
            return Err(("direct_samples", "must be between 1 and 4096".into()));
        }
        if self.integrator == IntegratorKind::Photon && self.photons.photons == 0 {
            return Err(("photons", "the photon integrator needs at least 1 global photon".into()));
        }
        self.ic.validate().map_err(|(f, m)| {
            let field = match f {
                "k" => "ic.k",
                "accuracy" => "ic.accuracy",
                "samples_per_record" => "ic.samples_per_record",
                "min_px" => "ic.min_px",
                _ => "ic.max_px",
            };
            (field, m)
        })?;
        self.photons.validate().map_err(|(f, m)| match f {
            "photons" => ("photons", m),
            "caustic_photons" => ("caustic_photons", m),
            "k_nearest" => ("photons.k_nearest", m),
            "precompute_every" => ("photons.precompute_every", m),
            _ => ("photons.max_depth", m),
        })
    }
}

/// One input triangle before validation.
#[derive(Clone, Debug)]
pub struct TriangleInput {
    pub v: [Vec3A; 3],
    pub normals: Option<[Vec3A; 3]>,
    pub uvs: Option<[Vec2; 3]>,
    pub material: u32,
}

/// Why a scene has no emitters, for the error: its emissive triangles were all
/// degenerate, or no triangle uses an emissive material, or none is defined.
fn no_emitters(input: &[TriangleInput], materials: &[Material]) -> String {
    let emissive: Vec<&str> = materials.iter().filter(|m| m.ke.max_element() > 0.0).map(|m| m.name.as_str()).collect();
    let used = input.iter().filter(|t| materials[t.material as usize].ke.max_element() > 0.0).count();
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
        "the scene has no emitters: no material has a positive Ke".to_string()
    }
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
}

/// A scene ready to render.
pub struct Scene {
    pub name: String,
    /// The file the geometry came from.
    pub source: PathBuf,
    pub geometry: Geometry,
    pub materials: Vec<Material>,
    pub lights: Lights,
    pub camera: Camera,
    pub settings: RenderSettings,
    pub report: LoadReport,
    /// Axis-aligned bounds of all geometry.
    pub bounds: (Vec3A, Vec3A),
}

impl Scene {
    /// Loads a scene directory, a TOML scene file, or an OBJ with `camera.json` beside it.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        load::load_path(path)
    }

    /// The built-in Cornell box (the files of `scenes/cornell-box/`, at 256 × 256).
    pub fn builtin_cornell_box() -> Self {
        let (root, source) = load::builtin_source();
        load::load_dir(&source, &root).expect("the built-in scene is valid")
    }

    /// Builds a scene from triangles: drops degenerate ones (counted in the report),
    /// rejects non-finite data and scenes without emitters.
    pub fn build(
        name: String,
        source: PathBuf,
        input: Vec<TriangleInput>,
        materials: Vec<Material>,
        camera: Camera,
        settings: RenderSettings,
    ) -> Result<Self, SceneError> {
        let mut tris = Vec::with_capacity(input.len());
        let mut prims = Vec::with_capacity(input.len());
        let mut dropped = 0;
        let mut lo = Vec3A::splat(f32::INFINITY);
        let mut hi = Vec3A::splat(f32::NEG_INFINITY);
        for (i, t) in input.iter().enumerate() {
            if t.v.iter().any(|v| !v.is_finite()) {
                return Err(SceneError::file(&source, format!("triangle {} has a non-finite vertex", i + 1)));
            }
            if t.material as usize >= materials.len() {
                return Err(SceneError::file(&source, format!("triangle {} uses an unknown material", i + 1)));
            }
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
            for v in &t.v {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            tris.push(obvhs::triangle::Triangle { v0: t.v[0], v1: t.v[1], v2: t.v[2] });
            prims.push(Prim { ng, area: 0.5 * len, normals, uvs, material: t.material });
        }
        if tris.is_empty() {
            return Err(SceneError::file(&source, "the scene has no (non-degenerate) triangles"));
        }
        let geometry = Geometry::new(tris, prims);
        let lights = Lights::new(&geometry, &materials)
            .ok_or_else(|| SceneError::file(&source, no_emitters(&input, &materials)))?;
        settings.validate().map_err(|(f, m)| SceneError::field(&source, f, &m))?;
        let report = LoadReport {
            triangles: geometry.len(),
            dropped_degenerate: dropped,
            emitters: lights.len(),
            warnings: Vec::new(),
        };
        Ok(Self { name, source, geometry, materials, lights, camera, settings, report, bounds: (lo, hi) })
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
