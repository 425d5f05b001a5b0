//! The viewer in a real window: the binary renders a few passes, captures its own
//! window and exits; the screenshots are checked against the image it displayed.
//!
//! Needs a display (`DISPLAY`; `.ci/run` starts Xvfb with the software Vulkan
//! driver). Without one the tests print a note and pass, unless
//! `ICPREVIEW_REQUIRE_WINDOW` is set, in which case they fail.
#![cfg(feature = "gui")]

mod common;

use icpreview::render::Image;
use icpreview::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Whether a window can be opened; panics when one is required but there is none.
fn have_display(test: &str) -> bool {
    let display = std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty())
        || std::env::var_os("WAYLAND_DISPLAY").is_some_and(|d| !d.is_empty());
    if !display {
        if std::env::var_os("ICPREVIEW_REQUIRE_WINDOW").is_some() {
            panic!("{test}: ICPREVIEW_REQUIRE_WINDOW is set but there is no DISPLAY");
        }
        // Written past the test harness's capture, so the note shows in a passing run.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "{test}: skipped, no DISPLAY (set ICPREVIEW_REQUIRE_WINDOW=1 to make this a failure)"
        );
    }
    display
}

/// Runs `icpreview view …` in `dir`.
fn view(dir: &Path, args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_icpreview"))
        .current_dir(dir)
        .arg("view")
        .args(args)
        .output()
        .expect("the icpreview binary runs");
    eprintln!(
        "icpreview view {}: {}\n--- stdout\n{}--- stderr\n{}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn rgb8(path: &Path) -> image::RgbImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8()
}

/// Where the image lies in the screenshot, in pixels, from the `.json` beside a
/// `--dump-image` file.
fn image_rect(dump: &Path) -> (u32, u32, u32, u32) {
    let meta: serde_json::Value = serde_json::from_slice(&std::fs::read(dump.with_extension("json")).unwrap()).unwrap();
    let r: Vec<f64> = meta["rect_px"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    (r[0].round() as u32, r[1].round() as u32, r[2].round() as u32, r[3].round() as u32)
}

/// Per-pixel largest channel difference between the screenshot's image area and
/// `expected` (sRGB 8-bit, row 0 on top).
fn crop_diff(shot: &image::RgbImage, rect: (u32, u32, u32, u32), expected: &[u8]) -> Vec<u8> {
    let (x0, y0, w, h) = rect;
    assert!(x0 + w <= shot.width() && y0 + h <= shot.height(), "image rect {rect:?} outside the screenshot");
    let mut d = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let s = shot.get_pixel(x0 + x, y0 + y).0;
            let i = ((y * w + x) * 3) as usize;
            d.push((0..3).map(|c| s[c].abs_diff(expected[i + c])).max().unwrap());
        }
    }
    d
}

/// Record centres and radii in pixels from a records CSV (columns found by name).
fn record_pixels(csv: &Path, scene: &Scene) -> Vec<(f32, f32, f32)> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (px, py, pz, radius, pixel) = (col("px"), col("py"), col("pz"), col("radius"), col("pixel_size"));
    lines
        .filter_map(|l| {
            let v: Vec<f32> = l.split(',').map(|s| s.parse().unwrap_or(f32::NAN)).collect();
            let q = scene.camera.project(glam::Vec3A::new(v[px], v[py], v[pz]))?;
            Some((q.x, q.y, v[radius] / v[pixel].max(1e-30)))
        })
        .collect()
}

/// The five prepass levels (16 px … 1 px): every pixel has been visited.
const PASSES: &str = "5";
/// A small K: few records, so the discs leave gaps to check the overlay draws
/// nothing there.
const K: &str = "0.3";

