//! The `icpreview` command: a thin shell over the library.
//!
//! - no subcommand: the interactive viewer on the built-in Cornell box;
//! - `view`: the interactive viewer on any scene (see [`app`]);
//! - `render`: render a scene headless to an image file;
//! - `compare`: error metrics of an image against a reference.

#[cfg(feature = "gui")]
mod app;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use icpreview::metrics;
use icpreview::render::{self, Image};
use icpreview::scene::Scene;
use icpreview::settings::RenderSettings;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Parser)]
#[command(name = "icpreview", version, about = "Irradiance caching inside a two-pass photon-mapping renderer")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open a scene in the interactive viewer (the default without a subcommand).
    #[cfg(feature = "gui")]
    View(app::ViewArgs),
    /// Render a scene headless to an image file (.exr, .hdr or .png).
    Render(RenderArgs),
    /// Speed against error: sweep the cache's K and samples per record (both
    /// weightings) beside the per-pixel gather and the path tracer; writes
    /// DIR/results.csv, error-vs-time.{png,svg}, records-vs-k.{png,svg}.
    Bench {
        /// Scene (as for `render`); rendered at the reference's resolution.
        scene: PathBuf,
        /// Converged reference image (.exr/.hdr).
        #[arg(long)]
        reference: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "bench")]
        out: PathBuf,
        /// Fewer sweep points (about 1–2 minutes on 2 cores for the Cornell box at 256²).
        #[arg(long)]
        quick: bool,
        /// The error target the times are read at.
        #[arg(long, default_value_t = 2e-3)]
        target: f64,
        /// The settings every run starts from (the sweep then varies its own).
        #[command(flatten)]
        settings: icpreview::settings::Overrides,
    },
    /// Merge two independent halves of a converged render (different seeds) into a
    /// reference: writes their mean to OUT and OUT's .json beside it (noise estimates
    /// from the halves' difference, means, and the command).
    Reference {
        half_a: PathBuf,
        half_b: PathBuf,
        /// The merged reference (.exr).
        #[arg(short, long)]
        output: PathBuf,
        /// Samples per pixel of each half (recorded in the JSON).
        #[arg(long)]
        spp_per_half: u32,
        /// How the halves were made (recorded in the JSON).
        #[arg(long, default_value = "")]
        made_with: String,
    },
    /// Compare an image against a reference: RMSE, relative MSE, mean ratio per channel.
    Compare {
        test: PathBuf,
        reference: PathBuf,
        /// Print the result as a JSON object.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args)]
struct RenderArgs {
    /// Scene directory, .toml scene file or .obj (with camera.json beside it);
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
    /// Exposure in stops for PNG output.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Render(args)) => cmd_render(args),
        Some(Command::Compare { test, reference, json }) => cmd_compare(&test, &reference, json),
        Some(Command::Reference { half_a, half_b, output, spp_per_half, made_with }) => {
            cmd_reference(&half_a, &half_b, &output, spp_per_half, &made_with)
        }
        Some(Command::Bench { scene, reference, out, quick, target, settings }) => {
            cmd_bench(&scene, &reference, &out, quick, target, &settings)
        }
        #[cfg(feature = "gui")]
        Some(Command::View(args)) => run_viewer(args),
        #[cfg(feature = "gui")]
        None => run_viewer(app::ViewArgs { snapshot_dir: "snapshots".into(), ..Default::default() }),
        #[cfg(not(feature = "gui"))]
        None => Err(anyhow::anyhow!(
            "this icpreview was built without the window (the `gui` feature); use a subcommand: icpreview render SCENE -o out.exr"
        )),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

#[cfg(feature = "gui")]
fn run_viewer(args: app::ViewArgs) -> Result<()> {
    let code = app::run(args)?;
    if code != 0 {
        std::process::exit(code);
    }
    Ok(())
}

fn load_scene(path: Option<&Path>) -> Result<(Scene, RenderSettings)> {
    match path {
        None => Ok((Scene::builtin_cornell_box(), RenderSettings::default())),
        Some(p) if p.as_os_str() == "builtin" => Ok((Scene::builtin_cornell_box(), RenderSettings::default())),
        Some(p) => Ok(icpreview::settings::load(p)?),
    }
}

fn cmd_render(args: RenderArgs) -> Result<()> {
    let load_start = Instant::now();
    let (mut scene, mut settings) = load_scene(args.scene.as_deref())?;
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
    if args.records.is_some() && !settings.ic.enabled {
        bail!(
            "--records: the irradiance cache's records, and the cache is off here (it needs --integrator photon --ic on)"
        );
    }
    let (w, h) = (args.width.unwrap_or(scene.camera.width), args.height.unwrap_or(scene.camera.height));
    for (name, v) in [("width", w), ("height", h)] {
        if v == 0 || v > 16_384 {
            bail!("--{name}: must be between 1 and 16384");
        }
    }
    scene.camera = scene.camera.with_size(w, h);
    if let Some(t) = args.threads {
        render::check_threads(t).map_err(|e| anyhow::anyhow!("--threads: {e}"))?;
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().context("thread pool")?;
    }
    if !args.exposure.is_finite() {
        bail!("--exposure: must be a finite number of stops, got {}", args.exposure);
    }
    let ext = args.output.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !matches!(ext.as_str(), "exr" | "hdr" | "png") {
        bail!("{}: unknown image format (use .exr, .hdr or .png)", args.output.display());
    }
    // Every output is checked before the render: writable, not a device or a
    // folder, and no two of them the same file.
    let mut outputs = vec![("-o", args.output.as_path())];
    outputs.extend(args.stats.as_deref().map(|p| ("--stats", p)));
    outputs.extend(args.records.as_deref().map(|p| ("--records", p)));
    icpreview::output::check_files(&outputs)?;
    eprintln!(
        "{}: {} triangles, {} emitters, {}×{}, {} spp, integrator {} (loaded in {:.2}s)",
        scene.name,
        scene.report.triangles,
        scene.report.emitters,
        w,
        h,
        settings.spp,
        settings.integrator.name(),
        load_start.elapsed().as_secs_f64()
    );
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:8} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let scene = std::sync::Arc::new(scene);
    let render::Rendered { image, stats, records } =
        render::render_scene(scene.clone(), settings, &|stage, done, total| {
            if bar.message() != stage {
                bar.set_message(stage.to_string());
                bar.reset_eta();
            }
            bar.set_length(total);
            bar.set_position(done);
        });
    bar.finish_and_clear();
    image.save(&args.output, args.exposure)?;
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
            "irradiance cache: {} records (per pass {:?}), {} lookups, {} failures, {} negative extrapolations clamped; prepass {:.2}s, final {:.2}s",
            ic.records,
            ic.records_per_pass,
            ic.lookups.lookups,
            ic.lookups.failures,
            ic.lookups.negative_clamps,
            ic.seconds_prepass,
            ic.seconds_final
        );
    }
    if let Some(path) = &args.records {
        icpreview::irradiance::write_records_csv(path, &records)?;
    }
    if stats.discarded_samples > 0 {
        eprintln!("warning: {} samples were NaN/inf and were discarded", stats.discarded_samples);
    }
    if let Some(path) = &args.stats {
        let json = serde_json::to_vec_pretty(&stats)?;
        icpreview::output::write_atomic(path, &json)?;
    }
    Ok(())
}

