//! The space model's bridge: every member of a simply supported deck, in
//! harmonics along the span (docs/model.md#space-model).
//!
//! Member j (centreline `y_j`) deflects `w_j` and twists `φ_j`; the
//! connection couples neighbours (a transverse slab, shear hinges, or a
//! rigid cross-section). Per harmonic `sin(k_n x)`, `k_n = nπ/L`, the deck
//! DOFs `d_n = [w_1, φ_1, .., w_G, φ_G]` are written `d_n = T c` (T: a basis
//! of the constraints' null space, the identity for a slab), and
//! `(k⁴ B + k² S + K₀) c = ω² M c` per unit length gives the deck modes
//! `(n, r)`, sorted by frequency for the coupled assembly.
//!
//! The static moment of a wheel load (for the mode-acceleration moment) is
//! the series `G_j(x, y) = Σ_n (2/L) EI_j k_n² sin(k_n x_o) sin(k_n x) w_j(n)`,
//! whose terms are the single-beam terms `s_n` times a share
//! `c_n = EI_j k_n⁴ w_j(n)`. For large `k`, `c_n = c_∞ + c_2 / k² + O(k⁻⁴)`
//! with `c_∞`, `c_2` from a singular-perturbation expansion of
//! `(k⁴ B + k² S + K₀)⁻¹` (derived in docs/model.md#member-moments): both are subtracted
//! with the closed-form sums `Σ s_n` (the moment triangle) and `Σ s_n / k_n²`
//! (the beam's deflection), so that the rest falls like `n⁻⁶` and is summed
//! until its tail is below [`TAIL_TOLERANCE`] of the span.
//!
//! What the physics assumes (positive masses, torsion that holds the
//! motions no member's bending holds) is checked while the deck is built:
//! a deck that breaks it is a [`SolveError::Model`], not a panic.

use super::bridge::{static_moment_influence, Bridge, DeadLoad};
use crate::error::SolveError;
use crate::linalg::{
    backward_solve as backward, cholesky, cholesky_in_place, cholesky_solve, forward_solve as forward, sym_eigen,
};
use crate::scenario::{BridgeSpec, Connection, Scenario, SpaceDeck};
use std::f64::consts::PI;
use std::sync::Mutex;

/// Most harmonics summed beyond the asymptotic switch for one static
/// influence (never reached in the bundled decks: the tail is checked, and a
/// tail still above [`TAIL_TOLERANCE`] there is an error).
const MAX_STATIC_HARMONICS: usize = 400_000;

/// The expansion `c_∞ + c_2/k²` replaces the plain terms once `c_2/k²` is
/// below this fraction of the largest share: its first neglected term,
/// `O(k⁻⁴)`, is then about its square (1e-4) of the share, and the
/// remainder solved beyond the switch carries it exactly.
const EXPANSION_SWITCH: f64 = 0.01;

/// The remainder series stops when its estimated tail is below this
/// fraction of `L` times the largest share (the moment influence is of
/// order `L`): some 50 ulps, below anything the moment shows.
const TAIL_TOLERANCE: f64 = 1e-14;

/// Terms in a row whose tail is below [`TAIL_TOLERANCE`] before the series
/// stops: `sin(k x_o) sin(k x)` can make one term vanish by itself, so one
/// small term does not show that the tail is small.
const QUIET_TERMS: usize = 4;

/// The remainder's terms fall like `n^-DECAY_POWER` (the expansion takes
/// the leading parts off the `n⁻²` series): the tail beyond `n`,
/// `Σ_{m>n} m⁻⁶ ≈ n⁻⁵ / 5`, is `n / 5` times the last term.
const DECAY_POWER: f64 = 6.0;

/// A floor under the largest share `c_∞` in the relative tests, so that a
/// wheel line carried by no member (all `c_∞` zero) divides by no zero.
const TINY_SHARE: f64 = 1e-300;

/// Eigenvalues of the bending matrix B below this fraction of its largest
/// are motions that bend no member: B is EI on the deflections and exactly
/// singular on the rest, where rounding leaves some 1e-16 of the largest.
const NULL_BENDING: f64 = 1e-10;

/// A [`SolveError::Model`] about the deck.
fn model_error(what: impl Into<String>) -> SolveError {
    SolveError::Model { what: what.into() }
}

