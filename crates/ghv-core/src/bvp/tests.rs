//! Tests of the BVP solver against closed forms and published values.

use std::boxed::Box;
use std::vec::Vec;

use nalgebra::{SMatrix, SVector};

use super::*;
use crate::Error;
use ghv_testkit::assert_within;

type V<const N: usize> = SVector<f64, N>;
type Mx<const N: usize> = SMatrix<f64, N, N>;

/// Nodes on [t0, t1] from a closure.
fn guess<const N: usize>(m: usize, t0: f64, t1: f64, g: impl Fn(f64) -> V<N>) -> Vec<V<N>> {
    (0..=m)
        .map(|k| g(t0 + (t1 - t0) * k as f64 / m as f64))
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Linear problem: y'' = y - (1 + pi^2) sin(pi t) - t, y(0) = 0, y(1) = 1.
// Closed form (substitute): y = sin(pi t) + t.
struct Linear;

impl BvpProblem<2> for Linear {
    fn n_left(&self) -> usize {
        1
    }
    fn rhs(&mut self, _k: usize, t: f64, y: &V<2>, f: &mut V<2>) -> Result<(), Error> {
        let pi = core::f64::consts::PI;
        f[0] = y[1];
        f[1] = y[0] - (1.0 + pi * pi) * (pi * t).sin() - t;
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        k: usize,
        t: f64,
        y: &V<2>,
        f: &mut V<2>,
        j: &mut Mx<2>,
    ) -> Result<(), Error> {
        self.rhs(k, t, y, f)?;
        *j = Mx::<2>::new(0.0, 1.0, 1.0, 0.0);
        Ok(())
    }
    fn left(&mut self, y0: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = y0[0];
        j[(0, 0)] = 1.0;
        Ok(())
    }
    fn right(&mut self, yf: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = yf[0] - 1.0;
        j[(0, 0)] = 1.0;
        Ok(())
    }
}

fn linear_error(m: usize) -> f64 {
    let pi = core::f64::consts::PI;
    let mut ws = BvpWorkspace::<2, 512>::new_boxed();
    let mut y = guess(m, 0.0, 1.0, |_| V::<2>::zeros());
    let rep = ws
        .solve(&mut Linear, 0.0, 1.0, &mut y, &BvpSettings::default())
        .unwrap();
    assert!(rep.converged(), "{rep:?}");
    let mut err = 0.0_f64;
    for (k, yk) in y.iter().enumerate() {
        let t = ws.node_time(k);
        err = err.max((yk[0] - ((pi * t).sin() + t)).abs());
        err = err.max((yk[1] - (pi * (pi * t).cos() + 1.0)).abs());
    }
    err
}

#[test]
fn linear_second_order() {
    let ms = [20, 40, 80, 160];
    let errs: Vec<f64> = ms.iter().map(|&m| linear_error(m)).collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        std::println!(
            "linear BVP: max error {:e} -> {:e}, order {order:.4}",
            w[0],
            w[1]
        );
        assert!(
            (1.9..=2.1).contains(&order),
            "order {order}, errors {errs:?}"
        );
    }
}

#[test]
fn chord_step_reuses_the_factorization() {
    // The linear problem's Jacobian does not depend on y: factored at zero nodes, a chord step
    // from any other nodes on the grid lands on the discrete solution (one Newton step of a
    // linear system), which the solver finds independently.
    let m = 40;
    let mut solved = guess(m, 0.0, 1.0, |_| V::<2>::zeros());
    let mut ws = BvpWorkspace::<2, 512>::new_boxed();
    assert!(ws
        .solve(&mut Linear, 0.0, 1.0, &mut solved, &BvpSettings::default())
        .unwrap()
        .converged());
    let zero = guess(m, 0.0, 1.0, |_| V::<2>::zeros());
    let other = guess(m, 0.0, 1.0, |t| {
        V::<2>::new(3.0 * t * t - 1.0, (5.0 * t).cos())
    });
    // Before a factorization there is nothing to reuse.
    assert!(ws.chord_step(&mut Linear, 0.0, 1.0, &other).is_err());
    ws.assemble(&mut Linear, 0.0, 1.0, &zero).unwrap();
    ws.newton_step().unwrap();
    ws.chord_step(&mut Linear, 0.0, 1.0, &other).unwrap();
    let mut worst = 0.0_f64;
    for (k, y) in other.iter().enumerate() {
        let landed = y + ws.step(k).unwrap();
        worst = worst.max((landed - solved[k]).amax());
    }
    assert!(
        worst < 1e-12,
        "chord step from other nodes misses by {worst:e}"
    );
    // Another grid is refused (the factorization belongs to this one).
    let coarse = guess(m / 2, 0.0, 1.0, |_| V::<2>::zeros());
    assert!(ws.chord_step(&mut Linear, 0.0, 1.0, &coarse).is_err());
    assert!(ws.chord_step(&mut Linear, 0.0, 2.0, &other).is_err());
}

// ---------------------------------------------------------------------------------------------
// Bratu: y'' + lambda e^y = 0, y(0) = y(1) = 0. Closed form (e.g. Ascher, Mattheij & Russell,
// "Numerical Solution of BVPs for ODEs", 1995, Sec. 1.2):
// y = -2 ln(cosh((t - 1/2) theta / 2) / cosh(theta / 4)), theta = sqrt(2 lambda) cosh(theta / 4),
// so y'(0) = theta tanh(theta / 4): 0.54935 (lower branch) and 10.8469 (upper) at lambda = 1.
struct Bratu {
    lambda: f64,
}

