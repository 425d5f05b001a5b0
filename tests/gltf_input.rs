//! glTF 2.0 input: small files built in the tests (JSON with a data-URI or an
//! external buffer, and `.glb` assembled by hand) load into the triangles,
//! materials, lights and camera the glTF mapping gives, and every kind of bad
//! input fails with an error naming the file and the thing, never a panic.

mod common;
use common::*;
use glam::{Vec2, Vec3A};
use icpreview::scene::distant::Distant;
use icpreview::scene::surface_map::SurfaceMap;
use icpreview::scene::{Bsdf, Scene};
use serde_json::{Value, json};
use std::f32::consts::FRAC_1_SQRT_2;
use std::path::{Path, PathBuf};

/// A glTF file under construction: one binary buffer with its views and
/// accessors, and the rest of its JSON.
#[derive(Clone)]
struct Gltf {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    rest: Value,
}

/// Where the buffer goes.
#[derive(Clone, Copy, Debug)]
enum Storage {
    DataUri,
    External,
    Glb,
}

impl Gltf {
    fn new(rest: Value) -> Self {
        Self { bin: Vec::new(), views: Vec::new(), accessors: Vec::new(), rest }
    }

    /// A buffer view of `bytes` (4-byte aligned), its index.
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats<const N: usize>(&mut self, v: &[[f32; N]], ty: &str, min_max: bool) -> usize {
        let bytes: Vec<u8> = v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let mut a = json!({"bufferView": view, "componentType": 5126, "count": v.len(), "type": ty});
        if min_max {
            let lo: Vec<f32> = (0..N).map(|k| v.iter().map(|e| e[k]).fold(f32::INFINITY, f32::min)).collect();
            let hi: Vec<f32> = (0..N).map(|k| v.iter().map(|e| e[k]).fold(f32::NEG_INFINITY, f32::max)).collect();
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessor(a)
    }

    fn positions(&mut self, v: &[[f32; 3]]) -> usize {
        self.floats(v, "VEC3", true)
    }

    fn indices(&mut self, idx: &[u16]) -> usize {
        let bytes: Vec<u8> = idx.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessor(json!({"bufferView": view, "componentType": 5123, "count": idx.len(), "type": "SCALAR"}))
    }

    /// The whole JSON, its buffer at `uri` (none: the `.glb`'s BIN chunk).
    fn json(&self, uri: Option<String>) -> Value {
        let mut j = self.rest.clone();
        j["asset"] = json!({"version": "2.0"});
        let mut buffer = json!({"byteLength": self.bin.len()});
        if let Some(u) = uri {
            buffer["uri"] = json!(u);
        }
        if !self.bin.is_empty() {
            j["buffers"] = json!([buffer]);
            j["bufferViews"] = json!(self.views);
            j["accessors"] = json!(self.accessors);
        }
        j
    }

    /// Writes the file as `stem` with its buffer stored as `how`; its path.
    fn write(&self, dir: &Path, stem: &str, how: Storage) -> PathBuf {
        let (path, bytes) = match how {
            Storage::DataUri => {
                let uri = format!("data:application/octet-stream;base64,{}", b64(&self.bin));
                (dir.join(format!("{stem}.gltf")), self.json(Some(uri)).to_string().into_bytes())
            }
            Storage::External => {
                std::fs::write(dir.join(format!("{stem}.bin")), &self.bin).unwrap();
                (dir.join(format!("{stem}.gltf")), self.json(Some(format!("{stem}.bin"))).to_string().into_bytes())
            }
            Storage::Glb => (dir.join(format!("{stem}.glb")), glb(self.json(None).to_string().as_bytes(), &self.bin)),
        };
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

/// The unit quad z = 0 (counter-clockwise seen from +z), two indexed triangles,
/// with normals +z and glTF UVs; the primitive's JSON.
fn quad(g: &mut Gltf, material: Option<usize>) -> Value {
    let p = g.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
    let n = g.floats(&[[0.0, 0.0, 1.0]; 4], "VEC3", false);
    let uv = g.floats(&[[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.25, 0.0]], "VEC2", false);
    let i = g.indices(&[0, 1, 2, 0, 2, 3]);
    let mut prim = json!({"attributes": {"POSITION": p, "NORMAL": n, "TEXCOORD_0": uv}, "indices": i});
    if let Some(m) = material {
        prim["material"] = json!(m);
    }
    prim
}

/// An emissive material, so that a scene of it alone has a light.
fn lamp(name: &str) -> Value {
    json!({"name": name, "emissiveFactor": [1.0, 1.0, 1.0], "pbrMetallicRoughness": {"metallicFactor": 0.0}})
}

/// The quad under a child node (translation, rotation, scale) of a parent node
/// given by a matrix.
fn transformed_quad() -> Gltf {
    let mut g = Gltf::new(json!({}));
    let prim = quad(&mut g, Some(0));
    let s = FRAC_1_SQRT_2;
    g.rest = json!({
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            // (x, y, z) → (x + 10, y, 2z), column-major.
            {"name": "parent", "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 2, 0, 10, 0, 0, 1], "children": [1]},
            // T(1, 2, 3) · R_z(90°) · S(2).
            {"name": "child", "mesh": 0, "translation": [1, 2, 3], "rotation": [0, 0, s, s], "scale": [2, 2, 2]},
        ],
        "meshes": [{"name": "Quad", "primitives": [prim]}],
        "materials": [lamp("Lamp")],
    });
    g
}

fn load(p: &Path) -> Result<Scene, String> {
    icpreview::settings::load(p).map(|(s, _)| s).map_err(|e| e.to_string())
}

/// Fails unless loading `p` gives an error containing the file's name and every
/// one of `needles`.
fn expect_error(p: &Path, needles: &[&str]) -> String {
    let msg = match load(p) {
        Ok(_) => panic!("{} should not load", p.display()),
        Err(m) => m,
    };
    let file = p.file_name().unwrap().to_string_lossy();
    assert!(msg.contains(&*file), "the error names no file: {msg}");
    for n in needles {
        assert!(msg.contains(n), "the error should contain {n:?}: {msg}");
    }
    msg
}

/// Every triangle's corners, normals and UVs, sorted (the BVH may reorder them).
fn triangles(s: &Scene) -> Vec<Vec<u32>> {
    let mut out: Vec<Vec<u32>> = (0..s.geometry.len() as u32)
        .map(|i| {
            let p = s.geometry.prim(i);
            let mut f: Vec<f32> = s.geometry.vertices(i).iter().flat_map(|v| v.to_array()).collect();
            f.extend(p.normals.iter().flatten().flat_map(|n| n.to_array()));
            f.extend(p.uvs.iter().flatten().flat_map(|u| u.to_array()));
            f.into_iter().map(f32::to_bits).collect()
        })
        .collect();
    out.sort();
    out
}

fn close(a: Vec3A, b: Vec3A) -> bool {
    (a - b).length() < 1e-5
}

#[test]
fn a_transformed_quad_lands_where_its_nodes_put_it() {
    let d = temp_dir("gltf-transform");
    let s = load(&transformed_quad().write(&d, "q", Storage::DataUri)).unwrap();
    assert_eq!(s.geometry.len(), 2);
    // By hand: S(2), R_z(90°): (x, y) → (−y, x), T(1, 2, 3), then the parent.
    let expect =
        [Vec3A::new(11.0, 2.0, 6.0), Vec3A::new(11.0, 4.0, 6.0), Vec3A::new(9.0, 4.0, 6.0), Vec3A::new(9.0, 2.0, 6.0)];
    for i in 0..2 {
        let v = s.geometry.vertices(i);
        for c in v {
            assert!(expect.iter().any(|e| close(*e, c)), "vertex {c} is not one of the quad's corners");
        }
        let p = s.geometry.prim(i);
        assert!(close(p.ng, Vec3A::Z), "the front face stays +z: {}", p.ng);
        for n in p.normals.unwrap() {
            assert!(close(n, Vec3A::Z), "normal {n}");
        }
    }
    // Every corner is used.
    let all: Vec<Vec3A> = (0..2).flat_map(|i| s.geometry.vertices(i)).collect();
    assert!(expect.iter().all(|e| all.iter().any(|v| close(*v, *e))));
    // glTF's v runs down: (0.25, 0) is stored as (0.25, 1).
    let uvs: Vec<Vec2> = (0..2).flat_map(|i| s.geometry.prim(i).uvs.unwrap()).collect();
    assert!(uvs.iter().any(|u| (*u - Vec2::new(0.25, 1.0)).length() < 1e-6), "{uvs:?}");
    assert!(uvs.iter().any(|u| (*u - Vec2::new(0.0, 0.0)).length() < 1e-6), "{uvs:?}");
}

#[test]
fn data_uri_external_buffer_and_glb_give_identical_triangles() {
    let d = temp_dir("gltf-storage");
    let g = transformed_quad();
    let tris: Vec<_> = [Storage::DataUri, Storage::External, Storage::Glb]
        .into_iter()
        .map(|how| triangles(&load(&g.write(&d, &format!("q-{how:?}"), how)).unwrap()))
        .collect();
    assert_eq!(tris[0].len(), 2);
    assert_eq!(tris[0], tris[1], "external buffer");
    assert_eq!(tris[0], tris[2], ".glb");
}

#[test]
fn a_mirroring_matrix_keeps_the_front_and_normals_follow_the_inverse_transpose() {
    let d = temp_dir("gltf-mirror");
    let mut g = Gltf::new(json!({}));
    let p = g.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]);
    let n = g.floats(&[[FRAC_1_SQRT_2, 0.0, FRAC_1_SQRT_2]; 3], "VEC3", false);
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "scale": [-2, 1, 1]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p, "NORMAL": n}, "material": 0}]}],
        "materials": [lamp("Lamp")],
    });
    let s = load(&g.write(&d, "m", Storage::Glb)).unwrap();
    let prim = s.geometry.prim(0);
    // Mirrored in x, the triangle still faces +z (its corners swapped).
    assert!(close(prim.ng, Vec3A::Z), "{}", prim.ng);
    // (1, 0, 1)/√2 by the inverse transpose of diag(−2, 1, 1): (−0.5, 0, 1), renormalised.
    let expect = Vec3A::new(-0.5, 0.0, 1.0).normalize();
    for n in prim.normals.unwrap() {
        assert!(close(n, expect), "{n} vs {expect}");
    }
}