/// The harmonic deck of `deck.method = "harmonic"` (docs/model.md#space-model).
#[derive(Debug)]
pub struct HarmonicDeck {
    span: f64,
    x_out: f64,
    y: Vec<f64>,
    connection: Connection,
    ei: Vec<f64>,
    /// Reduced coordinates per harmonic.
    nc: usize,
    /// Constraint basis, 2G × nc, row-major.
    t: Vec<f64>,
    /// Reduced matrices per unit length (nc × nc): bending (× k⁴), torsion (× k²), slab, mass.
    br: Vec<f64>,
    sr: Vec<f64>,
    k0r: Vec<f64>,
    /// Deck modes, sorted by frequency: harmonic number, physical shape `T ψ` (2G).
    harmonic: Vec<usize>,
    shapes: Vec<Vec<f64>>,
    mass: Vec<f64>,
    omega: Vec<f64>,
    xi: Vec<f64>,
    /// Member index (0-based) of each probe rank: rank 0 is `deck.girder`.
    order: Vec<usize>,
    section: Vec<Vec<f64>>,
    curvature: Vec<Vec<f64>>,
    asym: Asymptote,
    /// Static influences already summed, per wheel point (x, y) bits: one value per member.
    memo: Mutex<Vec<Memo>>,
    /// Everything the static influences depend on, as bits (span, section,
    /// centrelines, connection, rigidities and the reduced matrices): the
    /// key of [`SHARED`], under which models of the same deck share them.
    identity: Vec<u64>,
    /// Per member (deck order): mass per length (kg/m), neutral axis to
    /// bottom fibre (m), design moment (N·m).
    member_mass: Vec<f64>,
    y_bottom: Vec<Option<f64>>,
    design_moment: Vec<Option<f64>>,
    dead_load: DeadLoad,
    /// Deck edges on the lateral axis, m.
    extent: (f64, f64),
}

/// The large-k expansion of one wheel load: `c_∞`, `c_2` per member, and
/// the residual of the truncated expansion `k⁻² u₀ + k⁻⁴ u₁ + k⁻⁶ u₂`,
/// `A(k) u_asym − f = k⁻⁴ r₄ + k⁻⁶ r₆` (exact), from which the remainder
/// `δ = u − u_asym` is solved directly: computing `c_n − c_∞ − c_2/k²` by
/// subtraction would leave only rounding once it is below `ε k²`.
#[derive(Debug)]
struct Expansion {
    cinf: Vec<f64>,
    c2: Vec<f64>,
    r4: Vec<f64>,
    r6: Vec<f64>,
}

/// A summed static influence: the wheel point's (x, y) bits and one value per member.
type Memo = ((u64, u64), Vec<f64>);

/// Static influences shared between the models of one deck: a sampled
/// sweep builds a new model per truck on the same deck, and each wheel
/// point's series (some 700 harmonics, a 10 × 10 Cholesky each) was 45 M
/// of a fresh 20 m T-beam deck scenario's ~300 M instructions, paid twice
/// (the plausibility checks build the model too). Keyed by the deck's
/// whole [`HarmonicDeck::identity`] (compared in full, not hashed), so a
/// deck that differs in any input of the series never shares; the
/// oldest deck is dropped beyond [`SHARED_DECKS`].
static SHARED: Mutex<Vec<(Vec<u64>, Vec<Memo>)>> = Mutex::new(Vec::new());

/// Decks whose influences [`SHARED`] keeps.
const SHARED_DECKS: usize = 16;

/// What the large-k expansion needs: the null space Z of B (columns,
/// nc × p), (Zᵀ S Z)⁻¹ factor, and the pseudo-inverse of B.
#[derive(Debug)]
struct Asymptote {
    p: usize,
    z: Vec<f64>,
    sz_chol: Vec<f64>,
    bplus: Vec<f64>,
}

fn mat_vec(a: &[f64], rows: usize, cols: usize, x: &[f64]) -> Vec<f64> {
    (0..rows).map(|i| (0..cols).map(|j| a[i * cols + j] * x[j]).sum()).collect()
}

/// `Tᵀ X T` for a 2G × 2G matrix X (row-major) and T (2G × nc).
fn reduce(t: &[f64], x: &[f64], n2: usize, nc: usize) -> Vec<f64> {
    let mut xt = vec![0.0; n2 * nc];
    for i in 0..n2 {
        for k in 0..n2 {
            let a = x[i * n2 + k];
            if a != 0.0 {
                for c in 0..nc {
                    xt[i * nc + c] += a * t[k * nc + c];
                }
            }
        }
    }
    let mut r = vec![0.0; nc * nc];
    for i in 0..n2 {
        for a in 0..nc {
            let tia = t[i * nc + a];
            if tia != 0.0 {
                for b in 0..nc {
                    r[a * nc + b] += tia * xt[i * nc + b];
                }
            }
        }
    }
    // Exactly symmetric, whatever the summation order.
    for a in 0..nc {
        for b in 0..a {
            let m = 0.5 * (r[a * nc + b] + r[b * nc + a]);
            r[a * nc + b] = m;
            r[b * nc + a] = m;
        }
    }
    r
}

/// Deflection at `x` of a simply supported beam of span `l` and EI = 1 under
/// a unit load at `a` (m/N·m²): `Σ (2/L) sin(k x) sin(k a) / k⁴`.
pub fn unit_beam_deflection(l: f64, x: f64, a: f64) -> f64 {
    if a <= 0.0 || a >= l || x <= 0.0 || x >= l {
        return 0.0;
    }
    let (x, a) = if x <= a { (x, a) } else { (l - x, l - a) };
    let b = l - a;
    b * x * (l * l - b * b - x * x) / (6.0 * l)
}

