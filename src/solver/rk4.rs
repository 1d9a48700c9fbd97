//! The `rk4` integrator: the paper's fixed-step classical Runge–Kutta on the
//! first-order form of each contact configuration, kept as an independent
//! check on [`super::exact`]. Switching events are located inside the step
//! (a root of the event function along a partial RK4 step), peaks are
//! refined by a parabola through the three samples around a discrete maximum.

use super::bridge_mode::BridgeMode;
use super::contact::{Contact, EventFn};
use super::driver::{drive, OnArc, Propagator, SegEnd, IMMEDIATE_BAND};
use super::lti::ModalSystem;
use super::{coupled_first, tracks, Extrema, Response};
use crate::error::SolveError;
use crate::model::{Affine, ContactSet, Model, Probe};
use faer::Mat;

/// First-order dense form `u' = v, v' = Ak u + Ac v + g` of one configuration.
struct Dense {
    mask: ContactSet,
    n: usize,
    ak: Vec<f64>,
    ac: Vec<f64>,
    g: Vec<f64>,
    rows: Vec<Affine>,
    /// The roll-off arc's force per unit support and support rate, over
    /// the masses (`e_z / M`, `e_ż / M`), and the outputs' feedthrough of
    /// the support (docs/model.md#roll-off); empty for the instant release.
    arc_g: (Vec<f64>, Vec<f64>),
    arc_d: (Vec<f64>, Vec<f64>),
}

/// The support `(z, ż, z̈)` at time `t` of an arc, if one is under the tires then.
fn support(arc: Option<&OnArc>, t: f64) -> Option<(f64, f64, f64)> {
    arc.map(|a| a.support(t))
}

impl Dense {
    fn new(model: &Model, mask: ContactSet) -> Self {
        let n = model.ndof;
        let k = model.stiffness(mask);
        let c = model.damping(mask);
        let f = model.force(0.0);
        let ak = (0..n * n).map(|i| -k[i] / model.mass[i / n]).collect();
        let ac = (0..n * n).map(|i| -c[i] / model.mass[i / n]).collect();
        let g = (0..n).map(|i| f[i] / model.mass[i]).collect();
        let (arc_g, arc_d) = match model.release {
            crate::scenario::Release::RollOff(_) => {
                let (ez, ezd) = model.arc_forcing(mask);
                let over = |e: Vec<f64>| e.iter().zip(&model.mass).map(|(e, m)| e / m).collect();
                ((over(ez), over(ezd)), model.arc_feedthrough(mask))
            }
            crate::scenario::Release::Instant => Default::default(),
        };
        Dense { mask, n, ak, ac, g, rows: model.outputs(mask).rows, arc_g, arc_d }
    }

    /// `y' = f(y)` with the arc's support `sup = (z, ż, ·)` under the bumped tires, if any.
    fn deriv(&self, y: &[f64], dy: &mut [f64], sup: Option<(f64, f64, f64)>) {
        let n = self.n;
        let (u, v) = y.split_at(n);
        dy[..n].copy_from_slice(v);
        for i in 0..n {
            let rk = &self.ak[i * n..(i + 1) * n];
            let rc = &self.ac[i * n..(i + 1) * n];
            let mut s = self.g[i];
            if let Some((z, zd, _)) = sup {
                s += self.arc_g.0[i] * z + self.arc_g.1[i] * zd;
            }
            for j in 0..n {
                s += rk[j] * u[j] + rc[j] * v[j];
            }
            dy[n + i] = s;
        }
    }

    /// One RK4 step of length `h` from `y` at time `t`, the arc's support
    /// (if any) evaluated at the stages' times.
    #[allow(clippy::too_many_arguments)]
    fn step(&self, y: &[f64], t: f64, h: f64, arc: Option<&OnArc>, w: &mut Work, out: &mut [f64]) {
        let m = y.len();
        self.deriv(y, &mut w.k1, support(arc, t));
        for i in 0..m {
            w.tmp[i] = y[i] + 0.5 * h * w.k1[i];
        }
        self.deriv(&w.tmp, &mut w.k2, support(arc, t + 0.5 * h));
        for i in 0..m {
            w.tmp[i] = y[i] + 0.5 * h * w.k2[i];
        }
        self.deriv(&w.tmp, &mut w.k3, support(arc, t + 0.5 * h));
        for i in 0..m {
            w.tmp[i] = y[i] + h * w.k3[i];
        }
        self.deriv(&w.tmp, &mut w.k4, support(arc, t + h));
        for i in 0..m {
            out[i] = y[i] + h / 6.0 * (w.k1[i] + 2.0 * (w.k2[i] + w.k3[i]) + w.k4[i]);
        }
    }

