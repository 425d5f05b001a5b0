//! Time to a given error after a sun move: the records relit (kept and gathered
//! again) against a restart from nothing, on the same scene, in one run.
//!
//! ```sh
//! cargo run --release --example relight -- SCENE.toml REFERENCE.exr TURN_DEG RAISE_DEG [SPP]
//! ```
//! REFERENCE is a converged render of the scene with the lights moved
//! (`icpreview render SCENE --integrator path --turn-lights TURN --raise-sun RAISE`).
//! The relit job first renders SPP passes (default 16) under the scene's own
//! lights, then takes the move; each job's seconds count from the move (the relit
//! one) or its start (the restart). Prints one line per pass: seconds, relMSE.

use icpreview::metrics::compare;
use icpreview::render::Image;
use icpreview::render::progressive::Job;
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Steps `job` to its last pass, printing seconds and relMSE after each final pass.
fn run(label: &str, job: &mut Job, reference: &Image) {
    let start = Instant::now();
    let mut passes = job.passes_done();
    loop {
        let more = job.step();
        if job.passes_done() != passes {
            passes = job.passes_done();
            let c = compare(&job.image(), reference).expect("same size");
            println!("{label} pass {passes:3} {:8.3} s relMSE {:.4e}", start.elapsed().as_secs_f64(), c.relmse);
        }
        if !more {
            break;
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: relight SCENE.toml REFERENCE.exr TURN_DEG RAISE_DEG [SPP]");
        std::process::exit(2);
    }
    let num = |i: usize| args[i].parse::<f32>().unwrap_or_else(|_| panic!("argument {} is not a number", i + 1));
    let (turn, raise) = (num(2), num(3));
    let spp = args.get(4).map_or(16, |s| s.parse().expect("SPP is a whole number"));
    let (scene, mut s): (_, RenderSettings) =
        icpreview::settings::load(&PathBuf::from(&args[0])).unwrap_or_else(|e| panic!("{e}"));
    let reference = Image::load(&PathBuf::from(&args[1])).unwrap_or_else(|e| panic!("{e}"));
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = true;
    s.spp = spp;
    let scene = Arc::new(scene);
    let mut moved = s.clone();
    moved.lights.turn_deg = turn;
    moved.lights.sun_raise_deg = raise;

    let mut relit = Job::new(scene.clone(), s);
    relit.set_preview(false);
    while relit.step() {}
    let records = relit.records().len();
    let rebuild = relit.set_settings(moved.clone());
    println!("relit: {records} records kept ({})", rebuild.name());
    run("relit  ", &mut relit, &reference);

    let mut restart = Job::new(scene, moved);
    restart.set_preview(false);
    run("restart", &mut restart, &reference);
}
