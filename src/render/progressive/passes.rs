//! The progressive job's work units: the photon pass, the prepass levels, the
//! final passes (cached, or per-pixel gathers, or the path tracer), record
//! refinement, and the depth buffer the viewer's overlay reads. Each runs the
//! weighting's discriminator statically ([`with_discriminator`]).

use super::*;
use crate::irradiance::cache::{GatherSite, RecordValues};
use crate::irradiance::{Lookup, Tally, with_discriminator};
use crate::render::cached_gather::{IcIntegrator, Shading};

impl Job {
    pub(super) fn ensure_depth(&mut self) {
        if self.depth.is_empty() {
            let depth = primary_depth(&self.scene);
            self.set_depth(depth);
        }
    }

    /// Keeps the depth buffer, counting its camera rays.
    fn set_depth(&mut self, depth: Vec<f32>) {
        self.rays += depth.len() as u64;
        self.depth = depth;
    }

    /// The first look: one sample per pixel of the path tracer (the same estimator as
    /// `--integrator path`, so it is unbiased, only noisy), kept as the preview until
    /// the first prepass level's replaces it. It makes no record and no lookup.
    pub(super) fn glance_step(&mut self) -> bool {
        let cam = &self.scene.camera;
        self.progress.set(Stage::Glance, (cam.width * cam.height) as u64);
        let opts = RenderOptions { stream: 900, ..RenderOptions::new(1, self.settings.seed) };
        let Some((image, stats)) = self.uncached_pass(opts, false) else {
            return false;
        };
        self.rays += stats.rays;
        self.preview = Some(image);
        self.glanced = true;
        true
    }

    /// One pass without the cache through [`render_cancellable`], reporting into the
    /// progress by tiles: the per-pixel gather on the photon maps when `photons`,
    /// else the path tracer. None when cancelled.
    fn uncached_pass(&self, opts: RenderOptions, photons: bool) -> Option<(Image, RenderStats)> {
        let cam = &self.scene.camera;
        let total = (cam.width * cam.height) as u64;
        let tiles = total.div_ceil(256).max(1);
        let progress = &*self.progress;
        let tick = |_: usize, _: usize| progress.add(total / tiles);
        if photons {
            let integrator = PhotonIntegrator {
                maps: self.maps.as_deref().expect("photon maps are built before the final passes"),
                gather: self.gather(),
                direct_samples: self.settings.direct_samples,
                max_specular: MAX_SPECULAR,
            };
            render_cancellable(&self.scene, &integrator, opts, &tick, &self.cancel)
        } else {
            let pt = PathTracer { max_depth: self.settings.max_depth, ..PathTracer::default() };
            render_cancellable(&self.scene, &pt, opts, &tick, &self.cancel)
        }
    }

    /// The photon maps, and beside them on the pool the depth buffer (camera rays
    /// that need no photon), so the cores one part leaves idle work on the other.
    pub(super) fn photon_step(&mut self) -> bool {
        let need_depth = self.depth.is_empty();
        let (maps, depth) = rayon::join(|| self.maps_of(0), || need_depth.then(|| primary_depth(&self.scene)));
        self.maps = Some(Arc::new(maps));
        if let Some(depth) = depth {
            self.set_depth(depth);
        }
        true
    }

    /// Builds the photon maps of generation `g` in place of the current ones (see
    /// [`Job::maps_of`]).
    fn build_maps(&mut self, g: u32) {
        self.maps = Some(Arc::new(self.maps_of(g)));
    }

    /// The photon maps of generation `g`, reporting into the progress as the photon
    /// stage: generation 0 is the job's own maps; later ones are progressive maps
    /// ([`crate::photon::PhotonSettings::generation`]), each with a seed of its own,
    /// so it is independent of the maps before it.
    fn maps_of(&self, g: u32) -> PhotonMaps {
        let photons = self.settings.photon_pass_for(&self.scene).generation(g);
        self.progress.set(Stage::Photons, photons.photons as u64 + photons.caustic_photons as u64);
        let seed = self.settings.seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(g as u64);
        let precompute = self.settings.gather_radiance.reads_map();
        let p = self.progress.clone();
        let mut maps = PhotonMaps::build_with(&self.scene, photons, seed, precompute, &|d, _| p.set_done(d));
        maps.stats.generation = g;
        maps
    }

    /// Whether the final passes rebuild the maps progressively
    /// ([`crate::photon::PhotonSettings::progressive`]): only where the gather reads
    /// the map's radiance.
    fn progressive_maps(&self) -> bool {
        self.uses_photons() && self.settings.photons.progressive && self.settings.gather_radiance.reads_map()
    }

