//! The whole process against physical laws and closed forms: nothing moves
//! without an obstacle, Stage II vanishes below the static tire compression,
//! the undamped bilateral system conserves energy, and a symmetric vehicle
//! dropped on rigid ground lands and peaks when the closed form says.

mod common;
use bumpsweep::Model;
use common::*;

const G: f64 = 9.80665;

#[test]
fn zero_height_nothing_moves() {
    for method in ["\"exact\"", "\"rk4\""] {
        let sc = scenario(TBEAM, &[("bump.height", "0.0"), ("solver.method", method), ("solver.t_end", "0.5")]);
        let (_, r) = solve_history(&sc);
        assert_eq!(r.t_touchdown, 0.0);
        assert_eq!(r.liftoffs, 0);
        assert!(rel(r.peak_moment.value, r.static_moment) < 1e-12, "{method}");
        assert!(rel(r.min_moment.value, r.static_moment) < 1e-12, "{method}");
        assert!(r.peak_accel.value.abs() < 1e-9, "{method}: {}", r.peak_accel.value);
        let h = r.history.unwrap();
        for d in &h.deflection {
            assert!(rel(*d, r.static_deflection) < 1e-12);
        }
    }
}

#[test]
fn below_static_tire_compression_stage2_has_zero_length() {
    // Rear tire compression 251.1 kN / 8e6 N/m = 3.1 cm.
    let sc = scenario(TBEAM, &[("bump.height", "0.02")]);
    let (_, r) = solve(&sc);
    assert_eq!(r.t_touchdown, 0.0);
    assert!(r.peak_moment.value > r.static_moment * 1.05, "the released preload still excites the girder");
    let sc = scenario(TBEAM, &[("bump.height", "0.04")]);
    let (_, r) = solve(&sc);
    assert!(r.t_touchdown > 0.0);
}

fn energy(m: &Model, mask: bumpsweep::model::ContactSet, y: &[f64]) -> f64 {
    let n = m.ndof;
    let k = m.stiffness(mask);
    let f = m.force(0.0);
    let (u, v) = y.split_at(n);
    let mut e = 0.0;
    for i in 0..n {
        e += 0.5 * m.mass[i] * v[i] * v[i] - f[i] * u[i];
        for j in 0..n {
            e += 0.5 * u[i] * k[i * n + j] * u[j];
        }
    }
    e
}

#[test]
fn undamped_bilateral_stage3_conserves_energy() {
    for (method, tol) in [("\"exact\"", 1e-10), ("\"rk4\"", 1e-7)] {
        let sc = scenario(
            TBEAM,
            &[
                ("solver.contact", "\"bilateral\""),
                ("solver.method", method),
                ("solver.dt", "2e-5"),
                ("solver.t_end", "1.0"),
                ("bridge.damping_ratio", "0.0"),
                ("vehicle.axles", "[{suspension_damping = 0.0}, {suspension_damping = 0.0}]"),
            ],
        );
        let (m, r) = solve_history(&sc);
        let h = r.history.unwrap();
        let all = m.all_contact();
        let e: Vec<f64> = (0..h.t.len()).filter(|&i| h.stage[i] == 3).map(|i| energy(&m, all, &h.state[i])).collect();
        assert!(e.len() > 500);
        // Scale: the kinetic energy at touchdown is ~ m g h ≈ 1.6e3 J; compare with the total swing.
        let swing =
            e.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - e.iter().cloned().fold(f64::INFINITY, f64::min);
        let scale = 1600.0 * 9.80665 * 0.23;
        assert!(swing / scale < tol, "{method}: energy drifts by {swing} J");
    }
}

