//! The roll-off release (`bump.release = "roll-off"`, docs/model.md#roll-off)
//! against oracles that do not come from the integrators' arc code: the
//! instant release delayed by the arc's impulse (v → ∞), the arc's
//! geometry (`t_e`), the Duhamel integral of the arc's forcing over an
//! independent eigendecomposition, the energy balance with the support's
//! work, the contact law on the arc, the single girder as the one-member
//! deck, and the second integrator.
//!
//! The support under the bumped tires is computed here from its
//! definition, `z(t) = h − R + √(R² − (v t)²)` on `[0, t_e]`, `t_e =
//! √(h (2R − h)) / v`, and its force on the degrees of freedom from the
//! tire law `F = kt δ + ct δ'`, `δ = b·u + z`.

mod common;
use bumpsweep::{Model, Response, Scenario, Summary};
use common::{rel, scenario, solve, solve_history, TBEAM};
use faer::{c64, Mat};
use std::path::Path;
use std::process::Command;

/// The 20 m five-girder T-beam deck (sweeps/tbeam-deck-20m.toml).
const DECK: &str = include_str!("../sweeps/tbeam-deck-20m.toml");

/// A three-axle truck with damped tires on the 13 m hinged-slab deck
/// (sweeps/slab13m-3axle-damped.toml without its `[sweep]` and `[limit]`).
fn damped() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| {
        let full = include_str!("../sweeps/slab13m-3axle-damped.toml");
        full[..full.find("\n[sweep]").expect("a [sweep] table")].to_string()
    })
}

/// The default wheel radius `bump.tire_radius`, m.
const R: f64 = 0.5;

/// `base` with the roll-off release at speed `v` (m/s) from an obstacle of
/// height `h` (m), then `extra` overrides.
fn roll(base: &str, h: f64, v: f64, extra: &[(&str, &str)]) -> Scenario {
    let (hs, vs) = (format!("{h}"), format!("{v}"));
    let mut keys: Vec<(&str, &str)> = vec![("bump.height", &hs), ("bump.release", "\"roll-off\""), ("bump.speed", &vs)];
    keys.extend_from_slice(extra);
    scenario(base, &keys)
}

/// End of the arc `t_e = √(h (2R − h)) / v`, s.
fn arc_end(h: f64, r: f64, v: f64) -> f64 {
    (h * (2.0 * r - h)).sqrt() / v
}

/// The support `(z, ż)` (m, m/s) under the bumped tires at `t` (s).
fn support(h: f64, r: f64, v: f64, t: f64) -> (f64, f64) {
    if t >= arc_end(h, r, v) {
        return (0.0, 0.0);
    }
    let x = v * t;
    let s = (r * r - x * x).sqrt();
    // R − s = x² / (R + s): no cancellation near t = 0.
    (h - x * x / (r + s), -v * x / s)
}

/// `Σ a_i b_i`.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `x^T A x` of a row-major `n × n` matrix.
fn quad(a: &[f64], x: &[f64]) -> f64 {
    let n = x.len();
    (0..n).map(|i| x[i] * dot(&a[i * n..(i + 1) * n], x)).sum()
}

/// The bumped tires' first times of leaving the support (the contact log's first lift-off of each).
fn first_leave(r: &Response, model: &Model) -> Vec<f64> {
    model.bumped.iter().filter_map(|&k| r.contact_log.iter().find(|e| e.tire == k && !e.landing).map(|e| e.t)).collect()
}

/// The instant release delayed by the arc's impulse: a tire of static
/// compression `d0` (m) under a support dropping as `h − z = R − √(R² −
/// (vt)²)` keeps the force `kt (d0 − (R − √(R² − (vt)²)))` (the axle moves
/// by ~ (F/m) t² ≈ 1e-8 m meanwhile, 1e-6 of `d0`) until it reaches zero at
/// `x₁ = v t₁ = √(2R d0 − d0²)`. Its impulse over the static force is the
/// delay `D = ∫₀^{t₁} F/F₀ dt`, in closed form with
/// `∫ √(R² − x²) dx = (x √(R² − x²) + R² asin(x/R)) / 2`.
fn impulse_delay(d0: f64, r: f64, v: f64) -> f64 {
    let x1 = (2.0 * r * d0 - d0 * d0).sqrt();
    let circle = 0.5 * (x1 * (r * r - x1 * x1).sqrt() + r * r * (x1 / r).asin());
    (x1 * (1.0 - r / d0) + circle / d0) / v
}

