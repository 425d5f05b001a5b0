//! Normal maps, bump maps and displacement (`scenes/normal-map`, `scenes/bump`,
//! `scenes/displaced`): the cache against the project's path tracer (the truth,
//! never a render sharing the cache), its record count against the same scene with
//! the map lines removed from its MTL, and the map's effect on the image.

mod common;
use common::*;
use icpreview::metrics::compare;
use icpreview::render::{Rendered, render_scene};
use icpreview::scene::Scene;
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The shipped scene `name`, or a copy of it with its map lines removed.
fn scene_dir(name: &str, mapped: bool) -> PathBuf {
    let dir = root().join("scenes").join(name);
    if mapped {
        return dir;
    }
    let copy = temp_dir(&format!("unmapped-{name}"));
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        let text = std::fs::read(&p).unwrap();
        let text = if p.extension().is_some_and(|e| e == "mtl") {
            let s = String::from_utf8(text).unwrap();
            let map_line = |l: &&str| ["norm ", "bump ", "map_Bump ", "disp "].iter().any(|k| l.starts_with(k));
            s.lines().filter(|l| !map_line(l)).map(|l| format!("{l}\n")).collect::<String>().into_bytes()
        } else {
            text
        };
        std::fs::write(copy.join(p.file_name().unwrap()), text).unwrap();
    }
    copy
}

fn load(dir: &Path) -> (Scene, RenderSettings) {
    icpreview::settings::load(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
}

/// The default cached pipeline at `spp` (records keyed on the base surface or not).
fn cached(dir: &Path, base_surface: bool, spp: u32) -> Rendered {
    let (scene, mut s) = load(dir);
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = true;
    s.ic.base_surface = base_surface;
    s.spp = spp;
    s.seed = 1;
    render_scene(Arc::new(scene), s, &|_, _, _| {})
}

/// What one scene must show at `spp`; `records_bound` is the allowed ratio of
/// records to the unmapped scene's.
fn check(name: &str, records_bound: f64, spp: u32) {
    let (truth, se, noise) = path_reference(&load(&scene_dir(name, true)).0, 128);
    let t = truth.mean();
    let on = cached(&scene_dir(name, true), true, spp);
    let plain = cached(&scene_dir(name, false), true, spp);
    let off = cached(&scene_dir(name, true), false, spp);
    let m = on.image.mean();
    let (c_on, c_plain, c_off) = (
        compare(&on.image, &truth).unwrap(),
        compare(&plain.image, &truth).unwrap(),
        compare(&off.image, &truth).unwrap(),
    );
    eprintln!(
        "{name}: records {} (unmapped {}, keyed on the map {}); relMSE vs truth {:.3e} (unmapped {:.3e}, keyed on \
         the map {:.3e}; truth's noise {noise:.1e}); mean ratio {:.4} / {:.4} / {:.4} (keyed on the map {:.4} / \
         {:.4} / {:.4}); truth SE {:.4}",
        on.records.len(),
        plain.records.len(),
        off.records.len(),
        c_on.relmse,
        c_plain.relmse,
        c_off.relmse,
        m.x / t.x,
        m.y / t.y,
        m.z / t.z,
        off.image.mean().x / t.x,
        off.image.mean().y / t.y,
        off.image.mean().z / t.z,
        se[0] / t.x as f64,
    );
    // The truth's own noise: 2 × 128 spp at 128², SE of its mean under 0.2 %
    // (asserted), small beside the 2 % the cache is allowed.
    for c in 0..3 {
        assert!(se[c] < 0.002 * t[c] as f64, "{name}: channel {c}: truth SE {} of {}", se[c], t[c]);
        let ratio = m[c] / t[c];
        assert!((ratio - 1.0).abs() < 0.02, "{name}: channel {c}: cache/path-tracer mean {ratio:.4}");
    }
    assert!(on.image.pixels.iter().all(|p| p.is_finite() && p.min_element() >= 0.0), "{name}: a bad pixel");
    let ratio = on.records.len() as f64 / plain.records.len() as f64;
    assert!(ratio < records_bound, "{name}: {} records against {} unmapped", on.records.len(), plain.records.len());
    // The map shows: leaving it out costs more than twice the cache's own error.
    // Both relMSEs hold the truth's noise (E[relMSE] = error + noise), so it is
    // taken off either side first.
    let (own, missing) = (c_on.relmse - noise, c_plain.relmse - noise);
    assert!(missing > 2.0 * own, "{name}: the map changes little: unmapped {missing:.3e} against {own:.3e}");
    // Keying records on the mapped normal (or displaced point) instead makes more.
    assert!(
        off.records.len() > on.records.len(),
        "{name}: {} keyed on the map, {} on the base",
        off.records.len(),
        on.records.len()
    );
}

#[test]
fn a_normal_mapped_wall_matches_the_path_tracer_without_more_records() {
    check("normal-map", 1.5, 16);
}

#[test]
fn a_bump_mapped_floor_matches_the_path_tracer_without_more_records() {
    check("bump", 1.5, 16);
}

#[test]
fn a_displaced_floor_matches_the_path_tracer_with_at_most_twice_the_records() {
    // 24 spp: every final pass refines records (by gathers where each was first
    // gathered, the displaced point); the mean must hold through 24 of them.
    check("displaced", 2.0, 24);
}

#[test]
fn missing_and_degenerate_texture_coordinates_warn() {
    let d = temp_dir("uv-warnings");
    let mtl = "newmtl light\nKd 0.5\nKe 10\nnewmtl bumpy\nKd 0.8\nbump -bm 0.1 h.png\nnewmtl raised\nKd 0.8\n\
               disp h.png\n";
    image::save_buffer(d.join("h.png"), &[0, 128, 255, 60], 2, 2, image::ColorType::L8).unwrap();
    let obj = "mtllib s.mtl\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\nv -1 -1 -1\nv 1 -1 -1\nv 1 -1 1\nvt 0 0\n\
               usemtl light\nf 1 2 3\nf 1 3 4\no a\nusemtl bumpy\nf 5 7 6\no b\nusemtl bumpy\nf 5/1 7/1 6/1\n\
               o c\nusemtl raised\nf 5 6 7\n";
    write(&d, "s.obj", obj);
    write(&d, "s.mtl", mtl);
    write(&d, "camera.json", CAMERA_JSON);
    let (scene, _) = load(&d);
    let w = scene.report.warnings.join("\n");
    assert!(w.contains("1 triangle(s) of a normal- or bump-mapped material have no texture coordinates"), "{w}");
    assert!(w.contains("1 triangle(s) of a normal- or bump-mapped material have degenerate"), "{w}");
    assert!(w.contains("displacement: 1 triangle(s)") && w.contains("no texture coordinates"), "{w}");
    assert!(w.contains("s.obj"), "warnings name the file: {w}");
}
