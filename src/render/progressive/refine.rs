//! Where record refinement spends its gathers ([`Refinement`]): each round regathers
//! the records whose own noise costs the image most, not the next ones in turn.
//!
//! A record's value after c gathers has variance σ²/c, and every pixel that reads it
//! inherits that noise as a blotch its passes share. Its share of the image's relMSE
//! is a/c with a = u·σ², where the record's usage
//! u = Σ_p (w_p/W_p)² · mean_ch[f_p² / (I_p² + 0.01)]
//! sums over the pixels p of the latest pass that read it: w_p/W_p its weight in the
//! pixel's weighted mean, f_p the factor the pixel's radiance takes E with
//! ([`Shading::weight`]), I_p the pixel's mean so far. Minimising Σ a/c under a
//! fixed number of gathers gives c ∝ √a; greedily, a round regathers the records
//! with the largest gain a/(c(c + 1)), the fall of a/c one more gather buys.
//! σ² comes from the record's own gathers (Welford's running sum of squares, its mean
//! over the channels), shrunk towards a prior of s²·E² while they are few, with s²
//! the mean relative variance over the records gathered at least twice. Figures:
//! [speed against error](../../../docs/results/speed-vs-error.md#refinement-where-the-noise-costs).

use crate::irradiance::cache::Cache;
use crate::irradiance::{Discriminator, Tally};
use crate::render::cached_gather::Shading;
use glam::Vec3A;
use rayon::prelude::*;

/// Weight of the prior on a record's variance, in gathers: with c gathers the
/// record's own estimate (c − 1 degrees of freedom) counts c − 1 against this.
const PRIOR_GATHERS: f32 = 2.0;

/// The refinement's state per record (index = the record's in the cache).
#[derive(Debug, Default)]
pub(super) struct Refinement {
    /// Gathers merged into each record; 0 after the photon maps changed (the next
    /// gather replaces the value).
    gathers: Vec<u32>,
    /// Welford's sum of squared deviations of the record's gathers (mean over the
    /// channels).
    m2: Vec<f32>,
    /// Each record's usage u, as last measured.
    usage: Vec<f32>,
}

impl Refinement {
    /// Forgets every record (a new cache).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Every record's value is to be replaced by its next gather (the photon maps
    /// changed).
    pub fn restart(&mut self) {
        self.gathers.iter_mut().for_each(|c| *c = 0);
        self.m2.iter_mut().for_each(|m| *m = 0.0);
    }

    /// Every record was gathered once afresh (relit): counts back to one.
    pub fn regathered(&mut self, records: usize) {
        self.gathers = vec![1; records];
        self.m2 = vec![0.0; records];
    }

    /// Makes room for records added since, each gathered once.
    fn grow(&mut self, records: usize) {
        self.gathers.resize(records, 1);
        self.m2.resize(records, 0.0);
        self.usage.resize(records, 0.0);
    }

    /// Gathers merged into record `i` so far.
    pub fn count(&self, i: usize) -> u32 {
        self.gathers[i]
    }

    /// Each record's usage from the latest pass's `shading` and the image's mean so far
    /// (`sum` over `passes`), its records found valid under `d`.
    pub fn measure_usage<D: Discriminator>(
        &mut self,
        cache: &Cache,
        d: &D,
        shading: &[Shading],
        (sum, passes): (&[Vec3A], u32),
    ) {
        let n = cache.len();
        self.grow(n);
        let scale = 1.0 / passes.max(1) as f32;
        const CHUNK: usize = 1024;
        // One read lock for the whole walk, its leak tests counted once (as the
        // re-read after a change of K does).
        let batch = cache.batch();
        let (usage, tally) = shading
            .par_chunks(CHUNK)
            .zip(sum.par_chunks(CHUNK))
            .fold(
                || (vec![0.0f32; n], Tally::default()),
                |(mut usage, mut tally), (shading, sum)| {
                    let mut valid = Vec::new();
                    for (s, total) in shading.iter().zip(sum) {
                        if s.weight == Vec3A::ZERO {
                            continue;
                        }
                        let mean = *total * scale;
                        let f = s.weight * s.weight / (mean * mean + Vec3A::splat(0.01));
                        let q = (f.x + f.y + f.z) / 3.0;
                        valid.clear();
                        tally = tally + batch.for_each_valid(d, s.x, s.n, |i, _, w| valid.push((i, w)));
                        let total: f32 = valid.iter().map(|v| v.1).sum();
                        if total > 0.0 {
                            for &(i, w) in &valid {
                                if let Some(u) = usage.get_mut(i) {
                                    *u += (w / total) * (w / total) * q;
                                }
                            }
                        }
                    }
                    (usage, tally)
                },
            )
            .reduce(
                || (vec![0.0f32; n], Tally::default()),
                |(mut a, ta), (b, tb)| {
                    a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                    (a, ta + tb)
                },
            );
        drop(batch);
        cache.count(tally);
        self.usage = usage;
    }

