//! A photon map: the stored photons in a k-d tree (kiddo's immutable tree, in a
//! rotated frame), the k-nearest density estimate, and the irradiance precomputed at
//! a share of the photons (Christensen 1999) with its nearest-one lookup.

use glam::Vec3A;
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use rayon::prelude::*;
use std::f32::consts::PI;
use std::num::NonZero;

/// One stored photon.
#[derive(Clone, Copy, Debug)]
pub struct Photon {
    pub p: Vec3A,
    /// Unit direction towards where the photon came from.
    pub wi: Vec3A,
    /// RGB power (flux).
    pub power: Vec3A,
    /// Unit surface normal on the side the photon arrived from.
    pub n: Vec3A,
}

type Tree = ImmutableKdTree<f32, u32, 3, 32>;

/// The frame the k-d trees hold their points in: the world turned by a fixed
/// rotation (about the axis (1, 2, 3)/√14 by 1 radian), so that no wall of a scene
/// modelled along the axes lies on a splitting plane. Photons on such a wall share
/// one coordinate exactly; every split on that axis then has the query on its
/// plane, and a search must descend both sides. The nearest-one search of the
/// precomputed irradiance gains most; the 64-nearest search, which visits several
/// leaves anyway, gains nothing (`docs/defaults.md#photon-tree-frame`, from
/// `cargo bench --bench cache -- photon_`). Distances do not change under a rotation, so
/// the neighbours found are the same (up to rounding in the last bit).
fn tree_point(p: Vec3A) -> [f32; 3] {
    const R: glam::Mat3A = glam::Mat3A::from_cols_array(&TREE_ROTATION);
    (R * p).to_array()
}

/// [`tree_point`]'s rotation, column-major: Rodrigues' formula
/// R = cos θ I + sin θ [a]× + (1 − cos θ) a aᵀ for the unit axis a = (1, 2, 3)/√14
/// and θ = 1 (checked by a test).
pub(super) const TREE_ROTATION: [f32; 9] = [
    0.573_137_9,
    0.740_348_8,
    -0.351_278_5,
    -0.609_006_64,
    0.671_644_5,
    0.421_905_88,
    0.548_291_8,
    -0.027_879_283,
    0.835_822_2,
];

/// A photon map: photons and a k-d tree over their positions.
pub struct PhotonMap {
    pub(super) photons: Vec<Photon>,
    pub(super) tree: Option<Tree>,
}

/// Photons whose normal deviates more than this from the query normal are
/// rejected (cos 25°): they lie on another surface (a corner, the other side of a
/// thin wall) and would leak their light.
const NORMAL_AGREEMENT: f32 = 0.9;

/// Photons farther than this fraction of their distance off the query's tangent
/// plane are rejected: the search disc is flattened (Jensen 2001, §7.2's disc
/// filter), so a photon on a step, a ledge or a parallel surface just below does not
/// count as if it had landed on the queried surface.
const PLANE_TOLERANCE: f32 = 0.25;

/// Whether photon (or point) `q` with normal `qn` may stand for the surface at x, n.
#[inline]
pub(super) fn on_surface(x: Vec3A, n: Vec3A, q: Vec3A, qn: Vec3A) -> bool {
    let d = q - x;
    qn.dot(n) > NORMAL_AGREEMENT && d.dot(n).abs() <= PLANE_TOLERANCE * d.length()
}

impl PhotonMap {
    /// Builds the k-d tree over the photons.
    pub fn new(photons: Vec<Photon>) -> Self {
        let tree = (!photons.is_empty()).then(|| {
            let points: Vec<[f32; 3]> = photons.iter().map(|p| tree_point(p.p)).collect();
            Tree::new_from_slice(&points)
        });
        Self { photons, tree }
    }

    pub fn len(&self) -> usize {
        self.photons.len()
    }

    pub fn is_empty(&self) -> bool {
        self.photons.is_empty()
    }

    pub fn photons(&self) -> &[Photon] {
        &self.photons
    }

