//! The benchmark's optional peer: the same scene rendered by Mitsuba 3's path tracer.
//!
//! Owns: whether the peer can run (`python3 -c "import mitsuba"`), the export of a
//! scene as the engine loaded it (one binary PLY mesh per material and
//! shading-normal kind, and a JSON file with the materials, the camera as Mitsuba's
//! look-at perspective sensor, the image size, the sample counts, the seed and the
//! thread count) into a temporary folder, the script that renders it
//! (`scripts/mitsuba_peer.py`, embedded in the binary and written beside the export),
//! running that script and reading its images and timings back. Must not touch: the
//! bench's rows and report (`bench.rs` makes them from what this returns), the
//! engine's renderers.
//!
//! What the export expresses exactly: triangles (world positions, bit for bit),
//! per-vertex shading normals from `vn`, Lambertian `Kd` (two-sided, as the engine
//! shades diffuse surfaces), one-sided emission `Ke` on the winding's side, the
//! ideal mirror and the smooth dielectric with outside index 1.0, and the distant
//! lights as one `envmap` (a lone map as its own file, others baked), the delta
//! lights as Mitsuba's `point`, `spot` and `directional`. Scenes whose
//! materials carry a `map_Kd` texture or a normal or bump map are refused
//! ([`unsupported`]) rather than rendered as something else.

use crate::error::{Error, Result};
use crate::render::Image;
use crate::scene::{Bsdf, Camera, Material, Scene};
use glam::Vec3A;
use serde_json::{Value, json};
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The script that renders an export (`scripts/mitsuba_peer.py`).
pub const SCRIPT: &str = include_str!("../../scripts/mitsuba_peer.py");

/// How to make the peer available, for the line the bench logs without it.
pub const HOW_TO_ENABLE: &str = "pip install mitsuba (and, for its fast llvm_ad_rgb variant, apt-get install \
                                 libllvm19; otherwise scalar_rgb, 2–4× slower)";

/// Mitsuba's path tracer: unbounded depth, Russian roulette from depth 5 (its default).
const MAX_DEPTH: i32 = -1;
const RR_DEPTH: u32 = 5;

/// Whether `python3 -c "import mitsuba"` succeeds within a few seconds; the reason
/// when it does not.
pub fn available() -> std::result::Result<(), String> {
    let child = Command::new("python3")
        .args(["-c", "import mitsuba"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn();
    let mut child = child.map_err(|e| format!("python3 cannot be started: {e}"))?;
    let t0 = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(status)) if status.success() => return Ok(()),
            Ok(Some(_)) => {
                let mut err = String::new();
                if let Some(mut s) = child.stderr.take() {
                    let _ = s.read_to_string(&mut err);
                }
                let last = err.lines().last().unwrap_or("failed").trim().to_string();
                return Err(format!("python3 -c \"import mitsuba\": {last}"));
            }
            Ok(None) if t0.elapsed() < Duration::from_secs(30) => std::thread::sleep(Duration::from_millis(20)),
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err("python3 -c \"import mitsuba\" did not finish in 30 s".into());
            }
            Err(e) => return Err(format!("python3: {e}")),
        }
    }
}

/// Why the export cannot express `scene`, if it cannot: a material with a normal
/// or bump map, or an emission texture (the peer would render a different scene).
pub fn unsupported(scene: &Scene) -> Option<String> {
    let used = used_materials(scene);
    let bad: Vec<String> = used
        .iter()
        .map(|&m| &scene.materials[m as usize])
        .filter_map(|m| {
            let what = match (&m.surface_map, &m.ke_map) {
                (Some(_), _) => "a normal or bump map",
                (None, Some(_)) => "an emission texture",
                (None, None) => return None,
            };
            Some(format!("'{}' has {what}", m.name))
        })
        .collect();
    (!bad.is_empty())
        .then(|| format!("the export to Mitsuba does not carry shading maps or emission textures: {}", bad.join(", ")))
}

