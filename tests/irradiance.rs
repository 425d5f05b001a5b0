//! The irradiance cache: exactness on linear fields and in the furnace, agreement
//! with the per-pixel final gather and the Cornell reference, the hard cases
//! (corner, open scene, step, thin wall, K at its extremes), determinism, the record
//! file.

mod common;
use common::*;
use glam::Vec3A;
use icpreview::irradiance::{
    self, Cache, Discriminator, IcSettings, Record, TabellionLamorlette, Ward, read_records_csv, write_records_csv,
};
use icpreview::metrics::{compare, noise_relmse};
use icpreview::render::{Image, Rendered, render_scene};
use icpreview::scene::{Bsdf, Camera, Scene, TriangleInput};
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::sync::Arc;

fn ic_settings(spp: u32, seed: u64) -> RenderSettings {
    let mut s = RenderSettings { integrator: IntegratorKind::Photon, spp, seed, ..RenderSettings::default() };
    s.ic = IcSettings { enabled: true, ..IcSettings::default() };
    s.photons.photons = 200_000;
    s.photons.caustic_photons = 0;
    s
}

/// The built-in Cornell box at 64 × 64, for the progressive job's tests.
fn box_64() -> Arc<Scene> {
    let scene = Scene::builtin_cornell_box();
    Arc::new(Scene { camera: scene.camera.with_size(64, 64), ..scene })
}

fn run(scene: &Scene, settings: RenderSettings) -> Rendered {
    let scene = Scene::build(
        scene.name.clone(),
        scene.source.clone(),
        triangles_of(scene),
        scene.materials.clone(),
        scene.camera.clone(),
    )
    .unwrap();
    render_scene(Arc::new(scene), settings, &|_, _, _| {})
}

/// The scene's triangles back as inputs (to rebuild it with other settings).
fn triangles_of(scene: &Scene) -> Vec<TriangleInput> {
    (0..scene.geometry.len() as u32)
        .map(|i| TriangleInput {
            v: scene.geometry.vertices(i),
            normals: scene.geometry.prim(i).normals,
            uvs: scene.geometry.prim(i).uvs,
            material: scene.geometry.prim(i).material,
            base: scene.geometry.prim(i).base.map(Box::new),
        })
        .collect()
}

fn record(p: Vec3A, e: Vec3A, grad: Vec3A, radius: f32) -> Record {
    Record { grad_t: [grad; 3], axis: Vec3A::X, ..Record::isotropic(p, Vec3A::Z, e, radius, 0.01) }
}

#[test]
fn a_linear_irradiance_field_is_reproduced_exactly() {
    // E(x) = a + b·x on the plane z = 0; each record carries the exact value and
    // gradient at its position, so every extrapolation E_i(x) equals E(x) and so does
    // any weighted mean of them: only float rounding (≈1e-6 relative) remains.
    let (a, b) = (2.0f32, Vec3A::new(0.7, -0.4, 0.0));
    let cache = Cache::new((Vec3A::splat(-1.0), Vec3A::splat(1.0)), 1.0, false);
    let mut rng = icpreview::sampling::Rng::new(1, 2, 3);
    for _ in 0..400 {
        let p = Vec3A::new(rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0, 0.0);
        cache.insert(record(p, Vec3A::splat(a + b.dot(p)), b, 0.2));
    }
    fn check<D: Discriminator>(cache: &Cache, d: &D, a: f32, b: Vec3A) -> usize {
        let mut hits = 0;
        for i in 0..50 {
            for j in 0..50 {
                let x = Vec3A::new(-0.9 + 1.8 * i as f32 / 49.0, -0.9 + 1.8 * j as f32 / 49.0, 0.0);
                if let Some(e) = cache.interpolate(d, x, Vec3A::Z) {
                    let want = a + b.dot(x);
                    assert!((e.x - want).abs() < 1e-5 * want.abs().max(1.0), "{e} vs {want} at {x}");
                    hits += 1;
                }
            }
        }
        hits
    }
    cache.set_reach(1.0);
    assert!(check(&cache, &TabellionLamorlette { k: 1.0 }, a, b) > 2000);
    cache.set_reach(0.5);
    assert!(check(&cache, &Ward { a: 0.5 }, a, b) > 1500);
}

