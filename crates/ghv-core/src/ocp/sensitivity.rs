//! Sensitivities of the optimum from its multipliers: the gradient of the final mass m_f with
//! respect to the initial state, the targets and model parameters, read off a converged solution
//! without another solve.
//!
//! With G = m_f + nu . Psi(x_f) (the cost J = -m_f of Eq. (4.3) and the terminal conditions), the
//! transversality conditions of Eq. (4.9) to Eq. (4.11) make P(tf) = dG/dx_f, and the costate
//! equations P' = -dH/dx of Eq. (4.5) to Eq. (4.7) carry it back, so that at the optimum
//! - d m_f / d x0 = P(t0);
//! - d m_f / d c = nu . dPsi/dc for a target c (Psi of Eq. (4.54) to Eq. (4.57) depends on the
//!   targets explicitly and on no time: with H(tf) = 0, Eq. (4.12), the free final time adds no
//!   term);
//! - d m_f / d theta = integral over [t0, tf] of P . df/dtheta dt for a model parameter theta.
//!
//! On the solver's grid these hold exactly for the discretized problem, not only to the grid's
//! accuracy: the midpoint rule of the BVP (Eq. (6.12)) applied to the state and costate
//! equations together is the discrete adjoint of the midpoint rule on the state (one-stage Gauss,
//! a symplectic scheme), the node costates being the multipliers of the discrete problem and the
//! interval multipliers the midpoint averages (P_{k-1} + P_k) / 2. The integral is therefore
//! the midpoint sum of [`adjoint_integral`], with the midpoint state and control the residual
//! used.
//!
//! One term remains: the discrete problem is stationary in tf when the midpoint mean of H,
//! H_bar = (1/M) sum_k P_mid . f_mid, vanishes, while the solver imposes H(tf) = 0 at the last
//! node, Eq. (4.12). The two differ at O(h^2) (H_bar is 2e-4 on the 90,000 ft to 160,000 ft case,
//! where it moves the initial-altitude derivative by 0.7 %), so every derivative gets
//! H_bar dtf/dc, with dtf/dc from linear solves with the BVP's own Newton matrix, factored
//! once at the solution ([`AscentWorkspace::factor_linear_response`],
//! [`AscentWorkspace::linear_tf_step`], a forward difference of the moved problem's step and
//! the solved one's): dV/dc = (explicit term above) + H_bar dtf/dc.

use super::problem::AscentProblem;
use super::workspace::AscentWorkspace;
use super::{right_bc, split, Ascent, ControlSearch, Grid, Node, Target, I_NU, I_TF, NY};
use crate::Error;

/// d m_f / d (radius, speed, inclination, flight path) of the target, nondimensional: nu times
/// the explicit target partials of Psi at the final node `yf`.
pub fn target_gradient(t: &Target, yf: &[f64; NY]) -> [f64; 4] {
    let nu: [f64; 4] = core::array::from_fn(|i| yf[I_NU + i]);
    let r = [yf[0], yf[1], yf[2]];
    let v = [yf[3], yf[4], yf[5]];
    let h = crate::ad::v3::cross(&r, &v);
    let hn = crate::ad::v3::norm(&h);
    let (si, cf, sf) = (
        libm::sin(t.inclination),
        libm::cos(t.flight_path),
        libm::sin(t.flight_path),
    );
    // dPsi_i/dc: Eq. (4.54) Psi_1 = (r.r - r*^2)/2, Eq. (4.55) Psi_2 = (V.V - V*^2)/2,
    // Eq. (4.56) Psi_3 = h_z - |h| cos i*, Eq. (4.57) Psi_4 = r.V - r* V* sin gamma*.
    let radius = -nu[0] * t.radius - nu[3] * t.speed * sf;
    let speed = -nu[1] * t.speed - nu[3] * t.radius * sf;
    let inclination = nu[2] * hn * si;
    let flight_path = -nu[3] * t.radius * t.speed * cf;
    [radius, speed, inclination, flight_path]
}

