//! White furnace: a closed box whose walls have albedo ρ and all emit Le. Every
//! point sees L = Le + ρ L, so L = Le / (1 − ρ) everywhere, in every pixel.

mod common;
use common::*;
use icpreview::render::{PathTracer, RenderOptions, render};
use icpreview::scene::Bsdf;

fn furnace(rho: f32, le: f32) {
    let scene = scene(inward_cube(0), vec![material("wall", Bsdf::Diffuse, rho, le)], 24, 16);
    let (image, _) = render(&scene, &PathTracer::default(), RenderOptions::new(16, 7), &|_, _| {});
    assert!(image.is_finite());
    let expected = (le / (1.0 - rho)) as f64;
    for c in 0..3 {
        let values: Vec<f64> = image.pixels.iter().map(|p| p[c] as f64).collect();
        let (mean, se) = mean_and_se(&values);
        // Pixels are independent estimates (one RNG stream each), so the mean over
        // pixels has standard error `se` from their spread; 4.5σ keeps a correct
        // integrator's false-failure rate below 1e-5, and a bias of a few percent
        // (e.g. a lost bounce, an RR weight error) is many σ away. The floor covers
        // f32 accumulation error if the variance were ever zero.
        let bound = 4.5 * se + 1e-4 * expected;
        assert!(
            (mean - expected).abs() < bound,
            "ρ={rho}, Le={le}, channel {c}: mean {mean:.5} vs expected {expected:.5} (bound {bound:.5}, se {se:.5})"
        );
        // And the bias bound is meaningful: the noise is well under 1% of L.
        assert!(se < 0.01 * expected, "se {se} too large for a useful check");
    }
}

#[test]
fn furnace_albedo_half() {
    furnace(0.5, 1.0);
}

#[test]
fn furnace_albedo_high_needs_many_bounces() {
    // L = 5 Le: about 80% of the radiance comes from paths longer than 7 bounces,
    // which only Russian roulette (unbiased) lets through.
    furnace(0.8, 0.7);
}