#[test]
fn strips_fans_and_skipped_lines() {
    let d = temp_dir("gltf-modes");
    let mut g = Gltf::new(json!({}));
    let p = g.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]);
    let fan = g.positions(&[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]]);
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": p}, "mode": 5, "material": 0},
            {"attributes": {"POSITION": fan}, "mode": 6, "material": 0},
            {"attributes": {"POSITION": p}, "mode": 1, "material": 0},
            {"attributes": {"POSITION": p}, "mode": 0, "material": 0},
        ]}],
        "materials": [lamp("Lamp")],
    });
    let s = load(&g.write(&d, "strip", Storage::DataUri)).unwrap();
    assert_eq!(s.geometry.len(), 4, "two strip and two fan triangles");
    for i in 0..4 {
        assert!(close(s.geometry.prim(i).ng, Vec3A::Z), "every triangle wound to face +z");
    }
    let w = s.report.warnings.join("\n");
    assert!(w.contains("strip.gltf") && w.contains("2 primitive(s) of points or lines"), "{w}");
}

#[test]
fn an_index_count_not_a_multiple_of_three_drops_its_tail() {
    let d = temp_dir("gltf-tail");
    let mut g = Gltf::new(json!({}));
    let p = g.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let i = g.indices(&[0, 1, 2, 0, 1]);
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "Tri", "primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": 0}]}],
        "materials": [lamp("Lamp")],
    });
    let s = load(&g.write(&d, "tail", Storage::Glb)).unwrap();
    assert_eq!(s.geometry.len(), 1);
    let w = s.report.warnings.join("\n");
    assert!(w.contains("mesh #0 'Tri', primitive 0: 2 index(es) after the last whole triangle dropped"), "{w}");
}

