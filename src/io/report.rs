//! `bumpsweep report`: one self-contained HTML page (inline SVG, no network)
//! from a `run` and/or `limit` directory — what was run, the
//! height-selection table, peak moment against height per configuration
//! with the design moment and the limit and useful heights marked, a map of
//! the limit height over two swept axes, and the time history of each
//! configuration's recommended height (recomputed).
//!
//! It stays small for big runs: the summary is read column by column (only
//! the columns drawn), a panel with many configurations draws their
//! envelope and median instead of one line each, and histories are limited
//! to the first few configurations.

use super::plot::{self, Series};
use crate::error::{Error, Result};
use arrow_array::{Array, StringArray};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ProjectionMask;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Most configurations drawn as their own line in one panel.
const MAX_LINES: usize = 10;
/// Most rows of the height-selection table on the page.
const MAX_TABLE_ROWS: usize = 500;
/// Most recomputed histories.
const MAX_HISTORIES: usize = 6;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            let n = e.file_name().to_string_lossy().to_string();
            if p.is_dir() {
                stack.push(p);
            } else if n.starts_with("part-") && n.ends_with(".parquet") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Columns of a Parquet file set: numbers as f64 (NaN for null or text), text as strings.
#[derive(Default)]
struct Cols {
    num: BTreeMap<String, Vec<f64>>,
    text: BTreeMap<String, Vec<String>>,
    rows: usize,
}

fn read(paths: &[PathBuf], want: &dyn Fn(&str) -> bool) -> Result<Cols> {
    let mut c = Cols::default();
    for p in paths {
        let bad = |m: String| Error::Output { path: p.clone(), message: m };
        let f = std::fs::File::open(p).map_err(|e| Error::Io { path: p.clone(), source: e })?;
        let b = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| bad(e.to_string()))?;
        let schema = b.parquet_schema().clone();
        let idx: Vec<usize> = (0..schema.num_columns()).filter(|&i| want(schema.column(i).name())).collect();
        let mask = ProjectionMask::leaves(&schema, idx);
        for batch in b.with_projection(mask).build().map_err(|e| bad(e.to_string()))? {
            let batch = batch.map_err(|e| bad(e.to_string()))?;
            c.rows += batch.num_rows();
            for (i, field) in batch.schema().fields().iter().enumerate() {
                let a = batch.column(i);
                if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
                    let v = c.text.entry(field.name().clone()).or_default();
                    v.extend((0..x.len()).map(|j| if x.is_valid(j) { x.value(j).to_string() } else { String::new() }));
                } else {
                    let v = plot::num_column(a.as_ref()).unwrap_or_else(|| vec![f64::NAN; a.len()]);
                    c.num.entry(field.name().clone()).or_default().extend(v);
                }
            }
        }
    }
    Ok(c)
}

fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.len() > 12 {
        format!("{v:.4e}")
    } else {
        s.to_string()
    }
}

fn cm(v: f64) -> String {
    if v.is_finite() {
        format!("{:.1}", 100.0 * v)
    } else {
        "—".into()
    }
}

/// A limit row's status in plain words.
fn explain(status: &str, by: &str) -> String {
    let mut out = Vec::new();
    if status.starts_with("not reached") {
        out.push(
            "not reached in the searched heights: none of them overloads the girder by this criterion".to_string(),
        );
    } else if status.starts_with("non-monotone") {
        out.push("the peak falls somewhere as the height grows (a tire lifts off): the first crossing is given — read the curve".to_string());
    } else if status.starts_with("signal margin not reached") {
        out.push(format!("{status}: the cap came before the signal margin"));
    } else if status != "ok" {
        out.push(status.to_string());
    }
    if by.starts_with("none") {
        out.push(by.to_string());
    }
    out.join("; ")
}

