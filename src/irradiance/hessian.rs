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
//! the tangent plane is H = Σ_t L_t ∂²Ω⊥_t/∂y², evaluated edge by edge, exactly to
//! rounding, by second-order forward-mode differentiation of the closed form in f64
//! ([`edge_hessian`]), each edge once with its two triangles' radiance difference as
//! its weight, and not at all where that is zero ([`hessian`]). `tests/hessian.rs`
//! holds it against finite differences of brute-force irradiance under an emitter
//! and in a corner, where it converges as the cells shrink.
//!
//! The closed form rather than central differences on a 7-point stencil per edge:
//! it is exact to rounding, where the stencil carries a truncation error of
//! O((h/ℓ)²) (h the step, ℓ the edge's distance from y), and it costs less, so a
//! Hessian record costs little more than a Tabellion–Lamorlette one, whose gather
//! it shares (`docs/defaults.md#hessian`).
//!
//! One concept over about 750 lines (half of them its tests against finite
//! differences): the Hessian of one gather and the radii it gives.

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
#[cfg_attr(not(test), expect(dead_code, reason = "the definition the exact Hessian is tested against"))]
fn edge_term(y: DVec3, n: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ua = (a - y).normalize();
    let ub = (b - y).normalize();
    let g = ua.cross(ub);
    let len = g.length();
    if len > 0.0 { ua.dot(ub).clamp(-1.0, 1.0).acos() * n.dot(g) / len } else { 0.0 }
}

/// The tangent frame at the point y whose Hessian is wanted: its unit normal n and
/// the tangents t, b of `basis(n)`, made orthonormal in f64 (the f32 ones are to
/// ~1e-7), with t × b = n as `basis` has it. Positions relative to y are taken in
/// its coordinates (t, b, n) ("local"), in which y moves by δ = (u, v, 0).
#[derive(Clone, Copy, Debug)]
struct Frame {
    n: DVec3,
    t: DVec3,
    b: DVec3,
}

impl Frame {
    fn new(n: Vec3A) -> Self {
        let nd = n.as_dvec3().normalize();
        let t = basis(n).0.as_dvec3();
        let t = (t - nd * nd.dot(t)).normalize();
        Self { n: nd, t, b: nd.cross(t) }
    }

    /// A world-space vector in local coordinates.
    fn local(&self, v: DVec3) -> DVec3 {
        DVec3::new(v.dot(self.t), v.dot(self.b), v.dot(self.n))
    }
}

/// A second-order jet: the value, gradient (∂u, ∂v) and Hessian of a function at
/// (u, v) = 0 in the coordinates of y + u·t + v·b (forward-mode automatic
/// differentiation to second order: each operation carries its result's first and
/// second derivatives by the chain rule, so the result is exact to rounding).
#[derive(Clone, Copy, Debug)]
struct Jet {
    v: f64,
    d: [f64; 2],
    h: Sym2,
}

impl Jet {
    /// φ(a) from φ, φ′ and φ″ at a's value: ∇φ(a) = φ′ ∇a, Hφ(a) = φ′ H_a + φ″ ∇a ∇aᵀ.
    fn map(self, f0: f64, f1: f64, f2: f64) -> Jet {
        let ([x, y], h) = (self.d, self.h);
        let hess = Sym2 { xx: f1 * h.xx + f2 * x * x, xy: f1 * h.xy + f2 * x * y, yy: f1 * h.yy + f2 * y * y };
        Jet { v: f0, d: [f1 * x, f1 * y], h: hess }
    }

    /// √a and 1/√a, from one square root and one division (i = a^-½):
    /// (√a)′ = i/2, (√a)″ = −i³/4; (a^-½)′ = −i³/2, (a^-½)″ = 3i⁵/4.
    fn sqrt_rsqrt(self) -> (Jet, Jet) {
        let r = self.v.sqrt();
        let i = 1.0 / r;
        let i3 = i * i * i;
        (self.map(r, 0.5 * i, -0.25 * i3), self.map(i, -0.5 * i3, 0.75 * i3 * i * i))
    }

    /// a·b: ∇ = a∇b + b∇a, H = a H_b + b H_a + ∇a∇bᵀ + ∇b∇aᵀ.
    fn mul(self, o: Jet) -> Jet {
        let ([ax, ay], [bx, by]) = (self.d, o.d);
        let (a, b) = (self.v, o.v);
        let h = Sym2 {
            xx: a * o.h.xx + b * self.h.xx + 2.0 * ax * bx,
            xy: a * o.h.xy + b * self.h.xy + ax * by + ay * bx,
            yy: a * o.h.yy + b * self.h.yy + 2.0 * ay * by,
        };
        Jet { v: a * b, d: [a * bx + b * ax, a * by + b * ay], h }
    }

