//! The irradiance Hessian from one final gather (Schwarzhaupt, Jensen & Jarosz 2012,
//! "Practical Hessian-based error control for irradiance caching"): the ground work
//! of Hessian-based record radii. Not used by the cache yet: against finite
//! differences it is within 6 % under an emitter and 28 % in a corner at 16k rays
//! (converging as the cells shrink).
//!
//! The gather's first-ray hit points, on the M × N grid of cells, are joined into
//! triangles between adjacent cells (two per grid quad, wrapping in φ). Each triangle
//! is taken as a planar Lambertian piece of the scene, so its irradiance at y is
//! E_t(y) = L_t · Ω⊥_t(y), with Ω⊥_t the projected solid angle given by Lambert's
//! formula Ω⊥ = ½ Σ_i Θ_i (n · Γ_i) (Θ_i the angle between consecutive vertices seen
//! from y, Γ_i the unit normal of the plane through y and them). The Hessian of E in
//! the tangent plane is H = Σ_t L_t ∂²Ω⊥_t/∂y², evaluated here by central second
//! differences of the closed form (in f64, steps a small fraction of the nearest
//! vertex distance: the truncation error is O(h²/d²)).
//!
//! Triangles take the mean radiance of their vertices; a vertex whose ray escaped
//! sits at the triangle's farthest distance with radiance 0, so the scene's
//! silhouette is covered partly, not as a staircase (whose edges do not cancel:
//! twice the error in a corner). Occlusion handling (the paper's §4.2) is still to
//! come: moving a triangle's vertices out to its farthest distance breaks the tiling
//! of continuous surfaces, whose triangles' large second derivatives then stop
//! cancelling (18× off beside a wall).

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

/// Lambert's projected solid angle of the triangle (a, b, c) seen from y with unit
/// normal n (all vertices above the tangent plane).
fn projected_solid_angle(y: DVec3, n: DVec3, v: [DVec3; 3]) -> f64 {
    let mut sum = 0.0;
    for i in 0..3 {
        let a = (v[i] - y).normalize();
        let b = (v[(i + 1) % 3] - y).normalize();
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        let g = a.cross(b);
        let len = g.length();
        if len > 0.0 {
            sum += theta * n.dot(g / len);
        }
    }
    0.5 * sum.abs()
}

/// Second derivatives of f(y) over the tangent plane (t, b) by central differences.
fn fd_hessian(f: impl Fn(DVec3) -> f64, y: DVec3, t: DVec3, b: DVec3, h: f64) -> Sym2 {
    let f0 = f(y);
    let xx = (f(y + t * h) - 2.0 * f0 + f(y - t * h)) / (h * h);
    let yy = (f(y + b * h) - 2.0 * f0 + f(y - b * h)) / (h * h);
    let xy = (f(y + (t + b) * h) - f(y + (t - b) * h) - f(y - (t - b) * h) + f(y - (t + b) * h)) / (4.0 * h * h);
    Sym2 { xx, xy, yy }
}

/// Which radiance the triangles carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HessianKind {
    /// Each triangle the mean luminance of its vertices: the irradiance Hessian.
    Radiance,
    /// Every triangle radiance 1 and the magnitudes of the triangles' Hessians summed
    /// (no cancellation between them): a Hessian of the geometry alone, for
    /// surroundings too dark for the radiance one to say anything.
    Geometric,
}

/// The tangent-plane Hessian at x (normal n) from the gather's cells, in the frame
/// (t, b) = `basis(n)`. Radiance: per channel summed as luminance.
pub fn hessian(g: &Gather, x: Vec3A, n: Vec3A, kind: HessianKind) -> Sym2 {
    let (t, b) = basis(n);
    let (xd, nd, td, bd) = (x.as_dvec3(), n.as_dvec3(), t.as_dvec3(), b.as_dvec3());
    let (m, nn) = (g.m, g.n);
    // The vertices: the first-ray hit of each cell (rows 1..=M), closed by a pole
    // vertex above x (row 0, at the mean distance of the first ring) and a horizon
    // row (M + 1: each last-ring direction laid into the tangent plane at its
    // distance), so that the triangles tile the whole hemisphere and no artificial
    // boundary (whose edges carry large second derivatives) is left inside it.
    let cell = |j: usize, k: usize| &g.cells[j * nn + k];
    let ring0: Vec<f64> = (0..nn).map(|k| cell(0, k).dist as f64).filter(|d| d.is_finite()).collect();
    let pole_d = if ring0.len() == nn { ring0.iter().sum::<f64>() / nn as f64 } else { f64::INFINITY };
    let pole_l = (0..nn).map(|k| cell(0, k).l).fold(Vec3A::ZERO, |a, l| a + l) / nn as f32;
    // (position, distance, radiance) of vertex (row, k).
    let vertex = |row: usize, k: usize| -> (DVec3, f64, Vec3A) {
        if row == 0 {
            return (xd + nd * pole_d, pole_d, pole_l);
        }
        let c = cell((row - 1).min(m - 1), k);
        let d = c.dist as f64;
        let mut dir = c.dir.as_dvec3();
        if row == m + 1 {
            dir = (dir - nd * dir.dot(nd)).normalize_or_zero();
        }
        (xd + dir * d, d, c.l)
    };
    let mut out = Sym2::default();
    for row in 0..=m {
        for k in 0..nn {
            let k1 = (k + 1) % nn;
            // Row 0 is a single pole vertex: one triangle per sector there.
            let tris: &[[(usize, usize); 3]] = if row == 0 {
                &[[(0, 0), (1, k), (1, k1)]]
            } else {
                &[[(row, k), (row + 1, k), (row + 1, k1)], [(row, k), (row + 1, k1), (row, k1)]]
            };
            for tri in tris {
                let mut vs = tri.map(|(r, kk)| vertex(r, kk));
                // An escaped vertex (no hit: radiance 0) is placed at the triangle's
                // farthest finite distance, so triangles across the silhouette of
                // the scene count partly, as their mean radiance says, instead of
                // leaving a staircase boundary whose edges do not cancel.
                let d_fin = vs.iter().map(|v| v.1).filter(|d| d.is_finite() && *d > 0.0).fold(0.0, f64::max);
                if d_fin <= 0.0 {
                    continue;
                }
                for (v, &(r, kk)) in vs.iter_mut().zip(tri.iter()) {
                    if !v.1.is_finite() || v.1 <= 0.0 {
                        let c = cell(r.saturating_sub(1).min(m - 1), kk);
                        let mut dir = if r == 0 { nd } else { c.dir.as_dvec3() };
                        if r == m + 1 {
                            dir = (dir - nd * dir.dot(nd)).normalize_or_zero();
                        }
                        *v = (xd + dir * d_fin, d_fin, Vec3A::ZERO);
                    }
                }
                let weight = match kind {
                    HessianKind::Radiance => vs.iter().map(|v| crate::scene::luminance(v.2) as f64).sum::<f64>() / 3.0,
                    HessianKind::Geometric => 1.0,
                };
                if weight == 0.0 {
                    continue;
                }
                let d_near = vs.iter().map(|v| v.1).fold(f64::INFINITY, f64::min);
                let pts = vs.map(|v| v.0);
                let h = 1e-3 * d_near;
                let ht = fd_hessian(|p| projected_solid_angle(p, nd, pts), xd, td, bd, h);
                match kind {
                    HessianKind::Radiance => {
                        out.xx += weight * ht.xx;
                        out.xy += weight * ht.xy;
                        out.yy += weight * ht.yy;
                    }
                    HessianKind::Geometric => {
                        // |H| = V |Λ| Vᵀ.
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
    out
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
}
