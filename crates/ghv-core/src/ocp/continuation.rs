//! The continuation driver: follows a path of ascent problems from a solved one to the goal
//! with adaptive steps and a polynomial (secant or quadratic) predictor.

use super::problem::cold_bvp_settings;
use super::workspace::AscentWorkspace;
use super::{Ascent, ControlSearch, Node, NY};
use crate::bvp::{BvpReport, BvpSettings, BvpStatus};
use crate::Error;

/// How a continuation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContinuationStatus {
    /// The end of the path (s = 1) was solved.
    Converged,
    /// The step fell below [`ContinuationSettings::min_step`] (after the local fallback, if on).
    StepTooSmall,
    /// [`ContinuationSettings::max_steps`] steps (accepted plus rejected) were spent.
    MaxSteps,
    /// [`ContinuationSettings::max_newton_iterations`] Newton iterations were spent.
    IterationBudget,
}

impl ContinuationStatus {
    /// A readable name (for logs and telemetry).
    pub const fn name(self) -> &'static str {
        match self {
            ContinuationStatus::Converged => "converged",
            ContinuationStatus::StepTooSmall => "step too small",
            ContinuationStatus::MaxSteps => "step cap reached",
            ContinuationStatus::IterationBudget => "iteration budget spent",
        }
    }
}

impl core::fmt::Display for ContinuationStatus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.pad(self.name())
    }
}

/// What a continuation reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationReport {
    /// How it ended.
    pub status: ContinuationStatus,
    /// Homotopy parameter of the last converged solution (1 at the end).
    pub reached: f64,
    /// Steps accepted.
    pub steps: usize,
    /// Steps rejected (step halved).
    pub failures: usize,
    /// Newton iterations over all solves.
    pub newton_iterations: usize,
    /// The last Newton report.
    pub last: BvpReport,
    /// The end was reached only by tracking a local maximum of H (see
    /// [`ContinuationSettings::local_fallback`]) and the global-search solve from there did
    /// not converge: an extremal that may violate the strong maximum principle somewhere.
    pub local_extremal: bool,
}

impl ContinuationReport {
    /// The end of the path was solved.
    pub fn converged(&self) -> bool {
        self.status == ContinuationStatus::Converged
    }
}

/// How a continuation step's first guess is extrapolated from the accepted solutions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Predictor {
    /// The line through the last two (error O(ds^2)).
    Secant,
    /// The parabola through the last three (error O(ds^3)); the secant until there are three.
    /// On the envelope draws the nodes' Cartesian positions turn with the ground track, which
    /// the secant misses by ~5e-4 R0 a step: the parabola halves the median draw's iterations.
    #[default]
    Quadratic,
}

impl Predictor {
    /// Order of the extrapolating polynomial (its error is O(ds^(order + 1))).
    pub const fn order(self) -> i32 {
        match self {
            Predictor::Secant => 1,
            Predictor::Quadratic => 2,
        }
    }

    /// Weights of the last three solutions, at `at = [s, s_prev, s_prev2]` (NaN where there is
    /// none yet), in the prediction at `s_next`: Lagrange extrapolation of the highest order the
    /// predictor and the history allow (the current solution alone, the line, the parabola).
    pub fn weights(self, s_next: f64, at: [f64; 3]) -> [f64; 3] {
        let [x0, x1, x2] = at;
        let x = s_next;
        if self == Predictor::Quadratic && x2.is_finite() {
            [
                (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2)),
                (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2)),
                (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1)),
            ]
        } else if x1.is_finite() {
            let w = (x - x0) / (x0 - x1);
            [1.0 + w, -w, 0.0]
        } else {
            [1.0, 0.0, 0.0]
        }
    }
}

