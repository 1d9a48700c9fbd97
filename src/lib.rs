//! # bumpsweep
//!
//! Whole-process simulation of the **vehicle bump test** of small and medium
//! span bridges: a loaded truck stands on the girder with one axle on an
//! obstacle of height `h`; the axle drops, the tire hits the deck and the
//! bridge rings down with the truck on it.
//!
//! The data flow, one module per step:
//!
//! 1. [`scenario`] — read and validate a scenario (TOML, SPEC format); every
//!    error names the file and the dotted key.
//! 2. [`model`] — assemble the coupled girder–vehicle system: modal girder
//!    (sine modes, constant or Rayleigh damping), K-axle rigid-body vehicle,
//!    the transverse distribution coefficient ([`model::distribution`]), and
//!    the recovered outputs as affine functionals of the state.
//! 3. [`solver`] — Stage I static solve, Stage II (wheel falling), touchdown,
//!    Stage III (coupled decay), with unilateral or bilateral tire contact.
//!    [`solver::exact`] solves each contact configuration in closed form;
//!    [`solver::rk4`] is the paper's fixed-step integrator, kept as a check.
//! 4. [`summary`] — the summary row (SPEC column names, SI units), with the
//!    plausibility warnings of [`checks`] (unit slips named by their key).
//! 5. [`io`] — sinks: time histories (CSV or Parquet), summary parts and
//!    `limits.parquet` (zstd Parquet, written atomically), SVG plots.
//! 6. [`sweep`] — the sweep file and its lazy plan ([`sweep::Sweep`]), the
//!    parallel runner with shards and resume ([`sweep::run`]), and the
//!    limit-height search ([`sweep::limit`]).
//!
//! The physics, inputs and outputs are documented for users in `docs/`
//! (model.md, input.md, limits.md, output.md); each function's doc
//! says which equation it implements.

// Numeric kernels index several parallel arrays with one loop variable; the
// iterator form clippy suggests obscures the equations they transcribe.
#![allow(clippy::needless_range_loop)]

pub mod cexp;
pub mod checks;
pub mod contact_set;
pub mod distribution;
pub mod error;
pub mod io;
pub mod linalg;
pub mod model;
pub mod scenario;
pub mod simd;
pub mod solver;
pub mod summary;
pub mod sweep;

pub use error::{Error, InputError, Result, SolveError};
pub use model::Model;
pub use scenario::Scenario;
pub use solver::Response;
pub use summary::Summary;

/// Assembles and solves one scenario read from `file`; an RK4 step beyond the
/// stability limit is reported as an input error on `solver.dt`.
pub fn run_scenario(sc: &Scenario, file: &str, history: bool) -> Result<(Model, Response)> {
    let model = Model::build(sc)?;
    if sc.solver.method == scenario::Method::Rk4 {
        let max = solver::rk4::max_stable_step(&model)?;
        if sc.solver.dt >= max {
            return Err(InputError::new(
                file,
                "solver.dt",
                format!(
                    "{} s is too large for RK4 stability: the stiffest mode of this model needs dt < {:.3e} s; use dt = {:e} s",
                    sc.solver.dt,
                    max,
                    solver::rk4::suggested_step(max)
                ),
            )
            .into());
        }
    }
    let response = solver::simulate(sc, &model, history)?;
    Ok((model, response))
}
