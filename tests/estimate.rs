//! The error estimate without a reference against the true error: the relMSE of
//! the job's image against the references in `references/` (their own noise
//! subtracted: E[relMSE against R] = relMSE against the truth + R's noise), at
//! every checkpoint of one progressive run.
//!
//! The CI test runs the Cornell box; `sweep` (ignored: about 40 minutes on 2
//! cores, release) runs the Cornell box, Šibenik, Sponza and the interior over
//! K and the path tracer and writes `docs/bench/estimate/results.csv`:
//! `cargo test --release --test estimate -- --ignored --nocapture`.

mod common;

use icpreview::irradiance::Weighting;
use icpreview::metrics;
use icpreview::render::Image;
use icpreview::render::progressive::Job;
use icpreview::settings::{IntegratorKind, RenderSettings};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

/// One checkpoint of a run.
#[derive(Debug)]
struct Row {
    spp: u32,
    seconds: f64,
    /// relMSE against the reference, less the reference's own noise.
    truth: f64,
    estimate: f64,
    noise: f64,
    bias2: f64,
    probes: usize,
    cost_share: f64,
}

impl Row {
    fn ratio(&self) -> f64 {
        self.estimate / self.truth
    }
}

/// A reference image and its noise relMSE (from the JSON beside it).
fn reference(path: &str) -> (Image, f64) {
    let p = common::root().join(path);
    let image = Image::load(&p).unwrap();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(p.with_extension("json")).unwrap()).unwrap_or_default();
    // The Cornell box's reference notes its noise in its README (3.8e-5 relMSE)
    // rather than in its JSON.
    let noise = json["noise_relmse"].as_f64().unwrap_or(3.8e-5);
    (image, noise)
}

/// Runs `scene` with `settings` to the last checkpoint, comparing at each.
fn run(scene: &Path, width: u32, height: u32, s: RenderSettings, reference: &(Image, f64), at: &[u32]) -> Vec<Row> {
    let (mut sc, _) = icpreview::settings::load(scene).unwrap();
    sc.camera = sc.camera.with_size(width, height);
    let mut s = s;
    s.spp = *at.last().unwrap();
    let mut job = Job::new(Arc::new(sc), s);
    job.set_preview(false);
    let mut rows = Vec::new();
    loop {
        let more = job.step();
        let n = job.passes_done();
        if at.contains(&n) && rows.iter().all(|r: &Row| r.spp != n) {
            let c = metrics::compare(&job.image(), &reference.0).unwrap();
            let e = job.estimate().expect("an estimate after two passes").clone();
            rows.push(Row {
                spp: n,
                seconds: e.seconds,
                truth: c.relmse - reference.1,
                estimate: e.relmse,
                noise: e.noise,
                bias2: e.bias2,
                probes: e.probes,
                cost_share: e.cost_share,
            });
        }
        if !more {
            break;
        }
    }
    rows
}

/// The default pipeline of a scene file: the photon integrator with the cache.
fn cached(scene: &Path, k: Option<f32>) -> RenderSettings {
    let (_, mut s) = icpreview::settings::load(scene).unwrap();
    s.integrator = IntegratorKind::Photon;
    s.ic.enabled = true;
    if let Some(k) = k {
        s.ic.weighting = Weighting::Tl { k };
    }
    s
}

fn path(scene: &Path) -> RenderSettings {
    let (_, mut s) = icpreview::settings::load(scene).unwrap();
    s.integrator = IntegratorKind::Path;
    s.ic.enabled = false;
    s
}

#[test]
fn the_estimate_is_within_a_factor_of_1_5_of_the_true_error_on_the_cornell_box() {
    let scene = common::root().join("scenes/cornell-box");
    let r = reference("references/cornell-box/full_256.exr");
    let at = [4, 16, 64];
    for (name, s) in [("cached", cached(&scene, None)), ("path", path(&scene))] {
        let rows = run(&scene, 256, 256, s, &r, &at);
        for row in &rows {
            eprintln!("{name} {row:?} ratio {:.3}", row.ratio());
            // The factor the issue asks for; the estimate's own spread over seeds
            // (docs/results/estimate.md) is well inside it.
            assert!((1.0 / 1.5..=1.5).contains(&row.ratio()), "{name} at {} spp: {row:?}", row.spp);
            assert!(row.cost_share <= 0.1 / 1.1 + 1e-9, "{name}: the probes cost {}", row.cost_share);
        }
        assert_eq!(rows.len(), at.len());
    }
}

#[test]
#[ignore = "the whole sweep: release, about 40 minutes on 2 cores"]
fn sweep() {
    let root = common::root();
    let scenes: [(&str, &str, u32, u32); 4] = [
        ("cornell-box", "references/cornell-box/full_256.exr", 256, 256),
        ("sibenik", "references/sibenik/full_200x150.exr", 200, 150),
        ("sponza", "references/sponza/full_200x150.exr", 200, 150),
        ("interior", "references/interior/full_192x144.exr", 192, 144),
    ];
    let only = std::env::var("ESTIMATE_SCENES").ok();
    let at = [4, 8, 16, 32, 64, 128, 256];
    let mut csv =
        String::from("scene,method,k,spp,seconds,true_relmse,estimated_relmse,noise,bias2,probes,cost_share,ratio\n");
    for (name, reference_path, w, h) in scenes {
        if only.as_deref().is_some_and(|o| !o.split(',').any(|s| s == name)) {
            continue;
        }
        let scene = root.join("scenes").join(name);
        let r = reference(reference_path);
        let mut runs: Vec<(String, f32, RenderSettings)> = vec![("path".into(), 0.0, path(&scene))];
        for k in [0.5, 1.0, 2.0, 4.0] {
            runs.push(("cache".into(), k, cached(&scene, Some(k))));
        }
        for (method, k, s) in runs {
            for row in run(&scene, w, h, s, &r, &at) {
                eprintln!("{name} {method} K {k}: {row:?} ratio {:.3}", row.ratio());
                writeln!(
                    csv,
                    "{name},{method},{k},{},{:.3},{:.4e},{:.4e},{:.4e},{:.4e},{},{:.4},{:.3}",
                    row.spp,
                    row.seconds,
                    row.truth,
                    row.estimate,
                    row.noise,
                    row.bias2,
                    row.probes,
                    row.cost_share,
                    row.ratio()
                )
                .unwrap();
            }
        }
    }
    let out = std::env::var("ESTIMATE_OUT").unwrap_or_else(|_| "docs/bench/estimate/results.csv".into());
    let out = root.join(out);
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    std::fs::write(&out, csv).unwrap();
    eprintln!("wrote {}", out.display());
}