    pub(super) fn ensure_cache(&mut self) {
        if self.cache.is_none() {
            self.loaded = 0;
            self.refinement.clear();
            let ic = &self.settings.ic;
            self.cache =
                Some(Cache::new(self.scene.bounds, ic.reach(), ic.neighbor_clamp).with_base_surface(ic.base_surface));
        }
    }

    pub(super) fn prepass_step(&mut self, level: u8) -> bool {
        self.ensure_depth();
        self.ensure_cache();
        let ic = self.settings.ic;
        let ok = with_discriminator!(ic.weighting, self.scene, |d| self.prepass_level(d, level));
        if ok && self.make_previews && !self.cancel.load(Ordering::Relaxed) {
            self.preview =
                with_discriminator!(ic.weighting, self.scene, |d| self.ic_pass(d, false, 500 + level as u64, None));
        }
        ok
    }

    /// The record creator; with [`crate::irradiance::IcSettings::bounce`] its gather
    /// paths end on the cache's own records, read with weighting `d`.
    fn creator<D: Discriminator>(&self, d: D) -> GatherCreator<'_, PixelClamp, Option<CacheBounce<'_, D>>> {
        let ic = &self.settings.ic;
        let cache = self.cache.as_ref().expect("the cache exists before records are made");
        let maps = self.maps.as_deref().expect("photon maps are built before the prepass");
        let bounce = ic.bounce && maps.caustics_mapped(&self.scene);
        GatherCreator {
            maps,
            gather: self.record_gather(),
            radius: ic.radius,
            gradients: ic.gradients,
            clamp: PixelClamp { min_px: ic.min_px, max_px: ic.max_px },
            hessian: ic.weighting.hessian_radii(),
            bounce: bounce.then(|| cache.as_bounce(d)),
        }
    }

