//! The two integrators cross-checked: `exact` (closed form) against `rk4` at
//! dt = 1e-5 s on named scenarios covering every model feature, and on random
//! valid scenarios (proptest). Two independent methods agreeing is the
//! oracle; neither is computed from the other.
//!
//! The tolerance, [`TOL`] = 1e-8 of each quantity's scale, is what
//! docs/model.md and the README state. Measured (2026-12-20, `cargo test
//! --release --test agreement -- --nocapture` prints each case's largest
//! difference): the named cases' peak moments within 6e-12, their worst
//! quantity 1.1e-9 (the acceleration with the front axle off the bridge);
//! over 400 random scenarios the median peak moment 1e-12 and the worst
//! 5.8e-10, the worst quantity 8.8e-10 (an acceleration). What is left is
//! rk4's own error: its phase error grows like (ω dt)⁴ ω t, largest for the
//! highest modes inside the acceleration's band.

mod common;
use bumpsweep::Response;
use common::*;
use proptest::prelude::*;

/// Largest difference of exact and rk4, relative to the quantity's scale.
const TOL: f64 = 1e-8;

fn both(base: &str, overrides: &[(&str, &str)]) -> (Response, Response) {
    let mut o: Vec<(&str, &str)> = overrides.to_vec();
    o.push(("solver.method", "\"exact\""));
    let (_, ex) = solve(&scenario(base, &o));
    o.pop();
    o.push(("solver.method", "\"rk4\""));
    o.push(("solver.dt", "1e-5"));
    let (_, rk) = solve(&scenario(base, &o));
    (ex, rk)
}

fn assert_agree(name: &str, ex: &Response, rk: &Response, tol: f64) {
    let worst = std::cell::Cell::new((0.0f64, ""));
    let close = |what: &'static str, a: f64, b: f64, scale: f64| {
        let d = (a - b).abs() / scale.abs().max(1e-300);
        if d > worst.get().0 {
            worst.set((d, what));
        }
        assert!(d <= tol, "{name}: {what}: exact {a} vs rk4 {b}, {d:.1e} of its scale");
    };
    close("peak moment", ex.peak_moment.value, rk.peak_moment.value, ex.peak_moment.value);
    close("peak deflection", ex.peak_deflection.value, rk.peak_deflection.value, ex.peak_deflection.value);
    close("touchdown", ex.t_touchdown, rk.t_touchdown, ex.t_touchdown.max(1e-3));
    close("min moment", ex.min_moment.value, rk.min_moment.value, ex.peak_moment.value);
    close("peak accel", ex.peak_accel.value, rk.peak_accel.value, ex.peak_accel.value.max(1e-3));
    close("peak tire force", ex.peak_tire_force.value, rk.peak_tire_force.value, ex.peak_tire_force.value);
    if ex.min_tire_force.value.is_finite() || rk.min_tire_force.value.is_finite() {
        close("min tire force", ex.min_tire_force.value, rk.min_tire_force.value, ex.peak_tire_force.value);
    }
    assert_eq!(ex.liftoffs, rk.liftoffs, "{name}: lift-offs");
    eprintln!(
        "{:<45} peak moment {:.1e}  peak deflection {:.1e}  touchdown {:.1e}  worst {:.1e} ({})",
        name.lines().next().unwrap_or(""),
        rel(rk.peak_moment.value, ex.peak_moment.value),
        rel(rk.peak_deflection.value, ex.peak_deflection.value),
        (rk.t_touchdown - ex.t_touchdown).abs(),
        worst.get().0,
        worst.get().1
    );
    for (a, b) in [(ex, rk)] {
        for v in [
            a.peak_moment.value,
            a.peak_deflection.value,
            a.min_moment.value,
            a.peak_accel.value,
            b.peak_moment.value,
            b.peak_accel.value,
        ] {
            assert!(v.is_finite(), "{name}: non-finite output");
        }
    }
}

#[test]
fn named_scenarios_agree() {
    let two_s = ("solver.t_end", "2.0");
    type Case<'a> = (&'a str, &'a str, Vec<(&'a str, &'a str)>);
    let cases: Vec<Case> = vec![
        ("T-beam, 23 cm, unilateral", TBEAM, vec![two_s]),
        ("T-beam, bilateral", TBEAM, vec![two_s, ("solver.contact", "\"bilateral\"")]),
        ("T-beam, modal moment", TBEAM, vec![two_s, ("solver.moment", "\"modal\"")]),
        (
            "T-beam, Rayleigh, 20 modes",
            TBEAM,
            vec![
                ("solver.t_end", "1.0"),
                ("bridge.modes", "20"),
                ("bridge.damping_ratio", "!remove"),
                ("bridge.rayleigh", "{f1 = 6.0, f2 = 30.0, xi1 = 0.02, xi2 = 0.03}"),
            ],
        ),
        ("T-beam, facing -x", TBEAM, vec![two_s, ("bump.facing", "\"-x\"")]),
        ("T-beam, front axle bumped", TBEAM, vec![two_s, ("bump.axles", "[1]"), ("bump.x", "9.75")]),
        (
            "T-beam, both axles bumped",
            TBEAM,
            vec![two_s, ("bump.axles", "[1, 2]"), ("bump.x", "14.25"), ("bump.height", "0.12")],
        ),
        ("T-beam, front axle off the bridge", TBEAM, vec![two_s, ("bump.x", "17.0"), ("output.x", "12.0")]),
        (
            "T-beam, damped tires, 30 cm",
            TBEAM,
            vec![two_s, ("bump.height", "0.30"), ("vehicle.axles", "[{tire_damping = 4.0e3}, {tire_damping = 8.0e3}]")],
        ),
        ("T-beam, obstacle below tire compression", TBEAM, vec![two_s, ("bump.height", "0.02")]),
        ("three-axle truck on hollow slabs", TRUCK3, vec![two_s]),
        ("three-axle truck, tandem bumped", TRUCK3, vec![two_s, ("bump.axles", "[2, 3]"), ("bump.x", "9.0")]),
    ];
    for (name, base, o) in cases {
        let (ex, rk) = both(base, &o);
        assert_agree(name, &ex, &rk, TOL);
    }
}

