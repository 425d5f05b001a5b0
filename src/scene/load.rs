//! Reading scenes from files: a scene directory (one `.obj` + its `.mtl` and a
//! `camera.json`), a small TOML scene file, or the built-in Cornell box.
//!
//! Owns: parsing and validating OBJ, MTL, camera JSON and scene TOML, with errors
//! that name the file and the line or field. Must not touch: rendering.
//!
//! tobj does the actual OBJ/MTL parsing; a light line-by-line pass before it checks
//! numbers and indices so that a bad file is reported with its line number (tobj's
//! own errors carry none).

use super::camera::Camera;
use super::material::{Bsdf, Material, Texture};
use super::{RenderSettings, Scene, SceneError, TriangleInput};
use glam::{Vec2, Vec3A};
use serde::Deserialize;
use std::collections::HashMap;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
/// (other fields, such as `notes` or `hfov_deg`, are ignored: square pixels imply
/// the horizontal field of view).
#[derive(Clone, Copy, Deserialize)]
struct CameraSpec {
    eye: [f32; 3],
    target: [f32; 3],
    up: [f32; 3],
    vfov_deg: f32,
    width: u32,
    height: u32,
}

/// A TOML scene file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    /// OBJ file, relative to the TOML file.
    obj: PathBuf,
    /// The camera inline, or omitted to read `camera.json` beside the OBJ.
    camera: Option<CameraSpec>,
    /// A camera JSON file, relative to the TOML file.
    camera_file: Option<PathBuf>,
    /// Uniform scale applied to geometry and camera position (scene units).
    #[serde(default = "one")]
    scale: f32,
    #[serde(default)]
    render: RenderSettings,
}

fn one() -> f32 {
    1.0
}

/// The largest image side accepted (a 16k image is ~3 GB of f32 RGB film).
pub const MAX_IMAGE_SIDE: u32 = 16_384;

fn validate_camera(path: &Path, c: &CameraSpec, scale: f32) -> Result<Camera, SceneError> {
    let CameraSpec { eye, target, up, vfov_deg, width, height } = *c;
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
    Ok(Camera::new(eye, target, up, vfov_deg, width, height))
}

fn read_camera_json(source: &Source, path: &Path, scale: f32) -> Result<Camera, SceneError> {
    let text = source.read_text(path)?;
    let c: CameraSpec = serde_json::from_str(&text)
        .map_err(|e| SceneError::line(path, e.line(), format!("column {}: {e}", e.column())))?;
    validate_camera(path, &c, scale)
}

/// Loads a scene: a directory, a `.toml` scene file, or an `.obj` with a
/// `camera.json` beside it.
pub(crate) fn load_path(path: &Path) -> Result<Scene, SceneError> {
    if path.is_dir() {
        return load_dir(&Source::Disk, path);
    }
    if !path.exists() {
        return Err(SceneError::file(path, "no such file or directory"));
    }
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("toml") => load_toml(path),
        Some("obj") => {
            let dir = path.parent().unwrap_or(Path::new("."));
            let camera = read_camera_json(&Source::Disk, &dir.join("camera.json"), 1.0)?;
            load_obj_scene(&Source::Disk, path, camera, RenderSettings::default(), 1.0, scene_name(path))
        }
        _ => Err(SceneError::file(path, "a scene is a directory, a .toml scene file or an .obj file")),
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
    load_obj_scene(source, &obj, camera, RenderSettings::default(), 1.0, scene_name(dir))
}

