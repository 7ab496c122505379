//! Figures: panels of labelled curves, written as CSV (the data), SVG and PNG.
//!
//! Text is laid out with the DejaVu Sans font shipped in `models/data/fonts`, so a figure
//! looks the same on every machine and needs no system fonts.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A curve from x and y samples.
    pub fn new(label: impl Into<String>, xs: &[f64], ys: &[f64]) -> Series {
        Series {
            label: label.into(),
            points: xs.iter().copied().zip(ys.iter().copied()).collect(),
        }
    }
}

/// A marked point with a note (e.g. the knee of a curve).
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// Where.
    pub at: (f64, f64),
    /// What it marks.
    pub note: String,
}

/// One panel of a figure.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Panel {
    /// The panel's title, e.g. `(a) angular speed`.
    pub title: String,
    /// The x-axis label with unit.
    pub x_label: String,
    /// The y-axis label with unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Marked points.
    pub markers: Vec<Marker>,
}

/// A figure: panels in a grid.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Figure {
    /// The file stem, e.g. `fig5`.
    pub name: String,
    /// The figure's title.
    pub title: String,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
}

/// A figure that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write '{path}': {message}")]
pub struct PlotError {
    /// The file.
    pub path: String,
    /// What failed.
    pub message: String,
}

const FONT: &[u8] = include_bytes!("../data/fonts/DejaVuSans.ttf");
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

impl Figure {
    /// Writes `<name>.csv`, `<name>.svg` and `<name>.png` into `dir`; returns their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
        std::fs::create_dir_all(dir).map_err(|e| PlotError {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
        let csv = dir.join(format!("{}.csv", self.name));
        std::fs::write(&csv, self.to_csv()).map_err(|e| PlotError {
            path: csv.display().to_string(),
            message: e.to_string(),
        })?;
        static REGISTER: Once = Once::new();
        REGISTER.call_once(|| {
            // Both backends lay text out with this font. It ships with the crate and is valid;
            // were it not, rendering would report the missing font as an error.
            let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
        });
        let size = self.size();
        let svg = dir.join(format!("{}.svg", self.name));
        self.render(SVGBackend::new(&svg, size).into_drawing_area())
            .map_err(|message| PlotError {
                path: svg.display().to_string(),
                message,
            })?;
        let png = dir.join(format!("{}.png", self.name));
        self.render(BitMapBackend::new(&png, size).into_drawing_area())
            .map_err(|message| PlotError {
                path: png.display().to_string(),
                message,
            })?;
        Ok(vec![csv, svg, png])
    }

    /// The figure's data in long form: `panel,series,x,y`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("panel,series,x,y\n");
        for p in &self.panels {
            for series in &p.series {
                for (x, y) in &series.points {
                    let _ = writeln!(s, "\"{}\",\"{}\",{x},{y}", p.title, series.label);
                }
            }
            for m in &p.markers {
                let _ = writeln!(
                    s,
                    "\"{}\",\"marker: {}\",{},{}",
                    p.title, m.note, m.at.0, m.at.1
                );
            }
        }
        s
    }

    /// A compact text of the figure for regression snapshots: every series down-sampled to
    /// at most `points` samples (evenly by index, the last included), values rounded to four
    /// significant digits so that the text is stable across machines.
    pub fn summary(&self, points: usize) -> String {
        let mut s = format!("{} ({})\n", self.title, self.name);
        for p in &self.panels {
            let _ = writeln!(s, "{}  [{} vs {}]", p.title, p.y_label, p.x_label);
            for series in &p.series {
                let n = series.points.len();
                let step = n.div_ceil(points.max(1)).max(1);
                let _ = write!(s, "  {} ({n} points):", series.label);
                for (k, (x, y)) in series.points.iter().enumerate() {
                    if k % step == 0 || k + 1 == n {
                        let _ = write!(s, " ({}, {})", round4(*x), round4(*y));
                    }
                }
                s.push('\n');
            }
            for m in &p.markers {
                let _ = writeln!(
                    s,
                    "  marker {}: ({}, {})",
                    m.note,
                    round4(m.at.0),
                    round4(m.at.1)
                );
            }
        }
        s
    }

    fn grid(&self) -> (usize, usize) {
        let cols = self.columns.max(1).min(self.panels.len().max(1));
        (self.panels.len().div_ceil(cols), cols)
    }

    fn size(&self) -> (u32, u32) {
        let (rows, cols) = self.grid();
        (520 * cols as u32, 360 * rows as u32 + 40)
    }

    fn render<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 22)).map_err(err)?;
        let (rows, cols) = self.grid();
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in self.panels.iter().zip(areas) {
            draw_panel(panel, &area).map_err(err)?;
        }
        root.present().map_err(err)
    }
}

/// `x` to four significant digits, printed shortest (and `0` for tiny round-off).
pub fn round4(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x.abs() < 1e-12 {
        return "0".into();
    }
    let digits = 3 - x.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits);
    let r = (x * scale).round() / scale;
    format!("{r}")
}

/// The data's extent, padded, never degenerate.
fn extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(1e-9 * hi.abs().max(1.0));
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let points = || {
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .chain(panel.markers.iter().map(|m| m.at))
    };
    let (x0, x1) = extent(points().map(|p| p.0));
    let (y0, y1) = extent(points().map(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style(("sans-serif", 12))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (k, s) in panel.series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            // One-pixel lines: thicker ones get miter spikes at the sharp corners of events.
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(1),
            ))?
            .label(s.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
    }
    for m in &panel.markers {
        let note = EmptyElement::at(m.at)
            + Circle::new((0, 0), 5, BLACK.filled())
            + Text::new(m.note.clone(), (8, -18), ("sans-serif", 13).into_font());
        chart.draw_series(std::iter::once(note))?;
    }
    if !panel.series.is_empty() {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_four_significant_digits() {
        assert_eq!(round4(1.234567), "1.235");
        assert_eq!(round4(-0.000123456), "-0.0001235");
        assert_eq!(round4(98765.4), "98770");
        assert_eq!(round4(1e-15), "0");
    }

    #[test]
    fn writes_csv_svg_and_png() {
        let dir = std::env::temp_dir().join(format!("clutchwork-plot-{}", std::process::id()));
        let xs: Vec<f64> = (0..50).map(|k| k as f64 * 0.1).collect();
        let ys: Vec<f64> = xs.iter().map(|x| x.sin()).collect();
        let fig = Figure {
            name: "test".into(),
            title: "A test".into(),
            columns: 2,
            panels: vec![
                Panel {
                    title: "(a) sine".into(),
                    x_label: "t (s)".into(),
                    y_label: "y".into(),
                    series: vec![Series::new("sin", &xs, &ys)],
                    markers: vec![Marker {
                        at: (1.5, 1.0),
                        note: "peak".into(),
                    }],
                },
                Panel::default(),
            ],
        };
        let files = fig.write(&dir).unwrap();
        assert_eq!(files.len(), 3);
        let csv = std::fs::read_to_string(&files[0]).unwrap();
        assert!(csv.starts_with("panel,series,x,y\n\"(a) sine\",\"sin\",0,0\n"));
        assert!(csv.contains("marker: peak"));
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("<svg") && svg.contains("(a) sine"));
        let png = std::fs::read(&files[2]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        if std::env::var_os("KEEP_PLOT").is_none() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
}
