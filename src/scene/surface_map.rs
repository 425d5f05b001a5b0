//! Shading-normal maps: tangent frames from texture coordinates, tangent-space
//! normal maps (MTL `norm`) and height bump maps (`bump`, `map_Bump`).
//!
//! Owns: a triangle's tangent frame and the mapped shading normal at a point. Must
//! not touch: the geometric normal, which still decides on which side every ray
//! leaves (pbrt-v4 §10.5 and Mitsuba 3 shade with the mapped normal and guard light
//! leaks with the geometric one), nor the integrators.
//!
//! **Tangents** (pbrt-v4 §6.5.3, `Triangle::InteractionFromIntersection`): with
//! Δuv₀₂ = uv₀ − uv₂, Δuv₁₂ = uv₁ − uv₂, Δp₀₂ = p₀ − p₂, Δp₁₂ = p₁ − p₂ and
//! det = Δu₀₂ Δv₁₂ − Δv₀₂ Δu₁₂,
//! ∂p/∂u = (Δv₁₂ Δp₀₂ − Δv₀₂ Δp₁₂) / det, ∂p/∂v = (Δu₀₂ Δp₁₂ − Δu₁₂ Δp₀₂) / det.
//! Where the UVs are degenerate (det ≈ 0, or ∂p/∂u ∥ ∂p/∂v) the triangle gets an
//! arbitrary frame about its normal and the loader warns.
//!
//! **Normal maps** (the convention of Blender's and MikkTSpace's "OpenGL", Y+ maps):
//! a texel c ∈ [0, 1]³ (read linearly, not as sRGB) is m = 2c − 1 in the frame
//! (T, B, N): N the smooth shading normal, T = ∂p/∂u made orthogonal to N
//! (Gram–Schmidt), B = N × T, negated where the UVs are mirrored so that B·∂p/∂v > 0.
//! So +x points along +u, +y along +v (up in the image: OBJ's v = 0 is the bottom
//! row) and +z out of the surface; n′ = normalize(m_x T + m_y B + m_z N).
//!
//! **Bump maps** (pbrt-v4 §10.5.1, eq. 10.12, without the ∂n/∂u term of curved
//! bases): the surface moved by d(u, v) = s · h(u, v) along N (s the `-bm` scale in
//! world units per unit of texel value) has ∂p′/∂u = ∂p/∂u + (∂d/∂u) N and
//! ∂p′/∂v = ∂p/∂v + (∂d/∂v) N, so n′ = normalize(∂p′/∂u × ∂p′/∂v) on N's side;
//! ∂d/∂u and ∂d/∂v by central differences half a texel to either side.
//!
//! A mapped normal that would face away from the geometric side (steep maps at
//! grazing angles) is not usable; the unmapped shading normal is kept there.

use super::texture::Texture;
use glam::{Vec2, Vec3A};
use std::sync::Arc;

/// A map that perturbs the shading normal.
#[derive(Clone, Debug)]
pub enum SurfaceMap {
    /// A tangent-space normal map (three channels).
    Normal(Arc<Texture>),
    /// A height map (one channel) and its scale: world units per unit texel value.
    Bump { height: Arc<Texture>, scale: f32 },
}

/// The determinant below which a triangle's UVs are degenerate, relative to the
/// product of its UV extents (scale-free).
const DEGENERATE_UV: f32 = 1e-8;

/// ∂p/∂u and ∂p/∂v of a triangle from its UVs, or `None` where they are degenerate.
pub fn tangents(p: &[Vec3A; 3], uv: &[Vec2; 3]) -> Option<[Vec3A; 2]> {
    let (duv02, duv12) = (uv[0] - uv[2], uv[1] - uv[2]);
    let (dp02, dp12) = (p[0] - p[2], p[1] - p[2]);
    let det = duv02.x * duv12.y - duv02.y * duv12.x;
    let extent = (duv02.abs().max(duv12.abs())).element_product();
    if !(det.abs() > DEGENERATE_UV * extent.max(f32::MIN_POSITIVE)) || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let dpdu = (dp02 * duv12.y - dp12 * duv02.y) * inv;
    let dpdv = (dp12 * duv02.x - dp02 * duv12.x) * inv;
    let ok = dpdu.is_finite() && dpdv.is_finite() && dpdu.cross(dpdv).length_squared() > 0.0;
    ok.then_some([dpdu, dpdv])
}

/// The orthonormal tangent frame (T, B) about the unit normal n from ∂p/∂u, ∂p/∂v
/// (Gram–Schmidt; B follows +v), or an arbitrary frame where ∂p/∂u is along n.
#[inline]
pub fn frame(n: Vec3A, dpdu: Vec3A, dpdv: Vec3A) -> (Vec3A, Vec3A) {
    let t = (dpdu - n * n.dot(dpdu)).normalize_or_zero();
    if t == Vec3A::ZERO {
        return crate::sampling::basis(n);
    }
    let b = n.cross(t);
    if b.dot(dpdv) < 0.0 { (t, -b) } else { (t, b) }
}

