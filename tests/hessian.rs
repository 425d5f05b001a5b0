//! The irradiance Hessian from the gather's cells (Schwarzhaupt et al. 2012) against
//! finite differences of the exact irradiance (Lambert's polygon formula) for a
//! point under an emitting quad and for a point in a corner (the floor beside an
//! emitting wall); the radii it gives; the leak test.

mod common;
use common::*;
use glam::{DVec3, Vec3A};
use icpreview::irradiance::hessian::{HessianKind, Sym2, eigen, hessian};
use icpreview::photon::gather::FinalGather;
use icpreview::sampling::basis;
use icpreview::scene::{Bsdf, Scene};

const LE: f32 = 4.0;

/// Lambert's formula E = Le · ½ |Σ Θ_i n·Γ_i| in f64 (the f32 one in `common` would
/// leave a rounding error of ~1e-7 / h² in a second difference).
fn lambert_f64(y: DVec3, n: DVec3, verts: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for i in 0..verts.len() {
        let a = (verts[i] - y).normalize();
        let b = (verts[(i + 1) % verts.len()] - y).normalize();
        sum += a.dot(b).clamp(-1.0, 1.0).acos() * n.dot(a.cross(b).normalize());
    }
    0.5 * LE as f64 * sum.abs()
}

/// The exact Hessian of E = Le·Ω⊥(polygon) in the frame basis(n), by central
/// differences (f64, h = 1e-4: truncation O(h²) and rounding 1e-16/h² both ≪ the
/// tolerances).
fn exact(verts: &[Vec3A], x: Vec3A, n: Vec3A) -> Sym2 {
    let (t, b) = basis(n);
    let vd: Vec<DVec3> = verts.iter().map(|v| v.as_dvec3()).collect();
    let nd = n.as_dvec3();
    let e = |p: DVec3| lambert_f64(p, nd, &vd);
    let (x, t, b, h) = (x.as_dvec3(), t.as_dvec3(), b.as_dvec3(), 1e-4);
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
    );
    let (x, n) = (Vec3A::ZERO, Vec3A::Z);
    let want = exact(&verts, x, n);
    let got = mean_estimate(&scene, 4096, x, n, 8);
    let err = rel_err(got, want);
    eprintln!("quad: exact {want:?}\n      got   {got:?} ({err:.3})");
    let ((wl1, _), (wc, ws)) = eigen(want);
    let ((gl1, _), (gc, gs)) = eigen(got);
    eprintln!("      λ1 {wl1:.3} vs {gl1:.3}, axis ({wc:.3},{ws:.3}) vs ({gc:.3},{gs:.3})");
    // 4096 rays, 8 seeds (the error found: `docs/defaults.md#tests-hessian`). What
    // is left is the emitter's outline, covered by the triangles across it only in
    // the mean (their vertices' radiance averaged), which is noise of a few per cent
    // per seed; 5 % allowed.
    assert!(err < 0.05, "relative error {err:.3}");
}

#[test]
fn hessian_in_a_corner_converges_to_finite_differences() {
    // x on the floor 0.3 in front of an emitting wall (the plane y = 0.3 facing −y,
    // from the floor up to z = 1.5): the corner of floor and wall, the wall's bottom
    // edge on x's horizon. The triangulation's boundary along the wall's vertical
    // sides is a staircase of cells, so the error falls as the cells shrink, by
    // about half with each 4× rays (`docs/defaults.md#tests-hessian`). The bounds
    // check that it converges (16k at most 0.7 × the error at 4k) and stays below
    // 15 % at 16k.
    let v = |x: f32, z: f32| Vec3A::new(x, 0.3, z);
    let verts = vec![v(-1.0, 0.0), v(1.0, 0.0), v(1.0, 1.5), v(-1.0, 1.5)];
    let sc = scene(
        quad(verts[0], verts[1], verts[2], verts[3], 0).to_vec(),
        vec![material("wall", Bsdf::Diffuse, 0.0, LE)],
        8,
    );
    let (x, n) = (Vec3A::ZERO, Vec3A::Z);
    let want = exact(&verts, x, n);
    let e4 = rel_err(mean_estimate(&sc, 4096, x, n, 4), want);
    let e16 = rel_err(mean_estimate(&sc, 16384, x, n, 4), want);
    eprintln!("corner: error {e4:.3} at 4k rays, {e16:.3} at 16k; exact {want:?}");
    assert!(e16 < 0.7 * e4 && e16 < 0.15, "{e4:.3} → {e16:.3}");
}

