//! An interactive render session: a thread that owns the progressive [`Job`],
//! applies control messages between work units and publishes frames. The window
//! drives it (`app`), and nothing here knows of a window.
//!
//! Owns: scene loading for the session, the interactive settings
//! ([`interactive_settings`]: the scene file's, made interactive, under the
//! command line's overrides), the job's lifetime, catching a panic in a step (the
//! job is dropped, the error published, the thread lives on). It only calls the
//! `repaint` callback it was given. A reader never waits on this thread: it reads
//! the latest [`Frame`] from a mutex held only for an `Arc` swap.
//!
//! One concept over about 700 lines: the session thread and the controls it
//! answers (each control's handling is a few lines beside the others).

use super::Image;
use super::estimate::{Estimate, EstimateMap};
use super::progressive::{Job, MAX_SPECULAR, ProgressSnapshot, Rebuild, Stage};
use crate::irradiance::{Lookup, Record};
use crate::sampling::{Rng, SampleContext};
use crate::scene::bsdf::first_diffuse;
use crate::scene::{Camera, Scene};
use crate::settings::{IntegratorKind, Overrides, RenderSettings};
use glam::{Vec2, Vec3A};
use obvhs::ray::Ray;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Where a scene comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSource {
    Builtin,
    Path(PathBuf),
}

impl SceneSource {
    pub fn label(&self) -> String {
        match self {
            SceneSource::Builtin => "built-in Cornell box".into(),
            SceneSource::Path(p) => p.display().to_string(),
        }
    }
}

/// Reads the progress of a running step from another thread.
pub type ProgressReader = Arc<dyn Fn() -> ProgressSnapshot + Send + Sync>;

/// Final passes an interactive job accumulates before it counts as done.
pub const VIEW_SPP: u32 = 1024;

/// The settings an interactive session renders `file` (a scene file's settings)
/// with: the photon integrator with the cache (what the viewer is for) and at least
/// [`VIEW_SPP`] passes, then the command line's `overrides` (which may turn either
/// off). Errors name the flag.
pub fn interactive_settings(file: &RenderSettings, overrides: &Overrides) -> crate::Result<RenderSettings> {
    let mut s = file.clone();
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = true;
    s.spp = s.spp.max(VIEW_SPP);
    overrides.apply(&mut s)?;
    Ok(s)
}

/// Messages to the render thread.
pub enum Control {
    /// Load a scene and start rendering it with [`interactive_settings`].
    Open(SceneSource, Overrides),
    /// New settings for the running job (it keeps what they leave valid).
    Settings(RenderSettings),
    /// Start the job again from its photon pass, with its current settings.
    Restart,
    /// Add a cache file's records to the job's cache ([`super::cache_file::load`]:
    /// checked whole against the scene and settings first).
    LoadCache(PathBuf),
    /// Write the job's cache to a file ([`super::cache_file::save`]).
    SaveCache(PathBuf),
    /// Render from another camera: a new job at that camera whose cache starts from
    /// every record of the current one, so only the holes the new view opens get
    /// new records (records are in world space and keep the pixel clamps of the view
    /// that made them). The accumulation starts again; the photon maps are kept.
    SetCamera(Camera),
    Pause(bool),
    /// Stop stepping once this many passes are done (`None`: run to the end).
    StopAfter(Option<u32>),
    Quit,
}

