//! glTF meshes to the engine's triangles: each primitive's positions, normals and
//! `TEXCOORD_0` read once per mesh, its indices turned into triangles by its mode,
//! and every instance placed by its node's world matrix.
//!
//! Owns: the primitive modes (`TRIANGLES`, `TRIANGLE_STRIP` and `TRIANGLE_FAN` as
//! glTF 2.0 §3.7.2.1 orders them; points and lines skipped), index and attribute
//! checks, the normal transform (the inverse transpose of the world matrix) and the
//! winding flip under a mirroring matrix. Must not touch: materials (a primitive's
//! is given as an index into the engine's list).

use super::{Ctx, accessor, mesh_label};
use crate::scene::{SceneError, TriangleInput};
use ::gltf::mesh::Mode;
use glam::{Mat3A, Mat4, Vec2, Vec3A};

/// One primitive in its mesh's frame.
pub(super) struct Primitive {
    positions: Vec<Vec3A>,
    normals: Option<Vec<Vec3A>>,
    /// Texture coordinates in the engine's convention (v = 0 at the image's bottom).
    uvs: Option<Vec<Vec2>>,
    triangles: Vec<[u32; 3]>,
    /// The engine material index.
    pub material: u32,
}

/// What reading the meshes found worth a warning.
#[derive(Default)]
pub(super) struct MeshFaults {
    /// Primitives of points or lines, skipped.
    pub skipped_modes: usize,
    /// Indices beyond the last whole triangle, dropped (primitive label, count).
    pub tails: Vec<(String, usize)>,
    /// Triangles whose normals or texture coordinates were not finite.
    pub bad_attributes: usize,
}

impl MeshFaults {
    /// The warnings, without the file's name.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.skipped_modes > 0 {
            w.push(format!(
                "{} primitive(s) of points or lines (POINTS, LINES, LINE_LOOP, LINE_STRIP) skipped: only triangles \
                 are rendered",
                self.skipped_modes
            ));
        }
        for (p, n) in &self.tails {
            w.push(format!(
                "{p}: {n} index(es) after the last whole triangle dropped (the count is not a multiple of 3)"
            ));
        }
        if self.bad_attributes > 0 {
            w.push(format!(
                "{} triangle(s) have non-finite normals or texture coordinates: those attributes are dropped for them",
                self.bad_attributes
            ));
        }
        w
    }
}