/// Step control of a continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationSettings {
    /// First step in s.
    pub first_step: f64,
    /// Smallest step before giving up.
    pub min_step: f64,
    /// Largest step.
    pub max_step: f64,
    /// Cap on accepted plus rejected steps. With `newton.max_iterations` it bounds the work of
    /// one continuation whatever `max_newton_iterations` says: at most `(max_steps + 1) *
    /// newton.max_iterations` Newton iterations (the one is the global-search polish after a
    /// local fallback; 61 x 15 = 915 by default, ~10-25 ms each at M = 100 on a 2-core machine).
    pub max_steps: usize,
    /// Double the step after a solve that took at most this many iterations.
    pub easy_iterations: usize,
    /// After this many consecutive failures, try one leap of four times the last good step:
    /// a switch of the optimal control between two maxima of H is a jump that small steps
    /// cannot cross but a larger one can step over.
    pub leap_after: usize,
    /// When the step falls below `min_step`, continue with the local control search (follow the
    /// current maximum of H through a point where another maximum overtakes it) and, at the end,
    /// try the global search from there.
    pub local_fallback: bool,
    /// Cap on Newton iterations over the whole continuation (a work budget, e.g. one guidance
    /// cycle's): the step that would exceed it gets only what is left, then the run stops.
    pub max_newton_iterations: usize,
    /// A step short of the end (s < 1) is converged once `max |E|` is at most this (no step
    /// test), when that is looser than `newton`'s tolerance (0: `newton`'s everywhere). An
    /// intermediate solution only feeds the next step's predictor, whose own error is orders
    /// larger; from 1e-4 one more iteration would reach about 1e-8. The end keeps `newton`'s.
    pub path_tol_residual: f64,
    /// The end (s = 1) is converged once `max |E|` is at most this (no step test), when that
    /// is looser than `newton`'s tolerance (0: `newton`'s). For a path whose end only starts
    /// another solve (the planner's first stage on the smoothed models, which the exact
    /// models' Newton polish follows).
    pub end_tol_residual: f64,
    /// Extrapolation of each step's first guess.
    pub predictor: Predictor,
    /// Predictor-residual step control (0: off): once a step has failed with its predictor
    /// leaving `max |E|` at `r_bad`, an easy step doubles only as far as the predictor's
    /// O(ds^(order + 1)) error keeps the next predictor residual below this fraction of
    /// `r_bad` (at least the same step again; `r_bad` fades 1.2x per success). Without it a
    /// step that fails after doubling is halved, succeeds, doubles and fails again (envelope
    /// draw 2: 25 times).
    pub predictor_fraction: f64,
    /// Newton settings of each step.
    pub newton: BvpSettings<NY>,
}

impl Default for ContinuationSettings {
    fn default() -> Self {
        Self {
            first_step: 0.05,
            min_step: 1e-4,
            max_step: 0.5,
            max_steps: 60,
            easy_iterations: 8,
            leap_after: 3,
            local_fallback: true,
            max_newton_iterations: usize::MAX,
            path_tol_residual: 0.0,
            end_tol_residual: 0.0,
            predictor: Predictor::Quadratic,
            predictor_fraction: 0.0,
            newton: BvpSettings {
                max_iterations: 15,
                ..cold_bvp_settings()
            },
        }
    }
}

impl ContinuationSettings {
    /// Newton's (residual, step) tolerances of the step to `s_next`: `newton`'s, or the loose
    /// residual alone (`path_tol_residual` short of the end, `end_tol_residual` at it).
    pub fn tolerances(&self, s_next: f64) -> (f64, f64) {
        let tol = if s_next < 1.0 {
            self.path_tol_residual
        } else {
            self.end_tol_residual
        };
        if tol > self.newton.tol_residual {
            (tol, 1e300)
        } else {
            (self.newton.tol_residual, self.newton.tol_step)
        }
    }

