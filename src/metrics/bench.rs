//! Speed against error (`icpreview bench`): a sweep of the cache's K and samples per
//! record for each weighting, beside the per-pixel final gather and the path tracer
//! on the same scene, machine and invocation; results as CSV, plots, and the time
//! each method needs to reach a target error.
//!
//! Owns the sweep and its report; renders through [`crate::render::progressive::Job`]
//! like everything else, with the photon maps built once and their time added to
//! every photon-based run (each such run needs a photon map). Where Mitsuba 3 is
//! installed, its path tracer renders the scene at the path tracer's sample counts
//! ([`super::mitsuba`]) and its runs are compared like the others (`mitsuba` rows).
//!
//! One concept over about 750 lines: the sweep, its runs and the report they make.

use super::mitsuba;
use super::plot::{Plot, Series};
use super::{Comparison, compare};
use crate::error::{Error, Result};
use crate::irradiance::{Weighting, WeightingKind};
use crate::photon::PhotonMaps;
use crate::render::Image;
use crate::render::progressive::Job;
use crate::scene::Scene;
use crate::settings::{IntegratorKind, RenderSettings};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

const WARD_PAIR: f32 = 0.9;

/// One run of the sweep.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// The curve it belongs to: `path`, `gather` (cache off), `cache-tl`, `cache-ward`,
    /// `cache-hessian` (the sweeps), `cache` (the default over spp), `mitsuba` (the
    /// peer, Mitsuba 3's path tracer).
    pub method: String,
    pub integrator: String,
    /// `on` or `off` (the cache) for the engine's runs; the Mitsuba variant
    /// (`llvm_ad_rgb`, `scalar_rgb`) for the peer's.
    pub ic: String,
    pub weighting: String,
    pub k: f32,
    pub samples_per_record: u32,
    pub spp: u32,
    pub seconds: f64,
    pub rays: u64,
    pub records: usize,
    /// Against the reference (none without one).
    pub rmse: Option<f64>,
    /// The relMSE the curves and times use: against the reference where there
    /// is one, else the run's own estimate ([`Row::error_from`] says which).
    pub relmse: f64,
    /// The run's estimate without a reference ([`crate::render::estimate`]),
    /// beside the true value where there is a reference.
    pub estimated_relmse: Option<f64>,
    /// `reference` or `estimate`: where `relmse` comes from.
    pub error_from: &'static str,
    /// Per-channel mean over the reference's (bias apart from noise: a run whose
    /// relMSE is low but whose means are off by a percent is biased, not noisy).
    pub mean_r: Option<f64>,
    pub mean_g: Option<f64>,
    pub mean_b: Option<f64>,
    /// Where the gather rays' radiance came from (blank for the path tracer).
    pub gather_radiance: String,
}

/// The sweep's result.
pub struct Report {
    pub rows: Vec<Row>,
    pub photon_seconds: f64,
    /// How the peer ran (its variant and threads), when it did.
    pub peer: Option<String>,
    /// Whether the errors are against a reference, or the runs' estimates.
    pub estimated: bool,
    /// The reference's own noise (its relMSE against the truth, from its two
    /// halves: the JSON `icpreview reference` writes beside it), where known. Every
    /// relMSE against the reference holds it in expectation (E[relMSE against R] =
    /// relMSE against the truth + R's noise, R independent of the run), so the
    /// slope and the lead are also given with it taken off.
    pub reference_noise: Option<f64>,
}

/// Whether the bench adds the Mitsuba peer's rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Peer {
    /// Where `python3 -c "import mitsuba"` works; otherwise one log line says how to
    /// add it.
    #[default]
    Auto,
    /// Never.
    Off,
    /// Only the default cache over spp, the path tracer's runs and the peer's: the
    /// time-to-error lead and the equal-spp comparison, without the sweep.
    Only,
}

/// Ward's a paired with each K: a = 0.9/K gives about the record counts of
/// Tabellion–Lamorlette at that K (Ward's weight also falls with the normal term, so
/// its reach a·R is used less fully than TL's R/K).
fn ward_a(k: f32) -> f32 {
    (WARD_PAIR / k).clamp(crate::irradiance::ACCURACY_RANGE.0, crate::irradiance::ACCURACY_RANGE.1)
}

