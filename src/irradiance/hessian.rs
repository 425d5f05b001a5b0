//! The irradiance Hessian from one final gather (Schwarzhaupt, Jensen & Jarosz 2012,
//! "Practical Hessian-based error control for irradiance caching", ACM TOG 31(6)),
//! and the anisotropic validity radii it gives ([`radii`]).
//!
//! The gather's first-ray hit points, on the M × N grid of cells, are joined into
//! triangles between adjacent cells (two per grid quad, wrapping in φ). Each triangle
//! is taken as a planar Lambertian piece of the scene, so its irradiance at y is
//! E_t(y) = L_t · Ω⊥_t(y), with Ω⊥_t the projected solid angle given by Lambert's
//! formula Ω⊥ = ½ Σ_i Θ_i (n · Γ_i) (Θ_i the angle between consecutive vertices seen
//! from y, Γ_i the unit normal of the plane through y and them). The Hessian of E in
//! the tangent plane is H = Σ_t L_t ∂²Ω⊥_t/∂y², evaluated edge by edge by central
//! second differences of the closed form (in f64). Against finite differences of
//! brute-force irradiance (tests/hessian.rs) it is within 15 % under an emitter and
//! converges in a corner as the cells shrink.

use crate::photon::gather::Gather;
use crate::sampling::basis;
use glam::{DVec3, Vec3A};

/// A symmetric 2 × 2 matrix in the tangent frame (t, b) of `sampling::basis(n)`:
/// [[xx, xy], [xy, yy]].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sym2 {
    pub xx: f64,
    pub xy: f64,
    pub yy: f64,
}

/// Eigen-decomposition of a symmetric 2 × 2 matrix: eigenvalues (λ1 ≥ λ2 in absolute
/// value) and the unit eigenvector (cos α, sin α) of λ1; the other is its
/// perpendicular. Closed form: λ = m ± √(d² + xy²), m = (xx + yy)/2, d = (xx − yy)/2,
/// α = ½ atan2(2xy, xx − yy). Robust for zero, equal and negative eigenvalues (equal
/// ones give α = 0, any direction being an eigenvector).
pub fn eigen(h: Sym2) -> ((f64, f64), (f64, f64)) {
    let m = 0.5 * (h.xx + h.yy);
    let d = 0.5 * (h.xx - h.yy);
    let r = d.hypot(h.xy);
    let (l1, l2) = (m + r, m - r);
    let alpha = if r > 0.0 { 0.5 * (2.0 * h.xy).atan2(h.xx - h.yy) } else { 0.0 };
    let (c, s) = (alpha.cos(), alpha.sin());
    // Order by magnitude: the first axis changes fastest.
    if l2.abs() > l1.abs() { ((l2, l1), (-s, c)) } else { ((l1, l2), (c, s)) }
}

/// One directed edge's term of Lambert's formula seen from y (normal n):
/// f_ab(y) = Θ_ab(y) · n·Γ_ab(y), with Θ_ab the angle between a − y and b − y and
/// Γ_ab the unit normal of the plane through y, a and b (oriented by a × b). A
/// triangle's projected solid angle is Ω⊥ = ½ |f_ab + f_bc + f_ca|; reversing an
/// edge negates its term, so the terms of an edge shared by two triangles of a
/// consistently oriented mesh cancel.
#[inline]
fn edge_term(y: DVec3, n: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ua = (a - y).normalize();
    let ub = (b - y).normalize();
    let g = ua.cross(ub);
    let len = g.length();
    if len > 0.0 { ua.dot(ub).clamp(-1.0, 1.0).acos() * n.dot(g) / len } else { 0.0 }
}

