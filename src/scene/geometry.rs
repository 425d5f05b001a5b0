//! Triangles, the BVH (obvhs's build, collapsed 8-wide: [`super::wide_bvh`]) and ray
//! queries.
//!
//! Owns: the triangles in the BVH's leaf order, their vertices held only in the
//! leaves' packets of four (tested in four lanes), their attributes in columns
//! (shading normals, texture coordinates, tangents, material, the undisplaced base
//! surface of displaced triangles; the geometric normal and area computed from the
//! vertices), closest-hit and occlusion queries, the
//! shading normal of a hit (with the material's normal or bump map applied, see
//! [`super::surface_map`]), and robust ray spawning. Must not touch: the rest of
//! materials' meaning, lights, cameras.
//!
//! Self-intersection is avoided without a fixed epsilon (Pharr, Jakob & Humphreys,
//! PBR 3rd ed., §3.9): the hit point is rebuilt from barycentrics,
//! p = b₀p₀ + b₁p₁ + b₂p₂, whose floating-point error is bounded per axis by
//! γ₇ (|b₀p₀| + |b₁p₁| + |b₂p₂|) with γₙ = nε/(1 − nε); a new ray starts at p pushed
//! along the geometric normal by that bound (times a safety factor), on the side it
//! leaves towards. The offset thus scales with the magnitude of the coordinates, so a
//! scene at 1e-3 units and one at 1e4 units render alike.

use super::surface_map::SurfaceMap;
use super::wide_bvh::WideBvh;
use glam::{Vec2, Vec3, Vec3A, Vec4};
use obvhs::{ray::Ray, triangle::Triangle};
use rayon::prelude::*;

/// γ₇ · 4: error bound of a barycentric interpolation (γ₇ = 7ε/(1−7ε), ε = 2⁻²⁴),
/// with a safety factor of 4 for the intersection's own rounding.
const OFFSET_GAMMA: f32 = 4.0 * 7.0 * (f32::EPSILON * 0.5) / (1.0 - 7.0 * f32::EPSILON * 0.5);

/// One triangle's attributes as the loaders give them.
#[derive(Clone, Debug, Default)]
pub struct Attributes {
    /// Per-vertex shading normals (from `vn`), unit length.
    pub normals: Option<[Vec3A; 3]>,
    /// Per-vertex texture coordinates (from `vt`).
    pub uvs: Option<[Vec2; 3]>,
    pub material: u32,
    /// ∂p/∂u and ∂p/∂v from the UVs, for triangles whose material has a normal or
    /// bump map (an arbitrary frame about the geometric normal where the UVs are
    /// degenerate).
    pub tangents: Option<[Vec3A; 2]>,
    /// The surface this triangle was displaced from (displaced triangles only).
    pub base: Option<BaseSurface>,
}

/// The attributes of all triangles, in their order, one column each: what
/// [`Geometry::new`] stores beside the vertices.
#[derive(Clone, Debug, Default)]
pub struct AttributeTable {
    materials: Vec<u32>,
    normals: Column<[Vec3; 3]>,
    uvs: Column<[Vec2; 3]>,
    tangents: Column<[Vec3; 2]>,
    base: Column<BaseSurface>,
}

impl AttributeTable {
    /// The next triangle's attributes.
    pub fn push(&mut self, a: Attributes) {
        self.materials.push(a.material);
        self.normals.push(a.normals.map(|n| n.map(Vec3::from)));
        self.uvs.push(a.uvs);
        self.tangents.push(a.tangents.map(|t| t.map(Vec3::from)));
        self.base.push(a.base);
    }

    /// Each triangle's material.
    pub fn materials(&self) -> &[u32] {
        &self.materials
    }

    /// The table with its triangles reordered: row j is triangle `order[j]`'s.
    fn permuted(&self, order: &[u32]) -> Self {
        let mut materials: Vec<u32> = order.iter().map(|&i| self.materials[i as usize]).collect();
        materials.shrink_to_fit();
        Self {
            materials,
            normals: self.normals.permuted(order),
            uvs: self.uvs.permuted(order),
            tangents: self.tangents.permuted(order),
            base: self.base.permuted(order),
        }
    }

    fn bytes(&self) -> usize {
        let columns = self.normals.bytes() + self.uvs.bytes() + self.tangents.bytes() + self.base.bytes();
        4 * self.materials.capacity() + columns
    }
}

impl FromIterator<Attributes> for AttributeTable {
    fn from_iter<I: IntoIterator<Item = Attributes>>(iter: I) -> Self {
        let mut t = Self::default();
        iter.into_iter().for_each(|a| t.push(a));
        t
    }
}

