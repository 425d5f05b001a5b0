//! The automation harness of `view --screenshot`: drives the job through
//! `--exit-after-passes` passes, optionally changes K (`--then-k`), captures the
//! window and writes the screenshot, the displayed image and records, then exits.

use super::*;

/// Frames that draw the last pass's image before `--then-k` or `--then-camera`
/// changes it.
const SETTLE_FRAMES: u32 = 2;

impl Viewer {
    pub(super) fn automate(&mut self, ctx: &egui::Context) {
        let error = lock(&self.shared.error).clone();
        let idle: Vec<f32> = self.frame_times.iter().rev().take(IDLE_FRAMES as usize - 2).copied().collect();
        let frame_ms = 1e3 * idle.iter().sum::<f32>() / idle.len().max(1) as f32;
        let median_ms = {
            let mut v = idle.clone();
            v.sort_by(f32::total_cmp);
            1e3 * v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        let ui_ms = 1e3 * self.ui_times.iter().rev().take(idle.len()).sum::<f32>() / idle.len().max(1) as f32;
        let records = self.frame.as_ref().map_or(0, |f| f.records.len());
        let Some(a) = &mut self.automation else { return };
        if let Some(r) = lock(&a.result).take() {
            let code = match (&r, &error) {
                (Err(e), _) => {
                    eprintln!("error: {e}");
                    1
                }
                (Ok(()), Some(e)) => {
                    eprintln!("error: {e}");
                    EXIT_JOB_FAILED
                }
                (Ok(()), None) => 0,
            };
            eprintln!(
                "frame time {frame_ms:.1} ms (median {median_ms:.1} ms), building the UI {ui_ms:.2} ms of it (mean of {} frames, job idle), {records} records; the last new frame's texture ({} layer) took {:.2} ms",
                idle.len(),
                self.layer.name(),
                1e3 * self.texture_seconds
            );
            self.exit.store(code, Ordering::Relaxed);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if a.requested {
            // The capture arrives with a later frame.
            ctx.request_repaint();
            return;
        }
        if a.started.elapsed().as_secs_f64() > AUTOMATION_TIMEOUT_S {
            eprintln!("error: {} passes not done after {AUTOMATION_TIMEOUT_S}s", a.passes);
            self.exit.store(EXIT_TIMEOUT, Ordering::Relaxed);
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let ready = error.is_some()
            || self.frame.as_ref().is_some_and(|f| {
                (f.passes_done >= a.passes || f.finished) && a.settings_seq_after.is_none_or(|s| f.settings_seq > s)
            });
        if !ready {
            // As in interactive use, the render thread's new images wake the window
            // (and a running step's progress bar does, 10 times a second); frames
            // drawn for nothing would take cores from it and lengthen the latencies
            // measured here. The timeout is checked at least 4 times a second.
            ctx.request_repaint_after(std::time::Duration::from_millis(250));
            return;
        }
        if (a.then_camera.is_some() || a.then_k.is_some()) && a.shown < SETTLE_FRAMES {
            // A user's change finds the window settled: the last pass's image (and
            // its records' overlay layer) drawn, the job idle. (A zero delay would
            // make egui draw the frame after the change too, with the old image,
            // on the cores the re-read needs: it repaints twice per such request.)
            a.shown += 1;
            ctx.request_repaint_after(std::time::Duration::from_millis(1));
            return;
        }
        // After a camera or K change, as after a slider's release, nothing asks for a
        // frame until the render thread publishes the new image (a frame of the old
        // one would take the cores its re-read needs); the timeout still runs.
        let wait = std::time::Duration::from_millis(250);
        if let Some(c) = a.then_camera.take()
            && error.is_none()
        {
            a.settings_seq_after = self.frame.as_ref().map(|f| f.settings_seq);
            a.shown = 0;
            let _ = self.tx.send(Control::SetCamera(c));
            ctx.request_repaint_after(wait);
            return;
        }
        if let Some(k) = a.then_k.take()
            && error.is_none()
        {
            a.settings_seq_after = self.frame.as_ref().map(|f| f.settings_seq);
            a.shown = 0;
            // As the slider does: the weighting keeps its kind, K changes.
            a.k_sent = Some(Instant::now());
            if let Some(f) = &self.frame {
                let mut s = f.settings.clone();
                s.ic.weighting = s.ic.weighting.with_k(Some(k));
                self.send_settings(s);
            }
            ctx.request_repaint_after(wait);
            return;
        }
        ctx.request_repaint();
        a.shown += 1;
        // The frame's texture has been painted before capturing; the frames painted
        // meanwhile (job idle) give the frame time reported at exit.
        if a.shown < IDLE_FRAMES {
            return;
        }
        a.requested = true;
        let mut dumped: Result<(), String> = Ok(());
        let mut snapshot_dir = None;
        if let Some(frame) = &self.frame
            && error.is_none()
        {
            if let Some(p) = &a.dump_image {
                let ppp = ctx.pixels_per_point();
                let rect = self.image_rect.unwrap_or(egui::Rect::NOTHING);
                let meta = serde_json::json!({
                    "rect_px": [rect.min.x * ppp, rect.min.y * ppp, rect.width() * ppp, rect.height() * ppp],
                    "pixels_per_point": ppp,
                    "exposure": self.prefs.exposure,
                    "srgb": self.prefs.srgb,
                    "overlay": self.prefs.overlay,
                    "layer": self.layer.name(),
                    "layer_note": self.layer_note,
                    "passes_done": frame.passes_done,
                    "records": frame.records.len(),
                    "seq": frame.seq,
                    "k": frame.settings.ic.weighting.k(),
                    "rebuild": frame.rebuild,
                });
                let json = serde_json::to_vec_pretty(&meta).unwrap_or_default();
                dumped = frame
                    .image
                    .save(p, 0.0)
                    .and_then(|_| icpreview::output::write_atomic(&p.with_extension("json"), &json))
                    .map_err(|e| format!("{e:#}"));
            }
            if let Some(p) = &a.dump_records
                && dumped.is_ok()
            {
                dumped = icpreview::irradiance::write_records_csv(p, &frame.records).map_err(|e| format!("{e:#}"));
            }
            if a.save_snapshot && dumped.is_ok() {
                let snap = snapshot::Snapshot {
                    image: &frame.image,
                    records: &frame.records,
                    lookups: &frame.lookups,
                    reference: self.reference.as_ref().map(|r| &r.image),
                    exposure: self.prefs.exposure,
                    srgb: self.prefs.srgb,
                    parameters: Self::parameters(&self.prefs, frame),
                    stats: frame.stats.clone(),
                };
                match snapshot::write(&self.snapshot_dir, &snap) {
                    Ok(dir) => {
                        println!("snapshot: {}", dir.display());
                        snapshot_dir = Some(dir);
                    }
                    Err(e) => dumped = Err(format!("{e:#}")),
                }
            }
        }
        let out = a.screenshot.clone();
        let result = a.result.clone();
        let ctx2 = ctx.clone();
        let view_px = self.image_rect.map(|r| image_rect_px(r, ctx.pixels_per_point()));
        ctx.request_screenshot(move |img| {
            let r =
                dumped.and_then(|_| save_color_image(&out, &img).map_err(|e| format!("{e:#}"))).and_then(|_| {
                    match (snapshot_dir, view_px) {
                        (Some(dir), Some(px)) => {
                            snapshot::write_capture(&dir.join("view.png"), &img, px).map_err(|e| format!("{e:#}"))
                        }
                        _ => Ok(()),
                    }
                });
            *lock(&result) = Some(r);
            ctx2.request_repaint();
        });
    }
}
