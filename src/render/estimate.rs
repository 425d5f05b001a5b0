//! The error estimate without a reference: the relative MSE of the progressive
//! job's image against the converged truth, after every final pass, in two parts.
//!
//! Owns: the second half-accumulation (the odd passes' sum), the probes and their
//! ray budget, the estimate's figures ([`Estimate`]) and its per-pixel map
//! ([`EstimateMap`], the window's `estimate` layer). The metric is the project's
//! ([`crate::metrics`]): relMSE = mean over pixels and channels of
//! (I − R)² / (R² + 0.01); its expectation over the render's randomness is
//! noise + bias², estimated apart (derivation and measurements:
//! `docs/results/estimate.md`).
//!
//! **Noise.** The even passes' mean A (n_a passes) and the odd passes' mean B (n_b)
//! have, per pixel and channel, the same expectation and independent per-pass
//! noise of variance σ² each, so E[(A − B)²] = σ²(1/n_a + 1/n_b) and the image
//! I = (n_a A + n_b B)/n has variance σ²/n = (A − B)² · n_a n_b / n² in
//! expectation. What the halves share — the photon maps, the cache's records
//! (their interpolation error and their own gathers' noise), everything a pass
//! reads and does not draw anew — is the same in A and B, cancels in A − B, and is
//! therefore not noise here: it is a bias of every pass, and the probes count it.
//!
//! **Bias.** Probes are random pixels (without repeats), each with an independent
//! unbiased estimate U of its value: the path tracer ([`PathTracer`]), which shares
//! no photon, record or random number with the image. With n_U samples of sample
//! variance s², E[(I − U)²] = b² + Var I + Var U, so per probe and channel
//! b̂² = (I − U)² − s²/n_U − (A − B)² n_a n_b / n² is unbiased for b², and its mean over
//! the probes (relative, as the metric weighs it) for the image's mean relative
//! bias². Probes are kept as the passes go on and new ones are added: every probe
//! stays an unbiased estimate of the truth whatever the cache did since, so each
//! pass compares the current image with all of them. A pass's budget tops the total
//! T samples up so that the probes and their samples each grow as √T (the term's
//! noise falls as 1/(n_U √M), the spread of b² over the image as 1/√M).
//! The path tracer is unbiased, so with `--integrator path` there is no probe and
//! the bias is 0 by construction.
//!
//! **Cost.** Probe rays are at most [`SHARE`] of the rays the job traced otherwise
//! (photons, prepass, passes, refinement), so the estimate costs about a tenth of
//! the render's time, wherever it is in its passes.
//!
//! **Denominator.** The metric divides by R² + 0.01 and R is unknown: both parts
//! divide by max(I² − v̂, 0) + 0.01, v̂ the pixel's noise variance from the halves
//! (E[I²] = R² + Var I).

use super::{Image, PathTracer};
use crate::sampling::{Rng, SampleContext};
use crate::scene::Scene;
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};

/// The probes' rays as a share of the job's other rays.
pub const SHARE: f64 = 0.1;

/// Samples a probe gets before it counts (a sample variance needs a few).
const MIN_PROBE_SAMPLES: u32 = 16;

/// Probes at most per pixel of the image.
const MAX_PROBE_SHARE: f64 = 0.25;

/// Probes per √(samples): M = 2√T probes of √T/2 samples each. A cache's bias
/// gathers in few pixels (a strip along an edge), which more probes find more
/// often; each probe's own noise is subtracted, so fewer samples each cost only
/// the estimate's spread.
const PROBES_PER_ROOT: f64 = 2.0;

/// The estimate after one final pass.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Estimate {
    /// Final passes in the image (its samples per pixel).
    pub spp: u32,
    /// The job's seconds when it was made (the probes' own time included).
    pub seconds: f64,
    /// noise + bias²: the image's estimated relMSE against the truth.
    pub relmse: f64,
    pub noise: f64,
    /// The probes' mean relative bias², clipped at 0 (its estimate can fall below
    /// where the bias is small against the probes' noise); 0 by construction for
    /// the path tracer.
    pub bias2: f64,
    /// Whether the bias was estimated (false: the path tracer, unbiased).
    pub bias_probed: bool,
    /// Probes and their samples so far.
    pub probes: usize,
    pub probe_samples: u64,
    /// The probes' rays over all the job's rays.
    pub cost_share: f64,
}

