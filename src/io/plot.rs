//! Line plots as SVG, for the curves an engineer reads faster than a table:
//! a time history (moment against time, stages shaded and named) or a sweep
//! result (peak moment against obstacle height, one line per configuration),
//! and the report's small panels: [`Figure`] carries the lines, shaded
//! [`Band`]s, vertical [`Marker`]s (heights), horizontal [`Level`]s
//! (thresholds, targets) and an optional logarithmic y axis.
//!
//! Drawn with plotters: SVG (renders in any browser, embeds in reports) or
//! PNG (with a shipped font, so no system font packages are needed). Line
//! colours repeat after ten, dashed, then dotted ([`style_of`]).
//!
//! A CSV history is read with the `csv` crate (quoted fields may hold commas).

use crate::error::{Error, Result};
use arrow_array::{Array, BooleanArray, Float64Array, RecordBatch, UInt32Array, UInt64Array, UInt8Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A table of numeric columns read from Parquet or CSV.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Columns by name (numeric columns only; nulls as NaN).
    pub cols: BTreeMap<String, Vec<f64>>,
    /// Text columns of swept parameters (dotted names, e.g. `bump.sides`).
    pub text: BTreeMap<String, Vec<String>>,
}

/// A numeric Arrow column as f64 (nulls as NaN); None for other types.
pub(crate) fn num_column(a: &dyn Array) -> Option<Vec<f64>> {
    let any = a.as_any();
    let get = |valid: &dyn Fn(usize) -> bool, v: &dyn Fn(usize) -> f64| -> Vec<f64> {
        (0..a.len()).map(|i| if valid(i) { v(i) } else { f64::NAN }).collect()
    };
    if let Some(x) = any.downcast_ref::<Float64Array>() {
        return Some(get(&|i| x.is_valid(i), &|i| x.value(i)));
    }
    if let Some(x) = any.downcast_ref::<UInt32Array>() {
        return Some(get(&|i| x.is_valid(i), &|i| x.value(i) as f64));
    }
    if let Some(x) = any.downcast_ref::<UInt64Array>() {
        return Some(get(&|i| x.is_valid(i), &|i| x.value(i) as f64));
    }
    if let Some(x) = any.downcast_ref::<UInt8Array>() {
        return Some(get(&|i| x.is_valid(i), &|i| x.value(i) as f64));
    }
    // A flag (limits.parquet's `search_failed`) as 1 or 0.
    if let Some(x) = any.downcast_ref::<BooleanArray>() {
        return Some(get(&|i| x.is_valid(i), &|i| if x.value(i) { 1.0 } else { 0.0 }));
    }
    None
}

fn parquet_files(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        let name = p.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        if p.is_dir() {
            parquet_files(&p, out)?;
        } else if name.ends_with(".parquet") && !name.starts_with('.') {
            out.push(p);
        }
    }
    Ok(())
}

/// The numeric columns of a CSV file with a header row (a quoted field may
/// hold commas; a field that is not a number, or a missing one, reads as NaN).
fn read_csv(path: &Path) -> Result<Table> {
    let bad = |e: csv::Error| {
        let message = e.to_string();
        match e.into_kind() {
            csv::ErrorKind::Io(e) => Error::Io { path: path.to_path_buf(), source: e },
            _ => Error::Output { path: path.to_path_buf(), message },
        }
    };
    let mut r = csv::ReaderBuilder::new().flexible(true).trim(csv::Trim::All).from_path(path).map_err(bad)?;
    let head: Vec<String> = r.headers().map_err(bad)?.iter().map(str::to_string).collect();
    let mut cols = vec![Vec::new(); head.len()];
    for rec in r.records() {
        let rec = rec.map_err(bad)?;
        for (i, c) in cols.iter_mut().enumerate() {
            c.push(rec.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN));
        }
    }
    Ok(Table { cols: head.into_iter().zip(cols).collect(), ..Table::default() })
}

impl Table {
    /// Reads a Parquet file, a CSV file, or every Parquet file below a directory.
    pub fn read(path: &Path) -> Result<Self> {
        let io = |e: std::io::Error| Error::Io { path: path.to_path_buf(), source: e };
        let bad = |m: String| Error::Output { path: path.to_path_buf(), message: m };
        let mut t = Table::default();
        if path.extension().is_some_and(|e| e == "csv") {
            return read_csv(path);
        }
        let mut files = Vec::new();
        if path.is_dir() {
            let sum = path.join("summary");
            parquet_files(if sum.is_dir() { &sum } else { path }, &mut files).map_err(io)?;
            files.sort();
        } else {
            files.push(path.to_path_buf());
        }
        if files.is_empty() {
            return Err(bad("no Parquet files found".into()));
        }
        for f in files {
            let file = std::fs::File::open(&f).map_err(io)?;
            let reader = ParquetRecordBatchReaderBuilder::try_new(file)
                .and_then(|b| b.build())
                .map_err(|e| bad(e.to_string()))?;
            for b in reader {
                let b: RecordBatch = b.map_err(|e| bad(e.to_string()))?;
                for (i, field) in b.schema().fields().iter().enumerate() {
                    if let Some(v) = num_column(b.column(i).as_ref()) {
                        t.cols.entry(field.name().clone()).or_default().extend(v);
                    } else if field.name().contains('.') {
                        if let Some(a) = b.column(i).as_any().downcast_ref::<arrow_array::StringArray>() {
                            let e = t.text.entry(field.name().clone()).or_default();
                            e.extend((0..a.len()).map(|r| {
                                if a.is_valid(r) {
                                    a.value(r).to_string()
                                } else {
                                    String::new()
                                }
                            }));
                        }
                    }
                }
            }
        }
        Ok(t)
    }