/// A thin wall (zero thickness, taller than the light) stands on a floor; the light
/// is on one side. A record made on the lit side close to the wall reaches, through
/// the 3-pixel clamp, under the wall to the dark side, where the true irradiance is
/// zero: the cache leaks its value there. Its near-horizon rays towards the wall hit
/// the wall close by, so the record's corral holds that direction, and the leak test
/// (one occlusion ray from the lookup to the record) must drop it.
#[test]
fn the_leak_test_removes_a_leak_through_a_thin_wall() {
    use icpreview::irradiance::create::record_from_gather_hessian;
    use icpreview::irradiance::{Cache, Gradients, HessianWeight, PixelClamp, RadiusMode, Site};
    use std::sync::Arc;
    let v = Vec3A::new;
    let mut tris = Vec::new();
    // Floor z = 0 (normal +z), the wall x = 0 (z up to 2), the light facing down at
    // x ∈ [−0.8, −0.2], z = 1.
    tris.extend(quad(v(-3.0, -3.0, 0.0), v(3.0, -3.0, 0.0), v(3.0, 3.0, 0.0), v(-3.0, 3.0, 0.0), 0));
    tris.extend(quad(v(0.0, -3.0, 0.0), v(0.0, 3.0, 0.0), v(0.0, 3.0, 2.0), v(0.0, -3.0, 2.0), 0));
    tris.extend(quad(v(-0.8, -0.3, 1.0), v(-0.8, 0.3, 1.0), v(-0.2, 0.3, 1.0), v(-0.2, -0.3, 1.0), 1));
    let scene = Arc::new(scene(
        tris,
        vec![material("white", Bsdf::Diffuse, 0.5, 0.0), material("light", Bsdf::Diffuse, 0.0, LE)],
        8,
    ));
    let (delta, n) = (0.02, Vec3A::Z);
    let lit = v(-delta, 0.0, 0.0);
    let dark = v(delta, 0.0, 0.0);
    let fg = FinalGather::with_rays(1024, false);
    let g = oracle_gather(&scene, &fg, lit, n, 1);
    // One pixel spans 0.05 here, so the 3-pixel clamp makes the radius ≥ 0.15,
    // well past the dark point 2δ = 0.04 away.
    let site = Site { x: lit, p_err: Vec3A::ZERO, n, pixel_size: 0.05, pass: 0 };
    let clamp = PixelClamp { min_px: 3.0, max_px: 20.0 };
    let rec = record_from_gather_hessian(&g, &site, RadiusMode::Harmonic, Gradients::Occlusion, &clamp, scene.radius());
    assert!(rec.radius2 >= 0.15 && rec.radius >= rec.radius2, "{rec:?}");
    assert!(rec.corralled(dark), "the wall's direction is in the corral: {:032b}", rec.corral);
    // Directions away from the wall see open floor: not corralled.
    assert!(!rec.corralled(v(-3.0 * delta, 0.0, 0.0)), "{:032b}", rec.corral);
    // The truth on the dark side: no light reaches it (the wall is taller than the
    // light), so the brute-force gather sees nothing.
    let truth = oracle_gather(&scene, &fg, dark, n, 2).e;
    assert_eq!(truth, Vec3A::ZERO);
    let cache = Cache::new(scene.bounds, 1.0, false);
    cache.insert(rec);
    // Without the leak test the record is used on the dark side: the leak.
    let leaky = cache.interpolate(&HessianWeight { k: 1.0, scene: None }, dark, n).expect("record used");
    assert!(leaky.x > 0.1 * rec.e.x && leaky.x > 0.0, "leak {leaky} (record {})", rec.e);
    // With it, the occlusion ray hits the wall and the record is dropped.
    let tested = HessianWeight { k: 1.0, scene: Some(scene.clone()) };
    assert_eq!(cache.interpolate(&tested, dark, n), None);
    let s = cache.stats();
    assert_eq!((s.leak_tests, s.leak_rejections), (1, 1), "{s:?}");
    // On the lit side, in the same direction but before the wall, the ray is clear.
    assert!(cache.interpolate(&tested, v(-0.5 * delta, 0.0, 0.0), n).is_some());
    assert_eq!(cache.stats().leak_rejections, 1);
    eprintln!("leak: {:.3} of the record's {:.3} carried through the wall; removed", leaky.x, rec.e.x);
}

