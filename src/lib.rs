//! # bumpsweep
//!
//! Whole-process simulation of the **vehicle bump test** of small and medium
//! span bridges: a loaded truck stands on the deck with one or more axles on
//! an obstacle of height `h`; the obstacle goes, the wheel falls, the tire
//! hits the deck and the bridge rings down with the truck on it. Sweeps run
//! it over many configurations, and the limit search finds the heights a
//! test may use.
//!
//! The data flow, one floor per step:
//!
//! 1. [`scenario`] — read and validate a scenario (TOML, docs/input.md);
//!    every error names the file and the dotted key; the assumed vehicles
//!    are in [`scenario::preset`].
//! 2. [`model`] — assemble the coupled bridge–vehicle system, [`Model`]:
//!    the single girder with its load share η ([`model::distribution`]) and
//!    the half-car, or the space model's whole deck in harmonics
//!    ([`model::deck`]) and the 3-D truck that rolls ([`model::vehicle`]);
//!    the recovered outputs as affine functionals of the state.
//! 3. [`solver`] — Stage I static solve, Stage II (wheel falling),
//!    touchdown, Stage III (coupled decay), with the contact law's events
//!    ([`solver::contact`], [`solver::driver`]), into a [`Response`].
//!    [`solver::exact`] solves each contact configuration in closed form
//!    ([`solver::lti`]); [`solver::rk4`] is the paper's fixed-step
//!    integrator, kept as a check.
//! 4. [`summary`] — the summary row of a response (docs/output.md's column
//!    names, SI units) and, for the space model, a row per girder, with the
//!    plausibility warnings of [`checks`] (unit slips named by their key).
//! 5. [`io`] — the sinks: summary and girder parts and `limits.parquet`
//!    (zstd Parquet, written atomically), time histories (Parquet or CSV),
//!    plots (SVG or PNG) and the HTML report of a run or limit directory.
//! 6. [`sweep`] — the sweep file and its lazy plan ([`sweep::Sweep`]), the
//!    parallel runner with shards, stop and resume ([`sweep::run`]), the
//!    limit-height search and its checkpoint ([`sweep::limit`],
//!    [`sweep::limit_progress`]), and where a run directory stands
//!    ([`sweep::status`]).
//!
//! Beneath them the numeric kernels: [`linalg`] (the eigensolvers and
//! factorisations of the exact path), [`cexp`] (the complex exponential of
//! the closed form) and [`simd`] (its vector kernels, AVX2 where the CPU
//! has it, the same bits as the portable forms). [`error`] has one error
//! type per floor.
//!
//! The physics, inputs and outputs are documented for users in `docs/`
//! (model.md, input.md, limits.md, output.md); how the code is built and
//! measured in `docs/dev/` (architecture.md, measuring.md, perf-log.md).
//! Each function's doc says which equation it implements.

// Numeric kernels index several parallel arrays with one loop variable; the
// iterator form clippy suggests obscures the equations they transcribe.
#![allow(clippy::needless_range_loop)]

pub mod allocator;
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

/// Assembles and solves one scenario read from `file` (named in errors) at
/// its own `bump.height`, with the integrator it asks for
/// ([`solver::Prepared`]); an RK4 step beyond the stability limit is
/// reported as an input error on `solver.dt`.
pub fn run_scenario(sc: &Scenario, file: &str, history: bool) -> Result<(Model, Response)> {
    let mut prepared = solver::Prepared::new(sc, file)?;
    let response = prepared.solve(sc.bump.height, history)?;
    Ok((prepared.into_model(), response))
}
