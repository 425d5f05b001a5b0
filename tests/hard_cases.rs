//! The hard-case suite (`scenes/hard/`, see its README): every scene renders
//! with the cache without NaN/inf or negative values, with a bounded record count,
//! and close to the truth: the project's path tracer (two independent halves, so its
//! own noise is known), never a render sharing the photon map, gather or cache.

mod common;
use common::*;
use glam::Vec3A;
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

/// The seeds of the cached renders each case is judged by. One 4 spp render at 40²
/// holds 100–150 records, so its image mean is only as steady as that many gathers:
/// single renders' means spread beyond the bounds below
/// (`docs/defaults.md#tests-hard-cases`), so one seed passed or failed by chance. The
/// mean of three has √3 less of that spread.
const SEEDS: [u64; 3] = [11, 12, 13];

/// The relMSE (the metric's (t − r)² / (r² + 0.01) per channel, averaged) with each
/// pixel's term capped at 1: a pixel counts in full once it is off by about its own
/// value (a splotch that doubles a region, light in a region the truth has dark), and
/// no more, so the figure is the share of grossly wrong pixels. A single firefly (one
/// path through the glass finding the light) cannot exceed 1/1600 of it, where
/// uncapped it alone can outweigh all the other pixels together.
fn capped_relmse(test: &Image, truth: &Image) -> f64 {
    let term = |t: Vec3A, r: Vec3A| {
        let d = t - r;
        ((d * d / (r * r + Vec3A::splat(0.01))).element_sum() as f64 / 3.0).min(1.0)
    };
    let sum: f64 = test.pixels.iter().zip(&truth.pixels).map(|(&t, &r)| term(t, r)).sum();
    sum / test.pixels.len() as f64
}

/// Checks the cached renders `on` (one per seed of [`SEEDS`]) of `name` against the
/// path-traced `truth` (per-channel standard error `se` of its mean); `what` names
/// the variant in messages.
fn check_against_truth(name: &str, what: &str, on: &[Rendered], truth: &Image, se: [f64; 3]) {
    let pixels = (SIZE * SIZE) as usize;
    for r in on {
        assert!(r.image.is_finite(), "{name} ({what}): NaN/inf");
        assert!(r.image.pixels.iter().all(|p| p.min_element() >= 0.0), "{name} ({what}): negative pixel");
        assert!(r.records.iter().all(|r| r.e.is_finite() && r.radius.is_finite() && r.radius > 0.0), "{name}");
        // K = 20 caps each record's reach at its own pixel, so about one record per
        // pixel at most; every other case stays far below.
        let bound = if name.contains("k-max") { 2 * pixels } else { pixels / 3 };
        assert!(r.records.len() <= bound, "{name} ({what}): {} records for {pixels} pixels", r.records.len());
    }
    let m_truth = truth.mean();
    let records = on.iter().map(|r| r.records.len()).sum::<usize>() / on.len();
    if m_truth.max_element() == 0.0 {
        // The truth is black (the thin wall's closed room: the path tracer gives
        // exactly 0 in every pixel). Black it must be: nothing may leak in.
        let brightest = on.iter().flat_map(|r| &r.image.pixels).map(|p| p.max_element()).fold(0.0, f32::max);
        eprintln!("{name:32} {what:8} records {records:5}  truth black, brightest pixel {brightest:e}");
        assert!(brightest == 0.0, "{name} ({what}): light leaks into the black room (brightest pixel {brightest})");
        return;
    }
    let m_on = on.iter().map(|r| r.image.mean()).sum::<Vec3A>() / on.len() as f32;
    let se_rel = (se[0] + se[1] + se[2]) / (m_truth.element_sum() as f64);
    let ratio = m_on.element_sum() as f64 / m_truth.element_sum() as f64;
    let capped = on.iter().map(|r| capped_relmse(&r.image, truth)).fold(0.0, f64::max);
    let relmse = on.iter().map(|r| compare(&r.image, truth).unwrap().relmse).fold(0.0, f64::max);
    eprintln!(
        "{name:32} {what:8} records {records:5}  capped relMSE {capped:.3e} (uncapped {relmse:.3e})  mean ratio {ratio:.4} (truth SE {se_rel:.4})",
    );
    // The mean: the cache interpolates an unbiased gather, so what is left is its
    // interpolation error and the records' noise, plus the truth's own noise. Bound
    // 3 % plus 4 truth SEs, wider for two cases: K = 0.05 (the loosest setting)
    // interpolates across the whole box, and without caustic photons the glass
    // sphere's caustics reach the records only along gather paths that find the
    // light by chance (the case checks robustness). The means the bounds were set
    // from: `docs/defaults.md#tests-hard-cases`.
    let tol = if name.contains("k-min") {
        0.25
    } else if name.contains("no-caustic") {
        0.12
    } else {
        0.03 + 4.0 * se_rel
    };
    assert!((ratio - 1.0).abs() < tol, "{name} ({what}): mean ratio {ratio:.4}, allowed ±{tol:.4}");
    // Per pixel, on the worst of the renders: at most a quarter of the pixels grossly
    // wrong ([`capped_relmse`]; the truth's own noise, below 3e-2 uncapped, is
    // inside it). At 4 spp most of it is the cache's own noise (one light sample per
    // sample), highest through the blinds' slats and at K = 0.05 and still well under
    // the bound there (`docs/defaults.md#tests-hard-cases`), so the bound only catches
    // splotches and leaks over a region.
    assert!(capped < 0.25, "{name} ({what}): {capped:.3e} of the pixels grossly wrong");
}

#[test]
fn every_hard_case_is_finite_bounded_and_close_to_the_path_tracer() {
    let all = scenes();
    assert!(all.len() >= 12, "the suite: {all:?}");
    for path in &all {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (truth, se, _) = path_reference(&load(path).0, 128);
        let tl: Vec<Rendered> = SEEDS.iter().map(|&s| render_seeded(path, true, None, s)).collect();
        check_against_truth(&name, "tl", &tl, &truth, se);
        // The Hessian strategy on the same case: also ellipses no more than 2:1.
        let h: Vec<Rendered> =
            SEEDS.iter().map(|&s| render_seeded(path, true, Some(WeightingKind::Hessian), s)).collect();
        for r in h.iter().flat_map(|h| &h.records) {
            assert!(
                r.e.is_finite() && r.radius2 > 0.0 && r.radius2 <= r.radius && r.radius <= 2.0 * r.radius2 * 1.0001
            );
            assert!((r.axis.length() - 1.0).abs() < 1e-3 && r.axis.dot(r.n).abs() < 1e-3, "{name}: {r:?}");
        }
        check_against_truth(&name, "hessian", &h, &truth, se);
    }
}

#[test]
fn the_cornell_box_at_1e_minus_3_and_1e4_renders_alike() {
    // Radiance does not depend on the unit of length: the two scaled boxes must give
    // the same image up to noise (independent noise on either side; allowed 3e-2,
    // about three times the relMSE of two 4 spp renders of one scene at 40²) and the
    // same number of records up to noise. The count varies between seeds (and runs:
    // records are made in parallel) with a standard deviation σ of a few per cent of
    // its mean, so the means over 4 seeds on either side differ by σ · √(2/4) (1σ);
    // allowed 12 %, more than 4 of those (σ: `docs/defaults.md#tests-hard-cases`). A
    // unit bug in the offsets or radii changes the count by a factor, far beyond that.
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