/// One published state of the job.
pub struct Frame {
    /// The scene rendered (shared with the job).
    pub scene: Arc<Scene>,
    /// Increments with every scene load or restart.
    pub run: u64,
    /// Increments with every published frame.
    pub seq: u64,
    /// Increments when the record snapshot changes.
    pub records_seq: u64,
    pub image: Arc<Image>,
    /// Whether `image` is a render yet (a final pass or a preview), not black.
    pub has_image: bool,
    pub records: Arc<Vec<Record>>,
    pub depth: Arc<Vec<f32>>,
    /// What each pixel's cache lookup did in the latest cached pass ([`Job::lookups`]).
    pub lookups: Arc<Vec<Lookup>>,
    /// The error estimate after the latest final pass ([`Job::estimate`]), where
    /// to the pixel it is ([`Job::estimate_map`]), and the seconds still needed to
    /// reach the settings' target error from the estimates so far ([`Job::eta`]).
    pub estimate: Option<Estimate>,
    pub estimate_map: Option<Arc<EstimateMap>>,
    pub eta: Option<f64>,
    pub camera: Camera,
    /// The scene's own camera (as loaded, before any move): where a reset goes.
    pub home_camera: Camera,
    pub scene_name: String,
    pub source: SceneSource,
    pub settings: RenderSettings,
    pub stats: serde_json::Value,
    pub seconds: f64,
    pub rays: u64,
    /// Job steps after the photon pass since the job (re)started.
    pub passes_done: u32,
    /// Final passes accumulated (the image's samples per pixel).
    pub final_passes: u32,
    pub finished: bool,
    /// What the last settings change rebuilt.
    pub rebuild: Option<String>,
    /// Increments with every settings change applied (a new error curve starts).
    pub settings_seq: u64,
    /// When the render thread published this frame (the window's latency log
    /// separates the engine's share from the frames').
    pub published: std::time::Instant,
}

/// What the render thread shares with the window.
#[derive(Default)]
pub struct Shared {
    pub frame: Mutex<Option<Arc<Frame>>>,
    /// The error that stopped the last job or scene load, shown in the window.
    pub error: Mutex<Option<String>>,
    /// The running step's progress and cancel flag.
    pub live: Mutex<Option<(ProgressReader, Arc<AtomicBool>)>>,
    /// Whether a scene is being loaded.
    pub loading: Mutex<Option<String>>,
    /// The last cache file saved or loaded, for the window to say so.
    pub notice: Mutex<Option<String>>,
    pub paused: AtomicBool,
}

impl Shared {
    pub fn progress(&self) -> Option<ProgressSnapshot> {
        lock(&self.live).as_ref().map(|(p, _)| p())
    }

    /// Asks the running step to return early (the job applies pending messages next).
    pub fn interrupt(&self) {
        if let Some((_, c)) = lock(&self.live).as_ref() {
            c.store(true, Ordering::Relaxed);
        }
    }
}

/// Locks a mutex, taking the data even if a panicking thread poisoned it.
pub fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Starts the render thread; returns the sender its controls go to. The job's
/// parallel loops run on their own pool of `threads` threads, by default one core
/// short of all, so a window keeps a core to draw with (on one core they share it).
/// The re-read after a change of K, a scene's load and its first look run on every
/// core instead (a burst pool): they are short, and the window is waiting for their
/// image, not drawing.
pub fn spawn(
    shared: Arc<Shared>,
    repaint: Arc<dyn Fn() + Send + Sync>,
    threads: Option<usize>,
) -> std::io::Result<Sender<Control>> {
    let (tx, rx) = std::sync::mpsc::channel();
    let threads =
        threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()).saturating_sub(1)).max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("render-{i}"))
        .build()
        .map_err(std::io::Error::other)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let burst = (cores > threads)
        .then(|| {
            rayon::ThreadPoolBuilder::new().num_threads(cores).thread_name(|i| format!("render-burst-{i}")).build()
        })
        .transpose()
        .map_err(std::io::Error::other)?;
    std::thread::Builder::new()
        .name("render".into())
        .spawn(move || pool.install(|| Worker::new(shared, repaint, rx, burst).run()))?;
    Ok(tx)
}

/// Runs `f` on `burst` (the pool of every core, where there are more cores than
/// the job's threads), else on the calling thread: for work the window waits on,
/// with nothing else to draw.
fn on_every_core<R: Send>(burst: Option<&rayon::ThreadPool>, f: impl FnOnce() -> R + Send) -> R {
    match burst {
        Some(pool) => pool.install(f),
        None => f(),
    }
}

struct Worker {
    shared: Arc<Shared>,
    repaint: Arc<dyn Fn() + Send + Sync>,
    rx: Receiver<Control>,
    /// Every core, for a change of settings's re-read (see [`spawn`]); `None` where
    /// the job's pool has them all.
    burst: Option<rayon::ThreadPool>,
    job: Option<Job>,
    scene: Option<(Arc<Scene>, SceneSource)>,
    /// The loaded scene's own camera.
    home_camera: Option<Camera>,
    /// The newest camera asked for and not yet applied: moves arriving together are
    /// applied once, after the messages before them.
    pending_camera: Option<Camera>,
    paused: bool,
    stop_after: Option<u32>,
    run: u64,
    seq: u64,
    records_seq: u64,
    passes: u32,
    finished: bool,
    rebuild: Option<String>,
    settings_seq: u64,
    depth: Arc<Vec<f32>>,
}

