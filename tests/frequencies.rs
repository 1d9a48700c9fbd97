//! Coupled frequencies against closed forms: a symmetric sprung vehicle on a
//! one-mode girder (a 2×2 pitch determinant and a 3×3 bounce determinant,
//! rooted here by bisection), and the rigid-deck limit against the vehicle
//! alone on rigid ground.

mod common;
use bumpsweep::solver::lti::ModalSystem;
use common::*;
use std::f64::consts::PI;

/// Determinant of `k - lam m` (row-major, `n × n`, `m` diagonal) by Gaussian elimination.
fn det(k: &[f64], m: &[f64], n: usize, lam: f64) -> f64 {
    let mut a: Vec<f64> = k.to_vec();
    for i in 0..n {
        a[i * n + i] -= lam * m[i];
    }
    let mut d = 1.0;
    for c in 0..n {
        let p = (c..n).max_by(|x, y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs())).unwrap();
        if p != c {
            for j in 0..n {
                a.swap(c * n + j, p * n + j);
            }
            d = -d;
        }
        let piv = a[c * n + c];
        if piv == 0.0 {
            return 0.0;
        }
        d *= piv;
        for r in c + 1..n {
            let f = a[r * n + c] / piv;
            for j in c..n {
                a[r * n + j] -= f * a[c * n + j];
            }
        }
    }
    d
}

/// Natural frequencies (Hz) of the undamped `k, m` system: sign changes of the
/// determinant on a fine logarithmic scan of ω², refined by bisection.
fn frequencies(k: &[f64], m: &[f64], n: usize) -> Vec<f64> {
    let top: f64 = (0..n).map(|i| k[i * n + i] / m[i]).sum::<f64>() * 1.01;
    let mut roots = Vec::new();
    let steps = 200_000;
    let (lo, hi) = (1e-3f64, top);
    let mut prev_l = lo;
    let mut prev = det(k, m, n, lo);
    for s in 1..=steps {
        let l = lo * (hi / lo).powf(s as f64 / steps as f64);
        let d = det(k, m, n, l);
        if d == 0.0 || d.signum() != prev.signum() {
            let (mut a, mut b, fa) = (prev_l, l, prev);
            for _ in 0..200 {
                let c = 0.5 * (a + b);
                let fc = det(k, m, n, c);
                if fc.signum() == fa.signum() {
                    a = c;
                } else {
                    b = c;
                }
            }
            roots.push(0.5 * (a + b));
        }
        prev_l = l;
        prev = d;
    }
    roots.iter().map(|l| l.sqrt() / (2.0 * PI)).collect()
}

/// Undamped frequencies (Hz) of the Stage III system, ascending.
fn coupled(sc: &bumpsweep::Scenario) -> Vec<f64> {
    let m = bumpsweep::Model::build(sc).expect("the model builds");
    let sys = ModalSystem::new(&m, m.all_contact()).unwrap();
    let mut f: Vec<f64> = sys.lam.iter().map(|l| l.im / (2.0 * PI)).collect();
    f.sort_by(f64::total_cmp);
    f
}

#[test]
fn symmetric_sprung_vehicle_on_one_mode_girder() {
    // SIMPLE: axles ±3 m, identical, at x = 2 and 8 on a 10 m span: the pitch
    // motion leaves the symmetric mode 1 unloaded, so the system splits.
    let sc = scenario(SIMPLE, &[("bridge.modes", "1"), ("bump.x", "2.0")]);
    let f = coupled(&sc);
    assert_eq!(f.len(), 5);
    let (mb, ib, ma, ks, kt, a): (f64, f64, f64, f64, f64, f64) = (20000.0, 40000.0, 600.0, 1.5e6, 3.0e6, 3.0);
    let mq = 2000.0 * 10.0 / 2.0;
    let kq = (PI / 10.0f64).powi(4) * 2.0e9 * mq / 2000.0;
    let phi = (PI * 0.2).sin();
    // Pitch (θ, antisymmetric axle z_d): a closed-form quadratic in ω².
    let (k11, k12, k22, m1, m2) = (2.0 * ks * a * a, -2.0 * ks * a, 2.0 * ks + 2.0 * kt, ib, 2.0 * ma);
    let (b, c) = (-(k11 * m2 + k22 * m1) / (m1 * m2), (k11 * k22 - k12 * k12) / (m1 * m2));
    let disc = (b * b - 4.0 * c).sqrt();
    let mut expect = vec![((-b - disc) / 2.0).sqrt() / (2.0 * PI), ((-b + disc) / 2.0).sqrt() / (2.0 * PI)];
    // Bounce (q, z_b, common axle z_a): 3×3 determinant.
    let k3 = [
        kq + 2.0 * kt * phi * phi,
        0.0,
        -2.0 * kt * phi,
        0.0,
        2.0 * ks,
        -2.0 * ks,
        -2.0 * kt * phi,
        -2.0 * ks,
        2.0 * ks + 2.0 * kt,
    ];
    expect.extend(frequencies(&k3, &[mq, mb, 2.0 * ma], 3));
    expect.sort_by(f64::total_cmp);
    for (x, y) in f.iter().zip(&expect) {
        assert!(rel(*x, *y) < 1e-9, "{f:?} vs {expect:?}");
    }
}

