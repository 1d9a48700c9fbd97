//! The summary row of one scenario: the column names of docs/output.md#summary, SI units.

use crate::model::Model;
use crate::scenario::{ContactLaw, Method, MomentMethod, Scenario};
use crate::solver::Response;
use serde::Serialize;

/// One scenario's results, as a row of `DIR/summary/*.parquet` and the object of `simulate --json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Stable id of the scenario within its sweep (0 for `simulate`).
    pub scenario_id: u64,
    /// "ok", or the error message.
    pub status: String,
    /// Obstacle height, m.
    pub bump_height_m: f64,
    /// Vehicle centreline from girder 1, m.
    pub lateral_m: f64,
    /// Body mass, kg.
    pub body_mass_kg: f64,
    /// Span, m.
    pub span_m: f64,
    /// Studied girder, 1-based.
    pub girder: u32,
    /// Transverse distribution coefficient.
    pub eta: f64,
    /// Start of Stage III, s.
    pub t_touchdown_s: f64,
    /// End of the roll-off arc `t_e` (0 for the instant release), s.
    pub release_end_s: f64,
    /// Peak deflection at the section (Stage I included), m.
    pub peak_deflection_m: f64,
    /// Its time, s.
    pub t_peak_deflection_s: f64,
    /// Peak sagging moment (Stage I included), N·m.
    #[serde(rename = "peak_moment_Nm")]
    pub peak_moment_nm: f64,
    /// Its time, s.
    pub t_peak_moment_s: f64,
    /// Least moment, N·m.
    #[serde(rename = "min_moment_Nm")]
    pub min_moment_nm: f64,
    /// Final static moment, N·m.
    #[serde(rename = "static_moment_Nm")]
    pub static_moment_nm: f64,
    /// Peak moment / static moment.
    pub daf: f64,
    /// Bottom-fibre strain at the peak moment (null without `bridge.y_bottom`).
    pub peak_strain: Option<f64>,
    /// Largest |acceleration| from touchdown on, band-limited, m/s².
    pub peak_accel_m_s2: f64,
    /// Least tire force after the landing tires' first maxima, N (null if that window never opened).
    #[serde(rename = "min_tire_force_N")]
    pub min_tire_force_n: Option<f64>,
    /// Contact losses after the first landing.
    pub liftoffs: u32,
    /// First frequency of the empty girder, Hz.
    pub f1_bridge_hz: f64,
    /// First girder-dominated frequency of the loaded (Stage III) system, Hz.
    pub f1_coupled_hz: Option<f64>,
    // ---- the columns added after the first set (all in docs/output.md#summary) ----
    /// Damping ratio of that coupled eigenpair.
    pub zeta1_coupled: Option<f64>,
    /// Integrator used.
    pub method: &'static str,
    /// Contact law used.
    pub contact: &'static str,
    /// Moment recovery used.
    pub moment_method: &'static str,
    /// Number of girder modes.
    pub modes: u32,
    /// Stage I (static, obstacle in place) moment, N·m.
    #[serde(rename = "stage1_moment_Nm")]
    pub stage1_moment_nm: f64,
    /// Final static deflection, m.
    pub static_deflection_m: f64,
    /// Impact coefficient μ = DAF − 1.
    pub impact_coefficient: f64,
    /// Time of the least moment, s.
    pub t_min_moment_s: f64,
    /// Time of the peak acceleration, s.
    pub t_peak_accel_s: f64,
    /// Peak moment / design moment (null without `bridge.design_moment`).
    pub moment_utilisation: Option<f64>,
    /// Largest force of any tire over the whole process, N (the impact on the deck).
    #[serde(rename = "peak_tire_force_N")]
    pub peak_tire_force_n: f64,
    /// Its time, s.
    pub t_peak_tire_force_s: f64,
    /// Contact switches of any kind.
    pub contact_switches: u32,
    /// Time up to which the response was followed, s.
    pub t_followed_s: f64,
    /// Free-decay signal: largest excursion of the moment from its final
    /// static value from touchdown on, N·m (what the gauges ring with; the
    /// minimum useful height is judged on it, never on `peak_moment_Nm`).
    #[serde(rename = "decay_moment_amplitude_Nm")]
    pub decay_moment_amplitude_nm: f64,
    /// That amplitude as bottom-fibre strain (null without `bridge.y_bottom`).
    pub decay_strain_amplitude: Option<f64>,
    /// Dead-load moment at the section, N·m (given, or self-weight plus superimposed dead load).
    #[serde(rename = "dead_load_moment_Nm")]
    pub dead_load_moment_nm: f64,
    /// Dead-load moment plus the vehicle's peak moment, N·m.
    #[serde(rename = "total_peak_moment_Nm")]
    pub total_peak_moment_nm: f64,
    /// (Dead + vehicle peak moment) / design moment (null without `bridge.design_moment`).
    pub total_moment_utilisation: Option<f64>,
    /// Axle (1-based) whose tire carries `peak_tire_force_N`.
    pub peak_tire_force_axle: u32,
    /// Gross vehicle mass: body plus axles, kg.
    pub gross_mass_kg: f64,
    /// Static axle loads on rigid level ground, N, front first (`simulate --json` only).
    #[serde(rename = "static_axle_loads_N")]
    pub static_axle_loads_n: Vec<f64>,
    /// Warnings, "; "-separated (empty when none): solver notes and the
    /// plausibility checks of [`crate::checks`].
    pub warnings: String,
    // ---- the space model (`deck.method = "harmonic"`; null otherwise) ----
    /// The member with the largest peak moment over its design moment (or
    /// the largest peak moment when none is given), 1-based.
    pub governing_girder: Option<u32>,
    /// Its peak moment, N·m.
    #[serde(rename = "governing_peak_moment_Nm")]
    pub governing_peak_moment_nm: Option<f64>,
    /// Its peak moment over its design moment.
    pub governing_utilisation: Option<f64>,
    /// Equivalent distribution factor of `deck.girder`: its final static
    /// moment over the sum of every member's.
    pub eta_static: Option<f64>,
    /// Largest |body roll| over the whole process, rad.
    pub peak_roll_rad: Option<f64>,
    // ---- the bridge-mode signal (docs/model.md#bridge-mode) ----
    /// Damped frequency of the bridge pair of the contact set at touchdown, Hz (null: no such pair).
    pub bridge_mode_hz: Option<f64>,
    /// The bridge pair's moment amplitude at the section at touchdown, N·m:
    /// what the gauges' record carries of the loaded bridge's first mode.
    #[serde(rename = "bridge_mode_moment_amplitude_Nm")]
    pub bridge_mode_moment_amplitude_nm: Option<f64>,
    /// That amplitude as bottom-fibre strain (null without `bridge.y_bottom`).
    pub bridge_mode_strain_amplitude: Option<f64>,
    /// The bridge pair's band-limited acceleration amplitude at the section at touchdown, m/s²
    /// (the signal of an acceleration threshold).
    pub bridge_mode_accel_amplitude_m_s2: Option<f64>,
    /// Every member's results (`DIR/girders/`, and the `girders` array of `simulate --json`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub girders: Vec<GirderRow>,
}

