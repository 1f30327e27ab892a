//! Fixed-grid finite-difference solver for two-point boundary-value problems (dissertation Ch. 6).
//!
//! Solves `y' = f(t, y)` on `[t0, t1]` with `n_left` separated conditions `B0(y(t0)) = 0` and
//! `N - n_left` conditions `Bf(y(t1)) = 0`:
//!
//! 1. the midpoint rule on the uniform grid of `M` intervals of Eq. (6.10), Eq. (6.11) and
//!    Eq. (6.12) `E_k = y_k - y_{k-1} - h f(t_{k-1/2}, (y_k + y_{k-1}) / 2)` (the text misprints
//!    the midpoint as a half difference), with Eq. (6.13) and Eq. (6.14) at the ends: the system
//!    `E(Y) = 0` of Eq. (6.15), second-order accurate, Eq. (6.16);
//! 2. the linearization of Eq. (6.17) (the blocks of Eq. (6.18), Eq. (6.20) and Eq. (6.22); the
//!    rows of Eq. (6.19), Eq. (6.21) and Eq. (6.23)): the staircase Jacobian of Fig. 6.1 (rows:
//!    left conditions, `E_1 .. E_M`, right conditions)
//!    factored by Gaussian elimination with partial pivoting restricted to its nonzero window
//!    (the almost-block-diagonal scheme of de Boor's SOLVEBLOK, a pivoting-safe equivalent of
//!    Numerical Recipes' `solvde`), `O(M N^3)` work and `O(M N^2)` storage;
//! 3. modified Newton with step halving on `||E||^2`, Eq. (6.24) and Eq. (6.25).
//!
//! Free parameters (e.g. a free final time, with time scaled to `[0, 1]`) are extra state
//! components with zero derivative, so the block structure stays the same.
//!
//! Nothing here allocates: the caller owns a [`BvpWorkspace`] (build it once, on the heap with
//! [`BvpWorkspace::new_boxed`] when it is large) and the node array.
//!
//! # Example: a free final time as a constant state
//! Reach `x = 1` from `x = 0` at speed 2: with `s = t / T` in `[0, 1]`, `y = (x, T)`,
//! `dx/ds = 2 T`, `dT/ds = 0`, one condition at each end; the solver finds `T = 0.5`.
//! ```
//! use ghv_core::bvp::{BvpProblem, BvpSettings, BvpStatus, BvpWorkspace};
//! use ghv_core::Error;
//! use nalgebra::{SMatrix, SVector};
//! type V = SVector<f64, 2>;
//! type J = SMatrix<f64, 2, 2>;
//!
//! struct Reach;
//! impl BvpProblem<2> for Reach {
//!     fn n_left(&self) -> usize { 1 }
//!     fn rhs(&mut self, _k: usize, _s: f64, y: &V, f: &mut V) -> Result<(), Error> {
//!         f[0] = 2.0 * y[1]; // dx/ds = T dx/dt
//!         f[1] = 0.0;        // the parameter is constant
//!         Ok(())
//!     }
//!     fn left(&mut self, y0: &V, r: &mut V, j: &mut J) -> Result<(), Error> {
//!         r[0] = y0[0];
//!         j[(0, 0)] = 1.0;
//!         Ok(())
//!     }
//!     fn right(&mut self, yf: &V, r: &mut V, j: &mut J) -> Result<(), Error> {
//!         r[0] = yf[0] - 1.0;
//!         j[(0, 0)] = 1.0;
//!         Ok(())
//!     }
//! }
//!
//! let mut ws = BvpWorkspace::<2, 20>::new();
//! let mut y = [V::new(0.0, 3.0); 21]; // M = 20 intervals, guess T = 3
//! let report = ws.solve(&mut Reach, 0.0, 1.0, &mut y, &BvpSettings::default())?;
//! assert_eq!(report.status, BvpStatus::Converged);
//! assert!((y[20][1] - 0.5).abs() < 1e-12);
//! # Ok::<(), Error>(())
//! ```

mod block;
mod workspace;

#[cfg(all(test, feature = "std"))]
mod tests;

pub use workspace::BvpWorkspace;

use nalgebra::{SMatrix, SVector};

use crate::Error;

/// Capacity of the per-iteration residual record in [`BvpReport`].
pub const HISTORY_CAPACITY: usize = 64;

/// A two-point boundary-value problem `y' = f(t, y)`, Eq. (6.7), with separated boundary
/// conditions `B0(y0) = 0`, Eq. (6.8), and `Bf(yf) = 0`, Eq. (6.9).
///
/// The methods take `&mut self` so that a problem may cache per-interval data (e.g. the optimal
/// control found by an inner search at each midpoint). The solver guarantees that when `solve`
/// returns, the last `rhs`/`rhs_jacobian` call for each interval `k` was made at the returned
/// iterate.
pub trait BvpProblem<const N: usize> {
    /// Number of boundary conditions at the left end, `0..=N` (the other `N - n_left` are at the right end).
    fn n_left(&self) -> usize;

