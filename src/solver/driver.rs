//! The event driver both integrators share: Stage I, the contact state at
//! t = 0+, then segment after segment — one linear contact configuration
//! each — switching where the contact law says, checking the state is
//! physical, and the response at the end. An integrator only propagates a
//! configuration ([`Propagator`]): the closed form of [`super::exact`], or
//! the fixed-step Runge–Kutta of [`super::rk4`]. A third integrator is one
//! more `impl Propagator`.

use super::bridge_mode::{BridgeMode, Stage3Start};
use super::contact::{Contact, EventFn, EventKind, TireState};
use super::{finish, start, Extrema, History, Response, Slot};
use crate::error::SolveError;
use crate::model::{ContactSet, Model};
use crate::scenario::{Release, RollOff};

/// Most contact switches accepted before the contact is declared chattering.
pub const MAX_SWITCHES: usize = 10_000;

/// How far past its surface (in units of the rounding tolerance) an event
/// function must be to be due at once whatever its direction: a tire that
/// has just left (or landed) sits a rounding error on the far side of the
/// opposite event's surface, and firing that event would switch it back and
/// forth for ever.
pub const IMMEDIATE_BAND: f64 = 100.0;

/// How a segment ended.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SegEnd {
    /// Time reached, s.
    pub t: f64,
    /// The event that ended it, if any (else the horizon or an early stop).
    pub event: Option<EventFn>,
    /// Stopped early: nothing later can change the summary.
    pub stopped: bool,
}

/// The roll-off arc under the bumped tires during one segment
/// (docs/model.md#roll-off): the support `z(t)` of `law` for an obstacle of
/// height `h` (m), the segment entered at `t0` and the arc ending at `t_e` (s).
#[derive(Debug, Clone, Copy)]
pub(crate) struct OnArc {
    pub law: RollOff,
    pub h: f64,
    pub t0: f64,
    pub t_e: f64,
}

impl OnArc {
    /// The support `(z, ż, z̈)` at time `t` (s) on the arc: m, m/s, m/s².
    /// A segment on the arc ends at `t_e`, and there it takes the arc's
    /// left limit (the slope jumps to zero only after): evaluating the deck's
    /// `ż = 0` at a step's last stage would lose a damped tire's `ct ż` over
    /// that step, a first-order error in the step.
    pub fn support(&self, t: f64) -> (f64, f64, f64) {
        let (r, v) = (self.law.tire_radius, self.law.speed);
        let x = v * t.clamp(0.0, self.t_e);
        let s = ((r - x) * (r + x)).sqrt();
        // h − R + s written without the cancellation of R against s near t = 0.
        (self.h - x * x / (r + s), -v * x / s, -v * v * r * r / (s * s * s))
    }
}

/// One integrator's side of the solve: propagate a linear contact
/// configuration, follow the extrema and sample the history on the way.
pub(crate) trait Propagator {
    /// Enters configuration `mask` at state `(u, v)`; `arc`: the bumped
    /// tires' support is the roll-off arc during this segment.
    fn enter(
        &mut self,
        model: &Model,
        mask: ContactSet,
        u: &[f64],
        v: &[f64],
        arc: Option<OnArc>,
    ) -> Result<(), SolveError>;
    /// Longest segment (s) this integrator takes on the arc from `arc.t0`.
    fn arc_step(&self, _arc: &OnArc) -> f64 {
        f64::INFINITY
    }
    /// The first event of `evs` due at once in the entered state.
    fn immediate(&mut self, model: &Model, evs: &[EventFn], ref_force: &[f64]) -> Option<EventFn>;
    /// Advances from time `t0` until the first event of `evs` or `t_end`.
    #[allow(clippy::too_many_arguments)]
    fn advance(
        &mut self,
        model: &Model,
        contact: &Contact,
        evs: &[EventFn],
        ref_force: &[f64],
        t0: f64,
        t_end: f64,
    ) -> Result<SegEnd, SolveError>;
    /// Penetration of tire `k` (m) at the entered state, or at the end of the last advance.
    fn penetration(&self, model: &Model, k: usize, at_end: bool) -> f64;
    /// Displacements and velocities at the end of the last advance.
    fn state(&self) -> (Vec<f64>, Vec<f64>);
    /// The bridge pair's amplitudes in state `(u, v)` of configuration `mask`
    /// (the start of Stage III): its diagonalised system, kept with the others.
    fn bridge_mode(&mut self, model: &Model, mask: ContactSet, u: &[f64], v: &[f64]) -> Result<BridgeMode, SolveError>;
    /// The followed extrema so far (what the driver offers itself).
    fn extrema(&mut self) -> &mut Extrema;
    /// The followed extrema and the history, when the solve is over.
    fn results(self) -> (Extrema, Option<History>);
}

