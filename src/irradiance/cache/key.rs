//! A hit's key: the point and normal at which the cache stores, weights and tests a
//! record (the base surface of a mapped or displaced hit; see the [`super`] module
//! doc), and where a record was gathered when that is elsewhere.

use crate::scene::Hit;
use glam::Vec3A;

/// The key of a hit ([`Cache::key`]) for a cache keyed on the base surface or not.
#[inline]
pub fn key(hit: &Hit, n_g: Vec3A, n_s: Vec3A, base_surface: bool) -> (Vec3A, Vec3A) {
    if !base_surface && hit.perturbed {
        return (hit.p, n_s);
    }
    (hit.base_p, if n_g.dot(hit.ng) < 0.0 { -hit.base_n } else { hit.base_n })
}

/// Where a record's hemisphere was gathered: the point, its error bound and the
/// normal (the record's own p and n unless it was keyed elsewhere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GatherSite {
    pub x: Vec3A,
    pub p_err: Vec3A,
    pub n: Vec3A,
}
