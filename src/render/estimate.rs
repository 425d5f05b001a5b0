//! The error estimate without a reference: the relative MSE of the progressive
//! job's image against the converged truth, after every second final pass (the
//! halves then equal), in two parts.
//!
//! Owns: the second half-accumulation (the odd passes' sum), the probes and their
//! ray budget, the estimate's figures ([`Estimate`]) and its per-pixel map
//! ([`EstimateMap`], the window's `estimate` layer). The metric is the project's
//! ([`crate::metrics`]): relMSE = mean over pixels and channels of
//! (I − R)² / (R² + 0.01); its expectation over the render's randomness is
//! noise + bias², estimated apart (derivation and measurements:
//! `docs/results/estimate.md`).
//!
//! **Noise.** The even passes' mean A and the odd passes' mean B (n/2 passes each;
//! the pixel's samples are two independent Sobol sequences, [`Sobol::halves`]) have,
//! per pixel and channel, the same expectation and independent noise, so
//! E[(A − B)²] = Var A + Var B and the image I = (A + B)/2 has variance
//! v̂ = (A − B)²/4 in expectation. What the halves share — the photon maps, the
//! cache's records (their interpolation error and their own gathers' noise),
//! everything a pass reads and does not draw anew — is the same in A and B, cancels
//! in A − B, and is therefore not noise here: it is a bias of every pass, and the
//! probes count it.
//!
//! **Bias.** Probes are pixels, each with an independent unbiased estimate U of its
//! value: the path tracer ([`PathTracer`]), which shares no photon, record or
//! random number with the image. With Var U estimated from the probe's independent
//! groups of samples, E[(I − U)²] = b² + Var I + Var U, so per probe and channel
//! b̂² = (I − U)² − Var U − v̂ is unbiased for b²; divided by R² + 0.01 estimated from
//! U itself (max(U² − Var U, 0) + 0.01: the image, biased there by what is being
//! measured, cannot give it) and weighted by 1/(N p) for the probability p its
//! pixel was drawn with, the probes' mean is unbiased for the image's mean relative
//! bias². Half the probes are drawn uniformly and half by the image's local
//! contrast, where a cache's bias gathers ([`ProbeChoice`]). Probes are kept as the
//! passes go on and new ones are added: every probe stays an unbiased estimate of
//! the truth whatever the cache did since, so each estimate compares the current
//! image with all of them. A pass's budget tops the total T samples up so that
//! there are √T probes of √T samples each. The path tracer is unbiased, so with
//! `--integrator path` there is no probe and the bias is 0 by construction.
//!
//! **Cost.** Probe rays are at most [`SHARE`] of the rays the job traced otherwise
//! (photons, prepass, passes, refinement), so the estimate costs about a tenth of
//! the render's time, wherever it is in its passes.
//!
//! **Denominator.** The metric divides by R² + 0.01 and R is unknown. The halves'
//! product A·B = I² − v̂ is unbiased for R² (the halves are independent), but a
//! bright sample in one half raises v̂ and A·B together. An unbiased image's noise
//! is such samples, spread over the image: its noise divides by the mean of A·B
//! over the pixel's 5 × 5 block, which one outlier moves little
//! ([`block_denominator`]). A cached image's noise sits at edges, where the
//! block's mean is not the pixel's: its noise divides by the pixel's own A·B, or,
//! where v̂ is nearly all of I² (one bright sample in one half: A·B is then about 0
//! whatever R is), by max(A·B, m²) with m the pixel's 3 × 3 median
//! ([`own_denominator`]). [`Divisor`] has the measurements.

use super::{Image, PathTracer, RELMSE_EPSILON};
use crate::sampling::{Distribution1D, Rng, SampleContext, Sobol};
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