/// At `v = 1e4 m/s` the arc lasts 1.4–4.2e-5 s and the roll-off is the
/// instant release. Oracle: the instant release delayed by the arc's
/// impulse over the static tire force ([`impulse_delay`]). What is left
/// is the force's first moment about that delay: for the parabolic arc
/// `F₀ (1 − t²/t₁²)` it is `F₀ t₁² / 36`, an axle displacement of
/// `F₀ t₁² / (36 m) ≈ 1.3e-9 m` (F₀ = 251 kN, t₁ = 1.74e-5 s, m = 1600 kg)
/// in a fall of 0.2 m: peaks to ~1e-8 and the touchdown to ~1e-9 s
/// (1.3e-9 m at ~2 m/s). The tire force also kicks every girder mode by
/// `F₀ t₁² / (36 · mL/2) ≈ 2e-10` of modal coordinate, and the moment
/// weighs mode j by j²: the least moment (the girder's rebound at ~0.06 s,
/// its high modes still ringing) moves most. Measured: peak moment,
/// deflection and tire force within 1.6e-8 (3e-8 asserted), the least
/// moment within 9.5e-8 of the peak moment (2e-7), the touchdown within
/// 3.1e-10 s of the delayed instant one (girder; 3e-9 asserted; the deck's
/// two wheels have delays 1.3e-8 s apart and its shift lies between them).
#[test]
fn a_very_fast_roll_is_the_instant_release_delayed_by_its_impulse() {
    for (name, base) in [("girder", TBEAM), ("deck", DECK)] {
        for h in [0.02, 0.05, 0.23] {
            let hs = format!("{h}");
            let inst_sc = scenario(base, &[("bump.height", &hs), ("solver.t_end", "1.5")]);
            let (model, inst) = solve(&inst_sc);
            let (_, fast) = solve(&roll(base, h, 1e4, &[("solver.t_end", "1.5")]));
            // Each quantity relative to its scale (the least moment to the peak moment's).
            let mut worst = 0.0f64;
            let (pm, pd, pt) = (inst.peak_moment.value, inst.peak_deflection.value, inst.peak_tire_force.value);
            for (what, a, b, scale, tol) in [
                ("peak moment", fast.peak_moment.value, pm, pm, 3e-8),
                ("min moment", fast.min_moment.value, inst.min_moment.value, pm, 2e-7),
                ("peak deflection", fast.peak_deflection.value, pd, pd, 3e-8),
                ("peak tire force", fast.peak_tire_force.value, pt, pt, 3e-8),
            ] {
                let d = (a - b).abs() / scale.abs();
                worst = worst.max(d);
                assert!(d < tol, "{name} {h} m: {what} {a} vs instant {b}: {d:.1e} of its scale");
            }
            assert_eq!(fast.liftoffs, inst.liftoffs, "{name} {h} m: lift-offs");
            let t_e = arc_end(h, R, 1e4);
            let shift = fast.t_touchdown - inst.t_touchdown;
            let delays: Vec<f64> = model
                .bumped
                .iter()
                .map(|&k| impulse_delay(inst.stage1_tire_forces[k] / model.tires[k].stiffness, R, 1e4))
                .collect();
            eprintln!(
                "{name} h {h}: worst peak {worst:.1e}, touchdown {:.9e} vs instant {:.9e}: shift {shift:.6e}, delays {delays:?}, t_e {t_e:.3e}",
                fast.t_touchdown, inst.t_touchdown
            );
            if inst.t_touchdown == 0.0 {
                // The tire never leaves: touchdown at the arc's end.
                assert_eq!(fast.t_touchdown, t_e, "{name} {h} m");
            } else {
                assert!(shift.abs() < 2e-5, "{name} {h} m: touchdown moves {shift:e} s");
                let lo = delays.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = delays.iter().cloned().fold(0.0, f64::max);
                assert!(shift > lo - 3e-9 && shift < hi + 3e-9, "{name} {h} m: shift {shift:e} vs delays {delays:?}");
            }
        }
    }
}