#[test]
fn furnace_cache_is_exact() {
    // Every wall emits Le = 1 with albedo ρ = 0.5: L = Le/(1 − ρ) = 2 everywhere and
    // the indirect irradiance is constant, so the interpolated image must be exact up
    // to the photon map's own error. Tolerance as the photon-integrator furnace test
    // (3 %: edge bias of density estimation). The gradients of exactly constant
    // radiance are checked with an exact oracle in tests/gradients.rs; here they see
    // the photon map's noise and edge darkening, so they are only reported.
    let scene = scene(inward_cube(0), vec![material("wall", Bsdf::Diffuse, 0.5, 1.0)], 24);
    let mut s = ic_settings(4, 1);
    s.photons.photons = 400_000;
    let out = run(&scene, s);
    assert!(out.image.is_finite());
    let mean = out.image.mean();
    for c in 0..3 {
        assert!((mean[c] / 2.0 - 1.0).abs() < 0.03, "channel {c}: {}", mean[c]);
    }
    assert!(!out.records.is_empty());
    let worst = out.records.iter().map(Record::gradient_magnitude).fold(0.0, f32::max);
    let mean_g = out.records.iter().map(Record::gradient_magnitude).sum::<f32>() / out.records.len() as f32;
    eprintln!("furnace: {} records, gradient magnitude mean {mean_g:.4}, max {worst:.4}", out.records.len());
}

fn cornell(size: u32) -> Scene {
    let s = icpreview::settings::load(&root().join("scenes/cornell-box")).unwrap().0;
    Scene { camera: s.camera.with_size(size, size), ..s }
}

#[test]
fn cache_matches_the_cornell_reference_with_few_gathers() {
    let scene = cornell(256);
    let reference = Image::load(&root().join("references/cornell-box/full_256.exr")).unwrap();
    let a = run(&scene, ic_settings(8, 1));
    let b = run(&scene, ic_settings(8, 2));
    let mut avg = a.image.clone();
    for (p, q) in avg.pixels.iter_mut().zip(&b.image.pixels) {
        *p = (*p + *q) * 0.5;
    }
    // As in the other convergence tests: relMSE(A, B)/4 is the noise of the average;
    // the rest is bias (interpolation error and photon blur, which differ between
    // the two seeds' caches only through their own noise).
    let noise = noise_relmse(&a.image, &b.image, &reference).unwrap();
    let c = compare(&avg, &reference).unwrap();
    let bias = c.relmse - noise;
    let records = a.records.len();
    eprintln!("IC vs reference: relMSE {:.3e}, noise {noise:.3e}, bias {bias:.3e}, {records} records", c.relmse);
    // Bound: 1e-3, half the project's error target 2e-3 (the same bound the
    // per-pixel gather meets); records: far fewer gathers than the 65 536 pixels.
    assert!(bias < 1e-3, "bias {bias:.3e}");
    assert!(records < 65_536 / 20, "{records} records");
    for r in &c.mean_ratio.map(|r| r.expect("the reference is not black")) {
        assert!((r - 1.0).abs() < 0.02, "mean ratios {:?}", c.mean_ratio);
    }
    let s = a.stats.ic.as_ref().unwrap();
    assert_eq!(s.records, records);
    assert_eq!(s.records_per_pass.iter().sum::<usize>(), records);
    assert!(s.records_per_pass[0] > 0 && s.records_per_pass[5] < records / 4, "{:?}", s.records_per_pass);
}

#[test]
fn cache_agrees_with_the_per_pixel_gather_on_the_same_photon_map() {
    // Same photon map (same seed and count) and the same direct light: what differs
    // is interpolation (cache) against a fresh gather per sample. 64², 16 spp each.
    let scene = cornell(64);
    let on = run(&scene, ic_settings(16, 3));
    let mut off = ic_settings(16, 3);
    off.ic.enabled = false;
    off.gather_rays = 64;
    let off = run(&scene, off);
    let c = compare(&on.image, &off.image).unwrap();
    eprintln!("IC vs per-pixel gather: relMSE {:.3e}, records {}", c.relmse, on.records.len());
    // Both images carry 16 spp of direct-light noise; 5e-3, several times that
    // noise (`docs/defaults.md#tests-irradiance`), bounds noise plus a visible
    // interpolation error.
    assert!(c.relmse < 5e-3, "relMSE {:.3e}", c.relmse);
    for r in &c.mean_ratio.map(|r| r.expect("the reference is not black")) {
        assert!((r - 1.0).abs() < 0.02, "mean ratios {:?}", c.mean_ratio);
    }
}

