//! Irradiance-cache and photon-map throughput on the Cornell box: cache lookups
//! (interpolations) per second over the records of a real render, records created
//! per second (one 256-ray gather plus gradients each, and the same with the Hessian
//! strategy's radii; on-CPU time, see [`OnCpu`]), and photon-map queries per second
//! (the 64-nearest search and the precomputed-irradiance lookup, on a map of 200 k
//! photon paths). `reread_k_*`: the
//! re-read after a change of K at 512² (one lookup per pixel, as the window does),
//! on one thread and on every core.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec2, Vec3A};
use icpreview::irradiance::{Cache, Creator, GatherCreator, IcSettings, PixelClamp, Site, TabellionLamorlette};
use icpreview::photon::gather::FinalGather;
use icpreview::render::progressive::Job;
use icpreview::sampling::Rng;
use icpreview::scene::Scene;
use icpreview::settings::IntegratorKind;
use obvhs::ray::Ray;
use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn cache(c: &mut Criterion) {
    let scene = Scene::builtin_cornell_box();
    let settings = icpreview::settings::RenderSettings {
        integrator: IntegratorKind::Photon,
        ic: IcSettings { enabled: true, ..IcSettings::default() },
        spp: 1,
        ..Default::default()
    };
    let scene = Arc::new(scene);
    let mut job = Job::new(scene.clone(), settings.clone());
    job.set_preview(false);
    while job.step() {}
    let records = job.records();
    let maps = job.maps().expect("photon maps").clone();
    let ic = settings.ic;
    let k = ic.weighting.k().expect("the default weighting takes K");
    let tl = TabellionLamorlette { k };
    let cache = Cache::new(scene.bounds, ic.reach(), ic.neighbor_clamp);
    for r in &records {
        cache.insert(*r);
    }
    // Primary hits at random pixels: the points the final passes look up.
    let mut rng = Rng::from_seed(5);
    let cam = &scene.camera;
    let hits: Vec<(Vec3A, Vec3A, Vec3A)> = (0..4096)
        .filter_map(|_| {
            let raster = Vec2::new(rng.uniform() * cam.width as f32, rng.uniform() * cam.height as f32);
            let d = cam.direction(raster);
            let h = scene.geometry.intersect(&Ray::new(cam.eye, d, 0.0, f32::INFINITY))?;
            let n = if h.ng.dot(d) < 0.0 { h.ng } else { -h.ng };
            Some((h.p, h.p_err, n))
        })
        .collect();
    let mut g = c.benchmark_group("cornell-box-cache");
    g.throughput(Throughput::Elements(hits.len() as u64));
    g.bench_function(format!("lookup_{}_records", records.len()), |b| {
        b.iter(|| hits.iter().filter_map(|&(p, _, n)| cache.interpolate(&tl, black_box(p), n)).count())
    });
    let creator = GatherCreator {
        maps: &maps,
        // The default gather: path-traced continuation of the gather rays.
        gather: FinalGather {
            radiance: icpreview::photon::gather::GatherRadiance::default(),
            ..FinalGather::with_rays(ic.samples_per_record as usize, true)
        },
        radius: ic.radius,
        gradients: ic.gradients,
        clamp: PixelClamp { min_px: ic.min_px, max_px: ic.max_px },
        hessian: false,
        bounce: icpreview::photon::gather::NoBounceCache,
    };
    let hessian = GatherCreator { hessian: true, ..creator };
    // As the default pipeline makes most of its records: gather paths end where the
    // cache (here the render's records) is valid (`IcSettings::bounce`).
    let ending = GatherCreator {
        maps: creator.maps,
        gather: creator.gather,
        radius: creator.radius,
        gradients: creator.gradients,
        clamp: creator.clamp,
        hessian: false,
        bounce: cache.as_bounce(tl),
    };
    let few = &hits[..64];
    g.sample_size(10);
    g.throughput(Throughput::Elements(few.len() as u64));
    bench_creation(&mut g, "create_record_256_rays", &scene, few, &creator);
    bench_creation(&mut g, "create_record_hessian_256_rays", &scene, few, &hessian);
    bench_creation(&mut g, "create_record_256_rays_ending_on_records", &scene, few, &ending);
    g.throughput(Throughput::Elements(hits.len() as u64));
    // The default pipeline stores no global photons (its gathers trace paths), so
    // the queries run on a map of the photon modes' default 200 k paths.
    let photon_settings = icpreview::photon::PhotonSettings { caustic_photons: 0, ..Default::default() };
    let maps = icpreview::photon::PhotonMaps::build(&scene, photon_settings, 1, &|_, _| {});
    assert!(!maps.global.is_empty(), "the queries need photons");
    let k = maps.settings.k_nearest as usize;
    g.bench_function("photon_knn_64", |b| {
        b.iter(|| {
            hits.iter()
                .map(|&(p, _, n)| maps.global.nearest(black_box(p), n, k, maps.max_radius).0.len())
                .sum::<usize>()
        })
    });
    g.bench_function("photon_irradiance_lookup", |b| {
        b.iter(|| {
            hits.iter()
                .map(|&(p, p_err, n)| maps.global_radiance(&scene, black_box(p), p_err, n, Vec3A::ONE).x)
                .sum::<f32>()
        })
    });
    g.finish();
    reread(c);
}

