//! Where record refinement spends its gathers ([`Refinement`]): each round regathers
//! the records whose noise costs the image most, not the next ones in turn.
//!
//! A record's value after c gathers has variance σ²/c, and every pixel that reads it
//! inherits that noise as a blotch its passes share. Its share of the image's relMSE
//! is a/c with the record's cost
//! a = Σ_p (w_p/W_p)² · mean_ch[f_p² / (I_p² + 0.01)] · σ̂_p²
//! over the pixels p of the latest pass that read it: w_p/W_p its weight in the
//! pixel's weighted mean, f_p the factor the pixel's radiance takes E with
//! ([`Shading::weight`]), I_p the pixel's mean so far. Minimising Σ a/c under a
//! fixed number of gathers gives c ∝ √a; greedily, a round regathers the records
//! with the largest gain a/(c(c + 1)), the fall of a/c one more gather buys.
//!
//! σ̂_p² predicts the record's variance from the *other* records valid at p: the
//! square of their weighted mean level times their weighted mean relative variance
//! (each from its gathers by Welford's running sum of squares, the mean relative
//! variance over all records while it has one gather). It never reads the record's
//! own gathers: a choice that did (its own σ² or E) regathers the records that came
//! out bright sooner than the dark ones, and since a regather pulls a value back
//! towards the truth, it leaves the dark ones standing and the image low (0.7 % on
//! the sky-lit Sponza, 12 seeds). Figures:
//! [speed against error](../../../docs/results/speed-vs-error.md#refinement-where-the-noise-costs).

use crate::irradiance::cache::Cache;
use crate::irradiance::{Discriminator, Record, Tally};
use crate::render::cached_gather::Shading;
use glam::Vec3A;
use rayon::prelude::*;

/// The refinement's state per record (index = the record's in the cache).
#[derive(Debug, Default)]
pub(super) struct Refinement {
    /// Gathers merged into each record; 0 after the photon maps changed (the next
    /// gather replaces the value).
    gathers: Vec<u32>,
    /// Welford's sum of squared deviations of the record's gathers (mean over the
    /// channels).
    m2: Vec<f32>,
    /// Each record's cost a, as last measured.
    cost: Vec<f32>,
}

/// A record valid at a pixel: (index, weight, level, relative variance).
type Valid = (usize, f32, f32, f32);

/// The mean of a value's channels.
fn level(e: Vec3A) -> f32 {
    (e.x + e.y + e.z) / 3.0
}