    /// The column `name`, or an error listing the numeric columns.
    pub fn col(&self, name: &str, file: &Path) -> Result<&Vec<f64>> {
        self.cols.get(name).ok_or_else(|| Error::Output {
            path: file.to_path_buf(),
            message: format!(
                "no numeric column `{name}` (have: {})",
                self.cols.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        })
    }
}

/// How a line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// A continuous line.
    #[default]
    Solid,
    /// Long dashes.
    Dashed,
    /// Short dots.
    Dotted,
}

/// One line of a plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points, sorted by x.
    pub points: Vec<(f64, f64)>,
    /// Palette slot (see [`style_of`]); `None`: the series' position in the plot.
    pub slot: Option<usize>,
    /// Stroke width, px (0: the default, 2).
    pub width: u32,
    /// RGB colour overriding the palette slot's (the stroke stays the slot's).
    pub colour: Option<(u8, u8, u8)>,
}

impl Series {
    /// A line in the palette colour of its position.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.into(), points, slot: None, width: 0, colour: None }
    }

    /// The same line in palette slot `slot` (e.g. girder number − 1, so a girder keeps its colour).
    pub fn slot(mut self, slot: usize) -> Self {
        self.slot = Some(slot);
        self
    }

    /// The same line in colour `rgb`.
    pub fn colour(mut self, rgb: (u8, u8, u8)) -> Self {
        self.colour = Some(rgb);
        self
    }

    /// The same line `width` px wide.
    pub fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }
}

/// A vertical line across the plot at `x` (a height or a time), e.g. the recommended height.
#[derive(Debug, Clone)]
pub struct Marker {
    /// Where, in the x axis' unit.
    pub x: f64,
    /// Short label drawn at the top of the line (large plots only).
    pub label: String,
    /// RGB colour.
    pub colour: (u8, u8, u8),
    /// Stroke.
    pub dash: Dash,
    /// Also put a dot on every series where it crosses the line.
    pub dots: bool,
}

/// A horizontal reference line at `y`, e.g. a sensor threshold or the design moment.
#[derive(Debug, Clone)]
pub struct Level {
    /// Where, in the y axis' unit.
    pub y: f64,
    /// Short label drawn above the line's right end.
    pub label: String,
    /// RGB colour.
    pub colour: (u8, u8, u8),
    /// Stroke.
    pub dash: Dash,
}

/// A shaded x interval with its label (a stage of the bump test).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Start, in the x axis' unit.
    pub from: f64,
    /// End, in the x axis' unit.
    pub to: f64,
    /// What it is, e.g. "Stage II: wheel falling, 0–0.052 s".
    pub label: String,
}

/// Everything one plot shows.
#[derive(Debug, Clone)]
pub struct Figure {
    /// First line of the heading (a title with ", with " is split there when `subtitle` is empty).
    pub title: String,
    /// Second, smaller line of the heading.
    pub subtitle: String,
    /// x axis label, with its unit.
    pub xlabel: String,
    /// y axis label, with its unit.
    pub ylabel: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Shaded intervals.
    pub bands: Vec<Band>,
    /// Vertical lines.
    pub markers: Vec<Marker>,
    /// Horizontal lines (the y range is widened to show them).
    pub levels: Vec<Level>,
    /// Width and height, px.
    pub size: (u32, u32),
    /// Draw the series' legend (upper right, over the lines).
    pub legend: bool,
    /// The x range; `None`: the data's.
    pub x_range: Option<(f64, f64)>,
    /// A logarithmic y axis (values ≤ 0 are left out; it spans at most three
    /// decades below the largest value, or starts at a fifth of the lowest level).
    pub log_y: bool,
}

impl Figure {
    /// A plot of `series` at the default size (900 × 560 px) with a legend.
    pub fn new(
        title: impl Into<String>,
        xlabel: impl Into<String>,
        ylabel: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Figure {
            title: title.into(),
            subtitle: String::new(),
            xlabel: xlabel.into(),
            ylabel: ylabel.into(),
            series,
            bands: Vec::new(),
            markers: Vec::new(),
            levels: Vec::new(),
            size: SIZE,
            legend: true,
            x_range: None,
            log_y: false,
        }
    }

