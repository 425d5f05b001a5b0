//! The record store: an octree in which each record lives in the nodes (at most 8)
//! whose size matches its support (radius × reach) and that overlap it, as in pbrt-v2.
//! A lookup walks the one path from the root to the leaf holding x and tests the
//! records on it, first against a compact copy of each record's centre and support
//! ([`Reach`]: 16 bytes, where the record is 200), so the many candidates a node
//! holds beyond their reach cost one squared distance each. Readers share a
//! read-mostly lock (crossbeam's `ShardedLock`: a reader takes only its own thread's
//! shard, so lookups on different threads do not write one shared lock word); an
//! insert takes every shard briefly for writing, so rayon workers interpolate while
//! others add records.
//!
//! **Keys.** Records are stored, weighted and tested "in front" at a key point and
//! normal ([`Cache::key`]), which need not be where their hemisphere was gathered:
//! on a normal- or bump-mapped surface the key is the hit point with the geometric
//! normal, on a displaced surface the point of the undisplaced base surface with its
//! smooth normal. The gather happens at the true (displaced) point about its
//! geometric normal, and the record is carried to its key by its rotation gradient
//! ([`Record::keyed`]); each lookup carries it on to the shading normal. So a map's
//! fine detail changes a record's value, not the number of records. The cache
//! remembers where each record was gathered ([`GatherSite`]), for refinement.
//! With `base_surface` off (a switch to measure the special case by) every mapped or
//! displaced hit is keyed at its own point and mapped shading normal instead.

mod batch;
mod key;
mod octree;
mod stats;
mod validity;

pub use batch::Batch;
pub use key::{GatherSite, key};
pub use stats::{Lookup, LookupStats, Outcome, RecordValues, Tally};
pub use validity::{LeakCount, valid_records, valid_weight};

use super::Record;
use super::weight::Discriminator;
use crate::photon::gather::BounceCache;
use crate::scene::Hit;
use crossbeam_utils::CachePadded;
use crossbeam_utils::sync::{ShardedLock, ShardedLockReadGuard, ShardedLockWriteGuard};
use glam::Vec3A;
use octree::{Inner, Node, Reach};
use std::sync::atomic::{AtomicU64, Ordering};

/// The cache read by gather paths (see [`Cache::interpolate_bounce`]).
pub struct CacheBounce<'a, D: Discriminator> {
    cache: &'a Cache,
    d: D,
}

impl<D: Discriminator> BounceCache for CacheBounce<'_, D> {
    #[inline]
    fn indirect(&self, hit: &Hit, n_g: Vec3A, n_s: Vec3A) -> Option<Vec3A> {
        let (x, n) = self.cache.key(hit, n_g, n_s);
        self.cache.interpolate_bounce(&self.d, x, n, n_s)
    }
}

/// The irradiance cache.
pub struct Cache {
    inner: ShardedLock<Inner>,
    neighbor_clamp: bool,
    /// Mapped and displaced hits are keyed on the base surface (see the module doc).
    base_surface: bool,
    /// The lookup statistics, one copy per pool thread (modulo [`COUNTER_SHARDS`]),
    /// each on its own cache lines, summed by [`Cache::stats`]: a counter that every
    /// thread writes moves its cache line between cores at each lookup
    /// ([figures](../../../docs/defaults.md#lookup-counters)).
    counters: Box<[CachePadded<Counters>]>,
}

/// Copies of [`Cache`]'s counters: enough that the pool's threads rarely share one.
const COUNTER_SHARDS: usize = 16;

#[derive(Default)]
struct Counters {
    lookups: AtomicU64,
    failures: AtomicU64,
    negative: AtomicU64,
    neighbor: AtomicU64,
    leak_tests: AtomicU64,
    leak_rejections: AtomicU64,
}

impl Cache {
    /// An empty cache over the box [lo, hi] (the scene bounds); `reach` is the
    /// weighting's reach in units of radius (see [`Discriminator::reach`]).
    pub fn new(bounds: (Vec3A, Vec3A), reach: f32, neighbor_clamp: bool) -> Self {
        let center = 0.5 * (bounds.0 + bounds.1);
        let half = (0.5 * (bounds.1 - bounds.0)).max_element().max(1e-30) * 1.01;
        Self {
            inner: ShardedLock::new(Inner {
                records: Vec::new(),
                reaches: Vec::new(),
                sites: Vec::new(),
                root: Node::new(center, half),
                reach: reach.max(1e-3),
                max_radius: 0.0,
            }),
            neighbor_clamp,
            base_surface: true,
            counters: (0..COUNTER_SHARDS).map(|_| CachePadded::default()).collect(),
        }
    }

