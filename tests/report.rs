//! `bumpsweep report` through the binary: it shows what the run computed or
//! says why not (an edited or missing sweep file), finds the sweep file from
//! any working directory, draws the moment on the limit's basis with the
//! heights marked, speaks the input's words, shows every girder of a
//! space-model run, and refuses a misspelt `--by` as `plot` does.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bs(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bumpsweep")).current_dir(cwd).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), stderr(&o));
    o
}

/// The bundled sweep `name` with `edit` applied, written to `dir/sweeps/name`; its path relative to `dir`.
fn sweep(dir: &Path, name: &str, edit: impl FnOnce(&mut toml::Table)) -> String {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps").join(name)).unwrap();
    let mut t: toml::Table = text.parse().unwrap();
    edit(&mut t);
    std::fs::create_dir_all(dir.join("sweeps")).unwrap();
    std::fs::write(dir.join("sweeps").join(name), toml::to_string(&t).unwrap()).unwrap();
    format!("sweeps/{name}")
}

fn table<'a>(t: &'a mut toml::Table, k: &str) -> &'a mut toml::Table {
    t.get_mut(k).and_then(|v| v.as_table_mut()).unwrap()
}

fn value(text: &str) -> toml::Value {
    let t: toml::Table = format!("x = {text}").parse().unwrap();
    t["x"].clone()
}

fn page(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("report.html")).unwrap()
}

/// The HTML from `id="{id}"` to the end of its element's first `</div>`.
fn section<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("no #{id}"));
    let end = html[start..].find("</div>").map_or(html.len(), |e| start + e);
    &html[start..end]
}

/// The points of every `<polyline>` of `svg` drawn in `colour` (plotters writes `stroke="#RRGGBB"`).
fn polylines(svg: &str, colour: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polyline")
        .skip(1)
        .filter(|p| p.contains(&format!("stroke=\"{colour}\"")))
        .map(|p| {
            let s = &p[p.find("points=\"").unwrap() + 8..];
            s[..s.find('"').unwrap()]
                .split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

#[test]
fn an_edited_sweep_file_leaves_the_histories_out_and_says_why() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep(d.path(), "tbeam-height.toml", |_| {});
    ok(bs(d.path(), &["run", &f, "--out", "out", "-q"]));
    ok(bs(d.path(), &["limit", &f, "--out", "out"]));
    let before = ok(bs(d.path(), &["report", "out"]));
    let html = page(&d.path().join("out"));
    assert!(html.contains("class=\"fig history\""), "the unchanged file: histories recomputed");
    assert!(!html.contains("histories-left-out") && !stderr(&before).contains("warning"), "{}", stderr(&before));
    assert!(html.contains("unchanged: it hashes as the results' sweep_hash"));

    // A heavier truck after the run: the histories would show another truck than the table.
    sweep(d.path(), "tbeam-height.toml", |t| {
        table(t, "vehicle").insert("body_mass".into(), value("30000.0"));
    });
    let after = ok(bs(d.path(), &["report", "out"]));
    let html = page(&d.path().join("out"));
    assert!(!html.contains("class=\"fig history\""), "no history of the edited file");
    let note = section(&html, "histories-left-out");
    assert!(note.contains("edited after the run") && note.contains("vehicle.body_mass"), "{note}");
    let err = stderr(&after);
    assert!(err.contains("warning:") && err.contains("edited after the run"), "{err}");
    assert!(err.contains("histories are left out"), "{err}");
}

#[test]
fn the_runs_own_histories_are_shown_even_after_an_edit() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep(d.path(), "tbeam-height.toml", |_| {});
    ok(bs(d.path(), &["run", &f, "--out", "out", "-q", "--histories"]));
    ok(bs(d.path(), &["limit", &f, "--out", "out"]));
    sweep(d.path(), "tbeam-height.toml", |t| {
        table(t, "vehicle").insert("body_mass".into(), value("30000.0"));
    });
    let o = ok(bs(d.path(), &["report", "out"]));
    let html = page(&d.path().join("out"));
    assert!(html.contains("class=\"fig history\"") && html.contains("as the run wrote it"));
    assert!(!html.contains("histories-left-out"));
    assert!(stderr(&o).contains("edited after the run") && stderr(&o).contains("the run's own"), "{}", stderr(&o));
}

#[test]
fn the_sweep_file_is_found_from_another_working_directory_or_said_missing() {
    let d = tempfile::tempdir().unwrap();
    let elsewhere = tempfile::tempdir().unwrap();
    let f = sweep(d.path(), "tbeam-height.toml", |_| {});
    ok(bs(d.path(), &["run", &f, "--out", "out", "-q"]));
    ok(bs(d.path(), &["limit", &f, "--out", "out"]));
    let out: PathBuf = d.path().join("out");
    let out_s = out.to_str().unwrap();
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["sweep_file"], "sweeps/tbeam-height.toml", "the path as given");
    assert!(Path::new(manifest["sweep_file_abs"].as_str().unwrap()).is_absolute());

    let o = ok(bs(elsewhere.path(), &["report", out_s]));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let html = page(&out);
    assert!(html.contains("unchanged: it hashes as the results' sweep_hash") && html.contains("class=\"fig history\""));

    // Without the absolute path (an older manifest): found relative to DIR's parent.
    let mut m = manifest.clone();
    m.as_object_mut().unwrap().remove("sweep_file_abs");
    std::fs::write(out.join("manifest.json"), serde_json::to_string_pretty(&m).unwrap()).unwrap();
    ok(bs(elsewhere.path(), &["report", out_s]));
    assert!(page(&out).contains("class=\"fig history\""));

    // Gone: said in the page and on stderr, and no history.
    std::fs::rename(d.path().join("sweeps"), d.path().join("moved")).unwrap();
    let o = ok(bs(elsewhere.path(), &["report", out_s]));
    assert!(stderr(&o).contains("warning:") && stderr(&o).contains("was not found"), "{}", stderr(&o));
    let html = page(&out);
    assert!(section(&html, "histories-left-out").contains("was not found"));
    assert!(!html.contains("class=\"fig history\""));
}

