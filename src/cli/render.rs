//! `icpreview render`: a scene headless to an image file, with a progress bar and
//! a summary of the run.

use anyhow::{Context, Result, bail};
use clap::Args;
use icpreview::render::{self, RenderStats};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct RenderArgs {
    /// Scene directory, .toml scene file, .obj (with camera.json beside it), .gltf or .glb;
    /// omitted or `builtin`: the built-in Cornell box.
    scene: Option<PathBuf>,
    /// Output image; the extension picks the format (.exr, .hdr, .png).
    #[arg(short, long, default_value = "render.exr")]
    output: PathBuf,
    #[arg(long)]
    width: Option<u32>,
    #[arg(long)]
    height: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write render statistics as JSON to this file.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// The render settings the scene file gives, overridden.
    #[command(flatten)]
    settings: icpreview::settings::Overrides,
    /// Write the cache's records to this CSV file.
    #[arg(long)]
    records: Option<PathBuf>,
    /// Render from this camera file (the scene format's camera.json) instead of the
    /// scene's camera; --width and --height still override its size.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Write the cache (its records and what they depend on) to this file when done
    /// (`icpreview::render::cache_file`), for --load-cache.
    #[arg(long)]
    save_cache: Option<PathBuf>,
    /// Start the cache from this file's records (made by --save-cache for the same
    /// scene and settings; K, the seed and the camera may differ): the prepass makes
    /// records only where none of them is valid.
    #[arg(long)]
    load_cache: Option<PathBuf>,
    /// Exposure in stops for PNG output.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
}

/// Renders as the arguments say.
pub fn run(args: RenderArgs) -> Result<()> {
    // Before the load, whose BVH build runs on the pool too (checked first: the
    // pool would start every thread asked for).
    if let Some(t) = args.threads {
        render::check_threads(t).map_err(|e| anyhow::anyhow!("--threads: {e}"))?;
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().context("thread pool")?;
    }
    let load_start = Instant::now();
    let (mut scene, mut settings) = super::load_scene(args.scene.as_deref())?;
    if scene.report.dropped_degenerate > 0 {
        eprintln!(
            "warning: dropped {} degenerate triangle(s) from {}",
            scene.report.dropped_degenerate,
            scene.source.display()
        );
    }
    for w in &scene.report.warnings {
        eprintln!("warning: {w}");
    }
    args.settings.apply(&mut settings)?;
    for (flag, given) in [
        ("--records", args.records.is_some()),
        ("--save-cache", args.save_cache.is_some()),
        ("--load-cache", args.load_cache.is_some()),
    ] {
        if given && !settings.ic.enabled {
            bail!(
                "{flag}: the irradiance cache's records, and the cache is off here (it needs --integrator photon --ic on)"
            );
        }
    }
    if let Some(path) = &args.camera {
        scene.camera = icpreview::scene::Scene::camera_from_file(path)?;
    }
    let (w, h) = (args.width.unwrap_or(scene.camera.width), args.height.unwrap_or(scene.camera.height));
    check(&args, w, h)?;
    scene.camera = scene.camera.with_size(w, h);
    let bytes = scene.geometry.bytes();
    eprintln!(
        "{}: {} triangles ({:.1} MB, {:.0} B a triangle), {} emitters, {}×{}, {} spp, integrator {} (loaded in {:.2}s)",
        scene.name,
        scene.report.triangles,
        bytes as f64 / 1e6,
        bytes as f64 / scene.report.triangles as f64,
        scene.report.emitters,
        w,
        h,
        settings.spp,
        settings.integrator.name(),
        load_start.elapsed().as_secs_f64()
    );
    let stages: Vec<String> = scene.report.stages.iter().map(|(s, t)| format!("{s} {t:.2}s")).collect();
    eprintln!("load: {}", stages.join(", "));
    let bar = progress_bar();
    let loaded = match &args.load_cache {
        Some(path) => {
            let t = Instant::now();
            let records = render::cache_file::load(path, &scene, &settings)?;
            eprintln!("loaded {} records from {} in {:.3}s", records.len(), path.display(), t.elapsed().as_secs_f64());
            records
        }
        None => Vec::new(),
    };
    let scene = std::sync::Arc::new(scene);
    let saved_settings = args.save_cache.as_ref().map(|_| settings.clone());
    let render::Rendered { image, stats, records } =
        render::render_scene_from(scene.clone(), settings, loaded, &|stage, done, total| {
            if bar.message() != stage {
                bar.set_message(stage.to_string());
                bar.reset_eta();
            }
            bar.set_length(total);
            bar.set_position(done);
        });
    bar.finish_and_clear();
    image.save(&args.output, args.exposure)?;
    summary(&args, &stats);
    if let Some(path) = &args.records {
        icpreview::irradiance::write_records_csv(path, &records)?;
    }
    if let (Some(path), Some(s)) = (&args.save_cache, &saved_settings) {
        let t = Instant::now();
        render::cache_file::save(path, &scene, s, &records)?;
        eprintln!("saved {} records to {} in {:.3}s", records.len(), path.display(), t.elapsed().as_secs_f64());
    }
    if let Some(path) = &args.stats {
        let json = serde_json::to_vec_pretty(&stats)?;
        icpreview::output::write_atomic(path, &json)?;
    }
    Ok(())
}