/// Where the estimated error is, per pixel: the window's `estimate` layer.
#[derive(Clone, Debug, Default)]
pub struct EstimateMap {
    pub width: u32,
    pub height: u32,
    /// Per pixel, √ of its noise term (relative, as the `error` layer's values).
    pub noise: Vec<f32>,
    /// The probes: pixel (x, y) and √ of its bias term clipped at 0.
    pub probes: Vec<(u32, u32, f32)>,
}

/// One probe pixel's path-traced samples.
#[derive(Clone, Debug)]
struct Probe {
    pixel: u32,
    sum: [f64; 3],
    sum_sq: [f64; 3],
    n: u32,
}

impl Probe {
    /// The mean, and the variance of that mean, per channel.
    fn mean_and_variance(&self) -> ([f64; 3], [f64; 3]) {
        let n = self.n.max(2) as f64;
        let mean = self.sum.map(|s| s / n);
        let var = std::array::from_fn(|c| ((self.sum_sq[c] - n * mean[c] * mean[c]) / (n - 1.0)).max(0.0) / n);
        (mean, var)
    }
}

/// The estimator's state over one image's passes.
#[derive(Clone, Debug, Default)]
pub struct Estimator {
    /// The odd passes' sum (the job keeps the sum of all).
    odd_sum: Vec<Vec3A>,
    odd: u32,
    probes: Vec<Probe>,
    probe_rays: u64,
    probe_samples: u64,
    /// Rays per probe sample so far (the budget's unit).
    rays_per_sample: f64,
    rounds: u64,
    history: Vec<Estimate>,
}

impl Estimator {
    /// Forgets every pass and probe (a new image).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The estimates after each pass so far.
    pub fn history(&self) -> &[Estimate] {
        &self.history
    }

    pub fn latest(&self) -> Option<&Estimate> {
        self.history.last()
    }

    /// Rays the probes traced.
    pub fn probe_rays(&self) -> u64 {
        self.probe_rays
    }

    /// Adds final pass `pass` (0-based) of the image to its half.
    pub fn add_pass(&mut self, pass: u32, image: &Image) {
        if pass % 2 == 1 {
            if self.odd_sum.len() != image.pixels.len() {
                self.odd_sum = vec![Vec3A::ZERO; image.pixels.len()];
            }
            for (s, p) in self.odd_sum.iter_mut().zip(&image.pixels) {
                *s += *p;
            }
            self.odd += 1;
        }
    }

