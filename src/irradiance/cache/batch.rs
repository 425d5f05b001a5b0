//! A batch of lookups under one read lock ([`super::Cache::batch`]).

use super::super::Record;
use super::super::weight::Discriminator;
use super::octree::Inner;
use super::stats::{Lookup, Outcome, Tally};
use crossbeam_utils::sync::ShardedLockReadGuard;
use glam::Vec3A;

/// The cache read-locked for a batch of lookups ([`Cache::batch`]).
pub struct Batch<'a> {
    pub(super) inner: ShardedLockReadGuard<'a, Inner>,
}

impl Batch<'_> {
    /// [`Cache::lookup`], with its counts returned instead of added.
    pub fn lookup<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A, n_s: Vec3A) -> (Option<Vec3A>, Lookup, Tally) {
        let mean = self.inner.weighted_mean(d, x, n, n_s);
        let outcome = if mean.leaks.rejections > 0 {
            Outcome::LeakLost
        } else if mean.e.is_none() {
            Outcome::Created
        } else if mean.negative > 0 {
            Outcome::NegativeClamped
        } else {
            Outcome::Interpolated
        };
        let tally = Tally {
            lookups: 1,
            failures: u64::from(mean.e.is_none()),
            negative: mean.negative,
            ..Tally::leaks(mean.leaks)
        };
        (mean.e, Lookup { outcome, records: mean.used.min(u16::MAX as u32) as u16 }, tally)
    }

    /// [`Cache::for_each_valid`], with its leak tests returned instead of added.
    pub fn for_each_valid<D: Discriminator>(
        &self,
        d: &D,
        x: Vec3A,
        n: Vec3A,
        f: impl FnMut(usize, &Record, f32),
    ) -> Tally {
        Tally::leaks(self.inner.visit_valid(d, x, n, false, f))
    }

    /// [`Cache::interpolate_nearby`], with its counts returned instead of added.
    pub fn interpolate_nearby<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A) -> (Option<Vec3A>, Tally) {
        let (e, leaks) = self.inner.interpolate_nearby(d, x, n);
        (e, Tally::leaks(leaks))
    }
}
