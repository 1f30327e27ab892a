//! The ascent as a [`BvpProblem`]: the optimal control found at every midpoint (and at the final
//! node) inside the residual and Jacobian evaluations; the Newton settings of the ascent.

use super::control::{local_control, optimal_control, ControlSolution};
use super::grid::Grid;
use super::{rhs_at, right_bc, split, Ascent, ControlSearch, Node, NY};
use crate::atmosphere::{Atmosphere, AtmosphereSample};
use crate::bvp::{BvpProblem, BvpSettings};
use crate::dynamics::Models;
use crate::memo::LastSample;
use crate::wind::{Wind, WindSample};
use crate::Error;
use nalgebra::SMatrix;

/// The ascent as a [`BvpProblem`]: the optimal control is found at every midpoint (and at the
/// final node) by [`optimal_control`] and cached in `controls` for output and as the roll hint.
pub struct AscentProblem<'a, 'c> {
    /// The problem data.
    pub ascent: Ascent<'a>,
    /// Per-interval optimal controls (M entries) and the final node's (entry M).
    pub controls: &'c mut [ControlSolution],
    /// Reference controls the local search starts from (same layout), fixed during a solve.
    pub reference: &'c [ControlSolution],
    /// Where the nodes lie in scaled time (the BVP's variable is the grid's sigma).
    pub grid: Grid,
    /// Per-interval shift of the right-hand side (M entries), subtracted from `f`: the deferred
    /// correction's `Psi_k(Y0) / h` (`correction.rs`); `None` for the midpoint scheme itself.
    pub correction: Option<&'c [Node]>,
}

impl AscentProblem<'_, '_> {
    fn control_at(&mut self, k: usize, y: &[f64; NY]) -> Result<ControlSolution, Error> {
        let a = self.ascent;
        self.control_on(&a, k, y)
    }

    /// [`Self::control_at`] on `a` (the problem's ascent with its models memoized).
    fn control_on(
        &mut self,
        a: &Ascent<'_>,
        k: usize,
        y: &[f64; NY],
    ) -> Result<ControlSolution, Error> {
        let (x, p) = split(y);
        let reference = self.reference.get(k).copied().unwrap_or_default();
        let sol = match a.settings.control_search {
            ControlSearch::Global => {
                optimal_control(&a.models, &a.env, &a.settings, &x, &p, reference.roll)?
            }
            ControlSearch::Local => {
                local_control(&a.models, &a.env, &a.settings, &x, &p, &reference)?
            }
        };
        if let Some(c) = self.controls.get_mut(k) {
            *c = sol;
        }
        Ok(sol)
    }

    /// `f` less interval `k`'s correction, if any (the Jacobian is the scheme's own).
    fn shift(&self, k: usize, f: &mut Node) {
        if let Some(c) = self.correction.and_then(|c| c.get(k)) {
            *f -= c;
        }
    }

    /// The right-hand side and its Jacobian at `y` with the optimal control `sol` there.
    fn jacobian_with(
        &self,
        a: &Ascent<'_>,
        t: f64,
        y: &[f64; NY],
        sol: &ControlSolution,
        f: &mut Node,
        j: &mut SMatrix<f64, NY, NY>,
    ) -> Result<(), Error> {
        let mut out = [0.0; NY];
        let mut jac = [[0.0; NY]; NY];
        rhs_at(a, y, sol, &mut out, Some(&mut jac))?;
        *f = Node::from_column_slice(&out);
        for r in 0..NY {
            for c in 0..NY {
                j[(r, c)] = jac[r][c];
            }
        }
        // On a graded grid both scale by g'(sigma), as in `rhs`.
        if !self.grid.is_uniform() {
            let rate = self.grid.rate(t);
            *f *= rate;
            *j *= rate;
        }
        Ok(())
    }
}

type AtmosphereMemo<'a> = LastSample<'a, dyn Atmosphere + 'a, AtmosphereSample>;
type WindMemo<'a> = LastSample<'a, dyn Wind + 'a, WindSample>;

/// Memos of the ascent's atmosphere and wind for one point: the control search and the
/// right-hand side sample them at the same altitude.
fn memos<'a>(a: &Ascent<'a>) -> (AtmosphereMemo<'a>, WindMemo<'a>) {
    (
        LastSample::new(a.models.atmosphere),
        LastSample::new(a.models.wind),
    )
}

/// `a` with its atmosphere and wind read through `atm` and `wind`.
fn with_memos<'m, 'a: 'm>(
    a: &Ascent<'a>,
    atm: &'m AtmosphereMemo<'a>,
    wind: &'m WindMemo<'a>,
) -> Ascent<'m> {
    Ascent {
        models: Models {
            atmosphere: atm,
            wind,
            aero: a.models.aero,
            engine: a.models.engine,
        },
        ..*a
    }
}

