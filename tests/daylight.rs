//! Distant lights (`[[lights]]`: envmap, sun, sky) against closed-form answers and
//! against the converged references of the daylit scenes (made by the path tracer
//! and checked against Mitsuba 3: `docs/results/daylight.md`), and their bad input.

mod common;
use common::*;
use glam::Vec3A;
use icpreview::render::Image;
use icpreview::render::progressive::Job;
use icpreview::scene::Scene;
use icpreview::settings::Rebuild;
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::path::Path;
use std::process::Command;
use std::sync::Arc;

fn load(dir: &Path) -> (Scene, RenderSettings) {
    icpreview::settings::load(&dir.join("scene.toml")).expect("the scene loads")
}

/// Writes a constant 8 × 5 EXR of radiance `l`.
fn constant_map(dir: &Path, l: f32) {
    let img = Image { width: 8, height: 5, pixels: vec![Vec3A::splat(l); 40] };
    img.save(&dir.join("env.exr"), 0.0).unwrap();
}

#[test]
fn a_plane_under_a_constant_environment_reflects_albedo_times_its_radiance() {
    // Furnace: a plane sees only the environment above it, so it receives E = π L
    // and leaves L_o = ρ E/π = ρ L at every point, whatever the integrator; the
    // camera sees only the plane. Noise: for a constant map the sampling density
    // is uniform over the sphere but for the sin θ of a band's middle against the
    // point's, so L/p is nearly constant and the light samples' noise is that of
    // cos θ over the half of them above the plane; over 576 pixels × 32 spp the
    // mean's relative SE is below 0.3 %. Bound 1 %.
    let (rho, l) = (0.6, 2.5);
    let d = plane_scene("furnace-env", rho, "[[lights]]\ntype = \"envmap\"\nfile = \"env.exr\"\nscale = 2\n");
    constant_map(&d, l / 2.0);
    for cached in [false, true] {
        let (scene, s) = load(&d);
        let m = render_pipeline(scene, s, cached, 32, 1).mean();
        let want = rho * l;
        assert!(((m - Vec3A::splat(want)) / want).abs().max_element() < 0.01, "cached {cached}: {m} vs {want}");
    }
}

#[test]
fn a_plane_lit_by_the_sun_alone_shows_irradiance_times_cosine() {
    // The sun at 60° from the normal gives E cos 60° (exact for a uniform disc
    // but for a term of order θₘ² ≈ 2e-5); L_o = ρ E cos θ/π. Nothing else lights
    // the plane and nothing reflects back, so the estimators' only noise is the
    // shadow rays' (none blocked) and MIS's cosine-sampled rays that hit the sun
    // (a tiny cone: rare, weighted by w ≈ 0): the mean is exact to 0.5 %.
    let (rho, e) = (0.5, 800.0);
    let a = 60f32.to_radians();
    let d = plane_scene("sun-plane", rho, &sun_lights(e, a));
    for cached in [false, true] {
        let (scene, s) = load(&d);
        let m = render_pipeline(scene, s, cached, 8, 2).mean();
        let want = rho * e * a.cos() / std::f32::consts::PI;
        assert!(((m - Vec3A::splat(want)) / want).abs().max_element() < 0.005, "cached {cached}: {m} vs {want}");
    }
}

/// The daylit scenes, their references, the size they are checked at, and the
/// cached pipeline's samples per pixel and seeds there.
const SCENES: [(&str, &str, u32, u32, u32, u64); 4] = [
    ("scenes/daylight-room.toml", "references/daylight-room/full_160x120.exr", 320, 240, 16, 8),
    // The same room with its window as a portal: the same light, sampled otherwise.
    ("scenes/daylight-room-portal.toml", "references/daylight-room/full_160x120.exr", 320, 240, 16, 8),
    ("scenes/envmap-yard.toml", "references/envmap-yard/full_160x120.exr", 160, 120, 16, 1),
    ("scenes/sponza-sky.toml", "references/sponza-sky/full_200x150.exr", 200, 150, 16, 3),
];

