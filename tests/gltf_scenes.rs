//! The glTF scenes Blender exported (`scripts/blender_gltf.py`) against the OBJ
//! they came from and against converged path-traced references (checked against
//! Mitsuba 3: `docs/results/gltf.md`).

mod common;
use common::*;
use glam::Vec3A;
use icpreview::render::Image;
use icpreview::scene::Scene;
use icpreview::settings::RenderSettings;

fn load(file: &str) -> (Scene, RenderSettings) {
    icpreview::settings::load(&root().join(file)).unwrap_or_else(|e| panic!("{file} loads: {e}"))
}

#[test]
fn the_blender_cornell_box_loads_as_its_obj_twin() {
    // The same triangles (Blender keeps all 36), camera, emitter and point light.
    let (g, _) = load("scenes/gltf/cornell-box.glb");
    let (o, _) = load("scenes/cornell-box-point.toml");
    assert_eq!(g.geometry.len(), o.geometry.len());
    assert_eq!(g.lights.len(), o.lights.len(), "emitting triangles");
    for k in 0..2 {
        let d = if k == 0 { g.bounds.0 - o.bounds.0 } else { g.bounds.1 - o.bounds.1 };
        assert!(d.abs().max_element() < 1e-5, "bounds {:?} vs {:?}", g.bounds, o.bounds);
    }
    let (gc, oc) = (&g.camera, &o.camera);
    assert!((gc.eye - oc.eye).length() < 1e-5 && (gc.forward() - oc.forward()).length() < 1e-5);
    // glTF has no image size, only the aspect ratio (the loader makes it 300 high).
    assert_eq!(gc.width * oc.height, gc.height * oc.width);
    let (gp, op) = (&g.lights.punctual()[0], &o.lights.punctual()[0]);
    assert!((gp.position - op.position).length() < 1e-5, "{gp:?} vs {op:?}");
    assert!(((gp.intensity - op.intensity) / op.intensity).abs().max_element() < 1e-5, "{gp:?} vs {op:?}");
    let emitter = |s: &Scene| s.materials.iter().find(|m| m.is_emitter()).map(|m| m.ke).unwrap();
    assert!((emitter(&g) - emitter(&o)).abs().max_element() < 1e-4 * emitter(&o).max_element());
}

#[test]
fn the_blender_cornell_box_renders_like_its_obj_twin() {
    // Against the OBJ twin's converged reference (references/cornell-box-point:
    // 2 × 1024 spp, its noise relMSE in its JSON): the glTF's mean within 0.5 %
    // (64 spp of the path tracer: mean SE about 0.1 %), and its relMSE at the
    // noise of the OBJ's own render at the same spp and seed (the two are the
    // same estimator of the same image, their triangles in another order, so only
    // their noise differs).
    let r = Image::load(&root().join("references/cornell-box-point/full_256.exr")).expect("the reference loads");
    for cached in [false, true] {
        let spp = if cached { 16 } else { 64 };
        let (g, gs) = load("scenes/gltf/cornell-box.glb");
        let g = Scene { camera: g.camera.with_size(256, 256), ..g };
        let (o, os) = load("scenes/cornell-box-point.toml");
        let gi = render_pipeline(g, gs, cached, spp, 5);
        let oi = render_pipeline(o, os, cached, spp, 5);
        let (cg, co) = (icpreview::metrics::compare(&gi, &r).unwrap(), icpreview::metrics::compare(&oi, &r).unwrap());
        eprintln!(
            "cached {cached}: glTF relMSE {:.3e} mean {:?}; OBJ {:.3e} {:?}",
            cg.relmse, cg.mean_ratio, co.relmse, co.mean_ratio
        );
        for c in cg.mean_ratio {
            let c = c.expect("the reference is lit");
            assert!((c - 1.0).abs() < 0.005, "cached {cached}: glTF mean ratio {:?}", cg.mean_ratio);
        }
        // The cache's error depends on where its records land, which moves with
        // the triangles' order: at 16 spp over seeds 5–8 the OBJ's relMSE spans
        // 1.93–2.01e-3 and the glTF's 1.81–2.09e-3, so one seed each is held to
        // 25 %; the path tracer's noise is the same to 10 %.
        let tol = if cached { 1.25 } else { 1.1 };
        assert!(
            cg.relmse < tol * co.relmse && co.relmse < tol * cg.relmse,
            "cached {cached}: {} vs {}",
            cg.relmse,
            co.relmse
        );
    }
}

#[test]
fn the_blender_sponza_matches_its_reference_with_the_path_tracer_and_the_cache() {
    // Per-channel image means within 1 % of the converged reference
    // (references/sponza-gltf: the path tracer, 2 × 2048 spp, its halves' means
    // within 1e-4 of each other); the path tracer at 32 spp is within 0.3 % of it
    // here. The cached pipeline at 16 spp moves by about ±0.5 % with the seed (0.5 %
    // low at seed 3, 0.2 % high over seeds 11 and 12), so 2 seeds are averaged.
    let r = Image::load(&root().join("references/sponza-gltf/full_200x150.exr")).expect("the reference loads").mean();
    for cached in [false, true] {
        let runs = if cached { 2 } else { 1 };
        let mut m = Vec3A::ZERO;
        for seed in 0..runs {
            let (scene, s) = load("scenes/gltf/sponza.glb");
            let scene = Scene { camera: scene.camera.with_size(200, 150), ..scene };
            m += render_pipeline(scene, s, cached, if cached { 16 } else { 32 }, 11 + seed).mean() / runs as f32;
        }
        let rel = ((m - r) / r).abs().max_element();
        eprintln!("sponza.glb: cached {cached}: mean {m} vs reference {r}: {rel:.4}");
        assert!(rel < 0.01, "cached {cached}: mean {m} vs reference {r}");
    }
}
