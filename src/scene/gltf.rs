//! glTF 2.0 scenes (`.gltf` with external or data-URI buffers, and `.glb`) read
//! into the engine's triangles, materials, lights and camera.
//!
//! Owns: parsing (the `gltf` crate's JSON schema and validation; the buffers,
//! images and accessors are read here, with every path and bound checked, see
//! [`uri`] and [`accessor`]), the default scene's node walk (world = parent ×
//! local, TRS or matrix), and the mapping below. Every error names the file and
//! the mesh, primitive, material, node, light, camera, texture or buffer. Must not
//! touch: rendering; the scene file's own fields (`[camera]`, `[[lights]]`,
//! `scale`, `exclude_materials`) come in as [`Options`].
//!
//! **Geometry.** Every mesh primitive of the default scene (or else the first
//! scene), each instance placed by its node's world matrix; `POSITION`, `NORMAL`
//! (by the inverse transpose, renormalised) and `TEXCOORD_0` stored as (u, 1 − v),
//! since glTF's v runs down from the image's top and the engine's up from its
//! bottom. `TRIANGLES`, `TRIANGLE_STRIP` and `TRIANGLE_FAN` become triangles;
//! points and lines are skipped (one warning). A mirroring world matrix (det < 0)
//! swaps two corners so that the glTF front stays the front. Skins and morph
//! targets are not applied (meshes in their rest pose, one warning). Non-finite
//! positions are an error; non-finite normals or UVs are dropped for the triangles
//! that use them (one warning).
//!
//! **Materials** (metallic-roughness onto Lambertian, mirror and glass):
//! - `baseColorFactor` (linear, alpha ignored) × `baseColorTexture` (sRGB) → Kd
//!   (clamped to [0, 1]) and its map;
//! - `emissiveFactor` × `emissiveTexture` (sRGB) × `KHR_materials_emissive_strength`
//!   (default 1) → Ke and its map;
//! - `normalTexture` (linear, tangent space, +Y up as Blender and the OBJ `norm`
//!   maps) → a normal map, its `scale` applied to each texel as glTF specifies,
//!   n = normalize((2t − 1)·(s, s, 1));
//! - `metallicFactor` ≥ 0.9 and `roughnessFactor` ≤ 0.05 → mirror (untinted:
//!   reflectance 1);
//! - `KHR_materials_transmission` `transmissionFactor` > 0 with `roughnessFactor`
//!   ≤ 0.05 (and not a metal) → glass of index `KHR_materials_ior` (default 1.5);
//! - anything else → Lambertian with the base colour; one warning counts the
//!   materials approximated and says how: other metals, rough transmission, partial
//!   transmission, tinted mirrors, `metallicRoughnessTexture`,
//!   `occlusionTexture`, `transmissionTexture`, alpha modes `MASK` and `BLEND`
//!   (rendered opaque), texture transforms, samplers that clamp or mirror
//!   (sampled with repeat), textures on `TEXCOORD_1`+ (dropped), other material
//!   extensions;
//! - primitives without a material → white Lambertian (Kd = 1): glTF's default
//!   material is white, metallic 1, roughness 1, and Blender's importer gives it a
//!   white diffuse base colour;
//! - names: glTF's, or `material[i]`, made unique (`name.1`, `name.2`, …).
//!
//! **Cameras.** The first perspective camera met walking the default scene
//! depth-first in node order: eye = the node's world origin, view along its world
//! −Z, up its world +Y; `yfov` (radians) → `vfov_deg`; 300 rows and
//! round(300 · `aspectRatio`) columns, 400 × 300 without one. Orthographic cameras
//! are skipped (a warning). Without a camera: the bounds' centre seen from the +Z
//! side along −Z, far enough for the bounding sphere to fit a 45° view, 400 × 300,
//! with a note in the warnings.
//!
//! **Lights** (`KHR_lights_punctual`, on nodes, pointing along the node's world
//! −Z), read as Blender 3.4's importer reads them (683 lm/W, [`lights`]):
//! - point → a point light of intensity I = candela / 683 W/sr × `color`;
//! - spot → a spot light of on-axis I = candela / 683 W/sr × `color`, with
//!   `innerConeAngle` (default 0) and `outerConeAngle` (default π/4), checked
//!   0 ≤ inner ≤ outer ≤ π/2, and glTF's falloff between them;
//! - directional → a delta sun (angular diameter 0) toward the node's world +Z
//!   giving E = lux / 683 W/m² × `color`;
//! - `range` is ignored (a warning).
//!
//! **Refused input** (an error naming the file and the thing): a truncated or
//! corrupt `.glb` or JSON; `extensionsRequired` other than the four extensions
//! read (`KHR_lights_punctual`, `KHR_materials_emissive_strength`,
//! `KHR_materials_transmission`, `KHR_materials_ior`); a buffer or image URI that
//! is missing, absolute, has a scheme other than `data:` or leads outside the
//! glTF file's folder (refused before reading); an accessor or buffer view out of
//! its bounds; an index at or beyond the vertex count; non-finite positions,
//! factors or transforms; an image that is not PNG or JPEG or does not decode; a
//! node hierarchy that is not a tree; more than [`MAX_TRIANGLES`] triangles.

