//! The window's file dialogs (through the XDG desktop portal on Linux): each runs
//! on its own thread so the window keeps drawing, and hands back what was picked.
//!
//! Owns: what a dialog picks ([`Pick`]), its filters and default names, and the
//! channel its results come back on. Must not touch: what is done with a pick;
//! the window reads the results ([`Dialogs::poll`]).

use eframe::egui;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender};

/// What a dialog picked.
pub enum DialogResult {
    Scene(PathBuf),
    Reference(PathBuf),
    LoadCache(PathBuf),
    SaveCache(PathBuf),
    SaveCamera(PathBuf),
}

/// What a file dialog picks.
#[derive(Clone, Copy)]
pub enum Pick {
    Scene,
    SceneFolder,
    Reference,
    LoadCache,
    SaveCache,
    SaveCamera,
}

pub struct Dialogs {
    tx: Sender<DialogResult>,
    rx: Receiver<DialogResult>,
}

impl Dialogs {
    pub fn new() -> Self {
        let (tx, rx) = std::sync::mpsc::channel();
        Self { tx, rx }
    }

    /// Opens a dialog; its pick wakes the window and comes back through
    /// [`Dialogs::poll`].
    pub fn open(&self, ctx: &egui::Context, pick: Pick) {
        let tx = self.tx.clone();
        let ctx = ctx.clone();
        let _ = std::thread::Builder::new().name("dialog".into()).spawn(move || {
            let d = rfd::FileDialog::new();
            let cache = |d: rfd::FileDialog| d.add_filter("icpreview cache", &["icc"]);
            let picked = match pick {
                Pick::Reference => d.add_filter("image", &["exr", "hdr"]).pick_file().map(DialogResult::Reference),
                Pick::SceneFolder => d.pick_folder().map(DialogResult::Scene),
                Pick::Scene => {
                    d.add_filter("scene", &["toml", "obj", "gltf", "glb"]).pick_file().map(DialogResult::Scene)
                }
                Pick::LoadCache => cache(d).pick_file().map(DialogResult::LoadCache),
                Pick::SaveCache => cache(d).set_file_name("cache.icc").save_file().map(DialogResult::SaveCache),
                Pick::SaveCamera => d
                    .add_filter("camera", &["json"])
                    .set_file_name("camera.json")
                    .save_file()
                    .map(DialogResult::SaveCamera),
            };
            if let Some(p) = picked {
                let _ = tx.send(p);
                ctx.request_repaint();
            }
        });
    }

    /// The next pick made, if any.
    pub fn poll(&self) -> Option<DialogResult> {
        self.rx.try_recv().ok()
    }
}