/// Closed form of a symmetric two-axle vehicle dropped with both axles from
/// height `h` on rigid ground (both axles at the supports): free flight of
/// the centre of mass plus the body–axle oscillation, then a 2-DOF
/// oscillation on the (bilateral) tires. Returns (touchdown time, peak tire
/// force up to `t_end`).
fn drop_closed_form(h: f64, t_end: f64) -> (f64, f64, f64) {
    let (mb, ma, ks, kt) = (20000.0f64, 600.0f64, 1.5e6f64, 3.0e6f64);
    let mt = mb + 2.0 * ma;
    let ds = (mb / 2.0 + ma) * G / kt;
    let za0 = ds - h;
    let r0 = -mb * G / (2.0 * ks);
    let mu = mb * 2.0 * ma / mt;
    let wr = (2.0 * ks / mu).sqrt();
    let za = |t: f64| za0 + 0.5 * G * t * t + mb / mt * (r0 * (wr * t).cos() - r0);
    // First root of z_a = 0.
    let (mut a, mut t) = (0.0, 0.0);
    while za(t) < 0.0 {
        a = t;
        t += 1e-5;
    }
    let mut b = t;
    for _ in 0..200 {
        let c = 0.5 * (a + b);
        if za(c) < 0.0 {
            a = c
        } else {
            b = c
        }
    }
    let tc = 0.5 * (a + b);
    // State at touchdown.
    let zcm = za0 - mb / mt * r0 + 0.5 * G * tc * tc;
    let vcm = G * tc;
    let r = r0 * (wr * tc).cos();
    let vr = -r0 * wr * (wr * tc).sin();
    let (zb, vb) = (zcm - 2.0 * ma / mt * r, vcm - 2.0 * ma / mt * vr);
    let (zaa, va) = (zcm + mb / mt * r, vcm + mb / mt * vr);
    // 2-DOF on the tires: M = diag(mb, 2ma), K = [[2ks, -2ks], [-2ks, 2ks + 2kt]].
    let (k11, k12, k22, m1, m2) = (2.0 * ks, -2.0 * ks, 2.0 * ks + 2.0 * kt, mb, 2.0 * ma);
    let det = k11 * k22 - k12 * k12;
    let xs = [(k22 * mb * G - k12 * 2.0 * ma * G) / det, (k11 * 2.0 * ma * G - k12 * mb * G) / det];
    let bq = -(k11 * m2 + k22 * m1) / (m1 * m2);
    let cq = det / (m1 * m2);
    let disc = (bq * bq - 4.0 * cq).sqrt();
    let lams = [(-bq - disc) / 2.0, (-bq + disc) / 2.0];
    // Mode shapes (1, s) with (k11 - λ m1) + k12 s = 0; M-normalised.
    let modes: Vec<(f64, [f64; 2])> = lams
        .iter()
        .map(|l| {
            let s = -(k11 - l * m1) / k12;
            let nrm = (m1 + m2 * s * s).sqrt();
            (l.sqrt(), [1.0 / nrm, s / nrm])
        })
        .collect();
    let x0 = [zb - xs[0], zaa - xs[1]];
    let v0 = [vb, va];
    let coef: Vec<(f64, f64)> = modes
        .iter()
        .map(|(w, p)| {
            let q0 = p[0] * m1 * x0[0] + p[1] * m2 * x0[1];
            let qd = p[0] * m1 * v0[0] + p[1] * m2 * v0[1];
            (q0, qd / w)
        })
        .collect();
    let z_axle = |tau: f64| {
        xs[1]
            + modes
                .iter()
                .zip(&coef)
                .map(|((w, p), (a, b))| p[1] * (a * (w * tau).cos() + b * (w * tau).sin()))
                .sum::<f64>()
    };
    // Peak up to t_end (bilateral contact: the tires never leave): dense scan, then golden section.
    let (mut best_t, mut best) = (0.0, z_axle(0.0));
    let mut tau = 0.0;
    while tau < t_end - tc {
        if z_axle(tau) > best {
            best = z_axle(tau);
            best_t = tau;
        }
        tau += 1e-5;
    }
    let (mut lo, mut hi) = (best_t - 1e-5, best_t + 1e-5);
    let gr = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..200 {
        let c = hi - gr * (hi - lo);
        let d = lo + gr * (hi - lo);
        if z_axle(c) > z_axle(d) {
            hi = d
        } else {
            lo = c
        }
    }
    // First lift-off under the unilateral law: z_a back to 0 after the first compression.
    let mut tau = 1e-3;
    while z_axle(tau) > 0.0 {
        tau += 1e-5;
    }
    let (mut a, mut b) = (tau - 1e-5, tau);
    for _ in 0..200 {
        let c = 0.5 * (a + b);
        if z_axle(c) > 0.0 {
            a = c
        } else {
            b = c
        }
    }
    (tc, kt * z_axle(0.5 * (lo + hi)), tc + 0.5 * (a + b))
}

