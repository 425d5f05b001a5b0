//! The 8-wide BVH the rays traverse: obvhs's binary PLOC tree collapsed into nodes
//! of eight children with full-precision boxes, tested four at a time.
//!
//! Owns: the collapse, the node layout, the closest-hit and any-hit traversals.
//! Must not touch: triangles' meaning (the caller's closure intersects a leaf's
//! items, which the caller chose when the tree was built), hits' shading.
//!
//! obvhs builds the tree (PLOC, reinsertion, leaf collapse): that part is its
//! strength. Its compressed-wide traversal was written for GPUs: eight children whose
//! boxes are 8-bit offsets, converted to floats one by one at every visit (the most
//! expensive part of its node test, its source says), children ordered by the ray's
//! octant. Here each node keeps its children's boxes as floats in
//! structure-of-arrays form, so a slab test is a handful of 4-lane operations per
//! four children (glam's `Vec4`, SSE on x86-64), as in Embree's wide BVHs (Wald et
//! al. 2014, "Embree: A Kernel Framework for Efficient CPU Ray Tracing", §4), and
//! the closest-hit traversal visits children nearest first by their entry distance.
//! This pays where the tree is deep (many inner nodes per ray); a scene of few
//! nodes, mostly leaves, gains rather from the leaves' packets of four triangles
//! (the geometry's `Tri4`). The times against obvhs's traversal:
//! `docs/defaults.md#bvh-traversal`.
//!
//! A node is built by opening, from a binary node's two children, the inner child
//! of largest surface area until eight remain (Wald, Benthin & Boulos 2008, "Getting
//! rid of packets: efficient SIMD single-ray traversal using multi-branching BVHs").

use glam::{Vec3A, Vec4};
use obvhs::{aabb::Aabb, bvh2::Bvh2, ray::Ray};

/// Children whose index has this bit set are leaves: the rest of the value is the
/// leaf's first item, and [`Node::count`] the number of its items (what an item is,
/// the caller says when the tree is built: see [`WideBvh::from_bvh2`]).
const LEAF: u32 = 1 << 31;
/// An unused child slot (its box is empty, so it is never entered).
const EMPTY: u32 = u32::MAX;

/// 1 + 2γ₃ (γₙ = nε/(1 − nε), ε = 2⁻²⁴): a slab's far distance is scaled by this so
/// rounding in (b − o)·(1/d) never culls a box the ray touches (Pharr, Jakob &
/// Humphreys, PBR 3rd ed., §3.9.2, "Robust ray–bounds intersections").
const FAR_SCALE: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// [`WIDTH`] children: `bounds[0]` their minima and `bounds[1]` their maxima, per
/// axis, one lane per child in groups of four.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node {
    bounds: [[[Vec4; GROUPS]; 3]; 2],
    child: [u32; WIDTH],
    count: [u32; WIDTH],
}

/// Children per node, tested four at a time.
const WIDTH: usize = 8;
const GROUPS: usize = WIDTH / 4;
/// log₂ of [`WIDTH`]: a leaf's stack entry is its node's index shifted by this, plus its slot.
const SLOT_BITS: u32 = WIDTH.trailing_zeros();

/// An 8-wide BVH whose leaves each hold a range of the caller's items.
#[derive(Clone, Debug)]
pub struct WideBvh {
    nodes: Vec<Node>,
    /// The root when the whole tree is one leaf (then `nodes` is empty).
    root_leaf: Option<(u32, u32)>,
    /// The most entries a traversal's stack holds: each visit pops one entry and
    /// pushes at most [`WIDTH`], so WIDTH − 1 per level of inner nodes, plus the root.
    stack_len: usize,
}

/// Stack entries kept on the thread's stack: 13 levels of 8-wide nodes (WIDTH − 1
/// entries per level plus the root, 92), deeper than the shipped scenes' trees
/// (`docs/defaults.md#bvh-stack`); a deeper tree (unbalanced input) traverses with a
/// heap one.
const INLINE_STACK: usize = 96;