    /// The `budget` records (of the values `e`, one per record) whose next gather
    /// lowers the image's error most, by the gain a/(c(c + 1)); records never
    /// measured count as unused.
    pub fn choose(&mut self, e: &[Vec3A], budget: usize) -> Vec<usize> {
        self.grow(e.len());
        let level = |e: Vec3A| (e.x + e.y + e.z) / 3.0;
        let prior = {
            let (mut sum, mut n) = (0.0f64, 0u32);
            for ((&c, &m2), &e) in self.gathers.iter().zip(&self.m2).zip(e) {
                let l = level(e);
                if c >= 2 && l > 0.0 {
                    sum += (m2 / (c - 1) as f32 / (l * l)) as f64;
                    n += 1;
                }
            }
            if n > 0 { (sum / n as f64) as f32 } else { 1.0 }
        };
        let mut gains: Vec<(f32, usize)> = (0..e.len())
            .map(|i| {
                let c = self.gathers[i];
                if c == 0 {
                    return (f32::INFINITY, i);
                }
                let l = level(e[i]);
                let own = (c - 1) as f32;
                let var = (self.m2[i] + PRIOR_GATHERS * prior * l * l) / (own + PRIOR_GATHERS);
                let c = c as f32;
                (self.usage[i] * var / (c * (c + 1.0)), i)
            })
            .collect();
        let budget = budget.max(1).min(gains.len());
        if budget < gains.len() {
            gains.select_nth_unstable_by(budget, |a, b| b.0.total_cmp(&a.0));
        }
        gains[..budget].iter().map(|g| g.1).collect()
    }

