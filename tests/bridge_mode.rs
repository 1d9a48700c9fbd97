//! The bridge-mode signal (docs/model.md#bridge-mode) against an
//! independent computation: the simulated moment history after touchdown,
//! fitted by least squares onto the modes of the contact set after
//! touchdown, those modes from faer's full eigendecomposition of the
//! physical first-order matrix `[0 I; −M⁻¹K −M⁻¹C]` (not the balanced,
//! mass-normalised matrices nor the eigensolvers of src/solver/lti.rs). The
//! bilateral contact law keeps every tire down after touchdown, so the
//! record is one contact set's free response and the fit is exact up to
//! rounding. Then: the space model per member, continuity in the obstacle
//! height across the lift-off onset, and `exact` against `rk4`.

mod common;

use bumpsweep::model::Model;
use bumpsweep::Response;
use common::{scenario, solve, solve_history, TBEAM};
use faer::linalg::solvers::SolveLstsq;
use faer::{c64, Mat};

/// The T-beam's space model (sweeps/tbeam-deck-20m.toml).
const TBEAM_DECK: &str = include_str!("../sweeps/tbeam-deck-20m.toml");

/// Eigenvalues (Im ≥ 0) of the all-tires-down configuration of `model` and,
/// of each, the kinetic-energy share of the bridge's modal coordinates.
fn independent_modes(model: &Model) -> Vec<(c64, f64)> {
    let n = model.ndof;
    let mask = model.all_contact();
    let (k, c) = (model.stiffness(mask), model.damping(mask));
    let a = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => 0.0,
        (true, false) => f64::from(j - n == i),
        (false, true) => -k[(i - n) * n + j] / model.mass[i - n],
        (false, false) => -c[(i - n) * n + j - n] / model.mass[i - n],
    });
    let eig = a.eigen().expect("eigendecomposition");
    let (u, s) = (eig.U(), eig.S());
    let mut out = Vec::new();
    for j in 0..2 * n {
        let l = s.column_vector()[j];
        if l.im < -1e-9 * l.norm() {
            continue;
        }
        // Velocities are the lower half; kinetic energy m_i |v_i|².
        let ke = |range: std::ops::Range<usize>| range.map(|i| model.mass[i] * u[(n + i, j)].norm_sqr()).sum::<f64>();
        out.push((l, ke(0..model.n_modes) / ke(0..n)));
    }
    out
}

/// The bridge pair by the documented rule: the lowest-frequency
/// oscillatory pair whose kinetic-energy share in the bridge is ≥ 0.5.
fn bridge_pair(modes: &[(c64, f64)]) -> usize {
    (0..modes.len())
        .filter(|&j| modes[j].0.im > 1e-9 * modes[j].0.norm() && modes[j].1 >= 0.5)
        .min_by(|&a, &b| modes[a].0.im.total_cmp(&modes[b].0.im))
        .expect("a bridge pair")
}

/// Least-squares fit of `y(τ) = Re Σ_j c_j e^{λ_j τ}` (one complex c_j per
/// oscillatory pair, one real per real eigenvalue) to samples `(τ_i, y_i)`:
/// |c_j| per mode, and the largest residual over the samples.
fn fit(modes: &[(c64, f64)], tau: &[f64], y: &[f64]) -> (Vec<f64>, f64) {
    // Columns: (mode, real part or minus imaginary part).
    let mut cols: Vec<(usize, bool)> = Vec::new();
    for (j, (l, _)) in modes.iter().enumerate() {
        cols.push((j, true));
        if l.im > 1e-9 * l.norm() {
            cols.push((j, false));
        }
    }
    let basis = |i: usize, (j, re): (usize, bool)| {
        let e = (modes[j].0 * tau[i]).exp();
        if re {
            e.re
        } else {
            -e.im
        }
    };
    let a = Mat::<f64>::from_fn(tau.len(), cols.len(), |i, c| basis(i, cols[c]));
    let b = Mat::<f64>::from_fn(tau.len(), 1, |i, _| y[i]);
    let x = a.col_piv_qr().solve_lstsq(&b);
    let mut amp = vec![0.0f64; modes.len()];
    for (c, &(j, _)) in cols.iter().enumerate() {
        amp[j] = amp[j].hypot(x[(c, 0)]);
    }
    let resid = (0..tau.len())
        .map(|i| (y[i] - (0..cols.len()).map(|c| basis(i, cols[c]) * x[(c, 0)]).sum::<f64>()).abs())
        .fold(0.0, f64::max);
    (amp, resid)
}