#[test]
fn window_shows_the_render_and_the_record_overlay() {
    if !have_display("window_shows_the_render_and_the_record_overlay") {
        return;
    }
    let dir = common::temp_dir("window");
    let d = dir.to_str().unwrap();
    let mut outputs = Vec::new();
    let snapshots = format!("{d}/snapshots");
    let mut snapshot_dir = None;
    for overlay in ["off", "on"] {
        let (shot, dump, recs) =
            (format!("{d}/{overlay}.png"), format!("{d}/{overlay}.exr"), format!("{d}/{overlay}.csv"));
        let snapshot: &[&str] = if overlay == "on" { &["--save-snapshot", "--snapshot-dir", &snapshots] } else { &[] };
        let out = view(
            &dir,
            &[
                snapshot,
                &[
                    "builtin",
                    "--k",
                    K,
                    "--screenshot",
                    &shot,
                    "--exit-after-passes",
                    PASSES,
                    "--overlay",
                    overlay,
                    "--dump-image",
                    &dump,
                    "--dump-records",
                    &recs,
                ],
            ]
            .concat(),
        );
        assert!(out.status.success(), "the viewer failed (overlay {overlay})");
        if overlay == "on" {
            let stdout = String::from_utf8_lossy(&out.stdout);
            let line =
                stdout.lines().find_map(|l| l.strip_prefix("snapshot: ")).expect("the snapshot folder is printed");
            snapshot_dir = Some(PathBuf::from(line));
        }
        outputs.push((PathBuf::from(shot), PathBuf::from(dump), PathBuf::from(recs)));
    }
    let scene = Scene::builtin_cornell_box();
    let (w, h) = (scene.camera.width, scene.camera.height);

    // 1. The window shows the displayed image, pixel for pixel at 1:1 (egui's
    //    texture path decodes and re-encodes sRGB: one or two levels of rounding).
    let (off_shot, off_dump, off_recs) = &outputs[0];
    let displayed = Image::load(off_dump).unwrap();
    assert_eq!((displayed.width, displayed.height), (w, h));
    assert!(displayed.is_finite());
    let rect = image_rect(off_dump);
    assert_eq!((rect.2, rect.3), (w, h), "the automated view is 1:1");
    let shot = rgb8(off_shot);
    let diff = crop_diff(&shot, rect, &displayed.to_srgb8(0.0));
    let bad = diff.iter().filter(|d| **d > 3).count();
    let mean = diff.iter().map(|d| *d as f64).sum::<f64>() / diff.len() as f64;
    assert!(bad * 1000 <= diff.len(), "{bad} of {} pixels differ by more than 3 levels", diff.len());
    assert!(mean < 1.0, "mean difference {mean}");
    // The image is the Cornell box the right way up: red wall on the left, green on
    // the right, the light on top.
    let column_mean = |x0: u32, x1: u32| {
        let mut s = glam::Vec3A::ZERO;
        for y in h / 4..3 * h / 4 {
            for x in x0..x1 {
                s += displayed.get(x, y);
            }
        }
        s
    };
    let (left, right) = (column_mean(2, w / 10), column_mean(w - w / 10, w - 2));
    assert!(left.x > 2.0 * left.y && right.y > 2.0 * right.x, "left {left}, right {right}");
    let brightest = (0..w * h).max_by(|a, b| {
        displayed.pixels[*a as usize].element_sum().total_cmp(&displayed.pixels[*b as usize].element_sum())
    });
    let light_row = brightest.unwrap() / w;
    assert!(light_row < h / 4, "the light (brightest pixel, row {light_row}) is at the top");

    // 2. The snapshot holds all its files, and they reload to what was displayed.
    let (on_shot, on_dump, on_recs) = &outputs[1];
    let on_image = Image::load(on_dump).unwrap();
    let records = record_pixels(on_recs, &scene);
    let snap = snapshot_dir.unwrap();
    assert!(snap.starts_with(&snapshots), "{} is under --snapshot-dir", snap.display());
    assert_eq!(Image::load(&snap.join("image.exr")).unwrap(), on_image, "image.exr is the displayed image");
    let hdr = Image::load(&snap.join("image.hdr")).unwrap();
    assert!(
        hdr.pixels.iter().zip(&on_image.pixels).all(|(a, b)| (*a - *b).abs().max_element() <= b.max_element() / 64.0)
    );
    assert_eq!(rgb8(&snap.join("image.png")).into_raw(), on_image.to_srgb8(0.0), "image.png is the image as seen");
    let reloaded = icpreview::irradiance::read_records_csv(&snap.join("records.csv")).unwrap();
    assert_eq!(reloaded, icpreview::irradiance::read_records_csv(on_recs).unwrap(), "records.csv reloads");
    // view.png: the image area of the window as seen, overlay included.
    let view_png = rgb8(&snap.join("view.png"));
    let r = image_rect(on_dump);
    let on_crop = image::imageops::crop_imm(&rgb8(on_shot), r.0, r.1, r.2, r.3).to_image();
    assert_eq!(view_png, on_crop, "view.png is the window's image area");
    for json in ["parameters.json", "stats.json"] {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(snap.join(json)).unwrap()).unwrap();
        assert!(v.is_object(), "{json}");
    }

    // 3. The overlay draws where the records are and not elsewhere.
    // (Record creation runs in parallel: the two runs' caches may differ slightly,
    // so each screenshot is checked against its own records and image.)
    assert!(!record_pixels(off_recs, &scene).is_empty() || records.is_empty());
    let on = rgb8(on_shot);
    let rect_on = image_rect(on_dump);
    let diff = crop_diff(&on, rect_on, &on_image.to_srgb8(0.0));
    if records.is_empty() {
        // No records (no irradiance cache in this build): the overlay draws nothing.
        let bad = diff.iter().filter(|d| **d > 3).count();
        assert!(bad * 1000 <= diff.len(), "{bad} pixels changed with an empty overlay");
        return;
    }
    let at = |x: f32, y: f32| -> Option<u8> {
        let (x, y) = (x.floor() as i64, y.floor() as i64);
        (x >= 0 && y >= 0 && x < w as i64 && y < h as i64).then(|| diff[(y as u32 * w + x as u32) as usize])
    };
    let inside: Vec<u8> = records.iter().filter_map(|&(x, y, _)| at(x, y)).collect();
    let marked = inside.iter().filter(|d| **d > 40).count();
    assert!(
        marked * 10 >= inside.len() * 8,
        "only {marked} of {} record centres show a dot in the screenshot",
        inside.len()
    );
    // (A dot is drawn at 0.8 opacity; a disc's fill at a tenth of that changes a pixel by
    // at most ~25 levels, so a difference above 40 is a dot.)
    // Pixels beyond every disc (its support at this K, radius / K in pixels, plus a
    // margin) are unchanged.
    let reach = 1.0 / K.parse::<f32>().unwrap();
    let mut near = vec![false; (w * h) as usize];
    for &(cx, cy, r) in &records {
        let r = (r * reach).max(1.0).min(w as f32) + 3.0;
        let (y0, y1) = (((cy - r).floor().max(0.0)) as u32, ((cy + r).ceil().min(h as f32)) as u32);
        let (x0, x1) = (((cx - r).floor().max(0.0)) as u32, ((cx + r).ceil().min(w as f32)) as u32);
        for y in y0..y1 {
            for x in x0..x1 {
                if (x as f32 + 0.5 - cx).hypot(y as f32 + 0.5 - cy) <= r {
                    near[(y * w + x) as usize] = true;
                }
            }
        }
    }
    let far: Vec<u8> = diff.iter().zip(&near).filter(|(_, n)| !**n).map(|(d, _)| *d).collect();
    if far.len() < 100 {
        eprintln!("the discs cover nearly the whole image ({} pixels outside): no 'elsewhere' to check", far.len());
    } else {
        let changed = far.iter().filter(|d| **d > 3).count();
        assert!(changed * 100 <= far.len(), "{changed} of {} pixels away from every record changed", far.len());
    }
}

