//! The interactive viewer: an eframe window over the progressive job.
//!
//! Owns (here): the window's arguments, its persisted preferences, the start of the
//! render thread before the window opens, and [`Viewer`], a composition of the
//! window's parts with the glue of the frame loop ([`eframe::App`]) and the
//! shortcuts. The parts, each the owner of its state:
//! - [`channel`]: the channel to the session on the render thread: every control
//!   sent (with the interrupt that goes with it) and the state it shares back;
//! - [`view`]: how the image lies in the view (fit, 1:1, zoom, pan), the cursor
//!   read-out, and the camera navigation ([`navigate`]);
//! - [`textures`]: the image texture, the layer shown ([`layers`]) and its legend,
//!   the records made ready for the GPU overlay ([`overlay`]);
//! - [`timing`]: frame times, `ui` times, the instants latencies count from;
//! - [`controls`]: the side panel's edit copy of the settings and its controls;
//! - [`plot`]: the reference and the speed-vs-error curves;
//! - [`saving`] and [`dialogs`]: snapshots ([`snapshot`] writes their files) and
//!   camera files, the file dialogs;
//! - [`automation`]: the automated window check used by `tests/window.rs`, with its
//!   flags and latency log.
//!
//! The side panel's layout is [`panels`]. The job runs on the engine's render
//! thread ([`icpreview::render::session`]), which the window drives with messages.
//! Must not touch: the engine's internals; the library never depends on this
//! module (it lives in the binary).

mod automation;
mod channel;
mod controls;
mod dialogs;
mod layers;
mod navigate;
mod overlay;
mod panels;
mod plot;
mod saving;
pub mod snapshot;
mod textures;
mod timing;
mod view;

use anyhow::{Context as _, Result};
use automation::{Automation, AutomationArgs};
use channel::{Channel, When};
use controls::EditCopy;
use dialogs::{DialogResult, Dialogs, Pick};
use eframe::egui;
use icpreview::render::session::{self, Control, SceneSource, Shared};
use icpreview::settings::{OnOff, Overrides, RenderSettings};
use overlay::{ColorMode, DiscStyle};
use plot::ErrorPlot;
use saving::Saving;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicI32, Ordering};
use std::time::Instant;
use textures::Textures;
use timing::Timing;
use view::View;

