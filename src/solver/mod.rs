//! The three-stage solver: Stage I static solve, Stage II (wheel falling),
//! touchdown, Stage III (coupled free decay), with the contact law's
//! switching events, by either integrator.
//!
//! [`exact`] solves every contact configuration in closed form; [`rk4`] is
//! the paper's fixed-step Runge–Kutta, kept as an independent check. Both
//! share the contact state machine ([`contact`]) and produce a [`Response`].

pub mod bridge_mode;
pub mod contact;
pub mod driver;
pub mod exact;
pub(crate) mod extrema;
pub mod lti;
pub mod prepared;
pub mod rk4;
pub(crate) mod structured;

pub use prepared::Prepared;

use crate::error::SolveError;
use crate::model::{Model, Probe};
pub use extrema::Extremum;
pub(crate) use extrema::{tracks, Extrema, Slot, Track};

/// Sampled time history of one scenario.
#[derive(Debug, Clone, Default)]
pub struct History {
    /// Time, s.
    pub t: Vec<f64>,
    /// Stage (1 static, 2 wheel falling, 3 coupled decay).
    pub stage: Vec<u8>,
    /// Deflection at the section, m.
    pub deflection: Vec<f64>,
    /// Moment at the section, N·m.
    pub moment: Vec<f64>,
    /// Band-limited acceleration at the section, m/s².
    pub accel: Vec<f64>,
    /// Tire forces per axle, N.
    pub tire: Vec<Vec<f64>>,
    /// Vehicle DOFs in the vehicle's order, named by [`crate::model::vehicle::Vehicle::dof_names`]
    /// (the half-car: body bounce (m), pitch (rad), axle displacements (m);
    /// the 3-D truck: body bounce, pitch, roll (rad), then each axle's
    /// displacement and roll).
    pub dofs: Vec<Vec<f64>>,
    /// Full state `[u; v]` per sample (modal girder coordinates included).
    pub state: Vec<Vec<f64>>,
    /// Deflection of every probed member rank at the section, m (rank 0 is `deflection`).
    pub member_deflection: Vec<Vec<f64>>,
    /// Moment of every probed member rank at the section, N·m (rank 0 is `moment`).
    pub member_moment: Vec<Vec<f64>>,
}

impl History {
    fn new(model: &Model) -> Self {
        let members = if model.n_members() > 1 { model.n_members() } else { 0 };
        History {
            tire: vec![Vec::new(); model.n_tires],
            dofs: vec![Vec::new(); model.vehicle.n_dofs()],
            member_deflection: vec![Vec::new(); members],
            member_moment: vec![Vec::new(); members],
            ..Default::default()
        }
    }

    /// Appends one sample; `vals` are the model outputs, `y` the state `[u; v]`.
    fn push(&mut self, model: &Model, t: f64, stage: u8, vals: &[f64], y: &[f64]) {
        let u = y;
        self.t.push(t);
        self.stage.push(stage);
        self.deflection.push(vals[model.output(Probe::Deflection(0))]);
        self.moment.push(vals[model.output(Probe::Moment(0))]);
        self.accel.push(vals[model.output(Probe::Accel(0))]);
        for k in 0..model.n_tires {
            self.tire[k].push(vals[model.output(Probe::TireForce(k))]);
        }
        for (j, d) in self.dofs.iter_mut().enumerate() {
            d.push(u[model.n_modes + j]);
        }
        for m in 0..self.member_moment.len() {
            self.member_deflection[m].push(vals[model.output(Probe::Deflection(m))]);
            self.member_moment[m].push(vals[model.output(Probe::Moment(m))]);
        }
        self.state.push(y.to_vec());
    }
}

