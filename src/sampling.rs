//! Random number streams and the warps that turn uniform numbers into directions
//! and points.
//!
//! Owns: the per-pixel / per-photon RNG streams (PCG32 from `rand_pcg`, seeded so a
//! render is deterministic for a given seed whatever the thread count), the
//! low-discrepancy dimensions of a camera sample ([`Sobol`]), and the sampling warps
//! with their densities. Must not touch: scenes, rays or images.

use glam::{Vec2, Vec3A};
use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg32;
use std::f32::consts::PI;

/// One independent stream of uniform numbers in [0, 1).
pub struct Rng(Pcg32);

/// Per-sample state handed to an estimator: its random stream, the low-discrepancy
/// dimensions of a camera sample where it has them, and the rays it traced.
pub struct SampleContext {
    pub rng: Rng,
    /// All rays traced for this sample.
    pub rays: u64,
    /// Of those, final-gather rays.
    pub gather_rays: u64,
    sobol: Option<Sobol>,
}

impl SampleContext {
    pub fn new(rng: Rng) -> Self {
        Self { rng, rays: 0, gather_rays: 0, sobol: None }
    }

    /// The context with the camera sample's first dimensions from `sobol`.
    pub fn with_sobol(self, sobol: Option<Sobol>) -> Self {
        Self { sobol, ..self }
    }

    /// Moves on to sample `index` of the pixel's sequence (loops that take several
    /// samples per pixel in one context); a no-op without one.
    pub fn start_sample(&mut self, index: u32) {
        self.sobol = self.sobol.and_then(|s| s.at(index));
    }

    /// The sample's next dimension: from its [`Sobol`] sequence while it lasts, then
    /// from the stream. Estimators draw their per-sample decisions through this
    /// (pixel position, light sample, bounce direction, roulette) in a fixed order,
    /// so the same dimension means the same decision in every sample of a pixel.
    #[inline]
    pub fn sample_1d(&mut self) -> f32 {
        match self.sobol.as_mut().and_then(Sobol::next) {
            Some(u) => u,
            None => self.rng.uniform(),
        }
    }

    /// Two dimensions, a 2D-stratified pair of one [`Sobol`] set where it has them.
    #[inline]
    pub fn sample_2d(&mut self) -> Vec2 {
        if let Some(s) = self.sobol.as_mut() {
            s.align_pair();
        }
        let u = self.sample_1d();
        Vec2::new(u, self.sample_1d())
    }
}

/// The first [`Sobol::DIMENSIONS`] dimensions of a pixel's samples: an Owen-scrambled
/// Sobol sequence (Burley 2020, "Practical Hash-based Owen Scrambling", JCGT 9(4), by
/// the `sobol_burley` crate), one per pixel and seed, indexed by the sample (a
/// progressive render's pass), padded in sets of four dimensions each scrambled
/// with its own seed (Burley's §4: each set is stratified within itself and
/// independent of the others). Each pixel's estimate stays unbiased (every point is
/// uniform), and its error falls faster than with independent numbers where the
/// integrand is smooth in those dimensions: the pixel footprint, the light sample,
/// the first bounces. Renders with different seeds remain independent.
///
/// In halves ([`Sobol::halves`]) the even and the odd samples are two such
/// sequences, each scrambled with its own seed: a progressive render's even passes
/// and odd passes are then two independent estimates of the pixel, each stratified
/// within itself, which the error estimate's noise part needs
/// ([`crate::render::estimate`]: with one sequence the two halves' points are
/// stratified against each other and their difference overstates the noise of
/// the mean). One sequence stratifies the whole pixel, two only each half: the
/// price is measured in `docs/results/estimate.md`.
#[derive(Clone, Copy, Debug)]
pub struct Sobol {
    seed: u32,
    index: u32,
    /// Two interleaved sequences (even and odd samples) instead of one.
    halves: bool,
    dim: u32,
    /// The current set's four values (computed together, when its first is drawn).
    set: [f32; 4],
}

