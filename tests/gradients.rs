//! Irradiance gradients (Ward & Heckbert 1992) against finite differences of the
//! exact irradiance, with the gather's radiance taken straight from the emitters (a
//! brute-force oracle), so that the only error left is the gradient estimator's.
//!
//! E is known in closed form (Lambert's polygon formula) where the emitter is fully
//! visible; the finite differences use a step h = 1e-3 whose truncation error
//! (O(h²) central differences) is far below the tolerances.

mod common;
use common::*;
use glam::Vec3A;
use icpreview::irradiance::gradient::{self, WallDistance};
use icpreview::photon::gather::FinalGather;
use icpreview::scene::{Bsdf, Scene};

/// Mean rotation and translation gradients (red channel) over `seeds` gathers.
fn mean_gradients(
    scene: &Scene,
    rays: usize,
    x: Vec3A,
    n: Vec3A,
    seeds: u64,
    mode: WallDistance,
) -> (Vec3A, Vec3A, f32) {
    let fg = FinalGather::with_rays(rays, false);
    let (mut gr, mut gt, mut e) = (Vec3A::ZERO, Vec3A::ZERO, 0.0);
    for s in 0..seeds {
        let g = oracle_gather(scene, &fg, x, n, s);
        gr += gradient::rotation(&g, n)[0];
        gt += gradient::translation(&g, n, mode)[0];
        e += g.e.x;
    }
    (gr / seeds as f32, gt / seeds as f32, e / seeds as f32)
}

const LE: f32 = 4.0;

/// Plane z = 0 (x at the origin, n = +z) under an off-centre emitting quad at z = 1
/// facing down.
fn emitter_scene() -> (Scene, Vec<Vec3A>) {
    let v = |x: f32, y: f32| Vec3A::new(x, y, 1.0);
    let verts = vec![v(-0.2, -0.5), v(-0.2, 0.6), v(0.9, 0.6), v(0.9, -0.5)];
    let tris = quad(verts[0], verts[1], verts[2], verts[3], 0).to_vec();
    (scene(tris, vec![material("light", Bsdf::Diffuse, 0.0, LE)], 8), verts)
}

fn fd_translation(verts: &[Vec3A], x: Vec3A, n: Vec3A) -> Vec3A {
    let h = 1e-3;
    let e = |p: Vec3A| lambert_polygon(p, n, verts, LE);
    let dx = (e(x + Vec3A::X * h) - e(x - Vec3A::X * h)) / (2.0 * h as f64);
    let dy = (e(x + Vec3A::Y * h) - e(x - Vec3A::Y * h)) / (2.0 * h as f64);
    Vec3A::new(dx as f32, dy as f32, 0.0)
}

fn fd_rotation(verts: &[Vec3A], x: Vec3A, n: Vec3A) -> Vec3A {
    // Tilting n towards +x by ε: n × n′ = ε (z × x) = ε ŷ, so dE/dε = ŷ·∇r; towards
    // +y: n × n′ = ε (z × y) = −ε x̂, so dE/dε = −x̂·∇r.
    let h = 1e-3f32;
    let e = |m: Vec3A| lambert_polygon(x, m.normalize(), verts, LE);
    let tilt_x = (e(n + Vec3A::X * h) - e(n - Vec3A::X * h)) / (2.0 * h as f64);
    let tilt_y = (e(n + Vec3A::Y * h) - e(n - Vec3A::Y * h)) / (2.0 * h as f64);
    Vec3A::new(-tilt_y as f32, tilt_x as f32, 0.0)
}

#[test]
fn gradients_near_a_polygonal_emitter_match_finite_differences() {
    let (scene, verts) = emitter_scene();
    let (x, n) = (Vec3A::ZERO, Vec3A::Z);
    let e_exact = lambert_polygon(x, n, &verts, LE) as f32;
    let want_t = fd_translation(&verts, x, n);
    let want_r = fd_rotation(&verts, x, n);
    for (rays, tol) in [(256, 0.12), (4096, 0.04)] {
        let (gr, gt, e) = mean_gradients(&scene, rays, x, n, 32, WallDistance::Nearest);
        let (_, gt_aware, _) = mean_gradients(&scene, rays, x, n, 32, WallDistance::OcclusionAware);
        let err_t = (gt - want_t).length() / want_t.length();
        let err_ta = (gt_aware - want_t).length() / want_t.length();
        let err_r = (gr - want_r).length() / want_r.length();
        eprintln!(
            "{rays} rays: E {e:.4} vs {e_exact:.4}; ∇t {gt} / aware {gt_aware} vs {want_t} ({err_t:.3}, {err_ta:.3}); ∇r {gr} vs {want_r} ({err_r:.3})"
        );
        assert!((e / e_exact - 1.0).abs() < 0.01, "E {e} vs {e_exact}");
        assert!(err_t < tol, "translation gradient error {err_t:.3} at {rays} rays");
        assert!(err_ta < tol, "occlusion-aware translation gradient error {err_ta:.3} at {rays} rays");
        assert!(err_r < tol, "rotation gradient error {err_r:.3} at {rays} rays");
    }
}

