//! Helpers shared by the integration tests: scenes built in code, scene files
//! written to temporary directories (glTF ones assembled by hand: `.glb`, base64,
//! PNG), the project root, and a path-traced reference.
// Each test binary uses its own part of these helpers.
#![allow(dead_code)]

use glam::Vec3A;
use icpreview::scene::{Bsdf, Camera, Material, Scene, TriangleInput};
use icpreview::settings::RenderSettings;
use std::path::{Path, PathBuf};

/// The project root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty temporary directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("icpreview-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `name` = `text` into `dir`, returning the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The `[[lights]]` table of a sun of irradiance `e` (all channels) at `angle`
/// radians from the zenith, in the x–y plane: the plane scenes' sun.
pub fn sun_lights(e: f32, angle: f32) -> String {
    format!(
        "[[lights]]\ntype = \"sun\"\ndirection = [{}, {}, 0]\nirradiance = [{e}, {e}, {e}]\n",
        angle.sin(),
        angle.cos()
    )
}

/// A horizontal square of side 4 at y = 0 (Kd `kd`), seen from above by a camera
/// that sees nothing else, with the scene file's `lights` text; in a fresh folder
/// (its `scene.toml`).
pub fn plane_scene(name: &str, kd: f32, lights: &str) -> PathBuf {
    let d = temp_dir(name);
    write(&d, "p.obj", "mtllib p.mtl\nv -2 0 -2\nv -2 0 2\nv 2 0 2\nv 2 0 -2\nusemtl grey\nf 1 2 3 4\n");
    write(&d, "p.mtl", &format!("newmtl grey\nKd {kd} {kd} {kd}\n"));
    let camera =
        "[camera]\neye = [0, 3, 0.01]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nvfov_deg = 30\nwidth = 24\nheight = 24\n";
    write(&d, "scene.toml", &format!("obj = \"p.obj\"\n{camera}\n{lights}"));
    d
}

/// The image of `scene` with the path tracer, or the default cached pipeline
/// (the photon integrator with the cache), at `spp` and `seed`.
pub fn render_pipeline(
    scene: Scene,
    mut s: RenderSettings,
    cached: bool,
    spp: u32,
    seed: u64,
) -> icpreview::render::Image {
    s.spp = spp;
    s.seed = seed;
    if cached {
        s.integrator = icpreview::settings::IntegratorKind::Photon;
        s.ic.enabled = true;
    } else {
        s.integrator = icpreview::settings::IntegratorKind::Path;
    }
    icpreview::render::render_scene(std::sync::Arc::new(scene), s, &|_, _, _| {}).image
}

/// A valid camera.json text.
pub const CAMERA_JSON: &str =
    r#"{"eye": [0, 0, 3.9], "target": [0, 0, 0], "up": [0, 1, 0], "vfov_deg": 40, "width": 16, "height": 16}"#;

/// A material.
pub fn material(name: &str, bsdf: Bsdf, kd: f32, ke: f32) -> Material {
    Material { name: name.into(), bsdf, kd: Vec3A::splat(kd), ke: Vec3A::splat(ke), ..Material::default_diffuse() }
}

/// The two triangles of the quad (a, b, c, d), wound a → b → c → d: front side
/// = cross(b − a, c − a).
pub fn quad(a: Vec3A, b: Vec3A, c: Vec3A, d: Vec3A, material: u32) -> [TriangleInput; 2] {
    [
        TriangleInput { v: [a, b, c], normals: None, uvs: None, material, base: None },
        TriangleInput { v: [a, c, d], normals: None, uvs: None, material, base: None },
    ]
}

/// The six faces of the cube [−1, 1]³, all facing inwards.
pub fn inward_cube(material: u32) -> Vec<TriangleInput> {
    let v = |x: f32, y: f32, z: f32| Vec3A::new(x, y, z);
    let faces = [
        // floor y = −1, normal +y
        quad(v(-1., -1., -1.), v(-1., -1., 1.), v(1., -1., 1.), v(1., -1., -1.), material),
        // ceiling y = 1, normal −y
        quad(v(-1., 1., -1.), v(1., 1., -1.), v(1., 1., 1.), v(-1., 1., 1.), material),
        // x = −1, normal +x
        quad(v(-1., -1., -1.), v(-1., 1., -1.), v(-1., 1., 1.), v(-1., -1., 1.), material),
        // x = 1, normal −x
        quad(v(1., -1., -1.), v(1., -1., 1.), v(1., 1., 1.), v(1., 1., -1.), material),
        // z = −1, normal +z
        quad(v(-1., -1., -1.), v(1., -1., -1.), v(1., 1., -1.), v(-1., 1., -1.), material),
        // z = 1, normal −z
        quad(v(-1., -1., 1.), v(-1., 1., 1.), v(1., 1., 1.), v(1., -1., 1.), material),
    ];
    faces.into_iter().flatten().collect()
}