/// The materials some triangle uses, ascending.
fn used_materials(scene: &Scene) -> Vec<u32> {
    let g = &scene.geometry;
    let mut v: Vec<u32> = (0..g.len() as u32).map(|i| g.material(i)).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Mitsuba's perspective sensor for a camera: `to_world` = look_at(origin, target,
/// up), the vertical field of view (`fov_axis` = y), and clip distances that hold
/// the whole scene (the primary ray starts at `near_clip` in Mitsuba).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Sensor {
    pub origin: [f32; 3],
    pub target: [f32; 3],
    pub up: [f32; 3],
    pub fov_y_deg: f32,
    pub near_clip: f32,
    pub far_clip: f32,
}

/// The sensor matching `camera` in a scene of these bounds. Mitsuba's look-at frame
/// (left = up × dir, up′ = dir × left, raster x growing to −left, row 0 on top) is
/// the engine's (right = f × up, up′ = r × f), so the look-at parameters carry over
/// unchanged, with no image flip.
pub fn sensor(camera: &Camera, bounds: (Vec3A, Vec3A)) -> Sensor {
    let centre = 0.5 * (bounds.0 + bounds.1);
    let reach = (camera.eye - centre).length() + 0.5 * (bounds.1 - bounds.0).length();
    Sensor {
        origin: camera.eye.to_array(),
        target: camera.target.to_array(),
        up: camera.up.to_array(),
        fov_y_deg: camera.vfov_deg,
        near_clip: 1e-4 * reach,
        far_clip: 4.0 * reach,
    }
}

/// One exported mesh: the triangles (BVH indices) of one material, with or without
/// per-vertex shading normals.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub material: u32,
    pub vertex_normals: bool,
    /// Texture coordinates, where the material has a colour texture.
    pub uvs: bool,
    pub triangles: Vec<u32>,
}

/// The scene's triangles grouped into meshes by (material, has shading normals,
/// has texture coordinates for a textured material).
pub fn meshes(scene: &Scene) -> Vec<Mesh> {
    let mut out: Vec<Mesh> = Vec::new();
    for (i, p) in scene.geometry.prims().enumerate() {
        let textured = scene.materials[p.material as usize].kd_map.is_some() && p.uvs.is_some();
        let key = (p.material, p.normals.is_some(), textured);
        match out.iter_mut().find(|m| (m.material, m.vertex_normals, m.uvs) == key) {
            Some(m) => m.triangles.push(i as u32),
            None => out.push(Mesh { material: key.0, vertex_normals: key.1, uvs: key.2, triangles: vec![i as u32] }),
        }
    }
    out.sort_by_key(|m| (m.material, m.vertex_normals, m.uvs));
    out
}

