//! The automated window check of `view --screenshot` (what `tests/window.rs`
//! runs): drives the job through `--exit-after-passes` passes, optionally moves the
//! camera (`--then-camera`) or K (`--then-k`) and renders the passes again,
//! captures the window and writes the screenshot, the displayed image and records
//! and a snapshot, then exits with a code that says how it went.
//!
//! Owns: the check's command-line flags ([`AutomationArgs`]), its progress
//! ([`Automation`]) and its latency log (when the first image and the image of a K
//! change reached the screen, and the idle frame time printed at exit). Must not
//! touch: the window's state; it reads the parts the window hands it
//! ([`Window`]) and sends its changes through the channel.

use super::Prefs;
use super::channel::{Channel, When};
use super::snapshot;
use super::textures::Textures;
use super::timing::Timing;
use anyhow::Result;
use eframe::egui;
use icpreview::render::Image;
use icpreview::render::session::{Control, Frame, lock};
use icpreview::scene::Camera;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The flags of the automated check (part of `icpreview view`).
#[derive(clap::Args, Debug, Default)]
pub struct AutomationArgs {
    /// Automated check: capture the window to this PNG once `--exit-after-passes`
    /// passes are done, then exit (0 on success, 2 when the job or scene failed —
    /// the error is in the window and on stderr).
    #[arg(long, requires = "exit_after_passes")]
    pub screenshot: Option<PathBuf>,
    /// Passes to render before the screenshot: job steps after the photon pass
    /// (prepass levels 16 px … 1 px, then final passes).
    #[arg(long)]
    pub exit_after_passes: Option<u32>,
    /// With `--screenshot`: also write the displayed linear image (EXR) and, beside
    /// it with the extension `.json`, where it lies in the screenshot.
    #[arg(long, requires = "screenshot")]
    pub dump_image: Option<PathBuf>,
    /// With `--screenshot`: once the passes are done, move to this camera file as
    /// the window does (every record is kept, only the new view's holes get
    /// records), then render `--exit-after-passes` passes again before capturing.
    #[arg(long, requires = "screenshot")]
    pub then_camera: Option<PathBuf>,
    /// With `--screenshot`: also write the displayed records (CSV).
    #[arg(long, requires = "screenshot")]
    pub dump_records: Option<PathBuf>,
    /// With `--screenshot`: once the passes are done, move K to this value as the
    /// window's slider does (the job keeps its records and re-interpolates), then
    /// render `--exit-after-passes` passes again before capturing.
    #[arg(long, requires = "screenshot")]
    pub then_k: Option<f32>,
    /// With `--screenshot`: also save a snapshot (as the button does) before exiting
    /// and print its folder on stdout.
    #[arg(long, requires = "screenshot")]
    pub save_snapshot: bool,
}

impl AutomationArgs {
    /// Whether the automated check runs (`--screenshot`).
    pub fn enabled(&self) -> bool {
        self.screenshot.is_some()
    }

    /// `--then-k` is a K the slider could set: in the range of the settings table's
    /// `ic.k`.
    pub fn check_then_k(&self) -> Result<()> {
        use icpreview::settings::table::{Value, setting};
        if let Some(k) = self.then_k
            && let Some(msg) = setting("ic.k").ty.reject(Value::Real(k.into()))
        {
            anyhow::bail!("--then-k: {msg}");
        }
        Ok(())
    }

    /// `--screenshot` comes with `--exit-after-passes`.
    pub fn check_passes(&self) -> Result<()> {
        if self.screenshot.is_some() && self.exit_after_passes.is_none() {
            anyhow::bail!("--screenshot needs --exit-after-passes");
        }
        Ok(())
    }

    /// The screenshot can be written.
    pub fn check_outputs(&self) -> Result<()> {
        if let Some(p) = &self.screenshot {
            icpreview::output::check_files(&[("--screenshot", p)])?;
        }
        Ok(())
    }
}

/// Exit code of the window when the job or the scene failed in automated mode.
pub const EXIT_JOB_FAILED: i32 = 2;
/// Exit code when the automated check did not finish in time.
pub const EXIT_TIMEOUT: i32 = 3;
/// Frames the automated mode paints with the final state before capturing it.
const IDLE_FRAMES: u32 = 20;
/// Seconds the automated mode waits for its passes before giving up.
const AUTOMATION_TIMEOUT_S: f64 = 600.0;
/// Frames that draw the last pass's image before `--then-k` or `--then-camera`
/// changes it.
const SETTLE_FRAMES: u32 = 2;

