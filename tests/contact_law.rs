//! The corrected contact law of docs/model.md: a damped tire that
//! leaves the deck while still compressed lands again when its force law
//! `kt δ + ct δ'` turns positive, without its penetration going negative.
//!
//! Oracle: a rigid vehicle (suspension 1e6 × stiffer than the tires,
//! about critically damped against the axle) on a
//! rigid girder (first frequency ~160 kHz; its undamped ringing after
//! the damped tire's force jump at landing shifts the lift-off by ~1e-7 s) is one mass M on one Kelvin–Voigt
//! tire (2 kt, 2 ct). Dropped from the obstacle it falls freely, lands,
//! follows the closed-form damped oscillator until its force reaches zero
//! on the rebound, flies on a parabola and regrips at the closed-form time
//! `s* = -2 (K v0 + C g) / (K g)`. None of it is computed by the solver.

mod common;
use bumpsweep::solver::contact::ContactEvent;
use common::*;

const G: f64 = 9.80665;

/// The rigid vehicle's vertical stiffness, 2 kt. The 1e12 N/m suspensions in
/// series with the tires soften it by kt / ks = 1e-6 and delay the force by
/// ~ct / ks = 2e-8 s: a few 1e-8 s on the times compared below.
const K_TIRES: f64 = 2.0e6;

/// Both axles of a symmetric, nearly rigid vehicle on the obstacle.
const RIGID_DROP: &str = r#"
[bridge]
span = 10.0
EI = 1.0e17
mass_per_length = 1000.0
damping_ratio = 0.0
modes = 1

[deck]
method = "given"
eta = 1.0

[vehicle]
body_mass = 2800.0
pitch_inertia = 4000.0
[[vehicle.axles]]
offset = 1.0
mass = 100.0
suspension_stiffness = 1.0e12
suspension_damping = 1.0e7
tire_stiffness = 1.0e6
tire_damping = 2.0e4
[[vehicle.axles]]
offset = -1.0
mass = 100.0
suspension_stiffness = 1.0e12
suspension_damping = 1.0e7
tire_stiffness = 1.0e6
tire_damping = 2.0e4

[bump]
height = 0.1
axles = [1, 2]
x = 6.0

[solver]
t_end = 0.6
"#;