fn load_toml(path: &Path) -> Result<Scene, SceneError> {
    let text = Source::Disk.read_text(path)?;
    let file: SceneFile = toml::from_str(&text).map_err(|e| {
        let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1).unwrap_or(0);
        SceneError::line(path, line, e.message().to_string())
    })?;
    if !(file.scale.is_finite() && file.scale > 0.0) {
        return Err(SceneError::field(path, "scale", "must be a positive finite number"));
    }
    file.render.validate().map_err(|(f, m)| SceneError::field(path, &format!("render.{f}"), &m))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let obj = base.join(&file.obj);
    let camera = match (&file.camera, &file.camera_file) {
        (Some(c), None) => validate_camera(path, c, file.scale)?,
        (None, Some(f)) => read_camera_json(&Source::Disk, &base.join(f), file.scale)?,
        (None, None) => read_camera_json(&Source::Disk, &obj.parent().unwrap_or(base).join("camera.json"), file.scale)?,
        (Some(_), Some(_)) => {
            return Err(SceneError::field(path, "camera", "give either [camera] or camera_file, not both"));
        }
    };
    load_obj_scene(&Source::Disk, &obj, camera, file.render, file.scale, scene_name(path))
}

fn parse_numbers(path: &Path, line_no: usize, words: &[&str], min: usize, what: &str) -> Result<Vec<f32>, SceneError> {
    if words.len() < min {
        return Err(SceneError::line(path, line_no, format!("{what} needs {min} numbers, found {}", words.len())));
    }
    words
        .iter()
        .map(|w| {
            let x: f32 = w
                .parse()
                .map_err(|_| SceneError::line(path, line_no, format!("{what}: cannot read '{w}' as a number")))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(SceneError::line(path, line_no, format!("{what}: '{w}' is not a finite number")))
            }
        })
        .collect()
}

/// Checks the OBJ line by line: finite numbers, face indices in range, MTL files
/// present. Returns the MTL files named by `mtllib`.
fn validate_obj(source: &Source, path: &Path, text: &str) -> Result<Vec<PathBuf>, SceneError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    let mut mtls = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        match key {
            "v" => {
                parse_numbers(path, line_no, &rest[..rest.len().min(3)], 3, "vertex")?;
                nv += 1;
            }
            "vt" => {
                parse_numbers(path, line_no, &rest[..rest.len().min(2)], 1, "texture coordinate")?;
                nvt += 1;
            }
            "vn" => {
                parse_numbers(path, line_no, &rest, 3, "normal")?;
                nvn += 1;
            }
            "f" => {
                if rest.len() < 3 {
                    return Err(SceneError::line(
                        path,
                        line_no,
                        format!("a face needs at least 3 vertices, found {}", rest.len()),
                    ));
                }
                for corner in &rest {
                    for (k, (idx, count, what)) in corner
                        .split('/')
                        .zip([(nv, "vertex"), (nvt, "texture coordinate"), (nvn, "normal")])
                        .map(|(s, (c, w))| (s, c, w))
                        .enumerate()
                    {
                        if idx.is_empty() && k > 0 {
                            continue;
                        }
                        let j: i64 = idx.parse().map_err(|_| {
                            SceneError::line(path, line_no, format!("face: cannot read '{corner}' as vertex indices"))
                        })?;
                        let resolved = if j < 0 { count + j + 1 } else { j };
                        if j == 0 || resolved < 1 || resolved > count {
                            return Err(SceneError::line(
                                path,
                                line_no,
                                format!("face: {what} index {j} is out of range (1..={count} defined so far)"),
                            ));
                        }
                    }
                }
            }
            "mtllib" => {
                let name = line["mtllib".len()..].trim();
                let mtl = dir.join(name);
                if !source.exists(&mtl) {
                    return Err(SceneError::line(
                        path,
                        line_no,
                        format!("material library '{}' not found", mtl.display()),
                    ));
                }
                mtls.push(mtl);
            }
            _ => {}
        }
    }
    if nv == 0 {
        return Err(SceneError::file(path, "the OBJ file defines no vertices"));
    }
    Ok(mtls)
}

