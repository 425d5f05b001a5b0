//! Property test: the scene loaders take any text. Mutated OBJ, MTL, camera JSON and
//! scene TOML files (bytes cut, words of the formats and hostile numbers inserted)
//! load or fail with an error that names a file; they never panic.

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

/// Applies the edits at char boundaries (positions taken modulo the length).
fn mutate(text: &str, edits: &[Edit]) -> String {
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
                chars.splice(a..a, WORDS[w].chars());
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
}