/// Checks the flags that are not render settings, and every output before the
/// render: writable, not a device or a folder, and no two of them the same file.
fn check(args: &RenderArgs, w: u32, h: u32) -> Result<()> {
    for (name, v) in [("width", w), ("height", h)] {
        if v == 0 || v > 16_384 {
            bail!("--{name}: must be between 1 and 16384");
        }
    }
    if let Some(t) = args.threads {
        render::check_threads(t).map_err(|e| anyhow::anyhow!("--threads: {e}"))?;
    }
    if !args.exposure.is_finite() {
        bail!("--exposure: must be a finite number of stops, got {}", args.exposure);
    }
    let ext = args.output.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !matches!(ext.as_str(), "exr" | "hdr" | "png") {
        bail!("{}: unknown image format (use .exr, .hdr or .png)", args.output.display());
    }
    let mut outputs = vec![("-o", args.output.as_path())];
    outputs.extend(args.stats.as_deref().map(|p| ("--stats", p)));
    outputs.extend(args.records.as_deref().map(|p| ("--records", p)));
    outputs.extend(args.save_cache.as_deref().map(|p| ("--save-cache", p)));
    Ok(icpreview::output::check_files(&outputs)?)
}

/// The bar the stages (photons, prepass, final passes) report into.
fn progress_bar() -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:8} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// What the render did: time, rays, the photon pass, the cache.
fn summary(args: &RenderArgs, stats: &RenderStats) {
    eprintln!(
        "rendered {} in {:.2}s: {} rays, {:.2} Mrays/s, {} threads",
        args.output.display(),
        stats.seconds,
        stats.rays,
        stats.rays as f64 / stats.seconds.max(1e-9) / 1e6,
        stats.threads
    );
    if let Some(p) = &stats.photons {
        eprintln!(
            "photon pass {:.2}s: {} global / {} caustic photons stored from {} / {} emitted; {} gather rays",
            p.seconds, p.stored_global, p.stored_caustic, p.emitted_global, p.emitted_caustic, stats.gather_rays
        );
    }
    if let Some(ic) = &stats.ic {
        eprintln!(
            "irradiance cache: {} records ({} loaded; per pass {:?}), {} lookups, {} failures, {} negative extrapolations clamped; prepass {:.2}s, final {:.2}s",
            ic.records,
            ic.records_loaded,
            ic.records_per_pass,
            ic.lookups.lookups,
            ic.lookups.failures,
            ic.lookups.negative_clamps,
            ic.seconds_prepass,
            ic.seconds_final
        );
    }
    if let Some(last) = stats.estimates.last() {
        eprintln!("{last}, without a reference");
    }
    if stats.target_error > 0.0 {
        match stats.estimated_relmse {
            Some(e) if e <= stats.target_error as f64 => {
                eprintln!("stopped at the target error {:.1e} after {} passes", stats.target_error, stats.spp)
            }
            _ => {
                eprintln!("the target error {:.1e} was not reached in {} passes (--spp)", stats.target_error, stats.spp)
            }
        }
    }
    if stats.discarded_samples > 0 {
        eprintln!("warning: {} samples were NaN/inf and were discarded", stats.discarded_samples);
    }
}