/// Runs the sweep on `scene` (at the reference's resolution) from `settings`
/// against `reference`, with the Mitsuba peer as `peer` says; without a
/// reference, on each run's own error estimate (the peer then cannot be
/// measured and is left out; runs too short for an estimate, one pass, too).
pub fn run(
    scene: &Arc<Scene>,
    settings: &RenderSettings,
    reference: Option<&Image>,
    quick: bool,
    peer: Peer,
    log: &dyn Fn(&str),
) -> Result<Report> {
    if let Some(m) = reference.map(Image::mean)
        && !(m.min_element() > 0.0)
    {
        let msg =
            format!("the reference is black in some channel (mean {m}): the bench's mean ratios would be undefined");
        return Err(Error::Images(msg));
    }
    let base = {
        let mut s = settings.clone();
        s.integrator = IntegratorKind::Photon;
        s.ic.enabled = true;
        s
    };
    // The photon maps, built once for each kind a run needs (global map or not,
    // precomputed irradiance or not) and their time added to every run that uses
    // them, as the run would have spent it.
    let mut built: Vec<((bool, bool), Arc<PhotonMaps>, f64)> = Vec::new();
    let mut photon_seconds = 0.0f64;
    let mut rows = Vec::new();
    let mut go = |method: &str, s: RenderSettings| -> Result<()> {
        let mut job = Job::new(scene.clone(), s.clone());
        job.set_preview(false);
        let photon_based = s.integrator == IntegratorKind::Photon;
        let mut own_photons = 0.0;
        if photon_based {
            let kind = (s.needs_global_map(), s.gather_radiance.reads_map());
            if !built.iter().any(|b| b.0 == kind) {
                log(&format!("photon pass (global map {}, irradiance {})…", kind.0, kind.1));
                let t0 = Instant::now();
                let maps = PhotonMaps::build_with(scene, s.photon_pass_for(scene), base.seed, kind.1, &|_, _| {});
                built.push((kind, Arc::new(maps), t0.elapsed().as_secs_f64()));
            }
            let (_, maps, secs) = built.iter().find(|b| b.0 == kind).expect("built above");
            job.use_maps(maps.clone());
            own_photons = *secs;
            photon_seconds = photon_seconds.max(*secs);
        }
        while job.step() {}
        let image = job.image();
        let c: Option<Comparison> = reference.map(|r| compare(&image, r)).transpose()?;
        let st = job.render_stats();
        let Some(relmse) = c.as_ref().map(|c| c.relmse).or(st.estimated_relmse) else {
            log(&format!("{method} at {} spp: no reference and no estimate (it needs two passes): left out", s.spp));
            return Ok(());
        };
        let seconds = st.seconds + own_photons;
        let row = Row {
            method: method.to_string(),
            integrator: s.integrator.name().to_string(),
            ic: if photon_based && s.ic.enabled { "on" } else { "off" }.to_string(),
            weighting: if photon_based && s.ic.enabled { s.ic.weighting.name() } else { "" }.to_string(),
            k: if photon_based && s.ic.enabled { s.ic.weighting.value() } else { 0.0 },
            samples_per_record: if photon_based && s.ic.enabled { s.ic.samples_per_record } else { 0 },
            spp: s.spp,
            seconds,
            rays: st.rays,
            records: st.ic.as_ref().map_or(0, |i| i.records),
            rmse: c.as_ref().map(|c| c.rmse),
            relmse,
            estimated_relmse: st.estimated_relmse,
            error_from: if c.is_some() { "reference" } else { "estimate" },
            // Defined: `run` refuses a reference with a black channel.
            mean_r: c.as_ref().and_then(|c| c.mean_ratio[0]),
            mean_g: c.as_ref().and_then(|c| c.mean_ratio[1]),
            mean_b: c.as_ref().and_then(|c| c.mean_ratio[2]),
            gather_radiance: if photon_based { s.gather_radiance.name() } else { "" }.to_string(),
        };
        log(&row_line(&row));
        rows.push(row);
        Ok(())
    };
    if peer == Peer::Only {
        default_over_spp(&base, quick, &mut go)?;
    } else {
        sweep(&base, quick, &mut go)?;
    }
    let path = RenderSettings { integrator: IntegratorKind::Path, ..base.clone() };
    let path_spp = if quick { vec![16, 64, 256] } else { vec![16, 64, 256, 1024] };
    for &spp in &path_spp {
        go("path", RenderSettings { spp, ..path.clone() })?;
    }
    let peer_note = match reference {
        _ if peer == Peer::Off => None,
        None => {
            log("mitsuba peer: left out: its renders have no error estimate, and there is no reference");
            None
        }
        Some(reference) => {
            let (peer_rows, note) = peer_rows(scene, &peer_spp(&path_spp, peer, quick), base.seed, reference, log);
            rows.extend(peer_rows);
            note
        }
    };
    Ok(Report { rows, photon_seconds, peer: peer_note, estimated: reference.is_none(), reference_noise: None })
}

/// The peer's sample counts: the path tracer's, and with `--mitsuba only` (the lead
/// as the run's point, not quick) on to 4096 spp, because at 1024 its error on
/// Šibenik (1.9e-3 less the reference's noise) stops short of the 1e-3 the lead is
/// read at (`docs/results/speed-vs-error.md`).
fn peer_spp(path_spp: &[u32], peer: Peer, quick: bool) -> Vec<u32> {
    let mut spp = path_spp.to_vec();
    if peer == Peer::Only && !quick {
        spp.push(4096);
    }
    spp
}

/// One run as the log line the bench prints for it.
fn row_line(row: &Row) -> String {
    format!(
        "{:10} {:9} k/a {:5.3} spr {:5} spp {:5}: {:7.2}s relMSE {:.3e}{} mean {} records {}",
        row.method,
        row.gather_radiance,
        row.k,
        row.samples_per_record,
        row.spp,
        row.seconds,
        row.relmse,
        match (row.error_from, row.estimated_relmse) {
            ("estimate", _) => " (estimated)".to_string(),
            (_, Some(e)) => format!(" (estimated {e:.3e})"),
            _ => String::new(),
        },
        means(row),
        row.records
    )
}