    /// Counts one more gather for each (record, old mean E, new mean
    /// E_new = (c·E + E′)/(c + 1) with the fresh gather E′), its sum of squares
    /// updated by Welford's step
    /// M₂ ← M₂ + (E′ − E)(E′ − E_new), which with E′ = (c + 1)·E_new − c·E is
    /// c(c + 1)·(E_new − E)².
    pub fn merged(&mut self, done: impl IntoIterator<Item = (usize, Vec3A, Vec3A)>) {
        for (i, old, mean) in done {
            let c = self.gathers[i] as f32;
            let d = mean - old;
            let step = c * (c + 1.0) * (d * d).dot(Vec3A::ONE) / 3.0;
            self.m2[i] = if c == 0.0 { 0.0 } else { self.m2[i] + step };
            self.gathers[i] += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(gathers: Vec<u32>, m2: Vec<f32>, usage: Vec<f32>) -> Refinement {
        Refinement { gathers, m2, usage }
    }

    #[test]
    fn welfords_step_gives_the_gathers_sample_variance() {
        // Gathers of one record: the running M₂ over (c − 1) must be the sample
        // variance computed directly (mean over channels), to float rounding.
        let values: Vec<Vec3A> =
            (0..9).map(|k| Vec3A::new(k as f32, (k * k % 5) as f32, 2.0 - 0.3 * k as f32)).collect();
        let mut r = with(vec![1], vec![0.0], vec![0.0]);
        let mut mean = values[0];
        for &v in &values[1..] {
            let c = r.count(0) as f32;
            let next = (mean * c + v) / (c + 1.0);
            r.merged([(0, mean, next)]);
            mean = next;
        }
        let n = values.len() as f32;
        let direct = values.iter().fold(Vec3A::ZERO, |a, &v| a + v) / n;
        let var = values.iter().map(|&v| ((v - direct) * (v - direct)).dot(Vec3A::ONE) / 3.0).sum::<f32>() / (n - 1.0);
        assert_eq!(r.count(0), 9);
        assert!((mean - direct).abs().max_element() < 1e-5);
        assert!((r.m2[0] / (n - 1.0) - var).abs() < 1e-4 * var, "{} against {var}", r.m2[0] / (n - 1.0));
    }

    #[test]
    fn a_round_takes_the_records_whose_noise_costs_most() {
        // Four records of E = 1, three gathers each but record 3's six: record 1 is
        // read by no pixel, record 2's own variance is 4 against 0.01 for 0 and 3.
        // With the prior (their mean, 2.0) the variances are 1.005, 3, 0.58 for
        // 0, 2, 3, the gains u·σ²/(c(c + 1)) 0.084, 0.25, 0.014: a budget of two
        // takes 2 and 0, never the unused record.
        let e = vec![Vec3A::ONE; 4];
        let mut r = with(vec![3, 3, 3, 6], vec![0.02, 8.0, 8.0, 0.05], vec![1.0, 0.0, 1.0, 1.0]);
        let mut ids = r.choose(&e, 2);
        ids.sort();
        assert_eq!(ids, vec![0, 2]);
        // A record whose value is to be replaced (no gather since the maps changed)
        // goes first whatever its usage.
        r.gathers[1] = 0;
        assert_eq!(r.choose(&e, 1), vec![1]);
    }

    /// The least Σ a/c over real c ≥ 1 with Σ c = `spent`: c = max(1, λ√a) (Lagrange,
    /// with the bound), λ by bisection.
    fn best_allocation(a: &[f32], spent: f32) -> f32 {
        let total = |l: f32| a.iter().map(|x| (l * x.sqrt()).max(1.0)).sum::<f32>();
        let (mut lo, mut hi) = (0.0f32, 1e6f32);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if total(mid) < spent { lo = mid } else { hi = mid }
        }
        a.iter().map(|x| x / (lo * x.sqrt()).max(1.0)).sum()
    }

    #[test]
    fn greedy_rounds_come_near_the_best_allocation() {
        // Records read by the image over four decades of usage, each gather's variance
        // 0.5 or 2 (relative to E = 1), refined in rounds of 10 from one gather each;
        // each record's M₂ is set to its exact (c − 1)·σ² after every round, so what
        // is tested is the choice, with its prior. Σ a/c must come within 5 % of the
        // best allocation of the same gathers (c ≥ 1), and far below the even
        // split's Σ a / (C / N).
        let n = 200;
        let sigma2: Vec<f32> = (0..n).map(|i| if i % 2 == 0 { 0.5 } else { 2.0 }).collect();
        let usage: Vec<f32> = (0..n).map(|i| 10f32.powf(4.0 * i as f32 / n as f32 - 2.0)).collect();
        let mut r = with(vec![1; n], vec![0.0; n], usage.clone());
        let e = vec![Vec3A::ONE; n];
        for _ in 0..200 {
            for i in r.choose(&e, 10) {
                r.gathers[i] += 1;
            }
            for ((m2, &c), &s2) in r.m2.iter_mut().zip(&r.gathers).zip(&sigma2) {
                *m2 = (c - 1) as f32 * s2;
            }
        }
        let a: Vec<f32> = (0..n).map(|i| usage[i] * sigma2[i]).collect();
        let spent: f32 = r.gathers.iter().map(|&c| c as f32).sum();
        let err: f32 = (0..n).map(|i| a[i] / r.gathers[i] as f32).sum();
        let best = best_allocation(&a, spent);
        let even = a.iter().sum::<f32>() / (spent / n as f32);
        assert!(err < 1.05 * best, "greedy {err} against the best {best}");
        assert!(err < 0.6 * even, "greedy {err} against the even split {even}");
    }
}