    /// The same figure with log10 of every y, each line cut where it leaves the axis' floor.
    fn to_log(&self) -> Figure {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let top =
            self.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|v| positive(*v)).fold(0.0, f64::max);
        let low_data = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|v| positive(*v))
            .fold(f64::INFINITY, f64::min)
            .max(1e-3 * top);
        let low_level = self.levels.iter().map(|l| l.y).filter(|v| positive(*v)).fold(f64::INFINITY, f64::min);
        let floor = if low_level.is_finite() { low_data.max(low_level / 5.0) } else { low_data };
        let mut g = self.clone();
        g.log_y = false;
        g.levels =
            self.levels.iter().filter(|l| positive(l.y)).map(|l| Level { y: l.y.log10(), ..l.clone() }).collect();
        g.series.clear();
        for s in &self.series {
            let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            let cross = |a: (f64, f64), b: (f64, f64)| (a.0 + (floor - a.1) / (b.1 - a.1) * (b.0 - a.0), floor);
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| p.1.is_finite()).collect();
            for (i, &q) in pts.iter().enumerate() {
                let above = q.1 >= floor;
                match (i.checked_sub(1).map(|j| pts[j]), above) {
                    (Some(p), true) if p.1 < floor => pieces.last_mut().expect("one").push(cross(p, q)),
                    (Some(p), false) if p.1 >= floor => {
                        pieces.last_mut().expect("one").push(cross(p, q));
                        pieces.push(Vec::new());
                    }
                    _ => {}
                }
                if above {
                    pieces.last_mut().expect("one").push(q);
                }
            }
            for (k, piece) in pieces.into_iter().filter(|p| !p.is_empty()).enumerate() {
                let mut t = s.clone();
                t.points = piece.into_iter().map(|(x, y)| (x, y.log10())).collect();
                if k > 0 {
                    t.label.clear();
                }
                g.series.push(t);
            }
        }
        g
    }

    /// The plot as an SVG document.
    pub fn svg(&self) -> std::result::Result<String, String> {
        use plotters::prelude::*;
        // The layout measures text (legend boxes) even for SVG.
        register_font();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, self.size).into_drawing_area();
            draw(root, self)?;
        }
        Ok(out)
    }

    /// The plot as a PNG file at `path`.
    pub fn png(&self, path: &Path) -> Result<()> {
        use plotters::prelude::*;
        register_font();
        let (w, h) = self.size;
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, self.size).into_drawing_area();
            draw(root, self).map_err(|m| Error::Output { path: path.to_path_buf(), message: m })?;
        }
        super::atomic::replace_with(path, |tmp| {
            let img = image::RgbImage::from_raw(w, h, buf)
                .ok_or_else(|| Error::Output { path: path.to_path_buf(), message: "bitmap size".into() })?;
            img.save_with_format(tmp, image::ImageFormat::Png)
                .map_err(|e| Error::Output { path: tmp.to_path_buf(), message: e.to_string() })
        })
    }
}

/// "Nice" tick positions (1, 2, 5 × 10^k) covering `[lo, hi]`.
pub fn ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Two significant digits, for a logarithmic axis' labels ("3.2", "10", "320").
fn fmt_sig(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    let mag = v.log10().floor();
    let step = 10f64.powf(mag - 1.0);
    fmt_tick((v / step).round() * step)
}

fn fmt_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

const COLOURS: [(u8, u8, u8); 10] = [
    (0x1f, 0x77, 0xb4),
    (0xd6, 0x27, 0x28),
    (0x2c, 0xa0, 0x2c),
    (0x94, 0x67, 0xbd),
    (0xff, 0x7f, 0x0e),
    (0x17, 0xbe, 0xcf),
    (0x8c, 0x56, 0x4b),
    (0xe3, 0x77, 0xc2),
    (0x7f, 0x7f, 0x7f),
    (0xbc, 0xbd, 0x22),
];

/// The colour and stroke of palette slot `slot`: ten colours, solid for
/// slots 0–9, dashed for 10–19, dotted for 20–29, and so on — so that no
/// two of the first thirty lines look alike (girders 1 and 11 differ).
pub fn style_of(slot: usize) -> ((u8, u8, u8), Dash) {
    let dash = [Dash::Solid, Dash::Dashed, Dash::Dotted][(slot / COLOURS.len()) % 3];
    (COLOURS[slot % COLOURS.len()], dash)
}

/// Plot size, px.
const SIZE: (u32, u32) = (900, 560);

/// DejaVu Sans (free licence, assets/fonts/DejaVuSans-LICENSE.txt), so that
/// PNGs need no system font packages.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TTF shipped with the crate; failure would be a build defect.
        let _ = plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT);
    });
}

/// The data range of `series` and `levels` (x from `x_range` when given, else
/// widened to markers within a quarter of the data's span), padded, never empty.
fn ranges(f: &Figure) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in f.series.iter().flat_map(|s| s.points.iter()) {
        if let Some((a, b)) = f.x_range {
            if x < a || x > b {
                continue;
            }
        }
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    for l in &f.levels {
        if l.y.is_finite() {
            y0 = y0.min(l.y);
            y1 = y1.max(l.y);
        }
    }
    if let Some((a, b)) = f.x_range {
        (x0, x1) = (a, b);
    } else if x1 > x0 {
        // A marker just beyond the data (a limit height above the last swept one) widens the axis to show it.
        let reach = 0.25 * (x1 - x0);
        for m in f.markers.iter().filter(|m| m.x.is_finite()) {
            if m.x > x1 && m.x <= x1 + reach {
                x1 = m.x;
            }
            if m.x < x0 && m.x >= x0 - reach {
                x0 = m.x;
            }
        }
    }
    if !x0.is_finite() || !x1.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() || !y1.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    ((x0, x1), (y0 - pad, y1 + pad))
}

fn clip(s: &str, n: usize) -> String {
    if s.chars().count() > n {
        format!("{}…", s.chars().take(n).collect::<String>())
    } else {
        s.to_string()
    }
}

