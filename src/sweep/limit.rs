//! Limit heights: for every configuration of the non-height axes, the
//! obstacle height at which the `[limit]` criterion is first reached, and
//! optionally the least height whose free-decay signal reaches a sensor
//! threshold. A scan of the bracket (steps ≤ 1 cm) finds the first crossing and
//! reports non-monotone or unreached cases; bisection then narrows the
//! crossing to the tolerance.

use super::{num, Criterion, LimitGirder, LimitSpec, MomentBasis, Signal, Sweep};
use crate::error::InputError;
use crate::io::limits::LimitTable;
use crate::model::Model;
use crate::solver::exact::{solve_with, ExactOptions, SystemCache};
use crate::solver::Response;
use toml::Value;

/// Largest step of the scan that precedes the bisection, m. The peak
/// response is not monotone in the height (a tire lifting off changes the
/// impact: the limit study has dips of several per cent over 2 cm), and a
/// crossing that goes up and back down between two scan points would be
/// missed — the limit reported too high, on the unsafe side. 1 cm resolves
/// the dips seen; each point is one solve reusing the group's
/// diagonalisations (~0.1 ms).
pub const SCAN_STEP: f64 = 0.01;

/// Least number of scan points.
pub const SCAN_POINTS: usize = 9;

/// Every key `[limit]` accepts.
pub const KEYS: &[&str] = &[
    "criterion",
    "target",
    "bracket",
    "tolerance",
    "min_signal",
    "margin",
    "moment_basis",
    "signal_margin",
    "avoid_liftoff",
    "max_height",
    "girder",
];

