//! glTF cameras to the engine's pinhole camera: the first perspective camera met
//! walking the default scene's nodes depth-first in node order, or, where there is
//! none, a view that frames the scene's bounds.
//!
//! Owns: a camera's placement by its node (eye at the node's world origin, looking
//! along its world −Z with its world +Y up), `yfov` to degrees and the image size
//! ([`HEIGHT`] rows, `aspectRatio` giving the width, 4:3 without one). Must not
//! touch: the node walk (the caller hands each camera node over in order).

use super::{Ctx, node_label};
use crate::scene::{Camera, SceneError};
use ::gltf::camera::Projection;
use glam::{Mat4, Vec3A};

/// Image height of a glTF camera, pixels (a preview size: `--camera` or the scene
/// file's `[camera]` give another).
pub const HEIGHT: u32 = 300;
/// Image width where the camera gives no `aspectRatio`.
pub const WIDTH: u32 = 400;
/// The framing view's vertical field of view, degrees.
pub const FRAMING_VFOV_DEG: f32 = 45.0;

/// The camera of `node` placed by `world`; `None` for an orthographic one (the
/// engine has none).
pub(super) fn from_node(cx: &Ctx, node: &::gltf::Node, world: &Mat4) -> Result<Option<Camera>, SceneError> {
    let Some(cam) = node.camera() else { return Ok(None) };
    let Projection::Perspective(p) = cam.projection() else { return Ok(None) };
    let at = format!("{}: {}", node_label(node), super::uri::label("camera", cam.index(), cam.name()));
    let err = |m: String| SceneError::file(cx.path, format!("{at}: {m}"));
    let vfov_deg = p.yfov().to_degrees();
    if !(vfov_deg > 0.0 && vfov_deg < 180.0) {
        return Err(err(format!("yfov must be between 0 and π radians, got {}", p.yfov())));
    }
    let width = match p.aspect_ratio() {
        Some(a) if a > 0.0 && a.is_finite() => {
            (HEIGHT as f32 * a).round().clamp(1.0, crate::scene::camera::MAX_IMAGE_SIDE as f32) as u32
        }
        Some(a) => return Err(err(format!("aspectRatio must be a finite number above 0, got {a}"))),
        None => WIDTH,
    };
    let eye = Vec3A::from(world.w_axis.truncate());
    let forward = world.transform_vector3a(-Vec3A::Z).normalize_or_zero();
    let up = world.transform_vector3a(Vec3A::Y).normalize_or_zero();
    if !eye.is_finite() || forward == Vec3A::ZERO || !(forward.cross(up).length() > 1e-6) {
        return Err(err(
            "its node's world transform gives no view direction and up (a zero or degenerate scale)".into()
        ));
    }
    Ok(Some(Camera::new(eye, eye + forward, up, vfov_deg, width, HEIGHT)))
}

/// Looks at the centre of the bounds (`lo`, `hi`) from the +Z side along −Z, far
/// enough that their bounding sphere fits the [`FRAMING_VFOV_DEG`] view, at
/// [`WIDTH`] × [`HEIGHT`].
pub(super) fn framing(lo: Vec3A, hi: Vec3A) -> Camera {
    let (centre, radius) =
        if lo.cmple(hi).all() { (0.5 * (lo + hi), 0.5 * (hi - lo).length()) } else { (Vec3A::ZERO, 1.0) };
    let radius = if radius > 0.0 && radius.is_finite() { radius } else { 1.0 };
    let distance = radius / (0.5 * FRAMING_VFOV_DEG).to_radians().sin();
    let eye = centre + Vec3A::Z * distance;
    Camera::new(eye, centre, Vec3A::Y, FRAMING_VFOV_DEG, WIDTH, HEIGHT)
}
