//! `KHR_lights_punctual` lights to the engine's punctual lights and delta suns.
//!
//! Owns: the photometric-to-radiometric conversion and each light's placement by
//! its node. glTF gives candela (point, spot) and lux (directional); they are read
//! as Blender's importer (3.4) reads them, at 683 lm/W: a point or spot of I_v cd
//! has radiant intensity I = I_v/683 W/sr (× its linear `color`), a directional
//! light of E_v lx gives irradiance E = E_v/683 W/m². A light points along its
//! node's world −Z; a directional light's sun lies toward world +Z. `range` is
//! ignored (the falloff stays 1/d²). Must not touch: how the lights are sampled.

use super::{Ctx, node_label};
use crate::scene::distant::{Distant, Sun};
use crate::scene::{Punctual, SceneError, SceneLights};
use ::gltf::khr_lights_punctual::Kind;
use glam::{Mat4, Vec3A};
use std::f32::consts::FRAC_PI_2;

/// Lumens per watt: glTF's photometric units to the engine's radiometric ones.
pub const LUMENS_PER_WATT: f32 = 683.0;

/// The light of `node` (placed by `world`), added to `lights`; warnings for a
/// `range` and for a light that gives none.
pub(super) fn add_light(
    cx: &Ctx,
    node: &::gltf::Node,
    world: &Mat4,
    lights: &mut SceneLights,
    warnings: &mut Vec<String>,
) -> Result<(), SceneError> {
    let Some(light) = node.light() else { return Ok(()) };
    let at = format!("{}: {}", node_label(node), super::uri::label("light", light.index(), light.name()));
    let name = light.name().map(str::to_string).unwrap_or_else(|| format!("KHR_lights_punctual[{}]", light.index()));
    let err = |m: String| SceneError::file(cx.path, format!("{at}: {m}"));
    let color = Vec3A::from(light.color());
    let value = light.intensity();
    if !color.is_finite() || color.min_element() < 0.0 {
        return Err(err(format!("color must be three finite numbers ≥ 0, got {:?}", color.to_array())));
    }
    if !(value >= 0.0 && value.is_finite()) {
        return Err(err(format!("intensity must be a finite number ≥ 0, got {value}")));
    }
    if light.range().is_some() {
        warnings.push(format!("{at}: range ignored (the light falls off as 1/d² everywhere)"));
    }
    let amount = color * (value / LUMENS_PER_WATT);
    if amount.max_element() <= 0.0 {
        warnings.push(format!("{at}: gives no light (intensity or color 0): skipped"));
        return Ok(());
    }
    let position = Vec3A::from(world.w_axis.truncate());
    let axis = world.transform_vector3a(-Vec3A::Z);
    if !(axis.length() > 0.0) || !axis.is_finite() || !position.is_finite() {
        return Err(err("its node's world transform gives it no position or direction".into()));
    }
    match light.kind() {
        Kind::Point => lights.punctual.push(Punctual::point(name, position, amount)),
        Kind::Spot { inner_cone_angle: inner, outer_cone_angle: outer } => {
            if !(outer > 0.0 && outer <= FRAC_PI_2) {
                return Err(err(format!("spot.outerConeAngle must be above 0 and at most π/2, got {outer}")));
            }
            if !(inner >= 0.0 && inner <= outer) {
                return Err(err(format!(
                    "spot.innerConeAngle must be from 0 to outerConeAngle ({outer}), got {inner}"
                )));
            }
            lights.punctual.push(Punctual::spot(name, position, axis, amount, inner, outer));
        }
        Kind::Directional => lights.distant.push(Distant::Sun(Sun::new(-axis, 0.0, amount))),
    }
    Ok(())
}