/// One member's results in one scenario: a row of `DIR/girders/*.parquet`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct GirderRow {
    /// Stable id of the scenario within its sweep.
    pub scenario_id: u64,
    /// Member, 1-based.
    pub girder: u32,
    /// Peak sagging moment at the section (Stage I included), N·m.
    #[serde(rename = "peak_moment_Nm")]
    pub peak_moment_nm: f64,
    /// Its time, s.
    pub t_peak_moment_s: f64,
    /// Least moment, N·m.
    #[serde(rename = "min_moment_Nm")]
    pub min_moment_nm: f64,
    /// Final static moment, N·m.
    #[serde(rename = "static_moment_Nm")]
    pub static_moment_nm: f64,
    /// Peak over final static moment.
    pub daf: f64,
    /// Peak deflection at the section, m.
    pub peak_deflection_m: f64,
    /// Bottom-fibre strain at the peak moment (null without the member's `y_bottom`).
    pub peak_strain: Option<f64>,
    /// Largest |band-limited acceleration| from touchdown on, m/s².
    pub peak_accel_m_s2: f64,
    /// Final static moment over the sum of every member's.
    pub eta_static: f64,
    /// Peak moment over the member's design moment (null without one).
    pub moment_utilisation: Option<f64>,
    /// The member's free-decay signal: largest excursion of its moment from
    /// its final static value from touchdown on, N·m.
    #[serde(rename = "decay_moment_amplitude_Nm")]
    pub decay_moment_amplitude_nm: f64,
    /// That signal as bottom-fibre strain (null without the member's `y_bottom`).
    pub decay_strain_amplitude: Option<f64>,
    /// The member's dead-load moment at the section, N·m.
    #[serde(rename = "dead_load_moment_Nm")]
    pub dead_load_moment_nm: f64,
    /// (Dead load + peak moment) over the member's design moment (null without one).
    pub total_moment_utilisation: Option<f64>,
    /// The bridge pair's moment amplitude at the member's section at touchdown, N·m.
    #[serde(rename = "bridge_mode_moment_amplitude_Nm")]
    pub bridge_mode_moment_amplitude_nm: Option<f64>,
    /// That amplitude as bottom-fibre strain (null without the member's `y_bottom`).
    pub bridge_mode_strain_amplitude: Option<f64>,
    /// The bridge pair's band-limited acceleration amplitude at touchdown, m/s².
    pub bridge_mode_accel_amplitude_m_s2: Option<f64>,
}

