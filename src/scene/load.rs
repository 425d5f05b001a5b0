//! Reading scenes from files: a scene directory (one `.obj` + its `.mtl` and a
//! `camera.json`), a small TOML scene file (over an OBJ or a glTF file), a glTF
//! file ([`super::gltf`]), or the built-in Cornell box.
//!
//! Owns: parsing and validating OBJ, MTL, camera JSON and scene TOML, with errors
//! that name the file and the line or field. Must not touch: rendering.
//!
//! tobj does the actual OBJ/MTL parsing; the line-by-line pass before it
//! ([`super::prepass`]) reports a bad file with its line number and gives tobj only
//! text it can take.

use super::camera::Camera;
use super::displace::Displacement;
use super::distant::{Distant, LightSpec, PortalSpec, read_lights, read_portals};
use super::gltf;
use super::material::{Bsdf, Material};
use super::prepass::{self, MapKind, MapLine};
use super::surface_map::SurfaceMap;
use super::texture::Texture;
use super::{RenderSection, Scene, SceneError, SceneLights, Stages, TriangleInput};
use glam::{Vec2, Vec3A};
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::HashMap;
use std::io::BufReader;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Where scene files come from: the disk, or files compiled into the binary.
pub(crate) enum Source {
    Disk,
    Embedded(HashMap<PathBuf, &'static [u8]>),
}

impl Source {
    fn read(&self, path: &Path) -> Result<Vec<u8>, SceneError> {
        match self {
            Source::Disk => std::fs::read(path).map_err(|e| SceneError::file(path, format!("cannot read: {e}"))),
            Source::Embedded(files) => {
                files.get(path).map(|b| b.to_vec()).ok_or_else(|| SceneError::file(path, "no such built-in file"))
            }
        }
    }

    fn read_text(&self, path: &Path) -> Result<String, SceneError> {
        String::from_utf8(self.read(path)?).map_err(|_| SceneError::file(path, "not valid UTF-8 text"))
    }

    fn exists(&self, path: &Path) -> bool {
        match self {
            Source::Disk => path.is_file(),
            Source::Embedded(files) => files.contains_key(path),
        }
    }
}

/// The built-in default scene: the Cornell box of `scenes/cornell-box/`, compiled in
/// so that it opens from any working directory.
pub(crate) fn builtin_source() -> (PathBuf, Source) {
    let root = PathBuf::from("builtin/cornell-box");
    let mut files: HashMap<PathBuf, &'static [u8]> = HashMap::new();
    files.insert(root.join("cornell-box.obj"), include_bytes!("../../scenes/cornell-box/cornell-box.obj"));
    files.insert(root.join("cornell-box.mtl"), include_bytes!("../../scenes/cornell-box/cornell-box.mtl"));
    files.insert(root.join("camera.json"), include_bytes!("../../scenes/cornell-box/camera_256.json"));
    (root, Source::Embedded(files))
}

/// The camera of `scenes/*/camera.json` and of a TOML scene's `[camera]` table
/// (other fields, such as `notes`, are ignored). `hfov_deg` is optional: square
/// pixels imply it, tan(hfov/2) = tan(vfov/2)·W/H, and one that disagrees is an
/// error.
#[derive(Clone, Copy, Deserialize)]
struct CameraSpec {
    eye: [f32; 3],
    target: [f32; 3],
    up: [f32; 3],
    vfov_deg: f32,
    hfov_deg: Option<f32>,
    width: u32,
    height: u32,
}

/// How far (degrees) a given `hfov_deg` may be from the one square pixels imply.
const HFOV_TOLERANCE_DEG: f32 = 0.05;

/// A TOML scene file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile<R> {
    /// OBJ file, relative to the TOML file (this or `gltf`).
    obj: Option<PathBuf>,
    /// glTF file (`.gltf` or `.glb`), relative to the TOML file (this or `obj`).
    gltf: Option<PathBuf>,
    /// The camera inline, or omitted to read `camera.json` beside the OBJ (the
    /// glTF's own camera for a glTF file).
    camera: Option<CameraSpec>,
    /// A camera JSON file, relative to the TOML file.
    camera_file: Option<PathBuf>,
    /// Uniform scale applied to geometry and camera position (scene units).
    #[serde(default = "one")]
    scale: f32,
    #[serde(default)]
    render: R,
    /// Distant lights (`[[lights]]` tables).
    #[serde(default)]
    lights: Vec<LightSpec>,
    /// Materials whose triangles are left out (an added light, to light a scene by
    /// the sky alone).
    #[serde(default)]
    exclude_materials: Vec<String>,
    /// Openings through which the environments are sampled (`[[portals]]`).
    #[serde(default)]
    portals: Vec<PortalSpec>,
}