/// Decks already built, by everything [`HarmonicDeck::new`] reads of a
/// scenario: a sampled sweep builds a model per truck on one deck (and its
/// plausibility checks a second), and the deck's modes per harmonic were
/// ~10 % of a fresh 20 m T-beam deck scenario. A deck differing in any
/// input (a sampled bridge damping, say) is built anew; the oldest is
/// dropped beyond [`SHARED_DECKS`].
static DECKS: Mutex<Vec<(String, std::sync::Arc<HarmonicDeck>)>> = Mutex::new(Vec::new());

impl HarmonicDeck {
    /// [`Self::new`], shared with every other model of the same deck
    /// (see [`DECKS`]): the same value, built once.
    pub fn shared(sc: &Scenario) -> Result<std::sync::Arc<Self>, SolveError> {
        // Every input of `new`: the deck's members and connection, the
        // bridge table (span, modes, damping, frequency cap, dead loads),
        // the member positions and studied girder, the section, gravity.
        let key = format!(
            "{:?}|{:?}|{:?}|{:x}|{:x}",
            sc.bridge_model,
            sc.bridge,
            sc.deck,
            sc.output.x.to_bits(),
            sc.solver.gravity.to_bits()
        );
        // A poisoned lock only means another worker panicked while pushing: the decks are still sound.
        let decks = || DECKS.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, d)) = decks().iter().find(|(k, _)| *k == key) {
            return Ok(d.clone());
        }
        let d = std::sync::Arc::new(Self::new(sc)?);
        let mut all = decks();
        if !all.iter().any(|(k, _)| *k == key) {
            if all.len() >= SHARED_DECKS {
                all.remove(0);
            }
            all.push((key, d.clone()));
        }
        Ok(d)
    }

    /// The deck of scenario `sc` (`deck.method = "harmonic"`); an error if
    /// its bridge model is not the deck, or the deck breaks an assumption
    /// of the physics.
    pub fn new(sc: &Scenario) -> Result<Self, SolveError> {
        let BridgeSpec::Deck(d) = &sc.bridge_model else {
            return Err(model_error("the harmonic deck needs deck.method = \"harmonic\""));
        };
        // The superimposed dead load vibrates with every member it loads
        // (its mass load / g beside the member's own); the dead-load
        // moment keeps counting it as a load, from the members' own mass.
        let pavement = super::bridge::pavement_mass(sc);
        let with_pavement;
        let vibrating = if pavement == 0.0 {
            d.as_ref()
        } else {
            let mut p = d.as_ref().clone();
            p.mass.iter_mut().for_each(|m| *m += pavement);
            with_pavement = p;
            &with_pavement
        };
        let mut deck = Self::build(
            vibrating,
            &sc.deck.positions,
            sc.deck.girder,
            sc.bridge.span,
            sc.output.x,
            sc.bridge.modes,
            |w| sc.bridge.damping.ratio(w),
            sc.bridge.max_frequency_hz,
        )?;
        deck.dead_load = DeadLoad::of(sc);
        deck.member_mass.clone_from(&d.mass);
        Ok(deck)
    }

    /// The deck of members `d` at centrelines `y` (m), studied member
    /// `girder` (0-based), span `l`, section `x_out`, `harmonics` harmonics,
    /// modal damping `xi(ω)`, modes above `max_hz` dropped (the lowest kept);
    /// its dead load is the members' self weight alone.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        d: &SpaceDeck,
        y: &[f64],
        girder: usize,
        l: f64,
        x_out: f64,
        harmonics: usize,
        xi: impl Fn(f64) -> f64,
        max_hz: Option<f64>,
    ) -> Result<Self, SolveError> {
        let g = y.len();
        let n2 = 2 * g;
        let (nc, t) = constraint_basis(d.connection, y);
        let [bd, sd, md, kslab] = member_matrices(d, y);
        let br = reduce(&t, &bd, n2, nc);
        let sr = reduce(&t, &sd, n2, nc);
        let k0r = reduce(&t, &kslab, n2, nc);
        let mr = reduce(&t, &md, n2, nc);
        let total_mass: f64 = d.mass.iter().sum();

        // Deck modes per harmonic: K ψ = ω² M ψ through M = L Lᵀ.
        let lm = cholesky(&mr, nc)
            .ok_or_else(|| model_error("the deck's mass matrix is not positive definite (every mass must be > 0)"))?;
        let mut modes: Vec<(f64, usize, usize, Vec<f64>)> = Vec::new();
        for n in 1..=harmonics {
            let k = n as f64 * PI / l;
            let kn: Vec<f64> = (0..nc * nc).map(|i| k.powi(4) * br[i] + k * k * sr[i] + k0r[i]).collect();
            // C = L⁻¹ K L⁻ᵀ, column by column.
            let mut linv_k = kn.clone();
            for c in 0..nc {
                let mut col: Vec<f64> = (0..nc).map(|i| linv_k[i * nc + c]).collect();
                forward(&lm, nc, &mut col);
                for i in 0..nc {
                    linv_k[i * nc + c] = col[i];
                }
            }
            let mut cm = vec![0.0; nc * nc];
            for r in 0..nc {
                let mut row: Vec<f64> = (0..nc).map(|j| linv_k[r * nc + j]).collect();
                forward(&lm, nc, &mut row);
                for j in 0..nc {
                    cm[r * nc + j] = row[j];
                }
            }
            let (vals, vecs) = sym_eigen(&cm, nc)
                .ok_or_else(|| model_error(format!("the eigendecomposition of deck harmonic {n} failed")))?;
            for r in 0..nc {
                let mut psi: Vec<f64> = vecs[r * nc..(r + 1) * nc].to_vec();
                backward(&lm, nc, &mut psi);
                let scale = total_mass.sqrt();
                let mut shape = mat_vec(&t, n2, nc, &psi);
                // A sign fixed by the shape, not by the eigen-solver: the largest entry positive.
                let big = shape.iter().copied().fold(0.0f64, |b, v| if v.abs() > b.abs() { v } else { b });
                let sign = if big < 0.0 { -1.0 } else { 1.0 };
                for v in &mut shape {
                    *v *= sign * scale;
                }
                modes.push((vals[r].max(0.0).sqrt(), n, r, shape));
            }
        }
        modes.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        if let Some(f) = max_hz {
            let keep = modes.iter().filter(|m| m.0 / (2.0 * PI) <= f).count().max(1);
            modes.truncate(keep);
        }
        let mut order = vec![girder];
        order.extend((0..g).filter(|&j| j != girder));
        let mut deck = HarmonicDeck {
            span: l,
            x_out,
            y: y.to_vec(),
            connection: d.connection,
            ei: d.ei.clone(),
            nc,
            harmonic: modes.iter().map(|m| m.1).collect(),
            mass: vec![0.5 * l * total_mass; modes.len()],
            omega: modes.iter().map(|m| m.0).collect(),
            xi: modes.iter().map(|m| xi(m.0)).collect(),
            shapes: modes.into_iter().map(|m| m.3).collect(),
            asym: Asymptote::new(&br, &sr, nc)?,
            t,
            br,
            sr,
            k0r,
            order,
            section: Vec::new(),
            curvature: Vec::new(),
            memo: Mutex::new(Vec::new()),
            identity: Vec::new(),
            member_mass: d.mass.clone(),
            y_bottom: d.y_bottom.clone(),
            design_moment: d.design_moment.clone(),
            dead_load: DeadLoad::self_weight(x_out, l),
            extent: crate::distribution::lateral_extent(y, Some(d.overhang))
                .ok_or_else(|| model_error("the deck has no members"))?,
        };
        deck.identity = {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
            let mut id = vec![l.to_bits(), x_out.to_bits(), nc as u64, g as u64];
            id.extend(format!("{:?}", deck.connection).bytes().map(u64::from));
            for part in [&deck.y, &deck.ei, &deck.t, &deck.br, &deck.sr, &deck.k0r] {
                id.push(part.len() as u64);
                id.extend(bits(part));
            }
            id
        };
        for &j in &deck.order {
            let sec: Vec<f64> = (0..deck.omega.len())
                .map(|m| (deck.harmonic[m] as f64 * PI * x_out / l).sin() * deck.shapes[m][2 * j])
                .collect();
            let curv: Vec<f64> = sec
                .iter()
                .enumerate()
                .map(|(m, s)| deck.ei[j] * (deck.harmonic[m] as f64 * PI / l).powi(2) * s)
                .collect();
            deck.section.push(sec);
            deck.curvature.push(curv);
        }
        Ok(deck)
    }

    /// Number of members G.
    pub fn n_members(&self) -> usize {
        self.y.len()
    }

    /// The wheel influence vector `N(y)` on `[w_1, φ_1, .., w_G, φ_G]` (docs/model.md#wheel-influence).
    pub fn wheel_vector(&self, y: f64) -> Vec<f64> {
        let g = self.y.len();
        let mut v = vec![0.0; 2 * g];
        let slab = matches!(self.connection, Connection::Slab { .. });
        if slab && g >= 2 && y > self.y[0] && y < self.y[g - 1] {
            let j = self.y.windows(2).position(|w| y <= w[1]).expect("inside the outer centrelines");
            let s = self.y[j + 1] - self.y[j];
            let u = (y - self.y[j]) / s;
            v[2 * j] = 1.0 - 3.0 * u * u + 2.0 * u.powi(3);
            v[2 * j + 1] = s * (u - 2.0 * u * u + u.powi(3));
            v[2 * j + 2] = 3.0 * u * u - 2.0 * u.powi(3);
            v[2 * j + 3] = s * (u.powi(3) - u * u);
            return v;
        }
        // The rigid strip of the member that owns y (joint lines half-way).
        let j = (0..g.saturating_sub(1)).filter(|&j| y > 0.5 * (self.y[j] + self.y[j + 1])).count();
        v[2 * j] = 1.0;
        v[2 * j + 1] = y - self.y[j];
        v
    }

    /// Reduced load `Tᵀ N(y)`.
    fn reduced_load(&self, y: f64) -> Vec<f64> {
        let n = self.wheel_vector(y);
        (0..self.nc).map(|c| n.iter().enumerate().map(|(i, v)| v * self.t[i * self.nc + c]).sum()).collect()
    }

    /// Deflection `w_j` of every member under a unit load `sin(k x) N(y)` per unit
    /// length with `k = n π / L` (harmonic `n` alone, statics), m per N/m.
    fn harmonic_deflections(&self, k: f64, f: &[f64]) -> Result<Vec<f64>, SolveError> {
        let nc = self.nc;
        let a: Vec<f64> = (0..nc * nc).map(|i| k.powi(4) * self.br[i] + k * k * self.sr[i] + self.k0r[i]).collect();
        let l = cholesky(&a, nc).ok_or_else(|| not_definite(k * self.span / PI))?;
        let mut u = f.to_vec();
        cholesky_solve(&l, nc, &mut u);
        Ok((0..self.y.len()).map(|j| (0..nc).map(|c| self.t[2 * j * nc + c] * u[c]).sum()).collect())
    }

    /// Member j's share `c_n = EI_j k_n⁴ w_j(n)` of harmonic `n` (1-based) under a
    /// wheel line at `y`: the static transverse distribution of that harmonic
    /// (for n = 1 and a slab deck, the influence ordinate of the methods of docs/model.md#distribution).
    pub fn harmonic_share(&self, n: usize, y: f64) -> Result<Vec<f64>, SolveError> {
        let k = n as f64 * PI / self.span;
        let w = self.harmonic_deflections(k, &self.reduced_load(y))?;
        Ok(w.iter().zip(&self.ei).map(|(w, ei)| ei * k.powi(4) * w).collect())
    }

    /// The limits `c_∞` and the `1/k²` coefficients `c_2` of every member's
    /// share for a wheel line at `y` (see the module doc).
    pub fn share_asymptote(&self, y: f64) -> (Vec<f64>, Vec<f64>) {
        self.asym.expand(self, &self.reduced_load(y))
    }

    /// Static moment at the section of every member (by member index) under
    /// a unit load at `(x, y)`: the converged series `G_j(x, y)`, m. NaN
    /// where the series cannot be summed (a wheel point the model build did
    /// not [`Bridge::prepare`]: those fail the build instead).
    pub fn influences(&self, x: f64, y: f64) -> Vec<f64> {
        self.try_influences(x, y).unwrap_or_else(|_| vec![f64::NAN; self.y.len()])
    }

    /// [`Self::influences`], or why the series cannot be summed.
    pub fn try_influences(&self, x: f64, y: f64) -> Result<Vec<f64>, SolveError> {
        let key = (x.to_bits(), y.to_bits());
        // A poisoned lock only means another worker panicked while pushing: the values are still sound.
        let memo = || self.memo.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, v)) = memo().iter().find(|(k, _)| *k == key) {
            return Ok(v.clone());
        }
        let shared = || SHARED.lock().unwrap_or_else(|e| e.into_inner());
        let known = shared()
            .iter()
            .find(|(id, _)| *id == self.identity)
            .and_then(|(_, m)| m.iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone()));
        let v = match known {
            Some(v) => v,
            None => {
                let v = self.sum_influences(x, y)?;
                let mut all = shared();
                match all.iter_mut().find(|(id, _)| *id == self.identity) {
                    Some((_, m)) => m.push((key, v.clone())),
                    None => {
                        if all.len() >= SHARED_DECKS {
                            all.remove(0);
                        }
                        all.push((self.identity.clone(), vec![(key, v.clone())]));
                    }
                }
                v
            }
        };
        memo().push((key, v.clone()));
        Ok(v)
    }

    fn sum_influences(&self, x: f64, y: f64) -> Result<Vec<f64>, SolveError> {
        let g = self.y.len();
        let l = self.span;
        if x <= 0.0 || x >= l {
            return Ok(vec![0.0; g]);
        }
        let f = self.reduced_load(y);
        let ex = self.asym.expansion(self, &f);
        let (cinf, c2) = (&ex.cinf, &ex.c2);
        let cs = cinf.iter().fold(0.0f64, |m, c| m.max(c.abs())).max(TINY_SHARE);
        // Below n1 the expansion is not yet accurate (c₂/k² above 1 % of the
        // share): sum the plain terms there, the expanded remainder beyond.
        let n1 = c2
            .iter()
            .map(|c| ((c.abs() / (EXPANSION_SWITCH * cs)).sqrt() * l / PI).ceil())
            .fold(1.0f64, f64::max)
            .min(MAX_STATIC_HARMONICS as f64) as usize;
        let nc = self.nc;
        let mut a = vec![0.0; nc * nc];
        let mut u = vec![0.0; nc];
        let mut sum = vec![0.0; g];
        let (mut p0, mut p2) = (0.0, 0.0);
        let mut quiet = 0;
        let mut tail = f64::INFINITY;
        for n in 1..=n1 + MAX_STATIC_HARMONICS {
            let k = n as f64 * PI / l;
            let (k2, k4) = (k * k, k.powi(4));
            for i in 0..nc * nc {
                a[i] = k4 * self.br[i] + k2 * self.sr[i] + self.k0r[i];
            }
            if !cholesky_in_place(&mut a, nc) {
                return Err(not_definite(n as f64));
            }
            let s = 2.0 / l * (k * self.x_out).sin() * (k * x).sin() / k2;
            if n < n1 {
                u.copy_from_slice(&f);
                cholesky_solve(&a, nc, &mut u);
                for j in 0..g {
                    let w: f64 = (0..nc).map(|c| self.t[2 * j * nc + c] * u[c]).sum();
                    sum[j] += self.ei[j] * k4 * w * s;
                }
                p0 += s;
                p2 += s / k2;
                continue;
            }
            // δ = −A⁻¹ (k⁻⁴ r₄ + k⁻⁶ r₆): the remainder itself, to full relative accuracy.
            for c in 0..nc {
                u[c] = -(ex.r4[c] / k4 + ex.r6[c] / (k4 * k2));
            }
            cholesky_solve(&a, nc, &mut u);
            let mut env = 0.0f64;
            for j in 0..g {
                let w: f64 = (0..nc).map(|c| self.t[2 * j * nc + c] * u[c]).sum();
                let rem = self.ei[j] * k4 * w;
                sum[j] += rem * s;
                env = env.max(rem.abs());
            }
            // Terms fall like n⁻⁶: the tail beyond n is about n/5 times the last term's bound.
            tail = env * 2.0 / (l * k2) * n as f64 / (DECAY_POWER - 1.0);
            quiet = if tail < TAIL_TOLERANCE * l * cs { quiet + 1 } else { 0 };
            if quiet >= QUIET_TERMS {
                break;
            }
        }
        // Out of harmonics with the last tail still above the tolerance: the
        // series has not settled, and a truncated sum would be a wrong moment.
        if quiet == 0 {
            return Err(model_error(format!(
                "the static moment of a wheel at x = {x} m, y = {y} m does not settle within {} \
                 harmonics (its tail is {tail:.3e} m, against {:.3e} m)",
                n1 + MAX_STATIC_HARMONICS,
                TAIL_TOLERANCE * l * cs
            )));
        }
        let (cinf, c2) = (&ex.cinf, &ex.c2);
        let tri = static_moment_influence(l, self.x_out, x) - p0;
        let quad = unit_beam_deflection(l, self.x_out, x) - p2;
        Ok((0..g).map(|j| sum[j] + cinf[j] * tri + c2[j] * quad).collect())
    }
}