/// Probes per √(samples): M = √T probes of √T samples each. The estimate's
/// spread has two parts: which pixels were drawn (∝ 1/M) and each probe's own
/// noise, subtracted in expectation but not in spread (∝ Var U² ∝ 1/n², so ∝ M/T²
/// for T = M n). Measured apart, the second was most of it at 2√T probes, and √T
/// put more cells within 1.5 of the truth than 2√T or √T/2
/// (`docs/results/estimate.md#probes-against-samples-per-probe`).
const PROBES_PER_ROOT: f64 = 1.0;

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

/// "estimated relMSE … (noise …, bias² … from N probes; the estimate took … % of
/// the rays)": the line `render` prints and the window's plot shows.
impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "estimated relMSE {:.3e} (noise {:.2e}, ", self.relmse, self.noise)?;
        if self.bias_probed {
            write!(f, "bias² {:.2e} from {} probes", self.bias2, self.probes)?;
        } else {
            write!(f, "bias² 0: the path tracer is unbiased")?;
        }
        write!(f, "; the estimate took {:.1} % of the rays)", 100.0 * self.cost_share)
    }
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

/// Independent groups of a probe's samples (its variance is their spread).
const GROUPS: usize = 8;

/// One probe pixel's path-traced samples, in [`GROUPS`] groups: each group is
/// one Owen-scrambled Sobol sequence of its own ([`Sobol`]), so its mean is
/// stratified over the pixel's footprint and the path's first bounces (a pixel
/// on a light's edge converges as an edge, not as a coin), and the groups are
/// independent, so the spread of their means gives the variance of the probe's
/// mean without assuming independent samples.
#[derive(Clone, Debug)]
struct Probe {
    pixel: u32,
    /// 1/(N p): the pixel was drawn with probability p out of N pixels
    /// (Horvitz–Thompson), so the weighted mean over the probes is unbiased.
    weight: f64,
    sum: [[f64; 3]; GROUPS],
    /// Samples per group (the groups are topped up together: equal counts).
    n: u32,
}

impl Probe {
    fn new(pixel: u32, weight: f64) -> Self {
        Self { pixel, weight, sum: [[0.0; 3]; GROUPS], n: 0 }
    }

    fn samples(&self) -> u32 {
        self.n * GROUPS as u32
    }

    /// The mean, and the variance of that mean, per channel: from the G group
    /// means m_g, U = mean m_g and Var U = Σ (m_g − U)² / (G (G − 1)).
    fn mean_and_variance(&self) -> ([f64; 3], [f64; 3]) {
        let (g, n) = (GROUPS as f64, self.n.max(1) as f64);
        let mean: [f64; 3] = std::array::from_fn(|c| self.sum.iter().map(|s| s[c]).sum::<f64>() / (g * n));
        let var = std::array::from_fn(|c| {
            self.sum.iter().map(|s| (s[c] / n - mean[c]).powi(2)).sum::<f64>() / (g * (g - 1.0))
        });
        (mean, var)
    }

    /// Adds `add` samples to each group: group g of probe `id` is the Sobol
    /// sequence (seed, id·G + g) continued from its sample n, its other
    /// dimensions from the stream of (seed, id·G + g, `stream`). Returns the rays.
    fn trace(&mut self, scene: &Scene, pt: &PathTracer, (id, add): (usize, u32), (seed, stream): (u64, u64)) -> u64 {
        let cam = &scene.camera;
        let (x, y) = (self.pixel % cam.width, self.pixel / cam.width);
        let mut rays = 0;
        for (g, sum) in self.sum.iter_mut().enumerate() {
            let key = (id * GROUPS + g) as u64;
            let sobol = Sobol::new(seed ^ PROBE_KEY, key, self.n);
            let mut ctx = SampleContext::new(Rng::new(seed, key, stream)).with_sobol(sobol);
            for s in 0..add {
                ctx.start_sample(self.n + s);
                let raster = Vec2::new(x as f32, y as f32) + ctx.sample_2d();
                let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
                let l = super::Integrator::radiance(pt, scene, ray, &mut ctx);
                // A non-finite sample counts as black, as the image's are.
                if l.is_finite() {
                    for c in 0..3 {
                        sum[c] += l[c] as f64;
                    }
                }
            }
            rays += ctx.rays;
        }
        self.n += add;
        rays
    }
}

