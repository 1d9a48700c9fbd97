//! Static oracles: a point load at mid-span against the beam formulas
//! PL³/48EI and PL/4, and the textbook convergence of the modal moment.

mod common;
use common::*;
use std::f64::consts::PI;

const G: f64 = 9.80665;

/// SIMPLE with the front axle off the bridge: a single point load at mid-span,
/// the rear axle's load by statics (the two-axle body is determinate).
fn point_load(modes: usize, moment: &str) -> (f64, bumpsweep::Model, bumpsweep::Response) {
    let sc = scenario(SIMPLE, &[("bridge.modes", &modes.to_string()), ("solver.moment", moment)]);
    let (m, r) = solve(&sc);
    assert!(m.axle_x[0] > m.span, "front axle must stand off the bridge");
    let p = 20000.0 * G * 3.0 / 6.0 + 600.0 * G;
    (p, m, r)
}

#[test]
fn midspan_deflection_converges_to_pl3_over_48ei() {
    let (l, ei) = (10.0f64, 2.0e9f64);
    let mut last_err = f64::INFINITY;
    for n in [1, 3, 5, 11, 25, 51] {
        let (p, _, r) = point_load(n, "\"mode-acceleration\"");
        let exact = p * l.powi(3) / (48.0 * ei);
        // Truncated series: (96/π⁴) Σ_{odd k ≤ N} 1/k⁴ of the exact value.
        let series: f64 = (1..=n).step_by(2).map(|k| 1.0 / (k as f64).powi(4)).sum::<f64>() * 96.0 / PI.powi(4);
        assert!(
            rel(r.static_deflection, exact * series) < 1e-12,
            "N = {n}: {} vs {}",
            r.static_deflection,
            exact * series
        );
        assert!(rel(r.stage1_deflection, exact * series) < 1e-12);
        let err = rel(r.static_deflection, exact);
        assert!(err < last_err, "deflection error must fall with N");
        last_err = err;
    }
    // Series remainder (96/π⁴) Σ_{odd k > 51} 1/k⁴ ≈ (96/π⁴) / (6·51³) = 1.24e-6.
    assert!(last_err < 1.3e-6 && last_err > 1.1e-6, "51 modes: {last_err}");
}

#[test]
fn mode_acceleration_moment_is_exact_at_any_mode_count() {
    for n in [1, 2, 5, 10] {
        let (p, _, r) = point_load(n, "\"mode-acceleration\"");
        let exact = p * 10.0 / 4.0;
        assert!(rel(r.static_moment, exact) < 1e-13, "N = {n}");
        assert!(rel(r.stage1_moment, exact) < 1e-13);
    }
}

#[test]
fn modal_moment_converges_as_the_textbook_table() {
    // (8/π²) Σ_{odd k ≤ N} 1/k²: 0.933 at N = 5, 0.966 at N = 11.
    for (n, table) in [(5, 0.933), (11, 0.966)] {
        let (p, _, r) = point_load(n, "\"modal\"");
        let ratio = r.static_moment / (p * 10.0 / 4.0);
        assert!((ratio - table).abs() < 5e-4, "N = {n}: ratio {ratio}");
        let series: f64 = (1..=n).step_by(2).map(|k| 1.0 / (k as f64).powi(2)).sum::<f64>() * 8.0 / (PI * PI);
        assert!((ratio - series).abs() < 1e-12, "N = {n}: {ratio} vs {series}");
    }
}

#[test]
fn empty_girder_frequencies_follow_the_beam_formula() {
    let sc = scenario(SIMPLE, &[]);
    let m = bumpsweep::Model::build(&sc).expect("the model builds");
    for (j, w) in m.omega.iter().enumerate() {
        let n = (j + 1) as f64;
        let exact = (n * PI / 10.0).powi(2) * (2.0e9f64 / 2000.0).sqrt();
        assert!(rel(*w, exact) < 1e-14);
    }
    // The 20 m T-beam of docs/model.md: f1 ≈ 6.14 Hz.
    let t = bumpsweep::Model::build(&scenario(TBEAM, &[])).expect("the model builds");
    assert!((t.f1_bridge_hz() - 6.14).abs() < 0.005, "{}", t.f1_bridge_hz());
}

#[test]
fn axle_positions_and_mirror_symmetry() {
    let plus = scenario(TBEAM, &[]);
    assert_eq!(plus.axle_positions(), vec![14.25, 9.75]);
    let minus = scenario(TBEAM, &[("bump.facing", "\"-x\"")]);
    assert_eq!(minus.axle_positions(), vec![5.25, 9.75]);
    // The mirror image of a scenario (x → L − x, facing reversed) must respond identically.
    let a = scenario(TBEAM, &[("bump.x", "7.0"), ("output.x", "8.0"), ("solver.t_end", "2.0")]);
    let b = scenario(
        TBEAM,
        &[("bump.x", "12.5"), ("output.x", "11.5"), ("bump.facing", "\"-x\""), ("solver.t_end", "2.0")],
    );
    let (_, ra) = solve(&a);
    let (_, rb) = solve(&b);
    for (x, y) in [
        (ra.peak_moment.value, rb.peak_moment.value),
        (ra.peak_deflection.value, rb.peak_deflection.value),
        (ra.min_moment.value, rb.min_moment.value),
        (ra.t_touchdown, rb.t_touchdown),
        (ra.peak_moment.t, rb.peak_moment.t),
    ] {
        assert!(rel(x, y) < 1e-9, "mirror: {x} vs {y}");
    }
}