/// The deck's stiffness of harmonic `n` is not positive definite (its
/// members' EI and GJ are > 0, so only a deck far outside any bridge's
/// proportions gets here).
fn not_definite(n: f64) -> SolveError {
    model_error(format!("the deck's stiffness of harmonic {n:.0} is not positive definite"))
}

impl Asymptote {
    fn new(br: &[f64], sr: &[f64], nc: usize) -> Result<Self, SolveError> {
        let (vals, vecs) = sym_eigen(br, nc)
            .ok_or_else(|| model_error("the eigendecomposition of the deck's bending matrix failed"))?;
        let top = vals.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let null: Vec<usize> = (0..nc).filter(|&i| vals[i] <= NULL_BENDING * top).collect();
        let p = null.len();
        let mut z = vec![0.0; nc * p];
        for (c, &i) in null.iter().enumerate() {
            for r in 0..nc {
                z[r * p + c] = vecs[i * nc + r];
            }
        }
        let mut bplus = vec![0.0; nc * nc];
        for i in (0..nc).filter(|i| !null.contains(i)) {
            let v = &vecs[i * nc..(i + 1) * nc];
            for a in 0..nc {
                for b in 0..nc {
                    bplus[a * nc + b] += v[a] * v[b] / vals[i];
                }
            }
        }
        // Zᵀ S Z: torsion alone holds the motions that do not bend any member.
        let mut sz = vec![0.0; p * p];
        for a in 0..p {
            for b in 0..p {
                let mut s = 0.0;
                for r in 0..nc {
                    for c in 0..nc {
                        s += z[r * p + a] * sr[r * nc + c] * z[c * p + b];
                    }
                }
                sz[a * p + b] = s;
            }
        }
        let sz_chol = if p == 0 {
            Vec::new()
        } else {
            cholesky(&sz, p).ok_or_else(|| {
                model_error("the members' torsion does not hold the motions that bend no member (IT must be > 0)")
            })?
        };
        Ok(Asymptote { p, z, sz_chol, bplus })
    }