/// What the whole process did: the raw results behind a summary row.
#[derive(Debug, Clone)]
pub struct Response {
    /// Start of Stage III, s (0 when no bumped tire left the deck).
    pub t_touchdown: f64,
    /// Largest deflection at the section (Stage I included).
    pub peak_deflection: Extremum,
    /// Largest sagging moment (Stage I included).
    pub peak_moment: Extremum,
    /// Least moment.
    pub min_moment: Extremum,
    /// Largest |acceleration| from touchdown on.
    pub peak_accel: Extremum,
    /// Least tire force after the landing tires' first maxima, N.
    pub min_tire_force: Extremum,
    /// Largest tire force of any tire over the whole process (Stage I included), N.
    pub peak_tire_force: Extremum,
    /// The axle (0-based) whose tire carries that force.
    pub peak_tire_axle: usize,
    /// Largest moment of the free decay (Stage III, from touchdown on), N·m.
    pub decay_moment_max: Extremum,
    /// Least moment of the free decay, N·m.
    pub decay_moment_min: Extremum,
    /// Every probed member, rank 0 (`deck.girder`, the fields above) first.
    pub members: Vec<MemberPeaks>,
    /// Largest |body roll| over the whole process, rad (0 for a vehicle that cannot roll).
    pub peak_roll: Extremum,
    /// Contact losses after the first landing.
    pub liftoffs: u32,
    /// Contact switches of any kind.
    pub switches: usize,
    /// Landings and lift-offs, in time order.
    pub contact_log: Vec<contact::ContactEvent>,
    /// Stage I values: deflection, moment, tire forces.
    pub stage1_deflection: f64,
    /// Stage I moment, N·m.
    pub stage1_moment: f64,
    /// Stage I tire forces, N.
    pub stage1_tire_forces: Vec<f64>,
    /// Final static state (no obstacle, all tires down): deflection, m.
    pub static_deflection: f64,
    /// Final static moment, N·m.
    pub static_moment: f64,
    /// Final static tire forces, N.
    pub static_tire_forces: Vec<f64>,
    /// First coupled frequency (girder-dominated), Hz, and its damping ratio.
    pub f1_coupled_hz: f64,
    /// Damping ratio of that eigenpair.
    pub zeta1_coupled: f64,
    /// Damped frequency of the bridge pair of the contact set at touchdown
    /// (docs/model.md#bridge-mode), Hz (NaN: none).
    pub bridge_mode_hz: f64,
    /// Time up to which the response was followed, s (the exact solver stops
    /// early once a bound proves nothing later can change the summary).
    pub t_followed: f64,
    /// Warnings for the user.
    pub warnings: Vec<String>,
    /// Sampled history, when asked for.
    pub history: Option<History>,
}

/// Stage I static state and its outputs.
pub(crate) struct Stage1 {
    pub u: Vec<f64>,
    pub tire: Vec<f64>,
    pub deflection: f64,
    pub moment: f64,
    /// Per probed member rank: deflection, moment.
    pub members: Vec<(f64, f64)>,
}

/// Stage I: the truck at rest with an obstacle of height `height` (m) under the bumped tires.
pub(crate) fn stage1(model: &Model, height: f64) -> Result<Stage1, SolveError> {
    let u = model.static_solution(model.all_contact(), height)?;
    let tire = model.stage1_tire_forces(&u, height);
    let members: Vec<(f64, f64)> = (0..model.n_members())
        .map(|m| (model.member_deflection(m, &u), model.member_static_moment(m, &u, &tire)))
        .collect();
    Ok(Stage1 { deflection: members[0].0, moment: members[0].1, members, tire, u })
}

/// First coupled girder-dominated frequency (Hz) and damping ratio of the Stage III system.
/// Its pair is [`bridge_mode::bridge_pair`], the pair of the bridge-mode signal.
pub(crate) fn coupled_first(sys: &lti::ModalSystem) -> (f64, f64) {
    match bridge_mode::bridge_pair(sys) {
        Some(j) => {
            let l = sys.lam[j];
            (l.im / (2.0 * std::f64::consts::PI), -l.re / l.norm())
        }
        None => (f64::NAN, f64::NAN),
    }
}

/// The least tire force from the group best (stored negated); under the
/// unilateral law a tire leaves at exactly 0 N, so rounding below 0 is cleared.
pub(crate) fn min_tire(model: &Model, best: Extremum) -> Extremum {
    if !best.value.is_finite() {
        return Extremum::new(f64::NAN, f64::NAN);
    }
    let v = -best.value;
    let v = if model.contact == crate::scenario::ContactLaw::Unilateral { v.max(0.0) } else { v };
    Extremum::new(v, best.t)
}

/// Extremes of one probed member (girder or slab strip) at the studied section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemberPeaks {
    /// Deck member, 0-based (girder 1 = 0).
    pub member: usize,
    /// Largest deflection (Stage I included), m.
    pub peak_deflection: Extremum,
    /// Largest sagging moment (Stage I included), N·m.
    pub peak_moment: Extremum,
    /// Least moment, N·m.
    pub min_moment: Extremum,
    /// Largest |band-limited acceleration| from touchdown on, m/s².
    pub peak_accel: Extremum,
    /// Largest moment of the free decay (from touchdown on), N·m.
    pub decay_moment_max: Extremum,
    /// Least moment of the free decay, N·m.
    pub decay_moment_min: Extremum,
    /// Stage I moment, N·m.
    pub stage1_moment: f64,
    /// Final static moment, N·m.
    pub static_moment: f64,
    /// Final static deflection, m.
    pub static_deflection: f64,
    /// The bridge pair's moment amplitude at touchdown (docs/model.md#bridge-mode), N·m.
    pub bridge_mode_moment: f64,
    /// The bridge pair's band-limited acceleration amplitude at touchdown, m/s².
    pub bridge_mode_accel: f64,
}