impl Worker {
    fn new(
        shared: Arc<Shared>,
        repaint: Arc<dyn Fn() + Send + Sync>,
        rx: Receiver<Control>,
        burst: Option<rayon::ThreadPool>,
    ) -> Self {
        Self {
            shared,
            repaint,
            rx,
            burst,
            job: None,
            scene: None,
            home_camera: None,
            pending_camera: None,
            paused: false,
            stop_after: None,
            run: 0,
            seq: 0,
            records_seq: 0,
            passes: 0,
            finished: false,
            rebuild: None,
            settings_seq: 0,
            depth: Arc::new(Vec::new()),
        }
    }

    fn idle(&self) -> bool {
        self.job.is_none() || self.paused || self.finished || self.stop_after.is_some_and(|n| self.passes >= n)
    }

    fn run(mut self) {
        loop {
            // Apply every pending message; block when there is nothing to do.
            loop {
                let msg = if self.idle() && self.pending_camera.is_none() {
                    match self.rx.recv() {
                        Ok(m) => m,
                        Err(_) => return,
                    }
                } else {
                    match self.rx.try_recv() {
                        Ok(m) => m,
                        Err(TryRecvError::Empty) => break,
                        Err(TryRecvError::Disconnected) => return,
                    }
                };
                if !self.handle(msg) {
                    return;
                }
            }
            if let Some(c) = self.pending_camera.take() {
                self.set_camera(c);
            }
            if !self.idle() {
                self.step();
            }
        }
    }

    /// Applies one message; false to quit.
    fn handle(&mut self, msg: Control) -> bool {
        match msg {
            Control::Quit => return false,
            Control::Pause(p) => {
                self.paused = p;
                self.shared.paused.store(p, Ordering::Relaxed);
                self.publish();
            }
            Control::StopAfter(n) => self.stop_after = n,
            Control::LoadCache(path) => {
                self.apply_pending_camera();
                self.load_cache(&path);
            }
            Control::SaveCache(path) => {
                self.apply_pending_camera();
                self.save_cache(&path);
            }
            Control::SetCamera(camera) => self.pending_camera = Some(camera),
            Control::Restart => {
                if let (Some((scene, _)), Some(job)) = (&self.scene, &self.job) {
                    let (scene, settings) = (scene.clone(), job.settings().clone());
                    self.start(scene, settings);
                }
            }
            Control::Open(source, overrides) => {
                self.pending_camera = None;
                self.open(source, &overrides);
            }
            Control::Settings(s) => {
                if let Some(job) = &mut self.job {
                    if let Err(e) = s.validate() {
                        *lock(&self.shared.error) = Some(format!("{e} (not applied)"));
                        (self.repaint)();
                        return true;
                    }
                    let applied = on_every_core(self.burst.as_ref(), || guarded(|| job.set_settings(s)));
                    match applied {
                        Ok(what) => {
                            *lock(&self.shared.error) = None;
                            self.rebuild = Some(what.name().to_string());
                            if what != Rebuild::Nothing {
                                // The job went back to its first stage.
                                self.settings_seq += 1;
                                self.finished = false;
                                self.passes = 0;
                            }
                            self.publish();
                        }
                        Err(e) => self.fail(e),
                    }
                }
            }
        }
        true
    }

    fn load_cache(&mut self, path: &std::path::Path) {
        let Some(job) = &mut self.job else { return };
        match super::cache_file::load(path, job.scene(), job.settings()) {
            Ok(records) => {
                let n = records.len();
                job.preload(records);
                *lock(&self.shared.notice) = Some(format!("loaded {n} records from {}", path.display()));
                self.publish();
            }
            Err(e) => {
                *lock(&self.shared.error) = Some(format!("cache not loaded: {e}"));
                (self.repaint)();
            }
        }
    }

    fn apply_pending_camera(&mut self) {
        if let Some(c) = self.pending_camera.take() {
            self.set_camera(c);
        }
    }