#[test]
fn the_daylit_scenes_match_their_references_with_the_path_tracer_and_the_cache() {
    // Per-channel image means within 1 % (the bound) of the converged
    // reference (2 × ≥ 2048 spp: its halves' means agree to 2e-4, its JSON). The
    // path tracer at 64 spp has a mean SE of 0.1–0.3 % here. The image mean does
    // not depend on the pixel count, so a scene may be checked at another size than
    // its reference's; the cached pipeline's is checked where its records'
    // pixel-clamped footprints are small enough in the world. In the room at its
    // reference's 160 × 120 the cached mean is 0.4–0.8 % high (interpolation near
    // the sun's patch) and moves by up to 3.6 % between seeds at 16 spp, as its
    // records see the patch through few of their gather rays; at 320 × 240 one
    // seed's mean at 16 spp is within about ±1 % (SD 0.6 %, a bias of +0.3 % at
    // most: 6 seeds with and without the portal), so the room is checked there by
    // the mean of 8 seeds (SE about 0.2 %). Sponza likewise at its
    // reference's 200 × 150 (0.7 % low at half of it), by the mean of 3 seeds: one
    // seed's mean spreads with an SD of 0.49 % about +0.08 % (12 seeds, release,
    // 128-sample records refined from the first pass); 3 give an SE of about 0.3 %.
    // The yard moves by 0.1 % (docs/results/daylight.md).
    for (file, reference, w, h, spp, seeds) in SCENES {
        let r = Image::load(&root().join(reference)).expect("the reference loads").mean();
        for cached in [false, true] {
            let runs = if cached { seeds } else { 1 };
            let mut m = Vec3A::ZERO;
            for seed in 0..runs {
                let (scene, s) = icpreview::settings::load(&root().join(file)).expect("the scene loads");
                let scene = Scene { camera: scene.camera.with_size(w, h), ..scene };
                m += render_pipeline(scene, s, cached, if cached { spp } else { 64 }, 7 + seed).mean() / runs as f32;
            }
            let rel = ((m - r) / r).abs().max_element();
            eprintln!("{file}: cached {cached}: mean {m} vs reference {r}: {rel:.4}");
            assert!(rel < 0.01, "{file}: cached {cached}: mean {m} vs reference {r}");
        }
    }
}

/// Runs `icpreview render scene.toml` in `dir`: (exit code, stderr).
fn render_cli(dir: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_icpreview"))
        .args(["render", "scene.toml", "--spp", "1", "-o", "out.png"])
        .current_dir(dir)
        .output()
        .unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_lights_are_refused_naming_the_file_and_the_field() {
    let sun = "[[lights]]\ntype = \"sun\"\nirradiance = [1, 1, 1]\n";
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "missing map",
            "[[lights]]\ntype = \"envmap\"\nfile = \"nowhere.exr\"\n".into(),
            vec!["lights[0].file", "not found"],
        ),
        ("not a map", "[[lights]]\ntype = \"envmap\"\nfile = \"junk.exr\"\n".into(), vec!["lights[0].file", "decoded"]),
        (
            "nan texel",
            "[[lights]]\ntype = \"envmap\"\nfile = \"nan.exr\"\n".into(),
            vec!["lights[0].file", "not a finite"],
        ),
        (
            "negative texel",
            "[[lights]]\ntype = \"envmap\"\nfile = \"neg.exr\"\n".into(),
            vec!["lights[0].file", "negative"],
        ),
        ("zero direction", format!("{sun}direction = [0, 0, 0]\n"), vec!["lights[0].direction", "non-zero"]),
        ("nan direction", format!("{sun}direction = [nan, 1, 0]\n"), vec!["lights[0].direction", "finite"]),
        ("wide sun", format!("{sun}direction = [0, 1, 0]\nangular_diameter_deg = 90\n"), vec!["angular_diameter_deg"]),
        (
            "sun below the horizon",
            "[[lights]]\ntype = \"sky\"\nkind = \"clear\"\nsun = [0, -0.2, 1]\nzenith_radiance = 10\n".into(),
            vec!["lights[0].sun", "above the horizon"],
        ),
        (
            "clear sky without its sun",
            "[[lights]]\ntype = \"sky\"\nkind = \"clear\"\nzenith_radiance = 10\n".into(),
            vec!["lights[0].sun"],
        ),
        ("unknown type", "[[lights]]\ntype = \"laser\"\n".into(), vec!["scene.toml:", "laser"]),
        (
            "skewed portal",
            "[[portals]]\ncorners = [[0, 1, 0], [1, 1, 0], [1, 1.5, 1], [0, 1, 1]]\n".into(),
            vec!["portals[0].corners", "parallelogram"],
        ),
        ("unknown field", format!("{sun}direction = [0, 1, 0]\nbrightness = 3\n"), vec!["scene.toml:", "brightness"]),
    ];
    for (what, lights, needles) in cases {
        let d = plane_scene(&format!("bad-light-{}", what.replace(' ', "-")), 0.5, &lights);
        std::fs::write(d.join("junk.exr"), b"not an image at all").unwrap();
        for (file, texel) in [("nan.exr", [1.0, f32::NAN, 1.0]), ("neg.exr", [1.0, -1.0, 1.0])] {
            let img = image::Rgb32FImage::from_raw(4, 2, texel.repeat(8)).unwrap();
            img.save(d.join(file)).unwrap();
        }
        let (code, err) = render_cli(&d);
        assert_eq!(code, 1, "{what}: expected a clean failure, got {code}:\n{err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: the message should contain {n:?}:\n{err}");
        }
        assert!(!d.join("out.png").exists(), "{what}: nothing is written");
    }
}