impl BvpProblem<2> for Bratu {
    fn n_left(&self) -> usize {
        1
    }
    fn rhs(&mut self, _k: usize, _t: f64, y: &V<2>, f: &mut V<2>) -> Result<(), Error> {
        f[0] = y[1];
        f[1] = -self.lambda * y[0].exp();
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        k: usize,
        t: f64,
        y: &V<2>,
        f: &mut V<2>,
        j: &mut Mx<2>,
    ) -> Result<(), Error> {
        self.rhs(k, t, y, f)?;
        *j = Mx::<2>::new(0.0, 1.0, -self.lambda * y[0].exp(), 0.0);
        Ok(())
    }
    fn left(&mut self, y0: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = y0[0];
        j[(0, 0)] = 1.0;
        Ok(())
    }
    fn right(&mut self, yf: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = yf[0];
        j[(0, 0)] = 1.0;
        Ok(())
    }
}

/// Bratu's theta from a Newton iteration on theta - sqrt(2 lambda) cosh(theta / 4) = 0.
fn bratu_theta(lambda: f64, mut th: f64) -> f64 {
    let s = (2.0 * lambda).sqrt();
    for _ in 0..100 {
        let g = th - s * (th / 4.0).cosh();
        let dg = 1.0 - s * (th / 4.0).sinh() / 4.0;
        th -= g / dg;
    }
    th
}

#[test]
fn bratu_both_branches() {
    let m = 2000;
    let mut ws = BvpWorkspace::<2, 2000>::new_boxed();
    let set = BvpSettings::default();

    let th_lo = bratu_theta(1.0, 1.0);
    let mut y = guess(m, 0.0, 1.0, |_| V::<2>::zeros());
    let rep = ws
        .solve(&mut Bratu { lambda: 1.0 }, 0.0, 1.0, &mut y, &set)
        .unwrap();
    assert!(rep.converged(), "{rep:?}");
    assert_within!(
        th_lo * (th_lo / 4.0).tanh(),
        0.54935,
        1e-5,
        "closed form, lower"
    );
    std::println!(
        "Bratu lower y'(0) = {:.8} ({} iterations)",
        y[0][1],
        rep.iterations
    );
    assert_within!(y[0][1], 0.54935, 1e-4, "Bratu lower y'(0)");
    assert_within!(
        y[0][1],
        th_lo * (th_lo / 4.0).tanh(),
        1e-6,
        "Bratu lower vs closed form"
    );
    assert!(rep.iterations <= 6, "{rep:?}");

    // The upper branch from a large bump, y = 16 t (1 - t) (max 4).
    let th_hi = bratu_theta(1.0, 10.0);
    let mut y = guess(m, 0.0, 1.0, |t| {
        V::<2>::new(16.0 * t * (1.0 - t), 16.0 * (1.0 - 2.0 * t))
    });
    let rep = ws
        .solve(&mut Bratu { lambda: 1.0 }, 0.0, 1.0, &mut y, &set)
        .unwrap();
    assert!(rep.converged(), "{rep:?}");
    assert_within!(
        th_hi * (th_hi / 4.0).tanh(),
        10.8469,
        1e-4,
        "closed form, upper"
    );
    std::println!(
        "Bratu upper y'(0) = {:.6} ({} iterations)",
        y[0][1],
        rep.iterations
    );
    assert_within!(y[0][1], 10.8469, 1e-3, "Bratu upper y'(0)");
}

// ---------------------------------------------------------------------------------------------
// Troesch: y'' = lambda sinh(lambda y), y(0) = 0, y(1) = 1, lambda = 5; y'(0) = 0.0457504614
// (Roberts & Shipman, J. Comput. Phys. 10 (1972) 232; also Ascher et al. 1995, Example 1.16).
struct Troesch {
    lambda: f64,
}

impl BvpProblem<2> for Troesch {
    fn n_left(&self) -> usize {
        1
    }
    fn rhs(&mut self, _k: usize, _t: f64, y: &V<2>, f: &mut V<2>) -> Result<(), Error> {
        f[0] = y[1];
        f[1] = self.lambda * (self.lambda * y[0]).sinh();
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        k: usize,
        t: f64,
        y: &V<2>,
        f: &mut V<2>,
        j: &mut Mx<2>,
    ) -> Result<(), Error> {
        self.rhs(k, t, y, f)?;
        let l = self.lambda;
        *j = Mx::<2>::new(0.0, 1.0, l * l * (l * y[0]).cosh(), 0.0);
        Ok(())
    }
    fn left(&mut self, y0: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = y0[0];
        j[(0, 0)] = 1.0;
        Ok(())
    }
    fn right(&mut self, yf: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = yf[0] - 1.0;
        j[(0, 0)] = 1.0;
        Ok(())
    }
}

#[test]
fn troesch_lambda_5() {
    let l = 5.0_f64;
    let m = 4000;
    let mut ws = BvpWorkspace::<2, 4000>::new_boxed();
    // Guess: the linearized solution sinh(lambda t) / sinh(lambda).
    let mut y = guess(m, 0.0, 1.0, |t| {
        V::<2>::new((l * t).sinh() / l.sinh(), l * (l * t).cosh() / l.sinh())
    });
    let rep = ws
        .solve(
            &mut Troesch { lambda: l },
            0.0,
            1.0,
            &mut y,
            &BvpSettings::default(),
        )
        .unwrap();
    assert!(rep.converged(), "{rep:?}");
    std::println!("Troesch y'(0) = {:.10}, {rep:?}", y[0][1]);
    assert_within!(y[0][1], 0.045750, 1e-5, "Troesch y'(0)");
    assert_within!(y[0][1], 0.0457504614, 2e-6, "Troesch y'(0), more digits");
}

