//! Property test: the scene loaders take any text. Mutated OBJ, MTL, camera JSON,
//! scene TOML and glTF files (bytes cut, words of the formats and hostile numbers
//! inserted; for `.glb`, bytes cut, inserted and overwritten) load or fail with an
//! error that names a file; they never panic.

mod common;
use common::*;
use proptest::prelude::*;

const OBJ: &str = "mtllib s.mtl\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\nv -1 -1 -1\nv 1 -1 -1\nv 1 -1 1\nvt 0 0\nvn 0 1 0\nusemtl light\nf 1 2 3\nf 1 3 4\nusemtl white\nf 5/1/1 7/1/1 6/1/1\n";
const MTL: &str = "newmtl light\nKd 0.5 0.5 0.5\nKe 10 10 10\nnewmtl white\nKd 0.8 0.8 0.8\nillum 2\nNi 1.5\n";
const TOML: &str = "obj = \"s.obj\"\nscale = 1\n[render]\nspp = 1\n[render.ic]\nk = 1.5\n";

/// Words of the formats and numbers that break naive parsers.
const WORDS: &[&str] = &[
    " ", "\t", "\n", "/", "#", "-", "0", "1", "-1", "2", "99999999", "nan", "inf", "-inf", "1e38", "1e-45", "0.5", "v",
    "vt", "vn", "f", "usemtl", "newmtl", "mtllib", "Kd", "Ke", "Ks", "Ni", "illum", "map_Kd", "s.mtl", "\"", "[", "]",
    "{", "}", ",", ":", "=", "eye", "vfov_deg", "width", "height", "obj", "scale", "[render]", "é", "\0",
];