/// A scene from triangles and materials, camera at the origin looking down −z.
pub fn scene(tris: Vec<TriangleInput>, materials: Vec<Material>, size: u32) -> Scene {
    let camera = Camera::new(Vec3A::new(0.0, 0.0, 0.5), Vec3A::new(0.0, 0.0, -1.0), Vec3A::Y, 70.0, size, size);
    Scene::build("test".into(), "test".into(), tris, materials, camera).unwrap()
}

/// Mean and standard error of the mean of a set of values.
pub fn mean_and_se(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Irradiance at x (normal n) from a Lambertian polygon of radiance `le` seen entirely
/// above the tangent plane (Lambert 1760; Arvo 1995): E = (Le/2) Σᵢ Θᵢ (n · Γᵢ), Θᵢ
/// the angle between consecutive vertices seen from x, Γᵢ = normalize(vᵢ × vᵢ₊₁).
pub fn lambert_polygon(x: Vec3A, n: Vec3A, verts: &[Vec3A], le: f32) -> f64 {
    let mut sum = 0.0f64;
    for i in 0..verts.len() {
        let a = (verts[i] - x).normalize();
        let b = (verts[(i + 1) % verts.len()] - x).normalize();
        let theta = (a.dot(b) as f64).clamp(-1.0, 1.0).acos();
        let gamma = a.cross(b).normalize();
        sum += theta * n.dot(gamma) as f64;
    }
    0.5 * le as f64 * sum.abs()
}

/// A final gather at x whose radiance is the emission of each ray's first hit (front
/// side), 0 elsewhere: a brute-force oracle that leaves only the estimators' error.
pub fn oracle_gather(
    scene: &Scene,
    fg: &icpreview::photon::gather::FinalGather,
    x: Vec3A,
    n: Vec3A,
    seed: u64,
) -> icpreview::photon::gather::Gather {
    let mut rng = icpreview::sampling::Rng::new(seed, 0, 0);
    let alloc = fg.uniform_allocation();
    fg.gather_with(&alloc, x, Vec3A::ZERO, n, &mut rng, |o, d, _| {
        match scene.geometry.intersect(&obvhs::ray::Ray::new(o, d, 0.0, f32::INFINITY)) {
            None => (Vec3A::ZERO, f32::INFINITY, Vec3A::ZERO, 1),
            Some(hit) => {
                let hn = if hit.ng.dot(d) < 0.0 { hit.ng } else { -hit.ng };
                let mat = scene.material(&hit);
                let l = if hit.front && mat.is_emitter() { mat.ke } else { Vec3A::ZERO };
                (l, hit.t, hn, 1)
            }
        }
    })
}

/// A path-traced reference of `scene` as its own settings frame it (camera size,
/// max depth), from two independent halves of `spp_half` samples each (seeds 1 and
/// 2): their mean image, per channel the standard error of its image mean, and the
/// relative MSE its per-pixel noise adds to any comparison with it
/// ([`icpreview::metrics::noise_relmse`]).
///
/// The image mean is (1/N) Σ_p (A_p + B_p)/2 over N pixels; pixels are independent,
/// so Var(mean_A − mean_B) = (1/N²) Σ_p Var(A_p − B_p), estimated by Σ_p (A_p − B_p)²,
/// and the mean of both halves has a quarter of that variance:
/// SE = √(Σ_p (A_p − B_p)²) / (2N).
pub fn path_reference(scene: &Scene, spp_half: u32) -> (icpreview::render::Image, [f64; 3], f64) {
    use icpreview::render::{PathTracer, RenderOptions, render};
    let pt = PathTracer { max_depth: RenderSettings::default().max_depth, ..PathTracer::default() };
    let half = |seed| render(scene, &pt, RenderOptions::new(spp_half, seed), &|_, _| {}).0;
    let (a, b) = (half(1), half(2));
    let mut mean = a.clone();
    let mut sq = [0.0f64; 3];
    for ((m, p), q) in mean.pixels.iter_mut().zip(&a.pixels).zip(&b.pixels) {
        *m = 0.5 * (*p + *q);
        for c in 0..3 {
            sq[c] += ((p[c] - q[c]) as f64).powi(2);
        }
    }
    let n = a.pixels.len() as f64;
    let noise = icpreview::metrics::noise_relmse(&a, &b, &mean).expect("same sizes");
    (mean, sq.map(|s| s.sqrt() / (2.0 * n)), noise)
}

/// A `.glb`: the 12-byte header, the JSON chunk padded with spaces, the BIN chunk
/// padded with zeros.
pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |b: &[u8], with: u8| {
        let mut v = b.to_vec();
        while !v.len().is_multiple_of(4) {
            v.push(with);
        }
        v
    };
    let (json, bin) = (pad(json, b' '), pad(bin, 0));
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json);
    if !bin.is_empty() {
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(&bin);
    }
    out
}

/// Base64 (standard alphabet, padded).
pub fn b64(bytes: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n =
            (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A PNG of `w` × `h` RGB texels.
pub fn png(w: u32, h: u32, rgb: &[u8]) -> Vec<u8> {
    let img = image::RgbImage::from_raw(w, h, rgb.to_vec()).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb8(img).write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}