#[test]
fn a_broken_scene_shows_an_error_in_the_window() {
    if !have_display("a_broken_scene_shows_an_error_in_the_window") {
        return;
    }
    let dir = common::temp_dir("window-broken");
    common::write(&dir, "camera.json", common::CAMERA_JSON);
    common::write(&dir, "broken.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n");
    let shot = dir.join("error.png");
    let out = view(&dir, &[dir.to_str().unwrap(), "--screenshot", shot.to_str().unwrap(), "--exit-after-passes", "1"]);
    assert_eq!(out.status.code(), Some(2), "a failed scene exits with 2 after showing the error");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("broken.obj"), "the error names the file: {stderr}");
    // The error text is drawn in the window in the error colour (red).
    let img = rgb8(&shot);
    let red = img.pixels().filter(|p| p.0[0] > 150 && p.0[1] < 110 && p.0[2] < 110).count();
    assert!(red > 50, "no error text visible in the window ({red} red pixels)");
}

#[test]
fn k_from_the_command_line_and_the_window_gives_the_headless_record_count() {
    if !have_display("k_from_the_command_line_and_the_window_gives_the_headless_record_count") {
        return;
    }
    let dir = common::temp_dir("window-k");
    let d = dir.to_str().unwrap();
    let scene = Scene::builtin_cornell_box();
    let mut headless = std::collections::HashMap::new();
    for k in ["0.3", "1"] {
        // Five prepass levels and one final pass = a headless render at 1 spp.
        let csv = format!("{d}/h{k}.csv");
        let out = Command::new(env!("CARGO_BIN_EXE_icpreview"))
            .current_dir(&dir)
            .args([
                "render",
                "builtin",
                "--ic",
                "on",
                "--k",
                k,
                "--spp",
                "1",
                "--threads",
                "1",
                "--records",
                &csv,
                "-o",
            ])
            .arg(format!("{d}/h{k}.exr"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        headless.insert(k, record_pixels(Path::new(&csv), &scene).len());
    }
    assert!(headless["1"] > 2 * headless["0.3"], "a larger K makes more records: {headless:?}");
    // (One render thread each: with several, which record is made first decides
    // whether a neighbour is needed, and the count varies by a few percent.)
    // K from the command line, and K moved in the window after a first render (the
    // slider's path: the job keeps its records, re-interpolates, adds the missing).
    for (name, args, k) in [
        ("k0.3", &["--k", "0.3"][..], "0.3"),
        ("k1", &["--k", "1"][..], "1"),
        ("k0.3-then-1", &["--k", "0.3", "--then-k", "1"][..], "1"),
    ] {
        let (shot, recs, dump) = (format!("{d}/{name}.png"), format!("{d}/{name}.csv"), format!("{d}/{name}.exr"));
        let out = view(
            &dir,
            &[
                &["builtin", "--threads", "1", "--screenshot", &shot, "--exit-after-passes", "6"][..],
                &["--dump-records", &recs, "--dump-image", &dump],
                args,
            ]
            .concat(),
        );
        assert!(out.status.success());
        let meta: serde_json::Value =
            serde_json::from_slice(&std::fs::read(Path::new(&dump).with_extension("json")).unwrap()).unwrap();
        assert_eq!(meta["k"].as_f64().unwrap() as f32, k.parse::<f32>().unwrap(), "{name}");
        if name.contains("then") {
            let rebuild = meta["rebuild"].as_str().unwrap_or("");
            assert!(rebuild.contains("re-interpolated"), "{name}: a K change keeps the records: {rebuild}");
        }
        let (w, h) = (record_pixels(Path::new(&recs), &scene).len(), headless[k]);
        eprintln!("{name}: {w} records in the window, {h} headless at K = {k}");
        if name.contains("then") {
            // Records made at K = 0.3 stay, so the set differs from a fresh render at
            // K = 1 by the records the sparser set spared or forced
            // (`docs/defaults.md#tests-window`).
            assert!((w as f64 - h as f64).abs() <= 0.05 * h as f64 + 3.0, "{name}: window {w} vs headless {h}");
        } else {
            // On one thread both runs create records in the same order: the same count.
            assert_eq!(w, h, "{name}: the window and the headless render make the same records");
        }
    }
}

/// The dumped records' ellipses in raster pixels: centre, semi-axes (at `reach`) as
/// raster vectors from the centre along the major and the minor axis, and whether
/// the record is elongated (radius2 ≤ 0.8 radius).
fn ellipse_pixels(
    records: &[icpreview::irradiance::Record],
    scene: &Scene,
    reach: f32,
) -> Vec<(glam::Vec2, glam::Vec2, glam::Vec2, bool)> {
    records
        .iter()
        .filter_map(|r| {
            let c = scene.camera.project(r.p)?;
            let minor = r.n.cross(r.axis);
            let s1 = (r.radius * reach).max(r.pixel_size);
            let s2 = (r.radius2 * reach).max(r.pixel_size);
            let major_px = scene.camera.project(r.p + r.axis * s1)? - c;
            let minor_px = scene.camera.project(r.p + minor * s2)? - c;
            Some((c, major_px, minor_px, r.radius2 <= 0.8 * r.radius))
        })
        .collect()
}

#[test]
fn hessian_records_show_as_ellipses_in_the_overlay() {
    if !have_display("hessian_records_show_as_ellipses_in_the_overlay") {
        return;
    }
    // Sparse enough that the rims of neighbouring records seldom cross the points
    // checked below (at larger K they cover most of the wall).
    const K_HESSIAN: &str = "1";
    let dir = common::temp_dir("window-hessian");
    let d = dir.to_str().unwrap();
    let mut runs = Vec::new();
    for overlay in ["off", "on"] {
        let (shot, dump, recs) =
            (format!("{d}/{overlay}.png"), format!("{d}/{overlay}.exr"), format!("{d}/{overlay}.csv"));
        let out = view(
            &dir,
            &[
                "builtin",
                "--weighting",
                "hessian",
                "--k",
                K_HESSIAN,
                // Wider ellipses than the 20-pixel default clamp allows: at 20 px
                // only a few records are elongated enough to check, and the
                // fractions below rest on a handful of points.
                "--max-px",
                "40",
                "--threads",
                "1",
                "--screenshot",
                &shot,
                "--exit-after-passes",
                PASSES,
                "--overlay",
                overlay,
                "--ellipses",
                "outline",
                "--dump-image",
                &dump,
                "--dump-records",
                &recs,
            ],
        );
        assert!(out.status.success(), "the viewer failed (overlay {overlay})");
        runs.push((PathBuf::from(shot), PathBuf::from(dump), PathBuf::from(recs)));
    }
    let scene = Scene::builtin_cornell_box();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let (on_shot, on_dump, on_recs) = &runs[1];
    let records = icpreview::irradiance::read_records_csv(on_recs).unwrap();
    assert!(!records.is_empty(), "the Hessian strategy made no records");

    // 1. The Hessian strategy makes ellipses: some records are clearly anisotropic,
    //    none has its second radius above the first, every axis is a unit tangent.
    let elongated = records.iter().filter(|r| r.radius2 <= 0.8 * r.radius).count();
    assert!(elongated >= 5, "only {elongated} of {} records have radius2 ≤ 0.8 radius", records.len());
    for r in &records {
        assert!(r.radius2 <= r.radius * (1.0 + 1e-5) && r.radius2 > 0.0, "radii {} {}", r.radius, r.radius2);
        assert!((r.axis.length() - 1.0).abs() < 1e-3 && r.axis.dot(r.n).abs() < 1e-3, "axis {}", r.axis);
    }

    // 2. The overlay marks the records: a dot at (nearly) every centre.
    let on_image = Image::load(on_dump).unwrap();
    let diff = crop_diff(&rgb8(on_shot), image_rect(on_dump), &on_image.to_srgb8(0.0));
    let at = |q: glam::Vec2| -> Option<u8> {
        let (x, y) = (q.x.floor() as i64, q.y.floor() as i64);
        (x >= 0 && y >= 0 && x < w as i64 && y < h as i64).then(|| diff[(y as u32 * w + x as u32) as usize])
    };
    // The largest difference within a pixel of q (the rim's place is known to about
    // a pixel: projection and rounding).
    let near = |q: glam::Vec2| -> Option<u8> {
        let mut m: Option<u8> = None;
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let Some(v) = at(q + glam::Vec2::new(dx as f32, dy as f32)) {
                    m = Some(m.map_or(v, |m| m.max(v)));
                }
            }
        }
        m
    };
    let reach = 1.0 / K_HESSIAN.parse::<f32>().unwrap();
    let ellipses = ellipse_pixels(&records, &scene, reach);
    let centres: Vec<u8> = ellipses.iter().filter_map(|e| at(e.0)).collect();
    let dots = centres.iter().filter(|d| **d > 40).count();
    assert!(dots * 10 >= centres.len() * 8, "only {dots} of {} record centres show a dot", centres.len());

    // 3. Each elongated record's rim (drawn about 1.5 px wide inside the boundary)
    //    passes just inside the tips of its major axis but not through the points as
    //    far across it (where a circle of the major radius would be drawn). Other
    //    records' rims may cross either point, so this compares fractions over the
    //    elongated records whose minor axis spans at least 3 pixels. (One render
    //    thread: the same records every run.)
    let (mut tips, mut tips_marked, mut across, mut across_marked) = (0, 0, 0, 0);
    for &(c, major, minor, long) in &ellipses {
        if !long || minor.length() < 3.0 || major.length() < minor.length() + 3.0 {
            continue;
        }
        // 0.75 px inside the rim, along the major axis and across it.
        let inset = (major.length() - 0.75) / major.length();
        let across_dir = minor.normalize() * major.length() * inset;
        for s in [-1.0, 1.0] {
            if let Some(v) = near(c + s * inset * major) {
                tips += 1;
                tips_marked += (v > 20) as usize;
            }
            if let Some(v) = near(c + s * across_dir) {
                across += 1;
                across_marked += (v > 20) as usize;
            }
        }
    }
    eprintln!("major-axis tips on a rim: {tips_marked} of {tips}; as far across: {across_marked} of {across}");
    assert!(tips >= 4, "too few elongated records wide enough to check ({tips} tips)");
    let (ft, fa) = (tips_marked as f64 / tips as f64, across_marked as f64 / across.max(1) as f64);
    assert!(ft >= 0.6, "only {tips_marked} of {tips} major-axis tips lie on a drawn rim");
    assert!(fa + 0.25 <= ft, "points across the minor axis are drawn as often ({fa:.2}) as the tips ({ft:.2})");
}

