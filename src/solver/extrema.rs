//! The extrema both integrators follow, and the functions that feed them.
//!
//! Every summary peak is the maximum of `sign × output` over a window of the
//! process (the whole of it, or the free decay from touchdown on, or the
//! tire-force window): a [`Track`] names the output ([`Probe`]), the sign
//! and the [`Slot`] it feeds; [`tracks`] lists them for the current contact
//! state, and both integrators offer every value they find through the one
//! [`Extrema::offer`]. Minima are kept negated, so every slot is a maximum
//! and a bound that proves an interval cannot beat a slot prunes it.
//! [`Extrema`] is read back by name ([`Extrema::member`],
//! [`Extrema::tire_min`], …) when the response is assembled.

use super::contact::{Contact, TireState};
use crate::model::{Model, Probe};

/// A value and the time it occurs, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// The value.
    pub value: f64,
    /// Its time, s.
    pub t: f64,
    /// Output index it came from ([`Model::output`]; for the tire-force
    /// extrema, which tire: [`Model::tire_of_output`]); `usize::MAX` for
    /// the Stage I value or none.
    pub source: usize,
}

impl Extremum {
    /// A value at time `t` from no particular output.
    pub(crate) fn new(value: f64, t: f64) -> Self {
        Self { value, t, source: usize::MAX }
    }

    /// A value at time `t` from output `source`.
    pub(crate) fn from(value: f64, t: f64, source: usize) -> Self {
        Self { value, t, source }
    }

    /// Nothing found yet: any value beats it.
    fn none() -> Self {
        Self::new(f64::NEG_INFINITY, 0.0)
    }
}

/// What a followed extremum of one probed member measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Quantity {
    /// Largest deflection (Stage I included).
    Deflection,
    /// Largest moment (Stage I included).
    MomentMax,
    /// Least moment (kept negated).
    MomentMin,
    /// Largest |band-limited acceleration|, from touchdown on.
    Accel,
    /// Largest moment of the free decay (from touchdown on).
    DecayMax,
    /// Least moment of the free decay (kept negated).
    DecayMin,
}

/// Quantities per member.
const PER_MEMBER: usize = 6;
/// Slots of the vehicle before the members'.
const VEHICLE: usize = 3;

/// Which followed extremum a [`Track`] feeds: a position in [`Extrema`],
/// made only by its named constructors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Slot(usize);

impl Slot {
    /// Least tire force of any tire in its window (kept negated).
    pub const TIRE_MIN: Slot = Slot(0);
    /// Largest tire force of any tire over the whole process.
    pub const TIRE_MAX: Slot = Slot(1);
    /// Largest |body roll|.
    pub const ROLL: Slot = Slot(2);

    /// Quantity `q` of probed member rank `m` (0: the studied girder).
    pub fn member(m: usize, q: Quantity) -> Slot {
        Slot(VEHICLE + PER_MEMBER * m + q as usize)
    }
}

/// The extrema of one probed member, by name.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MemberExtrema {
    pub deflection: Extremum,
    pub moment_max: Extremum,
    /// Least moment (its true sign).
    pub moment_min: Extremum,
    /// Largest |acceleration| (−∞ when no free decay was reached).
    pub accel: Extremum,
    pub decay_max: Extremum,
    /// Least moment of the free decay (its true sign).
    pub decay_min: Extremum,
}

/// Every followed extremum of one solve. Kept as one flat list because the
/// exact integrator's branch and bound reads a slot's best for every
/// interval it prunes; the layout is private to [`Slot`].
#[derive(Debug, Clone)]
pub(crate) struct Extrema {
    best: Vec<Extremum>,
}

/// Negates a kept minimum back to its true sign.
fn negated(e: Extremum) -> Extremum {
    Extremum { value: -e.value, ..e }
}