    /// Writes `f(t, y)` for interval `k` (0-based, between nodes `k` and `k + 1`, `t` its midpoint).
    fn rhs(
        &mut self,
        k: usize,
        t: f64,
        y: &SVector<f64, N>,
        f: &mut SVector<f64, N>,
    ) -> Result<(), Error>;

    /// Writes `f(t, y)` and `df/dy` for interval `k`.
    ///
    /// The default takes central differences of [`BvpProblem::rhs`] with step
    /// `cbrt(eps) * max(|y_j|, 1)` per component (`2 N + 1` calls of `rhs`, the last one at `y`).
    fn rhs_jacobian(
        &mut self,
        k: usize,
        t: f64,
        y: &SVector<f64, N>,
        f: &mut SVector<f64, N>,
        j: &mut SMatrix<f64, N, N>,
    ) -> Result<(), Error> {
        central_difference(|yy, ff| self.rhs(k, t, yy, ff), y, j)?;
        self.rhs(k, t, y, f)
    }

    /// [`BvpProblem::rhs_jacobian`] at the point of the last [`BvpProblem::rhs`] call for
    /// interval `k` (the solver calls this when it knows that, i.e. for every Jacobian of
    /// [`BvpWorkspace::solve`]), so a problem may reuse what that call cached instead of
    /// recomputing it. Must give the same result as `rhs_jacobian`; the default calls it.
    fn rhs_jacobian_at_last_rhs(
        &mut self,
        k: usize,
        t: f64,
        y: &SVector<f64, N>,
        f: &mut SVector<f64, N>,
        j: &mut SMatrix<f64, N, N>,
    ) -> Result<(), Error> {
        self.rhs_jacobian(k, t, y, f, j)
    }

    /// Writes the left residuals `B0(y0)` in rows `0..n_left` of `r` and their Jacobian in the same rows of `j`.
    fn left(
        &mut self,
        y0: &SVector<f64, N>,
        r: &mut SVector<f64, N>,
        j: &mut SMatrix<f64, N, N>,
    ) -> Result<(), Error>;

    /// Writes the right residuals `Bf(yf)` in rows `0..N - n_left` of `r` and their Jacobian in the same rows of `j`.
    fn right(
        &mut self,
        yf: &SVector<f64, N>,
        r: &mut SVector<f64, N>,
        j: &mut SMatrix<f64, N, N>,
    ) -> Result<(), Error>;
}

/// Central-difference Jacobian of `g` at `y`, step `cbrt(eps) * max(|y_j|, 1)`; `g` is called `2 N` times.
pub fn central_difference<const N: usize, G>(
    mut g: G,
    y: &SVector<f64, N>,
    j: &mut SMatrix<f64, N, N>,
) -> Result<(), Error>
where
    G: FnMut(&SVector<f64, N>, &mut SVector<f64, N>) -> Result<(), Error>,
{
    // cbrt(eps): balances the O(d^2) truncation against the O(eps / d) rounding error.
    const REL_STEP: f64 = 6.055_454_452_393_343e-6;
    let mut yp = *y;
    let mut fp = SVector::<f64, N>::zeros();
    let mut fm = SVector::<f64, N>::zeros();
    for c in 0..N {
        let yc = y[c];
        let d = REL_STEP * libm::fmax(libm::fabs(yc), 1.0);
        yp[c] = yc + d;
        g(&yp, &mut fp)?;
        yp[c] = yc - d;
        g(&yp, &mut fm)?;
        yp[c] = yc;
        let inv = 1.0 / (2.0 * d);
        for r in 0..N {
            j[(r, c)] = (fp[r] - fm[r]) * inv;
        }
    }
    Ok(())
}

/// Result of [`check_jacobian`]: the worst disagreement between an analytic and a difference Jacobian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JacobianCheck {
    /// Largest `|J_analytic - J_difference|`.
    pub max_abs_error: f64,
    /// Largest `|J_analytic - J_difference| / max(|J_difference|, 1)`.
    pub max_scaled_error: f64,
    /// Row and column of the largest scaled error.
    pub worst: (usize, usize),
}

