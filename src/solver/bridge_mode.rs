//! The bridge-mode signal (docs/model.md#bridge-mode): how much of the loaded
//! bridge's first mode the gauges' record carries. At the start of Stage III
//! the state, written in the modes of the contact set just after touchdown,
//! gives each pair its amplitude in every output; the bridge pair is the one
//! `f1_coupled_hz` reports. From then on, until the next contact event, the
//! member's moment carries `A_M e^{−ζ ω (t − t_III)} cos(…)` of that pair.

use super::contact::Contact;
use super::lti::ModalSystem;
use super::Response;
use crate::model::{ContactSet, Model, Probe};

/// The state at the start of Stage III, remembered by the driver.
#[derive(Debug, Clone, Default)]
pub struct Stage3Start {
    /// Contact set just after touchdown, displacements, velocities and the time (s).
    taken: Option<(ContactSet, Vec<f64>, Vec<f64>, f64)>,
}

impl Stage3Start {
    /// Remembers `(u, v)` at time `t` (s) with `contact`'s set, the first
    /// time `contact` is in Stage III; later calls change nothing. The
    /// driver calls it wherever the contact state may have entered Stage III.
    pub fn see(&mut self, contact: &Contact, u: &[f64], v: &[f64], t: f64) {
        if self.taken.is_none() && contact.in_stage3() {
            self.taken = Some((contact.mask(), u.to_vec(), v.to_vec(), t));
        }
    }

    /// The remembered contact set, displacements, velocities and time (s), if Stage III began.
    pub fn state(&self) -> Option<(ContactSet, &[f64], &[f64], f64)> {
        self.taken.as_ref().map(|(m, u, v, t)| (*m, &u[..], &v[..], *t))
    }
}

/// The bridge pair's amplitudes at the start of Stage III.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeMode {
    /// Damped frequency of the bridge pair, Hz (NaN: the contact set has no bridge pair).
    pub hz: f64,
    /// Per probed member rank: the pair's moment amplitude at the section, N·m.
    pub moment: Vec<f64>,
    /// Per probed member rank: the pair's band-limited acceleration amplitude, m/s².
    pub accel: Vec<f64>,
}

impl BridgeMode {
    /// No bridge pair (NaN everywhere) for the members of `model`.
    pub fn none(model: &Model) -> Self {
        let n = model.n_members();
        BridgeMode { hz: f64::NAN, moment: vec![f64::NAN; n], accel: vec![f64::NAN; n] }
    }

    /// The amplitudes of the bridge pair of `sys` (the diagonalised contact
    /// set) in displacements `u` and velocities `v`: the pair's weights
    /// `w_{q,j}` of [`ModalSystem::start`] (the complex amplitudes with the
    /// conjugate folded in, `Q = Re Σ w_j e^{λ_j τ}`), so that its amplitude
    /// in output q is `|w_{q,j}|` ([`ModalSystem::pair_weights`]).
    pub fn of_state(model: &Model, sys: &ModalSystem, u: &[f64], v: &[f64]) -> Self {
        let Some(j) = bridge_pair(sys).or_else(|| most_bridge_pair(sys)) else {
            return Self::none(model);
        };
        let n = model.n_members();
        let qs: Vec<usize> = (0..n)
            .map(|m| model.output(Probe::Moment(m)))
            .chain((0..n).map(|m| model.output(Probe::Accel(m))))
            .collect();
        let w = sys.pair_weights(u, v, j, &qs);
        BridgeMode {
            hz: sys.lam[j].im / (2.0 * std::f64::consts::PI),
            moment: w[..n].iter().map(|x| x.norm()).collect(),
            accel: w[n..].iter().map(|x| x.norm()).collect(),
        }
    }

    /// Writes the amplitudes into response `r` (and its members).
    pub fn fill(self, r: &mut Response) {
        r.bridge_mode_hz = self.hz;
        for (m, (a_m, a_a)) in r.members.iter_mut().zip(self.moment.into_iter().zip(self.accel)) {
            m.bridge_mode_moment = a_m;
            m.bridge_mode_accel = a_a;
        }
    }
}

/// The bridge pair of a diagonalised contact set (index into `sys.lam`):
/// the lowest-frequency oscillatory pair whose kinetic-energy share in the
/// bridge coordinates is at least 0.5 (the first of equal frequencies);
/// None when no pair qualifies.
pub fn bridge_pair(sys: &ModalSystem) -> Option<usize> {
    // Compared in Hz, as `f1_coupled_hz` reports them, so that both name the same pair.
    let hz = |j: usize| sys.lam[j].im / (2.0 * std::f64::consts::PI);
    let mut best: Option<usize> = None;
    for (j, (l, share)) in sys.lam.iter().zip(&sys.girder_share).enumerate() {
        if l.im > 0.0 && *share >= 0.5 && best.is_none_or(|b| hz(j) < hz(b)) {
            best = Some(j);
        }
    }
    best
}

/// Where no oscillatory pair has half its kinetic energy in the bridge (a
/// heavy truck on a light span), the pair with the largest share: the
/// bridge-mode signal's fallback (docs/model.md#bridge-mode). None without
/// an oscillatory pair.
pub fn most_bridge_pair(sys: &ModalSystem) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (j, (l, share)) in sys.lam.iter().zip(&sys.girder_share).enumerate() {
        if l.im > 0.0 && best.is_none_or(|b| *share > sys.girder_share[b]) {
            best = Some(j);
        }
    }
    best
}

/// Under the instant release: whether an obstacle of height `height` (m)
/// lies within the bumped tires' static compression, so that the wheel
/// never leaves the deck at t = 0+ and Stage III begins at once
/// (`t_touchdown_s = 0`; the signal is then the idealised instant unloading
/// by `kt h`), with that compression (the least over the bumped tires in
/// Stage I), m. The same rule as the contact state at t = 0+
/// ([`Contact::at_release`]).
pub fn wheel_stays_on_deck(model: &Model, height: f64) -> Result<(bool, f64), crate::error::SolveError> {
    let s1 = super::stage1(model, height)?;
    let stays = Contact::at_release(model, height, &s1.tire).touchdown == Some(0.0);
    let compression = model.bumped.iter().map(|&k| s1.tire[k] / model.tires[k].stiffness).fold(f64::INFINITY, f64::min);
    Ok((stays, compression))
}