/// Below the bumped tire's static compression (3.1 cm on the T-beam's rear
/// axle) a wheel rolling at 1 m/s rides the arc down to the deck: the arc's
/// acceleration `v² R² / (R − h)³ ≤ 2.3 m/s²` is far below what the
/// preloaded axle follows, so the tire keeps a positive force (every
/// history sample on the arc), switches no contact, and touches down when
/// the arc ends, at `t_e = √(h (2R − h)) / v` (0.14 s for 2 cm).
#[test]
fn below_the_static_compression_the_tire_rides_the_arc_down() {
    let (h, v) = (0.02, 1.0);
    let t_e = arc_end(h, R, v);
    for (name, base) in [("girder", TBEAM), ("deck", DECK)] {
        for method in ["\"exact\"", "\"rk4\""] {
            let sc = roll(base, h, v, &[("solver.t_end", "0.6"), ("solver.method", method), ("solver.dt", "1e-5")]);
            let (model, r) = solve_history(&sc);
            let s = Summary::new(&sc, &model, &r);
            assert_eq!(s.contact_switches, 0, "{name} {method}: {:?}", r.contact_log);
            assert!(r.contact_log.is_empty(), "{name} {method}");
            assert_eq!(s.t_touchdown_s, s.release_end_s, "{name} {method}");
            assert!((s.release_end_s - t_e).abs() <= 1e-15 * t_e, "{name} {method}: {} vs {t_e}", s.release_end_s);
            let hist = r.history.as_ref().unwrap();
            for &k in &model.bumped {
                let on_arc = hist.t.iter().zip(&hist.tire[k]).filter(|(t, _)| **t <= t_e);
                let least = on_arc.map(|(_, f)| *f).fold(f64::INFINITY, f64::min);
                assert!(least > 0.2 * r.stage1_tire_forces[k], "{name} {method}: tire {k} least force {least} N");
            }
        }
    }
}

/// On the arc the contact is unilateral whatever `solver.contact` says (an
/// edge cannot pull). Oracle: a fast roll where the tire leaves the arc
/// (23 cm at 5 m/s, 15 cm at 10 m/s): under the bilateral law the bumped
/// tires' force is never negative before `t_e`, they leave the arc at the
/// same instant as under the unilateral law (1e-12 s: the same segment
/// either way), and the law is in force after the landing (some tire is in
/// tension later, which the unilateral law forbids).
#[test]
fn on_the_arc_no_tire_pulls_even_under_the_bilateral_law() {
    for (name, base, h, v) in [("girder", TBEAM, 0.23, 5.0), ("deck", DECK, 0.15, 10.0)] {
        let t_e = arc_end(h, R, v);
        let keys = [("solver.t_end", "1.0"), ("solver.output_dt", "1e-4")];
        let bil = roll(base, h, v, &[keys[0], keys[1], ("solver.contact", "\"bilateral\"")]);
        let (model, r) = solve_history(&bil);
        let (_, uni) = solve(&roll(base, h, v, &keys));
        assert!(r.switches > 0, "{name}: the tire must leave the arc");
        let leave = first_leave(&r, &model);
        assert_eq!(leave.len(), model.bumped.len(), "{name}: every bumped tire leaves");
        for (a, b) in leave.iter().zip(first_leave(&uni, &model)) {
            assert!(*a < t_e && (a - b).abs() < 1e-12, "{name}: leaves at {a} s (unilateral {b} s, t_e {t_e} s)");
        }
        let hist = r.history.as_ref().unwrap();
        for &k in &model.bumped {
            let least =
                hist.t.iter().zip(&hist.tire[k]).filter(|(t, _)| **t < t_e).map(|(_, f)| *f).fold(0.0, f64::min);
            assert!(least >= 0.0, "{name}: tire {k} pulls on the arc: {least} N");
        }
        let tension = hist.tire.iter().flat_map(|c| c.iter()).cloned().fold(0.0, f64::min);
        assert!(tension < -1e3, "{name}: the bilateral law holds after the landing ({tension} N)");
    }
}