/// The slope (∂h/∂u, ∂h/∂v) of a height texture at uv, by central differences half
/// a texel to either side (the bilinear texture's own resolution).
#[inline]
pub fn height_slope(height: &Texture, uv: Vec2) -> Vec2 {
    let (du, dv) = (0.5 / height.width as f32, 0.5 / height.height as f32);
    let h = |d: Vec2| height.sample(uv + d).x;
    Vec2::new(
        (h(Vec2::new(du, 0.0)) - h(Vec2::new(-du, 0.0))) / (2.0 * du),
        (h(Vec2::new(0.0, dv)) - h(Vec2::new(0.0, -dv))) / (2.0 * dv),
    )
}

/// The normal of a surface moved by a height field along n: the bump formula of the
/// module doc with ∂d/∂u, ∂d/∂v = `slope`, on n's side.
#[inline]
pub fn bumped_normal(n: Vec3A, dpdu: Vec3A, dpdv: Vec3A, slope: Vec2) -> Vec3A {
    let m = (dpdu + n * slope.x).cross(dpdv + n * slope.y).normalize_or_zero();
    if m.dot(n) < 0.0 { -m } else { m }
}

impl SurfaceMap {
    /// The mapped shading normal at uv for the unit shading normal `ns` and the
    /// triangle's ∂p/∂u, ∂p/∂v; `ns` itself where the map gives no usable normal on
    /// the side of the geometric normal `ng`.
    #[inline]
    pub fn perturb(&self, ng: Vec3A, ns: Vec3A, [dpdu, dpdv]: [Vec3A; 2], uv: Vec2) -> Vec3A {
        let m = match self {
            SurfaceMap::Normal(tex) => {
                let (t, b) = frame(ns, dpdu, dpdv);
                let c = tex.sample(uv) * 2.0 - Vec3A::ONE;
                (t * c.x + b * c.y + ns * c.z).normalize_or_zero()
            }
            SurfaceMap::Bump { height, scale } => bumped_normal(ns, dpdu, dpdv, height_slope(height, uv) * *scale),
        };
        if m.dot(ng) > 0.0 && m.is_finite() { m } else { ns }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_quad() -> ([Vec3A; 3], [Vec2; 3]) {
        // The floor y = 0 seen from above, u along +x, v along −z.
        let p = [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(2.0, 0.0, 0.0), Vec3A::new(0.0, 0.0, -2.0)];
        let uv = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        (p, uv)
    }

    #[test]
    fn tangents_follow_the_uvs_and_degenerate_uvs_are_refused() {
        let (p, uv) = flat_quad();
        let [dpdu, dpdv] = tangents(&p, &uv).unwrap();
        assert!((dpdu - Vec3A::new(2.0, 0.0, 0.0)).length() < 1e-6, "{dpdu}");
        assert!((dpdv - Vec3A::new(0.0, 0.0, -2.0)).length() < 1e-6, "{dpdv}");
        assert!(tangents(&p, &[Vec2::ZERO; 3]).is_none());
        assert!(tangents(&p, &[Vec2::ZERO, Vec2::X, Vec2::X * 2.0]).is_none());
    }

    #[test]
    fn a_normal_map_tilts_along_u_and_v_and_a_flat_texel_keeps_the_normal() {
        let (p, uv) = flat_quad();
        let tg = tangents(&p, &uv).unwrap();
        let tex = |c: Vec3A| SurfaceMap::Normal(Arc::new(Texture::from_linear(1, 1, vec![c])));
        let n = Vec3A::Y;
        let flat = tex(Vec3A::new(0.5, 0.5, 1.0)).perturb(n, n, tg, Vec2::splat(0.3));
        assert!((flat - n).length() < 1e-6);
        // m = (1, 0, 1)/√2: 45° towards +u = +x.
        let tilted = tex(Vec3A::new(1.0, 0.5, 1.0)).perturb(n, n, tg, Vec2::splat(0.3));
        assert!((tilted - Vec3A::new(1.0, 1.0, 0.0).normalize()).length() < 1e-5, "{tilted}");
        // +y of the map is +v = −z in the world.
        let up = tex(Vec3A::new(0.5, 1.0, 1.0)).perturb(n, n, tg, Vec2::splat(0.3));
        assert!((up - Vec3A::new(0.0, 1.0, -1.0).normalize()).length() < 1e-5, "{up}");
    }

    #[test]
    fn a_bump_ramp_tilts_the_normal_by_its_slope() {
        let (p, uv) = flat_quad();
        let tg = tangents(&p, &uv).unwrap();
        // h = u over 64 texels (linear ramp, wrapping only at the far edge).
        let texels = (0..64 * 4).map(|i| Vec3A::splat((i % 64) as f32 / 64.0)).collect();
        let height = Arc::new(Texture::from_linear(64, 4, texels));
        let m = SurfaceMap::Bump { height, scale: 0.5 }.perturb(Vec3A::Y, Vec3A::Y, tg, Vec2::new(0.5, 0.5));
        // d = 0.5 u, ∂p/∂u = 2 x̂: the surface rises 0.5 over 2 units along x.
        let expect = Vec3A::new(-0.25, 1.0, 0.0).normalize();
        assert!((m - expect).length() < 1e-3, "{m} vs {expect}");
    }
}