fn cmd_bench(
    scene: &Path,
    reference: &Path,
    out: &Path,
    quick: bool,
    target: f64,
    overrides: &icpreview::settings::Overrides,
) -> Result<()> {
    let reference_img = Image::load(reference)?;
    let (mut scene, mut settings) = load_scene(Some(scene))?;
    scene.camera = scene.camera.with_size(reference_img.width, reference_img.height);
    // The bench's runs use the photon integrator with the cache (its path-tracer
    // and per-pixel-gather runs are derived from them), so its flags apply to that.
    settings.integrator = icpreview::settings::IntegratorKind::Photon;
    settings.ic.enabled = true;
    overrides.apply(&mut settings)?;
    if !(target.is_finite() && target > 0.0) {
        bail!("--target: must be a positive number, got {target}");
    }
    icpreview::output::check_dir(out).context("--out")?;
    let files = metrics::bench::files(out);
    icpreview::output::check_files(&files.iter().map(|f| ("--out", f.as_path())).collect::<Vec<_>>())?;
    let scene = std::sync::Arc::new(scene);
    eprintln!(
        "bench {} at {}×{} on {} threads{}",
        scene.name,
        reference_img.width,
        reference_img.height,
        rayon::current_num_threads(),
        if quick { " (quick)" } else { "" }
    );
    let report = metrics::bench::run(&scene, &settings, &reference_img, quick, &|line| eprintln!("{line}"))?;
    metrics::bench::write(out, &report)?;
    println!("{}", metrics::bench::table(&report, target));
    println!("wrote {}/results.csv, error-vs-time.png/.svg, records-vs-k, error-vs-records .png/.svg", out.display());
    Ok(())
}

fn cmd_reference(a: &Path, b: &Path, out: &Path, spp_per_half: u32, made_with: &str) -> Result<()> {
    let (ia, ib) = (Image::load(a)?, Image::load(b)?);
    let (mean, info) = metrics::reference::merge(&ia, &ib, spp_per_half, made_with)
        .with_context(|| format!("{} and {}", a.display(), b.display()))?;
    icpreview::output::check_files(&[("-o", out), ("-o (its .json)", &out.with_extension("json"))])?;
    mean.save(out, 0.0)?;
    let json = serde_json::to_vec_pretty(&info)?;
    icpreview::output::write_atomic(&out.with_extension("json"), &json)?;
    println!(
        "{}: {} spp, noise RMSE {:.3e}, relMSE {:.3e}, mean {:.4} / {:.4} / {:.4}, halves A/B {:.4} / {:.4} / {:.4}",
        out.display(),
        info.spp,
        info.noise_rmse,
        info.noise_relmse,
        info.mean[0],
        info.mean[1],
        info.mean[2],
        info.halves_ratio[0],
        info.halves_ratio[1],
        info.halves_ratio[2]
    );
    Ok(())
}

fn cmd_compare(test: &Path, reference: &Path, json: bool) -> Result<()> {
    let t = Image::load(test)?;
    let r = Image::load(reference)?;
    let c = metrics::compare(&t, &r).with_context(|| format!("{} vs {}", test.display(), reference.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        println!("size        {}×{}", c.width, c.height);
        println!("rmse        {:.6}", c.rmse);
        println!("relmse      {:.6e}", c.relmse);
        let r = c.mean_ratio.map(|r| r.map_or("undefined".to_string(), |v| format!("{v:.4}")));
        println!("mean ratio  {} {} {}", r[0], r[1], r[2]);
        if c.non_finite > 0 {
            println!("non-finite  {}", c.non_finite);
        }
    }
    Ok(())
}
