//! Direct irradiance from a polygonal emitter against Lambert's closed form.
//!
//! For a Lambertian emitter of radiance Le seen entirely above the tangent plane of
//! x with normal n, E(x) = (Le/2) Σᵢ Θᵢ (n · Γᵢ), where for consecutive vertices
//! vᵢ, vᵢ₊₁ (relative to x) Θᵢ is the angle between them and Γᵢ = normalize(vᵢ × vᵢ₊₁),
//! the vertices ordered so that the sum is positive (Lambert 1760; Arvo 1995).

mod common;
use common::*;
use glam::Vec3A;
use icpreview::sampling::{Rng, SampleContext};
use icpreview::scene::geometry::Hit;
use icpreview::scene::light::direct_diffuse;
use icpreview::scene::{Bsdf, Scene};

/// The renderers' own light-sampling estimate (`direct_diffuse`, no MIS weight) at
/// a point x with normal n, as irradiance: with albedo π the scattered radiance
/// (albedo/π)·E is E. `samples` light samples averaged.
fn irradiance(scene: &Scene, x: Vec3A, n: Vec3A, samples: u32, ctx: &mut SampleContext) -> f64 {
    let hit = Hit {
        t: 1.0,
        p: x,
        p_err: Vec3A::ZERO,
        ng: n,
        ns: n,
        base_p: x,
        base_n: n,
        perturbed: false,
        uv: None,
        prim: 0,
        material: 0,
        front: true,
    };
    let albedo = Vec3A::splat(std::f32::consts::PI);
    (0..samples).map(|_| direct_diffuse(scene, &hit, n, n, albedo, ctx, false).x as f64).sum::<f64>() / samples as f64
}

#[test]
fn light_sampled_irradiance_matches_lambert_formula() {
    // A 1 × 0.6 quad at y = 1 facing down, split into two triangles of unequal
    // shape, radiance 5.
    let verts = [
        Vec3A::new(-0.5, 1.0, -0.3),
        Vec3A::new(0.5, 1.0, -0.3),
        Vec3A::new(0.5, 1.0, 0.3),
        Vec3A::new(-0.5, 1.0, 0.3),
    ];
    let le = 5.0;
    let tris = quad(verts[0], verts[1], verts[2], verts[3], 0).to_vec();
    let s = scene(tris, vec![material("light", Bsdf::Diffuse, 0.0, le)], 8);
    assert!(s.lights.pdf_area(0) > 0.0, "the quad must face down and emit");
    let cases = [
        (Vec3A::new(0.0, 0.0, 0.0), Vec3A::Y),
        (Vec3A::new(0.3, 0.5, 0.1), Vec3A::Y),
        (Vec3A::new(2.0, -1.0, 0.5), Vec3A::new(-0.5, 1.0, 0.0).normalize()),
        (Vec3A::new(-0.2, 0.7, 0.0), Vec3A::new(0.1, 1.0, 0.0).normalize()),
        (Vec3A::new(0.0, -3.0, 4.0), Vec3A::new(0.0, 0.8, -0.6)),
    ];
    let mut ctx = SampleContext::new(Rng::from_seed(11));
    for (x, n) in cases {
        let exact = lambert_polygon(x, n, &verts, le);
        // 64 independent batch means: their spread gives the standard error.
        let batches: Vec<f64> = (0..64).map(|_| irradiance(&s, x, n, 2000, &mut ctx)).collect();
        let (mean, se) = mean_and_se(&batches);
        // 4.5σ of the Monte Carlo estimate (false failure < 1e-5), plus 1e-4
        // relative for f32 accumulation.
        assert!(
            (mean - exact).abs() < 4.5 * se + 1e-4 * exact,
            "x={x} n={n}: estimate {mean:.6} ± {se:.6} vs Lambert {exact:.6}"
        );
        assert!(se < 0.01 * exact, "test too noisy to be useful: se {se} vs {exact}");
    }
}
