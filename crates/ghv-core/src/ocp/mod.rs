//! The fuel-optimal ascent as a two-point boundary-value problem (Ch. 4 and 6).
//!
//! Unknowns per node (N = [`NY`] = 19): state x = (r, V, m), costates P = (Pr, Pv, Pm), the final
//! time tf and the four multipliers nu of the terminal conditions, the last five constant in
//! time. Time is scaled to [0, 1], so free final time is solved inside the one Newton system.
//! The transversality conditions keep nu as unknowns, P(tf) = -dphi/dx + (dPsi/dx)^T nu with
//! phi = -m_f (so Pm(tf) = 1), instead of eliminating it by hand as Eq. (4.61) and Eq. (4.62)
//! do (see [`right_bc`]).
//!
//! The costate equations P' = -dH/dx (their hand expansions are Eq. (4.13) to Eq. (4.15); see
//! [`rhs_at`]) and every Jacobian come from forward automatic differentiation of the equations
//! of motion with the control (alpha, roll) held fixed: first order for f ([`crate::ad::Dual`]),
//! second order ([`crate::ad::Jet`]) for the Hessian of H = P . f alone, summed term by term
//! ([`crate::dynamics::costate_rate`]); the dependence of the optimal control on (x, P) enters the
//! Newton Jacobian through the implicit-function theorem on dH/du = 0. Another vehicle or engine
//! therefore needs no new derivation (Sec. 6.6).
//!
//! # Layout
//! One stage per file, imports running one way (each file uses only those above it):
//! - `grid.rs`: where the nodes lie in scaled time (`Grid`: uniform or graded);
//! - `settings.rs`: `OcpSettings`, the vehicle's `Envelope` (from the models) and the control
//!   search's `ControlSearchSettings`;
//! - [`control`]: the optimal control at one point;
//! - this file: the problem (`Target`, `Ascent`) and its derivatives (`point_derivs`,
//!   `rhs_at`, `optimal_rhs`, `right_bc`);
//! - [`guess`]: initial guesses from a constant-control flight;
//! - `problem.rs`: the ascent as a `BvpProblem` (`AscentProblem`, the Newton settings);
//! - `params.rs`: the scenario parameters a continuation moves between (`Params`);
//! - `workspace.rs`: the caller-owned `AscentWorkspace` (the Newton solve, loading a solution,
//!   resampling);
//! - `feasibility.rs`: necessary conditions of reachability checked before a solve
//!   (`check_reachable`, `Infeasibility`);
//! - `correction.rs`: deferred correction of a converged solution to fourth order
//!   (`AscentWorkspace::deferred_correction`);
//! - `continuation.rs`: the continuation driver (`ContinuationSettings`, `ContinuationStatus`);
//! - `cold_start.rs`: the chain of continuations from nothing (`ColdStartLink`,
//!   `ColdStartSettings`, `ColdStartStatus`);
//! - [`seed`]: the stored nominal solution; `stored_seed.rs`: cold solves from it (`solve_cold`);
//! - [`atlas`]: the stored solution atlas and continuation from its entries (used by
//!   `solve_cold` first);
//! - `secant.rs`: the dissertation's secant iteration on the final time;
//! - `sensitivity.rs`: gradients of the final mass from a solution's multipliers
//!   (`target_gradient`, `adjoint_integral`, `AscentWorkspace::linear_tf_step`).
//!
//! Every public item is re-exported here: `ghv_core::ocp::AscentWorkspace` and so on.

pub mod atlas;
pub mod control;
pub mod guess;
pub mod seed;

mod cold_start;
mod continuation;
mod correction;
mod feasibility;
mod grid;
mod params;
mod problem;
mod secant;
mod sensitivity;
mod settings;
mod stored_seed;
mod workspace;

use crate::ad::{v3, Dual, Jet};
use crate::dynamics::{
    costate_rate, flight_condition, inverse_weight, rates, state_derivative, Control,
    CostateProjections, Environment, ModelSample, Models,
};
use crate::Error;
use nalgebra::SVector;

