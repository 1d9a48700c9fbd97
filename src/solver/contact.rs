//! The contact law as a state machine shared by both integrators: which
//! tires are down, which switching events are armed, and the bookkeeping of
//! landings, lift-offs and the measurement windows of the summary columns
//! (docs/output.md#summary).

use crate::model::{ContactSet, Model, Probe};
use crate::scenario::{ContactLaw, Release};

/// State of one tire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TireState {
    /// Pressing on the deck (or rigid ground).
    Contact,
    /// Off the deck. A damped tire leaves where its force law
    /// `kt δ + ct δ'` reaches zero, with its penetration δ still positive
    /// (`compressed`): it carries load again as soon as the force law turns
    /// positive while δ > 0, or, once δ has dropped to zero, when δ crosses
    /// zero upward (the clipped Kelvin–Voigt law, docs/model.md#contact).
    Off {
        /// Penetration still positive since the tire left.
        compressed: bool,
    },
}

/// What an event does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// Tire k's force reaches zero: it leaves the deck.
    Leave(usize),
    /// Tire k's penetration crosses zero upward: it lands.
    Land(usize),
    /// Free, still compressed tire k: its force law `kt δ + ct δ'` crosses
    /// zero upward: it carries load again without δ having gone negative.
    Regrip(usize),
    /// Free, still compressed tire k: its penetration reaches zero, so the
    /// tread is clear of the deck and the next landing is δ crossing zero upward.
    Clear(usize),
    /// Landed tire k reaches its first force maximum.
    FirstMax(usize),
}

/// An event function: `sign × d^d Q_q/dt^d`; the event is its crossing from > 0 to ≤ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventFn {
    /// The event.
    pub kind: EventKind,
    /// Output index.
    pub q: usize,
    /// Derivative order (0 or 1).
    pub d: u32,
    /// +1 or −1.
    pub sign: f64,
}

/// A contact change: a tire landing or leaving the deck.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    /// Time, s.
    pub t: f64,
    /// The tire, 0-based index into [`crate::model::Model::tires`] (its
    /// axle and side: [`crate::model::vehicle::Tire::name`]).
    pub tire: usize,
    /// True for a landing, false for a lift-off.
    pub landing: bool,
}

/// Contact state and event bookkeeping.
#[derive(Debug, Clone)]
pub struct Contact {
    /// Per tire.
    pub tires: Vec<TireState>,
    law: ContactLaw,
    /// Bumped tires that left the deck at t = 0+ and have not landed yet.
    pub waiting: Vec<bool>,
    /// Landed tires whose first force maximum is still to come.
    pub first_max_pending: Vec<bool>,
    /// Time of the first landing of a bumped tire, s.
    pub first_landing: Option<f64>,
    /// Start of Stage III: the last bumped tire's first landing, s.
    pub touchdown: Option<f64>,
    /// Contact losses after the first landing.
    pub liftoffs: u32,
    /// Contact changes of any kind.
    pub switches: usize,
    /// Tires (0-based) released at t = 0+ because they were in tension in Stage I.
    pub released_in_tension: Vec<usize>,
    /// Time from which the minimum tire force is measured, s.
    pub tire_window_from: Option<f64>,
    /// Every landing and lift-off after t = 0+, in time order.
    pub log: Vec<ContactEvent>,
    /// While the roll-off arc supports the bumped tires: its end `t_e`, s
    /// (docs/model.md#roll-off). On the arc the bumped tires' contact is
    /// unilateral whatever the law, and landing on it is not touchdown.
    pub arc_until: Option<f64>,
}

impl Contact {
    /// The state at t = 0+ after an obstacle of height `height` (m) is
    /// removed, from the Stage I tire forces `t1` (N).
    pub fn at_release(model: &Model, height: f64, t1: &[f64]) -> Self {
        let k_ax = model.n_tires;
        let mut tires = vec![TireState::Contact; k_ax];
        let mut waiting = vec![false; k_ax];
        let mut released = Vec::new();
        let arc_until = match model.release {
            Release::RollOff(r) if r.end(height) > 0.0 => Some(r.end(height)),
            _ => None,
        };
        for k in 0..k_ax {
            let kt = model.tires[k].stiffness;
            if arc_until.is_some() && model.bumped.contains(&k) {
                // The support comes down from the obstacle's height continuously:
                // the tire keeps its Stage I contact, and touchdown waits for
                // the end of the arc.
                waiting[k] = true;
                if t1[k] <= 0.0 {
                    tires[k] = TireState::Off { compressed: false };
                }
            } else if model.bumped.contains(&k) {
                // Gap with the obstacle gone: -h + T_static / kt.
                if t1[k] / kt - height < 0.0 {
                    tires[k] = TireState::Off { compressed: false };
                    waiting[k] = true;
                }
            } else if model.contact == ContactLaw::Unilateral && t1[k] < 0.0 {
                // In tension at rest: its penetration is negative.
                tires[k] = TireState::Off { compressed: false };
                released.push(k);
            }
        }
        let none_left = !waiting.iter().any(|w| *w);
        Contact {
            tires,
            law: model.contact,
            waiting,
            first_max_pending: vec![false; k_ax],
            first_landing: None,
            touchdown: if none_left { Some(0.0) } else { None },
            liftoffs: 0,
            switches: 0,
            released_in_tension: released,
            tire_window_from: if none_left { Some(0.0) } else { None },
            log: Vec::new(),
            arc_until,
        }
    }