/// One triangle's attributes as the renderer reads them ([`Geometry::prim`]): its
/// [`Attributes`] with its geometric normal and area, which are computed from its
/// vertices, not stored.
#[derive(Clone, Debug)]
pub struct Prim {
    /// Unit geometric normal, cross(p₁ − p₀, p₂ − p₀) normalised: the front side.
    pub ng: Vec3A,
    pub area: f32,
    pub normals: Option<[Vec3A; 3]>,
    pub uvs: Option<[Vec2; 3]>,
    pub material: u32,
    pub tangents: Option<[Vec3A; 2]>,
    pub base: Option<BaseSurface>,
}

/// The unit geometric normal and the area of the triangle `v`: n = (p₁ − p₀) ×
/// (p₂ − p₀), ng = n/|n|, area = |n|/2 (the loaders drop triangles whose |n| is 0).
#[inline]
pub fn normal_and_area(v: &[Vec3A; 3]) -> (Vec3A, f32) {
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    let len = n.length();
    (n / len, 0.5 * len)
}

/// A per-triangle attribute that only some triangles may have, stored for those
/// alone: a scene without shading normals pays nothing for them, one where every
/// triangle has them pays no index.
#[derive(Clone, Debug)]
struct Column<T> {
    values: Vec<T>,
    /// Each triangle's entry in `values` ([`NONE`]: it has none); empty when every
    /// triangle has one (`values` is then indexed by triangle) or none has.
    at: Vec<u32>,
    /// Triangles pushed so far.
    rows: usize,
}

/// A triangle without the attribute, in [`Column::at`].
const NONE: u32 = u32::MAX;

impl<T> Default for Column<T> {
    fn default() -> Self {
        Self { values: Vec::new(), at: Vec::new(), rows: 0 }
    }
}

impl<T: Clone> Column<T> {
    /// The next triangle's entry. The index is written only once the column is
    /// mixed (some triangles with an entry, some without): a column every
    /// triangle so far has, or none has, writes no index (a big scene without
    /// normals or UVs writes none of its four bytes a triangle, per column).
    fn push(&mut self, item: Option<T>) {
        let mixed = !self.at.is_empty();
        match item {
            Some(v) if !mixed && self.values.len() == self.rows => self.values.push(v),
            None if !mixed && self.values.is_empty() => {}
            item => {
                if !mixed {
                    // The first triangle that breaks the pattern: index the ones before.
                    let all = !self.values.is_empty();
                    self.at = if all { (0..self.rows as u32).collect() } else { vec![NONE; self.rows] };
                }
                self.at.push(item.map_or(NONE, |v| {
                    self.values.push(v);
                    self.values.len() as u32 - 1
                }));
            }
        }
        self.rows += 1;
    }

    /// The column with its index dropped where every triangle or none has an entry.
    fn finish(mut self) -> Self {
        if self.values.len() == self.rows || self.values.is_empty() {
            self.at = Vec::new();
        }
        self.values.shrink_to_fit();
        self.at.shrink_to_fit();
        self
    }

    /// The column with its triangles reordered: entry j is triangle `order[j]`'s.
    fn permuted(&self, order: &[u32]) -> Self {
        if self.at.is_empty() {
            // None or all: no index to build.
            let values = if self.values.is_empty() {
                Vec::new()
            } else {
                order.iter().map(|&i| self.values[i as usize].clone()).collect()
            };
            return Self { values, at: Vec::new(), rows: order.len() };
        }
        let mut c = Self::default();
        order.iter().for_each(|&i| c.push(self.get(i).cloned()));
        c.finish()
    }

    #[inline]
    fn get(&self, i: u32) -> Option<&T> {
        match self.at.get(i as usize) {
            None => self.values.get(i as usize),
            Some(&NONE) => None,
            Some(&k) => Some(&self.values[k as usize]),
        }
    }

    /// Asks for triangle `i`'s entry, if it has one (see [`prefetch`]).
    #[inline(always)]
    fn prefetch(&self, i: u32) {
        let k = self.at.get(i as usize).copied().unwrap_or(i);
        if let Some(v) = self.values.get(k as usize) {
            prefetch(v);
        }
    }

    /// Bytes held on the heap.
    fn bytes(&self) -> usize {
        self.values.capacity() * size_of::<T>() + self.at.capacity() * 4
    }
}

/// The undisplaced surface under a displaced triangle: its vertices' positions and
/// unit smooth normals before displacement.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseSurface {
    pub p: [Vec3A; 3],
    pub n: [Vec3A; 3],
}

/// A ray–surface intersection.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    /// Hit point rebuilt from barycentrics.
    pub p: Vec3A,
    /// Per-axis bound on the error of `p`.
    pub p_err: Vec3A,
    /// Unit geometric normal (winding side, not flipped).
    pub ng: Vec3A,
    /// Unit shading normal, on the same side as `ng` (smooth `vn` normal, then the
    /// material's normal or bump map).
    pub ns: Vec3A,
    /// The point on the undisplaced base surface (`p` on undisplaced triangles).
    pub base_p: Vec3A,
    /// The base surface's unit smooth normal there, on the side of `ng` (`ng` on
    /// undisplaced triangles).
    pub base_n: Vec3A,
    /// Whether `ns` comes from a normal or bump map, or the triangle is displaced.
    pub perturbed: bool,
    pub uv: Option<Vec2>,
    /// Triangle index in the geometry.
    pub prim: u32,
    pub material: u32,
    /// Whether the ray arrived on the front (winding) side.
    pub front: bool,
}