/// The mesh as a binary little-endian PLY: three vertices per triangle (positions,
/// normals and texture coordinates where the mesh has them), faces in the
/// triangles' winding. Mitsuba reads a PLY's (u, v) with v = 0 on the image's top
/// row; the engine's v = 0 is its bottom row (OBJ's), so v is written as 1 − v.
pub fn ply(scene: &Scene, mesh: &Mesh) -> Vec<u8> {
    let n = mesh.triangles.len();
    let mut head = format!("ply\nformat binary_little_endian 1.0\nelement vertex {}\n", 3 * n);
    head.push_str("property float x\nproperty float y\nproperty float z\n");
    if mesh.vertex_normals {
        head.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if mesh.uvs {
        head.push_str("property float u\nproperty float v\n");
    }
    head.push_str(&format!("element face {n}\nproperty list uchar int vertex_indices\nend_header\n"));
    let mut b = head.into_bytes();
    let put = |v: Vec3A, b: &mut Vec<u8>| v.to_array().iter().for_each(|c| b.extend(c.to_le_bytes()));
    for &t in &mesh.triangles {
        let v = scene.geometry.vertices(t);
        let normals = scene.geometry.prim(t).normals;
        for k in 0..3 {
            put(v[k], &mut b);
            if let (true, Some(ns)) = (mesh.vertex_normals, normals) {
                put(ns[k], &mut b);
            }
            if let (true, Some(uv)) = (mesh.uvs, scene.geometry.prim(t).uvs) {
                b.extend(uv[k].x.to_le_bytes());
                b.extend((1.0 - uv[k].y).to_le_bytes());
            }
        }
    }
    for i in 0..n as i32 {
        b.push(3);
        for k in 0..3 {
            b.extend((3 * i + k).to_le_bytes());
        }
    }
    b
}

/// A material's BSDF as the script reads it; `texture`, the file holding a textured
/// diffuse material's albedo Kd × map (linear).
fn bsdf_json(m: &Material, texture: Option<&str>) -> Value {
    match m.bsdf {
        Bsdf::Diffuse => json!({"type": "diffuse", "reflectance": m.kd.to_array(), "texture": texture}),
        Bsdf::Mirror => json!({"type": "mirror"}),
        Bsdf::Glass { ior } => json!({"type": "glass", "ior": ior}),
    }
}

/// The width of the map the distant lights are baked into for the peer (a texel
/// is 0.18°, a third of the sun's diameter).
const BAKE_WIDTH: usize = 2048;

/// The scene's distant lights as one Mitsuba `envmap` (Mitsuba takes one
/// environment per scene), written as `envmap.exr` in `dir`: a lone image
/// environment as its own texels, scale and turn (the same file, read the same
/// way); anything else baked ([`crate::scene::distant::bake`]). `None` without
/// distant lights.
fn environment(scene: &Scene, dir: &Path) -> Result<Option<Value>> {
    use crate::scene::distant::{Distant, bake::bake};
    let lights: Vec<Distant> = scene.lights.distant().iter().filter(|d| !d.is_delta()).cloned().collect();
    let lights = lights.as_slice();
    let lone = match lights {
        [Distant::Environment(e)] => e.as_image().filter(|i| i.3.x == i.3.y && i.3.y == i.3.z),
        _ => None,
    };
    let (w, h, texels, scale, angle) = match lone {
        Some((w, h, t, s, a)) => (w, h, t.to_vec(), s.x, a),
        None if lights.is_empty() => return Ok(None),
        None => (BAKE_WIDTH, BAKE_WIDTH / 2 + 1, bake(lights, BAKE_WIDTH, BAKE_WIDTH / 2 + 1), 1.0, 0.0),
    };
    let image = Image { width: w as u32, height: h as u32, pixels: texels };
    image.save(&dir.join("envmap.exr"), 1.0)?;
    Ok(Some(json!({"file": "envmap.exr", "scale": scale, "rotation_deg": angle})))
}

/// The delta lights as Mitsuba's `point`, `spot` and `directional` emitters. A
/// spot's falloff is not glTF's there: Mitsuba ramps linearly in angle from
/// `beam_width` (the inner angle) to `cutoff_angle` (the outer), glTF squares a
/// ramp in cos θ, so a spot is the same light only where its band is narrow.
fn delta_lights(scene: &Scene) -> Vec<Value> {
    use crate::scene::distant::Distant;
    let mut out: Vec<Value> = scene
        .lights
        .distant()
        .iter()
        .filter_map(|d| match d {
            Distant::Sun(s) if s.is_delta() => Some(json!({
                "type": "directional",
                "direction": (-s.direction()).to_array(),
                "irradiance": s.irradiance().to_array(),
            })),
            _ => None,
        })
        .collect();
    for l in scene.lights.punctual() {
        out.push(match &l.cone {
            None => json!({"type": "point", "position": l.position.to_array(), "intensity": l.intensity.to_array()}),
            Some(c) => json!({
                "type": "spot",
                "position": l.position.to_array(),
                "direction": c.axis.to_array(),
                "intensity": l.intensity.to_array(),
                "inner_deg": c.cos_inner.clamp(-1.0, 1.0).acos().to_degrees(),
                "outer_deg": c.cos_outer.clamp(-1.0, 1.0).acos().to_degrees(),
            }),
        });
    }
    out
}

/// What to render: the sample counts, the seed and the thread count.
#[derive(Clone, Debug)]
pub struct Request {
    pub spp: Vec<u32>,
    pub seed: u64,
    pub threads: usize,
}

/// Writes the meshes, `scene.json` and the script into `dir` (an existing folder);
/// returns the JSON's path.
pub fn export(scene: &Scene, dir: &Path, request: &Request) -> Result<PathBuf> {
    let mut shapes = Vec::new();
    for (i, mesh) in meshes(scene).iter().enumerate() {
        let m = &scene.materials[mesh.material as usize];
        let file = format!("mesh_{i}.ply");
        crate::output::write_atomic(&dir.join(&file), &ply(scene, mesh))?;
        let texture = match (&m.kd_map, mesh.uvs) {
            (Some(t), true) => {
                let name = format!("albedo_{}.exr", mesh.material);
                let pixels = t.texels.iter().map(|c| *c * m.kd).collect();
                Image { width: t.width, height: t.height, pixels }.save(&dir.join(&name), 0.0)?;
                Some(name)
            }
            _ => None,
        };
        shapes.push(json!({
            "file": file,
            "material": m.name,
            "bsdf": bsdf_json(m, texture.as_deref()),
            "emission": m.is_emitter().then(|| m.ke.to_array()),
            "vertex_normals": mesh.vertex_normals,
        }));
    }
    let spec = json!({
        "envmap": environment(scene, dir)?,
        "delta_lights": delta_lights(scene),
        "width": scene.camera.width,
        "height": scene.camera.height,
        "camera": sensor(&scene.camera, scene.bounds),
        "spp": request.spp,
        "seed": request.seed,
        "threads": request.threads,
        "max_depth": MAX_DEPTH,
        "rr_depth": RR_DEPTH,
        "shapes": shapes,
    });
    let path = dir.join("scene.json");
    let text = serde_json::to_string_pretty(&spec).map_err(|e| Error::file(&path, format!("cannot encode: {e}")))?;
    crate::output::write_atomic(&path, text.as_bytes())?;
    crate::output::write_atomic(&dir.join("mitsuba_peer.py"), SCRIPT.as_bytes())?;
    Ok(path)
}

/// One render of the peer.
pub struct PeerRender {
    pub spp: u32,
    /// `mi.render` and the wait for the image, without loading the scene.
    pub seconds: f64,
    pub image: Image,
}

/// The peer's renders, with the Mitsuba variant and thread count they ran with.
pub struct PeerRun {
    pub variant: String,
    pub threads: usize,
    pub renders: Vec<PeerRender>,
}

/// Renders `scene` with the peer at each requested sample count, in a temporary
/// folder removed afterwards (kept, and named in the error, when the peer failed).
/// `log` receives Mitsuba's own output lines and one line per render. An error
/// says why there are no peer results; nothing here panics on the peer's output.
pub fn render(scene: &Scene, request: &Request, log: &dyn Fn(&str)) -> std::result::Result<PeerRun, String> {
    if let Some(why) = unsupported(scene) {
        return Err(why);
    }
    let dir = temp_dir().map_err(|e| e.to_string())?;
    let result = export(scene, &dir, request).map_err(|e| e.to_string()).and_then(|json| run_script(&json, log));
    let result = result.and_then(|(variant, threads, done)| {
        let renders = load_renders(&done, scene, request)?;
        Ok(PeerRun { variant, threads, renders })
    });
    match result {
        Ok(run) => {
            let _ = std::fs::remove_dir_all(&dir);
            Ok(run)
        }
        Err(e) => Err(format!("{e} (the export is left in {})", dir.display())),
    }
}

/// A new, empty folder under the system's temporary folder.
fn temp_dir() -> Result<PathBuf> {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    let dir = std::env::temp_dir().join(format!("icpreview-mitsuba-{}-{nanos}", std::process::id()));
    std::fs::create_dir(&dir).map_err(|e| Error::io(&dir, "cannot create the folder", e))?;
    Ok(dir)
}

/// One render line of the script: (spp, seconds, image path).
type Done = (u32, f64, PathBuf);

/// Runs the script on the export; returns the variant, the thread count and the
/// renders it reported. Its standard error is kept for the message when it fails.
fn run_script(json: &Path, log: &dyn Fn(&str)) -> std::result::Result<(String, usize, Vec<Done>), String> {
    let script = json.with_file_name("mitsuba_peer.py");
    let mut child = Command::new("python3")
        .arg(&script)
        .arg(json)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("python3 cannot be started: {e}"))?;
    let mut stderr = child.stderr.take().ok_or("no standard error from python3")?;
    let errors = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let (mut variant, mut threads, mut done) = (None, 0usize, Vec::new());
    let stdout = child.stdout.take().ok_or("no standard output from python3")?;
    for line in std::io::BufReader::new(stdout).lines() {
        let Ok(line) = line else { break };
        match parse_line(&line) {
            Some(Line::Header(v, t)) => {
                log(&format!("mitsuba: variant {v}, {t} threads"));
                (variant, threads) = (Some(v), t);
            }
            Some(Line::Render(d)) => {
                log(&format!("mitsuba: {} spp in {:.2}s", d.0, d.1));
                done.push(d);
            }
            None if !line.trim().is_empty() => log(&format!("mitsuba: {}", line.trim_end())),
            None => {}
        }
    }
    let status = child.wait().map_err(|e| format!("python3: {e}"))?;
    let err = errors.join().unwrap_or_default();
    if !status.success() {
        let tail: Vec<&str> = err.lines().rev().take(6).collect::<Vec<_>>().into_iter().rev().collect();
        return Err(format!("the Mitsuba peer failed ({status}): {}", tail.join(" | ")));
    }
    let variant = variant.ok_or("the Mitsuba peer did not report its variant")?;
    Ok((variant, threads, done))
}