#[test]
fn a_misspelt_by_is_refused_by_report_and_plot_and_text_axes_are_taken_by_both() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep(d.path(), "tbeam-height.toml", |t| {
        let s = table(t, "sweep");
        s.insert("bump.height".into(), value("{ from = 0.0, to = 0.2, step = 0.05 }"));
        s.insert("bump.lateral".into(), value("[1.1, 1.9]"));
        s.insert("solver.contact".into(), value("[\"unilateral\", \"bilateral\"]"));
    });
    ok(bs(d.path(), &["run", &f, "--out", "out", "-q"]));
    for args in
        [vec!["report", "out", "--by", "bump.heigth"], vec!["plot", "out", "--out", "x.svg", "--by", "bump.heigth"]]
    {
        let o = bs(d.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "one message: {err}");
        assert!(
            err.contains("`bump.heigth`") && err.contains("`bump.lateral`") && err.contains("`solver.contact`"),
            "{err}"
        );
        assert!(err.contains("out"), "names the directory: {err}");
    }
    assert!(!d.path().join("out/report.html").exists() && !d.path().join("x.svg").exists(), "no partial output");

    ok(bs(d.path(), &["report", "out", "--by", "solver.contact"]));
    let html = page(&d.path().join("out"));
    for v in ["bilateral", "unilateral"] {
        assert!(html.contains(&format!("<h3>solver.contact = {v}</h3>")), "a group of panels per contact law");
    }
    ok(bs(d.path(), &["plot", "out", "--out", "x.svg", "--by", "solver.contact"]));
    let svg = std::fs::read_to_string(d.path().join("x.svg")).unwrap();
    assert!(svg.contains("solver.contact = bilateral") && svg.contains("solver.contact = unilateral"));
    assert!(svg.contains("with bump.lateral = 1.1"), "the other axis held");
}

#[test]
fn the_provenance_speaks_the_inputs_words() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep(d.path(), "tbeam-height.toml", |_| {});
    ok(bs(d.path(), &["run", &f, "--out", "out", "-q"]));
    ok(bs(d.path(), &["report", "out"]));
    let html = page(&d.path().join("out"));
    let prov = &html[html.find("id=\"provenance\"").unwrap()..html.find("</table>").unwrap()];
    for w in ["solver.method = exact", "solver.contact = unilateral", "solver.moment = mode-acceleration"] {
        assert!(prov.contains(w), "{w}: {prov}");
    }
    for debug in ["Exact", "Unilateral", "ModeAcceleration", "method="] {
        assert!(!prov.contains(debug), "a Rust name in the provenance: {debug}");
    }

    // A swept deck.girder is shown as swept, with its values.
    let f = sweep(d.path(), "slab16m-height.toml", |t| {
        table(t, "sweep").insert("bump.height".into(), value("{ from = 0.05, to = 0.15, step = 0.05 }"));
    });
    ok(bs(d.path(), &["run", &f, "--out", "slab", "-q"]));
    ok(bs(d.path(), &["report", "slab"]));
    let html = page(&d.path().join("slab"));
    assert!(html.contains("<th class=\"l\">deck.girder (swept)</th><td class=\"l\">1, 3</td>"), "the swept girders");
    assert!(!html.contains("studied girder"));
}

