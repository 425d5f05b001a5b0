//! Where the progressive job is, readable from other threads while a step runs:
//! the stage (photons, prepass level, final pass) and how much of it is done.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Where the job is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The first look: one path-traced sample per pixel, shown while the photon pass
    /// and the prepass run (the window's jobs only).
    Glance,
    Photons,
    /// Prepass level (index into [`PREPASS_SPACINGS`]).
    Prepass(u8),
    /// Final pass number (0-based).
    Final(u32),
    Done,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Glance => "first look",
            Stage::Photons => "photons",
            Stage::Prepass(_) => "prepass",
            Stage::Final(_) => "final",
            Stage::Done => "done",
        }
    }
}

/// Progress readable from other threads while a step runs.
#[derive(Debug, Default)]
pub struct Progress {
    stage: Mutex<(String, u32)>,
    done: AtomicU64,
    total: AtomicU64,
}

/// A copy of [`Progress`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ProgressSnapshot {
    /// "photons", "prepass", "final" or "done".
    pub stage: String,
    /// The prepass level or final pass number.
    pub level_or_pass: u32,
    pub done: u64,
    pub total: u64,
}

impl ProgressSnapshot {
    /// Fraction of the current stage done, in [0, 1].
    pub fn fraction(&self) -> f32 {
        if self.total == 0 { 0.0 } else { (self.done as f64 / self.total as f64).clamp(0.0, 1.0) as f32 }
    }
}

impl Progress {
    pub(super) fn set(&self, stage: Stage, total: u64) {
        let n = match stage {
            Stage::Prepass(l) => l as u32,
            Stage::Final(p) => p,
            _ => 0,
        };
        *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = (stage.name().to_string(), n);
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// Sets the work done in the current stage (a pass that reports totals).
    pub(super) fn set_done(&self, n: u64) {
        self.done.store(n, Ordering::Relaxed);
    }

    pub(super) fn add(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }

    pub fn snapshot(&self) -> ProgressSnapshot {
        let (stage, n) = self.stage.lock().unwrap_or_else(|e| e.into_inner()).clone();
        ProgressSnapshot {
            stage,
            level_or_pass: n,
            done: self.done.load(Ordering::Relaxed),
            total: self.total.load(Ordering::Relaxed),
        }
    }
}
