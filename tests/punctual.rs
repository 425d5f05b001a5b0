//! Punctual lights (`[[lights]]` point and spot, and the delta sun of diameter 0)
//! against closed-form answers: the image of a lit plane, their photons' power,
//! and their bad input. Their scenes against independent renders are in
//! `tests/gltf_scenes.rs`.

mod common;
use common::*;
use glam::{Vec2, Vec3A};
use icpreview::scene::Scene;
use icpreview::settings::RenderSettings;
use std::f32::consts::PI;
use std::path::Path;
use std::process::Command;

fn load(dir: &Path) -> (Scene, RenderSettings) {
    icpreview::settings::load(&dir.join("scene.toml")).expect("the scene loads")
}

/// The image mean of the plane's radiance `l(x)` by quadrature: 8 × 8 points in
/// each pixel, each the camera ray's hit on y = 0 (the box filter the film uses).
fn analytic_mean(scene: &Scene, l: impl Fn(Vec3A) -> f32) -> f32 {
    let cam = &scene.camera;
    let mut sum = 0.0f64;
    let n = 8;
    for py in 0..cam.height {
        for px in 0..cam.width {
            for k in 0..n * n {
                let raster = Vec2::new(
                    px as f32 + ((k % n) as f32 + 0.5) / n as f32,
                    py as f32 + ((k / n) as f32 + 0.5) / n as f32,
                );
                let d = cam.direction(raster);
                let x = cam.eye + d * (-cam.eye.y / d.y);
                sum += l(x) as f64;
            }
        }
    }
    (sum / (cam.width * cam.height * n * n) as f64) as f32
}

/// Checks both integrators' image means against `want` to `tol`.
fn check(dir: &Path, want: f32, tol: f32) {
    for cached in [false, true] {
        let (scene, s) = load(dir);
        let m = render_pipeline(scene, s, cached, 8, 3).mean();
        assert!(((m - Vec3A::splat(want)) / want).abs().max_element() < tol, "cached {cached}: {m} vs {want}");
    }
}

#[test]
fn a_plane_under_a_point_light_shows_intensity_cosine_over_distance_squared() {
    // L_o(x) = ρ/π · I cos θ / d² with cos θ = h/d: the light sample is the only
    // estimator (a delta light) and its shadow ray is never blocked, so each
    // sample's value is exact at its point; the image mean's only error is where
    // in the pixel the samples fall (8 spp against the quadrature's 64 points of a
    // smooth function): far below 0.5 %.
    let (rho, i, p) = (0.5, 20.0, Vec3A::new(0.3, 1.2, -0.2));
    let lights = format!("[[lights]]\ntype = \"point\"\nposition = {:?}\nintensity = [{i}, {i}, {i}]\n", p.to_array());
    let d = plane_scene("point-plane", rho, &lights);
    let (scene, _) = load(&d);
    let want = analytic_mean(&scene, |x| {
        let to = p - x;
        rho / PI * i * (to.y / to.length()) / to.length_squared()
    });
    check(&d, want, 0.005);
}

#[test]
fn a_plane_under_a_spot_shows_its_cone_and_gltfs_falloff() {
    // The spot over the plane's centre pointing down at an angle: inside the inner
    // cone the point light's answer, outside the outer cone nothing, between them
    // glTF's squared ramp in cos θ. The camera sees the whole pool and its edge.
    // As for the point light, each sample is exact at its point; the pool's edge is
    // where pixel sampling and quadrature differ most: 8 spp of a pixel crossed by
    // a smooth ramp keep the mean within 0.5 %.
    let (rho, i, p) = (0.6, 30.0, Vec3A::new(0.0, 1.0, 0.0));
    let axis = Vec3A::new(0.2, -1.0, 0.1).normalize();
    let (inner, outer) = (10.0f32, 25.0f32);
    let lights = format!(
        "[[lights]]\ntype = \"spot\"\nposition = {:?}\ndirection = {:?}\nintensity = [{i}, {i}, {i}]\n\
         inner_angle_deg = {inner}\nouter_angle_deg = {outer}\n",
        p.to_array(),
        axis.to_array()
    );
    let d = plane_scene("spot-plane", rho, &lights);
    let (scene, _) = load(&d);
    let (ci, co) = (inner.to_radians().cos(), outer.to_radians().cos());
    let want = analytic_mean(&scene, |x| {
        let to = p - x;
        let w = -to.normalize();
        let a = ((w.dot(axis) - co) / (ci - co)).clamp(0.0, 1.0).powi(2);
        rho / PI * i * a * (to.y / to.length()) / to.length_squared()
    });
    check(&d, want, 0.005);
}

