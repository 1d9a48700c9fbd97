//! Load transverse distribution: the share `eta_i` of a vehicle's load that the
//! studied girder carries (docs/model.md), and the deck's lateral extent.
//!
//! Every method yields the influence ordinate `eta_i(e)` for a unit load at
//! transverse position `e` (m from girder 1 toward girder n); the coefficient
//! of a vehicle is the mean over its two wheel lines.
//!
//! These are pure functions of the deck's geometry, on the ground floor:
//! the scenario parser refuses a lateral position where the studied girder
//! carries no share (η ≤ 0) with them, and the single-girder model
//! ([`crate::model::bridge::SineGirder`]) takes its η from them; both see
//! the module as `crate::model::distribution` too.

/// How the influence ordinate of a girder is computed (docs/model.md): the
/// η methods of the single-girder model.
#[derive(Debug, Clone, PartialEq)]
pub enum DistributionMethod {
    /// The coefficient is stated directly.
    Given(f64),
    /// Rigid cross beams; `inertia` per girder (relative values suffice).
    EccentricCompression {
        /// Second moments of area per girder, m⁴.
        inertia: Vec<f64>,
    },
    /// Rigid cross beams with the torsion correction factor β.
    EccentricCompressionTorsion {
        /// Second moments of area per girder, m⁴.
        inertia: Vec<f64>,
        /// Torsion constants per girder, m⁴.
        torsion: Vec<f64>,
        /// Young's modulus, Pa.
        e: f64,
        /// Shear modulus, Pa.
        g: f64,
        /// Span used in β, m.
        span: f64,
    },
    /// Lever principle (deck cut at every girder).
    Lever,
    /// Hinge-jointed slabs with stiffness parameter γ.
    HingedPlate {
        /// γ = (π² E I / (4 G IT)) (b / L)².
        gamma: f64,
    },
}

/// Distribution coefficient of girder `girder` (0-based) of a deck with
/// girders at `positions` (m from girder 1) for a vehicle whose centreline
/// is at `lateral` (m from girder 1) with wheel lines `track` apart.
pub fn coefficient(method: &DistributionMethod, positions: &[f64], girder: usize, lateral: f64, track: f64) -> f64 {
    if let DistributionMethod::Given(eta) = method {
        return *eta;
    }
    0.5 * (ordinate(method, positions, girder, lateral - 0.5 * track)
        + ordinate(method, positions, girder, lateral + 0.5 * track))
}

/// Influence ordinate of girder `i` (0-based) for a unit load at `e` (m from girder 1).
pub fn ordinate(method: &DistributionMethod, positions: &[f64], i: usize, e: f64) -> f64 {
    let p = positions;
    match method {
        DistributionMethod::Given(eta) => *eta,
        DistributionMethod::EccentricCompression { inertia } => eccentric(p, inertia, i, e, 1.0),
        DistributionMethod::EccentricCompressionTorsion { inertia, torsion, e: young, g, span } => {
            let b = torsion_beta(p, inertia, torsion, *young, *g, *span);
            eccentric(p, inertia, i, e, b)
        }
        DistributionMethod::Lever => {
            let at_girders: Vec<f64> = (0..p.len()).map(|j| if j == i { 1.0 } else { 0.0 }).collect();
            interpolate(p, &at_girders, e)
        }
        DistributionMethod::HingedPlate { gamma } => {
            // By reciprocity (Maxwell–Betti) the share of slab i under a load on slab j
            // equals the share of slab j under a load on slab i: one solve gives the line.
            let shares = hinged_plate_shares(p.len(), *gamma, i);
            interpolate(p, &shares, e)
        }
    }
}

/// Lateral extent of a deck with members at `positions`, m on the
/// `bump.lateral` axis: `overhang` beyond the outer members' centrelines,
/// by default half the outer spacing (their tributary strips). None for one
/// member without an overhang (`deck.method = "given"`: no geometry).
pub fn lateral_extent(positions: &[f64], overhang: Option<f64>) -> Option<(f64, f64)> {
    let p = positions;
    let n = p.len();
    let (lo, hi) = match overhang {
        Some(o) => (o, o),
        None if n < 2 => return None,
        None => (0.5 * (p[1] - p[0]), 0.5 * (p[n - 1] - p[n - 2])),
    };
    Some((p[0] - lo, p[n - 1] + hi))
}

