//! The failure summary of `run`: failed scenarios grouped by kind (the
//! message with its numbers masked, each number's range shown), with the
//! total and what was left out. Through the binary, and the grouping rules
//! on the library's `Failures`.

mod common;
use bumpsweep::sweep::run::Failures;
use std::process::Command;

#[test]
fn run_groups_failures_by_kind_with_the_total() {
    // 240 scenarios of the T-beam: obstacles of 0.5–30 m (cm typed as m) turn
    // the body over at a different pitch each; with I in dm⁴ the girder sags
    // 49 m; with t_end = 0.05 s the 0.5 m drop does not land in time.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fail.toml");
    std::fs::write(
        &file,
        format!(
            "{}\n[sweep]\n\"solver.t_end\" = [0.05, 5.0]\n\"bridge.I\" = [0.066275, 6.6275e-6]\n\
             \"bump.height\" = {{ from = 0.5, to = 30.0, step = 0.5 }}\n",
            common::TBEAM
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let head = err.lines().find(|l| l.starts_with("failed ")).unwrap_or_else(|| panic!("{err}"));
    let total: u64 = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!(head.ends_with("scenario(s), 3 kind(s) of failure:"), "{head}");
    let lines: Vec<&str> = err.lines().filter(|l| l.contains(" × ")).collect();
    assert_eq!(lines.len(), 3, "{err}");
    // The lines add up to the total, and the total is every failed row.
    let counted: u64 = lines.iter().map(|l| l.split('×').next().unwrap().trim().parse::<u64>().unwrap()).sum();
    assert_eq!(counted, total);
    let rows = bumpsweep::io::summary::rows_bitwise(&out).unwrap();
    assert_eq!(rows.len(), 240);
    let failed_rows = rows.values().filter(|r| r[1] != "ok").count() as u64;
    assert_eq!(failed_rows, total);
    // The pitch failures are one line with their range, not one line per angle.
    let pitch: Vec<&&str> = lines.iter().filter(|l| l.contains("body pitch")).collect();
    assert_eq!(pitch.len(), 1, "{err}");
    assert!(pitch[0].contains("body pitch [") && pitch[0].contains(" … ") && pitch[0].contains("(bound 20°)"), "{err}");
    let distinct: std::collections::BTreeSet<&String> =
        rows.values().map(|r| &r[1]).filter(|s| s.contains("body pitch")).collect();
    assert!(distinct.len() > 10, "many numeric variants of one kind ({})", distinct.len());
    assert!(!err.contains("more kind"), "all kinds shown: {err}");
    // The report lists the same kinds.
    let html = dir.path().join("r.html");
    let o = Command::new(env!("CARGO_BIN_EXE_bumpsweep"))
        .args(["report", out.to_str().unwrap(), "--out", html.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(html).unwrap();
    let pitch_line = pitch[0].trim();
    assert_eq!(html.matches("body pitch").count(), 1, "one pitch line in the report");
    assert!(html.contains(pitch_line), "{pitch_line}");
}

#[test]
fn kinds_mask_numbers_and_say_what_is_left_out() {
    let mut f = Failures::default();
    for deg in ["-102.8", "-114.2", "−20.5"] {
        f.add(&format!("non-physical state at t = 0.012000 s: body pitch {deg}° (bound 20°)"));
    }
    f.add("tire of axle 1 left is 0.3100 m into the deck (bound 0.300 m, 10 × its static compression)");
    f.add("tire of axle 2 left is 0.5200 m into the deck (bound 0.300 m, 10 × its static compression)");
    // Dotted keys and words with digits are text, not numbers.
    f.add("`vehicle.axles.2.load`: 1e-5 N does not exceed f1");
    f.add("`vehicle.axles.3.load`: 2e-5 N does not exceed f1");
    assert_eq!((f.total(), f.kinds()), (7, 4));
    let (lines, more, in_more) = f.summary(10);
    assert_eq!((more, in_more), (0, 0));
    assert_eq!(lines[0], (3, "non-physical state at t = 0.012000 s: body pitch [-114.2 … −20.5]° (bound 20°)".into()));
    assert_eq!(
        lines[1],
        (2, "tire of axle [1 … 2] left is [0.3100 … 0.5200] m into the deck (bound 0.300 m, 10 × its static compression)".into())
    );
    assert!(lines.iter().any(|l| l.1 == "`vehicle.axles.2.load`: 1e-5 N does not exceed f1"), "{lines:?}");
    assert!(lines.iter().any(|l| l.1 == "`vehicle.axles.3.load`: 2e-5 N does not exceed f1"), "{lines:?}");
    // Thirteen kinds, ten shown: the rest is counted, not dropped silently.
    let mut f = Failures::default();
    for k in 0..13u64 {
        for _ in 0..=k {
            f.add(&format!("failure kind {} at h = {}.5 m", char::from(b'a' + k as u8), k));
        }
    }
    let (lines, more, in_more) = f.summary(10);
    assert_eq!(lines.len(), 10);
    assert_eq!(lines[0], (13, "failure kind m at h = 12.5 m".into()));
    assert_eq!((more, in_more), (3, 1 + 2 + 3));
    assert_eq!(f.total(), (1..=13).sum::<u64>());
}
