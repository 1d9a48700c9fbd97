//! One scenario end to end (assembly, diagonalisation, three stages, summary)
//! for both integrators: the T-beam case of sweeps/tbeam-20m.toml, 10 and 20
//! modes, t_end = 5 s; and the space model (sweeps/tbeam-deck-20m.toml: five
//! girders, 8 harmonics, the 3-D truck) fresh and with cached systems, with
//! its parts (deck modes and static series, diagonalisation).

use bumpsweep::scenario::{set_dotted, Scenario};
use bumpsweep::{run_scenario, Model};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

/// The binary's allocator (src/main.rs), so that these times are the command's.
#[global_allocator]
static GLOBAL: bumpsweep::allocator::Allocator = bumpsweep::allocator::Allocator;

fn tbeam(modes: i64, method: &str) -> Scenario {
    let mut t: toml::Table = include_str!("../sweeps/tbeam-20m.toml").parse().unwrap();
    set_dotted(&mut t, "bridge.modes", toml::Value::Integer(modes)).unwrap();
    set_dotted(&mut t, "solver.method", toml::Value::String(method.into())).unwrap();
    set_dotted(&mut t, "solver.dt", toml::Value::Float(1e-4)).unwrap();
    set_dotted(&mut t, "solver.t_end", toml::Value::Float(5.0)).unwrap();
    Scenario::from_table(&t, "bench").unwrap()
}

fn scenario(c: &mut Criterion) {
    let mut g = c.benchmark_group("scenario");
    for modes in [10, 20] {
        let ex = tbeam(modes, "exact");
        g.bench_with_input(BenchmarkId::new("exact", modes), &ex, |b, sc| {
            b.iter(|| run_scenario(black_box(sc), "bench", false).unwrap())
        });
        let rk = tbeam(modes, "rk4");
        g.sample_size(20);
        g.bench_with_input(BenchmarkId::new("rk4_dt1e-4", modes), &rk, |b, sc| {
            b.iter(|| run_scenario(black_box(sc), "bench", false).unwrap())
        });
        g.sample_size(100);
    }
    g.finish();
    // Where the time of `exact` goes: diagonalising the contact sets versus the rest.
    let mut g = c.benchmark_group("exact_parts");
    for modes in [10, 20] {
        let sc = tbeam(modes, "exact");
        let m = Model::build(&sc).expect("the model builds");
        g.bench_with_input(BenchmarkId::new("diagonalise_stage3", modes), &m, |b, m| {
            b.iter(|| bumpsweep::solver::lti::ModalSystem::new(black_box(m), m.all_contact()).unwrap())
        });
        // Stage II (the bumped axle up): diagonalised from scratch, and
        // derived from Stage III by the rank-one update the solver uses.
        let released = m.bumped.iter().fold(m.all_contact(), |k, b| k & !(1 << b));
        g.bench_with_input(BenchmarkId::new("diagonalise_stage2", modes), &m, |b, m| {
            b.iter(|| bumpsweep::solver::lti::ModalSystem::new(black_box(m), released).unwrap())
        });
        let base = bumpsweep::solver::lti::ModalSystem::new(&m, m.all_contact()).unwrap();
        g.bench_with_input(BenchmarkId::new("derive_stage2", modes), &m, |b, m| {
            b.iter(|| bumpsweep::solver::lti::ModalSystem::derived(black_box(m), released, &base).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("assemble_model", modes), &sc, |b, sc| {
            b.iter(|| Model::build(black_box(sc)).expect("the model builds"))
        });
        let mut cache = bumpsweep::solver::exact::SystemCache::default();
        let opts = bumpsweep::solver::exact::ExactOptions::default();
        g.bench_with_input(BenchmarkId::new("solve_cached_systems", modes), &m, |b, m| {
            b.iter(|| {
                bumpsweep::solver::exact::solve_with(black_box(m), sc.bump.height, 5.0, &opts, &mut cache).unwrap()
            })
        });
    }
    g.finish();
}

fn space(c: &mut Criterion) {
    let sc = Scenario::from_toml_str(include_str!("../sweeps/tbeam-deck-20m.toml"), "bench").unwrap();
    let mut g = c.benchmark_group("space_model");
    g.sample_size(20);
    g.bench_function("fresh_scenario", |b| b.iter(|| run_scenario(black_box(&sc), "bench", false).unwrap()));
    g.bench_function("assemble_model", |b| {
        b.iter(|| {
            let m = Model::build(black_box(&sc)).expect("the model builds");
            // The static influences are summed in the build (memoised per model); the
            // outputs as before, so that the figure stays comparable.
            m.outputs(m.all_contact())
        })
    });
    let m = Model::build(&sc).expect("the model builds");
    g.bench_function("diagonalise_stage3", |b| {
        b.iter(|| bumpsweep::solver::lti::ModalSystem::new(black_box(&m), m.all_contact()).unwrap())
    });
    let mut cache = bumpsweep::solver::exact::SystemCache::default();
    let opts = bumpsweep::solver::exact::ExactOptions::default();
    g.bench_function("solve_cached_systems", |b| {
        b.iter(|| bumpsweep::solver::exact::solve_with(black_box(&m), sc.bump.height, 5.0, &opts, &mut cache).unwrap())
    });
    g.finish();
}

criterion_group!(benches, scenario, space);
criterion_main!(benches);