/// An edge term's value at y and its tangent-plane Hessian there, by central second
/// differences in f64 on a 7-point stencil (f_xx and f_yy from the axes, then
/// f_xy = (f(+h,+h) + f(−h,−h) − 2f₀)/(2h²) − (f_xx + f_yy)/2); step h a thousandth
/// of the nearer endpoint's distance: truncation O(h²/d²) ≈ 1e-6, rounding
/// ≈ 1e-16/1e-6 relative, both far below the sampling noise.
fn edge_hessian(y: DVec3, n: DVec3, t: DVec3, b: DVec3, e: (DVec3, DVec3)) -> (f64, Sym2) {
    let h = 1e-3 * (e.0 - y).length().min((e.1 - y).length());
    let f = |p: DVec3| edge_term(p, n, e.0, e.1);
    let f0 = f(y);
    let (th, bh) = (t * h, b * h);
    let xx = (f(y + th) - 2.0 * f0 + f(y - th)) / (h * h);
    let yy = (f(y + bh) - 2.0 * f0 + f(y - bh)) / (h * h);
    let xy = (f(y + th + bh) + f(y - th - bh) - 2.0 * f0) / (2.0 * h * h) - 0.5 * (xx + yy);
    (f0, Sym2 { xx, xy, yy })
}

/// Which radiance the triangles carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HessianKind {
    /// The irradiance Hessian: each triangle carries the luminance of its farthest
    /// vertex (the occlusion-aware rule, see [`hessian`]).
    Radiance,
    /// Every triangle radiance 1 and the magnitudes of the triangles' Hessians summed
    /// (no cancellation between them): a Hessian of the geometry alone, for
    /// surroundings too dark for the radiance one to say anything.
    Geometric,
}

/// A vertex of the gather's triangulation: world position, hit distance (∞ on
/// escape), luminance.
#[derive(Clone, Copy)]
struct Vertex {
    p: DVec3,
    d: f64,
    l: f64,
}

/// A triangle of the gather's grid: its vertices as (row, column) and the edge slots
/// of its edges from vertex i to i + 1.
type GridTriangle = ([(usize, usize); 3], [usize; 3]);