impl Extrema {
    /// The extrema at t = 0 (Stage I): per member its Stage I deflection
    /// `(w, M)` as deflection and moment extrema, the Stage I tire forces
    /// `tires` (N) and body roll `roll` (rad); nothing yet for the windows
    /// that open later (acceleration, free decay, least tire force).
    pub fn at_stage1(model: &Model, members: &[(f64, f64)], tires: &[f64], roll: f64) -> Self {
        let mut best = vec![Extremum::none(); VEHICLE + PER_MEMBER * members.len()];
        // The first largest tire force (ties go to the lower tire).
        let (k, f) = tires
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |b, (k, f)| if f > b.1 { (k, f) } else { b });
        best[Slot::TIRE_MAX.0] = Extremum::from(f, 0.0, model.output(Probe::TireForce(k)));
        best[Slot::ROLL.0] = Extremum::new(roll, 0.0);
        for (m, &(w, moment)) in members.iter().enumerate() {
            best[Slot::member(m, Quantity::Deflection).0] = Extremum::new(w, 0.0);
            best[Slot::member(m, Quantity::MomentMax).0] = Extremum::new(moment, 0.0);
            best[Slot::member(m, Quantity::MomentMin).0] = Extremum::new(-moment, 0.0);
        }
        Extrema { best }
    }

    /// The best of slot `s` so far.
    #[inline]
    pub fn get(&self, s: Slot) -> Extremum {
        self.best[s.0]
    }

    /// Keeps `value` at time `t` (s) from output `source` when it beats
    /// slot `s`'s best (a tie keeps the earlier one).
    #[inline]
    pub fn offer(&mut self, s: Slot, value: f64, t: f64, source: usize) {
        if value > self.best[s.0].value {
            self.best[s.0] = Extremum::from(value, t, source);
        }
    }

    /// Replaces slot `s`'s best (a polished peak that refines the one found).
    pub fn set(&mut self, s: Slot, e: Extremum) {
        self.best[s.0] = e;
    }

    /// Raises slot `s`'s value to at least `bound` (an upper bound of what it can still become).
    pub fn raise(&mut self, s: Slot, bound: f64) {
        let b = &mut self.best[s.0];
        b.value = b.value.max(bound);
    }

    /// The extrema of probed member rank `m`, minima in their true sign.
    pub fn member(&self, m: usize) -> MemberExtrema {
        let at = |q| self.get(Slot::member(m, q));
        MemberExtrema {
            deflection: at(Quantity::Deflection),
            moment_max: at(Quantity::MomentMax),
            moment_min: negated(at(Quantity::MomentMin)),
            accel: at(Quantity::Accel),
            decay_max: at(Quantity::DecayMax),
            decay_min: negated(at(Quantity::DecayMin)),
        }
    }

    /// Least tire force as kept (negated; −∞ when its window never opened).
    pub fn tire_min_kept(&self) -> Extremum {
        self.get(Slot::TIRE_MIN)
    }

    /// Largest tire force, with the output of the tire that carried it.
    pub fn tire_max(&self) -> Extremum {
        self.get(Slot::TIRE_MAX)
    }

    /// Largest |body roll|, rad.
    pub fn roll(&self) -> Extremum {
        self.get(Slot::ROLL)
    }
}

/// A followed function: `sign × output q`, feeding extremum `slot` and,
/// when set, `also` (whose best is never below `slot`'s: a window inside a
/// wider one, so pruning against `slot` is safe for both).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Track {
    /// Output index ([`Model::output`]).
    pub q: usize,
    pub sign: f64,
    pub slot: Slot,
    pub also: Option<Slot>,
}

impl Track {
    fn new(q: usize, sign: f64, slot: Slot) -> Self {
        Track { q, sign, slot, also: None }
    }

    /// The free-decay window's extremum `slot`, inside the whole process's `also`.
    fn window(q: usize, sign: f64, slot: Slot, also: Slot) -> Self {
        Track { q, sign, slot, also: Some(also) }
    }

    /// The extrema this track feeds.
    pub fn slots(&self) -> impl Iterator<Item = Slot> {
        std::iter::once(self.slot).chain(self.also)
    }
}

/// The followed functions in the current contact state (the windows of the
/// summary columns, docs/output.md). The order is the integrators' order of
/// offers, which decides ties: it must not change.
pub(crate) fn tracks(model: &Model, contact: &Contact) -> Vec<Track> {
    let mut t = Vec::new();
    // The studied member first, then the vehicle, then the further members.
    member_tracks(model, 0, contact.in_stage3(), &mut t);
    for (k, tire) in contact.tires.iter().enumerate() {
        if *tire == TireState::Contact {
            t.push(Track::new(model.output(Probe::TireForce(k)), 1.0, Slot::TIRE_MAX));
            if contact.tire_window() {
                t.push(Track::new(model.output(Probe::TireForce(k)), -1.0, Slot::TIRE_MIN));
            }
        }
    }
    if model.vehicle.roll_dof().is_some() {
        let r = model.output(Probe::Roll);
        t.push(Track::new(r, 1.0, Slot::ROLL));
        t.push(Track::new(r, -1.0, Slot::ROLL));
    }
    for m in 1..model.n_members() {
        member_tracks(model, m, contact.in_stage3(), &mut t);
    }
    t
}

/// Member rank `m`'s tracks: its deflection; in the free decay (`stage3`)
/// the decay window's moment extrema, inside the whole process's, and its
/// |acceleration|; before touchdown the whole process's moment extrema.
fn member_tracks(model: &Model, m: usize, stage3: bool, t: &mut Vec<Track>) {
    use Quantity::*;
    let at = |q| Slot::member(m, q);
    let (moment, acc) = (model.output(Probe::Moment(m)), model.output(Probe::Accel(m)));
    t.push(Track::new(model.output(Probe::Deflection(m)), 1.0, at(Deflection)));
    if stage3 {
        t.push(Track::window(moment, 1.0, at(DecayMax), at(MomentMax)));
        t.push(Track::window(moment, -1.0, at(DecayMin), at(MomentMin)));
        t.push(Track::new(acc, 1.0, at(Accel)));
        t.push(Track::new(acc, -1.0, at(Accel)));
    } else {
        t.push(Track::new(moment, 1.0, at(MomentMax)));
        t.push(Track::new(moment, -1.0, at(MomentMin)));
    }
}
