//! Displacement maps (MTL `disp`), applied at load: every triangle of a displaced
//! material is subdivided and its vertices moved along the smooth normal by the map.
//!
//! Owns: the subdivision rate, the triangle budget, the displaced vertices and their
//! normals, and the undisplaced base surface each new triangle remembers (the
//! irradiance cache keys its records on it). Must not touch: the BVH, integrators.
//!
//! - **Height**: d(u, v) = base + gain · h(u, v) world units (`disp -mm base gain`,
//!   the MTL option, default 0 and 1), h the map's linear value, along the smooth
//!   base normal N (the `vn` normals interpolated, the face normal without them):
//!   p′ = p + d N, as pbrt-v4's displacement along the normal (§10.5.1).
//! - **Rate**: uniform subdivision of a triangle into n² (n segments per edge, the
//!   vertices at barycentrics (i/n, j/n)), n = ⌈L / (s(z) · [`PIXELS_PER_EDGE`])⌉
//!   with L the longest edge and s(z) the world size of a pixel of the scene's
//!   camera at the triangle's nearest sampled point (its vertices, edge midpoints and
//!   centroid): the displaced mesh is about a pixel fine where the camera sees it,
//!   as Reyes dices surfaces into micropolygons about a pixel across (Cook,
//!   Carpenter & Catmull 1987). A camera resized after loading keeps the rate it was
//!   loaded with.
//! - **Budget**: at most [`TRIANGLE_BUDGET`] triangles from displacement; past it
//!   every n is scaled by √(budget / wanted) and the loader warns.
//! - **Normals**: the bump formula of [`super::surface_map`] with the height's
//!   slope taken over one grid step (not a texel: the mesh cannot show finer
//!   detail), so vertices shared by neighbouring triangles get the same normal.
//! - Triangles without UVs, or with degenerate UVs, are not displaced (a warning).
//!   Vertices on an edge two triangles share are computed from the same endpoints
//!   and weights, so a flat or smooth (`vn`) mesh stays watertight; across a crease
//!   without `vn` the two sides move along different normals and may open.

use super::camera::Camera;
use super::surface_map::{bumped_normal, tangents};
use super::texture::Texture;
use super::{BaseSurface, TriangleInput};
use glam::{Vec2, Vec3A};
use std::sync::Arc;

/// The displacement of a material.
#[derive(Clone, Debug)]
pub struct Displacement {
    /// The height map (one channel, linear).
    pub map: Arc<Texture>,
    /// d = base + gain · h, world units.
    pub base: f32,
    pub gain: f32,
}

impl Displacement {
    /// The displacement at uv (world units).
    #[inline]
    pub fn height(&self, uv: Vec2) -> f32 {
        self.base + self.gain * self.map.sample(uv).x
    }
}

/// Target edge length of the displaced mesh, in pixels of the camera.
pub const PIXELS_PER_EDGE: f32 = 1.0;
/// The most triangles displacement may make (about 200 MB of BVH and attributes).
pub const TRIANGLE_BUDGET: usize = 2_000_000;
/// The most segments per edge of one triangle.
const MAX_SEGMENTS: u32 = 2048;

