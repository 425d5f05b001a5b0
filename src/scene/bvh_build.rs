//! The binary tree the wide BVH ([`super::wide_bvh`]) is collapsed from: obvhs's
//! build over the whole scene or, for a big scene, over eight spatial parts built in
//! parallel and joined under three binary levels.
//!
//! Owns: the build's parameters, the split of a big scene and the join of its
//! parts' trees. Must not touch: the wide nodes, the leaves' packets, hits.
//!
//! Why parts: obvhs's build runs on one core (its `parallel` feature makes the tree
//! depend on the thread count, and so the triangles' order and every light sample:
//! `docs/results/big-scenes.md`). Eight parts, whatever the machine, built one per
//! task, give the same tree on every machine and at every `--threads`, and on a big
//! scene the two cores build it in about half the time. The parts are median splits
//! of the triangles' centroids along the longest axis, three levels deep (as the top
//! of a kd-tree); within each, obvhs's PLOC build as for any scene. Below [`BIG`]
//! triangles a scene is built whole, as before.

use glam::Vec3A;
use obvhs::{
    BvhBuildParams,
    bvh2::{Bvh2, builder::build_bvh2_from_tris, node::Bvh2Node},
    triangle::Triangle,
};
use rayon::prelude::*;
use std::time::Duration;

/// obvhs's `medium_build` (PLOC, reinsertion, then leaves collapsed where the
/// surface-area cost says so), with leaves of at most four triangles, one four-lane
/// packet each. Why four rather than obvhs's default of eight, or two:
/// `docs/defaults.md#bvh-leaves`.
const BUILD: BvhBuildParams = BvhBuildParams { max_prims_per_leaf: 4, ..BvhBuildParams::medium_build() };

/// Above this many triangles a scene is built in [`PARTS`] parts, each with
/// obvhs's `fast_build` (a smaller PLOC search, fewer reinsertions; leaves of at
/// most four as before): `docs/results/big-scenes.md`. The shipped scenes, all
/// below it, keep the medium build of the whole.
const BIG: usize = 1 << 20;
const BUILD_BIG: BvhBuildParams = BvhBuildParams { max_prims_per_leaf: 4, ..BvhBuildParams::fast_build() };

/// Levels of median splits of a big scene: 2³ = 8 parts, one wide node's children.
const LEVELS: u32 = 3;
const PARTS: usize = 1 << LEVELS;

/// The binary tree over `tris`, its `primitive_indices` numbering `tris`.
pub(super) fn binary_tree(tris: &[Triangle]) -> Bvh2 {
    if tris.len() <= BIG {
        return build_bvh2_from_tris(tris, BUILD, &mut Duration::default());
    }
    let centroids: Vec<Vec3A> = tris.par_iter().map(|t| (t.v0 + t.v1 + t.v2) / 3.0).collect();
    let mut ids: Vec<u32> = (0..tris.len() as u32).collect();
    let mut parts = Vec::with_capacity(PARTS);
    split(&mut ids, &centroids, LEVELS, &mut parts);
    drop(centroids);
    let trees: Vec<Bvh2> = parts
        .par_iter()
        .map(|ids| {
            let part: Vec<Triangle> = ids.iter().map(|&i| tris[i as usize]).collect();
            build_bvh2_from_tris(&part, BUILD_BIG, &mut Duration::default())
        })
        .collect();
    let parts: Vec<&[u32]> = parts.into_iter().map(|p| &*p).collect();
    join(&trees, &parts)
}

/// `ids` split `levels` times in halves ([`median_split`]), the two halves of each
/// split on their own task; the parts in order, the lower halves first.
fn split<'a>(ids: &'a mut [u32], centroids: &[Vec3A], levels: u32, out: &mut Vec<&'a mut [u32]>) {
    if levels == 0 {
        out.push(ids);
        return;
    }
    let [a, b] = median_split(ids, centroids);
    let (mut lower, mut upper) = (Vec::new(), Vec::new());
    rayon::join(|| split(a, centroids, levels - 1, &mut lower), || split(b, centroids, levels - 1, &mut upper));
    out.extend(lower.into_iter().chain(upper));
}

