//! Whether a record may be used at a point: its weight, the in-front test and the
//! leak test, the one validity test of every lookup.

use super::super::Record;
use super::super::weight::{Discriminator, in_front};
use glam::Vec3A;

/// Leak tests made and records they rejected, counted by [`valid_weight`].
#[derive(Clone, Copy, Debug, Default)]
pub struct LeakCount {
    pub tests: u64,
    pub rejections: u64,
}

/// The weight of record r at (x, n) under `d` where the cache would use it, `None`
/// where not: a positive weight, x in front of the record ([`in_front`]), and,
/// where x lies in the record's corral, the discriminator's leak test. The one
/// validity test of every lookup ([`Cache::for_each_valid`]) and of [`valid_records`].
#[inline]
pub fn valid_weight<D: Discriminator>(d: &D, r: &Record, x: Vec3A, n: Vec3A, leaks: &mut LeakCount) -> Option<f32> {
    let w = d.weight(r, x, n);
    if !(w > 0.0 && in_front(r, x, n)) {
        return None;
    }
    if D::LEAK_TEST
        && r.corralled(x)
        && let Some(blocked) = d.leaks(r, x, n)
    {
        leaks.tests += 1;
        if blocked {
            leaks.rejections += 1;
            return None;
        }
    }
    Some(w)
}

/// The records of `records` valid at (x, n) under `d`, as the cache's lookup finds
/// them ([`valid_weight`], every record tested): (index, weight), heaviest first.
pub fn valid_records<D: Discriminator>(d: &D, records: &[Record], x: Vec3A, n: Vec3A) -> Vec<(usize, f32)> {
    let mut leaks = LeakCount::default();
    let mut v: Vec<(usize, f32)> =
        records.iter().enumerate().filter_map(|(i, r)| valid_weight(d, r, x, n, &mut leaks).map(|w| (i, w))).collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    v
}