/// Replaces every triangle of a displaced material by its displaced subdivision, at
/// most `budget` new triangles. `displacements` holds each material's displacement
/// (indexed as the triangles' `material`). Returns the triangles and the warnings.
pub fn displace(
    input: Vec<TriangleInput>,
    displacements: &[Option<&Displacement>],
    camera: &Camera,
    budget: usize,
) -> (Vec<TriangleInput>, Vec<String>) {
    if displacements.iter().all(Option::is_none) {
        return (input, Vec::new());
    }
    let disp = |t: &TriangleInput| displacements.get(t.material as usize).copied().flatten();
    let mut rates: Vec<u32> = input.iter().map(|t| if disp(t).is_some() { segments(t, camera) } else { 0 }).collect();
    let mut warnings = Vec::new();
    let wanted: usize = rates.iter().map(|&n| (n as usize).pow(2)).sum();
    if wanted > budget {
        let f = (budget as f64 / wanted as f64).sqrt();
        rates.iter_mut().filter(|n| **n > 0).for_each(|n| *n = ((*n as f64 * f).floor() as u32).max(1));
        warnings.push(format!(
            "displacement: {wanted} triangles at {PIXELS_PER_EDGE} pixel per edge exceed the budget of {budget}; \
             subdivided about {:.1}× coarser",
            1.0 / f
        ));
    }
    let (mut no_uv, mut bad_uv) = (0, 0);
    let mut out = Vec::with_capacity(input.len());
    for (t, n) in input.into_iter().zip(rates) {
        let Some(d) = disp(&t) else {
            out.push(t);
            continue;
        };
        let Some(uv) = t.uvs else {
            no_uv += 1;
            out.push(t);
            continue;
        };
        let Some(tg) = tangents(&t.v, &uv) else {
            bad_uv += 1;
            out.push(t);
            continue;
        };
        subdivide(&t, uv, tg, d, n, &mut out);
    }
    for (count, why) in [(no_uv, "have no texture coordinates"), (bad_uv, "have degenerate texture coordinates")] {
        if count > 0 {
            warnings.push(format!(
                "displacement: {count} triangle(s) of a displaced material {why} and were not displaced"
            ));
        }
    }
    (out, warnings)
}

/// Segments per edge for triangle t: its longest edge over the pixel size at its
/// nearest sampled point (module doc).
fn segments(t: &TriangleInput, camera: &Camera) -> u32 {
    let [a, b, c] = t.v;
    let longest = (b - a).length().max((c - b).length()).max((a - c).length());
    let points = [a, b, c, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5, (a + b + c) / 3.0];
    let depth = points.iter().map(|p| (*p - camera.eye).dot(camera.forward())).fold(f32::INFINITY, f32::min);
    // Behind the camera or at its eye: the finest rate the nearest visible pixel
    // could need is unknown; one pixel at a tenth of the triangle's size suffices.
    let pixel = camera.pixel_size_at(depth.max(0.1 * longest)) * PIXELS_PER_EDGE;
    let n = (longest / pixel).ceil();
    if n.is_finite() { (n as u32).clamp(1, MAX_SEGMENTS) } else { 1 }
}