/// A cache file loaded into the window (`--load-cache`), then the camera moved
/// (`--then-camera`, as a move in the window does): every loaded record is kept,
/// few are added, and the image shows the new view.
#[test]
fn a_loaded_cache_survives_a_camera_move_in_the_window() {
    if !have_display("a_loaded_cache_survives_a_camera_move_in_the_window") {
        return;
    }
    let dir = common::temp_dir("window-cache-camera");
    let d = dir.to_str().unwrap();
    let bin = env!("CARGO_BIN_EXE_icpreview");
    let c = Scene::builtin_cornell_box().camera;
    let moved =
        icpreview::scene::Camera::new(c.eye + glam::Vec3A::new(0.4, 0.2, 0.0), c.target, c.up, c.vfov_deg, 128, 128);
    common::write(&dir, "cam_a.json", &c.with_size(128, 128).to_json());
    common::write(&dir, "cam_b.json", &moved.to_json());
    let headless = |name: &str, extra: &[&str]| {
        let out = Command::new(bin)
            .args([
                "render",
                "builtin",
                "--ic",
                "on",
                "--spp",
                "2",
                "--threads",
                "1",
                "--width",
                "128",
                "--height",
                "128",
            ])
            .args(extra)
            .args(["-o", &format!("{d}/{name}.exr"), "--stats", &format!("{d}/{name}.json")])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stats: serde_json::Value =
            serde_json::from_slice(&std::fs::read(format!("{d}/{name}.json")).unwrap()).unwrap();
        (
            icpreview::render::Image::load(Path::new(&format!("{d}/{name}.exr"))).unwrap(),
            stats["records"].as_u64().unwrap(),
        )
    };
    let (view_a, saved) = headless("a", &["--save-cache", &format!("{d}/a.icc")]);
    let (view_b, _) = headless("b", &["--camera", &format!("{d}/cam_b.json")]);
    let (shot, recs, dump) = (format!("{d}/shot.png"), format!("{d}/recs.csv"), format!("{d}/dump.exr"));
    let out = view(
        &dir,
        &[
            "builtin",
            "--threads",
            "1",
            "--camera",
            &format!("{d}/cam_a.json"),
            "--load-cache",
            &format!("{d}/a.icc"),
            "--then-camera",
            &format!("{d}/cam_b.json"),
            "--screenshot",
            &shot,
            "--exit-after-passes",
            "6",
            "--dump-records",
            &recs,
            "--dump-image",
            &dump,
        ],
    );
    assert!(out.status.success());
    let shown = icpreview::irradiance::read_records_csv(Path::new(&recs)).unwrap();
    eprintln!("{saved} records saved from view A, {} shown after the move", shown.len());
    assert!(shown.len() as u64 >= saved, "every loaded record is kept: {} of {saved}", shown.len());
    assert!((shown.len() as u64) < saved + saved / 2, "few new records: {} from {saved} loaded", shown.len());
    let image = icpreview::render::Image::load(Path::new(&dump)).unwrap();
    let (to_b, to_a) = (
        icpreview::metrics::compare(&image, &view_b).unwrap().relmse,
        icpreview::metrics::compare(&image, &view_a).unwrap().relmse,
    );
    assert!(to_b < 0.5 * to_a, "the window shows view B: relMSE {to_b:.3e} to B, {to_a:.3e} to A");
}