/// What a scene file adds to its OBJ: distant lights, and the materials left out.
#[derive(Default)]
pub(crate) struct Extras {
    lights: SceneLights,
    exclude: Vec<String>,
    /// The scene file, to name in an error about `exclude_materials`.
    file: PathBuf,
}

/// The scale factors a scene file may give: beyond them f32 coordinates overflow,
/// underflow or lose the precision ray offsets need.
pub const SCALE_RANGE: (f32, f32) = (1e-6, 1e6);

fn one() -> f32 {
    1.0
}

pub use super::camera::MAX_IMAGE_SIDE;

fn validate_camera(path: &Path, c: &CameraSpec, scale: f32) -> Result<Camera, SceneError> {
    let CameraSpec { eye, target, up, vfov_deg, hfov_deg, width, height } = *c;
    let field = |f: &str, m: &str| SceneError::field(path, f, m);
    for (name, v) in [("eye", eye), ("target", target), ("up", up)] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(field(name, "must be three finite numbers"));
        }
    }
    let (eye, target, up) = (Vec3A::from(eye) * scale, Vec3A::from(target) * scale, Vec3A::from(up));
    let forward = target - eye;
    if !(forward.length() > 0.0) {
        return Err(field("target", "must differ from eye"));
    }
    if !(forward.normalize().cross(up.normalize_or_zero()).length() > 1e-6) {
        return Err(field("up", "must not be zero or parallel to the view direction"));
    }
    if !(vfov_deg > 0.0 && vfov_deg < 180.0) {
        return Err(field("vfov_deg", "must be between 0 and 180 degrees"));
    }
    for (name, v) in [("width", width), ("height", height)] {
        if v == 0 || v > MAX_IMAGE_SIDE {
            return Err(field(name, &format!("must be between 1 and {MAX_IMAGE_SIDE}")));
        }
    }
    if let Some(h) = hfov_deg {
        let implied = 2.0 * ((vfov_deg.to_radians() / 2.0).tan() * width as f32 / height as f32).atan().to_degrees();
        if !((h - implied).abs() <= HFOV_TOLERANCE_DEG) {
            let msg = format!(
                "{h}° disagrees with vfov_deg {vfov_deg}° at {width}×{height}: square pixels make it {implied:.4}°"
            );
            return Err(field("hfov_deg", &msg));
        }
    }
    Ok(Camera::new(eye, target, up, vfov_deg, width, height))
}

/// A camera file (the scene format's `camera.json`) from disk.
pub(crate) fn camera_file(path: &Path) -> Result<Camera, SceneError> {
    read_camera_json(&Source::Disk, path, 1.0)
}

fn read_camera_json(source: &Source, path: &Path, scale: f32) -> Result<Camera, SceneError> {
    let text = source.read_text(path)?;
    let c: CameraSpec = serde_json::from_str(&text)
        .map_err(|e| SceneError::line(path, e.line(), format!("column {}: {e}", e.column())))?;
    validate_camera(path, &c, scale)
}

/// Loads a scene: a directory, a `.toml` scene file, an `.obj` with a
/// `camera.json` beside it, or a glTF file (`.gltf`, `.glb`).
pub(crate) fn load_path<R: RenderSection>(path: &Path) -> Result<(Scene, R), SceneError> {
    if path.is_dir() {
        return Ok((load_dir(&Source::Disk, path)?, R::default()));
    }
    if !path.exists() {
        return Err(SceneError::file(path, "no such file or directory"));
    }
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("toml") => load_toml(path),
        Some("gltf" | "glb") => {
            let opts =
                gltf::Options { camera: None, scale: 1.0, lights: SceneLights::default(), exclude: &[], file: path };
            Ok((gltf::load(path, scene_name(path), opts)?, R::default()))
        }
        Some("obj") => {
            let dir = path.parent().unwrap_or(Path::new("."));
            let camera = read_camera_json(&Source::Disk, &dir.join("camera.json"), 1.0)?;
            Ok((load_obj_scene(&Source::Disk, path, camera, 1.0, scene_name(path), Extras::default())?, R::default()))
        }
        _ => Err(SceneError::file(path, "a scene is a directory, a .toml scene file, an .obj, a .gltf or a .glb file")),
    }
}