/// A deck of one member with a centred truck is the single girder (η = 1)
/// under the roll-off too (tests/space_model.rs does the instant release):
/// each of the two wheels of the bumped axle rides the same arc with half
/// the girder model's tire. Tolerance 1e-10: the two models' modal systems
/// differ by rounding (measured: within 1.2e-14 on every quantity).
#[test]
fn one_member_deck_rolls_off_as_the_single_girder() {
    let deck_keys = [
        ("deck", "{ method = \"harmonic\", girders = 1, girder = 1, connection = \"rigid\", overhang = 1.5, IT = 3.0e-3, G = 1.3e10, polar_mass = 300.0 }"),
        ("bump.lateral", "0.0"),
    ];
    let eta_keys = [("deck", "{ method = \"given\", eta = 1.0 }"), ("bump.lateral", "0.0")];
    for (h, v) in [(0.02, 1.0), (0.23, 3.0)] {
        for method in ["\"exact\"", "\"rk4\""] {
            let with = |keys: &[(&str, &str)]| {
                let mut all = keys.to_vec();
                all.extend([("solver.method", method), ("solver.t_end", "1.2")]);
                let sc = roll(TBEAM, h, v, &all);
                let (m, r) = solve(&sc);
                (Summary::new(&sc, &m, &r), r)
            };
            let (sa, a) = with(&deck_keys);
            let (sb, b) = with(&eta_keys);
            let case = format!("{h} m at {v} m/s, {method}");
            let worst = [
                rel(a.peak_moment.value, b.peak_moment.value),
                (a.min_moment.value - b.min_moment.value).abs() / b.peak_moment.value,
                rel(a.peak_deflection.value, b.peak_deflection.value),
                rel(a.peak_tire_force.value, 0.5 * b.peak_tire_force.value),
                (a.t_touchdown - b.t_touchdown).abs(),
                (sa.release_end_s - sb.release_end_s).abs(),
            ]
            .into_iter()
            .fold(0.0, f64::max);
            eprintln!("one member vs girder, {case}: worst {worst:.1e}");
            assert!(worst < 1e-10, "{case}: {sa:?}\n vs {sb:?}");
            assert_eq!(a.liftoffs, 2 * b.liftoffs, "{case}: a symmetric axle that lifts off counts 2");
            assert_eq!(a.switches, 2 * b.switches, "{case}: contact switches");
            assert!(a.peak_roll.value < 1e-12, "{case}: a symmetric truck never rolls");
        }
    }
}

/// `exact` (the arc as Taylor polynomials, closed-form response) against
/// `rk4` at dt = 1e-5 s, which evaluates the support at its stages. The
/// issue asks 1e-6; asserted 1e-9 of each quantity's scale. Measured
/// (`cargo test --release --test roll_off -- --nocapture`): the peak
/// moment within 2.2e-12, the worst quantity 3.4e-11 (the least moment, of
/// the peak moment); what is left is rk4's error (tests/agreement.rs: its
/// phase error ~ (ω dt)⁴ ω t in the highest modes). Every contact event
/// in the same order, within 1e-9 s. The cases: the tire rides the arc
/// (1 m/s), leaves it and lands on the deck (3, 5, 10 m/s), and the
/// five-girder deck, whose two wheels leave and land at instants up to
/// 4e-3 s apart, and a truck with damped tires riding the arc (7 cm at
/// 2 m/s) and leaving it (20 cm). (No landing back on the arc occurs with this truck: the
/// arc's downward acceleration only grows, and an axle that fell behind it
/// does not catch up — a scan of tire damping 0–1e5 N·s/m, 2–20 m/s and
/// R = 0.5–2 m at 15 cm found none.)
#[test]
fn exact_agrees_with_rk4_on_the_arc() {
    let cases = [
        ("girder", TBEAM, 0.23, 1.0),
        ("girder", TBEAM, 0.23, 3.0),
        ("girder", TBEAM, 0.05, 10.0),
        ("girder", TBEAM, 0.15, 5.0),
        ("deck", DECK, 0.23, 2.0),
        ("deck", DECK, 0.15, 5.0),
        // Damped tires: the arc's rate enters the force (`ct ż`), and the
        // step that ends at t_e must see the arc's slope, not the deck's.
        ("damped tires", damped(), 0.07, 2.0),
        ("damped tires", damped(), 0.20, 2.0),
    ];
    for (name, base, h, v) in cases {
        let run = |method: &str| {
            solve(&roll(base, h, v, &[("solver.method", method), ("solver.dt", "1e-5"), ("solver.t_end", "1.2")])).1
        };
        let (ex, rk) = (run("\"exact\""), run("\"rk4\""));
        let case = format!("{name} {h} m at {v} m/s");
        let pm = ex.peak_moment.value;
        let mut worst = (0.0f64, "");
        for (what, a, b, scale) in [
            ("peak moment", ex.peak_moment.value, rk.peak_moment.value, pm),
            ("min moment", ex.min_moment.value, rk.min_moment.value, pm),
            ("peak deflection", ex.peak_deflection.value, rk.peak_deflection.value, ex.peak_deflection.value),
            ("peak tire force", ex.peak_tire_force.value, rk.peak_tire_force.value, ex.peak_tire_force.value),
            ("decay max", ex.decay_moment_max.value, rk.decay_moment_max.value, pm),
            ("decay min", ex.decay_moment_min.value, rk.decay_moment_min.value, pm),
            ("touchdown", ex.t_touchdown, rk.t_touchdown, 1.0),
        ] {
            let d = (a - b).abs() / scale.abs();
            if d > worst.0 {
                worst = (d, what);
            }
            assert!(d < 1e-9, "{case}: {what}: exact {a} vs rk4 {b}, {d:.1e} of its scale");
        }
        assert_eq!(ex.switches, rk.switches, "{case}: contact switches");
        for (a, b) in ex.contact_log.iter().zip(&rk.contact_log) {
            assert!(a.tire == b.tire && a.landing == b.landing && (a.t - b.t).abs() < 1e-9, "{case}: {a:?} vs {b:?}");
        }
        eprintln!("exact vs rk4, {case}: switches {}, worst {:.1e} ({})", ex.switches, worst.0, worst.1);
    }
}

