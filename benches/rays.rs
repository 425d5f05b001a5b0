//! Ray throughput of the BVH: closest-hit and occlusion queries, on the Cornell box
//! and on Šibenik (~74k triangles, `scenes/sibenik`).
//!
//! The rays are those a renderer really traces: primary rays through every pixel,
//! and incoherent diffuse bounce rays (cosine-distributed) from their hits; the
//! occlusion rays are shadow rays from those hits to light samples.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec2;
use icpreview::sampling::{Rng, cosine_hemisphere, to_world};
use icpreview::scene::Scene;
use obvhs::ray::Ray;
use std::hint::black_box;
use std::path::Path;

struct Workload {
    closest: Vec<Ray>,
    shadow: Vec<Ray>,
}

fn workload(scene: &Scene, n: usize) -> Workload {
    let cam = scene.camera.with_size(128, 96);
    let mut rng = Rng::from_seed(1);
    let mut closest = Vec::new();
    let mut shadow = Vec::new();
    while closest.len() < n {
        let raster = Vec2::new(rng.uniform() * 128.0, rng.uniform() * 96.0);
        let primary = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
        closest.push(primary);
        if let Some(hit) = scene.geometry.intersect(&primary) {
            let n_g = if primary.direction.dot(hit.ng) < 0.0 { hit.ng } else { -hit.ng };
            closest.push(hit.spawn(to_world(cosine_hemisphere(rng.uniform2()), n_g)));
            let icpreview::scene::LightSample::Area(ls) =
                scene.lights.sample(&scene.geometry, &scene.materials, hit.p, rng.uniform(), rng.uniform2())
            else {
                continue;
            };
            let o = hit.spawn_origin(ls.p - hit.p);
            let d = ls.p - o;
            let len = d.length();
            shadow.push(Ray::new(o, d / len, 0.0, len * (1.0 - 1e-5)));
        }
    }
    Workload { closest, shadow }
}

fn bench_scene(c: &mut Criterion, name: &str, scene: &Scene) {
    let w = workload(scene, 20_000);
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Elements(w.closest.len() as u64));
    g.bench_function("closest_hit", |b| {
        b.iter(|| w.closest.iter().filter(|r| scene.geometry.intersect(black_box(r)).is_some()).count())
    });
    g.throughput(Throughput::Elements(w.shadow.len() as u64));
    g.bench_function("occlusion", |b| {
        b.iter(|| w.shadow.iter().filter(|r| scene.geometry.occluded(black_box(r))).count())
    });
    g.finish();
}

fn rays(c: &mut Criterion) {
    bench_scene(c, "cornell-box", &Scene::builtin_cornell_box());
    let sibenik = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sibenik");
    match icpreview::settings::load(&sibenik) {
        Ok((s, _)) => bench_scene(c, "sibenik", &s),
        Err(e) => eprintln!("skipping sibenik: {e}"),
    }
}

criterion_group!(benches, rays);
criterion_main!(benches);