    /// Checks the settings: `0 < min_step <= first_step <= 1`, `min_step <= max_step <= 1`,
    /// at least one step, iteration and failure before a leap, valid Newton settings.
    pub fn validate(&self) -> Result<(), Error> {
        Error::in_range(
            "continuation min_step",
            self.min_step,
            f64::MIN_POSITIVE,
            1.0,
        )?;
        Error::in_range(
            "continuation first_step",
            self.first_step,
            self.min_step,
            1.0,
        )?;
        Error::in_range("continuation max_step", self.max_step, self.min_step, 1.0)?;
        Error::in_range(
            "continuation predictor_fraction",
            self.predictor_fraction,
            0.0,
            1.0,
        )?;
        if self.max_steps == 0 || self.max_steps > 100_000 {
            return Err(Error::Invalid {
                what: "continuation max_steps must be 1..=100000",
            });
        }
        if self.leap_after == 0 {
            return Err(Error::Invalid {
                what: "continuation leap_after must be at least 1",
            });
        }
        if self.max_newton_iterations == 0 {
            return Err(Error::Invalid {
                what: "continuation max_newton_iterations must be at least 1",
            });
        }
        Error::in_range(
            "continuation path_tol_residual",
            self.path_tol_residual,
            0.0,
            1.0,
        )?;
        Error::in_range(
            "continuation end_tol_residual",
            self.end_tol_residual,
            0.0,
            1.0,
        )?;
        self.newton.validate()
    }
}