/// Keeps the probes' Sobol sequences apart from the image's.
const PROBE_KEY: u64 = 0x7072_6f62_6573_0001;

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
    /// Where the latest estimate's error is, made with it (the frames share it).
    latest_map: Option<std::sync::Arc<EstimateMap>>,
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
        (seed, image): (u64, &Image),
        other_rays: u64,
        cancel: &AtomicBool,
    ) -> Option<u64> {
        let cam = &scene.camera;
        let pixels = (cam.width * cam.height) as usize;
        let budget = (SHARE * other_rays as f64 - self.probe_rays as f64).max(0.0);
        // Before any sample the rays a path costs are a guess (Šibenik's are about
        // 6): the first round spends half its budget, the next ones the measured
        // rate's share, so the total stays under [`SHARE`].
        let (rps, budget) = if self.probe_samples > 0 { (self.rays_per_sample, budget) } else { (8.0, 0.5 * budget) };
        let total = self.probe_samples as f64 + budget / rps;
        let max_probes = ((pixels as f64 * MAX_PROBE_SHARE) as usize).max(1);
        let want = ((PROBES_PER_ROOT * total.sqrt()) as usize)
            .min((total / MIN_PROBE_SAMPLES as f64) as usize)
            .min(max_probes);
        self.rounds += 1;
        if self.probes.len() < want {
            let choice = ProbeChoice::new(image);
            let mut rng = Rng::new(seed, 0x00e5_7173, self.rounds);
            while self.probes.len() < want {
                let (pixel, weight) = choice.sample(rng.uniform());
                self.probes.push(Probe::new(pixel, weight));
            }
        }
        if self.probes.is_empty() {
            return Some(0);
        }
        let per = (total / (self.probes.len() * GROUPS) as f64) as u32;
        let stream = 3_000_000 + self.rounds;
        let work: Vec<(usize, u32)> =
            self.probes.iter().enumerate().filter(|(_, p)| p.n < per).map(|(k, p)| (k, per - p.n)).collect();
        let out: Vec<Option<(usize, Probe, u64)>> = work
            .par_iter()
            .map(|&(k, add)| {
                if cancel.load(Ordering::Relaxed) {
                    return None;
                }
                let mut p = self.probes[k].clone();
                let rays = p.trace(scene, pt, (k, add), (seed, stream));
                Some((k, p, rays))
            })
            .collect();
        if cancel.load(Ordering::Relaxed) || out.iter().any(Option::is_none) {
            return None;
        }
        let mut rays = 0;
        let mut samples = 0u64;
        for (k, p, r) in out.into_iter().flatten() {
            samples += (p.samples() - self.probes[k].samples()) as u64;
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
    /// recorded in the history with its per-pixel map ([`Estimator::latest_map`]);
    /// None before two passes (no halves yet).
    pub fn estimate(
        &mut self,
        sum: &[Vec3A],
        (passes, width): (u32, u32),
        seconds: f64,
        all_rays: u64,
        probed: bool,
    ) -> Option<Estimate> {
        let parts = self.parts(sum, (passes, width), Divisor::of(probed))?;
        let e = self.compute_from(&parts, sum.len(), passes, seconds, all_rays, probed);
        let height = sum.len() as u32 / width.max(1);
        self.latest_map = Some(std::sync::Arc::new(self.map_from(&parts, width, height)));
        self.history.push(e.clone());
        Some(e)
    }

    /// The estimate of the image `sum / passes`, not recorded.
    pub fn compute(
        &self,
        sum: &[Vec3A],
        (passes, width): (u32, u32),
        seconds: f64,
        all_rays: u64,
        probed: bool,
    ) -> Option<Estimate> {
        let parts = self.parts(sum, (passes, width), Divisor::of(probed))?;
        Some(self.compute_from(&parts, sum.len(), passes, seconds, all_rays, probed))
    }

    /// The estimate from the halves' parts of an image of `pixels` pixels.
    fn compute_from(
        &self,
        parts: &Parts,
        pixels: usize,
        passes: u32,
        seconds: f64,
        all_rays: u64,
        probed: bool,
    ) -> Estimate {
        let mut noise = 0.0f64;
        for (v, d) in parts.variance.iter().zip(&parts.denominator) {
            for c in 0..3 {
                noise += v[c] / d[c];
            }
        }
        noise /= 3.0 * pixels.max(1) as f64;
        let (bias2, probes) = if probed {
            let terms: Vec<ProbeTerms> = self.probe_terms(parts).collect();
            let m = terms.len().max(1) as f64;
            let bias2 = terms.iter().map(|t| t.weight * t.bias2).sum::<f64>() / m;
            (bias2.max(0.0), terms.len())
        } else {
            (0.0, 0)
        };
        Estimate {
            spp: passes,
            seconds,
            relmse: noise + bias2,
            noise,
            bias2,
            bias_probed: probed,
            probes,
            probe_samples: self.probe_samples,
            cost_share: self.probe_rays as f64 / all_rays.max(1) as f64,
        }
    }

    /// The per-pixel map of the latest estimate (None before one).
    pub fn latest_map(&self) -> Option<std::sync::Arc<EstimateMap>> {
        self.latest_map.clone()
    }

    /// The per-pixel map of an estimate's parts.
    fn map_from(&self, parts: &Parts, width: u32, height: u32) -> EstimateMap {
        let noise = parts
            .variance
            .iter()
            .zip(&parts.denominator)
            .map(|(v, d)| ((0..3).map(|c| v[c] / d[c]).sum::<f64>() / 3.0).sqrt() as f32)
            .collect();
        let probes = self
            .probe_terms(parts)
            .map(|t| (t.pixel % width, t.pixel / width, t.bias2.max(0.0).sqrt() as f32))
            .collect();
        EstimateMap { width, height, noise, probes }
    }

    /// Each counted probe's terms.
    fn probe_terms<'a>(&'a self, parts: &'a Parts) -> impl Iterator<Item = ProbeTerms> + 'a {
        self.probes.iter().filter(|p| p.samples() >= MIN_PROBE_SAMPLES).map(move |p| {
            let i = p.pixel as usize;
            let (u, var_u) = p.mean_and_variance();
            let mut bias2 = 0.0;
            for c in 0..3 {
                let d = parts.image[i][c] as f64 - u[c];
                // The probe's own mean estimates R, unbiased, as the image (biased
                // here, by what is measured) cannot.
                let r2 = (u[c] * u[c] - var_u[c]).max(0.0) + RELMSE_EPSILON;
                let v = parts.variance[i][c];
                bias2 += (d * d - var_u[c] - v) / r2;
            }
            ProbeTerms { pixel: p.pixel, weight: p.weight, bias2: bias2 / 3.0 }
        })
    }

    /// The image, each pixel's noise variance and each pixel's denominator.
    fn parts(&self, sum: &[Vec3A], (passes, width): (u32, u32), divisor: Divisor) -> Option<Parts> {
        let (n, nb) = (passes, self.odd);
        let na = n.checked_sub(nb)?;
        if na == 0 || nb == 0 || self.odd_sum.len() != sum.len() {
            return None;
        }
        let (na, nb, nf) = (na as f64, nb as f64, n as f64);
        let weight = na * nb / (nf * nf);
        let image: Vec<Vec3A> = sum.iter().map(|s| *s / n as f32).collect();
        // Per pixel and channel the halves' means a and b: the noise variance of
        // the image's mean, (a − b)² na nb / n², and their product a·b.
        let (variance, products): (Vec<[f64; 3]>, Vec<[f64; 3]>) = sum
            .iter()
            .zip(&self.odd_sum)
            .map(|(s, o)| {
                let ab: [(f64, f64); 3] = std::array::from_fn(|c| ((s[c] - o[c]) as f64 / na, o[c] as f64 / nb));
                (ab.map(|(a, b)| (a - b) * (a - b) * weight), ab.map(|(a, b)| (a * b).max(0.0)))
            })
            .unzip();
        let denominator = match divisor {
            Divisor::Own => own_denominator(&image, &variance, width as usize),
            Divisor::Block => block_denominator(&products, width as usize),
        };
        Some(Parts { image, variance, denominator })
    }
}

/// Where probes go: half of them uniformly over the pixels, half in proportion to
/// the image's local contrast e (the relative difference of a pixel from its four
/// neighbours' mean), where a cache's interpolation error gathers (edges, corners,
/// contact shadows). Pixel i is drawn with p_i = (½ + ½ e_i/ē)/N; the mixture keeps
/// p_i ≥ ½/N, so no probe weighs more than 2.
struct ProbeChoice {
    pick: Distribution1D,
    n: usize,
}

impl ProbeChoice {
    fn new(image: &Image) -> Self {
        let (w, h) = (image.width as usize, image.height as usize);
        let contrast: Vec<f32> = (0..w * h).into_par_iter().map(|i| contrast(image, i % w, i / w)).collect();
        let mean = contrast.iter().map(|&e| e as f64).sum::<f64>() / contrast.len().max(1) as f64;
        let weights: Vec<f32> =
            contrast.iter().map(|&e| if mean > 0.0 { 0.5 + 0.5 * (e as f64 / mean) as f32 } else { 1.0 }).collect();
        let pick = Distribution1D::new(&weights).expect("weights of at least ½");
        Self { pick, n: w * h }
    }

    /// A pixel and its probe's weight 1/(N p).
    fn sample(&self, u: f32) -> (u32, f64) {
        let (i, p) = self.pick.sample(u);
        (i as u32, 1.0 / (self.n as f64 * p as f64))
    }
}

/// Pixel (x, y)'s contrast with its four neighbours' mean m: Σ|p − m| / (Σ(p + m) + 0.1)
/// over the channels, in [0, 1].
fn contrast(image: &Image, x: usize, y: usize) -> f32 {
    let (w, h) = (image.width as usize, image.height as usize);
    let mut sum = Vec3A::ZERO;
    let mut k = 0.0;
    for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
        let (xx, yy) = (x as i64 + dx, y as i64 + dy);
        if xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h {
            sum += image.pixels[yy as usize * w + xx as usize];
            k += 1.0;
        }
    }
    let (p, m) = (image.pixels[y * w + x], sum / k);
    let e = (p - m).abs().element_sum() / ((p + m).abs().element_sum() + 0.1);
    if e.is_finite() { e } else { 0.0 }
}

