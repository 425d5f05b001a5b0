//! An environment: radiance by direction from an equirectangular image (read as
//! Mitsuba 3's `envmap` reads it: bilinear, rows on nodes from pole to pole, see
//! [`bilinear`]) or from the CIE sky ([`super::sky`]), scaled and turned about +Y,
//! and importance sampled.
//!
//! Sampling (pbrt-v4 §12.5, "Image infinite lights", on the equirectangular map):
//! a piecewise-constant 2D density p(u, v) over the map, each cell's weight the
//! largest luminance its bilinear values blend times sin θ, so that the
//! solid-angle density p(ω) = p(u, v) / (2π² sin θ) follows the light. The sky's radiance is the
//! analytic formula; its density is tabulated from it on a fixed grid, so its
//! estimates are unbiased and its variance small.

use super::sky::CieSky;
use super::{from_uv, to_uv};
use crate::sampling::Distribution2D;
use crate::sampling::luminance;
use glam::{Vec2, Vec3A};
use std::f32::consts::PI;
use std::sync::Arc;

/// Where an environment's radiance comes from.
#[derive(Clone, Debug)]
enum Source {
    /// Linear RGB texels, row 0 at the top (+Y), `w × h`.
    Image { w: usize, h: usize, texels: Arc<Vec<Vec3A>> },
    /// The CIE sky, evaluated exactly.
    Sky(CieSky),
}