/// Writes `text` as `bad.toml` in `dir`.
fn write_scenario(dir: &Path, text: &str) -> std::path::PathBuf {
    let p = dir.join("bad.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The T-beam file with dotted keys set (TOML value text).
fn tbeam_with(keys: &[(&str, &str)]) -> String {
    let mut t: toml::Table = TBEAM.parse().unwrap();
    for (k, v) in keys {
        let val: toml::Table = format!("x = {v}").parse().unwrap();
        bumpsweep::scenario::set_dotted(&mut t, k, val["x"].clone()).unwrap();
    }
    toml::to_string(&t).unwrap()
}

/// Every misuse of the roll-off keys: `bumpsweep simulate FILE` exits
/// non-zero (no panic) with one message naming the file and the key.
#[test]
fn roll_off_input_errors_name_the_key_and_the_file() {
    let roll_off = ("bump.release", "\"roll-off\"");
    // The T-beam file has no bump.speed: the first case leaves it out.
    let cases: [(&str, Vec<(&str, &str)>); 7] = [
        ("bump.speed", vec![roll_off]),
        ("bump.speed", vec![roll_off, ("bump.speed", "0.0")]),
        ("bump.speed", vec![roll_off, ("bump.speed", "-2.0")]),
        ("bump.tire_radius", vec![roll_off, ("bump.speed", "1.0"), ("bump.tire_radius", "0.23")]),
        ("bump.tire_radius", vec![roll_off, ("bump.speed", "1.0"), ("bump.tire_radius", "0.1")]),
        ("bump.speed", vec![("bump.speed", "1.0")]),
        ("bump.release", vec![roll_off, ("bump.speed", "1.0"), ("bump.axles", "[1, 2]")]),
    ];
    for (key, keys) in cases {
        let dir = tempfile::tempdir().unwrap();
        let file = write_scenario(dir.path(), &tbeam_with(&keys));
        let out =
            Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(["simulate", file.to_str().unwrap()]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!out.status.success(), "{keys:?} must fail");
        assert_ne!(out.status.code(), Some(101), "panicked: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "one message: {err}");
        assert!(err.contains("bad.toml"), "names the file: {err}");
        assert!(err.contains(&format!("`{key}`")), "{keys:?}: names `{key}`: {err}");
    }
    // And the valid file runs.
    let dir = tempfile::tempdir().unwrap();
    let file = write_scenario(dir.path(), &tbeam_with(&[roll_off, ("bump.speed", "1.0")]));
    let out =
        Command::new(env!("CARGO_BIN_EXE_bumpsweep")).args(["simulate", file.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                // P_n(x) and P_n'(x) by the three-term recurrence.
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    (p0, p1) = (p1, p2);
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The state `[u; v]` at each of `times` (increasing, all ≤ t_e) of the
/// roll-off from Stage I with every tire on its support, by an independent
/// route: the dense first-order system `y' = A y + g + [0; M⁻¹ (e_z z(t) +
/// e_ż ż(t))]` from `Model::stiffness/damping/mass/force` and the tire law
/// (`e_z = −Σ kt b`, `e_ż = −Σ ct b` over the bumped tires), faer's full
/// eigendecomposition `A = U Λ U⁻¹` (balanced), and per mode the Duhamel
/// integral `c_j(t) = e^{λ_j t} c_j(0) + ∫₀ᵗ e^{λ_j (t−s)} (w_j z(s) + ẇ_j
/// ż(s)) ds` by 20-point Gauss–Legendre on panels with `|λ_j| · panel ≤
/// 1/2` (z is analytic within 0.28 s of [0, t_e]: the rule's error is far
/// below rounding).
fn duhamel(model: &Model, h: f64, v: f64, times: &[f64]) -> Vec<Vec<f64>> {
    let n = model.ndof;
    let mask = model.all_contact();
    let (k, c) = (model.stiffness(mask), model.damping(mask));
    let (mut ez, mut ezd) = (vec![0.0; n], vec![0.0; n]);
    for &t in &model.bumped {
        let b = model.tire_vector(t);
        for i in 0..n {
            ez[i] -= model.tires[t].stiffness * b[i];
            ezd[i] -= model.tires[t].damping * b[i];
        }
    }
    // Balanced: in the coordinates `D y` with `D = diag(√K_ii, √m_i)` the
    // entries are ~ω rather than ~ω², so the eigensolver's backward error
    // (~ε‖A‖) does not smear the slow modes' eigenvectors into the fast
    // modes' coordinates (unbalanced: 1e-9 of the response in the highest
    // modes' velocities).
    let d: Vec<f64> = (0..2 * n).map(|i| if i < n { k[i * n + i].sqrt() } else { model.mass[i - n].sqrt() }).collect();
    let a = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| {
        let aij = match (i < n, j < n) {
            (true, true) => 0.0,
            (true, false) => f64::from(j - n == i),
            (false, true) => -k[(i - n) * n + j] / model.mass[i - n],
            (false, false) => -c[(i - n) * n + j - n] / model.mass[i - n],
        };
        d[i] * aij / d[j]
    });
    let eig = a.eigen().expect("eigendecomposition");
    let (uu, lam) = (eig.U(), eig.S().column_vector());
    let ulu = uu.to_owned().partial_piv_lu();
    let modal = |e: &[f64]| -> Vec<c64> {
        let rhs = Mat::<c64>::from_fn(2 * n, 1, |i, _| {
            c64::new(if i < n { 0.0 } else { d[i] * e[i - n] / model.mass[i - n] }, 0.0)
        });
        let x = faer::linalg::solvers::Solve::solve(&ulu, rhs);
        (0..2 * n).map(|i| x[(i, 0)]).collect()
    };
    let (w, wd) = (modal(&ez), modal(&ezd));
    // Stage I (the obstacle's height h under the bumped tires: the load
    // f + h e_z) about the static state with the support on the deck (f).
    let f = model.force(0.0);
    let lu = Mat::<f64>::from_fn(n, n, |i, j| k[i * n + j]).partial_piv_lu();
    let u_p = faer::linalg::solvers::Solve::solve(&lu, Mat::<f64>::from_fn(n, 1, |i, _| f[i]));
    let du0 = faer::linalg::solvers::Solve::solve(&lu, Mat::<f64>::from_fn(n, 1, |i, _| h * ez[i]));
    let y0 = Mat::<c64>::from_fn(2 * n, 1, |i, _| c64::new(if i < n { d[i] * du0[(i, 0)] } else { 0.0 }, 0.0));
    let c0 = faer::linalg::solvers::Solve::solve(&ulu, y0);
    let mut cj: Vec<c64> = (0..2 * n).map(|j| c0[(j, 0)]).collect();
    let gl = gauss_legendre(20);
    let mut out = Vec::new();
    let mut t0 = 0.0;
    for &t1 in times {
        let dt = t1 - t0;
        for j in 0..2 * n {
            let l = lam[j];
            let panels = ((l.norm() * dt) * 2.0).ceil().max(1.0) as usize;
            let mut acc = c64::new(0.0, 0.0);
            for p in 0..panels {
                let (a0, a1) = (t0 + dt * p as f64 / panels as f64, t0 + dt * (p + 1) as f64 / panels as f64);
                for &(x, wt) in &gl {
                    let s = 0.5 * (a0 + a1) + 0.5 * (a1 - a0) * x;
                    let (z, zd) = support(h, R, v, s);
                    acc += (l * (t1 - s)).exp() * (w[j] * z + wd[j] * zd) * (0.5 * (a1 - a0) * wt);
                }
            }
            cj[j] = (l * dt).exp() * cj[j] + acc;
        }
        let y = (0..2 * n).map(|i| {
            let offset = if i < n { u_p[(i, 0)] } else { 0.0 };
            offset + (0..2 * n).map(|j| (uu[(i, j)] * cj[j]).re).sum::<f64>() / d[i]
        });
        out.push(y.collect());
        t0 = t1;
    }
    out
}

/// The arc phase against its Duhamel integral ([`duhamel`]): while every
/// tire rides its support (5 cm at 1 m/s on the girder: above the static
/// compression, where the instant release lifts the wheel, yet the rolling
/// one never leaves; 2 cm at 3 m/s on the deck), the exact integrator's
/// state at its history samples inside `(0, t_e)` in the energy norm
/// `√(vᵀMv + uᵀKu)`, relative to that of the motion about the final static
/// state, and the bumped tires' force against `kt (b·u + z) + ct (b·v + ż)`
/// from the oracle's state, relative to the Stage I force. The issue asks
/// ~1e-9; asserted 1e-11. Measured: state 2e-14 (girder) and 1e-13
/// (deck), force 1e-14.
#[test]
fn the_arc_phase_is_its_duhamel_integral() {
    for (name, base, h, v) in [("girder", TBEAM, 0.05, 1.0), ("deck", DECK, 0.02, 3.0)] {
        let t_e = arc_end(h, R, v);
        let (model, r) = solve_history(&roll(base, h, v, &[("solver.t_end", "0.4"), ("solver.output_dt", "2e-3")]));
        assert_eq!(r.switches, 0, "{name}: the tires must stay on the arc");
        let hist = r.history.as_ref().unwrap();
        let idx: Vec<usize> = (0..hist.t.len()).filter(|&i| hist.t[i] > 0.0 && hist.t[i] < t_e).collect();
        assert!(idx.len() >= 20, "{name}: {} samples on the arc", idx.len());
        let times: Vec<f64> = idx.iter().map(|&i| hist.t[i]).collect();
        let want = duhamel(&model, h, v, &times);
        let n = model.ndof;
        let k = model.stiffness(model.all_contact());
        let u_p = model.static_solution(model.all_contact(), 0.0).unwrap();
        let norm = |d: &[f64], u0: &[f64]| {
            let du: Vec<f64> = (0..n).map(|i| d[i] - u0[i]).collect();
            (quad(&k, &du) + (0..n).map(|i| model.mass[i] * d[n + i] * d[n + i]).sum::<f64>()).sqrt()
        };
        let scale = want.iter().map(|y| norm(y, &u_p)).fold(0.0, f64::max);
        let (mut worst_state, mut worst_force) = (0.0f64, 0.0f64);
        for (&i, y) in idx.iter().zip(&want) {
            let diff: Vec<f64> = (0..2 * n).map(|c| hist.state[i][c] - y[c]).collect();
            worst_state = worst_state.max(norm(&diff, &vec![0.0; n]) / scale);
            let (z, zd) = support(h, R, v, hist.t[i]);
            for &t in &model.bumped {
                let (b, tire) = (model.tire_vector(t), &model.tires[t]);
                let f = tire.stiffness * (dot(b, &y[..n]) + z) + tire.damping * (dot(b, &y[n..]) + zd);
                worst_force = worst_force.max((hist.tire[t][i] - f).abs() / r.stage1_tire_forces[t]);
            }
        }
        eprintln!(
            "{name}: Duhamel vs exact over {} samples: state {worst_state:.1e}, tire force {worst_force:.1e}",
            idx.len()
        );
        assert!(worst_state < 1e-11, "{name}: state {worst_state:e}");
        assert!(worst_force < 1e-11, "{name}: tire force {worst_force:e}");
    }
}

/// Energy balance with the work of the moving support. With `M ü + C ẋ +
/// K x = f − Σ_k F_k b_k` (the tires' forces `F_k = kt δ_k + ct δ̇_k`,
/// compression `δ_k = b_k·u + r_k`, `r_k = z(t)` under the bumped tires on
/// the arc and 0 otherwise; K and C without the tires) the energy
/// `E = ½ vᵀMv + ½ uᵀKu − fᵀu + Σ_{k in contact} ½ kt δ_k²` (kinetic,
/// bridge and suspension springs, gravity, tire springs) changes at the rate
/// `dE/dt = −vᵀCv − Σ ct δ̇_k² + Σ F_k ṙ_k`: the dampers dissipate, and the
/// support does the work `W = ∫ Σ F_k ż dt` on the bumped tires (negative:
/// the arc retreats under a compressed tire). So `E + D − W`, with
/// `D = ∫ (vᵀCv + Σ ct δ̇²) dt ≥ 0`, is constant; a contact switch of the
/// undamped tires happens at δ = 0 and leaves E continuous. Oracle: the
/// exact history's states every 1e-5 s, D and W by the trapezoidal rule
/// (W's integrand jumps to 0 at t_e: the last interval ends there, its
/// integrand extrapolated from the two samples before). Cases: 5 cm at
/// 1 m/s on the girder (the tire rides the arc to its end: W = −10.3 kJ),
/// 23 cm at 3 m/s on the girder and the deck (it leaves the arc at 0.095 s
/// and lands on the deck at 0.2 s: W = −9.8 kJ, D = 22 kJ). Tolerance 1e-7
/// of the energy moved, from the trapezoid's error, ~ (ω dt)²/12 = 6e-8 of
/// the damper power at the axle hop (13.7 Hz). Measured: 4e-10 (5 cm) and
/// 3.5e-9 (23 cm, girder and deck); with the support's work left out the
/// balance would miss by 30 % of the energy moved.
#[test]
fn energy_balances_with_the_work_of_the_support() {
    for (name, base, h, v) in [("girder", TBEAM, 0.05, 1.0), ("girder", TBEAM, 0.23, 3.0), ("deck", DECK, 0.23, 3.0)] {
        let t_e = arc_end(h, R, v);
        let (model, r) = solve_history(&roll(base, h, v, &[("solver.t_end", "0.6"), ("solver.output_dt", "1e-5")]));
        let hist = r.history.as_ref().unwrap();
        let n = model.ndof;
        let (k0, c0, f) = (model.stiffness(0), model.damping(0), model.force(0.0));
        // Energy, dissipated power and the support's power at sample i.
        let at = |i: usize| -> (f64, f64, f64) {
            let (u, vel) = hist.state[i].split_at(n);
            let t = hist.t[i];
            let (z, zd) = support(h, R, v, t);
            let mut e =
                0.5 * (0..n).map(|j| model.mass[j] * vel[j] * vel[j]).sum::<f64>() + 0.5 * quad(&k0, u) - dot(&f, u);
            let mut p = quad(&c0, vel);
            let mut w = 0.0;
            for (kk, tire) in model.tires.iter().enumerate() {
                let bumped = model.bumped.contains(&kk);
                let (rr, rd) = if bumped { (z, zd) } else { (0.0, 0.0) };
                let b = model.tire_vector(kk);
                let d = dot(b, u) + rr;
                if d > 0.0 {
                    e += 0.5 * tire.stiffness * d * d;
                    p += tire.damping * (dot(b, vel) + rd).powi(2);
                }
                if bumped {
                    w += hist.tire[kk][i] * zd;
                }
            }
            (e, p, w)
        };
        let (e0, p0, w0) = at(0);
        let (mut d, mut work, mut prev) = (0.0, 0.0, (p0, w0));
        let (mut worst, mut moved) = (0.0f64, 0.0f64);
        let mut wp = (0.0, w0); // the support's power at the sample before the previous one
        for i in 1..hist.t.len() {
            let (e, p, w) = at(i);
            let (ta, tb) = (hist.t[i - 1], hist.t[i]);
            d += 0.5 * (tb - ta) * (prev.0 + p);
            if tb <= t_e {
                work += 0.5 * (tb - ta) * (prev.1 + w);
            } else if ta < t_e {
                // Up to t_e only, the integrand's left limit extrapolated.
                let slope = (prev.1 - wp.1) / (ta - wp.0);
                let we = prev.1 + slope * (t_e - ta);
                work += 0.5 * (t_e - ta) * (prev.1 + we);
            }
            wp = (ta, prev.1);
            prev = (p, w);
            let balance = e + d - work - e0;
            worst = worst.max(balance.abs());
            moved = moved.max((e - e0).abs()).max(d).max(work.abs());
        }
        eprintln!(
            "{name} {h} m at {v} m/s: energy moved {moved:.1} J, support's work {work:.2} J, dissipated {d:.2} J, balance within {worst:.2e} J = {:.1e}",
            worst / moved
        );
        assert!(work < 0.0, "{name}: the retreating support takes energy out ({work} J)");
        assert!(worst < 1e-7 * moved, "{name}: the balance drifts by {worst:e} J of {moved} J");
    }
}
