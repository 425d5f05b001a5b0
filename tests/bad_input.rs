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

#[test]
fn compare_away_from_edges_names_the_file_whose_size_differs_from_the_camera() {
    let d = scene_dir("cmp-mask", OBJ_OK, MTL_OK, CAMERA_JSON);
    assert_eq!(run(&["render", ".", "--spp", "1", "--width", "8", "--height", "8", "-o", "a.exr"], &d).0, 0);
    let (code, err) = run(&["compare", "a.exr", "a.exr", "--away-from-edges", "."], &d);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("a.exr: 8×8") && err.contains("--away-from-edges"), "{err}");
    let (code, err) = run(&["compare", "a.exr", "a.exr", "--away-from-edges", "missing"], &d);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("missing"), "{err}");
}

#[test]
fn one_number_colours_are_grey_and_two_name_the_line() {
    // `Kd 0.5` is legal MTL (grey); tobj alone would panic on it.
    let d = scene_dir("kd-grey", OBJ_OK, &MTL_OK.replace("Kd 0.8 0.8 0.8", "Kd 0.8"), CAMERA_JSON);
    let (code, err) = run(&["render", ".", "--spp", "1", "-o", "out.exr"], &d);
    assert_eq!(code, 0, "{err}");
    for (bad, line) in [("Kd 0.5 0.5", 2), ("Ke 18 13", 3), ("Kd 0.5 0.5 0.5 0.5", 2)] {
        let key = &bad[..2];
        let mtl = MTL_OK.replacen(&format!("{key} "), &format!("{bad}\n#{key} "), 1);
        let d = scene_dir("kd-two", OBJ_OK, &mtl, CAMERA_JSON);
        expect_error(&d, ".", &[], &[&format!("s.mtl:{line}:"), "1 number (grey) or 3"]);
    }
}

#[test]
fn materials_that_do_not_exist_are_named() {
    // A usemtl typo would silently give the default material.
    let d = scene_dir("usemtl-typo", &OBJ_OK.replace("usemtl white", "usemtl whiet"), MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj:12:", "whiet", "no such material", "white"]);
    // A bare usemtl / newmtl, an empty MTL, a file that is not an MTL.
    let d = scene_dir("usemtl-bare", &OBJ_OK.replace("usemtl white", "usemtl"), MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.obj:12:", "needs a name"]);
    let d = scene_dir("newmtl-bare", OBJ_OK, &MTL_OK.replace("newmtl white", "newmtl"), CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.mtl:4:", "needs a name"]);
    for (what, mtl) in [("empty", ""), ("not-mtl", "{\"eye\": [0, 0, 3]}\n")] {
        let d = scene_dir(&format!("mtl-{what}"), OBJ_OK, mtl, CAMERA_JSON);
        expect_error(&d, ".", &[], &["s.mtl", "no materials"]);
    }
}

#[test]
fn tabs_are_whitespace_and_unknown_statements_warn() {
    let obj = OBJ_OK.replace("mtllib s.mtl", "mtllib\ts.mtl").replace("usemtl white", "usemtl\twhite") + "vv 1 2 3\n";
    let d = scene_dir("tabs", &obj, &MTL_OK.replace("Kd 0.8 0.8 0.8", "Kd\t0.8\t0.8\t0.8"), CAMERA_JSON);
    let (code, err) = run(&["render", ".", "--spp", "1", "-o", "out.exr"], &d);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("warning:") && err.contains("1 line(s) with unknown statements") && err.contains("'vv'"),
        "{err}"
    );
}

#[test]
fn emitters_lost_to_degeneracy_are_named() {
    // The light's two triangles collapse to zero area: say so, not just "no emitters".
    let obj = OBJ_OK.replace("v 1 1 -1\nv 1 1 1\n", "v -1 1 -1\nv -1 1 -1\n");
    let d = scene_dir("light-degenerate", &obj, MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["no emitters", "degenerate", "light"]);
    // An emissive material no triangle uses.
    let obj = OBJ_OK.replace("usemtl light", "usemtl white");
    let d = scene_dir("light-unused", &obj, MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &[], &["no emitters", "no triangle uses an emissive material (light)"]);
}

#[test]
fn threads_are_bounded() {
    let d = scene_dir("threads", OBJ_OK, MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &["--threads", "100000"], &["--threads", "too many", "per core"]);
}

#[test]
fn outputs_are_checked_before_the_render_and_never_replace_what_is_not_a_file() {
    let d = scene_dir("targets", OBJ_OK, MTL_OK, CAMERA_JSON);
    // A folder, and a named pipe, where a file would go: refused, left as they were.
    std::fs::create_dir(d.join("dir.exr")).unwrap();
    let (code, err) = run(&["render", ".", "--spp", "1", "-o", "dir.exr"], &d);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("dir.exr") && err.contains("a folder") && err.contains("refusing"), "{err}");
    assert!(d.join("dir.exr").is_dir());
    let fifo = Command::new("mkfifo").arg(d.join("pipe.json")).status().unwrap();
    assert!(fifo.success());
    expect_error(&d, ".", &["--stats", "pipe.json"], &["pipe.json", "a pipe", "refusing"]);
    {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(d.join("pipe.json")).unwrap().file_type().is_fifo());
    }
    // Two outputs naming one file, and a folder that does not exist.
    expect_error(&d, ".", &["--stats", "./out.png"], &["--stats", "-o", "name the same file"]);
    expect_error(&d, ".", &["--ic", "on", "--records", "nowhere/r.csv"], &["nowhere", "does not exist"]);
    // A link is written through: its target gets the image, the link stays.
    write(&d, "real.exr", "old");
    std::os::unix::fs::symlink("real.exr", d.join("link.exr")).unwrap();
    let (code, err) = run(&["render", ".", "--spp", "1", "-o", "link.exr"], &d);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::symlink_metadata(d.join("link.exr")).unwrap().file_type().is_symlink());
    assert!(std::fs::read(d.join("real.exr")).unwrap().len() > 3, "the link's target holds the image");
    // bench (a default feature) checks its folder before the sweep.
    if cfg!(feature = "bench") {
        let (code, err) = run(&["bench", ".", "--reference", "real.exr", "--out", "real.exr/x"], &d);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("--out") && err.contains("real.exr"), "{err}");
    }
}

