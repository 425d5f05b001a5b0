//! Camera navigation in the window: orbit about the camera's target (drag), pan
//! (middle or shift drag), dolly (ctrl + wheel), fly (WASD, Q down, E up) and reset
//! (Home). Owns the moves (pure functions of a [`Camera`], unit-tested) and the
//! mapping from input to moves, and the camera the window last asked for
//! ([`Navigation`]); the moved camera goes to the render thread, which keeps every
//! record (`Control::SetCamera`).

use super::channel::{Channel, When};
use eframe::egui;
use glam::{Quat, Vec3A};
use icpreview::render::session::{Control, Frame};
use icpreview::scene::Camera;
use std::time::Instant;

/// Radians of orbit per point dragged.
const ORBIT_PER_POINT: f32 = 0.006;
/// Fly speed: this fraction of the eye's distance to its target per second.
const FLY_PER_SECOND: f32 = 0.6;
/// The orbit keeps the view this far (radians) from straight along `up`.
const POLE_MARGIN: f32 = 0.05;

/// The camera's orthonormal frame: (forward, right, up′).
fn frame(c: &Camera) -> (Vec3A, Vec3A, Vec3A) {
    let f = c.forward();
    let r = f.cross(c.up).normalize();
    (f, r, r.cross(f))
}

fn rebuilt(c: &Camera, eye: Vec3A, target: Vec3A) -> Camera {
    Camera::new(eye, target, c.up, c.vfov_deg, c.width, c.height)
}

/// Orbits the eye about the target: `yaw` about the camera's `up`, then `pitch`
/// about its right axis (positive: the eye rises), the pitch limited short of the
/// poles so `up` stays a valid up vector. The target and distance are kept.
pub fn orbit(c: &Camera, yaw: f32, pitch: f32) -> Camera {
    let up = c.up.normalize();
    let offset = c.eye - c.target;
    let dist = offset.length();
    let yawed = Quat::from_axis_angle(up.into(), yaw) * glam::Vec3::from(offset);
    let yawed = Vec3A::from(yawed);
    // The angle from up now, and the pitch that keeps it within the margins.
    let polar = (yawed.dot(up) / dist).clamp(-1.0, 1.0).acos();
    let pitch = pitch.clamp(polar - (std::f32::consts::PI - POLE_MARGIN), polar - POLE_MARGIN);
    let right = up.cross(yawed).normalize_or(frame(c).1);
    let pitched = Vec3A::from(Quat::from_axis_angle(right.into(), -pitch) * glam::Vec3::from(yawed));
    rebuilt(c, c.target + pitched, c.target)
}

/// Moves eye and target together across the view by (`dx`, `dy`) image pixels
/// measured at the target's distance (the scene under the cursor follows it there).
pub fn pan(c: &Camera, dx: f32, dy: f32) -> Camera {
    let (_, r, u) = frame(c);
    let s = c.pixel_size_at((c.target - c.eye).dot(c.forward()));
    let shift = -dx * s * r + dy * s * u;
    rebuilt(c, c.eye + shift, c.target + shift)
}

/// Moves the eye towards the target, the distance scaled by e^(−amount); the eye
/// never reaches the target.
pub fn dolly(c: &Camera, amount: f32) -> Camera {
    let offset = c.eye - c.target;
    let scaled = offset * (-amount).exp();
    let min = 1e-4 * offset.length().max(1e-6);
    let eye = c.target + scaled.normalize_or(offset.normalize()) * scaled.length().max(min);
    rebuilt(c, eye, c.target)
}

/// Flies eye and target together by `step` (right, up, forward) in units of the
/// eye's distance to its target.
pub fn fly(c: &Camera, step: Vec3A) -> Camera {
    let (f, r, u) = frame(c);
    let d = (c.target - c.eye).length();
    let shift = d * (step.x * r + step.y * u + step.z * f);
    rebuilt(c, c.eye + shift, c.target + shift)
}

/// The camera the window last asked for: moves build on it until the published
/// frames catch up with it.
#[derive(Default)]
pub struct Navigation {
    camera: Option<Camera>,
    /// When the last move was asked for.
    last_move: Option<Instant>,
}

