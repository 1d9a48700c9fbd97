//! The exact integrator's peaks against dense sampling of the same process:
//! an oracle for the branch and bound, its concavity pruning and the Newton
//! polish (the speed-ups of docs/dev/perf-log.md changed all three). The history (every 20 µs) is sampled
//! from the closed form without any peak search, so
//!
//! - no sample may exceed a reported maximum (or undercut a minimum) beyond
//!   rounding, 1e-12 of the quantity's scale: a missed peak fails here;
//! - the parabola through the best sample and its two neighbours, whose
//!   vertex is within O(Δt³ Q''') of the true extremum, must agree with the
//!   reported value to 1e-7 of the scale: a value found where the process
//!   never goes fails here.
//!
//! The cases include the two rows of the height benchmark where a first
//! version of the concavity pruning evaluated past a segment's end (1e-4 of
//! the scale, caught by `scripts/compare_runs.py`); that version's exact
//! path to the error was not reproduced through `run_scenario`, so this test
//! is not claimed to catch it.

mod common;
use common::*;

/// (largest sample, the parabola's vertex value at it), for `sign` = 1 (max) or -1 (min).
fn sampled_extreme(v: &[f64], sign: f64) -> (f64, f64) {
    let (i, best) =
        v.iter().enumerate().map(|(i, x)| (i, sign * x)).fold((0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
    if i == 0 || i + 1 >= v.len() {
        return (best, best);
    }
    let (a, b, c) = (sign * v[i - 1], best, sign * v[i + 1]);
    let curv = a - 2.0 * b + c;
    let vertex = if curv < 0.0 { b - (c - a) * (c - a) / (8.0 * curv) } else { b };
    (best, vertex)
}

fn check(name: &str, what: &str, reported: f64, samples: &[f64], sign: f64) {
    let scale = samples.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (best, vertex) = sampled_extreme(samples, sign);
    let rep = sign * reported;
    assert!(best <= rep + 1e-12 * scale, "{name}: {what}: a sample {best} beyond the reported {rep} (scale {scale})");
    assert!(
        (rep - vertex).abs() <= 1e-7 * scale,
        "{name}: {what}: reported {rep} vs the sampled parabola's {vertex} (scale {scale})"
    );
}

#[test]
fn peaks_are_the_extremes_of_the_densely_sampled_process() {
    // sweeps/bench-tbeam-heights.toml without its [sweep] table.
    let bench = include_str!("../sweeps/bench-tbeam-heights.toml").split("[sweep]").next().unwrap_or("").to_string();
    let mut cases = Vec::new();
    for h in ["0.02", "0.08", "0.15", "0.23"] {
        for contact in ["\"unilateral\"", "\"bilateral\""] {
            cases.push((format!("tbeam h={h} {contact}"), TBEAM, h, contact));
        }
    }
    for h in ["0.05", "0.2"] {
        cases.push((format!("3-axle slab h={h}"), TRUCK3, h, "\"unilateral\""));
    }
    // The two rows of sweeps/bench-tbeam-heights.toml where the first try
    // found a least moment beyond the segment's end (lateral 1.5 and 2.3 m).
    for (lat, h) in [("1.5", "0.157328664332"), ("2.3", "0.154202101051")] {
        cases.push((format!("bench lateral {lat} h={h}"), bench.as_str(), h, "\"unilateral\""));
    }
    for (name, base, h, contact) in cases {
        let lateral = name.strip_prefix("bench lateral ").and_then(|r| r.split(' ').next()).unwrap_or("");
        let mut over = vec![
            ("bump.height", h),
            ("solver.method", "\"exact\""),
            ("solver.contact", contact),
            ("solver.t_end", "1.5"),
            ("solver.output_dt", "2.0e-5"),
        ];
        if !lateral.is_empty() {
            over.push(("bump.lateral", lateral));
        }
        let sc = scenario(base, &over);
        let (_, r) = solve(&sc);
        let (_, rh) = solve_history(&sc);
        let hist = rh.history.as_ref().expect("history");
        // The history run follows the whole horizon (no early stop): the
        // same summary, to rounding.
        assert!(rel(rh.peak_moment.value, r.peak_moment.value) < 1e-12, "{name}: early stop changed the peak");
        check(&name, "peak moment", r.peak_moment.value, &hist.moment, 1.0);
        check(&name, "least moment", r.min_moment.value, &hist.moment, -1.0);
        check(&name, "peak deflection", r.peak_deflection.value, &hist.deflection, 1.0);
        let all_tires: Vec<f64> = hist.tire.iter().flatten().copied().collect();
        let scale = all_tires.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let top = all_tires.iter().fold(f64::MIN, |m, x| m.max(*x));
        assert!(top <= r.peak_tire_force.value + 1e-12 * scale, "{name}: a tire sample above the peak tire force");
        assert!(r.peak_tire_force.value - top <= 1e-3 * scale, "{name}: peak tire force not reached by the samples");
    }
}

/// The space model against dense sampling: the deck's 87 eigen terms,
/// where the third-order Taylor bounds prune most (the body roll's flat
/// start at rest, member moments rising into a touchdown), every member's
/// peaks and the body roll, over the drop and the first bounces.
///
/// `Response.members` and the history's member curves are both in probe
/// rank order (rank 0 is `deck.girder`), so a member's curve is found by its
/// rank, not by its member number; the case with `deck.girder = 3` fails if
/// the two are mixed.
#[test]
fn deck_peaks_are_the_extremes_of_the_densely_sampled_process() {
    let deck = include_str!("../sweeps/bench-deck-heights.toml").split("[sweep]").next().unwrap_or("").to_string();
    for (lat, h, girder) in [("1.1", "0.23", "1"), ("1.1", "0.05", "1"), ("0.3", "0.15", "1"), ("1.1", "0.23", "3")] {
        let name = format!("deck lateral {lat} h={h} girder {girder}");
        let over = [
            ("bump.height", h),
            ("bump.lateral", lat),
            ("deck.girder", girder),
            ("solver.t_end", "0.8"),
            ("solver.output_dt", "2.0e-5"),
        ];
        let sc = scenario(&deck, &over);
        let (_, r) = solve(&sc);
        let (_, rh) = solve_history(&sc);
        let hist = rh.history.as_ref().expect("history");
        assert!(rel(rh.peak_roll.value, r.peak_roll.value) < 1e-12, "{name}: early stop changed the peak roll");
        // Stage I's static roll is in the summary, not in the sampled stages.
        let roll: Vec<f64> = hist.dofs[2].iter().map(|x| x.abs()).collect();
        check(&name, "peak roll", r.peak_roll.value, &roll, 1.0);
        assert!(!r.members.is_empty(), "{name}: a deck reports its members");
        assert_eq!(r.members[0].member + 1, girder.parse::<usize>().unwrap(), "{name}: rank 0 is deck.girder");
        for (rank, m) in r.members.iter().enumerate() {
            let what = |q: &str| format!("member {} {q}", m.member + 1);
            check(&name, &what("peak moment"), m.peak_moment.value, &hist.member_moment[rank], 1.0);
            check(&name, &what("least moment"), m.min_moment.value, &hist.member_moment[rank], -1.0);
            check(&name, &what("peak deflection"), m.peak_deflection.value, &hist.member_deflection[rank], 1.0);
        }
    }
}

/// Deferred resolution (the candidates of up to `batch` segments resolved
/// together, after all their grid values are in) against resolving each
/// segment before the next is entered (`batch = 1`, the order before the
/// deferral): the same peaks to rounding, the same early stop to the bit.
/// The cases bounce (several lift-offs, so many segments are pending at
/// once) on the single girder, the 3-axle truck and the space model;
/// `batch = 2` flushes in the middle of the process.
#[test]
fn deferred_peak_resolution_changes_nothing_but_speed() {
    use bumpsweep::solver::exact::{solve, ExactOptions};
    let deck = include_str!("../sweeps/bench-deck-heights.toml").split("[sweep]").next().unwrap_or("").to_string();
    type Case<'a> = (&'a str, &'a str, Vec<(&'a str, &'a str)>);
    let cases: [Case; 4] = [
        ("tbeam 0.15 m", TBEAM, vec![("bump.height", "0.15")]),
        ("tbeam 0.08 m", TBEAM, vec![("bump.height", "0.08")]),
        ("3-axle truck", TRUCK3, vec![]),
        ("deck 0.25 m", &deck, vec![("bump.height", "0.25")]),
    ];
    for (name, base, over) in cases {
        let sc = scenario(base, &over);
        let m = bumpsweep::Model::build(&sc).expect("the model builds");
        let one = solve(&m, sc.bump.height, 5.0, &ExactOptions { batch: 1, ..Default::default() }).unwrap();
        assert!(one.switches >= 1, "{name}: one segment only, nothing to defer");
        for batch in [2, ExactOptions::default().batch] {
            let r = solve(&m, sc.bump.height, 5.0, &ExactOptions { batch, ..Default::default() }).unwrap();
            assert_eq!(r.t_followed, one.t_followed, "{name}, batch {batch}: early stop moved");
            assert_eq!(r.switches, one.switches, "{name}, batch {batch}");
            let mut pairs = vec![
                ("peak moment", r.peak_moment, one.peak_moment),
                ("min moment", r.min_moment, one.min_moment),
                ("peak deflection", r.peak_deflection, one.peak_deflection),
                ("peak accel", r.peak_accel, one.peak_accel),
                ("min tire force", r.min_tire_force, one.min_tire_force),
                ("peak tire force", r.peak_tire_force, one.peak_tire_force),
                ("decay max", r.decay_moment_max, one.decay_moment_max),
                ("decay min", r.decay_moment_min, one.decay_moment_min),
                ("roll", r.peak_roll, one.peak_roll),
            ];
            for (a, b) in r.members.iter().zip(&one.members) {
                pairs.push(("member peak moment", a.peak_moment, b.peak_moment));
                pairs.push(("member min moment", a.min_moment, b.min_moment));
                pairs.push(("member deflection", a.peak_deflection, b.peak_deflection));
                pairs.push(("member accel", a.peak_accel, b.peak_accel));
            }
            // Scale: the largest size among the quantity's peak and least.
            let scale = r.peak_moment.value.abs().max(r.min_moment.value.abs());
            for (what, a, b) in pairs {
                let s = if what.contains("moment") || what.starts_with("decay") { scale } else { b.value.abs() };
                assert!(
                    (a.value - b.value).abs() <= 1e-12 * s.max(f64::MIN_POSITIVE),
                    "{name}, batch {batch}: {what} {} vs {}",
                    a.value,
                    b.value
                );
            }
        }
    }
}