/// The tangent-plane Hessian of irradiance at x (normal n) from the gather's cells,
/// in the frame (t, b) = `basis(n)` (Schwarzhaupt, Jensen & Jarosz 2012, §4).
///
/// The first-ray hits of the M × N cells are the vertices of a triangulation of the
/// visible scene (two triangles per quad of adjacent cells, wrapping in φ, closed by a
/// pole vertex and a horizon row so that no artificial boundary is left inside the
/// hemisphere). Each triangle t is a planar piece of constant radiance L_t, so
/// E(y) ≈ Σ_t L_t Ω⊥_t(y) (their eq. 6, with Lambert's formula for Ω⊥) and
/// H_E = Σ_t L_t ∂²Ω⊥_t/∂y² (their eq. 8). Ω⊥_t is the sum of its edges' terms
/// ([`edge_term`]), so each edge's Hessian is evaluated once and shared by its two
/// triangles: where neighbouring triangles carry the same radiance their shared
/// edges cancel exactly, and only the silhouettes and radiance changes remain.
///
/// Occlusion (their §4.2): when x moves, a near occluder slides over what lies
/// behind it, so a triangle that spans an occluding edge is taken to carry the
/// radiance of its farthest vertex, the background that the motion uncovers
/// (Radiance's `back_ambval`). The vertices stay where they were hit, so the
/// triangulation still tiles the scene. A vertex whose ray escaped (no surface, no
/// radiance) is no occluder: it is placed at its triangle's farthest hit distance and
/// the triangle carries the mean luminance of its vertices (escapes counting 0), so
/// the scene's outline is covered partly rather than as a staircase of cells.
pub fn hessian(g: &Gather, x: Vec3A, n: Vec3A, kind: HessianKind) -> Sym2 {
    let (t, b) = basis(n);
    let (xd, nd, td, bd) = (x.as_dvec3(), n.as_dvec3(), t.as_dvec3(), b.as_dvec3());
    let (m, nn) = (g.m, g.n);
    if m == 0 || nn == 0 || g.cells.len() < m * nn {
        return Sym2::default();
    }
    let cell = |j: usize, k: usize| &g.cells[j * nn + k];
    let lum = |l: Vec3A| crate::scene::luminance(l) as f64;
    // The pole vertex above x sits at the mean distance of the first ring, with its
    // mean radiance; the horizon row (M + 1) lays each last-ring direction into the
    // tangent plane at that cell's distance.
    let ring0: Vec<f64> = (0..nn).map(|k| cell(0, k).dist as f64).filter(|d| d.is_finite()).collect();
    let pole_d = if ring0.len() == nn { ring0.iter().sum::<f64>() / nn as f64 } else { f64::INFINITY };
    let pole_l = (0..nn).map(|k| cell(0, k).l).fold(Vec3A::ZERO, |a, l| a + l) / nn as f32;
    let dir_of = |row: usize, k: usize| -> DVec3 {
        if row == 0 {
            return nd;
        }
        let dir = cell((row - 1).min(m - 1), k).dir.as_dvec3();
        if row == m + 1 { (dir - nd * dir.dot(nd)).normalize_or_zero() } else { dir }
    };
    // Vertex ids: 0 the pole, then row r ≥ 1, column k at 1 + (r − 1)·N + k.
    let id = |row: usize, k: usize| if row == 0 { 0 } else { 1 + (row - 1) * nn + k };
    let mut verts = vec![Vertex { p: xd, d: f64::INFINITY, l: 0.0 }; 1 + (m + 1) * nn];
    verts[0] = Vertex { p: xd + nd * pole_d, d: pole_d, l: lum(pole_l) };
    for row in 1..=m + 1 {
        for k in 0..nn {
            let c = cell((row - 1).min(m - 1), k);
            let d = c.dist as f64;
            verts[id(row, k)] = Vertex { p: xd + dir_of(row, k) * d, d, l: lum(c.l) };
        }
    }
    let hit = |v: &Vertex| v.d.is_finite() && v.d > 0.0;
    // Edge terms between hit vertices, stored for the direction lower id → higher
    // id, in slots by the edge's place in the grid: "vertical" from row r to r + 1 in
    // column k (row 0: from the pole), "horizontal" in row r from column k to k + 1,
    // and the quad's diagonal from (r, k) to (r + 1, k + 1).
    let (vert, horiz, diag) = (0, (m + 1) * nn, 2 * (m + 1) * nn);
    let mut edges: Vec<Option<(f64, Sym2)>> = vec![None; (3 * m + 2) * nn];
    let mut out = Sym2::default();
    // Σ of the triangles' edge terms at x: twice the signed projected solid angle
    // they cover, whose sign is the grid's orientation.
    let mut coverage = 0.0;
    let add = |out: &mut Sym2, w: f64, h: Sym2| {
        out.xx += w * h.xx;
        out.xy += w * h.xy;
        out.yy += w * h.yy;
    };
    for row in 0..=m {
        for k in 0..nn {
            let k1 = (k + 1) % nn;
            // Row 0 is a single pole vertex: one triangle per sector there. Each
            // triangle lists its vertices and the slots of its edges (i → i + 1).
            let v_slot = |r: usize, c: usize| vert + r * nn + c;
            let h_slot = |r: usize, c: usize| horiz + (r - 1) * nn + c;
            let d_slot = |r: usize, c: usize| diag + (r - 1) * nn + c;
            let pole = [([(0, 0), (1, k), (1, k1)], [v_slot(0, k), h_slot(1, k), v_slot(0, k1)])];
            let quad = [
                ([(row, k), (row + 1, k), (row + 1, k1)], [v_slot(row, k), h_slot(row + 1, k), d_slot(row.max(1), k)]),
                ([(row, k), (row + 1, k1), (row, k1)], [d_slot(row.max(1), k), v_slot(row, k1), h_slot(row.max(1), k)]),
            ];
            let tris: &[GridTriangle] = if row == 0 { &pole } else { &quad };
            for (tri, slots) in tris {
                let ids = tri.map(|(r, kk)| id(r, kk));
                let vs = ids.map(|i| verts[i]);
                let all_hit = vs.iter().all(hit);
                let d_far = vs.iter().filter(|v| hit(v)).map(|v| v.d).fold(0.0, f64::max);
                if d_far <= 0.0 {
                    continue;
                }
                let radiance = if all_hit {
                    let far = vs.iter().fold(vs[0], |a, v| if v.d > a.d { *v } else { a });
                    far.l
                } else {
                    vs.iter().map(|v| if hit(v) { v.l } else { 0.0 }).sum::<f64>() / 3.0
                };
                let weight = match kind {
                    HessianKind::Radiance => radiance,
                    HessianKind::Geometric => 1.0,
                };
                if weight == 0.0 {
                    continue;
                }
                // The three edge terms (value at x, Hessian), each oriented along the
                // triangle's own vertex order.
                let mut terms = [(0.0, Sym2::default()); 3];
                for e in 0..3 {
                    let (i, j) = (ids[e], ids[(e + 1) % 3]);
                    terms[e] = if all_hit {
                        let (lo, hi) = (i.min(j), i.max(j));
                        let (f0, h) = *edges[slots[e]]
                            .get_or_insert_with(|| edge_hessian(xd, nd, td, bd, (verts[lo].p, verts[hi].p)));
                        let s = if i < j { 1.0 } else { -1.0 };
                        (s * f0, Sym2 { xx: s * h.xx, xy: s * h.xy, yy: s * h.yy })
                    } else {
                        // An escaped vertex goes out to the farthest hit distance along
                        // its own direction (this triangle only, so not shared).
                        let place = |q: usize| {
                            let v = verts[ids[q]];
                            if hit(&v) { v.p } else { xd + dir_of(tri[q].0, tri[q].1) * d_far }
                        };
                        edge_hessian(xd, nd, td, bd, (place(e), place((e + 1) % 3)))
                    };
                }
                // Ω⊥ = ½ |Σ f|. Every triangle lists its vertices in the same
                // rotational order of the (θ, φ) grid, so one sign orients them all
                // (fixed below from the whole hemisphere): a triangle seen edge-on or
                // folded behind its neighbours then counts with its true sign, as
                // the tiling needs, instead of flipping with the stencil.
                let mut ht = Sym2::default();
                for (f0, h) in terms {
                    coverage += f0;
                    add(&mut ht, 0.5, h);
                }
                match kind {
                    HessianKind::Radiance => add(&mut out, weight, ht),
                    HessianKind::Geometric => {
                        // |H| = V |Λ| Vᵀ (its sign does not matter).
                        let ((l1, l2), (c, s)) = eigen(ht);
                        let (a1, a2) = (l1.abs(), l2.abs());
                        out.xx += a1 * c * c + a2 * s * s;
                        out.xy += (a1 - a2) * c * s;
                        out.yy += a1 * s * s + a2 * c * c;
                    }
                }
            }
        }
    }
    if kind == HessianKind::Radiance && coverage < 0.0 {
        out = Sym2 { xx: -out.xx, xy: -out.xy, yy: -out.yy };
    }
    if out.xx.is_finite() && out.xy.is_finite() && out.yy.is_finite() { out } else { Sym2::default() }
}