/// The 1-DOF oracle: (landing, lift-off, regrip) times and the least
/// penetration in flight, for mass `m`, stiffness `k`, damping `c`, drop `h`.
fn one_dof(m: f64, k: f64, c: f64, h: f64) -> (f64, f64, f64, f64) {
    let ds = m * G / k;
    let fall = h - ds;
    let v = (2.0 * G * fall).sqrt();
    let t_land = (2.0 * fall / G).sqrt();
    let wn = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let (a, b) = (-ds, (v - zeta * wn * ds) / wd);
    let state = |t: f64| {
        let e = (-zeta * wn * t).exp();
        let (s, co) = (wd * t).sin_cos();
        let d = ds + e * (a * co + b * s);
        let dv = e * ((-zeta * wn * a + wd * b) * co + (-zeta * wn * b - wd * a) * s);
        (d, dv)
    };
    let force = |t: f64| {
        let (d, dv) = state(t);
        k * d + c * dv
    };
    // First downward zero of the force after it has risen: scan, then bisect.
    let dt = 1e-5;
    let mut t = dt;
    while force(t + dt) > 0.0 {
        t += dt;
        assert!(t < 1.0, "oracle: the tire never leaves");
    }
    let (mut lo, mut hi) = (t, t + dt);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if force(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let tau = 0.5 * (lo + hi);
    let (d0, v0) = state(tau);
    let s_star = -2.0 * (k * v0 + c * G) / (k * G);
    let d_min = d0 - v0 * v0 / (2.0 * G);
    (t_land, t_land + tau, t_land + tau + s_star, d_min)
}

fn times(log: &[ContactEvent], landing: bool) -> Vec<f64> {
    log.iter().filter(|e| e.landing == landing).map(|e| e.t).collect()
}

#[test]
fn compressed_tire_regrips_at_the_closed_form_time() {
    let (t_land, t_off, t_regrip, d_min) = one_dof(3000.0, K_TIRES, 4.0e4, 0.1);
    // The case is the one the old law got wrong: it leaves compressed, and
    // its penetration stays positive in flight (0.87 mm at its least).
    assert!(d_min > 5e-4, "oracle case must stay compressed in flight: {d_min}");
    for method in ["\"exact\"", "\"rk4\""] {
        let sc = scenario(RIGID_DROP, &[("solver.method", method), ("solver.dt", "1e-6")]);
        let (_, r) = solve(&sc);
        let lands = times(&r.contact_log, true);
        let offs = times(&r.contact_log, false);
        assert!(lands.len() >= 4 && offs.len() >= 2, "{method}: log {:?}", r.contact_log);
        for (what, got, want) in [
            ("landing, axle 1", lands[0], t_land),
            ("landing, axle 2", lands[1], t_land),
            ("lift-off, axle 1", offs[0], t_off),
            ("lift-off, axle 2", offs[1], t_off),
            ("regrip, axle 1", lands[2], t_regrip),
            ("regrip, axle 2", lands[3], t_regrip),
        ] {
            // The vehicle and girder are rigid to ~1e-6 of the tire compliance; rk4
            // locates its events to ~1e-8 s at dt = 1e-6 s.
            assert!((got - want).abs() < 5e-7, "{method}: {what}: {got} s vs closed form {want} s");
            eprintln!("{method:>7} {what:<17} {got:.9} s, closed form {want:.9} s, error {:.1e} s", got - want);
        }
        assert_eq!(r.liftoffs as usize, offs.len(), "{method}");
        // It comes back to rest on the deck: final static tire forces carry the vehicle.
        let total: f64 = r.static_tire_forces.iter().sum();
        assert!(rel(total, 3000.0 * G) < 1e-9);
    }
}

#[test]
fn undamped_tire_needs_negative_penetration_and_gets_it() {
    // Without tire damping the force and penetration vanish together: the
    // flight is the classic bouncing ball, landing again at δ = 0 after
    // 2 |v0| / g, with |v0| the rebound speed at δ = 0.
    let sc = scenario(
        RIGID_DROP,
        &[
            ("vehicle.axles.1.tire_damping", "0.0"),
            ("vehicle.axles.2.tire_damping", "0.0"),
            ("bump.height", "0.2"),
            ("solver.t_end", "1.0"),
        ],
    );
    let (_, r) = solve(&sc);
    let lands = times(&r.contact_log, true);
    let offs = times(&r.contact_log, false);
    let (m, k) = (3000.0, K_TIRES);
    let ds = m * G / k;
    let v = (2.0 * G * (0.2 - ds)).sqrt();
    let t_land = (2.0 * (0.2 - ds) / G).sqrt();
    // Contact: δ = ds + A sin(ωt − φ) with sin φ = ds / A, back at δ = 0 at
    // ωt = π + 2φ with speed −v (energy), then a flight of 2 v / g.
    let w = (k / m).sqrt();
    let amp = (ds * ds + (v / w).powi(2)).sqrt();
    let t_contact = (std::f64::consts::PI + 2.0 * (ds / amp).asin()) / w;
    assert!((lands[0] - t_land).abs() < 5e-7, "landing {} vs {t_land}", lands[0]);
    assert!((offs[0] - (t_land + t_contact)).abs() < 5e-7, "lift-off {} vs {}", offs[0], t_land + t_contact);
    let t_again = t_land + t_contact + 2.0 * v / G;
    assert!((lands[2] - t_again).abs() < 5e-7, "second landing {} vs {t_again}", lands[2]);
}

/// A user's trial deck, sweeps/slab13m-3axle-damped.toml, at one lateral position.
fn slab13m(overrides: &[(&str, &str)]) -> bumpsweep::Scenario {
    let mut table: toml::Table =
        include_str!("../sweeps/slab13m-3axle-damped.toml").parse().expect("sweep file parses");
    for (k, v) in overrides {
        let value: toml::Table = format!("x = {v}").parse().expect("override parses");
        bumpsweep::scenario::set_dotted(&mut table, k, value["x"].clone()).expect("override applies");
    }
    bumpsweep::Scenario::from_table_ignoring(&table, "slab13m", &["sweep", "limit"]).unwrap_or_else(|e| panic!("{e}"))
}

/// Least height (m) in `[lo, hi]` with a lift-off, by bisection to 1e-7 m.
fn onset(lateral: &str, mut lo: f64, mut hi: f64) -> f64 {
    let lifts = |h: f64| solve(&slab13m(&[("bump.lateral", lateral), ("bump.height", &format!("{h}"))])).1.liftoffs;
    assert_eq!(lifts(lo), 0, "no lift-off at the low end");
    assert!(lifts(hi) > 0, "lift-off at the high end");
    while hi - lo > 1e-7 {
        let m = 0.5 * (lo + hi);
        if lifts(m) > 0 {
            hi = m;
        } else {
            lo = m;
        }
    }
    hi
}

#[test]
fn summary_is_continuous_in_height_across_the_liftoff_onset() {
    for lateral in ["0.9", "2.7"] {
        let h0 = onset(lateral, 0.01, 0.15);
        // 2,001 heights 0.01 mm apart centred on the onset (±1 cm).
        let rows: Vec<(f64, bumpsweep::Response)> = (0..=2000)
            .map(|i| {
                let h = h0 + (i as f64 - 1000.0) * 1e-5;
                let sc = slab13m(&[("bump.lateral", lateral), ("bump.height", &format!("{h}"))]);
                (h, solve(&sc).1)
            })
            .collect();
        assert!(rows.iter().any(|(_, r)| r.liftoffs == 0) && rows.iter().any(|(_, r)| r.liftoffs > 0));
        let values = |r: &bumpsweep::Response| {
            [
                ("peak moment", r.peak_moment.value, r.peak_moment.value),
                ("min moment", r.min_moment.value, r.peak_moment.value),
                ("peak deflection", r.peak_deflection.value, r.peak_deflection.value),
                ("peak accel", r.peak_accel.value, r.peak_accel.value),
                ("touchdown", r.t_touchdown, r.t_touchdown),
                ("peak tire force", r.peak_tire_force.value, r.peak_tire_force.value),
                ("min tire force", r.min_tire_force.value, r.peak_tire_force.value),
                ("decay amplitude", r.decay_amplitude(), r.peak_moment.value),
            ]
        };
        let mut worst = [0.0f64; 8];
        for w in rows.windows(2) {
            let (a, b) = (values(&w[0].1), values(&w[1].1));
            for (j, ((name, x, scale), (_, y, _))) in a.iter().zip(&b).enumerate() {
                let step = (y - x).abs() / scale.abs();
                worst[j] = worst[j].max(step);
                // 0.01 mm of extra drop changes a smooth response by ~1e-4; a
                // tire that cannot land again (the old law) jumps by tens of %.
                assert!(
                    step < 2e-3,
                    "lateral {lateral}: {name} steps by {step:.2e} between h = {} and {} m",
                    w[0].0,
                    w[1].0
                );
            }
        }
        eprintln!("lateral {lateral}: onset h = {h0:.7} m; largest relative steps {worst:?}");
        // The two integrators agree just below and just above the onset.
        for dh in [-2e-6, 2e-6, 1e-3] {
            let h = format!("{}", h0 + dh);
            let ex = solve(&slab13m(&[("bump.lateral", lateral), ("bump.height", &h)])).1;
            let rk = solve(&slab13m(&[
                ("bump.lateral", lateral),
                ("bump.height", &h),
                ("solver.method", "\"rk4\""),
                ("solver.dt", "1e-5"),
            ]))
            .1;
            assert_eq!(ex.liftoffs, rk.liftoffs, "lateral {lateral}, h = {h}: lift-offs");
            for (name, a, b, scale) in [
                ("peak moment", ex.peak_moment.value, rk.peak_moment.value, ex.peak_moment.value),
                ("min moment", ex.min_moment.value, rk.min_moment.value, ex.peak_moment.value),
                ("peak tire force", ex.peak_tire_force.value, rk.peak_tire_force.value, ex.peak_tire_force.value),
                ("decay amplitude", ex.decay_amplitude(), rk.decay_amplitude(), ex.peak_moment.value),
            ] {
                assert!((a - b).abs() < 1e-6 * scale.abs(), "lateral {lateral}, h = {h}: {name}: exact {a} vs rk4 {b}");
                eprintln!(
                    "lateral {lateral}, h = {h}: {name}: exact vs rk4 {:.1e} relative",
                    (a - b).abs() / scale.abs()
                );
            }
        }
    }
}

#[test]
fn a_tire_that_has_just_left_does_not_land_at_the_same_instant() {
    // bench-mixed, scenario 1018: the front tire leaves at 0.15352 s with its
    // gap opening at 1.6 cm/s, and lands again 2.6 ms later. Right after
    // the lift-off the gap is rounding noise (±1e-16 m): a root search
    // started there once found a "landing" one ulp later and a lift-off
    // again, a lift-off too many and two spurious switches.
    let mut t: toml::Table = include_str!("../sweeps/bench-mixed.toml").parse().unwrap();
    t.remove("sweep");
    let sc = scenario(
        &t.to_string(),
        &[
            ("bridge.span", "24.5"),
            ("bridge.EI", "3.4004e9"),
            ("bridge.mass_per_length", "1093.4"),
            ("bridge.design_moment", "2.362e6"),
            ("bump.height", "0.136591478697"),
            ("vehicle.body_mass", "20000.0"),
        ],
    );
    let (_, r) = solve(&sc);
    let log: Vec<(f64, usize, bool)> = r.contact_log.iter().map(|e| (e.t, e.tire, e.landing)).collect();
    for w in r.contact_log.windows(2) {
        assert!(w[1].t - w[0].t > 1e-6, "two switches {:.1e} s apart: {log:?}", w[1].t - w[0].t);
    }
    assert_eq!(r.liftoffs, 2, "{log:?}");
    // The landing after the first lift-off, 2.6 ms later.
    let leave = r.contact_log.iter().position(|e| e.tire == 0 && !e.landing).expect("front tire leaves");
    let land = &r.contact_log[leave + 1];
    assert!(land.landing && land.tire == 0 && (land.t - r.contact_log[leave].t - 2.607e-3).abs() < 1e-5, "{log:?}");
}
