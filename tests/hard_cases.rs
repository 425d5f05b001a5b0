//! The hard-case suite (`scenes/hard/`, DESIGN.md "Hard cases"): every scene renders
//! with the cache without NaN/inf or negative values, with a bounded record count,
//! and close to the brute-force per-pixel final gather on the same photon map.

mod common;
use common::*;
use icpreview::irradiance::Weighting;
use icpreview::metrics::compare;
use icpreview::render::{Rendered, render_scene};
use icpreview::scene::{IntegratorKind, Scene};
use std::path::Path;
use std::sync::Arc;

const SIZE: u32 = 40;

fn load(path: &Path) -> Scene {
    let s = Scene::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Scene { camera: s.camera.with_size(SIZE, SIZE), ..s }
}

/// Renders `path` with the cache on or off; everything else as the scene file says
/// (K, caustic photons…), with fewer photons and samples to keep the suite short.
fn render(path: &Path, ic: bool) -> Rendered {
    render_with(path, ic, None)
}

/// As [`render`], with the weighting replaced when `weighting` is given.
fn render_with(path: &Path, ic: bool, weighting: Option<Weighting>) -> Rendered {
    let mut scene = load(path);
    let s = &mut scene.settings;
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = ic;
    if let Some(w) = weighting {
        s.ic.weighting = w;
    }
    s.spp = 4;
    s.seed = 11;
    s.photons.photons = 100_000;
    s.photons.caustic_photons = s.photons.caustic_photons.min(50_000);
    render_scene(Arc::new(scene), &|_, _, _| {})
}

fn scenes() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(root().join("scenes/hard"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir() || p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_hard_case_is_finite_bounded_and_close_to_the_per_pixel_gather() {
    let all = scenes();
    assert!(all.len() >= 12, "the suite: {all:?}");
    let pixels = (SIZE * SIZE) as usize;
    for path in &all {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let on = render(path, true);
        let off = render(path, false);
        assert!(on.image.is_finite() && off.image.is_finite(), "{name}: NaN/inf");
        assert!(on.image.pixels.iter().all(|p| p.min_element() >= 0.0), "{name}: negative pixel");
        assert!(on.records.iter().all(|r| r.e.is_finite() && r.radius.is_finite() && r.radius > 0.0), "{name}");
        // K = 20 caps each record's reach at its own pixel, so about one record per
        // pixel at most; every other case stays far below.
        let bound = if name.contains("k-max") { 2 * pixels } else { pixels / 3 };
        assert!(on.records.len() <= bound, "{name}: {} records for {pixels} pixels", on.records.len());
        let c = compare(&on.image, &off.image).unwrap();
        let (m_on, m_off) = (on.image.mean(), off.image.mean());
        let ratio = m_on.element_sum() / m_off.element_sum().max(1e-12);
        eprintln!("{name:32} records {:5}  relMSE vs gather {:.3e}  mean ratio {ratio:.4}", on.records.len(), c.relmse);
        // Both renders draw the same camera and direct-light samples (same seed and
        // streams; the gather comes after them), so the difference is the indirect
        // term alone: cache interpolation against a fresh 64-ray gather. Its noise
        // averages out in the mean over 1600 pixels × 4 spp; the mean may be off by
        // 10 % (K = 0.05, the loosest setting, interpolates across the whole box:
        // measured 11 %, allowed 25 %). Measured elsewhere: within 1.4 %.
        let tol = if name.contains("k-min") { 0.25 } else { 0.10 };
        assert!((ratio - 1.0).abs() < tol, "{name}: mean ratio {ratio}");
        // Per pixel: the gather's noise (64 rays × 4 spp) plus interpolation error.
        // Measured ≤ 4.5e-3 (blinds) except K = 0.05 (7.4e-2); bounds 1.5e-2 and 0.15.
        let tol = if name.contains("k-min") { 0.15 } else { 1.5e-2 };
        assert!(c.relmse < tol, "{name}: relMSE {:.3e}", c.relmse);

        // The Hessian strategy on the same case: finite, ellipses no more than 2:1,
        // and as close to the gather as the split-sphere records (same bounds).
        let h = render_with(path, true, Some(Weighting::Hessian));
        assert!(h.image.is_finite(), "{name} (hessian): NaN/inf");
        assert!(h.image.pixels.iter().all(|p| p.min_element() >= 0.0), "{name} (hessian): negative pixel");
        for r in &h.records {
            assert!(
                r.e.is_finite() && r.radius2 > 0.0 && r.radius2 <= r.radius && r.radius <= 2.0 * r.radius2 * 1.0001
            );
            assert!((r.axis.length() - 1.0).abs() < 1e-3 && r.axis.dot(r.n).abs() < 1e-3, "{name}: {r:?}");
        }
        assert!(h.records.len() <= bound, "{name} (hessian): {} records", h.records.len());
        let ch = compare(&h.image, &off.image).unwrap();
        let ratio = h.image.mean().element_sum() / m_off.element_sum().max(1e-12);
        eprintln!(
            "{:32} records {:5}  relMSE vs gather {:.3e}  mean ratio {ratio:.4}",
            "  hessian",
            h.records.len(),
            ch.relmse
        );
        let tol = if name.contains("k-min") { 0.25 } else { 0.10 };
        assert!((ratio - 1.0).abs() < tol, "{name} (hessian): mean ratio {ratio}");
        let tol = if name.contains("k-min") { 0.15 } else { 1.5e-2 };
        assert!(ch.relmse < tol, "{name} (hessian): relMSE {:.3e}", ch.relmse);
    }
}

#[test]
fn the_cornell_box_at_1e_minus_3_and_1e4_renders_alike() {
    // Radiance does not depend on the unit of length: the two scaled boxes must give
    // the same image up to noise (independent noise on either side: relMSE of two
    // 4 spp renders of the same scene at 40², measured ~1e-2; allowed 3e-2) and the
    // same number of records within 10 % (their gathers differ only in noise).
    let a = render(&root().join("scenes/hard/cornell-1e-3.toml"), true);
    let b = render(&root().join("scenes/hard/cornell-1e4.toml"), true);
    let c = compare(&a.image, &b.image).unwrap();
    eprintln!("1e-3 vs 1e4: relMSE {:.3e}, records {} vs {}", c.relmse, a.records.len(), b.records.len());
    assert!(c.relmse < 3e-2, "{:.3e}", c.relmse);
    let (na, nb) = (a.records.len() as f64, b.records.len() as f64);
    assert!((na / nb - 1.0).abs() < 0.1, "{na} vs {nb}");
}

#[test]
fn degenerate_and_sliver_triangles_are_handled() {
    let s = load(&root().join("scenes/hard/slivers"));
    assert_eq!(s.report.dropped_degenerate, 3, "two zero-area and one collinear triangle");
}
