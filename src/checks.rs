//! Plausibility of the derived quantities an engineer would sanity-check
//! before trusting a run: the empty girder's first frequency, the static
//! deflection over the span, the truck's gross mass and static axle loads,
//! the static tire compression, the obstacle height, the design moment
//! against the static vehicle moment, the strain.
//!
//! Each check catches a unit slip that is valid input but absurd physics
//! (`I` in mm⁴, the span in mm, the height in cm, the design moment in
//! kN·m, an axle load a digit too long) and names the key to look at. The
//! bounds are far outside what real small and medium span bridges and
//! trucks give, so a warning is never noise; `--strict` turns warnings into
//! errors. The truck's bounds are multiples of the EU road limits
//! ([`ROAD_AXLE_T`], [`road_gross_t`]), and the tire compression is judged
//! at a plausible load, so an implausible load is blamed on the load and
//! not on the tire stiffness.

use crate::model::Model;
use crate::scenario::Scenario;
use std::fmt;

/// One plausibility warning: the key to look at and what is odd.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// Dotted key most likely at fault, e.g. `bridge.I` or `vehicle.axles.2.load`.
    pub key: String,
    /// The derived value, its plausible range and the likely slip.
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "check `{}`: {}", self.key, self.message)
    }
}

/// Static quantities the checks need (final static state: truck at rest on the deck, no obstacle).
#[derive(Debug, Clone, Copy)]
pub struct Statics<'a> {
    /// Deflection at the section, m.
    pub deflection: f64,
    /// Vehicle-induced moment at the section, N·m.
    pub moment: f64,
    /// Tire forces, N, per tire of the model (one per axle, or left and right).
    pub tire_forces: &'a [f64],
}

/// Plausible empty-girder first frequency, Hz (spans of ~5–80 m).
const F1_RANGE: (f64, f64) = (0.3, 100.0);
/// Plausible span, m.
const SPAN_RANGE: (f64, f64) = (2.0, 300.0);
/// Largest plausible static deflection / span under one truck.
const DEFLECTION_OVER_SPAN: f64 = 1.0 / 100.0;
/// Plausible static tire compression, m.
const TIRE_COMPRESSION: (f64, f64) = (1.0e-3, 0.15);
/// The heaviest single axle EU Directive 96/53/EC (Annex I, point 3)
/// allows on the road: a driving axle, 11.5 t.
pub const ROAD_AXLE_T: f64 = 11.5;
/// How many times the road limits a bump-test truck may exceed before a
/// warning: test trucks are loaded beyond them (the assumed `tbeam-36t`
/// carries 2.2 × the driving-axle limit on its rear axle and 2.1 × the
/// two-axle gross limit), a slip of a digit is 10 ×.
pub const ROAD_FACTOR: f64 = 3.0;
/// Gross mass below which the vehicle is not a truck, t: the upper limit
/// of category N1 (light goods vehicles, Directive 2007/46/EC Annex II).
pub const MIN_GROSS_T: f64 = 3.5;

/// The gross mass EU Directive 96/53/EC (Annex I) allows a vehicle of
/// `axles` axles, t, and where it says so: two-axle motor vehicles 18 t
/// (point 2.3.1), three-axle 25 t or 26 t with twin tyres and air
/// suspension (2.3.2), four-axle with two steering axles 32 t (2.3.3), five
/// or six axles as a combination 40 t, 44 t carrying a 40-foot container in
/// combined transport (2.2.1). The larger figure of each.
pub fn road_gross_t(axles: usize) -> (f64, &'static str) {
    match axles {
        0..=2 => (18.0, "18 t for a two-axle motor vehicle, Annex I point 2.3.1"),
        3 => (26.0, "25–26 t for a three-axle motor vehicle, Annex I point 2.3.2"),
        4 => (32.0, "32 t for a four-axle motor vehicle, Annex I point 2.3.3"),
        _ => (44.0, "40–44 t for a five- or six-axle combination, Annex I point 2.2.1"),
    }
}

/// Obstacle heights above this are not a bump test, m.
const MAX_HEIGHT: f64 = 1.0;
/// Plausible ratio of the design moment to the static vehicle moment.
const DESIGN_RATIO: (f64, f64) = (0.5, 1000.0);
/// Largest plausible static bottom-fibre strain under one truck.
const MAX_STATIC_STRAIN: f64 = 2.0e-3;

