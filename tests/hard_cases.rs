//! The hard-case suite (`scenes/hard/`, see its README): every scene renders
//! with the cache without NaN/inf or negative values, with a bounded record count,
//! and close to the truth: the project's path tracer (two independent halves, so its
//! own noise is known), never a render sharing the photon map, gather or cache.

mod common;
use common::*;
use icpreview::irradiance::WeightingKind;
use icpreview::metrics::compare;
use icpreview::render::{Image, Rendered, render_scene};
use icpreview::scene::Scene;
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::path::Path;
use std::sync::Arc;

const SIZE: u32 = 40;

fn load(path: &Path) -> (Scene, RenderSettings) {
    let (s, settings) = icpreview::settings::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (Scene { camera: s.camera.with_size(SIZE, SIZE), ..s }, settings)
}

/// Renders `path` with the cache on or off; everything else as the scene file says
/// (K, caustic photons…), with fewer photons and samples to keep the suite short.
fn render(path: &Path, ic: bool) -> Rendered {
    render_with(path, ic, None)
}

/// As [`render`], with the weighting replaced when `weighting` is given.
fn render_with(path: &Path, ic: bool, weighting: Option<WeightingKind>) -> Rendered {
    render_seeded(path, ic, weighting, 11)
}

/// As [`render_with`], with the sampler's seed given.
fn render_seeded(path: &Path, ic: bool, weighting: Option<WeightingKind>, seed: u64) -> Rendered {
    let (scene, mut settings) = load(path);
    let s = &mut settings;
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = ic;
    if let Some(w) = weighting {
        s.ic.weighting = s.ic.weighting.with_kind(w);
    }
    s.spp = 4;
    s.seed = seed;
    s.photons.photons = 100_000;
    s.photons.caustic_photons = s.photons.caustic_photons.min(50_000);
    render_scene(Arc::new(scene), settings, &|_, _, _| {})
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

/// Checks one cached render of `name` against the path-traced `truth` (per-channel
/// standard error `se` of its mean); `what` names the variant in messages.
fn check_against_truth(name: &str, what: &str, on: &Rendered, truth: &Image, se: [f64; 3], noise: f64) {
    let pixels = (SIZE * SIZE) as usize;
    assert!(on.image.is_finite(), "{name} ({what}): NaN/inf");
    assert!(on.image.pixels.iter().all(|p| p.min_element() >= 0.0), "{name} ({what}): negative pixel");
    assert!(on.records.iter().all(|r| r.e.is_finite() && r.radius.is_finite() && r.radius > 0.0), "{name}");
    // K = 20 caps each record's reach at its own pixel, so about one record per
    // pixel at most; every other case stays far below.
    let bound = if name.contains("k-max") { 2 * pixels } else { pixels / 3 };
    assert!(on.records.len() <= bound, "{name} ({what}): {} records for {pixels} pixels", on.records.len());
    let c = compare(&on.image, truth).unwrap();
    let (m_on, m_truth) = (on.image.mean(), truth.mean());
    if m_truth.max_element() == 0.0 {
        // The truth is black (the thin wall's closed room: the path tracer gives
        // exactly 0 in every pixel). Black it must be: nothing may leak in.
        let brightest = on.image.pixels.iter().map(|p| p.max_element()).fold(0.0, f32::max);
        eprintln!("{name:32} {what:8} records {:5}  truth black, brightest pixel {brightest:e}", on.records.len());
        assert!(brightest == 0.0, "{name} ({what}): light leaks into the black room (brightest pixel {brightest})");
        return;
    }
    let se_rel = (se[0] + se[1] + se[2]) / (m_truth.element_sum() as f64);
    let ratio = m_on.element_sum() as f64 / m_truth.element_sum() as f64;
    eprintln!(
        "{name:32} {what:8} records {:5}  relMSE vs truth {:.3e} (truth's noise {noise:.3e})  mean ratio {ratio:.4} (truth SE {se_rel:.4})",
        on.records.len(),
        c.relmse
    );
    // The mean: the cache interpolates an unbiased gather, so what is left is its
    // interpolation error and the records' noise (about 100 records of one 256-ray
    // gather each, so the image mean is only as steady as ~100 samples: measured
    // within ±2.6 % over the suite), plus the truth's own noise. Bound 3 % plus 4
    // truth SEs. K = 0.05 (the loosest setting) interpolates across the whole box
    // (measured 1.18). Without caustic photons the caustics of the glass sphere are
    // missing by construction (measured 0.957; the case checks robustness).
    let tol = if name.contains("k-min") {
        0.25
    } else if name.contains("no-caustic") {
        0.08
    } else {
        0.03 + 4.0 * se_rel
    };
    assert!((ratio - 1.0).abs() < tol, "{name} ({what}): mean ratio {ratio:.4}, allowed ±{tol:.4}");
    // Per pixel: the truth's own noise adds to the comparison (E[relMSE] = the
    // cache's error + the truth's noise), so the cache's part is the difference.
    // At 4 spp it is mostly the cache's own noise (one light sample per sample:
    // 0.19 through the blinds' slats, 1e-3 to 4e-2 elsewhere), so this bound only
    // catches gross errors (splotches, leaks) that double a region's value.
    let own = c.relmse - noise;
    assert!(own < 0.3, "{name} ({what}): relMSE {:.3e} beyond the truth's noise {noise:.3e}", c.relmse);
}

#[test]
fn every_hard_case_is_finite_bounded_and_close_to_the_path_tracer() {
    let all = scenes();
    assert!(all.len() >= 12, "the suite: {all:?}");
    for path in &all {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (truth, se, noise) = path_reference(&load(path).0, 128);
        check_against_truth(&name, "tl", &render(path, true), &truth, se, noise);
        // The Hessian strategy on the same case: also ellipses no more than 2:1.
        let h = render_with(path, true, Some(WeightingKind::Hessian));
        for r in &h.records {
            assert!(
                r.e.is_finite() && r.radius2 > 0.0 && r.radius2 <= r.radius && r.radius <= 2.0 * r.radius2 * 1.0001
            );
            assert!((r.axis.length() - 1.0).abs() < 1e-3 && r.axis.dot(r.n).abs() < 1e-3, "{name}: {r:?}");
        }
        check_against_truth(&name, "hessian", &h, &truth, se, noise);
    }
}

#[test]
fn the_cornell_box_at_1e_minus_3_and_1e4_renders_alike() {
    // Radiance does not depend on the unit of length: the two scaled boxes must give
    // the same image up to noise (independent noise on either side: relMSE of two
    // 4 spp renders of the same scene at 40², measured ~1e-2; allowed 3e-2) and the
    // same number of records up to noise. The count varies between seeds (and runs:
    // records are made in parallel) with a standard deviation of 4.0 % of its mean
    // (36 renders of the two boxes, measured), so the mean over 4 seeds on either
    // side differs by 4.0 % · √(2/4) = 2.8 % (1σ); allowed 12 % (> 4σ). A unit bug
    // in the offsets or radii changes the count by a factor, far beyond that.
    let (pa, pb) = (root().join("scenes/hard/cornell-1e-3.toml"), root().join("scenes/hard/cornell-1e4.toml"));
    let a = render(&pa, true);
    let b = render(&pb, true);
    let c = compare(&a.image, &b.image).unwrap();
    eprintln!("1e-3 vs 1e4: relMSE {:.3e}", c.relmse);
    assert!(c.relmse < 3e-2, "{:.3e}", c.relmse);
    let count = |p: &Path| -> f64 {
        let n: usize = (1..=4).map(|seed| render_seeded(p, true, None, seed).records.len()).sum();
        n as f64 / 4.0
    };
    let (na, nb) = (count(&pa), count(&pb));
    eprintln!("records (mean of 4 seeds): {na} vs {nb}");
    assert!((na / nb - 1.0).abs() < 0.12, "{na} vs {nb}");
}

#[test]
fn degenerate_and_sliver_triangles_are_handled() {
    let (s, _) = load(&root().join("scenes/hard/slivers"));
    assert_eq!(s.report.dropped_degenerate, 3, "two zero-area and one collinear triangle");
}