/// Records made at `sites` by `creator`, timed by the thread's on-CPU time.
fn bench_creation(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    scene: &Scene,
    sites: &[(Vec3A, Vec3A, Vec3A)],
    creator: &impl Creator,
) {
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let t0 = OnCpu::now();
            for _ in 0..iters {
                let mut rng = Rng::from_seed(6);
                black_box(
                    sites
                        .iter()
                        .map(|&(x, p_err, n)| {
                            let site = Site { x, p_err, n, pixel_size: 0.01, pass: 0 };
                            creator.create(scene, site, &mut rng).0.e.x
                        })
                        .sum::<f32>(),
                );
            }
            t0.elapsed()
        })
    });
}

/// The re-read of a 512² image of the Cornell box after K moves 3 → 1.5 and back
/// (the records of six passes at K 3), as the window's slider does it: a
/// [`Job::set_settings`] whose kept samples are looked up again, no ray traced.
fn reread(c: &mut Criterion) {
    let mut scene = Scene::builtin_cornell_box();
    scene.camera = scene.camera.with_size(512, 512);
    let at = |k: f32| icpreview::settings::RenderSettings {
        integrator: IntegratorKind::Photon,
        ic: IcSettings {
            enabled: true,
            weighting: icpreview::irradiance::Weighting::Tl { k },
            ..IcSettings::default()
        },
        spp: 6,
        ..Default::default()
    };
    let mut job = Job::new(Arc::new(scene), at(3.0));
    while job.step() {}
    let mut g = c.benchmark_group("cornell-box-reread");
    g.sample_size(10);
    g.throughput(Throughput::Elements(512 * 512));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for threads in [1, cores] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a pool");
        let mut k = 1.5;
        g.bench_function(format!("reread_k_{threads}_threads"), |b| {
            b.iter(|| {
                pool.install(|| job.set_settings(at(k)));
                k = if k == 1.5 { 3.0 } else { 1.5 };
            })
        });
    }
    g.finish();
}

/// The time the calling thread has spent on a core: the first field of
/// `/proc/thread-self/schedstat` (ns), or wall time where that is missing. The record
/// benchmarks (one thread) are timed by it, so that on a machine shared with other
/// work their ratio does not depend on how long the thread waited for a core in each;
/// on an idle machine the two agree.
enum OnCpu {
    Ns(u64),
    Wall(Instant),
}

impl OnCpu {
    fn read() -> Option<u64> {
        std::fs::read_to_string("/proc/thread-self/schedstat").ok()?.split_whitespace().next()?.parse().ok()
    }

    fn now() -> Self {
        Self::read().map_or_else(|| OnCpu::Wall(Instant::now()), OnCpu::Ns)
    }

    fn elapsed(&self) -> Duration {
        match (self, Self::read()) {
            (OnCpu::Ns(t0), Some(t1)) => Duration::from_nanos(t1.saturating_sub(*t0)),
            (OnCpu::Wall(t0), _) => t0.elapsed(),
            (OnCpu::Ns(_), None) => Duration::ZERO,
        }
    }
}

criterion_group!(benches, cache);
criterion_main!(benches);