    /// The roll-off arc ends at `t` (its `t_e`): the support is the deck from
    /// now on, and the bumped tires then in contact have touched down.
    pub fn end_arc(&mut self, t: f64) {
        self.arc_until = None;
        for k in 0..self.tires.len() {
            if self.waiting[k] && self.tires[k] == TireState::Contact {
                self.waiting[k] = false;
                self.first_max_pending[k] = true;
                self.first_landing.get_or_insert(t);
            }
        }
        if self.touchdown.is_none() && !self.waiting.iter().any(|w| *w) {
            self.touchdown = Some(t);
        }
        self.open_tire_window(t);
    }

    /// Contact mask (bit k: tire k down).
    pub fn mask(&self) -> ContactSet {
        self.tires.iter().enumerate().filter(|(_, t)| **t == TireState::Contact).fold(0, |m, (k, _)| m | (1 << k))
    }

    /// Whether Stage III has begun.
    pub fn in_stage3(&self) -> bool {
        self.touchdown.is_some()
    }

    /// The armed event functions.
    pub fn event_fns(&self, model: &Model) -> Vec<EventFn> {
        let mut v = Vec::new();
        for (k, t) in self.tires.iter().enumerate() {
            match t {
                TireState::Contact => {
                    if self.law == ContactLaw::Unilateral || (self.arc_until.is_some() && self.waiting[k]) {
                        v.push(EventFn {
                            kind: EventKind::Leave(k),
                            q: model.output(Probe::TireForce(k)),
                            d: 0,
                            sign: 1.0,
                        });
                    }
                    if self.first_max_pending[k] {
                        v.push(EventFn {
                            kind: EventKind::FirstMax(k),
                            q: model.output(Probe::TireForce(k)),
                            d: 1,
                            sign: 1.0,
                        });
                    }
                }
                TireState::Off { compressed: false } => v.push(EventFn {
                    kind: EventKind::Land(k),
                    q: model.output(Probe::Penetration(k)),
                    d: 0,
                    sign: -1.0,
                }),
                TireState::Off { compressed: true } => {
                    v.push(EventFn {
                        kind: EventKind::Regrip(k),
                        q: model.output(Probe::ForceLaw(k)),
                        d: 0,
                        sign: -1.0,
                    });
                    v.push(EventFn {
                        kind: EventKind::Clear(k),
                        q: model.output(Probe::Penetration(k)),
                        d: 0,
                        sign: 1.0,
                    });
                }
            }
        }
        v
    }

    /// Applies event `ev` at time `t`; `compressed` tells a leaving tire whether
    /// its penetration is still positive (a damped tire) or already zero.
    pub fn apply(&mut self, ev: EventKind, t: f64, compressed: bool) {
        match ev {
            EventKind::Leave(k) => {
                self.log.push(ContactEvent { t, tire: k, landing: false });
                self.tires[k] = TireState::Off { compressed };
                self.first_max_pending[k] = false;
                if self.first_landing.is_some() {
                    self.liftoffs += 1;
                }
                self.switches += 1;
            }
            EventKind::Land(k) | EventKind::Regrip(k) => {
                self.log.push(ContactEvent { t, tire: k, landing: true });
                self.tires[k] = TireState::Contact;
                self.switches += 1;
                if self.waiting[k] && self.arc_until.is_none() {
                    self.waiting[k] = false;
                    self.first_max_pending[k] = true;
                    self.first_landing.get_or_insert(t);
                    if !self.waiting.iter().any(|w| *w) {
                        self.touchdown = Some(t);
                    }
                }
            }
            EventKind::Clear(k) => self.tires[k] = TireState::Off { compressed: false },
            EventKind::FirstMax(k) => {
                self.first_max_pending[k] = false;
            }
        }
        self.open_tire_window(t);
    }

    /// Opens the minimum-tire-force window at `t` once Stage III has begun
    /// and every landed tire has passed its first force maximum.
    fn open_tire_window(&mut self, t: f64) {
        if self.tire_window_from.is_none() && self.touchdown.is_some() && !self.first_max_pending.iter().any(|p| *p) {
            self.tire_window_from = Some(t);
        }
    }

    /// Whether the minimum-tire-force window is open.
    pub fn tire_window(&self) -> bool {
        self.tire_window_from.is_some()
    }
}