// ---------------------------------------------------------------------------------------------
// A free parameter as a state with zero derivative: y'' + p y = 0, y(0) = 0, y'(0) = 1,
// y(1) = 0 has the eigenvalue p = pi^2 (closed form y = sin(pi t) / pi) next to the guess.
struct Eigen;

impl BvpProblem<3> for Eigen {
    fn n_left(&self) -> usize {
        2
    }
    fn rhs(&mut self, _k: usize, _t: f64, y: &V<3>, f: &mut V<3>) -> Result<(), Error> {
        f[0] = y[1];
        f[1] = -y[2] * y[0];
        f[2] = 0.0;
        Ok(())
    }
    fn left(&mut self, y0: &V<3>, r: &mut V<3>, j: &mut Mx<3>) -> Result<(), Error> {
        r[0] = y0[0];
        r[1] = y0[1] - 1.0;
        j[(0, 0)] = 1.0;
        j[(1, 1)] = 1.0;
        Ok(())
    }
    fn right(&mut self, yf: &V<3>, r: &mut V<3>, j: &mut Mx<3>) -> Result<(), Error> {
        r[0] = yf[0];
        j[(0, 0)] = 1.0;
        Ok(())
    }
}

#[test]
fn eigenvalue_parameter() {
    let pi2 = core::f64::consts::PI.powi(2);
    let mut ws = BvpWorkspace::<3, 400>::new_boxed();
    let mut errs = [0.0; 2];
    for (i, m) in [200, 400].into_iter().enumerate() {
        // Default (central-difference) Jacobian.
        let mut y = guess(m, 0.0, 1.0, |t| {
            V::<3>::new(t * (1.0 - t), 1.0 - 2.0 * t, 6.0)
        });
        let rep = ws
            .solve(&mut Eigen, 0.0, 1.0, &mut y, &BvpSettings::default())
            .unwrap();
        assert!(rep.converged(), "{rep:?}");
        assert!(y.iter().all(|v| v[2] == y[0][2]), "parameter is constant");
        errs[i] = y[0][2] - pi2;
    }
    assert!(errs[1].abs() < 2e-4, "{errs:?}");
    let order = (errs[0] / errs[1]).log2();
    assert!((1.9..=2.1).contains(&order), "order {order}");
    // One Richardson step removes the h^2 term.
    let rich = (4.0 * errs[1] - errs[0]) / 3.0;
    assert!(rich.abs() < 1e-7, "Richardson error {rich:e}");
}

// ---------------------------------------------------------------------------------------------
// A synthetic coupled nonlinear system with a parameter, for the dense-LU comparison.
/// Seeded linear congruential generator in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// `y_i' = sum_j a_ij sin(y_j) + p y_i cos(t)` for `i < N - 1`, `p' = 0`; nonlinear boundary rows.
struct Synthetic<const N: usize> {
    a: Mx<N>,
    bl: Mx<N>,
    br: Mx<N>,
    nl: usize,
}

impl<const N: usize> Synthetic<N> {
    fn new(seed: u64, nl: usize) -> Self {
        let mut g = Lcg(seed);
        let a = Mx::<N>::from_fn(|_, _| g.next());
        let bl = Mx::<N>::from_fn(|_, _| g.next());
        let br = Mx::<N>::from_fn(|_, _| g.next());
        Self { a, bl, br, nl }
    }
}

impl<const N: usize> BvpProblem<N> for Synthetic<N> {
    fn n_left(&self) -> usize {
        self.nl
    }
    fn rhs(&mut self, _k: usize, t: f64, y: &V<N>, f: &mut V<N>) -> Result<(), Error> {
        let p = y[N - 1];
        for i in 0..N - 1 {
            let mut s = p * y[i] * t.cos();
            for j in 0..N {
                s += self.a[(i, j)] * y[j].sin();
            }
            f[i] = s;
        }
        f[N - 1] = 0.0;
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        k: usize,
        t: f64,
        y: &V<N>,
        f: &mut V<N>,
        jm: &mut Mx<N>,
    ) -> Result<(), Error> {
        self.rhs(k, t, y, f)?;
        jm.fill(0.0);
        let p = y[N - 1];
        for i in 0..N - 1 {
            for j in 0..N {
                jm[(i, j)] = self.a[(i, j)] * y[j].cos();
            }
            jm[(i, i)] += p * t.cos();
            jm[(i, N - 1)] += y[i] * t.cos();
        }
        Ok(())
    }
    fn left(&mut self, y0: &V<N>, r: &mut V<N>, j: &mut Mx<N>) -> Result<(), Error> {
        for i in 0..self.nl {
            r[i] = 0.1 * y0[i] * y0[i] - 0.3;
            for c in 0..N {
                r[i] += self.bl[(i, c)] * y0[c];
                j[(i, c)] = self.bl[(i, c)];
            }
            j[(i, i)] += 0.2 * y0[i];
        }
        Ok(())
    }
    fn right(&mut self, yf: &V<N>, r: &mut V<N>, j: &mut Mx<N>) -> Result<(), Error> {
        for i in 0..N - self.nl {
            r[i] = 0.1 * yf[i].sin() + 0.5;
            for c in 0..N {
                r[i] += self.br[(i, c)] * yf[c];
                j[(i, c)] = self.br[(i, c)];
            }
            j[(i, i)] += 0.1 * yf[i].cos();
        }
        Ok(())
    }
}

