//! Weighting strategies ("discriminators"): how much a record counts at a lookup
//! point, and how far it reaches. Each is a small type; the cache's lookup is generic
//! over them, so the hot loop dispatches statically.

use super::Record;
use crate::scene::Scene;
use glam::Vec3A;
use std::sync::Arc;

/// A weighting strategy.
pub trait Discriminator: Sync + Send + Clone {
    /// Weight of record `r` at point x with unit normal n; ≤ 0 means "not valid here".
    fn weight(&self, r: &Record, x: Vec3A, n: Vec3A) -> f32;
    /// The largest ‖x − p_i‖ / R_i at which a weight can be positive (for records
    /// whose reach is not raised to a pixel, see [`support`]).
    fn reach(&self) -> f32;
    /// Whether [`Discriminator::leaks`] can reject anything (lets the lookup skip the
    /// corral test statically).
    const LEAK_TEST: bool = false;
    /// The leak test (Hessian strategy): whether record r must not be used at x
    /// (normal n) because a surface lies between them, or `None` when no test was
    /// made. Called only for records valid at x whose corral holds x's direction.
    #[inline]
    fn leaks(&self, _r: &Record, _x: Vec3A, _n: Vec3A) -> Option<bool> {
        None
    }
}

/// The distance a record reaches at lookup: reach · R±, but never less than its own
/// pixel footprint. Beyond the K at which R±/K falls under a pixel, a larger K would
/// only add records closer together than pixels (a record per sample at K = 20 with
/// the 3 px clamp), not finer interpolation, so each record's K (or 1/a) is capped
/// at R±/s: `reach_factor` below is the capped reach in units of R±.
#[inline]
pub fn support(reach: f32, r: &Record) -> f32 {
    (r.radius * reach).max(r.pixel_size)
}

/// The capped reach of record r, in units of its radius.
#[inline]
fn reach_factor(reach: f32, r: &Record) -> f32 {
    reach.max(r.pixel_size / r.radius)
}

/// Ward, Rubinstein & Clear 1988:
/// w_i(x, n) = 1 / (‖x − p_i‖ / R_i + √(1 − n·n_i)), used where w_i > 1/a
/// (a raised per record to pixel/R±, see [`support`]).
/// The returned weight is w_i − 1/a, which is positive exactly where the record is
/// used and goes to zero continuously at its boundary (no seams where a record
/// starts to count).
#[derive(Clone, Copy, Debug)]
pub struct Ward {
    pub a: f32,
}

impl Discriminator for Ward {
    #[inline]
    fn weight(&self, r: &Record, x: Vec3A, n: Vec3A) -> f32 {
        let e = (x - r.p).length() / r.radius + (1.0 - n.dot(r.n)).max(0.0).sqrt();
        if e <= 1e-6 {
            return 1e6;
        }
        1.0 / e - 1.0 / reach_factor(self.a, r)
    }
    fn reach(&self) -> f32 {
        self.a
    }
}

/// √(1 − cos 10°): the normal deviation Tabellion & Lamorlette normalise by.
const TL_NORMAL_SCALE: f32 = 0.132_714_84;

/// Tabellion & Lamorlette 2004: w_i = 1 − K · max(ε_p, ε_n) with
/// ε_p = ‖x − p_i‖ / R_i± and ε_n = √(1 − n·n_i) / √(1 − cos 10°); used where w_i > 0
/// (K capped per record at R±/pixel, see [`support`]).
#[derive(Clone, Copy, Debug)]
pub struct TabellionLamorlette {
    pub k: f32,
}

impl Discriminator for TabellionLamorlette {
    #[inline]
    fn weight(&self, r: &Record, x: Vec3A, n: Vec3A) -> f32 {
        let ep = (x - r.p).length() / r.radius;
        let en = (1.0 - n.dot(r.n)).max(0.0).sqrt() / TL_NORMAL_SCALE;
        1.0 - ep.max(en) / reach_factor(1.0 / self.k, r)
    }
    fn reach(&self) -> f32 {
        1.0 / self.k
    }
}

/// Weights for the anisotropic records of the Hessian strategy (Schwarzhaupt, Jensen
/// & Jarosz 2012), with the form of Tabellion & Lamorlette over an ellipse:
/// w_i = 1 − K · max(ε_p, ε_n), where ε_p = √((Δ·u_i / R_1)² + (Δ·v_i / R_2)²) for
/// Δ = x − p_i, u_i the record's axis and v_i = n_i × u_i (the elliptical distance
/// Radiance uses since 2014), ε_n as for TL. Each semi-axis reaches at least the
/// record's pixel (K capped per axis, as [`support`] does).
///
/// The leak test: a record that saw a surface close by near its horizon remembers the
/// blocked directions ([`Record::corral`]); a lookup from such a direction traces one
/// short occlusion ray from x to p_i and drops the record if it is blocked (counted by
/// the cache as a leak rejection). Without a scene (`scene: None`) the test is off.
#[derive(Clone)]
pub struct HessianWeight {
    pub k: f32,
    pub scene: Option<Arc<Scene>>,
}