/// `y` of the polyline `points` (sorted by x) at `x`, if `x` is inside it.
pub fn interpolate(points: &[(f64, f64)], x: f64) -> Option<f64> {
    let i = points.windows(2).position(|w| w[0].0 <= x && x <= w[1].0)?;
    let ((xa, ya), (xb, yb)) = (points[i], points[i + 1]);
    Some(if xb > xa { ya + (yb - ya) * (x - xa) / (xb - xa) } else { ya })
}

/// A plot's frame: the axes' ranges and the sizes that follow from its width.
#[derive(Clone, Copy)]
struct Frame {
    /// Plot width, px.
    w: u32,
    /// Narrower than 600 px: smaller margins, fewer ticks, no marker labels.
    small: bool,
    x: (f64, f64),
    y: (f64, f64),
    /// One pixel of the plotting area, in x units.
    px: f64,
}

impl Frame {
    /// A font size of `base` px at 900 px wide, shrunk with the plot down to what stays legible.
    fn fs(&self, base: u32) -> u32 {
        ((base as f64 * (self.w as f64 / 900.0).clamp(0.7, 1.0)).round() as u32).max(10)
    }

    /// The y of text row `k` from the top of the plotting area (band and marker labels).
    fn row(&self, k: usize) -> f64 {
        let (y0, y1) = self.y;
        y1 - (0.015 + 0.055 * k as f64 * if self.small { 1.3 } else { 1.0 }) * (y1 - y0)
    }
}

/// A plotters chart on f64 axes.
type Chart<'a, 'b, DB> = plotters::prelude::ChartContext<
    'a,
    DB,
    plotters::prelude::Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A drawing error in words.
fn err(x: &dyn std::fmt::Display) -> String {
    x.to_string()
}

fn rgb(c: (u8, u8, u8)) -> plotters::style::RGBColor {
    plotters::style::RGBColor(c.0, c.1, c.2)
}

/// Draws `f` on `root` with plotters.
fn draw<DB: plotters::prelude::DrawingBackend>(
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    f: &Figure,
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    let log_y = f.log_y;
    let logged;
    let f = if log_y {
        logged = f.to_log();
        &logged
    } else {
        f
    };
    root.fill(&WHITE).map_err(|x| err(&x))?;
    let (w, _) = root.dim_in_pixel();
    let ((x0, x1), (y0, y1)) = ranges(f);
    let mut fr = Frame { w, small: w < 600, x: (x0, x1), y: (y0, y1), px: 0.0 };
    let top = heading(&root, f, &fr)?;
    let small = fr.small;
    let mut chart = ChartBuilder::on(&root)
        .margin_top(top as u32)
        .margin_right(if small { 12 } else { 24 })
        .margin_bottom(if small { 4 } else { 10 })
        .margin_left(if small { 4 } else { 10 })
        .x_label_area_size(if small { 34 } else { 44 })
        .y_label_area_size(if small { 52 } else { 80 })
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| err(&x))?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(RGBColor(0xe4, 0xe4, 0xe4))
        .x_labels(if small { 6 } else { 10 })
        .y_labels(if small { 6 } else { 10 })
        .x_desc(f.xlabel.as_str())
        .y_desc(f.ylabel.as_str())
        .x_label_formatter(&|v| fmt_tick(*v))
        .y_label_formatter(&|v| if log_y { fmt_sig(10f64.powf(*v)) } else { fmt_tick(*v) })
        .label_style(("sans-serif", fr.fs(13)))
        .axis_desc_style(("sans-serif", fr.fs(14)))
        .draw()
        .map_err(|x| err(&x))?;
    fr.px = (x1 - x0) / chart.plotting_area().dim_in_pixel().0.max(1) as f64;
    draw_bands(&mut chart, f, &fr)?;
    draw_levels(&mut chart, f, &fr)?;
    draw_series(&mut chart, f, &fr)?;
    draw_markers(&mut chart, f, &fr)?;
    if f.legend && f.series.len() > 1 {
        // The legend goes over the lines, on a translucent box.
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0xcc, 0xcc, 0xcc))
            .label_font(("sans-serif", fr.fs(13)))
            .draw()
            .map_err(|x| err(&x))?;
    }
    root.present().map_err(|x| err(&x))
}