pub use cold_start::{
    cold_start, seed_flight, ColdProblem, ColdStage, ColdStartLink, ColdStartReport,
    ColdStartSettings, ColdStartStatus, NoLog,
};
pub use continuation::{ContinuationReport, ContinuationSettings, ContinuationStatus, Predictor};
pub use control::{hamiltonian, local_control, optimal_control, wrap, ControlSolution};
pub use feasibility::{check_reachable, FeasibilitySettings, Infeasibility, Reachability};
pub use grid::{ClusteredGrid, GradedGrid, Grid};
pub use params::{goal_eps_roll, Params, PLANAR_EPS_ROLL};
pub use problem::{cold_bvp_settings, default_bvp_settings, warm_bvp_settings, AscentProblem};
pub use secant::{SecantReport, SecantStatus};
pub use sensitivity::{adjoint_integral, target_gradient};
pub use settings::{
    ControlSearch, ControlSearchSettings, Envelope, OcpSettings, BANK_LIMIT_MIX_EPS, COLD_MIX_EPS,
};
pub use stored_seed::{
    cold_symmetry, load_seed, solve_cold, solve_cold_image, ColdPath, ColdSymmetry,
    MAX_ATLAS_TRIES, SEED_CHAIN_INTERVALS,
};
pub use workspace::AscentWorkspace;

/// Unknowns per node: 7 states, 7 costates, tf, 4 multipliers.
pub const NY: usize = 19;
/// A node vector of the ascent BVP.
pub type Node = SVector<f64, NY>;
/// Index of the final time in a node vector: tf is an unknown of the one Newton system with
/// H(tf) = 0 as its condition, in place of the secant iteration on tf of Eq. (6.34) and
/// Eq. (6.35) (still available as `AscentWorkspace::solve_secant`).
pub const I_TF: usize = 14;
/// Index of the first multiplier nu_1 in a node vector.
pub const I_NU: usize = 15;

/// Terminal conditions Psi = 0 of Eq. (4.1) with k = 4, [`Target::psi`]: radius, inertial speed,
/// inclination and inertial flight-path angle (nondimensional, radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Final radius r_f* (R0).
    pub radius: f64,
    /// Final inertial speed V_f* (sqrt(R0 G0)).
    pub speed: f64,
    /// Final orbital inclination i* (rad).
    pub inclination: f64,
    /// Final inertial flight-path angle gamma_f* (rad).
    pub flight_path: f64,
}

impl Target {
    /// Linear blend `(1 - s) a + s b`, the path of a target continuation.
    pub fn blend(a: &Target, b: &Target, s: f64) -> Target {
        let l = |x: f64, y: f64| x + s * (y - x);
        Target {
            radius: l(a.radius, b.radius),
            speed: l(a.speed, b.speed),
            inclination: l(a.inclination, b.inclination),
            flight_path: l(a.flight_path, b.flight_path),
        }
    }

    /// The target that the state (r, V) meets exactly.
    pub fn of_state(r: &[f64; 3], v: &[f64; 3]) -> Target {
        Target {
            radius: v3::norm(r),
            speed: v3::norm(v),
            inclination: crate::frames::inclination(r, v),
            flight_path: crate::frames::flight_path_angle(r, v),
        }
    }

    /// Terminal residuals Psi_1..Psi_4 as jets in (r, V).
    pub fn psi(&self, r: &[Jet<6>; 3], v: &[Jet<6>; 3]) -> [Jet<6>; 4] {
        let h = v3::cross(r, v);
        let hn = v3::norm(&h);
        [
            // Eq. (4.54).
            (v3::dot(r, r) - self.radius * self.radius) * 0.5,
            // Eq. (4.55).
            (v3::dot(v, v) - self.speed * self.speed) * 0.5,
            // Eq. (4.56): 1_N . (r x V) - |r x V| cos i, 1_N the polar axis +Z.
            h[2] - hn * libm::cos(self.inclination),
            // Eq. (4.57).
            v3::dot(r, v) - self.radius * self.speed * libm::sin(self.flight_path),
        ]
    }
}

/// Everything that defines one ascent problem (nondimensional).
#[derive(Clone, Copy)]
pub struct Ascent<'a> {
    /// Models the plan uses.
    pub models: Models<'a>,
    /// Earth rotation and scales.
    pub env: Environment,
    /// Initial state (r, V, m).
    pub x0: [f64; 7],
    /// Terminal conditions.
    pub target: Target,
    /// Control bounds, regularization, final-time mode.
    pub settings: OcpSettings,
    /// Final time used when `settings.free_final_time` is false (nondimensional).
    pub fixed_tf: f64,
}