/// Pushes the n² displaced sub-triangles of t.
fn subdivide(
    t: &TriangleInput,
    uv: [Vec2; 3],
    [dpdu, dpdv]: [Vec3A; 2],
    d: &Displacement,
    n: u32,
    out: &mut Vec<TriangleInput>,
) {
    let ng = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).normalize_or_zero();
    let normals = t.normals.unwrap_or([ng; 3]);
    // One grid step in u and v: the slope of the height is taken over it.
    let step = |k: usize| {
        let e = [uv[1][k] - uv[0][k], uv[2][k] - uv[1][k], uv[0][k] - uv[2][k]];
        (e.iter().fold(0.0f32, |m, x| m.max(x.abs())) / n as f32).max(0.5 / d.map.width.max(d.map.height) as f32)
    };
    let (su, sv) = (step(0), step(1));
    let idx = |i: u32, j: u32| (j * (2 * n + 3 - j) / 2 + i) as usize;
    let mut grid = Vec::with_capacity(((n + 1) * (n + 2) / 2) as usize);
    for j in 0..=n {
        for i in 0..=(n - j) {
            let b = [1.0 - i as f32 / n as f32 - j as f32 / n as f32, i as f32 / n as f32, j as f32 / n as f32];
            let p = t.v[0] * b[0] + t.v[1] * b[1] + t.v[2] * b[2];
            let nb = (normals[0] * b[0] + normals[1] * b[1] + normals[2] * b[2]).normalize_or(ng);
            let q = uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2];
            let slope = Vec2::new(
                (d.height(q + Vec2::new(su, 0.0)) - d.height(q - Vec2::new(su, 0.0))) / (2.0 * su),
                (d.height(q + Vec2::new(0.0, sv)) - d.height(q - Vec2::new(0.0, sv))) / (2.0 * sv),
            );
            let ns = bumped_normal(nb, dpdu, dpdv, slope).normalize_or(nb);
            grid.push((p + nb * d.height(q), ns, q, p, nb));
        }
    }
    debug_assert_eq!(grid.len(), idx(0, n) + 1);
    let mut push = |a: usize, b: usize, c: usize| {
        let (va, vb, vc) = (grid[a], grid[b], grid[c]);
        out.push(TriangleInput {
            v: [va.0, vb.0, vc.0],
            normals: Some([va.1, vb.1, vc.1]),
            uvs: Some([va.2, vb.2, vc.2]),
            material: t.material,
            base: Some(Box::new(BaseSurface { p: [va.3, vb.3, vc.3], n: [va.4, vb.4, vc.4] })),
        });
    };
    for j in 0..n {
        for i in 0..(n - j) {
            push(idx(i, j), idx(i + 1, j), idx(i, j + 1));
            if i + j + 1 < n {
                push(idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floor_displacement(gain: f32) -> Displacement {
        // h = 1 everywhere: the floor rises by `gain`.
        let map = Arc::new(Texture::from_linear(2, 2, vec![Vec3A::ONE; 4]));
        Displacement { map, base: 0.0, gain }
    }

    fn floor() -> TriangleInput {
        TriangleInput {
            v: [Vec3A::new(-1.0, 0.0, 1.0), Vec3A::new(1.0, 0.0, 1.0), Vec3A::new(-1.0, 0.0, -1.0)],
            normals: None,
            uvs: Some([Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)]),
            material: 0,
            base: None,
        }
    }

    fn camera(size: u32) -> Camera {
        Camera::new(Vec3A::new(0.0, 2.0, 3.0), Vec3A::ZERO, Vec3A::Y, 40.0, size, size)
    }

    #[test]
    fn a_constant_height_lifts_the_floor_and_keeps_its_base() {
        let (out, warnings) = displace(vec![floor()], &[Some(&floor_displacement(0.1))], &camera(64), TRIANGLE_BUDGET);
        assert!(warnings.is_empty(), "{warnings:?}");
        assert!(out.len() > 100, "{} triangles", out.len());
        for t in &out {
            let b = t.base.as_ref().unwrap();
            for k in 0..3 {
                assert!((t.v[k].y - 0.1).abs() < 1e-6 && b.p[k].y.abs() < 1e-6);
                assert!((t.v[k] - b.p[k] - Vec3A::Y * 0.1).length() < 1e-5);
                assert!((t.normals.unwrap()[k] - Vec3A::Y).length() < 1e-5);
            }
            // Same winding as the base triangle.
            let n = (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]);
            assert!(n.y > 0.0);
        }
        let area: f32 = out.iter().map(|t| 0.5 * (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).length()).sum();
        assert!((area - 2.0).abs() < 1e-3, "area {area}");
    }

    #[test]
    fn the_rate_follows_the_pixels_and_the_budget_warns() {
        let d = floor_displacement(0.1);
        let m = [Some(&d)];
        let small = displace(vec![floor()], &m, &camera(32), TRIANGLE_BUDGET).0.len();
        let large = displace(vec![floor()], &m, &camera(128), TRIANGLE_BUDGET).0.len();
        assert!(large > 12 * small && large < 20 * small, "{small} → {large}");
        let (out, warnings) = displace(vec![floor()], &m, &camera(128), 1000);
        assert!(out.len() <= 1000, "{}", out.len());
        assert!(warnings.len() == 1 && warnings[0].contains("budget of 1000"), "{warnings:?}");
        let no_uv = TriangleInput { uvs: None, ..floor() };
        let (out, warnings) = displace(vec![no_uv], &m, &camera(32), TRIANGLE_BUDGET);
        assert!(out.len() == 1 && warnings[0].contains("no texture coordinates"), "{warnings:?}");
    }
}