    /// Traces the probes' samples this pass may spend: their rays up to [`SHARE`]
    /// of `other_rays` (all the job's rays but the probes'). Returns the rays
    /// traced, or None when cancelled (then nothing is kept).
    pub fn probe(
        &mut self,
        scene: &Scene,
        pt: &PathTracer,
        seed: u64,
        other_rays: u64,
        cancel: &AtomicBool,
    ) -> Option<u64> {
        let cam = &scene.camera;
        let pixels = (cam.width * cam.height) as usize;
        let rps = if self.probe_samples > 0 { self.rays_per_sample } else { 4.0 };
        let budget = (SHARE * other_rays as f64 - self.probe_rays as f64).max(0.0);
        let total = self.probe_samples as f64 + budget / rps;
        let max_probes = ((pixels as f64 * MAX_PROBE_SHARE) as usize).max(1);
        let want = ((PROBES_PER_ROOT * total.sqrt()) as usize)
            .min((total / MIN_PROBE_SAMPLES as f64) as usize)
            .min(max_probes);
        self.rounds += 1;
        let mut rng = Rng::new(seed, 0x00e5_7173, self.rounds);
        while self.probes.len() < want {
            let pixel = ((rng.uniform() as f64 * pixels as f64) as usize).min(pixels - 1) as u32;
            self.probes.push(Probe { pixel, sum: [0.0; 3], sum_sq: [0.0; 3], n: 0 });
        }
        if self.probes.is_empty() {
            return Some(0);
        }
        let per = (total / self.probes.len() as f64) as u32;
        let stream = 3_000_000 + self.rounds;
        let w = cam.width;
        let work: Vec<(usize, u32)> =
            self.probes.iter().enumerate().filter(|(_, p)| p.n < per).map(|(k, p)| (k, per - p.n)).collect();
        let out: Vec<Option<(usize, Probe, u64)>> = work
            .par_iter()
            .map(|&(k, add)| {
                if cancel.load(Ordering::Relaxed) {
                    return None;
                }
                let mut p = self.probes[k].clone();
                let (x, y) = (p.pixel % w, p.pixel / w);
                // Its own stream: a pixel may be drawn twice, as two probes.
                let mut ctx = SampleContext::new(Rng::new(seed, k as u64, stream));
                for _ in 0..add {
                    let raster = Vec2::new(x as f32, y as f32) + ctx.sample_2d();
                    let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
                    let l = super::Integrator::radiance(pt, scene, ray, &mut ctx);
                    // A non-finite sample is dropped, as the image drops one.
                    if l.is_finite() {
                        for c in 0..3 {
                            p.sum[c] += l[c] as f64;
                            p.sum_sq[c] += (l[c] as f64).powi(2);
                        }
                        p.n += 1;
                    }
                }
                Some((k, p, ctx.rays))
            })
            .collect();
        if cancel.load(Ordering::Relaxed) || out.iter().any(Option::is_none) {
            return None;
        }
        let mut rays = 0;
        let mut samples = 0u64;
        for (k, p, r) in out.into_iter().flatten() {
            samples += (p.n - self.probes[k].n) as u64;
            self.probes[k] = p;
            rays += r;
        }
        self.probe_rays += rays;
        self.probe_samples += samples;
        if self.probe_samples > 0 {
            self.rays_per_sample = (self.probe_rays as f64 / self.probe_samples as f64).max(1.0);
        }
        Some(rays)
    }

    /// The estimate of the image `sum / passes` (the job's sum of all passes),
    /// recorded in the history; None before two passes (no halves yet).
    pub fn estimate(
        &mut self,
        sum: &[Vec3A],
        passes: u32,
        seconds: f64,
        all_rays: u64,
        probed: bool,
    ) -> Option<Estimate> {
        let e = self.compute(sum, passes, seconds, all_rays, probed)?;
        self.history.push(e.clone());
        Some(e)
    }

    /// The estimate of the image `sum / passes`, not recorded.
    pub fn compute(&self, sum: &[Vec3A], passes: u32, seconds: f64, all_rays: u64, probed: bool) -> Option<Estimate> {
        let parts = self.parts(sum, passes)?;
        let mut noise = 0.0f64;
        for (v, d) in parts.variance.iter().zip(&parts.denominator) {
            for c in 0..3 {
                noise += v[c] / d[c];
            }
        }
        noise /= 3.0 * sum.len().max(1) as f64;
        let (bias2, probes) = if probed {
            let terms: Vec<f64> = self.bias_terms(&parts).map(|(_, t)| t).collect();
            let mean = terms.iter().sum::<f64>() / terms.len().max(1) as f64;
            (mean.max(0.0), terms.len())
        } else {
            (0.0, 0)
        };
        let e = Estimate {
            spp: passes,
            seconds,
            relmse: noise + bias2,
            noise,
            bias2,
            bias_probed: probed,
            probes,
            probe_samples: self.probe_samples,
            cost_share: self.probe_rays as f64 / all_rays.max(1) as f64,
        };
        Some(e)
    }

    /// The per-pixel map of the latest estimate's parts.
    pub fn map(&self, sum: &[Vec3A], passes: u32, width: u32, height: u32) -> Option<EstimateMap> {
        let parts = self.parts(sum, passes)?;
        let noise = parts
            .variance
            .iter()
            .zip(&parts.denominator)
            .map(|(v, d)| ((0..3).map(|c| v[c] / d[c]).sum::<f64>() / 3.0).sqrt() as f32)
            .collect();
        let probes = self
            .bias_terms(&parts)
            .map(|(pixel, t)| (pixel % width, pixel / width, (t.max(0.0)).sqrt() as f32))
            .collect();
        Some(EstimateMap { width, height, noise, probes })
    }