impl Sobol {
    /// Dimensions taken from the sequence; later ones come from the stream. 24
    /// reach the path tracer's third bounce and its first Russian roulette (the
    /// pixel 2, then per bounce the emitter 1, its point 2, the direction 2 and from
    /// the third on the roulette 1, each pair starting on an even dimension).
    /// Stratifying those decisions lowers the path tracer's error for little more
    /// time; other counts did no better
    /// (`docs/defaults.md#sobol-dimensions`).
    pub const DIMENSIONS: u32 = 24;
    /// The crate's longest sequence: samples from this index on use the stream.
    pub const SAMPLES: u32 = 1 << 16;

    /// Sample `index` of pixel `pixel`'s sequence for `seed` (`None` past
    /// [`Sobol::SAMPLES`]).
    pub fn new(seed: u64, pixel: u64, index: u32) -> Option<Self> {
        let h = Rng::new(seed, pixel, 0x0005_0b01).0.next_u32();
        Self { seed: h, index: 0, halves: false, dim: 0, set: [0.0; 4] }.at(index)
    }

    /// As [`Sobol::new`], the even and the odd samples two independent sequences.
    pub fn halves(seed: u64, pixel: u64, index: u32) -> Option<Self> {
        Self::new(seed, pixel, index).map(|s| Self { halves: true, ..s })
    }

    fn at(self, index: u32) -> Option<Self> {
        (index < Self::SAMPLES).then_some(Self { index, dim: 0, ..self })
    }

    /// Skips to an even dimension, so a pair shares a set and is 2D-stratified.
    fn align_pair(&mut self) {
        self.dim += self.dim & 1;
    }

    fn next(&mut self) -> Option<f32> {
        let d = self.dim;
        if d >= Self::DIMENSIONS {
            return None;
        }
        self.dim += 1;
        if d & 3 == 0 {
            let set_seed = self.seed.wrapping_add((d >> 2).wrapping_mul(0x9e37_79b9));
            self.set = if self.halves {
                // Sample i is point i/2 of the sequence of half i mod 2, each
                // half scrambled with its own seed.
                let half = (self.index & 1).wrapping_mul(0x68e3_1da4);
                sobol_burley::sample_4d(self.index >> 1, 0, set_seed ^ half)
            } else {
                sobol_burley::sample_4d(self.index, 0, set_seed)
            };
        }
        Some(self.set[(d & 3) as usize])
    }
}

impl Rng {
    /// A stream identified by a seed and two stream coordinates (e.g. pixel index and
    /// pass), so that every pixel of every pass draws the same numbers regardless of
    /// which thread renders it.
    pub fn new(seed: u64, a: u64, b: u64) -> Self {
        // SplitMix64 finaliser to decorrelate nearby (seed, a, b) triples.
        fn mix(mut z: u64) -> u64 {
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }
        let state = mix(seed ^ mix(a.wrapping_add(0x9e37_79b9_7f4a_7c15)));
        let stream = mix(b ^ mix(seed.rotate_left(17)));
        Rng(Pcg32::new(state, stream))
    }

    /// A stream from a plain 64-bit seed (tests, one-off estimators).
    pub fn from_seed(seed: u64) -> Self {
        Rng(Pcg32::seed_from_u64(seed))
    }

    /// A uniform number in [0, 1): the top 24 bits of a 32-bit draw, so that the
    /// result is exactly representable and never rounds up to 1.
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.0.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Two uniform numbers.
    #[inline]
    pub fn uniform2(&mut self) -> Vec2 {
        Vec2::new(self.uniform(), self.uniform())
    }
}

/// An orthonormal basis around a unit normal n (Duff et al. 2017, "Building an
/// orthonormal basis, revisited"): returns (t, b) with t × b = n.
#[inline]
pub fn basis(n: Vec3A) -> (Vec3A, Vec3A) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = Vec3A::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

/// Maps a direction given in the local frame (t, b, n) to world space.
#[inline]
pub fn to_world(local: Vec3A, n: Vec3A) -> Vec3A {
    let (t, b) = basis(n);
    t * local.x + b * local.y + n * local.z
}