impl Ascent<'_> {
    /// Checks the settings against the envelope of the problem's own models (not the one
    /// stored in the settings).
    pub fn validate(&self) -> Result<(), Error> {
        OcpSettings {
            envelope: Envelope::of(&self.models),
            ..self.settings
        }
        .validate()
    }
}

/// Derivatives of the dynamics and the Hamiltonian at one point, for fixed control.
#[derive(Debug, Clone, Copy)]
pub struct PointDerivs {
    /// f(x, u).
    pub f: [f64; 7],
    /// df/dx.
    pub fx: [[f64; 7]; 7],
    /// df/du.
    pub fu: [[f64; 2]; 7],
    /// H (regularized).
    pub h: f64,
    /// dH/dx.
    pub hx: [f64; 7],
    /// d2H/dx2.
    pub hxx: [[f64; 7]; 7],
    /// d2H/dx du.
    pub hxu: [[f64; 2]; 7],
    /// dH/du.
    pub hu: [f64; 2],
    /// d2H/du2.
    pub huu: [[f64; 2]; 2],
}

crate::cpu::avx2_copy! {
    /// Evaluates [`PointDerivs`]: f and its first partials by a first-order jet in
    /// (x, alpha, roll), the second partials of H = P . f by a second-order jet of H alone
    /// ([`costate_rate`]: P is constant, so the Hessians of the seven f_i are never formed).
    pub fn point_derivs[](
        a: &Ascent<'_>,
        x: &[f64; 7],
        p: &[f64; 7],
        u: &Control<f64>,
    ) -> Result<PointDerivs, Error> = point_derivs_body[]
}

/// [`point_derivs`]' body (inlined into both of its copies).
#[inline(always)]
fn point_derivs_body(
    a: &Ascent<'_>,
    x: &[f64; 7],
    p: &[f64; 7],
    u: &Control<f64>,
) -> Result<PointDerivs, Error> {
    Error::finite("roll", u.roll)?;
    // The flight condition depends on (r, V) alone but for the weight: its jets are computed
    // in those six variables once and padded to nine for both orders.
    let x6: [Jet<6>; 7] = core::array::from_fn(|i| Jet::variable(x[i], i));
    let c6 = flight_condition(&a.models, &a.env, &x6)?;
    let sample = ModelSample::at(&a.models, &c6, u.alpha, a.settings.throttle, true)?;
    let area = a.models.aero.reference_area_ft2();

    // f, df/dx, df/du (first order).
    let mut c1 = c6.map(|j| Dual::<9>::first_order_of(&j));
    c1.inv_w = inverse_weight(&a.env, Dual::<9>::variable(x[6], 6));
    let u1 = Control {
        alpha: Dual::<9>::variable(u.alpha, 7),
        roll: Dual::<9>::variable(u.roll, 8),
    };
    let forces1 = sample.lift(c1.rho, c1.vr_ft, c1.mach, u1.alpha);
    let f = rates(&a.env, area, &c1, &u1, &forces1);

    // d2H/d(x, u)2 (second order, of the scalar H).
    let e = |j: Jet<6>| Jet::<9>::embed(&j);
    let q = CostateProjections::of(&c6, p).map(e);
    let u2 = Control {
        alpha: Jet::<9>::variable(u.alpha, 7),
        roll: Jet::<9>::variable(u.roll, 8),
    };
    let alpha = u2.alpha;
    let forces2 = sample.lift(e(c6.rho), e(c6.vr_ft), e(c6.mach), alpha);
    let inv_w = inverse_weight(&a.env, Jet::<9>::variable(x[6], 6));
    let h2 = costate_rate(&a.env, area, &q, e(c6.qbar), inv_w, &u2, &forces2);
    if !h2.is_finite() {
        return Err(Error::NonFinite {
            what: "Hamiltonian",
        });
    }

    let mut d = PointDerivs {
        f: [0.0; 7],
        fx: [[0.0; 7]; 7],
        fu: [[0.0; 2]; 7],
        h: 0.0,
        hx: [0.0; 7],
        hxx: [[0.0; 7]; 7],
        hxu: [[0.0; 2]; 7],
        hu: [0.0; 2],
        huu: [[0.0; 2]; 2],
    };
    for i in 0..7 {
        let fi = &f[i];
        if !(fi.v.is_finite() && fi.g.iter().all(|g| g.is_finite())) {
            return Err(Error::NonFinite {
                what: "equations of motion",
            });
        }
        d.f[i] = fi.v;
        // Eq. (4.4), the Hamiltonian P . f; Eq. (6.1) with the regularization below as L.
        d.h += p[i] * fi.v;
        for k in 0..7 {
            d.fx[i][k] = fi.g[k];
            d.hx[k] += p[i] * fi.g[k];
        }
        for l in 0..2 {
            d.fu[i][l] = fi.g[7 + l];
            d.hu[l] += p[i] * fi.g[7 + l];
        }
    }
    for k in 0..7 {
        d.hxx[k].copy_from_slice(&h2.h[k][..7]);
        d.hxu[k] = [h2.h[k][7], h2.h[k][8]];
    }
    d.huu = [[h2.h[7][7], h2.h[7][8]], [h2.h[8][7], h2.h[8][8]]];
    let s = &a.settings;
    let da = u.alpha - s.alpha_ref;
    d.h -= 0.5 * s.eps_alpha * da * da;
    d.hu[0] -= s.eps_alpha * da;
    d.huu[0][0] -= s.eps_alpha;
    let dr = control::wrap(u.roll - s.roll_ref);
    d.h -= 0.5 * s.eps_roll * dr * dr;
    d.hu[1] -= s.eps_roll * dr;
    d.huu[1][1] -= s.eps_roll;
    Ok(d)
}

