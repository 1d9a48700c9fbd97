//! Plausibility of the derived quantities an engineer would sanity-check
//! before trusting a run: the empty girder's first frequency, the static
//! deflection over the span, the static tire compression, the obstacle
//! height, the design moment against the static vehicle moment, the strain.
//!
//! Each check catches a unit slip that is valid input but absurd physics
//! (`I` in mm⁴, the span in mm, the height in cm, the design moment in
//! kN·m) and names the key to look at. The bounds are an order of magnitude
//! outside what real small and medium span bridges and trucks give, so a
//! warning is never noise; `--strict` turns warnings into errors.

use crate::model::Model;
use crate::scenario::Scenario;
use std::fmt;

/// One plausibility warning: the key to look at and what is odd.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// Dotted key most likely at fault, e.g. `bridge.I`.
    pub key: &'static str,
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
            key: "bridge.I",
            message: format!(
                "first frequency of the empty girder f1 = {f1:.1} Hz, above any bridge's ({}–{} Hz): \
                 I (or EI) in mm⁴ (N·mm²) instead of m⁴ (N·m²)? Or bridge.mass_per_length in t/m?",
                F1_RANGE.0, F1_RANGE.1
            ),
        });
    } else if f1 < F1_RANGE.0 {
        w.push(Warning {
            key: if l > SPAN_RANGE.1 { "bridge.span" } else { "bridge.mass_per_length" },
            message: format!(
                "first frequency of the empty girder f1 = {f1:.3e} Hz, below any bridge's ({}–{} Hz): \
                 span in mm instead of m, or mass_per_length in g/m?",
                F1_RANGE.0, F1_RANGE.1
            ),
        });
    }
    if !(SPAN_RANGE.0..=SPAN_RANGE.1).contains(&l) {
        w.push(Warning {
            key: "bridge.span",
            message: format!(
                "span {l} m is outside {}–{} m (small and medium spans): mm or cm instead of m?",
                SPAN_RANGE.0, SPAN_RANGE.1
            ),
        });
    }
    let ratio = st.deflection.abs() / l;
    if ratio > DEFLECTION_OVER_SPAN {
        w.push(Warning {
            key: "bridge.EI",
            message: format!(
                "static deflection under the truck is span / {:.0} ({:.4} m): a bridge deflects less than \
                 span / 100; EI too small (kN·m² instead of N·m²?)",
                1.0 / ratio,
                st.deflection
            ),
        });
    }
    for (k, a) in sc.vehicle.axles.iter().enumerate() {
        // The axle's force over its stiffness, whatever the number of wheels.
        let force: f64 = model.tires.iter().zip(st.tire_forces).filter(|(t, _)| t.axle == k).map(|(_, f)| f).sum();
        let c = force / a.tire_stiffness;
        if c > TIRE_COMPRESSION.1 || (c > 0.0 && c < TIRE_COMPRESSION.0) {
            w.push(Warning {
                key: "vehicle.axles.tire_stiffness",
                message: format!(
                    "static tire compression of axle {} is {:.2} mm (trucks: {}–{} mm): tire_stiffness in \
                     kN/m or N/mm instead of N/m, or the mass in t?",
                    k + 1,
                    c * 1e3,
                    TIRE_COMPRESSION.0 * 1e3,
                    TIRE_COMPRESSION.1 * 1e3
                ),
            });
        }
    }
    if sc.bump.height > MAX_HEIGHT {
        w.push(Warning {
            key: "bump.height",
            message: format!(
                "obstacle height {} m is a {:.1} m drop (bump tests use 0.05–0.15 m): cm or mm instead of m?",
                sc.bump.height, sc.bump.height
            ),
        });
    }
    if let Some(d) = sc.bridge.design_moment {
        let r = d / st.moment.abs().max(f64::MIN_POSITIVE);
        if st.moment > 0.0 && !(DESIGN_RATIO.0..=DESIGN_RATIO.1).contains(&r) {
            w.push(Warning {
                key: "bridge.design_moment",
                message: format!(
                    "design moment {d:.6e} N·m is {r:.3e} × the truck's static moment {:.6e} N·m (expected \
                     {}–{}×): kN·m or MN·m instead of N·m?",
                    st.moment, DESIGN_RATIO.0, DESIGN_RATIO.1
                ),
            });
        }
    }
    if let Some(eps) = model.strain(st.moment) {
        if eps.abs() > MAX_STATIC_STRAIN {
            w.push(Warning {
                key: "bridge.y_bottom",
                message: format!(
                    "static bottom-fibre strain {eps:.3e} under the truck is beyond concrete's and steel's \
                     working range (< {MAX_STATIC_STRAIN:e}): y_bottom in mm instead of m, or EI too small?"
                ),
            });
        }
    }
    w
}
