//! Line plots as SVG, for the curves an engineer reads faster than a table:
//! a time history (moment against time, stages shaded) or a sweep result
//! (peak moment against obstacle height, one line per configuration).
//!
//! Drawn with plotters: SVG (renders in any browser, embeds in reports) or
//! PNG (with a shipped font, so no system font packages are needed).

use crate::error::{Error, Result};
use arrow_array::{Array, Float64Array, RecordBatch, UInt32Array, UInt64Array, UInt8Array};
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

impl Table {
    /// Reads a Parquet file, a CSV file, or every Parquet file below a directory.
    pub fn read(path: &Path) -> Result<Self> {
        let io = |e: std::io::Error| Error::Io { path: path.to_path_buf(), source: e };
        let bad = |m: String| Error::Output { path: path.to_path_buf(), message: m };
        let mut t = Table::default();
        if path.extension().is_some_and(|e| e == "csv") {
            let text = std::fs::read_to_string(path).map_err(io)?;
            let mut lines = text.lines();
            let head: Vec<String> = lines.next().unwrap_or("").split(',').map(|s| s.trim().to_string()).collect();
            let mut cols = vec![Vec::new(); head.len()];
            for l in lines {
                for (c, v) in cols.iter_mut().zip(l.split(',')) {
                    c.push(v.trim().parse::<f64>().unwrap_or(f64::NAN));
                }
            }
            t.cols = head.into_iter().zip(cols).collect();
            return Ok(t);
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

/// One line of a plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points, sorted by x.
    pub points: Vec<(f64, f64)>,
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

/// The data range of `series`, padded, never empty.
fn ranges(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in series.iter().flat_map(|s| s.points.iter()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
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

/// Draws a line plot of `series` on `root` with plotters; `bands` are shaded
/// x intervals with a label (e.g. the stages).
fn draw<DB: plotters::prelude::DrawingBackend>(
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    bands: &[(f64, f64, &str)],
) -> std::result::Result<(), String> {
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let e = |x: &dyn std::fmt::Display| x.to_string();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    // A long title (the held parameters of a slice) goes on two lines, at ", with ".
    let (head, tail) = match title.split_once(", with ") {
        Some((h, t)) => (clip(h, 95), Some(format!("with {}", clip(t, 130)))),
        None => (clip(title, 95), None),
    };
    let (w, _) = root.dim_in_pixel();
    root.draw(&Text::new(
        head,
        ((w as i32) / 2, 8),
        TextStyle::from(("sans-serif", 17).into_font()).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(|x| e(&x))?;
    if let Some(t) = &tail {
        root.draw(&Text::new(
            t.clone(),
            ((w as i32) / 2, 30),
            ("sans-serif", 13).into_font().color(&RGBColor(0x44, 0x44, 0x44)).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(|x| e(&x))?;
    }
    let ((x0, x1), (y0, y1)) = ranges(series);
    let mut chart = ChartBuilder::on(&root)
        .margin_top(if tail.is_some() { 52 } else { 36 })
        .margin_right(24)
        .margin_bottom(10)
        .margin_left(10)
        .x_label_area_size(44)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd))
        .x_desc(xlabel)
        .y_desc(ylabel)
        .x_label_formatter(&|v| fmt_tick(*v))
        .y_label_formatter(&|v| fmt_tick(*v))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(|x| e(&x))?;
    let mut caption = Vec::new();
    for (i, (a, b, label)) in bands.iter().enumerate() {
        let (a, b) = (a.max(x0), b.min(x1));
        if b <= a {
            continue;
        }
        let fill = if i % 2 == 0 { RGBColor(0xe6, 0xee, 0xf7) } else { RGBColor(0xf4, 0xf4, 0xf4) };
        chart
            .draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], fill.mix(0.6).filled())))
            .map_err(|x| e(&x))?;
        // Labels of narrow bands would overlap: they go to a caption instead.
        if (b - a) / (x1 - x0) > 0.2 {
            chart
                .draw_series(std::iter::once(Text::new(
                    label.to_string(),
                    (a + 0.005 * (x1 - x0), y1 - 0.02 * (y1 - y0)),
                    ("sans-serif", 12).into_font().color(&RGBColor(0x66, 0x66, 0x66)),
                )))
                .map_err(|x| e(&x))?;
        } else if label.starts_with("Stage") {
            caption.push(format!("shaded: {label} ({}–{} s)", fmt_tick(a), fmt_tick(b)));
        } else if !caption.iter().any(|c| c.ends_with(&format!("bars: {label}"))) {
            // Markers (a limit height, a useful height): named once.
            caption.push(format!("thin bars: {label}"));
        }
    }
    for (i, s) in series.iter().enumerate() {
        let (r, g, b) = COLOURS[i % COLOURS.len()];
        let colour = RGBColor(r, g, b);
        let drawn =
            chart.draw_series(LineSeries::new(s.points.iter().copied(), colour.stroke_width(2))).map_err(|x| e(&x))?;
        if series.len() > 1 && i < 16 {
            drawn
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
    }
    if series.len() > 1 {
        // The legend goes over the lines, on a translucent box.
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0xcc, 0xcc, 0xcc))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|x| e(&x))?;
    }
    if !caption.is_empty() {
        let (_, h) = root.dim_in_pixel();
        root.draw(&Text::new(
            caption.join("; "),
            (92, h as i32 - 14),
            ("sans-serif", 11).into_font().color(&RGBColor(0x66, 0x66, 0x66)),
        ))
        .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))
}