    /// `(c_∞, c_2)` per member for the reduced load `f`: the `k⁻⁴` and `k⁻⁶`
    /// terms of `u = (k⁴ B + k² S + K₀)⁻¹ f = k⁻² u₀ + k⁻⁴ u₁ + k⁻⁶ u₂ + …`
    /// (`B u₀ = 0`, `B u₁ + S u₀ = f`, `B u₂ + S u₁ + K₀ u₀ = 0`, each solvable
    /// on Z's complement), read on the members' deflections.
    fn expand(&self, deck: &HarmonicDeck, f: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let e = self.expansion(deck, f);
        (e.cinf, e.c2)
    }

    /// The expansion's terms for the reduced load `f`; see [`Expansion`].
    fn expansion(&self, deck: &HarmonicDeck, f: &[f64]) -> Expansion {
        let nc = deck.nc;
        let p = self.p;
        let zt = |v: &[f64]| -> Vec<f64> { (0..p).map(|a| (0..nc).map(|r| self.z[r * p + a] * v[r]).sum()).collect() };
        let zmul =
            |a: &[f64]| -> Vec<f64> { (0..nc).map(|r| (0..p).map(|c| self.z[r * p + c] * a[c]).sum()).collect() };
        let solve_sz = |mut b: Vec<f64>| -> Vec<f64> {
            if p > 0 {
                cholesky_solve(&self.sz_chol, p, &mut b);
            }
            b
        };
        let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x + s * y).collect() };
        let u0 = zmul(&solve_sz(zt(f)));
        let s_u0 = mat_vec(&deck.sr, nc, nc, &u0);
        let k0_u0 = mat_vec(&deck.k0r, nc, nc, &u0);
        let u1p = mat_vec(&self.bplus, nc, nc, &add(f, &s_u0, -1.0));
        let s_u1p = mat_vec(&deck.sr, nc, nc, &u1p);
        let a1: Vec<f64> = solve_sz(zt(&add(&s_u1p, &k0_u0, 1.0))).into_iter().map(|v| -v).collect();
        let u1 = add(&u1p, &zmul(&a1), 1.0);
        let s_u1 = mat_vec(&deck.sr, nc, nc, &u1);
        let r2: Vec<f64> = add(&s_u1, &k0_u0, 1.0).into_iter().map(|v| -v).collect();
        let u2 = mat_vec(&self.bplus, nc, nc, &r2);
        let w = |u: &[f64], j: usize| -> f64 { (0..nc).map(|c| deck.t[2 * j * nc + c] * u[c]).sum() };
        let g = deck.y.len();
        let s_u2 = mat_vec(&deck.sr, nc, nc, &u2);
        let k0_u1 = mat_vec(&deck.k0r, nc, nc, &u1);
        Expansion {
            cinf: (0..g).map(|j| deck.ei[j] * w(&u1, j)).collect(),
            c2: (0..g).map(|j| deck.ei[j] * w(&u2, j)).collect(),
            r4: add(&s_u2, &k0_u1, 1.0),
            r6: mat_vec(&deck.k0r, nc, nc, &u2),
        }
    }
}