#[test]
fn rigid_deck_limit_is_the_vehicle_alone() {
    // tbeam-36t without suspension damping on a girder 5e5 times too stiff.
    let sc = scenario(
        TBEAM,
        &[
            ("bridge.modes", "1"),
            ("bridge.E", "1.6e16"),
            ("deck.E", "3.25e10"),
            ("bridge.damping_ratio", "0.0"),
            ("vehicle.axles", "[{suspension_damping = 0.0}, {suspension_damping = 0.0}]"),
        ],
    );
    let f = coupled(&sc);
    let v = bumpsweep::scenario::preset::tbeam_36t();
    let (a1, a2) = (v.axles[0], v.axles[1]);
    // Vehicle alone: z_b, θ, z_1, z_2 on rigid ground.
    let mut k = [0.0; 16];
    for (j, ax) in [a1, a2].iter().enumerate() {
        let d = [1.0, ax.offset, if j == 0 { -1.0 } else { 0.0 }, if j == 1 { -1.0 } else { 0.0 }];
        for r in 0..4 {
            for c in 0..4 {
                k[r * 4 + c] += ax.suspension_stiffness * d[r] * d[c];
            }
        }
        k[(2 + j) * 4 + 2 + j] += ax.tire_stiffness;
    }
    let alone = frequencies(&k, &[v.body_mass, v.pitch_inertia, a1.mass, a2.mass], 4);
    assert_eq!(alone.len(), 4);
    for (x, y) in f.iter().take(4).zip(&alone) {
        assert!(rel(*x, *y) < 2e-5, "coupled {f:?} vs alone {alone:?}");
    }
    // docs/model.md prints them rounded: 1.64, 2.57, 13.7, 13.8 Hz.
    for (x, y) in alone.iter().zip([1.64, 2.57, 13.7, 13.8]) {
        assert!(rel(*x, y) < 0.006, "{alone:?}");
    }
}

#[test]
fn both_eigen_paths_give_the_same_closed_form() {
    // The quadratic-problem eigenvectors (default for small systems) against
    // faer's full eigendecomposition, on Stage II (one rigid mode) and Stage III.
    for base in [TBEAM, TRUCK3] {
        let sc = scenario(base, &[]);
        let m = bumpsweep::Model::build(&sc).expect("the model builds");
        let released = m.bumped.iter().fold(m.all_contact(), |k, b| k & !(1 << b));
        for mask in [m.all_contact(), released] {
            let fast = ModalSystem::new_with(&m, mask, true).unwrap();
            let full = ModalSystem::new_with(&m, mask, false).unwrap();
            let mut fl: Vec<f64> = fast.lam.iter().map(|l| l.im).collect();
            let mut fu: Vec<f64> = full.lam.iter().map(|l| l.im).collect();
            fl.sort_by(f64::total_cmp);
            fu.sort_by(f64::total_cmp);
            for (a, b) in fl.iter().zip(&fu) {
                assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0));
            }
            // Same response from the Stage I state at a few times.
            let u0 = m.static_solution(m.all_contact(), sc.bump.height).unwrap();
            let v0 = vec![0.1; m.ndof];
            let (mut s1, mut s2) = (Default::default(), Default::default());
            fast.start(&u0, &v0, &mut s1);
            full.start(&u0, &v0, &mut s2);
            for tau in [0.0, 0.013, 0.2, 0.77] {
                let (mut z1, mut z2) = (Vec::new(), Vec::new());
                s1.exps(tau, &mut z1);
                s2.exps(tau, &mut z2);
                let (mut u1, mut v1, mut u2, mut v2) =
                    (vec![0.0; m.ndof], vec![0.0; m.ndof], vec![0.0; m.ndof], vec![0.0; m.ndof]);
                fast.state(&s1, tau, &z1, &mut u1, &mut v1);
                full.state(&s2, tau, &z2, &mut u2, &mut v2);
                let scale = u2.iter().chain(&v2).fold(0.0f64, |a, b| a.max(b.abs()));
                for (a, b) in u1.iter().chain(&v1).zip(u2.iter().chain(&v2)) {
                    assert!((a - b).abs() <= 1e-9 * scale, "τ = {tau}: {a} vs {b}");
                }
                for q in 0..s1.n_out {
                    let (a, b) = (s1.eval(q, 0, tau, &z1), s2.eval(q, 0, tau, &z2));
                    assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-6), "output {q} at τ = {tau}: {a} vs {b}");
                }
            }
        }
    }
}