fn scene_name(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into())
}

pub(crate) fn load_dir(source: &Source, dir: &Path) -> Result<Scene, SceneError> {
    let obj = match source {
        Source::Disk => {
            let mut objs: Vec<PathBuf> = std::fs::read_dir(dir)
                .map_err(|e| SceneError::file(dir, format!("cannot list: {e}")))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")))
                .collect();
            objs.sort();
            match objs.len() {
                1 => objs.remove(0),
                0 => return Err(SceneError::file(dir, "the scene directory holds no .obj file")),
                n => {
                    return Err(SceneError::file(
                        dir,
                        format!("the scene directory holds {n} .obj files; expected one"),
                    ));
                }
            }
        }
        Source::Embedded(files) => files
            .keys()
            .find(|p| p.extension().is_some_and(|e| e == "obj"))
            .cloned()
            .ok_or_else(|| SceneError::file(dir, "no .obj file"))?,
    };
    let camera = read_camera_json(source, &dir.join("camera.json"), 1.0)?;
    load_obj_scene(source, &obj, camera, 1.0, scene_name(dir), Extras::default())
}

fn load_toml<R: RenderSection>(path: &Path) -> Result<(Scene, R), SceneError> {
    let text = Source::Disk.read_text(path)?;
    let file: SceneFile<R> = toml::from_str(&text).map_err(|e| {
        let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1).unwrap_or(0);
        SceneError::line(path, line, e.message().to_string())
    })?;
    if !(file.scale >= SCALE_RANGE.0 && file.scale <= SCALE_RANGE.1) {
        let (lo, hi) = SCALE_RANGE;
        let msg =
            format!("must be between {lo:e} and {hi:e}, got {} (f32 geometry loses its precision beyond)", file.scale);
        return Err(SceneError::field(path, "scale", &msg));
    }
    file.render.check().map_err(|(f, m)| SceneError::field(path, &format!("render.{f}"), &m))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let (geometry, is_gltf) = geometry_file(path, base, &file)?;
    let camera = match (&file.camera, &file.camera_file) {
        (Some(c), None) => Some(validate_camera(path, c, file.scale)?),
        (None, Some(f)) => Some(read_camera_json(&Source::Disk, &base.join(f), file.scale)?),
        (None, None) if is_gltf => None,
        (None, None) => {
            Some(read_camera_json(&Source::Disk, &geometry.parent().unwrap_or(base).join("camera.json"), file.scale)?)
        }
        (Some(_), Some(_)) => {
            return Err(SceneError::field(path, "camera", "give either [camera] or camera_file, not both"));
        }
    };
    let (lights, mut warnings) = read_lights(path, base, &file.lights)?;
    let portals = read_portals(path, &file.portals)?;
    let environments = lights.distant.iter().filter(|d| matches!(d, Distant::Environment(_))).count();
    if !portals.is_empty() && environments == 0 {
        warnings.push(format!("{}: the [[portals]] do nothing without an envmap or a sky", path.display()));
    }
    let mut scene = match camera {
        Some(camera) if !is_gltf => {
            let extras = Extras { lights, exclude: file.exclude_materials, file: path.to_path_buf() };
            load_obj_scene(&Source::Disk, &geometry, camera, file.scale, scene_name(path), extras)?
        }
        camera => {
            let opts =
                gltf::Options { camera, scale: file.scale, lights, exclude: &file.exclude_materials, file: path };
            gltf::load(&geometry, scene_name(path), opts)?
        }
    };
    scene.report.warnings.extend(warnings);
    scene.lights.set_portals(portals);
    Ok((scene, file.render))
}