/// The title (and subtitle) above the chart; the height they take, px.
fn heading<DB: plotters::prelude::DrawingBackend>(
    root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    f: &Figure,
    fr: &Frame,
) -> std::result::Result<i32, String> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let w = fr.w;
    let chars = ((w as f64 / (0.55 * fr.fs(17) as f64)) as usize).max(20);
    // A long title (the held parameters of a slice) goes on two lines, at ", with ".
    let (head, tail) = if !f.subtitle.is_empty() {
        (clip(&f.title, chars), Some(clip(&f.subtitle, chars + chars / 3)))
    } else {
        match f.title.split_once(", with ") {
            Some((h, t)) => (clip(h, chars), Some(format!("with {}", clip(t, chars + chars / 3)))),
            None => (clip(&f.title, chars), None),
        }
    };
    let title_px = fr.fs(17) as i32;
    root.draw(&Text::new(
        head,
        ((w as i32) / 2, 6),
        TextStyle::from(("sans-serif", title_px).into_font()).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(|x| err(&x))?;
    let sub_px = fr.fs(13) as i32;
    if let Some(t) = &tail {
        root.draw(&Text::new(
            t.clone(),
            ((w as i32) / 2, 10 + title_px),
            ("sans-serif", sub_px)
                .into_font()
                .color(&RGBColor(0x44, 0x44, 0x44))
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(|x| err(&x))?;
    }
    Ok(if tail.is_some() { 16 + title_px + sub_px } else { 14 + title_px })
}

/// A straight or broken line through `pts`, with `dash` as (dash, gap) px for a dashed stroke.
fn stroke<DB: plotters::prelude::DrawingBackend>(
    chart: &mut Chart<'_, '_, DB>,
    pts: Vec<(f64, f64)>,
    dash: Dash,
    dashed: (u32, u32),
    style: plotters::style::ShapeStyle,
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    match dash {
        Dash::Solid => chart.draw_series(std::iter::once(PathElement::new(pts, style))),
        Dash::Dashed => chart.draw_series(DashedLineSeries::new(pts, dashed.0, dashed.1, style)),
        Dash::Dotted => chart.draw_series(DashedLineSeries::new(pts, 2, 3, style)),
    }
    .map(|_| ())
    .map_err(|x| err(&x))
}

/// The shaded bands first, then their labels (a later band must not cover an earlier one's label).
fn draw_bands<DB: plotters::prelude::DrawingBackend>(
    chart: &mut Chart<'_, '_, DB>,
    f: &Figure,
    fr: &Frame,
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    let ((x0, x1), (y0, y1), px) = (fr.x, fr.y, fr.px);
    let mut labels = Vec::new();
    for (i, b) in f.bands.iter().enumerate() {
        let (mut a, mut z) = (b.from.max(x0), b.to.min(x1));
        if z < a || b.to < b.from {
            continue;
        }
        // A short stage (the wheel's fall, ~0.05 s of a 5 s record) stays visible: at least 4 px wide.
        let narrow = z - a < 40.0 * px;
        if z - a < 4.0 * px {
            z = a + 4.0 * px;
        }
        if z > x1 {
            (a, z) = (x1 - 4.0 * px, x1);
        }
        let fill = if i % 2 == 0 { RGBColor(0xd4, 0xe3, 0xf3) } else { RGBColor(0xf0, 0xf0, 0xf0) };
        chart
            .draw_series(std::iter::once(Rectangle::new([(a, y0), (z, y1)], fill.mix(0.75).filled())))
            .map_err(|x| err(&x))?;
        if narrow {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(z, y0), (z, y1)],
                    RGBColor(0x6a, 0x8c, 0xb8).stroke_width(1),
                )))
                .map_err(|x| err(&x))?;
        }
        // Every band is named in the plot, next to it: a narrow one to its right, with an arrow.
        let label = if narrow { format!("← {}", b.label) } else { b.label.clone() };
        labels.push((label, (if narrow { z + 3.0 * px } else { a + 4.0 * px }, fr.row(labels.len()))));
    }
    for (label, at) in labels {
        chart
            .draw_series(std::iter::once(Text::new(
                label,
                at,
                ("sans-serif", fr.fs(12)).into_font().color(&RGBColor(0x33, 0x4d, 0x70)),
            )))
            .map_err(|x| err(&x))?;
    }
    Ok(())
}

/// The horizontal reference lines, each labelled above its right end.
fn draw_levels<DB: plotters::prelude::DrawingBackend>(
    chart: &mut Chart<'_, '_, DB>,
    f: &Figure,
    fr: &Frame,
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let ((x0, x1), (y0, y1)) = (fr.x, fr.y);
    for l in f.levels.iter().filter(|l| l.y.is_finite()) {
        let style = rgb(l.colour).stroke_width(if fr.small { 1 } else { 2 });
        stroke(chart, vec![(x0, l.y), (x1, l.y)], l.dash, (6, 4), style)?;
        if !l.label.is_empty() {
            chart
                .draw_series(std::iter::once(Text::new(
                    l.label.clone(),
                    (x1 - 4.0 * fr.px, l.y + 0.012 * (y1 - y0)),
                    ("sans-serif", fr.fs(11))
                        .into_font()
                        .color(&rgb(l.colour))
                        .pos(Pos::new(HPos::Right, VPos::Bottom)),
                )))
                .map_err(|x| err(&x))?;
        }
    }
    Ok(())
}

/// The lines, each with its legend entry (at most 16, when the legend is drawn).
fn draw_series<DB: plotters::prelude::DrawingBackend>(
    chart: &mut Chart<'_, '_, DB>,
    f: &Figure,
    fr: &Frame,
) -> std::result::Result<(), String> {
    use plotters::element::DashedPathElement;
    use plotters::prelude::*;
    let (x0, x1) = fr.x;
    for (i, s) in f.series.iter().enumerate() {
        let (c, dash) = style_of(s.slot.unwrap_or(i));
        let colour = rgb(s.colour.unwrap_or(c));
        let width = if s.width > 0 { s.width } else { 2 };
        let style = colour.stroke_width(width);
        let pts = s.points.iter().copied().filter(|(x, _)| *x >= x0 && *x <= x1);
        let drawn = match dash {
            Dash::Solid => chart.draw_series(LineSeries::new(pts, style)),
            Dash::Dashed => chart.draw_series(DashedLineSeries::new(pts, 7, 4, style)),
            Dash::Dotted => chart.draw_series(DashedLineSeries::new(pts, 2, 3, style)),
        }
        .map_err(|x| err(&x))?;
        if f.legend && f.series.len() > 1 && i < 16 && !s.label.is_empty() {
            let label = drawn.label(s.label.clone());
            match dash {
                Dash::Solid => label.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)),
                Dash::Dashed => {
                    label.legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 20, y)], 6, 3, style))
                }
                Dash::Dotted => {
                    label.legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 20, y)], 2, 3, style))
                }
            };
        }
    }
    Ok(())
}