impl Hit {
    /// The origin for a ray leaving this hit in direction `dir`: p pushed by the error
    /// bound along the geometric normal, on the side of `dir`.
    #[inline]
    pub fn spawn_origin(&self, dir: Vec3A) -> Vec3A {
        offset_point(self.p, self.p_err, self.ng, dir)
    }

    /// A ray from this hit in direction `dir` (unit).
    #[inline]
    pub fn spawn(&self, dir: Vec3A) -> Ray {
        Ray::new(self.spawn_origin(dir), dir, 0.0, f32::INFINITY)
    }
}

/// p offset along n by the error bound `err`, towards the side of `dir`.
#[inline]
pub fn offset_point(p: Vec3A, err: Vec3A, n: Vec3A, dir: Vec3A) -> Vec3A {
    let d = n.abs().dot(err);
    let off = if n.dot(dir) < 0.0 { -d * n } else { d * n };
    p + off
}

/// Per-axis error bound of a point interpolated from vertices `v` with weights `b`.
#[inline]
pub fn interpolation_error(v: &[Vec3A; 3], b: [f32; 3]) -> Vec3A {
    ((v[0] * b[0]).abs() + (v[1] * b[1]).abs() + (v[2] * b[2]).abs()) * OFFSET_GAMMA
}

/// Up to four triangles of one leaf, tested at once: each triangle's vertices p₀,
/// p₁, p₂ and unnormalised normal n = e₁ × e₂ with e₁ = p₀ − p₁, e₂ = p₂ − p₀
/// (obvhs's `Triangle::intersect` arithmetic), one lane per triangle and one vector
/// per coordinate (structure of arrays, as Embree's `Triangle4v` leaves; Wald et
/// al. 2014, "Embree: A Kernel Framework for Efficient CPU Ray Tracing", §4). The
/// packets are the only copy of the vertices: the edges are two subtractions per
/// test, the same ones the build would make, so hits are what stored edges give.
/// Unused lanes are all zero: their determinant is 0, so their t is NaN and never
/// a hit. Three cache lines; the packet's first triangle is kept beside it
/// ([`Packets::first`]), read only for a hit.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Tri4 {
    v: [[Vec4; 3]; 3],
    n: [Vec4; 3],
}

/// The packets of a BVH's leaves, in the order the leaves' item ranges number them.
/// A triangle's *slot* is 4 × its packet + its lane.
#[derive(Clone, Debug, Default)]
struct Packets {
    tri4: Vec<Tri4>,
    /// Each packet's first triangle: its lane k is triangle `first + k`.
    first: Vec<u32>,
}

impl Packets {
    /// Packet `i`'s nearest hit within (tmin, tmax] as (slot, t), t = ∞ for none.
    #[inline(always)]
    fn intersect(&self, i: usize, ray: &Ray) -> (u32, f32) {
        match self.tri4[i].intersect(ray) {
            (k, t) if t.is_finite() => (4 * i as u32 + k, t),
            miss => miss,
        }
    }

    /// The triangle in `slot`.
    #[inline]
    fn triangle(&self, slot: u32) -> u32 {
        self.first[slot as usize / 4] + slot % 4
    }

    /// The vertices of the triangle in `slot`.
    #[inline]
    fn vertices(&self, slot: u32) -> [Vec3A; 3] {
        let (p, k) = (&self.tri4[slot as usize / 4], slot as usize % 4);
        p.v.map(|c| Vec3A::new(c[0][k], c[1][k], c[2][k]))
    }

    fn bytes(&self) -> usize {
        self.tri4.capacity() * size_of::<Tri4>() + self.first.capacity() * 4
    }
}

impl Tri4 {
    /// The packet of triangles (at most four).
    fn new(tris: impl ExactSizeIterator<Item = [Vec3A; 3]>) -> Self {
        let mut p = Self { v: [[Vec4::ZERO; 3]; 3], n: [Vec4::ZERO; 3] };
        assert!(tris.len() <= 4, "a packet holds four triangles");
        for (k, [v0, v1, v2]) in tris.enumerate() {
            let n = (v0 - v1).cross(v2 - v0);
            let [f0, f1, f2] = &mut p.v;
            for (field, v) in [(f0, v0), (f1, v1), (f2, v2), (&mut p.n, n)] {
                for axis in 0..3 {
                    field[axis][k] = v[axis];
                }
            }
        }
        p
    }