fn dense_vs_block<const N: usize>(seed: u64, nl: usize, m: usize) -> f64 {
    use faer::prelude::*;
    let mut prob = Synthetic::<N>::new(seed, nl);
    let mut g = Lcg(seed ^ 0xabcdef);
    let y: Vec<V<N>> = (0..=m).map(|_| V::<N>::from_fn(|_, _| g.next())).collect();
    let mut ws = BvpWorkspace::<N, 64>::new_boxed();
    // Before a factorization there is no boundary step.
    let (el, er) = (
        V::<N>::from_fn(|_, _| g.next()),
        V::<N>::from_fn(|_, _| g.next()),
    );
    assert!(ws.boundary_step(&el, &er).is_err());
    ws.assemble(&mut prob, 0.0, 2.0, &y).unwrap();
    let n = ws.system_size();
    let mut a = Mat::<f64>::zeros(n, n);
    let mut b = Mat::<f64>::zeros(n, 1);
    ws.for_each_jacobian_entry(|r, c, v| a.write(r, c, v))
        .unwrap();
    let mut rows = 0;
    ws.for_each_residual(|r, v| {
        b.write(r, 0, -v);
        rows += 1;
    });
    assert_eq!(rows, n);
    let x = a.partial_piv_lu().solve(&b);
    ws.newton_step().unwrap();
    // The Jacobian is gone after factoring.
    assert!(ws.for_each_jacobian_entry(|_, _, _| {}).is_err());
    let mut diff = 0.0_f64;
    let mut scale = 0.0_f64;
    for k in 0..=m {
        let d = ws.step(k).unwrap();
        for j in 0..N {
            let xd = x.read(k * N + j, 0);
            diff = diff.max((d[j] - xd).abs());
            scale = scale.max(xd.abs());
        }
    }
    assert!(ws.step(m + 1).is_none());
    // The boundary step: the same factors, a residual zero but for the end rows.
    let mut bb = Mat::<f64>::zeros(n, 1);
    for i in 0..nl {
        bb.write(i, 0, -el[i]);
    }
    for i in 0..N - nl {
        bb.write(nl + m * N + i, 0, -er[i]);
    }
    let xb = a.partial_piv_lu().solve(&bb);
    ws.boundary_step(&el, &er).unwrap();
    let (mut diff_b, mut scale_b) = (0.0_f64, 0.0_f64);
    for k in 0..=m {
        let d = ws.step(k).unwrap();
        for j in 0..N {
            let xd = xb.read(k * N + j, 0);
            diff_b = diff_b.max((d[j] - xd).abs());
            scale_b = scale_b.max(xd.abs());
        }
    }
    (diff / scale).max(diff_b / scale_b)
}

#[test]
fn block_step_and_boundary_step_equal_dense_lu() {
    let mut worst = 0.0_f64;
    for (seed, nl, m) in [(1, 4, 40), (2, 0, 40), (3, 10, 40), (4, 7, 1), (5, 3, 64)] {
        let rel = dense_vs_block::<10>(seed, nl, m);
        assert!(rel < 1e-10, "seed {seed} nl {nl} m {m}: rel {rel:e}");
        worst = worst.max(rel);
    }
    let rel = dense_vs_block::<15>(7, 8, 50);
    assert!(rel < 1e-10, "N=15: rel {rel:e}");
    worst = worst.max(rel);
    std::println!("block vs dense LU: worst relative step difference {worst:e}");
}

#[test]
fn synthetic_solves_and_jacobian_checks() {
    let mut prob = Synthetic::<6>::new(11, 3);
    let y = V::<6>::new(0.3, -0.2, 0.5, 0.1, -0.7, 0.4);
    let chk = check_jacobian(&mut prob, 0, 0.7, &y).unwrap();
    assert!(chk.max_scaled_error < 1e-8, "{chk:?}");
    // A deliberately wrong Jacobian is caught.
    struct Wrong(Synthetic<6>);
    impl BvpProblem<6> for Wrong {
        fn n_left(&self) -> usize {
            self.0.n_left()
        }
        fn rhs(&mut self, k: usize, t: f64, y: &V<6>, f: &mut V<6>) -> Result<(), Error> {
            self.0.rhs(k, t, y, f)
        }
        fn rhs_jacobian(
            &mut self,
            k: usize,
            t: f64,
            y: &V<6>,
            f: &mut V<6>,
            j: &mut Mx<6>,
        ) -> Result<(), Error> {
            self.0.rhs_jacobian(k, t, y, f, j)?;
            j[(1, 5)] += 1e-3;
            Ok(())
        }
        fn left(&mut self, y0: &V<6>, r: &mut V<6>, j: &mut Mx<6>) -> Result<(), Error> {
            self.0.left(y0, r, j)
        }
        fn right(&mut self, yf: &V<6>, r: &mut V<6>, j: &mut Mx<6>) -> Result<(), Error> {
            self.0.right(yf, r, j)
        }
    }
    let chk = check_jacobian(&mut Wrong(Synthetic::<6>::new(11, 3)), 0, 0.7, &y).unwrap();
    assert!(
        chk.max_scaled_error > 5e-4 && chk.worst == (1, 5),
        "{chk:?}"
    );

    // Troesch's and Bratu's analytic Jacobians against central differences.
    let yt = V::<2>::new(0.8, 3.0);
    let c = check_jacobian(&mut Troesch { lambda: 5.0 }, 0, 0.5, &yt).unwrap();
    assert!(c.max_scaled_error < 1e-8, "{c:?}");
    let c = check_jacobian(&mut Bratu { lambda: 1.0 }, 0, 0.5, &yt).unwrap();
    assert!(c.max_scaled_error < 1e-8, "{c:?}");

    // The coupled system itself solves, analytic and default Jacobians alike.
    let mut ws = BvpWorkspace::<6, 100>::new_boxed();
    let mut y = guess(100, 0.0, 1.0, |_| V::<6>::zeros());
    let rep = ws
        .solve(&mut prob, 0.0, 1.0, &mut y, &BvpSettings::default())
        .unwrap();
    assert!(rep.converged(), "{rep:?}");
    let r = ws.residual(&mut prob, 0.0, 1.0, &y).unwrap();
    assert!(r <= 1e-10, "residual at the solution {r:e}");
}