/// Cosine-weighted hemisphere direction around +z (Malley's method):
/// θ = asin √u₁, φ = 2π u₂, density p(ω) = cos θ / π.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let r = u.x.sqrt();
    let phi = 2.0 * PI * u.y;
    let z = (1.0 - u.x).max(0.0).sqrt();
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

/// Rec. 709 luminance of a linear RGB value (the weight lights and samples are
/// chosen by).
#[inline]
pub fn luminance(c: Vec3A) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Uniform direction on the unit sphere: z = 1 − 2u₁, φ = 2π u₂, density 1/(4π).
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3A {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

/// Uniform direction in the cone of half-angle θₘ about +z (cos θₘ = `cos_max`):
/// cos θ = 1 − u₁ (1 − cos θₘ), φ = 2π u₂; the direction and its density
/// 1/(2π (1 − cos θₘ)).
#[inline]
pub fn uniform_cone(u: Vec2, cos_max: f32) -> (Vec3A, f32) {
    let one_minus = 1.0 - cos_max;
    let z = 1.0 - u.x * one_minus;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    (Vec3A::new(r * phi.cos(), r * phi.sin(), z), 1.0 / (2.0 * PI * one_minus))
}

/// Uniform point on a triangle (Turk 1990): barycentrics (1 − √u₁, √u₁ (1 − u₂),
/// √u₁ u₂), density 1/area.
#[inline]
pub fn uniform_triangle(u: Vec2) -> (f32, f32, f32) {
    let s = u.x.sqrt();
    (1.0 - s, s * (1.0 - u.y), s * u.y)
}

/// The power heuristic with β = 2 (Veach 1997): w = p_a² / (p_a² + p_b²).
#[inline]
pub fn power_heuristic(pa: f32, pb: f32) -> f32 {
    let a = pa * pa;
    let b = pb * pb;
    if a + b > 0.0 { a / (a + b) } else { 0.0 }
}

/// A discrete distribution sampled by inversion of its cumulative sum.
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    cdf: Vec<f32>,
    pdf: Vec<f32>,
}

impl Distribution1D {
    /// Builds the distribution from non-negative weights; `None` if they sum to zero
    /// or any is not finite.
    pub fn new(weights: &[f32]) -> Option<Self> {
        let total: f64 = weights.iter().map(|&w| w as f64).sum();
        if !(total.is_finite() && total > 0.0) || weights.iter().any(|w| *w < 0.0) {
            return None;
        }
        let mut acc = 0.0f64;
        let mut cdf = Vec::with_capacity(weights.len());
        for &w in weights {
            acc += w as f64;
            cdf.push((acc / total) as f32);
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        let pdf = weights.iter().map(|&w| (w as f64 / total) as f32).collect();
        Some(Self { cdf, pdf })
    }

    /// Returns an index with probability proportional to its weight, and that
    /// probability.
    #[inline]
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let i = self.cdf.partition_point(|&c| c <= u).min(self.cdf.len() - 1);
        // Zero-weight entries share their cdf value with a predecessor and are never
        // selected by the strict comparison above.
        (i, self.pdf[i])
    }

    /// The probability of index i.
    #[inline]
    pub fn pdf(&self, i: usize) -> f32 {
        self.pdf[i]
    }

    /// Treats the weights as a piecewise-constant density on [0, 1) (entry i covers
    /// [i/n, (i+1)/n)) and inverts its cdf: the point x, its density n·Pᵢ, and i.
    /// The offset within the entry, (u − cdf(i−1))/Pᵢ, keeps u's stratification.
    #[inline]
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let (i, p) = self.sample(u);
        let below = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let du = ((u - below) / p).clamp(0.0, ONE_BELOW);
        let n = self.pdf.len() as f32;
        (((i as f32 + du) / n).min(ONE_BELOW), p * n, i)
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.pdf.len()
    }

    /// Whether the distribution has no entries.
    pub fn is_empty(&self) -> bool {
        self.pdf.is_empty()
    }
}

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