/// Checks an MTL file line by line: colours are finite and in range, `Ni` positive.
fn validate_mtl(path: &Path, text: &str) -> Result<(), SceneError> {
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        match key {
            "Kd" | "Ke" | "Ka" | "Ks" | "Tf" => {
                let v = parse_numbers(path, line_no, &rest, 1, key)?;
                if v.iter().any(|x| *x < 0.0) {
                    return Err(SceneError::line(path, line_no, format!("{key} must not be negative")));
                }
                if key == "Kd" && v.iter().any(|x| *x > 1.0) {
                    return Err(SceneError::line(path, line_no, "Kd (diffuse albedo) must be within [0, 1]"));
                }
            }
            "Ni" => {
                let v = parse_numbers(path, line_no, &rest, 1, key)?;
                if !(v[0] > 0.0) {
                    return Err(SceneError::line(path, line_no, "Ni (index of refraction) must be positive"));
                }
            }
            "illum" if rest.first().and_then(|w| w.parse::<u8>().ok()).is_none() => {
                return Err(SceneError::line(path, line_no, "illum needs an integer illumination model"));
            }
            _ => {}
        }
    }
    Ok(())
}

fn convert_material(source: &Source, dir: &Path, mtl_path: &Path, m: &tobj::Material) -> Result<Material, SceneError> {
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
    Ok(Material {
        name: m.name.clone(),
        bsdf,
        kd: rgb(m.diffuse).clamp(Vec3A::ZERO, Vec3A::ONE),
        kd_map,
        ke: rgb(m.emissive),
    })
}

pub(crate) fn load_obj_scene(
    source: &Source,
    obj_path: &Path,
    camera: Camera,
    settings: RenderSettings,
    scale: f32,
    name: String,
) -> Result<Scene, SceneError> {
    let text = source.read_text(obj_path)?;
    let mtls = validate_obj(source, obj_path, &text)?;
    for mtl in &mtls {
        validate_mtl(mtl, &source.read_text(mtl)?)?;
    }
    let dir = obj_path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let opts = tobj::LoadOptions { triangulate: true, single_index: true, ignore_points: true, ignore_lines: true };
    let mut reader = BufReader::new(text.as_bytes());
    let (models, materials) = tobj::load_obj_buf(&mut reader, &opts, |p| {
        let full = dir.join(p);
        let bytes = source.read(&full).map_err(|_| tobj::LoadError::OpenFileFailed)?;
        tobj::load_mtl_buf(&mut BufReader::new(bytes.as_slice()))
    })
    .map_err(|e| SceneError::file(obj_path, format!("OBJ parse error: {e}")))?;
    let materials = match materials {
        Ok(m) => m,
        Err(e) if mtls.is_empty() => {
            let _ = e;
            Vec::new()
        }
        Err(e) => return Err(SceneError::file(&mtls[0], format!("MTL parse error: {e}"))),
    };
    let mtl_path = mtls.first().cloned().unwrap_or_else(|| obj_path.to_path_buf());
    let mut mats: Vec<Material> =
        materials.iter().map(|m| convert_material(source, &dir, &mtl_path, m)).collect::<Result<_, _>>()?;
    let default_id = mats.len() as u32;
    mats.push(Material::default_diffuse());

    let mut tris = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
        let pos = |i: u32| {
            Vec3A::new(
                mesh.positions[3 * i as usize],
                mesh.positions[3 * i as usize + 1],
                mesh.positions[3 * i as usize + 2],
            ) * scale
        };
        let has_n = !mesh.normals.is_empty() && mesh.normals.len() == mesh.positions.len();
        let has_uv = !mesh.texcoords.is_empty() && mesh.texcoords.len() / 2 == mesh.positions.len() / 3;
        let material = mesh.material_id.map(|m| m as u32).filter(|&m| m < default_id).unwrap_or(default_id);
        for f in mesh.indices.chunks_exact(3) {
            let f: [u32; 3] = [f[0], f[1], f[2]];
            let normals = has_n.then(|| {
                f.map(|i| {
                    let k = 3 * i as usize;
                    Vec3A::new(mesh.normals[k], mesh.normals[k + 1], mesh.normals[k + 2])
                })
            });
            let uvs = has_uv
                .then(|| f.map(|i| Vec2::new(mesh.texcoords[2 * i as usize], mesh.texcoords[2 * i as usize + 1])));
            tris.push(TriangleInput { v: f.map(pos), normals, uvs, material });
        }
    }
    Scene::build(name, obj_path.to_path_buf(), tris, mats, camera, settings)
}