// ---------------------------------------------------------------------------------------------
// Caps and failure statuses.

#[test]
fn max_iterations_cap() {
    let mut ws = BvpWorkspace::<2, 100>::new_boxed();
    let mut y = guess(100, 0.0, 1.0, |_| V::<2>::zeros());
    let set = BvpSettings {
        max_iterations: 1,
        ..BvpSettings::default()
    };
    let rep = ws
        .solve(&mut Bratu { lambda: 1.0 }, 0.0, 1.0, &mut y, &set)
        .unwrap();
    assert_eq!(rep.status, BvpStatus::MaxIterations, "{rep:?}");
    assert_eq!(rep.iterations, 1);
    assert_eq!(rep.history_len, 2);
    assert!(rep.history()[1] < rep.history()[0]);
    assert!(y.iter().all(|v| v.iter().all(|x| x.is_finite())));
}

/// y1' = 0, y2' = 0, y1(0) = 0, y1(1) = 1: inconsistent and y2 undetermined.
struct Singular;
impl BvpProblem<2> for Singular {
    fn n_left(&self) -> usize {
        1
    }
    fn rhs(&mut self, _k: usize, _t: f64, _y: &V<2>, f: &mut V<2>) -> Result<(), Error> {
        f.fill(0.0);
        Ok(())
    }
    fn left(&mut self, y0: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = y0[0];
        j[(0, 0)] = 1.0;
        Ok(())
    }
    fn right(&mut self, yf: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        r[0] = yf[0] - 1.0;
        j[(0, 0)] = 1.0;
        Ok(())
    }
}

#[test]
fn singular_jacobian() {
    let mut ws = BvpWorkspace::<2, 50>::new_boxed();
    let mut y = guess(50, 0.0, 1.0, |t| V::<2>::new(t, 1.0));
    let y0 = y.clone();
    let rep = ws
        .solve(&mut Singular, 0.0, 1.0, &mut y, &BvpSettings::default())
        .unwrap();
    assert_eq!(rep.status, BvpStatus::SingularJacobian, "{rep:?}");
    assert_eq!(y, y0);
    assert!(ws.assemble(&mut Singular, 0.0, 1.0, &y).is_ok());
    assert!(matches!(ws.newton_step(), Err(Error::Invalid { .. })));
}

/// Bratu whose rhs (mode 0) or Jacobian (mode 1) returns NaN, or whose rhs fails with an error (mode 2).
struct Poisoned(u8);
impl BvpProblem<2> for Poisoned {
    fn n_left(&self) -> usize {
        1
    }
    fn rhs(&mut self, k: usize, t: f64, y: &V<2>, f: &mut V<2>) -> Result<(), Error> {
        Bratu { lambda: 1.0 }.rhs(k, t, y, f)?;
        match self.0 {
            0 if k == 7 => f[1] = f64::NAN,
            2 if y[0].abs() > 1e-12 => {
                return Err(Error::OutOfRange {
                    what: "y",
                    value: y[0],
                    min: -1e-12,
                    max: 1e-12,
                })
            }
            _ => {}
        }
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        k: usize,
        t: f64,
        y: &V<2>,
        f: &mut V<2>,
        j: &mut Mx<2>,
    ) -> Result<(), Error> {
        Bratu { lambda: 1.0 }.rhs_jacobian(k, t, y, f, j)?;
        if self.0 == 1 {
            j[(1, 0)] = f64::NAN;
        }
        Ok(())
    }
    fn left(&mut self, y0: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        Bratu { lambda: 1.0 }.left(y0, r, j)
    }
    fn right(&mut self, yf: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        Bratu { lambda: 1.0 }.right(yf, r, j)
    }
}

#[test]
fn non_finite_and_problem_errors() {
    let mut ws = BvpWorkspace::<2, 50>::new_boxed();
    let set = BvpSettings::default();
    for mode in [0u8, 1] {
        let mut y = guess(50, 0.0, 1.0, |_| V::<2>::zeros());
        let rep = ws
            .solve(&mut Poisoned(mode), 0.0, 1.0, &mut y, &set)
            .unwrap();
        assert_eq!(rep.status, BvpStatus::NonFinite, "mode {mode}: {rep:?}");
        assert!(y.iter().all(|v| *v == V::<2>::zeros()), "iterate restored");
    }
    // An rhs that fails for |y| > 1e-12: every trial from the zero guess fails (the Newton step
    // peaks near 0.14, 2^-30 of it is still too far), the halvings run out, the guess comes back
    // and the error is reported.
    let mut y = guess(50, 0.0, 1.0, |_| V::<2>::zeros());
    let rep = ws.solve(&mut Poisoned(2), 0.0, 1.0, &mut y, &set).unwrap();
    assert_eq!(rep.status, BvpStatus::LineSearchStalled, "{rep:?}");
    assert!(matches!(rep.problem_error, Some(Error::OutOfRange { .. })));
    assert!(y.iter().all(|v| v.iter().all(|x| x.is_finite())));
    assert!(matches!(
        ws.residual(&mut Poisoned(0), 0.0, 1.0, &y),
        Err(Error::NonFinite { .. })
    ));
}