/// A scene of one quad under a camera node (or none) and the given nodes ahead of it.
fn camera_scene(cameras: Value, mut nodes: Vec<Value>) -> Gltf {
    let mut g = Gltf::new(json!({}));
    let prim = quad(&mut g, Some(0));
    nodes.push(json!({"mesh": 0}));
    let roots: Vec<usize> = (0..nodes.len()).filter(|&k| nodes.iter().all(|n| !children_of(n).contains(&k))).collect();
    g.rest = json!({
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": [{"primitives": [prim]}],
        "materials": [lamp("Lamp")],
        "cameras": cameras,
    });
    g
}

fn children_of(n: &Value) -> Vec<usize> {
    n["children"]
        .as_array()
        .map(|c| c.iter().filter_map(|k| k.as_u64()).map(|k| k as usize).collect())
        .unwrap_or_default()
}

#[test]
fn the_first_perspective_camera_in_node_order_is_used() {
    let d = temp_dir("gltf-camera");
    let s = FRAC_1_SQRT_2;
    let cameras = json!([
        {"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}},
        {"name": "Main", "type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.5, "znear": 0.1}},
        {"type": "perspective", "perspective": {"yfov": 0.3, "znear": 0.1}},
    ]);
    let nodes = vec![
        json!({"camera": 0}),
        // R_y(90°) carries the child's −z view to −x and its (0, 0, 5) to (5, 0, 0).
        json!({"rotation": [0, s, 0, s], "children": [2]}),
        json!({"name": "Cam", "camera": 1, "translation": [0, 0, 5]}),
        json!({"camera": 2}),
    ];
    let scene = load(&camera_scene(cameras, nodes).write(&d, "cam", Storage::DataUri)).unwrap();
    let c = &scene.camera;
    assert!(close(c.eye, Vec3A::new(5.0, 0.0, 0.0)), "{}", c.eye);
    assert!(close(c.forward(), -Vec3A::X), "{}", c.forward());
    assert!((c.vfov_deg - 0.8f32.to_degrees()).abs() < 1e-4, "{}", c.vfov_deg);
    assert_eq!((c.width, c.height), (450, 300));
    let w = scene.report.warnings.join("\n");
    assert!(w.contains("1 orthographic camera(s) skipped"), "{w}");
}

#[test]
fn without_a_camera_the_bounds_are_framed_with_a_note() {
    let d = temp_dir("gltf-nocamera");
    let scene = load(&camera_scene(json!([]), vec![]).write(&d, "nocam", Storage::Glb)).unwrap();
    let w = scene.report.warnings.join("\n");
    assert!(w.contains("nocam.glb: no camera in the file: framing its bounds"), "{w}");
    let c = &scene.camera;
    assert!(close(c.target, Vec3A::new(0.5, 0.5, 0.0)), "looks at the bounds' centre: {}", c.target);
    assert!(close(c.forward(), -Vec3A::Z));
    // The bounding sphere (radius √2/2) fits the 45° view.
    let expect = FRAC_1_SQRT_2 / 22.5f32.to_radians().sin();
    assert!((c.eye.z - expect).abs() < 1e-4, "{} vs {expect}", c.eye.z);
    assert_eq!((c.width, c.height, c.vfov_deg), (400, 300, 45.0));
}

/// A diffuse quad lit by `lights` on `nodes` (the quad's node last).
fn lit_scene(lights: Value, mut nodes: Vec<Value>) -> Gltf {
    let mut g = Gltf::new(json!({}));
    let prim = quad(&mut g, Some(0));
    nodes.push(json!({"mesh": 0}));
    let roots: Vec<usize> = (0..nodes.len()).collect();
    g.rest = json!({
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": [{"primitives": [prim]}],
        "materials": [{"name": "Wall", "pbrMetallicRoughness": {"metallicFactor": 0.0}}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": lights}},
    });
    g
}

#[test]
fn punctual_lights_are_read_at_683_lumens_per_watt() {
    let d = temp_dir("gltf-lights");
    let s = FRAC_1_SQRT_2;
    let lights = json!([
        {"name": "Bulb", "type": "point", "intensity": 1366, "color": [1, 0.5, 0.25], "range": 10},
        {"type": "spot", "intensity": 683, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.6}},
        {"type": "directional", "intensity": 2049},
    ]);
    // R_x(−90°) turns −z (where the lights point) to −y.
    let down = json!([-s, 0, 0, s]);
    let nodes = vec![
        json!({"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [1, 2, 3]}),
        json!({"extensions": {"KHR_lights_punctual": {"light": 1}}, "translation": [0, 3, 0], "rotation": down}),
        json!({"extensions": {"KHR_lights_punctual": {"light": 2}}, "rotation": down}),
    ];
    let scene = load(&lit_scene(lights, nodes).write(&d, "lights", Storage::Glb)).unwrap();
    let p = scene.lights.punctual();
    assert_eq!(p.len(), 2);
    let bulb = &p[0];
    assert_eq!(bulb.name, "Bulb");
    assert!(close(bulb.position, Vec3A::new(1.0, 2.0, 3.0)));
    assert!(close(bulb.intensity, Vec3A::new(2.0, 1.0, 0.5)), "I = cd/683 × color: {}", bulb.intensity);
    assert!(bulb.cone.is_none());
    let spot = &p[1];
    let cone = spot.cone.unwrap();
    assert!(close(spot.position, Vec3A::new(0.0, 3.0, 0.0)));
    assert!(close(spot.intensity, Vec3A::ONE), "{}", spot.intensity);
    assert!(close(cone.axis, -Vec3A::Y), "{}", cone.axis);
    assert!((cone.cos_inner - 0.2f32.cos()).abs() < 1e-6 && (cone.cos_outer - 0.6f32.cos()).abs() < 1e-6);
    let [Distant::Sun(sun)] = scene.lights.distant() else { panic!("one sun") };
    assert!(sun.is_delta());
    assert!(close(sun.direction(), Vec3A::Y), "toward the light: {}", sun.direction());
    assert!(close(sun.irradiance(), Vec3A::splat(3.0)), "E = lux/683: {}", sun.irradiance());
    let w = scene.report.warnings.join("\n");
    assert!(w.contains("node #0: light #0 'Bulb': range ignored"), "{w}");
}

/// The materials scene: one quad per material and one without.
fn materials_scene() -> Gltf {
    let mut g = Gltf::new(json!({}));
    let grey = g.view(&png(2, 1, &[188, 188, 188, 255, 0, 0]));
    let normal = g.view(&png(1, 1, &[255, 128, 255]));
    let materials = json!([
        {"name": "Base", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 1.5, 0.5], "metallicFactor": 0,
            "baseColorTexture": {"index": 0}}},
        {"name": "Lamp", "emissiveFactor": [1, 0.5, 0.25], "emissiveTexture": {"index": 0},
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}},
            "pbrMetallicRoughness": {"metallicFactor": 0}},
        {"name": "Chrome", "pbrMetallicRoughness": {"metallicFactor": 1, "roughnessFactor": 0}},
        {"name": "Water", "pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0.02},
            "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.33}}},
        {"name": "Iron", "pbrMetallicRoughness": {"metallicFactor": 1, "roughnessFactor": 0.5}},
        {"name": "Veil", "alphaMode": "BLEND", "pbrMetallicRoughness": {"metallicFactor": 0}},
        {"name": "Bumpy", "normalTexture": {"index": 1, "scale": 0.5}, "pbrMetallicRoughness": {"metallicFactor": 0}},
        {"name": "Base", "pbrMetallicRoughness": {"metallicFactor": 0}},
    ]);
    let meshes: Vec<Value> = (0..=8).map(|m| json!({"primitives": [quad(&mut g, (m < 8).then_some(m))]})).collect();
    let nodes: Vec<Value> = (0..=8).map(|m| json!({"mesh": m, "translation": [2 * m, 0, 0]})).collect();
    g.rest = json!({
        "scenes": [{"nodes": (0..=8).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "textures": [{"source": 0}, {"source": 1}],
        "images": [{"bufferView": grey, "mimeType": "image/png"}, {"bufferView": normal, "mimeType": "image/png"}],
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"],
    });
    g
}

#[test]
fn materials_map_onto_lambertian_mirror_and_glass() {
    let d = temp_dir("gltf-materials");
    let scene = load(&materials_scene().write(&d, "mat", Storage::Glb)).unwrap();
    let m = |name: &str| scene.materials.iter().find(|m| m.name == name).unwrap_or_else(|| panic!("no {name}"));
    let base = m("Base");
    assert!(close(base.kd, Vec3A::new(0.2, 0.4, 1.0)), "clamped to [0, 1]: {}", base.kd);
    assert_eq!(base.bsdf, Bsdf::Diffuse);
    let map = base.kd_map.as_ref().unwrap();
    assert_eq!((map.width, map.height), (2, 1));
    assert!((map.texels[0].x - 0.5).abs() < 5e-3, "sRGB 188 ≈ linear 0.5: {}", map.texels[0]);
    assert_eq!(map.texels[1], Vec3A::new(1.0, 0.0, 0.0));
    let lamp = m("Lamp");
    assert!(close(lamp.ke, Vec3A::new(4.0, 2.0, 1.0)), "emissiveFactor × strength: {}", lamp.ke);
    assert!(lamp.ke_map.is_some());
    assert_eq!(m("Chrome").bsdf, Bsdf::Mirror);
    assert_eq!(m("Water").bsdf, Bsdf::Glass { ior: 1.33 });
    assert_eq!(m("Iron").bsdf, Bsdf::Diffuse);
    assert_eq!(m("Veil").bsdf, Bsdf::Diffuse);
    assert_eq!(m("Base.1").bsdf, Bsdf::Diffuse);
    assert!(close(m("default").kd, Vec3A::ONE), "glTF's default material is white");
    // The normal map's texel (1, 0.502, 1) is (1, 0, 1) scaled by (0.5, 0.5, 1).
    let SurfaceMap::Normal(nm) = m("Bumpy").surface_map.as_ref().unwrap() else { panic!("a normal map") };
    let t = 2.0 * nm.texels[0] - Vec3A::ONE;
    let expect = Vec3A::new(0.5, 0.0, 1.0).normalize();
    assert!((t - expect).length() < 1e-2, "{t} vs {expect}");
    let w = scene.report.warnings.join("\n");
    assert!(w.contains("mat.glb: 2 of 8 materials approximated"), "{w}");
    assert!(w.contains("1 metal(s), not mirror-smooth, shaded as Lambertian with their base colour"), "{w}");
    assert!(w.contains("1 alpha-blended or masked material(s) rendered opaque"), "{w}");
}

#[test]
fn a_scene_file_can_name_a_gltf_file_and_override_its_camera() {
    let d = temp_dir("gltf-toml");
    let mut g = camera_scene(
        json!([{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}]),
        vec![json!({"camera": 0, "translation": [0, 0, 9]})],
    );
    let wall = quad(&mut g, Some(1));
    g.rest["meshes"][0]["primitives"].as_array_mut().unwrap().push(wall);
    g.rest["materials"].as_array_mut().unwrap().push(json!({"name": "Wall"}));
    g.write(&d, "room", Storage::Glb);
    let cam = r#"[camera]
eye = [0, 0, 3]
target = [0, 0, 0]
up = [0, 1, 0]
vfov_deg = 40
width = 32
height = 24
"#;
    let light = "[[lights]]\ntype = \"point\"\nposition = [0, 0, 2]\nintensity = [1, 1, 1]\n";
    let toml = format!("gltf = \"room.glb\"\nscale = 2\nexclude_materials = [\"Wall\"]\n{light}{cam}");
    let (scene, _) = icpreview::settings::load(&write(&d, "scene.toml", &toml)).unwrap();
    assert_eq!(scene.geometry.len(), 2, "the Wall's two triangles are left out");
    assert!(
        close(scene.camera.eye, Vec3A::new(0.0, 0.0, 6.0)),
        "the scene file's camera, scaled: {}",
        scene.camera.eye
    );
    assert_eq!((scene.camera.width, scene.camera.height), (32, 24));
    assert!((scene.bounds.1 - Vec3A::new(2.0, 2.0, 0.0)).length() < 1e-5, "scaled: {:?}", scene.bounds);
    assert_eq!(scene.lights.punctual().len(), 1, "the scene file's light");
    // Without [camera], the glTF's own (scaled with the geometry).
    let (scene, _) = icpreview::settings::load(&write(&d, "own.toml", "gltf = \"room.glb\"\nscale = 2\n")).unwrap();
    assert!(close(scene.camera.eye, Vec3A::new(0.0, 0.0, 18.0)), "{}", scene.camera.eye);
    let e = expect_error(&write(&d, "both.toml", "obj = \"a.obj\"\ngltf = \"room.glb\"\n"), &["field `gltf`"]);
    assert!(e.contains("not both"), "{e}");
    expect_error(&write(&d, "none.toml", "scale = 1\n"), &["field `obj`"]);
    expect_error(&write(&d, "missing.toml", "gltf = \"nowhere.glb\"\n"), &["field `gltf`", "not found"]);
    let bad = write(&d, "bad-exclude.toml", "gltf = \"room.glb\"\nexclude_materials = [\"Nope\"]\n");
    expect_error(&bad, &["field `exclude_materials`", "'Nope' is not a material", "room.glb"]);
}

// ---- bad input: each error names the file and the thing ----

#[test]
fn truncated_or_corrupt_files_are_errors() {
    let d = temp_dir("gltf-truncated");
    let full = std::fs::read(transformed_quad().write(&d, "full", Storage::Glb)).unwrap();
    for cut in [0, 3, 4, 11, 12, 19, 20, 40, full.len() / 2, full.len() - 1] {
        let p = d.join(format!("cut{cut}.glb"));
        std::fs::write(&p, &full[..cut]).unwrap();
        expect_error(&p, &[]);
    }
    let mut short = full.clone();
    short[8..12].copy_from_slice(&4u32.to_le_bytes());
    std::fs::write(d.join("short.glb"), &short).unwrap();
    expect_error(&d.join("short.glb"), &["not a valid .glb", "length of 4 bytes"]);
    let p = write(&d, "corrupt.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [");
    expect_error(&p, &["not a glTF 2.0 file that can be read"]);
}

#[test]
fn buffer_uris_that_are_missing_absolute_or_outside_are_refused() {
    let d = temp_dir("gltf-uris");
    let g = transformed_quad();
    std::fs::create_dir_all(d.join("inner")).unwrap();
    std::fs::write(d.join("outside.bin"), &g.bin).unwrap();
    for (stem, uri, needle) in [
        ("missing", "nowhere.bin", "not found"),
        ("absolute", "/etc/hostname", "absolute"),
        ("scheme", "file:///etc/hostname", "scheme"),
        ("parent", "../outside.bin", "outside the glTF file's folder"),
        ("escaped", "..%2Foutside.bin", "outside the glTF file's folder"),
        ("base64", "data:application/octet-stream;base64,@@@@", "base64"),
    ] {
        let p = d.join("inner").join(format!("{stem}.gltf"));
        std::fs::write(&p, g.json(Some(uri.into())).to_string()).unwrap();
        expect_error(&p, &["buffer #0", needle]);
    }
    let mut j = g.json(None);
    j["buffers"][0]["byteLength"] = json!(10_000);
    let p = d.join("long.glb");
    std::fs::write(&p, glb(j.to_string().as_bytes(), &g.bin)).unwrap();
    expect_error(&p, &["buffer #0", "byteLength says 10000"]);
    let p = d.join("nobin.glb");
    std::fs::write(&p, glb(g.json(None).to_string().as_bytes(), &[])).unwrap();
    expect_error(&p, &["buffer #0", "BIN chunk"]);
}

#[test]
fn accessors_out_of_bounds_and_indices_out_of_range_are_errors() {
    let d = temp_dir("gltf-bounds");
    let g = transformed_quad();
    let mut j = g.json(None);
    j["accessors"][0]["count"] = json!(400);
    let p = d.join("count.glb");
    std::fs::write(&p, glb(j.to_string().as_bytes(), &g.bin)).unwrap();
    expect_error(&p, &["mesh #0 'Quad', primitive 0", "POSITION (accessor #0)", "run past"]);
    let mut j = g.json(None);
    j["bufferViews"][0]["byteLength"] = json!(100_000);
    let p = d.join("view.glb");
    std::fs::write(&p, glb(j.to_string().as_bytes(), &g.bin)).unwrap();
    expect_error(&p, &["mesh #0 'Quad', primitive 0", "buffer view #0", "outside buffer #0"]);
    let mut j = g.json(None);
    j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    let p = d.join("position.glb");
    std::fs::write(&p, glb(j.to_string().as_bytes(), &g.bin)).unwrap();
    expect_error(&p, &["mesh #0 'Quad', primitive 0", "POSITION names accessor #99"]);
    // An index beyond the four vertices.
    let mut bad = g.clone();
    let i = bad.indices(&[0, 1, 7]);
    bad.rest["meshes"][0]["primitives"][0]["indices"] = json!(i);
    expect_error(&bad.write(&d, "index", Storage::Glb), &["mesh #0 'Quad', primitive 0", "index 7", "4 vertices"]);
}

#[test]
fn non_finite_positions_are_errors_and_non_finite_normals_are_dropped() {
    let d = temp_dir("gltf-nan");
    let mut g = Gltf::new(json!({}));
    let p = g.positions(&[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "Bad", "primitives": [{"attributes": {"POSITION": p}, "material": 0}]}],
        "materials": [lamp("Lamp")],
    });
    expect_error(&g.write(&d, "nan", Storage::Glb), &["mesh #0 'Bad', primitive 0", "vertex 1 is not finite"]);
    let mut g = Gltf::new(json!({}));
    let p = g.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let n = g.floats(&[[0.0, 0.0, 1.0], [f32::NAN, 0.0, 1.0], [0.0, 0.0, 1.0]], "VEC3", false);
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p, "NORMAL": n}, "material": 0}]}],
        "materials": [lamp("Lamp")],
    });
    let s = load(&g.write(&d, "nan-normal", Storage::Glb)).unwrap();
    assert!(s.geometry.prim(0).normals.is_none());
    assert!(s.report.warnings.join("\n").contains("1 triangle(s) have non-finite normals"), "{:?}", s.report.warnings);
}