/// Black surroundings (a wall that emits nothing, seen by the emission oracle): the
/// radiance Hessian is exactly zero and says nothing, so records fall back on the
/// geometric variant, which still sees the wall: its curvature falls with distance
/// from the wall (∝ 1/d² for a wall filling half the horizon), and the radii grow.
#[test]
fn the_geometric_hessian_sees_black_walls() {
    use icpreview::irradiance::create::record_from_gather_hessian;
    use icpreview::irradiance::{Gradients, PixelClamp, RadiusMode, Site};
    let v = |x: f32, z: f32| Vec3A::new(x, 0.3, z);
    let mut tris = quad(v(-3.0, 0.0), v(3.0, 0.0), v(3.0, 3.0), v(-3.0, 3.0), 0).to_vec();
    // A scene needs an emitter: a small one far behind, facing away (its back is
    // black to the oracle).
    let w = |x: f32, z: f32| Vec3A::new(x, -20.0, z);
    tris.extend(quad(w(-0.1, 1.0), w(0.1, 1.0), w(0.1, 1.2), w(-0.1, 1.2), 1));
    let sc =
        scene(tris, vec![material("black", Bsdf::Diffuse, 0.0, 0.0), material("light", Bsdf::Diffuse, 0.0, LE)], 8);
    let n = Vec3A::Z;
    let fg = FinalGather::with_rays(1024, false);
    let norm = |h: Sym2| (h.xx * h.xx + 2.0 * h.xy * h.xy + h.yy * h.yy).sqrt();
    let mut last = f64::INFINITY;
    let mut radii = Vec::new();
    for d in [0.1f32, 0.3, 0.9] {
        let x = Vec3A::new(0.0, 0.3 - d, 0.0);
        let g = oracle_gather(&sc, &fg, x, n, 3);
        assert_eq!(g.e, Vec3A::ZERO);
        assert_eq!(norm(hessian(&g, x, n, HessianKind::Radiance)), 0.0);
        let geo = norm(hessian(&g, x, n, HessianKind::Geometric));
        assert!(geo.is_finite() && geo > 0.0 && geo < last, "d {d}: {geo} after {last}");
        // ∝ 1/d²: a third of the distance, about nine times the curvature (the
        // wall's finite extent and the cells' noise allowed for: × 4 at least).
        assert!(last.is_infinite() || last > 4.0 * geo, "d {d}: {last} vs {geo}");
        last = geo;
        // Pixel clamps wide open, so the Hessian decides.
        let site = Site { x, p_err: Vec3A::ZERO, n, pixel_size: 1e-4, pass: 0 };
        let clamp = PixelClamp { min_px: 1.0, max_px: 1e5 };
        let r = record_from_gather_hessian(&g, &site, RadiusMode::Harmonic, Gradients::Occlusion, &clamp, sc.radius());
        assert!(r.radius.is_finite() && r.radius2 > 0.0 && r.radius2 <= r.radius, "{r:?}");
        radii.push(r.radius2);
    }
    assert!(radii[0] < radii[1] && radii[1] < radii[2], "radii grow away from the wall: {radii:?}");
}
