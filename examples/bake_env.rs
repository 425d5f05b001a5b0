//! Bakes a scene file's distant lights (sky, sun, environment maps) into one
//! equirectangular map, read the way icpreview and Mitsuba 3 read an `envmap`
//! (see `icpreview::scene::distant::bake`): to give the same sky to another
//! renderer, or to make an environment map from a sky.
//!
//! ```sh
//! cargo run --release --example bake_env -- SCENE.toml OUT.(exr|hdr) [WIDTH]
//! ```
//! The map is WIDTH × (WIDTH/2 + 1) texels (default 1024).

use icpreview::render::Image;
use icpreview::scene::Scene;
use icpreview::scene::distant::bake::bake;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(scene), Some(out)) = (args.first(), args.get(1)) else {
        eprintln!("usage: bake_env SCENE.toml OUT.(exr|hdr) [WIDTH]");
        std::process::exit(2);
    };
    let width: usize = match args.get(2).map(|w| w.parse()) {
        None => 1024,
        Some(Ok(w)) if w >= 4 => w,
        Some(_) => {
            eprintln!("bake_env: WIDTH must be a whole number of at least 4");
            std::process::exit(2);
        }
    };
    let (scene, _) = match Scene::load_with::<icpreview::settings::RenderSettings>(&PathBuf::from(scene)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("bake_env: {e}");
            std::process::exit(1);
        }
    };
    let lights = scene.lights.distant();
    if lights.is_empty() {
        eprintln!("bake_env: {}: the scene has no [[lights]] to bake", scene.source.display());
        std::process::exit(1);
    }
    let height = width / 2 + 1;
    let pixels = bake(lights, width, height);
    let image = Image { width: width as u32, height: height as u32, pixels };
    if let Err(e) = image.save(&PathBuf::from(out), 0.0) {
        eprintln!("bake_env: {e}");
        std::process::exit(1);
    }
    println!("{out}: {width} × {height}, {} distant light(s) of {}", lights.len(), scene.source.display());
}