/// What one probe says: its pixel, its weight, and its bias term b̂² /
/// (max(U² − Var U, 0) + 0.01), the mean over channels.
struct ProbeTerms {
    pixel: u32,
    weight: f64,
    bias2: f64,
}

/// What a pixel's noise is divided by: R² + 0.01 estimated from the pixel's own
/// halves, or from its block's. Measured against the true noise
/// (`docs/results/estimate.md#the-choices-measured`, "The denominator"): an
/// unbiased image's noise is spread over the image in rare bright samples, which
/// raise a pixel's own product with its v̂ (the path tracer's estimate then ran at
/// 0.58–1.00 of the truth over the sweep's cells; with the block's mean, 0.86–1.18
/// over three seeds); a cached image's noise sits at edges (a light's rim, a
/// shadow's), where the block's mean is not the pixel's R² (0.22–0.35 of the true
/// noise on the Cornell box, where the pixel's own gave 0.59–1.6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Divisor {
    Own,
    Block,
}

impl Divisor {
    /// The block for an unbiased image (no probes), the pixel's own for a biased one.
    fn of(probed: bool) -> Self {
        if probed { Divisor::Own } else { Divisor::Block }
    }
}

/// An image's parts as the estimate reads them.
struct Parts {
    image: Vec<Vec3A>,
    variance: Vec<[f64; 3]>,
    /// D² + 0.01 per pixel and channel.
    denominator: Vec<[f64; 3]>,
}