    /// The nearest of the four hits within (tmin, tmax] as (lane, t), t = ∞ for
    /// none (Möller & Trumbore 1997, "Fast, minimum storage ray/triangle
    /// intersection", in the form of obvhs's `Triangle::intersect`): with c = p₀ − o
    /// and r = d × c, the barycentrics are u = (r·e₂)/(n·d), v = (r·e₁)/(n·d),
    /// w = 1 − u − v, a hit where none is negative, at t = (n·c)/(n·d). A ray that
    /// starts exactly on a triangle's plane (t = 0: a spawned ray on an axis-aligned
    /// surface, whose error bound along its normal is 0) does not hit it.
    #[inline(always)]
    fn intersect(&self, ray: &Ray) -> (u32, f32) {
        let s = Vec4::splat;
        let dot = |a: [Vec4; 3], b: [Vec4; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let (o, d) = (ray.origin, ray.direction);
        let [v0, v1, v2] = &self.v;
        let e1 = [v0[0] - v1[0], v0[1] - v1[1], v0[2] - v1[2]];
        let e2 = [v2[0] - v0[0], v2[1] - v0[1], v2[2] - v0[2]];
        let c = [v0[0] - s(o.x), v0[1] - s(o.y), v0[2] - s(o.z)];
        let d = [s(d.x), s(d.y), s(d.z)];
        let r = [d[1] * c[2] - d[2] * c[1], d[2] * c[0] - d[0] * c[2], d[0] * c[1] - d[1] * c[0]];
        let inv_det = Vec4::ONE / dot(self.n, d);
        let u = dot(r, e2) * inv_det;
        let v = dot(r, e1) * inv_det;
        let w = Vec4::ONE - u - v;
        let t = dot(self.n, c) * inv_det;
        // One sign test for all three (a −0.0 counts as negative, as in obvhs).
        let negative = u.is_negative_bitmask() | v.is_negative_bitmask() | w.is_negative_bitmask();
        let within = inv_det.cmpne(Vec4::ZERO) & t.cmpgt(s(ray.tmin)) & t.cmple(s(ray.tmax));
        let t = t.to_array();
        let mut best = (u32::MAX, f32::INFINITY);
        let mut lanes = within.bitmask() & !negative;
        while lanes != 0 {
            let k = lanes.trailing_zeros();
            lanes &= lanes - 1;
            if t[k as usize] < best.1 {
                best = (k, t[k as usize]);
            }
        }
        best
    }
}

/// A BVH over some of the triangles (the emitters, see [`super::light::Lights`]):
/// the closest of them along a ray, without traversing the rest of the scene.
#[derive(Clone, Debug)]
pub struct SubsetBvh {
    bvh: WideBvh,
    /// The subset's triangles in its leaves' packets, and each slot's index in the
    /// geometry (`prims[slot]`; empty lanes hold [`NONE`]).
    packets: Packets,
    prims: Vec<u32>,
}

/// Triangles with their BVH. The vertices live in the BVH's leaf packets alone; the
/// attributes are one column each, in leaf order, stored only for the triangles that
/// have them. At rest a triangle costs its share of a packet and of the nodes, its
/// slot and its material, plus what attributes it has: the bytes per triangle are
/// measured in `docs/results/big-scenes.md`.
#[derive(Clone)]
pub struct Geometry {
    bvh: WideBvh,
    /// The triangles, in the packets the BVH's leaves hold.
    packets: Packets,
    /// Each triangle's slot in `packets` (triangles are numbered in leaf order).
    slots: Vec<u32>,
    /// The attributes, in leaf order.
    attrs: AttributeTable,
    /// Each material's normal or bump map (indexed by material).
    surface_maps: Vec<Option<SurfaceMap>>,
}

/// The output of [`build`]: the tree, its leaves' packets, the input index of each
/// triangle in leaf order, and each triangle's slot (by leaf order).
struct Built {
    bvh: WideBvh,
    packets: Packets,
    order: Vec<u32>,
    slots: Vec<u32>,
}

/// The binary tree over `tris` ([`super::bvh_build`]) and its 8-wide collapse,
/// each leaf holding its triangles in packets of four ([`Tri4`]).
fn build(tris: &[Triangle]) -> Built {
    let mut bvh2 = super::bvh_build::binary_tree(tris);
    let order = std::mem::take(&mut bvh2.primitive_indices);
    // The collapse numbers the packets in the order it meets the leaves; each
    // packet is a run of the binary tree's order, at most four long. It only
    // lists them: a big scene's packets are then filled on every core (each reads
    // its triangles through `order`, scattered across the input). A leaf holds at
    // most four triangles, one packet: a tree of 2L − 1 nodes has L of each.
    let mut runs: Vec<(u32, u32)> = Vec::with_capacity(bvh2.nodes.len() / 2 + 1);
    let bvh = WideBvh::from_bvh2(&bvh2, |first, count| {
        let at = runs.len() as u32;
        runs.extend((first..first + count).step_by(4).map(|start| (start, (start + 4).min(first + count))));
        (at, runs.len() as u32 - at)
    });
    drop(bvh2);
    let vertices = |j: u32| {
        let t = &tris[order[j as usize] as usize];
        [t.v0, t.v1, t.v2]
    };
    let tri4: Vec<Tri4> = runs.par_iter().map(|&(start, end)| Tri4::new((start..end).map(vertices))).collect();
    let mut slots = vec![0; order.len()];
    for (p, &(start, end)) in runs.iter().enumerate() {
        for j in start..end {
            slots[j as usize] = 4 * p as u32 + (j - start);
        }
    }
    let first = runs.iter().map(|&(start, _)| start).collect();
    Built { bvh, packets: Packets { tri4, first }, order, slots }
}

impl Geometry {
    /// Builds the BVH and stores triangles and attributes in its leaf order.
    /// At least one triangle is required, none degenerate (the scene's build drops
    /// those).
    pub fn new(tris: Vec<Triangle>, attrs: AttributeTable) -> Self {
        assert_eq!(tris.len(), attrs.materials.len());
        assert!(!tris.is_empty(), "geometry needs at least one triangle");
        let Built { bvh, packets, order, slots } = build(&tris);
        drop(tris);
        assert_eq!(order.len(), attrs.materials.len(), "the build places each triangle in one leaf");
        let attrs = attrs.permuted(&order);
        Self { bvh, packets, slots, attrs, surface_maps: Vec::new() }
    }