/// The deck's matrices per unit length on `[w_1, φ_1, .., w_G, φ_G]` for
/// members at centrelines `y` (m), row-major 2G × 2G: bending EI (× k⁴),
/// torsion GJ (× k²), mass, and the transverse slab's stiffness.
fn member_matrices(d: &SpaceDeck, y: &[f64]) -> [Vec<f64>; 4] {
    let g = y.len();
    let n2 = 2 * g;
    let mut bd = vec![0.0; n2 * n2];
    let mut sd = vec![0.0; n2 * n2];
    let mut md = vec![0.0; n2 * n2];
    for j in 0..g {
        bd[2 * j * n2 + 2 * j] = d.ei[j];
        sd[(2 * j + 1) * n2 + 2 * j + 1] = d.gj[j];
        md[2 * j * n2 + 2 * j] = d.mass[j];
        md[(2 * j + 1) * n2 + 2 * j + 1] = d.polar[j];
    }
    let mut kslab = vec![0.0; n2 * n2];
    if let Connection::Slab { d: dd } = d.connection {
        for j in 0..g.saturating_sub(1) {
            let s = y[j + 1] - y[j];
            let c = dd / s.powi(3);
            let e = [
                [12.0, 6.0 * s, -12.0, 6.0 * s],
                [6.0 * s, 4.0 * s * s, -6.0 * s, 2.0 * s * s],
                [-12.0, -6.0 * s, 12.0, -6.0 * s],
                [6.0 * s, 2.0 * s * s, -6.0 * s, 4.0 * s * s],
            ];
            let dofs = [2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3];
            for (a, &ra) in dofs.iter().enumerate() {
                for (b, &rb) in dofs.iter().enumerate() {
                    kslab[ra * n2 + rb] += c * e[a][b];
                }
            }
        }
    }
    [bd, sd, md, kslab]
}