#[test]
fn one_thread_is_deterministic_for_a_seed() {
    let scene = cornell(32);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let a = pool.install(|| run(&scene, ic_settings(2, 9)));
    let b = pool.install(|| run(&scene, ic_settings(2, 9)));
    assert_eq!(a.records, b.records);
    assert_eq!(a.image.pixels, b.image.pixels);
    let c = pool.install(|| run(&scene, ic_settings(2, 10)));
    assert_ne!(a.image.pixels, c.image.pixels, "another seed gives another image");
}

#[test]
fn record_file_round_trips_and_radii_respect_the_pixel_clamps() {
    let scene = cornell(64);
    let dir = temp_dir("records");
    let path = dir.join("records.csv");
    // Split-sphere records and the Hessian strategy's ellipses (second radius, axis,
    // corral) alike.
    let mut hessian = ic_settings(1, 4);
    hessian.ic.weighting = hessian.ic.weighting.with_kind(irradiance::WeightingKind::Hessian);
    for settings in [ic_settings(1, 4), hessian] {
        let is_hessian = settings.ic.weighting.hessian_radii();
        let out = run(&scene, settings);
        write_records_csv(&path, &out.records).unwrap();
        let back = read_records_csv(&path).unwrap();
        assert_eq!(back.len(), out.records.len());
        for (a, b) in out.records.iter().zip(&back) {
            assert_eq!(a, b, "CSV keeps every field exactly (shortest round-trip floats)");
        }
        let ic = IcSettings::default();
        for r in &back {
            // Neighbour clamping may only shrink a radius, never below a neighbour's
            // minimum; the pixel clamps bound it above.
            assert!(r.radius <= ic.max_px * r.pixel_size * (1.0 + 1e-5), "{r:?}");
            assert!(r.radius > 0.0 && r.e.is_finite() && r.e.min_element() >= 0.0);
            assert!(r.radius2 > 0.0 && r.radius2 <= r.radius, "{r:?}");
        }
        if is_hessian {
            assert!(back.iter().any(|r| r.radius2 < 0.9 * r.radius), "some records are ellipses");
            assert!(back.iter().any(|r| r.corral != 0), "records by the walls have a corral");
        } else {
            assert!(back.iter().all(|r| r.radius2 == r.radius));
        }
    }
    // A broken file names the line.
    std::fs::write(&path, format!("{}\n1,2,3\n", irradiance::CSV_HEADER)).unwrap();
    let err = format!("{:#}", read_records_csv(&path).unwrap_err());
    assert!(err.contains(":2:"), "{err}");
}

/// A camera looking at `target` from `eye`.
fn cam(eye: Vec3A, target: Vec3A, size: u32) -> Camera {
    Camera::new(eye, target, Vec3A::Y, 60.0, size, size)
}

#[test]
fn corner_record_count_is_bounded_by_the_minimum_radius() {
    // Looking straight into a corner of the cube: R_i → 0 along the edges. With the
    // clamp at min_px pixels, records cannot be closer than about min_px apart along
    // an edge and a disc of min_px covers π·min_px² pixels: the count stays far below
    // the pixel count (bound: pixels / 8 for min_px = 3, about 3.5× the disc packing).
    let mats = vec![material("wall", Bsdf::Diffuse, 0.6, 0.0), material("light", Bsdf::Diffuse, 0.0, 8.0)];
    let mut tris = inward_cube(0);
    let v = |x: f32, y: f32, z: f32| Vec3A::new(x, y, z);
    tris.extend(quad(v(-0.3, 0.99, -0.3), v(0.3, 0.99, -0.3), v(0.3, 0.99, 0.3), v(-0.3, 0.99, 0.3), 1));
    let s = Scene::build("corner".into(), "corner".into(), tris, mats, cam(v(0.2, 0.2, 0.2), v(-1.0, -1.0, -1.0), 64))
        .unwrap();
    let out = run(&s, ic_settings(1, 1));
    assert!(out.image.is_finite());
    let n = out.records.len();
    eprintln!("corner: {n} records for {} pixels", 64 * 64);
    assert!(n < 64 * 64 / 8, "{n} records");
    let min_r = out.records.iter().map(|r| r.radius / r.pixel_size).fold(f32::INFINITY, f32::min);
    assert!(min_r >= 3.0 * 0.999, "a radius below the 3 px clamp: {min_r}");
}

