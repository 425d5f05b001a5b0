//! The irradiance record: one final gather at a surface point, with its gradients,
//! its validity radii (an ellipse for the Hessian strategy) and its leak-test corral,
//! and the passes a record may come from.

use glam::Vec3A;
use serde::{Deserialize, Serialize};

/// One irradiance record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Position (world).
    pub p: Vec3A,
    /// Unit normal of the hemisphere gathered (the unperturbed geometric normal).
    pub n: Vec3A,
    /// RGB irradiance.
    pub e: Vec3A,
    /// Rotation gradient per RGB channel: E(n′) ≈ E + (n × n′)·∇r.
    pub grad_r: [Vec3A; 3],
    /// Translation gradient per RGB channel (world, in the tangent plane):
    /// E(x) ≈ E + (x − p)·∇t.
    pub grad_t: [Vec3A; 3],
    /// Harmonic-mean or minimum hit distance of the gather rays (unclamped; ∞ when
    /// every ray escaped).
    pub r_i: f32,
    /// The validity radius R± after the pixel clamps, the gradient limit and
    /// neighbour clamping (world units). Independent of K.
    pub radius: f32,
    /// World size of one pixel at p (the unit of the clamps).
    pub pixel_size: f32,
    /// The pass that made it: 0–4 the prepass levels (16, 8, 4, 2, 1 px), 5 the final pass.
    pub pass: u8,
    /// The second validity radius, along `n × axis` (≤ `radius`). Equal to `radius`
    /// for the isotropic (split-sphere) records; the Hessian strategy's records are
    /// ellipses with semi-axes `radius` along `axis` and `radius2` across it.
    pub radius2: f32,
    /// Unit tangent of the major axis (the direction `radius` applies along).
    pub axis: Vec3A,
    /// The leak test's corral: bit s set when gather rays near the horizon in sector
    /// s (of 32, azimuth measured from `axis` towards `n × axis`) hit a surface within
    /// twice the radius, so a lookup from that direction may be behind a wall
    /// ([`weight::HessianWeight`] traces a short ray to decide).
    pub corral: u32,
    /// The nearest distance, along the tangent plane, at which a corralled ray hit
    /// (∞ without corral): a lookup closer to the record than that is in front of
    /// every blocker and needs no leak test.
    pub corral_dist: f32,
}

/// Passes a record may come from: the prepass levels, then the final pass.
pub const PREPASS_SPACINGS: [u32; 5] = [16, 8, 4, 2, 1];
pub const FINAL_PASS: u8 = PREPASS_SPACINGS.len() as u8;

/// Sectors of [`Record::corral`].
pub const CORRAL_SECTORS: u32 = 32;

impl Record {
    /// An isotropic record of irradiance `e` at p (normal n) with validity radius
    /// `radius` and pixel size `pixel_size`: no gradients, no corral, made by pass 0,
    /// R_i = radius. The one constructor the tests' fixtures start from.
    pub fn isotropic(p: Vec3A, n: Vec3A, e: Vec3A, radius: f32, pixel_size: f32) -> Self {
        Self {
            p,
            n,
            e,
            grad_r: [Vec3A::ZERO; 3],
            grad_t: [Vec3A::ZERO; 3],
            r_i: radius,
            radius,
            pixel_size,
            pass: 0,
            radius2: radius,
            axis: crate::sampling::basis(n).0,
            corral: 0,
            corral_dist: f32::INFINITY,
        }
    }

    /// The sector of [`Record::corral`] that the tangent direction d (from p) falls in.
    #[inline]
    pub fn corral_sector(&self, d: Vec3A) -> u32 {
        let (u, v) = (d.dot(self.axis), d.dot(self.n.cross(self.axis)));
        let phi = v.atan2(u).rem_euclid(std::f32::consts::TAU);
        ((phi / std::f32::consts::TAU * CORRAL_SECTORS as f32) as u32).min(CORRAL_SECTORS - 1)
    }

    /// Whether x lies in a blocked sector of the record's corral, beyond the nearest
    /// blocker's half distance (the cells sample the blockers coarsely: a margin).
    #[inline]
    pub fn corralled(&self, x: Vec3A) -> bool {
        let d = x - self.p;
        self.corral != 0
            && d.length_squared() > 0.25 * self.corral_dist * self.corral_dist
            && self.corral & (1 << self.corral_sector(d)) != 0
    }

    /// The normalised elliptical distance of x from the record at `reach` (1/K):
    /// √((Δ·u / s_1)² + (Δ·v / s_2)² + (Δ·n / s_2)²) for Δ = x − p, u the axis,
    /// v = n × u, and semi-axes s_k = max(R_k · reach, pixel). 1 on the rim, < 1
    /// inside; the offset off the tangent plane counts against the minor axis.
    #[inline]
    pub fn ellipse_distance(&self, reach: f32, x: Vec3A) -> f32 {
        let d = x - self.p;
        let s1 = (self.radius * reach).max(self.pixel_size);
        let s2 = (self.radius2 * reach).max(self.pixel_size);
        let (a, b, c) = (d.dot(self.axis) / s1, d.dot(self.n.cross(self.axis)) / s2, d.dot(self.n) / s2);
        (a * a + b * b + c * c).sqrt()
    }

    /// The record keyed at point `p` with unit normal `n` instead of where it was
    /// gathered (see [`cache`]'s keys): its value carried from its own normal n_i to
    /// n by the rotation gradient, E′ = E + (n_i × n)·∇r per channel, clamped at
    /// zero (Ward & Heckbert 1992, as each lookup carries a record to a shading
    /// normal), and its axis laid into the new tangent plane. The gradients stay:
    /// to first order they hold about either normal.
    pub fn keyed(self, p: Vec3A, n: Vec3A) -> Record {
        let rot = self.n.cross(n);
        let mut e = self.e;
        for c in 0..3 {
            e[c] += rot.dot(self.grad_r[c]);
        }
        let axis = (self.axis - n * n.dot(self.axis)).normalize_or(crate::sampling::basis(n).0);
        Record { p, n, e: e.max(Vec3A::ZERO), axis, ..self }
    }

    /// Scales both radii by f (neighbour clamping keeps the ellipse's shape).
    pub fn scale_radii(&mut self, f: f32) {
        self.radius *= f;
        self.radius2 *= f;
    }

    /// The largest relative translation-gradient magnitude, ‖∇t E_c‖·R / E_c over the
    /// channels: how much the record's value changes across its disc (0 = flat).
    pub fn gradient_magnitude(&self) -> f32 {
        let mut g: f32 = 0.0;
        for c in 0..3 {
            let e = self.e[c];
            if e > 0.0 {
                g = g.max(self.grad_t[c].length() * self.radius / e);
            }
        }
        if g.is_finite() { g } else { 0.0 }
    }
}