/// An image whose time on screen the automated mode logs ([`Automation::log_shown`]).
enum Shown {
    First { opened: Instant, published: Instant, render_started: Instant },
    K { sent: Instant, published: Instant },
}

/// The automated screenshot check's progress.
pub struct Automation {
    passes: u32,
    screenshot: PathBuf,
    dump_image: Option<PathBuf>,
    dump_records: Option<PathBuf>,
    save_snapshot: bool,
    then_k: Option<f32>,
    then_camera: Option<Camera>,
    /// After a change of K: the frames to wait for come after this settings change.
    settings_seq_after: Option<u64>,
    /// When `--then-k` was sent (for the log line of when it shows).
    k_sent: Option<Instant>,
    /// Images this frame set as the texture whose latency is to be logged.
    pending: Vec<Shown>,
    /// Frames painted with the final frame's texture.
    shown: u32,
    requested: bool,
    result: Arc<Mutex<Option<Result<(), String>>>>,
    started: Instant,
    /// The process's exit code, set when the check ends.
    exit: Arc<AtomicI32>,
}

/// What the check reads of the window's parts.
pub struct Window<'a> {
    pub channel: &'a Channel,
    pub timing: &'a Timing,
    pub textures: &'a Textures,
    pub image_rect: Option<egui::Rect>,
    pub prefs: &'a Prefs,
    pub reference: Option<&'a Image>,
    pub snapshot_dir: &'a Path,
}

impl Automation {
    /// The check of `args`, if it runs; `then_camera` is the `--then-camera` file's
    /// camera (read before the window opened).
    pub fn new(args: AutomationArgs, then_camera: Option<Camera>, exit: Arc<AtomicI32>) -> Option<Self> {
        let passes = args.exit_after_passes.unwrap_or(1);
        args.screenshot.map(|screenshot| Automation {
            passes,
            screenshot,
            dump_image: args.dump_image,
            dump_records: args.dump_records,
            save_snapshot: args.save_snapshot,
            then_k: args.then_k,
            then_camera,
            settings_seq_after: None,
            k_sent: None,
            pending: Vec::new(),
            shown: 0,
            requested: false,
            result: Arc::new(Mutex::new(None)),
            started: Instant::now(),
            exit,
        })
    }

    /// Whether the frame after this one is to print when this one was presented.
    pub fn log_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    /// A new texture is set from `frame`: the frames painted with the final state
    /// count again from zero, and the first full image (a preview or a final pass)
    /// and the image of a `--then-k` change are noted for the latency log, printed
    /// at the start of the next frame ([`Automation::log_shown`]), once the frame
    /// that drew it has been presented.
    pub fn texture_set(&mut self, frame: &Frame, timing: &mut Timing) {
        self.shown = 0;
        if !frame.has_image {
            return;
        }
        if let Some((opened, render_started)) = timing.take_opened() {
            self.pending.push(Shown::First { opened, published: frame.published, render_started });
        }
        if let (Some(t), Some(seq)) = (self.k_sent, self.settings_seq_after)
            && frame.settings_seq > seq
        {
            self.pending.push(Shown::K { sent: t, published: frame.published });
            self.k_sent = None;
        }
    }

    /// Prints the latencies of the images the last frame drew. Each line also says
    /// when the render thread published that image: the rest is the window's (the
    /// frame that uploads, draws and presents it).
    pub fn log_shown(&mut self) {
        for shown in self.pending.drain(..) {
            match shown {
                Shown::First { opened, published, render_started: r } => eprintln!(
                    "first image after {:.2} s (published after {:.2} s); the window opened {:.2} s and the image was published {:.2} s after the render thread started",
                    opened.elapsed().as_secs_f64(),
                    // The render thread starts first: an image may be published
                    // before the window opens (then "published after 0.00 s").
                    published.saturating_duration_since(opened).as_secs_f64(),
                    opened.saturating_duration_since(r).as_secs_f64(),
                    published.saturating_duration_since(r).as_secs_f64()
                ),
                Shown::K { sent, published } => eprintln!(
                    "K change on screen after {:.0} ms (published after {:.0} ms)",
                    1e3 * sent.elapsed().as_secs_f64(),
                    1e3 * published.saturating_duration_since(sent).as_secs_f64()
                ),
            }
        }
    }