#[test]
fn open_scene_with_escaping_gather_rays_has_no_holes() {
    // A ground plane under a large emitter high above (a "sky" facing down): most
    // gather rays escape, R_i → ∞, the maximum clamp decides. Every ground pixel must
    // get a finite, positive indirect term (no holes), and agree with the per-pixel
    // gather (same photon map) within the noise bound of the Cornell comparison.
    let v = |x: f32, y: f32, z: f32| Vec3A::new(x, y, z);
    let mut tris = quad(v(-20.0, 0.0, -20.0), v(-20.0, 0.0, 20.0), v(20.0, 0.0, 20.0), v(20.0, 0.0, -20.0), 0).to_vec();
    tris.extend(quad(v(-1.0, 0.3, -1.0), v(-1.0, 0.3, 1.0), v(1.0, 0.3, 1.0), v(1.0, 0.3, -1.0), 0)); // a slab top
    tris.extend(quad(v(-30.0, 30.0, -30.0), v(30.0, 30.0, -30.0), v(30.0, 30.0, 30.0), v(-30.0, 30.0, 30.0), 1));
    let mats = vec![material("ground", Bsdf::Diffuse, 0.5, 0.0), material("sky", Bsdf::Diffuse, 0.0, 1.0)];
    let s =
        Scene::build("open".into(), "open".into(), tris, mats, cam(v(0.0, 3.0, 6.0), v(0.0, 0.0, 0.0), 48)).unwrap();
    let on = run(&s, ic_settings(8, 2));
    let mut off = ic_settings(8, 2);
    off.ic.enabled = false;
    let off = run(&s, off);
    assert!(on.image.is_finite());
    // Pixels above the horizon see nothing (black in both); every pixel that is lit
    // with the per-pixel gather is lit with the cache.
    let holes = on
        .image
        .pixels
        .iter()
        .zip(&off.image.pixels)
        .filter(|(a, b)| b.max_element() > 0.0 && a.max_element() <= 0.0)
        .count();
    assert_eq!(holes, 0, "black holes in the ground");
    let c = compare(&on.image, &off.image).unwrap();
    eprintln!("open: {} records, relMSE vs per-pixel gather {:.3e}", on.records.len(), c.relmse);
    assert!(c.relmse < 5e-3, "{:.3e}", c.relmse);
    assert!(on.records.iter().all(|r| r.radius.is_finite()));
}