#[test]
fn a_scene_lit_only_by_distant_lights_is_accepted_and_one_without_any_light_is_not() {
    let d = plane_scene("sun-only", 0.5, "[[lights]]\ntype = \"sun\"\ndirection = [0, 1, 0]\nirradiance = [5, 5, 5]\n");
    let (code, err) = render_cli(&d);
    assert_eq!(code, 0, "{err}");
    let d = plane_scene("unlit", 0.5, "");
    let (code, err) = render_cli(&d);
    assert_eq!(code, 1);
    assert!(err.contains("no emitters") && err.contains("[[lights]]"), "{err}");
}

#[test]
fn moving_the_sun_keeps_the_records_and_gathers_them_again() {
    // The room at 80 × 60, 8 passes of the default cached pipeline; then the sun
    // (and the sky's sun) turned by 25° and raised by 10°. The records made before
    // keep their position, normal and distance R_i (so their radius, but for
    // neighbour clamping against records added later) and get new irradiance; the relit
    // image's mean matches the path tracer's under the moved sun. Bound 3 %: the
    // cached mean moves with its records by about 1.5 % between seeds here (the
    // bench's runs, docs/results/daylight.md), the path tracer's 64 spp mean SE
    // is below 0.5 %.
    let (scene, mut s) = icpreview::settings::load(&root().join("scenes/daylight-room.toml")).unwrap();
    let scene = Arc::new(Scene { camera: scene.camera.with_size(80, 60), ..scene });
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = true;
    // The nearest-hit radius: the harmonic one shares the records' gather rays and
    // biases this room's cached mean 1–3 % high, varying with the threads' order
    // (docs/results/radiance-daylight.md), which this test is not about.
    s.ic.radius = icpreview::irradiance::RadiusMode::Min;
    s.spp = 8;
    let mut job = Job::new(scene.clone(), s.clone());
    job.set_preview(false);
    while job.step() {}
    let before = job.records();
    assert!(before.len() > 20, "{} records", before.len());
    let mut moved = s.clone();
    moved.lights.turn_deg = 25.0;
    moved.lights.sun_raise_deg = 10.0;
    assert_eq!(job.set_settings(moved.clone()), Rebuild::Relight);
    while job.step() {}
    let after = job.records();
    assert!(after.len() >= before.len());
    let mut changed = 0;
    for (a, b) in before.iter().zip(&after) {
        assert_eq!((a.p, a.n, a.r_i), (b.p, b.n, b.r_i), "a record's place and distance stay");
        // Its radius only shrinks, where neighbour clamping meets a record the
        // passes after the move added nearby.
        assert!(b.radius <= a.radius, "radius {} → {}", a.radius, b.radius);
        changed += usize::from(a.e != b.e);
    }
    assert!(changed * 10 > before.len() * 9, "only {changed} of {} records were gathered again", before.len());
    let relit = job.image().mean();
    let want = render_pipeline((*scene).clone(), moved, false, 64, 3);
    let want = want.mean();
    let rel = ((relit - want) / want).abs().max_element();
    eprintln!("relit {relit} vs path tracer {want}: {rel:.4}");
    assert!(rel < 0.03, "relit mean {relit} vs the path tracer's {want}");
}