    /// This thread's copy of the counters (a thread outside the pool uses the first).
    fn counters(&self) -> &Counters {
        &self.counters[rayon::current_thread_index().unwrap_or(0) % COUNTER_SHARDS]
    }

    /// The cache with mapped and displaced hits keyed on the base surface (`true`,
    /// the default) or on their own point and mapped normal (`false`).
    pub fn with_base_surface(self, base_surface: bool) -> Self {
        Self { base_surface, ..self }
    }

    /// The point and normal that records are keyed on at a hit (geometric normal
    /// `n_g` and shading normal `n_s`, both facing the arriving ray): the base
    /// surface's point and normal, facing as `n_g` does (for a hit on an undisplaced
    /// triangle its point and `n_g`); with `base_surface` off, a mapped or displaced
    /// hit's own point and `n_s`.
    #[inline]
    pub fn key(&self, hit: &Hit, n_g: Vec3A, n_s: Vec3A) -> (Vec3A, Vec3A) {
        key(hit, n_g, n_s, self.base_surface)
    }

    fn read(&self) -> ShardedLockReadGuard<'_, Inner> {
        // A panic while holding the lock leaves the records valid (inserts push whole
        // records), so a poisoned lock is still safe to read.
        self.inner.read().unwrap_or_else(|e| e.into_inner())
    }

    fn write(&self) -> ShardedLockWriteGuard<'_, Inner> {
        self.inner.write().unwrap_or_else(|e| e.into_inner())
    }

    pub fn len(&self) -> usize {
        self.read().records.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A copy of every record (for the window and for saving).
    pub fn records(&self) -> Vec<Record> {
        self.read().records.clone()
    }

    /// Every record with where it was gathered (for refinement).
    pub fn records_and_sites(&self) -> (Vec<Record>, Vec<GatherSite>) {
        let g = self.read();
        (g.records.clone(), g.sites.clone())
    }

    /// How many records each pass made (`passes` slots; later passes count in the last),
    /// counted under the lock without copying the records.
    pub fn records_per_pass(&self, passes: usize) -> Vec<usize> {
        let last = passes.max(1) - 1;
        let mut out = vec![0; last + 1];
        for r in &self.read().records {
            out[(r.pass as usize).min(last)] += 1;
        }
        out
    }

    /// Re-buckets the octree for a new reach (after a change of K or a). Records are
    /// kept unchanged.
    pub fn set_reach(&self, reach: f32) {
        let mut g = self.write();
        let reach = reach.max(1e-3);
        if g.reach == reach {
            return;
        }
        g.reach = reach;
        let (c, h) = (g.root.center, g.root.half);
        g.root = Node::new(c, h);
        for id in 0..g.records.len() as u32 {
            g.update_reach(id as usize);
            g.insert_node(id);
        }
    }

    /// Adds a record, first applying neighbour clamping when enabled (Křivánek et al.
    /// 2006): for every pair of overlapping records, R_i ≤ R_j + ‖p_i − p_j‖ and
    /// R_j ≤ R_i + ‖p_i − p_j‖, so radii vary no faster than distance and a small
    /// record (near geometry) shrinks its large neighbours. Returns its index.
    /// The record counts as gathered at its own p and n.
    pub fn insert(&self, rec: Record) -> usize {
        let site = GatherSite { x: rec.p, p_err: rec.p.abs() * 1e-5, n: rec.n };
        self.insert_gathered(rec, site)
    }

    /// [`Cache::insert`] for a record gathered at `site` and keyed elsewhere.
    pub fn insert_gathered(&self, mut rec: Record, site: GatherSite) -> usize {
        let mut g = self.write();
        if self.neighbor_clamp {
            let reach_max = rec.radius + g.max_radius;
            let mut ids = Vec::new();
            g.root.for_each_in_sphere(rec.p, reach_max, &mut |i| ids.push(i));
            ids.sort_unstable();
            ids.dedup();
            let mut clamps = 0;
            for &i in &ids {
                let other = &g.records[i as usize];
                // Only records on the same side of the same surface constrain each other.
                if other.n.dot(rec.n) < 0.5 {
                    continue;
                }
                let d = (other.p - rec.p).length();
                if d >= rec.radius + other.radius {
                    continue;
                }
                if other.radius + d < rec.radius {
                    rec.scale_radii((other.radius + d) / rec.radius);
                    clamps += 1;
                }
            }
            for &i in &ids {
                let other = &mut g.records[i as usize];
                if other.n.dot(rec.n) < 0.5 {
                    continue;
                }
                let d = (other.p - rec.p).length();
                if rec.radius + d < other.radius {
                    other.scale_radii((rec.radius + d) / other.radius);
                    clamps += 1;
                    g.update_reach(i as usize);
                }
            }
            self.counters().neighbor.fetch_add(clamps, Ordering::Relaxed);
        }
        g.max_radius = g.max_radius.max(rec.radius);
        let id = g.records.len() as u32;
        let reach = Reach::new(g.reach, &rec);
        g.records.push(rec);
        g.reaches.push(reach);
        g.sites.push(site);
        g.insert_node(id);
        id as usize
    }

    /// Replaces the values (irradiance and gradients) of existing records.
    /// Positions, normals and radii stay, so the octree stays valid. Indices beyond
    /// the records are ignored.
    pub fn update_values(&self, updates: &[RecordValues]) {
        let mut g = self.write();
        for &(i, e, grad_r, grad_t) in updates {
            if let Some(r) = g.records.get_mut(i) {
                r.e = e;
                r.grad_r = grad_r;
                r.grad_t = grad_t;
            }
        }
    }

    /// Calls `f(record index, record, weight)` for every record valid at (x, n) under
    /// `d` (positive weight, x in front of it, and through the discriminator's leak
    /// test where x lies in the record's corral). Returns the leak tests it made.
    pub fn for_each_valid<D: Discriminator>(
        &self,
        d: &D,
        x: Vec3A,
        n: Vec3A,
        f: impl FnMut(usize, &Record, f32),
    ) -> LeakCount {
        self.visit_valid(d, x, n, false, f)
    }

    /// [`Inner::visit_valid`] under the read lock, its leak tests counted.
    fn visit_valid<D: Discriminator>(
        &self,
        d: &D,
        x: Vec3A,
        n: Vec3A,
        path_only: bool,
        f: impl FnMut(usize, &Record, f32),
    ) -> LeakCount {
        let leaks = self.read().visit_valid(d, x, n, path_only, f);
        self.count(Tally::leaks(leaks));
        leaks
    }

    /// Adds a batch's counts to the statistics.
    pub fn count(&self, t: Tally) {
        let c = self.counters();
        for (counter, v) in [
            (&c.lookups, t.lookups),
            (&c.failures, t.failures),
            (&c.negative, t.negative),
            (&c.leak_tests, t.leak_tests),
            (&c.leak_rejections, t.leak_rejections),
        ] {
            if v > 0 {
                counter.fetch_add(v, Ordering::Relaxed);
            }
        }
    }

    /// A read view for a batch of lookups with no record added between them (the
    /// re-read after a change of K): the lock is taken once for all of them and
    /// nothing is counted per lookup, so rayon workers share it without contending
    /// on the lock's or the counters' cache lines. Its lookups return their
    /// [`Tally`]; add the sum with [`Cache::count`]. Inserts wait while it lives.
    pub fn batch(&self) -> Batch<'_> {
        Batch { inner: self.read() }
    }

    /// The interpolated irradiance at (x, n) (Ward 1988):
    /// E(x) = Σ w_i E_i(x) / Σ w_i over the valid records, with E_i(x) the record
    /// extrapolated by its gradients. `None` when no record is valid here.
    pub fn interpolate<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A) -> Option<Vec3A> {
        self.interpolate_shaded(d, x, n, n)
    }

    /// [`Cache::interpolate`] keyed on the unperturbed normal `n` (weights, the in-front
    /// test) while each record's value is carried to the shading normal `n_s` (a
    /// smooth `vn` normal or a normal map) by its rotation gradient, as Ward &
    /// Heckbert 1992 suggest for bump maps: E_i(x, n_s) = E_i + (n_i × n_s)·∇r + ….
    pub fn interpolate_shaded<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A, n_s: Vec3A) -> Option<Vec3A> {
        self.lookup(d, x, n, n_s).0
    }

    /// [`Cache::interpolate_shaded`], also saying what the lookup did (the outcome
    /// is [`Outcome::Created`] for none valid: the caller makes the record).
    pub fn lookup<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A, n_s: Vec3A) -> (Option<Vec3A>, Lookup) {
        let (e, lookup, tally) = self.batch().lookup(d, x, n, n_s);
        self.count(tally);
        (e, lookup)
    }

    /// A preview's hole filler: [`Cache::interpolate`] under a loose `d` over only
    /// the records the octree holds on x's path (those whose support at the
    /// current K lies near x), so it costs a lookup where testing every record
    /// would cost a scan of the cache per pixel. Left out of the statistics.
    pub fn interpolate_nearby<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A) -> Option<Vec3A> {
        let (e, tally) = self.batch().interpolate_nearby(d, x, n);
        self.count(tally);
        e
    }

    /// [`Cache::interpolate_shaded`] for a gather path's vertex (see
    /// [`crate::irradiance::IcSettings::bounce`]): the same estimate, left out of
    /// the lookup statistics, which count what the image's pixels did.
    pub fn interpolate_bounce<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A, n_s: Vec3A) -> Option<Vec3A> {
        let mean = self.read().weighted_mean(d, x, n, n_s);
        self.count(Tally::leaks(mean.leaks));
        mean.e
    }

    /// The cache as a gather path's [`BounceCache`], read with weighting `d`.
    pub fn as_bounce<D: Discriminator>(&self, d: D) -> CacheBounce<'_, D> {
        CacheBounce { cache: self, d }
    }

    pub fn stats(&self) -> LookupStats {
        let sum = |f: fn(&Counters) -> &AtomicU64| self.counters.iter().map(|c| f(c).load(Ordering::Relaxed)).sum();
        LookupStats {
            lookups: sum(|c| &c.lookups),
            failures: sum(|c| &c.failures),
            negative_clamps: sum(|c| &c.negative),
            neighbor_clamps: sum(|c| &c.neighbor),
            leak_tests: sum(|c| &c.leak_tests),
            leak_rejections: sum(|c| &c.leak_rejections),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::TabellionLamorlette;
    use super::*;
    use crate::sampling::Rng;

    fn rec(p: Vec3A, radius: f32) -> Record {
        Record { axis: Vec3A::X, ..Record::isotropic(p, Vec3A::Z, Vec3A::ONE, radius, 1e-3) }
    }

    /// The octree finds exactly the records a brute-force scan finds, for random
    /// records and query points, at several K (reach) including after a re-bucket.
    #[test]
    fn octree_lookup_matches_brute_force() {
        let mut rng = Rng::new(3, 0, 0);
        let cache = Cache::new((Vec3A::splat(-1.0), Vec3A::splat(1.0)), 1.0, false);
        let mut all = Vec::new();
        for _ in 0..2000 {
            let p = Vec3A::new(rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0, 0.0);
            let r = 0.002 + 0.2 * rng.uniform().powi(3);
            cache.insert(rec(p, r));
            all.push(rec(p, r));
        }
        // Each K with the octree bucketed for it, then K = 0.1 over the octree
        // bucketed for K = 1 (the preview's loosest-K fallback).
        for (k, bucket) in [(1.0, 1.0), (0.1, 0.1), (3.0, 3.0), (0.1, 1.0)] {
            let d = TabellionLamorlette { k };
            cache.set_reach(TabellionLamorlette { k: bucket }.reach());
            for _ in 0..500 {
                let x = Vec3A::new(rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0, 0.0);
                let mut got = Vec::new();
                cache.for_each_valid(&d, x, Vec3A::Z, |i, _, _| got.push(i));
                got.sort_unstable();
                got.dedup();
                let want: Vec<usize> = (0..all.len()).filter(|&i| d.weight(&all[i], x, Vec3A::Z) > 0.0).collect();
                assert_eq!(got, want, "k = {k} over an octree for {bucket}, x = {x}");
                // The viewer's read-out finds the same records.
                let mut shown: Vec<usize> = valid_records(&d, &all, x, Vec3A::Z).iter().map(|v| v.0).collect();
                shown.sort_unstable();
                assert_eq!(shown, want, "read-out at k = {k}, x = {x}");
            }
        }
    }

    /// A batch (one read lock, counts returned) gives each lookup exactly what a
    /// single [`Cache::lookup`] gives, and its summed tally leaves the statistics
    /// where the single lookups leave them: lookups, failures (query points beyond
    /// every record) and clamped extrapolations (steep gradients) all occur.
    #[test]
    fn a_batch_reads_and_counts_as_single_lookups_do() {
        let bounds = (Vec3A::splat(-2.0), Vec3A::splat(2.0));
        let (single, batched) = (Cache::new(bounds, 1.0, false), Cache::new(bounds, 1.0, false));
        let mut rng = Rng::from_seed(11);
        for i in 0..300 {
            let p = Vec3A::new(rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0, 0.0);
            let mut r = rec(p, 0.02 + 0.1 * rng.uniform());
            if i % 3 == 0 {
                r.grad_t = [Vec3A::X * 40.0; 3];
            }
            single.insert(r);
            batched.insert(r);
        }
        let d = TabellionLamorlette { k: 1.0 };
        let points: Vec<Vec3A> =
            (0..2000).map(|_| Vec3A::new(rng.uniform() * 3.0 - 1.5, rng.uniform() * 3.0 - 1.5, 0.0)).collect();
        let one_by_one: Vec<_> = points.iter().map(|&x| single.lookup(&d, x, Vec3A::Z, Vec3A::Z)).collect();
        let batch = batched.batch();
        let mut tally = Tally::default();
        let in_batch: Vec<_> = points
            .iter()
            .map(|&x| {
                let (e, lookup, t) = batch.lookup(&d, x, Vec3A::Z, Vec3A::Z);
                tally = tally + t;
                (e, lookup)
            })
            .collect();
        drop(batch);
        batched.count(tally);
        assert_eq!(one_by_one, in_batch);
        let stats = single.stats();
        assert_eq!(stats, batched.stats());
        assert_eq!(stats.lookups, 2000);
        assert!(stats.failures > 0 && stats.failures < 2000, "{stats:?}");
        assert!(stats.negative_clamps > 0, "{stats:?}");
    }

    /// The read-out applies the lookup's tests beyond the ellipse: a record facing
    /// the other way (the far side of a thin wall) or one the query is behind is not
    /// shown, however near; the Hessian ellipse holds along its axis, not across.
    /// The preview's hole filler sees a subset of what a full scan at its loose K
    /// sees, and at least every record valid at the octree's own K.
    #[test]
    fn the_nearby_fill_sees_the_records_on_the_path() {
        let mut rng = Rng::new(4, 0, 0);
        let cache = Cache::new((Vec3A::splat(-1.0), Vec3A::splat(1.0)), 1.0, false);
        for _ in 0..500 {
            let p = Vec3A::new(rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0, 0.0);
            cache.insert(rec(p, 0.002 + 0.05 * rng.uniform()));
        }
        let (tight, loose) = (TabellionLamorlette { k: 1.0 }, TabellionLamorlette { k: 0.1 });
        let (mut filled, mut holes) = (0, 0);
        for _ in 0..2000 {
            let x = Vec3A::new(rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0, 0.0);
            let near = cache.interpolate_nearby(&loose, x, Vec3A::Z);
            if near.is_some() {
                assert!(cache.interpolate(&loose, x, Vec3A::Z).is_some(), "a subset of the full scan at {x}");
            }
            if cache.interpolate(&tight, x, Vec3A::Z).is_some() {
                assert!(near.is_some(), "a record valid at the octree's K lies on the path at {x}");
            } else if near.is_some() {
                filled += 1;
            } else {
                holes += 1;
            }
        }
        assert!(filled > holes, "the loose K fills most holes: {filled} filled, {holes} left");
    }

    #[test]
    fn the_read_out_uses_the_normal_and_in_front_tests_and_the_ellipse() {
        let d = TabellionLamorlette { k: 1.0 };
        let x = Vec3A::new(0.01, 0.0, 0.0);
        let front = rec(Vec3A::ZERO, 0.1);
        let back = Record { n: -Vec3A::Z, ..rec(Vec3A::ZERO, 0.1) };
        let above = rec(Vec3A::new(0.0, 0.0, 0.05), 0.1);
        let got = valid_records(&d, &[front, back, above], x, Vec3A::Z);
        assert_eq!(got.iter().map(|v| v.0).collect::<Vec<_>>(), vec![0], "{got:?}");
        // Within the ellipse's reach by distance alone, all three would count.
        assert!([front, back, above].iter().all(|r| r.ellipse_distance(1.0, x) < 1.0));
        let mut ellipse = rec(Vec3A::ZERO, 0.4);
        ellipse.radius2 = 0.1;
        let h = super::super::HessianWeight { k: 2.0, scene: None };
        let along = valid_records(&h, &[ellipse], Vec3A::new(0.15, 0.0, 0.0), Vec3A::Z);
        let across = valid_records(&h, &[ellipse], Vec3A::new(0.0, 0.06, 0.0), Vec3A::Z);
        assert_eq!((along.len(), across.len()), (1, 0), "semi-axes 0.2 × 0.05");
    }

    #[test]
    fn a_displaced_hit_is_keyed_on_its_base_and_a_record_carried_there() {
        let (p, base) = (Vec3A::new(0.1, 0.05, 0.0), Vec3A::new(0.1, 0.0, 0.0));
        let ng = Vec3A::new(0.2, 1.0, 0.0).normalize();
        let hit = Hit {
            t: 1.0,
            p,
            p_err: Vec3A::ZERO,
            ng,
            ns: ng,
            base_p: base,
            base_n: Vec3A::Y,
            perturbed: true,
            uv: None,
            prim: 0,
            material: 0,
            front: true,
        };
        assert_eq!(key(&hit, ng, ng, true), (base, Vec3A::Y));
        assert_eq!(key(&hit, -ng, -ng, true), (base, -Vec3A::Y), "the key faces the ray as n_g does");
        assert_eq!(key(&hit, ng, ng, false), (p, ng));
        // Gathered about n_g, keyed on +y: E + (n_g × y)·∇r, and the axis in the new plane.
        let mut r = rec(p, 0.5);
        r.n = ng;
        r.grad_r = [Vec3A::new(0.0, 0.0, 3.0); 3];
        let k = r.keyed(base, Vec3A::Y);
        let want = 1.0 + ng.cross(Vec3A::Y).dot(Vec3A::new(0.0, 0.0, 3.0));
        assert!((k.e.x - want).abs() < 1e-6 && want > 1.5, "{} vs {want}", k.e.x);
        assert!(k.p == base && k.n == Vec3A::Y && k.axis.dot(Vec3A::Y).abs() < 1e-6 && k.radius == r.radius);
    }

    #[test]
    fn shading_normal_is_reached_through_the_rotation_gradient() {
        // Keyed on n = z, evaluated at n_s tilted towards x: (n × n_s)·∇r picks the
        // y component of the rotation gradient.
        let cache = Cache::new((Vec3A::splat(-1.0), Vec3A::splat(1.0)), 1.0, false);
        let mut r = rec(Vec3A::ZERO, 0.5);
        r.grad_r = [Vec3A::new(0.0, 2.0, 0.0); 3];
        cache.insert(r);
        let tl = TabellionLamorlette { k: 1.0 };
        let n_s = Vec3A::new(0.1, 0.0, 1.0).normalize();
        let e = cache.interpolate_shaded(&tl, Vec3A::ZERO, Vec3A::Z, n_s).unwrap();
        let want = 1.0 + Vec3A::Z.cross(n_s).dot(Vec3A::new(0.0, 2.0, 0.0));
        assert!((e.x - want).abs() < 1e-6 && want > 1.1, "{e} vs {want}");
        // Keyed on the tilted normal itself, the record would still count, but the
        // weights use the unperturbed one: same weight as an untilted lookup.
        let e0 = cache.interpolate(&tl, Vec3A::ZERO, Vec3A::Z).unwrap();
        assert_eq!(e0.x, 1.0);
    }

    #[test]
    fn neighbor_clamping_limits_radius_growth() {
        let cache = Cache::new((Vec3A::splat(-1.0), Vec3A::splat(1.0)), 1.0, true);
        cache.insert(rec(Vec3A::ZERO, 0.01));
        cache.insert(rec(Vec3A::new(0.1, 0.0, 0.0), 0.5));
        let r = cache.records();
        assert!((r[1].radius - 0.11).abs() < 1e-6, "{}", r[1].radius);
        // And the other way: a small newcomer shrinks a large neighbour.
        cache.insert(rec(Vec3A::new(-0.3, 0.0, 0.0), 0.02));
        let r = cache.records();
        assert!(r[1].radius <= 0.02 + 0.4 + 1e-6);
        for a in &r {
            for b in &r {
                let d = (a.p - b.p).length();
                if d < a.radius + b.radius {
                    assert!(a.radius <= b.radius + d + 1e-6);
                }
            }
        }
    }
}
