//! The error estimate without a reference against the true error: the relMSE of
//! the job's image against the references in `references/` (their own noise
//! subtracted: E[relMSE against R] = relMSE against the truth + R's noise), at
//! every checkpoint of one progressive run.
//!
//! The CI tests run the Cornell box, the interior's path tracer and a plane whose
//! bias is known; `sweep` (ignored: about 30 minutes on 2 cores, release) runs
//! the Cornell box, Šibenik, Sponza and the interior over K and the path tracer
//! and writes `docs/bench/estimate/results.csv`, `plot` draws it:
//! `cargo test --release --test estimate -- --ignored sweep plot --nocapture`.
//! The sweep's parts are chosen by environment variables: `ESTIMATE_SCENES`,
//! `ESTIMATE_KS` and `ESTIMATE_AT` (comma-separated scenes, K and checkpoints;
//! `ESTIMATE_KS=` empty: no cache run),
//! `ESTIMATE_NOPATH` (set: no path-tracer run), `ESTIMATE_SEED` (the renders'
//! seed, for the spread from run to run) and `ESTIMATE_OUT` (the CSV's path).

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
    let noise = icpreview::metrics::reference::noise_beside(&p, &image)
        .unwrap()
        .expect("the reference's JSON holds its noise_relmse");
    (image, noise)
}