    /// θ = atan2(Y, X) of two jets, with ρ² = X² + Y²: θ_Y = X/ρ², θ_X = −Y/ρ²,
    /// θ_YY = −2XY/ρ⁴ = −θ_XX, θ_XY = (Y² − X²)/ρ⁴; then
    /// H = θ_Y H_Y + θ_X H_X + θ_YY (∇Y∇Yᵀ − ∇X∇Xᵀ) + θ_XY (∇X∇Yᵀ + ∇Y∇Xᵀ).
    fn atan2(y: Jet, x: Jet) -> Jet {
        let (y0, x0) = (y.v, x.v);
        let r2 = 1.0 / (x0 * x0 + y0 * y0);
        let (ty, tx) = (x0 * r2, -y0 * r2);
        let (tyy, txy) = (-2.0 * x0 * y0 * r2 * r2, (y0 - x0) * (y0 + x0) * r2 * r2);
        let ([yu, yv], [xu, xv]) = (y.d, x.d);
        let h = Sym2 {
            xx: ty * y.h.xx + tx * x.h.xx + tyy * (yu * yu - xu * xu) + 2.0 * txy * xu * yu,
            xy: ty * y.h.xy + tx * x.h.xy + tyy * (yu * yv - xu * xv) + txy * (xu * yv + xv * yu),
            yy: ty * y.h.yy + tx * x.h.yy + tyy * (yv * yv - xv * xv) + 2.0 * txy * xv * yv,
        };
        Jet { v: y0.atan2(x0), d: [ty * yu + tx * xu, ty * yv + tx * xv], h }
    }
}