#[test]
fn a_failed_render_leaves_existing_outputs_intact() {
    // The outputs exist; the render then fails (its MTL is bad): all three stay.
    let d = scene_dir("intact", OBJ_OK, &MTL_OK.replace("Ke 10 10 10", "Ke 10 x 10"), CAMERA_JSON);
    for f in ["out.exr", "stats.json", "records.csv"] {
        write(&d, f, "precious");
    }
    let (code, err) =
        run(&["render", ".", "--ic", "on", "-o", "out.exr", "--stats", "stats.json", "--records", "records.csv"], &d);
    assert_eq!(code, 1, "{err}");
    for f in ["out.exr", "stats.json", "records.csv"] {
        assert_eq!(std::fs::read_to_string(d.join(f)).unwrap(), "precious", "{f}");
    }
}

#[test]
fn scene_file_fields_name_the_real_cause() {
    let d = scene_dir("toml-cause", OBJ_OK, MTL_OK, CAMERA_JSON);
    std::fs::create_dir(d.join("sub")).unwrap();
    // `obj` names a folder: the folder is blamed, not a camera.json beside it.
    write(&d, "dir.toml", "obj = \"sub\"\n");
    expect_error(&d, "dir.toml", &[], &["dir.toml", "field `obj`", "is a folder"]);
    write(&d, "gone.toml", "obj = \"gone.obj\"\n");
    expect_error(&d, "gone.toml", &[], &["gone.toml", "field `obj`", "not found"]);
    for scale in ["1e30", "1e-30"] {
        write(&d, "scale.toml", &format!("obj = \"s.obj\"\nscale = {scale}\n"));
        expect_error(&d, "scale.toml", &[], &["scale.toml", "field `scale`", "between"]);
    }
    // An hfov that square pixels contradict.
    let cam = CAMERA_JSON.replace("\"vfov_deg\": 40", "\"vfov_deg\": 40, \"hfov_deg\": 60");
    let d = scene_dir("hfov", OBJ_OK, MTL_OK, &cam);
    expect_error(&d, ".", &[], &["camera.json", "hfov_deg", "square pixels make it 40"]);
    let cam = CAMERA_JSON.replace("\"vfov_deg\": 40", "\"vfov_deg\": 40, \"hfov_deg\": 40");
    let d = scene_dir("hfov-ok", OBJ_OK, MTL_OK, &cam);
    assert_eq!(run(&["render", ".", "--spp", "1", "-o", "out.exr"], &d).0, 0);
}

