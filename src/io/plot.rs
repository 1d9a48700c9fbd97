//! Line plots as SVG, for the curves an engineer reads faster than a table:
//! a time history (moment against time, stages shaded) or a sweep result
//! (peak moment against obstacle height, one line per configuration).
//!
//! Dependency-free: the SVG is written by hand (axes, "nice" ticks, labels,
//! legend), so it renders in any browser and embeds in reports.

use crate::error::{Error, Result};
use arrow_array::{Array, Float64Array, RecordBatch, UInt32Array, UInt64Array, UInt8Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// A table of numeric columns read from Parquet or CSV.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Columns by name (numeric columns only; nulls as NaN).
    pub cols: BTreeMap<String, Vec<f64>>,
}

fn num_column(a: &dyn Array) -> Option<Vec<f64>> {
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

const COLOURS: [&str; 10] =
    ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// An SVG line plot of `series`; `bands` are shaded x intervals with a label (e.g. stages).
pub fn svg(title: &str, xlabel: &str, ylabel: &str, series: &[Series], bands: &[(f64, f64, &str)]) -> String {
    let (w, h) = (900.0, 560.0);
    let (l, r, t, b) = (90.0, 30.0, 50.0, 70.0);
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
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
    let (y0, y1) = (y0 - pad, y1 + pad);
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let sy = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="13">"#
    );
    let _ = writeln!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for (i, (a, bb, label)) in bands.iter().enumerate() {
        let (a, bb) = (a.max(x0), bb.min(x1));
        if bb > a {
            let fill = if i % 2 == 0 { "#e6eef7" } else { "#f4f4f4" };
            let _ = writeln!(
                o,
                r#"<rect x="{:.1}" y="{t}" width="{:.1}" height="{:.1}" fill="{fill}"/>"#,
                sx(a),
                sx(bb) - sx(a),
                h - t - b
            );
            // Labels of narrow bands would overlap: they go to a caption line instead.
            if sx(bb) - sx(a) > 160.0 {
                let _ = writeln!(
                    o,
                    r##"<text x="{:.1}" y="{:.1}" fill="#666" font-size="11">{}</text>"##,
                    sx(a) + 4.0,
                    t + 14.0,
                    esc(label)
                );
            } else {
                let _ = writeln!(
                    o,
                    r##"<text x="{l}" y="{:.1}" fill="#666" font-size="11">shaded: {} ({}–{} s)</text>"##,
                    h - 4.0,
                    esc(label),
                    fmt_tick(a),
                    fmt_tick(bb)
                );
            }
        }
    }
    for v in ticks(x0, x1, 8) {
        let _ = writeln!(
            o,
            r##"<line x1="{0:.1}" y1="{t}" x2="{0:.1}" y2="{1:.1}" stroke="#ddd"/><text x="{0:.1}" y="{2:.1}" text-anchor="middle">{3}</text>"##,
            sx(v),
            h - b,
            h - b + 18.0,
            fmt_tick(v)
        );
    }
    for v in ticks(y0, y1, 7) {
        let _ = writeln!(
            o,
            r##"<line x1="{l}" y1="{0:.1}" x2="{1:.1}" y2="{0:.1}" stroke="#ddd"/><text x="{2:.1}" y="{3:.1}" text-anchor="end">{4}</text>"##,
            sy(v),
            w - r,
            l - 6.0,
            sy(v) + 4.0,
            fmt_tick(v)
        );
    }
    let _ = writeln!(
        o,
        r##"<rect x="{l}" y="{t}" width="{:.1}" height="{:.1}" fill="none" stroke="#333"/>"##,
        w - l - r,
        h - t - b
    );
    for (i, s) in series.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        let p: Vec<String> = s.points.iter().map(|&(x, y)| format!("{:.2},{:.2}", sx(x), sy(y))).collect();
        let _ = writeln!(o, r#"<polyline fill="none" stroke="{c}" stroke-width="1.6" points="{}"/>"#, p.join(" "));
    }
    // The legend goes over the lines, on a translucent box.
    if series.len() > 1 {
        let rows = series.len().min(16) as f64;
        let _ = writeln!(
            o,
            r##"<rect x="{:.1}" y="{:.1}" width="214" height="{:.1}" fill="white" fill-opacity="0.85" stroke="#ccc"/>"##,
            w - r - 218.0,
            t + 6.0,
            17.0 * rows + 8.0
        );
        for (i, s) in series.iter().enumerate().take(16) {
            let c = COLOURS[i % COLOURS.len()];
            let (lx, ly) = (w - r - 210.0, t + 18.0 + 17.0 * i as f64);
            let _ = writeln!(
                o,
                r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"/><text x="{}" y="{}">{}</text>"#,
                lx + 22.0,
                lx + 28.0,
                ly + 4.0,
                esc(&s.label)
            );
        }
    }
    // A long title (the held parameters of a slice) wraps at ", with ", and is clipped to the width.
    let clip = |s: &str, n: usize| {
        if s.chars().count() > n {
            format!("{}…", s.chars().take(n).collect::<String>())
        } else {
            s.to_string()
        }
    };
    match title.split_once(", with ") {
        Some((head, tail)) => {
            let _ = writeln!(
                o,
                r#"<text x="{:.1}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
                w / 2.0,
                esc(&clip(head, 95))
            );
            let _ = writeln!(
                o,
                r##"<text x="{:.1}" y="40" text-anchor="middle" font-size="12" fill="#444">with {}</text>"##,
                w / 2.0,
                esc(&clip(tail, 130))
            );
        }
        None => {
            let _ = writeln!(
                o,
                r#"<text x="{:.1}" y="28" text-anchor="middle" font-size="16">{}</text>"#,
                w / 2.0,
                esc(&clip(title, 95))
            );
        }
    }
    let _ = writeln!(
        o,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        (l + w - r) / 2.0,
        h - 22.0,
        esc(xlabel)
    );
    let _ = writeln!(
        o,
        r#"<text transform="translate(22,{:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        (t + h - b) / 2.0,
        esc(ylabel)
    );
    o.push_str("</svg>\n");
    o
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
    let svg = svg(&title, &xl, &yl, &series, &bands);
    Ok(Plot { lines: series.len(), points: series.iter().map(|s| s.points.len()).sum(), svg })
}
