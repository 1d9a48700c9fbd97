//! The reference numbers of docs/model.md §9.3 (`docs/model.md#reference-values`):
//! the `tbeam-36t` truck on girder 1 of the 20 m T-beam (sweeps/tbeam-20m.toml:
//! η = 0.4376, ξ = 0.02, 10 modes, unilateral contact, mode-acceleration
//! moment), h = 23 cm: peak vehicle-induced moment 1572.866 kN·m, final
//! static moment 679.82 kN·m, touchdown 0.143069 s.
//!
//! Where they come from: not from this code. They were computed by the
//! project's independent tight-tolerance reference solver, a separate
//! program that is not in this repository, and given to this project with
//! the design notes of the model (their section 9.3, which also records that
//! an earlier rough RK4 reconstruction, 1546 kN·m, was wrong). They were
//! written into this test when it was added (commit 129de45) and have not
//! been changed since; they cannot be regenerated from this repository, so
//! treat them as measured data: if this test fails, the code moved, not the
//! reference. Each number is checked, for both integrators, to half a unit
//! of its last printed digit.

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