fn axle_toml(offset: f64, mass: f64, ks: f64, cs: f64, kt: f64, ct: f64) -> String {
    format!(
        "[[vehicle.axles]]\noffset = {offset}\nmass = {mass}\nsuspension_stiffness = {ks}\nsuspension_damping = {cs}\ntire_stiffness = {kt}\ntire_damping = {ct}\n"
    )
}

prop_compose! {
    fn random_scenario()(
        span in 8.0f64..30.0,
        f1 in 3.0f64..12.0,
        mbar in 800.0f64..6000.0,
        xi in 0.0f64..0.05,
        modes in 1usize..7,
        body in 5000.0f64..40000.0,
        three in any::<bool>(),
        wheelbase in 2.5f64..6.0,
        cg in 0.25f64..0.75,
        ma in 300.0f64..2000.0,
        ks in 0.5e6f64..4e6,
        cs in 0.0f64..6e4,
        kt in 2e6f64..1e7,
        ct in prop_oneof![Just(0.0), 0.0f64..5e3],
        h in 0.0f64..0.3,
        pos in 0.1f64..0.9,
        bumped in 0usize..3,
        bilateral in any::<bool>(),
    ) -> String {
        let ei = (2.0 * std::f64::consts::PI * f1 * (span / std::f64::consts::PI).powi(2)).powi(2) * mbar;
        let mut axles = axle_toml(cg * wheelbase, ma, ks, cs, kt, ct);
        axles += &axle_toml(-(1.0 - cg) * wheelbase, 1.5 * ma, 1.5 * ks, 1.5 * cs, 1.5 * kt, ct);
        let k_ax = if three { 3 } else { 2 };
        if three {
            axles += &axle_toml(-(1.0 - cg) * wheelbase - 1.3, 1.5 * ma, 1.5 * ks, 1.5 * cs, 1.5 * kt, ct);
        }
        let b = bumped % k_ax + 1;
        format!(r#"
[bridge]
span = {span}
EI = {ei}
mass_per_length = {mbar}
damping_ratio = {xi}
modes = {modes}
[deck]
method = "given"
eta = 0.5
[vehicle]
body_mass = {body}
pitch_inertia = {pitch}
{axles}
[bump]
height = {h}
axles = [{b}]
x = {x}
[solver]
t_end = 1.0
contact = "{contact}"
[output]
x = {out}
"#,
            pitch = body * (0.3 * wheelbase).powi(2),
            x = pos * span,
            out = 0.5 * span,
            contact = if bilateral { "bilateral" } else { "unilateral" },
        )
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
    #[test]
    fn random_scenarios_agree(text in random_scenario()) {
        let (ex, rk) = both(&text, &[]);
        assert_agree(&text, &ex, &rk, TOL);
    }
}

#[test]
fn histories_agree() {
    // RK4's history is interpolated (cubic Hermite) inside its steps; exact's is the closed form.
    let o = [("solver.t_end", "1.0"), ("solver.output_dt", "0.002")];
    let (_, ex) = solve_history(&scenario(TBEAM, &[o[0], o[1], ("solver.method", "\"exact\"")]));
    let (_, rk) = solve_history(&scenario(TBEAM, &[o[0], o[1], ("solver.method", "\"rk4\""), ("solver.dt", "1e-5")]));
    let (he, hr) = (ex.history.unwrap(), rk.history.unwrap());
    assert_eq!(he.t.len(), hr.t.len());
    assert_eq!(he.stage, hr.stage);
    let scale = he.moment.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for i in 0..he.t.len() {
        assert!((he.t[i] - hr.t[i]).abs() < 1e-12);
        assert!(
            (he.moment[i] - hr.moment[i]).abs() < 1e-6 * scale,
            "t = {}: {} vs {}",
            he.t[i],
            he.moment[i],
            hr.moment[i]
        );
        assert!((he.dofs[0][i] - hr.dofs[0][i]).abs() < 1e-9, "body bounce at t = {}", he.t[i]);
    }
}