#[test]
fn near_an_occluding_wall_the_occlusion_aware_gradient_is_right() {
    // x on the floor 0.1 in front of a black wall (the plane y = 0.1 facing −y); the
    // emitter on the ceiling z = 1 runs up to the wall. It is fully visible from
    // every x with y < 0.1, so E is Lambert's formula; the wall only adds black cells
    // between the emitter and the horizon.
    let v = |x: f32, y: f32, z: f32| Vec3A::new(x, y, z);
    let verts = vec![v(-0.5, -0.6, 1.0), v(-0.5, 0.1, 1.0), v(0.5, 0.1, 1.0), v(0.5, -0.6, 1.0)];
    let mut tris = quad(verts[0], verts[1], verts[2], verts[3], 0).to_vec();
    tris.extend(quad(v(-3.0, 0.1, 0.0), v(3.0, 0.1, 0.0), v(3.0, 0.1, 1.0), v(-3.0, 0.1, 1.0), 1));
    let scene =
        scene(tris, vec![material("light", Bsdf::Diffuse, 0.0, LE), material("wall", Bsdf::Diffuse, 0.0, 0.0)], 8);
    let (x, n) = (Vec3A::ZERO, Vec3A::Z);
    let want = fd_translation(&verts, x, n);
    let (_, classic, _) = mean_gradients(&scene, 256, x, n, 64, WallDistance::Nearest);
    let (_, aware, _) = mean_gradients(&scene, 256, x, n, 64, WallDistance::OcclusionAware);
    let err_c = (classic - want).length() / want.length();
    let err_a = (aware - want).length() / want.length();
    eprintln!("wall: exact {want}, classic {classic} ({err_c:.3}), occlusion-aware {aware} ({err_a:.3})");
    assert!(err_a < 0.15, "occlusion-aware error {err_a:.3}");
    assert!(err_c > 2.0 * err_a, "classic {err_c:.3} vs occlusion-aware {err_a:.3}");
}

#[test]
fn under_a_floating_occluder_both_gradients_hold() {
    // A black 0.2 × 0.2 square at z = 0.5 between x and the emitter: its silhouette
    // is an occluding edge, where the nearer distance is right for both rules. Seen
    // from x it covers exactly the emitter region behind it, so
    // E = Lambert(emitter) − Lambert(square, same radiance).
    let v = |x: f32, y: f32, z: f32| Vec3A::new(x, y, z);
    let em = vec![v(-0.6, -0.5, 1.0), v(-0.6, 0.7, 1.0), v(0.8, 0.7, 1.0), v(0.8, -0.5, 1.0)];
    let occ = vec![v(0.0, -0.1, 0.5), v(0.0, 0.1, 0.5), v(0.2, 0.1, 0.5), v(0.2, -0.1, 0.5)];
    let mut tris = quad(em[0], em[1], em[2], em[3], 0).to_vec();
    tris.extend(quad(occ[0], occ[1], occ[2], occ[3], 1));
    let scene =
        scene(tris, vec![material("light", Bsdf::Diffuse, 0.0, LE), material("occluder", Bsdf::Diffuse, 0.0, 0.0)], 8);
    let (x, n) = (Vec3A::ZERO, Vec3A::Z);
    let want = fd_translation(&em, x, n) - fd_translation(&occ, x, n);
    for mode in [WallDistance::Nearest, WallDistance::OcclusionAware] {
        let (_, got, _) = mean_gradients(&scene, 4096, x, n, 32, mode);
        let err = (got - want).length() / want.length();
        eprintln!("occluder {mode:?}: {got} vs {want} ({err:.3})");
        // 4096 rays (M = 36, N = 113: cells of ~3° across an occluder 11° wide); 32
        // seeds average the jitter. The x component is a small difference of two
        // edges, so its relative error is the largest; 10 % leaves room for the cell
        // discretisation (the errors found: `docs/defaults.md#tests-gradients`).
        assert!(err < 0.10, "{mode:?}: error {err:.3}");
    }
}

#[test]
fn in_a_furnace_gradients_vanish_and_e_is_exact() {
    // Constant radiance L from every direction (a closed emitting cube seen from
    // inside): E = πL exactly with any stratification, and every wall of the gather
    // separates equal radiances, so both gradients are zero up to float rounding;
    // Σ_k v(φ_k) = 0 makes the rotation gradient vanish too.
    let s = scene(inward_cube(0), vec![material("glow", Bsdf::Diffuse, 0.0, LE)], 8);
    for x in [Vec3A::new(0.0, -0.999, 0.0), Vec3A::new(0.9, -0.999, -0.95)] {
        let n = Vec3A::Y;
        let fg = FinalGather::with_rays(256, false);
        let g = oracle_gather(&s, &fg, x, n, 1);
        let e_exact = std::f32::consts::PI * LE;
        assert!((g.e.x / e_exact - 1.0).abs() < 1e-5, "E {} vs {e_exact}", g.e.x);
        for mode in [WallDistance::Nearest, WallDistance::OcclusionAware] {
            let t = gradient::translation(&g, n, mode)[0];
            assert!(t.length() < 1e-5 * e_exact, "{mode:?}: ∇t {t}");
        }
        let r = gradient::rotation(&g, n)[0];
        assert!(r.length() < 1e-4 * e_exact, "∇r {r}");
    }
}