/// The warnings for scenario `sc` with model `model` and its statics.
pub fn plausibility(sc: &Scenario, model: &Model, st: &Statics) -> Vec<Warning> {
    let mut w = Vec::new();
    let f1 = model.f1_bridge_hz();
    let l = sc.bridge.span;
    if f1 > F1_RANGE.1 {
        w.push(Warning {
            key: "bridge.I".into(),
            message: format!(
                "first frequency of the empty girder f1 = {f1:.1} Hz, above any bridge's ({}–{} Hz): \
                 I (or EI) in mm⁴ (N·mm²) instead of m⁴ (N·m²)? Or bridge.mass_per_length in t/m?",
                F1_RANGE.0, F1_RANGE.1
            ),
        });
    } else if f1 < F1_RANGE.0 {
        w.push(Warning {
            key: if l > SPAN_RANGE.1 { "bridge.span" } else { "bridge.mass_per_length" }.into(),
            message: format!(
                "first frequency of the empty girder f1 = {f1:.3e} Hz, below any bridge's ({}–{} Hz): \
                 span in mm instead of m, or mass_per_length in g/m?",
                F1_RANGE.0, F1_RANGE.1
            ),
        });
    }
    if !(SPAN_RANGE.0..=SPAN_RANGE.1).contains(&l) {
        w.push(Warning {
            key: "bridge.span".into(),
            message: format!(
                "span {l} m is outside {}–{} m (small and medium spans): mm or cm instead of m?",
                SPAN_RANGE.0, SPAN_RANGE.1
            ),
        });
    }
    let ratio = st.deflection.abs() / l;
    if ratio > DEFLECTION_OVER_SPAN {
        w.push(Warning {
            key: "bridge.EI".into(),
            message: format!(
                "static deflection under the truck is span / {:.0} ({:.4} m): a bridge deflects less than \
                 span / 100; EI too small (kN·m² instead of N·m²?)",
                1.0 / ratio,
                st.deflection
            ),
        });
    }
    let scale = truck(sc, model, st, &mut w);
    if sc.bump.height > MAX_HEIGHT {
        w.push(Warning {
            key: "bump.height".into(),
            message: format!(
                "obstacle height {} m is a {:.1} m drop (bump tests use 0.05–0.15 m): cm or mm instead of m?",
                sc.bump.height, sc.bump.height
            ),
        });
    }
    if let Some(d) = sc.bridge.design_moment {
        // Judged at a plausible truck: an implausible mass is its own warning.
        let r = d / (scale * st.moment.abs()).max(f64::MIN_POSITIVE);
        if st.moment > 0.0 && !(DESIGN_RATIO.0..=DESIGN_RATIO.1).contains(&r) {
            w.push(Warning {
                key: "bridge.design_moment".into(),
                message: format!(
                    "design moment {d:.6e} N·m is {r:.3e} × the truck's static moment {:.6e} N·m{} (expected \
                     {}–{}×): kN·m or MN·m instead of N·m?",
                    scale * st.moment,
                    if scale != 1.0 { " scaled to a plausible gross mass" } else { "" },
                    DESIGN_RATIO.0,
                    DESIGN_RATIO.1
                ),
            });
        }
    }
    if let Some(eps) = model.strain(scale * st.moment) {
        if eps.abs() > MAX_STATIC_STRAIN {
            w.push(Warning {
                key: "bridge.y_bottom".into(),
                message: format!(
                    "static bottom-fibre strain {eps:.3e} under the truck{} is beyond concrete's and steel's \
                     working range (< {MAX_STATIC_STRAIN:e}): y_bottom in mm instead of m, or EI too small?",
                    if scale != 1.0 { " scaled to a plausible gross mass" } else { "" }
                ),
            });
        }
    }
    w
}

