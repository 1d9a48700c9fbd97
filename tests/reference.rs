//! The project's independent tight-tolerance reference of docs/model.md: the
//! `tbeam-36t` truck on girder 1 of the 20 m T-beam (η = 0.4376, ξ = 0.02,
//! 10 modes, unilateral contact, mode-acceleration moment), h = 23 cm.
//! The reference prints 1572.866 kN·m, 679.82 kN·m and 0.143069 s: each is
//! checked to half a unit of its last printed digit.

mod common;
use common::*;

#[test]
fn model_9_3_reference_numbers() {
    for method in ["\"exact\"", "\"rk4\""] {
        let (m, r) = solve(&scenario(TBEAM, &[("solver.method", method), ("solver.dt", "1e-5")]));
        assert!((m.eta - 0.4376).abs() < 5e-5, "η = {}", m.eta);
        assert!(
            (r.peak_moment.value / 1e3 - 1572.866).abs() <= 5e-4,
            "{method}: peak {} kN·m",
            r.peak_moment.value / 1e3
        );
        assert!((r.static_moment / 1e3 - 679.82).abs() <= 5e-3, "{method}: static {} kN·m", r.static_moment / 1e3);
        assert!((r.t_touchdown - 0.143069).abs() <= 5e-7, "{method}: touchdown {} s", r.t_touchdown);
    }
}