/// The member rows of a space-model response and the index of the
/// governing one (docs/model.md#space-reported: largest utilisation, or largest peak moment
/// without design moments; within 1e-9 relative the lowest number wins).
pub fn girder_rows(sc: &Scenario, model: &Model, r: &Response) -> (Vec<GirderRow>, Option<usize>) {
    if !sc.is_space() {
        return (Vec::new(), None);
    }
    let bridge = &model.bridge;
    let total: f64 = r.members.iter().map(|m| m.static_moment).sum();
    let mut rows: Vec<GirderRow> = r
        .members
        .iter()
        .enumerate()
        .map(|(rank, m)| {
            let j = m.member;
            GirderRow {
                scenario_id: 0,
                girder: j as u32 + 1,
                peak_moment_nm: m.peak_moment.value,
                t_peak_moment_s: m.peak_moment.t,
                min_moment_nm: m.min_moment.value,
                static_moment_nm: m.static_moment,
                daf: m.peak_moment.value / m.static_moment,
                peak_deflection_m: m.peak_deflection.value,
                peak_strain: bridge.y_bottom(j).map(|y| m.peak_moment.value * y / bridge.flexural_rigidity(rank)),
                peak_accel_m_s2: m.peak_accel.value,
                eta_static: m.static_moment / total,
                moment_utilisation: bridge.design_moment(j).map(|dm| m.peak_moment.value / dm),
                decay_moment_amplitude_nm: m.decay_amplitude(),
                decay_strain_amplitude: bridge
                    .y_bottom(j)
                    .map(|y| m.decay_amplitude() * y / bridge.flexural_rigidity(rank)),
                dead_load_moment_nm: bridge.dead_load_moment(j, model.gravity),
                total_moment_utilisation: bridge
                    .design_moment(j)
                    .map(|dm| (bridge.dead_load_moment(j, model.gravity) + m.peak_moment.value) / dm),
                bridge_mode_moment_amplitude_nm: finite(m.bridge_mode_moment),
                bridge_mode_strain_amplitude: bridge
                    .y_bottom(j)
                    .and_then(|y| finite(m.bridge_mode_moment * y / bridge.flexural_rigidity(rank))),
                bridge_mode_accel_amplitude_m_s2: finite(m.bridge_mode_accel),
            }
        })
        .collect();
    rows.sort_by_key(|g| g.girder);
    let by_design = rows.iter().all(|g| g.moment_utilisation.is_some());
    let measure = |g: &GirderRow| if by_design { g.moment_utilisation.unwrap_or(f64::NAN) } else { g.peak_moment_nm };
    let top = rows.iter().map(measure).fold(f64::NEG_INFINITY, f64::max);
    let gov = rows.iter().position(|g| measure(g) >= top - 1e-9 * top.abs());
    (rows, gov)
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl Summary {
    /// Builds the row of scenario `sc` from its model and response.
    pub fn new(sc: &Scenario, model: &Model, r: &Response) -> Self {
        let daf = r.peak_moment.value / r.static_moment;
        let (girders, gov) = girder_rows(sc, model, r);
        let space = !girders.is_empty();
        let studied = girders.iter().find(|g| g.girder as usize == sc.deck.girder + 1);
        let eta_static = studied.map(|g| g.eta_static);
        let design = model.bridge.design_moment(sc.deck.girder);
        let dead = model.bridge.dead_load_moment(sc.deck.girder, model.gravity);
        let checks = crate::checks::plausibility(
            sc,
            model,
            &crate::checks::Statics {
                deflection: r.static_deflection,
                moment: r.static_moment,
                tire_forces: &r.static_tire_forces,
            },
        );
        Summary {
            scenario_id: 0,
            status: "ok".into(),
            bump_height_m: sc.bump.height,
            lateral_m: sc.bump.lateral,
            body_mass_kg: sc.vehicle.body_mass,
            span_m: sc.bridge.span,
            girder: sc.deck.girder as u32 + 1,
            eta: eta_static.unwrap_or(model.eta),
            t_touchdown_s: r.t_touchdown,
            release_end_s: match sc.bump.release {
                crate::scenario::Release::RollOff(law) => law.end(sc.bump.height),
                crate::scenario::Release::Instant => 0.0,
            },
            peak_deflection_m: r.peak_deflection.value,
            t_peak_deflection_s: r.peak_deflection.t,
            peak_moment_nm: r.peak_moment.value,
            t_peak_moment_s: r.peak_moment.t,
            min_moment_nm: r.min_moment.value,
            static_moment_nm: r.static_moment,
            daf,
            peak_strain: model.strain(r.peak_moment.value),
            peak_accel_m_s2: r.peak_accel.value,
            min_tire_force_n: finite(r.min_tire_force.value),
            liftoffs: r.liftoffs,
            f1_bridge_hz: model.f1_bridge_hz(),
            f1_coupled_hz: finite(r.f1_coupled_hz),
            zeta1_coupled: finite(r.zeta1_coupled),
            method: match sc.solver.method {
                Method::Exact => "exact",
                Method::Rk4 => "rk4",
            },
            contact: match sc.solver.contact {
                ContactLaw::Unilateral => "unilateral",
                ContactLaw::Bilateral => "bilateral",
            },
            moment_method: match sc.solver.moment {
                MomentMethod::ModeAcceleration => "mode-acceleration",
                MomentMethod::Modal => "modal",
            },
            modes: sc.bridge.modes as u32,
            stage1_moment_nm: r.stage1_moment,
            static_deflection_m: r.static_deflection,
            impact_coefficient: daf - 1.0,
            t_min_moment_s: r.min_moment.t,
            t_peak_accel_s: r.peak_accel.t,
            moment_utilisation: design.map(|d| r.peak_moment.value / d),
            peak_tire_force_n: r.peak_tire_force.value,
            t_peak_tire_force_s: r.peak_tire_force.t,
            contact_switches: r.switches as u32,
            t_followed_s: r.t_followed,
            decay_moment_amplitude_nm: r.decay_amplitude(),
            decay_strain_amplitude: model.strain(r.decay_amplitude()),
            dead_load_moment_nm: dead,
            total_peak_moment_nm: dead + r.peak_moment.value,
            total_moment_utilisation: design.map(|d| (dead + r.peak_moment.value) / d),
            peak_tire_force_axle: r.peak_tire_axle as u32 + 1,
            gross_mass_kg: sc.vehicle.gross_mass(),
            static_axle_loads_n: sc.vehicle.rigid_ground_axle_loads(crate::scenario::STANDARD_GRAVITY),
            warnings: r
                .warnings
                .iter()
                .cloned()
                .chain(checks.iter().map(|w| w.to_string()))
                .collect::<Vec<_>>()
                .join("; "),
            governing_girder: gov.map(|i| girders[i].girder),
            governing_peak_moment_nm: gov.map(|i| girders[i].peak_moment_nm),
            governing_utilisation: gov.and_then(|i| girders[i].moment_utilisation),
            eta_static,
            peak_roll_rad: space.then_some(r.peak_roll.value),
            bridge_mode_hz: finite(r.bridge_mode_hz),
            bridge_mode_moment_amplitude_nm: finite(r.members[0].bridge_mode_moment),
            bridge_mode_strain_amplitude: model.strain(r.members[0].bridge_mode_moment).and_then(finite),
            bridge_mode_accel_amplitude_m_s2: finite(r.members[0].bridge_mode_accel),
            girders,
        }
    }
}