/// A row's per-channel means over the reference's, `r/g/b`, or `-` without one.
fn means(row: &Row) -> String {
    match (row.mean_r, row.mean_g, row.mean_b) {
        (Some(r), Some(g), Some(b)) => format!("{r:.4}/{g:.4}/{b:.4}"),
        _ => "-".into(),
    }
}

/// The sweep over the cache's settings and the per-pixel gather, each run through
/// `go(method, settings)`, from the default cache `base`.
fn sweep(base: &RenderSettings, quick: bool, go: &mut dyn FnMut(&str, RenderSettings) -> Result<()>) -> Result<()> {
    let ks: &[f32] = &[0.3, 0.5, 0.75, 1.0, 1.5, 2.5];
    let sprs: &[u32] = if quick { &[128, 512] } else { &[128, 256, 512] };
    let spp_sweep = if quick { 16 } else { 32 };
    // Each strategy at K (Ward at its paired a).
    let at = |w: WeightingKind, k: f32| match w {
        WeightingKind::Ward => Weighting::Ward { a: ward_a(k) },
        WeightingKind::Tl => Weighting::Tl { k },
        WeightingKind::Hessian => Weighting::Hessian { k },
    };
    let k0 = base.ic.weighting.k().unwrap_or(Weighting::DEFAULT_K);
    for w in [WeightingKind::Tl, WeightingKind::Ward, WeightingKind::Hessian] {
        let method = format!("cache-{}", w.name());
        for &k in ks {
            let mut s = base.clone();
            s.ic.weighting = at(w, k);
            s.spp = spp_sweep;
            go(&method, s)?;
        }
        for &spr in sprs {
            let mut s = base.clone();
            s.ic.weighting = at(w, k0);
            s.ic.samples_per_record = spr;
            s.spp = spp_sweep;
            go(&method, s)?;
        }
    }
    // The remedies for the map's density-estimation bias (dark on real interiors,
    // `docs/defaults.md#gather-radiance`): where the gather rays' radiance comes
    // from, each with the default cache at two sample counts. `mean_*` shows the
    // bias apart from noise.
    for &g in crate::photon::gather::GatherRadiance::ALL {
        for spp in [spp_sweep, 4 * spp_sweep] {
            go(&format!("fg-{}", g.name()), RenderSettings { spp, gather_radiance: g, ..base.clone() })?;
        }
    }
    // Gather paths traced to their end instead of ending on the cache's own
    // records (`IcSettings::bounce` off), against `fg-path` (the default).
    for spp in [spp_sweep, 4 * spp_sweep] {
        let mut s = RenderSettings { spp, ..base.clone() };
        s.ic.bounce = false;
        go("bounce-off", s)?;
    }
    default_over_spp(base, quick, go)?;
    let mut gather = base.clone();
    gather.ic.enabled = false;
    for spp in if quick { vec![1, 4] } else { vec![1, 4, 16, 32] } {
        go("gather", RenderSettings { spp, ..gather.clone() })?;
    }
    Ok(())
}

/// The default cache over samples per pixel: its error-vs-time curve. The full
/// run follows it to 1024 spp, where its slope is read ([`slope`]): whether the
/// error keeps falling at the Monte Carlo rate.
fn default_over_spp(
    base: &RenderSettings,
    quick: bool,
    go: &mut dyn FnMut(&str, RenderSettings) -> Result<()>,
) -> Result<()> {
    for spp in if quick { vec![4, 8, 32] } else { vec![4, 8, 16, 64, 256, 1024] } {
        go("cache", RenderSettings { spp, ..base.clone() })?;
    }
    Ok(())
}

/// The rows with the reference's own noise taken off each relMSE measured against
/// it (`noise`; see [`Report::reference_noise`]), floored at a thousandth of the
/// measured value (a run as quiet as the reference: its difference is noise).
pub fn less_reference_noise(rows: &[Row], noise: f64) -> Vec<Row> {
    rows.iter()
        .map(|r| match r.error_from {
            "reference" => Row { relmse: (r.relmse - noise).max(1e-3 * r.relmse), ..r.clone() },
            _ => r.clone(),
        })
        .collect()
}

/// The Mitsuba peer's runs at `spp`, compared with `reference` like every other
/// run, and how it ran; none, with one log line saying why, when Mitsuba is not
/// installed, cannot express the scene or fails (the peer is optional: the bench
/// goes on without it).
fn peer_rows(
    scene: &Scene,
    spp: &[u32],
    seed: u64,
    reference: &Image,
    log: &dyn Fn(&str),
) -> (Vec<Row>, Option<String>) {
    if let Err(why) = mitsuba::available() {
        log(&format!("mitsuba peer: not available ({why}); to add it: {}", mitsuba::HOW_TO_ENABLE));
        return (Vec::new(), None);
    }
    let threads = rayon::current_num_threads();
    let request = mitsuba::Request { spp: spp.to_vec(), seed, threads };
    log(&format!("mitsuba peer: rendering at {spp:?} spp on {threads} threads…"));
    let run = match mitsuba::render(scene, &request, log) {
        Ok(run) => run,
        Err(why) => {
            log(&format!("mitsuba peer: skipped: {why}"));
            return (Vec::new(), None);
        }
    };
    let mut rows = Vec::new();
    for r in &run.renders {
        let c = match compare(&r.image, reference) {
            Ok(c) => c,
            Err(e) => {
                log(&format!("mitsuba peer: skipped: its {} spp render: {e}", r.spp));
                return (Vec::new(), None);
            }
        };
        if c.non_finite > 0 {
            log(&format!(
                "mitsuba peer: its {} spp render has {} non-finite values (counted as 0)",
                r.spp, c.non_finite
            ));
        }
        let row = Row {
            method: "mitsuba".into(),
            integrator: "mitsuba-path".into(),
            ic: run.variant.clone(),
            weighting: String::new(),
            k: 0.0,
            samples_per_record: 0,
            spp: r.spp,
            seconds: r.seconds,
            rays: 0,
            records: 0,
            rmse: Some(c.rmse),
            relmse: c.relmse,
            estimated_relmse: None,
            error_from: "reference",
            mean_r: c.mean_ratio[0],
            mean_g: c.mean_ratio[1],
            mean_b: c.mean_ratio[2],
            gather_radiance: String::new(),
        };
        log(&row_line(&row));
        rows.push(row);
    }
    (rows, Some(format!("Mitsuba {} on {} threads", run.variant, run.threads)))
}

