//! Log–log line plots for the speed-vs-error report: SVG with labels and a PNG of the
//! same drawing (lines, markers, decade grid and legend swatches; the labels are in
//! the SVG, since rasterising text would need a font dependency).

use image::{Rgb, RgbImage};
use std::fmt::Write as _;

pub struct Series {
    pub name: String,
    pub color: [u8; 3],
    pub points: Vec<(f64, f64)>,
    /// Join the points (else markers only).
    pub lines: bool,
}

pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

const MARGIN: (f64, f64, f64, f64) = (70.0, 20.0, 40.0, 50.0); // left, right, top, bottom

impl Plot {
    /// Decade-aligned log ranges covering every positive finite point.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let pts = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !x0.is_finite() {
            return ((0.0, 1.0), (0.0, 1.0));
        }
        let dec = |a: f64, b: f64| {
            let (lo, hi) = (a.log10().floor(), b.log10().ceil());
            (lo, if hi > lo { hi } else { lo + 1.0 })
        };
        (dec(x0, x1), dec(y0, y1))
    }

    fn mapper(&self, w: f64, h: f64) -> impl Fn(f64, f64) -> (f64, f64) {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let (l, r, t, b) = MARGIN;
        move |x: f64, y: f64| {
            let fx = (x.max(1e-300).log10() - x0) / (x1 - x0);
            let fy = (y.max(1e-300).log10() - y0) / (y1 - y0);
            (l + fx * (w - l - r), h - b - fy * (h - t - b))
        }
    }

    pub fn svg(&self, w: u32, h: u32) -> String {
        let (wf, hf) = (w as f64, h as f64);
        let map = self.mapper(wf, hf);
        let ((x0, x1), (y0, y1)) = self.ranges();
        let (l, r, t, b) = MARGIN;
        let mut s = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
             <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">{}</text>",
            wf / 2.0,
            esc(&self.title)
        );
        for d in x0 as i32..=x1 as i32 {
            let (px, _) = map(10f64.powi(d), 1.0);
            let _ = writeln!(s, "<line x1=\"{px:.1}\" y1=\"{t}\" x2=\"{px:.1}\" y2=\"{}\" stroke=\"#ddd\"/>", hf - b);
            let _ = writeln!(s, "<text x=\"{px:.1}\" y=\"{}\" text-anchor=\"middle\">1e{d}</text>", hf - b + 16.0);
        }
        for d in y0 as i32..=y1 as i32 {
            let (_, py) = map(1.0, 10f64.powi(d));
            let _ = writeln!(s, "<line x1=\"{l}\" y1=\"{py:.1}\" x2=\"{}\" y2=\"{py:.1}\" stroke=\"#ddd\"/>", wf - r);
            let _ = writeln!(s, "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">1e{d}</text>", l - 6.0, py + 4.0);
        }
        let _ = writeln!(
            s,
            "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>",
            wf - l - r,
            hf - t - b
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            (l + wf - r) / 2.0,
            hf - 10.0,
            esc(&self.x_label)
        );
        let _ = writeln!(
            s,
            "<text transform=\"translate(16,{}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
            (t + hf - b) / 2.0,
            esc(&self.y_label)
        );
        for (i, se) in self.series.iter().enumerate() {
            let c = format!("rgb({},{},{})", se.color[0], se.color[1], se.color[2]);
            if se.lines && se.points.len() > 1 {
                let pts: Vec<String> = se
                    .points
                    .iter()
                    .map(|&(x, y)| {
                        let (px, py) = map(x, y);
                        format!("{px:.1},{py:.1}")
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    "<polyline points=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"2\"/>",
                    pts.join(" ")
                );
            }
            for &(x, y) in &se.points {
                let (px, py) = map(x, y);
                let _ = writeln!(s, "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"3.5\" fill=\"{c}\"/>");
            }
            let ly = t + 16.0 + 18.0 * i as f64;
            let _ = writeln!(
                s,
                "<rect x=\"{}\" y=\"{}\" width=\"12\" height=\"12\" fill=\"{c}\"/>",
                wf - r - 130.0,
                ly - 10.0
            );
            let _ = writeln!(s, "<text x=\"{}\" y=\"{ly}\">{}</text>", wf - r - 112.0, esc(&se.name));
        }
        s.push_str("</svg>\n");
        s
    }

    pub fn png(&self, w: u32, h: u32) -> RgbImage {
        let (wf, hf) = (w as f64, h as f64);
        let map = self.mapper(wf, hf);
        let ((x0, x1), (y0, y1)) = self.ranges();
        let (l, r, t, b) = MARGIN;
        let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
        let grey = [221, 221, 221];
        for d in x0 as i32..=x1 as i32 {
            let (px, _) = map(10f64.powi(d), 1.0);
            line(&mut img, (px, t), (px, hf - b), grey, 1);
        }
        for d in y0 as i32..=y1 as i32 {
            let (_, py) = map(1.0, 10f64.powi(d));
            line(&mut img, (l, py), (wf - r, py), grey, 1);
        }
        for (a, c) in [
            ((l, t), (wf - r, t)),
            ((wf - r, t), (wf - r, hf - b)),
            ((wf - r, hf - b), (l, hf - b)),
            ((l, hf - b), (l, t)),
        ] {
            line(&mut img, a, c, [0, 0, 0], 1);
        }
        for (i, se) in self.series.iter().enumerate() {
            if se.lines {
                for p in se.points.windows(2) {
                    line(&mut img, map(p[0].0, p[0].1), map(p[1].0, p[1].1), se.color, 2);
                }
            }
            for &(x, y) in &se.points {
                let (px, py) = map(x, y);
                dot(&mut img, px, py, 3.5, se.color);
            }
            let ly = t + 16.0 + 18.0 * i as f64;
            for dy in 0..12 {
                line(
                    &mut img,
                    (wf - r - 130.0, ly - 10.0 + dy as f64),
                    (wf - r - 118.0, ly - 10.0 + dy as f64),
                    se.color,
                    1,
                );
            }
        }
        img
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn dot(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
    let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
    let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (dx, dy) = (x as f64 - cx, y as f64 - cy);
            if dx * dx + dy * dy <= r * r && x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                img.put_pixel(x as u32, y as u32, Rgb(c));
            }
        }
    }
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: [u8; 3], width: u32) {
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for i in 0..=steps {
        let f = i as f64 / steps as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f);
        if width <= 1 {
            if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
                img.put_pixel(x as u32, y as u32, Rgb(c));
            }
        } else {
            dot(img, x, y, width as f64 * 0.5, c);
        }
    }
}