/// The adjoint integral of K model parameters, integral of P . df/dtheta dt (nondimensional
/// time), as the midpoint sum of the solver's grid: sum over intervals k of
/// h_k P_mid . df/dtheta(x_mid, u_k), h_k = tf g'(sigma_k) / M the interval's step on `grid`
/// (tf / M on the uniform one); and H_bar, the same weighted mean of P . f (the discrete
/// problem's tf condition). `df` gets the interval index, the midpoint state and costate, and
/// returns f and df/dtheta_j for each parameter there (it finds the midpoint control itself).
pub fn adjoint_integral<const K: usize>(
    nodes: &[Node],
    grid: Grid,
    mut df: impl FnMut(usize, &[f64; 7], &[f64; 7]) -> Result<([f64; 7], [[f64; 7]; K]), Error>,
) -> Result<([f64; K], f64), Error> {
    let m = nodes.len().saturating_sub(1);
    if m == 0 {
        return Err(Error::Invalid {
            what: "adjoint integral needs at least one interval",
        });
    }
    let tf = nodes[m][I_TF];
    let mut out = [0.0; K];
    let mut h_bar = 0.0;
    for k in 0..m {
        // The step of Eq. (6.12) on the grid (`grid.rs`: h_k = g'(sigma_mid) / M in tau).
        let w = grid.rate((k as f64 + 0.5) / m as f64) / m as f64;
        let h = tf * w;
        let mid: [f64; NY] = core::array::from_fn(|i| 0.5 * (nodes[k][i] + nodes[k + 1][i]));
        let (x, p) = split(&mid);
        let (f, d) = df(k, &x, &p)?;
        // Eq. (4.4): H = P . f at the midpoint.
        h_bar += (0..7).map(|i| p[i] * f[i]).sum::<f64>() * w;
        for (j, dj) in d.iter().enumerate() {
            let s: f64 = (0..7).map(|i| p[i] * dj[i]).sum();
            out[j] += h * s;
        }
    }
    for v in out {
        Error::finite("adjoint integral", v)?;
    }
    Error::finite("midpoint mean of H", h_bar)?;
    Ok((out, h_bar))
}

impl<const CAP: usize> AscentWorkspace<CAP> {
    /// Assembles and factors the Jacobian of the solved problem `a` at the current nodes (the
    /// last solution) for [`Self::linear_tf_step`]; the controls are left as `a`'s there.
    pub fn factor_linear_response(&mut self, a: &Ascent<'_>) -> Result<(), Error> {
        self.linear_response(a, true).map(|_| ())
    }

    /// The final-time component of the chord step of problem `a` from the current nodes, with
    /// the Jacobian factored by [`Self::factor_linear_response`]: J0 dY = -E_a. For `a` a small
    /// change of the solved problem this is the first-order change of tf (the step is linear
    /// in E_a: minus the solved problem's own step it cancels the solution's residual exactly;
    /// J0 in place of the moved problem's Jacobian changes it at second order). The nodes and
    /// the controls are left as they were; the BVP workspace holds the step.
    pub fn linear_tf_step(&mut self, a: &Ascent<'_>) -> Result<f64, Error> {
        self.linear_response(a, false)
    }

    /// [`Self::linear_tf_step`] of `moved` less that of `solved` (the factored problem), per
    /// unit of nothing (the caller divides by its move). Where the two differ only in their
    /// boundary data (`x0`, `target`; the models, environment and settings the same), the
    /// interior residuals are equal and the difference is the step of the boundary residuals'
    /// change alone ([`BvpWorkspace::boundary_step`](crate::bvp::BvpWorkspace::boundary_step):
    /// no residual sweep, and no cancellation against the solution's own residual); otherwise
    /// a chord step of `moved` less `solved_step`, `solved`'s own ([`Self::linear_tf_step`]).
    pub fn linear_tf_change(
        &mut self,
        solved: &Ascent<'_>,
        moved: &Ascent<'_>,
        solved_step: f64,
    ) -> Result<f64, Error> {
        if !same_interior(solved, moved) {
            return Ok(self.linear_tf_step(moved)? - solved_step);
        }
        let m = self.intervals_in_use()?;
        let (y0, yf) = (self.nodes[0], self.nodes[m]);
        // E_0 = X(t0) - X_0 (Eq. (6.13)): its change is -(moved X_0 - solved X_0).
        let mut el = Node::zeros();
        for i in 0..7 {
            el[i] = (y0[i] - moved.x0[i]) - (y0[i] - solved.x0[i]);
        }
        // The terminal conditions (Eq. (6.14)) at the final node with its control (the same
        // for both: it depends on the node alone).
        let ya: [f64; NY] = core::array::from_fn(|i| yf[i]);
        let sol = self.controls[m];
        let (mut rm, mut rs) = ([0.0; 12], [0.0; 12]);
        let mut jac = [[0.0; NY]; 12];
        right_bc(moved, &ya, &sol, &mut rm, &mut jac)?;
        right_bc(solved, &ya, &sol, &mut rs, &mut jac)?;
        let mut er = Node::zeros();
        for i in 0..12 {
            er[i] = rm[i] - rs[i];
        }
        self.bvp.boundary_step(&el, &er)?;
        self.bvp.step(0).map(|s| s[I_TF]).ok_or(Error::Invalid {
            what: "linear tf change: no step",
        })
    }

