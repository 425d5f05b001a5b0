//! Irradiance gradients from the cells of one stratified final gather (Ward &
//! Heckbert 1992), and the distance R_i that sizes a record.
//!
//! The gather's cells are bounded by θ_j± = asin √(j/M), asin √((j+1)/M) and
//! φ_k± = 2πk/N, 2π(k+1)/N; each carries the mean radiance L_jk of its rays and the
//! hit distance r_jk and normal of its first ray. With piecewise-constant radiance
//! per cell, E changes only where a cell wall sweeps over new content, so both
//! gradients are sums over walls.

use crate::photon::gather::Gather;
use crate::sampling::basis;
use glam::Vec3A;
use std::f32::consts::PI;

/// Per-channel gradient vectors (world space).
pub type Grad = [Vec3A; 3];

/// Rotation gradient (Ward & Heckbert 1992, eq. 9 with their sign made explicit):
/// rotating the normal by a small rotation vector ω changes each cell's cosine by
/// ω·(n × d), so ∂E/∂ω = ∫ L (n × d) dω = ∫ L tan θ v(φ) cos θ dω and, in cells of
/// equal projected solid angle π/(MN),
/// ∇r E ≈ π/(MN) Σ_jk tan θ_j L_jk v(φ_k),  v(φ) = the tangent direction φ + π/2.
/// Used as E(n′) ≈ E + (n × n′)·∇r E. θ_j, φ_k are the cell centres.
pub fn rotation(g: &Gather, n: Vec3A) -> Grad {
    let (t, b) = basis(n);
    let (m, nn) = (g.m, g.n);
    let mut out = [Vec3A::ZERO; 3];
    for j in 0..m {
        let s2 = (j as f32 + 0.5) / m as f32;
        let tan_t = (s2 / (1.0 - s2)).sqrt();
        for k in 0..nn {
            let phi = 2.0 * PI * (k as f32 + 0.5) / nn as f32;
            let v = -t * phi.sin() + b * phi.cos();
            let l = g.cells[j * nn + k].l;
            for (c, o) in out.iter_mut().enumerate() {
                *o += v * (tan_t * l[c]);
            }
        }
    }
    let scale = PI / (m * nn) as f32;
    out.map(|v| v * scale)
}

/// How the distance of a cell wall is estimated for the translation gradient.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WallDistance {
    /// Ward & Heckbert 1992: the nearer of the two cells' hit distances. Right at an
    /// occluder's silhouette (the nearer surface's edge is what moves), but at a
    /// concave junction (a wall meeting the ceiling seen from the floor) the edge is
    /// much farther than the nearer sample, and the gradient is overestimated many
    /// times; near occluding walls the classic gradient is therefore wrong.
    Nearest,
    /// Occlusion-aware: each sample is treated as a planar piece of the scene (its hit
    /// point and normal). If the farther sample lies behind the nearer one's plane,
    /// the wall is an occluding silhouette and moves with the nearer surface
    /// (Křivánek et al. 2005's occlusion case, Jarosz et al. 2008). Otherwise the
    /// two surfaces meet in front of x (a continuous or concave junction, such as a
    /// wall meeting the ceiling): the edge lies towards the farther sample, and the
    /// farther distance decides, as in Schwarzhaupt et al. 2012's occlusion-aware
    /// Hessian (the farther vertex of each patch). `tests/gradients.rs` checks it
    /// beside a wall, where the classic rule is many times further off
    /// (`docs/defaults.md#wall-distance`).
    OcclusionAware,
}

/// 1/distance of the wall between cells a and b.
#[inline]
fn inv_wall_distance(mode: WallDistance, a: &crate::photon::gather::Cell, b: &crate::photon::gather::Cell) -> f32 {
    let near = a.dist.min(b.dist);
    if !near.is_finite() {
        return 0.0;
    }
    let r = match mode {
        WallDistance::Nearest => near,
        WallDistance::OcclusionAware => {
            let (n_cell, f_cell) = if a.dist <= b.dist { (a, b) } else { (b, a) };
            let far_p = f_cell.dir * f_cell.dist;
            let near_p = n_cell.dir * n_cell.dist;
            // Behind the nearer surface (relative to x, which is in front of it):
            // an occluding edge. An escaped far ray counts as behind.
            let behind = !f_cell.dist.is_finite() || (far_p - near_p).dot(n_cell.hit_n) < 0.0;
            if behind || n_cell.hit_n == Vec3A::ZERO { near } else { f_cell.dist }
        }
    };
    1.0 / r
}