#[test]
fn step_in_front_test_removes_the_leak() {
    // A floor at y = 0 and a raised block top at y = 0.05 (a step of ~2 px): records
    // made on the top would, without the in-front test, be valid on the floor just
    // beside it (same normal, within R). Count those pairs (measured), then check that
    // the cache never uses them.
    let v = |x: f32, y: f32, z: f32| Vec3A::new(x, y, z);
    let mut tris = quad(v(-2.0, 0.0, -2.0), v(-2.0, 0.0, 2.0), v(2.0, 0.0, 2.0), v(2.0, 0.0, -2.0), 0).to_vec();
    tris.extend(quad(v(0.0, 0.05, -2.0), v(0.0, 0.05, 2.0), v(2.0, 0.05, 2.0), v(2.0, 0.05, -2.0), 0));
    tris.extend(quad(v(0.0, 0.0, -2.0), v(0.0, 0.0, 2.0), v(0.0, 0.05, 2.0), v(0.0, 0.05, -2.0), 0)); // riser, facing −x
    tris.extend(quad(v(-1.0, 2.0, -1.0), v(1.0, 2.0, -1.0), v(1.0, 2.0, 1.0), v(-1.0, 2.0, 1.0), 1));
    let mats = vec![material("floor", Bsdf::Diffuse, 0.5, 0.0), material("light", Bsdf::Diffuse, 0.0, 10.0)];
    let s =
        Scene::build("step".into(), "step".into(), tris, mats, cam(v(-0.5, 1.2, 1.5), v(0.0, 0.0, 0.0), 48)).unwrap();
    let out = run(&s, ic_settings(1, 5));
    let tl = TabellionLamorlette { k: irradiance::Weighting::DEFAULT_K };
    let (mut would_leak, mut leaks) = (0, 0);
    let cache = Cache::new(s.bounds, tl.reach(), false);
    for r in &out.records {
        cache.insert(*r);
    }
    for r in out.records.iter().filter(|r| r.p.y > 0.04 && r.n.y > 0.9) {
        // A floor point just below the step edge, inside the record's reach.
        let x = Vec3A::new(-0.01, 0.0, r.p.z);
        if tl.weight(r, x, Vec3A::Y) > 0.0 {
            would_leak += 1;
        }
        cache.for_each_valid(&tl, x, Vec3A::Y, |_, q, _| {
            if q.p.y > 0.04 {
                leaks += 1;
            }
        });
    }
    eprintln!("step: {would_leak} top records reach the floor by distance, {leaks} used there");
    assert!(would_leak > 0, "the test must put top records within reach of the floor");
    assert_eq!(leaks, 0);
}

#[test]
fn thin_wall_leaks_no_more_than_the_per_pixel_gather() {
    // Two rooms side by side split by a wall 0.01 thick; the light is in the left
    // room, the camera looks at the dark right room's floor along the wall. Light can
    // reach the dark room only through the photon map's density estimate on the
    // floor (continuous under the wall), which the per-pixel gather has as well. The
    // cache must not add a leak of its own: a record on the lit side may not be used
    // on the dark side. Bound: the dark room's mean with the cache within 10 % + 1e-3
    // of the per-pixel gather's (photon-noise level of such a dim region).
    let v = |x: f32, y: f32, z: f32| Vec3A::new(x, y, z);
    let mut tris = Vec::new();
    // Outer box [−2, 2] × [0, 1] × [−1, 1], inward.
    tris.extend(quad(v(-2., 0., -1.), v(-2., 0., 1.), v(2., 0., 1.), v(2., 0., -1.), 0)); // floor
    tris.extend(quad(v(-2., 1., -1.), v(2., 1., -1.), v(2., 1., 1.), v(-2., 1., 1.), 0)); // ceiling
    tris.extend(quad(v(-2., 0., -1.), v(-2., 1., -1.), v(-2., 1., 1.), v(-2., 0., 1.), 0));
    tris.extend(quad(v(2., 0., -1.), v(2., 0., 1.), v(2., 1., 1.), v(2., 1., -1.), 0));
    tris.extend(quad(v(-2., 0., -1.), v(2., 0., -1.), v(2., 1., -1.), v(-2., 1., -1.), 0));
    tris.extend(quad(v(-2., 0., 1.), v(-2., 1., 1.), v(2., 1., 1.), v(2., 0., 1.), 0));
    // The wall at x ∈ [0, 0.01], both faces.
    tris.extend(quad(v(0.0, 0., -1.), v(0.0, 0., 1.), v(0.0, 1., 1.), v(0.0, 1., -1.), 0));
    tris.extend(quad(v(0.01, 0., -1.), v(0.01, 1., -1.), v(0.01, 1., 1.), v(0.01, 0., 1.), 0));
    // A small light on the left room's ceiling.
    tris.extend(quad(v(-1.2, 0.99, -0.2), v(-0.8, 0.99, -0.2), v(-0.8, 0.99, 0.2), v(-1.2, 0.99, 0.2), 1));
    let mats = vec![material("white", Bsdf::Diffuse, 0.7, 0.0), material("light", Bsdf::Diffuse, 0.0, 20.0)];
    let s =
        Scene::build("thin".into(), "thin".into(), tris, mats, cam(v(1.8, 0.9, 0.0), v(0.0, 0.0, 0.0), 48)).unwrap();
    let on = run(&s, ic_settings(4, 6));
    let mut off = ic_settings(4, 6);
    off.ic.enabled = false;
    let off = run(&s, off);
    assert!(on.image.is_finite());
    let (m_on, m_off) = (on.image.mean().x, off.image.mean().x);
    let lit_records = on.records.iter().filter(|r| r.p.x < 0.0).count();
    eprintln!(
        "thin wall: dark room mean {m_on:.4e} (cache) vs {m_off:.4e} (per-pixel); {lit_records} records on the lit side"
    );
    assert!(m_on <= 1.1 * m_off + 1e-3, "cache leak: {m_on} vs {m_off}");
}

