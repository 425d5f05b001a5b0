//! Portals: parallelograms (a window, an opening) through which an interior sees
//! its environments. A light sample of an environment then aims at a point drawn
//! uniformly on the portals instead of a direction drawn from the whole sky, so
//! from inside a room nearly every sample passes the opening (pbrt-v4 §12.5.4
//! samples its portal in the map's own measure; this uniform-area version is the
//! simpler one, the environment's radiance left to the estimate).
//!
//! Photons from the distant lights (suns too) start on the portals, going in: a
//! portal's winding (its normal u × v) points out, toward the environment.
//!
//! From a point x, a point q on portal k (area Aₖ, total A) in direction ω at
//! distance t has solid-angle density p(ω) = t² / (A |cos θ_q|) summed over the
//! portals the ray from x crosses. Suns are not sampled through portals (their own
//! cone is far smaller than any opening), and a ray that leaves the scene elsewhere
//! has portal density 0: its light is still counted, by the BSDF's samples with
//! full weight.

use glam::{Vec2, Vec3A};

/// One portal: p₀ + s·u + t·v for s, t in [0, 1].
#[derive(Clone, Debug)]
pub struct Portal {
    p0: Vec3A,
    u: Vec3A,
    v: Vec3A,
    /// Unit normal (u × v).
    n: Vec3A,
    area: f32,
}

impl Portal {
    /// The parallelogram of corners `c[0]`, `c[1] = c[0] + u`, `c[2] = c[0] + u + v`,
    /// `c[3] = c[0] + v`; `None` when it is not one (to 1e-3 of its size) or has no
    /// area.
    pub fn new(c: [Vec3A; 4]) -> Option<Self> {
        let (u, v) = (c[1] - c[0], c[3] - c[0]);
        let size = u.length().max(v.length());
        let n = u.cross(v);
        let area = n.length();
        let flat = (c[2] - (c[0] + u + v)).length() <= 1e-3 * size;
        (c.iter().all(|p| p.is_finite()) && flat && area > 1e-12 * size * size && area.is_finite()).then(|| Self {
            p0: c[0],
            u,
            v,
            n: n / area,
            area,
        })
    }

    /// The area.
    pub fn area(&self) -> f32 {
        self.area
    }

    /// A point of the portal, uniform in area.
    fn point(&self, uv: Vec2) -> Vec3A {
        self.p0 + self.u * uv.x + self.v * uv.y
    }

    /// The distance along the ray (x, d) to the portal and |cos| there, if it
    /// crosses it.
    fn crossing(&self, x: Vec3A, d: Vec3A) -> Option<(f32, f32)> {
        let cos = d.dot(self.n);
        if cos.abs() < 1e-8 {
            return None;
        }
        let t = (self.p0 - x).dot(self.n) / cos;
        if !(t > 0.0) {
            return None;
        }
        let q = x + d * t - self.p0;
        // Coordinates in the (u, v) frame: solve q = s u + r v in the plane.
        let (uu, uv, vv) = (self.u.dot(self.u), self.u.dot(self.v), self.v.dot(self.v));
        let (qu, qv) = (q.dot(self.u), q.dot(self.v));
        let det = uu * vv - uv * uv;
        let s = (qu * vv - qv * uv) / det;
        let r = (qv * uu - qu * uv) / det;
        ((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&r)).then_some((t, cos.abs()))
    }
}

/// The portals of a scene, one chosen by area.
#[derive(Clone, Debug, Default)]
pub struct Portals {
    portals: Vec<Portal>,
    area: f32,
}

impl Portals {
    pub fn new(portals: Vec<Portal>) -> Self {
        let area = portals.iter().map(Portal::area).sum();
        Self { portals, area }
    }

    pub fn is_empty(&self) -> bool {
        self.portals.is_empty()
    }

    /// A portal chosen by area with `u`, and what is left of `u` within its share
    /// (uniform in [0, 1) again).
    fn pick(&self, u: f32) -> Option<(&Portal, f32)> {
        let mut left = u * self.area;
        let mut chosen = self.portals.last()?;
        for p in &self.portals {
            if left < p.area {
                chosen = p;
                break;
            }
            left -= p.area;
        }
        Some((chosen, (left / chosen.area).clamp(0.0, 1.0 - f32::EPSILON / 2.0)))
    }

    /// A point uniform (by area) over the portals (`st.x` picks the portal, both
    /// place the point), its portal's unit normal (the winding's, u × v) and the
    /// portals' total area.
    pub fn point(&self, st: Vec2) -> Option<(Vec3A, Vec3A, f32)> {
        let (p, s) = self.pick(st.x)?;
        Some((p.point(Vec2::new(s, st.y)), p.n, self.area))
    }

    /// A direction from `x` toward a point uniform (by area) over the portals, and
    /// its solid-angle density; `None` where the point is x's own plane.
    /// `u` picks the portal, `uv` the point.
    pub fn sample(&self, x: Vec3A, u: f32, uv: Vec2) -> Option<(Vec3A, f32)> {
        let (p, _) = self.pick(u)?;
        let to = p.point(uv) - x;
        let t2 = to.length_squared();
        let d = to / t2.sqrt();
        let cos = d.dot(p.n).abs();
        (t2 > 0.0 && cos > 1e-8).then(|| (d, self.pdf(x, d)))
    }

    /// The solid-angle density of [`Portals::sample`] for direction `d` from `x`.
    pub fn pdf(&self, x: Vec3A, d: Vec3A) -> f32 {
        self.portals.iter().filter_map(|p| p.crossing(x, d)).map(|(t, cos)| t * t / (self.area * cos)).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    #[test]
    fn the_density_integrates_to_one_over_the_directions_through_the_portals() {
        // Two windows seen from a point in front of them: ∫ p dω over the sphere is
        // 1. Estimated by uniform directions on the sphere (p/(1/4π)), with 400 000
        // of them the estimate's relative SE is below 1 % (the windows subtend about
        // 1.3 sr).
        let w = |x: f32, z: f32| {
            Portal::new([
                Vec3A::new(x, 1.0, z),
                Vec3A::new(x + 1.5, 1.0, z),
                Vec3A::new(x + 1.5, 2.2, z),
                Vec3A::new(x, 2.2, z),
            ])
            .unwrap()
        };
        let portals = Portals::new(vec![w(0.0, 4.0), w(2.5, 4.0)]);
        let x = Vec3A::new(1.8, 1.2, 2.5);
        let mut rng = Rng::from_seed(4);
        let n = 400_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let u = rng.uniform2();
            let z = 1.0 - 2.0 * u.x;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * std::f32::consts::PI * u.y;
            let d = Vec3A::new(r * phi.cos(), z, r * phi.sin());
            sum += portals.pdf(x, d) as f64 * 4.0 * std::f64::consts::PI;
        }
        let integral = sum / n as f64;
        assert!((integral - 1.0).abs() < 0.03, "∫ p dω = {integral}");
        // A sample's density is the density of its direction.
        for _ in 0..100 {
            let (d, p) = portals.sample(x, rng.uniform(), rng.uniform2()).unwrap();
            assert!((p - portals.pdf(x, d)).abs() <= 1e-3 * p);
        }
        assert!(
            Portal::new([Vec3A::ZERO, Vec3A::X, Vec3A::new(1.0, 0.5, 0.0), Vec3A::Y]).is_none(),
            "not a parallelogram"
        );
    }
}