impl Navigation {
    /// Applies this frame's navigation input over the image area (shown at `zoom`
    /// points per image pixel) to the camera the window last asked for, and sends
    /// the moved camera to the render thread.
    pub fn input(&mut self, ui: &egui::Ui, response: &egui::Response, frame: &Frame, zoom: f32, channel: &Channel) {
        let base = self.camera.clone().unwrap_or_else(|| frame.camera.clone());
        let mut cam = base.clone();
        let (shift, dt) = ui.input(|i| (i.modifiers.shift, i.stable_dt.min(0.1)));
        let delta = response.drag_delta();
        if delta != egui::Vec2::ZERO {
            let panning = response.dragged_by(egui::PointerButton::Middle)
                || (shift && response.dragged_by(egui::PointerButton::Primary));
            if panning {
                cam = pan(&cam, delta.x / zoom, delta.y / zoom);
            } else if response.dragged_by(egui::PointerButton::Primary) {
                cam = orbit(&cam, -delta.x * ORBIT_PER_POINT, delta.y * ORBIT_PER_POINT);
            }
        }
        if response.hovered() {
            let (ctrl, zoom) = ui.input(|i| (i.modifiers.command, i.zoom_delta()));
            if ctrl && (zoom - 1.0).abs() > 1e-4 {
                cam = dolly(&cam, zoom.ln());
            }
        }
        if !ui.ctx().egui_wants_keyboard_input() {
            let keys = ui.input(|i| {
                let k = |key| if i.key_down(key) && !i.modifiers.command { 1.0 } else { 0.0 };
                Vec3A::new(
                    k(egui::Key::D) - k(egui::Key::A),
                    k(egui::Key::E) - k(egui::Key::Q),
                    k(egui::Key::W) - k(egui::Key::S),
                )
            });
            if keys != Vec3A::ZERO {
                cam = fly(&cam, keys * FLY_PER_SECOND * dt);
                ui.ctx().request_repaint();
            }
            if ui.input(|i| i.key_pressed(egui::Key::Home)) {
                cam = frame.home_camera.clone();
            }
        }
        if cam != base {
            self.move_camera(cam, channel);
        }
    }

    /// Asks the render thread for a view from `cam`. The running step is
    /// interrupted only at the start of a move; later moves of the same gesture wait
    /// for the step in progress (the thread applies the newest), so the view keeps
    /// updating while the camera moves.
    pub fn move_camera(&mut self, cam: Camera, channel: &Channel) {
        let quiet = self.last_move.is_none_or(|t| t.elapsed().as_secs_f32() > 0.25);
        self.camera = Some(cam.clone());
        self.last_move = Some(Instant::now());
        channel.send(Control::SetCamera(cam), if quiet { When::Now } else { When::AfterStep });
    }

    /// Forgets the camera asked for once the frames have caught up with the moves
    /// (or a move was not applied).
    pub fn catch_up(&mut self, frame: &Frame) {
        if self.camera.as_ref().is_some_and(|c| *c == frame.camera)
            || self.last_move.is_some_and(|t| t.elapsed().as_secs_f32() > 1.0)
        {
            self.camera = None;
        }
    }

    /// Forgets the camera asked for (a new scene has its own).
    pub fn clear(&mut self) {
        self.camera = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn cam() -> Camera {
        Camera::new(Vec3A::new(0.0, 0.0, 3.9), Vec3A::ZERO, Vec3A::Y, 39.3, 256, 256)
    }

    fn close(a: Vec3A, b: Vec3A) -> bool {
        (a - b).length() < 1e-4
    }

    #[test]
    fn orbit_keeps_the_target_and_distance_and_stops_short_of_the_pole() {
        let c = cam();
        let o = orbit(&c, std::f32::consts::FRAC_PI_2, 0.0);
        assert!(close(o.target, c.target));
        assert!((o.eye.length() - 3.9).abs() < 1e-4);
        // A quarter turn about +y takes the eye from +z to +x (counter-clockwise seen from above).
        assert!(close(o.eye, Vec3A::new(3.9, 0.0, 0.0)), "{}", o.eye);
        let up = orbit(&c, 0.0, 0.3);
        assert!(up.eye.y > 0.0 && (up.eye.length() - 3.9).abs() < 1e-4, "positive pitch raises the eye");
        let top = orbit(&c, 0.0, 10.0);
        let polar = (top.eye.normalize().dot(Vec3A::Y)).acos();
        assert!((polar - POLE_MARGIN).abs() < 1e-3, "clamped at the margin: {polar}");
        assert!(top.forward().is_finite());
    }

    #[test]
    fn pan_moves_the_target_point_by_the_pixels_dragged() {
        let c = cam();
        let p = pan(&c, 10.0, -4.0);
        // The old target now projects 10 px right and 4 px up of the centre... seen
        // from the new camera it moved with the drag: the scene follows the cursor.
        let q = p.project(c.target).unwrap();
        assert!((q - Vec2::new(138.0, 124.0)).length() < 1e-2, "{q}");
        assert!(close(p.forward(), c.forward()));
    }

    #[test]
    fn dolly_and_fly() {
        let c = cam();
        let d = dolly(&c, 2f32.ln());
        assert!(close(d.eye, Vec3A::new(0.0, 0.0, 1.95)));
        assert!(dolly(&c, 1e3).eye.z > 0.0, "never reaches the target");
        let back = dolly(&c, -(2f32.ln()));
        assert!(close(back.eye, Vec3A::new(0.0, 0.0, 7.8)));
        let f = fly(&c, Vec3A::new(0.0, 0.0, 0.5));
        assert!(close(f.eye, Vec3A::new(0.0, 0.0, 1.95)) && close(f.target, Vec3A::new(0.0, 0.0, -1.95)));
        let s = fly(&c, Vec3A::new(1.0, 0.0, 0.0));
        assert!(close(s.eye - c.eye, Vec3A::new(3.9, 0.0, 0.0)), "D moves right (+x here)");
    }
}