/// Each record's share of one pixel's cost, `q` = mean_ch[f² / (I² + 0.01)] there:
/// (w/W)² · q · σ̂², σ̂² from the other records valid at the pixel (their weighted
/// mean level squared times their weighted mean relative variance), or `alone`
/// where the record has the pixel (nearly) to itself.
fn pixel_costs(valid: &[Valid], q: f32, alone: f32) -> impl Iterator<Item = (usize, f32)> + '_ {
    let total: f32 = valid.iter().map(|v| v.1).sum();
    let sum_l: f32 = valid.iter().map(|v| v.1 * v.2).sum();
    let sum_r: f32 = valid.iter().map(|v| v.1 * v.3).sum();
    valid.iter().filter(move |_| total > 0.0).map(move |&(i, w, l, r)| {
        let others = total - w;
        let var = if others > 1e-3 * total {
            let (l, r) = ((sum_l - w * l) / others, (sum_r - w * r) / others);
            l * l * r
        } else {
            alone
        };
        (i, (w / total) * (w / total) * q * var)
    })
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
        self.cost.resize(records, 0.0);
    }

    /// Gathers merged into record `i` so far.
    pub fn count(&self, i: usize) -> u32 {
        self.gathers[i]
    }

    /// Each record's relative variance per gather (`None` below two gathers), of its
    /// levels `l`.
    fn relative_variances(&self, l: &[f32]) -> Vec<Option<f32>> {
        let rv = |(&c, &m2), &l: &f32| (c >= 2 && l > 0.0).then(|| m2 / (c - 1) as f32 / (l * l));
        self.gathers.iter().zip(&self.m2).zip(l).map(|(g, l)| rv(g, l)).collect()
    }

    /// Each record's cost a from the latest pass's `shading` and the image's mean so far
    /// (`sum` over `passes`), its records (`records`, the cache's as they stand) found
    /// valid under `d`.
    pub fn measure_costs<D: Discriminator>(
        &mut self,
        (cache, records): (&Cache, &[Record]),
        d: &D,
        shading: &[Shading],
        (sum, passes): (&[Vec3A], u32),
    ) {
        let levels: Vec<f32> = records.iter().map(|r| level(r.e)).collect();
        let n = levels.len();
        self.grow(n);
        let own = self.relative_variances(&levels);
        let known: Vec<f32> = own.iter().flatten().copied().collect();
        let prior = if known.is_empty() { 1.0 } else { known.iter().sum::<f32>() / known.len() as f32 };
        let rv: Vec<f32> = own.iter().map(|r| r.unwrap_or(prior)).collect();
        let mean_level = levels.iter().sum::<f32>() / n.max(1) as f32;
        let alone = mean_level * mean_level * prior;
        let scale = 1.0 / passes.max(1) as f32;
        const CHUNK: usize = 1024;
        // One read lock for the whole walk, its leak tests counted once (as the
        // re-read after a change of K does).
        let batch = cache.batch();
        let (cost, tally) = shading
            .par_chunks(CHUNK)
            .zip(sum.par_chunks(CHUNK))
            .fold(
                || (vec![0.0f32; n], Tally::default()),
                |(mut cost, mut tally), (shading, sum)| {
                    let mut valid: Vec<Valid> = Vec::new();
                    for (s, total) in shading.iter().zip(sum) {
                        if s.weight == Vec3A::ZERO {
                            continue;
                        }
                        let mean = *total * scale;
                        let f = s.weight * s.weight / (mean * mean + Vec3A::splat(0.01));
                        valid.clear();
                        tally = tally
                            + batch.for_each_valid(d, s.x, s.n, |i, _, w| {
                                if i < n {
                                    valid.push((i, w, levels[i], rv[i]));
                                }
                            });
                        for (i, a) in pixel_costs(&valid, level(f), alone) {
                            cost[i] += a;
                        }
                    }
                    (cost, tally)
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
        self.cost = cost;
    }

    /// The `budget` records (of `records`) whose next gather lowers the image's error
    /// most, by the gain a/(c(c + 1)); records never measured count as unused.
    pub fn choose(&mut self, records: usize, budget: usize) -> Vec<usize> {
        self.grow(records);
        let mut gains: Vec<(f32, usize)> = (0..records)
            .map(|i| match self.gathers[i] {
                0 => (f32::INFINITY, i),
                c => (self.cost[i] / (c as f32 * (c as f32 + 1.0)), i),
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

    fn with(gathers: Vec<u32>, m2: Vec<f32>, cost: Vec<f32>) -> Refinement {
        Refinement { gathers, m2, cost }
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
        // Costs 1, 0, 3, 1 with gathers 3, 3, 3, 6: the gains a/(c(c + 1)) are
        // 0.083, 0, 0.25, 0.024, so a budget of two takes 2 and 0, never the unused
        // record 1.
        let mut r = with(vec![3, 3, 3, 6], vec![0.0; 4], vec![1.0, 0.0, 3.0, 1.0]);
        let mut ids = r.choose(4, 2);
        ids.sort();
        assert_eq!(ids, vec![0, 2]);
        // A record whose value is to be replaced (no gather since the maps changed)
        // goes first whatever its cost.
        r.gathers[1] = 0;
        assert_eq!(r.choose(4, 1), vec![1]);
    }

    #[test]
    fn a_records_cost_reads_its_neighbours_not_its_own_gathers() {
        // Three records at a pixel, weights 1, 2, 1: record 0's predicted variance
        // is that of records 1 and 2, level (2·2 + 1·4)/3 = 8/3, relative variance
        // (2·0.5 + 1·0.2)/3 = 0.4, so its cost is (1/4)² · q · (8/3)² · 0.4.
        let q = 0.7;
        let valid = [(0, 1.0, 1.0, 0.1), (1, 2.0, 2.0, 0.5), (2, 1.0, 4.0, 0.2)];
        let cost = |v: &[Valid]| pixel_costs(v, q, 99.0).find(|c| c.0 == 0).unwrap().1;
        let want = 0.25f32.powi(2) * q * (8.0f32 / 3.0).powi(2) * 0.4;
        assert!((cost(&valid) - want).abs() < 1e-6 * want, "{} against {want}", cost(&valid));
        // Its own level and variance (a bright or noisy gather) leave it where it is;
        // a neighbour's move it.
        let mut bright = valid;
        bright[0].2 = 50.0;
        bright[0].3 = 9.0;
        // (to float rounding: the others' sums are the totals less the record's own)
        assert!((cost(&bright) - cost(&valid)).abs() < 1e-5 * want);
        let mut other = valid;
        other[2].3 = 0.8;
        assert!(cost(&other) > 1.5 * cost(&valid));
        // Alone at a pixel it takes the fallback.
        assert_eq!(pixel_costs(&valid[..1], q, 99.0).next(), Some((0, q * 99.0)));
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
        // Records over four decades of usage, each gather's variance 0.5 or 2 (their
        // costs a = u·σ²), refined in rounds of 10 from one gather each. Σ a/c must
        // come within 5 % of the best allocation of the same gathers (c ≥ 1), and
        // far below the even split's Σ a / (C / N).
        let n = 200;
        let sigma2: Vec<f32> = (0..n).map(|i| if i % 2 == 0 { 0.5 } else { 2.0 }).collect();
        let usage: Vec<f32> = (0..n).map(|i| 10f32.powf(4.0 * i as f32 / n as f32 - 2.0)).collect();
        let a: Vec<f32> = (0..n).map(|i| usage[i] * sigma2[i]).collect();
        let mut r = with(vec![1; n], vec![0.0; n], a.clone());
        for _ in 0..200 {
            for i in r.choose(n, 10) {
                r.gathers[i] += 1;
            }
        }
        let spent: f32 = r.gathers.iter().map(|&c| c as f32).sum();
        let err: f32 = (0..n).map(|i| a[i] / r.gathers[i] as f32).sum();
        let best = best_allocation(&a, spent);
        let even = a.iter().sum::<f32>() / (spent / n as f32);
        assert!(err < 1.05 * best, "greedy {err} against the best {best}");
        assert!(err < 0.6 * even, "greedy {err} against the even split {even}");
    }
}