/// The time at which a method's error-vs-time curve reaches `target`: the runs of
/// `method` sorted by time, their lower envelope (best error so far), interpolated
/// linearly in log–log between the last point above and the first below the target.
/// `None` if no run reaches it; the first run's time if the first already does.
pub fn time_to_target(rows: &[Row], method: &str, target: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = rows.iter().filter(|r| r.method == method).map(|r| (r.seconds, r.relmse)).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = f64::INFINITY;
    let mut prev: Option<(f64, f64)> = None;
    for (t, e) in pts {
        if e >= best {
            continue;
        }
        best = e;
        if e <= target {
            return Some(match prev {
                None => t,
                Some((t0, e0)) => {
                    let f = (target.ln() - e0.ln()) / (e.ln() - e0.ln());
                    (t0.ln() + f * (t.ln() - t0.ln())).exp()
                }
            });
        }
        prev = Some((t, e));
    }
    None
}

/// The relative MSE of `method` at `seconds`: its runs sorted by time, interpolated
/// linearly in log–log between the two that bracket `seconds` (relMSE ∝ 1/t for an
/// unbiased Monte Carlo method, a straight line there), extrapolated from the nearest
/// two outside them. `None` with fewer than two runs.
pub fn error_at_time(rows: &[Row], method: &str, seconds: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.method == method && r.seconds > 0.0 && r.relmse > 0.0)
        .map(|r| (r.seconds.ln(), r.relmse.ln()))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if pts.len() < 2 {
        return None;
    }
    let x = seconds.ln();
    let i = pts.iter().position(|p| p.0 >= x).unwrap_or(pts.len() - 1).clamp(1, pts.len() - 1);
    let ((t0, e0), (t1, e1)) = (pts[i - 1], pts[i]);
    let f = if t1 > t0 { (x - t0) / (t1 - t0) } else { 0.0 };
    Some((e0 + f * (e1 - e0)).exp())
}

/// The log–log slope of `method`'s relative MSE against time between its runs at
/// `from` and `to` spp: −d ln relMSE / d ln t, 1 for an unbiased estimator's
/// 1/t (the Monte Carlo rate), 0 where the error has stopped falling. `None`
/// without both runs.
pub fn slope(rows: &[Row], method: &str, (from, to): (u32, u32)) -> Option<f64> {
    let at = |spp| rows.iter().find(|r| r.method == method && r.spp == spp && r.seconds > 0.0 && r.relmse > 0.0);
    let (a, b) = (at(from)?, at(to)?);
    (b.seconds != a.seconds).then(|| -(b.relmse / a.relmse).ln() / (b.seconds / a.seconds).ln())
}

/// The best run of `method` within a time budget: the lowest relative MSE among its
/// runs that took at most `seconds` (the lower envelope of its error-vs-time curve
/// at that time, without interpolation). `None` when none is that fast.
pub fn best_within<'a>(rows: &'a [Row], method: &str, seconds: f64) -> Option<&'a Row> {
    rows.iter().filter(|r| r.method == method && r.seconds <= seconds).min_by(|a, b| a.relmse.total_cmp(&b.relmse))
}

/// The CSV written to `results.csv` (column names are read by other tools).
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "method,integrator,ic,weighting,k,samples_per_record,spp,seconds,rays,records,rmse,relmse,estimated_relmse,error_from,mean_r,mean_g,mean_b,gather_radiance\n",
    );
    // Blank where there is no value (no reference, no estimate).
    let opt = |v: Option<f64>, f: fn(f64) -> String| v.map(f).unwrap_or_default();
    let e6 = |v: f64| format!("{v:.6e}");
    let f5 = |v: f64| format!("{v:.5}");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.4},{},{},{},{:.6e},{},{},{},{},{},{}",
            r.method,
            r.integrator,
            r.ic,
            r.weighting,
            r.k,
            r.samples_per_record,
            r.spp,
            r.seconds,
            r.rays,
            r.records,
            opt(r.rmse, e6),
            r.relmse,
            opt(r.estimated_relmse, e6),
            r.error_from,
            opt(r.mean_r, f5),
            opt(r.mean_g, f5),
            opt(r.mean_b, f5),
            r.gather_radiance
        );
    }
    s
}

const COLORS: [[u8; 3]; 7] =
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75], [23, 190, 207]];