    /// Starts a job at `camera` that keeps every record and the photon maps. The
    /// first frame is published after its first step, so the window keeps showing
    /// the last view, not a black one, while the camera moves.
    fn set_camera(&mut self, camera: Camera) {
        let (Some(job), Some((scene, source))) = (&self.job, &self.scene) else { return };
        if job.scene().camera == camera {
            return;
        }
        let (records, settings, maps) = (job.records(), job.settings().clone(), job.maps().cloned());
        let moved = Arc::new(Scene { camera, ..Scene::clone(scene) });
        self.scene = Some((moved.clone(), source.clone()));
        self.start_quietly(moved, settings);
        if let Some(job) = &mut self.job {
            if let Some(m) = maps {
                job.use_maps(m);
            }
            job.preload(records);
        }
    }

    fn save_cache(&mut self, path: &std::path::Path) {
        let Some(job) = &self.job else { return };
        let records = job.records();
        match super::cache_file::save(path, job.scene(), job.settings(), &records) {
            Ok(()) => {
                let msg = format!("saved {} records to {}", records.len(), path.display());
                *lock(&self.shared.notice) = Some(msg);
            }
            Err(e) => *lock(&self.shared.error) = Some(format!("cache not saved: {e}")),
        }
        (self.repaint)();
    }

    fn open(&mut self, source: SceneSource, overrides: &Overrides) {
        *lock(&self.shared.loading) = Some(source.label());
        *lock(&self.shared.frame) = None;
        *lock(&self.shared.live) = None;
        self.job = None;
        (self.repaint)();
        let loaded = match &source {
            SceneSource::Builtin => guarded(|| (Scene::builtin_cornell_box(), RenderSettings::default())),
            SceneSource::Path(p) => on_every_core(self.burst.as_ref(), || guarded(|| crate::settings::load(p)))
                .and_then(|r| r.map_err(|e| format!("cannot open the scene: {e}"))),
        };
        *lock(&self.shared.loading) = None;
        let started = loaded.and_then(|(scene, file)| {
            let settings = interactive_settings(&file, overrides).map_err(|e| format!("{e:#}"))?;
            Ok((scene, settings))
        });
        match started {
            Ok((scene, settings)) => {
                let scene = Arc::new(scene);
                self.home_camera = Some(scene.camera.clone());
                self.scene = Some((scene.clone(), source));
                *lock(&self.shared.error) = None;
                self.start(scene, settings);
            }
            Err(e) => self.fail(e),
        }
    }

    fn start(&mut self, scene: Arc<Scene>, settings: RenderSettings) {
        self.start_quietly(scene, settings);
        self.publish();
    }

    /// [`Worker::start`] without publishing the new job's first (empty) frame.
    fn start_quietly(&mut self, scene: Arc<Scene>, settings: RenderSettings) {
        self.run += 1;
        self.passes = 0;
        self.finished = false;
        self.rebuild = None;
        self.settings_seq += 1;
        match guarded(|| {
            let mut job = Job::new(scene, settings);
            job.set_preview(true);
            job
        }) {
            Ok(job) => {
                *lock(&self.shared.live) = Some((progress_reader(&job), job.cancel_flag()));
                self.depth = Arc::new(job.depth().to_vec());
                self.job = Some(job);
                *lock(&self.shared.error) = None;
            }
            Err(e) => self.fail(e),
        }
    }

    fn step(&mut self) {
        let Some(job) = &mut self.job else { return };
        let cancel = job.cancel_flag();
        cancel.store(false, Ordering::Relaxed);
        // The first look and the photon pass are not counted as passes (`StopAfter`).
        let photon = matches!(job.stage(), Stage::Glance | Stage::Photons);
        // The first look runs on every core, as the re-read does: the window has
        // nothing to draw until it is done.
        let burst = self.burst.as_ref().filter(|_| job.stage() == Stage::Glance);
        let result = on_every_core(burst, || guarded(|| job.step()));
        match result {
            Ok(more) => {
                let cancelled = cancel.swap(false, Ordering::Relaxed);
                if !cancelled && !photon {
                    self.passes += 1;
                }
                if !more && !cancelled {
                    self.finished = job.finished();
                }
                *lock(&self.shared.live) = Some((progress_reader(job), job.cancel_flag()));
                self.publish();
            }
            Err(e) => self.fail(e),
        }
    }