    /// One frame of the check: ends it once the capture is written or the time is
    /// up, waits for the passes, makes the `--then-…` change, and once the final
    /// state has been painted a while, writes the dumps and asks for the capture.
    pub fn step(&mut self, ctx: &egui::Context, w: &Window<'_>) {
        let error = w.channel.error();
        if let Some(r) = lock(&self.result).take() {
            self.finish(ctx, w, &r, error.as_deref());
            return;
        }
        if self.requested {
            // The capture arrives with a later frame.
            ctx.request_repaint();
            return;
        }
        if self.started.elapsed().as_secs_f64() > AUTOMATION_TIMEOUT_S {
            eprintln!("error: {} passes not done after {AUTOMATION_TIMEOUT_S}s", self.passes);
            self.exit.store(EXIT_TIMEOUT, Ordering::Relaxed);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let frame = w.channel.frame();
        let ready = error.is_some()
            || frame.is_some_and(|f| {
                (f.passes_done >= self.passes || f.finished)
                    && self.settings_seq_after.is_none_or(|s| f.settings_seq > s)
            });
        if !ready {
            // As in interactive use, the render thread's new images wake the window
            // (and a running step's progress bar does, 10 times a second); frames
            // drawn for nothing would take cores from it and lengthen the latencies
            // measured here. The timeout is checked at least 4 times a second.
            ctx.request_repaint_after(std::time::Duration::from_millis(250));
            return;
        }
        if (self.then_camera.is_some() || self.then_k.is_some()) && self.shown < SETTLE_FRAMES {
            // A user's change finds the window settled: the last pass's image (and
            // its records' overlay layer) drawn, the job idle. (A zero delay would
            // make egui draw the frame after the change too, with the old image,
            // on the cores the re-read needs: it repaints twice per such request.)
            self.shown += 1;
            ctx.request_repaint_after(std::time::Duration::from_millis(1));
            return;
        }
        if self.change(w.channel, error.is_none()) {
            // After a camera or K change, as after a slider's release, nothing asks
            // for a frame until the render thread publishes the new image (a frame of
            // the old one would take the cores its re-read needs); the timeout still
            // runs.
            ctx.request_repaint_after(std::time::Duration::from_millis(250));
            return;
        }
        ctx.request_repaint();
        self.shown += 1;
        // The frame's texture has been painted before capturing; the frames painted
        // meanwhile (job idle) give the frame time reported at exit.
        if self.shown < IDLE_FRAMES {
            return;
        }
        self.requested = true;
        self.capture(ctx, w, error.is_none());
    }

    /// Prints how the check went and the idle frames' time, sets the exit code and
    /// closes the window.
    fn finish(&self, ctx: &egui::Context, w: &Window<'_>, r: &Result<(), String>, error: Option<&str>) {
        let code = match (r, error) {
            (Err(e), _) => {
                eprintln!("error: {e}");
                1
            }
            (Ok(()), Some(e)) => {
                eprintln!("error: {e}");
                EXIT_JOB_FAILED
            }
            (Ok(()), None) => 0,
        };
        let idle = w.timing.idle(IDLE_FRAMES as usize - 2);
        let records = w.channel.frame().map_or(0, |f| f.records.len());
        eprintln!(
            "frame time {:.1} ms (median {:.1} ms), building the UI {:.2} ms of it (mean of {} frames, job idle), {records} records; the last new frame's texture ({} layer) took {:.2} ms",
            idle.frame_ms,
            idle.median_ms,
            idle.ui_ms,
            idle.frames,
            w.textures.layer.name(),
            1e3 * w.timing.texture_seconds
        );
        self.exit.store(code, Ordering::Relaxed);
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }

    /// Sends the `--then-camera` move, or else the `--then-k` change, once; true
    /// when one was sent (the passes are then rendered again). After a failure
    /// (`job_ok` false) each is dropped unsent.
    fn change(&mut self, channel: &Channel, job_ok: bool) -> bool {
        if let Some(c) = self.then_camera.take()
            && job_ok
        {
            self.settings_seq_after = channel.frame().map(|f| f.settings_seq);
            self.shown = 0;
            channel.send(Control::SetCamera(c), When::AfterStep);
            return true;
        }
        if let Some(k) = self.then_k.take()
            && job_ok
        {
            self.settings_seq_after = channel.frame().map(|f| f.settings_seq);
            self.shown = 0;
            // As the slider does: the weighting keeps its kind, K changes.
            self.k_sent = Some(Instant::now());
            if let Some(f) = channel.frame() {
                let mut s = f.settings.clone();
                s.ic.weighting = s.ic.weighting.with_k(Some(k));
                channel.send_settings(s);
            }
            return true;
        }
        false
    }

    /// Writes the dumps and the snapshot asked for (unless the job failed), then
    /// asks for the window's capture, which writes the screenshot and the
    /// snapshot's `view.png` and ends the check in a later frame.
    fn capture(&self, ctx: &egui::Context, w: &Window<'_>, job_ok: bool) {
        let mut dumped: Result<(), String> = Ok(());
        let mut snapshot_dir = None;
        if let Some(frame) = w.channel.frame()
            && job_ok
        {
            (dumped, snapshot_dir) = self.dump(ctx, w, frame);
        }
        let out = self.screenshot.clone();
        let result = self.result.clone();
        let ctx2 = ctx.clone();
        let view_px = w.image_rect.map(|r| snapshot::image_rect_px(r, ctx.pixels_per_point()));
        ctx.request_screenshot(move |img| {
            let r =
                dumped.and_then(|_| save_color_image(&out, &img).map_err(|e| format!("{e:#}"))).and_then(|_| {
                    match (snapshot_dir, view_px) {
                        (Some(dir), Some(px)) => {
                            snapshot::write_capture(&dir.join("view.png"), &img, px).map_err(|e| format!("{e:#}"))
                        }
                        _ => Ok(()),
                    }
                });
            *lock(&result) = Some(r);
            ctx2.request_repaint();
        });
    }

    /// Writes `--dump-image` (with where it lies in the window), `--dump-records`
    /// and `--save-snapshot`'s folder, stopping at the first failure; returns how
    /// that went and the snapshot's folder.
    fn dump(&self, ctx: &egui::Context, w: &Window<'_>, frame: &Frame) -> (Result<(), String>, Option<PathBuf>) {
        let mut dumped: Result<(), String> = Ok(());
        let mut snapshot_dir = None;
        if let Some(p) = &self.dump_image {
            let ppp = ctx.pixels_per_point();
            let rect = w.image_rect.unwrap_or(egui::Rect::NOTHING);
            let meta = serde_json::json!({
                "rect_px": [rect.min.x * ppp, rect.min.y * ppp, rect.width() * ppp, rect.height() * ppp],
                "pixels_per_point": ppp,
                "exposure": w.prefs.exposure,
                "srgb": w.prefs.srgb,
                "overlay": w.prefs.overlay,
                "layer": w.textures.layer.name(),
                "layer_note": w.textures.layer_note(),
                "passes_done": frame.passes_done,
                "records": frame.records.len(),
                "seq": frame.seq,
                "k": frame.settings.ic.weighting.k(),
                "rebuild": frame.rebuild,
            });
            let json = serde_json::to_vec_pretty(&meta).unwrap_or_default();
            dumped = frame
                .image
                .save(p, 0.0)
                .and_then(|_| icpreview::output::write_atomic(&p.with_extension("json"), &json))
                .map_err(|e| format!("{e:#}"));
        }
        if let Some(p) = &self.dump_records
            && dumped.is_ok()
        {
            dumped = icpreview::irradiance::write_records_csv(p, &frame.records).map_err(|e| format!("{e:#}"));
        }
        if self.save_snapshot && dumped.is_ok() {
            let snap = snapshot::Snapshot {
                image: &frame.image,
                records: &frame.records,
                lookups: &frame.lookups,
                reference: w.reference,
                estimate: frame.estimate_map.as_deref(),
                exposure: w.prefs.exposure,
                srgb: w.prefs.srgb,
                parameters: snapshot::parameters(frame, w.prefs.exposure, w.prefs.srgb),
                stats: frame.stats.clone(),
            };
            match snapshot::write(w.snapshot_dir, &snap) {
                Ok(dir) => {
                    println!("snapshot: {}", dir.display());
                    snapshot_dir = Some(dir);
                }
                Err(e) => dumped = Err(format!("{e:#}")),
            }
        }
        (dumped, snapshot_dir)
    }
}

/// Writes a window capture as PNG (atomically).
fn save_color_image(path: &Path, img: &egui::ColorImage) -> Result<()> {
    let [w, h] = img.size;
    let rgb: Vec<u8> = img.pixels.iter().flat_map(|c| [c.r(), c.g(), c.b()]).collect();
    snapshot::write_png(path, w as u32, h as u32, rgb)
}