/// SIMPLE on a 6 m span with both axles on the supports (rigid ground), dropped from 10 cm.
fn drop_scenario(method: &str, contact: &str) -> bumpsweep::Scenario {
    scenario(
        SIMPLE,
        &[
            ("bridge.span", "6.0"),
            ("bump.axles", "[1, 2]"),
            ("bump.x", "6.0"),
            ("bump.height", "0.1"),
            ("output.x", "3.0"),
            ("solver.method", method),
            ("solver.contact", contact),
            ("solver.dt", "1e-5"),
        ],
    )
}

#[test]
fn symmetric_drop_on_rigid_ground_matches_closed_form() {
    let (tc, fpk, _) = drop_closed_form(0.1, 1.0);
    for (method, tol) in [("\"exact\"", 1e-10), ("\"rk4\"", 1e-8)] {
        let sc = drop_scenario(method, "\"bilateral\"");
        let (m, r) = solve(&sc);
        assert_eq!((m.axle_x[0], m.axle_x[1]), (6.0, 0.0), "both axles on the supports: rigid ground");
        assert!(rel(r.t_touchdown, tc) < tol, "{method}: touchdown {} vs {tc}", r.t_touchdown);
        assert!(
            rel(r.peak_tire_force.value, fpk) < tol,
            "{method}: peak tire force {} vs {fpk}",
            r.peak_tire_force.value
        );
    }
}

#[test]
fn unilateral_drop_lifts_off_when_the_closed_form_says() {
    let (tc, _, t_off) = drop_closed_form(0.1, 1.0);
    for (method, tol) in [("\"exact\"", 1e-10), ("\"rk4\"", 1e-8)] {
        let sc = drop_scenario(method, "\"unilateral\"");
        let (_, r) = solve(&sc);
        let lands: Vec<f64> = r.contact_log.iter().filter(|e| e.landing).map(|e| e.t).collect();
        let leaves: Vec<f64> = r.contact_log.iter().filter(|e| !e.landing).map(|e| e.t).collect();
        assert!(lands.len() >= 2 && leaves.len() >= 2, "{method}: {:?}", r.contact_log);
        // Both axles land together, then leave together.
        for t in &lands[..2] {
            assert!(rel(*t, tc) < tol, "{method}: landing {t} vs {tc}");
        }
        for t in &leaves[..2] {
            assert!(rel(*t, t_off) < tol, "{method}: lift-off {t} vs {t_off}");
        }
        assert!(r.liftoffs >= 2);
        assert_eq!(r.min_tire_force.value, 0.0);
    }
}

#[test]
fn many_modes_converge_and_stay_at_rest_without_an_obstacle() {
    // Regression: above 128 unknowns faer's symmetric eigensolver lost relative
    // accuracy on the graded girder spectrum and the peak moment jumped by 23 %.
    let peak = |n: &str, h: &str| {
        let (_, r) = solve(&scenario(TBEAM, &[("bridge.modes", n), ("bump.height", h), ("solver.t_end", "1.0")]));
        r
    };
    let r60 = peak("60", "0.23");
    let r150 = peak("150", "0.23");
    assert!(
        rel(r150.peak_moment.value, r60.peak_moment.value) < 1e-7,
        "{} vs {}",
        r150.peak_moment.value,
        r60.peak_moment.value
    );
    assert!((r150.t_touchdown - r60.t_touchdown).abs() < 1e-8);
    let rest = peak("150", "0.0");
    assert!(rel(rest.peak_moment.value, rest.static_moment) < 1e-12);
}