/// Sensitivity du*/d(x, P) of the optimal control (implicit-function theorem on dH/du = 0,
/// Eq. (4.8) and Eq. (6.4), over the free control components; alpha on a bound is fixed,
/// Eq. (4.90)). Rows: alpha, roll; columns x then P.
pub fn control_sensitivity(d: &PointDerivs, sol: &ControlSolution) -> [[f64; 14]; 2] {
    let mut out = [[0.0; 14]; 2];
    // Right-hand sides: d(dH/du)/dx = hxu^T, d(dH/du)/dP = fu^T.
    let rhs = |l: usize, c: usize| -> f64 {
        if c < 7 {
            d.hxu[c][l]
        } else {
            d.fu[c - 7][l]
        }
    };
    let huu = d.huu;
    let scale = 1.0 + huu[0][0].abs() + huu[1][1].abs();
    if sol.roll_bound != 0 {
        // Roll on the bank limit: fixed there, as alpha on a bound; alpha alone if interior.
        if sol.bound == 0 && huu[0][0] < -1e-14 * scale {
            for c in 0..14 {
                out[0][c] = -rhs(0, c) / huu[0][0];
            }
        }
        return out;
    }
    if sol.bound == 0 {
        let det = huu[0][0] * huu[1][1] - huu[0][1] * huu[1][0];
        if det.abs() > 1e-12 * scale * scale && huu[0][0] < 0.0 {
            for c in 0..14 {
                let (b0, b1) = (rhs(0, c), rhs(1, c));
                out[0][c] = -(huu[1][1] * b0 - huu[0][1] * b1) / det;
                out[1][c] = -(-huu[1][0] * b0 + huu[0][0] * b1) / det;
            }
            return out;
        }
        // Roll immaterial (Pv along Vr): alpha alone.
        if huu[0][0] < -1e-14 * scale {
            for c in 0..14 {
                out[0][c] = -rhs(0, c) / huu[0][0];
            }
        }
        return out;
    }
    if huu[1][1].abs() > 1e-12 * scale {
        for c in 0..14 {
            out[1][c] = -rhs(1, c) / huu[1][1];
        }
    }
    out
}

/// Splits a node vector into x and P.
pub fn split(y: &[f64]) -> ([f64; 7], [f64; 7]) {
    (
        core::array::from_fn(|i| y[i]),
        core::array::from_fn(|i| y[7 + i]),
    )
}

/// [`rhs_at`] with the global optimal control at `y` ([`optimal_control`], roll hint `roll`):
/// dy/dtau and that control (the deferred correction's and the control law's point rate).
pub fn optimal_rhs(
    a: &Ascent<'_>,
    y: &[f64; NY],
    roll: f64,
) -> Result<([f64; NY], ControlSolution), Error> {
    let (x, p) = split(y);
    let sol = optimal_control(&a.models, &a.env, &a.settings, &x, &p, roll)?;
    let mut out = [0.0; NY];
    rhs_at(a, y, &sol, &mut out, None)?;
    Ok((out, sol))
}