/// Whether event `ev` is a lift-off that leaves the tire still compressed
/// (never without tire damping, where force and penetration vanish together).
fn leaves_compressed(model: &Model, ev: EventKind, pen: impl Fn(usize) -> f64) -> bool {
    match ev {
        EventKind::Leave(k) => model.tires[k].damping != 0.0 && pen(k) > 0.0,
        _ => false,
    }
}

/// Solves the whole process of `model` with an obstacle of height `height`
/// (m) to `t_end` (s): `make` builds the propagator from the Stage I extrema
/// and history.
pub(crate) fn drive<P: Propagator>(
    model: &Model,
    height: f64,
    t_end: f64,
    history: bool,
    coupled: (f64, f64),
    make: impl FnOnce(Extrema, Option<History>) -> P,
) -> Result<Response, SolveError> {
    let (st, mut contact, best, hist) = start(model, height, history)?;
    let mut prop = make(best, hist);
    let mut u = st.s1.u.clone();
    let mut v = vec![0.0; model.ndof];
    let mut t = 0.0;
    let mut t_followed = t_end;
    let arc_law = match model.release {
        Release::RollOff(law) => Some(law),
        Release::Instant => None,
    };
    if let Some(law) = arc_law.filter(|l| height >= l.tire_radius || height.is_nan()) {
        // The arc would reach (or pass) the wheel's side: no edge to roll over.
        return Err(SolveError::Model {
            what: format!(
                "bump.height = {height} m is not below bump.tire_radius = {} m (the roll-off release)",
                law.tire_radius
            ),
        });
    }
    let mut stage3 = Stage3Start::default();
    loop {
        // Here after every contact change (and at t = 0+): the touchdown's state.
        stage3.see(&contact, &u, &v, t);
        if contact.switches > MAX_SWITCHES {
            return Err(SolveError::TooManyEvents { limit: MAX_SWITCHES, time: t });
        }
        let on_arc = arc_law.and_then(|law| contact.arc_until.map(|t_e| OnArc { law, h: height, t0: t, t_e }));
        prop.enter(model, contact.mask(), &u, &v, on_arc)?;
        let evs = contact.event_fns(model);
        if let Some(ev) = prop.immediate(model, &evs, &st.static_tires) {
            let compressed = leaves_compressed(model, ev.kind, |k| prop.penetration(model, k, false));
            contact.apply(ev.kind, t, compressed);
            continue;
        }
        if t_end - t <= 0.0 {
            break;
        }
        if contact.tire_window() && contact.tires.iter().any(|k| *k != TireState::Contact) {
            // A tire off the deck carries 0 N: the least tire force is 0
            // from the start of the segment on.
            prop.extrema().offer(Slot::TIRE_MIN, 0.0, t, usize::MAX);
        }
        // On the arc a segment ends at the arc's end (the support's slope
        // jumps there) or where the integrator wants a new one.
        let stop = on_arc.map_or(t_end, |a| t_end.min(a.t_e).min(t + prop.arc_step(&a)));
        let end = prop.advance(model, &contact, &evs, &st.static_tires, t, stop)?;
        let event = end.event.map(|e| (e, leaves_compressed(model, e.kind, |k| prop.penetration(model, k, true))));
        (u, v) = prop.state();
        t = end.t;
        st.sanity.check(model, &u, t)?;
        match event {
            Some((e, compressed)) => contact.apply(e.kind, t, compressed),
            None if on_arc.is_some() && !end.stopped && stop < t_end => {
                t = stop;
                if contact.arc_until.is_some_and(|t_e| stop >= t_e) {
                    contact.end_arc(stop);
                }
            }
            None => {
                if end.stopped {
                    t_followed = t;
                }
                break;
            }
        }
    }
    let bridge = match stage3.state() {
        Some((mask, u3, v3, _)) => prop.bridge_mode(model, mask, u3, v3)?,
        None => BridgeMode::none(model),
    };
    let (best, hist) = prop.results();
    let mut r = finish(model, st, &contact, best, coupled, t_end, t_followed, hist)?;
    bridge.fill(&mut r);
    Ok(r)
}