/// The truck's gross mass and static axle loads against the road limits
/// (× [`ROAD_FACTOR`]), then each axle's static tire compression at a
/// plausible load: an implausible load is named by the key the user gave
/// (`vehicle.axles.K.load` when the truck is described by its axle loads,
/// else `vehicle.body_mass` or an axle's `mass`), and does not make the
/// tire stiffness look wrong.
/// Returns the factor that brings the gross mass into the plausible range
/// (1 when it is in it), by which the load-driven checks judge the statics.
fn truck(sc: &Scenario, model: &Model, st: &Statics, w: &mut Vec<Warning>) -> f64 {
    use crate::scenario::STANDARD_GRAVITY as G0;
    let v = &sc.vehicle;
    let n = v.axles.len();
    let by_loads = v.given_axle_loads.is_some();
    // Weighbridge loads, N: as given, or on rigid ground under standard gravity.
    let loads = v.given_axle_loads.clone().unwrap_or_else(|| v.rigid_ground_axle_loads(G0));
    let tonnes = |p: f64| p / G0 / 1e3;
    let gross_t = if by_loads { tonnes(loads.iter().sum()) } else { v.gross_mass() / 1e3 };
    let (road_t, road_src) = road_gross_t(n);
    let gross_hi = ROAD_FACTOR * road_t;
    let axle_hi = ROAD_FACTOR * ROAD_AXLE_T;
    let shown: Vec<String> = loads.iter().map(|p| format!("{:.1}", p / 1e3)).collect();
    let gross_high = gross_t > gross_hi;
    // Too heavy: the larger part is at fault; too light: the body, which is
    // most of any truck's mass.
    let gross_key = if by_loads {
        "vehicle.axles.load"
    } else if gross_high && v.axles.iter().map(|a| a.mass).sum::<f64>() > v.body_mass {
        "vehicle.axles.mass"
    } else {
        "vehicle.body_mass"
    };
    if gross_high {
        w.push(Warning {
            key: gross_key.into(),
            message: format!(
                "gross mass {gross_t:.1} t on {n} axles (static axle loads {} kN) is above {gross_hi} t, \
                 {ROAD_FACTOR} × the road limit of EU Directive 96/53/EC ({road_src}; test trucks exceed it, but \
                 not {ROAD_FACTOR} ×): {}",
                shown.join(" / "),
                if by_loads {
                    "axle loads are in N (an 11.5 t axle is 1.128e5 N): a digit too many?"
                } else {
                    "masses are in kg (the tbeam-36t body is 36,000 kg): g instead of kg, or a digit too many?"
                }
            ),
        });
    } else if gross_t < MIN_GROSS_T {
        w.push(Warning {
            key: gross_key.into(),
            message: format!(
                "gross mass {gross_t:.3} t is below {MIN_GROSS_T} t, the upper limit of a light goods vehicle \
                 (category N1, Directive 2007/46/EC); bump tests use trucks of 10–44 t: {}",
                if by_loads { "axle loads in kg or kN instead of N?" } else { "masses in t instead of kg?" }
            ),
        });
    }
    let mut load_high = vec![false; n];
    for (k, p) in loads.iter().enumerate() {
        let t = tonnes(*p);
        if t <= axle_hi {
            continue;
        }
        load_high[k] = true;
        let own = v.axles[k].mass / 1e3;
        let key = if by_loads {
            format!("vehicle.axles.{}.load", k + 1)
        } else if own > axle_hi {
            format!("vehicle.axles.{}.mass", k + 1)
        } else if gross_high {
            // The gross mass warning names vehicle.body_mass and lists this load.
            continue;
        } else {
            // A plausible gross mass on one axle: the CG is far off the axles' middle.
            format!("vehicle.axles.{}.offset", k + 1)
        };
        w.push(Warning {
            key,
            message: format!(
                "static load of axle {} is {:.1} kN ({t:.1} t), above {axle_hi} t, {ROAD_FACTOR} × the heaviest \
                 single axle EU Directive 96/53/EC allows on the road ({ROAD_AXLE_T} t, a driving axle, Annex I \
                 point 3): {}",
                k + 1,
                p / 1e3,
                if by_loads {
                    "the load is in N (an 11.5 t axle is 1.128e5 N): a digit too many?"
                } else if own > axle_hi {
                    "the axle's own (unsprung) mass is in kg: a digit too many?"
                } else {
                    "the body's CG is far off the axles (offsets in cm or mm instead of m?)"
                }
            ),
        });
    }
    // The tire compression at a plausible load: the load's share of an
    // implausible gross mass or axle load is scaled back into range first.
    let gross_scale = if gross_high {
        gross_hi / gross_t
    } else if gross_t < MIN_GROSS_T {
        MIN_GROSS_T / gross_t
    } else {
        1.0
    };
    for (k, a) in v.axles.iter().enumerate() {
        // The axle's force over its stiffness, whatever the number of wheels.
        let force: f64 = model.tires.iter().zip(st.tire_forces).filter(|(t, _)| t.axle == k).map(|(_, f)| f).sum();
        let axle_scale = if load_high[k] { axle_hi / tonnes(loads[k]) } else { 1.0 };
        let scale = gross_scale.min(axle_scale);
        let c = force * scale / a.tire_stiffness;
        if c > TIRE_COMPRESSION.1 || (c > 0.0 && c < TIRE_COMPRESSION.0) {
            w.push(Warning {
                key: "vehicle.axles.tire_stiffness".into(),
                message: format!(
                    "static tire compression of axle {} is {:.2} mm{} (trucks: {}–{} mm): tire_stiffness in \
                     kN/m or N/mm instead of N/m{}",
                    k + 1,
                    c * 1e3,
                    if scale != 1.0 { " even at a plausible load" } else { "" },
                    TIRE_COMPRESSION.0 * 1e3,
                    TIRE_COMPRESSION.1 * 1e3,
                    if scale != 1.0 {
                        " (check the loads first: see the warning above)"
                    } else {
                        ", or the mass in t?"
                    }
                ),
            });
        }
    }
    gross_scale
}