/// Mitsuba 3's reading of an equirectangular image at (u, v): bilinear, the
/// columns centred on their texels and periodic in u, the rows on nodes
/// v = r/(h − 1) (row 0 at the zenith, the last at the nadir), clamped in v.
#[inline]
fn bilinear(w: usize, h: usize, texels: &[Vec3A], uv: Vec2) -> Vec3A {
    let x = uv.x * w as f32 - 0.5;
    let x0 = x.floor();
    let fx = x - x0;
    let c0 = (x0 as isize).rem_euclid(w as isize) as usize;
    let c1 = (c0 + 1) % w;
    let y = (uv.y * (h - 1) as f32).clamp(0.0, (h - 1) as f32);
    let r0 = (y as usize).min(h - 2);
    let fy = y - r0 as f32;
    let at = |r: usize, c: usize| texels[r * w + c];
    let top = at(r0, c0) * (1.0 - fx) + at(r0, c1) * fx;
    let bottom = at(r0 + 1, c0) * (1.0 - fx) + at(r0 + 1, c1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// ∫ L dω of the bilinear reading: in u a tent integrates as a box; in θ row r is
/// a tent on the nodes θ_r = rΔ, Δ = π/(h − 1), weighted by sin θ:
/// ∫ tent_r(θ) sin θ dθ = 2 sin θ_r (1 − cos Δ)/Δ inside, 1 − sin Δ/Δ at a pole.
fn image_integral(w: usize, h: usize, texels: &[Vec3A]) -> Vec3A {
    let delta = PI / (h - 1) as f32;
    let mut sum = Vec3A::ZERO;
    for r in 0..h {
        let weight = if r == 0 || r == h - 1 {
            1.0 - delta.sin() / delta
        } else {
            2.0 * (r as f32 * delta).sin() * (1.0 - delta.cos()) / delta
        };
        let row: Vec3A = texels[r * w..(r + 1) * w].iter().copied().sum();
        sum += row * weight;
    }
    sum * (2.0 * PI / w as f32)
}

/// The grid the sky's sampling density is tabulated on (columns × rows).
const SKY_GRID: (usize, usize) = (512, 256);

/// An environment light.
#[derive(Clone, Debug)]
pub struct Environment {
    source: Source,
    /// Radiance multiplier (RGB).
    scale: Vec3A,
    /// cos and sin of the turn about +Y (to_world = R_y(angle), as Mitsuba's).
    turn: (f32, f32),
    angle_deg: f32,
    sampler: Distribution2D,
    /// ∫ L dω (RGB), scale included.
    integral: Vec3A,
}

impl Environment {
    /// An image environment; `None` when every texel is black. The texels must be
    /// finite and non-negative and the image at least 1 × 2 (the scene file's reader
    /// checks them).
    pub fn image(w: usize, h: usize, texels: Vec<Vec3A>, scale: Vec3A, angle_deg: f32) -> Option<Self> {
        let lum: Vec<f32> = texels.iter().map(|t| luminance(*t * scale)).collect();
        let integral = image_integral(w, h, &texels) * scale;
        // The sampling grid: w columns, h − 1 bands between the rows' nodes. A cell
        // takes the largest luminance of the texels its bilinear values blend
        // (columns c−1, c, c+1 of rows r and r+1), so the density covers every
        // direction with light.
        let bands = h - 1;
        let mut weights = Vec::with_capacity(w * bands);
        for r in 0..bands {
            let sin_mid = (PI * (r as f32 + 0.5) / bands as f32).sin();
            for c in 0..w {
                let mut m = 0.0f32;
                for row in [r, r + 1] {
                    for col in [c + w - 1, c, c + 1] {
                        m = m.max(lum[row * w + col % w]);
                    }
                }
                weights.push(m * sin_mid);
            }
        }
        let source = Source::Image { w, h, texels: Arc::new(texels) };
        Self::with_sampler(source, &weights, w, bands, scale, angle_deg, integral)
    }

    /// The CIE sky as an environment.
    pub fn sky(sky: CieSky, scale: Vec3A) -> Option<Self> {
        let (w, h) = SKY_GRID;
        let mut weights = Vec::with_capacity(w * h);
        let mut integral = Vec3A::ZERO;
        for j in 0..h {
            let (t0, t1) = (PI * j as f32 / h as f32, PI * (j + 1) as f32 / h as f32);
            // The solid angle of a cell of this row: Δφ (cos θ₀ − cos θ₁).
            let d_omega = 2.0 * PI / w as f32 * (t0.cos() - t1.cos());
            let sin_mid = (0.5 * (t0 + t1)).sin();
            for i in 0..w {
                // The mean of 2 × 2 points in the cell.
                let mut l = Vec3A::ZERO;
                for (a, b) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    let uv = Vec2::new((i as f32 + a) / w as f32, (j as f32 + b) / h as f32);
                    l += sky.radiance(from_uv(uv).0) * scale * 0.25;
                }
                integral += l * d_omega;
                weights.push(luminance(l) * sin_mid);
            }
        }
        // The sky is never zero where its table is: a floor keeps every direction
        // reachable should a cell's mean round to zero.
        let floor = 1e-4 * weights.iter().copied().fold(0.0, f32::max);
        weights.iter_mut().for_each(|x| *x = x.max(floor));
        Self::with_sampler(Source::Sky(sky), &weights, w, h, scale, 0.0, integral)
    }

    fn with_sampler(
        source: Source,
        weights: &[f32],
        w: usize,
        h: usize,
        scale: Vec3A,
        angle_deg: f32,
        integral: Vec3A,
    ) -> Option<Self> {
        let sampler = Distribution2D::new(weights, w, h)?;
        let a = angle_deg.to_radians();
        Some(Self { source, scale, turn: (a.cos(), a.sin()), angle_deg, sampler, integral })
    }

    /// This environment turned by a further `turn_deg` about +Y, its radiance
    /// times `scale`, and (a sky) its sun toward `sun` with the suns' horizontal
    /// irradiance `sun_horizontal`: what a live change of the lights makes. An
    /// image keeps its sampler (a turn and a uniform scale leave the density in the
    /// map's frame as it was); a sky is tabulated again for its new sun.
    pub fn adjusted(&self, turn_deg: f32, scale: f32, sun: Vec3A, sun_horizontal: f32) -> Option<Self> {
        match &self.source {
            Source::Image { .. } => {
                let a = (self.angle_deg + turn_deg).to_radians();
                Some(Self {
                    scale: self.scale * scale,
                    turn: (a.cos(), a.sin()),
                    angle_deg: self.angle_deg + turn_deg,
                    integral: self.integral * scale,
                    ..self.clone()
                })
            }
            Source::Sky(sky) => Self::sky(sky.with_sun(sun, sun_horizontal), self.scale * scale),
        }
    }

    /// The sky's sun direction (None for an image).
    pub fn sky_sun(&self) -> Option<Vec3A> {
        match &self.source {
            Source::Sky(s) => Some(s.sun()),
            Source::Image { .. } => None,
        }
    }

    /// World direction → the map's own frame (R_y(−angle)).
    #[inline]
    fn to_local(&self, d: Vec3A) -> Vec3A {
        let (c, s) = self.turn;
        Vec3A::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)
    }

    /// The map's frame → world (R_y(angle)).
    #[inline]
    fn to_world(&self, d: Vec3A) -> Vec3A {
        let (c, s) = self.turn;
        Vec3A::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
    }

    /// Radiance from world direction `d`.
    #[inline]
    pub fn le(&self, d: Vec3A) -> Vec3A {
        let local = self.to_local(d);
        let l = match &self.source {
            Source::Image { w, h, texels } => bilinear(*w, *h, texels, to_uv(local)),
            Source::Sky(s) => s.radiance(local),
        };
        l * self.scale
    }

    /// Solid-angle density of [`Environment::sample`] at world direction `d`.
    #[inline]
    pub fn pdf(&self, d: Vec3A) -> f32 {
        // sin θ from v, as the sample's: √(1 − y²) loses its digits near a pole.
        let uv = to_uv(self.to_local(d));
        let sin_theta = (PI * uv.y).sin();
        if !(sin_theta > 0.0) {
            return 0.0;
        }
        self.sampler.pdf(uv) / (2.0 * PI * PI * sin_theta)
    }

    /// A world direction, its radiance and density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec3A, Vec3A, f32) {
        let (uv, p) = self.sampler.sample(u);
        let (local, sin_theta) = from_uv(uv);
        if !(sin_theta > 0.0) {
            return (Vec3A::Y, Vec3A::ZERO, 0.0);
        }
        let d = self.to_world(local);
        (d, self.le(d), p / (2.0 * PI * PI * sin_theta))
    }

    /// An image environment's size, texels, scale and turn (degrees); `None` for
    /// the sky.
    pub fn as_image(&self) -> Option<(usize, usize, &[Vec3A], Vec3A, f32)> {
        match &self.source {
            Source::Image { w, h, texels } => Some((*w, *h, texels.as_slice(), self.scale, self.angle_deg)),
            Source::Sky(_) => None,
        }
    }

    /// ∫ L dω over the sphere (RGB).
    pub fn integral(&self) -> Vec3A {
        self.integral
    }

    /// What defines the light, for the cache file's key.
    pub fn digest_words(&self) -> Vec<f32> {
        let mut words = vec![self.angle_deg];
        words.extend(self.scale.to_array());
        match &self.source {
            Source::Image { w, h, texels } => {
                words.extend([*w as f32, *h as f32]);
                words.extend(texels.iter().flat_map(|t| t.to_array()));
            }
            Source::Sky(s) => words.extend(s.digest_words()),
        }
        words
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    /// A small map with a bright block, turned by 30°.
    fn map() -> Environment {
        let (w, h) = (16, 8);
        let texels = (0..w * h)
            .map(|k| {
                let (i, j) = (k % w, k / w);
                if (5..8).contains(&i) && (2..4).contains(&j) { Vec3A::new(40.0, 20.0, 5.0) } else { Vec3A::splat(0.5) }
            })
            .collect();
        Environment::image(w, h, texels, Vec3A::splat(2.0), 30.0).unwrap()
    }

    #[test]
    fn pdf_integrates_to_one_over_the_sphere() {
        // A midpoint rule in (θ, φ), dω = sin θ dθ dφ (the sin θ cancels the
        // density's 1/sin θ, so the integrand is smooth within a cell), on a grid
        // whose lines fall on the sampling cells' edges (7 bands × 100 rows; 16
        // columns × 45, and the 30° turn is 60 columns): only the sin θ within each
        // cell is left to the rule, an error of order (Δθ)² ≈ 2e-5.
        let e = map();
        let (nu, nv) = (720, 700);
        let mut sum = 0.0f64;
        for j in 0..nv {
            let theta = PI * (j as f32 + 0.5) / nv as f32;
            let (st, ct) = theta.sin_cos();
            for i in 0..nu {
                let phi = 2.0 * PI * (i as f32 + 0.5) / nu as f32;
                let d = Vec3A::new(st * phi.cos(), ct, st * phi.sin());
                let d_omega = st as f64 * (PI as f64 / nv as f64) * (2.0 * PI as f64 / nu as f64);
                sum += e.pdf(d) as f64 * d_omega;
            }
        }
        assert!((sum - 1.0).abs() < 1e-4, "∫ p dω = {sum}");
    }

    #[test]
    fn samples_follow_the_density_and_estimate_the_integral() {
        // Samples' density is the returned one (it equals pdf(d)), and the estimator
        // L/p of ∫ L dω matches the bilinear map's exact integral; the density
        // follows each cell's brightest texel, so L/p stays within a factor of
        // about 80 of its mean and 100 000 samples put its relative standard
        // error near 0.2 %, well below the 1 % asked.
        let e = map();
        let mut rng = Rng::from_seed(5);
        let n = 100_000;
        let mut est = Vec3A::ZERO;
        let mut off = 0;
        for _ in 0..n {
            let (d, l, p) = e.sample(rng.uniform2());
            // A point on a cell's edge may round into the neighbour cell when its
            // direction is mapped back: rare, and never far.
            off += usize::from((p - e.pdf(d)).abs() > 1e-3 * p);
            assert!((l - e.le(d)).abs().max_element() <= 1e-4 * l.max_element());
            est += l / p;
        }
        assert!(off < n / 1000, "{off} samples whose density is not the pdf at their direction");
        let est = est / n as f32;
        let rel = ((est - e.integral()) / e.integral()).abs().max_element();
        assert!(rel < 0.01, "{est} vs {}", e.integral());
    }

    #[test]
    fn sampled_directions_match_the_pdf_in_a_chi_square_test() {
        // Directions binned on a world-space grid of 12 × 6 cells in (φ, θ) that
        // does not follow the map's cells (the map is turned by 30°): the expected
        // count of a cell is N ∫ p dω over it (a 40 × 40 midpoint rule inside each
        // cell, dω = sin θ dθ dφ; its error is far below the counts' noise), and
        // the counts must pass a chi-square test with 71 degrees of freedom
        // (P(χ² > 112) ≈ 0.001).
        let e = map();
        let (nphi, ntheta, sub) = (12usize, 6usize, 40usize);
        let mut expected = vec![0.0f64; nphi * ntheta];
        for (k, cell) in expected.iter_mut().enumerate() {
            let (i, j) = (k % nphi, k / nphi);
            for a in 0..sub {
                for b in 0..sub {
                    let phi = 2.0 * PI * (i as f32 + (a as f32 + 0.5) / sub as f32) / nphi as f32;
                    let theta = PI * (j as f32 + (b as f32 + 0.5) / sub as f32) / ntheta as f32;
                    let d = Vec3A::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                    let d_omega = theta.sin() * (2.0 * PI / (nphi * sub) as f32) * (PI / (ntheta * sub) as f32);
                    *cell += (e.pdf(d) * d_omega) as f64;
                }
            }
        }
        let total: f64 = expected.iter().sum();
        assert!((total - 1.0).abs() < 2e-3, "the cells' probabilities sum to {total}");
        let n = 200_000;
        let mut counts = vec![0.0f64; nphi * ntheta];
        let mut rng = Rng::from_seed(11);
        for _ in 0..n {
            let (d, _, _) = e.sample(rng.uniform2());
            let mut phi = d.z.atan2(d.x);
            if phi < 0.0 {
                phi += 2.0 * PI;
            }
            let theta = d.y.clamp(-1.0, 1.0).acos();
            let i = ((phi / (2.0 * PI) * nphi as f32) as usize).min(nphi - 1);
            let j = ((theta / PI * ntheta as f32) as usize).min(ntheta - 1);
            counts[j * nphi + i] += 1.0;
        }
        let chi2: f64 = counts
            .iter()
            .zip(&expected)
            .map(|(c, p)| {
                let want = p * n as f64;
                (c - want).powi(2) / want
            })
            .sum();
        assert!(chi2 < 112.0, "chi-square {chi2}");
    }

    #[test]
    fn the_turn_moves_the_map_about_plus_y() {
        // A turn by 30° about +Y carries the map's own +Z direction to
        // R_y(30°)·Z = (sin 30°, 0, cos 30°).
        let e = map();
        let local = Vec3A::new(0.2, 0.5, -0.8).normalize();
        let world = e.to_world(local);
        assert!((e.to_local(world) - local).length() < 1e-6);
        let z = e.to_world(Vec3A::Z);
        assert!((z - Vec3A::new(0.5, 0.0, 3f32.sqrt() / 2.0)).length() < 1e-6);
    }
}
