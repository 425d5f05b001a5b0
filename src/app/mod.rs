//! The interactive viewer: an eframe window over the progressive job.
//!
//! Owns: the window's arguments, persisted preferences, shortcuts and the frame
//! loop (here); the side panel ([`panels`]), the image view (fit, 1:1, zoom, pan,
//! exposure, linear or sRGB display, the cursor read-out: [`view`]), the record
//! overlay ([`overlay`]), snapshots ([`snapshot`]), the speed-vs-error plot
//! ([`plot`]) and the automated screenshot mode used by `tests/window.rs`
//! ([`automation`]). The job runs on the engine's render thread
//! ([`icpreview::render::session`]), which the window drives with messages.
//! Must not touch: the engine's internals; the library never depends on this
//! module (it lives in the binary).

mod automation;
mod layers;
mod navigate;
mod overlay;
mod panels;
mod plot;
pub mod snapshot;
mod view;

use anyhow::{Context as _, Result};
use eframe::egui;
use icpreview::render::session::{self, Control, Frame, SceneSource, Shared, lock};
use icpreview::settings::{OnOff, Overrides, RenderSettings};
use overlay::{ColorMode, DiscStyle};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// `icpreview view`: open a scene in the window.
#[derive(clap::Args, Debug, Default)]
pub struct ViewArgs {
    /// Scene directory, .toml scene file or .obj (with camera.json beside it);
    /// omitted or `builtin`: the built-in Cornell box.
    pub scene: Option<PathBuf>,
    /// Reference image (EXR) for the live speed-vs-error plot.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Parent folder of snapshots.
    #[arg(long, default_value = "snapshots")]
    pub snapshot_dir: PathBuf,
    /// Render threads (default: all cores but one, which is left to the window).
    #[arg(long)]
    pub threads: Option<usize>,
    /// The render settings: the scene file's, with the photon integrator and the
    /// cache on, overridden by these flags (for every scene the window opens).
    #[command(flatten)]
    pub settings: Overrides,
    /// Show the record overlay (overrides the stored preference).
    #[arg(long, value_enum)]
    pub overlay: Option<OnOff>,
    /// What the image view shows: the render, or the relative error against
    /// `--reference`, what each pixel's cache lookup did, or the records each used.
    #[arg(long, value_enum, default_value = "image")]
    pub layer: layers::Layer,
    /// How the overlay draws the records' ellipses (overrides the stored preference).
    #[arg(long, value_enum)]
    pub ellipses: Option<DiscStyle>,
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
    /// Start the cache from this file's records (see `render --load-cache`).
    #[arg(long)]
    pub load_cache: Option<PathBuf>,
    /// Render from this camera file (the scene format's camera.json) instead of the
    /// scene's camera.
    #[arg(long)]
    pub camera: Option<PathBuf>,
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

/// What persists between runs.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
struct Prefs {
    exposure: f32,
    srgb: bool,
    overlay: bool,
    opacity: f32,
    dot_px: f32,
    color_mode: ColorMode,
    disc_style: DiscStyle,
    show_help: bool,
}

impl Default for Prefs {
    fn default() -> Self {
        Self {
            exposure: 0.0,
            srgb: true,
            overlay: true,
            opacity: 0.8,
            dot_px: 1.5,
            color_mode: ColorMode::Radius,
            disc_style: DiscStyle::Near,
            show_help: false,
        }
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

/// Opens the window; returns the process exit code.
/// What to do without a window, for the errors that say there is none.
const HEADLESS: &str = ". To render without a window: icpreview render SCENE -o out.exr";

pub fn run(args: ViewArgs) -> Result<i32> {
    let (lo, hi) = icpreview::irradiance::K_RANGE;
    if let Some(k) = args.then_k
        && !(k.is_finite() && (lo..=hi).contains(&k))
    {
        anyhow::bail!("--then-k: must be in [{lo}, {hi}], got {k}");
    }
    // The flags' own errors (a value out of range, a flag for a part that does not
    // run) show before the window opens; the scene file's, in the window.
    session::interactive_settings(&RenderSettings::default(), &args.settings)?;
    if let Some(t) = args.threads {
        icpreview::render::check_threads(t).map_err(|e| anyhow::anyhow!("--threads: {e}"))?;
    }
    for (flag, path) in [("--camera", &args.camera), ("--then-camera", &args.then_camera)] {
        if let Some(p) = path {
            icpreview::scene::Scene::camera_from_file(p).with_context(|| flag.to_string())?;
        }
    }
    if args.screenshot.is_some() && args.exit_after_passes.is_none() {
        anyhow::bail!("--screenshot needs --exit-after-passes");
    }
    // Outputs are checked before the window opens (snapshots are written later,
    // into a folder made then).
    icpreview::output::check_dir_later(&args.snapshot_dir).context("--snapshot-dir")?;
    if let Some(p) = &args.screenshot {
        icpreview::output::check_files(&[("--screenshot", p)])?;
    }
    let reference = match &args.reference {
        Some(p) => Some(plot::Reference { path: p.clone(), image: icpreview::render::Image::load(p)? }),
        None => None,
    };
    let automated = args.screenshot.is_some();
    let exit = Arc::new(AtomicI32::new(0));
    let exit_app = exit.clone();
    if cfg!(target_os = "linux")
        && ["DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"].iter().all(|v| std::env::var_os(v).is_none())
    {
        anyhow::bail!(
            "no display: the window needs X11 or Wayland, and neither DISPLAY nor WAYLAND_DISPLAY is set{HEADLESS}"
        );
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(TITLE)
            .with_icon(icon())
            .with_app_id("icpreview")
            .with_inner_size([1280.0, 820.0])
            .with_drag_and_drop(true),
        persist_window: !automated,
        // The window's GPU work is light (egui's shapes and one instanced draw), so a
        // second frame queued behind the one being shown would only delay a new image
        // or a K change by a frame: one in flight (egui-wgpu's low-latency setting).
        wgpu_options: eframe::egui_wgpu::WgpuConfiguration {
            surface: eframe::egui_wgpu::SurfaceConfig::LOW_LATENCY,
            ..Default::default()
        },
        ..Default::default()
    };
    // The scene loads and its first look renders while the window and its GPU
    // device are made.
    let started = Started::new(&args)?;
    eframe::run_native(
        "icpreview",
        options,
        Box::new(move |cc| {
            let app = Viewer::new(cc, args, started, reference, exit_app)?;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window failed: {e}{HEADLESS}"))?;
    Ok(exit.load(Ordering::Relaxed))
}

/// The window's title; the scene's name follows it once one is open.
const TITLE: &str = "icpreview";

/// The window's icon, `assets/icon.png` (built into the binary).
fn icon() -> Arc<egui::IconData> {
    let png = include_bytes!("../../assets/icon.png");
    let rgba = image::load_from_memory(png).expect("assets/icon.png is a valid PNG (checked by a test)").to_rgba8();
    let (width, height) = rgba.dimensions();
    Arc::new(egui::IconData { rgba: rgba.into_raw(), width, height })
}

/// The automated screenshot check's progress.
struct Automation {
    passes: u32,
    screenshot: PathBuf,
    dump_image: Option<PathBuf>,
    dump_records: Option<PathBuf>,
    save_snapshot: bool,
    then_k: Option<f32>,
    then_camera: Option<icpreview::scene::Camera>,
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
}

/// A record set ready for the GPU.
struct InstanceCache {
    key: (u64, ColorMode, u32),
    gpu_key: u64,
    /// Changes with the records or the colour mode, not with K (the dots' key).
    dots_key: u64,
    instances: Arc<Vec<overlay::Instance>>,
    range: (f32, f32),
}

/// What the cursor is over in the image.
struct Hover {
    pixel: (u32, u32),
    radiance: glam::Vec3A,
    depth: f32,
    /// What the cache's lookup uses at the pixel (`None` off any diffuse surface).
    covering: Option<session::Covering>,
    picked: Option<usize>,
}

enum DialogResult {
    Scene(PathBuf),
    Reference(PathBuf),
    LoadCache(PathBuf),
    SaveCache(PathBuf),
    SaveCamera(PathBuf),
}

/// What a file dialog picks.
#[derive(Clone, Copy)]
enum Pick {
    Scene,
    SceneFolder,
    Reference,
    LoadCache,
    SaveCache,
    SaveCamera,
}

struct Viewer {
    shared: Arc<Shared>,
    tx: Sender<Control>,
    prefs: Prefs,
    automation: Option<Automation>,
    exit: Arc<AtomicI32>,
    snapshot_dir: PathBuf,
    frame: Option<Arc<Frame>>,
    texture: Option<egui::TextureHandle>,
    /// What the texture shows: frame, exposure, transfer curve, layer, reference.
    texture_key: (u64, u32, bool, layers::Layer, u64),
    /// The layer the image view shows, its legend, and why it cannot be shown
    /// (the render is shown instead).
    layer: layers::Layer,
    legend: layers::Legend,
    layer_note: Option<String>,
    /// Increments with every reference loaded.
    reference_seq: u64,
    instances: Option<InstanceCache>,
    gpu_keys: u64,
    overlay_ready: bool,
    fit: bool,
    /// Points per image pixel when not fitting.
    zoom: f32,
    /// Image centre relative to the view's centre, in points.
    offset: egui::Vec2,
    image_rect: Option<egui::Rect>,
    hover: Option<Hover>,
    reference: Option<plot::Reference>,
    curves: plot::Curves,
    message: Option<(String, bool)>,
    jobs_tx: Sender<std::result::Result<String, String>>,
    jobs_rx: Receiver<std::result::Result<String, String>>,
    dialog_tx: Sender<DialogResult>,
    dialog_rx: Receiver<DialogResult>,
    paused: bool,
    /// The command line's settings flags, applied to every scene opened.
    overrides: Overrides,
    /// The side panel's settings while they are being edited (a slider dragged, or
    /// sent and not yet published back); `None` shows the job's.
    edit: Option<RenderSettings>,
    /// The camera the window last asked for (moves build on it until the frames
    /// catch up), and when.
    nav_camera: Option<icpreview::scene::Camera>,
    last_move: Option<Instant>,
    /// The window's title as last set.
    title: String,
    /// CPU time of the last texture update: the layer's colouring and the upload.
    texture_seconds: f32,
    /// When the window opened, until the first full image is on screen.
    opened: Option<Instant>,
    /// When the render thread started, before the window opened.
    render_started: Instant,
    /// Recent intervals between frames (seconds).
    frame_times: std::collections::VecDeque<f32>,
    /// CPU time of the last `ui` calls (seconds), without the GPU's drawing.
    ui_times: std::collections::VecDeque<f32>,
}

/// An image whose time on screen the automated mode logs ([`Viewer::log_shown`]).
enum Shown {
    First { opened: Instant, published: Instant, render_started: Instant },
    K { sent: Instant, published: Instant },
}

/// The render thread, started before the window opens (see [`run`]), and what the
/// window takes over from it.
struct Started {
    shared: Arc<Shared>,
    tx: std::sync::mpsc::Sender<Control>,
    /// The window's context once it exists: the render thread's new images wake it.
    wake: Arc<std::sync::OnceLock<egui::Context>>,
    then_camera: Option<icpreview::scene::Camera>,
    /// When the render thread was started.
    at: Instant,
}

impl Started {
    /// Spawns the render thread and sends it the command line's scene, cache and
    /// camera.
    fn new(args: &ViewArgs) -> Result<Self> {
        let at = Instant::now();
        let shared = Arc::new(Shared::default());
        let wake = Arc::new(std::sync::OnceLock::<egui::Context>::new());
        let w = wake.clone();
        let repaint = Arc::new(move || {
            if let Some(ctx) = w.get() {
                ctx.request_repaint();
            }
        });
        let tx = session::spawn(shared.clone(), repaint, args.threads).context("cannot start the render thread")?;
        if let Some(n) = args.exit_after_passes {
            let _ = tx.send(Control::StopAfter(Some(n)));
        }
        let source = match &args.scene {
            None => SceneSource::Builtin,
            Some(p) if p.as_os_str() == "builtin" => SceneSource::Builtin,
            Some(p) => SceneSource::Path(p.clone()),
        };
        // Checked in `run` before.
        let read_camera =
            |p: &Option<PathBuf>| p.as_deref().and_then(|p| icpreview::scene::Scene::camera_from_file(p).ok());
        let (camera, then_camera) = (read_camera(&args.camera), read_camera(&args.then_camera));
        let _ = tx.send(Control::Open(source, args.settings.clone()));
        if let Some(p) = &args.load_cache {
            let _ = tx.send(Control::LoadCache(p.clone()));
        }
        if let Some(c) = camera {
            let _ = tx.send(Control::SetCamera(c));
        }
        Ok(Self { shared, tx, wake, then_camera, at })
    }
}

impl Viewer {
    fn new(
        cc: &eframe::CreationContext<'_>,
        args: ViewArgs,
        started: Started,
        reference: Option<plot::Reference>,
        exit: Arc<AtomicI32>,
    ) -> Result<Self> {
        let automated = args.screenshot.is_some();
        let mut prefs: Prefs = if automated {
            Prefs::default()
        } else {
            cc.storage.and_then(|s| eframe::get_value(s, eframe::APP_KEY)).unwrap_or_default()
        };
        if let Some(o) = args.overlay {
            prefs.overlay = o == OnOff::On;
        }
        if let Some(s) = args.ellipses {
            prefs.disc_style = s;
        }
        let overlay_ready = match cc.wgpu_render_state.as_ref() {
            Some(rs) => {
                overlay::init(rs);
                true
            }
            None => false,
        };
        let Started { shared, tx, wake, then_camera, at: render_started } = started;
        // Images published before the window existed are drawn in its first frame.
        let _ = wake.set(cc.egui_ctx.clone());
        cc.egui_ctx.request_repaint();
        let automation = args.screenshot.map(|screenshot| Automation {
            passes: args.exit_after_passes.unwrap_or(1),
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
        });
        let (jobs_tx, jobs_rx) = std::sync::mpsc::channel();
        let (dialog_tx, dialog_rx) = std::sync::mpsc::channel();
        Ok(Self {
            shared,
            tx,
            overrides: args.settings,
            edit: None,
            prefs,
            fit: automation.is_none(),
            automation,
            exit,
            snapshot_dir: args.snapshot_dir,
            frame: None,
            texture: None,
            texture_key: (u64::MAX, 0, false, layers::Layer::Image, 0),
            layer: args.layer,
            legend: layers::Legend::None,
            layer_note: None,
            reference_seq: 0,
            instances: None,
            gpu_keys: 0,
            overlay_ready,
            zoom: 1.0,
            offset: egui::Vec2::ZERO,
            image_rect: None,
            hover: None,
            reference,
            curves: plot::Curves::default(),
            message: None,
            jobs_tx,
            jobs_rx,
            dialog_tx,
            dialog_rx,
            paused: false,
            nav_camera: None,
            last_move: None,
            title: TITLE.to_string(),
            texture_seconds: 0.0,
            opened: Some(Instant::now()),
            render_started,
            frame_times: std::collections::VecDeque::new(),
            ui_times: std::collections::VecDeque::new(),
        })
    }

    fn open(&mut self, source: SceneSource) {
        self.curves = plot::Curves::default();
        self.frame = None;
        self.hover = None;
        self.edit = None;
        self.nav_camera = None;
        let _ = self.tx.send(Control::Open(source, self.overrides.clone()));
        self.shared.interrupt();
    }

    /// Takes the newest published frame and updates the texture, instances and the
    /// error curve.
    fn sync_frame(&mut self, ctx: &egui::Context) {
        if let Some(f) = lock(&self.shared.frame).clone() {
            self.frame = Some(f);
        } else if lock(&self.shared.loading).is_some() {
            self.frame = None;
        }
        let Some(frame) = self.frame.clone() else { return };
        let title = format!("{TITLE} — {}", frame.scene_name);
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        if self.nav_camera.as_ref().is_some_and(|c| *c == frame.camera)
            || self.last_move.is_some_and(|t| t.elapsed().as_secs_f32() > 1.0)
        {
            // The frames have caught up with the moves (or a move was not applied).
            self.nav_camera = None;
        }
        let key = (frame.seq, self.prefs.exposure.to_bits(), self.prefs.srgb, self.layer, self.reference_seq);
        if key != self.texture_key {
            let started = Instant::now();
            let img = &frame.image;
            let rgb = self.layer_rgb8(&frame);
            let color = egui::ColorImage::from_rgb([img.width as usize, img.height as usize], &rgb);
            let options = egui::TextureOptions {
                magnification: egui::TextureFilter::Nearest,
                minification: egui::TextureFilter::Linear,
                ..Default::default()
            };
            match &mut self.texture {
                Some(t) => t.set(color, options),
                None => self.texture = Some(ctx.load_texture("render", color, options)),
            }
            self.texture_key = key;
            self.texture_seconds = started.elapsed().as_secs_f32();
            self.log_latency(&frame);
            if let Some(a) = &mut self.automation {
                a.shown = 0;
            }
            if let Some(r) = &self.reference {
                let ic = &frame.settings.ic;
                let label = if ic.enabled {
                    format!("{}={:.3}", param_name(ic.weighting), ic.weighting.value())
                } else {
                    "IC off".to_string()
                };
                self.curves.add(
                    (frame.run, frame.settings_seq),
                    frame.seq,
                    label,
                    frame.seconds,
                    &frame.image,
                    &r.image,
                );
            }
        }
        let reach = frame.settings.ic.reach();
        let ikey = (frame.records_seq, self.prefs.color_mode, reach.to_bits());
        if self.instances.as_ref().is_none_or(|c| c.key != ikey) {
            let (inst, range) = overlay::instances(self.prefs.color_mode, &frame.records, reach);
            self.gpu_keys += 1;
            let dots_key = match &self.instances {
                Some(c) if (c.key.0, c.key.1) == (ikey.0, ikey.1) => c.dots_key,
                _ => self.gpu_keys,
            };
            self.instances =
                Some(InstanceCache { key: ikey, gpu_key: self.gpu_keys, dots_key, instances: Arc::new(inst), range });
        }
    }

    /// In the automated mode, notes when the first full image (a preview or a final
    /// pass) and the image of a `--then-k` change are set as the texture; the line
    /// is printed at the start of the next frame ([`Viewer::log_shown`]), once the
    /// frame that drew it has been presented.
    fn log_latency(&mut self, frame: &Frame) {
        let Some(a) = &mut self.automation else { return };
        if !frame.has_image {
            return;
        }
        if let Some(t) = self.opened.take() {
            a.pending.push(Shown::First { opened: t, published: frame.published, render_started: self.render_started });
        }
        if let (Some(t), Some(seq)) = (a.k_sent, a.settings_seq_after)
            && frame.settings_seq > seq
        {
            a.pending.push(Shown::K { sent: t, published: frame.published });
            a.k_sent = None;
        }
    }

    /// Prints the latencies of the images the last frame drew. Each line also says
    /// when the render thread published that image: the rest is the window's (the
    /// frame that uploads, draws and presents it).
    fn log_shown(&mut self) {
        let Some(a) = &mut self.automation else { return };
        for shown in a.pending.drain(..) {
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

    /// The displayed pixels: the chosen layer, or the render where the layer cannot
    /// be shown (the reason is kept for the panel).
    fn layer_rgb8(&mut self, frame: &Frame) -> Vec<u8> {
        let reference = self.reference.as_ref().map(|r| &r.image);
        let layer = match self.layer {
            layers::Layer::Image => Err(String::new()),
            l => layers::render(l, &frame.image, reference, &frame.lookups),
        };
        match layer {
            Ok(r) => {
                self.legend = r.legend;
                self.layer_note = None;
                r.rgb
            }
            Err(why) => {
                self.legend = layers::Legend::None;
                self.layer_note = (!why.is_empty()).then_some(why);
                snapshot::display_rgb8(&frame.image, self.prefs.exposure, self.prefs.srgb)
            }
        }
    }

    /// The parameters written into a snapshot of `frame`.
    fn parameters(prefs: &Prefs, frame: &Frame) -> serde_json::Value {
        let (exposure, srgb) = (prefs.exposure, prefs.srgb);
        serde_json::json!({
            "scene": frame.source.label(),
            "settings": frame.settings,
            "camera": {
                "eye": frame.camera.eye.to_array(),
                "target": frame.camera.target.to_array(),
                "up": frame.camera.up.to_array(),
                "vfov_deg": frame.camera.vfov_deg,
                "width": frame.camera.width,
                "height": frame.camera.height,
            },
            "display": { "exposure": exposure, "srgb": srgb },
            "passes_done": frame.passes_done,
        })
    }

    fn snapshot(&mut self, ctx: &egui::Context) {
        let Some(frame) = self.frame.clone() else {
            self.message = Some(("nothing to save yet".into(), true));
            return;
        };
        let dir = match snapshot::create(&self.snapshot_dir) {
            Ok(d) => d,
            Err(e) => {
                self.message = Some((format!("snapshot failed: {e:#}"), true));
                return;
            }
        };
        let parameters = Self::parameters(&self.prefs, &frame);
        let (exposure, srgb) = (self.prefs.exposure, self.prefs.srgb);
        let tx = self.jobs_tx.clone();
        let files_dir = dir.clone();
        let reference = self.reference.as_ref().map(|r| r.image.clone());
        let spawned = std::thread::Builder::new().name("snapshot".into()).spawn(move || {
            let snap = snapshot::Snapshot {
                image: &frame.image,
                records: &frame.records,
                lookups: &frame.lookups,
                reference: reference.as_ref(),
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
            self.message = Some((format!("cannot start the snapshot: {e}"), true));
            return;
        }
        self.message = Some(("saving snapshot…".into(), false));
        // The view as seen (overlay included) from the window's capture.
        if let Some(rect) = self.image_rect {
            let px = image_rect_px(rect, ctx.pixels_per_point());
            let tx = self.jobs_tx.clone();
            ctx.request_screenshot(move |img| {
                if let Err(e) = snapshot::write_capture(&dir.join("view.png"), &img, px) {
                    let _ = tx.send(Err(format!("{e:#}")));
                }
            });
        }
    }

    fn dialog(&self, ctx: &egui::Context, pick: Pick) {
        let tx = self.dialog_tx.clone();
        let ctx = ctx.clone();
        let _ = std::thread::Builder::new().name("dialog".into()).spawn(move || {
            let d = rfd::FileDialog::new();
            let cache = |d: rfd::FileDialog| d.add_filter("icpreview cache", &["icc"]);
            let picked = match pick {
                Pick::Reference => d.add_filter("image", &["exr", "hdr"]).pick_file().map(DialogResult::Reference),
                Pick::SceneFolder => d.pick_folder().map(DialogResult::Scene),
                Pick::Scene => d.add_filter("scene", &["toml", "obj"]).pick_file().map(DialogResult::Scene),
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

    fn load_reference(&mut self, path: &Path) {
        match icpreview::render::Image::load(path) {
            Ok(image) => {
                self.reference = Some(plot::Reference { path: path.to_path_buf(), image });
                self.curves = plot::Curves::default();
                self.texture_key.0 = u64::MAX;
                self.reference_seq += 1;
            }
            Err(e) => self.message = Some((format!("{e:#}"), true)),
        }
    }

    /// Sends edited settings to the job (it keeps what they leave valid).
    fn send_settings(&mut self, s: RenderSettings) {
        if self.frame.as_ref().is_none_or(|f| f.settings != s) {
            let _ = self.tx.send(Control::Settings(s));
            self.shared.interrupt();
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let save =
            ctx.input_mut(|i| i.consume_shortcut(&egui::KeyboardShortcut::new(egui::Modifiers::COMMAND, egui::Key::S)));
        if save {
            self.snapshot(ctx);
        }
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let pressed = |k| ctx.input(|i| i.key_pressed(k) && !i.modifiers.command);
        if pressed(egui::Key::O) {
            self.prefs.overlay = !self.prefs.overlay;
        }
        if pressed(egui::Key::L) {
            let all = layers::Layer::ALL;
            let i = all.iter().position(|l| *l == self.layer).unwrap_or(0);
            self.layer = all[(i + 1) % all.len()];
        }
        if pressed(egui::Key::F) {
            self.fit = true;
        }
        if pressed(egui::Key::Num1) {
            self.one_to_one(ctx);
        }
        if pressed(egui::Key::Space) {
            self.toggle_pause();
        }
        if pressed(egui::Key::R) {
            self.restart();
        }
        if pressed(egui::Key::Questionmark) || ctx.input(|i| i.key_pressed(egui::Key::Slash) && i.modifiers.shift) {
            self.prefs.show_help = !self.prefs.show_help;
        }
    }

    /// Mean interval between recent frames, seconds.
    fn mean_frame_time(&self) -> f32 {
        self.frame_times.iter().sum::<f32>() / self.frame_times.len().max(1) as f32
    }

    fn one_to_one(&mut self, ctx: &egui::Context) {
        self.fit = false;
        self.zoom = 1.0 / ctx.pixels_per_point();
        self.offset = egui::Vec2::ZERO;
    }

    fn toggle_pause(&mut self) {
        self.paused = !self.paused;
        let _ = self.tx.send(Control::Pause(self.paused));
        if self.paused {
            self.shared.interrupt();
        }
    }

    /// Writes the view's camera as a camera file (atomically).
    fn save_camera(&mut self, path: &Path) {
        let Some(f) = &self.frame else { return };
        self.message = Some(match icpreview::output::write_atomic(path, f.camera.to_json().as_bytes()) {
            Ok(()) => (format!("camera saved to {}", path.display()), false),
            Err(e) => (format!("camera not saved: {e}"), true),
        });
    }

    /// Sends a message to the render thread, interrupting the running step so it
    /// is applied soon.
    fn send(&self, c: Control) {
        let _ = self.tx.send(c);
        self.shared.interrupt();
    }

    fn restart(&mut self) {
        let _ = self.tx.send(Control::Restart);
        self.shared.interrupt();
    }
}

impl eframe::App for Viewer {
    /// The panels' colour: the panels themselves draw no background (see `ui`).
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let started = Instant::now();
        let ctx = ui.ctx().clone();
        let dt = ctx.input(|i| i.unstable_dt);
        if dt.is_finite() && dt > 0.0 {
            if self.frame_times.len() == 120 {
                self.frame_times.pop_front();
            }
            self.frame_times.push_back(dt);
        }
        self.log_shown();
        self.sync_frame(&ctx);
        if self.automation.as_ref().is_some_and(|a| !a.pending.is_empty()) {
            // The frame after this one prints when this one was presented.
            ctx.request_repaint();
        }
        while let Ok(r) = self.jobs_rx.try_recv() {
            self.message = Some(match r {
                Ok(dir) => (format!("snapshot saved in {dir}"), false),
                Err(e) => (format!("snapshot failed: {e}"), true),
            });
        }
        while let Ok(d) = self.dialog_rx.try_recv() {
            match d {
                DialogResult::Scene(p) => self.open(SceneSource::Path(p)),
                DialogResult::Reference(p) => self.load_reference(&p),
                DialogResult::LoadCache(p) => self.send(Control::LoadCache(p)),
                DialogResult::SaveCache(p) => self.send(Control::SaveCache(p)),
                DialogResult::SaveCamera(p) => self.save_camera(&p),
            }
        }
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty()).collect()
        });
        if let Some(p) = dropped.into_iter().next() {
            let is_image = p
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "exr" | "hdr"));
            if is_image { self.load_reference(&p) } else { self.open(SceneSource::Path(p)) }
        }
        self.shortcuts(&ctx);
        if self.automation.is_some() {
            // The automated check compares the image pixel for pixel.
            self.one_to_one(&ctx);
        }
        // The panels leave their background to the clear colour (`clear_color`): under
        // a software rasteriser (lavapipe here; llvmpipe in virtual machines and remote
        // sessions) each fill is a window-sized layer of blended fragments.
        let style = ui.style().clone();
        let side = egui::Frame::side_top_panel(&style).fill(egui::Color32::TRANSPARENT);
        let central = egui::Frame::central_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::Panel::right("side").frame(side).resizable(true).default_size(340.0).show(ui, |ui| self.side_panel(ui));
        egui::Panel::bottom("error").frame(side).resizable(false).show(ui, |ui| self.error_panel(ui));
        egui::CentralPanel::default().frame(central).show(ui, |ui| self.image_view(ui));
        self.help(&ctx);
        if self.shared.progress().is_some() && !self.paused {
            // The progress bar moves while a step runs.
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
        self.automate(&ctx);
        if self.ui_times.len() == 120 {
            self.ui_times.pop_front();
        }
        self.ui_times.push_back(started.elapsed().as_secs_f32());
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.automation.is_none() {
            eframe::set_value(storage, eframe::APP_KEY, &self.prefs);
        }
    }

    fn on_exit(&mut self) {
        let _ = self.tx.send(Control::Quit);
        self.shared.interrupt();
    }
}

/// What the weighting's parameter is called: K, or Ward's a.
fn param_name(w: icpreview::irradiance::Weighting) -> &'static str {
    if w.k().is_some() { "K" } else { "a" }
}

/// A rectangle in points as whole pixels: [x, y, width, height].
fn image_rect_px(rect: egui::Rect, ppp: f32) -> [u32; 4] {
    let px = |v: f32| (v * ppp).round().max(0.0) as u32;
    [px(rect.min.x), px(rect.min.y), px(rect.width()), px(rect.height())]
}

/// Writes a window capture as PNG (atomically).
fn save_color_image(path: &Path, img: &egui::ColorImage) -> Result<()> {
    let [w, h] = img.size;
    let rgb: Vec<u8> = img.pixels.iter().flat_map(|c| [c.r(), c.g(), c.b()]).collect();
    snapshot::write_png(path, w as u32, h as u32, rgb)
}

/// Resident memory of this process (Linux `/proc/self/statm`).
fn rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_icon_decodes() {
        let icon = super::icon();
        assert_eq!((icon.width, icon.height), (128, 128));
        assert_eq!(icon.rgba.len(), 128 * 128 * 4);
    }
}
