//! `icpreview bench`: speed against error over the cache's settings, against a
//! converged reference.

use anyhow::{Context, Result, bail};
use clap::Args;
use icpreview::metrics;
use icpreview::render::Image;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    /// Scene (as for `render`); rendered at the reference's resolution.
    pub scene: PathBuf,
    /// Converged reference image (.exr/.hdr).
    #[arg(long)]
    pub reference: PathBuf,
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
    let BenchArgs { scene, reference, out, quick, target, mitsuba, settings: overrides } = args;
    let (quick, target, mitsuba) = (*quick, *target, *mitsuba);
    let reference_img = Image::load(reference)?;
    let (mut scene, mut settings) = super::load_scene(Some(scene))?;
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
    let report = metrics::bench::run(&scene, &settings, &reference_img, quick, mitsuba, &|line| eprintln!("{line}"))?;
    metrics::bench::write(out, &report)?;
    println!("{}", metrics::bench::table(&report, target));
    println!("wrote {}/results.csv, error-vs-time.png/.svg, records-vs-k, error-vs-records .png/.svg", out.display());
    Ok(())
}