/// An SVG line plot of `series`; `bands` are shaded x intervals with a label (e.g. stages).
pub fn svg(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    bands: &[(f64, f64, &str)],
) -> std::result::Result<String, String> {
    use plotters::prelude::*;
    // The layout measures text (legend boxes) even for SVG.
    register_font();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        draw(root, title, xlabel, ylabel, series, bands)?;
    }
    Ok(out)
}

/// The same plot as a PNG file at `path`.
pub fn png(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    bands: &[(f64, f64, &str)],
) -> Result<()> {
    use plotters::prelude::*;
    register_font();
    let (w, h) = SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw(root, title, xlabel, ylabel, series, bands)
            .map_err(|m| Error::Output { path: path.to_path_buf(), message: m })?;
    }
    super::atomic::replace_with(path, |tmp| {
        let img = image::RgbImage::from_raw(w, h, buf)
            .ok_or_else(|| Error::Output { path: path.to_path_buf(), message: "bitmap size".into() })?;
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| Error::Output { path: tmp.to_path_buf(), message: e.to_string() })
    })
}

/// Stage intervals of a history (from its `stage` column), for shading.
pub fn stage_bands(t: &[f64], stage: &[f64]) -> Vec<(f64, f64, &'static str)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let s = stage[i];
        let mut j = i;
        while j + 1 < t.len() && stage[j + 1] == s {
            j += 1;
        }
        let end = if j + 1 < t.len() { t[j + 1] } else { t[j] };
        let label = match s as u8 {
            1 => "",
            2 => "Stage II: wheel falling",
            _ => "Stage III: coupled decay",
        };
        if !label.is_empty() && end > t[i] {
            out.push((t[i], end, label));
        }
        i = j + 1;
    }
    out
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