/// The plots [`write`] makes, each as .svg and .png.
const PLOTS: [&str; 3] = ["error-vs-time", "records-vs-k", "error-vs-records"];

/// Every file [`write`] writes into `dir` (to check them before the sweep runs).
pub fn files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut v = vec![dir.join("results.csv")];
    for p in PLOTS {
        v.extend(["svg", "png"].map(|e| dir.join(format!("{p}.{e}"))));
    }
    v
}

/// Writes results.csv, error-vs-time, records-vs-k and error-vs-records (.svg, .png)
/// into `dir`.
pub fn write(dir: &Path, report: &Report) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create the folder", e))?;
    crate::output::write_atomic(&dir.join("results.csv"), csv(&report.rows).as_bytes())?;
    let methods = ["cache", "cache-tl", "cache-ward", "gather", "path", "cache-hessian", "mitsuba"];
    let mut series = Vec::new();
    for (i, m) in methods.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> =
            report.rows.iter().filter(|r| r.method == *m).map(|r| (r.seconds, r.relmse)).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !pts.is_empty() {
            series.push(Series { name: m.to_string(), color: COLORS[i], points: pts, lines: !m.starts_with("cache-") });
        }
    }
    // Where the reference's own noise is known, the curves' points less it (the
    // truth's estimate, [`less_reference_noise`]) beside them, unjoined.
    if let Some(n) = report.reference_noise {
        let truth = less_reference_noise(&report.rows, n);
        for (i, m) in methods.iter().enumerate().filter(|(_, m)| ["cache", "path", "mitsuba"].contains(m)) {
            let pts: Vec<(f64, f64)> = truth.iter().filter(|r| r.method == *m).map(|r| (r.seconds, r.relmse)).collect();
            if !pts.is_empty() {
                let name = format!("{m}, less the reference's noise");
                series.push(Series { name, color: COLORS[i], points: pts, lines: false });
            }
        }
    }
    // Without a reference every error is an estimate, and the plots say so.
    let (flag, y_label) = if report.estimated {
        (" (estimated, no reference)", "relative MSE (estimated)")
    } else {
        ("", "relative MSE")
    };
    let plot = Plot {
        title: format!("relative MSE against wall time{flag}"),
        x_label: "seconds".into(),
        y_label: y_label.into(),
        series,
    };
    save_plot(dir, PLOTS[0], &plot)?;
    let series = k_sweep_series(report, |w, r| {
        (if w == "ward" { (WARD_PAIR / r.k) as f64 } else { r.k as f64 }, r.records.max(1) as f64)
    });
    let plot = Plot {
        title: format!("records against K (Ward: K = {WARD_PAIR}/a)"),
        x_label: "K".into(),
        y_label: "records".into(),
        series,
    };
    save_plot(dir, PLOTS[1], &plot)?;
    // Error against records for each weighting: how well each strategy places a
    // given number of records, independent of the machine's timing noise.
    let series = k_sweep_series(report, |_, r| (r.records.max(1) as f64, r.relmse));
    let plot = Plot {
        title: format!("relative MSE against records (K sweep){flag}"),
        x_label: "records".into(),
        y_label: y_label.into(),
        series,
    };
    save_plot(dir, PLOTS[2], &plot)
}

/// One series per weighting from its K sweep (the runs at the default samples per
/// record), each point `point(weighting name, run)`, sorted by x, one per x.
fn k_sweep_series(report: &Report, point: impl Fn(&str, &Row) -> (f64, f64)) -> Vec<Series> {
    let spr = crate::irradiance::IcSettings::default().samples_per_record;
    let mut series = Vec::new();
    for (i, w) in ["tl", "ward", "hessian"].iter().enumerate() {
        let method = format!("cache-{w}");
        let mut pts: Vec<(f64, f64)> = report
            .rows
            .iter()
            .filter(|r| r.method == method && r.samples_per_record == spr)
            .map(|r| point(w, r))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts.dedup_by(|a, b| a.0 == b.0);
        let color = if *w == "hessian" { COLORS[5] } else { COLORS[i + 1] };
        series.push(Series { name: method, color, points: pts, lines: true });
    }
    series
}

/// Writes `plot` as `name`.svg and `name`.png into `dir`.
fn save_plot(dir: &Path, name: &str, plot: &Plot) -> Result<()> {
    crate::output::write_atomic(&dir.join(format!("{name}.svg")), plot.svg(720, 480)?.as_bytes())?;
    save_png(&dir.join(format!("{name}.png")), &plot.png(720, 480)?)
}

fn save_png(path: &Path, img: &image::RgbImage) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| Error::file(path, format!("cannot encode the image: {e}")))?;
    crate::output::write_atomic(path, &bytes)
}