/// `icpreview view`: open a scene in the window.
#[derive(clap::Args, Debug, Default)]
pub struct ViewArgs {
    /// Scene directory, .toml scene file, .obj (with camera.json beside it), .gltf or .glb;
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
    /// The display's exposure in stops (overrides the stored preference; a daylit
    /// scene wants about −5; the panel's Auto button picks one from the image).
    #[arg(long, allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// Start the cache from this file's records (see `render --load-cache`).
    #[arg(long)]
    pub load_cache: Option<PathBuf>,
    /// Render from this camera file (the scene format's camera.json) instead of the
    /// scene's camera.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// The automated check's flags (`--screenshot` and those that go with it).
    #[command(flatten)]
    pub automation: AutomationArgs,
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

/// A line for the side panel: the text, and whether it reports an error.
type Message = (String, bool);

/// What to do without a window, for the errors that say there is none.
const HEADLESS: &str = ". To render without a window: icpreview render SCENE -o out.exr";

/// Opens the window; returns the process exit code.
pub fn run(args: ViewArgs) -> Result<i32> {
    args.automation.check_then_k()?;
    // The flags' own errors (a value out of range, a flag for a part that does not
    // run) show before the window opens; the scene file's, in the window.
    session::interactive_settings(&RenderSettings::default(), &args.settings)?;
    if let Some(t) = args.threads {
        icpreview::render::check_threads(t).map_err(|e| anyhow::anyhow!("--threads: {e}"))?;
    }
    for (flag, path) in [("--camera", &args.camera), ("--then-camera", &args.automation.then_camera)] {
        if let Some(p) = path {
            icpreview::scene::Scene::camera_from_file(p).with_context(|| flag.to_string())?;
        }
    }
    args.automation.check_passes()?;
    // Outputs are checked before the window opens (snapshots are written later,
    // into a folder made then).
    icpreview::output::check_dir_later(&args.snapshot_dir).context("--snapshot-dir")?;
    args.automation.check_outputs()?;
    let reference = match &args.reference {
        Some(p) => Some(plot::Reference { path: p.clone(), image: icpreview::render::Image::load(p)? }),
        None => None,
    };
    let automated = args.automation.enabled();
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

/// The render thread, started before the window opens (see [`run`]), and what the
/// window takes over from it.
struct Started {
    channel: Channel,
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
        let channel = Channel::new(shared, tx, args.settings.clone());
        // The thread has no step running yet: nothing to interrupt.
        let send = |c| channel.send(c, When::AfterStep);
        if let Some(n) = args.automation.exit_after_passes {
            send(Control::StopAfter(Some(n)));
        }
        let source = match &args.scene {
            None => SceneSource::Builtin,
            Some(p) if p.as_os_str() == "builtin" => SceneSource::Builtin,
            Some(p) => SceneSource::Path(p.clone()),
        };
        // Checked in `run` before.
        let read_camera =
            |p: &Option<PathBuf>| p.as_deref().and_then(|p| icpreview::scene::Scene::camera_from_file(p).ok());
        let (camera, then_camera) = (read_camera(&args.camera), read_camera(&args.automation.then_camera));
        send(Control::Open(source, args.settings.clone()));
        if let Some(p) = &args.load_cache {
            send(Control::LoadCache(p.clone()));
        }
        if let Some(c) = camera {
            send(Control::SetCamera(c));
        }
        Ok(Self { channel, wake, then_camera, at })
    }
}

/// The window: a composition of its parts, each in its own module, and the glue
/// of the frame loop ([`eframe::App`]) and the side panel ([`panels`]).
struct Viewer {
    prefs: Prefs,
    channel: Channel,
    view: View,
    textures: Textures,
    timing: Timing,
    edit: EditCopy,
    plot: ErrorPlot,
    saving: Saving,
    dialogs: Dialogs,
    automation: Option<Automation>,
    /// The side panel's last status line.
    message: Option<Message>,
    /// The window's title as last set.
    title: String,
    /// Whether the next scene's first image may set the exposure: when the
    /// stored one leaves that image mostly white or black (a daylit scene's radiance
    /// is in the hundreds), it is exposed as the Auto button would. Off once the
    /// command line gives `--exposure`, until another scene is opened.
    expose_first: bool,
}

impl Viewer {
    fn new(
        cc: &eframe::CreationContext<'_>,
        args: ViewArgs,
        started: Started,
        reference: Option<plot::Reference>,
        exit: Arc<AtomicI32>,
    ) -> Result<Self> {
        let automated = args.automation.enabled();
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
        if let Some(e) = args.exposure.filter(|e| e.is_finite()) {
            prefs.exposure = e.clamp(-10.0, 10.0);
        }
        let overlay_ready = match cc.wgpu_render_state.as_ref() {
            Some(rs) => {
                overlay::init(rs);
                true
            }
            None => false,
        };
        let Started { channel, wake, then_camera, at: render_started } = started;
        // Images published before the window existed are drawn in its first frame.
        let _ = wake.set(cc.egui_ctx.clone());
        cc.egui_ctx.request_repaint();
        let automation = Automation::new(args.automation, then_camera, exit);
        let expose_first = args.exposure.is_none();
        Ok(Self {
            prefs,
            channel,
            view: View::new(automation.is_none()),
            textures: Textures::new(args.layer, overlay_ready),
            timing: Timing::new(render_started),
            edit: EditCopy::default(),
            plot: ErrorPlot::new(reference),
            saving: Saving::new(args.snapshot_dir),
            dialogs: Dialogs::new(),
            automation,
            message: None,
            title: TITLE.to_string(),
            expose_first,
        })
    }

    fn open(&mut self, source: SceneSource) {
        self.plot.clear_curves();
        self.view.clear();
        self.edit.clear();
        self.channel.open(source);
        self.expose_first = true;
    }

    /// Takes the newest published frame and updates the title, the texture, the
    /// overlay's instances and the error curve.
    fn sync_frame(&mut self, ctx: &egui::Context) {
        let Some(frame) = self.channel.sync() else { return };
        let title = format!("{TITLE} — {}", frame.scene_name);
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        self.view.catch_up(&frame);
        if self.expose_first && frame.has_image {
            self.expose_first = false;
            if let Some(e) = panels::exposure_if_unreadable(&frame.image, self.prefs.exposure) {
                self.prefs.exposure = e;
                self.message = Some((format!("exposure set to {e:.1} stops for this scene (Auto)"), false));
            }
        }
        let reference = self.plot.reference();
        if let Some(seconds) = self.textures.update_texture(ctx, &frame, &self.prefs, reference, self.plot.seq()) {
            self.timing.texture_seconds = seconds;
            if let Some(a) = &mut self.automation {
                a.texture_set(&frame, &mut self.timing);
            }
            self.plot.add_frame(&frame);
        }
        self.textures.update_instances(&frame, self.prefs.color_mode);
    }