    /// `d`-th derivative (0 or 1) of output `q` at state `y` with derivative
    /// `dy`, with the arc's support `sup = (z, ż, z̈)` if any.
    fn eval(&self, q: usize, d: u32, y: &[f64], dy: &[f64], sup: Option<(f64, f64, f64)>) -> f64 {
        let r = &self.rows[q];
        let base = match d {
            0 => r.constant + dot(&r.row, y),
            _ => dot(&r.row, dy),
        };
        match sup {
            None => base,
            Some((z, zd, zdd)) => {
                let (dz, dzd) = (self.arc_d.0[q], self.arc_d.1[q]);
                base + if d == 0 { dz * z + dzd * zd } else { dz * zd + dzd * zdd }
            }
        }
    }
}

struct Work {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The RK4 amplification factor `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`.
fn amplification(z: faer::c64) -> f64 {
    let one = faer::c64::new(1.0, 0.0);
    (one + z * (one + z * (one * 0.5 + z * (one / 6.0 + z / 24.0)))).norm()
}

/// Largest stable RK4 step for the stiffest configuration of `model`, s.
pub fn max_stable_step(model: &Model) -> Result<f64, SolveError> {
    let mut lams = Vec::new();
    let n = model.ndof;
    let mut masks = vec![model.all_contact()];
    let released = model.bumped.iter().fold(model.all_contact(), |m, k| m & !(1 << k));
    masks.push(released);
    for mask in masks {
        let d = Dense::new(model, mask);
        let a = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| {
            if i < n {
                if j == n + i {
                    1.0
                } else {
                    0.0
                }
            } else if j < n {
                d.ak[(i - n) * n + j]
            } else {
                d.ac[(i - n) * n + j - n]
            }
        });
        let ev = a.eigenvalues().map_err(|e| SolveError::Eigen { mask, why: format!("{e:?}") })?;
        super::lti::clear_avx_state();
        lams.extend(ev.into_iter().filter(|l| l.norm() > 0.0));
    }
    // Eigenvalues with |λ h| ≪ 1 (the rigid-body pivot of Stage II, whose
    // defective zero pair the eigensolver returns as ±O(√ε)) are integrated
    // accurately by RK4 whatever the sign of their rounding: only the
    // stiff end of the spectrum limits the step.
    let stable = |h: f64| lams.iter().filter(|l| l.norm() * h > 1e-2).all(|l| amplification(*l * h) <= 1.0 + 1e-12);
    let lmax = lams.iter().map(|l| l.norm()).fold(0.0, f64::max);
    let (mut lo, mut hi) = (0.0, 3.0 / lmax);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// A step well inside the stability limit, rounded down to 1, 2 or 5 × 10^k s.
pub fn suggested_step(max_stable: f64) -> f64 {
    let target = 0.5 * max_stable;
    let e = target.log10().floor();
    let base = 10f64.powf(e);
    [5.0, 2.0, 1.0].iter().map(|m| m * base).find(|s| *s <= target).unwrap_or(base)
}

/// Three-point record of one tracked function for parabolic peak refinement.
#[derive(Clone, Copy, Default)]
struct Tri {
    t: [f64; 3],
    f: [f64; 3],
    len: usize,
}

impl Tri {
    fn push(&mut self, t: f64, f: f64) {
        self.t = [self.t[1], self.t[2], t];
        self.f = [self.f[1], self.f[2], f];
        self.len = (self.len + 1).min(3);
    }