mod accessor;
mod camera;
mod lights;
mod material;
mod mesh;
mod uri;

use super::material::Material;
use super::{Camera, Scene, SceneError, SceneLights, TriangleInput};
use ::gltf::Document;
use ::gltf::scene::Transform;
use glam::{Mat4, Quat, Vec3, Vec3A, Vec4};
use std::collections::HashMap;
use std::path::Path;

/// The extensions a file may require (`extensionsRequired`).
const SUPPORTED_EXTENSIONS: &[&str] =
    &["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"];

/// The most triangles the instanced meshes may give (a small file can instance a
/// large mesh many times over).
pub const MAX_TRIANGLES: usize = 20_000_000;

/// What a scene file adds to its glTF file.
pub(crate) struct Options<'a> {
    /// The scene file's camera, in place of the glTF's.
    pub camera: Option<Camera>,
    /// Uniform scale of the geometry, the glTF's cameras and its lights' positions.
    pub scale: f32,
    /// Lights beside the glTF's own.
    pub lights: SceneLights,
    /// Names of materials whose triangles are left out.
    pub exclude: &'a [String],
    /// The scene file, to name in an error about `exclude_materials`.
    pub file: &'a Path,
}

/// The document being read and its buffers.
pub(super) struct Ctx<'a> {
    path: &'a Path,
    /// The glTF file's folder: URIs resolve inside it.
    dir: &'a Path,
    doc: &'a Document,
    buffers: Vec<Vec<u8>>,
}

/// `mesh #0 'Quad'`, or `mesh #0`.
fn mesh_label(m: &::gltf::Mesh) -> String {
    uri::label("mesh", m.index(), m.name())
}

/// `node #3 'Lamp'`, or `node #3`.
fn node_label(n: &::gltf::Node) -> String {
    uri::label("node", n.index(), n.name())
}

/// Loads the glTF file `path` as scene `name`.
pub(crate) fn load(path: &Path, name: String, opts: Options) -> Result<Scene, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| SceneError::file(path, format!("cannot read: {e}")))?;
    let (doc, blob) = parse(path, &bytes)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut cx = Ctx { path, dir, doc: &doc, buffers: Vec::new() };
    cx.buffers = uri::load_buffers(&cx, blob)?;
    let mut converter = material::Converter::new(&cx);
    let mut materials = converter.convert_all()?;
    let mut warnings: Vec<String> = converter.warning(materials.len()).into_iter().collect();
    let default_id = materials.len() as u32;
    materials.push(Material { kd: Vec3A::ONE, ..Material::default_diffuse() });
    unique_names(&mut materials);
    let excluded = excluded(&materials, &opts, path)?;
    let nodes = walk(&cx, Mat4::from_scale(Vec3::splat(opts.scale)))?;
    let mut faults = mesh::MeshFaults::default();
    let material_of = |m: Option<usize>| m.map_or(default_id, |i| i as u32);
    let tris = triangles(&cx, &nodes, material_of, &excluded, &mut faults)?;
    warnings.extend(faults.warnings());
    warnings.extend(rest_pose_warning(&nodes));
    let mut lights = SceneLights::default();
    for (node, world) in &nodes {
        lights::add_light(&cx, node, world, &mut lights, &mut warnings)?;
    }
    lights.distant.extend(opts.lights.distant);
    lights.punctual.extend(opts.lights.punctual);
    let camera = match opts.camera {
        Some(c) => c,
        None => find_camera(&cx, &nodes, &tris, &mut warnings)?,
    };
    let mut scene = Scene::build_lit(name, path.to_path_buf(), tris, materials, camera, lights)?;
    warnings.append(&mut scene.report.warnings);
    scene.report.warnings = warnings.into_iter().map(|w| format!("{}: {w}", path.display())).collect();
    Ok(scene)
}