/// The vertical marker lines, with a dot where each series crosses them and staggered labels (large plots).
fn draw_markers<DB: plotters::prelude::DrawingBackend>(
    chart: &mut Chart<'_, '_, DB>,
    f: &Figure,
    fr: &Frame,
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    let ((x0, x1), (y0, y1)) = (fr.x, fr.y);
    let mut k = 0;
    for m in f.markers.iter().filter(|m| m.x.is_finite() && m.x >= x0 && m.x <= x1) {
        stroke(chart, vec![(m.x, y0), (m.x, y1)], m.dash, (6, 4), rgb(m.colour).stroke_width(2))?;
        if m.dots {
            let r = if fr.small { 3 } else { 4 };
            let dots: Vec<(f64, f64)> =
                f.series.iter().filter_map(|s| Some((m.x, interpolate(&s.points, m.x)?))).collect();
            chart
                .draw_series(dots.into_iter().map(|p| Circle::new(p, r, rgb(m.colour).filled())))
                .map_err(|x| err(&x))?;
        }
        if !fr.small && !m.label.is_empty() {
            // Staggered, so that close markers keep readable labels.
            chart
                .draw_series(std::iter::once(Text::new(
                    m.label.clone(),
                    (m.x + 3.0 * fr.px, fr.row(f.bands.len() + k)),
                    ("sans-serif", fr.fs(12)).into_font().color(&rgb(m.colour)),
                )))
                .map_err(|x| err(&x))?;
            k += 1;
        }
    }
    Ok(())
}

/// Stage intervals of a history (from its `stage` column), for shading; each
/// label gives its time interval, so that a short Stage II stays readable.
pub fn stage_bands(t: &[f64], stage: &[f64]) -> Vec<Band> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let s = stage[i];
        let mut j = i;
        while j + 1 < t.len() && stage[j + 1] == s {
            j += 1;
        }
        let end = if j + 1 < t.len() { t[j + 1] } else { t[j] };
        let what = match s as u8 {
            1 => "",
            2 => "Stage II: wheel falling",
            _ => "Stage III: coupled decay",
        };
        if !what.is_empty() && end > t[i] {
            out.push(Band { from: t[i], to: end, label: format!("{what}, {}–{} s", fmt_time(t[i]), fmt_time(end)) });
        }
        i = j + 1;
    }
    out
}

/// A time in s with three significant decimals at most ("0", "0.052", "5").
fn fmt_time(t: f64) -> String {
    let s = format!("{t:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A rendered plot.
#[derive(Debug, Clone)]
pub struct Plot {
    /// The SVG document.
    pub svg: String,
    /// Number of lines drawn.
    pub lines: usize,
    /// Number of points drawn.
    pub points: usize,
    /// What was drawn, to draw it again in another format.
    figure: Figure,
}

impl Plot {
    fn new(source: &Path, figure: Figure) -> Result<Self> {
        let svg =
            figure.svg().map_err(|m| Error::Output { path: source.to_path_buf(), message: format!("plot: {m}") })?;
        Ok(Plot { lines: figure.series.len(), points: figure.series.iter().map(|s| s.points.len()).sum(), svg, figure })
    }

    /// Writes the plot to `path`: PNG when the name ends in `.png`, else SVG.
    pub fn write(&self, path: &Path) -> Result<()> {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            self.figure.png(path)
        } else {
            super::atomic::write_bytes(path, self.svg.as_bytes())
        }
    }
}

/// A series label and its points.
type Labelled = (String, Vec<(f64, f64)>);

/// Display scale and axis label of a column: stored in SI, shown in engineering units.
fn unit_of(name: &str) -> (f64, String) {
    let table: [(&str, f64, &str); 9] = [
        ("_m_s2", 1.0, "m/s²"),
        ("_Nm", 1e-3, "kN·m"),
        ("_N", 1e-3, "kN"),
        ("_hz", 1.0, "Hz"),
        ("_kg", 1e-3, "t"),
        ("_rad", 1.0, "rad"),
        ("_s", 1.0, "s"),
        ("height_m", 1e2, "cm"),
        ("_m", 1e3, "mm"),
    ];
    for (suffix, f, u) in table {
        if let Some(stem) = name.strip_suffix(suffix) {
            let stem = if suffix == "height_m" { format!("{stem}height") } else { stem.to_string() };
            let (f, u) =
                if suffix == "_m" && (stem.contains("lateral") || stem.contains("span")) { (1.0, "m") } else { (f, u) };
            return (f, format!("{} ({u})", stem.replace('_', " ")));
        }
    }
    if name.contains("strain") {
        return (1e6, format!("{} (µε)", name.replace('_', " ")));
    }
    (1.0, name.to_string())
}

/// The swept parameters of a run's table that `--by` can name: its dotted
/// columns (numbers and text), the obstacle height excepted.
pub fn swept_axes(t: &Table) -> Vec<String> {
    let mut v: Vec<String> = t
        .cols
        .keys()
        .chain(t.text.keys())
        .filter(|k| k.contains('.') && k.as_str() != "bump.height")
        .cloned()
        .collect();
    v.sort();
    v.dedup();
    v
}

/// The one check of a `--by` axis, for `plot` and `report`: `by` must be
/// one of `axes` (the swept parameters of `source`, numbers or text) or of
/// `extra` (e.g. `girder`); otherwise an error naming it, the source and the
/// valid axes.
pub fn check_by(by: &str, axes: &[String], extra: &[&str], source: &Path) -> Result<()> {
    if axes.iter().any(|a| a == by) || extra.contains(&by) {
        return Ok(());
    }
    let mut valid: Vec<String> = axes.iter().map(|a| format!("`{a}`")).collect();
    valid.extend(extra.iter().map(|a| format!("`{a}`")));
    let valid = if valid.is_empty() { "none (only the height is swept)".to_string() } else { valid.join(", ") };
    Err(crate::error::InputError::new(
        &source.display().to_string(),
        "--by",
        format!("`{by}` is not a swept parameter here; the axes are: {valid}"),
    )
    .into())
}

/// A configuration value that sorts numbers by value and text by letters.
#[derive(Debug, Clone, PartialEq)]
struct AxisValue(f64, String);

impl Eq for AxisValue {}

impl PartialOrd for AxisValue {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

impl Ord for AxisValue {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0).then_with(|| self.1.cmp(&o.1))
    }
}