    fn integrator<'a, D: Discriminator>(
        &'a self,
        creator: &'a GatherCreator<'a, PixelClamp, Option<CacheBounce<'a, D>>>,
        d: D,
        create: bool,
        pass: u8,
    ) -> IcIntegrator<'a, D, GatherCreator<'a, PixelClamp, Option<CacheBounce<'a, D>>>> {
        IcIntegrator {
            maps: self.maps.as_deref().expect("photon maps are built before the cache is used"),
            cache: self.cache.as_ref().expect("the cache exists before it is used"),
            creator,
            weighting: d,
            direct_samples: self.settings.direct_samples,
            max_specular: MAX_SPECULAR,
            create,
            pass,
        }
    }

    /// One prepass level: every pixel centre on this level's grid (and not on a coarser
    /// one) gets a record at its first diffuse hit unless one is already valid there.
    fn prepass_level<D: Discriminator>(&mut self, d: D, level: u8) -> bool {
        let cam = &self.scene.camera;
        let (w, h) = (cam.width, cam.height);
        let s = PREPASS_SPACINGS[level as usize];
        let coarser = if level > 0 { Some(PREPASS_SPACINGS[level as usize - 1]) } else { None };
        let pixels: Vec<(u32, u32)> = (0..h)
            .step_by(s as usize)
            .flat_map(|y| (0..w).step_by(s as usize).map(move |x| (x, y)))
            .filter(|&(x, y)| coarser.is_none_or(|c| x % c != 0 || y % c != 0))
            .collect();
        self.progress.set(Stage::Prepass(level), pixels.len() as u64);
        let creator = self.creator(d.clone());
        let integrator = self.integrator(&creator, d, true, level);
        let scene = &*self.scene;
        let progress = &*self.progress;
        let tick = |n: usize| progress.add(n as u64);
        let run = crate::render::for_pixels(
            w,
            &pixels,
            64,
            self.settings.seed,
            100 + level as u64,
            None,
            &self.cancel,
            &tick,
            |x, y, ctx| {
                let ray =
                    Ray::new(cam.eye, cam.direction(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)), 0.0, f32::INFINITY);
                if let (Some(dh), _) = first_diffuse(scene, ray, integrator.max_specular, ctx) {
                    integrator.irradiance(scene, &dh, ctx);
                }
            },
        );
        let Some(run) = run else { return false };
        self.rays += run.rays;
        self.gather_rays += run.gather_rays;
        true
    }

    /// One sample per pixel with the cached integrator (`create`: make missing
    /// records), sample `sample` of each pixel's Sobol sequence where given; keeps
    /// what each pixel's lookup did ([`Job::lookups`]).
    fn ic_pass<D: Discriminator>(&mut self, d: D, create: bool, stream: u64, pass: Option<u32>) -> Option<Image> {
        let sample = pass.map(|index| crate::render::SobolSample { index, halves: self.settings.estimate });
        let cam = &self.scene.camera;
        let (w, h) = (cam.width, cam.height);
        let pixels = crate::render::tile_order(w, h);
        let record_pass = if create { FINAL_PASS } else { 0 };
        let creator = self.creator(d.clone());
        let integrator = self.integrator(&creator, d, create, record_pass);
        let progress = &*self.progress;
        let tick = |n: usize| progress.add(n as u64);
        let scene = &*self.scene;
        let chunk = crate::render::TILE_CHUNK;
        let run = crate::render::for_pixels(
            w,
            &pixels,
            chunk,
            self.settings.seed,
            stream,
            sample,
            &self.cancel,
            &tick,
            |x, y, ctx| {
                // As `render_cancellable` with one sample: a jittered ray, a non-finite
                // sample discarded (black).
                let raster = Vec2::new(x as f32, y as f32) + ctx.sample_2d();
                let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
                integrator.radiance_shaded(scene, ray, ctx)
            },
        )?;
        let mut image = Image::new(w, h);
        let mut lookups = vec![Lookup::default(); pixels.len()];
        let mut shading = vec![Shading::default(); pixels.len()];
        for (&(x, y), &(l, lookup, s)) in pixels.iter().zip(&run.values) {
            let i = (y * w + x) as usize;
            if l.is_finite() {
                image.pixels[i] = l;
                shading[i] = s;
            } else {
                self.discarded += 1;
            }
            lookups[i] = lookup;
        }
        self.shading = shading;
        self.rays += run.rays;
        self.gather_rays += run.gather_rays;
        self.lookups = lookups;
        Some(image)
    }

    /// After a change of K (or a), when previews are on: the records re-interpolated
    /// at once, one interpolation-only sample per pixel (holes filled at the loosest
    /// K), so the change shows before the prepass adds the records it needs. Where
    /// the latest cached pass kept its samples' [`Shading`], only their irradiance is
    /// read again (a lookup per pixel, no rays); otherwise a preview pass is traced.
    pub(super) fn reinterpolated_preview(&mut self) {
        if !(self.make_previews && self.maps.is_some() && self.cache.is_some()) {
            return;
        }
        let w = self.settings.ic.weighting;
        let cam = &self.scene.camera;
        if self.shading.len() == (cam.width * cam.height) as usize {
            self.preview = Some(with_discriminator!(w, self.scene, |d| self.reread_pass(d)));
            return;
        }
        // One short pass, not cancellable: the interrupt that brought this change
        // in may still arrive, on the job's flag, and is left for the next step.
        let flag = std::mem::replace(&mut self.cancel, Arc::new(AtomicBool::new(false)));
        self.preview = with_discriminator!(w, self.scene, |d| self.ic_pass(d, false, 499, None));
        self.cancel = flag;
    }

    /// Every pixel's kept [`Shading`] re-read under `d` ([`IcIntegrator::reread`]).
    fn reread_pass<D: Discriminator>(&mut self, d: D) -> Image {
        let creator = self.creator(d.clone());
        let integrator = self.integrator(&creator, d, false, 0);
        let cache = self.cache.as_ref().expect("a re-read needs the cache");
        let cam = &self.scene.camera;
        let mut image = Image::new(cam.width, cam.height);
        let mut lookups = vec![Lookup::default(); self.shading.len()];
        // Each chunk writes its pixels and lookups in place and sums its counts, so
        // nothing is collected and walked again on one thread.
        const CHUNK: usize = 1024;
        let batch = cache.batch();
        let tally = image
            .pixels
            .par_chunks_mut(CHUNK)
            .zip(lookups.par_chunks_mut(CHUNK))
            .zip(self.shading.par_chunks(CHUNK))
            .map(|((pixels, looked), shading)| {
                let mut tally = Tally::default();
                for ((p, l), s) in pixels.iter_mut().zip(looked).zip(shading) {
                    let (e, lookup, t) = integrator.reread(&batch, s);
                    *p = if e.is_finite() { e } else { Vec3A::ZERO };
                    *l = lookup;
                    tally = tally + t;
                }
                tally
            })
            .reduce(Tally::default, |a, b| a + b);
        drop(batch);
        cache.count(tally);
        self.lookups = lookups;
        image
    }

    /// One round of record refinement (see [`crate::irradiance::IcSettings::refine`]):
    /// a fresh gather at the records whose noise costs the image most
    /// ([`refine::Refinement`], its costs measured on every [`USAGE_EVERY`]th pass), each
    /// averaged in as E ← (c·E + E′)/(c + 1) with c the gathers already merged into
    /// it (gradients alike); [`REFINE_SAMPLES_PER_PIXEL`] gather samples per pixel in
    /// all. Radii stay: they set where a record is used, and changing them
    /// under a running image would move seams. False when cancelled (nothing is
    /// merged then).
    fn refine_records<D: Discriminator>(&mut self, d: D, pass: u32) -> bool {
        let cache = self.cache.as_ref().expect("the cache exists in a final pass");
        let (records, sites) = cache.records_and_sites();
        if records.is_empty() {
            return true;
        }
        if pass.is_multiple_of(USAGE_EVERY) {
            self.refinement.measure_costs((cache, &records), &d, &self.shading, (&self.sum, self.passes));
        }
        let cam = &self.scene.camera;
        let spr = self.settings.ic.samples_per_record.max(1) as u64;
        let budget = (REFINE_SAMPLES_PER_PIXEL * (cam.width * cam.height) as u64).div_ceil(spr) as usize;
        let ids = self.refinement.choose(records.len(), budget);
        let creator = self.creator(d);
        let refinement = &self.refinement;
        let stream = 1_000_000 + pass as u64;
        let merged = gather_again(
            &self.scene,
            &creator,
            (&records, &sites),
            &ids,
            (self.settings.seed, stream),
            &self.cancel,
            |i, r, new| {
                let c = refinement.count(i) as f32;
                let mix = |old: Vec3A, new: Vec3A| (old * c + new) / (c + 1.0);
                let grad = |old: [Vec3A; 3], new: [Vec3A; 3]| std::array::from_fn(|k| mix(old[k], new[k]));
                (i, mix(r.e, new.e), grad(r.grad_r, new.grad_r), grad(r.grad_t, new.grad_t))
            },
        );
        let Some((updates, rays)) = merged else { return false };
        self.rays += rays;
        self.gather_rays += rays;
        cache.update_values(&updates);
        self.refinement.merged(updates.iter().map(|&(i, mean, ..)| (i, records[i].e, mean)));
        true
    }

    /// [`Job::relight_records`] under the settings' weighting.
    pub(super) fn relight_step(&mut self) -> bool {
        let ic = self.settings.ic;
        with_discriminator!(ic.weighting, self.scene, |d| self.relight_records(d))
    }

    /// After a change of the distant lights: every record gathered again at its own
    /// site under the new lights, its irradiance and gradients replaced, its
    /// position, normal and radius kept (they depend on the geometry only). The
    /// gathers trace their paths to the end instead of ending on other records,
    /// which still hold the old light. False when cancelled (nothing is replaced
    /// then).
    pub(super) fn relight_records<D: Discriminator>(&mut self, d: D) -> bool {
        let cache = self.cache.as_ref().expect("the cache exists when records are relit");
        let (records, sites) = cache.records_and_sites();
        let creator = GatherCreator { bounce: None, ..self.creator(d) };
        let ids: Vec<usize> = (0..records.len()).collect();
        let stream = 2_000_000 + self.relit as u64;
        let replace = |i, _: &Record, new: &Record| (i, new.e, new.grad_r, new.grad_t);
        let merged = gather_again(
            &self.scene,
            &creator,
            (&records, &sites),
            &ids,
            (self.settings.seed, stream),
            &self.cancel,
            replace,
        );
        let Some((updates, rays)) = merged else { return false };
        self.rays += rays;
        self.gather_rays += rays;
        cache.update_values(&updates);
        self.refinement.regathered(records.len());
        self.relit += 1;
        true
    }

    pub(super) fn final_step(&mut self, pass: u32) -> bool {
        if let Some(g) = crate::photon::progressive_generation(pass).filter(|_| self.progressive_maps()) {
            self.build_maps(g);
            // Every record's refinement average starts again, so the records come to
            // read the newest map rather than keep what a coarser one said.
            self.refinement.restart();
        }
        let cam = &self.scene.camera;
        self.progress.set(Stage::Final(pass), (cam.width * cam.height) as u64);
        let stream = 1000 + pass as u64;
        let image = if self.uses_cache() {
            self.ensure_cache();
            let ic = self.settings.ic;
            // K as the passes so far have grown it (`IcSettings::k_growth`).
            let weighting = ic.weighting_at(self.passes);
            if let Some(c) = &self.cache {
                c.set_reach(weighting.reach());
            }
            let image = with_discriminator!(weighting, self.scene, |d| self.ic_pass(d, true, stream, Some(pass)));
            let refine = image.is_some() && ic.refine;
            if refine && !with_discriminator!(weighting, self.scene, |d| self.refine_records(d, pass)) {
                return false;
            }
            image
        } else {
            let first = crate::render::SobolSample { index: pass, halves: self.settings.estimate };
            let opts = RenderOptions { spp: 1, seed: self.settings.seed, stream, first };
            self.uncached_pass(opts, self.uses_photons()).map(|(image, stats)| {
                self.rays += stats.rays;
                self.gather_rays += stats.gather_rays;
                self.discarded += stats.discarded_samples;
                image
            })
        };
        let Some(image) = image else { return false };
        if !self.probe_step(&image) {
            return false;
        }
        for (s, p) in self.sum.iter_mut().zip(&image.pixels) {
            *s += *p;
        }
        self.estimator.add_pass(self.passes, &image);
        self.passes += 1;
        true
    }

    /// The error estimate's probes for this pass ([`Estimator::probe`]): none for
    /// the path tracer, whose image is unbiased. False when cancelled.
    fn probe_step(&mut self, image: &Image) -> bool {
        if !(self.settings.estimate && self.uses_photons()) {
            return true;
        }
        let pt = PathTracer { max_depth: self.settings.max_depth, ..PathTracer::default() };
        let other = self.all_rays() - self.estimator.probe_rays();
        match self.estimator.probe(&self.scene, &pt, (self.settings.seed, image), other, &self.cancel) {
            Some(rays) => {
                self.rays += rays;
                true
            }
            None => false,
        }
    }

    /// Records the estimate of the image after a final pass, at the job's time:
    /// after every second pass, where the halves are equal (with one pass more in
    /// one half, its lone pass's noise weighs more than the formula's shared σ²
    /// assumes: the estimates at odd counts ran up to 6× those beside them).
    pub(super) fn record_estimate(&mut self) {
        if self.settings.estimate && self.passes.is_multiple_of(2) {
            let seconds = self.seconds.iter().sum();
            let (rays, probed) = (self.all_rays(), self.uses_photons());
            let at = (self.passes, self.scene.camera.width);
            self.estimator.estimate(&self.sum, at, seconds, rays, probed);
        }
    }
}