/// Parses a `.glb` or `.gltf` (told apart by the `glTF` magic), refuses
/// unsupported required extensions, then validates the document. Returns it and
/// the `.glb`'s BIN chunk.
fn parse(path: &Path, bytes: &[u8]) -> Result<(Document, Option<Vec<u8>>), SceneError> {
    let err = |m: String| SceneError::file(path, m);
    if bytes.starts_with(b"glTF") {
        check_glb_header(bytes).map_err(|m| err(format!("not a valid .glb: {m}")))?;
    }
    let g = ::gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| err(format!("not a glTF 2.0 file that can be read: {e}")))?;
    let unknown: Vec<&str> = g.document.extensions_required().filter(|e| !SUPPORTED_EXTENSIONS.contains(e)).collect();
    if !unknown.is_empty() {
        let msg = format!(
            "extensionsRequired lists extensions the renderer does not support: {} (it reads {})",
            unknown.join(", "),
            SUPPORTED_EXTENSIONS.join(", ")
        );
        return Err(err(msg));
    }
    check_unchecked(g.document.as_json()).map_err(err)?;
    let blob = g.blob;
    let doc = Document::from_json(g.document.into_json()).map_err(|e| err(e.to_string()))?;
    Ok((doc, blob))
}

/// The 12-byte `.glb` header: version 2 and a length within the file (the crate
/// subtracts the header size from it unchecked).
fn check_glb_header(bytes: &[u8]) -> Result<(), String> {
    let word = |i: usize| bytes.get(i..i + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(format!("the file is {} bytes, shorter than the 12-byte header", bytes.len()));
    };
    if version != 2 {
        return Err(format!("version {version}: only glTF 2.0 is read"));
    }
    if length < 20 {
        return Err(format!("the header gives a length of {length} bytes, less than its own 12 and a chunk's 8"));
    }
    if length as usize > bytes.len() {
        return Err(format!("the header gives a length of {length} bytes; the file has {} (truncated)", bytes.len()));
    }
    Ok(())
}

/// What the crate would index or unwrap unchecked: every primitive's POSITION
/// accessor exists (its validation indexes the accessors with it), and a camera
/// of a type has that type's parameters (its projection unwraps them).
fn check_unchecked(root: &::gltf::json::Root) -> Result<(), String> {
    use ::gltf::json::camera::Type;
    use ::gltf::json::mesh::Semantic;
    use ::gltf::json::validation::Checked;
    for (i, m) in root.meshes.iter().enumerate() {
        for (j, p) in m.primitives.iter().enumerate() {
            let pos = p.attributes.get(&Checked::Valid(Semantic::Positions));
            if let Some(a) = pos.filter(|a| a.value() >= root.accessors.len()) {
                let mesh = uri::label("mesh", i, m.name.as_deref());
                let n = root.accessors.len();
                return Err(format!("{mesh}, primitive {j}: POSITION names accessor #{}, of {n}", a.value()));
            }
        }
    }
    for (i, c) in root.cameras.iter().enumerate() {
        let missing = match c.type_ {
            Checked::Valid(Type::Perspective) => c.perspective.is_none().then_some("perspective"),
            Checked::Valid(Type::Orthographic) => c.orthographic.is_none().then_some("orthographic"),
            Checked::Invalid => None,
        };
        if let Some(kind) = missing {
            let cam = uri::label("camera", i, c.name.as_deref());
            return Err(format!("{cam}: its type is {kind} but it has no `{kind}` parameters"));
        }
    }
    Ok(())
}

/// Makes material names unique: a repeated name gets `.1`, `.2`, ….
fn unique_names(materials: &mut [Material]) {
    let mut seen = std::collections::HashSet::new();
    for m in materials {
        if !seen.contains(&m.name) {
            seen.insert(m.name.clone());
            continue;
        }
        let name = (1..).map(|k| format!("{}.{k}", m.name)).find(|n| !seen.contains(n)).unwrap_or_default();
        seen.insert(name.clone());
        m.name = name;
    }
}

/// Which materials the scene file's `exclude_materials` leaves out.
fn excluded(materials: &[Material], opts: &Options, path: &Path) -> Result<Vec<bool>, SceneError> {
    let mut excluded = vec![false; materials.len()];
    for name in opts.exclude {
        let Some(k) = materials.iter().position(|m| &m.name == name) else {
            let msg = format!("'{name}' is not a material of '{}'", path.display());
            return Err(SceneError::field(opts.file, "exclude_materials", &msg));
        };
        excluded[k] = true;
    }
    Ok(excluded)
}