#[test]
fn flags_for_parts_that_do_not_run_are_errors() {
    let d = scene_dir("flags", OBJ_OK, MTL_OK, CAMERA_JSON);
    expect_error(&d, ".", &["--integrator", "path", "--k", "2"], &["--k", "irradiance cache", "off"]);
    expect_error(&d, ".", &["--integrator", "path", "--gather-rays", "8"], &["--gather-rays", "photon"]);
    expect_error(&d, ".", &["--exposure", "NaN"], &["--exposure", "finite"]);
    // An extreme exposure saturates: the emitter and the lit wall are white, not black.
    let (code, err) = run(&["render", ".", "--spp", "1", "--exposure", "1e30", "-o", "bright.png"], &d);
    assert_eq!(code, 0, "{err}");
    let png = image::open(d.join("bright.png")).unwrap().to_rgb8();
    assert!(png.pixels().any(|p| p.0 == [255, 255, 255]), "nothing saturated");
}

#[test]
fn compare_decodes_png_refuses_nan_and_says_undefined() {
    let d = scene_dir("cmp-png", OBJ_OK, MTL_OK, CAMERA_JSON);
    // A mid-grey PNG (sRGB 188 ≈ linear 0.5) against a linear 0.5 EXR: ratio ≈ 1.
    let grey = image::RgbImage::from_pixel(4, 4, image::Rgb([188, 188, 188]));
    grey.save(d.join("grey.png")).unwrap();
    let half = image::Rgb32FImage::from_pixel(4, 4, image::Rgb([0.5f32, 0.5, 0.5]));
    image::DynamicImage::ImageRgb32F(half).save(d.join("half.exr")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_icpreview"))
        .args(["compare", "grey.png", "half.exr"])
        .current_dir(&d)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let ratio: f64 =
        text.lines().find(|l| l.starts_with("mean ratio")).unwrap().split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!((ratio - 1.0).abs() < 0.01, "PNG read as sRGB: ratio {ratio}\n{text}");
    // A black reference: the ratio is undefined, said so.
    let black = image::Rgb32FImage::from_pixel(4, 4, image::Rgb([0.0f32; 3]));
    image::DynamicImage::ImageRgb32F(black).save(d.join("black.exr")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_icpreview"))
        .args(["compare", "half.exr", "black.exr"])
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("mean ratio  undefined undefined undefined"));
    // A reference with NaN is refused; a file that is no image is named once.
    let nan = image::Rgb32FImage::from_pixel(4, 4, image::Rgb([f32::NAN, 0.0, 0.0]));
    image::DynamicImage::ImageRgb32F(nan).save(d.join("nan.exr")).unwrap();
    let (code, err) = run(&["compare", "half.exr", "nan.exr"], &d);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("NaN"), "{err}");
    write(&d, "junk.exr", "not an image");
    let (code, err) = run(&["compare", "junk.exr", "half.exr"], &d);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("junk.exr: cannot read image"), "{err}");
    let words: Vec<&str> = err.split_whitespace().collect();
    let unique: std::collections::HashSet<&&str> = words.iter().filter(|w| w.len() > 5).collect();
    assert_eq!(unique.len(), words.iter().filter(|w| w.len() > 5).count(), "a message said twice: {err}");
}