#[test]
fn k_at_its_extremes_renders_without_nan_and_orders_record_counts() {
    let scene = cornell(32);
    let mut counts = Vec::new();
    for k in [irradiance::K_RANGE.0, 1.0, irradiance::K_RANGE.1] {
        let mut s = ic_settings(1, 7);
        s.ic.weighting = irradiance::Weighting::Tl { k };
        let out = run(&scene, s);
        assert!(out.image.is_finite(), "K = {k}");
        assert!(out.image.pixels.iter().all(|p| p.min_element() >= 0.0));
        counts.push(out.records.len());
    }
    eprintln!("records at K = 0.05, 1, 20: {counts:?}");
    assert!(counts[0] < counts[1] && counts[1] < counts[2], "{counts:?}");
    // Bad values are refused with the field's name.
    let mut s = ic_settings(1, 1);
    s.ic.weighting = irradiance::Weighting::Tl { k: 0.0 };
    let field = |s: &RenderSettings| s.validate().unwrap_err().field;
    let k = icpreview::settings::Field::of("ic.k");
    assert_eq!(field(&s), k);
    assert_eq!((k.key(), k.flag().as_deref()), ("ic.k".into(), Some("--k")));
    s.ic.weighting = irradiance::Weighting::Tl { k: f32::NAN };
    assert_eq!(field(&s), k);
}

/// What a pass's pixels say their lookups did matches what the cache did: in a
/// final pass with the TL weighting (no leak test), every pixel whose lookup made a
/// record counts once among the records that pass added, every interpolation used
/// at least one record, and only rays that miss the scene make no lookup.
#[test]
fn the_lookups_of_a_pass_match_the_records_it_made() {
    use icpreview::irradiance::Outcome;
    use icpreview::render::progressive::{Job, Stage};
    let mut s = ic_settings(2, 5);
    s.photons.photons = 20_000;
    s.ic.samples_per_record = 32;
    let scene = box_64();
    let mut job = Job::new(scene, s);
    while !matches!(job.stage(), Stage::Final(_)) {
        assert!(job.step());
    }
    assert!(job.lookups().iter().all(|l| l.outcome != Outcome::Created), "the prepass previews make no records");
    let before = job.records().len();
    job.step();
    let made = job.records().len() - before;
    let lookups = job.lookups();
    assert_eq!(lookups.len(), 64 * 64);
    let created = lookups.iter().filter(|l| l.outcome == Outcome::Created).count();
    assert_eq!(created, made, "one record per pixel that made one");
    assert!(lookups.iter().all(|l| l.outcome != Outcome::LeakLost && l.outcome != Outcome::Fallback));
    for l in lookups.iter().filter(|l| matches!(l.outcome, Outcome::Interpolated | Outcome::NegativeClamped)) {
        assert!(l.records >= 1, "{l:?}");
    }
    // The built-in box fills the view to its edges: only rays past its rim, in the
    // outermost pixels, miss every surface and make no lookup.
    for (i, l) in lookups.iter().enumerate() {
        let (x, y) = (i % 64, i / 64);
        let rim = x.min(63 - x).min(y).min(63 - y) < 2;
        assert!(rim || l.outcome != Outcome::None, "pixel ({x}, {y}) inside the box made no lookup");
    }
}