/// The basis T (2G × nc, row-major) of the connection's constraints (docs/model.md#members).
fn constraint_basis(conn: Connection, y: &[f64]) -> (usize, Vec<f64>) {
    let g = y.len();
    let n2 = 2 * g;
    match conn {
        Connection::Slab { .. } => {
            let mut t = vec![0.0; n2 * n2];
            for i in 0..n2 {
                t[i * n2 + i] = 1.0;
            }
            (n2, t)
        }
        Connection::Rigid => {
            // w_j = W + (y_j − ȳ) Φ, φ_j = Φ (about the mean centreline: better conditioned).
            let ybar = y.iter().sum::<f64>() / g as f64;
            let mut t = vec![0.0; n2 * 2];
            for j in 0..g {
                t[2 * j * 2] = 1.0;
                t[2 * j * 2 + 1] = y[j] - ybar;
                t[(2 * j + 1) * 2 + 1] = 1.0;
            }
            (2, t)
        }
        Connection::Hinge => {
            // c = [w_1, φ_1..φ_G]; across the joint half-way between j and j+1,
            // w_{j+1} = w_j + (s/2)(φ_j + φ_{j+1}).
            let nc = g + 1;
            let mut t = vec![0.0; n2 * nc];
            t[0] = 1.0;
            for j in 0..g {
                t[(2 * j + 1) * nc + 1 + j] = 1.0;
            }
            for j in 0..g.saturating_sub(1) {
                let h = 0.5 * (y[j + 1] - y[j]);
                for c in 0..nc {
                    t[2 * (j + 1) * nc + c] = t[2 * j * nc + c];
                }
                t[2 * (j + 1) * nc + 1 + j] += h;
                t[2 * (j + 1) * nc + 2 + j] += h;
            }
            (nc, t)
        }
    }
}