pub(super) fn parse_spec(file: &str, v: &Value, sweep: &Sweep) -> Result<LimitSpec, InputError> {
    let e = |k: &str, m: String| InputError::new(file, format!("limit.{k}"), m);
    let Value::Table(t) = v else {
        return Err(InputError::new(file, "limit", "expected a table"));
    };
    for k in t.keys() {
        if !KEYS.contains(&k.as_str()) {
            return Err(e(k, format!("unknown key (expected one of: {})", KEYS.join(", "))));
        }
    }
    let criterion = match t.get("criterion") {
        None => Criterion::Moment,
        Some(Value::String(s)) => match s.as_str() {
            "moment" => Criterion::Moment,
            "strain" => Criterion::Strain,
            "deflection" => Criterion::Deflection,
            "liftoff" => Criterion::Liftoff,
            other => {
                return Err(e(
                    "criterion",
                    format!("unknown criterion \"{other}\" (expected moment, strain, deflection, liftoff)"),
                ))
            }
        },
        Some(_) => return Err(e("criterion", "expected a string".into())),
    };
    let target = match t.get("target") {
        None | Some(Value::String(_)) if criterion == Criterion::Liftoff => None,
        None if criterion == Criterion::Moment => None,
        Some(Value::String(s)) if s == "design_moment" && criterion == Criterion::Moment => None,
        Some(Value::String(s)) => {
            return Err(e(
                "target",
                format!("\"{s}\": give a number in the criterion's unit (or \"design_moment\" for the moment)"),
            ))
        }
        None => return Err(e("target", format!("required for criterion \"{}\"", criterion.name()))),
        Some(x) => match num(x) {
            Some(f) if f.is_finite() && f > 0.0 => Some(f),
            _ => return Err(e("target", "must be a positive number".into())),
        },
    };
    if criterion == Criterion::Moment && target.is_none() {
        let swept =
            sweep.axes.iter().any(|a| a.keys.iter().any(|k| k == "bridge.design_moment" || k == "deck.design_moment"));
        if sweep.base_scenario.design_moment().is_none() && !swept {
            return Err(e("target", "\"design_moment\" needs bridge.design_moment (or give a number in N·m)".into()));
        }
    }
    if criterion == Criterion::Strain && sweep.base_scenario.bridge.y_bottom.is_none() {
        return Err(e("criterion", "\"strain\" needs bridge.y_bottom".into()));
    }
    let bracket = match t.get("bracket") {
        None => (0.0, 0.6),
        Some(Value::Array(a)) if a.len() == 2 => match (num(&a[0]), num(&a[1])) {
            (Some(lo), Some(hi)) if lo >= 0.0 && hi > lo && hi.is_finite() => (lo, hi),
            _ => return Err(e("bracket", "expected [low, high] in m with 0 <= low < high".into())),
        },
        Some(_) => return Err(e("bracket", "expected [low, high] in m".into())),
    };
    let tolerance = match t.get("tolerance").map(num) {
        None => 1e-4,
        Some(Some(x)) if x > 0.0 && x <= 1e-3 => x,
        Some(_) => return Err(e("tolerance", "must be in (0, 0.001] m (1 mm or better)".into())),
    };
    let margin = match t.get("margin").map(num) {
        None => 0.1,
        Some(Some(x)) if (0.0..1.0).contains(&x) => x,
        Some(_) => return Err(e("margin", "must be in [0, 1)".into())),
    };
    let min_signal = match t.get("min_signal") {
        None => None,
        Some(Value::Table(s)) if s.len() == 1 => {
            let (k, v) = s.iter().next().expect("one entry");
            let x = num(v)
                .filter(|x| *x > 0.0 && x.is_finite())
                .ok_or_else(|| e(&format!("min_signal.{k}"), "must be a positive number".into()))?;
            match k.as_str() {
                "strain" => {
                    if sweep.base_scenario.bridge.y_bottom.is_none() {
                        return Err(e("min_signal.strain", "needs bridge.y_bottom".into()));
                    }
                    Some(Signal::Strain(x))
                }
                "accel" => Some(Signal::Accel(x)),
                other => {
                    return Err(e(
                        &format!("min_signal.{other}"),
                        "expected { strain = ... } or { accel = ... }".into(),
                    ))
                }
            }
        }
        Some(_) => return Err(e("min_signal", "expected { strain = ... } or { accel = ... }".into())),
    };
    let moment_basis = match t.get("moment_basis") {
        None => MomentBasis::Vehicle,
        Some(Value::String(s)) if s == "vehicle" => MomentBasis::Vehicle,
        Some(Value::String(s)) if s == "total" => MomentBasis::Total,
        Some(_) => return Err(e("moment_basis", "expected \"vehicle\" or \"total\"".into())),
    };
    if moment_basis == MomentBasis::Total && !matches!(criterion, Criterion::Moment | Criterion::Strain) {
        return Err(e(
            "moment_basis",
            format!("\"total\" applies to the moment and strain criteria, not \"{}\"", criterion.name()),
        ));
    }
    let signal_margin = match t.get("signal_margin").map(num) {
        None => 2.0,
        Some(Some(x)) if (1.0..=100.0).contains(&x) => x,
        Some(_) => return Err(e("signal_margin", "must be a factor in [1, 100]".into())),
    };
    let avoid_liftoff = match t.get("avoid_liftoff") {
        None => true,
        Some(Value::Boolean(b)) => *b,
        Some(_) => return Err(e("avoid_liftoff", "expected true or false".into())),
    };
    let max_height = match t.get("max_height").map(num) {
        None => 0.15,
        Some(Some(x)) if x > 0.0 && x.is_finite() => x,
        Some(_) => return Err(e("max_height", "must be a positive height in m".into())),
    };
    let space = sweep.base_scenario.is_space();
    let girder = match (t.get("girder"), space) {
        (None, false) => None,
        (Some(_), false) => {
            return Err(e("girder", "only used with deck.method = \"harmonic\" (the space model)".into()));
        }
        (None, true) => Some(LimitGirder::Governing),
        (Some(Value::String(s)), true) if s == "governing" => Some(LimitGirder::Governing),
        (Some(Value::Integer(i)), true) => {
            let g = sweep.base_scenario.deck.positions.len() as i64;
            if *i < 1 || *i > g {
                return Err(e("girder", format!("must be between 1 and {g} (the deck's members), got {i}")));
            }
            Some(LimitGirder::Member(*i as usize - 1))
        }
        (Some(_), true) => return Err(e("girder", "expected \"governing\" or a member number".into())),
    };
    Ok(LimitSpec {
        girder,
        criterion,
        target,
        bracket,
        tolerance,
        min_signal,
        margin,
        moment_basis,
        signal_margin,
        avoid_liftoff,
        max_height,
    })
}

pub use crate::io::limits::LimitResult;

