//! What the window saves on request: a snapshot of the shown frame (Ctrl+S, the
//! Snapshot button), written on a background thread, with the window's capture of
//! the image area as its `view.png`; and the view's camera as a camera file.
//!
//! Owns: the snapshots' parent folder (`--snapshot-dir`), the channel the
//! background writer reports on, and the messages that say how a save went. Must
//! not touch: the files' contents ([`super::snapshot`] writes them).

use super::snapshot;
use super::{Message, Prefs};
use eframe::egui;
use icpreview::render::Image;
use icpreview::render::session::Frame;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender};

/// What a background snapshot writer reports: its folder, or why it failed.
type Written = std::result::Result<String, String>;

pub struct Saving {
    /// The snapshots' parent folder.
    dir: PathBuf,
    tx: Sender<Written>,
    rx: Receiver<Written>,
}

impl Saving {
    pub fn new(dir: PathBuf) -> Self {
        let (tx, rx) = std::sync::mpsc::channel();
        Self { dir, tx, rx }
    }

    /// The snapshots' parent folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Starts writing a snapshot of `frame` as displayed into a new folder, and
    /// asks for the window's capture of `image_rect` for its `view.png`; returns
    /// the message to show (the writer's own comes through [`Saving::poll`]).
    pub fn snapshot(
        &self,
        ctx: &egui::Context,
        frame: Option<Arc<Frame>>,
        prefs: &Prefs,
        reference: Option<&Image>,
        image_rect: Option<egui::Rect>,
    ) -> Message {
        let Some(frame) = frame else {
            return ("nothing to save yet".into(), true);
        };
        let dir = match snapshot::create(&self.dir) {
            Ok(d) => d,
            Err(e) => return (format!("snapshot failed: {e:#}"), true),
        };
        let parameters = snapshot::parameters(&frame, prefs.exposure, prefs.srgb);
        let (exposure, srgb) = (prefs.exposure, prefs.srgb);
        let tx = self.tx.clone();
        let files_dir = dir.clone();
        let reference = reference.cloned();
        let spawned = std::thread::Builder::new().name("snapshot".into()).spawn(move || {
            let snap = snapshot::Snapshot {
                image: &frame.image,
                records: &frame.records,
                lookups: &frame.lookups,
                reference: reference.as_ref(),
                estimate: frame.estimate_map.as_deref(),
                exposure,
                srgb,
                parameters,
                stats: frame.stats.clone(),
            };
            let r = snapshot::write_into(&files_dir, &snap)
                .map(|_| files_dir.display().to_string())
                .map_err(|e| format!("{e:#}"));
            let _ = tx.send(r);
        });
        if let Err(e) = spawned {
            return (format!("cannot start the snapshot: {e}"), true);
        }
        // The view as seen (overlay included) from the window's capture.
        if let Some(rect) = image_rect {
            let px = snapshot::image_rect_px(rect, ctx.pixels_per_point());
            let tx = self.tx.clone();
            ctx.request_screenshot(move |img| {
                if let Err(e) = snapshot::write_capture(&dir.join("view.png"), &img, px) {
                    let _ = tx.send(Err(format!("{e:#}")));
                }
            });
        }
        ("saving snapshot…".into(), false)
    }

    /// What a background snapshot writer reported, if it did.
    pub fn poll(&self) -> Option<Message> {
        self.rx.try_recv().ok().map(|r| match r {
            Ok(dir) => (format!("snapshot saved in {dir}"), false),
            Err(e) => (format!("snapshot failed: {e}"), true),
        })
    }
}

/// Writes the view's camera as a camera file (atomically); returns the message
/// to show.
pub fn save_camera(frame: &Frame, path: &Path) -> Message {
    match icpreview::output::write_atomic(path, frame.camera.to_json().as_bytes()) {
        Ok(()) => (format!("camera saved to {}", path.display()), false),
        Err(e) => (format!("camera not saved: {e}"), true),
    }
}