/// The Hessian strategy's error budget per record, in units of the scene radius s:
/// R_k⁴ · |λ_k| / E = C · s² (see [`radii`]). Set so that at the same K the strategy
/// makes about as many records on the Cornell box as Tabellion–Lamorlette (measured
/// with `icpreview bench`, see the README).
pub const HESSIAN_BUDGET: f64 = 0.25;

/// Anisotropic validity radii from the irradiance Hessian H (frame (t, b)) of a record
/// with irradiance (luminance) e, in a scene of radius `scale` (Schwarzhaupt et al.
/// 2012, §5): extrapolating with the first-order gradients leaves a second-order
/// error ½ Δᵀ H Δ; integrated over an ellipse with semi-axes R_1, R_2 along H's
/// eigenvectors it is (π/8) R_1 R_2 (|λ_1| R_1² + |λ_2| R_2²) at most, and the
/// paper's per-axis balance of a fixed budget ε gives
/// R_k = (ε / |λ_k|)^¼, here with ε = C · s² · e (relative error, scale-free).
/// The major axis is capped at twice the minor (anisotropy 2:1, as Radiance does).
/// Returns (R_major, R_minor, the major axis as (cos α, sin α) in (t, b)); a zero
/// eigenvalue gives an infinite radius, for the pixel clamps to bound.
pub fn radii(h: Sym2, e: f64, scale: f64) -> (f64, f64, (f64, f64)) {
    let ((l1, l2), (c, s)) = eigen(h);
    let budget = HESSIAN_BUDGET * scale * scale * e.max(1e-300);
    let r = |l: f64| if l == 0.0 { f64::INFINITY } else { (budget / l.abs()).powf(0.25) };
    // |λ1| ≥ |λ2|: the first eigenvector is the direction of fastest change, the
    // minor axis; the major one is its perpendicular.
    let minor = r(l1);
    let major = r(l2).min(2.0 * minor);
    (major, minor, (-s, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(h: Sym2) {
        let ((l1, l2), (c, s)) = eigen(h);
        assert!(l1.abs() >= l2.abs());
        assert!(((c * c + s * s) - 1.0).abs() < 1e-12);
        // H v = λ1 v and H v⊥ = λ2 v⊥.
        let hv = (h.xx * c + h.xy * s, h.xy * c + h.yy * s);
        assert!((hv.0 - l1 * c).abs() < 1e-9 && (hv.1 - l1 * s).abs() < 1e-9, "{h:?}");
        let (pc, ps) = (-s, c);
        let hp = (h.xx * pc + h.xy * ps, h.xy * pc + h.yy * ps);
        assert!((hp.0 - l2 * pc).abs() < 1e-9 && (hp.1 - l2 * ps).abs() < 1e-9, "{h:?}");
    }

    #[test]
    fn eigen_decomposition_is_robust_to_degenerate_matrices() {
        for h in [
            Sym2 { xx: 0.0, xy: 0.0, yy: 0.0 },
            Sym2 { xx: 2.0, xy: 0.0, yy: 2.0 },
            Sym2 { xx: -3.0, xy: 0.0, yy: 1.0 },
            Sym2 { xx: 1.0, xy: 5.0, yy: 1.0 },
            Sym2 { xx: -1.0, xy: -2.0, yy: -4.0 },
            Sym2 { xx: 1e-30, xy: 1e-30, yy: 0.0 },
            Sym2 { xx: 0.0, xy: 1.0, yy: 0.0 },
        ] {
            check(h);
        }
        let ((l1, l2), _) = eigen(Sym2 { xx: 1.0, xy: 5.0, yy: 1.0 });
        assert!((l1 - 6.0).abs() < 1e-12 && (l2 + 4.0).abs() < 1e-12);
    }

    #[test]
    fn radii_are_ordered_bounded_and_finite_or_unbounded() {
        let cases = [
            Sym2 { xx: 0.0, xy: 0.0, yy: 0.0 },
            Sym2 { xx: 2.0, xy: 0.0, yy: 2.0 },
            Sym2 { xx: -3.0, xy: 0.0, yy: 1.0 },
            Sym2 { xx: 1.0, xy: 5.0, yy: 1.0 },
            Sym2 { xx: -100.0, xy: 0.0, yy: -1e-3 },
            Sym2 { xx: 1e-30, xy: 1e-30, yy: 0.0 },
        ];
        for h in cases {
            let (major, minor, (c, s)) = radii(h, 2.0, 1.0);
            assert!(!major.is_nan() && !minor.is_nan() && minor > 0.0, "{h:?}");
            assert!(major >= minor && major <= 2.0 * minor, "{h:?}: {major} {minor}");
            assert!(((c * c + s * s) - 1.0).abs() < 1e-12);
            let ((l1, _), (c1, s1)) = eigen(h);
            // The major axis is perpendicular to the fastest change.
            assert!((c * c1 + s * s1).abs() < 1e-12, "{h:?}");
            if l1 != 0.0 {
                assert!((minor.powi(4) * l1.abs() / 2.0 - HESSIAN_BUDGET).abs() < 1e-9 * HESSIAN_BUDGET);
            } else {
                assert!(major.is_infinite() && minor.is_infinite());
            }
        }
        // Scale-free: the same relative Hessian in a scene twice the size (H/4 in
        // the new unit) gives radii twice as large.
        let h = Sym2 { xx: -3.0, xy: 0.5, yy: 1.0 };
        let (a, b, _) = radii(h, 1.0, 1.0);
        let (a2, b2, _) = radii(Sym2 { xx: h.xx / 4.0, xy: h.xy / 4.0, yy: h.yy / 4.0 }, 1.0, 2.0);
        assert!((a2 / a - 2.0).abs() < 1e-12 && (b2 / b - 2.0).abs() < 1e-12);
    }
}