#[cfg(feature = "gui")]
#[test]
fn the_window_without_a_display_says_so_and_names_the_headless_command() {
    let d = temp_dir("no-display");
    let out = Command::new(env!("CARGO_BIN_EXE_icpreview"))
        .args(["view"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("no display") && err.contains("icpreview render"), "{err}");
}

/// CRC-32 (ISO 3309, as PNG chunks use), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A PNG file whose header says 0 × 0 (no encoder writes one; a hand-made file can).
fn empty_png() -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend([0u8; 8]);
    ihdr.extend([8, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(13u32.to_be_bytes());
    png.extend(&ihdr);
    png.extend(crc32(&ihdr).to_be_bytes());
    png.extend(0u32.to_be_bytes());
    png.extend(b"IEND");
    png.extend(crc32(b"IEND").to_be_bytes());
    png
}

#[test]
fn bad_maps_name_the_mtl_line() {
    let grey = |d: &Path, name: &str| image::save_buffer(d.join(name), &[9, 200], 2, 1, image::ColorType::L8).unwrap();
    let rgb = |d: &Path, name: &str| image::save_buffer(d.join(name), &[9; 6], 2, 1, image::ColorType::Rgb8).unwrap();
    let with = |name: &str, line: &str| scene_dir(name, OBJ_OK, &format!("{MTL_OK}{line}\n"), CAMERA_JSON);
    // A good map of each kind loads (the OBJ has no UVs: a warning, not an error).
    let d = with("map-ok", "norm n.png\nnewmtl other\nKd 0.5\nbump -bm 0.5 h.png");
    rgb(&d, "n.png");
    grey(&d, "h.png");
    let d2 = with("map-ok-disp", "disp -mm 0 0.1 h.png");
    grey(&d2, "h.png");
    for d in [&d, &d2] {
        let (code, err) = run(&["render", ".", "--spp", "1", "-o", "out.exr"], d);
        assert_eq!(code, 0, "{err}");
        assert!(err.contains("no texture coordinates"), "{err}");
    }
    // The missing file, a file that is not an image, the wrong channels, 0 × 0.
    let d = with("map-missing", "norm nowhere.png");
    expect_error(&d, ".", &[], &["s.mtl:6:", "norm", "nowhere.png", "not found"]);
    let d = with("map-text", "bump h.png");
    write(&d, "h.png", "not an image\n");
    expect_error(&d, ".", &[], &["s.mtl:6:", "bump", "h.png", "not an image"]);
    let d = with("map-grey-normal", "norm n.png");
    grey(&d, "n.png");
    expect_error(&d, ".", &[], &["s.mtl:6:", "n.png", "normal map needs three (RGB)"]);
    let d = with("map-rgb-height", "disp h.png");
    rgb(&d, "h.png");
    expect_error(&d, ".", &[], &["s.mtl:6:", "h.png", "height map needs one (greyscale)"]);
    let d = with("map-empty", "map_Bump h.png");
    std::fs::write(d.join("h.png"), empty_png()).unwrap();
    expect_error(&d, ".", &[], &["s.mtl:6:", "map_Bump", "h.png"]);
    // Statements: options, a missing file name, two shading maps, before newmtl.
    let d = with("map-option", "norm -bm 2 n.png");
    expect_error(&d, ".", &[], &["s.mtl:6:", "option '-bm' is not supported"]);
    let d = with("map-no-file", "bump -bm 0.5");
    expect_error(&d, ".", &[], &["s.mtl:6:", "needs a file name"]);
    let d = with("map-two", "norm n.png\nbump h.png");
    expect_error(&d, ".", &[], &["s.mtl:7:", "already has a norm map (line 6)"]);
    let d = scene_dir("map-first", OBJ_OK, &format!("disp h.png\n{MTL_OK}"), CAMERA_JSON);
    expect_error(&d, ".", &[], &["s.mtl:1:", "before any newmtl"]);
}

#[test]
fn a_gltf_file_requiring_an_unknown_extension_fails_cleanly() {
    let d = temp_dir("gltf-cli");
    let json = r#"{"asset": {"version": "2.0"}, "extensionsRequired": ["KHR_draco_mesh_compression"]}"#;
    std::fs::write(d.join("s.glb"), glb(json.as_bytes(), &[])).unwrap();
    expect_error(&d, "s.glb", &[], &["s.glb", "KHR_draco_mesh_compression"]);
}