/// Compares `problem.rhs_jacobian` with central differences of `problem.rhs` at `(k, t, y)`.
pub fn check_jacobian<const N: usize, P: BvpProblem<N>>(
    problem: &mut P,
    k: usize,
    t: f64,
    y: &SVector<f64, N>,
) -> Result<JacobianCheck, Error> {
    let mut f = SVector::<f64, N>::zeros();
    let mut ja = SMatrix::<f64, N, N>::zeros();
    let mut jd = SMatrix::<f64, N, N>::zeros();
    problem.rhs_jacobian(k, t, y, &mut f, &mut ja)?;
    central_difference(|yy, ff| problem.rhs(k, t, yy, ff), y, &mut jd)?;
    let mut out = JacobianCheck {
        max_abs_error: 0.0,
        max_scaled_error: 0.0,
        worst: (0, 0),
    };
    for r in 0..N {
        for c in 0..N {
            let e = libm::fabs(ja[(r, c)] - jd[(r, c)]);
            let s = e / libm::fmax(libm::fabs(jd[(r, c)]), 1.0);
            if !e.is_finite() {
                return Err(Error::NonFinite { what: "Jacobian" });
            }
            out.max_abs_error = libm::fmax(out.max_abs_error, e);
            if s > out.max_scaled_error {
                out.max_scaled_error = s;
                out.worst = (r, c);
            }
        }
    }
    Ok(out)
}

/// Settings of [`BvpWorkspace::solve`]; they are passed per call (e.g. loosened during a continuation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvpSettings<const N: usize> {
    /// Maximum number of Newton iterations (Jacobian factorizations).
    pub max_iterations: usize,
    /// Maximum number of step halvings per iteration, Eq. (6.25) (`sigma >= 2^-max_halvings`).
    pub max_halvings: usize,
    /// Convergence: `max |E|` over all rows at most this...
    pub tol_residual: f64,
    /// ...and the largest scaled Newton step `max |dy_j| / scale_j` at most this.
    pub tol_step: f64,
    /// Typical magnitude of each component, used to scale the step test.
    pub scale: SVector<f64, N>,
    /// Largest change of each component in one iteration (the whole step is shortened uniformly); `inf` for none.
    pub max_step: SVector<f64, N>,
    /// Chord iterations: how many iterations after a fresh Jacobian reuse its factorization
    /// (0: full Newton). A reused step that does not decrease `||E||^2` is retried with a fresh
    /// Jacobian. Cheap near a solution, e.g. for warm re-solves.
    pub chord_iterations: usize,
    /// The first iteration reuses the factorization kept from the last solve on the same grid
    /// (when there is one) instead of a fresh Jacobian: a step with a stale Jacobian, for a
    /// problem near the one factored (a re-plan from the last cycle's). A step that does not
    /// decrease `||E||^2` within `stale_max_halvings`, or that the monitor below refuses, is
    /// retried from the same iterate with a fresh Jacobian in the same iteration.
    pub reuse_factorization: bool,
    /// The stale step's own halving cap (the smaller of this and `max_halvings` applies to it).
    pub stale_max_halvings: usize,
    /// A stale step is kept only if it ends with `max |E|` at most this...
    pub stale_max_residual: f64,
    /// ...and at most this times `max |E|` before it (the real-time iteration's convergence
    /// monitor); otherwise the solver goes back and takes a fresh Jacobian in the same iteration.
    pub stale_contraction: f64,
    /// Give up (`Stalled`) when `max |E|` after an iteration is above `stall_factor` times
    /// its value `stall_window` iterations before (0: never; at most [`STALL_WINDOW_MAX`]). A
    /// continuation step that creeps is better halved than finished.
    pub stall_window: usize,
    /// See `stall_window`; in (0, 1].
    pub stall_factor: f64,
}

/// Largest [`BvpSettings::stall_window`].
pub const STALL_WINDOW_MAX: usize = 8;

impl<const N: usize> Default for BvpSettings<N> {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            max_halvings: 30,
            tol_residual: 1e-10,
            tol_step: 1e-8,
            scale: SVector::repeat(1.0),
            max_step: SVector::repeat(f64::INFINITY),
            chord_iterations: 0,
            reuse_factorization: false,
            stale_max_halvings: 60,
            stale_max_residual: f64::INFINITY,
            stale_contraction: f64::INFINITY,
            stall_window: 0,
            stall_factor: 1.0,
        }
    }
}