/// The fitted bridge-pair moment amplitude of probed member rank `m`, its
/// frequency (Hz), and the fit's largest residual over the record's scale.
fn fitted(model: &Model, r: &Response, m: usize) -> (f64, f64, f64) {
    let h = r.history.as_ref().expect("history");
    let series = if m == 0 { &h.moment } else { &h.member_moment[m] };
    let eq = r.members[m].static_moment;
    let (mut tau, mut y) = (Vec::new(), Vec::new());
    for (i, &t) in h.t.iter().enumerate() {
        if h.stage[i] == 3 && t >= r.t_touchdown {
            tau.push(t - r.t_touchdown);
            y.push(series[i] - eq);
        }
    }
    assert!(tau.len() > 1000, "a dense record: {} samples", tau.len());
    let modes = independent_modes(model);
    let j = bridge_pair(&modes);
    let (amp, resid) = fit(&modes, &tau, &y);
    let scale = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    (amp[j], modes[j].0.im / (2.0 * std::f64::consts::PI), resid / scale)
}

/// The fit recovers the amplitude to the rounding of the record (the
/// samples are the closed form's, ~1e-13 relative) amplified by the
/// conditioning of the exponential basis over the record (the high girder
/// modes are nearly collinear over a 0.2 ms sampling): measured 5e-11 to
/// 5e-10. 1e-8 is that with a margin, and far below the amplitude's own
/// change over a millimetre of obstacle height (~1e-2).
const FIT_TOL: f64 = 1e-8;

fn bilateral(base: &str, h: f64, extra: &[(&str, &str)]) -> bumpsweep::scenario::Scenario {
    let h = h.to_string();
    let mut o: Vec<(&str, &str)> = vec![
        ("bump.height", &h),
        ("solver.contact", "\"bilateral\""),
        ("solver.output_dt", "2e-4"),
        ("solver.t_end", "1.2"),
    ];
    o.extend_from_slice(extra);
    scenario(base, &o)
}

#[test]
fn single_girder_amplitude_matches_a_fit_of_the_moment_history() {
    // Above the rear tire's static compression (3.1 cm: the wheel leaves)
    // and below it (the instant unloading: Stage III from t = 0).
    for h in [0.08, 0.02] {
        let sc = bilateral(TBEAM, h, &[]);
        let (model, r) = solve_history(&sc);
        let (a_fit, f_fit, resid) = fitted(&model, &r, 0);
        let a = r.members[0].bridge_mode_moment;
        println!(
            "h = {h}: t_III = {:.5} s, A_M = {a:.6e} N·m, fit {a_fit:.6e} (rel {:.1e}), {:.4} Hz vs fit {f_fit:.4} Hz, residual {resid:.1e}",
            r.t_touchdown,
            (a - a_fit).abs() / a_fit,
            r.bridge_mode_hz
        );
        assert!(resid < 1e-6, "the record is one contact set's free response: residual {resid:.1e}");
        assert!((a - a_fit).abs() <= FIT_TOL * a_fit, "h = {h}: {a} vs fit {a_fit}");
        assert!((r.bridge_mode_hz - f_fit).abs() <= 1e-9 * f_fit, "{} vs {f_fit}", r.bridge_mode_hz);
        if h < 0.03 {
            assert_eq!(r.t_touchdown, 0.0, "below the static compression Stage III begins at t = 0+");
        }
    }
}

/// Under the roll-off release Stage III begins at the arc's end (the tire
/// rode the arc down at 1 m/s: `t_touchdown_s = release_end_s`) or at the
/// landing after it (5 m/s from 15 cm: the wheel leaves the arc): from there
/// on the record is again one contact set's free response, and the column
/// is the fit's amplitude of its bridge pair.
#[test]
fn roll_off_amplitude_matches_a_fit_after_the_arc() {
    for (h, v) in [(0.08, "1.0"), (0.15, "5.0")] {
        let sc = bilateral(TBEAM, h, &[("bump.release", "\"roll-off\""), ("bump.speed", v)]);
        let (model, r) = solve_history(&sc);
        let t_e = match sc.bump.release {
            bumpsweep::scenario::Release::RollOff(law) => law.end(h),
            _ => unreachable!(),
        };
        let (a_fit, f_fit, resid) = fitted(&model, &r, 0);
        let a = r.members[0].bridge_mode_moment;
        println!(
            "roll-off h = {h}, v = {v}: t_e = {t_e:.5} s, t_III = {:.5} s, A_M = {a:.6e}, fit {a_fit:.6e} (rel {:.1e}), residual {resid:.1e}",
            r.t_touchdown,
            (a - a_fit).abs() / a_fit
        );
        assert!(r.t_touchdown >= t_e, "touchdown {} before the arc's end {t_e}", r.t_touchdown);
        assert!(resid < 1e-6, "one contact set's free response after touchdown: residual {resid:.1e}");
        assert!((a - a_fit).abs() <= FIT_TOL * a_fit, "h = {h}, v = {v}: {a} vs fit {a_fit}");
        assert!((r.bridge_mode_hz - f_fit).abs() <= 1e-9 * f_fit);
    }
}

