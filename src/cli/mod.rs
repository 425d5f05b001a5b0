//! The command line: its arguments and one function per subcommand, over the
//! library. Owns: parsing, the checks of the flags that are not render settings
//! (outputs, sizes, threads), progress bars and the summaries printed.
//!
//! - [`render`]: render a scene headless to an image file;
//! - `bench` (with the `bench` feature, a default): speed against error over the
//!   cache's settings;
//! - [`images`]: `compare` an image against a reference, merge halves into a
//!   `reference`.

#[cfg(feature = "bench")]
mod bench;
mod images;
mod render;

use anyhow::Result;
use clap::{Parser, Subcommand};
use icpreview::scene::Scene;
use icpreview::settings::RenderSettings;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "icpreview", version, about = "Irradiance caching inside a two-pass photon-mapping renderer")]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open a scene in the interactive viewer (the default without a subcommand).
    #[cfg(feature = "gui")]
    View(crate::app::ViewArgs),
    /// Render a scene headless to an image file (.exr, .hdr or .png).
    Render(render::RenderArgs),
    /// Speed against error: sweep the cache's K and samples per record (both
    /// weightings) beside the per-pixel gather and the path tracer; writes
    /// DIR/results.csv, error-vs-time.{png,svg}, records-vs-k.{png,svg}.
    #[cfg(feature = "bench")]
    Bench(bench::BenchArgs),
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
        /// Compare only the pixels away from edges of this scene's camera (where all
        /// five primary rays through a pixel's centre and corners hit one plane with
        /// one material), so that renderers sampling points in a pixel and the box
        /// filter agree; the images must have the camera's size.
        #[arg(long, value_name = "SCENE")]
        away_from_edges: Option<PathBuf>,
        /// With --away-from-edges: also drop the pixels within this many pixels (in x
        /// and in y) of an edge pixel.
        #[arg(long, default_value_t = 0, requires = "away_from_edges")]
        edge_margin: u32,
        /// Also write that mask as an image (white = compared, black = edge).
        #[arg(long, value_name = "FILE", requires = "away_from_edges")]
        save_mask: Option<PathBuf>,
    },
}

/// Runs the command given.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Compare { test, reference, json, away_from_edges, edge_margin, save_mask }) => {
            let scene = match &away_from_edges {
                Some(p) => Some(load_scene(Some(p))?.0),
                None => None,
            };
            images::compare(&test, &reference, json, scene.as_ref().map(|s| (s, edge_margin)), save_mask.as_deref())
        }
        Some(Command::Reference { half_a, half_b, output, spp_per_half, made_with }) => {
            images::reference(&half_a, &half_b, &output, spp_per_half, &made_with)
        }
        #[cfg(feature = "bench")]
        Some(Command::Bench(args)) => bench::run(&args),
        #[cfg(feature = "gui")]
        Some(Command::View(args)) => run_viewer(args),
        #[cfg(feature = "gui")]
        None => run_viewer(crate::app::ViewArgs { snapshot_dir: "snapshots".into(), ..Default::default() }),
        #[cfg(not(feature = "gui"))]
        None => Err(anyhow::anyhow!(
            "this icpreview was built without the window (the `gui` feature); use a subcommand: icpreview render SCENE -o out.exr"
        )),
    }
}

#[cfg(feature = "gui")]
fn run_viewer(args: crate::app::ViewArgs) -> Result<()> {
    let code = crate::app::run(args)?;
    if code != 0 {
        std::process::exit(code);
    }
    Ok(())
}

/// A scene and its settings from a path; omitted or `builtin`: the built-in
/// Cornell box with the default settings.
fn load_scene(path: Option<&Path>) -> Result<(Scene, RenderSettings)> {
    match path {
        None => Ok((Scene::builtin_cornell_box(), RenderSettings::default())),
        Some(p) if p.as_os_str() == "builtin" => Ok((Scene::builtin_cornell_box(), RenderSettings::default())),
        Some(p) => Ok(icpreview::settings::load(p)?),
    }
}