/// The height-selection table of `rows` for the sink ([`crate::io::limits`]):
/// the configuration columns, the criterion in words, provenance.
pub fn table<'a>(sweep: &Sweep, spec: &LimitSpec, rows: &'a [LimitResult]) -> LimitTable<'a> {
    let (unit, scale) = match spec.criterion {
        Criterion::Moment => ("kN·m", 1e-3),
        Criterion::Strain => ("µε", 1e6),
        Criterion::Deflection => ("mm", 1e3),
        Criterion::Liftoff => ("", 1.0),
    };
    let mut explain = vec![format!("Height selection ({}: {})", spec.criterion.name(), describe(spec))];
    let caps = format!(
        "the limit less {:.0} %{}",
        100.0 * spec.margin,
        if spec.avoid_liftoff { ", the lift-off onset" } else { "" }
    );
    if let Some(sig) = spec.min_signal {
        let (what, thr) = match sig {
            Signal::Strain(x) => ("strain", format!("{:.1} µε", x * 1e6)),
            Signal::Accel(x) => ("acceleration", format!("{x} m/s²")),
        };
        explain.push(format!(
            "  useful = least height whose free-decay signal — the largest {what} excursion from the final static \
             value after touchdown (not the peak, which includes the static part) — reaches {thr}"
        ));
        explain.push(format!(
            "  recommended = least height whose signal reaches {}× that, capped by {caps}, and {:.1} cm; \
             `by` names the constraint that decided it; range = [useful, limit less its margin]",
            spec.signal_margin,
            100.0 * spec.max_height
        ));
    } else {
        explain.push(format!(
            "  recommended = the largest height within {caps} and {:.1} cm (no sensor threshold given)",
            100.0 * spec.max_height
        ));
    }
    LimitTable {
        config: sweep.swept_columns().into_iter().filter(|(k, _)| k != super::HEIGHT).collect(),
        criterion: spec.criterion.name(),
        target_unit: unit,
        target_scale: scale,
        moment_basis: spec.moment_basis.name(),
        explain,
        provenance: vec![
            ("bumpsweep_version".into(), env!("CARGO_PKG_VERSION").into()),
            ("sweep_file".into(), sweep.file.clone()),
            ("sweep_hash".into(), super::run::sweep_hash(sweep)),
            ("limit".into(), format!("{spec:?}")),
        ],
        rows,
    }
}

/// The criterion and its basis in words.
pub fn describe(spec: &LimitSpec) -> String {
    let first = "limit = least height where";
    match spec.criterion {
        Criterion::Moment | Criterion::Strain => format!("{first} {} reaches the target", spec.moment_basis.words()),
        Criterion::Deflection => format!("{first} the vehicle-induced peak deflection reaches the target"),
        Criterion::Liftoff => format!("{first} a tire first leaves the deck after touchdown"),
    }
}

/// One configuration's model, its diagonalisation cache and its solves.
struct Probe {
    model: Model,
    cache: SystemCache,
    t_end: f64,
    y_bottom: Option<f64>,
    ei: f64,
    solves: u32,
    /// Space model: the followed members and their vehicle targets (the
    /// criterion is then the largest value / target, reached at 1).
    members: Option<Members>,
}

/// The members a space-model limit search follows.
struct Members {
    follow: LimitGirder,
    /// Per member (0-based): vehicle target in the criterion's unit, and the
    /// factor from moment to strain (y_b / EI).
    target: Vec<f64>,
    strain: Vec<f64>,
}

impl Members {
    /// Largest criterion / target over the followed members, and that member (0-based).
    fn ratio(&self, c: Criterion, r: &Response) -> (f64, usize) {
        let mut best = (f64::NEG_INFINITY, usize::MAX);
        for m in &r.members {
            if let LimitGirder::Member(j) = self.follow {
                if m.member != j {
                    continue;
                }
            }
            let v = match c {
                Criterion::Moment => m.peak_moment.value,
                Criterion::Strain => m.peak_moment.value * self.strain[m.member],
                Criterion::Deflection => m.peak_deflection.value,
                Criterion::Liftoff => unreachable!("lift-off is not a member criterion"),
            } / self.target[m.member];
            // Ties within 1e-9 go to the lowest member number.
            let tie = (v - best.0).abs() <= 1e-9 * v.abs();
            if (v > best.0 && !tie) || (tie && m.member < best.1) {
                best = (v, m.member);
            }
        }
        best
    }
}