#[test]
fn space_model_amplitude_per_member_matches_the_fit() {
    let sc = bilateral(TBEAM_DECK, 0.06, &[("solver.t_end", "0.8")]);
    let (model, r) = solve_history(&sc);
    assert!(model.n_members() > 1);
    for m in 0..model.n_members() {
        let (a_fit, _, resid) = fitted(&model, &r, m);
        let a = r.members[m].bridge_mode_moment;
        println!(
            "member rank {m}: A_M = {a:.6e}, fit {a_fit:.6e} (rel {:.1e}), residual {resid:.1e}",
            (a - a_fit).abs() / a_fit
        );
        assert!(resid < 1e-6, "residual {resid:.1e}");
        assert!((a - a_fit).abs() <= FIT_TOL * a_fit, "member rank {m}: {a} vs fit {a_fit}");
    }
}

/// The signal at height `h` (m) of the unilateral T-beam: bridge-mode and
/// decay strain amplitudes and the lift-off count.
fn signals(h: f64) -> (f64, f64, u32) {
    let hs = h.to_string();
    let (model, r) = solve(&scenario(TBEAM, &[("bump.height", &hs), ("solver.t_end", "3.0")]));
    let k = model.bridge.strain_factor(0).expect("y_bottom");
    (r.members[0].bridge_mode_moment * k, r.decay_amplitude() * k, r.liftoffs)
}

#[test]
fn bridge_mode_signal_is_continuous_across_the_liftoff_onset() {
    // The onset: the least height with a lift-off after touchdown.
    let (mut lo, mut hi) = (0.05, 0.2);
    assert_eq!(signals(lo).2, 0);
    assert!(signals(hi).2 > 0);
    while hi - lo > 1e-6 {
        let m = 0.5 * (lo + hi);
        if signals(m).2 > 0 {
            hi = m;
        } else {
            lo = m;
        }
    }
    let d = 2e-4;
    let at = |h: f64| signals(h);
    let (below, above) = (at(lo), at(hi));
    let (far_below, far_above) = (at(lo - d), at(hi + d));
    println!(
        "onset in ({lo:.6}, {hi:.6}) m: bridge-mode {:.4e} → {:.4e} µε-units, decay {:.4e} → {:.4e}",
        below.0, above.0, below.1, above.1
    );
    // The touchdown state does not know of a lift-off after it: the signal
    // is one smooth function of h through the onset, so its step across
    // the onset's 1e-6 m is the slope's share of it (the slope from the
    // neighbouring 0.2 mm).
    let slope = (far_above.0 - far_below.0) / (hi + d - (lo - d));
    let step = above.0 - below.0;
    assert!(
        (step - slope * (hi - lo)).abs() <= 1e-9 * below.0,
        "bridge-mode signal steps by {step:.3e} across the onset (slope × width = {:.3e})",
        slope * (hi - lo)
    );
    let decay_step = (above.1 - below.1).abs() / below.1;
    println!("decay_strain_amplitude changes by {:.2} % across the onset", 100.0 * decay_step);
}

#[test]
fn exact_and_rk4_give_the_same_columns() {
    for (base, h) in [(TBEAM, 0.08), (TBEAM, 0.02), (TBEAM_DECK, 0.06)] {
        let hs = h.to_string();
        let o = [("bump.height", hs.as_str()), ("solver.t_end", "0.4")];
        let (_, ex) = solve(&scenario(base, &o));
        let rk: Vec<(&str, &str)> =
            o.iter().copied().chain([("solver.method", "\"rk4\""), ("solver.dt", "1e-5")]).collect();
        let (_, rk) = solve(&scenario(base, &rk));
        assert_eq!(ex.bridge_mode_hz, rk.bridge_mode_hz, "the same contact set's modes");
        for (a, b) in ex.members.iter().zip(&rk.members) {
            let rel = (a.bridge_mode_moment - b.bridge_mode_moment).abs() / a.bridge_mode_moment;
            let rel_acc = (a.bridge_mode_accel - b.bridge_mode_accel).abs() / a.bridge_mode_accel;
            println!(
                "h = {h}, member {}: moment rel {rel:.1e}, accel rel {rel_acc:.1e} (touchdown {} vs {} s, peak moment {} vs {})",
                a.member + 1,
                ex.t_touchdown,
                rk.t_touchdown,
                a.peak_moment.value,
                b.peak_moment.value
            );
            // rk4's touchdown state carries its step and event-location
            // errors over Stage II (a few hundredths of a second at dt =
            // 1e-5 s): measured ≤ 5e-14 relative; 1e-9 allows for them.
            assert!(rel < 1e-9 && rel_acc < 1e-9, "h = {h}: {} vs {}", a.bridge_mode_moment, b.bridge_mode_moment);
        }
    }
}

