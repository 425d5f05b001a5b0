//! The octree that stores the records: each record lives in the nodes (at most 8)
//! whose size matches its support and that overlap it, beside a compact copy of its
//! centre and support ([`Reach`]) that rejects most candidates with one squared
//! distance; and the weighted mean of the records valid at a point.

use super::super::Record;
use super::super::weight::{Discriminator, extrapolate};
use super::key::GatherSite;
use super::stats::Mean;
use super::validity::{LeakCount, valid_weight};
use glam::Vec3A;

/// Deepest octree level.
const MAX_DEPTH: u32 = 24;

pub(super) struct Node {
    pub(super) center: Vec3A,
    pub(super) half: f32,
    pub(super) items: Vec<u32>,
    pub(super) children: Option<Box<[Node; 8]>>,
}

impl Node {
    pub(super) fn new(center: Vec3A, half: f32) -> Self {
        Self { center, half, items: Vec::new(), children: None }
    }

    pub(super) fn child_center(&self, i: usize) -> Vec3A {
        let q = self.half * 0.5;
        self.center
            + Vec3A::new(
                if i & 1 != 0 { q } else { -q },
                if i & 2 != 0 { q } else { -q },
                if i & 4 != 0 { q } else { -q },
            )
    }

    pub(super) fn children_mut(&mut self) -> &mut [Node; 8] {
        if self.children.is_none() {
            let q = self.half * 0.5;
            self.children = Some(Box::new(std::array::from_fn(|i| Node::new(self.child_center(i), q))));
        }
        self.children.as_mut().expect("just created")
    }

    /// Stores `id` (centre p, support s) in every node overlapping [p − s, p + s]
    /// at the first depth whose children would be smaller than the support.
    pub(super) fn insert(&mut self, id: u32, p: Vec3A, s: f32, depth: u32) {
        if self.half * 0.5 < s || depth >= MAX_DEPTH {
            self.items.push(id);
            return;
        }
        let (lo, hi) = (p - Vec3A::splat(s), p + Vec3A::splat(s));
        let c = self.center;
        for (i, child) in self.children_mut().iter_mut().enumerate() {
            let ok = (0..3).all(|a| if i & (1 << a) != 0 { hi[a] >= c[a] } else { lo[a] <= c[a] });
            if ok {
                child.insert(id, p, s, depth + 1);
            }
        }
    }

    pub(super) fn overlaps_sphere(&self, p: Vec3A, r: f32) -> bool {
        let d = ((p - self.center).abs() - Vec3A::splat(self.half)).max(Vec3A::ZERO);
        d.length_squared() <= r * r
    }

    pub(super) fn for_each_in_sphere(&self, p: Vec3A, r: f32, f: &mut dyn FnMut(u32)) {
        if !self.overlaps_sphere(p, r) {
            return;
        }
        for &i in &self.items {
            f(i);
        }
        if let Some(ch) = &self.children {
            for c in ch.iter() {
                c.for_each_in_sphere(p, r, f);
            }
        }
    }
}

/// A record's centre p and its support s at the bucketing reach ([`super::super::weight::support`]),
/// with s² in w: ‖x − p‖² > s² proves the record is not valid at x for any
/// discriminator no looser than the bucketing (every weight is positive only within
/// the support).
#[derive(Clone, Copy)]
pub(super) struct Reach(glam::Vec4);

impl Reach {
    /// Slack on s² so that rounding never rejects a record its weight would accept.
    pub(super) const SLACK: f32 = 1.0 + 1e-4;

    pub(super) fn new(reach: f32, r: &Record) -> Self {
        let s = super::super::weight::support(reach, r).max(0.0);
        Self(r.p.extend(s * s * Self::SLACK))
    }

    #[inline]
    pub(super) fn covers(self, x: Vec3A) -> bool {
        (x - Vec3A::from_vec4(self.0)).length_squared() <= self.0.w
    }
}

pub(super) struct Inner {
    pub(super) records: Vec<Record>,
    /// Each record's [`Reach`] at `reach` (index = record's).
    pub(super) reaches: Vec<Reach>,
    /// Where each record was gathered (index = record's).
    pub(super) sites: Vec<GatherSite>,
    pub(super) root: Node,
    pub(super) reach: f32,
    pub(super) max_radius: f32,
}

impl Inner {
    pub(super) fn insert_node(&mut self, id: u32) {
        let r = &self.records[id as usize];
        let (p, s) = (r.p, super::super::weight::support(self.reach, r).max(0.0));
        self.root.insert(id, p, s, 0);
    }

    /// Recomputes record `id`'s [`Reach`] after its radius or the reach changed.
    pub(super) fn update_reach(&mut self, id: usize) {
        self.reaches[id] = Reach::new(self.reach, &self.records[id]);
    }

    /// Calls `f` for every record valid at (x, n) under `d` (see
    /// [`Cache::for_each_valid`]); with `path_only`, a discriminator looser than the
    /// octree's bucketing sees only the records on x's path through it. Returns the
    /// leak tests made (the caller counts them).
    pub(super) fn visit_valid<D: Discriminator>(
        &self,
        d: &D,
        x: Vec3A,
        n: Vec3A,
        path_only: bool,
        mut f: impl FnMut(usize, &Record, f32),
    ) -> LeakCount {
        let mut leaks = LeakCount::default();
        // The support test holds for a discriminator no looser than the bucketing.
        let prefilter = d.reach() <= self.reach;
        let mut visit = |i: u32| {
            if prefilter && !self.reaches[i as usize].covers(x) {
                return;
            }
            let r = &self.records[i as usize];
            if let Some(w) = valid_weight(d, r, x, n, &mut leaks) {
                f(i as usize, r, w);
            }
        };
        if d.reach() > self.reach && !path_only {
            // The octree holds a record only in the nodes its support at the
            // bucketing reach overlaps; a looser discriminator reaches beyond them,
            // so every record is tested.
            (0..self.records.len() as u32).for_each(&mut visit);
        } else {
            let mut node = &self.root;
            loop {
                node.items.iter().for_each(|&i| visit(i));
                let Some(ch) = &node.children else { break };
                let c = node.center;
                let idx = usize::from(x.x >= c.x) | usize::from(x.y >= c.y) << 1 | usize::from(x.z >= c.z) << 2;
                node = &ch[idx];
            }
        }
        leaks
    }

    /// Σ w_i E_i(x, n_s) / Σ w_i over the valid records, with what went into it.
    pub(super) fn weighted_mean<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A, n_s: Vec3A) -> Mean {
        let mut sum = Vec3A::ZERO;
        let mut wsum = 0.0f32;
        let (mut negative, mut used) = (0, 0);
        let leaks = self.visit_valid(d, x, n, false, |_, r, w| {
            let (e, clamped) = extrapolate(r, x, n_s);
            negative += u64::from(clamped);
            used += 1;
            sum += w * e;
            wsum += w;
        });
        let e = sum / wsum;
        Mean { e: (wsum > 0.0 && e.is_finite()).then_some(e), negative, used, leaks }
    }

    /// [`Cache::interpolate_nearby`] without its counting.
    pub(super) fn interpolate_nearby<D: Discriminator>(&self, d: &D, x: Vec3A, n: Vec3A) -> (Option<Vec3A>, LeakCount) {
        let (mut sum, mut wsum) = (Vec3A::ZERO, 0.0f32);
        let leaks = self.visit_valid(d, x, n, true, |_, r, w| {
            sum += w * extrapolate(r, x, n).0;
            wsum += w;
        });
        let e = sum / wsum;
        ((wsum > 0.0 && e.is_finite()).then_some(e), leaks)
    }
}
