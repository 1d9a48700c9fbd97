//! The one solve entry: a model prepared once per configuration, solved at
//! any obstacle height by the integrator the scenario asks for.
//!
//! Everything that does not depend on the height — the assembled model, the
//! Cholesky factor of its static stiffness, its diagonalised (or, for
//! `rk4`, dense first-order) contact configurations, the solver's buffers —
//! is kept in the [`Prepared`] and reused from one height to the next, so a
//! height sweep, the limit search's bisections and a single `simulate` all
//! go through [`Prepared::solve`]. This is the only place that chooses the
//! integrator ([`Method`]); a new integrator is one more [`Integrator`]
//! variant here and one more `impl Propagator` (docs/dev/architecture.md).

use super::exact::{self, ExactOptions, SystemCache};
use super::rk4::{self, Rk4Cache};
use super::Response;
use crate::error::{Error, InputError};
use crate::model::Model;
use crate::scenario::{Method, Scenario};

/// The integrator of a prepared model, with what it keeps between solves.
enum Integrator {
    /// The closed form, with its cache of diagonalised configurations
    /// (boxed: it is 90 words of buffers beside RK4's few).
    Exact(Box<SystemCache>),
    /// Fixed-step RK4 with step `dt` (s), with its dense systems.
    Rk4 { dt: f64, cache: Rk4Cache },
}

/// One configuration's model, ready to be solved at any obstacle height.
pub struct Prepared {
    model: Model,
    /// Horizon of the simulation, s.
    t_end: f64,
    /// History sampling interval, s (when a history is asked for).
    output_dt: f64,
    integrator: Integrator,
}

impl Prepared {
    /// Assembles the model of scenario `sc` (read from `file`, named in
    /// errors) for the integrator of `solver.method`. An RK4 step at or
    /// beyond the stability limit of the model's stiffest configuration is
    /// refused as an input error on `solver.dt`, with a step that works.
    pub fn new(sc: &Scenario, file: &str) -> Result<Self, Error> {
        let model = Model::build(sc)?;
        let integrator = match sc.solver.method {
            Method::Exact => Integrator::Exact(Box::default()),
            Method::Rk4 => {
                let max = rk4::max_stable_step(&model)?;
                if sc.solver.dt >= max {
                    return Err(InputError::new(
                        file,
                        "solver.dt",
                        format!(
                            "{} s is too large for RK4 stability: the stiffest mode of this model needs dt < {:.3e} s; \
                             use dt = {:e} s",
                            sc.solver.dt,
                            max,
                            rk4::suggested_step(max)
                        ),
                    )
                    .into());
                }
                Integrator::Rk4 { dt: sc.solver.dt, cache: Rk4Cache::default() }
            }
        };
        Ok(Prepared { model, t_end: sc.solver.t_end, output_dt: sc.solver.output_dt, integrator })
    }

    /// The assembled model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The assembled model, for a caller that keeps it after the solves.
    pub fn into_model(self) -> Model {
        self.model
    }

    /// The integrator's name as the scenario file spells it.
    pub fn method(&self) -> Method {
        match self.integrator {
            Integrator::Exact(_) => Method::Exact,
            Integrator::Rk4 { .. } => Method::Rk4,
        }
    }

    /// Solves the whole process with an obstacle of height `height` (m);
    /// with `history`, the response carries the sampled time history.
    pub fn solve(&mut self, height: f64, history: bool) -> Result<Response, Error> {
        let sample = history.then_some(self.output_dt);
        match &mut self.integrator {
            Integrator::Exact(cache) => {
                let opts = ExactOptions { history: sample, ..Default::default() };
                Ok(exact::solve_with(&self.model, height, self.t_end, &opts, cache)?)
            }
            Integrator::Rk4 { dt, cache } => rk4::solve_with(&self.model, height, self.t_end, *dt, sample, cache),
        }
    }

    /// Drops what the solves kept (diagonalisations, dense systems), so that
    /// the next solve starts as a fresh one would: how `run --no-reuse`
    /// measures the cost of a configuration's first solve.
    pub fn forget(&mut self) {
        match &mut self.integrator {
            Integrator::Exact(cache) => **cache = SystemCache::default(),
            Integrator::Rk4 { cache, .. } => *cache = Rk4Cache::default(),
        }
    }
}