    /// The vertex of the parabola through the three samples, when the middle one is a local maximum.
    fn vertex(&self) -> Option<(f64, f64)> {
        if self.len < 3 || !(self.f[1] >= self.f[0] && self.f[1] >= self.f[2]) {
            return None;
        }
        let [t0, t1, t2] = self.t;
        let [f0, f1, f2] = self.f;
        let d01 = (f1 - f0) / (t1 - t0);
        let d12 = (f2 - f1) / (t2 - t1);
        let c2 = (d12 - d01) / (t2 - t0);
        if c2 >= 0.0 {
            return None;
        }
        // f = f1 + b (t - t1) + c2 (t - t1)^2 with b the derivative at t1.
        let b = d01 + c2 * (t1 - t0);
        let tv = t1 - b / (2.0 * c2);
        if tv < t0 || tv > t2 {
            return None;
        }
        Some((tv, f1 - b * b / (4.0 * c2)))
    }
}

/// The dense first-order systems of one model's contact configurations and
/// its first coupled frequency, kept from one solve to the next (they do not
/// depend on the obstacle height).
#[derive(Default)]
pub struct Rk4Cache {
    systems: Vec<Dense>,
    coupled: Option<(f64, f64)>,
    /// The diagonalised contact sets met at touchdown (the bridge-mode signal's modes).
    modal: Vec<ModalSystem>,
}

/// Solves the whole process of `model` with an obstacle of height `height`
/// (m) to `t_end` with fixed step `dt` (s).
pub fn solve(
    model: &Model,
    height: f64,
    t_end: f64,
    dt: f64,
    history: Option<f64>,
) -> Result<Response, crate::error::Error> {
    solve_with(model, height, t_end, dt, history, &mut Rk4Cache::default())
}

/// As [`solve`], reusing (and filling) `cache`, which must belong to `model`.
pub fn solve_with(
    model: &Model,
    height: f64,
    t_end: f64,
    dt: f64,
    history: Option<f64>,
    cache: &mut Rk4Cache,
) -> Result<Response, crate::error::Error> {
    let coupled = match cache.coupled {
        Some(c) => c,
        None => *cache.coupled.insert(coupled_first(&super::lti::ModalSystem::new(model, model.all_contact())?)),
    };
    let n = model.ndof;
    let work = || Work {
        k1: vec![0.0; 2 * n],
        k2: vec![0.0; 2 * n],
        k3: vec![0.0; 2 * n],
        k4: vec![0.0; 2 * n],
        tmp: vec![0.0; 2 * n],
    };
    Ok(drive(model, height, t_end, history.is_some(), coupled, |best, hist| Stepper {
        dt,
        history,
        best,
        hist,
        systems: &mut cache.systems,
        modal: &mut cache.modal,
        current: 0,
        work: work(),
        y: vec![0.0; 2 * n],
        dy: vec![0.0; 2 * n],
        next_sample: 1,
        arc: None,
        t: 0.0,
    })?)
}

/// The fixed-step propagator: RK4 on the dense first-order form of each contact set.
struct Stepper<'c> {
    dt: f64,
    history: Option<f64>,
    best: Extrema,
    hist: Option<super::History>,
    systems: &'c mut Vec<Dense>,
    modal: &'c mut Vec<ModalSystem>,
    current: usize,
    work: Work,
    /// The entered state `[u; v]`, then (after an advance) the state at its end.
    y: Vec<f64>,
    dy: Vec<f64>,
    next_sample: i64,
    /// The arc under the bumped tires in the entered segment, if any, and
    /// the time of the state `y`, s.
    arc: Option<OnArc>,
    t: f64,
}