/// The geometry file a scene file names (`obj` or `gltf`, exactly one, an existing
/// file) and whether it is a glTF file.
fn geometry_file<R>(path: &Path, base: &Path, file: &SceneFile<R>) -> Result<(PathBuf, bool), SceneError> {
    let (field, name) = match (&file.obj, &file.gltf) {
        (Some(o), None) => ("obj", o),
        (None, Some(g)) => ("gltf", g),
        (Some(_), Some(_)) => {
            return Err(SceneError::field(path, "gltf", "give either obj or gltf, not both"));
        }
        (None, None) => {
            let msg = "missing: name the geometry, obj = \"scene.obj\" or gltf = \"scene.glb\"";
            return Err(SceneError::field(path, "obj", msg));
        }
    };
    let geometry = base.join(name);
    if geometry.is_dir() {
        let msg = format!("'{}' is a folder: name the .{field} file in it", geometry.display());
        return Err(SceneError::field(path, field, &msg));
    }
    if !geometry.is_file() {
        return Err(SceneError::field(path, field, &format!("'{}' not found", geometry.display())));
    }
    Ok((geometry, field == "gltf"))
}

/// Decodes the map of an MTL map statement (relative to its MTL file `mtl`) once,
/// as linear values: three channels for a normal map, one for a height. Errors name
/// the MTL line: a missing file, a file that is not an image, the wrong channel
/// count, an empty image.
fn read_map(source: &Source, mtl: &Path, map: &MapLine) -> Result<Texture, SceneError> {
    let path = mtl.parent().unwrap_or(Path::new(".")).join(&map.file);
    let at = |m: String| SceneError::line(mtl, map.line, format!("{} '{}': {m}", map.key, path.display()));
    let bytes = source.read(&path).map_err(|_| at("not found".into()))?;
    let img = image::load_from_memory(&bytes).map_err(|e| at(format!("not an image that can be decoded ({e})")))?;
    if img.width() == 0 || img.height() == 0 {
        return Err(at(format!("the image is {} × {}: a map needs at least one texel", img.width(), img.height())));
    }
    let channels = img.color().channel_count() - u8::from(img.color().has_alpha());
    let (w, h) = (img.width(), img.height());
    let texels = match map.kind {
        MapKind::Normal if img.color().has_color() => img.to_rgb32f().pixels().map(|p| Vec3A::from(p.0)).collect(),
        MapKind::Normal => {
            return Err(at(format!("has {channels} colour channel: a tangent-space normal map needs three (RGB)")));
        }
        _ if !img.color().has_color() => img.to_luma32f().pixels().map(|p| Vec3A::splat(p.0[0])).collect(),
        _ => return Err(at(format!("has {channels} colour channels: a height map needs one (greyscale)"))),
    };
    let tex = Texture::from_linear(w, h, texels);
    if tex.texels.iter().any(|t| !t.is_finite()) {
        return Err(at("holds values that are not finite numbers".into()));
    }
    Ok(tex)
}

/// The normal or bump map and the displacement of a material from its map lines.
fn material_maps(
    source: &Source,
    maps: &[(PathBuf, MapLine)],
) -> Result<(Option<SurfaceMap>, Option<Displacement>), SceneError> {
    let (mut surface, mut displacement) = (None, None);
    for (mtl, map) in maps {
        let tex = Arc::new(read_map(source, mtl, map)?);
        match map.kind {
            MapKind::Normal => surface = Some(SurfaceMap::Normal(tex)),
            MapKind::Bump => surface = Some(SurfaceMap::Bump { height: tex, scale: map.scale }),
            MapKind::Displacement => displacement = Some(Displacement { map: tex, base: map.base, gain: map.scale }),
        }
    }
    Ok((surface, displacement))
}