#[derive(Debug, Clone)]
struct Figure {
    title: String,
    xlabel: String,
    ylabel: String,
    series: Vec<Series>,
    bands: Vec<(f64, f64, &'static str)>,
}

impl Plot {
    fn new(
        source: &Path,
        title: String,
        xlabel: String,
        ylabel: String,
        series: Vec<Series>,
        bands: Vec<(f64, f64, &'static str)>,
    ) -> Result<Self> {
        let svg = svg(&title, &xlabel, &ylabel, &series, &bands)
            .map_err(|m| Error::Output { path: source.to_path_buf(), message: format!("plot: {m}") })?;
        Ok(Plot {
            lines: series.len(),
            points: series.iter().map(|s| s.points.len()).sum(),
            svg,
            figure: Figure { title, xlabel, ylabel, series, bands },
        })
    }

    /// Writes the plot to `path`: PNG when the name ends in `.png`, else SVG.
    pub fn write(&self, path: &Path) -> Result<()> {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            let f = &self.figure;
            png(path, &f.title, &f.xlabel, &f.ylabel, &f.series, &f.bands)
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

/// Renders the plot of `source` (a history file or a `run` directory): columns `x`
/// and `y` (defaults by source kind), one line per configuration or per value of `by`.
pub fn render(source: &Path, x: Option<&str>, y: Option<&str>, by: Option<&str>) -> Result<Plot> {
    if by == Some("girder") {
        return render_girders(source, x, y);
    }
    let table = Table::read(source)?;
    let history = table.cols.contains_key("t_s") && table.cols.contains_key("stage");
    let xn = x.unwrap_or(if history { "t_s" } else { "bump_height_m" });
    let yn = y.unwrap_or(if history { "moment_Nm" } else { "peak_moment_Nm" });
    let (fx, xl) = unit_of(xn);
    let (fy, yl) = unit_of(yn);
    let xs: Vec<f64> = table.col(xn, source)?.iter().map(|v| v * fx).collect();
    let ys: Vec<f64> = table.col(yn, source)?.iter().map(|v| v * fy).collect();
    // Configurations: the swept parameters (dotted names) that vary, other than the x axis.
    let distinct = |v: &[f64]| {
        let mut d: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        d.sort_by(f64::total_cmp);
        d.dedup();
        d
    };
    let varying: Vec<&String> = if history {
        Vec::new()
    } else {
        table
            .cols
            .iter()
            .filter(|(k, v)| {
                k.contains('.') && k.as_str() != "bump.height" && k.as_str() != xn && distinct(v).len() > 1
            })
            .map(|(k, _)| k)
            .collect()
    };
    if let Some(b) = by {
        table.col(b, source)?;
    }
    let keys: Vec<&String> = match by {
        Some(b) => varying.iter().copied().filter(|k| k.as_str() == b).collect(),
        None => varying.clone(),
    };
    // With --by, the other varying parameters are held at their least value,
    // except those zipped with it (a function of its value).
    let follows = |c: &[f64], b: &[f64]| {
        let mut m: std::collections::HashMap<u64, u64> = Default::default();
        c.iter().zip(b).all(|(x, y)| *m.entry(y.to_bits()).or_insert(x.to_bits()) == x.to_bits())
    };
    let held: Vec<&String> = match by {
        Some(b) => varying
            .iter()
            .copied()
            .filter(|k| k.as_str() != b && !follows(&table.cols[k.as_str()], &table.cols[b]))
            .collect(),
        None => Vec::new(),
    };
    let fixed: Vec<(&Vec<f64>, f64)> =
        held.iter().map(|k| (&table.cols[k.as_str()], distinct(&table.cols[k.as_str()])[0])).collect();
    let mut groups: BTreeMap<Vec<u64>, Labelled> = BTreeMap::new();
    for i in 0..xs.len().min(ys.len()) {
        if !(xs[i].is_finite() && ys[i].is_finite()) || fixed.iter().any(|(c, v)| c[i] != *v) {
            continue;
        }
        let key: Vec<u64> = keys.iter().map(|k| table.cols[*k][i].to_bits()).collect();
        let e = groups.entry(key).or_insert_with(|| {
            let label = keys.iter().map(|k| format!("{k} = {}", table.cols[*k][i])).collect::<Vec<_>>().join(", ");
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
            Series { label, points }
        })
        .collect();
    let bands = if history && xn == "t_s" { stage_bands(&xs, table.col("stage", source)?) } else { Vec::new() };
    let what = if history {
        "time history".to_string()
    } else if total > series.len() {
        format!("first {} of {total} configurations (choose one with --by)", series.len())
    } else if !held.is_empty() {
        let at: Vec<String> = held.iter().zip(&fixed).map(|(k, (_, v))| format!("{k} = {v}")).collect();
        format!("{total} configuration(s), with {}", at.join(", "))
    } else {
        format!("{total} configuration(s)")
    };
    let title = format!("{} — {what}", source.display());
    Plot::new(source, title, xl, yl, series, bands)
}

/// One line per girder (the space model): from a history (`moment_G_Nm`,
/// or `deflection_G_m` with `--y deflection_m`), or from a run directory's
/// `girders/` dataset against a summary column (other swept parameters
/// held at their least value).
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
        let held: Vec<(&Vec<f64>, f64)> = summary
            .cols
            .iter()
            .filter(|(k, _)| k.contains('.') && k.as_str() != xn && k.as_str() != "bump.height")
            .filter_map(|(k, v)| {
                let least = v.iter().copied().filter(|x| x.is_finite()).fold(f64::INFINITY, f64::min);
                v.iter().any(|x| x.is_finite() && *x != least).then(|| (&summary.cols[k.as_str()], least))
            })
            .collect();
        let held_text: Vec<(&Vec<String>, String)> = summary
            .text
            .values()
            .filter_map(|v| {
                let least = v.iter().min()?.clone();
                v.iter().any(|x| *x != least).then_some((v, least))
            })
            .collect();
        let mut x_of: BTreeMap<u64, f64> = BTreeMap::new();
        for i in 0..ids.len() {
            if held.iter().all(|(c, v)| c[i] == *v) && held_text.iter().all(|(c, v)| c[i] == *v) {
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
                Series { label: format!("girder {g}"), points }
            })
            .collect();
        if series.is_empty() {
            return Err(bad("no girder rows to draw".into()));
        }
        let mut at: Vec<String> = summary
            .cols
            .iter()
            .filter(|(_, v)| held.iter().any(|(c, _)| std::ptr::eq(*c, *v)))
            .map(|(k, v)| {
                format!("{k} = {}", v.iter().copied().filter(|x| x.is_finite()).fold(f64::INFINITY, f64::min))
            })
            .collect();
        at.extend(
            summary
                .text
                .iter()
                .filter(|(_, v)| held_text.iter().any(|(c, _)| std::ptr::eq(*c, *v)))
                .map(|(k, v)| format!("{k} = {}", v.iter().min().cloned().unwrap_or_default())),
        );
        let title = if at.is_empty() {
            format!("{} — every girder", source.display())
        } else {
            format!("{} — every girder, with {}", source.display(), at.join(", "))
        };
        return Plot::new(source, title, xl, yl, series, Vec::new());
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
        .map(|(g, v)| Series {
            label: format!("girder {g}"),
            points: t.iter().zip(v.iter()).map(|(a, b)| (*a, b * fy)).collect(),
        })
        .collect();
    let bands = stage_bands(t, table.col("stage", source)?);
    let title = format!("{} — every girder", source.display());
    Plot::new(source, title, "t (s)".into(), yl, series, bands)
}