/// A ray prepared for the slab tests: origin, safe inverse direction, and which of
/// a node's bounds is nearer per axis.
struct SlabRay {
    o: [Vec4; 3],
    inv: [Vec4; 3],
    near: [usize; 3],
}

impl SlabRay {
    fn new(ray: &Ray) -> Self {
        let o = ray.origin;
        let inv = ray.inv_direction;
        let sign = |d: f32| usize::from(d < 0.0);
        Self {
            o: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            near: [sign(ray.direction.x), sign(ray.direction.y), sign(ray.direction.z)],
        }
    }

    /// The slab test of a node's boxes, four at a time (Kay & Kajiya 1986): per axis the ray's
    /// parameter at the near and far planes, t = (b − o)/d; the box is entered at the
    /// largest near t and left at the smallest far t. Returns each child's entry
    /// distance and the mask of children entered within (tmin, tmax].
    #[inline(always)]
    fn test(&self, node: &Node, tmin: f32, tmax: f32) -> ([f32; WIDTH], u32) {
        let b = &node.bounds;
        let mut entry = [0.0; WIDTH];
        let mut mask = 0;
        for g in 0..GROUPS {
            let t = |axis: usize, side: usize| (b[side][axis][g] - self.o[axis]) * self.inv[axis];
            let near = |a: usize| t(a, self.near[a]);
            let far = |a: usize| t(a, 1 - self.near[a]);
            let t0 = near(0).max(near(1)).max(near(2)).max(Vec4::splat(tmin));
            let t1 = (far(0).min(far(1)).min(far(2)) * FAR_SCALE).min(Vec4::splat(tmax));
            entry[4 * g..4 * g + 4].copy_from_slice(&t0.to_array());
            // A box left at t ≤ tmin holds no hit past tmin (the triangle test wants
            // t > tmin): rays spawned on an axis-aligned surface skip its flat leaf.
            mask |= (t0.cmple(t1) & t1.cmpgt(Vec4::splat(tmin))).bitmask() << (4 * g);
        }
        (entry, mask)
    }
}

impl WideBvh {
    /// Collapses obvhs's binary tree. `items(first, count)` is called for each leaf
    /// with its range of `bvh2.primitive_indices` and returns the leaf's range of
    /// items, which the traversals hand to their `intersect` closures.
    pub fn from_bvh2(bvh2: &Bvh2, mut items: impl FnMut(u32, u32) -> (u32, u32)) -> Self {
        let root = &bvh2.nodes[0];
        if root.is_leaf() {
            return Self { nodes: Vec::new(), root_leaf: Some(items(root.first_index, root.prim_count)), stack_len: 0 };
        }
        // A node takes up to seven binary inner nodes: half of them is a safe bound.
        let mut nodes = Vec::with_capacity(bvh2.nodes.len() / 4);
        let (_, depth) = collapse(bvh2, 0, &mut nodes, &mut items);
        nodes.shrink_to_fit();
        Self { nodes, root_leaf: None, stack_len: (WIDTH - 1) * depth + 1 }
    }