fn convert_material(
    source: &Source,
    dir: &Path,
    mtl_path: &Path,
    m: &tobj::Material,
    maps: &[(PathBuf, MapLine)],
) -> Result<Material, SceneError> {
    let rgb = |c: Option<[f32; 3]>| c.map(Vec3A::from).unwrap_or(Vec3A::ZERO);
    let bsdf = match m.illumination_model {
        Some(3) => Bsdf::Mirror,
        Some(7) => Bsdf::Glass { ior: m.optical_density.unwrap_or(1.5) },
        _ => Bsdf::Diffuse,
    };
    let kd_map = match &m.diffuse_texture {
        Some(name) if !name.trim().is_empty() => {
            let tex_path = dir.join(name.trim());
            let bytes = source.read(&tex_path).map_err(|_| {
                SceneError::file(mtl_path, format!("material '{}': map_Kd '{}' not found", m.name, tex_path.display()))
            })?;
            let img = image::load_from_memory(&bytes)
                .map_err(|e| SceneError::file(&tex_path, format!("cannot decode texture: {e}")))?
                .to_rgb8();
            Some(Arc::new(Texture::from_srgb8(img.width(), img.height(), img.as_raw())))
        }
        _ => None,
    };
    let (surface_map, displacement) = material_maps(source, maps)?;
    Ok(Material {
        name: m.name.clone(),
        bsdf,
        kd: rgb(m.diffuse).clamp(Vec3A::ZERO, Vec3A::ONE),
        kd_map,
        ke: rgb(m.emissive),
        ke_map: None,
        surface_map,
        displacement,
    })
}

/// An MTL file tobj asked for, with its line pass (or the error that refused it).
type SeenMtl = (PathBuf, Result<prepass::MtlPass, SceneError>);

/// tobj's parse of [`prepass::untabbed`] OBJ text: its models, and its materials
/// from the MTL files the text names (each read and given its line pass here, kept
/// in `seen` for the caller's checks; a refused one gives tobj no materials).
#[allow(clippy::type_complexity)]
fn parse_obj(
    text: &str,
    dir: &Path,
    source: &Source,
    seen: &Mutex<Vec<SeenMtl>>,
) -> Result<(Vec<tobj::Model>, Result<Vec<tobj::Material>, tobj::LoadError>), tobj::LoadError> {
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ignore_points: true, ignore_lines: true };
    tobj::load_obj_buf(&mut BufReader::new(text.as_bytes()), &opts, |p| {
        let path = dir.join(p);
        let pass = source.read_text(&path).and_then(|t| prepass::mtl(&path, &t));
        let out = match &pass {
            Ok(m) => tobj::load_mtl_buf(&mut BufReader::new(m.text.as_bytes())),
            Err(_) => Err(tobj::LoadError::OpenFileFailed),
        };
        seen.lock().unwrap_or_else(|e| e.into_inner()).push((path, pass));
        out
    })
}

pub(crate) fn load_obj_scene(
    source: &Source,
    obj_path: &Path,
    camera: Camera,
    scale: f32,
    name: String,
    extras: Extras,
) -> Result<Scene, SceneError> {
    let mut stages = Stages::start();
    let text = prepass::untabbed(source.read_text(obj_path)?);
    stages.done("read");
    let dir = obj_path.parent().unwrap_or(Path::new(".")).to_path_buf();
    // The line check and tobj's parse read the same text on two threads. The check's
    // error names its line, so it wins over tobj's; a panic in tobj on text the
    // check refuses is caught so the check's error still reaches the user.
    let seen_mtls = Mutex::new(Vec::new());
    let (checked, parsed) = rayon::join(
        || prepass::obj(obj_path, &text, |p| source.exists(p)),
        || std::panic::catch_unwind(AssertUnwindSafe(|| parse_obj(&text, &dir, source, &seen_mtls))),
    );
    drop(text);
    let pass = checked?;
    let Ok(parsed) = parsed else {
        return Err(SceneError::file(obj_path, "OBJ parse error: the OBJ parser failed on this file"));
    };
    stages.done("check and parse");
    let mut seen_mtls = seen_mtls.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut defined = Vec::new();
    let mut map_lines: HashMap<String, Vec<(PathBuf, MapLine)>> = HashMap::new();
    for mtl in &pass.mtls {
        let m = match seen_mtls.iter().position(|(p, _)| p == mtl) {
            Some(i) => seen_mtls.swap_remove(i).1,
            None => prepass::mtl(mtl, &source.read_text(mtl)?),
        }?;
        defined.extend(m.names);
        for map in m.maps {
            map_lines.entry(map.material.clone()).or_default().push((mtl.clone(), map));
        }
    }
    prepass::check_usemtl(obj_path, &pass.usemtl, &defined)?;
    let mtls = pass.mtls;
    let (models, materials) = parsed.map_err(|e| SceneError::file(obj_path, format!("OBJ parse error: {e}")))?;
    let materials = match materials {
        Ok(m) => m,
        Err(_) if mtls.is_empty() => Vec::new(),
        Err(e) => return Err(SceneError::file(&mtls[0], format!("MTL parse error: {e}"))),
    };
    let mtl_path = mtls.first().cloned().unwrap_or_else(|| obj_path.to_path_buf());
    let no_maps = Vec::new();
    let mut mats: Vec<Material> = materials
        .iter()
        .map(|m| convert_material(source, &dir, &mtl_path, m, map_lines.get(&m.name).unwrap_or(&no_maps)))
        .collect::<Result<_, _>>()?;
    // Heights are lengths of the OBJ's units: they scale with the geometry.
    for m in &mut mats {
        if let Some(SurfaceMap::Bump { scale: s, .. }) = &mut m.surface_map {
            *s *= scale;
        }
        if let Some(d) = &mut m.displacement {
            (d.base, d.gain) = (d.base * scale, d.gain * scale);
        }
    }
    let default_id = mats.len() as u32;
    mats.push(Material::default_diffuse());
    let mut excluded = vec![false; mats.len()];
    for name in &extras.exclude {
        let Some(k) = mats.iter().position(|m| &m.name == name) else {
            let msg = format!("'{name}' is not a material of '{}'", obj_path.display());
            return Err(SceneError::field(&extras.file, "exclude_materials", &msg));
        };
        excluded[k] = true;
    }

    let tris = obj_triangles(&models, scale, default_id, &excluded);
    drop(models);
    stages.done("triangles");
    let mut scene = Scene::build_lit(name, obj_path.to_path_buf(), tris, mats, camera, extras.lights)?;
    scene.report.stages.splice(0..0, stages.list);
    let built = std::mem::take(&mut scene.report.warnings);
    scene.report.warnings =
        pass.warnings.into_iter().chain(built.into_iter().map(|w| format!("{}: {w}", obj_path.display()))).collect();
    Ok(scene)
}