    /// The geometry with each material's normal or bump map (indexed by material):
    /// hits on triangles with tangents then shade with the mapped normal.
    pub fn with_surface_maps(self, surface_maps: Vec<Option<SurfaceMap>>) -> Self {
        Self { surface_maps, ..self }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are no triangles (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Bytes the triangles, their attributes and the BVH hold on the heap.
    pub fn bytes(&self) -> usize {
        self.bvh.bytes() + self.packets.bytes() + 4 * self.slots.capacity() + self.attrs.bytes()
    }

    /// Triangle `i`'s vertices.
    #[inline]
    pub fn vertices(&self, i: u32) -> [Vec3A; 3] {
        self.packets.vertices(self.slots[i as usize])
    }

    /// Triangle `i`'s material.
    #[inline]
    pub fn material(&self, i: u32) -> u32 {
        self.attrs.materials[i as usize]
    }

    /// Triangle `i`'s unit geometric normal and area ([`normal_and_area`]), without
    /// the rest of its attributes (light sampling's hot path).
    #[inline]
    pub fn normal_and_area(&self, i: u32) -> (Vec3A, f32) {
        normal_and_area(&self.vertices(i))
    }

    /// Triangle `i`'s texture coordinates, if it has them.
    #[inline]
    pub fn uvs(&self, i: u32) -> Option<[Vec2; 3]> {
        self.attrs.uvs.get(i).copied()
    }

    /// Triangle `i`'s attributes, its normal and area computed from its vertices.
    pub fn prim(&self, i: u32) -> Prim {
        let (ng, area) = normal_and_area(&self.vertices(i));
        let (a, t) = (Vec3A::from, &self.attrs);
        Prim {
            ng,
            area,
            normals: t.normals.get(i).map(|n| n.map(a)),
            uvs: self.uvs(i),
            material: self.material(i),
            tangents: t.tangents.get(i).map(|t| t.map(a)),
            base: t.base.get(i).cloned(),
        }
    }

    /// All triangles' attributes, in leaf order.
    pub fn prims(&self) -> impl ExactSizeIterator<Item = Prim> + '_ {
        (0..self.len() as u32).map(|i| self.prim(i))
    }

    /// The closest intersection along `ray`, if any. Does not count the ray.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let (slot, t) = self.bvh.closest(ray, |r, i| {
            let (slot, t) = self.packets.intersect(i, r);
            // A finite t is the nearest hit so far (the test is against the shrunk
            // tmax): fetch its attributes while the traversal goes on.
            if t.is_finite() {
                self.prefetch_attributes(self.packets.triangle(slot));
            }
            (slot, t)
        })?;
        Some(self.hit_at(ray, slot, t))
    }

    /// Asks for triangle `i`'s attributes (see [`prefetch`]).
    #[inline(always)]
    fn prefetch_attributes(&self, i: u32) {
        prefetch(&self.attrs.materials[i as usize]);
        self.attrs.normals.prefetch(i);
        self.attrs.uvs.prefetch(i);
    }

    /// A BVH over triangles `prims` (geometry indices) alone; `None` for none.
    pub fn subset_bvh(&self, prims: &[u32]) -> Option<SubsetBvh> {
        if prims.is_empty() {
            return None;
        }
        let tris: Vec<Triangle> = prims
            .iter()
            .map(|&p| {
                let [v0, v1, v2] = self.vertices(p);
                Triangle { v0, v1, v2 }
            })
            .collect();
        let Built { bvh, packets, order, slots } = build(&tris);
        let mut by_slot = vec![NONE; 4 * packets.tri4.len()];
        for (j, &slot) in slots.iter().enumerate() {
            by_slot[slot as usize] = prims[order[j] as usize];
        }
        Some(SubsetBvh { bvh, packets, prims: by_slot })
    }

    /// The closest triangle of `subset` along `ray`: its geometry index and the
    /// ray's t there. The rest of the scene is not looked at.
    #[inline]
    pub fn closest_in(&self, subset: &SubsetBvh, ray: &Ray) -> Option<(u32, f32)> {
        let (slot, t) = subset.bvh.closest(ray, |r, p| subset.packets.intersect(p, r))?;
        Some((subset.prims[slot as usize], t))
    }

    /// Whether anything blocks `ray` between its tmin and tmax. Does not count the ray.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.bvh.any(ray, |r, p| self.packets.tri4[p].intersect(r).1)
    }

    /// Whether the segment between two surface points is blocked; both ends are
    /// offset off their surfaces (normals `na`, `nb`, error bounds `ea`, `eb`).
    pub fn segment_occluded(&self, a: Vec3A, ea: Vec3A, na: Vec3A, b: Vec3A, eb: Vec3A, nb: Vec3A) -> bool {
        let dir = b - a;
        let o = offset_point(a, ea, na, dir);
        let e = offset_point(b, eb, nb, -dir);
        let d = e - o;
        let len = d.length();
        if !(len > 0.0) || !len.is_finite() {
            return false;
        }
        let ray = Ray::new(o, d / len, 0.0, len * (1.0 - 1e-5));
        self.occluded(&ray)
    }

    fn hit_at(&self, ray: &Ray, slot: u32, t: f32) -> Hit {
        let v = self.packets.vertices(slot);
        let prim = self.packets.triangle(slot);
        let b = barycentrics(&v, ray.origin, ray.direction);
        let p = v[0] * b[0] + v[1] * b[1] + v[2] * b[2];
        let p_err = interpolation_error(&v, b);
        let (ng, _) = normal_and_area(&v);
        let material = self.material(prim);
        let attrs = &self.attrs;
        let ns = match attrs.normals.get(prim) {
            Some(n) => {
                let n = n.map(Vec3A::from);
                let s = (n[0] * b[0] + n[1] * b[1] + n[2] * b[2]).normalize_or_zero();
                if s == Vec3A::ZERO {
                    ng
                } else if s.dot(ng) < 0.0 {
                    // A shading normal on the other side of the surface is not usable.
                    ng
                } else {
                    s
                }
            }
            None => ng,
        };
        let uv = attrs.uvs.get(prim).map(|uv| uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2]);
        let map = self.surface_maps.get(material as usize).and_then(Option::as_ref);
        let (ns, mapped) = match (map, attrs.tangents.get(prim), uv) {
            (Some(map), Some(tg), Some(uv)) => (map.perturb(ng, ns, tg.map(Vec3A::from), uv), true),
            _ => (ns, false),
        };
        let base = attrs.base.get(prim);
        let (base_p, base_n) = match base {
            Some(base) => {
                let bp = base.p[0] * b[0] + base.p[1] * b[1] + base.p[2] * b[2];
                let bn = (base.n[0] * b[0] + base.n[1] * b[1] + base.n[2] * b[2]).normalize_or(ng);
                (bp, if bn.dot(ng) < 0.0 { -bn } else { bn })
            }
            None => (p, ng),
        };
        let perturbed = mapped || base.is_some();
        let front = ray.direction.dot(ng) < 0.0;
        Hit { t, p, p_err, ng, ns, base_p, base_n, perturbed, uv, prim, material, front }
    }
}