impl<const CAP: usize> AscentWorkspace<CAP> {
    /// Follows the path `path(s)`, s from 0 to 1, from a solution of `path(0)` in the nodes,
    /// with adaptive steps (halve on failure, double after easy solves) and a polynomial
    /// predictor ([`ContinuationSettings::predictor`]).
    /// The last converged solution (and its controls) is left in the workspace.
    pub fn continuation<'m, F, L>(
        &mut self,
        mut path: F,
        cs: &ContinuationSettings,
        mut log: L,
    ) -> Result<ContinuationReport, Error>
    where
        F: FnMut(f64) -> Result<Ascent<'m>, Error>,
        L: FnMut(f64, &BvpReport, &[Node]),
    {
        cs.validate()?;
        let m = self.m;
        let mut rep = ContinuationReport {
            status: ContinuationStatus::MaxSteps,
            reached: 0.0,
            steps: 0,
            failures: 0,
            newton_iterations: 0,
            last: BvpReport::new(BvpStatus::Converged),
            local_extremal: false,
        };
        let mut local = false;
        let mut s = 0.0;
        let mut ds = cs.first_step;
        // Parameters of prev[1] and prev[2] (the solutions before the current).
        let (mut s_prev, mut s_prev2) = (f64::NAN, f64::NAN);
        let mut ds_good = ds;
        let mut fails_in_row = 0;
        let mut leaped = false;
        self.prev[0][..=m].copy_from_slice(&self.nodes[..=m]);
        let mut newton = cs.newton;
        // The smallest predictor residual of a failed step (fading), for `predictor_fraction`.
        let mut r_bad = f64::INFINITY;
        for _ in 0..cs.max_steps {
            let left = cs
                .max_newton_iterations
                .saturating_sub(rep.newton_iterations);
            if left == 0 {
                rep.status = ContinuationStatus::IterationBudget;
                break;
            }
            newton.max_iterations = cs.newton.max_iterations.min(left);
            let s_next = (s + ds).min(1.0);
            // The step actually taken: a failure at the clamped end halves that, not the
            // nominal step (which would retry the same s = 1 until it fell below 1 - s).
            ds = s_next - s;
            (newton.tol_residual, newton.tol_step) = cs.tolerances(s_next);
            // Predictor: the polynomial through the last three (or two) solutions, else the
            // current one (a solution not there yet gets weight 0 and is not read).
            let w = cs.predictor.weights(s_next, [s, s_prev, s_prev2]);
            for k in 0..=m {
                let mut y = self.prev[0][k] * w[0];
                for (j, &wj) in w.iter().enumerate().skip(1) {
                    if wj != 0.0 {
                        y += self.prev[j][k] * wj;
                    }
                }
                self.nodes[k] = y;
            }
            let mut a = path(s_next)?;
            if local {
                a.settings.control_search = ControlSearch::Local;
            }
            let r = self.solve(&a, &newton)?;
            rep.newton_iterations += r.iterations;
            rep.last = r;
            log(s_next, &r, &self.nodes[..=m]);
            if r.converged() {
                rep.steps += 1;
                // prev[2] <- prev[1] <- prev[0] <- the new solution (only the nodes in use).
                for i in (1..3).rev() {
                    let (a, b) = self.prev.split_at_mut(i);
                    b[0][..=m].copy_from_slice(&a[i - 1][..=m]);
                }
                self.reference[..=m].copy_from_slice(&self.controls[..=m]);
                self.prev[0][..=m].copy_from_slice(&self.nodes[..=m]);
                (s_prev2, s_prev) = (s_prev, s);
                s = s_next;
                rep.reached = s;
                if s >= 1.0 {
                    rep.status = ContinuationStatus::Converged;
                    if local {
                        self.global_polish(&path(1.0)?, cs, &mut rep)?;
                    }
                    return Ok(rep);
                }
                ds_good = ds;
                fails_in_row = 0;
                leaped = false;
                if r.iterations <= cs.easy_iterations {
                    let mut grow = 2.0;
                    let r0 = r.history().first().copied().unwrap_or(0.0);
                    if cs.predictor_fraction > 0.0 && r_bad.is_finite() && r0 > 0.0 {
                        // The predictor's residual grows as ds^(order + 1) (Quadratic: once
                        // three solutions are there).
                        let order = if s_prev2.is_finite() {
                            cs.predictor.order()
                        } else {
                            1
                        };
                        let room =
                            libm::pow(cs.predictor_fraction * r_bad / r0, 1.0 / (order + 1) as f64);
                        grow = libm::fmax(libm::fmin(grow, room), 1.0);
                    }
                    ds = (grow * ds).min(cs.max_step);
                }
                r_bad *= 1.2;
            } else {
                rep.failures += 1;
                fails_in_row += 1;
                if let Some(&r0) = r.history().first() {
                    r_bad = libm::fmin(r_bad, r0);
                }
                if fails_in_row == cs.leap_after && !leaped {
                    leaped = true;
                    ds = (4.0 * ds_good).min(cs.max_step.max(ds_good));
                } else {
                    ds *= 0.5;
                }
                if ds < cs.min_step {
                    if cs.local_fallback && !local {
                        local = true;
                        ds = ds_good;
                        fails_in_row = 0;
                        leaped = false;
                        continue;
                    }
                    rep.status = ContinuationStatus::StepTooSmall;
                    break;
                }
            }
        }
        // Leave the last converged solution (and its controls) in the workspace.
        self.nodes[..=m].copy_from_slice(&self.prev[0][..=m]);
        self.controls[..=m].copy_from_slice(&self.reference[..=m]);
        Ok(rep)
    }

    /// After a continuation finished on the local control search: one solve with the global
    /// search from there; keep it if it converges, else restore the local extremal.
    fn global_polish(
        &mut self,
        a: &Ascent<'_>,
        cs: &ContinuationSettings,
        rep: &mut ContinuationReport,
    ) -> Result<(), Error> {
        let m = self.m;
        let mut g = *a;
        g.settings.control_search = ControlSearch::Global;
        let (tol_residual, tol_step) = cs.tolerances(1.0);
        let newton = BvpSettings {
            tol_residual,
            tol_step,
            ..cs.newton
        };
        let r = self.solve(&g, &newton)?;
        rep.newton_iterations += r.iterations;
        if r.converged() {
            rep.last = r;
            return Ok(());
        }
        rep.local_extremal = true;
        self.nodes[..=m].copy_from_slice(&self.prev[0][..=m]);
        self.controls[..=m].copy_from_slice(&self.reference[..=m]);
        Ok(())
    }
}