/// An edge term's value at y and its exact tangent-plane Hessian there, from the
/// edge's endpoints p = a − y and q = b − y in local coordinates (see [`Frame`]).
///
/// With e = q − p, the term f = Θ · n·Γ (see [`edge_term`]) is written in three
/// quantities that are polynomials in the displacement δ = (u, v, 0) of y:
/// - c = p × q (Γ = c/|c|) is linear: c(y + δ) = (p − δ) × (q − δ) = c + e × δ, with
///   c_u = e × t = (0, e_n, −e_b) and c_v = e × b = (−e_n, 0, e_t);
/// - S = c·c is therefore quadratic: ∇S = 2 (c·c_u, c·c_v) = 2 (c_b e_n − c_n e_b,
///   c_n e_t − c_t e_n), H_S = 2 [[e_b² + e_n², −e_t e_b], [−e_t e_b, e_t² + e_n²]];
/// - w = p·q is quadratic: w(y + δ) = w − δ·(p + q) + δ·δ, so ∇w = −(p_t + q_t,
///   p_b + q_b) and H_w = 2 I;
/// - n·c = c_n is linear, with gradient (−e_b, e_t).
///
/// Since |c| = |p||q| sin Θ and w = |p||q| cos Θ, Θ = atan2(√S, w) (no acos, whose
/// slope is infinite at Θ = 0 and π), and f = atan2(√S, w) · (n·c) / √S. The exact
/// jets of S, w and n·c are carried through √, 1/√, atan2 and products by
/// [`Jet`], so the Hessian is exact up to rounding (Lambert's per-edge form as in
/// Arvo 1994, "The irradiance Jacobian for partially occluded polyhedral sources";
/// the sum of edge Hessians as in Schwarzhaupt, Jensen & Jarosz 2012, §4). It
/// replaces central second differences of `edge_term` on a 7-point stencil (see the
/// tests). An edge whose line passes within rounding of y (sin Θ = |c|/(|p||q|) <
/// 1e-12, where c, computed to ε |p||q|, would have lost its direction) contributes
/// nothing, as in [`edge_term`].
fn edge_hessian(p: DVec3, q: DVec3) -> (f64, Sym2) {
    let (c, e) = (p.cross(q), q - p);
    let s2 = Jet {
        v: c.dot(c),
        d: [2.0 * (c.y * e.z - c.z * e.y), 2.0 * (c.z * e.x - c.x * e.z)],
        h: Sym2 { xx: 2.0 * (e.y * e.y + e.z * e.z), xy: -2.0 * e.x * e.y, yy: 2.0 * (e.x * e.x + e.z * e.z) },
    };
    if !(s2.v > 1e-24 * p.length_squared() * q.length_squared()) {
        return (0.0, Sym2::default());
    }
    let w = Jet { v: p.dot(q), d: [-(p.x + q.x), -(p.y + q.y)], h: Sym2 { xx: 2.0, xy: 0.0, yy: 2.0 } };
    let nc = Jet { v: c.z, d: [-e.y, e.x], h: Sym2::default() };
    let (s, s_inv) = s2.sqrt_rsqrt();
    let f = Jet::atan2(s, w).mul(nc.mul(s_inv));
    (f.v, f.h)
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

/// A vertex of the gather's triangulation: its position relative to x and its
/// direction from x (to place an escaped vertex), both in local coordinates, hit
/// distance (∞ on escape), whether it is a hit (finite positive distance), luminance.
#[derive(Clone, Copy)]
struct Vertex {
    p: DVec3,
    d: f64,
    hit: bool,
    l: f64,
    dir: DVec3,
}

impl Vertex {
    fn new(dir: DVec3, d: f64, l: f64) -> Self {
        Vertex { p: dir * d, d, hit: d.is_finite() && d > 0.0, l, dir }
    }
}

/// The gather's first hits as the vertices of a triangulation around x: vertex 0 is
/// a pole above x, row r ≥ 1, column k is vertex 1 + (r − 1)·N + k (rows 1..=M the
/// cells, row M + 1 the horizon).
struct Mesh {
    fr: Frame,
    m: usize,
    n: usize,
    verts: Vec<Vertex>,
}

/// One triangle of the [`Mesh`]: its vertex ids and, for its edge from vertex i to
/// i + 1, the slot of that edge in the grid (shared with the neighbour across it).
#[derive(Clone, Copy)]
struct Triangle {
    ids: [usize; 3],
    slots: [usize; 3],
}

impl Mesh {
    /// The pole vertex above x sits at the mean distance of the first ring, with its
    /// mean radiance; the horizon row (M + 1) lays each last-ring direction into the
    /// tangent plane at that cell's distance. None for an empty gather.
    fn new(g: &Gather, fr: Frame) -> Option<Mesh> {
        let (m, nn) = (g.m, g.n);
        if m == 0 || nn == 0 || g.cells.len() < m * nn {
            return None;
        }
        let lum = |l: Vec3A| crate::scene::luminance(l) as f64;
        let ring0 = &g.cells[..nn];
        let all_hit = ring0.iter().all(|c| c.dist.is_finite());
        let pole_d = if all_hit { ring0.iter().map(|c| c.dist as f64).sum::<f64>() / nn as f64 } else { f64::INFINITY };
        let pole_l = ring0.iter().fold(Vec3A::ZERO, |a, c| a + c.l) / nn as f32;
        let mut verts = Vec::with_capacity(1 + (m + 1) * nn);
        verts.push(Vertex::new(DVec3::Z, pole_d, lum(pole_l)));
        for row in 1..=m + 1 {
            for c in &g.cells[(row - 1).min(m - 1) * nn..][..nn] {
                let mut dir = fr.local(c.dir.as_dvec3());
                if row == m + 1 {
                    dir = DVec3::new(dir.x, dir.y, 0.0).normalize_or_zero();
                }
                verts.push(Vertex::new(dir, c.dist as f64, lum(c.l)));
            }
        }
        Some(Mesh { fr, m, n: nn, verts })
    }

    /// Edge slots: "vertical" from row r to r + 1 in column k (row 0: from the pole),
    /// "horizontal" in row r from column k to k + 1, and the quad's diagonal from
    /// (r, k) to (r + 1, k + 1).
    fn slots(&self) -> usize {
        (3 * self.m + 2) * self.n
    }

    /// Calls `visit` with every triangle: one per sector at the pole, two per quad of
    /// adjacent cells below it, all listing their vertices in the same rotational
    /// order of the (θ, φ) grid.
    fn triangles(&self, mut visit: impl FnMut(Triangle)) {
        let (m, nn) = (self.m, self.n);
        let id = |row: usize, k: usize| if row == 0 { 0 } else { 1 + (row - 1) * nn + k };
        let (horiz, diag) = ((m + 1) * nn, 2 * (m + 1) * nn);
        let v_slot = |r: usize, c: usize| r * nn + c;
        let h_slot = |r: usize, c: usize| horiz + (r - 1) * nn + c;
        let d_slot = |r: usize, c: usize| diag + (r - 1) * nn + c;
        for k in 0..nn {
            let k1 = (k + 1) % nn;
            visit(Triangle { ids: [0, id(1, k), id(1, k1)], slots: [v_slot(0, k), h_slot(1, k), v_slot(0, k1)] });
        }
        for row in 1..=m {
            for k in 0..nn {
                let k1 = (k + 1) % nn;
                let (a, b, c, d) = (id(row, k), id(row + 1, k), id(row + 1, k1), id(row, k1));
                let slots = [v_slot(row, k), h_slot(row + 1, k), d_slot(row, k)];
                visit(Triangle { ids: [a, b, c], slots });
                visit(Triangle { ids: [a, c, d], slots: [d_slot(row, k), v_slot(row, k1), h_slot(row, k)] });
            }
        }
    }

    /// The radiance a triangle carries and the farthest hit distance among its
    /// vertices (see [`hessian`]); None if none of its vertices is a hit.
    fn radiance(&self, t: &Triangle) -> Option<(f64, f64)> {
        let vs = t.ids.map(|i| &self.verts[i]);
        let d_far = vs.iter().filter(|v| v.hit).map(|v| v.d).fold(0.0, f64::max);
        if d_far <= 0.0 {
            return None;
        }
        let l = if vs.iter().all(|v| v.hit) {
            vs.iter().fold(vs[0], |a, v| if v.d > a.d { v } else { a }).l
        } else {
            vs.iter().map(|v| if v.hit { v.l } else { 0.0 }).sum::<f64>() / 3.0
        };
        Some((l, d_far))
    }

    /// Vertex `i`'s position (local), an escaped one placed at distance `d_far`.
    fn placed(&self, i: usize, d_far: f64) -> DVec3 {
        let v = &self.verts[i];
        if v.hit { v.p } else { v.dir * d_far }
    }
}

/// Edge term sums: the weight ½ Σ ±L_t and the signed count Σ ±1 of the triangles
/// that take an edge (+ along lower id → higher id), and its endpoints.
#[derive(Clone, Copy, Default)]
struct EdgeSum {
    w: f64,
    k: f64,
    ends: (usize, usize),
}

/// The tangent-plane Hessian of irradiance at x (normal n) from the gather's cells,
/// in the frame (t, b) = `basis(n)` (Schwarzhaupt, Jensen & Jarosz 2012, §4). The
/// cells hold directions and distances from x, so x itself is not read.
///
/// The first-ray hits of the M × N cells are the vertices of a triangulation of the
/// visible scene (two triangles per quad of adjacent cells, wrapping in φ, closed by a
/// pole vertex and a horizon row so that no artificial boundary is left inside the
/// hemisphere). Each triangle t is a planar piece of constant radiance L_t, so
/// E(y) ≈ Σ_t L_t Ω⊥_t(y) (their eq. 6, with Lambert's formula for Ω⊥) and
/// H_E = Σ_t L_t ∂²Ω⊥_t/∂y² (their eq. 8). Ω⊥_t is the sum of its edges' terms
/// ([`edge_term`]), and an edge shared by two triangles enters them with opposite
/// signs, so H_E = Σ_e ½ (L_t − L_t′) H_e over the edges e between triangles t and
/// t′ (in t's direction): each edge is evaluated once, with the difference of its
/// triangles' radiances as its weight, and not at all where they carry the same
/// radiance (their terms cancel exactly); only silhouettes and radiance changes remain.
///
/// Occlusion (their §4.2): when x moves, a near occluder slides over what lies
/// behind it, so a triangle that spans an occluding edge is taken to carry the
/// radiance of its farthest vertex, the background that the motion uncovers
/// (Radiance's `back_ambval`). The vertices stay where they were hit, so the
/// triangulation still tiles the scene. A vertex whose ray escaped (no surface, no
/// radiance) is no occluder: it is placed at its triangle's farthest hit distance and
/// the triangle carries the mean luminance of its vertices (escapes counting 0), so
/// the scene's outline is covered partly rather than as a staircase of cells.
pub fn hessian(g: &Gather, _x: Vec3A, n: Vec3A, kind: HessianKind) -> Sym2 {
    hessian_with(g, n, kind, |_, (p, q)| edge_hessian(p, q))
}

/// [`hessian`] with the edge Hessians from `edge_hessian`, given the frame and the
/// edge's endpoints in local coordinates (the tests compare the exact one with
/// central differences).
fn hessian_with(
    g: &Gather,
    n: Vec3A,
    kind: HessianKind,
    edge_hessian: impl Fn(&Frame, (DVec3, DVec3)) -> (f64, Sym2),
) -> Sym2 {
    let fr = Frame::new(n);
    let Some(mesh) = Mesh::new(g, fr) else {
        return Sym2::default();
    };
    let out = match kind {
        HessianKind::Radiance => radiance_hessian(&mesh, edge_hessian),
        HessianKind::Geometric => geometric_hessian(&mesh, edge_hessian),
    };
    if out.xx.is_finite() && out.xy.is_finite() && out.yy.is_finite() { out } else { Sym2::default() }
}

fn add(out: &mut Sym2, w: f64, h: Sym2) {
    out.xx += w * h.xx;
    out.xy += w * h.xy;
    out.yy += w * h.yy;
}

/// H_E = Σ_e w_e H_e with w_e = ½ Σ ±L_t over the triangles on either side of e
/// (see [`hessian`]). Edges between hit vertices are shared by the grid's slots;
/// an edge to an escaped vertex, placed per triangle, is its triangle's own.
///
/// Σ of the triangles' edge terms at x is twice the signed projected solid angle
/// they cover, whose sign is the grid's orientation: every triangle lists its
/// vertices in the same rotational order, so one sign, fixed from the whole
/// hemisphere, orients them all (a triangle seen edge-on or folded behind its
/// neighbours then counts with its true sign, as the tiling needs).
fn radiance_hessian(mesh: &Mesh, edge_hessian: impl Fn(&Frame, (DVec3, DVec3)) -> (f64, Sym2)) -> Sym2 {
    let mut sums = vec![EdgeSum::default(); mesh.slots()];
    let (mut out, mut coverage) = (Sym2::default(), 0.0);
    mesh.triangles(|t| {
        let Some((l, d_far)) = mesh.radiance(&t) else { return };
        if l == 0.0 {
            return;
        }
        for e in 0..3 {
            let (i, j) = (t.ids[e], t.ids[(e + 1) % 3]);
            if mesh.verts[i].hit && mesh.verts[j].hit {
                let s = if i < j { 1.0 } else { -1.0 };
                let sum = &mut sums[t.slots[e]];
                (sum.w, sum.k, sum.ends) = (sum.w + 0.5 * s * l, sum.k + s, (i.min(j), i.max(j)));
            } else {
                let (f0, h) = edge_hessian(&mesh.fr, (mesh.placed(i, d_far), mesh.placed(j, d_far)));
                coverage += f0;
                add(&mut out, 0.5 * l, h);
            }
        }
    });
    for sum in sums.iter().filter(|s| s.w != 0.0 || s.k != 0.0) {
        let (f0, h) = edge_hessian(&mesh.fr, (mesh.verts[sum.ends.0].p, mesh.verts[sum.ends.1].p));
        coverage += sum.k * f0;
        add(&mut out, sum.w, h);
    }
    if coverage < 0.0 { Sym2 { xx: -out.xx, xy: -out.xy, yy: -out.yy } } else { out }
}

/// Every triangle with a hit weighs 1 and its Hessian's magnitude |H_t| = V |Λ| Vᵀ
/// is summed (its sign does not matter); shared edges are evaluated once.
fn geometric_hessian(mesh: &Mesh, edge_hessian: impl Fn(&Frame, (DVec3, DVec3)) -> (f64, Sym2)) -> Sym2 {
    let mut edges: Vec<Option<Sym2>> = vec![None; mesh.slots()];
    let mut out = Sym2::default();
    mesh.triangles(|t| {
        let Some((_, d_far)) = mesh.radiance(&t) else { return };
        let mut ht = Sym2::default();
        for e in 0..3 {
            let (i, j) = (t.ids[e], t.ids[(e + 1) % 3]);
            let h = if mesh.verts[i].hit && mesh.verts[j].hit {
                let (lo, hi) = (i.min(j), i.max(j));
                let s = if i < j { 1.0 } else { -1.0 };
                let h = *edges[t.slots[e]]
                    .get_or_insert_with(|| edge_hessian(&mesh.fr, (mesh.verts[lo].p, mesh.verts[hi].p)).1);
                Sym2 { xx: s * h.xx, xy: s * h.xy, yy: s * h.yy }
            } else {
                edge_hessian(&mesh.fr, (mesh.placed(i, d_far), mesh.placed(j, d_far))).1
            };
            add(&mut ht, 0.5, h);
        }
        let ((l1, l2), (c, s)) = eigen(ht);
        let (a1, a2) = (l1.abs(), l2.abs());
        add(&mut out, 1.0, Sym2 { xx: a1 * c * c + a2 * s * s, xy: (a1 - a2) * c * s, yy: a1 * s * s + a2 * c * c });
    });
    out
}

/// The Hessian strategy's error budget per record, in units of the scene radius s:
/// R_k⁴ · |λ_k| / E = C · s² (see [`radii`]). Set so that at the same K the strategy
/// makes about as many records on the Cornell box as Tabellion–Lamorlette, so the
/// two compare at equal K (`docs/defaults.md#hessian-budget`).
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

    /// The edge Hessian this module used before the exact one: central second
    /// differences of [`edge_term`] in f64 on a 7-point stencil (f_xx and f_yy from
    /// the axes, then f_xy = (f(+h,+h) + f(−h,−h) − 2f₀)/(2h²) − (f_xx + f_yy)/2),
    /// step h a thousandth of the nearer endpoint's distance.
    fn edge_hessian_numerical(fr: &Frame, y: DVec3, e: (DVec3, DVec3)) -> (f64, Sym2) {
        edge_hessian_step(fr, y, e, 1e-3 * e.0.length().min(e.1.length()))
    }

    /// Where the random edges' stencils put y: a point off the origin, so that
    /// their coordinates carry rounding as a scene's do.
    const Y: DVec3 = DVec3::new(0.3, -0.7, 0.5);

    /// A local position p relative to y in world space.
    fn world(fr: &Frame, y: DVec3, p: DVec3) -> DVec3 {
        y + fr.t * p.x + fr.b * p.y + fr.n * p.z
    }

    /// The same stencil with step h, on the edge term `f`.
    fn stencil(fr: &Frame, y: DVec3, f: impl Fn(DVec3) -> f64, h: f64) -> (f64, Sym2) {
        let f0 = f(y);
        let (th, bh) = (fr.t * h, fr.b * h);
        let xx = (f(y + th) - 2.0 * f0 + f(y - th)) / (h * h);
        let yy = (f(y + bh) - 2.0 * f0 + f(y - bh)) / (h * h);
        let xy = (f(y + th + bh) + f(y - th - bh) - 2.0 * f0) / (2.0 * h * h) - 0.5 * (xx + yy);
        (f0, Sym2 { xx, xy, yy })
    }

    /// The stencil on [`edge_term`], for endpoints in local coordinates.
    fn edge_hessian_step(fr: &Frame, y: DVec3, e: (DVec3, DVec3), h: f64) -> (f64, Sym2) {
        let (a, b) = (world(fr, y, e.0), world(fr, y, e.1));
        stencil(fr, y, |y| edge_term(y, fr.n, a, b), h)
    }

    /// The stencil at steps h and h/2 combined by Richardson extrapolation,
    /// (4 H(h/2) − H(h))/3, which cancels the h² term of the truncation error and
    /// leaves O(h⁴): a reference two orders finer than the stencil at the same
    /// rounding error. Its edge term takes Θ = atan2(|p × q|, p·q), whose rounding is
    /// relative to Θ, where acos's is ε/sin Θ absolute (amplified by 1/h² in a second
    /// difference: at Θ ≈ 1e-3 and h = 1e-6, an error of 0.1 in an O(1) Hessian).
    fn edge_hessian_richardson(fr: &Frame, y: DVec3, e: (DVec3, DVec3), h: f64) -> (f64, Sym2) {
        let (a, b) = (world(fr, y, e.0), world(fr, y, e.1));
        let f = |y: DVec3| {
            let c = (a - y).cross(b - y);
            let s = c.length();
            if s > 0.0 { s.atan2((a - y).dot(b - y)) * fr.n.dot(c) / s } else { 0.0 }
        };
        let ((f0, a), (_, b)) = (stencil(fr, y, f, h), stencil(fr, y, f, 0.5 * h));
        let r = |a: f64, b: f64| (4.0 * b - a) / 3.0;
        (f0, Sym2 { xx: r(a.xx, b.xx), xy: r(a.xy, b.xy), yy: r(a.yy, b.yy) })
    }

    /// ‖a − b‖ / ‖b‖, Frobenius norms of the symmetric matrices.
    fn rel(a: Sym2, b: Sym2) -> f64 {
        let norm = |h: Sym2| (h.xx * h.xx + 2.0 * h.xy * h.xy + h.yy * h.yy).sqrt();
        norm(Sym2 { xx: a.xx - b.xx, xy: a.xy - b.xy, yy: a.yy - b.yy }) / norm(b)
    }

    fn finite(h: Sym2) -> bool {
        h.xx.is_finite() && h.xy.is_finite() && h.yy.is_finite()
    }

    /// A random unit vector.
    fn unit(rng: &mut crate::sampling::Rng) -> DVec3 {
        let (z, phi) = (2.0 * rng.uniform() as f64 - 1.0, std::f64::consts::TAU * rng.uniform() as f64);
        let r = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// A frame with a random normal (its tangents from `basis`).
    fn random_frame(rng: &mut crate::sampling::Rng) -> Frame {
        Frame::new(unit(rng).as_vec3a())
    }

    /// The frame is `basis(n)`'s (to its f32 rounding), orthonormal and right-handed.
    #[test]
    fn frame_is_the_basis_made_orthonormal() {
        let mut rng = crate::sampling::Rng::from_seed(13);
        for _ in 0..1000 {
            let n = unit(&mut rng).as_vec3a();
            let (fr, (t, b)) = (Frame::new(n), basis(n));
            assert!((fr.t - t.as_dvec3()).length() < 1e-6 && (fr.b - b.as_dvec3()).length() < 1e-6, "{n}");
            assert!((fr.t.cross(fr.b) - fr.n).length() < 1e-15 && fr.t.dot(fr.n).abs() < 1e-15, "{n}");
        }
    }

    /// Well-conditioned edges: endpoints 0.5 to 2 away, the edge's line ℓ ≥ 0.3 d
    /// from y (d the nearer endpoint's distance). f's derivatives grow as f⁽ᵏ⁾ ~ k! f/ℓᵏ,
    /// so the stencil's truncation error, h² f⁗/12 against f″, is about (h/ℓ)² ≤
    /// (1e-3/0.3)² ≈ 1.1e-5 with h = 1e-3 d, twice that in f_xy (its diagonal step is
    /// √2 h); rounding, ε f/h² against f/ℓ², is ε (ℓ/h)² ≈ 1e-10. Hence 5e-5. That
    /// the difference is the stencil's own error shows against its Richardson
    /// extrapolation (truncation O(h⁴)): within 1e-6, what is left being rounding
    /// where ‖H‖ ≪ f/ℓ² (the worst of both: `docs/defaults.md#tests-hessian`).
    #[test]
    fn exact_edge_hessian_matches_central_differences() {
        let mut rng = crate::sampling::Rng::from_seed(11);
        let (mut worst, mut tested) = ((0.0f64, 0.0f64), 0);
        while tested < 2000 {
            // The endpoints relative to y, in local coordinates.
            let fr = random_frame(&mut rng);
            let a = unit(&mut rng) * (0.5 + 1.5 * rng.uniform() as f64);
            let b = unit(&mut rng) * (0.5 + 1.5 * rng.uniform() as f64);
            let d = a.length().min(b.length());
            let line = a.cross(b - a).length() / (b - a).length();
            if line < 0.3 * d {
                continue;
            }
            let (f0, h) = edge_hessian(a, b);
            let (g0, g) = edge_hessian_numerical(&fr, Y, (a, b));
            assert!((f0 - g0).abs() < 1e-12, "value {f0} vs {g0}");
            let err = rel(h, g);
            assert!(err < 5e-5, "{h:?} vs {g:?}: {err:e}");
            let fine = rel(h, edge_hessian_richardson(&fr, Y, (a, b), 1e-3 * d).1);
            assert!(fine < 1e-6, "{h:?}: {fine:e} from the extrapolated stencil");
            (worst.0, worst.1) = (worst.0.max(err), worst.1.max(fine));
            tested += 1;
        }
        eprintln!("exact vs central differences: worst {:.2e}, {:.2e} extrapolated", worst.0, worst.1);
    }

    /// Near-degenerate edges: the edge's line passes ℓ from y, from 1e-3 down to
    /// 1e-11 of the nearer endpoint's distance, its endpoints 1 and up to 1e6 away,
    /// on either side of y or on the same side. No NaN or ∞ (the Hessian grows as
    /// 1/ℓ²); where ℓ = 1e-3 it is checked against the extrapolated stencil with
    /// steps of 3e-2 ℓ, which balance its truncation, O((h/ℓ)⁴), against the edge
    /// term's rounding over h² (smaller steps lose to rounding where Θ ≈ ℓ, larger
    /// ones to truncation where Θ ≈ π): 1e-4 (`docs/defaults.md#tests-hessian`).
    /// Endpoints in line with y, and lines 1e-13 from y (below the threshold of 1e-12
    /// in sin Θ), give exactly zero.
    #[test]
    fn exact_edge_hessian_is_finite_near_degenerate_edges() {
        let mut rng = crate::sampling::Rng::from_seed(12);
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let fr = random_frame(&mut rng);
            let (u, w) = (unit(&mut rng), unit(&mut rng));
            let w = (w - u * u.dot(w)).normalize();
            for (far, side) in [(1.0, -1.0), (1e3, -1.0), (1e6, -1.0), (1e3, 1.0), (1e6, 1.0)] {
                let (a, b0) = (u, u * (side * far));
                // The line through a and b passes about `line` from y.
                let at = |line: f64| b0 + w * (line * (b0 - a).length());
                for line in [0.0, 1e-13] {
                    assert_eq!(edge_hessian(a, at(line)), (0.0, Sym2::default()));
                }
                for line in [1e-3, 1e-6, 1e-9, 1e-11] {
                    let b = at(line);
                    let (f0, h) = edge_hessian(a, b);
                    assert!(f0.is_finite() && finite(h) && h != Sym2::default(), "{line:e} {far:e}: {f0} {h:?}");
                    if line == 1e-3 {
                        let dist = a.cross(b - a).length() / (b - a).length();
                        let g = edge_hessian_richardson(&fr, Y, (a, b), 3e-2 * dist).1;
                        let err = rel(h, g);
                        worst = worst.max(err);
                        assert!(err < 1e-4, "{far:e} {side}: {h:?} vs {g:?}: {err:e}");
                    }
                }
            }
        }
        eprintln!("near-degenerate edges: within {worst:.1e} of the extrapolated stencil");
    }

    /// Real records: 256-ray photon-guided gathers at primary hits of the Cornell box.
    /// The radii from the exact edge Hessians agree with those from the central
    /// differences to 1e-5 relative (the stencil's error in each edge's Hessian enters
    /// the radii a quarter as large, R ∝ |λ|^-¼), and with the extrapolated
    /// stencil (h = 1e-2 d) to 1e-6 (`docs/defaults.md#tests-hessian`).
    #[test]
    fn records_radii_agree_with_the_numerical_edge_hessians() {
        use crate::photon::gather::FinalGather;
        use crate::photon::{PhotonMaps, PhotonSettings};
        let scene = crate::scene::Scene::builtin_cornell_box();
        let settings = PhotonSettings { photons: 20_000, caustic_photons: 0, ..PhotonSettings::default() };
        let maps = PhotonMaps::build(&scene, settings, 3, &|_, _| {});
        let fg = FinalGather::with_rays(256, true);
        let mut rng = crate::sampling::Rng::from_seed(7);
        let cam = &scene.camera;
        let (mut worst, mut records) = ((0.0f64, 0.0f64), 0);
        for i in 0..24 {
            let raster = glam::Vec2::new((i % 6) as f32 + 0.5, (i / 6) as f32 + 0.5) * (cam.width as f32 / 6.0);
            let d = cam.direction(raster);
            let Some(hit) = scene.geometry.intersect(&obvhs::ray::Ray::new(cam.eye, d, 0.0, f32::INFINITY)) else {
                continue;
            };
            let n = if hit.ng.dot(d) < 0.0 { hit.ng } else { -hit.ng };
            let g = fg.gather(&scene, &maps, hit.p, hit.p_err, n, &mut rng);
            let e = crate::scene::luminance(g.e) as f64;
            let exact = radii(hessian(&g, hit.p, n, HessianKind::Radiance), e, scene.radius() as f64);
            // The stencils around x itself, as the old code took them.
            let x = hit.p.as_dvec3();
            let fine = |fr: &Frame, e: (DVec3, DVec3)| {
                edge_hessian_richardson(fr, x, e, 1e-2 * e.0.length().min(e.1.length()))
            };
            let old = |fr: &Frame, e: (DVec3, DVec3)| edge_hessian_numerical(fr, x, e);
            let numerical = |extrapolated: bool| {
                let h = if extrapolated {
                    hessian_with(&g, n, HessianKind::Radiance, fine)
                } else {
                    hessian_with(&g, n, HessianKind::Radiance, old)
                };
                radii(h, e, scene.radius() as f64)
            };
            for (extrapolated, tol, worst) in [(false, 1e-5, &mut worst.0), (true, 1e-6, &mut worst.1)] {
                let old = numerical(extrapolated);
                for (a, b) in [(exact.0, old.0), (exact.1, old.1)] {
                    let err = ((a - b) / b).abs();
                    assert!(a.is_finite() && err < tol, "pixel {raster}, {extrapolated}: {exact:?} vs {old:?}");
                    *worst = worst.max(err);
                }
            }
            records += 1;
        }
        assert!(records >= 20, "{records} records");
        eprintln!("{records} records: radii within {:.1e} of the old stencil's, {:.1e} extrapolated", worst.0, worst.1);
    }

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