impl MemberPeaks {
    /// The member's free-decay signal: the largest excursion of its moment
    /// from its final static value from touchdown on (Stage III), N·m.
    pub fn decay_amplitude(&self) -> f64 {
        (self.decay_moment_max.value - self.static_moment).max(self.static_moment - self.decay_moment_min.value)
    }
}

/// What both integrators compute before the first step: Stage I, the final
/// static state, the contact state at t = 0+, the Stage I extrema and history row.
pub(crate) struct Start {
    pub s1: Stage1,
    pub u_static: Vec<f64>,
    pub static_tires: Vec<f64>,
    pub warnings: Vec<String>,
    /// Bounds of a physical state, from the statics.
    pub sanity: Sanity,
}

/// Bounds beyond which a state is not physical whatever the input: they
/// sit far outside any response of a bump test, so they never cut a real
/// answer, and far inside the states a wrong contact law or a unit slip
/// produces (an axle 32 m below the deck).
#[derive(Debug, Clone)]
pub(crate) struct Sanity {
    /// Largest tire penetration, per axle, m: 10 × its larger static
    /// compression (Stage I or final), and at least 0.3 m (about a truck
    /// tire's section height: beyond it the rim is in the deck).
    pub penetration: Vec<f64>,
    /// Largest body pitch, rad (20°).
    pub pitch: f64,
    /// Largest deflection at the section, m (span / 20).
    pub deflection: f64,
}

impl Sanity {
    fn new(model: &Model, stage1: &[f64], final_static: &[f64]) -> Self {
        let penetration = (0..model.n_tires)
            .map(|k| {
                let kt = model.tires[k].stiffness;
                (10.0 * stage1[k].abs().max(final_static[k].abs()) / kt).max(0.3)
            })
            .collect();
        Sanity { penetration, pitch: 20f64.to_radians(), deflection: model.span / 20.0 }
    }

    /// Fails when displacements `u` at time `t` (s) are out of bounds.
    pub fn check(&self, model: &Model, u: &[f64], t: f64) -> Result<(), SolveError> {
        let fail = |what: String| Err(SolveError::NonPhysical { what, t });
        for k in 0..model.n_tires {
            let b = model.tire_vector(k);
            let pen: f64 = b.iter().zip(u).map(|(x, y)| x * y).sum();
            if pen.is_nan() || pen > self.penetration[k] {
                return fail(format!(
                    "tire of {} is {pen:.4} m into the deck (bound {:.3} m, 10 × its static compression)",
                    model.tires[k].name(),
                    self.penetration[k]
                ));
            }
        }
        let pitch = u[model.n_modes + model.vehicle.pitch_dof()];
        if pitch.is_nan() || pitch.abs() > self.pitch {
            return fail(format!("body pitch {:.1}° (bound 20°)", pitch.to_degrees()));
        }
        let w = model.deflection(u);
        if w.is_nan() || w.abs() > self.deflection {
            return fail(format!("deflection {w:.4} m at the section (bound span / 20 = {:.3} m)", self.deflection));
        }
        Ok(())
    }
}

/// Stage I and the statics, with the contact state, extrema and history to carry forward.
pub(crate) type Begun = (Start, contact::Contact, Extrema, Option<History>);

/// The final static state (truck at rest on the deck, no obstacle): the
/// displacements and the tire forces, N.
pub fn final_static(model: &Model) -> Result<(Vec<f64>, Vec<f64>), SolveError> {
    let u_static = model.static_solution(model.all_contact(), 0.0)?;
    let static_tires: Vec<f64> = (0..model.n_tires)
        .map(|k| {
            let b = model.tire_vector(k);
            model.tires[k].stiffness * b.iter().zip(&u_static).map(|(x, y)| x * y).sum::<f64>()
        })
        .collect();
    Ok((u_static, static_tires))
}

