//! Photon-mapping throughput on the Cornell box: the photon pass (photons emitted
//! per second, both maps and the precomputed irradiance included) and the final
//! gather (gather rays per second, each ray traced and looked up in the map).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3A;
use icpreview::photon::gather::FinalGather;
use icpreview::photon::{PhotonMaps, PhotonSettings};
use icpreview::sampling::Rng;
use icpreview::scene::Scene;
use std::hint::black_box;

fn photon(c: &mut Criterion) {
    let scene = Scene::builtin_cornell_box();
    let settings = PhotonSettings { photons: 100_000, caustic_photons: 0, ..PhotonSettings::default() };
    let mut g = c.benchmark_group("cornell-box");
    g.sample_size(10);
    g.throughput(Throughput::Elements(settings.photons as u64));
    g.bench_function("photon_pass", |b| b.iter(|| PhotonMaps::build(&scene, black_box(settings), 1, &|_, _| {})));

    let maps = PhotonMaps::build(&scene, PhotonSettings { photons: 200_000, ..settings }, 1, &|_, _| {});
    let mut rng = Rng::from_seed(2);
    let points: Vec<Vec3A> =
        (0..64).map(|_| Vec3A::new(rng.uniform() * 1.8 - 0.9, -1.0, rng.uniform() * 1.8 - 0.9)).collect();
    for guided in [false, true] {
        let gather = FinalGather::with_rays(256, guided);
        g.throughput(Throughput::Elements((gather.rays * points.len()) as u64));
        let name = if guided { "gather_guided" } else { "gather_uniform" };
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut rng = Rng::from_seed(3);
                points
                    .iter()
                    .map(|&p| gather.gather(&scene, &maps, p, Vec3A::ZERO, Vec3A::Y, &mut rng).e.x)
                    .sum::<f32>()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, photon);
criterion_main!(benches);