// ---- the limit rule, through the binary ----

use std::path::Path;
use std::process::{Command, Output};

fn bs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(args).output().unwrap()
}

/// The T-beam as a one-configuration limit sweep with `limit` text appended.
fn tbeam_limit(limit: &str) -> String {
    format!("{TBEAM}\n[sweep]\n\"bump.height\" = [0.05]\n[limit]\nbracket = [0.0, 0.3]\ntolerance = 1e-4\n{limit}")
}

/// Runs `limit` on `text` in `dir`: its limits.parquet row (as JSON-like
/// pairs by pyarrow-free reading), stdout and stderr.
fn run_limit(dir: &Path, name: &str, text: &str) -> (arrow_array::RecordBatch, String, String) {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join(name);
    let o = bs(&["limit", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let (so, se) = (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned());
    assert!(o.status.success(), "{so}\n{se}");
    let f = std::fs::File::open(out.join("limits.parquet")).unwrap();
    let mut r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap();
    (r.next().unwrap().unwrap(), so, se)
}

fn f64_of(b: &arrow_array::RecordBatch, c: &str) -> Option<f64> {
    use arrow_array::Array;
    let a = b.column_by_name(c).unwrap().as_any().downcast_ref::<arrow_array::Float64Array>().unwrap();
    a.is_valid(0).then(|| a.value(0))
}

fn str_of(b: &arrow_array::RecordBatch, c: &str) -> String {
    let a = b.column_by_name(c).unwrap().as_any().downcast_ref::<arrow_array::StringArray>().unwrap();
    a.value(0).to_string()
}

/// `simulate --json` of the sweep's scenario at height `h`.
fn simulate_at(dir: &Path, text: &str, h: f64) -> serde_json::Value {
    let mut t: toml::Table = text.parse().unwrap();
    t.remove("sweep");
    t.remove("limit");
    t["bump"].as_table_mut().unwrap().insert("height".into(), toml::Value::Float(h));
    let p = dir.join(format!("at-{h}.toml"));
    std::fs::write(&p, toml::to_string(&t).unwrap()).unwrap();
    let o = bs(&["simulate", p.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    serde_json::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap()
}

#[test]
fn the_default_rule_judges_the_bridge_mode_signal_and_decay_keeps_the_older_one() {
    let dir = tempfile::tempdir().unwrap();
    let (d, dout, _) = run_limit(dir.path(), "bm", &tbeam_limit("min_signal = { strain = 20.0e-6 }\n"));
    let (o, oout, _) =
        run_limit(dir.path(), "decay", &tbeam_limit("min_signal = { strain = 20.0e-6 }\nsignal = \"decay\"\n"));
    assert_eq!(str_of(&d, "signal_rule"), "bridge-mode");
    assert_eq!(str_of(&o, "signal_rule"), "decay");
    assert!(dout.contains("bridge-mode signal (signal = \"bridge-mode\", the default)"), "{dout}");
    assert!(oout.contains("free-decay signal (signal = \"decay\")"), "{oout}");
    // Each rule's useful height is where its own column crosses 20 µε, by separate solves.
    for (b, col) in [(&d, "bridge_mode_strain_amplitude"), (&o, "decay_strain_amplitude")] {
        let hu = f64_of(b, "min_useful_height_m").expect("useful height");
        let at = simulate_at(dir.path(), &tbeam_limit(""), hu)[col].as_f64().unwrap();
        let below = simulate_at(dir.path(), &tbeam_limit(""), hu - 1e-4)[col].as_f64().unwrap();
        assert!(at >= 20e-6 && below < 20e-6, "{col}: {below} at {} m, {at} at {hu} m", hu - 1e-4);
    }
    // The bridge-mode signal is the smaller part of the excursion: a higher obstacle.
    assert!(f64_of(&d, "min_useful_height_m") > f64_of(&o, "min_useful_height_m"));
    // The limit itself does not depend on the signal rule.
    assert_eq!(f64_of(&d, "limit_height_m"), f64_of(&o, "limit_height_m"));
    // A signal rule that does not exist is refused, naming the key and the file.
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, tbeam_limit("signal = \"peak\"\n")).unwrap();
    let o = bs(&["limit", f.to_str().unwrap(), "--out", dir.path().join("bad").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("limit.signal") && e.contains("bad.toml") && e.contains("decay"), "{e}");
}

#[test]
fn a_height_within_the_tires_static_compression_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    // 20 µε: useful and recommended heights of a centimetre or two, below
    // the rear tire's 3.1 cm static compression.
    let text = tbeam_limit("min_signal = { strain = 20.0e-6 }\n");
    let (low, _, err) = run_limit(dir.path(), "low", &text);
    let (hu, hr) = (f64_of(&low, "min_useful_height_m").unwrap(), f64_of(&low, "recommended_height_m").unwrap());
    // By separate solves: at both heights the wheel never leaves the deck.
    for h in [hu, hr] {
        assert_eq!(simulate_at(dir.path(), &text, h)["t_touchdown_s"].as_f64(), Some(0.0), "at {h} m");
    }
    let status = str_of(&low, "status");
    assert!(
        status.contains("instant release: the minimum useful height") && status.contains("and the recommended height"),
        "{status}"
    );
    assert!(err.contains("warning:") && err.contains("bump.release = \"roll-off\""), "{err}");
    // 80 µε: the useful height is above the compression; the wheel leaves: no warning.
    let text = tbeam_limit("min_signal = { strain = 80.0e-6 }\n");
    let (high, _, err) = run_limit(dir.path(), "high", &text);
    let hu = f64_of(&high, "min_useful_height_m").unwrap();
    assert!(simulate_at(dir.path(), &text, hu)["t_touchdown_s"].as_f64().unwrap() > 0.0);
    assert!(!str_of(&high, "status").contains("instant release"), "{}", str_of(&high, "status"));
    assert!(!err.contains("instant release"), "{err}");
}

#[test]
fn the_pair_weights_are_the_closed_forms_weights() {
    use bumpsweep::solver::lti::{ModalSystem, Segment};
    for base in [TBEAM, TBEAM_DECK] {
        let model = Model::build(&scenario(base, &[])).unwrap();
        let sys = ModalSystem::new(&model, model.all_contact()).unwrap();
        let n = model.ndof;
        let u: Vec<f64> = (0..n).map(|i| 1e-3 * (0.7 * i as f64).sin()).collect();
        let v: Vec<f64> = (0..n).map(|i| 1e-2 * (1.3 * i as f64).cos()).collect();
        let mut seg = Segment::default();
        sys.start(&u, &v, &mut seg);
        let qs: Vec<usize> = (0..model.n_outputs()).collect();
        for j in 0..sys.half() {
            let w = sys.pair_weights(&u, &v, j, &qs);
            for (q, wq) in w.iter().enumerate() {
                let s = seg.w[q * seg.h + j];
                assert!((wq - s).norm() <= 1e-14 * s.norm() + 1e-300, "mode {j}, output {q}: {wq} vs {s}");
            }
        }
    }
}

#[test]
fn bridge_mode_signal_is_continuous_where_the_wheel_starts_to_leave_the_deck() {
    // Below the rear tire's static compression Stage III begins at t = 0+
    // in the Stage I state; just above it the wheel flies for nanoseconds
    // and lands in nearly the same state. The signal must not notice.
    let at = |h: f64| {
        let hs = h.to_string();
        let (model, r) = solve(&scenario(TBEAM, &[("bump.height", &hs), ("solver.t_end", "1.0")]));
        (r.t_touchdown, r.members[0].bridge_mode_moment * model.bridge.strain_factor(0).unwrap())
    };
    let (mut lo, mut hi) = (0.02, 0.05);
    assert_eq!(at(lo).0, 0.0);
    assert!(at(hi).0 > 0.0);
    for _ in 0..45 {
        let m = 0.5 * (lo + hi);
        if at(m).0 == 0.0 {
            lo = m;
        } else {
            hi = m;
        }
    }
    let ((_, a), (t, b)) = (at(lo), at(hi));
    println!("compression at {lo:.9} m: {a:.9e} (stays) vs {b:.9e} (flies {t:.1e} s), rel {:.1e}", (a - b).abs() / a);
    // Measured 3e-9 to 3e-8 (flights of 1e-9 to 1e-8 s): the located landing, not a jump of the model.
    assert!((a - b).abs() <= 1e-6 * a, "{a} vs {b}");
}