#[test]
fn images_that_do_not_decode_or_are_not_png_or_jpeg_are_errors() {
    let d = temp_dir("gltf-images");
    let base = {
        let mut g = Gltf::new(json!({}));
        let prim = quad(&mut g, Some(0));
        g.rest = json!({
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [prim]}],
            "materials": [{"name": "Painted", "emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
            "textures": [{"source": 0}],
        });
        g
    };
    let with_image = |image: Value, stem: &str| {
        let mut g = base.clone();
        g.rest["images"] = json!([image]);
        g.write(&d, stem, Storage::DataUri)
    };
    let garbage = format!("data:image/png;base64,{}", b64(b"not a png at all"));
    let p = with_image(json!({"name": "wood", "uri": garbage}), "garbage");
    expect_error(&p, &["material #0 'Painted'", "baseColorTexture", "texture #0", "image #0 'wood'", "cannot decode"]);
    let webp = format!("data:image/webp;base64,{}", b64(&png(1, 1, &[1, 2, 3])));
    expect_error(&with_image(json!({"uri": webp}), "webp"), &["material #0", "image #0", "image/webp"]);
    expect_error(&with_image(json!({"uri": "../up.png"}), "outside"), &["image #0", "outside the glTF file's folder"]);
    expect_error(&with_image(json!({"uri": "gone.png"}), "gone"), &["image #0", "not found"]);
    std::fs::write(d.join("ok.png"), png(1, 1, &[255, 0, 0])).unwrap();
    let s = load(&with_image(json!({"uri": "ok.png"}), "ok")).unwrap();
    assert_eq!(s.materials[0].kd_map.as_ref().unwrap().texels[0], Vec3A::X);
}