#[test]
fn the_moment_is_drawn_on_the_limits_basis_and_crosses_the_target_at_the_limit_height() {
    for basis in ["vehicle", "total"] {
        let d = tempfile::tempdir().unwrap();
        let f = sweep(d.path(), "tbeam-height.toml", |t| {
            table(t, "limit").insert("moment_basis".into(), value(&format!("\"{basis}\"")));
            // Heights past the vehicle basis' limit (25.5 cm), so that the curve reaches it.
            table(t, "sweep").insert("bump.height".into(), value("{ from = 0.0, to = 0.3, step = 0.01 }"));
        });
        ok(bs(d.path(), &["run", &f, "--out", "out", "-q"]));
        ok(bs(d.path(), &["limit", &f, "--out", "out"]));
        ok(bs(d.path(), &["report", "out"]));
        let html = page(&d.path().join("out"));
        let words = if basis == "total" { "dead load + vehicle" } else { "vehicle only" };
        assert!(html.contains(&format!("<b>{words}</b> (moment_basis = \"{basis}\")")), "{basis}: the basis named");
        // Every height is marked, on the moment and on the signal.
        let peaks = section(&html, "peaks-grid");
        let signal = section(&html, "signal-grid");
        for s in [peaks, signal] {
            assert!(s.contains("data-marks=\"recommended useful liftoff limit\""), "{basis}: four markers");
            // recommended, useful, lift-off, limit in their colours
            for c in ["#1A9850", "#2166AC", "#E08214", "#C01C1C"] {
                assert!(s.contains(&format!("stroke=\"{c}\"")), "{basis}: a marker in {c}");
            }
        }
        // The signal figure carries the threshold and threshold × margin lines.
        assert!(signal.contains("threshold") && signal.contains("2× threshold"));
        // In pixels: the curve meets the target line where the limit marker stands.
        let curve = polylines(peaks, "#303030").into_iter().max_by_key(|p| p.len()).unwrap();
        let red = polylines(peaks, "#C01C1C");
        let target = red.iter().find(|p| p.len() == 2 && p[0].1 == p[1].1).expect("a horizontal target line");
        let limit = red.iter().find(|p| p.len() == 2 && p[0].0 == p[1].0).expect("a vertical limit marker");
        let x = limit[0].0;
        let w = curve.windows(2).find(|w| w[0].0 <= x && x <= w[1].0).expect("the limit inside the curve");
        let y = w[0].1 + (w[1].1 - w[0].1) * (x - w[0].0) / (w[1].0 - w[0].0).max(1e-9);
        assert!(
            (y - target[0].1).abs() <= 3.0,
            "{basis}: the curve is at y = {y} px at the limit, the target at {}",
            target[0].1
        );
    }
}

#[test]
fn a_space_model_report_shows_every_girder_and_the_governing_one() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep(d.path(), "tbeam-deck-lateral.toml", |t| {
        let s = table(t, "sweep");
        s.insert("bump.height".into(), value("{ from = 0.0, to = 0.25, step = 0.05 }"));
        s.insert("bump.lateral".into(), value("[1.1, 3.2]"));
        s.insert("bump.sides".into(), value("[\"both\"]"));
        table(t, "limit").insert("bracket".into(), value("[0.0, 0.3]"));
    });
    ok(bs(d.path(), &["run", &f, "--out", "out", "-q"]));
    ok(bs(d.path(), &["limit", &f, "--out", "out"]));
    ok(bs(d.path(), &["report", "out"]));
    let html = page(&d.path().join("out"));
    assert!(!html.contains("not part of this"), "the space model is reported");
    assert!(html.contains("id=\"girders\"") && html.contains("data-space=\"true\""));
    assert_eq!(html.matches("<tr class=\"girder-row\"").count(), 2, "one row per configuration");
    let grid = section(&html, "girders-grid");
    assert_eq!(grid.matches("<figure class=\"fig panel\"").count(), 2, "one panel per configuration");
    // Five girders per panel, each its own colour; the panel names the limit's governing girder.
    let limits = bumpsweep::io::plot::Table::read(&d.path().join("out/limits.parquet")).unwrap();
    for g in &limits.cols["governing_girder"] {
        assert!(grid.contains(&format!("girder {g} governs")), "girder {g} named");
    }
    for c in ["#1F77B4", "#D62728", "#2CA02C", "#9467BD", "#FF7F0E"] {
        assert!(grid.contains(&format!("stroke=\"{c}\"")), "a girder line in {c}");
    }
}

