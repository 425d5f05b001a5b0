//! The default pipeline on an interior: `scenes/interior` (a hall with slender
//! columns, a coffered ceiling, a balustrade of thin balusters, a light under the
//! coffers at one end; most of the view is lit only indirectly). Checked against the
//! project's path tracer, the truth here, never against a render that shares the
//! photon map, the gather or the cache.

mod common;
use common::*;
use icpreview::photon::gather::GatherRadiance;
use icpreview::render::render_scene;
use icpreview::scene::{IntegratorKind, Scene};
use std::sync::Arc;

const W: u32 = 192;
const H: u32 = 144;

fn interior() -> Scene {
    let s = Scene::load(&root().join("scenes/interior")).expect("scenes/interior loads");
    Scene { camera: s.camera.with_size(W, H), ..s }
}

/// The photon integrator with the cache, default settings but for `radiance`, at
/// `spp` samples per pixel: the per-channel image mean.
fn cached_mean(radiance: GatherRadiance, spp: u32) -> [f64; 3] {
    let mut scene = interior();
    scene.settings.integrator = IntegratorKind::Photon;
    scene.settings.ic.enabled = true;
    scene.settings.gather_radiance = radiance;
    scene.settings.spp = spp;
    let m = render_scene(Arc::new(scene), &|_, _, _| {}).image.mean();
    [m.x as f64, m.y as f64, m.z as f64]
}

#[test]
fn the_default_pipeline_matches_the_path_tracer_where_reading_the_map_at_the_gather_hit_is_dark() {
    let (reference, se, _) = path_reference(&interior(), 512);
    let r = reference.mean();
    let r = [r.x as f64, r.y as f64, r.z as f64];
    // The reference's own noise must be small beside the bounds below, or they
    // would test nothing: measured SE ≈ 0.1 % of the mean per channel (2 × 512 spp).
    for c in 0..3 {
        assert!(se[c] < 0.005 * r[c], "channel {c}: reference SE {} of mean {}", se[c], r[c]);
    }
    let default = cached_mean(GatherRadiance::default(), 16);
    let old = cached_mean(GatherRadiance::Map, 16);
    for c in 0..3 {
        let (d, o) = (default[c] / r[c], old[c] / r[c]);
        eprintln!("channel {c}: default {d:.4}, map at the gather hit {o:.4} (reference SE {:.4})", se[c] / r[c]);
        // The old default (the global map read where each gather ray lands, 200 k
        // photons) is dark here: measured 0.956 / 0.945 / 0.939 at 192 × 144 (and
        // 0.95 at 128 × 96), many reference SEs from 1.
        assert!(
            o < 0.975,
            "channel {c}: the map-at-hit pipeline is not dark here ({o:.4}): the scene no longer tests it"
        );
        // The default is unbiased in the gather (path-traced continuation: the
        // per-pixel gather measured 0.995 at 128 × 96); what remains is the cache's
        // interpolation bias, which grows with the records' world size (the pixel
        // clamps): measured +0.65 to +1.1 % at 192 × 144 over two seeds (+1.2 to
        // +1.5 % at 128 × 96, +3.6 % at 64 × 48, hence the size). Bound 1.5 %: the
        // measured spread plus 2 reference SEs.
        assert!((d - 1.0).abs() < 0.015, "channel {c}: default pipeline mean ratio {d:.4}");
    }
}
