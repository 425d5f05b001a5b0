//! Bad input gets a clear error naming the file and the line or field, a non-zero
//! exit code and never a panic (exit code 101 is Rust's panic code).

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

const OBJ_OK: &str = "mtllib s.mtl\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\nv -1 -1 -1\nv 1 -1 -1\nv 1 -1 1\nusemtl light\nf 1 2 3\nf 1 3 4\nusemtl white\nf 5 7 6\n";
const MTL_OK: &str = "newmtl light\nKd 0.5 0.5 0.5\nKe 10 10 10\nnewmtl white\nKd 0.8 0.8 0.8\n";

/// Runs `icpreview ARGS`, returning (exit code, stderr).
fn run(args: &[&str], cwd: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_icpreview")).args(args).current_dir(cwd).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A scene directory with the given OBJ, MTL and camera texts.
fn scene_dir(name: &str, obj: &str, mtl: &str, camera: &str) -> std::path::PathBuf {
    let d = temp_dir(name);
    write(&d, "s.obj", obj);
    write(&d, "s.mtl", mtl);
    write(&d, "camera.json", camera);
    d
}

/// Renders `scene` (a path relative to `cwd`) and checks that it fails cleanly
/// with a message containing every one of `needles`.
fn expect_error(cwd: &Path, scene: &str, extra: &[&str], needles: &[&str]) {
    let mut args = vec!["render", scene, "-o", "out.png"];
    if !extra.contains(&"--spp") {
        args.extend_from_slice(&["--spp", "1"]);
    }
    args.extend_from_slice(extra);
    let (code, err) = run(&args, cwd);
    assert_eq!(code, 1, "expected a clean failure (exit 1), got {code}; stderr:\n{err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "message should contain {n:?}:\n{err}");
    }
    assert!(!cwd.join("out.png").exists(), "no output on failure");
}

#[test]
fn valid_scene_renders() {
    let d = scene_dir("ok", OBJ_OK, MTL_OK, CAMERA_JSON);
    let (code, err) = run(&["render", ".", "--spp", "2", "-o", "out.exr"], &d);
    assert_eq!(code, 0, "{err}");
    assert!(d.join("out.exr").exists());
}

#[test]
fn missing_scene() {
    let d = temp_dir("missing");
    expect_error(&d, "nowhere/scene.toml", &[], &["nowhere/scene.toml", "no such file"]);
}

#[test]
fn malformed_obj_number_names_the_line() {
    let obj = OBJ_OK.replace("v 1 1 1\n", "v 1 abc 1\n");
    let d = scene_dir("obj-number", &obj, MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj:4:", "abc"]);
}

#[test]
fn nan_and_inf_coordinates_name_the_line() {
    let d = scene_dir("obj-nan", &OBJ_OK.replace("v 1 1 -1\n", "v nan 1 -1\n"), MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj:3:", "not a finite number"]);
    let d = scene_dir("obj-inf", &OBJ_OK.replace("v -1 -1 -1\n", "v -1 inf -1\n"), MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj:6:", "not a finite number"]);
}

#[test]
fn face_index_out_of_range_names_the_line() {
    let d = scene_dir("obj-face", &OBJ_OK.replace("f 5 7 6", "f 5 7 60"), MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj:13:", "out of range"]);
}

#[test]
fn missing_mtl_names_the_line() {
    let d = scene_dir("mtl-missing", &OBJ_OK.replace("s.mtl", "other.mtl"), MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj:1:", "other.mtl", "not found"]);
}

#[test]
fn malformed_mtl_names_the_line() {
    let d = scene_dir("mtl-bad", OBJ_OK, &MTL_OK.replace("Ke 10 10 10", "Ke 10 x 10"), CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.mtl:3:", "'x'"]);
    let d = scene_dir("mtl-kd", OBJ_OK, &MTL_OK.replace("Kd 0.8 0.8 0.8", "Kd 0.8 1.8 0.8"), CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.mtl:5:", "Kd"]);
}

#[test]
fn malformed_camera_json_names_line_or_field() {
    let d = scene_dir("cam-syntax", OBJ_OK, MTL_OK, "{\n \"eye\": [0, 0, 3],\n \"target\": [0 0 0]\n}");
    expect_error(&d, ".", &[], &["camera.json:3:"]);
    let d = scene_dir("cam-fov", OBJ_OK, MTL_OK, &CAMERA_JSON.replace("\"vfov_deg\": 40", "\"vfov_deg\": 0"));
    expect_error(&d, ".", &[], &["camera.json", "vfov_deg"]);
    let d = scene_dir("cam-eye", OBJ_OK, MTL_OK, &CAMERA_JSON.replace("[0, 0, 3.9]", "[0, 0, 0]"));
    expect_error(&d, ".", &[], &["camera.json", "target", "must differ from eye"]);
}

#[test]
fn malformed_toml_names_the_line_or_field() {
    let d = scene_dir("toml", OBJ_OK, MTL_OK, CAMERA_JSON);
    write(&d, "bad.toml", "obj = \"s.obj\"\n[render]\nspp = \"many\"\n");
    expect_error(&d, "bad.toml", &[], &["bad.toml:3:"]);
    write(&d, "typo.toml", "obj = \"s.obj\"\n[render]\nsppp = 4\n");
    expect_error(&d, "typo.toml", &[], &["typo.toml:3:", "sppp"]);
    write(&d, "zero.toml", "obj = \"s.obj\"\n[render]\nspp = 0\n");
    expect_error(&d, "zero.toml", &[], &["zero.toml", "render.spp"]);
    write(&d, "scale.toml", "obj = \"s.obj\"\nscale = -2\n");
    expect_error(&d, "scale.toml", &[], &["scale.toml", "scale"]);
}

#[test]
fn scene_without_emitters_is_rejected() {
    let d = scene_dir("dark", OBJ_OK, &MTL_OK.replace("Ke 10 10 10", "Ke 0 0 0"), CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj", "no emitters"]);
}

#[test]
fn degenerate_triangles_are_dropped_with_a_count() {
    // Two zero-area faces (repeated vertex, collinear vertices) beside valid ones.
    let obj = format!("{OBJ_OK}v 2 2 2\nv 3 3 3\nf 1 1 2\nf 5 6 8\nf 1 8 9\n");
    let obj = obj.replace("v 2 2 2\nv 3 3 3\n", "v 2 -1 -1\nv 3 -1 -1\n");
    let d = scene_dir("degenerate", &obj, MTL_OK, CAMERA_JSON);
    let (code, err) = run(&["render", ".", "--spp", "2", "-o", "out.exr"], &d);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("dropped 2 degenerate triangle"), "{err}");
}

#[test]
fn absurd_cli_parameters_are_rejected() {
    let d = scene_dir("cli", OBJ_OK, MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &["--spp", "0"], &["spp"]);
    expect_error(&d, ".", &["--width", "0"], &["width"]);
    expect_error(&d, ".", &["--threads", "0"], &["threads"]);
    let (code, err) = run(&["render", ".", "-o", "out.tiff"], &d);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("out.tiff") && err.contains("unknown image format"), "{err}");
}

#[test]
fn directory_with_two_objs_is_ambiguous() {
    let d = scene_dir("two-objs", OBJ_OK, MTL_OK, CAMERA_JSON);
    write(&d, "t.obj", OBJ_OK);
    expect_error(&d, ".", &[], &["2 .obj files"]);
}

#[test]
fn compare_rejects_size_mismatch() {
    let d = scene_dir("cmp", OBJ_OK, MTL_OK, CAMERA_JSON);
    assert_eq!(run(&["render", ".", "--spp", "1", "-o", "a.exr"], &d).0, 0);
    assert_eq!(run(&["render", ".", "--spp", "1", "--width", "8", "-o", "b.exr"], &d).0, 0);
    let (code, err) = run(&["compare", "a.exr", "b.exr"], &d);
    assert_eq!(code, 1);
    assert!(err.contains("sizes differ"), "{err}");
}