/// N = 1, y' = 0, right condition y(1) - 1 = 0 but its Jacobian given with the wrong sign: the
/// Newton direction is uphill, no halving decreases ||E||^2.
struct Uphill;
impl BvpProblem<1> for Uphill {
    fn n_left(&self) -> usize {
        0
    }
    fn rhs(&mut self, _k: usize, _t: f64, _y: &V<1>, f: &mut V<1>) -> Result<(), Error> {
        f[0] = 0.0;
        Ok(())
    }
    fn left(&mut self, _y0: &V<1>, _r: &mut V<1>, _j: &mut Mx<1>) -> Result<(), Error> {
        Ok(())
    }
    fn right(&mut self, yf: &V<1>, r: &mut V<1>, j: &mut Mx<1>) -> Result<(), Error> {
        r[0] = yf[0] - 1.0;
        j[(0, 0)] = -1.0;
        Ok(())
    }
}

#[test]
fn line_search_stalls() {
    let mut ws = BvpWorkspace::<1, 10>::new();
    let mut y = [V::<1>::new(0.5); 11];
    let set = BvpSettings {
        max_halvings: 8,
        ..BvpSettings::default()
    };
    let rep = ws.solve(&mut Uphill, 0.0, 1.0, &mut y, &set).unwrap();
    assert_eq!(rep.status, BvpStatus::LineSearchStalled, "{rep:?}");
    assert_eq!(rep.residual_evaluations, 1 + 9 + 1);
    assert!(y.iter().all(|v| v[0] == 0.5));
}

#[test]
fn settings_and_input_validation() {
    assert!(BvpSettings::<3>::default().validate().is_ok());
    let bad = [
        BvpSettings::<3> {
            max_iterations: 0,
            ..Default::default()
        },
        BvpSettings::<3> {
            max_halvings: 61,
            ..Default::default()
        },
        BvpSettings::<3> {
            tol_residual: 0.0,
            ..Default::default()
        },
        BvpSettings::<3> {
            tol_step: f64::NAN,
            ..Default::default()
        },
        BvpSettings::<3> {
            scale: V::<3>::new(1.0, -1.0, 1.0),
            ..Default::default()
        },
        BvpSettings::<3> {
            max_step: V::<3>::new(1.0, 0.0, 1.0),
            ..Default::default()
        },
    ];
    for s in bad.iter() {
        assert!(s.validate().is_err(), "{s:?}");
    }
    let mut ws = BvpWorkspace::<3, 8>::new();
    let mut y = [V::<3>::zeros(); 10];
    let set = BvpSettings::default();
    assert!(matches!(
        ws.solve(&mut Eigen, 0.0, 1.0, &mut y, &set),
        Err(Error::Capacity { needed: 9, .. })
    ));
    assert!(ws.solve(&mut Eigen, 0.0, 1.0, &mut y[..1], &set).is_err());
    assert!(ws.solve(&mut Eigen, 1.0, 1.0, &mut y[..5], &set).is_err());
    y[2][1] = f64::INFINITY;
    assert!(matches!(
        ws.solve(&mut Eigen, 0.0, 1.0, &mut y[..5], &set),
        Err(Error::NonFinite { .. })
    ));
    assert!(ws
        .solve(&mut Eigen, 0.0, 1.0, &mut y[..5], &bad[0])
        .is_err());
    // The `# Memory` formula: 8 MAX_M (4 N^2 + 5 N) + 8 (N^2 + 5 N) + 40 bytes.
    let bytes = BvpWorkspace::<15, 400>::MEMORY_BYTES;
    assert_eq!(
        bytes,
        8 * 400 * (4 * 225 + 5 * 15) + 8 * (225 + 5 * 15) + 40
    );
}

#[test]
fn boxed_workspace_is_zeroed_like_new() {
    let b: Box<BvpWorkspace<3, 4>> = BvpWorkspace::new_boxed();
    assert_eq!(b.intervals(), 0);
    assert!(b.step(0).is_none());
}

#[test]
fn max_step_limits_each_iteration() {
    let mut ws = BvpWorkspace::<2, 100>::new_boxed();
    let limited = BvpSettings {
        max_step: V::<2>::new(0.01, f64::INFINITY),
        ..BvpSettings::default()
    };
    // One iteration from zero: the full Newton step would lift y to ~0.14.
    let mut y = guess(100, 0.0, 1.0, |_| V::<2>::zeros());
    let one = BvpSettings {
        max_iterations: 1,
        ..limited
    };
    let rep = ws
        .solve(&mut Bratu { lambda: 1.0 }, 0.0, 1.0, &mut y, &one)
        .unwrap();
    assert_eq!(rep.status, BvpStatus::MaxIterations);
    let peak = y.iter().map(|v| v[0].abs()).fold(0.0, f64::max);
    assert!(peak <= 0.01 * (1.0 + 1e-12) && peak > 0.009, "peak {peak}");
    // Limited steps still converge, in more iterations than the free ones.
    let mut y = guess(100, 0.0, 1.0, |_| V::<2>::zeros());
    let rep_l = ws
        .solve(&mut Bratu { lambda: 1.0 }, 0.0, 1.0, &mut y, &limited)
        .unwrap();
    let mut y2 = guess(100, 0.0, 1.0, |_| V::<2>::zeros());
    let rep_f = ws
        .solve(
            &mut Bratu { lambda: 1.0 },
            0.0,
            1.0,
            &mut y2,
            &BvpSettings::default(),
        )
        .unwrap();
    assert!(rep_l.converged() && rep_f.converged());
    assert!(
        rep_l.iterations > rep_f.iterations + 5,
        "{rep_l:?} {rep_f:?}"
    );
    assert!((y[0][1] - y2[0][1]).abs() < 1e-9);
}