/// Translation gradient (Ward & Heckbert 1992, eq. 10; the form in Křivánek &
/// Gautron 2009, §2.3): moving x by δ in the tangent plane turns a direction at
/// distance r by −δ⊥/r, so a θ-wall sweeps cos θ cos(φ − α)/r per unit move and a
/// φ-wall (δ·v)/(r sin θ):
/// ∇t E = Σ_k [ u_k (2 sin(π/N)) Σ_{j≥1} sin θ_j− cos² θ_j− / r_{j−,k} (L_jk − L_{j−1,k})
///            + v_k− Σ_j (sin θ_j+ − sin θ_j−) / r_{j,k−} (L_jk − L_{j,k−1}) ],
/// u_k the tangent direction at φ_k (cell centre), v_k− the direction φ_k− + π/2,
/// r the wall distance chosen by `mode`.
pub fn translation(g: &Gather, n: Vec3A, mode: WallDistance) -> Grad {
    let (t, b) = basis(n);
    let (m, nn) = (g.m, g.n);
    let cell = |j: usize, k: usize| &g.cells[j * nn + k];
    let sin_at = |j: usize| (j as f32 / m as f32).sqrt();
    let mut out = [Vec3A::ZERO; 3];
    let dphi_factor = 2.0 * (PI / nn as f32).sin();
    for k in 0..nn {
        let phi_c = 2.0 * PI * (k as f32 + 0.5) / nn as f32;
        let u = t * phi_c.cos() + b * phi_c.sin();
        let phi_w = 2.0 * PI * k as f32 / nn as f32;
        let v = -t * phi_w.sin() + b * phi_w.cos();
        let kp = (k + nn - 1) % nn;
        for j in 0..m {
            let (s_lo, s_hi) = (sin_at(j), sin_at(j + 1));
            let cos_lo = (1.0 - s_lo * s_lo).max(0.0).sqrt();
            // θ-wall between rings j−1 and j, at θ_j−.
            if j >= 1 {
                let (a, c) = (cell(j - 1, k), cell(j, k));
                let inv_r = inv_wall_distance(mode, a, c);
                let f = dphi_factor * s_lo * cos_lo * cos_lo * inv_r;
                let dl = c.l - a.l;
                for (ch, o) in out.iter_mut().enumerate() {
                    *o += u * (f * dl[ch]);
                }
            }
            // φ-wall between sectors k−1 and k, at φ_k−.
            if nn > 1 {
                let (a, c) = (cell(j, kp), cell(j, k));
                let inv_r = inv_wall_distance(mode, a, c);
                let f = (s_hi - s_lo) * inv_r;
                let dl = c.l - a.l;
                for (ch, o) in out.iter_mut().enumerate() {
                    *o += v * (f * dl[ch]);
                }
            }
        }
    }
    out
}

/// R_i from the cells' first-hit distances: the harmonic mean N / Σ 1/r (Ward 1988;
/// escaped rays add 0) or the minimum (Tabellion & Lamorlette 2004). ∞ when every ray
/// escaped.
pub fn distance(g: &Gather, mode: super::RadiusMode) -> f32 {
    match mode {
        super::RadiusMode::Harmonic => {
            let inv: f32 = g.cells.iter().map(|c| if c.dist > 0.0 { 1.0 / c.dist } else { 0.0 }).sum();
            if inv > 0.0 { g.cells.len() as f32 / inv } else { f32::INFINITY }
        }
        super::RadiusMode::Min => g.cells.iter().map(|c| c.dist).fold(f32::INFINITY, f32::min),
    }
}