/// The η methods an engineer could apply to a deck of members of flexural
/// rigidity `ei` and torsional rigidity `gj` (N·m², per member) at
/// `positions` on span `span` (m), by name: the eccentric compression
/// without and with torsion, the lever rule, and (for identical members at
/// uniform spacing b) the hinged plate with γ = π² EI / (4 GJ) · (b / L)².
/// Empty for one member. Only the ratios of EI and GJ matter, so E = G = 1.
pub fn textbook_methods(
    ei: &[f64],
    gj: &[f64],
    positions: &[f64],
    span: f64,
) -> Vec<(&'static str, DistributionMethod)> {
    let mut methods: Vec<(&str, DistributionMethod)> = Vec::new();
    if ei.len() >= 2 {
        methods.push(("eccentric-compression", DistributionMethod::EccentricCompression { inertia: ei.to_vec() }));
        methods.push((
            "eccentric-compression-torsion",
            DistributionMethod::EccentricCompressionTorsion {
                inertia: ei.to_vec(),
                torsion: gj.to_vec(),
                e: 1.0,
                g: 1.0,
                span,
            },
        ));
        methods.push(("lever", DistributionMethod::Lever));
        let p = positions;
        let uniform = p.windows(3).all(|w| ((w[2] - w[1]) - (w[1] - w[0])).abs() <= 1e-9 * (w[2] - w[0]))
            && ei.iter().all(|x| *x == ei[0])
            && gj.iter().all(|x| *x == gj[0]);
        if uniform {
            let b = p[1] - p[0];
            let gamma = std::f64::consts::PI.powi(2) * ei[0] / (4.0 * gj[0]) * (b / span).powi(2);
            methods.push(("hinged-plate", DistributionMethod::HingedPlate { gamma }));
        }
    }
    methods
}

/// Centroid of the girder group, m from girder 1, weighted by the inertias.
fn centroid(positions: &[f64], inertia: &[f64]) -> f64 {
    let s: f64 = inertia.iter().sum();
    positions.iter().zip(inertia).map(|(p, i)| p * i).sum::<f64>() / s
}

/// Eccentric-compression ordinate (rigid cross beams), the eccentric term scaled by `beta`.
fn eccentric(positions: &[f64], inertia: &[f64], i: usize, e: f64, beta: f64) -> f64 {
    let c = centroid(positions, inertia);
    let sum_i: f64 = inertia.iter().sum();
    let sum_a2i: f64 = positions.iter().zip(inertia).map(|(p, ii)| (p - c).powi(2) * ii).sum();
    let a_i = positions[i] - c;
    inertia[i] / sum_i + beta * (e - c) * a_i * inertia[i] / sum_a2i
}

/// Torsion correction factor β = 1 / (1 + G L² ΣIT / (12 E Σ a² I)).
pub fn torsion_beta(positions: &[f64], inertia: &[f64], torsion: &[f64], e: f64, g: f64, span: f64) -> f64 {
    let c = centroid(positions, inertia);
    let sum_a2i: f64 = positions.iter().zip(inertia).map(|(p, ii)| (p - c).powi(2) * ii).sum();
    let sum_it: f64 = torsion.iter().sum();
    1.0 / (1.0 + g * span * span * sum_it / (12.0 * e * sum_a2i))
}

/// Shares of the `n` hinge-jointed slabs under a unit sine load on slab `p` (0-based).
///
/// Solves `(1-γ) g_{j-1} - 2(1+γ) g_j + (1-γ) g_{j+1} = P_{j+1} - P_j` for the
/// hinge forces (tridiagonal, Thomas algorithm); slab j carries `P_j + g_{j-1} - g_j`.
pub fn hinged_plate_shares(n: usize, gamma: f64, p: usize) -> Vec<f64> {
    let m = n - 1; // hinges
    let load = |j: usize| if j == p { 1.0 } else { 0.0 };
    let (lo, di, up) = (1.0 - gamma, -2.0 * (1.0 + gamma), 1.0 - gamma);
    let mut c = vec![0.0; m];
    let mut d: Vec<f64> = (0..m).map(|j| load(j + 1) - load(j)).collect();
    // Forward sweep.
    let mut denom = di;
    c[0] = up / denom;
    d[0] /= denom;
    for j in 1..m {
        denom = di - lo * c[j - 1];
        c[j] = up / denom;
        d[j] = (d[j] - lo * d[j - 1]) / denom;
    }
    for j in (0..m.saturating_sub(1)).rev() {
        d[j] -= c[j] * d[j + 1];
    }
    let g = |j: isize| {
        if j < 0 || j as usize >= m {
            0.0
        } else {
            d[j as usize]
        }
    };
    (0..n).map(|j| load(j) + g(j as isize - 1) - g(j as isize)).collect()
}

/// Piecewise-linear interpolation of ordinates given at the girder positions,
/// extended linearly beyond the outermost girders (the statics of the edge cantilever).
fn interpolate(positions: &[f64], values: &[f64], e: f64) -> f64 {
    let n = positions.len();
    let seg = if e <= positions[0] {
        0
    } else if e >= positions[n - 1] {
        n - 2
    } else {
        positions.partition_point(|p| *p <= e) - 1
    };
    let seg = seg.min(n - 2);
    let (x0, x1) = (positions[seg], positions[seg + 1]);
    let (y0, y1) = (values[seg], values[seg + 1]);
    y0 + (y1 - y0) * (e - x0) / (x1 - x0)
}
