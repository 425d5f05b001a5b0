//! The window's timing: the intervals between its frames, the CPU time of its
//! `ui` calls and of its last texture update, and the two instants the first
//! image's latency is measured from (the window opening, the render thread
//! starting).
//!
//! Owns: those measurements and their summaries (the panel's mean frame time, the
//! automated check's idle-frame figures). Must not touch: what is drawn; the
//! automated check prints the latencies ([`super::automation`]).

use std::collections::VecDeque;
use std::time::Instant;

/// Frame and `ui` times kept (the most recent).
const KEPT: usize = 120;

pub struct Timing {
    /// Recent intervals between frames (seconds).
    frame_times: VecDeque<f32>,
    /// CPU time of the last `ui` calls (seconds), without the GPU's drawing.
    ui_times: VecDeque<f32>,
    /// CPU time of the last texture update: the layer's colouring and the upload.
    pub texture_seconds: f32,
    /// When the window opened, until the first full image is on screen.
    opened: Option<Instant>,
    /// When the render thread started, before the window opened.
    render_started: Instant,
}

/// The frames painted while the job was idle, summarised in milliseconds.
pub struct Idle {
    pub frames: usize,
    pub frame_ms: f32,
    pub median_ms: f32,
    /// The mean CPU time of those frames' `ui` calls.
    pub ui_ms: f32,
}

/// Appends `v`, dropping the oldest value beyond [`KEPT`].
fn push(times: &mut VecDeque<f32>, v: f32) {
    if times.len() == KEPT {
        times.pop_front();
    }
    times.push_back(v);
}

impl Timing {
    /// The window opens now; the render thread started at `render_started`.
    pub fn new(render_started: Instant) -> Self {
        Self {
            frame_times: VecDeque::new(),
            ui_times: VecDeque::new(),
            texture_seconds: 0.0,
            opened: Some(Instant::now()),
            render_started,
        }
    }

    /// Notes the interval since the previous frame (egui's `unstable_dt`).
    pub fn frame(&mut self, dt: f32) {
        if dt.is_finite() && dt > 0.0 {
            push(&mut self.frame_times, dt);
        }
    }

    /// Notes the CPU time of a `ui` call that began at `started`.
    pub fn ui_done(&mut self, started: Instant) {
        push(&mut self.ui_times, started.elapsed().as_secs_f32());
    }

    /// Mean interval between recent frames, seconds.
    pub fn mean_frame_time(&self) -> f32 {
        self.frame_times.iter().sum::<f32>() / self.frame_times.len().max(1) as f32
    }

    /// The last `n` frames: mean and median interval, mean `ui` time.
    pub fn idle(&self, n: usize) -> Idle {
        let idle: Vec<f32> = self.frame_times.iter().rev().take(n).copied().collect();
        let frame_ms = 1e3 * idle.iter().sum::<f32>() / idle.len().max(1) as f32;
        let median_ms = {
            let mut v = idle.clone();
            v.sort_by(f32::total_cmp);
            1e3 * v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        let ui_ms = 1e3 * self.ui_times.iter().rev().take(idle.len()).sum::<f32>() / idle.len().max(1) as f32;
        Idle { frames: idle.len(), frame_ms, median_ms, ui_ms }
    }

    /// When the window opened and when the render thread started, once: for the
    /// first full image's latency.
    pub fn take_opened(&mut self) -> Option<(Instant, Instant)> {
        self.opened.take().map(|t| (t, self.render_started))
    }
}