#[derive(Clone, Debug)]
enum Edit {
    Cut(usize, usize),
    Insert(usize, usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(
        prop_oneof![
            (any::<usize>(), 0usize..12).prop_map(|(a, n)| Edit::Cut(a, n)),
            (any::<usize>(), 0..WORDS.len()).prop_map(|(a, w)| Edit::Insert(a, w)),
        ],
        1..6,
    )
}

/// Words of glTF's JSON and numbers that break naive readers.
const GLTF_WORDS: &[&str] = &[
    " ",
    ",",
    ":",
    "[",
    "]",
    "{",
    "}",
    "\"",
    "0",
    "1",
    "-1",
    "3",
    "4",
    "99",
    "4294967295",
    "18446744073709551616",
    "1e39",
    "-1e39",
    "0.5",
    "\"count\"",
    "\"byteOffset\"",
    "\"byteStride\"",
    "\"byteLength\"",
    "\"bufferView\"",
    "\"componentType\"",
    "5121",
    "5123",
    "5125",
    "5126",
    "\"VEC2\"",
    "\"SCALAR\"",
    "\"normalized\": true",
    "\"mode\"",
    "\"indices\"",
    "\"material\"",
    "\"children\"",
    "[0]",
    "\"matrix\"",
    "\"scale\"",
    "\"rotation\"",
    "\"uri\"",
    "\"../x.bin\"",
    "\"/etc/hostname\"",
    "data:",
    ";base64,",
    "%",
    "\"image/webp\"",
    "\"sparse\"",
    "\"camera\"",
    "\"orthographic\"",
    "\"spot\"",
    "\"extensionsRequired\"",
    "\"KHR_lights_punctual\"",
    "\"alphaMode\"",
    "\"BLEND\"",
    "null",
    "true",
    "é",
    "\0",
];

/// Applies the edits at char boundaries (positions taken modulo the length).
fn mutate(text: &str, edits: &[Edit]) -> String {
    mutate_with(text, edits, WORDS)
}

/// [`mutate`] inserting words of `words`.
fn mutate_with(text: &str, edits: &[Edit], words: &[&str]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for e in edits {
        let len = chars.len().max(1);
        match *e {
            Edit::Cut(a, n) => {
                let a = a % len;
                let b = (a + n).min(chars.len());
                chars.drain(a.min(chars.len())..b);
            }
            Edit::Insert(a, w) => {
                let a = (a % len).min(chars.len());
                chars.splice(a..a, words[w % words.len()].chars());
            }
        }
    }
    chars.into_iter().collect()
}

/// Loads the scene made of the four texts; any error must name one of its files.
fn load(case: &str, obj: &str, mtl: &str, camera: &str, toml: &str) {
    let d = temp_dir(&format!("fuzz-{case}"));
    write(&d, "s.obj", obj);
    write(&d, "s.mtl", mtl);
    write(&d, "camera.json", camera);
    write(&d, "scene.toml", toml);
    if let Err(e) = icpreview::settings::load(&d.join("scene.toml")) {
        let msg = e.to_string();
        assert!(
            ["s.obj", "s.mtl", "camera.json", "scene.toml"].iter().any(|f| msg.contains(f)),
            "the error names no file: {msg}"
        );
    }
}

/// A small glTF scene: a parent node (TRS) over a camera, a spot light and an
/// indexed triangle with normals and UVs, whose material has a PNG base colour in
/// a buffer view and emits. Its JSON, its binary buffer.
fn gltf_scene() -> (serde_json::Value, Vec<u8>) {
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut view = |bytes: &[u8]| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(serde_json::json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let p = view(&floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]));
    let n = view(&floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]));
    let uv = view(&floats(&[0.0, 1.0, 1.0, 1.0, 0.0, 0.0]));
    let i = view(&[0, 0, 1, 0, 2, 0, 0, 0]);
    let img = view(&png(2, 2, &[255, 0, 0, 0, 255, 0, 0, 0, 255, 128, 128, 128]));
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "spot", "intensity": 100, "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.5}}]}},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"translation": [0, 0, -1], "rotation": [0, 0, 0, 1], "scale": [1, 2, 1], "children": [1, 2, 3]},
            {"camera": 0, "translation": [0, 0, 4]},
            {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0, 0, 2]},
            {"mesh": 0},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 1.0, "znear": 0.1}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3,
            "material": 0}]}],
        "materials": [{"emissiveFactor": [1, 1, 1], "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
            "metallicFactor": 0}}],
        "textures": [{"source": 0}],
        "images": [{"bufferView": img, "mimeType": "image/png"}],
        "accessors": [
            {"bufferView": p, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": n, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": uv, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": i, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    (json, bin)
}

/// The glTF scene as `.gltf` text with its buffer in a data URI.
fn gltf_text() -> String {
    let (mut json, bin) = gltf_scene();
    json["buffers"][0]["uri"] = serde_json::json!(format!("data:application/octet-stream;base64,{}", b64(&bin)));
    serde_json::to_string_pretty(&json).unwrap()
}

/// The glTF scene as a `.glb`.
fn glb_bytes() -> Vec<u8> {
    let (json, bin) = gltf_scene();
    glb(json.to_string().as_bytes(), &bin)
}

/// An edit of a binary file.
#[derive(Clone, Debug)]
enum ByteEdit {
    Cut(usize, usize),
    Insert(usize, Vec<u8>),
    Set(usize, u8),
}

fn byte_edits() -> impl Strategy<Value = Vec<ByteEdit>> {
    prop::collection::vec(
        prop_oneof![
            (any::<usize>(), 0usize..64).prop_map(|(a, n)| ByteEdit::Cut(a, n)),
            (any::<usize>(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(a, b)| ByteEdit::Insert(a, b)),
            (any::<usize>(), any::<u8>()).prop_map(|(a, b)| ByteEdit::Set(a, b)),
        ],
        1..6,
    )
}

/// Applies the edits (positions taken modulo the length).
fn mutate_bytes(bytes: &[u8], edits: &[ByteEdit]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for e in edits {
        let len = b.len().max(1);
        match e {
            ByteEdit::Cut(a, n) => {
                let a = (a % len).min(b.len());
                let end = (a + n).min(b.len());
                b.drain(a..end);
            }
            ByteEdit::Insert(a, x) => {
                let a = (a % len).min(b.len());
                b.splice(a..a, x.iter().copied());
            }
            ByteEdit::Set(a, x) => {
                if !b.is_empty() {
                    b[a % len] = *x;
                }
            }
        }
    }
    b
}

/// Loads a glTF file of `bytes` named `name`, directly and through a scene file;
/// any error must name a file.
fn load_gltf(case: &str, name: &str, bytes: &[u8]) {
    let d = temp_dir(&format!("fuzz-{case}"));
    std::fs::write(d.join(name), bytes).unwrap();
    write(&d, "scene.toml", &format!("gltf = \"{name}\"\n"));
    for f in [name, "scene.toml"] {
        if let Err(e) = icpreview::settings::load(&d.join(f)) {
            let msg = e.to_string();
            assert!(msg.contains(name) || msg.contains("scene.toml"), "the error names no file: {msg}");
        }
    }
}

/// Numbers that break naive glTF readers: counts, offsets and indices past their
/// ends, negative ones, and values beyond f32.
const HOSTILE: &[f64] = &[0.0, 1.0, 2.0, 3.0, 5.0, -1.0, 0.5, 255.0, 65536.0, 4294967295.0, 1e39, -1e39, 1e-45];

/// Replaces the `n`-th number of `v` (depth-first) by `x`; whether it was found.
fn set_nth_number(v: &mut serde_json::Value, n: &mut usize, x: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Number(_) if *n == 0 => {
            *v = x.clone();
            true
        }
        serde_json::Value::Number(_) => {
            *n -= 1;
            false
        }
        serde_json::Value::Array(a) => a.iter_mut().any(|e| set_nth_number(e, n, x)),
        serde_json::Value::Object(o) => o.values_mut().any(|e| set_nth_number(e, n, x)),
        _ => false,
    }
}

fn count_numbers(v: &serde_json::Value) -> usize {
    match v {
        serde_json::Value::Number(_) => 1,
        serde_json::Value::Array(a) => a.iter().map(count_numbers).sum(),
        serde_json::Value::Object(o) => o.values().map(count_numbers).sum(),
        _ => 0,
    }
}

/// The `.glb` with some of its JSON's numbers replaced by [`HOSTILE`] ones (its
/// structure and buffer intact, so the edits reach the accessors, nodes, lights).
fn glb_with_numbers(picks: &[(usize, usize)]) -> Vec<u8> {
    let (mut json, bin) = gltf_scene();
    let total = count_numbers(&json);
    for &(at, h) in picks {
        let x = HOSTILE[h];
        let x = if x.fract() == 0.0 && x.abs() < 1e19 { serde_json::json!(x as i64) } else { serde_json::json!(x) };
        set_nth_number(&mut json, &mut (at % total), &x);
    }
    glb(json.to_string().as_bytes(), &bin)
}

/// The `.glb` with bytes of its BIN chunk overwritten (the vertices, indices and
/// the PNG).
fn glb_with_payload(sets: &[(usize, u8)]) -> Vec<u8> {
    let (json, mut bin) = gltf_scene();
    let len = bin.len();
    for &(at, b) in sets {
        bin[at % len] = b;
    }
    glb(json.to_string().as_bytes(), &bin)
}

#[test]
fn the_unmutated_gltf_files_load() {
    let d = temp_dir("fuzz-gltf-base");
    std::fs::write(d.join("s.gltf"), gltf_text()).unwrap();
    std::fs::write(d.join("s.glb"), glb_bytes()).unwrap();
    for f in ["s.gltf", "s.glb"] {
        let (scene, _) = icpreview::settings::load(&d.join(f)).unwrap();
        assert_eq!(scene.geometry.len(), 1, "{f}");
        assert_eq!(scene.lights.punctual().len(), 1, "{f}");
        assert!(scene.materials[0].kd_map.is_some(), "{f}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_obj_never_panics(e in edits()) {
        load("obj", &mutate(OBJ, &e), MTL, CAMERA_JSON, TOML);
    }

    #[test]
    fn mutated_mtl_never_panics(e in edits()) {
        load("mtl", OBJ, &mutate(MTL, &e), CAMERA_JSON, TOML);
    }

    #[test]
    fn mutated_camera_never_panics(e in edits()) {
        load("camera", OBJ, MTL, &mutate(CAMERA_JSON, &e), TOML);
    }

    #[test]
    fn mutated_toml_never_panics(e in edits()) {
        load("toml", OBJ, MTL, CAMERA_JSON, &mutate(TOML, &e));
    }

    #[test]
    fn mutated_gltf_never_panics(e in edits()) {
        load_gltf("gltf", "s.gltf", mutate_with(&gltf_text(), &e, GLTF_WORDS).as_bytes());
    }

    #[test]
    fn mutated_glb_never_panics(e in byte_edits()) {
        load_gltf("glb", "s.glb", &mutate_bytes(&glb_bytes(), &e));
    }

    #[test]
    fn gltf_with_hostile_numbers_never_panics(picks in prop::collection::vec((any::<usize>(), 0..HOSTILE.len()), 1..4)) {
        load_gltf("numbers", "s.glb", &glb_with_numbers(&picks));
    }

    #[test]
    fn gltf_with_a_corrupt_payload_never_panics(sets in prop::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        load_gltf("payload", "s.glb", &glb_with_payload(&sets));
    }
}