impl<const N: usize> BvpSettings<N> {
    /// Checks every field; the solver calls this first.
    pub fn validate(&self) -> Result<(), Error> {
        if self.max_iterations == 0 || self.max_iterations > 100_000 {
            return Err(Error::OutOfRange {
                what: "max_iterations",
                value: self.max_iterations as f64,
                min: 1.0,
                max: 100_000.0,
            });
        }
        if self.max_halvings > 60 {
            return Err(Error::OutOfRange {
                what: "max_halvings",
                value: self.max_halvings as f64,
                min: 0.0,
                max: 60.0,
            });
        }
        Error::in_range("tol_residual", self.tol_residual, f64::MIN_POSITIVE, 1e300)?;
        if self.stall_window > STALL_WINDOW_MAX {
            return Err(Error::OutOfRange {
                what: "stall_window",
                value: self.stall_window as f64,
                min: 0.0,
                max: STALL_WINDOW_MAX as f64,
            });
        }
        Error::in_range("stall_factor", self.stall_factor, f64::MIN_POSITIVE, 1.0)?;
        Error::in_range("tol_step", self.tol_step, 0.0, 1e300)?;
        for (what, v) in [
            ("stale_max_residual", self.stale_max_residual),
            ("stale_contraction", self.stale_contraction),
        ] {
            // Infinity: no bound.
            if v.is_nan() || v <= 0.0 {
                return Err(Error::OutOfRange {
                    what,
                    value: v,
                    min: f64::MIN_POSITIVE,
                    max: f64::INFINITY,
                });
            }
        }
        for i in 0..N {
            Error::in_range("scale", self.scale[i], f64::MIN_POSITIVE, 1e300)?;
            let m = self.max_step[i];
            if m.is_nan() || m <= 0.0 {
                return Err(Error::OutOfRange {
                    what: "max_step",
                    value: m,
                    min: f64::MIN_POSITIVE,
                    max: f64::INFINITY,
                });
            }
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BvpStatus {
    /// `max |E| <= tol_residual` and the scaled step `<= tol_step`.
    Converged,
    /// `max_iterations` Newton iterations without convergence; the nodes hold the last iterate.
    MaxIterations,
    /// No step `sigma = 2^-i`, `i <= max_halvings`, decreased `||E||^2` (Eq. (6.25)); the nodes
    /// hold the last accepted iterate.
    LineSearchStalled,
    /// `max |E|` fell by less than [`BvpSettings::stall_factor`] over the last
    /// [`BvpSettings::stall_window`] iterations (damped steps creeping, not converging); the
    /// nodes hold the last accepted iterate.
    Stalled,
    /// The Jacobian is singular (a pivot vanished relative to its column); the nodes hold the last iterate.
    SingularJacobian,
    /// A NaN or infinity (or a problem error) in the residual, the Jacobian or the step; the nodes hold the last finite iterate.
    NonFinite,
}

/// What a solve did: status, iterations, residual record, evaluation counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvpReport {
    /// How it ended.
    pub status: BvpStatus,
    /// Newton iterations taken (steps on a fresh or a kept factorization; a refused stale step,
    /// retried in its iteration, is not one).
    pub iterations: usize,
    /// `max |E|` at the returned iterate.
    pub residual: f64,
    /// Largest scaled Newton step of the last iteration, `max |dy_j| / scale_j` (before halving).
    pub last_step: f64,
    /// `max |E|` at the initial guess (entry 0) and after each iteration, up to [`HISTORY_CAPACITY`] entries.
    pub residual_history: [f64; HISTORY_CAPACITY],
    /// Number of valid entries in `residual_history`.
    pub history_len: usize,
    /// Calls of `BvpProblem::rhs` made by the solver (one per interval and residual sweep).
    pub rhs_calls: usize,
    /// Calls of `BvpProblem::rhs_jacobian` made by the solver (one per interval and Jacobian sweep).
    pub jacobian_calls: usize,
    /// Full residual sweeps (initial, line-search trials, restores).
    pub residual_evaluations: usize,
    /// Step halvings over all iterations.
    pub halvings: usize,
    /// The stale step ([`BvpSettings::reuse_factorization`]) was refused and the iteration
    /// retried with a fresh Jacobian (the refused step is not counted in `iterations`).
    pub stale_refused: bool,
    /// The last error returned by the problem, if any (such trial points count as non-finite).
    pub problem_error: Option<Error>,
}

impl BvpReport {
    /// An empty report with the given status.
    pub const fn new(status: BvpStatus) -> Self {
        Self {
            status,
            iterations: 0,
            residual: f64::INFINITY,
            last_step: f64::INFINITY,
            residual_history: [0.0; HISTORY_CAPACITY],
            history_len: 0,
            rhs_calls: 0,
            jacobian_calls: 0,
            residual_evaluations: 0,
            halvings: 0,
            stale_refused: false,
            problem_error: None,
        }
    }

    /// The recorded residual norms, initial first.
    pub fn history(&self) -> &[f64] {
        &self.residual_history[..self.history_len.min(HISTORY_CAPACITY)]
    }

    /// True when the status is [`BvpStatus::Converged`].
    pub fn converged(&self) -> bool {
        self.status == BvpStatus::Converged
    }

    fn record(&mut self, r: f64) {
        if self.history_len < HISTORY_CAPACITY {
            self.residual_history[self.history_len] = r;
            self.history_len += 1;
        }
    }
}