/// Column `name` of the Parquet file `path`: numbers as f64 (null = NaN), text as is (null = empty).
fn column(path: &Path, name: &str) -> (Vec<f64>, Vec<String>) {
    use arrow_array::{Array, Float64Array, StringArray, UInt64Array};
    let f = std::fs::File::open(path).unwrap();
    let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap();
    let (mut num, mut text) = (Vec::new(), Vec::new());
    for b in r {
        let b = b.unwrap();
        let a = b.column_by_name(name).unwrap_or_else(|| panic!("no column {name}"));
        for i in 0..a.len() {
            if let Some(x) = a.as_any().downcast_ref::<Float64Array>() {
                num.push(if x.is_valid(i) { x.value(i) } else { f64::NAN });
            } else if let Some(x) = a.as_any().downcast_ref::<UInt64Array>() {
                num.push(x.value(i) as f64);
            } else if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
                text.push(if x.is_valid(i) { x.value(i).to_string() } else { String::new() });
            }
        }
    }
    (num, text)
}

/// The `<figure …>` elements of `html` whose class is `class`: (opening tag, content).
fn figures<'a>(html: &'a str, class: &str) -> Vec<(&'a str, &'a str)> {
    html.split(&format!("<figure class=\"fig {class}\""))
        .skip(1)
        .map(|f| {
            let open = &f[..f.find('>').unwrap()];
            (open, &f[open.len() + 1..f.find("</figure>").unwrap()])
        })
        .collect()
}

/// The value of attribute `k` in an opening tag.
fn attr<'a>(open: &'a str, k: &str) -> &'a str {
    let s = &open[open.find(&format!("{k}=\"")).unwrap_or_else(|| panic!("no {k} in {open}")) + k.len() + 2..];
    &s[..s.find('"').unwrap()]
}

#[test]
fn a_sampled_runs_report_shows_the_robust_answer_and_counts_the_samples_beyond_the_bracket() {
    let d = tempfile::tempdir().unwrap();
    // 32 plausible trucks at the curb; a bracket top of 9 cm that part of the
    // samples' limit heights and lift-off onsets lie beyond.
    let f = sweep(d.path(), "tbeam-robust.toml", |t| {
        table(t, "sample").insert("count".into(), value("32"));
        table(t, "sweep").insert("bump.lateral".into(), value("[1.1]"));
        table(t, "limit").insert("bracket".into(), value("[0.0, 0.09]"));
    });
    ok(bs(d.path(), &["limit", &f, "--out", "out"]));
    ok(bs(d.path(), &["report", "out"]));
    let out = d.path().join("out");
    let html = page(&out);
    assert!(html.contains("id=\"robust\"") && html.contains("Robust heights (sampled run)"));
    // The statement as `limit` wrote it in robust.parquet, on the page.
    let robust = out.join("robust.parquet");
    let statement = &column(&robust, "statement").1[0];
    assert!(html.contains(&format!("<p class=\"statement\" data-config=\"bump.lateral = 1.1\"><b>{statement}</b>")));
    let rec = column(&robust, "robust_recommended_height_m").0[0];
    assert!(rec.is_finite(), "the example has a robust height");
    // One row per sample is no selection table, and no per-sample panels.
    assert!(!html.contains("<tr class=\"config\"") && html.contains("id=\"per-sample\""));
    assert!(!html.contains("id=\"map\"") && !html.contains("id=\"histories\""));
    // The sample in the provenance, each variable with its distribution.
    assert!(html.contains("count = 32, method = sobol, seed = 11"), "the [sample] table");
    assert!(html.contains("sampled: bridge.damping_ratio</th><td class=\"l\">lognormal: cv = 0.3, median = 0.02;"));

    let limits = out.join("limits.parquet");
    let figs = figures(&html, "robust-fig");
    let names: Vec<&str> = figs.iter().map(|(o, _)| attr(o, "data-quantity")).collect();
    assert_eq!(names, ["limit_height", "liftoff_onset", "signal_height"]);
    let mut beyond_total = 0;
    for (open, svg) in &figs {
        let col = format!("{}_m", attr(open, "data-quantity"));
        let (v, _) = column(&limits, &col);
        assert_eq!(v.len(), 32);
        // A null height in limits.parquet = not reached in the bracket: counted on the figure, not dropped.
        let beyond = v.iter().filter(|x| x.is_nan()).count();
        beyond_total += beyond;
        assert_eq!(attr(open, "data-beyond"), beyond.to_string(), "{col}");
        assert_eq!(attr(open, "data-samples"), "32");
        if beyond > 0 {
            assert!(svg.contains(&format!("{beyond} of 32 beyond the bracket top 9.0 cm")), "{col}");
        }
        // The distribution function steps once per sample within the bracket (two points a step, and its two ends).
        let curve = polylines(svg, "#303030");
        assert_eq!(curve.len(), 1, "{col}: one distribution curve");
        assert_eq!(curve[0].len(), 2 * (32 - beyond) + 2, "{col}");
        // The robust recommended height: a labelled vertical line in its colour.
        assert!(attr(open, "data-marks").contains("recommended"));
        assert!((attr(open, "data-recommended-cm").parse::<f64>().unwrap() - 100.0 * rec).abs() < 1e-3);
        let line = polylines(svg, "#1A9850");
        assert!(line.iter().any(|l| l.len() == 2 && l[0].0 == l[1].0), "{col}: no vertical recommended line");
        assert!(svg.contains(&format!("{:.1} cm", 100.0 * rec)), "{col}: the recommended height's label");
    }
    assert!(beyond_total > 0, "the narrow bracket leaves samples beyond it: the count is tested");
}