    fn fail(&mut self, e: String) {
        self.job = None;
        *lock(&self.shared.live) = None;
        *lock(&self.shared.error) = Some(e);
        (self.repaint)();
    }

    fn publish(&mut self) {
        let Some(job) = &self.job else { return };
        let Some((_, source)) = &self.scene else { return };
        let snapshot = guarded(|| {
            let records = job.records();
            let depth = job.depth();
            let depth = if depth.len() == self.depth.len()
                && depth.iter().zip(self.depth.iter()).all(|(a, b)| a.to_bits() == b.to_bits())
            {
                None
            } else {
                Some(depth.to_vec())
            };
            let lookups = Arc::new(job.lookups().to_vec());
            let target = job.settings().target_error as f64;
            let estimate = (job.estimate().cloned(), job.estimate_map(), job.eta(target));
            (finite_image(job), records, depth, lookups, job.render_stats(), job.passes_done(), estimate)
        });
        let (image, records, depth, lookups, stats, final_passes, (estimate, estimate_map, eta)) = match snapshot {
            Ok(s) => s,
            Err(e) => return self.fail(e),
        };
        let previous = lock(&self.shared.frame).clone();
        // The same records as last published: share them (the overlay keeps its buffer).
        let records = match previous.as_ref().filter(|p| p.records.as_slice() == records.as_slice()) {
            Some(prev) => prev.records.clone(),
            None => {
                self.records_seq += 1;
                Arc::new(records)
            }
        };
        if let Some(d) = depth {
            self.depth = Arc::new(d);
        }
        self.seq += 1;
        let frame = Frame {
            scene: job.scene().clone(),
            run: self.run,
            seq: self.seq,
            records_seq: self.records_seq,
            image: Arc::new(image),
            has_image: job.has_image(),
            records,
            depth: self.depth.clone(),
            lookups,
            estimate,
            estimate_map,
            eta,
            camera: job.scene().camera.clone(),
            home_camera: self.home_camera.clone().unwrap_or_else(|| job.scene().camera.clone()),
            scene_name: source.label(),
            source: source.clone(),
            settings: job.settings().clone(),
            stats: serde_json::to_value(&stats).unwrap_or(serde_json::Value::Null),
            seconds: stats.seconds,
            rays: stats.rays,
            passes_done: self.passes,
            final_passes,
            finished: self.finished,
            rebuild: self.rebuild.clone(),
            settings_seq: self.settings_seq,
            published: std::time::Instant::now(),
        };
        *lock(&self.shared.frame) = Some(Arc::new(frame));
        (self.repaint)();
    }
}

/// What the cache uses at a pixel ([`Frame::covering`]).
pub struct Covering {
    /// Where the lookup is made: the pixel centre's camera ray followed through
    /// mirrors and glass to its first diffuse hit.
    pub point: Vec3A,
    /// The unperturbed normal there, facing the ray (what the weights use).
    pub normal: Vec3A,
    /// The records valid there: (index into [`Frame::records`], weight), heaviest
    /// first.
    pub records: Vec<(usize, f32)>,
}

impl Frame {
    /// The weighting the image's latest final pass used: the settings' K as the
    /// passes grew it ([`crate::irradiance::IcSettings::k_growth`]), which the
    /// overlay and the read-out draw records with.
    pub fn weighting(&self) -> crate::irradiance::Weighting {
        self.settings.ic.weighting_at(self.final_passes.saturating_sub(1))
    }

    /// The records the cache's lookup uses at pixel (x, y) with the frame's
    /// weighting ([`crate::irradiance::Weighting::valid_records`]: the weight, the
    /// in-front test and the leak test), or `None` where the pixel's ray finds no
    /// diffuse surface. Through glass, the path is the one a fixed random stream of
    /// the pixel picks.
    pub fn covering(&self, x: u32, y: u32) -> Option<Covering> {
        let cam = &self.camera;
        let ray = Ray::new(cam.eye, cam.direction(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)), 0.0, f32::INFINITY);
        let mut ctx = SampleContext::new(Rng::new(0, u64::from(x), u64::from(y)));
        let (dh, _) = first_diffuse(&self.scene, ray, MAX_SPECULAR, &mut ctx);
        let dh = dh?;
        let (point, normal) = crate::irradiance::cache::key(&dh.hit, dh.n_g, dh.n_s, self.settings.ic.base_surface);
        let records = self.weighting().valid_records(&self.scene, &self.records, point, normal);
        Some(Covering { point, normal, records })
    }
}