impl Probe {
    fn at(&mut self, h: f64) -> Result<Response, String> {
        self.model.height = h;
        self.solves += 1;
        solve_with(&self.model, self.t_end, &ExactOptions::default(), &mut self.cache).map_err(|e| e.to_string())
    }

    fn criterion(&mut self, c: Criterion, h: f64) -> Result<f64, String> {
        let r = self.at(h)?;
        if let (Some(m), false) = (&self.members, c == Criterion::Liftoff) {
            return Ok(m.ratio(c, &r).0);
        }
        Ok(match c {
            Criterion::Moment => r.peak_moment.value,
            Criterion::Strain => r.peak_moment.value * self.y_bottom.unwrap_or(0.0) / self.ei,
            Criterion::Deflection => r.peak_deflection.value,
            Criterion::Liftoff => r.liftoffs as f64,
        })
    }

    /// The free-decay signal at height `h`: the moment's excursion from its
    /// final static value after touchdown, as strain, or the peak acceleration.
    fn signal(&mut self, s: Signal, h: f64) -> Result<f64, String> {
        let r = self.at(h)?;
        Ok(signal_of(s, &r, self.y_bottom, self.ei))
    }
}

fn signal_of(s: Signal, r: &Response, y_bottom: Option<f64>, ei: f64) -> f64 {
    match s {
        Signal::Strain(_) => r.decay_amplitude() * y_bottom.unwrap_or(0.0) / ei,
        Signal::Accel(_) => r.peak_accel.value,
    }
}

