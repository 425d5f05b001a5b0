//! The default pipeline on an interior: `scenes/interior` (a hall with slender
//! columns, a coffered ceiling, a balustrade of thin balusters, a light under the
//! coffers at one end; most of the view is lit only indirectly). Checked against the
//! project's path tracer, the truth here, never against a render that shares the
//! photon map, the gather or the cache.

mod common;
use common::*;
use icpreview::photon::gather::GatherRadiance;
use icpreview::render::render_scene;
use icpreview::scene::Scene;
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::sync::Arc;

const W: u32 = 192;
const H: u32 = 144;

fn interior() -> (Scene, RenderSettings) {
    let (s, settings) = icpreview::settings::load(&root().join("scenes/interior")).expect("scenes/interior loads");
    (Scene { camera: s.camera.with_size(W, H), ..s }, settings)
}

/// The photon integrator with the cache, default settings but for `radiance`, at
/// `spp` samples per pixel and `seed`: the per-channel image mean.
fn cached_mean(radiance: GatherRadiance, spp: u32, seed: u64) -> [f64; 3] {
    let (scene, mut s) = interior();
    s.seed = seed;
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = true;
    s.gather_radiance = radiance;
    s.spp = spp;
    let m = render_scene(Arc::new(scene), s, &|_, _, _| {}).image.mean();
    [m.x as f64, m.y as f64, m.z as f64]
}

#[test]
fn the_default_pipeline_matches_the_path_tracer_where_reading_the_map_at_the_gather_hit_is_dark() {
    let (reference, se, _) = path_reference(&interior().0, 512);
    let r = reference.mean();
    let r = [r.x as f64, r.y as f64, r.z as f64];
    // The reference's own noise must be small beside the bounds below, or they
    // would test nothing (2 × 512 spp; its SE: `docs/defaults.md#tests-interior`).
    for c in 0..3 {
        assert!(se[c] < 0.005 * r[c], "channel {c}: reference SE {} of mean {}", se[c], r[c]);
    }
    // One render's mean moves with its records, at 16 spp by most of the bound
    // below, and 6 seeds estimate that spread too loosely for the guard on the
    // seeds' SE below; so the default is judged by the mean of 8 seeds (the spreads:
    // `docs/defaults.md#tests-interior`).
    const SEEDS: u64 = 8;
    let runs: Vec<[f64; 3]> = (1..=SEEDS).map(|seed| cached_mean(GatherRadiance::default(), 16, seed)).collect();
    let old = cached_mean(GatherRadiance::Map, 16, 1);
    for c in 0..3 {
        let ratios: Vec<f64> = runs.iter().map(|m| m[c] / r[c]).collect();
        let (d, d_se) = mean_and_se(&ratios);
        let o = old[c] / r[c];
        eprintln!(
            "channel {c}: default {d:.4} ± {d_se:.4} over {SEEDS} seeds ({ratios:.4?}), map at the gather hit {o:.4} \
             (reference SE {:.4})",
            se[c] / r[c]
        );
        // The old default (the global map read where each gather ray lands, 200 k
        // photons) is dark here, many reference SEs from 1
        // (`docs/defaults.md#tests-interior`).
        assert!(
            o < 0.975,
            "channel {c}: the map-at-hit pipeline is not dark here ({o:.4}): the scene no longer tests it"
        );
        // The default is unbiased in the gather (path-traced continuation); what
        // remains is the cache's interpolation bias, which grows with the records'
        // world size (the pixel clamps), so the image is not made smaller than
        // 192 × 144 (`docs/defaults.md#tests-interior`). Bound 1.5 % (the issue's):
        // the bias plus 3 SE of the 8-seed mean.
        assert!(d_se < 0.005, "channel {c}: the seeds' spread ({d_se:.4}) is too wide for the bound to mean much");
        assert!((d - 1.0).abs() < 0.015, "channel {c}: default pipeline mean ratio {d:.4} ± {d_se:.4}");
    }
}

/// Progressive photon mapping (`--progressive-photons`, `PhotonSettings::progressive`):
/// where the gather reads the map, the maps rebuilt in the final passes (more
/// photons, smaller estimate radii) bring the image's mean towards the truth. Run
/// where the effect is plain and cheap: the per-pixel gather reading a 50 k-photon
/// map at 96 × 72, 32 spp (rebuilds before passes 8 and 16).
#[test]
fn progressive_maps_reduce_the_maps_dark_bias() {
    let (scene, file) = interior();
    let scene = Arc::new(Scene { camera: scene.camera.with_size(96, 72), ..scene });
    let (reference, _, _) = path_reference(&scene, 256);
    let r = reference.mean();
    let r = [r.x as f64, r.y as f64, r.z as f64];
    let mean = |progressive: bool, seed: u64| {
        let mut s =
            RenderSettings { integrator: IntegratorKind::Photon, spp: 32, seed, gather_rays: 16, ..file.clone() };
        s.ic.enabled = false;
        s.gather_radiance = GatherRadiance::Map;
        s.photons.photons = 50_000;
        s.photons.caustic_photons = 0;
        s.photons.progressive = progressive;
        let m = render_scene(scene.clone(), s, &|_, _, _| {}).image.mean();
        [m.x as f64 / r[0], m.y as f64 / r[1], m.z as f64 / r[2]]
    };
    let seeds = [7, 8];
    let off: Vec<[f64; 3]> = seeds.iter().map(|&s| mean(false, s)).collect();
    let on: Vec<[f64; 3]> = seeds.iter().map(|&s| mean(true, s)).collect();
    for c in 0..3 {
        let avg = |v: &[[f64; 3]]| v.iter().map(|m| m[c]).sum::<f64>() / v.len() as f64;
        let (e_off, e_on) = (1.0 - avg(&off), 1.0 - avg(&on));
        eprintln!("channel {c}: dark by {e_off:.4} with one map, {e_on:.4} with progressive maps");
        // One render's mean moves with its map's seed; on and off share the first
        // map, so their difference moves less, and the mean of two seeds less again.
        // Bound: the bias shows (over 5 %), and progressive maps remove at least 0.6
        // points, beyond that spread (the figures: `docs/defaults.md#tests-interior`).
        assert!(e_off > 0.05, "channel {c}: one 50 k map is not dark here ({e_off:.4}): nothing to test");
        assert!(e_off - e_on > 0.006, "channel {c}: progressive maps {e_on:.4} against one map {e_off:.4}");
    }
}
