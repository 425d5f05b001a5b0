//! The cache file (`icpreview::render::cache_file`): records saved with what they
//! depend on, loaded back to resume a render or to serve another view, and bad files
//! refused with an error that names the file and says what is wrong.

mod common;
use common::*;
use glam::Vec3A;
use icpreview::irradiance::Weighting;
use icpreview::metrics::compare;
use icpreview::render::{cache_file, render_scene, render_scene_from};
use icpreview::scene::{Camera, Scene};
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::sync::Arc;

/// The built-in box at `size`², the cache on, few photons and samples.
fn setup(size: u32) -> (Arc<Scene>, RenderSettings) {
    let s = Scene::builtin_cornell_box();
    let scene = Scene { camera: s.camera.with_size(size, size), ..s };
    let mut settings = RenderSettings { integrator: IntegratorKind::Photon, spp: 8, seed: 1, ..Default::default() };
    settings.ic.enabled = true;
    (Arc::new(scene), settings)
}

#[test]
fn a_saved_cache_loads_back_whole_and_fills_only_the_holes() {
    let (scene, s) = setup(64);
    let a = render_scene(scene.clone(), s.clone(), &|_, _, _| {});
    let dir = temp_dir("cache-file-roundtrip");
    let path = dir.join("box.icc");
    cache_file::save(&path, &scene, &s, &a.records).unwrap();
    let back = cache_file::load(&path, &scene, &s).unwrap();
    assert_eq!(back, a.records, "every field of every record comes back");
    // K and the seed are not part of the key: a resumed render may change them.
    let mut s2 = s.clone();
    s2.seed = 9;
    s2.ic.weighting = Weighting::Tl { k: 1.2 };
    let b = render_scene_from(scene.clone(), s2.clone(), back, &|_, _, _| {});
    let ic = b.stats.ic.clone().unwrap();
    assert_eq!(ic.records_loaded, a.records.len());
    let scratch = render_scene(scene, s2, &|_, _, _| {}).records.len();
    let new = ic.records - ic.records_loaded;
    eprintln!("{} records loaded, {new} new; {scratch} from scratch", ic.records_loaded);
    // At a smaller K the loaded records reach further: almost nothing is missing.
    assert!(new * 10 <= scratch, "{new} new records against {scratch} from scratch");
    assert!(b.image.is_finite());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A cache made in one view serves a nearby second view: the second render makes at
/// most half the records a from-scratch render of that view makes, at no worse error
/// against the path tracer's truth of that view.
#[test]
fn a_cache_from_one_view_serves_another() {
    let (scene_a, mut s) = setup(64);
    // Refinement spends the same gathers a pass whether records were loaded or made,
    // so it is off here: what is measured is the cost of the records themselves.
    s.ic.refine = false;
    let a = render_scene(scene_a.clone(), s.clone(), &|_, _, _| {});
    let c = &scene_a.camera;
    let moved = Camera::new(c.eye + Vec3A::new(0.3, 0.1, 0.0), c.target, c.up, c.vfov_deg, c.width, c.height);
    let scene_b = Arc::new(Scene { camera: moved, ..Scene::builtin_cornell_box() });
    let dir = temp_dir("cache-file-views");
    let path = dir.join("view-a.icc");
    cache_file::save(&path, &scene_a, &s, &a.records).unwrap();
    let loaded = cache_file::load(&path, &scene_b, &s).expect("the camera is not part of the key");
    let resumed = render_scene_from(scene_b.clone(), s.clone(), loaded.clone(), &|_, _, _| {});
    // How a record made in view A serves view B: as it is. It keeps the pixel size
    // of the view that made it, so its pixel clamps stay A's (the lookup's pixel
    // floor reads the stored size too); only neighbour clamping against records new
    // in B may shrink its radius. The loaded records come first, in file order.
    for (old, now) in loaded.iter().zip(&resumed.records) {
        assert_eq!((old.p, old.n, old.pixel_size), (now.p, now.n, now.pixel_size), "record kept as it was");
        assert!(now.radius <= old.radius && now.radius > 0.0, "radius {} from {}", now.radius, old.radius);
    }
    let scratch = render_scene(scene_b.clone(), s.clone(), &|_, _, _| {});
    let ic = resumed.stats.ic.clone().unwrap();
    let new = ic.records - ic.records_loaded;
    let (truth, _, noise) = path_reference(&scene_b, 256);
    let (e_resumed, e_scratch) =
        (compare(&resumed.image, &truth).unwrap().relmse, compare(&scratch.image, &truth).unwrap().relmse);
    eprintln!(
        "view B: {new} new records (+{} loaded) against {} from scratch; relMSE {e_resumed:.3e} against \
         {e_scratch:.3e} (reference noise {noise:.1e})",
        ic.records_loaded,
        scratch.records.len()
    );
    assert!(2 * new <= scratch.records.len(), "{new} new records, {} from scratch", scratch.records.len());
    // Both images share the truth's noise; the cached renders' own error moves
    // between seeds at 8 spp, so the resumed one may be 1.25× the other's
    // (the spread: `docs/defaults.md#tests-cache-file`).
    assert!(e_resumed <= 1.25 * e_scratch + noise, "relMSE {e_resumed:.3e} resumed, {e_scratch:.3e} from scratch");
    // Less time, measured as work rather than seconds (timings do not belong in a
    // pass/fail test): the gather rays of the records made, which dominate a
    // cached render's cost, fall with the records.
    let (g_resumed, g_scratch) = (resumed.stats.gather_rays, scratch.stats.gather_rays);
    assert!(2 * g_resumed <= g_scratch, "gather rays {g_resumed} resumed, {g_scratch} from scratch");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A 32² cached render's records saved as `good.icc` in a fresh folder.
struct Saved {
    scene: Arc<Scene>,
    s: RenderSettings,
    records: Vec<icpreview::irradiance::Record>,
    dir: std::path::PathBuf,
    good: std::path::PathBuf,
    bytes: Vec<u8>,
}

fn saved(dir_name: &str) -> Saved {
    let (scene, s) = setup(32);
    let records = render_scene(scene.clone(), s.clone(), &|_, _, _| {}).records;
    let dir = temp_dir(dir_name);
    let good = dir.join("good.icc");
    cache_file::save(&good, &scene, &s, &records).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    Saved { scene, s, records, dir, good, bytes }
}

#[test]
fn bad_cache_files_are_refused_with_what_is_wrong() {
    let Saved { scene, s, records, dir, bytes, .. } = saved("cache-file-bad");
    let refused = |name: &str, content: &[u8], scene: &Scene, s: &RenderSettings, want: &str| {
        let p = dir.join(name);
        std::fs::write(&p, content).unwrap();
        let e = cache_file::load(&p, scene, s).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(want), "{name}: {e}");
    };
    let header = cache_file::HEADER_LEN;
    for cut in [0, 7, 12, 13, header, header + 1, bytes.len() / 2, bytes.len() - 1] {
        let want = if cut < 12 { "not an icpreview cache file" } else { "truncated" };
        refused(&format!("cut-{cut}.icc"), &bytes[..cut], &scene, &s, want);
    }
    refused("garbage.icc", &[0x5a; 4096], &scene, &s, "not an icpreview cache file");
    let mut newer = bytes.clone();
    newer[8] = 9;
    refused("newer.icc", &newer, &scene, &s, "version 9");
    let mut longer = bytes.clone();
    longer.extend_from_slice(b"tail");
    refused("longer.icc", &longer, &scene, &s, "4 bytes after the records");
    // Another scene's, or other settings that records depend on: what differs is said.
    let mut other = Scene::builtin_cornell_box();
    other.camera = scene.camera.clone();
    other.materials[0].kd *= 0.5;
    refused("materials.icc", &bytes, &other, &s, "the materials differ");
    let mut spr = s.clone();
    spr.ic.samples_per_record *= 2;
    refused("gather.icc", &bytes, &scene, &spr, "the gather settings differ");
    let mut photons = s.clone();
    photons.photons.caustic_photons = 1000;
    photons.photons.photons = 1000;
    refused("photons.icc", &bytes, &scene, &photons, "the photon settings differ");
    let (step, _) = icpreview::settings::load(&root().join("scenes/hard/step")).unwrap();
    refused("other-scene.icc", &bytes, &step, &s, "the geometry");
    // A record that decodes but could not have come from the cache.
    let mut bad = records.clone();
    bad[0].e.x = f32::NAN;
    let nan = dir.join("nan.icc");
    cache_file::save(&nan, &scene, &s, &bad).unwrap();
    let e = cache_file::load(&nan, &scene, &s).unwrap_err().to_string();
    assert!(e.contains("record 1"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A byte flipped anywhere in a cache file is refused, and the error says which part
/// it hit: the magic, the version, the contents' length, the checksum, or (through
/// the checksum) the contents: the keys, the settings' text and the records. A
/// flipped record byte would otherwise decode into a valid-looking record and change
/// the image silently.
#[test]
fn a_flipped_byte_in_any_part_of_a_cache_file_is_refused() {
    let Saved { scene, s, records, dir, good, bytes } = saved("cache-file-flips");
    let header = cache_file::HEADER_LEN;
    // The contents' parts: the keys come first, the settings' JSON text next, the
    // records after it to the end.
    let json = bytes.windows(2).position(|w| w == b"{\"").expect("the settings' text");
    let json_end = json + serde_json::to_string(&s).unwrap().len() - 1;
    assert_eq!(bytes[json_end], b'}');
    let spread = |lo: usize, hi: usize| (0..5).map(move |i| lo + (hi - lo) * i / 5);
    let parts: Vec<(&str, Vec<usize>, &str)> = vec![
        ("magic", spread(0, 8).collect(), "not an icpreview cache file"),
        ("version", spread(8, 12).collect(), "version"),
        ("length", spread(12, 20).collect(), "bytes"),
        ("checksum", spread(20, header).collect(), "checksum"),
        ("keys", spread(header, json).collect(), "checksum"),
        ("settings", spread(json, json_end).collect(), "checksum"),
        ("records", spread(json_end + 1, bytes.len()).collect(), "checksum"),
    ];
    for (part, at, want) in parts {
        for i in at {
            let mut flipped = bytes.clone();
            flipped[i] ^= 0x10;
            let p = dir.join(format!("{part}-{i}.icc"));
            std::fs::write(&p, &flipped).unwrap();
            let e = cache_file::load(&p, &scene, &s).unwrap_err().to_string();
            assert!(e.contains(&format!("{part}-{i}.icc")) && e.contains(want), "{part} byte {i}: {e}");
        }
    }
    assert_eq!(cache_file::load(&good, &scene, &s).unwrap(), records);
    let _ = std::fs::remove_dir_all(&dir);
}
