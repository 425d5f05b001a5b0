//! `icpreview bench`: speed against error over the cache's settings, against a
//! converged reference, or without one on each run's own error estimate.

use anyhow::{Context, Result, bail};
use clap::Args;
use icpreview::metrics;
use icpreview::render::Image;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    /// Scene (as for `render`); rendered at the reference's resolution, or the
    /// scene's (and --width/--height) without one.
    pub scene: PathBuf,
    /// Converged reference image (.exr/.hdr); without one every run's error is
    /// its own estimate (`render --stats`' estimated_relmse), flagged as such.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    #[arg(long)]
    pub width: Option<u32>,
    #[arg(long)]
    pub height: Option<u32>,
    /// Output folder.
    #[arg(long, default_value = "bench")]
    pub out: PathBuf,
    /// Fewer sweep points (about 1–2 minutes on 2 cores for the Cornell box at 256²).
    #[arg(long)]
    pub quick: bool,
    /// The error target the times are read at.
    #[arg(long, default_value_t = 2e-3)]
    pub target: f64,
    /// Mitsuba 3's path tracer as a peer at the path tracer's sample counts: `auto`
    /// (where `python3 -c "import mitsuba"` works), `off`, or `only` (the path
    /// tracer's runs and the peer's, no sweep).
    #[arg(long, value_enum, default_value_t = metrics::bench::Peer::Auto)]
    pub mitsuba: metrics::bench::Peer,
    /// The settings every run starts from (the sweep then varies its own).
    #[command(flatten)]
    pub settings: icpreview::settings::Overrides,
}

/// Runs the sweep and writes its files.
pub fn run(args: &BenchArgs) -> Result<()> {
    let BenchArgs { scene, reference, width, height, out, quick, target, mitsuba, settings: overrides } = args;
    let (quick, target, mitsuba) = (*quick, *target, *mitsuba);
    let reference_img = reference.as_deref().map(Image::load).transpose()?;
    let reference_noise = match (reference.as_deref(), &reference_img) {
        (Some(path), Some(img)) => {
            let noise = metrics::reference::noise_beside(path, img)?;
            if noise.is_none() {
                eprintln!(
                    "no {} beside the reference: its own noise stays in every figure",
                    path.with_extension("json").display()
                );
            }
            noise
        }
        _ => None,
    };
    let (mut scene, mut settings) = super::load_scene(Some(scene))?;
    let (w, h) = match &reference_img {
        Some(r) if width.is_some_and(|w| w != r.width) || height.is_some_and(|h| h != r.height) => {
            bail!("--width/--height: the runs are rendered at the reference's size, {}×{}", r.width, r.height)
        }
        Some(r) => (r.width, r.height),
        None => (width.unwrap_or(scene.camera.width), height.unwrap_or(scene.camera.height)),
    };
    if !(1..=16_384).contains(&w) || !(1..=16_384).contains(&h) {
        bail!("--width/--height: must be between 1 and 16384");
    }
    scene.camera = scene.camera.with_size(w, h);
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
    if !settings.estimate && reference_img.is_none() {
        bail!("--estimate off: without --reference the bench measures each run by its estimate");
    }
    eprintln!(
        "bench {} at {w}×{h} on {} threads{}{}",
        scene.name,
        rayon::current_num_threads(),
        if quick { " (quick)" } else { "" },
        if reference_img.is_none() { ", no reference: errors are the runs' estimates" } else { "" }
    );
    let log = |line: &str| eprintln!("{line}");
    let mut report = metrics::bench::run(&scene, &settings, reference_img.as_ref(), quick, mitsuba, &log)?;
    report.reference_noise = reference_noise;
    metrics::bench::write(out, &report)?;
    println!("{}", metrics::bench::table(&report, target));
    println!("wrote {}/results.csv, error-vs-time.png/.svg, records-vs-k, error-vs-records .png/.svg", out.display());
    Ok(())
}
