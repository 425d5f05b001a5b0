//! Where a daylit scene's photons land: the share stored inside a box (the room)
//! against all stored, for photons started on the disc over the bounding sphere.
//!
//! ```sh
//! cargo run --release --example photon_share -- SCENE.toml X0 Y0 Z0 X1 Y1 Z1 [PHOTONS]
//! ```
//! A photon counts as inside when it lies strictly within the box and its surface
//! normal faces into it (the inside face of a wall, not the outside).

use glam::Vec3A;
use icpreview::photon::{PhotonMaps, PhotonSettings};
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 7 {
        eprintln!("usage: photon_share SCENE.toml X0 Y0 Z0 X1 Y1 Z1 [PHOTONS]");
        std::process::exit(2);
    }
    let f = |i: usize| args[i].parse::<f32>().expect("a number");
    let (lo, hi) = (Vec3A::new(f(1), f(2), f(3)), Vec3A::new(f(4), f(5), f(6)));
    let n: u32 = args.get(7).map_or(200_000, |s| s.parse().expect("a whole number"));
    let (scene, _) = icpreview::settings::load(&PathBuf::from(&args[0])).unwrap_or_else(|e| panic!("{e}"));
    let settings = PhotonSettings { photons: n, caustic_photons: 0, ..PhotonSettings::default() };
    let start = std::time::Instant::now();
    let maps = PhotonMaps::build(&scene, settings, 1, &|_, _| {});
    let seconds = start.elapsed().as_secs_f64();
    let centre = 0.5 * (lo + hi);
    let eps = 1e-3 * (hi - lo).max_element();
    let photons = maps.global.photons();
    let inside = photons
        .iter()
        .filter(|p| p.p.cmpgt(lo - eps).all() && p.p.cmplt(hi + eps).all() && p.n.dot(centre - p.p) > 0.0)
        .count();
    let power_in: f32 = photons
        .iter()
        .filter(|p| p.p.cmpgt(lo - eps).all() && p.p.cmplt(hi + eps).all() && p.n.dot(centre - p.p) > 0.0)
        .map(|p| p.power.x)
        .sum();
    println!(
        "{n} photon paths in {seconds:.2} s: {} stored, {inside} inside ({:.2} %), power inside {power_in:.1}",
        photons.len(),
        100.0 * inside as f64 / photons.len().max(1) as f64
    );
}