#[test]
fn a_change_of_k_rereads_the_last_pass_without_tracing_a_ray() {
    use icpreview::irradiance::{Outcome, Weighting};
    use icpreview::render::invalidation::Rebuild;
    use icpreview::render::progressive::Job;
    let scene = box_64();
    // One final pass: the finished image is made of the very samples the change
    // re-reads, so the two differ by the irradiance's interpolation alone.
    let mut s = ic_settings(1, 3);
    s.photons.photons = 20_000;
    s.ic.samples_per_record = 64;
    let mut job = Job::new(scene, s.clone());
    while job.step() {}
    let (finished, rays, before) = (job.image(), job.render_stats().rays, job.lookups().to_vec());
    s.ic.weighting = Weighting::Tl { k: 3.0 };
    assert_eq!(job.set_settings(s), Rebuild::Reinterpolate);
    assert!(job.has_image(), "the change shows at once");
    assert_eq!(job.render_stats().rays, rays, "the preview re-read the kept samples: no ray traced");
    let preview = job.image();
    assert!(preview.is_finite());
    let lookups = job.lookups();
    assert_eq!(lookups.len(), 64 * 64);
    assert!(lookups.iter().all(|l| l.outcome != Outcome::Created), "a preview makes no records");
    // At K 3 the records made at K 1.5 leave holes, which the loosest K fills.
    assert!(lookups.iter().any(|l| l.outcome == Outcome::Fallback));
    for (i, (l, b)) in lookups.iter().zip(&before).enumerate() {
        // A sample that met no diffuse surface is the same sample, unchanged.
        assert_eq!(l.outcome == Outcome::None, b.outcome == Outcome::None, "pixel {i}");
        if l.outcome == Outcome::None {
            assert_eq!(preview.pixels[i], finished.pixels[i], "pixel {i}");
        }
    }
    // Only the indirect term (about 40 % of this box) is read again; the
    // interpolation at K 3 with its holes filled moves it by a few percent at most,
    // the image mean by under 3 %. A lost or doubled term would move it by 40 %.
    let (m, f) = (preview.mean(), finished.mean());
    for c in 0..3 {
        assert!((m[c] / f[c] - 1.0).abs() < 0.03, "channel {c}: preview mean {} vs finished {}", m[c], f[c]);
    }
}

/// The window's job (previews on) begins with a first look: one path-traced sample
/// per pixel, on screen before the photon pass and the prepass; a headless job
/// (previews off) has none, and a change of K, which keeps an image, needs none.
#[test]
fn the_windows_job_begins_with_a_path_traced_first_look() {
    use icpreview::irradiance::Weighting;
    use icpreview::render::progressive::{Job, Stage};
    let scene = box_64();
    let mut s = ic_settings(1, 7);
    s.photons.photons = 20_000;
    s.ic.samples_per_record = 32;
    let mut job = Job::new(scene.clone(), s.clone());
    assert_eq!(job.stage(), Stage::Glance);
    assert!(!job.has_image());
    assert!(job.step());
    assert!(job.has_image(), "the first look is an image");
    assert!(job.records().is_empty() && job.maps().is_none(), "made before the photons and records");
    assert_ne!(job.stage(), Stage::Glance, "once");
    let glance = job.image();
    assert!(glance.is_finite());
    // Its mean against an independent path tracer at 64 spp (another seed): the
    // first look's mean over 4096 one-sample pixels varies between seeds with a
    // standard deviation σ, the 64-spp one's far less; allowed 15 %, about 5σ
    // (σ: `docs/defaults.md#tests-irradiance`).
    let mut pt = RenderSettings { integrator: IntegratorKind::Path, spp: 64, seed: 99, ..RenderSettings::default() };
    pt.photons.caustic_photons = 0;
    let truth = render_scene(scene.clone(), pt, &|_, _, _| {}).image;
    let (a, b) = (glance.mean(), truth.mean());
    let ratio = (a.x + a.y + a.z) / (b.x + b.y + b.z);
    assert!((ratio - 1.0).abs() < 0.15, "first look's mean / path tracer's: {ratio:.3}");
    while job.step() {}
    // A change of K re-reads the last pass: no first look before the next step.
    s.ic.weighting = Weighting::Tl { k: 3.0 };
    job.set_settings(s.clone());
    assert_ne!(job.stage(), Stage::Glance);
    // Headless: none.
    let mut headless = Job::new(scene, s);
    headless.set_preview(false);
    assert_ne!(headless.stage(), Stage::Glance);
}