    /// The (up to) `k` nearest photons to `x` within `max_r` that lie on the queried
    /// surface ([`on_surface`]: normal agreement and the flattened disc), with the
    /// squared distance to the farthest one found (k-nearest density estimation
    /// radius; `max_r²` when fewer were found).
    pub fn nearest(&self, x: Vec3A, n: Vec3A, k: usize, max_r: f32) -> (Vec<&Photon>, f32) {
        let Some(tree) = &self.tree else { return (Vec::new(), max_r * max_r) };
        let found = tree.nearest_n_within::<SquaredEuclidean>(
            &tree_point(x),
            max_r * max_r,
            NonZero::new(k.max(1)).expect("k ≥ 1"),
            true,
        );
        let r2 = if found.len() >= k { found.last().map_or(max_r * max_r, |f| f.distance) } else { max_r * max_r };
        let photons =
            found.iter().map(|f| &self.photons[f.item as usize]).filter(|p| on_surface(x, n, p.p, p.n)).collect();
        (photons, r2)
    }

    /// Irradiance density estimate E(x) ≈ Σ Φ_p / (π r²) over the k nearest photons
    /// on the surface at x arriving at the front of n (Jensen 2001, eq. 7.6 with a disc kernel).
    pub fn irradiance(&self, x: Vec3A, n: Vec3A, k: usize, max_r: f32) -> Vec3A {
        let (photons, r2) = self.nearest(x, n, k, max_r);
        if photons.is_empty() || !(r2 > 0.0) {
            return Vec3A::ZERO;
        }
        let sum: Vec3A = photons.iter().filter(|p| p.wi.dot(n) > 0.0).map(|p| p.power).sum();
        sum / (PI * r2)
    }
}

/// Irradiance precomputed at one global photon.
#[derive(Clone, Copy, Debug)]
pub struct Precomputed {
    pub p: Vec3A,
    pub n: Vec3A,
    pub e: Vec3A,
    /// The density estimate's radius there (the local photon search radius).
    pub r: f32,
}

/// Irradiance precomputed at a subset of the global photons (Christensen 1999), so
/// that a gather ray's lookup is a single nearest-neighbour query.
pub struct IrradianceMap {
    pub(super) points: Vec<Precomputed>,
    pub(super) tree: Option<Tree>,
}

impl IrradianceMap {
    pub(super) fn new(global: &PhotonMap, every: usize, k: usize, max_r: f32) -> Self {
        let points: Vec<Precomputed> = global
            .photons
            .par_iter()
            .step_by(every.max(1))
            .map(|p| {
                let (found, r2) = global.nearest(p.p, p.n, k, max_r);
                let e = if r2 > 0.0 {
                    found.iter().filter(|q| q.wi.dot(p.n) > 0.0).map(|q| q.power).sum::<Vec3A>() / (PI * r2)
                } else {
                    Vec3A::ZERO
                };
                Precomputed { p: p.p, n: p.n, e, r: r2.sqrt() }
            })
            .collect();
        let tree = (!points.is_empty()).then(|| {
            let pts: Vec<[f32; 3]> = points.iter().map(|p| tree_point(p.p)).collect();
            Tree::new_from_slice(&pts)
        });
        Self { points, tree }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest precomputed point within `max_r` on the surface at x, n
    /// ([`on_surface`]); None if there is none.
    pub fn nearest(&self, x: Vec3A, n: Vec3A, max_r: f32) -> Option<&Precomputed> {
        let tree = self.tree.as_ref()?;
        // The nearest point almost always agrees (a point on the same surface); only
        // near corners and thin walls is a wider search needed.
        let q = tree_point(x);
        let one = tree.nearest_one::<SquaredEuclidean>(&q);
        let nearest = &self.points[one.item as usize];
        if one.distance <= max_r * max_r && on_surface(x, n, nearest.p, nearest.n) {
            return Some(nearest);
        }
        let found = tree.nearest_n_within::<SquaredEuclidean>(&q, max_r * max_r, NonZero::new(8).unwrap(), true);
        found.iter().map(|f| &self.points[f.item as usize]).find(|q| on_surface(x, n, q.p, q.n))
    }
}