/// First height in `[lo, hi]` where `f(h) >= target`: scan, then bisection.
/// Returns (height, note) — note says why there is none or that f is non-monotone.
fn first_crossing(
    mut f: impl FnMut(f64) -> Result<f64, String>,
    (lo, hi): (f64, f64),
    target: f64,
    tol: f64,
) -> Result<(Option<f64>, Option<String>), String> {
    let n = (((hi - lo) / SCAN_STEP).ceil() as usize + 1).clamp(SCAN_POINTS, 10_001);
    let hs: Vec<f64> = (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect();
    let mut vals = Vec::with_capacity(n);
    for &h in &hs {
        vals.push(f(h)?);
    }
    let mut note = None;
    for i in 1..vals.len() {
        if vals[i] < vals[i - 1] - 1e-9 * vals[i - 1].abs() {
            note = Some(format!("non-monotone: the criterion falls between h = {:.4} and {:.4} m", hs[i - 1], hs[i]));
            break;
        }
    }
    let Some(i) = vals.iter().position(|v| *v >= target) else {
        let (imax, vmax) =
            vals.iter().enumerate().fold((0, f64::NEG_INFINITY), |b, (i, v)| if *v > b.1 { (i, *v) } else { b });
        return Ok((
            None,
            Some(format!("not reached in [{lo}, {hi}] m (largest {vmax:.6e} at h = {:.4} m)", hs[imax])),
        ));
    };
    if i == 0 {
        return Ok((Some(lo), Some(note.unwrap_or_else(|| "reached at the bracket's lower end".into()))));
    }
    let (mut a, mut b) = (hs[i - 1], hs[i]);
    while b - a > tol {
        let m = 0.5 * (a + b);
        if f(m)? >= target {
            b = m;
        } else {
            a = m;
        }
    }
    Ok((Some(b), note))
}

/// Searches the limit (and minimum useful) height of configuration `group`.
pub fn search(sweep: &Sweep, spec: &LimitSpec, group: u64) -> LimitResult {
    let first = group * sweep.group_len();
    let params: Vec<Value> =
        sweep.overrides(first).into_iter().filter(|(k, _)| *k != super::HEIGHT).map(|(_, v)| v.clone()).collect();
    let mut res = LimitResult {
        group,
        params,
        target: f64::NAN,
        limit_height: None,
        min_useful_height: None,
        iterations: 0,
        status: "ok".into(),
        recommended: None,
        recommended_height: None,
        recommended_by: String::new(),
        liftoff_onset: None,
        signal_height: None,
        dead_load_moment: f64::NAN,
        governing_girder: None,
        peak_moment_at_recommended: None,
        peak_strain_at_recommended: None,
        signal_at_recommended: None,
    };
    let sc = match sweep.scenario(first) {
        Ok(s) => s,
        Err(e) => {
            res.status = e.to_string();
            res.recommended_by = "none: the configuration is invalid".into();
            return res;
        }
    };
    let dead = sc.dead_load_moment();
    res.dead_load_moment = dead;
    let target = match (spec.criterion, spec.target) {
        (Criterion::Liftoff, _) => 0.5,
        (_, Some(t)) => t,
        (Criterion::Moment, None) => match sc.design_moment() {
            Some(d) => d,
            None => {
                res.status = "no bridge.design_moment for this configuration".into();
                res.recommended_by = "none: no design moment".into();
                return res;
            }
        },
        (_, None) => unreachable!("validated: target required"),
    };
    res.target = target;
    // The search runs on the vehicle-induced response; with the total basis
    // the dead load's share is taken off the target.
    let vehicle_target = match (spec.moment_basis, spec.criterion) {
        (MomentBasis::Total, Criterion::Moment) => target - dead,
        (MomentBasis::Total, Criterion::Strain) => target - dead * sc.bridge.y_bottom.unwrap_or(0.0) / sc.bridge.ei,
        _ => target,
    };
    if vehicle_target.is_nan() || vehicle_target <= 0.0 {
        res.status = format!("the dead load alone ({:.1} kN·m) reaches the target", dead / 1e3);
        res.recommended_by = "none: no capacity left for the vehicle".into();
        return res;
    }
    let model = Model::new(&sc);
    let members = match (&sc.deck.method, spec.girder) {
        (crate::scenario::DistributionMethod::Harmonic(d), Some(follow)) if spec.criterion != Criterion::Liftoff => {
            let strain: Vec<f64> = (0..d.ei.len()).map(|j| d.y_bottom[j].unwrap_or(f64::NAN) / d.ei[j]).collect();
            let mut target_j = Vec::with_capacity(d.ei.len());
            for j in 0..d.ei.len() {
                let t = match (spec.criterion, spec.target) {
                    (_, Some(t)) => t,
                    (_, None) => match d.design_moment[j] {
                        Some(dm) => dm,
                        None => {
                            res.status = format!("no design moment for girder {} (deck.design_moment)", j + 1);
                            res.recommended_by = "none: no design moment".into();
                            return res;
                        }
                    },
                };
                let dead_j = sc.member_dead_load_moment(j);
                target_j.push(match (spec.moment_basis, spec.criterion) {
                    (MomentBasis::Total, Criterion::Moment) => t - dead_j,
                    (MomentBasis::Total, Criterion::Strain) => t - dead_j * strain[j],
                    _ => t,
                });
            }
            if target_j.iter().any(|t| t.is_nan() || *t <= 0.0) {
                res.status = "the dead load alone reaches a girder's target".into();
                res.recommended_by = "none: no capacity left for the vehicle".into();
                return res;
            }
            Some(Members { follow, target: target_j, strain })
        }
        _ => None,
    };
    let space_target = members.as_ref().map(|_| 1.0);
    let mut probe = Probe {
        y_bottom: model.y_bottom,
        ei: model.bridge.flexural_rigidity(0),
        model,
        cache: SystemCache::default(),
        t_end: sc.solver.t_end,
        solves: 0,
        members,
    };
    let outcome = (|| -> Result<(), String> {
        let (limit, note) = first_crossing(
            |h| probe.criterion(spec.criterion, h),
            spec.bracket,
            space_target.unwrap_or(vehicle_target),
            spec.tolerance,
        )?;
        res.limit_height = limit;
        if probe.members.is_some() {
            // The member whose criterion decides: at the limit, or at the bracket's top when not reached.
            let at = limit.unwrap_or(spec.bracket.1);
            let r = probe.at(at)?;
            let m = probe.members.as_ref().expect("space model");
            let j = m.ratio(spec.criterion, &r).1;
            res.governing_girder = Some(j as u32 + 1);
            if let crate::scenario::DistributionMethod::Harmonic(d) = &sc.deck.method {
                res.target = spec.target.or(d.design_moment[j]).unwrap_or(f64::NAN);
            }
        }
        if let Some(n) = note {
            res.status = n;
        }
        let hi = limit.unwrap_or(spec.bracket.1).max(spec.bracket.0 + spec.tolerance);
        let mut thr = None;
        if let Some(sig) = spec.min_signal {
            let x = match sig {
                Signal::Strain(x) | Signal::Accel(x) => x,
            };
            thr = Some(x);
            let search = |probe: &mut Probe, level: f64| {
                first_crossing(|h| probe.signal(sig, h), (spec.bracket.0, hi), level, spec.tolerance)
            };
            res.min_useful_height = search(&mut probe, x)?.0;
            if res.min_useful_height.is_some() {
                res.signal_height = search(&mut probe, spec.signal_margin * x)?.0;
            }
        }
        if spec.avoid_liftoff {
            let (onset, _) =
                first_crossing(|h| probe.criterion(Criterion::Liftoff, h), spec.bracket, 0.5, spec.tolerance)?;
            res.liftoff_onset = onset;
        }
        let top = limit.map_or(spec.bracket.1, |l| (1.0 - spec.margin) * l);
        let bottom = res.min_useful_height.unwrap_or(spec.bracket.0);
        if bottom <= top && (spec.min_signal.is_none() || res.min_useful_height.is_some()) {
            res.recommended = Some((bottom, top));
        }
        // The caps, tightest first; just below the lift-off onset (by the
        // search tolerance) so the recommended drop itself does not bounce.
        let mut caps: Vec<(f64, &str)> = vec![(spec.max_height, "max_height")];
        if let Some(l) = limit {
            caps.push(((1.0 - spec.margin) * l, "limit"));
        }
        if let Some(o) = res.liftoff_onset {
            caps.push(((o - spec.tolerance).max(spec.bracket.0), "liftoff"));
        }
        let (cap, cap_by) = caps.iter().copied().fold((f64::INFINITY, ""), |b, c| if c.0 < b.0 { c } else { b });
        let (h, by) = match (thr, res.signal_height, res.min_useful_height) {
            (None, _, _) => (Some(cap), cap_by.to_string()),
            (Some(_), Some(hs), _) if hs <= cap => (Some(hs), "signal".to_string()),
            (Some(_), _, Some(hu)) if hu <= cap => (Some(cap), cap_by.to_string()),
            (Some(_), _, Some(hu)) => (
                None,
                format!(
                    "none: the minimum useful height {:.1} cm is above the {} cap {:.1} cm",
                    100.0 * hu,
                    cap_by.replace('_', " "),
                    100.0 * cap
                ),
            ),
            (Some(_), _, None) => (None, "none: the signal never reaches the sensor threshold in the bracket".into()),
        };
        res.recommended_height = h;
        res.recommended_by = by;
        if let Some(h) = h {
            let r = probe.at(h)?;
            // The governing (or followed) member's peak in the space model, the girder's otherwise.
            let (peak, y_b, ei) = match (&probe.members, res.governing_girder, &sc.deck.method) {
                (Some(_), Some(g), crate::scenario::DistributionMethod::Harmonic(d)) => {
                    let j = g as usize - 1;
                    let m = r.members.iter().find(|m| m.member == j).expect("every member probed");
                    (m.peak_moment.value, d.y_bottom[j], d.ei[j])
                }
                _ => (r.peak_moment.value, probe.y_bottom, probe.ei),
            };
            res.peak_moment_at_recommended = Some(peak);
            res.peak_strain_at_recommended = y_b.map(|y| peak * y / ei);
            if let Some(sig) = spec.min_signal {
                let v = signal_of(sig, &r, probe.y_bottom, probe.ei);
                res.signal_at_recommended = Some(v);
                if res.recommended_by != "signal" && res.status == "ok" {
                    res.status = format!(
                        "signal margin not reached: {:.2}× the threshold at the recommended height",
                        v / thr.unwrap_or(1.0)
                    );
                }
            }
        } else if res.status == "ok" {
            res.status = "no recommended height (see recommended_by)".into();
        }
        Ok(())
    })();
    if let Err(e) = outcome {
        res.status = e;
        if res.recommended_by.is_empty() {
            res.recommended_by = "none: a solve failed".into();
        }
    }
    res.iterations = probe.solves;
    res
}