    /// Bytes the nodes hold on the heap.
    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * size_of::<Node>()
    }

    /// The closest hit along `ray`: `intersect(ray, i)` returns item i's nearest hit
    /// as (an id of the caller's, t), with t = ∞ for a miss, and is called with the
    /// ray's tmax shrunk to the nearest hit so far. Returns (id, t).
    #[inline]
    pub fn closest(&self, ray: &Ray, mut intersect: impl FnMut(&Ray, usize) -> (u32, f32)) -> Option<(u32, f32)> {
        let mut r = *ray;
        let mut best = None;
        let mut leaf = |r: &mut Ray, first: u32, count: u32, best: &mut Option<(u32, f32)>| {
            for i in first..first + count {
                let (id, t) = intersect(r, i as usize);
                if t < r.tmax {
                    r.tmax = t;
                    *best = Some((id, t));
                }
            }
        };
        if let Some((first, count)) = self.root_leaf {
            leaf(&mut r, first, count, &mut best);
            return best;
        }
        let slab = SlabRay::new(ray);
        // Children to visit later (inner nodes and leaves), with their entry distances.
        let (mut inline, mut heap) = ([(0u32, 0f32); INLINE_STACK], Vec::new());
        let stack = self.stack(&mut inline, &mut heap);
        let mut top = 0;
        let mut current = 0u32;
        loop {
            let node = &self.nodes[current as usize];
            let (t0, mask) = slab.test(node, r.tmin, r.tmax);
            let mut next = None;
            if mask & mask.wrapping_sub(1) == 0 {
                // None or one child entered (most visits,
                // `docs/defaults.md#bvh-traversal`): nothing to order or push.
                if mask != 0 {
                    let c = mask.trailing_zeros() as usize;
                    let child = node.child[c];
                    if child & LEAF == 0 {
                        next = Some(child);
                    } else {
                        leaf(&mut r, child & !LEAF, node.count[c], &mut best);
                    }
                }
            } else {
                // Children in order of entry: leaves before the nearest inner child
                // are intersected at once (shrinking tmax), that inner child is
                // visited next, and everything after it is pushed, farthest first.
                let (order, n) = nearest_first(&t0, mask);
                let mut later = [(0u32, 0f32); WIDTH];
                let mut m = 0;
                for &(c, t) in &order[..n] {
                    let child = node.child[c];
                    if next.is_some() {
                        later[m] = (child_entry(node, current, c), t);
                        m += 1;
                    } else if child & LEAF == 0 {
                        next = Some(child);
                    } else if t <= r.tmax {
                        leaf(&mut r, child & !LEAF, node.count[c], &mut best);
                    }
                }
                for &item in later[..m].iter().rev() {
                    stack[top] = item;
                    top += 1;
                }
            }
            current = match next {
                Some(c) => c,
                None => loop {
                    if top == 0 {
                        return best;
                    }
                    top -= 1;
                    let (entry, t) = stack[top];
                    if t > r.tmax {
                        continue;
                    }
                    if entry & LEAF == 0 {
                        break entry;
                    }
                    let (first, count) = self.leaf_range(entry);
                    leaf(&mut r, first, count, &mut best);
                },
            };
        }
    }

    /// Whether any item meets `ray` within its range: `intersect(ray, i)` returns
    /// item i's nearest t, ∞ for a miss (the first hit ends the search).
    #[inline]
    pub fn any(&self, ray: &Ray, mut intersect: impl FnMut(&Ray, usize) -> f32) -> bool {
        let mut leaf = |first: u32, count: u32| (first..first + count).any(|i| intersect(ray, i as usize) < ray.tmax);
        if let Some((first, count)) = self.root_leaf {
            return leaf(first, count);
        }
        let slab = SlabRay::new(ray);
        // Inner nodes to visit later; a node's leaves are tested when it is visited.
        let (mut inline, mut heap) = ([0u32; INLINE_STACK], Vec::new());
        let stack = self.stack(&mut inline, &mut heap);
        let mut top = 0;
        let mut current = 0u32;
        loop {
            let node = &self.nodes[current as usize];
            let (_, mut mask) = slab.test(node, ray.tmin, ray.tmax);
            // The first inner child entered is visited next, the others pushed.
            let mut next = None;
            while mask != 0 {
                let c = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let child = node.child[c];
                if child & LEAF != 0 {
                    if leaf(child & !LEAF, node.count[c]) {
                        return true;
                    }
                } else if let Some(n) = next.replace(child) {
                    stack[top] = n;
                    top += 1;
                }
            }
            current = match next {
                Some(c) => c,
                None if top == 0 => return false,
                None => {
                    top -= 1;
                    stack[top]
                }
            };
        }
    }

    /// A leaf's stack entry (see [`child_entry`]) read back: its first item and
    /// their number.
    #[inline(always)]
    fn leaf_range(&self, entry: u32) -> (u32, u32) {
        let node = &self.nodes[(entry & !LEAF) as usize >> SLOT_BITS];
        let slot = entry as usize & (WIDTH - 1);
        (node.child[slot] & !LEAF, node.count[slot])
    }

    /// The traversal stack, zeroed (entry 0 is the root): `inline` when the tree fits
    /// it, else `heap` grown to the tree's bound.
    #[inline(always)]
    fn stack<'a, T: Copy + Default>(&self, inline: &'a mut [T], heap: &'a mut Vec<T>) -> &'a mut [T] {
        if self.stack_len <= inline.len() {
            inline
        } else {
            heap.resize(self.stack_len, T::default());
            heap
        }
    }
}