/// Where v̂ exceeds this share of I², a pixel's square is one half's bright sample
/// (with halves f and b, v̂/I² = ((f − b)/(f + b))²: above 0.9 where b < 0.026 f).
/// A lower share floors ordinary noisy pixels too and lowers the path tracer's
/// estimate (`docs/results/estimate.md#the-choices-measured`, "The denominator").
const FIREFLY: f64 = 0.9;

/// R² + 0.01 estimated per pixel and channel from the pixel itself, for a cached
/// image ([`Divisor::Own`]): E[I²] = R² + Var I, so I² − v̂, with
/// v̂ the halves' variance estimate, is R² less the noise that inflates I². Where v̂
/// is nearly all of I² ([`FIREFLY`]), the pixel's square is one bright sample in one
/// half (I² − v̂ is then near 0 whatever R is), and the pixel's 3 × 3 median m, which
/// such a sample does not move, floors it.
fn own_denominator(image: &[Vec3A], variance: &[[f64; 3]], w: usize) -> Vec<[f64; 3]> {
    let h = image.len() / w.max(1);
    (0..image.len())
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            std::array::from_fn(|c| {
                let mut v = [0f32; 9];
                let mut k = 0;
                for yy in y.saturating_sub(1)..(y + 2).min(h) {
                    for xx in x.saturating_sub(1)..(x + 2).min(w) {
                        v[k] = image[yy * w + xx][c];
                        k += 1;
                    }
                }
                let v = &mut v[..k];
                v.sort_by(f32::total_cmp);
                let m = if k % 2 == 1 { v[k / 2] } else { 0.5 * (v[k / 2 - 1] + v[k / 2]) } as f64;
                let (i2, v) = ((image[i][c] as f64).powi(2), variance[i][c]);
                let d2 = if v > FIREFLY * i2 { (i2 - v).max(m * m) } else { i2 - v };
                d2 + RELMSE_EPSILON
            })
        })
        .collect()
}

