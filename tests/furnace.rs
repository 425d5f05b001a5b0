//! White furnace: a closed box whose walls have albedo ρ and all emit Le. Every
//! point sees L = Le + ρ L, so L = Le / (1 − ρ) everywhere, in every pixel.

mod common;
use common::*;
use icpreview::render::{PathTracer, RenderOptions, render};
use icpreview::scene::Bsdf;

fn furnace(rho: f32, le: f32) {
    let scene = scene(inward_cube(0), vec![material("wall", Bsdf::Diffuse, rho, le)], 24);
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
    // L = Le / (1 − ρ) = 5 Le, of which ρ⁸ ≈ 17 % comes from paths longer than 7
    // bounces, which only Russian roulette (unbiased) lets through.
    furnace(0.8, 0.7);
}

/// Known indirect irradiance everywhere (what a perfect cache would hold).
struct Known(f32);

impl icpreview::photon::gather::BounceCache for Known {
    fn indirect(&self, _: &icpreview::scene::Hit, _: glam::Vec3A, _: glam::Vec3A) -> Option<glam::Vec3A> {
        Some(glam::Vec3A::splat(self.0))
    }
}

/// The furnace's albedo and emission for the gather tests, and the indirect
/// irradiance a gather there must return: every point receives E = π L =
/// π Le / (1 − ρ), of which the emitters' direct share is π Le, so
/// E_ind = π ρ Le / (1 − ρ) (a gather excludes the emission at its hits).
const GATHER_FURNACE: (f32, f32) = (0.6, 1.0);

fn furnace_e_ind() -> f64 {
    let (rho, le) = GATHER_FURNACE;
    std::f64::consts::PI * (rho * le / (1.0 - rho)) as f64
}

/// 1000 independent 64-ray path-traced gathers at a floor point of the furnace,
/// paths ending where `known` has the irradiance: their E values and the rays.
fn furnace_gathers<B: icpreview::photon::gather::BounceCache>(known: &B, seed: u64) -> (Vec<f64>, u64) {
    use icpreview::photon::gather::{FinalGather, GatherRadiance};
    use icpreview::photon::{PhotonMaps, PhotonSettings};
    let (rho, le) = GATHER_FURNACE;
    let scene = scene(inward_cube(0), vec![material("wall", Bsdf::Diffuse, rho, le)], 8);
    let settings = PhotonSettings { photons: 1000, caustic_photons: 0, ..PhotonSettings::default() };
    let maps = PhotonMaps::build(&scene, settings, 3, &|_, _| {});
    let g = FinalGather { radiance: GatherRadiance::Path, ..FinalGather::with_rays(64, false) };
    let x = glam::Vec3A::new(0.1, -0.2, -0.999);
    let mut rng = icpreview::sampling::Rng::from_seed(seed);
    let (mut values, mut rays) = (Vec::new(), 0u64);
    for _ in 0..1000 {
        let gather = g.gather_reading(&scene, &maps, known, x, glam::Vec3A::ZERO, glam::Vec3A::Z, &mut rng);
        values.push(gather.e.x as f64);
        rays += gather.rays;
    }
    (values, rays)
}

#[test]
fn gather_paths_traced_to_their_end_give_the_furnace_answer() {
    // Nothing known: each gather path is path-traced to its end (next-event
    // estimation + MIS, Russian roulette) and must return E_ind.
    let e_ind = furnace_e_ind();
    let (values, _) = furnace_gathers(&icpreview::photon::gather::NoBounceCache, 9);
    let (mean, se) = mean_and_se(&values);
    // 1000 independent gathers, 4.5 SE; the SE must stay under 1 % to mean much.
    assert!(se < 0.01 * e_ind, "se {se}");
    assert!((mean - e_ind).abs() < 4.5 * se, "mean {mean:.4} vs E_ind {e_ind:.4} (se {se:.4})");
}

#[test]
fn gather_paths_that_end_on_known_irradiance_keep_the_furnace_answer() {
    // With the exact E_ind known at every hit, each path ends at its first hit with
    // L = L_direct + ρ/π E_ind; a wrong factor (ρ/π dropped, the direct light left
    // out or shared by MIS with a continuation that is never traced) moves the
    // answer by ρ or more.
    let e_ind = furnace_e_ind();
    let (values, rays) = furnace_gathers(&Known(e_ind as f32), 5);
    let (mean, se) = mean_and_se(&values);
    // 1000 independent gathers: 4.5 SE (false failure < 1e-5), the SE under 0.5 %
    // (`docs/defaults.md#tests-furnace`) so a bias of a few percent is many SE away.
    assert!(se < 0.005 * e_ind, "se {se}");
    assert!((mean - e_ind).abs() < 4.5 * se, "mean {mean:.4} vs E_ind {e_ind:.4} (se {se:.4})");
    // Every path ended at its first hit: the gather ray and one light sample each
    // (a shadow ray only where the sample faces the point; all of them do here).
    assert!(rays <= 1000 * 64 * 2, "{rays} rays: the paths went on past the known irradiance");
}