/// Builds the report of `dir`; `by` chooses the axis of the panels.
pub fn build(dir: &Path, by: Option<&str>) -> Result<String> {
    let manifest: serde_json::Value = std::fs::read_to_string(dir.join("manifest.json"))
        .ok()
        .or_else(|| {
            std::fs::read_dir(dir).ok()?.flatten().find_map(|e| {
                let n = e.file_name().to_string_lossy().to_string();
                (n.starts_with("manifest") && n.ends_with(".json")).then(|| std::fs::read_to_string(e.path()).ok())?
            })
        })
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let parts = files(&dir.join("summary"));
    let limits_path = dir.join("limits.parquet");
    if parts.is_empty() && !limits_path.exists() {
        return Err(Error::Output {
            path: dir.to_path_buf(),
            message: "no summary parts and no limits.parquet: run `bumpsweep run` or `limit` into it first".into(),
        });
    }
    let swept_text = |k: &str| k.contains('.') && k != "bump.height";
    let sum = read(&parts, &|n| {
        ["scenario_id", "status", "bump_height_m", "peak_moment_Nm", "bridge.design_moment"].contains(&n)
            || swept_text(n)
    })?;
    let lim = if limits_path.exists() { read(std::slice::from_ref(&limits_path), &|_| true)? } else { Cols::default() };

    // Configuration axes: swept parameters other than the height.
    let mut axes: Vec<String> = sum.num.keys().chain(sum.text.keys()).filter(|k| swept_text(k)).cloned().collect();
    if axes.is_empty() {
        axes = lim.num.keys().chain(lim.text.keys()).filter(|k| swept_text(k)).cloned().collect();
    }
    axes.sort();
    axes.dedup();
    // The parameters an engineer reads first lead; a zipped parameter that
    // is one-to-one with an earlier one (EI with the span) is left out.
    let rank = |k: &str| ["bump.lateral", "vehicle.body_mass", "bridge.span"].iter().position(|p| *p == k).unwrap_or(9);
    axes.sort_by_key(|k| rank(k));
    let src = if sum.rows > 0 { &sum } else { &lim };
    let column = |k: &str| -> Vec<String> {
        (0..src.rows)
            .map(|i| {
                src.num
                    .get(k)
                    .map(|v| v[i].to_bits().to_string())
                    .or_else(|| src.text.get(k).map(|v| v[i].clone()))
                    .unwrap_or_default()
            })
            .collect()
    };
    let one_to_one = |a: &[String], b: &[String]| {
        let (mut f, mut g) = (BTreeMap::new(), BTreeMap::new());
        a.iter().zip(b).all(|(x, y)| f.entry(x).or_insert(y) == &y && g.entry(y).or_insert(x) == &x)
    };
    let mut kept: Vec<(String, Vec<String>)> = Vec::new();
    for a in &axes {
        let c = column(a);
        if !kept.iter().any(|(_, k)| one_to_one(k, &c)) {
            kept.push((a.clone(), c));
        }
    }
    let axes: Vec<String> = kept.into_iter().map(|(k, _)| k).collect();
    let value = |c: &Cols, k: &str, i: usize| -> String {
        c.num.get(k).map(|v| fmt(v[i])).or_else(|| c.text.get(k).map(|v| v[i].clone())).unwrap_or_default()
    };
    let mut h = String::new();
    let title = manifest["sweep_file"].as_str().unwrap_or("bumpsweep results").to_string();
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Bump test height selection — {}</title>\
         <style>body{{font-family:sans-serif;max-width:1250px;margin:2em auto;color:#222}}td.s{{text-align:left;max-width:330px;font-size:12px}}\
         table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:3px 6px;text-align:right}}\
         th{{background:#f0f0f0}}td.l{{text-align:left}}figure{{margin:1em 0}}figcaption{{font-size:13px;color:#444}}\
         .note{{font-size:13px;color:#444}}</style></head><body>",
        esc(&title)
    );
    let _ = write!(h, "<h1>Bump test: obstacle height selection</h1>");

    // 1. What was run.
    let _ = write!(h, "<h2 id=\"run\">What was run</h2><table id=\"provenance\">");
    let mut row = |k: &str, v: String| {
        let _ = write!(h, "<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>", esc(k), esc(&v));
    };
    row("sweep file", title.clone());
    row("sweep hash", manifest["sweep_hash"].as_str().unwrap_or("—").into());
    row("bumpsweep version", manifest["bumpsweep_version"].as_str().unwrap_or("—").into());
    row(
        "run",
        format!(
            "started {}, {} ({})",
            manifest["started"].as_str().unwrap_or("—"),
            manifest["finished"].as_str().map_or("not finished".to_string(), |f| format!("finished {f}")),
            manifest["state"].as_str().unwrap_or("—")
        ),
    );
    row("model", manifest["model_options"].as_str().unwrap_or("—").into());
    let desc = &manifest["sweep"];
    for (k, label) in [
        ("deck.method", "transverse distribution"),
        ("deck.girder", "studied girder"),
        ("vehicle.preset", "vehicle preset"),
        ("bump.axles", "bumped axle(s)"),
    ] {
        if let Some(v) = desc[k].as_str() {
            row(label, v.trim_matches('"').into());
        }
    }
    let ok = sum.text.get("status").map_or(0, |s| s.iter().filter(|x| *x == "ok").count());
    row("scenarios", format!("{} in the results, {ok} solved, {} failed", sum.rows, sum.rows - ok));
    for a in &axes {
        let shown = match sum.num.get(a) {
            Some(v) => {
                let mut d: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
                d.sort_by(f64::total_cmp);
                d.dedup();
                format!("{} values, {} … {}", d.len(), fmt(d[0]), fmt(d[d.len() - 1]))
            }
            None => {
                let mut d: Vec<String> = sum.text.get(a).cloned().unwrap_or_default();
                d.sort();
                d.dedup();
                d.join(", ")
            }
        };
        row(&format!("swept: {a}"), shown);
    }
    if let Some(hs) = sum.num.get("bump_height_m") {
        let (lo, hi) = hs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |b, x| (b.0.min(*x), b.1.max(*x)));
        row("swept: obstacle height", format!("{} … {} cm", cm(lo), cm(hi)));
    }
    // By kind, as `run` prints them: the five largest and what is left out.
    let mut fails = crate::sweep::run::Failures::default();
    for s in sum.text.get("status").into_iter().flatten().filter(|s| *s != "ok") {
        fails.add(s);
    }
    let (kinds, more, in_more) = fails.summary(5);
    for (n, m) in kinds {
        row("failed", format!("{n} × {m}"));
    }
    if more > 0 {
        row("failed", format!("… and {more} more kind(s) ({in_more} scenario(s)); every message is in `status`"));
    }
    let _ = write!(h, "</table>");

    // 2. The height-selection table.
    let mut rec: Vec<(BTreeMap<String, String>, f64, f64, f64)> = Vec::new();
    if lim.rows > 0 {
        let _ = write!(
            h,
            "<h2 id=\"selection\">Height selection</h2><p class=\"note\">Limit: the least height at which the \
             criterion ({}; moment basis: {}) reaches its target. Useful: the least height whose free-decay \
             signal — the largest excursion of the strain from its final static value after touchdown, not the \
             peak strain — reaches the sensor threshold. Recommended: the least height with twice that signal \
             (the margin of the run), capped by the limit less its margin, the lift-off onset and the practical \
             maximum; <i>by</i> names what decided it.</p><table id=\"selection-table\"><thead><tr>",
            esc(lim.text.get("criterion").and_then(|v| v.first()).map_or("moment", |s| s.as_str())),
            esc(lim.text.get("moment_basis").and_then(|v| v.first()).map_or("vehicle", |s| s.as_str())),
        );
        for a in &axes {
            let _ = write!(h, "<th>{}</th>", esc(a));
        }
        // The space model names the girder whose criterion decides.
        let governing = lim.num.get("governing_girder").filter(|v| v.iter().any(|x| x.is_finite()));
        if governing.is_some() {
            let _ = write!(h, "<th>governing girder</th>");
        }
        let _ = write!(
            h,
            "<th>limit cm</th><th>useful cm</th><th>lift-off cm</th><th>recommended cm</th><th>by</th>\
             <th>range cm</th><th>status, in words</th></tr></thead><tbody>"
        );
        let g = |k: &str, i: usize| lim.num.get(k).map_or(f64::NAN, |v| v[i]);
        for i in 0..lim.rows {
            if i >= MAX_TABLE_ROWS {
                // Still collected for the figures; the page stays readable.
                rec.push((
                    BTreeMap::new(),
                    g("recommended_height_m", i),
                    g("limit_height_m", i),
                    g("min_useful_height_m", i),
                ));
                continue;
            }
            let _ = write!(h, "<tr class=\"config\">");
            let mut key = BTreeMap::new();
            for a in &axes {
                let v = value(&lim, a, i);
                let _ = write!(h, "<td>{}</td>", esc(&v));
                key.insert(a.clone(), v);
            }
            if let Some(gv) = governing {
                let _ = write!(h, "<td>{}</td>", if gv[i].is_finite() { format!("{}", gv[i]) } else { "—".into() });
            }
            let by = lim.text.get("recommended_by").map_or(String::new(), |v| v[i].clone());
            let status = lim.text.get("status").map_or(String::new(), |v| v[i].clone());
            let _ = write!(
                h,
                "<td>{}</td><td>{}</td><td>{}</td><td><b>{}</b></td><td class=\"l\">{}</td><td>{}–{}</td><td class=\"s\">{}</td></tr>",
                cm(g("limit_height_m", i)),
                cm(g("min_useful_height_m", i)),
                cm(g("liftoff_onset_m", i)),
                cm(g("recommended_height_m", i)),
                esc(by.split(':').next().unwrap_or("")),
                cm(g("recommended_min_m", i)),
                cm(g("recommended_max_m", i)),
                esc(&explain(&status, &by))
            );
            rec.push((key, g("recommended_height_m", i), g("limit_height_m", i), g("min_useful_height_m", i)));
        }
        let _ = write!(h, "</tbody></table>");
        if lim.rows > MAX_TABLE_ROWS {
            let _ = write!(
                h,
                "<p class=\"note\">The first {MAX_TABLE_ROWS} of {} configurations; all of them are in limits.parquet \
                 (scripts/recipes/height_selection.sql).</p>",
                lim.rows
            );
        }
    }

    // 3. Peak moment against height, one panel per value of `by`.
    let mut figures = 0;
    if sum.rows > 0 {
        let by = by.map(str::to_string).or_else(|| axes.first().cloned());
        let heights = &sum.num["bump_height_m"];
        let peaks = &sum.num["peak_moment_Nm"];
        let mut panels: BTreeMap<String, BTreeMap<String, Vec<(f64, f64)>>> = BTreeMap::new();
        let mut design: BTreeMap<String, f64> = BTreeMap::new();
        for i in 0..sum.rows {
            if !(heights[i].is_finite() && peaks[i].is_finite()) {
                continue;
            }
            let panel = by.as_ref().map_or(String::new(), |b| format!("{b} = {}", value(&sum, b, i)));
            let cfg: Vec<String> = axes
                .iter()
                .filter(|a| Some(*a) != by.as_ref())
                .map(|a| format!("{a} = {}", value(&sum, a, i)))
                .collect();
            panels
                .entry(panel.clone())
                .or_default()
                .entry(cfg.join(", "))
                .or_default()
                .push((100.0 * heights[i], peaks[i] / 1e3));
            if let Some(d) = sum.num.get("bridge.design_moment") {
                design.insert(panel, d[i]);
            }
        }
        let fixed_design = desc["bridge.design_moment"].as_str().and_then(|s| s.parse::<f64>().ok());
        let _ = write!(h, "<h2 id=\"peaks\">Peak moment against obstacle height</h2>");
        for (panel, configs) in &panels {
            let mut series: Vec<Series> = Vec::new();
            let many = configs.len() > MAX_LINES;
            if many {
                // The envelope and median over the configurations, per height.
                let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
                for pts in configs.values() {
                    for (x, y) in pts {
                        at.entry(x.to_bits()).or_default().push(*y);
                    }
                }
                let mut lo = Vec::new();
                let mut mid = Vec::new();
                let mut hi = Vec::new();
                for (x, ys) in at.iter_mut() {
                    ys.sort_by(f64::total_cmp);
                    let x = f64::from_bits(*x);
                    lo.push((x, ys[0]));
                    mid.push((x, ys[ys.len() / 2]));
                    hi.push((x, ys[ys.len() - 1]));
                }
                for (label, points) in [("largest", hi), ("median", mid), ("least", lo)] {
                    series.push(Series { label: format!("{label} of {} configurations", configs.len()), points });
                }
            } else {
                for (label, pts) in configs {
                    let mut points = pts.clone();
                    points.sort_by(|a, b| a.0.total_cmp(&b.0));
                    series.push(Series {
                        label: if label.is_empty() { "peak moment".into() } else { label.clone() },
                        points,
                    });
                }
            }
            if let Some(d) = design.get(panel).copied().or(fixed_design) {
                let xs: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).collect();
                let (a, b) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, x| (m.0.min(*x), m.1.max(*x)));
                series.push(Series {
                    label: format!("design moment {:.0} kN·m", d / 1e3),
                    points: vec![(a, d / 1e3), (b, d / 1e3)],
                });
            }
            // The limit and useful heights of this panel's configurations, as markers.
            let mut marks = Vec::new();
            for (key, _, limit, useful) in &rec {
                let inside = by
                    .as_ref()
                    .is_none_or(|b| panel.ends_with(&format!("= {}", key.get(b).cloned().unwrap_or_default())));
                if inside && marks.len() < 2 * MAX_LINES {
                    if limit.is_finite() {
                        marks.push((100.0 * limit, "limit"));
                    }
                    if useful.is_finite() {
                        marks.push((100.0 * useful, "useful"));
                    }
                }
            }
            let t = if panel.is_empty() { "peak moment".to_string() } else { panel.clone() };
            let bands: Vec<(f64, f64, &str)> = marks.iter().map(|(x, l)| (*x - 0.05, *x + 0.05, *l)).collect();
            let svg = plot::svg(&t, "obstacle height (cm)", "peak moment (kN·m)", &series, &bands)
                .map_err(|m| Error::Output { path: dir.to_path_buf(), message: m })?;
            figures += 1;
            let _ = write!(
                h,
                "<figure class=\"fig\">{svg}<figcaption>{}: peak vehicle moment at the section against the obstacle \
                 height{}; thin shaded bars mark the limit and minimum useful heights.</figcaption></figure>",
                esc(&t),
                if many { " (envelope and median of the configurations)" } else { "" }
            );
        }
    }

    // 4. The limit-height map over two axes.
    if lim.rows > 0 && axes.len() >= 2 {
        let varying: Vec<&String> = axes
            .iter()
            .filter(|a| {
                let mut v: Vec<String> = (0..lim.rows).map(|i| value(&lim, a, i)).collect();
                v.sort();
                v.dedup();
                v.len() > 1
            })
            .collect();
        if varying.len() >= 2 {
            let (ax, ay) = (varying[0], varying[1]);
            let mut cell: BTreeMap<(String, String), f64> = BTreeMap::new();
            for i in 0..lim.rows {
                let k = (value(&lim, ax, i), value(&lim, ay, i));
                let v = lim.num.get("limit_height_m").map_or(f64::NAN, |c| c[i]);
                let e = cell.entry(k).or_insert(f64::INFINITY);
                if v.is_finite() {
                    *e = e.min(v);
                }
            }
            let mut xs: Vec<String> = cell.keys().map(|k| k.0.clone()).collect();
            let mut ys: Vec<String> = cell.keys().map(|k| k.1.clone()).collect();
            let numeric = |v: &mut Vec<String>| {
                v.sort_by(|a, b| a.parse::<f64>().unwrap_or(0.0).total_cmp(&b.parse::<f64>().unwrap_or(0.0)));
                v.dedup();
            };
            numeric(&mut xs);
            numeric(&mut ys);
            let vals: Vec<f64> = cell.values().copied().filter(|v| v.is_finite()).collect();
            let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, x| (m.0.min(*x), m.1.max(*x)));
            let (cw, ch, l, t) = (90.0, 34.0, 150.0, 40.0);
            let mut s = format!(
                "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"12\">",
                l + cw * xs.len() as f64 + 20.0,
                t + ch * ys.len() as f64 + 50.0
            );
            for (j, y) in ys.iter().enumerate() {
                let _ = write!(
                    s,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
                    l - 6.0,
                    t + ch * j as f64 + ch / 2.0 + 4.0,
                    esc(y)
                );
                for (i, x) in xs.iter().enumerate() {
                    let v = cell.get(&(x.clone(), y.clone())).copied().unwrap_or(f64::NAN);
                    let (fill, label) = if v.is_finite() {
                        let u = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                        // Low limits (red) to high limits (green).
                        (format!("rgb({},{},{})", (230.0 - 150.0 * u) as u8, (90.0 + 130.0 * u) as u8, 90), cm(v))
                    } else {
                        ("#dddddd".to_string(), "not reached".to_string())
                    };
                    let _ = write!(
                        s,
                        "<rect class=\"cell\" x=\"{}\" y=\"{}\" width=\"{cw}\" height=\"{ch}\" fill=\"{fill}\" stroke=\"white\"/>\
                         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{label}</text>",
                        l + cw * i as f64,
                        t + ch * j as f64,
                        l + cw * i as f64 + cw / 2.0,
                        t + ch * j as f64 + ch / 2.0 + 4.0
                    );
                }
            }
            for (i, x) in xs.iter().enumerate() {
                let _ = write!(
                    s,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                    l + cw * i as f64 + cw / 2.0,
                    t - 8.0,
                    esc(x)
                );
            }
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"18\" text-anchor=\"middle\" font-size=\"13\">{} →</text><text x=\"10\" y=\"{}\" font-size=\"13\">{} ↓</text></svg>",
                l + cw * xs.len() as f64 / 2.0,
                esc(ax),
                t + ch * ys.len() as f64 + 30.0,
                esc(ay)
            );
            figures += 1;
            let _ = write!(
                h,
                "<h2 id=\"map\">Limit height map</h2><figure class=\"fig\">{s}<figcaption>Limit height (cm) over {} and {}; \
                 where other axes vary too, each cell shows the least limit over them (the governing case). Grey: not \
                 reached in the searched heights.</figcaption></figure>",
                esc(ax),
                esc(ay)
            );
        }
    }

    // 5. Time histories at the recommended heights, recomputed.
    let sweep_file = manifest["sweep_file"].as_str().map(PathBuf::from);
    if !rec.is_empty() {
        let _ = write!(h, "<h2 id=\"histories\">Time histories at the recommended heights</h2>");
        match sweep_file.as_ref().filter(|p| p.exists()).map(|p| crate::sweep::Sweep::from_file(p)) {
            Some(Ok(sweep)) => {
                for (g, (key, height, _, _)) in rec.iter().enumerate().take(MAX_HISTORIES) {
                    if !height.is_finite() {
                        continue;
                    }
                    let Ok(mut sc) = sweep.scenario(g as u64 * sweep.group_len()) else { continue };
                    sc.bump.height = *height;
                    let Ok((_, r)) = crate::run_scenario(&sc, &sweep.file, true) else { continue };
                    let Some(hist) = r.history.as_ref() else { continue };
                    let stage: Vec<f64> = hist.stage.iter().map(|s| *s as f64).collect();
                    let points: Vec<(f64, f64)> = hist.t.iter().zip(&hist.moment).map(|(t, m)| (*t, m / 1e3)).collect();
                    let label: Vec<String> = key.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    let t = format!("h = {} cm, with {}", cm(*height), label.join(", "));
                    let svg = plot::svg(
                        &t,
                        "t (s)",
                        "moment (kN·m)",
                        &[Series { label: "moment".into(), points }],
                        &plot::stage_bands(&hist.t, &stage),
                    )
                    .map_err(|m| Error::Output { path: dir.to_path_buf(), message: m })?;
                    figures += 1;
                    let _ = write!(h, "<figure class=\"fig\">{svg}<figcaption>Moment at the section, recomputed at the recommended height; peak {:.1} kN·m, touchdown {:.4} s.</figcaption></figure>", r.peak_moment.value / 1e3, r.t_touchdown);
                }
                if rec.len() > MAX_HISTORIES {
                    let _ = write!(
                        h,
                        "<p class=\"note\">The first {MAX_HISTORIES} of {} configurations are shown.</p>",
                        rec.len()
                    );
                }
            }
            _ => {
                let _ = write!(
                    h,
                    "<p class=\"note\">The sweep file {} is not readable from here: no histories recomputed.</p>",
                    esc(&title)
                );
            }
        }
    }
    let _ = writeln!(
        h,
        "<p class=\"note\">The space model (every girder of the deck) is not part of this bumpsweep version: \
         per-girder results are not shown.</p><p class=\"note\" id=\"figures\" data-figures=\"{figures}\">{figures} figure(s).</p></body></html>"
    );
    Ok(h)
}
