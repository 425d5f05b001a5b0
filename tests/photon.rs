//! The photon-mapping integrator: power conservation of the photon pass, the furnace,
//! convergence to the references, caustics, guided gathering, bad parameters.

mod common;
use common::*;
use glam::Vec3A;
use icpreview::metrics::{compare, noise_relmse};
use icpreview::photon::gather::FinalGather;
use icpreview::photon::{PhotonMaps, PhotonSettings};
use icpreview::render::{Image, PhotonIntegrator, RenderOptions, render};
use icpreview::sampling::Rng;
use icpreview::scene::{Bsdf, Scene};
use icpreview::settings::IntegratorKind;

fn maps(scene: &Scene, photons: u32, caustic: u32) -> PhotonMaps {
    let settings = PhotonSettings { photons, caustic_photons: caustic, ..PhotonSettings::default() };
    PhotonMaps::build(scene, settings, 3, &|_, _| {})
}

fn photon_render(scene: &Scene, maps: &PhotonMaps, spp: u32, gather_rays: usize, seed: u64) -> Image {
    let integrator = PhotonIntegrator {
        maps,
        gather: FinalGather::with_rays(gather_rays, true),
        direct_samples: 1,
        max_specular: 16,
    };
    render(scene, &integrator, RenderOptions::new(spp, seed), &|_, _| {}).0
}

#[test]
fn emitted_photon_power_sums_to_the_emitters_power() {
    // Cornell box: one emitter colour, so every photon carries Φ/N exactly and the
    // sum equals Φ up to f32 summation error (≈ N·ε relative; 1e-3 is generous).
    let scene = Scene::builtin_cornell_box();
    let m = maps(&scene, 50_000, 0);
    let phi = scene.lights.power();
    for c in 0..3 {
        let rel = (m.stats.emitted_power[c] / phi[c] as f64 - 1.0).abs();
        assert!(rel < 1e-3, "channel {c}: emitted {} vs Φ {}", m.stats.emitted_power[c], phi[c]);
    }
}

#[test]
fn stored_power_in_a_closed_box_follows_the_albedo_series() {
    // A closed box of grey albedo ρ: a photon path is stored at every bounce and
    // survives each with probability ρ (Russian roulette, no reweighting for a grey
    // albedo), so the stored power per path is Φ/N · L with L geometric of mean
    // 1/(1 − ρ) and variance ρ/(1 − ρ)². Standard error of the mean over N paths:
    // √(ρ/N)/(1 − ρ); we allow 5 of them.
    let rho = 0.6f64;
    let scene = scene(inward_cube(0), vec![material("wall", Bsdf::Diffuse, rho as f32, 1.0)], 8);
    let n = 100_000u32;
    let m = maps(&scene, n, 1000);
    let stored: f64 = m.global.photons().iter().map(|p| p.power.x as f64).sum();
    let phi = scene.lights.power().x as f64;
    let expected = phi / (1.0 - rho);
    let se = phi * (rho / n as f64).sqrt() / (1.0 - rho);
    assert!((stored - expected).abs() < 5.0 * se, "stored {stored} vs {expected} ± {se}");
    assert_eq!(m.caustic.len(), 0, "no specular surface, no caustic photon");
}

#[test]
fn caustic_map_is_empty_without_specular_surfaces() {
    let m = maps(&Scene::builtin_cornell_box(), 20_000, 50_000);
    assert_eq!(m.caustic.len(), 0);
    assert!(m.global.len() > 20_000);
    let scene = icpreview::settings::load(&root().join("scenes/cornell-caustics")).unwrap().0;
    let m = maps(&scene, 20_000, 50_000);
    assert!(m.caustic.len() > 1000, "the glass sphere and mirror make caustics: {}", m.caustic.len());
}

#[test]
fn photon_progress_never_steps_back_and_reaches_the_total() {
    // cornell-caustics has a mirror and glass, so both passes run at once and both
    // report; every report is kept in the order the callback received it.
    let scene = icpreview::settings::load(&root().join("scenes/cornell-caustics")).unwrap().0;
    let settings = PhotonSettings { photons: 40_000, caustic_photons: 40_000, ..PhotonSettings::default() };
    let seen = std::sync::Mutex::new(Vec::new());
    PhotonMaps::build(&scene, settings, 3, &|d, t| seen.lock().unwrap().push((d, t)));
    let seen = seen.into_inner().unwrap();
    assert!(seen.len() > 2, "{} reports: the test would test little", seen.len());
    assert!(seen.iter().all(|&(_, t)| t == 80_000), "the total counts both passes");
    assert!(seen.windows(2).all(|w| w[1].0 > w[0].0), "progress stepped back: {seen:?}");
    assert_eq!(seen.last().unwrap().0, 80_000, "the last report is the total");
}

