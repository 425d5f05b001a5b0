//! The window's channel to the session on the render thread
//! ([`icpreview::render::session`]).
//!
//! Owns: the sender of [`Control`]s and the one function every control goes
//! through ([`Channel::send`], which also interrupts the running step when asked),
//! the state the render thread shares (its newest frame, error, progress, what it
//! is loading, its notice), the frame the window shows, whether the job is paused,
//! and the command line's settings flags applied to every scene opened. Must not
//! touch: the window's drawing; it only carries messages and published state.

use icpreview::render::progress::ProgressSnapshot;
use icpreview::render::session::{Control, Frame, SceneSource, Shared, lock};
use icpreview::settings::{Overrides, RenderSettings};
use std::sync::Arc;
use std::sync::mpsc::Sender;

/// When a control is to take effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum When {
    /// Soon: the running step is interrupted (it returns early and the job applies
    /// its pending messages next).
    Now,
    /// After the step in progress (the job reads its messages between steps).
    AfterStep,
}

pub struct Channel {
    shared: Arc<Shared>,
    tx: Sender<Control>,
    /// The command line's settings flags, applied to every scene opened.
    overrides: Overrides,
    /// The newest published frame the window has taken.
    frame: Option<Arc<Frame>>,
    paused: bool,
}

impl Channel {
    pub fn new(shared: Arc<Shared>, tx: Sender<Control>, overrides: Overrides) -> Self {
        Self { shared, tx, overrides, frame: None, paused: false }
    }

    /// Sends a control to the render thread; with [`When::Now`], interrupts the
    /// running step so it is applied soon. Every control the window sends goes
    /// through here.
    pub fn send(&self, control: Control, when: When) {
        let _ = self.tx.send(control);
        if when == When::Now {
            self.shared.interrupt();
        }
    }

    /// Opens a scene with the command line's settings flags; the window shows no
    /// frame until the new scene publishes one.
    pub fn open(&mut self, source: SceneSource) {
        self.frame = None;
        self.send(Control::Open(source, self.overrides.clone()), When::Now);
    }

    /// Sends edited settings to the job (it keeps what they leave valid), unless
    /// they are the shown frame's.
    pub fn send_settings(&self, s: RenderSettings) {
        if self.frame.as_ref().is_none_or(|f| f.settings != s) {
            self.send(Control::Settings(s), When::Now);
        }
    }

    /// Pauses or resumes the job; pausing interrupts the running step.
    pub fn toggle_pause(&mut self) {
        self.paused = !self.paused;
        let when = if self.paused { When::Now } else { When::AfterStep };
        self.send(Control::Pause(self.paused), when);
    }

    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Takes the newest published frame (none while a scene loads); returns the
    /// frame the window shows.
    pub fn sync(&mut self) -> Option<Arc<Frame>> {
        if let Some(f) = lock(&self.shared.frame).clone() {
            self.frame = Some(f);
        } else if lock(&self.shared.loading).is_some() {
            self.frame = None;
        }
        self.frame.clone()
    }

    /// The frame the window shows.
    pub fn frame(&self) -> Option<&Arc<Frame>> {
        self.frame.as_ref()
    }

    /// The error that stopped the last job or scene load.
    pub fn error(&self) -> Option<String> {
        lock(&self.shared.error).clone()
    }

    /// The scene being loaded, if one is.
    pub fn loading(&self) -> Option<String> {
        lock(&self.shared.loading).clone()
    }

    /// The last cache file saved or loaded.
    pub fn notice(&self) -> Option<String> {
        lock(&self.shared.notice).clone()
    }

    /// The running step's progress.
    pub fn progress(&self) -> Option<ProgressSnapshot> {
        self.shared.progress()
    }
}