impl Table {
    /// The value of swept column `k` at row `i`: numbers first (for ordering), text in the string.
    fn axis_value(&self, k: &str, i: usize) -> AxisValue {
        match (self.cols.get(k), self.text.get(k)) {
            (Some(v), _) => AxisValue(v[i], format!("{}", v[i])),
            (None, Some(v)) => AxisValue(0.0, v[i].clone()),
            _ => AxisValue(0.0, String::new()),
        }
    }

    fn rows(&self) -> usize {
        self.cols.values().map(Vec::len).chain(self.text.values().map(Vec::len)).max().unwrap_or(0)
    }
}

/// Renders the plot of `source` (a history file or a `run` directory): columns `x`
/// and `y` (defaults by source kind), one line per configuration or per value of
/// `by` (a swept parameter, number or text, checked by [`check_by`]).
pub fn render(source: &Path, x: Option<&str>, y: Option<&str>, by: Option<&str>) -> Result<Plot> {
    if by == Some("girder") {
        return render_girders(source, x, y);
    }
    let table = Table::read(source)?;
    let history = table.cols.contains_key("t_s") && table.cols.contains_key("stage");
    if let Some(b) = by {
        let axes = if history { Vec::new() } else { swept_axes(&table) };
        check_by(b, &axes, &["girder"], source)?;
    }
    let xn = x.unwrap_or(if history { "t_s" } else { "bump_height_m" });
    let yn = y.unwrap_or(if history { "moment_Nm" } else { "peak_moment_Nm" });
    let (fx, xl) = unit_of(xn);
    let (fy, yl) = unit_of(yn);
    let xs: Vec<f64> = table.col(xn, source)?.iter().map(|v| v * fx).collect();
    let ys: Vec<f64> = table.col(yn, source)?.iter().map(|v| v * fy).collect();
    // Configurations: the swept parameters that vary, other than the x axis.
    let n = table.rows();
    let distinct = |k: &str| {
        let mut d: Vec<AxisValue> = (0..n).map(|i| table.axis_value(k, i)).filter(|v| !v.0.is_nan()).collect();
        d.sort();
        d.dedup();
        d
    };
    let varying: Vec<String> = if history {
        Vec::new()
    } else {
        swept_axes(&table).into_iter().filter(|k| k.as_str() != xn && distinct(k).len() > 1).collect()
    };
    let keys: Vec<String> = match by {
        Some(b) => vec![b.to_string()],
        None => varying.clone(),
    };
    // With --by, the other varying parameters are held at their least value,
    // except those zipped with it (a function of its value).
    let follows = |c: &str, b: &str| {
        let mut m: BTreeMap<AxisValue, AxisValue> = BTreeMap::new();
        (0..n).all(|i| {
            let (x, y) = (table.axis_value(c, i), table.axis_value(b, i));
            *m.entry(y).or_insert_with(|| x.clone()) == x
        })
    };
    let held: Vec<(String, AxisValue)> = match by {
        Some(b) => varying
            .iter()
            .filter(|k| k.as_str() != b && !follows(k, b))
            .map(|k| (k.clone(), distinct(k)[0].clone()))
            .collect(),
        None => Vec::new(),
    };
    let mut groups: BTreeMap<Vec<AxisValue>, Labelled> = BTreeMap::new();
    for i in 0..xs.len().min(ys.len()) {
        if !(xs[i].is_finite() && ys[i].is_finite()) || held.iter().any(|(k, v)| table.axis_value(k, i) != *v) {
            continue;
        }
        let key: Vec<AxisValue> = keys.iter().map(|k| table.axis_value(k, i)).collect();
        let e = groups.entry(key.clone()).or_insert_with(|| {
            let label = keys.iter().zip(&key).map(|(k, v)| format!("{k} = {}", v.1)).collect::<Vec<_>>().join(", ");
            (label, Vec::new())
        });
        e.1.push((xs[i], ys[i]));
    }
    let total = groups.len();
    let series: Vec<Series> = groups
        .into_values()
        .take(16)
        .map(|(label, mut points)| {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series::new(label, points)
        })
        .collect();
    let bands = if history && xn == "t_s" { stage_bands(&xs, table.col("stage", source)?) } else { Vec::new() };
    let what = if history {
        "time history".to_string()
    } else if total > series.len() {
        format!("first {} of {total} configurations (choose one with --by)", series.len())
    } else if !held.is_empty() {
        let at: Vec<String> = held.iter().map(|(k, v)| format!("{k} = {}", v.1)).collect();
        format!("{total} configuration(s), with {}", at.join(", "))
    } else {
        format!("{total} configuration(s)")
    };
    let mut fig = Figure::new(format!("{} — {what}", source.display()), xl, yl, series);
    fig.bands = bands;
    Plot::new(source, fig)
}