/// The table printed at the end.
pub fn table(report: &Report, target: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:10} {:9} {:>6} {:>5} {:>6} {:>8} {:>8} {:>11} {:>20}",
        "method", "radiance", "k|a", "spr", "spp", "seconds", "records", "relMSE", "mean r/g/b"
    );
    for r in &report.rows {
        let _ = writeln!(
            s,
            "{:10} {:9} {:>6.3} {:>5} {:>6} {:>8.2} {:>8} {:>11.3e} {:>20}",
            r.method,
            r.gather_radiance,
            r.k,
            r.samples_per_record,
            r.spp,
            r.seconds,
            r.records,
            r.relmse,
            means(r)
        );
    }
    if report.estimated {
        let _ = writeln!(s, "(no reference: every relMSE here is the run's own estimate)");
    }
    let t = |m: &str| time_to_target(&report.rows, m, target);
    let _ = writeln!(
        s,
        "\ntime to relative MSE {target:e} (photon passes included, the longest {:.2}s):",
        report.photon_seconds
    );
    // Each method that ran (`--mitsuba only` runs two of them).
    let ran = |m: &str| report.rows.iter().any(|r| r.method == m);
    for m in ["cache", "gather", "path", "mitsuba"].into_iter().filter(|m| ran(m)) {
        match t(m) {
            Some(v) => {
                let _ = writeln!(s, "  {m:7} {v:8.2}s");
            }
            None => {
                let _ = writeln!(s, "  {m:7}  not reached");
            }
        }
    }
    for m in ["cache-tl", "cache-ward", "cache-hessian"].into_iter().filter(|m| ran(m)) {
        if let Some(v) = t(m) {
            let _ = writeln!(s, "  {m:13} {v:8.2}s");
        } else {
            let _ = writeln!(s, "  {m:13}  not reached");
        }
    }
    // Equal time: each weighting's best run within the time the default takes
    // (Tabellion–Lamorlette at the default K and samples per record), and within
    // twice that.
    let d = crate::irradiance::IcSettings::default();
    let default_run = report.rows.iter().find(|r| {
        r.method == "cache-tl"
            && (r.k - d.weighting.value()).abs() < 1e-6
            && r.samples_per_record == d.samples_per_record
    });
    if let Some(base) = default_run
        && let Some(p) = error_at_time(&report.rows, "path", base.seconds)
    {
        let _ = writeln!(
            s,
            "\nequal time against the path tracer: the default cache {:.2}s relMSE {:.3e}, path {:.3e} \
             (log–log between its runs): {:.2}× lower",
            base.seconds,
            base.relmse,
            p,
            p / base.relmse
        );
    }
    if let Some(base) = default_run {
        for budget in [base.seconds * 1.05, base.seconds * 2.0] {
            let _ = writeln!(s, "\nequal time, best run within {budget:.2}s:");
            for m in ["cache-tl", "cache-ward", "cache-hessian"] {
                match best_within(&report.rows, m, budget) {
                    Some(r) => {
                        let _ = writeln!(
                            s,
                            "  {m:13} k|a {:5.3} spr {:4}  {:6.2}s  records {:6}  relMSE {:.3e} ({:.3} × tl default)",
                            r.k,
                            r.samples_per_record,
                            r.seconds,
                            r.records,
                            r.relmse,
                            r.relmse / base.relmse
                        );
                    }
                    None => {
                        let _ = writeln!(s, "  {m:13}  no run that fast");
                    }
                }
            }
        }
    }
    if let (Some(c), Some(p)) = (t("cache"), t("path")) {
        let _ = writeln!(s, "  cache / path   {:.3}", c / p);
    }
    if let (Some(c), Some(m)) = (t("cache"), t("mitsuba")) {
        let _ = writeln!(s, "  cache / mitsuba {:.3}", c / m);
    }
    let truth = report.reference_noise.map(|n| (n, less_reference_noise(&report.rows, n)));
    let mut views = vec![("as measured against the reference", &report.rows[..])];
    if let Some((n, rows)) = &truth {
        let _ = writeln!(s, "\nthe reference's own noise: relMSE {n:.3e} (taken off below where said)");
        views.push(("less the reference's own noise", &rows[..]));
    }
    for (how, rows) in &views {
        if let Some(k) = slope(rows, "cache", (64, 1024)) {
            let _ = writeln!(
                s,
                "\nthe default cache from 64 to 1024 spp, {how}: log–log slope {k:.2} of relMSE against time"
            );
        }
    }
    if ran("mitsuba") {
        for (how, rows) in &views {
            let _ = writeln!(s, "\ntime to the same error, mitsuba / cache (log–log between runs), {how}:");
            lead_lines(&mut s, rows);
        }
    }
    if let Some(c) = t("cache")
        && ran("gather")
    {
        match t("gather") {
            Some(g) => {
                let _ = writeln!(s, "  cache / gather {:.3}", c / g);
            }
            None => {
                let slowest =
                    report.rows.iter().filter(|r| r.method == "gather").map(|r| r.seconds).fold(0.0, f64::max);
                let _ =
                    writeln!(s, "  cache / gather < {:.3} (the gather did not reach it in {slowest:.1}s)", c / slowest);
            }
        }
    }
    s.push_str(&peer_table(report));
    s
}

/// The time the cache and the peer take to each error from 1e-2 to 1e-3, and
/// their ratio.
fn lead_lines(s: &mut String, rows: &[Row]) {
    for e in [1e-2, 5e-3, 2e-3, 1e-3] {
        let at = |m| time_to_target(rows, m, e);
        let _ = match (at("cache"), at("mitsuba")) {
            (Some(c), Some(m)) => writeln!(s, "  {e:.0e}  cache {c:7.2}s  mitsuba {m:7.2}s  {:.1}×", m / c),
            (None, _) => writeln!(s, "  {e:.0e}  not reached by the cache"),
            (_, None) => writeln!(s, "  {e:.0e}  not reached by mitsuba"),
        };
    }
}