pub(crate) fn start(model: &Model, height: f64, history: bool) -> Result<Begun, SolveError> {
    let s1 = stage1(model, height)?;
    let (u_static, static_tires) = final_static(model)?;
    let contact = contact::Contact::at_release(model, height, &s1.tire);
    let mut warnings = Vec::new();
    if !contact.released_in_tension.is_empty() {
        if model.tires.iter().all(|t| t.side == 0) {
            warnings.push(format!(
                "tire(s) of axle(s) {:?} are in tension in Stage I and were released at t = 0+",
                contact.released_in_tension.iter().map(|k| k + 1).collect::<Vec<_>>()
            ));
        } else {
            let names: Vec<String> = contact.released_in_tension.iter().map(|&k| model.tires[k].name()).collect();
            warnings
                .push(format!("tire(s) of {} are in tension in Stage I and were released at t = 0+", names.join(", ")));
        }
    }
    let roll0 = model.vehicle.roll_dof().map_or(0.0, |r| s1.u[model.n_modes + r].abs());
    let best = Extrema::at_stage1(model, &s1.members, &s1.tire, roll0);
    let history = history.then(|| {
        let mut h = History::new(model);
        let mut vals = vec![0.0; model.n_outputs()];
        for (m, &(w, mo)) in s1.members.iter().enumerate() {
            vals[model.output(Probe::Deflection(m))] = w;
            vals[model.output(Probe::Moment(m))] = mo;
        }
        let t0 = model.output(Probe::TireForce(0));
        vals[t0..t0 + model.n_tires].copy_from_slice(&s1.tire);
        h.push(model, 0.0, 1, &vals, &[s1.u.clone(), vec![0.0; model.ndof]].concat());
        h
    });
    let sanity = Sanity::new(model, &s1.tire, &static_tires);
    sanity.check(model, &s1.u, 0.0)?;
    Ok((Start { s1, u_static, static_tires, warnings, sanity }, contact, best, history))
}

/// The response from the integrator's extrema and final contact state.
#[allow(clippy::too_many_arguments)]
pub(crate) fn finish(
    model: &Model,
    st: Start,
    contact: &contact::Contact,
    best: Extrema,
    (f1_coupled_hz, zeta1_coupled): (f64, f64),
    t_end: f64,
    t_followed: f64,
    history: Option<History>,
) -> Result<Response, SolveError> {
    let studied = best.member(0);
    if studied.deflection.value.abs() > st.sanity.deflection {
        return Err(SolveError::NonPhysical {
            what: format!(
                "peak deflection {:.4} m at the section (bound span / 20 = {:.3} m)",
                studied.deflection.value, st.sanity.deflection
            ),
            t: studied.deflection.t,
        });
    }
    if let Some(k) = contact.waiting.iter().position(|w| *w) {
        return Err(SolveError::NoTouchdown { tire: model.tires[k].name(), t_end });
    }
    let touchdown = contact.touchdown.unwrap_or(0.0);
    // No free decay reached: no acceleration window, 0 at touchdown.
    let accel = |e: Extremum| if e.value.is_finite() { e } else { Extremum::new(0.0, touchdown) };
    // A minimum in its true sign, from no particular output.
    let least = |e: Extremum| Extremum::new(e.value, e.t);
    let members: Vec<MemberPeaks> = (0..model.n_members())
        .map(|m| {
            let x = best.member(m);
            MemberPeaks {
                member: model.bridge.member(m),
                peak_deflection: x.deflection,
                peak_moment: x.moment_max,
                min_moment: least(x.moment_min),
                peak_accel: accel(x.accel),
                decay_moment_max: x.decay_max,
                decay_moment_min: least(x.decay_min),
                stage1_moment: st.s1.members[m].1,
                static_moment: model.member_static_moment(m, &st.u_static, &st.static_tires),
                static_deflection: model.member_deflection(m, &st.u_static),
                // Filled by the driver (bridge_mode::BridgeMode::fill).
                bridge_mode_moment: f64::NAN,
                bridge_mode_accel: f64::NAN,
            }
        })
        .collect();
    let (static_moment, static_deflection) = (members[0].static_moment, members[0].static_deflection);
    let tire_max = best.tire_max();
    Ok(Response {
        peak_roll: best.roll(),
        t_touchdown: touchdown,
        peak_deflection: studied.deflection,
        peak_moment: studied.moment_max,
        min_moment: least(studied.moment_min),
        peak_accel: accel(studied.accel),
        min_tire_force: min_tire(model, best.tire_min_kept()),
        peak_tire_force: tire_max,
        peak_tire_axle: model.tire_of_output(tire_max.source).map_or(0, |k| model.tires[k].axle),
        decay_moment_max: studied.decay_max,
        decay_moment_min: least(studied.decay_min),
        members,
        liftoffs: contact.liftoffs,
        switches: contact.switches,
        contact_log: contact.log.clone(),
        stage1_deflection: st.s1.deflection,
        stage1_moment: st.s1.moment,
        stage1_tire_forces: st.s1.tire,
        static_deflection,
        static_moment,
        static_tire_forces: st.static_tires,
        f1_coupled_hz,
        zeta1_coupled,
        bridge_mode_hz: f64::NAN,
        t_followed,
        warnings: st.warnings,
        history,
    })
}

impl Response {
    /// The free-decay signal: the largest excursion of the moment from its
    /// final static value from touchdown on (Stage III), N·m. This is what a
    /// strain gauge records as the ringing after the drop; `peak_moment`
    /// includes the static part and Stage I, and is the overload measure.
    pub fn decay_amplitude(&self) -> f64 {
        (self.decay_moment_max.value - self.static_moment).max(self.static_moment - self.decay_moment_min.value)
    }
}