#[test]
fn the_sensitivity_bars_appear_when_sensitivity_parquet_exists_and_a_grid_run_has_no_robust_section() {
    let d = tempfile::tempdir().unwrap();
    let f = sweep(d.path(), "tbeam-saltelli.toml", |t| {
        table(t, "sample").insert("count".into(), value("16"));
    });
    ok(bs(d.path(), &["run", &f, "--out", "out", "-q"]));
    ok(bs(d.path(), &["report", "out"]));
    let out = d.path().join("out");
    assert!(!page(&out).contains("id=\"sensitivity\""), "no sensitivity.parquet, no bars");
    ok(bs(d.path(), &["sensitivity", "out"]));
    ok(bs(d.path(), &["report", "out"]));
    let html = page(&out);
    assert!(html.contains("id=\"sensitivity\""));
    let sens = out.join("sensitivity.parquet");
    let (_, outputs) = column(&sens, "output");
    let (_, params) = column(&sens, "parameter");
    let heights = column(&sens, "bump_height_m").0;
    let (s1, s1c, st, stc) =
        (column(&sens, "S1").0, column(&sens, "S1_conf").0, column(&sens, "ST").0, column(&sens, "ST_conf").0);
    let mut panels: Vec<(String, u64)> = outputs.iter().zip(&heights).map(|(o, h)| (o.clone(), h.to_bits())).collect();
    panels.dedup();
    let figs = figures(&html, "sensitivity-fig");
    assert_eq!(figs.len(), panels.len(), "one panel per output and height");
    for (i, o) in outputs.iter().enumerate() {
        let k = panels.iter().position(|p| *p == (o.clone(), heights[i].to_bits())).unwrap();
        let (open, svg) = figs[k];
        assert_eq!(attr(open, "data-output"), o);
        assert!(svg.contains(&format!("{}, at {:.1} cm", o, 100.0 * heights[i])), "the panel's title");
        assert!(svg.contains(&format!(">{}</text>", params[i])));
        assert!(svg.contains(&format!("S1 {:.2} ± {:.2}", s1[i], s1c[i])), "{o} {}", params[i]);
        assert!(svg.contains(&format!("ST {:.2} ± {:.2}", st[i], stc[i])), "{o} {}", params[i]);
        // Two bars (S1, ST) and their whiskers per parameter.
        assert_eq!(svg.matches("class=\"bar\"").count(), 2 * 3);
        assert_eq!(svg.matches("class=\"whisker\"").count(), 2 * 3);
    }

    // A grid run: the page as before, with no robust or sensitivity section.
    let g = sweep(d.path(), "tbeam-height.toml", |_| {});
    ok(bs(d.path(), &["run", &g, "--out", "grid", "-q"]));
    ok(bs(d.path(), &["limit", &g, "--out", "grid"]));
    ok(bs(d.path(), &["report", "grid"]));
    let html = page(&d.path().join("grid"));
    assert!(html.contains("<tr class=\"config\""), "the selection table");
    for id in ["robust", "sensitivity", "per-sample", "per-sample-figures"] {
        assert!(!html.contains(&format!("id=\"{id}\"")), "a grid run has no #{id}");
    }
    assert!(!html.contains("sampled: ") && !html.contains("<th class=\"l\">sample</th>"));
}
