//! Log–log line plots for the speed-vs-error report, drawn with plotters into SVG
//! and PNG. Text uses the Ubuntu Light face embedded by `epaint_default_fonts` (the
//! font egui itself ships), registered with plotters' ab_glyph renderer, so plots
//! need no system fonts.

use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::Once;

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

const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded face is a valid TrueType font; failure would only drop text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

impl Plot {
    /// Log ranges covering every positive finite point, padded to whole decades.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
        for &(x, y) in self.series.iter().flat_map(|s| s.points.iter()) {
            if x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite() {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
        }
        if !x0.is_finite() {
            return ((0.1, 10.0), (0.1, 10.0));
        }
        let dec = |a: f64, b: f64| {
            let (lo, hi) = (10f64.powf(a.log10().floor()), 10f64.powf(b.log10().ceil()));
            (lo, if hi > lo { hi } else { lo * 10.0 })
        };
        (dec(x0, x1), dec(y0, y1))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        register_font();
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| Error::Plot(format!("{e:?}"));
        root.fill(&WHITE).map_err(err)?;
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FONT, 13))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| format!("{v}"))
            .draw()
            .map_err(err)?;
        for s in &self.series {
            let c = RGBColor(s.color[0], s.color[1], s.color[2]);
            let pts = s.points.clone();
            let anno = if s.lines {
                chart.draw_series(LineSeries::new(pts.clone(), c.stroke_width(2))).map_err(err)?
            } else {
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled()))).map_err(err)?
            };
            anno.label(&s.name).legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
            if s.lines {
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(err)?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 13))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }

    pub fn svg(&self, w: u32, h: u32) -> Result<String> {
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
            self.draw(&root)?;
        }
        Ok(out)
    }

    pub fn png(&self, w: u32, h: u32) -> Result<image::RgbImage> {
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(&root)?;
        }
        image::RgbImage::from_raw(w, h, buf).ok_or_else(|| Error::Plot("buffer size".into()))
    }
}