/// Reads `job`'s progress from another thread.
fn progress_reader(job: &Job) -> ProgressReader {
    let p = job.progress();
    Arc::new(move || p.snapshot())
}

/// The job's image with any non-finite pixel (a bug's mark, never expected) black,
/// so a reader never shows or saves one.
fn finite_image(job: &Job) -> Image {
    let mut img = job.image();
    for p in &mut img.pixels {
        if !p.is_finite() {
            *p = glam::Vec3A::ZERO;
        }
    }
    img
}

/// Runs `f`, turning a panic into an error message.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let start = Instant::now();
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        format!("the render job failed after {:.1}s: {msg}", start.elapsed().as_secs_f64())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_panic_becomes_an_error_message() {
        let r: Result<(), String> = guarded(|| panic!("boom at step 3"));
        let e = r.unwrap_err();
        assert!(e.contains("boom at step 3"), "{e}");
        assert_eq!(guarded(|| 7), Ok(7));
    }

    /// Waits until `f` holds (polling), at most `secs`.
    fn wait_for(secs: u64, mut f: impl FnMut() -> bool) -> bool {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(secs) {
            if f() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }

    #[test]
    fn the_render_thread_publishes_frames_and_survives_a_broken_scene() {
        let shared = Arc::new(Shared::default());
        let repaints = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let r = repaints.clone();
        let tx = spawn(shared.clone(), Arc::new(move || _ = r.fetch_add(1, Ordering::Relaxed)), None).unwrap();
        let dir = std::env::temp_dir().join(format!("icpreview-worker-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n").unwrap();
        let camera =
            r#"{"eye": [0, 0, 3], "target": [0, 0, 0], "up": [0, 1, 0], "vfov_deg": 40, "width": 8, "height": 8}"#;
        std::fs::write(dir.join("camera.json"), camera).unwrap();
        tx.send(Control::Open(SceneSource::Path(dir.join("bad.obj")), Overrides::default())).unwrap();
        assert!(wait_for(30, || lock(&shared.error).is_some()), "the load error is published");
        let e = lock(&shared.error).clone().unwrap();
        assert!(e.contains("bad.obj:2"), "the error names the file and line: {e}");
        assert!(lock(&shared.frame).is_none());
        // The thread lives on: a good scene renders, and stops after the passes asked.
        let few = Overrides {
            photons: Some(2000),
            caustic_photons: Some(0),
            samples_per_record: Some(16),
            ..Overrides::default()
        };
        tx.send(Control::StopAfter(Some(2))).unwrap();
        tx.send(Control::Open(SceneSource::Builtin, few)).unwrap();
        let done = || lock(&shared.frame).as_ref().is_some_and(|f| f.passes_done >= 2);
        assert!(wait_for(120, done), "two passes published");
        assert!(lock(&shared.error).is_none(), "a successful load clears the error");
        let f = lock(&shared.frame).clone().unwrap();
        assert!(f.image.is_finite());
        assert!(!f.records.is_empty(), "the prepass made records");
        assert_eq!(f.depth.len(), (f.camera.width * f.camera.height) as usize);
        assert!(repaints.load(Ordering::Relaxed) > 0);
        // Stopped: no further frames.
        std::thread::sleep(Duration::from_millis(300));
        assert_eq!(lock(&shared.frame).as_ref().unwrap().seq, f.seq);
        // A K change re-interpolates and says so.
        let mut s = f.settings.clone();
        assert_eq!((s.ic.enabled, s.photons.photons, s.ic.samples_per_record), (true, 2000, 16), "the overrides apply");
        s.ic.weighting = crate::irradiance::Weighting::Tl { k: 2.0 };
        tx.send(Control::Settings(s)).unwrap();
        let changed = || lock(&shared.frame).as_ref().is_some_and(|g| g.settings_seq > f.settings_seq);
        assert!(wait_for(60, changed));
        let g = lock(&shared.frame).clone().unwrap();
        assert!(g.rebuild.as_deref().unwrap_or("").contains("re-interpolated"), "{:?}", g.rebuild);
        tx.send(Control::Quit).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