/// `ids` split in two halves at the median of their centroids along the axis where
/// the centroids spread most (the lower half first).
fn median_split<'a>(ids: &'a mut [u32], centroids: &[Vec3A]) -> [&'a mut [u32]; 2] {
    let (lo, hi) = ids.iter().fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(lo, hi), &i| {
        let c = centroids[i as usize];
        (lo.min(c), hi.max(c))
    });
    let extent = hi - lo;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = ids.len() / 2;
    let key = |i: u32| centroids[i as usize][axis];
    ids.select_nth_unstable_by(mid, |&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b)));
    let (a, b) = ids.split_at_mut(mid);
    [a, b]
}

/// One tree over the parts: a complete binary tree of `PARTS − 1` inner nodes (node
/// i's children at 2i + 1 and 2i + 2, the heap layout obvhs's sibling pairs allow),
/// whose last level is the parts' roots; each part's other nodes after them, its
/// leaves' ranges moved past the parts before it, its primitives renumbered to the
/// scene's (`parts[p][k]` is part p's primitive k).
fn join(trees: &[Bvh2], parts: &[&[u32]]) -> Bvh2 {
    let top = PARTS - 1;
    let total: usize = trees.iter().map(|t| t.nodes.len() - 1).sum();
    let mut nodes = vec![Bvh2Node::default(); top + PARTS + total];
    let mut primitive_indices = Vec::with_capacity(parts.iter().map(|p| p.len()).sum());
    let mut base = top + PARTS;
    for (p, (tree, ids)) in trees.iter().zip(parts).enumerate() {
        let prims = primitive_indices.len() as u32;
        // Part node k ≥ 1 goes to base + k − 1; its root to top + p.
        let place = |k: u32| if k == 0 { (top + p) as u32 } else { (base as u32) + k - 1 };
        for (k, n) in tree.nodes.iter().enumerate() {
            let first = if n.is_leaf() { n.first_index + prims } else { place(n.first_index) };
            nodes[place(k as u32) as usize] = Bvh2Node::new(*n.aabb(), n.prim_count, first);
        }
        primitive_indices.extend(tree.primitive_indices.iter().map(|&k| ids[k as usize]));
        base += tree.nodes.len() - 1;
    }
    for i in (0..top).rev() {
        let (a, b) = (nodes[2 * i + 1].aabb(), nodes[2 * i + 2].aabb());
        nodes[i] = Bvh2Node::new(a.union(b), 0, 2 * i as u32 + 1);
    }
    Bvh2 { nodes, primitive_indices, ..Bvh2::default() }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The joined tree of a big scene is a tree over every triangle once: each leaf's
    /// box holds its triangles, each inner node's box its children's, every
    /// primitive index appears once.
    #[test]
    fn the_parts_join_into_one_tree_over_every_triangle() {
        let mut rng = crate::sampling::Rng::from_seed(3);
        let mut p = || Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform());
        let tris: Vec<Triangle> = (0..BIG + 1000)
            .map(|_| {
                let c = p() * Vec3A::new(100.0, 10.0, 40.0);
                Triangle { v0: c, v1: c + p() * 0.1, v2: c + p() * 0.1 }
            })
            .collect();
        let bvh = binary_tree(&tris);
        let mut seen = vec![false; tris.len()];
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let n = &bvh.nodes[i];
            if n.is_leaf() {
                for k in n.first_index..n.first_index + n.prim_count {
                    let t = bvh.primitive_indices[k as usize] as usize;
                    assert!(!seen[t], "triangle {t} twice");
                    seen[t] = true;
                    for v in [tris[t].v0, tris[t].v1, tris[t].v2] {
                        assert!(n.aabb().contains_point(v), "a leaf's box holds its triangles");
                    }
                }
            } else {
                for c in [n.first_index as usize, n.first_index as usize + 1] {
                    let (a, b) = (bvh.nodes[c].aabb(), n.aabb());
                    assert!(b.contains_point(a.min) && b.contains_point(a.max), "a node's box holds its children's");
                    stack.push(c);
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "every triangle in a leaf");
    }
}