    fn linear_response(&mut self, a: &Ascent<'_>, factor: bool) -> Result<f64, Error> {
        a.validate()?;
        let m = self.m;
        if m == 0 || m >= CAP {
            return Err(Error::Capacity {
                what: "ascent grid intervals",
                needed: m,
                capacity: CAP - 1,
            });
        }
        let saved = self.controls;
        // A moved problem's maximizers are the solution's moved continuously (the moves are
        // small): the local search from the solution's controls finds them at a fraction of
        // the global search's cost (4 residual sweeps per set of sensitivities).
        let mut ascent = *a;
        if !factor {
            ascent.settings.control_search = ControlSearch::Local;
        }
        let mut prob = AscentProblem {
            ascent,
            grid: self.grid,
            controls: &mut self.controls[..=m],
            reference: if factor {
                &self.reference[..=m]
            } else {
                &saved[..=m]
            },
            correction: None,
        };
        let nodes = &self.nodes[..=m];
        let r = if factor {
            self.bvp
                .assemble(&mut prob, 0.0, 1.0, nodes)
                .and_then(|_| self.bvp.newton_step())
        } else {
            self.bvp.chord_step(&mut prob, 0.0, 1.0, nodes)
        };
        if !factor || r.is_err() {
            self.controls = saved;
        }
        r?;
        self.bvp.step(0).map(|s| s[I_TF]).ok_or(Error::Invalid {
            what: "linear tf step: no Newton step",
        })
    }
}

/// Whether `a` and `b` have the same interior residuals: the same models (the same objects),
/// environment, settings and fixed final time; only `x0` and `target` may differ.
fn same_interior(a: &Ascent<'_>, b: &Ascent<'_>) -> bool {
    let (ma, mb) = (&a.models, &b.models);
    core::ptr::addr_eq(ma.atmosphere, mb.atmosphere)
        && core::ptr::addr_eq(ma.aero, mb.aero)
        && core::ptr::addr_eq(ma.engine, mb.engine)
        && core::ptr::addr_eq(ma.wind, mb.wind)
        && a.env == b.env
        && a.settings == b.settings
        && a.fixed_tf == b.fixed_tf
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ad::Jet;

    /// The explicit target partials against jets of `Target::psi` in the target (central
    /// differences of Psi at fixed state: Psi is smooth in the target).
    #[test]
    fn target_partials_match_psi() {
        let t = Target {
            radius: 1.006,
            speed: 0.55,
            inclination: 0.9,
            flight_path: 0.02,
        };
        let mut y = [0.0; NY];
        let (r, v) = ([0.3, -0.8, 0.55], [0.2, 0.45, -0.1]);
        y[..3].copy_from_slice(&r);
        y[3..6].copy_from_slice(&v);
        let nu = [0.7, -1.3, 0.4, 2.1];
        y[I_NU..I_NU + 4].copy_from_slice(&nu);
        let g = target_gradient(&t, &y);
        let rj: [Jet<6>; 3] = core::array::from_fn(|i| Jet::constant(r[i]));
        let vj: [Jet<6>; 3] = core::array::from_fn(|i| Jet::constant(v[i]));
        let g_of = |t: &Target| -> f64 {
            let psi = t.psi(&rj, &vj);
            (0..4).map(|i| nu[i] * psi[i].v).sum()
        };
        let e = 1e-6;
        for c in 0..4 {
            let bump = |s: f64| {
                let mut b = t;
                match c {
                    0 => b.radius += s,
                    1 => b.speed += s,
                    2 => b.inclination += s,
                    _ => b.flight_path += s,
                }
                b
            };
            let fd = (g_of(&bump(e)) - g_of(&bump(-e))) / (2.0 * e);
            assert!(
                (g[c] - fd).abs() < 1e-8 * (1.0 + fd.abs()),
                "{c}: {} vs {fd}",
                g[c]
            );
        }
    }
}