/// Runs `scene` with `settings` to the last checkpoint, comparing at each.
fn run(scene: &Path, width: u32, height: u32, s: RenderSettings, reference: &(Image, f64), at: &[u32]) -> Vec<Row> {
    let (mut sc, _) = icpreview::settings::load(scene).unwrap();
    sc.camera = sc.camera.with_size(width, height);
    let mut s = s;
    s.spp = *at.last().unwrap();
    if let Ok(seed) = std::env::var("ESTIMATE_SEED") {
        s.seed = seed.parse().unwrap();
    }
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
fn the_estimate_follows_the_true_error_on_the_cornell_box() {
    // The path tracer's estimate (noise only: it is unbiased) came within 0.90–0.99
    // of the truth at 4–256 spp over three seeds of the sweep
    // (docs/bench/estimate/path-block.csv), and its pairs of half-images within
    // 0.93–0.98 at 4 spp (scripts/noise_divisor.py): 1.25 holds it with twice that
    // room, and fails the divisor it replaced (0.76 at 4 spp). The cache's
    // estimate at 64 spp came within
    // 0.45–1.12 over four sweeps and four K against the first (one-sided)
    // reference, 0.85–1.03 and 0.85–0.96 in the two against the two-sided one; 2.5 bounds that
    // spread (the factor 1.5 is not met on this scene's cache at 4 spp: see the page).
    let scene = common::root().join("scenes/cornell-box");
    let r = reference("references/cornell-box/full_256.exr");
    for (name, s, at, factor) in
        [("path", path(&scene), vec![4, 16, 64], 1.25), ("cached", cached(&scene, None), vec![64], 2.5)]
    {
        let rows = run(&scene, 256, 256, s, &r, &at);
        assert_eq!(rows.len(), at.len());
        for row in &rows {
            eprintln!("{name} {row:?} ratio {:.3}", row.ratio());
            assert!((1.0 / factor..=factor).contains(&row.ratio()), "{name} at {} spp: {row:?}", row.spp);
            // At most a tenth of the other rays: 0.1/1.1 of all of them.
            assert!(row.cost_share <= 0.1 / 1.1 + 1e-9, "{name}: the probes cost {}", row.cost_share);
        }
    }
}

#[test]
fn the_path_tracers_estimate_follows_the_true_error_on_the_interior() {
    // The interior's lamp and window edges put bright pixels beside dark ones,
    // where a block's mean of R² is least like the pixel's. Its path tracer's
    // estimate came within 0.93–1.18 at 4–256 spp over three seeds of the sweep,
    // and its pairs of half-images within 0.92–1.27 at 4 spp
    // (scripts/noise_divisor.py): 1.4 holds that spread, and fails the divisor it
    // replaced (0.67 at 4 spp).
    let scene = common::root().join("scenes/interior");
    let r = reference("references/interior/full_192x144.exr");
    let at = [4, 16, 64];
    let rows = run(&scene, 192, 144, path(&scene), &r, &at);
    assert_eq!(rows.len(), at.len());
    for row in &rows {
        eprintln!("interior path {row:?} ratio {:.3}", row.ratio());
        assert!((1.0 / 1.4..=1.4).contains(&row.ratio()), "at {} spp: {row:?}", row.spp);
        assert_eq!((row.bias2, row.probes), (0.0, 0), "the path tracer is not probed");
    }
}

#[test]
fn the_probes_find_a_known_bias() {
    // A plane lit by the sun alone has L = ρ E cos θ / π everywhere (the sun
    // test of tests/daylight.rs). Handed an image 10 % too bright and noise-free
    // in two identical halves, the estimator must say noise 0 and relative bias²
    // (0.1 L)² / (L² + 0.01); the probes' path-traced values carry only the shadow
    // rays' and MIS's noise (none here but the rare sun-hitting bounce), which
    // they subtract. 5 % covers the probes' spread (their Var U over the groups).
    let (rho, e) = (0.5f32, 8.0f32);
    let a = 60f32.to_radians();
    let d = common::plane_scene("estimate-bias", rho, &common::sun_lights(e, a));
    let (scene, _) = icpreview::settings::load(&d.join("scene.toml")).unwrap();
    let l = rho * e * a.cos() / std::f32::consts::PI;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let biased = Image { width: w, height: h, pixels: vec![glam::Vec3A::splat(1.1 * l); (w * h) as usize] };
    let mut est = icpreview::render::estimate::Estimator::default();
    let pt = icpreview::render::PathTracer::default();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    est.add_pass(0, &biased);
    est.add_pass(1, &biased);
    let sum: Vec<_> = biased.pixels.iter().map(|p| *p * 2.0).collect();
    // A budget of 10 % of 2 M rays: about 200 k rays of probes.
    let rays = est.probe(&scene, &pt, (3, &biased), 2_000_000, &cancel).unwrap();
    assert!(rays > 0 && rays <= 200_000 + 10_000, "{rays} rays for a budget of 200 000");
    let got = est.estimate(&sum, (2, w), 1.0, 2_000_000 + rays, true).unwrap();
    let want = (0.1 * l as f64).powi(2) / ((l as f64).powi(2) + 0.01);
    assert_eq!(got.noise, 0.0, "identical halves");
    assert!((got.bias2 / want - 1.0).abs() < 0.05, "bias² {} against {want} ({} probes)", got.bias2, got.probes);
    assert!(got.probes > 10, "{got:?}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
#[ignore = "the whole sweep: release, about 30 minutes on 2 cores"]
fn sweep() {
    let root = common::root();
    let scenes: [(&str, &str, u32, u32); 4] = [
        ("cornell-box", "references/cornell-box/full_256.exr", 256, 256),
        ("sibenik", "references/sibenik/full_200x150.exr", 200, 150),
        ("sponza", "references/sponza/full_200x150.exr", 200, 150),
        ("interior", "references/interior/full_192x144.exr", 192, 144),
    ];
    let only = std::env::var("ESTIMATE_SCENES").ok();
    let at: Vec<u32> = std::env::var("ESTIMATE_AT")
        .map(|a| a.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![4, 8, 16, 32, 64, 128, 256]);
    let mut csv =
        String::from("scene,method,k,spp,seconds,true_relmse,estimated_relmse,noise,bias2,probes,cost_share,ratio\n");
    for (name, reference_path, w, h) in scenes {
        if only.as_deref().is_some_and(|o| !o.split(',').any(|s| s == name)) {
            continue;
        }
        let scene = root.join("scenes").join(name);
        let r = reference(reference_path);
        let mut runs: Vec<(String, f32, RenderSettings)> =
            if std::env::var("ESTIMATE_NOPATH").is_ok() { vec![] } else { vec![("path".into(), 0.0, path(&scene))] };
        let ks: Vec<f32> = std::env::var("ESTIMATE_KS")
            .map(|a| a.split(',').filter(|x| !x.is_empty()).map(|x| x.parse().unwrap()).collect())
            .unwrap_or(vec![0.5, 1.0, 2.0, 4.0]);
        for k in ks {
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

/// The sweep's CSV as a plot of the estimate against the truth, log–log, one
/// series per scene and method, with the line of equality and the factor 1.5
/// each side: `docs/bench/estimate/estimate-vs-truth.{svg,png}`.
#[test]
#[ignore = "draws the sweep's plot from its CSV"]
fn plot() {
    use icpreview::metrics::plot::{Plot, Series};
    let dir = common::root().join("docs/bench/estimate");
    let csv = std::fs::read_to_string(dir.join("results.csv")).expect("run the sweep first");
    let colors = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189]];
    let mut series: Vec<Series> = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let name = format!("{} {}", f[0], if f[1] == "path" { "path tracer" } else { "cache" });
        let (truth, estimate): (f64, f64) = (f[5].parse().unwrap(), f[6].parse().unwrap());
        if !(truth > 0.0 && estimate > 0.0) {
            continue;
        }
        (lo, hi) = (lo.min(truth).min(estimate), hi.max(truth).max(estimate));
        match series.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push((truth, estimate)),
            None => {
                let scene =
                    ["cornell-box", "sibenik", "sponza", "interior"].iter().position(|s| *s == f[0]).unwrap_or(4);
                let mut color = colors[scene];
                if f[1] == "path" {
                    color = color.map(|c| c / 2);
                }
                series.push(Series { name, color, points: vec![(truth, estimate)], lines: false });
            }
        }
    }
    for (name, k) in [("estimate = truth", 1.0), ("× 1.5", 1.5), ("÷ 1.5", 1.0 / 1.5)] {
        series.push(Series {
            name: name.into(),
            color: [120, 120, 120],
            points: vec![(lo, lo * k), (hi, hi * k)],
            lines: true,
        });
    }
    let plot = Plot {
        title: "estimated relMSE against the true relMSE (4–256 spp)".into(),
        x_label: "true relMSE (against references/, their noise subtracted)".into(),
        y_label: "estimated relMSE (no reference)".into(),
        series,
    };
    std::fs::write(dir.join("estimate-vs-truth.svg"), plot.svg(720, 560).unwrap()).unwrap();
    plot.png(720, 560).unwrap().save(dir.join("estimate-vs-truth.png")).unwrap();
}