    /// Each counted probe's pixel and relative bias term, the mean over channels
    /// of b̂² / (D² + 0.01).
    fn bias_terms<'a>(&'a self, parts: &'a Parts) -> impl Iterator<Item = (u32, f64)> + 'a {
        self.probes.iter().filter(|p| p.n >= MIN_PROBE_SAMPLES).map(move |p| {
            let i = p.pixel as usize;
            let (u, var_u) = p.mean_and_variance();
            let t: f64 = (0..3)
                .map(|c| {
                    let d = parts.image[i][c] as f64 - u[c];
                    (d * d - var_u[c] - parts.variance[i][c]) / parts.denominator[i][c]
                })
                .sum();
            (p.pixel, t / 3.0)
        })
    }

    /// The image, each pixel's noise variance and each pixel's denominator.
    fn parts(&self, sum: &[Vec3A], passes: u32) -> Option<Parts> {
        let (n, nb) = (passes, self.odd);
        let na = n.checked_sub(nb)?;
        if na == 0 || nb == 0 || self.odd_sum.len() != sum.len() {
            return None;
        }
        let (na, nb, nf) = (na as f64, nb as f64, n as f64);
        let weight = na * nb / (nf * nf);
        let image: Vec<Vec3A> = sum.iter().map(|s| *s / n as f32).collect();
        let variance: Vec<[f64; 3]> = sum
            .iter()
            .zip(&self.odd_sum)
            .map(|(s, o)| {
                std::array::from_fn(|c| {
                    let a = (s[c] - o[c]) as f64 / na;
                    let b = o[c] as f64 / nb;
                    (a - b) * (a - b) * weight
                })
            })
            .collect();
        let denominator = denominator(&image, &variance);
        Some(Parts { image, variance, denominator })
    }
}

/// An image's parts as the estimate reads them.
struct Parts {
    image: Vec<Vec3A>,
    variance: Vec<[f64; 3]>,
    /// D² + 0.01 per pixel and channel.
    denominator: Vec<[f64; 3]>,
}

/// R² + 0.01 estimated per pixel and channel: E[I²] = R² + Var I, so
/// max(I² − v̂, 0) with v̂ the halves' variance estimate is R² less the noise
/// that would inflate I² (a pixel brightened by one rare bright sample would
/// otherwise hide its own noise).
fn denominator(image: &[Vec3A], variance: &[[f64; 3]]) -> Vec<[f64; 3]> {
    image
        .iter()
        .zip(variance)
        .map(|(p, v)| std::array::from_fn(|c| ((p[c] as f64).powi(2) - v[c]).max(0.0) + 0.01))
        .collect()
}

/// Seconds from the latest estimate until the estimated relMSE reaches `target`,
/// from a straight line through the latest estimates in log error against log
/// time (least squares over up to [`ETA_POINTS`] of them, at least three); 0 where
/// it is reached, None where the line does not fall (yet).
pub fn eta(history: &[Estimate], target: f64) -> Option<f64> {
    let last = history.last()?;
    if last.relmse <= target {
        return Some(0.0);
    }
    let pts: Vec<(f64, f64)> = history[history.len().saturating_sub(ETA_POINTS)..]
        .iter()
        .filter(|e| e.relmse > 0.0 && e.seconds > 0.0)
        .map(|e| (e.seconds.ln(), e.relmse.ln()))
        .collect();
    if pts.len() < 3 || !(target > 0.0) {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let slope = sxy / sxx;
    if !(slope < -0.05) {
        return None;
    }
    // ln e = my + slope (ln t − mx): the time where the line reaches the target.
    let t = (mx + (target.ln() - my) / slope).exp();
    let eta = (t - last.seconds).max(0.0);
    eta.is_finite().then_some(eta)
}

/// Estimates the time to a target is read from (the latest).
pub const ETA_POINTS: usize = 8;