#[test]
fn unsupported_required_extensions_are_listed() {
    let d = temp_dir("gltf-extensions");
    let mut g = transformed_quad();
    g.rest["extensionsRequired"] =
        json!(["KHR_lights_punctual", "KHR_draco_mesh_compression", "EXT_meshopt_compression"]);
    g.rest["extensionsUsed"] = g.rest["extensionsRequired"].clone();
    let e = expect_error(&g.write(&d, "ext", Storage::Glb), &["KHR_draco_mesh_compression, EXT_meshopt_compression"]);
    let listed = e.split(" (it reads").next().unwrap();
    assert!(!listed.contains("KHR_lights_punctual"), "only the unsupported ones are listed: {e}");
}

#[test]
fn hierarchies_lights_and_cameras_that_are_wrong_are_errors() {
    let d = temp_dir("gltf-nodes");
    let mut g = transformed_quad();
    g.rest["nodes"][1]["children"] = json!([0]);
    expect_error(&g.write(&d, "cycle", Storage::Glb), &["node #0 'parent' is reached twice"]);
    let mut g = transformed_quad();
    g.rest["nodes"][1]["rotation"] = json!([0, 0, 0, 0]);
    expect_error(&g.write(&d, "quat", Storage::Glb), &["node #1 'child'", "rotation"]);
    let lights = json!([{"name": "Cone", "type": "spot", "spot": {"innerConeAngle": 0.7, "outerConeAngle": 0.5}}]);
    let g = lit_scene(lights, vec![json!({"extensions": {"KHR_lights_punctual": {"light": 0}}})]);
    expect_error(&g.write(&d, "spot", Storage::Glb), &["node #0: light #0 'Cone'", "innerConeAngle"]);
    let lights = json!([{"type": "spot", "spot": {"outerConeAngle": 2.0}}]);
    let g = lit_scene(lights, vec![json!({"extensions": {"KHR_lights_punctual": {"light": 0}}})]);
    expect_error(&g.write(&d, "wide", Storage::Glb), &["light #0", "outerConeAngle"]);
    let cams = json!([{"name": "Odd", "type": "perspective", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 2}}]);
    let g = camera_scene(cams, vec![json!({"camera": 0})]);
    expect_error(&g.write(&d, "camtype", Storage::Glb), &["camera #0 'Odd'", "perspective"]);
    let cams = json!([{"type": "perspective", "perspective": {"yfov": 4.0, "znear": 0.1}}]);
    let g = camera_scene(cams, vec![json!({"name": "Eye", "camera": 0})]);
    expect_error(&g.write(&d, "yfov", Storage::Glb), &["node #0 'Eye': camera #0", "yfov"]);
}

