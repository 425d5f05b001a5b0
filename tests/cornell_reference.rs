//! The path tracer on the Cornell box against the independent reference render
//! (`references/cornell-box/full_256.exr`, Mitsuba, 32 768 spp), at the
//! scene's own scale and scaled by 1e-3 and 1e4 (geometry and camera together:
//! radiance does not depend on scale, so the image must not either).

mod common;
use common::*;
use icpreview::metrics::{compare, noise_relmse};
use icpreview::render::{Image, PathTracer, RenderOptions, render};
use icpreview::scene::Scene;

/// Noise variance the reference itself carries, as relative MSE
/// (`references/cornell-box/full_256.json`: relMSE ≈ 9.6e-6 from its halves).
const REFERENCE_RELMSE: f64 = 9.6e-6;

fn check_against_reference(scene: &Scene, spp_half: u32, label: &str) {
    let reference = Image::load(&root().join("references/cornell-box/full_256.exr")).unwrap();
    let pt = PathTracer::default();
    // Two independent halves (different seeds). Their difference measures our own
    // noise without any reference: E[(A − B)²] = 2σ², and the average (A + B)/2 has
    // variance σ²/2, so its expected relative MSE against the truth is
    // relMSE(A, B)/4; against the reference, the reference's own noise adds.
    let (a, _) = render(scene, &pt, RenderOptions::new(spp_half, 1), &|_, _| {});
    let (b, _) = render(scene, &pt, RenderOptions::new(spp_half, 2), &|_, _| {});
    assert!(a.is_finite() && b.is_finite(), "{label}: NaN/inf in the image");
    let mut avg = a.clone();
    for (p, q) in avg.pixels.iter_mut().zip(&b.pixels) {
        *p = (*p + *q) * 0.5;
    }
    let noise = noise_relmse(&a, &b, &reference).unwrap();
    let c = compare(&avg, &reference).unwrap();
    for (ch, r) in c.mean_ratio.map(|r| r.expect("the reference is not black")).iter().enumerate() {
        // The bound: per-channel mean within 1% (the mean over 65k pixels
        // is far steadier than that, so 1% catches any real bias:
        // `docs/defaults.md#tests-cornell-reference`).
        assert!((r - 1.0).abs() < 0.01, "{label}: channel {ch} mean ratio {r:.4}");
    }
    let expected = noise + REFERENCE_RELMSE;
    // The measured error must be explained by noise alone: a bias adds on top of
    // it. 1.3× allows for the estimate's own spread (fireflies make the squared
    // error heavy-tailed) while a bias worth ~15% of the noise RMS would fail.
    assert!(
        c.relmse < 1.3 * expected,
        "{label}: relMSE {:.3e} exceeds noise-only expectation {:.3e} (ours {:.3e} + reference {:.1e})",
        c.relmse,
        expected,
        noise,
        REFERENCE_RELMSE
    );
    assert_eq!(c.non_finite, 0);
}

#[test]
fn path_tracer_matches_reference() {
    let scene = icpreview::settings::load(&root().join("scenes/cornell-box")).unwrap().0;
    let scene = Scene { camera: scene.camera.with_size(256, 256), ..scene };
    check_against_reference(&scene, 32, "cornell-box");
}

fn scaled(scale: f32) -> Scene {
    let dir = temp_dir(&format!("scale-{scale}"));
    let cb = root().join("scenes/cornell-box");
    let toml = format!(
        "obj = {:?}\ncamera_file = {:?}\nscale = {scale:e}\n",
        cb.join("cornell-box.obj").display().to_string(),
        cb.join("camera_256.json").display().to_string()
    );
    let s = icpreview::settings::load(&write(&dir, "scaled.toml", &toml)).unwrap().0;
    std::fs::remove_dir_all(&dir).ok();
    let extent = (s.bounds.1 - s.bounds.0).max_element();
    assert!((extent / (2.01 * scale) - 1.0).abs() < 1e-3, "scale not applied: extent {extent}");
    s
}

#[test]
fn path_tracer_matches_reference_at_scale_1e_minus_3() {
    check_against_reference(&scaled(1e-3), 16, "scale 1e-3");
}

#[test]
fn path_tracer_matches_reference_at_scale_1e4() {
    check_against_reference(&scaled(1e4), 16, "scale 1e4");
}

#[test]
fn render_is_deterministic_for_a_seed_whatever_the_thread_count() {
    let scene = Scene::builtin_cornell_box();
    let scene = Scene { camera: scene.camera.with_size(48, 40), ..scene };
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| render(&scene, &PathTracer::default(), RenderOptions::new(4, seed), &|_, _| {}).0)
    };
    let one = run(1, 5);
    assert_eq!(one, run(1, 5), "same seed, same threads");
    assert_eq!(one, run(3, 5), "same seed, other thread count");
    assert_ne!(one, run(1, 6), "another seed gives another image");
}