/// Right-hand side of the scaled BVP, dy/dtau = tf * (f, -dH/dx, 0...), at a point with the
/// optimal control `sol`; with `jac` the full 19x19 Jacobian too (row-major).
///
/// x' = f, Eq. (6.2); P' = -dH/dx, Eq. (4.5), Eq. (4.6), Eq. (4.7) and Eq. (6.3), with dH/dx by
/// automatic differentiation at fixed control: this replaces the hand expansions Eq. (4.13),
/// Eq. (4.14) and Eq. (4.15).
///
/// No AVX2 copy (`cpu`): the residual's duals ran 1.4x slower in one (session 13: a re-plan's
/// median 0.56 -> 0.41 ms without it, every number the same); the Jacobian's jets are in
/// [`point_derivs`], which has one.
pub fn rhs_at(
    a: &Ascent<'_>,
    y: &[f64; NY],
    sol: &ControlSolution,
    out: &mut [f64; NY],
    jac: Option<&mut [[f64; NY]; NY]>,
) -> Result<(), Error> {
    if sol.mix > 0.0 {
        return rhs_relaxed(a, y, sol, out, jac);
    }
    let (x, p) = split(y);
    let tf = y[I_TF];
    let u = Control {
        alpha: sol.alpha,
        roll: sol.roll,
    };
    *out = [0.0; NY];
    match jac {
        None => {
            // -dH/dx at fixed control: first-order duals suffice (no Hessian needed here).
            let xs: [Dual<7>; 7] = core::array::from_fn(|i| Dual::variable(x[i], i));
            let us = Control {
                alpha: Dual::<7>::constant(u.alpha),
                roll: Dual::<7>::constant(u.roll),
            };
            let (fj, _) = state_derivative(&a.models, &a.env, &xs, &us, a.settings.throttle)?;
            for i in 0..7 {
                out[i] = tf * fj[i].v;
                let mut hx = 0.0;
                for k in 0..7 {
                    hx += p[k] * fj[k].g[i];
                }
                out[7 + i] = -tf * hx;
            }
        }
        Some(j) => {
            let d = point_derivs(a, &x, &p, &u)?;
            let us = control_sensitivity(&d, sol);
            // Every entry is written: rows 0..14 below (columns 0..14 and I_TF; the others
            // zeroed here), rows 14.. (tf and the multipliers are constants) zero.
            for row in j[..14].iter_mut() {
                row[14..].fill(0.0);
            }
            for row in j[14..].iter_mut() {
                row.fill(0.0);
            }
            for i in 0..7 {
                out[i] = tf * d.f[i];
                out[7 + i] = -tf * d.hx[i];
                for c in 0..14 {
                    // d f_i / d y_c
                    let mut fy = if c < 7 { d.fx[i][c] } else { 0.0 };
                    fy += d.fu[i][0] * us[0][c] + d.fu[i][1] * us[1][c];
                    j[i][c] = tf * fy;
                    // d (-H_x_i) / d y_c
                    let mut hy = if c < 7 { d.hxx[i][c] } else { d.fx[c - 7][i] };
                    hy += d.hxu[i][0] * us[0][c] + d.hxu[i][1] * us[1][c];
                    j[7 + i][c] = -tf * hy;
                }
                j[i][I_TF] = d.f[i];
                j[7 + i][I_TF] = -d.hx[i];
            }
        }
    }
    for v in out.iter() {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                what: "BVP right-hand side",
            });
        }
    }
    Ok(())
}

