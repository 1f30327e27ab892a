//! Deferred correction: one more Newton solve that lifts a converged midpoint-rule solution from
//! second to fourth order on the same grid.
//!
//! The midpoint scheme of Eq. (6.11) and Eq. (6.12),
//! `Phi_k(Y) = y_k - y_{k-1} - h f(t_{k-1/2}, (y_k + y_{k-1}) / 2)`, has a local truncation
//! error of order h^3 (Eq. (6.16): global error O(h^2)); the Hermite-Simpson scheme (Lobatto
//! IIIA, three stages),
//! `Psi_k(Y) = y_k - y_{k-1} - h/6 (f_{k-1} + 4 f(t_{k-1/2}, y_s) + f_k)` with
//! `y_s = (y_k + y_{k-1}) / 2 + h/8 (f_{k-1} - f_k)`, one of order h^5. With `Y0` the midpoint
//! solution (`Phi(Y0) = 0`), `Phi(Y0) - Psi(Y0) = -Psi(Y0)` estimates the truncation error of
//! `Phi` to O(h^5), and the solution of `Phi(Y1) = -Psi(Y0)` is fourth-order accurate
//! (Pereyra's deferred correction; Ascher, Mattheij and Russell, *Numerical Solution of Boundary
//! Value Problems for ODEs*, Sec. 5.6). A deviation from the text, which stops at the midpoint
//! solution and refines the grid instead (Sec. 6.5).
//!
//! The correction is a constant vector per interval, so the corrected system keeps the
//! midpoint scheme's Jacobian (Eq. (6.18) to Eq. (6.23)) and its block elimination: the
//! problem's right-hand side is shifted by `Psi_k(Y0) / h` ([`AscentProblem::correction`]). The
//! optimal control is the global maximum of H at every point the scheme evaluates (the nodes and
//! the Simpson points `y_s`), as in the solve. The estimate presumes a right-hand side that is
//! smooth and resolved over the interval: where the roll turns by more than [`MAX_ROLL_TURN`]
//! over half an interval (a roll reversal the grid does not resolve: 85 deg in 0.55 s on
//! envelope draw 6) the interval keeps the midpoint scheme. Where the control has a corner (the
//! ends of an alpha-bound arc) the estimate of that interval is O(h^2) only, which lowers the
//! accuracy locally, not the convergence.

use super::control::{wrap, ControlSolution};
use super::grid::Grid;
use super::problem::AscentProblem;
use super::workspace::AscentWorkspace;
use super::{optimal_rhs, Ascent, ControlSearch, Node, NY};
use crate::bvp::{BvpReport, BvpSettings};
use crate::Error;

/// `dy/dsigma` at `y` (BVP time `sigma`) with the global optimal control, hint `roll`.
fn derivative(
    a: &Ascent<'_>,
    grid: Grid,
    sigma: f64,
    y: &Node,
    roll: f64,
) -> Result<(Node, ControlSolution), Error> {
    let ya: [f64; NY] = core::array::from_fn(|i| y[i]);
    let (out, sol) = optimal_rhs(a, &ya, roll)?;
    let mut f = Node::from_column_slice(&out);
    if !grid.is_uniform() {
        f *= grid.rate(sigma);
    }
    Ok((f, sol))
}

/// Largest roll turn over half an interval (rad) for which the interval's truncation-error
/// estimate is used; beyond it the interval keeps the midpoint scheme.
const MAX_ROLL_TURN: f64 = 0.5;

/// Fractions of the correction a failed corrected solve steps through (a continuation in the
/// correction's size from `Y0`), the whole one last.
const CORRECTION_STEPS: [f64; 4] = [0.25, 0.5, 0.75, 1.0];

impl<const CAP: usize> AscentWorkspace<CAP> {
    /// Deferred correction of the converged solution in the workspace (see the module doc):
    /// writes `Psi_k(Y0) / h` per interval, then solves `Phi(Y) = -Psi(Y0)` from `Y0` with the
    /// global control search. On convergence the nodes and controls are the corrected
    /// solution; otherwise they are restored to `Y0` (and its controls) and the report says
    /// why. `ascent` must be the problem `Y0` solves.
    pub fn deferred_correction(
        &mut self,
        ascent: &Ascent<'_>,
        settings: &BvpSettings<NY>,
    ) -> Result<BvpReport, Error> {
        ascent.validate()?;
        let m = self.intervals_in_use()?;
        let mut a = *ascent;
        a.settings.control_search = ControlSearch::Global;
        let grid = self.grid;
        let h = 1.0 / m as f64;
        // prev[0]: Y0 (restored on failure); prev[1]: the correction Psi_k(Y0) / h.
        self.prev[0][..=m].copy_from_slice(&self.nodes[..=m]);
        let (mut f_left, mut u_left) =
            derivative(&a, grid, 0.0, &self.nodes[0], self.controls[0].roll)?;
        for k in 0..m {
            let (y0, y1) = (self.nodes[k], self.nodes[k + 1]);
            let hint = self.controls[k].roll;
            let (f_right, u_right) = derivative(&a, grid, (k + 1) as f64 * h, &y1, hint)?;
            let ys = (y0 + y1) * 0.5 + (f_left - f_right) * (h / 8.0);
            let (fs, us) = derivative(&a, grid, (k as f64 + 0.5) * h, &ys, hint)?;
            let psi = y1 - y0 - (f_left + fs * 4.0 + f_right) * (h / 6.0);
            let turn = libm::fmax(
                libm::fabs(wrap(us.roll - u_left.roll)),
                libm::fabs(wrap(u_right.roll - us.roll)),
            );
            self.prev[1][k] = if turn <= MAX_ROLL_TURN {
                psi / h
            } else {
                Node::zeros()
            };
            u_left = u_right;
            f_left = f_right;
        }
        // The reference keeps Y0's controls (the roll hints; restored on failure).
        self.reference[..=m].copy_from_slice(&self.controls[..=m]);
        let mut r = self.corrected_solve(&a, settings)?;
        if !r.converged() {
            // From Y0 again, with the correction scaled up in steps (in place: after the last
            // step prev[1] holds the whole correction again).
            let mut its = r.iterations;
            self.nodes[..=m].copy_from_slice(&self.prev[0][..=m]);
            let mut theta_in = 1.0;
            for theta in CORRECTION_STEPS {
                for c in &mut self.prev[1][..m] {
                    *c *= theta / theta_in;
                }
                theta_in = theta;
                r = self.corrected_solve(&a, settings)?;
                its += r.iterations;
                if !r.converged() {
                    break;
                }
            }
            r.iterations = its;
        }
        if !r.converged() {
            self.nodes[..=m].copy_from_slice(&self.prev[0][..=m]);
            self.controls[..=m].copy_from_slice(&self.reference[..=m]);
        }
        Ok(r)
    }

    /// Newton solve of the midpoint scheme shifted by the correction in `prev[1]`.
    fn corrected_solve(
        &mut self,
        a: &Ascent<'_>,
        settings: &BvpSettings<NY>,
    ) -> Result<BvpReport, Error> {
        let m = self.m;
        let mut prob = AscentProblem {
            ascent: *a,
            grid: self.grid,
            controls: &mut self.controls[..=m],
            reference: &self.reference[..=m],
            correction: Some(&self.prev[1][..m]),
        };
        self.bvp
            .solve(&mut prob, 0.0, 1.0, &mut self.nodes[..=m], settings)
    }
}
