//! Figures: panels of labelled curves, written as CSV (the data), SVG and PNG.
//!
//! Text is laid out with the DejaVu Sans font shipped in `models/data/fonts`, so a figure
//! looks the same on every machine and needs no system fonts.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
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
        // Panels with a legend beside them are as much wider.
        let legend = (self.panels.iter())
            .filter(|p| p.series.len() > 1)
            .map(|p| {
                legend_width(
                    &p.series
                        .iter()
                        .map(|s| s.label.as_str())
                        .collect::<Vec<_>>(),
                )
            })
            .max()
            .unwrap_or(0);
        ((520 + legend) * cols as u32, 360 * rows as u32 + 40)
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

/// The dash pattern of the `k`-th curve of a panel, `(dash, gap)` in pixels (`None`: solid),
/// so that curves stay apart in greyscale print as well as by their colour.
fn dashes(k: usize) -> Option<(u32, u32)> {
    [None, Some((8, 4)), Some((2, 3)), Some((14, 4))][k % 4]
}

/// The labels of an axis over `[lo, hi]` with about `ticks` ticks: as many decimals (or
/// significant digits, in scientific notation for large and small magnitudes) as the tick
/// spacing needs, so that no two ticks read the same however far the range is from zero.
pub fn tick_label(lo: f64, hi: f64, ticks: usize) -> impl Fn(&f64) -> String {
    let step = ((hi - lo) / ticks.max(1) as f64).abs();
    let magnitude = lo.abs().max(hi.abs());
    let scientific = magnitude >= 1e5 || (magnitude < 1e-3 && magnitude > 0.0);
    let digits = if step > 0.0 && step.is_finite() {
        if scientific {
            ((magnitude / step).log10().ceil() as i64).clamp(1, 15) as usize
        } else {
            (1 - step.log10().floor() as i64).clamp(0, 15) as usize
        }
    } else {
        3
    };
    move |v: &f64| {
        // A tick at zero computed as a tiny remainder reads as zero.
        let v = if v.abs() < step * 1e-9 { 0.0 } else { *v };
        if scientific {
            format!("{v:.digits$e}")
        } else {
            format!("{v:.digits$}")
        }
    }
}

/// The width (pixels) a legend of `labels` takes beside a panel, in a 12-pixel font.
fn legend_width(labels: &[&str]) -> u32 {
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    44 + 7 * longest as u32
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
    // Several curves get a legend beside the plot, where it hides no data; one curve is
    // named by its axis.
    let labels: Vec<&str> = panel.series.iter().map(|s| s.label.as_str()).collect();
    let legend = labels.len() > 1;
    let legend_space = if legend { legend_width(&labels) } else { 0 };
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(8)
        .margin_right(8 + legend_space)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let (x_ticks, y_ticks) = (8, 8);
    let x_format = tick_label(x0, x1, x_ticks);
    let y_format = tick_label(y0, y1, y_ticks);
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_labels(x_ticks)
        .y_labels(y_ticks)
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .label_style(("sans-serif", 12))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (k, s) in panel.series.iter().enumerate() {
        // One-pixel lines: thicker ones get miter spikes at the sharp corners of events.
        let style = PALETTE[k % PALETTE.len()].stroke_width(1);
        let points = s.points.iter().copied();
        let drawn = match dashes(k) {
            None => chart.draw_series(LineSeries::new(points, style))?,
            Some((dash, gap)) => {
                chart.draw_series(DashedLineSeries::new(points, dash, gap, style))?
            }
        };
        drawn.label(s.label.as_str());
    }
    for m in &panel.markers {
        let note = EmptyElement::at(m.at)
            + Circle::new((0, 0), 5, BLACK.filled())
            + Text::new(m.note.clone(), (8, -18), ("sans-serif", 13).into_font());
        chart.draw_series(std::iter::once(note))?;
    }
    if legend {
        // In the panel's right margin, top-aligned with the plot: a sample of each curve's
        // colour and dash, then its name.
        let (width, _) = area.dim_in_pixel();
        let x = width as i32 - legend_space as i32;
        for (k, label) in labels.iter().enumerate() {
            let y = 44 + 18 * k as i32;
            let sample = vec![(x, y), (x + 24, y)];
            let style = PALETTE[k % PALETTE.len()].stroke_width(2);
            match dashes(k) {
                None => area.draw(&PathElement::new(sample, style))?,
                Some((dash, gap)) => {
                    area.draw(&DashedPathElement::new(sample, dash, gap, style))?
                }
            }
            let font = ("sans-serif", 12).into_font().color(&BLACK);
            area.draw(&Text::new(label.to_string(), (x + 30, y - 7), font))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_never_repeat_however_far_the_range_is_from_zero() {
        for (lo, hi) in [
            (0.0, 1.0),
            (-0.05, 20.5),
            (1000.001, 1000.002),
            (299.9, 300.1),
            (-1e-5, 1e-5),
            (1e6, 1e6 + 3.0),
            (0.0, 1.2e7),
            (4.56781, 4.56782),
        ] {
            let label = tick_label(lo, hi, 8);
            // Ticks at every "nice" spacing the axis may pick: 1, 2 or 5 times a power of
            // ten, at least an eighth of the range.
            let least = (hi - lo) / 8.0;
            let decade = 10f64.powf(least.log10().floor());
            for step in [1.0, 2.0, 5.0, 10.0]
                .map(|m| m * decade)
                .into_iter()
                .filter(|s| *s >= least)
            {
                let ticks: Vec<f64> = ((lo / step).ceil() as i64..=(hi / step).floor() as i64)
                    .map(|k| k as f64 * step)
                    .collect();
                let texts: Vec<String> = ticks.iter().map(&label).collect();
                let mut unique = texts.clone();
                unique.dedup();
                assert_eq!(unique, texts, "[{lo}, {hi}] every {step}");
                if step < (hi - lo) / 2.0 {
                    assert!(texts.len() >= 2, "[{lo}, {hi}] every {step}: {texts:?}");
                }
            }
        }
        assert_eq!(tick_label(0.0, 8.0, 8)(&2.0), "2.0");
        assert_eq!(tick_label(-1.0, 1.0, 8)(&-1e-17), "0.00");
    }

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