/// Half-width of the block whose mean of A·B divides a pixel's noise: 5 × 5.
/// Against the truth of the path tracer on the four scenes at 2–256 spp (8 seeds'
/// pairs of halves), 3 × 3 gave 0.83–1.22, 5 × 5 0.85–1.04, 7 × 7 0.86–1.08, the
/// 5 × 5 block without its centre 0.92–1.39, the pixel's own A·B (with a 3 × 3
/// median's floor where v̂ > 0.9 I²) 0.59–1.16
/// (`docs/results/estimate.md#the-choices-measured`, "The denominator").
const BLOCK: usize = 2;

/// R² + 0.01 estimated per pixel and channel for an unbiased image
/// ([`Divisor::Block`]): the mean of the halves' products
/// A·B (each unbiased for its own pixel's R²) over the pixel's block of
/// (2 [`BLOCK`] + 1)² pixels, those inside the image, plus 0.01. Two separable
/// passes: each pixel's sum along its row, then those sums down its column.
fn block_denominator(products: &[[f64; 3]], w: usize) -> Vec<[f64; 3]> {
    let h = products.len() / w.max(1);
    let r = BLOCK;
    // Rows: each pixel's sum over x − r ..= x + r; `across`: how many pixels that
    // sum took at column x.
    let mut rows = vec![[0.0f64; 3]; products.len()];
    let mut across = vec![0u32; w];
    for (x, a) in across.iter_mut().enumerate() {
        *a = ((x + r + 1).min(w) - x.saturating_sub(r)) as u32;
    }
    rows.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            for p in &products[y * w + x.saturating_sub(r)..y * w + (x + r + 1).min(w)] {
                for c in 0..3 {
                    out[c] += p[c];
                }
            }
        }
    });
    (0..products.len())
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
            let count = (across[x] * (y1 - y0) as u32) as f64;
            std::array::from_fn(|c| (y0..y1).map(|yy| rows[yy * w + x][c]).sum::<f64>() / count + RELMSE_EPSILON)
        })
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Passes of R + Gaussian noise of σ (Box–Muller), a flat image.
    fn noisy_pass(r: f32, sigma: f32, n: usize, rng: &mut Rng) -> Image {
        let mut img = Image::new(n as u32, 1);
        for p in &mut img.pixels {
            let g = |rng: &mut Rng| {
                let (u, v) = (rng.uniform().max(1e-7), rng.uniform());
                (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * v).cos()
            };
            *p = Vec3A::new(r + sigma * g(rng), r + sigma * g(rng), r + sigma * g(rng));
        }
        img
    }

    #[test]
    fn the_halves_give_the_noise_of_the_mean() {
        // Independent passes of σ = 0.2 about R = 1: the mean of n has relMSE
        // σ²/n / (R² + 0.01) against the truth. Over 20 000 pixels × 3 channels
        // the estimate (one χ²₁ term per pixel and channel) has a relative spread
        // of √(2/60 000) = 0.6 %: 3 % is five of them.
        let (r, sigma, n) = (1.0f32, 0.2f32, 20_000);
        let mut rng = Rng::new(7, 0, 0);
        let mut est = Estimator::default();
        let mut sum = vec![Vec3A::ZERO; n];
        let mut ratios = Vec::new();
        for pass in 0..8u32 {
            let img = noisy_pass(r, sigma, n, &mut rng);
            for (s, p) in sum.iter_mut().zip(&img.pixels) {
                *s += *p;
            }
            est.add_pass(pass, &img);
            if pass % 2 == 1 {
                let passes = pass + 1;
                let e = est.estimate(&sum, (passes, n as u32), 1.0, 1, false).unwrap();
                let truth = (sigma * sigma) as f64 / passes as f64 / (1.0 + 0.01);
                ratios.push(e.noise / truth);
                assert_eq!((e.bias2, e.bias_probed, e.relmse), (0.0, false, e.noise));
            }
        }
        // Beside that spread, the denominator is itself noisy and 1/x is convex: a
        // second-order bias, positive, about the divisor's relative variance. A
        // pixel's own A·B has 4σ²/(n R²) (found: +15 % at 2 passes, +3.4 % at 8);
        // the mean of the 5 products of a one-row image's block has a fifth of
        // that. Bound: 3 % + twice that fifth.
        for (k, q) in ratios.iter().enumerate() {
            let passes = 2.0 * (k + 1) as f64;
            let bound = 0.03 + 2.0 * 4.0 * (sigma * sigma) as f64 / (5.0 * passes * (r * r) as f64);
            assert!((q - 1.0).abs() < bound, "{passes} passes: {q} times the truth (bound {bound})");
        }
        assert_eq!(est.history().len(), 4);
        // One pass: no halves, no estimate.
        let mut one = Estimator::default();
        let img = noisy_pass(r, sigma, n, &mut rng);
        one.add_pass(0, &img);
        assert!(one.compute(&img.pixels, (1, n as u32), 1.0, 1, false).is_none());
    }

    #[test]
    fn a_firefly_in_one_half_is_measured_against_its_neighbours() {
        // A flat 0.5 image (3 × 3 median 0.5) but its centre pixel, I = 0.3 or 5.5
        // (f32 pixels: their squares agree with the decimal ones to 1e-7).
        let w = 5;
        let mut image = vec![Vec3A::splat(0.5); 25];
        let mut variance = vec![[0.0; 3]; 25];
        let d = |image: &[Vec3A], variance: &[[f64; 3]]| own_denominator(image, variance, w)[12][0];
        // Ordinary noise (v̂ well under I²): I² − v̂, below the median's square.
        image[12] = Vec3A::splat(0.3);
        variance[12] = [0.02; 3];
        assert!((d(&image, &variance) - (0.09 - 0.02 + 0.01)).abs() < 1e-6);
        // Halves 10.5 and 0.5: I = 5.5, v̂ = 25 = 0.83 I²: still the pixel's own,
        // I² − v̂ = 5.25 (half A's bright sample is not alone).
        image[12] = Vec3A::splat(5.5);
        variance[12] = [25.0; 3];
        assert!((d(&image, &variance) - (30.25 - 25.0 + 0.01)).abs() < 1e-6);
        // Halves 11 and 0: v̂ = I², I² − v̂ = 0: the median's 0.5² instead.
        variance[12] = [30.25; 3];
        assert!((d(&image, &variance) - (0.25 + 0.01)).abs() < 1e-6);
        assert!((own_denominator(&image, &variance, w)[0][0] - (0.25 + 0.01)).abs() < 1e-6, "a quiet pixel: I²");
    }

    #[test]
    fn a_bright_half_is_divided_by_its_block() {
        // A 7 × 7 image whose halves' products are 0.25 (R = 0.5) but at its centre
        // (3, 3), where half A took one bright sample: halves 10.5 and 0.5, product
        // 5.25. Each pixel is divided by the mean product over its 5 × 5 block (the
        // part inside the image) + 0.01.
        let w = 7;
        let mut products = vec![[0.25; 3]; 49];
        products[3 * w + 3] = [5.25; 3];
        let d = block_denominator(&products, w);
        let near = |got: f64, want: f64| (got - want).abs() < 1e-12;
        assert!(near(d[3 * w + 3][0], (24.0 * 0.25 + 5.25) / 25.0 + 0.01), "the centre: {:?}", d[3 * w + 3]);
        assert!(near(d[0][1], 0.25 + 0.01), "a corner's 3 × 3 of the block misses the centre: {:?}", d[0]);
        assert!(near(d[w + 1][2], (15.0 * 0.25 + 5.25) / 16.0 + 0.01), "(1, 1)'s 4 × 4: {:?}", d[w + 1]);
        assert!(near(d[5 * w + 3][0], (19.0 * 0.25 + 5.25) / 20.0 + 0.01), "(3, 5)'s 5 × 4: {:?}", d[5 * w + 3]);
        assert!(near(d[6 * w + 3][0], 0.25 + 0.01), "(3, 6)'s 5 × 3 stops short of the centre: {:?}", d[6 * w + 3]);
    }

    #[test]
    fn the_time_to_a_target_follows_the_log_log_line() {
        // relMSE = 0.01 / t: 1e-3 is reached at t = 10, 7 s after the last at 3 s.
        let history: Vec<Estimate> =
            [1.0, 2.0, 3.0].iter().map(|&t| Estimate { seconds: t, relmse: 0.01 / t, ..Default::default() }).collect();
        let eta = eta(&history, 1e-3).unwrap();
        assert!((eta - 7.0).abs() < 1e-6, "{eta}");
        assert_eq!(super::eta(&history, 0.01), Some(0.0), "already reached");
        assert_eq!(super::eta(&history[..2], 1e-3), None, "two points are too few");
        let flat: Vec<Estimate> =
            [1.0, 2.0, 3.0].iter().map(|&t| Estimate { seconds: t, relmse: 0.01, ..Default::default() }).collect();
        assert_eq!(super::eta(&flat, 1e-3), None, "an error that does not fall has no time");
    }
}