/// The children in `mask` with their entry distances `t0`, nearest first (an
/// insertion sort of at most [`WIDTH`]), and how many there are.
#[inline(always)]
fn nearest_first(t0: &[f32; WIDTH], mut mask: u32) -> ([(usize, f32); WIDTH], usize) {
    let mut order = [(0usize, 0f32); WIDTH];
    let mut n = 0;
    while mask != 0 {
        let c = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let mut k = n;
        while k > 0 && order[k - 1].1 > t0[c] {
            order[k] = order[k - 1];
            k -= 1;
        }
        order[k] = (c, t0[c]);
        n += 1;
    }
    (order, n)
}

/// The stack entry of child `c` of node `index`: an inner child's node index, or a
/// leaf's place (node index · [`WIDTH`] + slot, with [`LEAF`] set) so its range is
/// read from the node when it is popped ([`WideBvh::leaf_range`]).
#[inline(always)]
fn child_entry(node: &Node, index: u32, c: usize) -> u32 {
    let child = node.child[c];
    if child & LEAF != 0 { LEAF | (index << SLOT_BITS) | c as u32 } else { child }
}

/// Writes the wide node for binary node `b` (an inner node) and, depth first, those
/// below it; returns its index and the levels of inner nodes from it down.
fn collapse(
    bvh2: &Bvh2,
    b: usize,
    nodes: &mut Vec<Node>,
    items: &mut impl FnMut(u32, u32) -> (u32, u32),
) -> (u32, usize) {
    let index = nodes.len();
    nodes.push(Node {
        bounds: [[[Vec4::INFINITY; GROUPS]; 3], [[Vec4::NEG_INFINITY; GROUPS]; 3]],
        child: [EMPTY; WIDTH],
        count: [0; WIDTH],
    });
    let first = bvh2.nodes[b].first_index as usize;
    let mut kids = [0; WIDTH];
    (kids[0], kids[1]) = (first, first + 1);
    let mut len = 2;
    while len < WIDTH {
        let open = kids[..len]
            .iter()
            .enumerate()
            .filter(|&(_, &k)| !bvh2.nodes[k].is_leaf())
            .max_by(|a, b| bvh2.nodes[*a.1].aabb().half_area().total_cmp(&bvh2.nodes[*b.1].aabb().half_area()));
        let Some((slot, &k)) = open else { break };
        let f = bvh2.nodes[k].first_index as usize;
        (kids[slot], kids[len]) = (f, f + 1);
        len += 1;
    }
    let mut depth = 1;
    for (c, &k) in kids[..len].iter().enumerate() {
        let n = &bvh2.nodes[k];
        set_box(&mut nodes[index], c, n.aabb());
        let child = if n.is_leaf() {
            let (first, count) = items(n.first_index, n.prim_count);
            assert!(first & LEAF == 0, "leaf items are numbered below 2³¹");
            nodes[index].count[c] = count;
            LEAF | first
        } else {
            let (child, d) = collapse(bvh2, k, nodes, items);
            depth = depth.max(d + 1);
            child
        };
        nodes[index].child[c] = child;
    }
    (index as u32, depth)
}