fn arr(y: &Node) -> [f64; NY] {
    core::array::from_fn(|i| y[i])
}

impl BvpProblem<NY> for AscentProblem<'_, '_> {
    fn n_left(&self) -> usize {
        7
    }

    fn rhs(&mut self, k: usize, t: f64, y: &Node, f: &mut Node) -> Result<(), Error> {
        let ya = arr(y);
        let (atm, wind) = memos(&self.ascent);
        let a = with_memos(&self.ascent, &atm, &wind);
        let sol = self.control_on(&a, k, &ya)?;
        let mut out = [0.0; NY];
        rhs_at(&a, &ya, &sol, &mut out, None)?;
        *f = Node::from_column_slice(&out);
        // On a graded grid the BVP's variable is sigma with tau = g(sigma): dy/dsigma =
        // g'(sigma) dy/dtau (`grid.rs`; the uniform grid multiplies by nothing).
        if !self.grid.is_uniform() {
            *f *= self.grid.rate(t);
        }
        self.shift(k, f);
        Ok(())
    }

    fn rhs_jacobian(
        &mut self,
        k: usize,
        t: f64,
        y: &Node,
        f: &mut Node,
        j: &mut SMatrix<f64, NY, NY>,
    ) -> Result<(), Error> {
        let ya = arr(y);
        let (atm, wind) = memos(&self.ascent);
        let a = with_memos(&self.ascent, &atm, &wind);
        let sol = self.control_on(&a, k, &ya)?;
        self.jacobian_with(&a, t, &ya, &sol, f, j)?;
        self.shift(k, f);
        Ok(())
    }

    fn rhs_jacobian_at_last_rhs(
        &mut self,
        k: usize,
        t: f64,
        y: &Node,
        f: &mut Node,
        j: &mut SMatrix<f64, NY, NY>,
    ) -> Result<(), Error> {
        // The last `rhs` call at this point left its control in `controls[k]`: the control
        // search (a deterministic function of the point and the fixed reference) is not redone.
        match self.controls.get(k).copied() {
            Some(sol) => {
                self.jacobian_with(&self.ascent, t, &arr(y), &sol, f, j)?;
                self.shift(k, f);
                Ok(())
            }
            None => self.rhs_jacobian(k, t, y, f, j),
        }
    }

    fn left(&mut self, y0: &Node, r: &mut Node, j: &mut SMatrix<f64, NY, NY>) -> Result<(), Error> {
        // E_0 = X(t0) - X_0: dE_0/dX_0 = I, Eq. (6.26), and dE_0/dP_0 = 0, Eq. (6.27).
        for i in 0..7 {
            r[i] = y0[i] - self.ascent.x0[i];
            j[(i, i)] = 1.0;
        }
        Ok(())
    }

    fn right(
        &mut self,
        yf: &Node,
        r: &mut Node,
        j: &mut SMatrix<f64, NY, NY>,
    ) -> Result<(), Error> {
        let ya = arr(yf);
        let m = self.controls.len().saturating_sub(1);
        let sol = self.control_at(m, &ya)?;
        let mut res = [0.0; 12];
        let mut jac = [[0.0; NY]; 12];
        right_bc(&self.ascent, &ya, &sol, &mut res, &mut jac)?;
        for i in 0..12 {
            r[i] = res[i];
            for c in 0..NY {
                j[(i, c)] = jac[i][c];
            }
        }
        Ok(())
    }
}

/// Newton settings used for the ascent (nondimensional unknowns are all O(1) or smaller).
pub fn default_bvp_settings() -> BvpSettings<NY> {
    BvpSettings {
        max_iterations: 30,
        max_halvings: 12,
        tol_residual: 1e-9,
        tol_step: 1e-7,
        ..BvpSettings::default()
    }
}

/// Newton settings of a cold solve's continuation steps and polishes: [`default_bvp_settings`]
/// that give up once three iterations have not lowered `max |E|` by 10 % (a step creeping
/// through damped iterations rarely converges; the continuation halves it instead). Over the
/// 40 envelope draws of the issue-11 test this cuts the Newton iterations of the cold solves
/// (median 95 -> 77, sum 8,250 -> 7,301) and reaches the same optima.
pub fn cold_bvp_settings() -> BvpSettings<NY> {
    BvpSettings {
        stall_window: 3,
        stall_factor: 0.9,
        ..default_bvp_settings()
    }
}

/// Newton settings for warm re-solves (guidance re-plans): chord iterations reuse the first
/// Jacobian's factorization while the residual keeps falling.
pub fn warm_bvp_settings() -> BvpSettings<NY> {
    BvpSettings {
        chord_iterations: 4,
        ..default_bvp_settings()
    }
}