impl Bridge for HarmonicDeck {
    fn n_modes(&self) -> usize {
        self.omega.len()
    }
    fn modal_mass(&self) -> &[f64] {
        &self.mass
    }
    fn omega(&self) -> &[f64] {
        &self.omega
    }
    fn xi(&self) -> &[f64] {
        &self.xi
    }
    fn shape_at(&self, x: f64, y: f64) -> Vec<f64> {
        if x <= 0.0 || x >= self.span {
            return vec![0.0; self.omega.len()];
        }
        let nv = self.wheel_vector(y);
        (0..self.omega.len())
            .map(|m| {
                let s = (self.harmonic[m] as f64 * PI * x / self.span).sin();
                s * nv.iter().zip(&self.shapes[m]).map(|(a, b)| a * b).sum::<f64>()
            })
            .collect()
    }
    fn members(&self) -> usize {
        self.y.len()
    }
    fn member(&self, m: usize) -> usize {
        self.order[m]
    }
    fn section_shape(&self, m: usize) -> &[f64] {
        &self.section[m]
    }
    fn curvature(&self, m: usize) -> &[f64] {
        &self.curvature[m]
    }
    fn static_moment_influence(&self, m: usize, x: f64, y: f64) -> f64 {
        self.influences(x, y)[self.order[m]]
    }
    fn static_moment(&self, m: usize, loads: &[(f64, f64, f64)]) -> f64 {
        loads.iter().map(|&(x, y, t)| t * self.influences(x, y)[self.order[m]]).sum()
    }
    fn span(&self) -> f64 {
        self.span
    }
    fn flexural_rigidity(&self, m: usize) -> f64 {
        self.ei[self.order[m]]
    }
    fn load_share(&self) -> f64 {
        1.0
    }
    fn prepare(&self, points: &[(f64, f64)]) -> Result<(), SolveError> {
        for &(x, y) in points {
            self.try_influences(x, y)?;
        }
        Ok(())
    }
    fn design_moment(&self, j: usize) -> Option<f64> {
        self.design_moment[j]
    }
    fn dead_load_moment(&self, j: usize, g: f64) -> f64 {
        self.dead_load.moment(self.member_mass[j], g)
    }
    fn y_bottom(&self, j: usize) -> Option<f64> {
        self.y_bottom[j]
    }
    fn member_rigidity(&self, j: usize) -> f64 {
        self.ei[j]
    }
    fn lateral_extent(&self) -> Option<(f64, f64)> {
        Some(self.extent)
    }
}