    fn load_reference(&mut self, path: &Path) {
        if let Err(e) = self.plot.load(path) {
            self.message = Some((e, true));
        }
    }

    fn snapshot(&mut self, ctx: &egui::Context) {
        let frame = self.channel.frame().cloned();
        let reference = self.plot.reference();
        let m = self.saving.snapshot(ctx, frame, &self.prefs, reference, self.view.image_rect());
        self.message = Some(m);
    }

    fn save_camera(&mut self, path: &Path) {
        if let Some(f) = self.channel.frame() {
            self.message = Some(saving::save_camera(f, path));
        }
    }

    fn restart(&self) {
        self.channel.send(Control::Restart, When::Now);
    }

    /// The snapshot writers' reports, the dialogs' picks and the files dropped on
    /// the window.
    fn take_results(&mut self, ctx: &egui::Context) {
        while let Some(m) = self.saving.poll() {
            self.message = Some(m);
        }
        while let Some(d) = self.dialogs.poll() {
            match d {
                DialogResult::Scene(p) => self.open(SceneSource::Path(p)),
                DialogResult::Reference(p) => self.load_reference(&p),
                DialogResult::LoadCache(p) => self.channel.send(Control::LoadCache(p), When::Now),
                DialogResult::SaveCache(p) => self.channel.send(Control::SaveCache(p), When::Now),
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
            self.textures.next_layer();
        }
        if pressed(egui::Key::F) {
            self.view.fit = true;
        }
        if pressed(egui::Key::Num1) {
            self.view.one_to_one(ctx);
        }
        if pressed(egui::Key::Space) {
            self.channel.toggle_pause();
        }
        if pressed(egui::Key::R) {
            self.restart();
        }
        if pressed(egui::Key::Questionmark) || ctx.input(|i| i.key_pressed(egui::Key::Slash) && i.modifiers.shift) {
            self.prefs.show_help = !self.prefs.show_help;
        }
    }

    /// One frame of the automated check, if it runs.
    fn automate(&mut self, ctx: &egui::Context) {
        let Some(a) = &mut self.automation else { return };
        let window = automation::Window {
            channel: &self.channel,
            timing: &self.timing,
            textures: &self.textures,
            image_rect: self.view.image_rect(),
            prefs: &self.prefs,
            reference: self.plot.reference(),
            snapshot_dir: self.saving.dir(),
        };
        a.step(ctx, &window);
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
        self.timing.frame(ctx.input(|i| i.unstable_dt));
        if let Some(a) = &mut self.automation {
            a.log_shown();
        }
        self.sync_frame(&ctx);
        if self.automation.as_ref().is_some_and(Automation::log_pending) {
            // The frame after this one prints when this one was presented.
            ctx.request_repaint();
        }
        self.take_results(&ctx);
        self.shortcuts(&ctx);
        if self.automation.is_some() {
            // The automated check compares the image pixel for pixel.
            self.view.one_to_one(&ctx);
        }
        // The panels leave their background to the clear colour (`clear_color`): under
        // a software rasteriser (lavapipe here; llvmpipe in virtual machines and remote
        // sessions) each fill is a window-sized layer of blended fragments.
        let style = ui.style().clone();
        let side = egui::Frame::side_top_panel(&style).fill(egui::Color32::TRANSPARENT);
        let central = egui::Frame::central_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::Panel::right("side").frame(side).resizable(true).default_size(340.0).show(ui, |ui| self.side_panel(ui));
        egui::Panel::bottom("error").frame(side).resizable(false).show(ui, |ui| {
            if self.plot.panel_ui(ui) {
                self.dialogs.open(ui.ctx(), Pick::Reference);
            }
        });
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            let navigate = self.automation.is_none();
            self.view.show(ui, &self.channel, &self.textures, &self.prefs, navigate);
        });
        panels::help(&ctx, &mut self.prefs.show_help);
        if self.channel.progress().is_some() && !self.channel.paused() {
            // The progress bar moves while a step runs.
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
        self.automate(&ctx);
        self.timing.ui_done(started);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.automation.is_none() {
            eframe::set_value(storage, eframe::APP_KEY, &self.prefs);
        }
    }

    fn on_exit(&mut self) {
        self.channel.send(Control::Quit, When::Now);
    }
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