fn set_box(node: &mut Node, c: usize, aabb: &Aabb) {
    let (lo, hi): (Vec3A, Vec3A) = (aabb.min, aabb.max);
    for axis in 0..3 {
        node.bounds[0][axis][c / 4][c % 4] = lo[axis];
        node.bounds[1][axis][c / 4][c % 4] = hi[axis];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;
    use obvhs::{BvhBuildParams, bvh2::builder::build_bvh2_from_tris, triangle::Triangle};
    use std::time::Duration;

    fn random_tris(rng: &mut Rng, n: usize, size: f32) -> Vec<Triangle> {
        let p = |rng: &mut Rng| Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform());
        (0..n)
            .map(|_| {
                let c = p(rng) * 10.0;
                Triangle { v0: c, v1: c + (p(rng) - 0.5) * size, v2: c + (p(rng) - 0.5) * size }
            })
            .collect()
    }

    /// Every ray's closest hit and occlusion agree with testing every triangle.
    fn check(tris: &[Triangle], rng: &mut Rng, rays: usize) {
        let params = BvhBuildParams { max_prims_per_leaf: 4, ..BvhBuildParams::medium_build() };
        let bvh2 = build_bvh2_from_tris(tris, params, &mut Duration::default());
        // Items are the triangles themselves here, one per primitive.
        let bvh = WideBvh::from_bvh2(&bvh2, |first, count| (first, count));
        let leaf: Vec<Triangle> = bvh2.primitive_indices.iter().map(|&i| tris[i as usize]).collect();
        let mut hits = 0;
        for _ in 0..rays {
            let o = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - 1.0;
            // Aimed near a random triangle, so most rays meet something.
            let t = &tris[(rng.uniform() * tris.len() as f32) as usize % tris.len()];
            let jitter = (Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) - 0.5) * (t.v1 - t.v0).length() * 0.3;
            let d = ((t.v0 + t.v1 + t.v2) / 3.0 + jitter - o).normalize();
            let tmax = if rng.uniform() < 0.5 { f32::INFINITY } else { rng.uniform() * 8.0 };
            let ray = Ray::new(o, d, 0.0, tmax);
            let brute = leaf.iter().map(|t| t.intersect(&ray)).fold(f32::INFINITY, f32::min);
            let found = bvh.closest(&ray, |r, i| (i as u32, leaf[i].intersect(r)));
            match found {
                Some((i, t)) => {
                    assert_eq!(t, brute, "closest t");
                    assert_eq!(leaf[i as usize].intersect(&ray), t, "the reported triangle is the one hit");
                }
                None => assert!(brute.is_infinite(), "missed a hit at {brute}"),
            }
            assert_eq!(bvh.any(&ray, |r, i| leaf[i].intersect(r)), brute.is_finite(), "occlusion");
            hits += usize::from(brute.is_finite());
        }
        assert!(hits >= rays / 20, "only {hits} of {rays} rays hit: the test would test little");
    }

    #[test]
    fn traversal_matches_testing_every_triangle() {
        let mut rng = Rng::from_seed(3);
        for (n, size) in [(1, 3.0), (3, 3.0), (40, 2.0), (3000, 0.6)] {
            let tris = random_tris(&mut rng, n, size);
            check(&tris, &mut rng, 4000);
        }
    }

    #[test]
    fn a_tree_deeper_than_the_inline_stack_traverses_on_the_heap() {
        // Triangles shrinking geometrically towards a point nest their boxes, so the
        // tree has about one level per triangle.
        let tris: Vec<Triangle> = (0..400)
            .map(|i| {
                let s = 0.97f32.powi(i);
                let v = Vec3A::splat(5.0);
                Triangle {
                    v0: v + Vec3A::new(s, 0.0, 0.0),
                    v1: v + Vec3A::new(0.0, s, 0.0),
                    v2: v + Vec3A::new(0.0, 0.0, s),
                }
            })
            .collect();
        let bvh2 = build_bvh2_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        assert!(WideBvh::from_bvh2(&bvh2, |f, c| (f, c)).stack_len > INLINE_STACK, "the test needs a deep tree");
        check(&tris, &mut Rng::from_seed(4), 2000);
    }
}