/// A problem caching a per-interval value (as the ascent problem caches its control): after a
/// solve the cache must match the returned nodes.
struct Cached {
    inner: Bratu,
    cache: [f64; 40],
}
impl BvpProblem<2> for Cached {
    fn n_left(&self) -> usize {
        1
    }
    fn rhs(&mut self, k: usize, t: f64, y: &V<2>, f: &mut V<2>) -> Result<(), Error> {
        self.cache[k] = y[0];
        self.inner.rhs(k, t, y, f)
    }
    fn left(&mut self, y0: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        self.inner.left(y0, r, j)
    }
    fn right(&mut self, yf: &V<2>, r: &mut V<2>, j: &mut Mx<2>) -> Result<(), Error> {
        self.inner.right(yf, r, j)
    }
}

#[test]
fn per_interval_cache_matches_returned_nodes() {
    let mut ws = BvpWorkspace::<2, 40>::new();
    let mut p = Cached {
        inner: Bratu { lambda: 1.0 },
        cache: [f64::NAN; 40],
    };
    for max_iterations in [1, 2, 50] {
        let mut y = guess(40, 0.0, 1.0, |_| V::<2>::zeros());
        let set = BvpSettings {
            max_iterations,
            ..BvpSettings::default()
        };
        ws.solve(&mut p, 0.0, 1.0, &mut y, &set).unwrap();
        for k in 0..40 {
            assert_eq!(p.cache[k], 0.5 * (y[k][0] + y[k + 1][0]), "interval {k}");
        }
    }
}

#[test]
fn chord_iterations_reach_the_same_solution_with_fewer_jacobians() {
    // Bratu lower branch (closed form above), warm-ish guess y = 0.1 sin(pi t).
    let m = 400;
    let mut ws = BvpWorkspace::<2, 400>::new_boxed();
    let start = |t: f64| {
        V::<2>::new(
            0.1 * (core::f64::consts::PI * t).sin(),
            0.1 * core::f64::consts::PI * (core::f64::consts::PI * t).cos(),
        )
    };
    let mut y_full = guess(m, 0.0, 1.0, start);
    let full = ws
        .solve(
            &mut Bratu { lambda: 1.0 },
            0.0,
            1.0,
            &mut y_full,
            &BvpSettings::default(),
        )
        .unwrap();
    let chord_set = BvpSettings {
        chord_iterations: 4,
        ..BvpSettings::default()
    };
    let mut y_chord = guess(m, 0.0, 1.0, start);
    let chord = ws
        .solve(
            &mut Bratu { lambda: 1.0 },
            0.0,
            1.0,
            &mut y_chord,
            &chord_set,
        )
        .unwrap();
    assert!(full.converged() && chord.converged(), "{full:?} {chord:?}");
    assert!(chord.jacobian_calls < full.jacobian_calls, "{chord:?}");
    for k in 0..=m {
        assert!((y_full[k][0] - y_chord[k][0]).abs() < 1e-9);
    }
    let th = bratu_theta(1.0, 1.0);
    assert_within!(
        y_chord[0][1],
        th * (th / 4.0).tanh(),
        1e-5,
        "chord Bratu y'(0)"
    );
}

/// Bratu lambda = 1 solved on M = `m` from a sine guess (the workspace keeps its factorization).
fn solved_bratu<const MM: usize>(ws: &mut BvpWorkspace<2, MM>, m: usize) -> Vec<V<2>> {
    let start = |t: f64| V::<2>::new(0.1 * (core::f64::consts::PI * t).sin(), 0.0);
    let mut y = guess(m, 0.0, 1.0, start);
    let base = ws
        .solve(
            &mut Bratu { lambda: 1.0 },
            0.0,
            1.0,
            &mut y,
            &BvpSettings::default(),
        )
        .unwrap();
    assert!(base.converged(), "{base:?}");
    y
}

#[test]
fn reused_factorization_steps_a_nearby_problem() {
    // Bratu lambda = 1 solved, then lambda = 1.05 from that solution: the first iteration on
    // the kept factorization (no Jacobian sweep) contracts the residual, and the solve ends on
    // the fresh-Jacobian solution; on another grid the kept factorization is not used.
    let m = 200;
    let mut ws = BvpWorkspace::<2, 400>::new_boxed();
    let y_base = solved_bratu(&mut ws, m);
    let mut y = y_base.clone();
    let stale = BvpSettings {
        reuse_factorization: true,
        max_iterations: 1,
        ..BvpSettings::default()
    };
    let one = ws
        .solve(&mut Bratu { lambda: 1.05 }, 0.0, 1.0, &mut y, &stale)
        .unwrap();
    assert_eq!(one.jacobian_calls, 0, "{one:?}");
    let h = one.history();
    assert!(h[1] < 0.2 * h[0], "stale step contracts: {h:?}");
    let rest = ws
        .solve(
            &mut Bratu { lambda: 1.05 },
            0.0,
            1.0,
            &mut y,
            &BvpSettings {
                reuse_factorization: true,
                ..BvpSettings::default()
            },
        )
        .unwrap();
    assert!(rest.converged(), "{rest:?}");
    let mut y_fresh = y_base.clone();
    let fresh = ws
        .solve(
            &mut Bratu { lambda: 1.05 },
            0.0,
            1.0,
            &mut y_fresh,
            &BvpSettings::default(),
        )
        .unwrap();
    assert!(fresh.converged() && fresh.jacobian_calls > 0, "{fresh:?}");
    for k in 0..=m {
        assert!((y[k][0] - y_fresh[k][0]).abs() < 1e-9, "node {k}");
    }
    // Another grid: the factorization of M = 200 cannot serve M = 100.
    let mut y_coarse: Vec<V<2>> = (0..=100).map(|k| y_base[2 * k]).collect();
    let other = ws
        .solve(&mut Bratu { lambda: 1.05 }, 0.0, 1.0, &mut y_coarse, &stale)
        .unwrap();
    assert_eq!(other.jacobian_calls, 100, "{other:?}");
}

