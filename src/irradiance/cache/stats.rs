//! What lookups did: the counts the cache keeps, one pixel's outcome for the
//! viewer's layers, and a batch's tally.

use super::validity::LeakCount;
use glam::Vec3A;

/// New values for record `.0`: (index, E, rotation gradient, translation gradient).
pub type RecordValues = (usize, Vec3A, [Vec3A; 3], [Vec3A; 3]);

/// Counts kept by the cache (read them with [`Cache::stats`]); in the render's
/// `--stats` JSON under the names given.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LookupStats {
    #[serde(rename = "cache_lookups")]
    pub lookups: u64,
    /// Lookups that found no valid record (each made a record or, in a preview,
    /// fell back).
    #[serde(rename = "interpolation_failures")]
    pub failures: u64,
    /// Record extrapolations that went negative in some channel and were clamped.
    #[serde(rename = "negative_extrapolations")]
    pub negative_clamps: u64,
    /// Radii reduced by neighbour clamping.
    pub neighbor_clamps: u64,
    /// Leak tests traced (Hessian strategy: a lookup from a blocked direction).
    pub leak_tests: u64,
    /// Records the leak test rejected (a surface between lookup and record).
    pub leak_rejections: u64,
}

/// What one pixel's lookup did, for the viewer's `cache` and `records` layers
/// ([`Cache::lookup`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Lookup {
    pub outcome: Outcome,
    /// The records the lookup found valid (and used, unless it made a new one).
    pub records: u16,
}

/// A lookup's outcome, by precedence: the first that applies of a record lost to
/// the leak test, a new record made, an extrapolation clamped at zero, a plain
/// interpolation (and, in a preview pass, the fallback that fills a hole).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Outcome {
    /// No lookup: the pixel's ray found no diffuse surface.
    #[default]
    None,
    Interpolated,
    /// Interpolated, with at least one record's extrapolation clamped at zero.
    NegativeClamped,
    /// No record was valid and a new one was made.
    Created,
    /// The leak test rejected at least one record.
    LeakLost,
    /// No record was valid in a preview pass, which makes none: the loosest K filled in.
    Fallback,
}

/// A weighted mean over the valid records: the estimate (`None` with no weight),
/// the extrapolations clamped at zero, the records used, those the leak test lost.
pub(super) struct Mean {
    pub(super) e: Option<Vec3A>,
    pub(super) negative: u64,
    pub(super) used: u32,
    pub(super) leaks: LeakCount,
}

/// What a batch of lookups did, for [`Cache::count`] ([`LookupStats`]'s fields).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    pub lookups: u64,
    pub failures: u64,
    pub negative: u64,
    pub leak_tests: u64,
    pub leak_rejections: u64,
}

impl Tally {
    pub(super) fn leaks(l: LeakCount) -> Self {
        Tally { leak_tests: l.tests, leak_rejections: l.rejections, ..Tally::default() }
    }
}

impl std::ops::Add for Tally {
    type Output = Tally;
    fn add(self, o: Tally) -> Tally {
        Tally {
            lookups: self.lookups + o.lookups,
            failures: self.failures + o.failures,
            negative: self.negative + o.negative,
            leak_tests: self.leak_tests + o.leak_tests,
            leak_rejections: self.leak_rejections + o.leak_rejections,
        }
    }
}