/// The nodes of the default scene (or else the first) depth-first in node order,
/// each with its world matrix (`root` × … × parent × local). A node met twice (a
/// cycle, or a child of two parents) is an error.
fn walk<'d>(cx: &Ctx<'d>, root: Mat4) -> Result<Vec<(::gltf::Node<'d>, Mat4)>, SceneError> {
    let Some(scene) = cx.doc.default_scene().or_else(|| cx.doc.scenes().next()) else { return Ok(Vec::new()) };
    let mut seen = vec![false; cx.doc.as_json().nodes.len()];
    let mut stack: Vec<_> = scene.nodes().map(|n| (n, root)).collect();
    stack.reverse();
    let mut out = Vec::new();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            let msg = format!("{} is reached twice: the node hierarchy must be a tree", node_label(&node));
            return Err(SceneError::file(cx.path, msg));
        }
        let world = parent * local(cx, &node)?;
        if !world.is_finite() {
            return Err(SceneError::file(cx.path, format!("{}: its world matrix is not finite", node_label(&node))));
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
        out.push((node, world));
    }
    Ok(out)
}

/// A node's local matrix: `matrix` (affine: its last row 0, 0, 0, 1), or
/// translation × rotation × scale (the quaternion normalised).
fn local(cx: &Ctx, node: &::gltf::Node) -> Result<Mat4, SceneError> {
    let err = |m: &str| SceneError::file(cx.path, format!("{}: {m}", node_label(node)));
    let m = match node.transform() {
        Transform::Matrix { matrix } => {
            let m = Mat4::from_cols_array_2d(&matrix);
            if !m.row(3).abs_diff_eq(Vec4::W, 1e-6) {
                return Err(err("matrix is not affine (its last row must be 0, 0, 0, 1)"));
            }
            m
        }
        Transform::Decomposed { translation, rotation, scale } => {
            let q = Quat::from_array(rotation);
            if !(q.length() > 0.0) || !q.is_finite() {
                return Err(err(&format!("rotation {rotation:?} is not a unit quaternion")));
            }
            Mat4::from_scale_rotation_translation(Vec3::from(scale), q.normalize(), Vec3::from(translation))
        }
    };
    if !m.is_finite() {
        return Err(err("its transform is not finite"));
    }
    Ok(m)
}

/// The instanced triangles of every node's mesh (each mesh read once).
fn triangles(
    cx: &Ctx,
    nodes: &[(::gltf::Node, Mat4)],
    material_of: impl Fn(Option<usize>) -> u32 + Copy,
    excluded: &[bool],
    faults: &mut mesh::MeshFaults,
) -> Result<Vec<TriangleInput>, SceneError> {
    let mut meshes: HashMap<usize, Vec<mesh::Primitive>> = HashMap::new();
    let (mut out, mut total) = (Vec::new(), 0usize);
    for (node, world) in nodes {
        let Some(m) = node.mesh() else { continue };
        let prims = match meshes.entry(m.index()) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => e.insert(mesh::read_mesh(cx, &m, material_of, faults)?),
        };
        total += mesh::triangle_count(prims, excluded);
        if total > MAX_TRIANGLES {
            let msg = format!(
                "{}: the meshes instanced up to here give more than {MAX_TRIANGLES} triangles",
                node_label(node)
            );
            return Err(SceneError::file(cx.path, msg));
        }
        mesh::instance(prims, world, excluded, faults, &mut out);
    }
    Ok(out)
}

/// A warning where skins or morph targets are left unapplied.
fn rest_pose_warning(nodes: &[(::gltf::Node, Mat4)]) -> Option<String> {
    let skinned = nodes.iter().filter(|(n, _)| n.skin().is_some()).count();
    let morphed = nodes
        .iter()
        .filter(|(n, _)| n.mesh().is_some_and(|m| m.primitives().any(|p| p.morph_targets().next().is_some())))
        .count();
    (skinned + morphed > 0).then(|| {
        format!(
            "{skinned} skinned and {morphed} morphed mesh instance(s) are shown in their rest pose (skins and morph \
             targets are not applied)"
        )
    })
}

/// The first perspective camera in node order, or the framing view with a note;
/// orthographic cameras are skipped with a warning.
fn find_camera(
    cx: &Ctx,
    nodes: &[(::gltf::Node, Mat4)],
    tris: &[TriangleInput],
    warnings: &mut Vec<String>,
) -> Result<Camera, SceneError> {
    let orthographic = nodes
        .iter()
        .filter(|(n, _)| {
            n.camera().is_some_and(|c| matches!(c.projection(), ::gltf::camera::Projection::Orthographic(_)))
        })
        .count();
    if orthographic > 0 {
        warnings.push(format!("{orthographic} orthographic camera(s) skipped: the renderer has only perspective ones"));
    }
    for (node, world) in nodes {
        if let Some(c) = camera::from_node(cx, node, world)? {
            return Ok(c);
        }
    }
    let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
    for v in tris.iter().flat_map(|t| t.v) {
        (lo, hi) = (lo.min(v), hi.max(v));
    }
    warnings.push("no camera in the file: framing its bounds".into());
    Ok(camera::framing(lo, hi))
}
