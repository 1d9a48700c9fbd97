//! Load transverse distribution: the share `eta_i` of a vehicle's load that the
//! studied girder carries (docs/model.md#distribution).
//!
//! Every method yields the influence ordinate `eta_i(e)` for a unit load at
//! transverse position `e` (m from girder 1 toward girder n); the coefficient
//! of a vehicle is the mean over its two wheel lines.

use crate::scenario::{Deck, DistributionMethod};

/// Distribution coefficient of the studied girder for a vehicle whose
/// centreline is at `lateral` (m from girder 1) with wheel lines `track` apart.
pub fn coefficient(deck: &Deck, lateral: f64, track: f64) -> f64 {
    if let DistributionMethod::Given(eta) = deck.method {
        return eta;
    }
    0.5 * (ordinate(deck, deck.girder, lateral - 0.5 * track) + ordinate(deck, deck.girder, lateral + 0.5 * track))
}

/// Influence ordinate of girder `i` (0-based) for a unit load at `e` (m from girder 1).
pub fn ordinate(deck: &Deck, i: usize, e: f64) -> f64 {
    let p = &deck.positions;
    match &deck.method {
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
        // The space model has no coefficient: the deck carries the wheels
        // where they stand (its static share is `eta_static`, recovered).
        DistributionMethod::Harmonic(_) => f64::NAN,
    }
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