#[test]
fn materials_with_bad_factors_are_errors() {
    let d = temp_dir("gltf-factors");
    let mut g = transformed_quad();
    g.rest["materials"] = json!([{"name": "Hot", "emissiveFactor": [1, -1, 1]}]);
    expect_error(&g.write(&d, "emissive", Storage::Glb), &["material #0 'Hot'", "emissiveFactor"]);
    g.rest["materials"] = json!([{"name": "Odd", "emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0},
        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 0.5}}}]);
    expect_error(&g.write(&d, "ior", Storage::Glb), &["material #0 'Odd'", "KHR_materials_ior.ior"]);
}

#[test]
fn a_file_without_triangles_is_the_no_triangles_error() {
    let d = temp_dir("gltf-empty");
    let mut g = Gltf::new(json!({}));
    let p = g.positions(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]);
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "mode": 1}]}],
    });
    expect_error(&g.write(&d, "lines", Storage::Glb), &["no (non-degenerate) triangles"]);
    let p = write(&d, "nothing.gltf", "{\"asset\": {\"version\": \"2.0\"}}");
    expect_error(&p, &["no (non-degenerate) triangles"]);
}

#[test]
fn a_normal_maps_green_points_up_its_image() {
    let d = temp_dir("gltf-normal-green");
    let mut g = Gltf::new(json!({}));
    let prim = quad(&mut g, Some(0));
    let up = g.view(&png(1, 1, &[128, 255, 255]));
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [prim]}],
        "materials": [{"emissiveFactor": [1, 1, 1], "normalTexture": {"index": 0},
            "pbrMetallicRoughness": {"metallicFactor": 0}}],
        "textures": [{"source": 0}],
        "images": [{"bufferView": up, "mimeType": "image/png"}],
    });
    let s = load(&g.write(&d, "green", Storage::Glb)).unwrap();
    let map = s.materials[0].surface_map.as_ref().unwrap();
    // The quad's top edge (y = 1) has glTF v = 0, the image's top row: a texel of
    // +Y (green) tilts the normal toward +y.
    let k = (0..2).find(|&i| s.geometry.vertices(i).iter().all(|v| !close(*v, Vec3A::new(0.0, 1.0, 0.0)))).unwrap();
    let p = s.geometry.prim(k);
    let n = map.perturb(p.ng, p.ng, p.tangents.unwrap(), Vec2::new(0.7, 0.3));
    let expect = Vec3A::new(0.0, 1.0, 1.0).normalize();
    assert!((n - expect).length() < 1e-2, "{n} vs {expect}");
}