/// Reads the primitives of `mesh`; `material` maps a glTF material index (`None`:
/// the default material) to the engine's.
pub(super) fn read_mesh(
    cx: &Ctx,
    mesh: &::gltf::Mesh,
    material: impl Fn(Option<usize>) -> u32,
    faults: &mut MeshFaults,
) -> Result<Vec<Primitive>, SceneError> {
    let mut out = Vec::new();
    for p in mesh.primitives() {
        let at = format!("{}, primitive {}", mesh_label(mesh), p.index());
        if matches!(p.mode(), Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip) {
            faults.skipped_modes += 1;
            continue;
        }
        let err = |m: String| SceneError::file(cx.path, format!("{at}: {m}"));
        let (positions, normals, uvs) = read_attributes(cx, &p).map_err(err)?;
        let order = match p.indices() {
            Some(a) => accessor::indices(&cx.buffers, &a)
                .map_err(|e| err(format!("{}: {e}", accessor::label("indices", &a))))?,
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(k) = order.iter().position(|&i| i as usize >= positions.len()) {
            let msg = format!("index {} (at {k}) is beyond its {} vertices", order[k], positions.len());
            return Err(err(msg));
        }
        let (triangles, tail) = assemble(p.mode(), &order);
        if tail > 0 {
            faults.tails.push((at.clone(), tail));
        }
        out.push(Primitive { positions, normals, uvs, triangles, material: material(p.material().index()) });
    }
    Ok(out)
}

type Attributes = (Vec<Vec3A>, Option<Vec<Vec3A>>, Option<Vec<Vec2>>);

/// POSITION (finite, required), NORMAL and TEXCOORD_0 (v flipped to the engine's
/// convention), each as long as POSITION.
fn read_attributes(cx: &Ctx, p: &::gltf::Primitive) -> Result<Attributes, String> {
    let a = p.get(&::gltf::Semantic::Positions).ok_or("it has no POSITION attribute")?;
    let what = accessor::label("POSITION", &a);
    let positions: Vec<Vec3A> = accessor::floats::<3>(&cx.buffers, &a)
        .map_err(|e| format!("{what}: {e}"))?
        .into_iter()
        .map(Vec3A::from)
        .collect();
    if let Some(k) = positions.iter().position(|v| !v.is_finite()) {
        return Err(format!("{what}: vertex {k} is not finite ({:?})", positions[k].to_array()));
    }
    let n = positions.len();
    let same_count = |what: String, len: usize| {
        if len == n { Ok(()) } else { Err(format!("{what} has {len} elements, POSITION has {n}")) }
    };
    let normals = match p.get(&::gltf::Semantic::Normals) {
        Some(a) => {
            let what = accessor::label("NORMAL", &a);
            let v = accessor::floats::<3>(&cx.buffers, &a).map_err(|e| format!("{what}: {e}"))?;
            same_count(what, v.len())?;
            Some(v.into_iter().map(Vec3A::from).collect())
        }
        None => None,
    };
    let uvs = match p.get(&::gltf::Semantic::TexCoords(0)) {
        Some(a) => {
            let what = accessor::label("TEXCOORD_0", &a);
            let v = accessor::floats::<2>(&cx.buffers, &a).map_err(|e| format!("{what}: {e}"))?;
            same_count(what, v.len())?;
            // glTF's v runs down from the image's top row; the engine's up from its bottom.
            Some(v.into_iter().map(|[s, t]| Vec2::new(s, 1.0 - t)).collect())
        }
        None => None,
    };
    Ok((positions, normals, uvs))
}

/// The triangles of a primitive of `mode` over the vertex order `order`, and the
/// count of indices left after the last whole triangle (`TRIANGLES` only).
fn assemble(mode: Mode, order: &[u32]) -> (Vec<[u32; 3]>, usize) {
    let n = order.len();
    match mode {
        Mode::TriangleStrip => {
            // glTF 2.0 §3.7.2.1: {pᵢ, pᵢ₊₍₁₊ᵢ﹪₂₎, pᵢ₊₍₂₋ᵢ﹪₂₎}, every triangle wound alike.
            let tris = (0..n.saturating_sub(2)).map(|i| [order[i], order[i + 1 + i % 2], order[i + 2 - i % 2]]);
            (tris.collect(), 0)
        }
        Mode::TriangleFan => {
            // {pᵢ₊₁, pᵢ₊₂, p₀}.
            let tris = (0..n.saturating_sub(2)).map(|i| [order[i + 1], order[i + 2], order[0]]);
            (tris.collect(), 0)
        }
        _ => (order.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(), n % 3),
    }
}

/// Appends the triangles of `prims` placed by `world` to `out`, skipping those of
/// excluded materials. A mirroring matrix (det < 0) swaps two corners so that the
/// front face stays the glTF front (counter-clockwise seen from outside).
pub(super) fn instance(
    prims: &[Primitive],
    world: &Mat4,
    excluded: &[bool],
    faults: &mut MeshFaults,
    out: &mut Vec<TriangleInput>,
) {
    let normal_m = Mat3A::from_mat4(*world).inverse().transpose();
    let flip = world.determinant() < 0.0;
    for p in prims.iter().filter(|p| !excluded[p.material as usize]) {
        let pos: Vec<Vec3A> = p.positions.iter().map(|v| world.transform_point3a(*v)).collect();
        let nrm: Option<Vec<Vec3A>> =
            p.normals.as_ref().map(|ns| ns.iter().map(|n| (normal_m * *n).normalize()).collect());
        for t in &p.triangles {
            let t = if flip { [t[0], t[2], t[1]] } else { *t };
            let at = |i: usize| t[i] as usize;
            let normals = nrm.as_ref().map(|ns| [ns[at(0)], ns[at(1)], ns[at(2)]]);
            let uvs = p.uvs.as_ref().map(|uv| [uv[at(0)], uv[at(1)], uv[at(2)]]);
            let normals_ok = normals.is_none_or(|ns| ns.iter().all(|n| n.is_finite()));
            let uvs_ok = uvs.is_none_or(|uv| uv.iter().all(|u| u.is_finite()));
            if !normals_ok || !uvs_ok {
                faults.bad_attributes += 1;
            }
            out.push(TriangleInput {
                v: [pos[at(0)], pos[at(1)], pos[at(2)]],
                normals: normals.filter(|_| normals_ok),
                uvs: uvs.filter(|_| uvs_ok),
                material: p.material,
                base: None,
            });
        }
    }
}

/// The number of triangles of `prims` outside the excluded materials.
pub(super) fn triangle_count(prims: &[Primitive], excluded: &[bool]) -> usize {
    prims.iter().filter(|p| !excluded[p.material as usize]).map(|p| p.triangles.len()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_become_triangles_wound_alike() {
        let order = [0, 1, 2, 3, 4];
        assert_eq!(assemble(Mode::TriangleStrip, &order).0, vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        assert_eq!(assemble(Mode::TriangleFan, &order).0, vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]);
        assert_eq!(assemble(Mode::Triangles, &order), (vec![[0, 1, 2]], 2));
        assert_eq!(assemble(Mode::TriangleStrip, &order[..2]).0, Vec::<[u32; 3]>::new());
    }
}