#[test]
fn a_plane_under_a_delta_sun_shows_irradiance_times_cosine() {
    // A sun of diameter 0 is a directional light: L_o = ρ E cos θ / π exactly at
    // every point, with no noise at all (every sample is the same).
    let (rho, e) = (0.5, 800.0);
    let a = 50f32.to_radians();
    let lights = format!(
        "[[lights]]\ntype = \"sun\"\ndirection = [{}, {}, 0]\nirradiance = [{e}, {e}, {e}]\nangular_diameter_deg = 0\n",
        a.sin(),
        a.cos()
    );
    let d = plane_scene("delta-sun-plane", rho, &lights);
    check(&d, rho * e * a.cos() / PI, 1e-3);
}

#[test]
fn punctual_photons_carry_the_lights_power() {
    // Σ Φ over n photons estimates the lights' total power: a point light's
    // photons each carry exactly Φ/n (uniform over the sphere); a spot's carry
    // I a(ω)/(p(ω) n), whose mean over 200 000 stratified directions is within
    // 0.3 % of 2π I [(1 − cos θᵢ) + (cos θᵢ − cos θₒ)/3] (the falloff's relative
    // spread is below 1, so the mean's relative SE is below 0.25 %).
    let lights = "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = [2, 2, 2]\n\
                  [[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\n\
                  intensity = [5, 5, 5]\ninner_angle_deg = 20\nouter_angle_deg = 40\n";
    let d = plane_scene("punctual-photons", 0.5, lights);
    let (scene, _) = load(&d);
    let (ci, co) = (20f32.to_radians().cos(), 40f32.to_radians().cos());
    let want = 4.0 * PI * 2.0 + 2.0 * PI * 5.0 * ((1.0 - ci) + (ci - co) / 3.0);
    assert!((scene.lights.power().x - want).abs() < 1e-4 * want);
    let n = 200_000u32;
    let mut sum = 0.0f64;
    let mut rng = icpreview::sampling::Rng::from_seed(7);
    for _ in 0..n {
        let u = [rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform()];
        let (o, dir, power) = scene.lights.emit(&scene.geometry, &scene.materials, u, n);
        assert!(o.y == 1.0 || (o.y == 2.0 && dir.y < -co + 1e-4), "a photon leaves a light: {o} {dir}");
        sum += power.x as f64;
    }
    assert!((sum as f32 - want).abs() < 3e-3 * want, "{sum} vs {want}");
}

fn render_cli(dir: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_icpreview"))
        .args(["render", "scene.toml", "--spp", "1", "-o", "out.png"])
        .current_dir(dir)
        .output()
        .unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_punctual_lights_are_refused_naming_the_file_and_the_field() {
    let point = "[[lights]]\ntype = \"point\"\n";
    let spot = "[[lights]]\ntype = \"spot\"\nposition = [0, 1, 0]\nintensity = [1, 1, 1]\n";
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("nan position", format!("{point}position = [nan, 1, 0]\nintensity = [1, 1, 1]\n"), vec!["lights[0].position"]),
        (
            "negative intensity",
            format!("{point}position = [0, 1, 0]\nintensity = [1, -1, 1]\n"),
            vec!["lights[0].intensity"],
        ),
        ("black point", format!("{point}position = [0, 1, 0]\nintensity = [0, 0, 0]\n"), vec!["lights[0].intensity"]),
        ("zero axis", format!("{spot}direction = [0, 0, 0]\n"), vec!["lights[0].direction"]),
        (
            "wide spot",
            format!("{spot}direction = [0, -1, 0]\nouter_angle_deg = 120\n"),
            vec!["lights[0].outer_angle_deg"],
        ),
        (
            "inner past outer",
            format!("{spot}direction = [0, -1, 0]\ninner_angle_deg = 50\nouter_angle_deg = 30\n"),
            vec!["lights[0].inner_angle_deg"],
        ),
        (
            "missing position",
            "[[lights]]\ntype = \"point\"\nintensity = [1, 1, 1]\n".into(),
            vec!["scene.toml:", "position"],
        ),
    ];
    for (what, lights, needles) in cases {
        let d = plane_scene(&format!("bad-punctual-{}", what.replace(' ', "-")), 0.5, &lights);
        let (code, err) = render_cli(&d);
        assert_eq!(code, 1, "{what}: expected a clean failure, got {code}:\n{err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: the message should contain {n:?}:\n{err}");
        }
        assert!(!d.join("out.png").exists(), "{what}: nothing is written");
    }
}