/// The path tracer against the Mitsuba peer at each sample count both ran: their
/// times (and the ratio of seconds per sample) and relative MSEs.
fn peer_table(report: &Report) -> String {
    let mut s = String::new();
    let Some(note) = &report.peer else { return s };
    let _ = writeln!(s, "\npath tracer against the peer ({note}), equal spp:");
    for m in report.rows.iter().filter(|r| r.method == "mitsuba") {
        let Some(p) = report.rows.iter().find(|r| r.method == "path" && r.spp == m.spp) else { continue };
        let _ = writeln!(
            s,
            "  {:5} spp  path {:7.2}s relMSE {:.3e}  mitsuba {:7.2}s relMSE {:.3e}  \
             path/mitsuba: seconds per sample {:.2}, relMSE {:.3}",
            m.spp,
            p.seconds,
            p.relmse,
            m.seconds,
            m.relmse,
            p.seconds / m.seconds.max(1e-9),
            p.relmse / m.relmse.max(1e-300)
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slope_is_one_at_the_monte_carlo_rate_and_zero_on_a_floor() {
        let at = |spp: u32, seconds: f64, relmse: f64| Row { spp, ..row("cache", seconds, relmse) };
        // relMSE ∝ 1/t: slope 1; a constant error: slope 0; t^-0.5: 0.5.
        let mc = [at(64, 2.0, 1e-3), at(1024, 32.0, 1e-3 / 16.0)];
        assert!((slope(&mc, "cache", (64, 1024)).unwrap() - 1.0).abs() < 1e-12);
        let floor = [at(64, 2.0, 1e-3), at(1024, 32.0, 1e-3)];
        assert!(slope(&floor, "cache", (64, 1024)).unwrap().abs() < 1e-12);
        let half = [at(64, 2.0, 1e-3), at(1024, 32.0, 2.5e-4)];
        assert!((slope(&half, "cache", (64, 1024)).unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(slope(&mc[..1], "cache", (64, 1024)), None, "no run at 1024 spp");
        // The same Monte Carlo curve measured against a reference of noise 2e-4:
        // every figure 2e-4 higher, a slope of 0.55 as measured; with that noise
        // taken off, 1 again. An estimate's row (no reference) is left as it is.
        let n = 2e-4;
        let noisy: Vec<Row> = mc.iter().map(|r| Row { relmse: r.relmse + n, ..r.clone() }).collect();
        let measured = slope(&noisy, "cache", (64, 1024)).unwrap();
        assert!((measured - (1.2e-3f64 / 2.625e-4).ln() / 16f64.ln()).abs() < 1e-12, "{measured}");
        let truth = less_reference_noise(&noisy, n);
        assert!((slope(&truth, "cache", (64, 1024)).unwrap() - 1.0).abs() < 1e-9);
        let est = Row { error_from: "estimate", ..noisy[0].clone() };
        assert_eq!(less_reference_noise(&[est], n)[0].relmse, noisy[0].relmse);
    }

    fn row(method: &str, seconds: f64, relmse: f64) -> Row {
        Row {
            method: method.into(),
            integrator: String::new(),
            ic: String::new(),
            weighting: String::new(),
            k: 1.0,
            samples_per_record: 256,
            spp: 1,
            seconds,
            rays: 0,
            records: 0,
            rmse: Some(0.0),
            relmse,
            estimated_relmse: None,
            error_from: "reference",
            mean_r: Some(1.0),
            mean_g: Some(1.0),
            mean_b: Some(1.0),
            gather_radiance: String::new(),
        }
    }

    #[test]
    fn the_peer_goes_on_to_4096_spp_only_for_the_lead() {
        let path = [16, 64, 256, 1024];
        assert_eq!(peer_spp(&path, Peer::Only, false), [16, 64, 256, 1024, 4096]);
        assert_eq!(peer_spp(&path, Peer::Only, true), path);
        assert_eq!(peer_spp(&path, Peer::Auto, false), path);
    }

    #[test]
    fn time_to_target_interpolates_in_log_log() {
        // error ∝ 1/t (a Monte Carlo curve): 1e-2 at 1 s, 1e-3 at 10 s, so 2e-3 is
        // reached at 5 s exactly on the log–log line between them.
        let rows = vec![row("a", 10.0, 1e-3), row("a", 1.0, 1e-2), row("b", 1.0, 5e-2)];
        let t = time_to_target(&rows, "a", 2e-3).unwrap();
        assert!((t - 5.0).abs() < 1e-9, "{t}");
        assert_eq!(time_to_target(&rows, "b", 2e-3), None);
        assert_eq!(time_to_target(&rows, "a", 0.5), Some(1.0));
        // A slower run with a worse error does not move the envelope.
        let rows = vec![row("a", 1.0, 1e-2), row("a", 3.0, 2e-2), row("a", 10.0, 1e-3)];
        assert!((time_to_target(&rows, "a", 2e-3).unwrap() - 5.0).abs() < 1e-9);
        assert!(
            csv(&rows).starts_with(
                "method,integrator,ic,weighting,k,samples_per_record,spp,seconds,rays,records,rmse,relmse,estimated_relmse,error_from,mean_r,mean_g,mean_b,gather_radiance\n"
            )
        );
        // Without a reference: the estimate is the error, the columns of the
        // reference blank, never NaN.
        let mut e = row("cache", 1.0, 2e-3);
        (e.rmse, e.mean_r, e.mean_g, e.mean_b) = (None, None, None, None);
        (e.estimated_relmse, e.error_from) = (Some(2e-3), "estimate");
        let line = csv(&[e]).lines().nth(1).unwrap().to_string();
        assert!(line.contains(",,2.000000e-3,2.000000e-3,estimate,,,,"), "{line}");
    }

    #[test]
    fn error_at_time_follows_the_log_log_line() {
        // relMSE = 0.4 / t at 1, 4 and 16 s: exact on the line between and beyond.
        let rows = vec![row("path", 16.0, 0.025), row("path", 1.0, 0.4), row("path", 4.0, 0.1), row("c", 1.0, 1.0)];
        for t in [2.0, 8.0, 0.5, 32.0] {
            let e = error_at_time(&rows, "path", t).unwrap();
            assert!((e - 0.4 / t).abs() < 1e-9 * e.max(1.0), "{t}: {e}");
        }
        assert_eq!(error_at_time(&rows, "c", 1.0), None);
    }

    #[test]
    fn the_table_sets_the_path_tracer_beside_the_peer() {
        // relMSE ∝ 1/t for both: the peer reaches 5e-3 at 2 s, the path tracer at
        // 8 s, the cache at once (1 s); at 64 spp the path tracer takes twice the
        // peer's time for twice its error.
        let mut rows = vec![row("path", 2.0, 2e-2), row("path", 8.0, 5e-3), row("cache", 1.0, 1e-3)];
        rows.extend([row("mitsuba", 1.0, 1e-2), row("mitsuba", 4.0, 2.5e-3)]);
        for (r, spp) in rows.iter_mut().zip([16, 64, 4, 16, 64]) {
            r.spp = spp;
        }
        let mut report = Report {
            rows,
            photon_seconds: 0.0,
            peer: Some("Mitsuba llvm_ad_rgb on 2 threads".into()),
            reference_noise: None,
            estimated: false,
        };
        let t = table(&report, 5e-3);
        assert!(t.contains("  mitsuba     2.00s"), "{t}");
        assert!(t.contains("cache / mitsuba 0.500"), "{t}");
        assert!(t.contains("against the peer (Mitsuba llvm_ad_rgb on 2 threads)"), "{t}");
        assert!(t.contains("seconds per sample 2.00, relMSE 2.000"), "{t}");
        assert!(!t.contains("gather"), "a method that did not run is not listed: {t}");
        report.rows.retain(|r| r.method != "mitsuba");
        report.peer = None;
        assert!(!table(&report, 5e-3).contains("mitsuba"));
    }

    #[test]
    fn best_within_takes_the_lowest_error_in_time_and_the_report_is_written() {
        let mut rows = vec![row("cache-tl", 1.0, 3e-3), row("cache-tl", 2.0, 1e-3), row("cache-tl", 4.0, 5e-4)];
        assert_eq!(best_within(&rows, "cache-tl", 2.5).map(|r| r.relmse), Some(1e-3));
        assert!(best_within(&rows, "cache-tl", 0.5).is_none());
        assert!(best_within(&rows, "cache-ward", 10.0).is_none());
        // Every weighting's sweep, records growing with K, through the plots.
        for (i, w) in ["cache-ward", "cache-hessian"].iter().enumerate() {
            for k in [0.5f32, 1.0, 2.0] {
                let mut r = row(w, k as f64 + i as f64, 1e-3 / k as f64);
                r.k = k;
                r.records = (100.0 * k * k) as usize;
                rows.push(r);
            }
        }
        for (j, r) in rows.iter_mut().enumerate().take(3) {
            r.k = [0.5, 1.0, 2.0][j];
            r.records = 100 * (j + 1);
        }
        rows.push(row("cache", 3.0, 2e-3));
        let dir = std::env::temp_dir().join(format!("icpreview-bench-write-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let report = Report { rows, photon_seconds: 0.1, peer: None, estimated: false, reference_noise: None };
        write(&dir, &report).unwrap();
        for name in ["error-vs-time", "records-vs-k", "error-vs-records"] {
            let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
            assert!(svg.contains("cache-hessian"), "{name}.svg names every weighting");
            assert!(image::open(dir.join(format!("{name}.png"))).unwrap().width() == 720);
        }
        assert!(!std::fs::read_to_string(dir.join("error-vs-time.svg")).unwrap().contains("less the reference"));
        // With the reference's noise known, its curves' points less it beside them.
        let with_noise = Report { reference_noise: Some(1e-4), rows: report.rows.clone(), ..report };
        write(&dir, &with_noise).unwrap();
        let svg = std::fs::read_to_string(dir.join("error-vs-time.svg")).unwrap();
        assert!(svg.contains("cache, less the reference"), "the truth's points are drawn");
        // Without a reference the error plots say that their errors are estimates.
        write(&dir, &Report { estimated: true, reference_noise: None, ..with_noise }).unwrap();
        for name in ["error-vs-time", "error-vs-records"] {
            let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
            assert!(svg.contains("estimated"), "{name}.svg flags the estimate");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