/// One line per girder (the space model): from a history (`moment_G_Nm`,
/// or `deflection_G_m` with `--y deflection_m`), or from a run directory's
/// `girders/` dataset against a summary column (other swept parameters
/// held at their least value). Girder G keeps palette slot G − 1 (colours
/// repeat dashed from girder 11 on).
fn render_girders(source: &Path, x: Option<&str>, y: Option<&str>) -> Result<Plot> {
    let bad = |m: String| Error::Output { path: source.to_path_buf(), message: m };
    let girders_dir = source.join("girders");
    if source.is_dir() && girders_dir.is_dir() {
        let summary = Table::read(&source.join("summary"))?;
        let girders = Table::read(&girders_dir)?;
        let xn = x.unwrap_or("bump_height_m");
        let yn = y.unwrap_or("peak_moment_Nm");
        let (fx, xl) = unit_of(xn);
        let (fy, yl) = unit_of(yn);
        let ids = summary.col("scenario_id", source)?;
        let xs = summary.col(xn, source)?;
        // Hold every other varying swept parameter at its least value.
        let n = summary.rows();
        let held: Vec<(String, AxisValue)> = swept_axes(&summary)
            .into_iter()
            .filter(|k| k.as_str() != xn)
            .filter_map(|k| {
                let mut d: Vec<AxisValue> =
                    (0..n).map(|i| summary.axis_value(&k, i)).filter(|v| !v.0.is_nan()).collect();
                d.sort();
                d.dedup();
                (d.len() > 1).then(|| (k, d[0].clone()))
            })
            .collect();
        let mut x_of: BTreeMap<u64, f64> = BTreeMap::new();
        for i in 0..ids.len() {
            if held.iter().all(|(k, v)| summary.axis_value(k, i) == *v) {
                x_of.insert(ids[i] as u64, xs[i] * fx);
            }
        }
        let (gid, gg, gy) =
            (girders.col("scenario_id", source)?, girders.col("girder", source)?, girders.col(yn, source)?);
        let mut lines: BTreeMap<u64, Vec<(f64, f64)>> = BTreeMap::new();
        for i in 0..gid.len() {
            if let (Some(xv), true) = (x_of.get(&(gid[i] as u64)), gy[i].is_finite()) {
                lines.entry(gg[i] as u64).or_default().push((*xv, gy[i] * fy));
            }
        }
        let series: Vec<Series> = lines
            .into_iter()
            .take(16)
            .map(|(g, mut points)| {
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series::new(format!("girder {g}"), points).slot(g.saturating_sub(1) as usize)
            })
            .collect();
        if series.is_empty() {
            return Err(bad("no girder rows to draw".into()));
        }
        let at: Vec<String> = held.iter().map(|(k, v)| format!("{k} = {}", v.1)).collect();
        let title = if at.is_empty() {
            format!("{} — every girder", source.display())
        } else {
            format!("{} — every girder, with {}", source.display(), at.join(", "))
        };
        return Plot::new(source, Figure::new(title, xl, yl, series));
    }
    let table = Table::read(source)?;
    if !table.cols.contains_key("t_s") {
        return Err(bad("--by girder needs a space-model history or a run directory with girders/".into()));
    }
    let quantity = match y.unwrap_or("moment_Nm") {
        "moment_Nm" => ("moment_", "_Nm"),
        "deflection_m" => ("deflection_", "_m"),
        other => return Err(bad(format!("--by girder draws moment_Nm or deflection_m, not {other}"))),
    };
    let mut cols: Vec<(u64, &Vec<f64>)> = table
        .cols
        .iter()
        .filter_map(|(k, v)| k.strip_prefix(quantity.0)?.strip_suffix(quantity.1)?.parse::<u64>().ok().map(|g| (g, v)))
        .collect();
    cols.sort_by_key(|c| c.0);
    if cols.is_empty() {
        return Err(bad("no per-girder columns: write the history of a space-model scenario".into()));
    }
    let t = table.col("t_s", source)?;
    let (fy, yl) = unit_of(y.unwrap_or("moment_Nm"));
    let series: Vec<Series> = cols
        .iter()
        .take(16)
        .map(|(g, v)| {
            Series::new(format!("girder {g}"), t.iter().zip(v.iter()).map(|(a, b)| (*a, b * fy)).collect())
                .slot(g.saturating_sub(1) as usize)
        })
        .collect();
    let mut fig = Figure::new(format!("{} — every girder", source.display()), "t (s)", yl, series);
    fig.bands = stage_bands(t, table.col("stage", source)?);
    Plot::new(source, fig)
}