/// Gathers records `ids` again at the sites they were gathered at, on the random
/// stream (seed, record, `stream`), in parallel; `merge(i, old, new)` makes record
/// i's values from its old and new gathers. The updates and the rays traced, or
/// `None` when cancelled (nothing is to be merged then).
fn gather_again<C: Creator + Sync>(
    scene: &Scene,
    creator: &C,
    (records, sites): (&[Record], &[GatherSite]),
    ids: &[usize],
    (seed, stream): (u64, u64),
    cancel: &AtomicBool,
    merge: impl Fn(usize, &Record, &Record) -> RecordValues + Sync,
) -> Option<(Vec<RecordValues>, u64)> {
    let out: Vec<Option<(RecordValues, u64)>> = ids
        .par_iter()
        .map(|&i| {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let (r, g) = (&records[i], &sites[i]);
            let mut rng = Rng::new(seed, i as u64, stream);
            let site = Site { x: g.x, p_err: g.p_err, n: g.n, pixel_size: r.pixel_size, pass: r.pass };
            let (new, rays) = creator.create(scene, site, &mut rng);
            Some((merge(i, r, &new.keyed(r.p, r.n)), rays))
        })
        .collect();
    if cancel.load(Ordering::Relaxed) || out.iter().any(Option::is_none) {
        return None;
    }
    let (updates, rays): (Vec<_>, Vec<u64>) = out.into_iter().flatten().unzip();
    Some((updates, rays.iter().sum()))
}

/// The distance to the first hit through each pixel's centre (∞ where the ray
/// escapes), row-major: the viewer's overlay hides records behind surfaces with it.
fn primary_depth(scene: &Scene) -> Vec<f32> {
    let cam = &scene.camera;
    let w = cam.width;
    (0..w * cam.height)
        .into_par_iter()
        .map(|i| {
            let raster = Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            let ray = Ray::new(cam.eye, cam.direction(raster), 0.0, f32::INFINITY);
            scene.geometry.intersect(&ray).map_or(f32::INFINITY, |hit| hit.t)
        })
        .collect()
}