/// The OBJ's faces as the scene's input triangles, in the file's order, the faces
/// of models with an excluded material left out. Faces are numbered across the
/// models kept and made on every core (an indexed map: the vector is written in
/// place, in order).
fn obj_triangles(models: &[tobj::Model], scale: f32, default_id: u32, excluded: &[bool]) -> Vec<TriangleInput> {
    let material =
        |mesh: &tobj::Mesh| mesh.material_id.map(|m| m as u32).filter(|&m| m < default_id).unwrap_or(default_id);
    // Each kept mesh with its material and whether it has normals and UVs for
    // every vertex.
    let kept: Vec<(&tobj::Mesh, u32, bool, bool)> = models
        .iter()
        .map(|m| &m.mesh)
        .map(|mesh| {
            let has_n = !mesh.normals.is_empty() && mesh.normals.len() == mesh.positions.len();
            let has_uv = !mesh.texcoords.is_empty() && mesh.texcoords.len() / 2 == mesh.positions.len() / 3;
            (mesh, material(mesh), has_n, has_uv)
        })
        .filter(|&(_, m, _, _)| !excluded[m as usize])
        .collect();
    // ends[k]: the faces of the kept meshes up to and with mesh k.
    let ends: Vec<usize> = kept
        .iter()
        .scan(0, |n, (mesh, ..)| {
            *n += mesh.indices.len() / 3;
            Some(*n)
        })
        .collect();
    let faces = ends.last().copied().unwrap_or(0);
    (0..faces)
        .into_par_iter()
        .map(|face| {
            let k = ends.partition_point(|&e| e <= face);
            let ((mesh, material, has_n, has_uv), first) = (kept[k], if k == 0 { 0 } else { ends[k - 1] });
            let f: [u32; 3] = std::array::from_fn(|c| mesh.indices[3 * (face - first) + c]);
            let v3 = |data: &[f32], i: u32| {
                let k = 3 * i as usize;
                Vec3A::new(data[k], data[k + 1], data[k + 2])
            };
            let normals = has_n.then(|| f.map(|i| v3(&mesh.normals, i)));
            let uvs = has_uv
                .then(|| f.map(|i| Vec2::new(mesh.texcoords[2 * i as usize], mesh.texcoords[2 * i as usize + 1])));
            let v = f.map(|i| v3(&mesh.positions, i) * scale);
            TriangleInput { v, normals, uvs, material, base: None }
        })
        .collect()
}
