//! Limit heights: for every configuration of the non-height axes, the
//! obstacle height at which the `[limit]` criterion is first reached, and
//! optionally the least height whose free-decay signal reaches a sensor
//! threshold. A scan of the bracket (steps ≤ 1 cm) finds the first crossing and
//! reports non-monotone or unreached cases; bisection then narrows the
//! crossing to the tolerance.

use super::{num, Criterion, LimitGirder, LimitSpec, MomentBasis, Signal, SignalRule, Sweep};
use crate::error::InputError;
use crate::io::limits::LimitTable;
use crate::model::Model;
use crate::scenario::Scenario;
use crate::solver::Prepared;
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
    "gauges",
    "signal",
    "confidence",
];

/// The error on key `limit.KEY` of the sweep file.
type KeyError<'a> = dyn Fn(&str, String) -> InputError + 'a;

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
    let (criterion, target) = criterion_and_target(t, sweep, &e)?;
    let (bracket, tolerance, margin) = search_numbers(t, &e)?;
    let bracket = roll_off_bracket(t, bracket, sweep, &e)?;
    let signal = signal_rule(t, &e)?;
    let min_signal = min_signal(t, sweep, &e)?;
    let moment_basis = moment_basis(t, criterion, &e)?;
    let (signal_margin, avoid_liftoff, max_height) = recommendation_numbers(t, &e)?;
    let (girder, gauges) = members_followed(t, sweep, min_signal.is_some(), &e)?;
    let confidence = confidence(t, sweep, &e)?;
    Ok(LimitSpec {
        confidence,
        signal,
        gauges,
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

/// `limit.criterion` and `limit.target` (None: the design moment, or lift-off).
fn criterion_and_target(t: &toml::Table, sweep: &Sweep, e: &KeyError) -> Result<(Criterion, Option<f64>), InputError> {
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
        let base = &sweep.base_scenario;
        let design = Model::build(base).ok().and_then(|m| m.bridge.design_moment(base.deck.girder));
        if design.is_none() && !swept {
            return Err(e("target", "\"design_moment\" needs bridge.design_moment (or give a number in N·m)".into()));
        }
    }
    if criterion == Criterion::Strain && sweep.base_scenario.bridge.y_bottom.is_none() {
        return Err(e("criterion", "\"strain\" needs bridge.y_bottom".into()));
    }
    Ok((criterion, target))
}

/// With `bump.release = "roll-off"` every searched height must lie below the
/// wheel's radius (the arc needs an edge to roll over): a given bracket's top
/// at or above it is refused; the default bracket then ends at 0.9 R.
fn roll_off_bracket(t: &toml::Table, b: (f64, f64), sweep: &Sweep, e: &KeyError) -> Result<(f64, f64), InputError> {
    let crate::scenario::Release::RollOff(law) = sweep.base_scenario.bump.release else {
        return Ok(b);
    };
    let r = law.tire_radius;
    if !t.contains_key("bracket") {
        return Ok((b.0, b.1.min(0.9 * r)));
    }
    if b.1 >= r {
        return Err(e(
            "bracket",
            format!("its top {} m must lie below bump.tire_radius = {r} m with bump.release = \"roll-off\"", b.1),
        ));
    }
    Ok(b)
}

/// `limit.bracket` (m), `limit.tolerance` (m) and `limit.margin`.
fn search_numbers(t: &toml::Table, e: &KeyError) -> Result<((f64, f64), f64, f64), InputError> {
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
    Ok((bracket, tolerance, margin))
}

/// `limit.confidence`: the share of the sample the robust heights hold for
/// (a sampled sweep only; default 0.95).
fn confidence(t: &toml::Table, sweep: &Sweep, e: &KeyError) -> Result<Option<f64>, InputError> {
    match (t.get("confidence").map(num), &sweep.sample) {
        (None, None) => Ok(None),
        (None, Some(_)) => Ok(Some(0.95)),
        (Some(_), None) => Err(e(
            "confidence",
            "applies to a sampled sweep (robust heights over [sample]); this file has no [sample]".into(),
        )),
        (Some(Some(c)), Some(_)) if c > 0.5 && c < 1.0 => Ok(Some(c)),
        (Some(_), Some(_)) => Err(e("confidence", "must be a share in (0.5, 1), e.g. 0.95".into())),
    }
}

/// `limit.signal`: which signal the minimum useful height judges (default: the bridge mode).
fn signal_rule(t: &toml::Table, e: &KeyError) -> Result<SignalRule, InputError> {
    match t.get("signal") {
        None => Ok(SignalRule::BridgeMode),
        Some(Value::String(s)) if s == "bridge-mode" => Ok(SignalRule::BridgeMode),
        Some(Value::String(s)) if s == "decay" => Ok(SignalRule::Decay),
        Some(v) => Err(e("signal", format!("expected \"bridge-mode\" or \"decay\", got {v}"))),
    }
}

/// `limit.min_signal`: the sensor threshold, strain or acceleration.
fn min_signal(t: &toml::Table, sweep: &Sweep, e: &KeyError) -> Result<Option<Signal>, InputError> {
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
    Ok(min_signal)
}

/// `limit.moment_basis` (default: total for the moment and strain criteria).
fn moment_basis(t: &toml::Table, criterion: Criterion, e: &KeyError) -> Result<MomentBasis, InputError> {
    // The dead load counts unless the user says otherwise: comparing the
    // vehicle's part alone with the design moment is the unconservative
    // reading (sweeps/tbeam-height.toml: 25.5 cm on the vehicle basis and
    // 8.8 cm with the girder's self-weight). The basis means nothing for
    // deflection and lift-off, which stay on the vehicle's response.
    let moment_basis = match t.get("moment_basis") {
        None if matches!(criterion, Criterion::Moment | Criterion::Strain) => MomentBasis::Total,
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
    Ok(moment_basis)
}

/// `limit.signal_margin`, `limit.avoid_liftoff` and `limit.max_height` (m).
fn recommendation_numbers(t: &toml::Table, e: &KeyError) -> Result<(f64, bool, f64), InputError> {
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
    Ok((signal_margin, avoid_liftoff, max_height))
}

/// `limit.girder` and `limit.gauges` (the space model only); `signal`: a
/// `min_signal` is given (the gauges judge it).
fn members_followed(
    t: &toml::Table,
    sweep: &Sweep,
    signal: bool,
    e: &KeyError,
) -> Result<(Option<LimitGirder>, Option<Vec<usize>>), InputError> {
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
    let gauges = match (t.get("gauges"), space) {
        (None, _) => None,
        (Some(_), false) => {
            return Err(e(
                "gauges",
                "the η methods model one girder (deck.girder): sweep deck.girder to judge several, \
                 or use deck.method = \"harmonic\" (the space model)"
                    .into(),
            ))
        }
        (Some(Value::Array(a)), true) if !a.is_empty() => {
            let g = sweep.base_scenario.deck.positions.len() as i64;
            let mut out = Vec::with_capacity(a.len());
            for v in a {
                match v {
                    Value::Integer(i) if *i >= 1 && *i <= g => out.push(*i as usize - 1),
                    _ => return Err(e("gauges", format!("expected member numbers between 1 and {g}, got {v}"))),
                }
            }
            out.sort_unstable();
            out.dedup();
            if !signal {
                return Err(e("gauges", "the gauges judge the signal: give min_signal too".into()));
            }
            Some(out)
        }
        (Some(_), true) => return Err(e("gauges", "expected a list of member numbers, e.g. [1, 3]".into())),
    };
    Ok((girder, gauges))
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
    if matches!(spec.criterion, Criterion::Moment | Criterion::Strain) {
        explain.push(match spec.moment_basis {
            MomentBasis::Total => "  basis: dead load + vehicle (the default): the target, `M at rec`, `ε at rec` and \
                                   `U at rec` (over the target) include the dead-load moment"
                .to_string(),
            MomentBasis::Vehicle => {
                "  basis: the vehicle's part alone (moment_basis = \"vehicle\", the paper's comparison; \
                                     unconservative: the dead load is not counted)"
                    .to_string()
            }
        });
    }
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
        let signal_words = match spec.signal {
            SignalRule::BridgeMode => format!(
                "bridge-mode signal (signal = \"bridge-mode\", the default) — the {what} amplitude the loaded \
                 bridge's first mode carries at touchdown, not the truck's bounce —"
            ),
            SignalRule::Decay => format!(
                "free-decay signal (signal = \"decay\") — the largest {what} excursion from the final static value \
                 after touchdown (not the peak, which includes the static part) —"
            ),
        };
        explain.push(format!(
            "  useful = least height whose {signal_words} reaches {thr}{}",
            match &spec.gauges {
                Some(g) => format!(
                    " on every gauged girder ({}; `signal on` names the weakest)",
                    g.iter().map(|g| (g + 1).to_string()).collect::<Vec<_>>().join(", ")
                ),
                None if spec.girder.is_some() => " on the row's girder".to_string(),
                None => String::new(),
            }
        ));
        explain.push(format!(
            "  recommended = least height whose signal reaches {}× that, capped by {caps}, {:.1} cm (max_height) \
             and the bracket top; `by` names the constraint that decided it; range = [useful, the tightest cap]",
            spec.signal_margin,
            100.0 * spec.max_height
        ));
    } else {
        explain.push(format!(
            "  recommended = the largest height within {caps}, {:.1} cm (max_height) and the bracket top (no sensor \
             threshold given)",
            100.0 * spec.max_height
        ));
    }
    LimitTable {
        config: sweep.swept_columns().into_iter().filter(|(k, _)| k != super::HEIGHT).collect(),
        criterion: spec.criterion.name(),
        target_unit: unit,
        target_scale: scale,
        moment_basis: spec.moment_basis.name(),
        signal_rule: spec.signal.name(),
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

/// One configuration's prepared model (solved by the integrator its
/// `solver.method` names) and the number of solves it took.
struct Probe {
    prepared: Prepared,
    solves: u32,
    /// The space model (the response has every member) or the η model (the studied girder only).
    space: bool,
    /// Per member, 0-based (the η model: one entry, the studied girder): the
    /// factor from moment to bottom-fibre strain, y_b / EI, 1/(N·m) (NaN without y_bottom).
    strain: Vec<f64>,
    /// Space model: the followed members and their vehicle targets (the
    /// criterion is then the largest value / target, reached at 1).
    members: Option<Members>,
    /// Which signal the minimum useful height judges.
    rule: SignalRule,
    /// Every response solved so far, by the height's bits: the searches of one
    /// configuration (limit, lift-off onset, minimum useful and signal
    /// heights) scan the same heights, and a height is solved once.
    memo: std::collections::HashMap<u64, Response>,
    /// Scan every bracket to its end (a grid's rows, whose notes are read one
    /// by one) or only to the first crossing (a sampled sweep's: the robust
    /// heights need first crossings alone, and a third of the solves go).
    whole_scans: bool,
}

/// The members a space-model limit search follows.
struct Members {
    follow: LimitGirder,
    /// Per member (0-based): the vehicle's share of the target in the
    /// criterion's unit (the target less the dead load on the total basis).
    target: Vec<f64>,
    /// Per member: the whole target, in the criterion's unit.
    full: Vec<f64>,
    /// Per member: the dead load's part on the limit's basis, in the criterion's unit (0 on the vehicle basis).
    dead: Vec<f64>,
    /// Per member: the factor from moment to strain (y_b / EI).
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
    /// The response at height `h` (m), solved once per configuration.
    fn at(&mut self, h: f64) -> Result<Response, String> {
        if let Some(r) = self.memo.get(&h.to_bits()) {
            return Ok(r.clone());
        }
        self.solves += 1;
        let r = self.prepared.solve(h, false).map_err(|e| e.to_string())?;
        self.memo.insert(h.to_bits(), r.clone());
        Ok(r)
    }

    /// The criterion at height `h` (the space model: the followed members'
    /// largest value over their vehicle target, and that member).
    fn criterion(&mut self, c: Criterion, h: f64) -> Result<(f64, Option<usize>), String> {
        let r = self.at(h)?;
        if let (Some(m), false) = (&self.members, c == Criterion::Liftoff) {
            let (v, j) = m.ratio(c, &r);
            return Ok((v, Some(j)));
        }
        Ok((
            match c {
                Criterion::Moment => r.peak_moment.value,
                Criterion::Strain => r.peak_moment.value * self.strain[0],
                Criterion::Deflection => r.peak_deflection.value,
                Criterion::Liftoff => r.liftoffs as f64,
            },
            None,
        ))
    }

    /// The signal of `[limit] signal` at height `h` on the weakest of the
    /// `gauges` (members, 0-based): the bridge pair's strain (or
    /// acceleration) amplitude at touchdown, or the moment's largest
    /// excursion from its final static value after touchdown as strain (or
    /// the peak acceleration).
    /// Returns the least signal over the gauges and its gauge.
    fn signal(&mut self, s: Signal, gauges: &[usize], h: f64) -> Result<(f64, Option<usize>), String> {
        let r = self.at(h)?;
        Ok(self.signal_of(s, gauges, &r))
    }

    fn signal_of(&self, s: Signal, gauges: &[usize], r: &Response) -> (f64, Option<usize>) {
        if !self.space {
            let v = match (s, self.rule) {
                (Signal::Strain(_), SignalRule::Decay) => r.decay_amplitude() * self.strain[0],
                (Signal::Accel(_), SignalRule::Decay) => r.peak_accel.value,
                (Signal::Strain(_), SignalRule::BridgeMode) => r.members[0].bridge_mode_moment * self.strain[0],
                (Signal::Accel(_), SignalRule::BridgeMode) => r.members[0].bridge_mode_accel,
            };
            // NaN (no bridge pair) counts as no signal.
            let v = if v.is_nan() && self.rule == SignalRule::BridgeMode { f64::NEG_INFINITY } else { v };
            return (v, gauges.first().copied());
        }
        let mut least = (f64::INFINITY, None);
        for &j in gauges {
            let m = r.members.iter().find(|m| m.member == j).expect("every member is probed");
            let v = match (s, self.rule) {
                (Signal::Strain(_), SignalRule::Decay) => m.decay_amplitude() * self.strain[j],
                (Signal::Accel(_), SignalRule::Decay) => m.peak_accel.value,
                (Signal::Strain(_), SignalRule::BridgeMode) => m.bridge_mode_moment * self.strain[j],
                (Signal::Accel(_), SignalRule::BridgeMode) => m.bridge_mode_accel,
            };
            // NaN (a gauge without y_bottom) counts as no signal.
            let v = if v.is_nan() { f64::NEG_INFINITY } else { v };
            if v < least.0 {
                least = (v, Some(j));
            }
        }
        least
    }

    /// The member (0-based) whose criterion is closest to its target at `h`.
    fn governing(&mut self, c: Criterion, h: f64) -> Result<usize, String> {
        let r = self.at(h)?;
        Ok(self.members.as_ref().expect("space model").ratio(c, &r).1)
    }
}

/// A first crossing found by [`first_crossing`].
struct Crossing {
    /// The least height of the bracket where the function reaches the target, m.
    height: Option<f64>,
    /// Where the scanned function first falls (h_a, h_b), m: it is not monotone.
    falls: Option<(f64, f64)>,
    /// Reached already at the bracket's lower end.
    at_lower_end: bool,
    /// The largest scanned value, its height (m) and its member (space model).
    largest: (f64, f64, Option<usize>),
}

/// First height in `[lo, hi]` where `f(h) >= target`: scan, then bisection.
/// `whole`: scan the whole bracket (the non-monotone note then also covers
/// falls above the crossing); otherwise the scan stops at the first crossing.
fn first_crossing(
    mut f: impl FnMut(f64) -> Result<(f64, Option<usize>), String>,
    (lo, hi): (f64, f64),
    target: f64,
    tol: f64,
    whole: bool,
) -> Result<Crossing, String> {
    let n = (((hi - lo) / SCAN_STEP).ceil() as usize + 1).clamp(SCAN_POINTS, 10_001);
    let mut hs: Vec<f64> = (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect();
    let mut vals = Vec::with_capacity(n);
    for &h in &hs {
        vals.push(f(h)?);
        if !whole && vals.last().is_some_and(|v| v.0 >= target) {
            break;
        }
    }
    hs.truncate(vals.len());
    let falls =
        (1..vals.len()).find(|&i| vals[i].0 < vals[i - 1].0 - 1e-9 * vals[i - 1].0.abs()).map(|i| (hs[i - 1], hs[i]));
    let largest = vals
        .iter()
        .zip(&hs)
        .fold((f64::NEG_INFINITY, lo, None), |b, (v, h)| if v.0 > b.0 { (v.0, *h, v.1) } else { b });
    let mut out = Crossing { height: None, falls, at_lower_end: false, largest };
    let Some(i) = vals.iter().position(|v| v.0 >= target) else {
        return Ok(out);
    };
    if i == 0 {
        out.height = Some(lo);
        out.at_lower_end = true;
        return Ok(out);
    }
    let (mut a, mut b) = (hs[i - 1], hs[i]);
    while b - a > tol {
        let m = 0.5 * (a + b);
        if f(m)?.0 >= target {
            b = m;
        } else {
            a = m;
        }
    }
    out.height = Some(b);
    Ok(out)
}

/// A height in cm, for statuses.
fn cm(h: f64) -> String {
    format!("{:.1} cm", 100.0 * h)
}

/// A value of the criterion (or a sensor threshold) in its unit, in words.
fn in_unit(c: Criterion, v: f64) -> String {
    match c {
        Criterion::Moment => format!("{:.1} kN·m", v / 1e3),
        Criterion::Strain => format!("{:.2} µε", v * 1e6),
        Criterion::Deflection => format!("{:.2} mm", v * 1e3),
        Criterion::Liftoff => format!("{v:.0}"),
    }
}

/// A sensor signal in its unit.
fn signal_words(s: Signal, v: f64) -> String {
    match s {
        Signal::Strain(_) => format!("{:.2} µε", v * 1e6),
        Signal::Accel(_) => format!("{v:.3} m/s²"),
    }
}

/// The compared quantity in words ("dead + vehicle moment").
fn quantity(spec: &LimitSpec) -> &'static str {
    match (spec.criterion, spec.moment_basis) {
        (Criterion::Moment, MomentBasis::Total) => "dead + vehicle moment",
        (Criterion::Moment, MomentBasis::Vehicle) => "vehicle moment",
        (Criterion::Strain, MomentBasis::Total) => "dead + vehicle strain",
        (Criterion::Strain, MomentBasis::Vehicle) => "vehicle strain",
        (Criterion::Deflection, _) => "vehicle deflection",
        (Criterion::Liftoff, _) => "lift-off count",
    }
}

/// The minimum useful, signal and recommended heights for one set of gauges.
struct Recommendation {
    useful: Option<f64>,
    signal_height: Option<f64>,
    /// The gauge (0-based) whose signal decided.
    decider: Option<usize>,
    height: Option<f64>,
    by: String,
    range: Option<(f64, f64)>,
    /// The least signal's largest value over the gauges in the searched range, its height, m.
    largest_signal: Option<(f64, f64)>,
}

/// The signal part of the rule (docs/limits.md) for `gauges`, under `cap` (m, by `cap_by`).
fn recommend(
    probe: &mut Probe,
    spec: &LimitSpec,
    limit: Option<f64>,
    (cap, cap_by): (f64, &str),
    gauges: &[usize],
) -> Result<Recommendation, String> {
    let mut rec = Recommendation {
        useful: None,
        signal_height: None,
        decider: None,
        height: None,
        by: String::new(),
        range: None,
        largest_signal: None,
    };
    let Some(sig) = spec.min_signal else {
        rec.height = Some(cap);
        rec.by = cap_by.to_string();
        rec.range = Some((spec.bracket.0, cap));
        return Ok(rec);
    };
    let thr = match sig {
        Signal::Strain(x) | Signal::Accel(x) => x,
    };
    let hi = limit.unwrap_or(spec.bracket.1).max(spec.bracket.0 + spec.tolerance);
    let whole = probe.whole_scans;
    let useful = first_crossing(|h| probe.signal(sig, gauges, h), (spec.bracket.0, hi), thr, spec.tolerance, whole)?;
    rec.useful = useful.height;
    rec.largest_signal = Some((useful.largest.0, useful.largest.1));
    if rec.useful.is_some() {
        rec.signal_height = first_crossing(
            |h| probe.signal(sig, gauges, h),
            (spec.bracket.0, hi),
            spec.signal_margin * thr,
            spec.tolerance,
            whole,
        )?
        .height;
    }
    let (h, by) = match (rec.signal_height, rec.useful) {
        (Some(hs), _) if hs <= cap => (Some(hs), "signal".to_string()),
        (_, Some(hu)) if hu <= cap => (Some(cap), cap_by.to_string()),
        (_, Some(hu)) => (
            None,
            format!(
                "none: the minimum useful height {:.1} cm is above the {} cap {:.1} cm",
                100.0 * hu,
                cap_by.replace('_', " "),
                100.0 * cap
            ),
        ),
        (_, None) => (None, "none: the signal never reaches the sensor threshold in the bracket".into()),
    };
    rec.height = h;
    rec.by = by;
    if let Some(hu) = rec.useful.filter(|hu| *hu <= cap) {
        rec.range = Some((hu, cap));
    }
    // The gauge that decided: the weakest at the height the signal rule stopped at.
    let at = match (&rec.by[..], rec.signal_height, rec.useful) {
        ("signal", Some(hs), _) => hs,
        (_, _, Some(hu)) => hu,
        _ => useful.largest.1,
    };
    rec.decider = probe.signal(sig, gauges, at)?.1;
    Ok(rec)
}

/// What a search stops at before any solve: the row's status and `recommended_by`.
type Refusal = (String, String);

/// A configuration ready to search: its prepared model with the criterion's
/// factors, and the targets on the search's (vehicle) scale.
struct Setup {
    probe: Probe,
    /// The whole target in the criterion's unit (on the limit's basis).
    target: f64,
    /// The vehicle's share of it: the target less the dead load on the total basis.
    vehicle_target: f64,
    /// The space model following members: the criterion is value / target, reached at 1.
    space_target: Option<f64>,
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
        signal_girder: None,
        gauges: Vec::new(),
        peak_moment_at_recommended: None,
        peak_strain_at_recommended: None,
        signal_at_recommended: None,
        utilisation_at_recommended: None,
        failed: false,
    };
    let refuse = |mut res: LimitResult, (status, by): Refusal| {
        res.failed = true;
        res.status = status;
        res.recommended_by = by;
        res
    };
    let sc = match sweep.scenario(first) {
        Ok(s) => s,
        Err(e) => return refuse(res, (e.to_string(), "none: the configuration is invalid".into())),
    };
    let prepared = match Prepared::new(&sc, &sweep.file) {
        Ok(p) => p,
        Err(e) => return refuse(res, (e.to_string(), "none: the configuration is invalid".into())),
    };
    let model = prepared.model();
    res.dead_load_moment = model.bridge.dead_load_moment(sc.deck.girder, model.gravity);
    let mut setup = match set_up(spec, &sc, prepared, res.dead_load_moment, &mut res.target) {
        Ok(s) => s,
        Err(r) => return refuse(res, r),
    };
    // A sampled sweep's rows are read together as quantiles: first crossings suffice.
    setup.probe.whole_scans = sweep.sample.is_none();
    let mut notes: Vec<String> = Vec::new();
    let outcome = answer(spec, &sc, &mut setup, &mut res, &mut notes);
    match outcome {
        Ok(()) if notes.is_empty() => res.status = "ok".into(),
        Ok(()) => res.status = notes.join("; "),
        Err(e) => {
            res.failed = true;
            res.status = e;
            if res.recommended_by.is_empty() {
                res.recommended_by = "none: a solve failed".into();
            }
        }
    }
    res.iterations = setup.probe.solves;
    res
}

/// The target and the per-member targets of scenario `sc` with its
/// prepared model and `deck.girder`'s dead-load moment `dead` (N·m);
/// `target_out` (the row's) is set as soon as it is known.
fn set_up(
    spec: &LimitSpec,
    sc: &Scenario,
    prepared: Prepared,
    dead: f64,
    target_out: &mut f64,
) -> Result<Setup, Refusal> {
    let model = prepared.model();
    let target = match (spec.criterion, spec.target) {
        (Criterion::Liftoff, _) => 0.5,
        (_, Some(t)) => t,
        (Criterion::Moment, None) => match model.bridge.design_moment(sc.deck.girder) {
            Some(d) => d,
            None => {
                return Err(("no bridge.design_moment for this configuration".into(), "none: no design moment".into()))
            }
        },
        (_, None) => unreachable!("validated: target required"),
    };
    *target_out = target;
    let space = sc.is_space();
    let strain_factor = |j: usize| model.bridge.strain_factor(j).unwrap_or(f64::NAN);
    let strain: Vec<f64> = if space {
        (0..sc.deck.positions.len()).map(strain_factor).collect()
    } else {
        vec![strain_factor(sc.deck.girder)]
    };
    // The search runs on the vehicle-induced response; with the total basis
    // the dead load's share is taken off the target.
    let vehicle_target = target - dead_part(spec, dead, strain[0]);
    if vehicle_target.is_nan() || vehicle_target <= 0.0 {
        return Err((
            format!(
                "the dead load alone ({:.1} kN·m) reaches the target {}",
                dead / 1e3,
                in_unit(spec.criterion, target)
            ),
            "none: no capacity left for the vehicle".into(),
        ));
    }
    let members = members(spec, sc, model, &strain)?;
    let space_target = members.as_ref().map(|_| 1.0);
    let probe = Probe {
        prepared,
        solves: 0,
        space,
        strain,
        members,
        rule: spec.signal,
        memo: Default::default(),
        whole_scans: true,
    };
    Ok(Setup { probe, target, vehicle_target, space_target })
}

/// The dead load's part of the criterion on the limit's basis (criterion
/// unit), from its moment `dead` (N·m) and the member's `strain` factor.
fn dead_part(spec: &LimitSpec, dead: f64, strain: f64) -> f64 {
    match (spec.moment_basis, spec.criterion) {
        (MomentBasis::Total, Criterion::Moment) => dead,
        (MomentBasis::Total, Criterion::Strain) => dead * strain,
        _ => 0.0,
    }
}

/// The space model's followed members with their targets (None: the η
/// model, or a lift-off search, or no `[limit] girder`).
fn members(spec: &LimitSpec, sc: &Scenario, model: &Model, strain: &[f64]) -> Result<Option<Members>, Refusal> {
    let (true, Some(follow)) = (sc.is_space(), spec.girder) else {
        return Ok(None);
    };
    if spec.criterion == Criterion::Liftoff {
        return Ok(None);
    }
    let n = sc.deck.positions.len();
    let dead_of = |j: usize| model.bridge.dead_load_moment(j, model.gravity);
    let (mut target_j, mut full, mut dead_j) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for j in 0..n {
        let t = match (spec.criterion, spec.target) {
            (_, Some(t)) => t,
            (_, None) => match model.bridge.design_moment(j) {
                Some(dm) => dm,
                None => {
                    return Err((
                        format!("no design moment for girder {} (deck.design_moment)", j + 1),
                        "none: no design moment".into(),
                    ))
                }
            },
        };
        let dj = dead_part(spec, dead_of(j), strain[j]);
        full.push(t);
        dead_j.push(dj);
        target_j.push(t - dj);
    }
    if let Some(j) = target_j.iter().position(|t| t.is_nan() || *t <= 0.0) {
        return Err((
            format!(
                "the dead load alone ({:.1} kN·m) reaches girder {}'s target {}",
                dead_of(j) / 1e3,
                j + 1,
                in_unit(spec.criterion, full[j])
            ),
            "none: no capacity left for the vehicle".into(),
        ));
    }
    Ok(Some(Members { follow, target: target_j, full, dead: dead_j, strain: strain.to_vec() }))
}

/// The criterion's value in words, on the limit's basis: (value, its
/// target), in the criterion's unit, from a search value `v` of member `j`.
fn on_basis(setup: &Setup, v: f64, j: Option<usize>) -> (f64, f64) {
    match (&setup.probe.members, j) {
        (Some(m), Some(j)) => (v * m.target[j] + m.dead[j], m.full[j]),
        _ => (v + (setup.target - setup.vehicle_target), setup.target),
    }
}

/// The searches of one configuration: the limit, the lift-off onset, the
/// caps, the row's girder and the recommendation, into `res` and `notes`.
fn answer(
    spec: &LimitSpec,
    sc: &Scenario,
    setup: &mut Setup,
    res: &mut LimitResult,
    notes: &mut Vec<String>,
) -> Result<(), String> {
    let (lo, hi) = spec.bracket;
    let goal = setup.space_target.unwrap_or(setup.vehicle_target);
    let whole = setup.probe.whole_scans;
    let crossing =
        first_crossing(|h| setup.probe.criterion(spec.criterion, h), spec.bracket, goal, spec.tolerance, whole)?;
    let limit = crossing.height;
    res.limit_height = limit;
    crossing_notes(spec, setup, &crossing, notes);
    if spec.avoid_liftoff {
        let probe = &mut setup.probe;
        let onset =
            first_crossing(|h| probe.criterion(Criterion::Liftoff, h), spec.bracket, 0.5, spec.tolerance, whole)?;
        res.liftoff_onset = onset.height;
        if onset.height.is_none() {
            notes.push(format!(
                "no lift-off up to the bracket top {}: the lift-off onset lies above the bracket and was not searched",
                cm(hi)
            ));
        }
    }
    // The caps, tightest first (on a tie the earlier one names it); just
    // below the lift-off onset (by the search tolerance) so the
    // recommended drop itself does not bounce.
    let mut caps: Vec<(f64, &str)> = vec![(spec.max_height, "max_height"), (hi, "bracket")];
    if let Some(l) = limit {
        caps.push(((1.0 - spec.margin) * l, "limit"));
    }
    if let Some(o) = res.liftoff_onset {
        caps.push(((o - spec.tolerance).max(lo), "liftoff"));
    }
    let cap = caps.iter().copied().fold((f64::INFINITY, ""), |b, c| if c.0 < b.0 { c } else { b });
    let (row, gauges, rec) = row_and_recommendation(spec, sc, &mut setup.probe, limit, cap, notes)?;
    res.gauges = gauges.iter().map(|g| *g as u32 + 1).collect();
    res.governing_girder = row.map(|j| j as u32 + 1);
    if let (Some(j), Some(m)) = (row, &setup.probe.members) {
        res.target = m.full[j];
        let model = setup.probe.prepared.model();
        res.dead_load_moment = model.bridge.dead_load_moment(j, model.gravity);
    }
    res.min_useful_height = rec.useful;
    res.signal_height = rec.signal_height;
    res.signal_girder = rec.decider.map(|j| j as u32 + 1);
    res.recommended = rec.range;
    res.recommended_height = rec.height;
    res.recommended_by = rec.by.clone();
    if let (Some(sig), None, Some((v, h))) = (spec.min_signal, rec.useful, rec.largest_signal) {
        res.recommended_by = format!(
            "none: the signal never reaches the sensor threshold {} in the bracket (largest {} at h = {}{})",
            signal_words(sig, threshold(sig)),
            signal_words(sig, v),
            cm(h),
            rec.decider.filter(|_| setup.probe.space).map_or(String::new(), |j| format!(", girder {}", j + 1))
        );
    }
    match rec.height {
        Some(h) => at_recommended(spec, setup, row, &gauges, h, res, notes)?,
        None => notes.push("no recommended height (see recommended_by)".into()),
    }
    instant_release_notes(setup.probe.prepared.model(), res, notes)
}

/// How every note of [`instant_release_notes`] begins ([`warnings`] finds them by it).
pub const INSTANT_RELEASE: &str = "instant release";

/// A note for the minimum useful and the recommended height when it lies
/// within the bumped tire's static compression: there the wheel never
/// leaves the deck, and the signal is the instant release's idealised
/// unloading (docs/limits.md#instant-release).
fn instant_release_notes(model: &Model, res: &LimitResult, notes: &mut Vec<String>) -> Result<(), String> {
    if model.release != crate::scenario::Release::Instant {
        // The rolling wheel's support comes down continuously: no load step.
        return Ok(());
    }
    let heights = [("minimum useful height", res.min_useful_height), ("recommended height", res.recommended_height)];
    let mut within = Vec::new();
    let mut compression = f64::NAN;
    for (what, h) in heights {
        let Some(h) = h else { continue };
        let (stays, c) = crate::solver::bridge_mode::wheel_stays_on_deck(model, h).map_err(|e| e.to_string())?;
        if stays {
            within.push(format!("the {what} {}", cm(h)));
            compression = c;
        }
    }
    if !within.is_empty() {
        notes.push(format!(
            "{INSTANT_RELEASE}: {} {} within the bumped tire's static compression ({:.2} cm): the wheel never \
             leaves the deck, and the signal there is the instant release's idealised unloading (kt h at t = 0+): \
             bump.release = \"roll-off\" lets the wheel roll off the obstacle",
            within.join(" and "),
            if within.len() > 1 { "lie" } else { "lies" },
            100.0 * compression
        ));
    }
    Ok(())
}

/// The warnings of a limit row that `limit` prints beside its table: the
/// instant-release notes of its status.
pub fn warnings(r: &LimitResult) -> impl Iterator<Item = &str> {
    r.status.split("; ").filter(|n| n.starts_with(INSTANT_RELEASE))
}

/// A signal's sensor threshold (µε as strain, m/s²).
fn threshold(sig: Signal) -> f64 {
    match sig {
        Signal::Strain(x) | Signal::Accel(x) => x,
    }
}

/// The limit search's outcome in words: not reached (the largest value and
/// where), reached at the lower end, or not monotone.
fn crossing_notes(spec: &LimitSpec, setup: &Setup, crossing: &Crossing, notes: &mut Vec<String>) {
    let (lo, hi) = spec.bracket;
    let limit = crossing.height;
    match (limit, spec.criterion) {
        (None, Criterion::Liftoff) => notes.push(format!("no lift-off after touchdown in [{}, {}]", cm(lo), cm(hi))),
        (None, c) => {
            let (v, h, j) = crossing.largest;
            let (shown, of) = on_basis(setup, v, j);
            notes.push(format!(
                "not reached in [{}, {}]: the largest {} is {}{} at h = {}, {:.0} % of the target {}",
                cm(lo),
                cm(hi),
                quantity(spec),
                in_unit(c, shown),
                j.map_or(String::new(), |j| format!(" on girder {}", j + 1)),
                cm(h),
                100.0 * shown / of,
                in_unit(c, of)
            ));
        }
        (Some(_), _) if crossing.at_lower_end => notes.push(format!("reached at the bracket's lower end ({})", cm(lo))),
        _ => {}
    }
    if let Some((a, b)) = crossing.falls {
        notes.push(format!(
            "non-monotone: the criterion falls between h = {} and {}{}",
            cm(a),
            cm(b),
            if limit.is_some() { " (the first crossing is reported: plot the curve)" } else { "" }
        ));
    }
}

/// The row's girder (the followed member, or the governing one at the
/// limit height — not reached: at the recommended height), its gauges and
/// the recommendation for them under `cap`.
fn row_and_recommendation(
    spec: &LimitSpec,
    sc: &Scenario,
    probe: &mut Probe,
    limit: Option<f64>,
    cap: (f64, &str),
    notes: &mut Vec<String>,
) -> Result<(Option<usize>, Vec<usize>, Recommendation), String> {
    let mut row = match (&probe.members, spec.girder) {
        (Some(_), Some(LimitGirder::Member(j))) => Some(j),
        (Some(_), _) => Some(probe.governing(spec.criterion, limit.unwrap_or(cap.0))?),
        _ => None,
    };
    let gauges_of = |row: Option<usize>| spec.gauges.clone().unwrap_or_else(|| vec![row.unwrap_or(sc.deck.girder)]);
    let mut rec = recommend(probe, spec, limit, cap, &gauges_of(row))?;
    if let (Some(j), None, Some(LimitGirder::Governing)) = (row, limit, spec.girder) {
        if probe.members.is_some() {
            let at = rec.height.unwrap_or(cap.0);
            let g = probe.governing(spec.criterion, at)?;
            if g != j {
                row = Some(g);
                rec = recommend(probe, spec, limit, cap, &gauges_of(row))?;
                let again = probe.governing(spec.criterion, rec.height.unwrap_or(cap.0))?;
                if again != g {
                    notes.push(format!(
                        "the governing girder changes with the height (girder {} at {}, {} at the recommended height): look at both",
                        g + 1,
                        cm(at),
                        again + 1
                    ));
                }
            }
        }
    }
    Ok((row, gauges_of(row), rec))
}

/// The values at the recommended height `h` (m): the row member's peak
/// moment, strain and utilisation, and the signal with its margin.
fn at_recommended(
    spec: &LimitSpec,
    setup: &mut Setup,
    row: Option<usize>,
    gauges: &[usize],
    h: f64,
    res: &mut LimitResult,
    notes: &mut Vec<String>,
) -> Result<(), String> {
    let probe = &mut setup.probe;
    let r = probe.at(h)?;
    // The row's member in the space model, the girder otherwise.
    let (peak, defl, k, j) = match row {
        Some(j) if probe.space => {
            let m = r.members.iter().find(|m| m.member == j).expect("every member probed");
            (m.peak_moment.value, m.peak_deflection.value, probe.strain[j], Some(j))
        }
        _ => (r.peak_moment.value, r.peak_deflection.value, probe.strain[0], None),
    };
    let (target, vehicle_target) = (setup.target, setup.vehicle_target);
    let probe = &setup.probe;
    res.peak_moment_at_recommended = Some(peak);
    res.peak_strain_at_recommended = Some(peak * k).filter(|x| x.is_finite());
    res.utilisation_at_recommended = match spec.criterion {
        Criterion::Moment => Some(on_basis_value(peak, probe, j, target, vehicle_target)),
        Criterion::Strain => Some(on_basis_value(peak * k, probe, j, target, vehicle_target)),
        Criterion::Deflection => Some(defl / res.target),
        Criterion::Liftoff => None,
    };
    if let Some(sig) = spec.min_signal {
        let v = probe.signal_of(sig, gauges, &r).0;
        res.signal_at_recommended = Some(v);
        if res.recommended_by != "signal" {
            notes.push(format!(
                "signal margin not reached: {:.2}× the threshold at the recommended height (asked: {}×)",
                v / threshold(sig),
                spec.signal_margin
            ));
        }
    }
    Ok(())
}

/// A vehicle value of the moment or strain criterion over its whole target,
/// on the limit's basis (the dead load's part added on the total basis).
fn on_basis_value(v: f64, probe: &Probe, member: Option<usize>, target: f64, vehicle_target: f64) -> f64 {
    match (&probe.members, member) {
        (Some(m), Some(j)) => (v + m.dead[j]) / m.full[j],
        _ => (v + (target - vehicle_target)) / target,
    }
}