#[test]
fn jpeg_textures_decode() {
    let d = temp_dir("gltf-jpeg");
    let img = image::RgbImage::from_pixel(8, 8, image::Rgb([200, 100, 50]));
    let mut jpeg = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb8(img).write_to(&mut jpeg, image::ImageFormat::Jpeg).unwrap();
    let mut g = Gltf::new(json!({}));
    let prim = quad(&mut g, Some(0));
    let view = g.view(jpeg.get_ref());
    g.rest = json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [prim]}],
        "materials": [{"emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
            "metallicFactor": 0}}],
        "textures": [{"source": 0}],
        "images": [{"bufferView": view, "mimeType": "image/jpeg"}],
    });
    let s = load(&g.write(&d, "jpeg", Storage::Glb)).unwrap();
    let mean = s.materials[0].kd_map.as_ref().unwrap().mean();
    let srgb = |c: f32| icpreview::scene::texture::srgb_to_linear(c / 255.0);
    let expect = Vec3A::new(srgb(200.0), srgb(100.0), srgb(50.0));
    assert!((mean - expect).abs().max_element() < 0.02, "{mean} vs {expect}");
}

#[test]
fn the_default_scene_is_read_or_else_the_first() {
    let d = temp_dir("gltf-scenes");
    let mut g = transformed_quad();
    g.rest["nodes"].as_array_mut().unwrap().push(json!({"mesh": 0, "translation": [0, 0, 40]}));
    g.rest["scenes"] = json!([{"nodes": [0]}, {"nodes": [2]}]);
    g.rest["scene"] = json!(1);
    let s = load(&g.write(&d, "second", Storage::Glb)).unwrap();
    assert_eq!((s.geometry.len(), s.bounds.0.z), (2, 40.0), "the default scene, 1");
    g.rest.as_object_mut().unwrap().remove("scene");
    let s = load(&g.write(&d, "first", Storage::Glb)).unwrap();
    assert_eq!((s.geometry.len(), s.bounds.0.z), (2, 6.0), "no default scene: the first");
}