#[test]
fn refused_stale_step_is_retried_fresh_in_its_iteration() {
    // Bratu lambda = 1 solved, then one iteration at lambda = 1.05 on the kept factorization
    // with a monitor no stale step can pass (contraction 1e-9): the solver goes back and steps
    // with a fresh Jacobian in the same iteration, landing where a fresh one-iteration solve
    // from the same start lands; with the monitor passable (contraction 0.5) the stale step is
    // kept, as without a monitor.
    let m = 100;
    let mut ws = BvpWorkspace::<2, 100>::new_boxed();
    let y_base = solved_bratu(&mut ws, m);
    let one = |contraction: f64| BvpSettings {
        reuse_factorization: true,
        max_iterations: 1,
        stale_contraction: contraction,
        ..BvpSettings::default()
    };
    let mut y = y_base.clone();
    let refused = ws
        .solve(&mut Bratu { lambda: 1.05 }, 0.0, 1.0, &mut y, &one(1e-9))
        .unwrap();
    assert!(refused.stale_refused, "{refused:?}");
    assert_eq!(refused.iterations, 1, "{refused:?}");
    assert_eq!(refused.jacobian_calls, m, "{refused:?}");
    let mut y_fresh = y_base.clone();
    let fresh = ws
        .solve(
            &mut Bratu { lambda: 1.05 },
            0.0,
            1.0,
            &mut y_fresh,
            &BvpSettings {
                max_iterations: 1,
                ..BvpSettings::default()
            },
        )
        .unwrap();
    assert_eq!(fresh.jacobian_calls, m, "{fresh:?}");
    for k in 0..=m {
        for i in 0..2 {
            assert!((y[k][i] - y_fresh[k][i]).abs() < 1e-12, "node {k}");
        }
    }
    assert!((refused.residual - fresh.residual).abs() <= 1e-12 * fresh.residual.max(1e-300));
    // The solve above factored lambda = 1.05 at the start: step lambda = 1.05 -> 1.1 on it.
    let kept = ws
        .solve(&mut Bratu { lambda: 1.1 }, 0.0, 1.0, &mut y, &one(0.5))
        .unwrap();
    assert!(!kept.stale_refused && kept.jacobian_calls == 0, "{kept:?}");
    let h = kept.history();
    assert!(h[1] <= 0.5 * h[0], "{h:?}");
    // A monitor setting that is not a positive number is an error, not a silent default.
    let bad = BvpSettings::<2> {
        stale_max_residual: f64::NAN,
        ..BvpSettings::default()
    };
    assert!(bad.validate().is_err());
}

/// The stall test (`BvpSettings::stall_window`, `stall_factor`): Bratu beyond its fold
/// (lambda = 4 > 3.5138, no solution) creeps through damped iterations; with a window of 3 and
/// a factor of 0.9 the solve stops at the first iteration whose `max |E|` is above 0.9 times
/// the value three iterations before (checked on its own history), long before the iteration
/// cap that ends it without the test. Where a root exists (lambda = 1) the test changes
/// nothing. A window beyond `STALL_WINDOW_MAX` or a factor outside (0, 1] is refused.
#[test]
fn creeping_iterations_stop_as_stalled() {
    let m = 100;
    let mut ws = BvpWorkspace::<2, 100>::new_boxed();
    let plain = BvpSettings {
        max_iterations: 60,
        ..BvpSettings::default()
    };
    let stall = BvpSettings {
        stall_window: 3,
        stall_factor: 0.9,
        ..plain
    };
    let zero = || guess(m, 0.0, 1.0, |_| V::<2>::zeros());
    let mut y = zero();
    let free = ws
        .solve(&mut Bratu { lambda: 4.0 }, 0.0, 1.0, &mut y, &plain)
        .unwrap();
    assert!(!free.converged(), "{free:?}");
    let mut y = zero();
    let rep = ws
        .solve(&mut Bratu { lambda: 4.0 }, 0.0, 1.0, &mut y, &stall)
        .unwrap();
    assert_eq!(rep.status, BvpStatus::Stalled, "{rep:?}");
    let h = rep.history();
    let c = h.len() - 1;
    assert_eq!(c, rep.iterations, "{rep:?}");
    assert!(c >= 3 && h[c] > 0.9 * h[c - 3], "{h:?}");
    assert!((3..c).all(|j| h[j] <= 0.9 * h[j - 3]), "{h:?}");
    assert!(
        rep.iterations < free.iterations,
        "{} vs {}",
        rep.iterations,
        free.iterations
    );
    assert!(y.iter().all(|v| v.iter().all(|x| x.is_finite())));
    let (mut ya, mut yb) = (zero(), zero());
    let a = ws
        .solve(&mut Bratu { lambda: 1.0 }, 0.0, 1.0, &mut ya, &plain)
        .unwrap();
    let b = ws
        .solve(&mut Bratu { lambda: 1.0 }, 0.0, 1.0, &mut yb, &stall)
        .unwrap();
    assert!(a.converged() && b.converged(), "{a:?} {b:?}");
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(ya, yb);
    for bad in [
        BvpSettings {
            stall_window: STALL_WINDOW_MAX + 1,
            ..stall
        },
        BvpSettings {
            stall_factor: 0.0,
            ..stall
        },
        BvpSettings {
            stall_factor: 1.5,
            ..stall
        },
        BvpSettings {
            stall_factor: f64::NAN,
            ..stall
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
}