/// A piecewise-constant density on the unit square from a grid of weights (row v of
/// width `w`, `h` rows): a marginal over the rows, then a conditional within the row
/// (pbrt-v4 §A.5.6, "PiecewiseConstant2D").
#[derive(Clone, Debug)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
    w: usize,
    h: usize,
}

impl Distribution2D {
    /// From `w × h` non-negative weights, row-major (row 0 first); `None` if they
    /// sum to zero or any is negative or not finite. A row of zeros is never drawn.
    pub fn new(weights: &[f32], w: usize, h: usize) -> Option<Self> {
        if w == 0 || h == 0 || weights.len() != w * h || weights.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return None;
        }
        let mut row_sums = Vec::with_capacity(h);
        let mut rows = Vec::with_capacity(h);
        for r in weights.chunks_exact(w) {
            let sum: f64 = r.iter().map(|&x| x as f64).sum();
            row_sums.push(sum as f32);
            // A zero row still needs a distribution to index: a uniform one.
            rows.push(Distribution1D::new(r).unwrap_or_else(|| Distribution1D::new(&vec![1.0; w]).expect("uniform")));
        }
        let marginal = Distribution1D::new(&row_sums)?;
        Some(Self { rows, marginal, w, h })
    }

    /// A point (u, v) of the unit square and its density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (v, pv, row) = self.marginal.sample_continuous(u.y);
        let (x, pu, _) = self.rows[row].sample_continuous(u.x);
        (Vec2::new(x, v), pv * pu)
    }

    /// The density at (u, v) of the unit square.
    #[inline]
    pub fn pdf(&self, uv: Vec2) -> f32 {
        let col = ((uv.x * self.w as f32) as usize).min(self.w - 1);
        let row = ((uv.y * self.h as f32) as usize).min(self.h - 1);
        self.marginal.pdf(row) * self.h as f32 * self.rows[row].pdf(col) * self.w as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixels_sobol_pairs_are_stratified_and_continue_across_passes() {
        // Owen-scrambled Sobol keeps the (0, 2)-net property of dimensions (0, 1) and
        // of (2, 3): the first 16 samples (16 passes, one sample each) put exactly
        // one point in each cell of a 4 × 4 grid. Independent numbers would leave a
        // cell empty with probability 1 − 16!/16¹⁶ ≈ 1.
        for (seed, pixel) in [(0, 0), (7, 12_345)] {
            for pair in 0..2 {
                let mut cells = [0u32; 16];
                for pass in 0..16 {
                    let mut ctx = SampleContext::new(Rng::new(seed, pixel, pass as u64))
                        .with_sobol(Sobol::new(seed, pixel, pass));
                    let mut uv = ctx.sample_2d();
                    if pair == 1 {
                        uv = ctx.sample_2d();
                    }
                    assert!(uv.min_element() >= 0.0 && uv.max_element() < 1.0);
                    cells[(uv.x * 4.0) as usize + 4 * (uv.y * 4.0) as usize] += 1;
                }
                assert_eq!(cells, [1; 16], "seed {seed} pixel {pixel} pair {pair}");
            }
        }
    }

    #[test]
    fn sobol_dimensions_end_in_the_stream_and_a_1d_draw_keeps_pairs_aligned() {
        let mut a = SampleContext::new(Rng::from_seed(3)).with_sobol(Sobol::new(1, 2, 5));
        let mut b = SampleContext::new(Rng::from_seed(3)).with_sobol(Sobol::new(1, 2, 5));
        // One 1D draw, then a pair: the pair skips to dimensions 2 and 3.
        let (_, pair) = (a.sample_1d(), a.sample_2d());
        let (_, _, d2, d3) = (b.sample_1d(), b.sample_1d(), b.sample_1d(), b.sample_1d());
        assert_eq!(pair, Vec2::new(d2, d3));
        // Past the sequence's dimensions both continue with the same stream.
        let mut plain = Rng::from_seed(3);
        for _ in 4..Sobol::DIMENSIONS {
            b.sample_1d();
        }
        assert_eq!(b.sample_1d(), plain.uniform());
        // Past its length there is no sequence at all.
        assert!(Sobol::new(1, 2, Sobol::SAMPLES).is_none());
    }

    #[test]
    fn basis_is_orthonormal() {
        let mut rng = Rng::from_seed(3);
        for _ in 0..1000 {
            let n = cosine_hemisphere(rng.uniform2());
            let n = if rng.uniform() < 0.5 { -n } else { n };
            let (t, b) = basis(n);
            assert!((t.length() - 1.0).abs() < 1e-5);
            assert!((b.length() - 1.0).abs() < 1e-5);
            assert!(t.dot(n).abs() < 1e-5 && b.dot(n).abs() < 1e-5 && t.dot(b).abs() < 1e-5);
        }
    }

    #[test]
    fn uniform_is_in_unit_interval() {
        let mut rng = Rng::new(1, 2, 3);
        for _ in 0..100_000 {
            let u = rng.uniform();
            assert!((0.0..1.0).contains(&u));
        }
    }

    #[test]
    fn distribution_follows_weights() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]).unwrap();
        let mut rng = Rng::from_seed(9);
        let mut counts = [0usize; 3];
        let n = 200_000;
        for _ in 0..n {
            counts[d.sample(rng.uniform()).0] += 1;
        }
        assert_eq!(counts[1], 0, "a zero weight is never drawn");
        // Binomial standard deviation of the count share: √(p(1−p)/n) ≈ 1e-3; 5σ.
        let share = counts[2] as f64 / n as f64;
        assert!((share - 0.75).abs() < 5e-3, "share {share}");
        assert!(Distribution1D::new(&[0.0, 0.0]).is_none());
        assert!(Distribution1D::new(&[f32::NAN]).is_none());
    }
    #[test]
    fn distribution_2d_pdf_integrates_to_one_and_matches_its_samples() {
        // A 6 × 4 grid with a zero cell and a zero row: the density over the unit
        // square (midpoint rule on a 60 × 40 grid, exact for a piecewise-constant
        // function aligned with it) integrates to 1, and the samples' histogram
        // matches it cell by cell (chi-square, 23 degrees of freedom).
        let (w, h) = (6, 4);
        let mut weights: Vec<f32> = (0..w * h).map(|i| 1.0 + (i * 7 % 5) as f32).collect();
        weights[3] = 0.0;
        weights[2 * w..3 * w].fill(0.0);
        let d = Distribution2D::new(&weights, w, h).unwrap();
        let mut integral = 0.0f64;
        for j in 0..40 {
            for i in 0..60 {
                integral += d.pdf(Vec2::new((i as f32 + 0.5) / 60.0, (j as f32 + 0.5) / 40.0)) as f64 / 2400.0;
            }
        }
        assert!((integral - 1.0).abs() < 1e-5, "integral {integral}");
        let n = 240_000;
        let mut counts = vec![0f64; w * h];
        let mut rng = Rng::from_seed(3);
        for _ in 0..n {
            let (p, pdf) = d.sample(rng.uniform2());
            assert!((pdf - d.pdf(p)).abs() <= 1e-4 * pdf, "the returned density is the density at the point");
            counts[(p.y * h as f32) as usize * w + (p.x * w as f32) as usize] += 1.0;
        }
        let total: f64 = weights.iter().map(|&x| x as f64).sum();
        let mut chi2 = 0.0;
        for (c, &wt) in counts.iter().zip(&weights) {
            let expected = n as f64 * wt as f64 / total;
            if expected == 0.0 {
                assert_eq!(*c, 0.0, "a zero cell is never drawn");
            } else {
                chi2 += (c - expected).powi(2) / expected;
            }
        }
        // 17 non-zero cells: 16 degrees of freedom; P(χ² > 39.3) = 0.001.
        assert!(chi2 < 39.3, "chi-square {chi2}");
    }
}