#[test]
fn furnace_holds_with_the_photon_integrator() {
    // L = Le/(1 − ρ) everywhere. The photon estimate is biased only where its
    // density-estimation disc reaches over a wall's edge (the photons of the
    // neighbouring wall are rejected by the normal test, the disc area is not),
    // which darkens a band of about one k-nearest radius along the edges. With 400k
    // photons that radius is ~3% of a wall, so the band darkens the mean by less
    // than that; we allow 3% (the mean found: `docs/defaults.md#tests-photon`).
    let rho = 0.5;
    let scene = scene(inward_cube(0), vec![material("wall", Bsdf::Diffuse, rho, 1.0)], 24);
    let m = maps(&scene, 400_000, 0);
    let image = photon_render(&scene, &m, 4, 32, 1);
    assert!(image.is_finite());
    let mean = image.mean();
    let expected = 1.0 / (1.0 - rho);
    for c in 0..3 {
        assert!((mean[c] / expected - 1.0).abs() < 0.03, "channel {c}: {} vs {expected}", mean[c]);
    }
}

#[test]
fn photon_integrator_converges_to_the_cornell_reference() {
    let scene = icpreview::settings::load(&root().join("scenes/cornell-box")).unwrap().0;
    let scene = Scene { camera: scene.camera.with_size(128, 128), ..scene };
    let reference = Image::load(&root().join("references/cornell-box/full_256.exr")).unwrap();
    let reference = downsample(&reference, 2);
    let m = maps(&scene, 400_000, 0);
    let a = photon_render(&scene, &m, 4, 64, 1);
    let b = photon_render(&scene, &m, 4, 64, 2);
    let mut avg = a.clone();
    for (p, q) in avg.pixels.iter_mut().zip(&b.pixels) {
        *p = (*p + *q) * 0.5;
    }
    // As in the path-tracer test, relMSE(A, B)/4 is the noise of the average; what
    // remains is the bias of photon density estimation (blurred indirect light).
    let noise = noise_relmse(&a, &b, &reference).unwrap();
    let c = compare(&avg, &reference).unwrap();
    let bias = c.relmse - noise;
    eprintln!(
        "photon vs reference: relMSE {:.3e}, noise {:.3e}, bias {:.3e}, ratios {:?}",
        c.relmse, noise, bias, c.mean_ratio
    );
    // Bias bound: the gather reads precomputed irradiance from 400k photons; its
    // blur and splotches (shared by A and B, so counted here as bias) are a few
    // percent of the dim indirect term near edges, within the noise
    // (`docs/defaults.md#tests-photon`); the bound 1e-3 is half the project's error
    // target (2e-3).
    assert!(bias < 1e-3, "photon integrator bias {bias:.3e} (relMSE {:.3e}, noise {noise:.3e})", c.relmse);
    for (ch, r) in c.mean_ratio.map(|r| r.expect("the reference is not black")).iter().enumerate() {
        assert!((r - 1.0).abs() < 0.02, "channel {ch} mean ratio {r}");
    }
}

/// Box-filters an image down by an integer factor (the reference is 256²; a 128²
/// render of the same camera covers the same pixels in 2 × 2 blocks).
fn downsample(img: &Image, f: u32) -> Image {
    let mut out = Image::new(img.width / f, img.height / f);
    for y in 0..out.height {
        for x in 0..out.width {
            let mut s = Vec3A::ZERO;
            for dy in 0..f {
                for dx in 0..f {
                    s += img.get(x * f + dx, y * f + dy);
                }
            }
            out.pixels[(y * out.width + x) as usize] = s / (f * f) as f32;
        }
    }
    out
}

#[test]
fn caustics_match_the_path_traced_reference() {
    // `tests/data/cornell-caustics_128.exr`: the path tracer, 16384 spp, 128²
    // (made by `icpreview render scenes/cornell-caustics --width 128 --height 128
    // --spp 16384 --seed 7`). The caustic under the glass sphere is the region
    // rows 104..120, columns 68..100: its mean must match within 10% (the
    // reference's own noise there is ~1%; the caustic map's blur costs a few %).
    let scene = icpreview::settings::load(&root().join("scenes/cornell-caustics")).unwrap().0;
    let scene = Scene { camera: scene.camera.with_size(128, 128), ..scene };
    let reference = Image::load(&root().join("tests/data/cornell-caustics_128.exr")).unwrap();
    let m = maps(&scene, 300_000, 1_000_000);
    let img = photon_render(&scene, &m, 8, 64, 1);
    assert!(img.is_finite());
    let region = |im: &Image| {
        let mut s = 0.0f64;
        for y in 104..120 {
            for x in 68..100 {
                s += icpreview::scene::luminance(im.get(x, y)) as f64;
            }
        }
        s / (16.0 * 32.0)
    };
    let (ours, theirs) = (region(&img), region(&reference));
    assert!((ours / theirs - 1.0).abs() < 0.10, "caustic region: {ours:.4} vs reference {theirs:.4}");
    let c = compare(&img, &reference).unwrap();
    for (ch, r) in c.mean_ratio.map(|r| r.expect("the reference is not black")).iter().enumerate() {
        assert!((r - 1.0).abs() < 0.03, "channel {ch} mean ratio {r}");
    }
    // Without the caustic map the region loses its caustic: it must be clearly darker.
    let m0 = maps(&scene, 300_000, 0);
    let dark = region(&photon_render(&scene, &m0, 8, 64, 1));
    assert!(dark < 0.8 * theirs, "without caustic photons the region should lose light: {dark:.4} vs {theirs:.4}");
}