/// A line of the script's standard output that is its own.
#[derive(Debug, PartialEq)]
enum Line {
    Header(String, usize),
    Render(Done),
}

/// The script's JSON lines: `{"variant", "threads"}` or `{"spp", "seconds", "path"}`;
/// `None` for anything else (Mitsuba's log).
fn parse_line(line: &str) -> Option<Line> {
    let v: Value = serde_json::from_str(line.trim()).ok()?;
    if let (Some(variant), Some(threads)) = (v["variant"].as_str(), v["threads"].as_u64()) {
        return Some(Line::Header(variant.to_string(), threads as usize));
    }
    let spp = u32::try_from(v["spp"].as_u64()?).ok()?;
    let seconds = v["seconds"].as_f64().filter(|s| s.is_finite() && *s >= 0.0)?;
    Some(Line::Render((spp, seconds, PathBuf::from(v["path"].as_str()?))))
}

/// The images of the renders, one per requested sample count, each of the scene's
/// size.
fn load_renders(done: &[Done], scene: &Scene, request: &Request) -> std::result::Result<Vec<PeerRender>, String> {
    let mut out = Vec::new();
    for &spp in &request.spp {
        let Some((_, seconds, path)) = done.iter().find(|d| d.0 == spp) else {
            return Err(format!("the Mitsuba peer gave no {spp} spp render"));
        };
        let image = Image::load(path).map_err(|e| e.to_string())?;
        if (image.width, image.height) != (scene.camera.width, scene.camera.height) {
            return Err(format!(
                "{}: {}×{}, not the scene's {}×{}",
                path.display(),
                image.width,
                image.height,
                scene.camera.width,
                scene.camera.height
            ));
        }
        out.push(PeerRender { spp, seconds: *seconds, image });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;
    use std::collections::HashMap;

    fn scene(name: &str) -> Scene {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
        crate::settings::load(&root).expect("the shipped scene loads").0
    }

    /// A PLY as `ply` writes it, read back: each face's three vertices (positions,
    /// and normals where the file has them).
    fn read_ply(bytes: &[u8]) -> Vec<([Vec3A; 3], Option<[Vec3A; 3]>)> {
        let end = b"end_header\n";
        let at = bytes.windows(end.len()).position(|w| w == end).expect("a header") + end.len();
        let head = std::str::from_utf8(&bytes[..at]).unwrap();
        let count = |e: &str| -> usize {
            let l = head.lines().find(|l| l.starts_with(&format!("element {e} "))).unwrap();
            l.rsplit(' ').next().unwrap().parse().unwrap()
        };
        let (nv, nf, normals) = (count("vertex"), count("face"), head.contains("property float nx"));
        let floats = if normals { 6 } else { 3 };
        let f32_at = |i: usize| f32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
        let vec_at = |i: usize| Vec3A::new(f32_at(i), f32_at(i + 4), f32_at(i + 8));
        let vertex = |k: usize| {
            let i = at + 4 * floats * k;
            (vec_at(i), normals.then(|| vec_at(i + 12)))
        };
        let faces = at + 4 * floats * nv;
        assert_eq!(bytes.len(), faces + 13 * nf, "the file ends after its faces");
        (0..nf)
            .map(|f| {
                let i = faces + 13 * f;
                assert_eq!(bytes[i], 3, "triangles only");
                let idx =
                    [0, 1, 2].map(|k| i32::from_le_bytes(bytes[i + 1 + 4 * k..i + 5 + 4 * k].try_into().unwrap()));
                let vs = idx.map(|j| vertex(j as usize));
                (vs.map(|v| v.0), normals.then(|| vs.map(|v| v.1.unwrap())))
            })
            .collect()
    }

    fn bits(v: &[Vec3A; 3]) -> [u32; 9] {
        let a: Vec<u32> = v.iter().flat_map(|p| p.to_array()).map(f32::to_bits).collect();
        a.try_into().unwrap()
    }

    #[test]
    fn the_meshes_hold_every_triangle_once_with_its_material_and_normals() {
        // The caustics box has mirror, glass with `vn` normals, the light and the walls.
        let s = scene("cornell-caustics");
        let mut found: HashMap<([u32; 9], u32), usize> = HashMap::new();
        let meshes = meshes(&s);
        assert!(meshes.iter().any(|m| m.vertex_normals) && meshes.iter().any(|m| !m.vertex_normals));
        for mesh in &meshes {
            let faces = read_ply(&ply(&s, mesh));
            assert_eq!(faces.len(), mesh.triangles.len());
            for (f, &t) in faces.iter().zip(&mesh.triangles) {
                assert_eq!(f.1.is_some(), mesh.vertex_normals);
                assert_eq!(f.1, s.geometry.prim(t).normals, "normals carried exactly");
                *found.entry((bits(&f.0), mesh.material)).or_default() += 1;
            }
        }
        assert_eq!(found.values().sum::<usize>(), s.geometry.len());
        for (i, p) in s.geometry.prims().enumerate() {
            let v = s.geometry.vertices(i as u32);
            assert_eq!(found.get(&(bits(&v), p.material)), Some(&1), "triangle {i} once, with its material");
        }
    }

    /// Mitsuba's perspective sensor: look_at(origin, target, up) has columns
    /// (left = normalize(up × dir), dir × left, dir); a film position (sx, sy) ∈
    /// [0,1]² maps to the camera-space direction (tan_x (1 − 2sx), tan_y (1 − 2sy), 1)
    /// with tan_y = tan(fov_y/2), tan_x = tan_y · W/H (fov_axis y).
    fn mitsuba_direction(s: &Sensor, width: u32, height: u32, raster: Vec2) -> Vec3A {
        let (o, t, up) = (Vec3A::from(s.origin), Vec3A::from(s.target), Vec3A::from(s.up));
        let dir = (t - o).normalize();
        let left = up.cross(dir).normalize();
        let new_up = dir.cross(left);
        let tan_y = (0.5 * s.fov_y_deg.to_radians()).tan();
        let tan_x = tan_y * width as f32 / height as f32;
        let (sx, sy) = (raster.x / width as f32, raster.y / height as f32);
        (tan_x * (1.0 - 2.0 * sx) * left + tan_y * (1.0 - 2.0 * sy) * new_up + dir).normalize()
    }

    #[test]
    fn the_sensor_sends_the_centre_and_the_corners_where_the_camera_does() {
        let cornell = scene("cornell-box");
        let tilted = Camera::new(
            Vec3A::new(-17.0, -11.0, 0.0),
            Vec3A::new(5.0, -9.0, 2.0),
            Vec3A::new(0.3, 1.0, 0.1),
            60.0,
            200,
            150,
        );
        for cam in [cornell.camera.clone(), tilted] {
            let s = sensor(&cam, cornell.bounds);
            let (w, h) = (cam.width as f32, cam.height as f32);
            for r in [(0.5 * w, 0.5 * h), (0.0, 0.0), (w, 0.0), (0.0, h), (w, h), (0.25 * w, 0.8 * h)] {
                let r = Vec2::new(r.0, r.1);
                let (a, b) = (mitsuba_direction(&s, cam.width, cam.height, r), cam.direction(r));
                assert!((a - b).length() < 1e-5, "{r}: mitsuba {a} engine {b}");
            }
        }
        // The Cornell box: the image's left edge looks at the red wall (x < 0).
        let s = sensor(&cornell.camera, cornell.bounds);
        assert!(mitsuba_direction(&s, 256, 256, Vec2::new(0.0, 128.0)).x < 0.0);
        // The clip range holds the whole scene.
        let eye = cornell.camera.eye;
        let far = [cornell.bounds.0, cornell.bounds.1].iter().map(|c| (*c - eye).length()).fold(0.0, f32::max);
        assert!(s.near_clip < 0.1 && s.far_clip > 2.0 * far);
    }

    #[test]
    fn the_export_describes_the_materials_and_refuses_what_it_cannot_express() {
        let s = scene("cornell-caustics");
        let dir = temp_dir().unwrap();
        let request = Request { spp: vec![4, 16], seed: 7, threads: 2 };
        let path = export(&s, &dir, &request).unwrap();
        let spec: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("mitsuba_peer.py")).unwrap(), SCRIPT);
        assert_eq!(
            (spec["spp"].clone(), spec["seed"].clone(), spec["threads"].clone()),
            (json!([4, 16]), json!(7), json!(2))
        );
        let shapes = spec["shapes"].as_array().unwrap();
        let by = |name: &str| shapes.iter().find(|sh| sh["material"] == name).unwrap();
        assert_eq!(by("glass")["bsdf"], json!({"type": "glass", "ior": 1.5}));
        assert_eq!(by("mirror")["bsdf"], json!({"type": "mirror"}));
        assert_eq!(
            by("light")["emission"],
            json!(s.materials.iter().find(|m| m.name == "light").unwrap().ke.to_array())
        );
        assert!(shapes.iter().filter(|sh| !sh["emission"].is_null()).all(|sh| sh["material"] == "light"));
        for sh in shapes {
            assert!(dir.join(sh["file"].as_str().unwrap()).is_file());
        }
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(unsupported(&s), None);
        let mapped = unsupported(&scene("normal-map")).expect("a normal map is refused");
        assert!(mapped.contains("normal or bump map"), "{mapped}");
    }

    #[test]
    fn the_scripts_lines_are_read_and_its_failures_reported() {
        assert_eq!(
            parse_line(r#"{"variant": "scalar_rgb", "threads": 2}"#),
            Some(Line::Header("scalar_rgb".into(), 2))
        );
        assert_eq!(
            parse_line(r#"{"spp": 16, "seconds": 1.5, "path": "/tmp/a.exr"}"#),
            Some(Line::Render((16, 1.5, PathBuf::from("/tmp/a.exr"))))
        );
        for other in ["2025-01-01 INFO  main  [Scene] loading", r#"{"spp": 16, "seconds": -1, "path": "a"}"#, "{"] {
            assert_eq!(parse_line(other), None, "{other}");
        }
        // A script that crashes, and one that reports a render it did not write:
        // errors naming the cause, never a panic.
        if Command::new("python3").arg("-c").arg("pass").status().map_or(true, |s| !s.success()) {
            eprintln!("python3 is not installed: the script failures are not exercised");
            return;
        }
        let s = scene("cornell-box");
        let request = Request { spp: vec![4], seed: 0, threads: 1 };
        for (body, expect) in [
            ("import sys\nprint('boom: no mitsuba here', file=sys.stderr)\nsys.exit(3)\n", "boom: no mitsuba here"),
            (
                "import json\nprint(json.dumps({'variant': 'x', 'threads': 1}))\n\
                 print(json.dumps({'spp': 4, 'seconds': 0.1, 'path': '/nonexistent/a.exr'}))\n",
                "/nonexistent/a.exr",
            ),
        ] {
            let dir = temp_dir().unwrap();
            let json = export(&s, &dir, &request).unwrap();
            std::fs::write(dir.join("mitsuba_peer.py"), body).unwrap();
            let got = run_script(&json, &|_| {}).and_then(|(_, _, done)| load_renders(&done, &s, &request).map(|_| ()));
            let e = got.expect_err("the failure is reported");
            assert!(e.contains(expect), "{e}");
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
}