/// [`rhs_at`] with a relaxed control (`sol.mix` > 0, [`OcpSettings::mix_eps`]): the convex
/// combination (1 - w) F(u1) + w F(u2) of the right-hand sides of the two candidates, w =
/// 1 / (1 + exp((H1 - H2) / mix_eps)). Its Jacobian adds (F(u2) - F(u1)) dw/dy with
/// dw/dy = w (1 - w) (dH2/dy - dH1/dy) / mix_eps, where dH/dx and dH/dP at fixed control
/// (the envelope theorem) are read off F itself: F = tf (f, -dH/dx).
fn rhs_relaxed(
    a: &Ascent<'_>,
    y: &[f64; NY],
    sol: &ControlSolution,
    out: &mut [f64; NY],
    jac: Option<&mut [[f64; NY]; NY]>,
) -> Result<(), Error> {
    let (u1, u2) = (sol.pure(), sol.alt());
    let w = sol.mix;
    let (mut o1, mut o2) = ([0.0; NY], [0.0; NY]);
    match jac {
        None => {
            rhs_at(a, y, &u1, &mut o1, None)?;
            rhs_at(a, y, &u2, &mut o2, None)?;
            for r in 0..NY {
                out[r] = (1.0 - w) * o1[r] + w * o2[r];
            }
        }
        Some(j) => {
            let (mut j1, mut j2) = ([[0.0; NY]; NY], [[0.0; NY]; NY]);
            rhs_at(a, y, &u1, &mut o1, Some(&mut j1))?;
            rhs_at(a, y, &u2, &mut o2, Some(&mut j2))?;
            let tf = y[I_TF];
            if !(tf.abs() > 0.0) {
                return Err(Error::NonFinite {
                    what: "relaxed control at a zero final time",
                });
            }
            let g = w * (1.0 - w) / a.settings.mix_eps;
            for r in 0..NY {
                out[r] = (1.0 - w) * o1[r] + w * o2[r];
                for c in 0..NY {
                    j[r][c] = (1.0 - w) * j1[r][c] + w * j2[r][c];
                }
            }
            for c in 0..14 {
                let dh = |o: &[f64; NY]| if c < 7 { -o[7 + c] / tf } else { o[c - 7] / tf };
                let dw = g * (dh(&o2) - dh(&o1));
                for r in 0..14 {
                    j[r][c] += (o2[r] - o1[r]) * dw;
                }
            }
        }
    }
    Ok(())
}

/// Terminal residuals (12) and their Jacobian with respect to the final node: Psi (4),
/// transversality for Pr, Pv (6) and Pm (1), and H(tf) = 0 (or tf = fixed_tf).
///
/// The Jacobian comes from jets of [`Target::psi`] for these nu-carrying conditions: it replaces
/// the analytic terminal Jacobian of Eq. (6.28) and Eq. (6.29), with R_N of Eq. (6.30), V_N of
/// Eq. (6.31), C1 of Eq. (6.32) and C2 of Eq. (6.33), which belong to the nu-free conditions.
pub fn right_bc(
    a: &Ascent<'_>,
    y: &[f64; NY],
    sol: &ControlSolution,
    res: &mut [f64; 12],
    jac: &mut [[f64; NY]; 12],
) -> Result<(), Error> {
    let r: [Jet<6>; 3] = core::array::from_fn(|i| Jet::variable(y[i], i));
    let v: [Jet<6>; 3] = core::array::from_fn(|i| Jet::variable(y[3 + i], 3 + i));
    // Eq. (4.1) and Eq. (6.5): Psi = 0.
    let psi = a.target.psi(&r, &v);
    *jac = [[0.0; NY]; 12];
    for i in 0..4 {
        res[i] = psi[i].v;
        for k in 0..6 {
            jac[i][k] = psi[i].g[k];
        }
    }
    // P_j - sum_i nu_i dPsi_i/dx_j = 0 for j over (r, V): Eq. (4.9) and Eq. (4.10), i.e.
    // Eq. (4.58) and Eq. (4.59), with nu unknowns in place of their elimination, Eq. (4.61) and
    // Eq. (4.62).
    for jx in 0..6 {
        let row = 4 + jx;
        let mut s = y[7 + jx];
        jac[row][7 + jx] = 1.0;
        for i in 0..4 {
            let nu = y[I_NU + i];
            s -= nu * psi[i].g[jx];
            jac[row][I_NU + i] = -psi[i].g[jx];
            for k in 0..6 {
                jac[row][k] -= nu * psi[i].h[jx][k];
            }
        }
        res[row] = s;
    }
    // Eq. (4.11) for the cost J = -m_f of Eq. (4.3): Pm(tf) = 1, Eq. (4.60) and Eq. (4.63).
    res[10] = y[13] - 1.0;
    jac[10][13] = 1.0;
    if a.settings.free_final_time {
        // Eq. (4.12): H(tf) = 0; by the envelope theorem dH*/dy = dH/dy at fixed control.
        let (x, p) = split(y);
        let u = Control {
            alpha: sol.alpha,
            roll: sol.roll,
        };
        let d = point_derivs(a, &x, &p, &u)?;
        res[11] = d.h;
        for k in 0..7 {
            jac[11][k] = d.hx[k];
            jac[11][7 + k] = d.f[k];
        }
    } else {
        res[11] = y[I_TF] - a.fixed_tf;
        jac[11][I_TF] = 1.0;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
