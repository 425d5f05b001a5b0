//! The irradiance Hessian from the gather's cells (Schwarzhaupt et al. 2012) against
//! finite differences of the exact irradiance (Lambert's polygon formula) for a
//! point under an emitting quad and for a point in a corner (the floor beside an
//! emitting wall). The Hessian does not choose any record radius yet.

mod common;
use common::*;
use glam::{DVec3, Vec3A};
use icpreview::irradiance::hessian::{HessianKind, Sym2, eigen, hessian};
use icpreview::photon::gather::FinalGather;
use icpreview::sampling::basis;
use icpreview::scene::{Bsdf, Scene};

const LE: f32 = 4.0;

/// The exact Hessian of E = Le·Ω⊥(polygon) in the frame basis(n), by central
/// differences (f64, h = 1e-3: truncation O(h²) ≪ the tolerances).
fn exact(verts: &[Vec3A], x: Vec3A, n: Vec3A) -> Sym2 {
    let (t, b) = basis(n);
    let e = |p: DVec3| lambert_polygon(p.as_vec3a(), n, verts, LE);
    let (x, t, b, h) = (x.as_dvec3(), t.as_dvec3(), b.as_dvec3(), 1e-3);
    let f0 = e(x);
    Sym2 {
        xx: (e(x + t * h) - 2.0 * f0 + e(x - t * h)) / (h * h),
        yy: (e(x + b * h) - 2.0 * f0 + e(x - b * h)) / (h * h),
        xy: (e(x + (t + b) * h) - e(x + (t - b) * h) - e(x - (t - b) * h) + e(x - (t + b) * h)) / (4.0 * h * h),
    }
}

fn mean_estimate(scene: &Scene, rays: usize, x: Vec3A, n: Vec3A, seeds: u64) -> Sym2 {
    let fg = FinalGather::with_rays(rays, false);
    let mut s = Sym2::default();
    for seed in 0..seeds {
        let h = hessian(&oracle_gather(scene, &fg, x, n, seed), x, n, HessianKind::Radiance);
        s.xx += h.xx / seeds as f64;
        s.xy += h.xy / seeds as f64;
        s.yy += h.yy / seeds as f64;
    }
    s
}

fn rel_err(a: Sym2, b: Sym2) -> f64 {
    let d = ((a.xx - b.xx).powi(2) + 2.0 * (a.xy - b.xy).powi(2) + (a.yy - b.yy).powi(2)).sqrt();
    d / (b.xx.powi(2) + 2.0 * b.xy.powi(2) + b.yy.powi(2)).sqrt()
}

#[test]
fn hessian_under_an_emitting_quad_matches_finite_differences() {
    let v = |x: f32, y: f32| Vec3A::new(x, y, 1.0);
    let verts = vec![v(-0.2, -0.5), v(-0.2, 0.6), v(0.9, 0.6), v(0.9, -0.5)];
    let scene = scene(
        quad(verts[0], verts[1], verts[2], verts[3], 0).to_vec(),
        vec![material("light", Bsdf::Diffuse, 0.0, LE)],
        8,
        1,
    );
    let (x, n) = (Vec3A::ZERO, Vec3A::Z);
    let want = exact(&verts, x, n);
    let got = mean_estimate(&scene, 4096, x, n, 8);
    let err = rel_err(got, want);
    eprintln!("quad: exact {want:?}\n      got   {got:?} ({err:.3})");
    let ((wl1, _), (wc, ws)) = eigen(want);
    let ((gl1, _), (gc, gs)) = eigen(got);
    eprintln!("      λ1 {wl1:.3} vs {gl1:.3}, axis ({wc:.3},{ws:.3}) vs ({gc:.3},{gs:.3})");
    // 4096 rays, 8 seeds: measured 6.5 % (the triangles stop one cell short of the
    // emitter's edges, where most of the curvature sits); 15 % allowed.
    assert!(err < 0.15, "relative error {err:.3}");
}

#[test]
fn hessian_in_a_corner_converges_to_finite_differences() {
    // x on the floor 0.3 in front of an emitting wall (the plane y = 0.3 facing −y,
    // from the floor up to z = 1.5): the corner of floor and wall, the wall's bottom
    // edge on x's horizon. The triangulation's boundary along the wall's vertical
    // sides is a staircase of cells, so the error falls only as the cells shrink:
    // measured 60 / 39 / 28 % at 1k / 4k / 16k rays. The bounds check that it
    // converges (16k better than 4k) and stays below 35 % at 16k.
    let v = |x: f32, z: f32| Vec3A::new(x, 0.3, z);
    let verts = vec![v(-1.0, 0.0), v(1.0, 0.0), v(1.0, 1.5), v(-1.0, 1.5)];
    let sc = scene(
        quad(verts[0], verts[1], verts[2], verts[3], 0).to_vec(),
        vec![material("wall", Bsdf::Diffuse, 0.0, LE)],
        8,
        1,
    );
    let (x, n) = (Vec3A::ZERO, Vec3A::Z);
    let want = exact(&verts, x, n);
    let e4 = rel_err(mean_estimate(&sc, 4096, x, n, 4), want);
    let e16 = rel_err(mean_estimate(&sc, 16384, x, n, 4), want);
    eprintln!("corner: error {e4:.3} at 4k rays, {e16:.3} at 16k");
    assert!(e16 < e4 && e16 < 0.35, "{e4:.3} → {e16:.3}");
}