impl Propagator for Stepper<'_> {
    fn bridge_mode(&mut self, model: &Model, mask: ContactSet, u: &[f64], v: &[f64]) -> Result<BridgeMode, SolveError> {
        let i = match self.modal.iter().position(|s| s.mask == mask) {
            Some(i) => i,
            None => {
                self.modal.push(ModalSystem::new(model, mask)?);
                self.modal.len() - 1
            }
        };
        Ok(BridgeMode::of_state(model, &self.modal[i], u, v))
    }

    fn enter(
        &mut self,
        model: &Model,
        mask: ContactSet,
        u: &[f64],
        v: &[f64],
        arc: Option<OnArc>,
    ) -> Result<(), SolveError> {
        self.arc = arc;
        if let Some(a) = arc {
            self.t = a.t0;
        }
        self.current = match self.systems.iter().position(|s| s.mask == mask) {
            Some(i) => i,
            None => {
                self.systems.push(Dense::new(model, mask));
                self.systems.len() - 1
            }
        };
        let n = model.ndof;
        self.y[..n].copy_from_slice(u);
        self.y[n..].copy_from_slice(v);
        self.systems[self.current].deriv(&self.y, &mut self.dy, support(arc.as_ref(), self.t));
        Ok(())
    }

    fn immediate(&mut self, _model: &Model, evs: &[EventFn], _ref_force: &[f64]) -> Option<EventFn> {
        // Events due at once (the state sits on a switching surface moving the wrong way).
        let sys = &self.systems[self.current];
        let (y, dy, dt) = (&self.y, &self.dy, self.dt);
        let (arc, t) = (self.arc.as_ref(), self.t);
        let mut ytry = y.clone();
        let mut dy1 = dy.clone();
        for e in evs {
            let f0 = e.sign * sys.eval(e.q, e.d, y, dy, support(arc, t));
            let scale =
                sys.rows[e.q].row.iter().zip(y).map(|(a, b)| (a * b).abs()).sum::<f64>() + sys.rows[e.q].constant.abs();
            let tol = 1e-10 * if e.d == 0 { scale } else { scale / dt };
            let due_now = if f0 < -IMMEDIATE_BAND * tol {
                true
            } else if f0 <= tol {
                // Direction from one tiny step.
                let t1 = t + dt * 1e-3;
                sys.step(y, t, dt * 1e-3, arc, &mut self.work, &mut ytry);
                sys.deriv(&ytry, &mut dy1, support(arc, t1));
                e.sign * sys.eval(e.q, e.d, &ytry, &dy1, support(arc, t1)) <= f0
            } else {
                false
            };
            if due_now {
                return Some(*e);
            }
        }
        None
    }

    fn advance(
        &mut self,
        model: &Model,
        contact: &Contact,
        evs: &[EventFn],
        _ref_force: &[f64],
        t0: f64,
        t_end: f64,
    ) -> Result<SegEnd, SolveError> {
        let sys = &self.systems[self.current];
        let (dt, history, n) = (self.dt, self.history, model.ndof);
        let (best, work) = (&mut self.best, &mut self.work);
        let arc = self.arc;
        let arc = arc.as_ref();
        let mut y = std::mem::take(&mut self.y);
        let mut dy = std::mem::take(&mut self.dy);
        let mut y1 = y.clone();
        let mut dy1 = dy.clone();
        let mut ytry = y.clone();
        let mut t = t0;
        let tracks = tracks(model, contact);
        let mut tri = vec![Tri::default(); tracks.len()];
        for (i, tr) in tracks.iter().enumerate() {
            let f = tr.sign * sys.eval(tr.q, 0, &y, &dy, support(arc, t));
            for g in tr.slots() {
                best.offer(g, f, t, tr.q);
            }
            tri[i].push(t, f);
        }
        let end = loop {
            let h = dt.min(t_end - t);
            sys.step(&y, t, h, arc, work, &mut y1);
            sys.deriv(&y1, &mut dy1, support(arc, t + h));
            // Earliest event inside the step.
            let mut first: Option<(f64, EventFn)> = None;
            for e in evs {
                let fb = e.sign * sys.eval(e.q, e.d, &y1, &dy1, support(arc, t + h));
                if fb > 0.0 {
                    continue;
                }
                let fa = e.sign * sys.eval(e.q, e.d, &y, &dy, support(arc, t));
                let g = |tau: f64, w: &mut Work, yt: &mut Vec<f64>, dyt: &mut Vec<f64>| {
                    sys.step(&y, t, tau, arc, w, yt);
                    sys.deriv(yt, dyt, support(arc, t + tau));
                    e.sign * sys.eval(e.q, e.d, yt, dyt, support(arc, t + tau))
                };
                let tau = illinois(|x| g(x, work, &mut ytry, &mut dy1.clone()), 0.0, fa, h, fb);
                if first.is_none_or(|f| tau < f.0) {
                    first = Some((tau, *e));
                }
            }
            let h_used = first.map_or(h, |f| f.0);
            if first.is_some() {
                sys.step(&y, t, h_used, arc, work, &mut y1);
                sys.deriv(&y1, &mut dy1, support(arc, t + h_used));
            }
            // History samples inside (t, t + h_used], by cubic Hermite interpolation.
            if let (Some(dto), Some(hh)) = (history, self.hist.as_mut()) {
                while (self.next_sample as f64) * dto <= t + h_used + 1e-12 * dto
                    && (self.next_sample as f64) * dto <= t_end + 1e-12 * dto
                {
                    let ts = self.next_sample as f64 * dto;
                    let s = ((ts - t) / h_used).clamp(0.0, 1.0);
                    let (h00, h10, h01, h11) = (
                        2.0 * s.powi(3) - 3.0 * s * s + 1.0,
                        s.powi(3) - 2.0 * s * s + s,
                        -2.0 * s.powi(3) + 3.0 * s * s,
                        s.powi(3) - s * s,
                    );
                    let yi: Vec<f64> = (0..2 * n)
                        .map(|i| h00 * y[i] + h10 * h_used * dy[i] + h01 * y1[i] + h11 * h_used * dy1[i])
                        .collect();
                    let vals: Vec<f64> =
                        (0..sys.rows.len()).map(|q| sys.eval(q, 0, &yi, &dy, support(arc, ts))).collect();
                    hh.push(model, ts, if contact.in_stage3() { 3 } else { 2 }, &vals, &yi);
                    self.next_sample += 1;
                }
            }
            t += h_used;
            std::mem::swap(&mut y, &mut y1);
            std::mem::swap(&mut dy, &mut dy1);
            for (i, tr) in tracks.iter().enumerate() {
                let f = tr.sign * sys.eval(tr.q, 0, &y, &dy, support(arc, t));
                tri[i].push(t, f);
                for g in tr.slots() {
                    best.offer(g, f, t, tr.q);
                    if let Some((tv, fv)) = tri[i].vertex() {
                        best.offer(g, fv, tv, tr.q);
                    }
                }
            }
            if let Some((_, e)) = first {
                break SegEnd { t, event: Some(e), stopped: false };
            }
            if t >= t_end - 1e-12 * dt {
                break SegEnd { t: t_end.max(t), event: None, stopped: false };
            }
        };
        self.y = y;
        self.dy = dy;
        self.t = end.t;
        Ok(end)
    }

    fn penetration(&self, model: &Model, k: usize, _at_end: bool) -> f64 {
        let sup = support(self.arc.as_ref(), self.t);
        self.systems[self.current].eval(model.output(Probe::Penetration(k)), 0, &self.y, &self.y, sup)
    }

    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.y.len() / 2;
        (self.y[..n].to_vec(), self.y[n..].to_vec())
    }

    fn extrema(&mut self) -> &mut Extrema {
        &mut self.best
    }

    fn results(self) -> (Extrema, Option<super::History>) {
        (self.best, self.hist)
    }
}

/// Root of `g` in `(a, b]` with g(a) > 0 ≥ g(b), by the Illinois variant of regula falsi.
fn illinois(mut g: impl FnMut(f64) -> f64, mut a: f64, mut fa: f64, mut b: f64, mut fb: f64) -> f64 {
    let mut side = 0i32;
    for _ in 0..200 {
        if (b - a).abs() <= 1e-16 * b.abs().max(1e-3) {
            break;
        }
        let c = if fa != fb { (a * fb - b * fa) / (fb - fa) } else { 0.5 * (a + b) };
        let c = if c > a && c < b { c } else { 0.5 * (a + b) };
        let fc = g(c);
        if fc > 0.0 {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
            if fc == 0.0 {
                break;
            }
        }
    }
    b
}