/// Asks the CPU to bring `x`'s cache lines in, without waiting for them. A hit's
/// attributes (its material, normals and UVs: a large scene's do not stay in cache)
/// are read once the traversal ends, so that first read would wait on memory in
/// [`Geometry::hit_at`]; fetched when a leaf yields a new nearest hit, the miss
/// overlaps the rest of the traversal (`docs/defaults.md#prefetch`).
#[inline(always)]
#[allow(unsafe_code)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = (x as *const T).cast::<i8>();
        for line in (0..size_of::<T>()).step_by(64) {
            // SAFETY: PREFETCHT0 is a hint that never faults and changes no memory or
            // register state visible to the program, whatever the address (Intel SDM,
            // Vol. 2B, "PREFETCHh"); `wrapping_add` makes the address without
            // asserting that it is in bounds. SSE, which the instruction needs, is
            // part of every x86-64 target.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(line)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Barycentric weights (b₀, b₁, b₂) of the intersection of the line o + t d with
/// the triangle's plane (Möller–Trumbore: b₁ = (s·(d × e₂))/det, b₂ = (d·(s × e₁))/det
/// with e₁ = p₁ − p₀, e₂ = p₂ − p₀, s = o − p₀, det = e₁·(d × e₂)), clamped into the
/// triangle so the rebuilt point never leaves it.
#[inline]
pub fn barycentrics(v: &[Vec3A; 3], o: Vec3A, d: Vec3A) -> [f32; 3] {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let pv = d.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 || !det.is_finite() {
        return [1.0 / 3.0; 3];
    }
    let inv = 1.0 / det;
    let s = o - v[0];
    let b1 = (s.dot(pv) * inv).clamp(0.0, 1.0);
    let q = s.cross(e1);
    let b2 = (d.dot(q) * inv).clamp(0.0, 1.0 - b1);
    [1.0 - b1 - b2, b1, b2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(scale: f32) -> Geometry {
        let s = scale;
        let a = Vec3A::new(-s, 0.0, -s);
        let b = Vec3A::new(s, 0.0, -s);
        let c = Vec3A::new(s, 0.0, s);
        let d = Vec3A::new(-s, 0.0, s);
        let tris = vec![Triangle { v0: a, v1: c, v2: b }, Triangle { v0: a, v1: d, v2: c }];
        let attrs = tris.iter().map(|_| Attributes::default()).collect();
        Geometry::new(tris, attrs)
    }

    /// The packet test against obvhs's own scalar `Triangle::intersect`, triangle by
    /// triangle, on packets of one to four random triangles and rays aimed near them.
    /// The two round differently (different operation order), so hits are compared
    /// only away from a triangle's edges (every barycentric above 1e-3, far past the
    /// ~1e-6 relative rounding of either) and t to 1e-5 relative.
    #[test]
    fn packets_hit_what_obvhs_triangle_test_hits() {
        let mut rng = crate::sampling::Rng::from_seed(11);
        let mut p = || Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform());
        let (mut checked, mut hits) = (0, 0);
        for _ in 0..2000 {
            let n = 1 + (p().x * 4.0) as usize % 4;
            let tris: Vec<Triangle> = (0..n)
                .map(|_| {
                    let c = p() * 4.0;
                    Triangle { v0: c + p() - 0.5, v1: c + p() - 0.5, v2: c + p() - 0.5 }
                })
                .collect();
            let verts: Vec<[Vec3A; 3]> = tris.iter().map(|t| [t.v0, t.v1, t.v2]).collect();
            let packet = Tri4::new(verts.iter().copied());
            let o = p() * 8.0 - 2.0;
            let aim = tris[0].v0 * 0.4 + tris[0].v1 * 0.3 + tris[0].v2 * 0.3 + (p() - 0.5) * 0.5;
            let ray = Ray::new(o, (aim - o).normalize(), 0.0, if p().x < 0.5 { f32::INFINITY } else { 6.0 });
            let (id, t) = packet.intersect(&ray);
            // The nearest of obvhs's hits, and whether any hit lies near an edge.
            let mut nearest = (u32::MAX, f32::INFINITY);
            let mut near_edge = false;
            for (k, tri) in tris.iter().enumerate() {
                let tk = tri.intersect(&ray);
                let plane = o + ray.direction * (tri.v0 - o).dot(tri.compute_normal())
                    / ray.direction.dot(tri.compute_normal());
                let b = barycentric_weights(tri, plane);
                near_edge |= b.iter().any(|w| w.abs() < 1e-3);
                if tk < nearest.1 {
                    nearest = (k as u32, tk);
                }
            }
            if near_edge {
                continue;
            }
            checked += 1;
            hits += usize::from(nearest.1.is_finite());
            assert_eq!(id, nearest.0, "the same triangle");
            if nearest.1.is_finite() {
                assert!((t - nearest.1).abs() <= 1e-5 * nearest.1, "t {t} against {}", nearest.1);
            } else {
                assert!(t.is_infinite(), "a hit at {t} where obvhs finds none");
            }
        }
        assert!(checked > 1000 && hits > 200, "{checked} rays checked, {hits} hits: the test would test little");
    }

    /// Barycentric weights of a point in the triangle's plane (areas of the
    /// sub-triangles over the whole, signed by the normal).
    fn barycentric_weights(t: &Triangle, p: Vec3A) -> [f32; 3] {
        let n = (t.v1 - t.v0).cross(t.v2 - t.v0);
        let area = |a: Vec3A, b: Vec3A, c: Vec3A| (b - a).cross(c - a).dot(n) / n.length_squared();
        [area(p, t.v1, t.v2), area(t.v0, p, t.v2), area(t.v0, t.v1, p)]
    }

    #[test]
    fn hit_point_lies_on_triangle_and_respawned_rays_escape() {
        for &scale in &[1e-3f32, 1.0, 1e4] {
            let g = quad(scale);
            let mut escapes = 0;
            let n = 2000;
            let mut rng = crate::sampling::Rng::from_seed(1);
            for _ in 0..n {
                let u = rng.uniform2() * 1.8 - 0.9;
                let o = Vec3A::new(u.x * scale, scale * 0.7, u.y * scale);
                let target = Vec3A::new(rng.uniform() - 0.5, 0.0, rng.uniform() - 0.5) * scale;
                let d = (target - o).normalize();
                let hit = g.intersect(&Ray::new(o, d, 0.0, f32::INFINITY)).expect("must hit the quad");
                assert!(hit.p.y.abs() <= hit.p_err.y.max(1e-30), "p off the plane at scale {scale}");
                assert!(hit.ng.y.abs() > 0.999);
                // Reflect upwards: the new ray must not hit the quad it leaves.
                let r = Vec3A::new(d.x, -d.y, d.z);
                if g.intersect(&hit.spawn(r)).is_none() {
                    escapes += 1;
                }
            }
            assert_eq!(escapes, n, "self-intersections at scale {scale}");
        }
    }

    /// Every triangle keeps its own vertices and attributes through the BVH's
    /// reordering, whichever columns it has entries in: a third of the triangles
    /// have normals (the first two without: a column that starts empty), all have
    /// UVs, the first 400 tangents (a column that starts full), none a base surface
    /// (the forms of a column, and both ways it becomes mixed).
    #[test]
    fn attributes_follow_their_triangles_through_the_reorder() {
        let mut rng = crate::sampling::Rng::from_seed(5);
        let mut p = || Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform());
        let n = 500;
        let mut tris = Vec::new();
        let mut attrs = AttributeTable::default();
        let mut expected = Vec::new();
        for i in 0..n {
            let c = p() * 20.0;
            let v = [c, c + p() + Vec3A::X, c + p() + Vec3A::Y];
            let a = Attributes {
                normals: (i % 3 == 2).then(|| [p().normalize(), p().normalize(), p().normalize()]),
                uvs: Some([Vec2::new(i as f32, 0.0), Vec2::ONE, Vec2::ZERO]),
                material: i as u32 % 7,
                tangents: (i < 400).then(|| [p(), p()]),
                base: None,
            };
            tris.push(Triangle { v0: v[0], v1: v[1], v2: v[2] });
            expected.push((v, a.clone()));
            attrs.push(a);
        }
        let g = Geometry::new(tris, attrs);
        assert_eq!(g.len(), n);
        let mut seen = vec![false; n];
        for i in 0..n as u32 {
            let prim = g.prim(i);
            let k = prim.uvs.unwrap()[0].x as usize;
            let (v, a) = &expected[k];
            assert_eq!(g.vertices(i), *v, "vertices kept exactly");
            assert_eq!((prim.normals, prim.material, prim.tangents), (a.normals, a.material, a.tangents));
            let (ng, area) = normal_and_area(v);
            assert_eq!((prim.ng, prim.area), (ng, area));
            seen[k] = true;
        }
        assert!(seen.iter().all(|&s| s), "each triangle once");
        // A dense column has no index, an empty one holds nothing.
        assert!(g.attrs.uvs.at.is_empty() && g.attrs.uvs.values.len() == n);
        assert!(g.attrs.base.at.is_empty() && g.attrs.base.values.is_empty());
        assert_eq!((g.attrs.normals.at.len(), g.attrs.normals.values.len()), (n, n / 3));
        assert_eq!((g.attrs.tangents.at.len(), g.attrs.tangents.values.len()), (n, 400));
    }

    /// The budget: at most about 150 bytes a triangle for the triangles,
    /// their attributes and the BVH at rest, on Šibenik (no normals, no UVs: a
    /// packet's share, the nodes', a slot and a material).
    #[test]
    fn sibenik_fits_in_150_bytes_a_triangle() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sibenik");
        #[derive(serde::Deserialize, Default)]
        struct NoRender {}
        impl crate::scene::RenderSection for NoRender {
            fn check(&self) -> Result<(), (String, String)> {
                Ok(())
            }
        }
        let (scene, _) = crate::scene::Scene::load_with::<NoRender>(&path).unwrap();
        let per = scene.geometry.bytes() as f64 / scene.geometry.len() as f64;
        assert!(per <= 150.0, "{per:.0} bytes a triangle");
    }

    #[test]
    fn barycentrics_rebuild_the_point() {
        let v = [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(2.0, 0.0, 0.0), Vec3A::new(0.0, 3.0, 0.0)];
        let target = Vec3A::new(0.5, 1.0, 0.0);
        let o = Vec3A::new(0.1, 0.2, 5.0);
        let b = barycentrics(&v, o, (target - o).normalize());
        let p = v[0] * b[0] + v[1] * b[1] + v[2] * b[2];
        assert!((p - target).length() < 1e-5, "{p}");
    }
}