impl Discriminator for HessianWeight {
    const LEAK_TEST: bool = true;
    #[inline]
    fn weight(&self, r: &Record, x: Vec3A, n: Vec3A) -> f32 {
        let reach = 1.0 / self.k;
        let ep = r.ellipse_distance(reach, x);
        let en = (1.0 - n.dot(r.n)).max(0.0).sqrt() / TL_NORMAL_SCALE / reach_factor(reach, r);
        1.0 - ep.max(en)
    }
    fn reach(&self) -> f32 {
        1.0 / self.k
    }
    #[inline]
    fn leaks(&self, r: &Record, x: Vec3A, n: Vec3A) -> Option<bool> {
        let scene = self.scene.as_ref()?;
        // Both ends lifted off their surfaces by a hundredth of a pixel (scale-free,
        // far above a hit point's rounding error) on the side their normals face: the
        // segment runs just above the surface, so a wall standing on it blocks it.
        let lift = 0.01 * r.pixel_size;
        let (a, b) = (x + n * lift, r.p + r.n * lift);
        let d = b - a;
        let len = d.length();
        if !(len > 0.0 && len.is_finite()) {
            return Some(false);
        }
        Some(scene.geometry.occluded(&obvhs::ray::Ray::new(a, d / len, 0.0, len * (1.0 - 1e-4))))
    }
}

/// The "in front" test (Ward 1988): record i may not be used at x when x lies behind
/// it, d_i = (x − p_i)·(n + n_i)/2 < −ε. ε is a small fraction of the record's radius
/// (scale-free: Radiance uses minarad·a, pbrt-v1 a fixed 0.01, which fails at 1e-3 units).
#[inline]
pub fn in_front(r: &Record, x: Vec3A, n: Vec3A) -> bool {
    (x - r.p).dot(n + r.n) * 0.5 >= -0.05 * r.radius.min(r.pixel_size * 4.0)
}

/// The record's value extrapolated to (x, n) with its gradients (Ward & Heckbert 1992):
/// E_i(x) = E_i + (n_i × n)·∇r E_i + (x − p_i)·∇t E_i, per channel, clamped at zero.
/// Returns the value and whether any channel had to be clamped.
#[inline]
pub fn extrapolate(r: &Record, x: Vec3A, n: Vec3A) -> (Vec3A, bool) {
    let rot = r.n.cross(n);
    let dx = x - r.p;
    let mut e = r.e;
    for c in 0..3 {
        e[c] += rot.dot(r.grad_r[c]) + dx.dot(r.grad_t[c]);
    }
    let clamped = e.cmplt(Vec3A::ZERO).any();
    (e.max(Vec3A::ZERO), clamped)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(radius: f32, radius2: f32) -> Record {
        Record {
            radius2,
            axis: Vec3A::new(1.0, 1.0, 0.0).normalize(),
            ..Record::isotropic(Vec3A::ZERO, Vec3A::Z, Vec3A::ONE, radius, 1e-3)
        }
    }

    #[test]
    fn hessian_weight_is_positive_exactly_inside_the_ellipse() {
        let r = rec(2.0, 1.0);
        let (u, v) = (r.axis, r.n.cross(r.axis));
        for k in [1.0, 2.0] {
            let w = HessianWeight { k, scene: None };
            let (a, b) = (2.0 / k, 1.0 / k);
            for (dir, semi) in [(u, a), (-u, a), (v, b), (-v, b)] {
                assert!(w.weight(&r, dir * semi * 0.99, Vec3A::Z) > 0.0, "k {k}");
                assert!(w.weight(&r, dir * semi * 1.01, Vec3A::Z) <= 0.0, "k {k}");
            }
            // Halfway out along a diagonal of the ellipse: ε_p = 0.5 exactly.
            let x = (u * a + v * b) * std::f32::consts::FRAC_1_SQRT_2 * 0.5;
            assert!((w.weight(&r, x, Vec3A::Z) - 0.5).abs() < 1e-5);
        }
    }

    #[test]
    fn hessian_weight_on_a_circle_is_tabellion_lamorlette() {
        let r = rec(0.5, 0.5);
        let (h, tl) = (HessianWeight { k: 1.5, scene: None }, TabellionLamorlette { k: 1.5 });
        for x in [Vec3A::new(0.1, 0.05, 0.0), Vec3A::new(-0.2, 0.1, 0.0), Vec3A::new(0.0, 0.4, 0.0)] {
            for n in [Vec3A::Z, Vec3A::new(0.05, 0.0, 1.0).normalize()] {
                assert!((h.weight(&r, x, n) - tl.weight(&r, x, n)).abs() < 1e-5, "{x} {n}");
            }
        }
    }
}
