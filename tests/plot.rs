//! `bumpsweep plot`: SVG of a history and of a sweep, one polyline per configuration.

use std::process::Command;

fn bs(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(args).output().unwrap()
}

/// Point counts of the data lines (grid lines and legend samples have two points).
fn polylines(svg: &str) -> Vec<usize> {
    svg.lines().filter(|l| l.starts_with("<polyline")).map(|l| l.matches(',').count()).filter(|n| *n > 2).collect()
}

#[test]
fn history_and_sweep_plots() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    assert!(bs(&["simulate", "sweeps/tbeam-20m.toml", "--history", &d("h.parquet")]).status.success());
    let o = bs(&["plot", &d("h.parquet"), "--out", &d("h.svg")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(d("h.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert_eq!(polylines(&svg), vec![5001], "one line through every sample");
    assert!(svg.contains("moment (kN·m)") && svg.contains("Stage II"));

    assert!(bs(&["run", "sweeps/slab16m-height.toml", "--out", &d("s"), "-q"]).status.success());
    let o = bs(&["plot", &d("s"), "--out", &d("s.svg"), "--by", "deck.girder"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(d("s.svg")).unwrap();
    assert_eq!(polylines(&svg), vec![16, 16], "two girders, 16 heights each, lateral held at its least value");
    assert!(svg.contains("with bump.lateral = 0.9"));
    let o2 = bs(&["plot", &d("s"), "--out", &d("s2.svg")]);
    assert!(o2.status.success());
    assert_eq!(polylines(&std::fs::read_to_string(d("s2.svg")).unwrap()).len(), 6, "every configuration");

    // PNG by the file name: a real PNG of the plot's size, with ink on it.
    let o = bs(&["plot", &d("s"), "--out", &d("s.png"), "--by", "deck.girder"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = std::fs::read(d("s.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 900, "width");
    assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 560, "height");
    let img = image::open(d("s.png")).unwrap().to_rgb8();
    let ink = img.pixels().filter(|p| p.0 != [255, 255, 255]).count() as f64 / (900.0 * 560.0);
    let coloured = img.pixels().filter(|p| p.0[0].abs_diff(p.0[2]) > 60).count();
    assert!(ink > 0.02, "a blank image: {:.1} % ink", 100.0 * ink);
    assert!(coloured > 500, "the coloured lines are drawn: {coloured} pixels");

    let bad = bs(&["plot", &d("s"), "--out", &d("x.svg"), "--y", "peak_momnet_Nm"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no numeric column `peak_momnet_Nm`"));
}

#[test]
fn report_is_one_self_contained_page() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    assert!(bs(&["run", "sweeps/limit-study.toml", "--out", &d("s"), "-q"]).status.success());
    assert!(bs(&["limit", "sweeps/limit-study.toml", "--out", &d("s")]).status.success());
    let o = bs(&["report", &d("s")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(dir.path().join("s/report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    // Self-contained: no script, stylesheet or image fetched from anywhere.
    for fetch in ["<script src", "<link", "url(http", "<img src=\"http"] {
        assert!(!html.contains(fetch), "{fetch}");
    }
    let rows = html.matches("<tr class=\"config\"").count();
    assert_eq!(rows, 48, "one row per configuration of the limit study");
    assert!(html.matches("<figure class=\"fig").count() >= 3, "panels, map or histories");
    // Small multiples: one signal panel and one moment panel per configuration, grouped by lateral position.
    assert_eq!(html.matches("<figure class=\"fig panel\"").count(), 2 * 48);
    assert_eq!(html.matches("<h3>bump.lateral = ").count(), 2 * 4, "four lateral positions in each figure");
    // No results: a clear error.
    let empty = bs(&["report", &d("nothing")]);
    assert!(!empty.status.success());
}

#[test]
fn eleven_girders_are_eleven_different_lines() {
    // The 16 m deck of 11 hinged slabs: girder 11 must not look like girder 1.
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let mut t: toml::Table = std::fs::read_to_string("sweeps/slab16m-hinge-deck.toml").unwrap().parse().unwrap();
    t.remove("sweep");
    t.remove("limit");
    std::fs::write(d("slab.toml"), toml::to_string(&t).unwrap()).unwrap();
    let o = bs(&["simulate", &d("slab.toml"), "--history", &d("h.parquet")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bs(&["plot", &d("h.parquet"), "--by", "girder", "--out", &d("g.svg")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(d("g.svg")).unwrap();
    let stroke = |l: &str| l.split("stroke=\"").nth(1).map(|s| s[..7].to_string());
    // Girders 1-10: one solid line through the 5001 samples each, ten colours.
    let solid: Vec<String> = svg
        .lines()
        .filter(|l| l.starts_with("<polyline") && l.matches(',').count() > 1000)
        .filter_map(stroke)
        .collect();
    let mut colours = solid.clone();
    colours.sort();
    colours.dedup();
    assert_eq!((solid.len(), colours.len()), (10, 10), "{solid:?}");
    // Girder 11: girder 1's colour, dashed (many short segments, in the legend too).
    let dashes = svg
        .lines()
        .filter(|l| l.starts_with("<polyline") && l.matches(',').count() < 100 && l.contains("stroke=\"#1F77B4\""))
        .count();
    assert!(dashes > 50, "girder 11 dashed: {dashes} segments");
    assert!(svg.lines().any(|l| l == "girder 1") && svg.lines().any(|l| l == "girder 11"), "both in the legend");
}

#[test]
fn a_csv_field_in_quotes_may_hold_commas() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    // Three samples; the quoted note holds a comma, which must not shift `moment_Nm`.
    let csv =
        "t_s,stage,note,moment_Nm\n0,1,\"drop, left\",1000\n0.5,2,\"fall, left\",3000\n1,3,\"decay, left\",2000\n";
    std::fs::write(d("h.csv"), csv).unwrap();
    let o = bs(&["plot", &d("h.csv"), "--out", &d("h.svg")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("(1 line(s), 3 points)"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let svg = std::fs::read_to_string(d("h.svg")).unwrap();
    // The y axis is labelled over the moments' 1–3 kN·m (the naive reader took " left" for the moment: no points).
    let labels: Vec<&str> = svg.lines().map(str::trim).collect();
    assert!(labels.contains(&"1.5") && labels.contains(&"2.5"), "the moments' range is on the axis");
}