#[test]
fn the_error_layer_draws_the_error_against_the_reference() {
    if !have_display("the_error_layer_draws_the_error_against_the_reference") {
        return;
    }
    let dir = common::temp_dir("window-layer");
    let d = dir.to_str().unwrap();
    let reference_path = common::root().join("references/cornell-box/full_256.exr");
    let (shot, dump) = (format!("{d}/shot.png"), format!("{d}/dump.exr"));
    let out = view(
        &dir,
        &[
            "builtin",
            "--reference",
            reference_path.to_str().unwrap(),
            "--layer",
            "error",
            "--overlay",
            "off",
            "--screenshot",
            &shot,
            "--exit-after-passes",
            "6",
            "--dump-image",
            &dump,
        ],
    );
    assert!(out.status.success());
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(Path::new(&dump).with_extension("json")).unwrap()).unwrap();
    assert_eq!((meta["layer"].as_str(), meta["layer_note"].is_null()), (Some("error"), true), "{meta}");
    // The displayed image's per-pixel relative error (the relMSE's term, as
    // `icpreview compare` defines it), restated here rather than taken from the app.
    let image = Image::load(Path::new(&dump)).unwrap();
    let reference = Image::load(&reference_path).unwrap();
    let log_err: Vec<f32> = image
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(t, r)| {
            let q = (*t - *r) * (*t - *r) / (*r * *r + glam::Vec3A::splat(0.01));
            (q.element_sum() / 3.0).sqrt().max(1e-6).log10()
        })
        .collect();
    // The layer's colour scale rises monotonically in green (a viridis-like ramp
    // from 1e-3 to 1): pixels binned by their error, from the least to the most
    // wrong quarter, must show a rising mean green. One pass of noise spreads the
    // errors over two decades, so neighbouring quarters differ by tens of levels;
    // 8 levels is far above the screenshot's rounding.
    let shot = rgb8(Path::new(&shot));
    let (x0, y0, w, h) = image_rect(Path::new(&dump));
    assert_eq!((w, h), (image.width, image.height), "shown 1:1");
    let mut order: Vec<usize> = (0..log_err.len()).collect();
    order.sort_by(|&a, &b| log_err[a].total_cmp(&log_err[b]));
    let green = |i: usize| shot.get_pixel(x0 + i as u32 % w, y0 + i as u32 / w).0[1] as f64;
    let quarters: Vec<f64> = order
        .chunks(order.len() / 4)
        .take(4)
        .map(|q| q.iter().map(|&i| green(i)).sum::<f64>() / q.len() as f64)
        .collect();
    eprintln!("mean green by error quarter: {quarters:?}");
    assert!(quarters.windows(2).all(|p| p[1] > p[0] + 8.0), "green rises with the error: {quarters:?}");
    // And it is not the render: the render's own pixels would not follow the error.
    let rendered = image.to_srgb8(0.0);
    let diff = crop_diff(&shot, (x0, y0, w, h), &rendered);
    assert!(diff.iter().filter(|v| **v > 30).count() * 2 > diff.len(), "the layer replaces the image");
}