#[test]
fn guided_gathering_lowers_variance_through_a_narrow_opening() {
    // A wall point in the room lit through the ceiling hole: its indirect light
    // comes almost entirely from the small bright patch under the hole. At an equal
    // ray budget (256 rays over the same 60 cells) the photon-guided gather must
    // have clearly lower variance. With 300 gathers each, the variance ratio of two
    // equal-variance estimators would be within 0.8–1.25 with probability > 99%; we
    // require the guided one below 0.7 of the uniform one.
    let scene = icpreview::settings::load(&root().join("scenes/narrow-opening")).unwrap().0;
    let m = maps(&scene, 300_000, 0);
    let x = Vec3A::new(-1.0, -0.5, 0.3);
    let n = Vec3A::X;
    let run = |guided: bool, seed: u64| {
        let g = FinalGather { rays: 256, ..FinalGather::with_rays(64, guided) };
        let mut rng = Rng::from_seed(seed);
        let values: Vec<f64> = (0..300).map(|_| g.gather(&scene, &m, x, Vec3A::ZERO, n, &mut rng).e.x as f64).collect();
        let rays: u64 = g.gather(&scene, &m, x, Vec3A::ZERO, n, &mut rng).cells.iter().map(|c| c.rays as u64).sum();
        (mean_and_se(&values), rays)
    };
    let ((mu, se_u), rays_u) = run(false, 1);
    let ((mg, se_g), rays_g) = run(true, 2);
    assert_eq!(rays_u, rays_g, "equal ray count");
    assert_eq!(rays_u, 256);
    let ratio = (se_g / se_u).powi(2);
    eprintln!("uniform {mu:.4} ± {se_u:.4}, guided {mg:.4} ± {se_g:.4}, variance ratio {ratio:.3}");
    assert!(ratio < 0.7, "guided variance ratio {ratio:.3}");
    // Both estimate the same irradiance (unbiased): within 4.5 combined σ.
    assert!((mu - mg).abs() < 4.5 * (se_u * se_u + se_g * se_g).sqrt(), "{mu} vs {mg}");
}

#[test]
fn bad_photon_parameters_are_rejected() {
    use icpreview::settings::{Field, RenderSettings};
    let mut s = RenderSettings { integrator: IntegratorKind::Photon, ..RenderSettings::default() };
    let field = |s: &RenderSettings| s.validate().unwrap_err().field;
    s.photons.photons = 0;
    assert_eq!(field(&s), Field::of("photons.photons"));
    s.photons.photons = icpreview::photon::MAX_PHOTONS + 1;
    assert_eq!(field(&s), Field::of("photons.photons"));
    assert_eq!((field(&s).key(), field(&s).flag().as_deref()), ("photons.photons".into(), Some("--photons")));
    s.photons.photons = 1000;
    s.photons.caustic_photons = u32::MAX;
    assert_eq!(field(&s), Field::of("photons.caustic_photons"));
    assert_eq!(field(&s).flag().as_deref(), Some("--caustic-photons"));
    s.photons.caustic_photons = 0; // documented: no caustic map
    assert!(s.validate().is_ok());
    s.photons.k_nearest = 0;
    assert_eq!(field(&s), Field::of("photons.k_nearest"));
    // Only the scene file sets it: its key, and no flag.
    assert_eq!((field(&s).key(), field(&s).flag()), ("photons.k_nearest".into(), None));
    s.photons.k_nearest = 64;
    s.gather_rays = 0;
    assert_eq!(field(&s), Field::of("gather_rays"));
}

#[test]
fn photons_and_lookups_stay_on_their_side_of_a_thin_wall() {
    // scenes/hard/thin-wall: a wall 1 cm thick at 0 ≤ x ≤ 0.01 closes off the dark
    // room x > 0.01 from the lit one. No photon may be stored beyond the wall, and a
    // map lookup on the dark room's floor, however near the wall, must not hand over
    // the lit floor's irradiance a centimetre away (before the visibility test it
    // returned the lit side's value within the map's 0.23 m search radius).
    let scene = icpreview::settings::load(&root().join("scenes/hard/thin-wall")).unwrap().0;
    let m = maps(&scene, 100_000, 0);
    assert!(m.global.len() > 10_000);
    assert!(m.global.photons().iter().all(|p| p.p.x <= 0.0 + 1e-4), "a photon crossed the wall");
    let lit = m.global_radiance(&scene, Vec3A::new(-0.05, 0.0, 0.0), Vec3A::ZERO, Vec3A::Y, Vec3A::ONE);
    assert!(lit.min_element() > 0.0, "the lit floor beside the wall reads light: {lit}");
    for i in 0..50 {
        let x = Vec3A::new(0.011 + 0.004 * i as f32, 0.0, -0.9 + 0.036 * i as f32);
        let l = m.global_radiance(&scene, x, Vec3A::ZERO, Vec3A::Y, Vec3A::ONE);
        assert_eq!(l, Vec3A::ZERO, "dark floor at {x} reads {l}");
    }
}
