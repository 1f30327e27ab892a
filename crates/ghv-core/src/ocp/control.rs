//! The optimal control at one point: the global maximizer of the Hamiltonian over the allowed
//! angle of attack, with the roll that puts the body axis in the plane of Pv and Vr
//! (Sec. 4.1.3: Eq. (4.46) to Eq. (4.53), each cited where it is coded).
//!
//! With the control written as (alpha, roll) about the relative velocity, H depends on the roll
//! only through Pv . 1_s, so for any alpha the best roll is roll* = atan2(Pv.e2, Pv.e1) (1_s along
//! the part of Pv normal to Vr) or roll* + pi (1_s away from it), whichever makes the normal
//! component of thrust plus normal force point toward Pv. The search is therefore two 1-D
//! searches in alpha, one per roll branch: a deterministic coarse scan of [alpha_min, alpha_max]
//! and a safeguarded Newton/bisection refinement of dH/dalpha = 0 (Eq. (4.52)), capped. The global
//! maximizer of the two wins. This stays well defined where Pv is parallel to Vr (the roll is
//! then immaterial and taken as `roll_hint`) and where alpha crosses zero (alpha is signed; no
//! division by sin alpha or sin Phi as in Eq. (4.53)).

use super::settings::OcpSettings;
use crate::ad::{v3, Jet, Scalar};
use crate::dynamics::{
    flight_condition, rates, rates_on_side, roll_side, state_derivative, Control, Environment,
    FlightCondition, Forces, Models,
};
use crate::Error;
use core::f64::consts::PI;

/// The optimal control found at one point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlSolution {
    /// Angle of attack (rad).
    pub alpha: f64,
    /// Roll about the relative velocity (rad), in (-pi, pi].
    pub roll: f64,
    /// The (regularized) Hamiltonian there.
    pub h: f64,
    /// -1: alpha on its lower bound, +1: on its upper bound, 0: interior.
    pub bound: i8,
    /// d2H/dalpha2 at the solution (negative at a regular interior maximum).
    pub h_aa: f64,
    /// -1: roll on -max_roll, +1: on +max_roll, 0: interior (or no bank limit).
    pub roll_bound: i8,
    /// Weight of the second-best local maximizer (`alt_*`) in the relaxed right-hand side
    /// (0: this control alone; see [`OcpSettings::mix_eps`]).
    pub mix: f64,
    /// The second-best local maximizer's angle of attack (rad), when `mix` > 0.
    pub alt_alpha: f64,
    /// Its roll (rad).
    pub alt_roll: f64,
    /// Its H.
    pub alt_h: f64,
    /// Its alpha bound flag (as `bound`).
    pub alt_bound: i8,
    /// Its roll bound flag (as `roll_bound`).
    pub alt_roll_bound: i8,
}

impl ControlSolution {
    /// This control alone (the relaxed mixture dropped).
    pub fn pure(&self) -> ControlSolution {
        ControlSolution { mix: 0.0, ..*self }
    }

    /// The second-best local maximizer alone.
    pub fn alt(&self) -> ControlSolution {
        ControlSolution {
            alpha: self.alt_alpha,
            roll: self.alt_roll,
            h: self.alt_h,
            bound: self.alt_bound,
            roll_bound: self.alt_roll_bound,
            h_aa: 0.0,
            ..ControlSolution::default()
        }
    }
}

/// Pv counts as along Vr (the roll immaterial, the hint kept) when its part normal to Vr is
/// below this fraction of |Pv|.
pub const PV_ALONG_VR_TOL: f64 = 1e-10;

/// Hamiltonian H = P . f(x, u) - (eps/2)(alpha - alpha_ref)^2 (Eq. (4.4) plus the regularization
/// used by the cold start), generic over the scalar type.
pub fn hamiltonian<S: Scalar>(
    models: &Models<'_>,
    env: &Environment,
    settings: &OcpSettings,
    x: &[S; 7],
    p: &[f64; 7],
    u: &Control<S>,
) -> Result<(S, [S; 7]), Error> {
    let (f, _) = state_derivative(models, env, x, u, settings.throttle)?;
    Ok((regularized_h(settings, &f, p, u), f))
}

/// P . f minus the regularization of the cold start's first links.
fn regularized_h<S: Scalar>(settings: &OcpSettings, f: &[S; 7], p: &[f64; 7], u: &Control<S>) -> S {
    let mut h = S::cst(0.0);
    for i in 0..7 {
        h = h + f[i] * p[i];
    }
    let da = u.alpha - settings.alpha_ref;
    h = h - da * da * (0.5 * settings.eps_alpha);
    if settings.eps_roll != 0.0 {
        // Quadratic in the wrapped roll error: shift the reference by the right multiple of 2 pi.
        let shift = u.roll.value() - settings.roll_ref - wrap(u.roll.value() - settings.roll_ref);
        let dr = u.roll - (settings.roll_ref + shift);
        h = h - dr * dr * (0.5 * settings.eps_roll);
    }
    h
}

/// H at one point (x, P) as a function of the control, for the control search: what depends on
/// the state alone (atmosphere, wind, the relative-velocity frame, Mach, q-bar) is evaluated once,
/// and the models are asked for partials in alpha only. Its values and partials equal those of
/// [`hamiltonian`] at the same point bit for bit (test `cached_hamiltonian_equals_the_full_one`):
/// a jet's value rounds as the plain number does, so one plain condition serves both.
pub struct HamiltonianAt<'a> {
    models: &'a Models<'a>,
    env: &'a Environment,
    s: &'a OcpSettings,
    p: &'a [f64; 7],
    plain: FlightCondition<f64>,
}

impl<'a> HamiltonianAt<'a> {
    /// The state-only part of H at (x, P).
    pub fn new(
        models: &'a Models<'a>,
        env: &'a Environment,
        s: &'a OcpSettings,
        x: &[f64; 7],
        p: &'a [f64; 7],
    ) -> Result<Self, Error> {
        // One condition serves both: jet arithmetic rounds values as plain arithmetic does.
        let plain = flight_condition(models, env, x)?;
        Ok(Self {
            models,
            env,
            s,
            p,
            plain,
        })
    }

    /// H at (alpha, roll), plain value.
    pub fn value(&self, alpha: f64, roll: f64) -> Result<f64, Error> {
        let br = self.branch(roll)?;
        self.value_on(&br, alpha, &self.plain_forces(alpha)?)
    }

    /// One roll branch at this point: its lift side in both roundings, for a search in alpha.
    pub fn branch(&self, roll: f64) -> Result<Branch, Error> {
        Error::finite("roll", roll)?;
        let e = |v: &[f64; 3]| v.map(Jet::<1>::constant);
        Ok(Branch {
            roll,
            side: roll_side(&self.plain.e1, &self.plain.e2, roll),
            // As `jet::<1>` rounds it: the roll a constant jet (index 1 is past the jet).
            side_jet: roll_side(
                &e(&self.plain.e1),
                &e(&self.plain.e2),
                Jet::variable(roll, 1),
            ),
        })
    }

    /// The model outputs at `alpha` (plain values; the same on every roll branch).
    pub fn plain_forces(&self, alpha: f64) -> Result<Forces<f64>, Error> {
        let c = &self.plain;
        let aero = self.models.aero.coefficient_values(c.mach, alpha)?;
        let eng = self
            .models
            .engine
            .values(c.rho, c.vr_ft, c.mach, alpha, self.s.throttle)?;
        Ok(Forces {
            ca: aero.ca,
            cn: aero.cn,
            thrust: eng.thrust_lbf,
            flow: eng.fuel_flow_slug_s,
        })
    }

    /// H at `alpha` on branch `br` from the model outputs `f` there ([`Self::plain_forces`]):
    /// [`Self::value`] bit for bit.
    pub fn value_on(&self, br: &Branch, alpha: f64, f: &Forces<f64>) -> Result<f64, Error> {
        let u = Control {
            alpha,
            roll: br.roll,
        };
        let area = self.models.aero.reference_area_ft2();
        let dx = rates_on_side(self.env, area, &self.plain, &br.side, alpha, f);
        Ok(regularized_h(self.s, &dx, self.p, &u))
    }

    /// The model outputs at `alpha` as jets in alpha (the jet rounding of the condition).
    fn alpha_forces(&self, alpha: f64) -> Result<Forces<Jet<1>>, Error> {
        let j = &self.plain;
        let [ca, cn] = self.models.aero.axial_normal_in_alpha(j.mach, alpha)?;
        let [thrust, flow] = self.models.engine.thrust_flow_in_alpha(
            j.rho,
            j.vr_ft,
            j.mach,
            alpha,
            self.s.throttle,
        )?;
        Ok(Forces {
            ca,
            cn,
            thrust,
            flow,
        })
    }

    /// H with its derivatives in alpha on branch `br`: [`Self::jet`] for `K = 1` bit for bit.
    pub fn jet_on(&self, br: &Branch, alpha: f64) -> Result<Jet<1>, Error> {
        let j = &self.plain;
        let c = j.map(Jet::<1>::constant);
        let u = Control {
            alpha: Jet::<1>::variable(alpha, 0),
            roll: Jet::<1>::variable(br.roll, 1),
        };
        let f = self.alpha_forces(alpha)?;
        let area = self.models.aero.reference_area_ft2();
        let dx = rates_on_side(self.env, area, &c, &br.side_jet, u.alpha, &f);
        Ok(regularized_h(self.s, &dx, self.p, &u))
    }

    /// H with its derivatives in alpha (`K = 1`) or in (alpha, roll) (`K = 2`).
    pub fn jet<const K: usize>(&self, alpha: f64, roll: f64) -> Result<Jet<K>, Error> {
        Error::finite("roll", roll)?;
        let j = &self.plain;
        let c = j.map(Jet::<K>::constant);
        let u = Control {
            alpha: Jet::<K>::variable(alpha, 0),
            // Index 1 is past the jet for K = 1: the roll is then a constant.
            roll: Jet::<K>::variable(roll, 1),
        };
        let a = self.alpha_forces(alpha)?;
        let f = Forces {
            ca: in_alpha(&a.ca),
            cn: in_alpha(&a.cn),
            thrust: in_alpha(&a.thrust),
            flow: in_alpha(&a.flow),
        };
        let dx = rates(self.env, self.models.aero.reference_area_ft2(), &c, &u, &f);
        Ok(regularized_h(self.s, &dx, self.p, &u))
    }

    /// The roll that points the lift-side normal along the part of Pv normal to Vr, or `hint`
    /// if Pv is (nearly) parallel to Vr.
    ///
    /// With it the body axis lies in the plane of Pv and Vr, Eq. (4.46), for every alpha, so
    /// 1_b . Pv = |Pv| cos(Phi - alpha), Eq. (4.48), and 1_n . Pv = |Pv| sin(Phi - alpha),
    /// Eq. (4.49), with Phi the angle between Pv and Vr, Eq. (4.47).
    pub fn pv_roll(&self, hint: f64) -> f64 {
        let (e1, e2) = (&self.plain.e1, &self.plain.e2);
        let pv = [self.p[3], self.p[4], self.p[5]];
        let (c1, c2) = (v3::dot(&pv, e1), v3::dot(&pv, e2));
        // |Pv| sin Phi, Eq. (4.47): the part of Pv normal to Vr.
        let perp = libm::sqrt(c1 * c1 + c2 * c2);
        let pn = v3::norm(&pv);
        if !(perp > PV_ALONG_VR_TOL * pn) {
            return hint;
        }
        libm::atan2(c2, c1)
    }
}

/// One roll branch of the control search at a point ([`HamiltonianAt::branch`]): what H
/// needs of the roll, computed once for the whole search in alpha.
#[derive(Debug, Clone, Copy)]
pub struct Branch {
    /// The roll (rad).
    pub roll: f64,
    /// Its lift side 1_s (plain rounding, [`HamiltonianAt::value_on`]).
    side: [f64; 3],
    /// The same as constant jets ([`HamiltonianAt::jet_on`]).
    side_jet: [Jet<1>; 3],
}

/// A jet in alpha as a jet in (alpha, roll): alpha is variable 0 of both (the roll's partials
/// are zero, as the full chain rule gives them).
fn in_alpha<const K: usize>(j: &Jet<1>) -> Jet<K> {
    let mut out = Jet::<K>::constant(j.v);
    out.g[0] = j.g[0];
    out.h[0][0] = j.h[0][0];
    out
}

/// Wraps an angle to (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let mut a = a;
    for _ in 0..4 {
        if a > PI {
            a -= 2.0 * PI;
        } else if a <= -PI {
            a += 2.0 * PI;
        } else {
            break;
        }
    }
    a
}

/// Best alpha on one roll branch: coarse scan plus safeguarded Newton on dH/dalpha.
///
/// On the branch H is Eq. (4.50) as a function of alpha; its global maximum over
/// [alpha_min, alpha_max] (the bounds of Eq. (4.83) and Eq. (4.84)) is the root of
/// dH/dalpha = 0, Eq. (4.51), or a bound, Eq. (4.90). dH/dalpha, Eq. (4.52), comes from a jet in
/// alpha rather than from its printed expansion.
fn best_on_branch(hz: &HamiltonianAt<'_>, roll: f64) -> Result<ControlSolution, Error> {
    let br = [hz.branch(roll)?];
    let [(best_k, best_h)] = scan_branches(hz, &br)?;
    refine_on_branch(hz, &br[0], best_k, best_h)
}

/// The alpha scan of the global search: its points (the last exactly `alpha_max`) and spacing.
#[derive(Clone, Copy)]
struct AlphaScan {
    lo: f64,
    hi: f64,
    n: usize,
    step: f64,
}

impl AlphaScan {
    fn of(s: &OcpSettings) -> Self {
        let (lo, hi) = (s.alpha_min, s.alpha_max);
        let n = s.search.scan_points.max(2);
        Self {
            lo,
            hi,
            n,
            step: (hi - lo) / (n - 1) as f64,
        }
    }

    /// Scan point `k`.
    fn alpha(&self, k: usize) -> f64 {
        if k + 1 == self.n {
            self.hi
        } else {
            self.lo + self.step * k as f64
        }
    }
}

/// The coarse alpha scan of the control search on each of the `B` branches at once: the
/// model outputs at each scanned alpha are the same on every branch and are computed once.
/// The index and value of each branch's best scanned point (the first of equal ones).
fn scan_branches<const B: usize>(
    hz: &HamiltonianAt<'_>,
    brs: &[Branch; B],
) -> Result<[(usize, f64); B], Error> {
    let scan = AlphaScan::of(hz.s);
    let mut best = [(0, f64::NEG_INFINITY); B];
    for k in 0..scan.n {
        let a = scan.alpha(k);
        let f = hz.plain_forces(a)?;
        for (br, b) in brs.iter().zip(best.iter_mut()) {
            let h = hz.value_on(br, a, &f)?;
            if !h.is_finite() {
                return Err(Error::NonFinite {
                    what: "Hamiltonian in the control search",
                });
            }
            if h > b.1 {
                *b = (k, h);
            }
        }
    }
    Ok(best)
}

/// The safeguarded Newton refinement of the best scanned alpha `best_k` (H = `best_h`) on
/// branch `br` (see [`best_on_branch`]).
fn refine_on_branch(
    hz: &HamiltonianAt<'_>,
    br: &Branch,
    best_k: usize,
    best_h: f64,
) -> Result<ControlSolution, Error> {
    let s = hz.s;
    let scan = AlphaScan::of(s);
    let AlphaScan { lo, hi, n, step } = scan;
    let c = &s.search;
    let roll = br.roll;
    // Bracket the maximizer between the scan neighbours of the best point.
    let a_best = scan.alpha(best_k);
    let mut a_lo = (a_best - step).max(lo);
    let mut a_hi = (a_best + step).min(hi);
    let mut a = a_best;
    let mut j = hz.jet_on(br, a)?;
    // A maximum on a bound: the slope points out of the allowed range there.
    if (best_k == 0 && j.g[0] <= 0.0) || (best_k + 1 == n && j.g[0] >= 0.0) {
        return Ok(ControlSolution {
            alpha: a,
            roll,
            h: j.v,
            bound: if best_k == 0 { -1 } else { 1 },
            h_aa: j.h[0][0],
            roll_bound: 0,
            ..ControlSolution::default()
        });
    }
    let tol = c.alpha_tol;
    for _ in 0..c.refine_iterations {
        let (g, hh) = (j.g[0], j.h[0][0]);
        if g > 0.0 {
            a_lo = a;
        } else {
            a_hi = a;
        }
        let mut next = if hh < 0.0 { a - g / hh } else { f64::NAN };
        if !(next > a_lo && next < a_hi) {
            next = 0.5 * (a_lo + a_hi);
        }
        let done = (next - a).abs() < tol || (a_hi - a_lo) < tol;
        a = next;
        j = hz.jet_on(br, a)?;
        if done {
            break;
        }
    }
    // Never return something worse than the scan found.
    if j.v < best_h {
        let jb = hz.jet_on(br, a_best)?;
        return Ok(ControlSolution {
            alpha: a_best,
            roll,
            h: jb.v,
            bound: 0,
            h_aa: jb.h[0][0],
            roll_bound: 0,
            ..ControlSolution::default()
        });
    }
    Ok(ControlSolution {
        alpha: a,
        roll,
        h: j.v,
        bound: 0,
        h_aa: j.h[0][0],
        roll_bound: 0,
        ..ControlSolution::default()
    })
}

/// A trailing branch's scan best with a bound on H over its bracket (see [`trailing_bound`]).
struct Trailing {
    /// The scan's best point on the branch (its H the scanned value, the rest as refined).
    sol: ControlSolution,
    /// Twice the quadratic model's rise over the bracket above the scanned H: the model's own
    /// rise (from H's slope and curvature there) with its truncation error as large again.
    upper: f64,
}

/// The bound of [`Trailing`] for branch `br` from its best scanned point `best_k` (H =
/// `best_h`): one jet there instead of a refinement. `None` if H is not finite there.
fn trailing_bound(
    hz: &HamiltonianAt<'_>,
    br: &Branch,
    best_k: usize,
    best_h: f64,
) -> Result<Option<Trailing>, Error> {
    let scan = AlphaScan::of(hz.s);
    let step = scan.step;
    let a = scan.alpha(best_k);
    let j = hz.jet_on(br, a)?;
    let (g, c) = (j.g[0], j.h[0][0]);
    // The largest rise of g d + c d^2 / 2 over |d| <= step.
    let ends = libm::fabs(g) * step + 0.5 * c * step * step;
    let rise = if c < 0.0 && libm::fabs(g) <= -c * step {
        -0.5 * g * g / c
    } else {
        ends
    };
    let upper = best_h + 2.0 * libm::fmax(rise, 0.0);
    if !(upper.is_finite() && j.v.is_finite()) {
        return Ok(None);
    }
    Ok(Some(Trailing {
        sol: ControlSolution {
            alpha: a,
            roll: br.roll,
            h: best_h,
            bound: 0,
            h_aa: c,
            roll_bound: 0,
            ..ControlSolution::default()
        },
        upper,
    }))
}

/// Joint ascent in (alpha, roll) from a branch's best point, for a regularized roll (with no
/// roll regularization the branch roll is already optimal for every alpha). Monotone in H,
/// projected on the alpha bounds, capped.
fn polish_2d(hz: &HamiltonianAt<'_>, start: ControlSolution) -> Result<ControlSolution, Error> {
    let s = hz.s;
    let (lo, hi) = (s.alpha_min, s.alpha_max);
    let (mut a, mut r) = (start.alpha, start.roll);
    let c = &s.search;
    let mut j = hz.jet::<2>(a, r)?;
    let max_da = c.max_alpha_step;
    for _ in 0..c.refine_iterations {
        let (g, hm) = (j.g, j.h);
        let on_lo = a <= lo + c.bound_tol && g[0] <= 0.0;
        let on_hi = a >= hi - c.bound_tol && g[0] >= 0.0;
        let det = hm[0][0] * hm[1][1] - hm[0][1] * hm[1][0];
        let (mut da, mut dr) = if on_lo || on_hi {
            (
                0.0,
                if hm[1][1] < 0.0 {
                    -g[1] / hm[1][1]
                } else {
                    0.0
                },
            )
        } else if hm[0][0] < 0.0 && det > 0.0 {
            (
                -(hm[1][1] * g[0] - hm[0][1] * g[1]) / det,
                -(-hm[1][0] * g[0] + hm[0][0] * g[1]) / det,
            )
        } else {
            // Not concave here: a short gradient step.
            let gn = libm::sqrt(g[0] * g[0] + g[1] * g[1]);
            if gn == 0.0 {
                break;
            }
            (g[0] / gn * c.gradient_step, g[1] / gn * c.gradient_step)
        };
        if !(da.is_finite() && dr.is_finite()) {
            break;
        }
        // Converged: a Newton step this small cannot raise H beyond rounding, and the line
        // search would only spend evaluations rejecting it.
        if da.abs() < c.step_tol && dr.abs() < c.step_tol {
            break;
        }
        let newton = !(on_lo || on_hi) && hm[0][0] < 0.0 && det > 0.0;
        if newton && da.abs() < c.newton_take && dr.abs() < c.newton_take {
            // Quadratic convergence: take the last step without a line search (see
            // `polish_alpha`).
            let at = (a + da).clamp(lo, hi);
            let (rt, roll_clamped) = clamp_roll(r + dr, s.max_roll);
            j = if at == a + da && roll_clamped == 0 {
                stepped(&j, [da, dr])
            } else {
                hz.jet::<2>(at, rt)?
            };
            (a, r) = (at, rt);
            break;
        }
        let big = (da.abs() / max_da).max(dr.abs() / c.max_roll_step);
        if big > 1.0 {
            da /= big;
            dr /= big;
        }
        let mut accepted = false;
        for _ in 0..c.line_search_halvings {
            let at = (a + da).clamp(lo, hi);
            let rt = clamp_roll(r + dr, s.max_roll).0;
            let jt = hz.jet::<2>(at, rt)?;
            if jt.v >= j.v {
                accepted = true;
                let small = (at - a).abs() < c.small_step && wrap(rt - r).abs() < c.small_step;
                a = at;
                r = rt;
                j = jt;
                if small {
                    return Ok(roll_flagged(
                        finish(a, r, &j, lo, hi, c.bound_tol),
                        s.max_roll,
                    ));
                }
                break;
            }
            da *= 0.5;
            dr *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    Ok(roll_flagged(
        finish(a, r, &j, lo, hi, c.bound_tol),
        s.max_roll,
    ))
}

/// The jet of H after the step `d` by its quadratic model: value and gradient moved, the
/// Hessian kept (the last Newton step of a converging ascent, where the model is exact to the
/// third order of the step and an evaluation would only confirm it).
fn stepped<const K: usize>(j: &Jet<K>, d: [f64; K]) -> Jet<K> {
    let mut out = *j;
    for a in 0..K {
        let hd: f64 = (0..K).map(|b| j.h[a][b] * d[b]).sum();
        out.v += d[a] * (j.g[a] + 0.5 * hd);
        out.g[a] += hd;
    }
    out
}

/// The control at (a, r) with its bound flag (`bound_tol`: see [`ControlSearchSettings`]).
fn finish<const K: usize>(
    a: f64,
    r: f64,
    j: &Jet<K>,
    lo: f64,
    hi: f64,
    bound_tol: f64,
) -> ControlSolution {
    let bound = if a <= lo + bound_tol && j.g[0] <= 0.0 {
        -1
    } else if a >= hi - bound_tol && j.g[0] >= 0.0 {
        1
    } else {
        0
    };
    ControlSolution {
        alpha: a,
        roll: r,
        h: j.v,
        bound,
        h_aa: j.h[0][0],
        roll_bound: 0,
        ..ControlSolution::default()
    }
}

/// `sol` with its roll's bound flag (the roll on +-`max_roll`).
fn roll_flagged(mut sol: ControlSolution, max_roll: f64) -> ControlSolution {
    sol.roll_bound = if max_roll >= PI || sol.roll.abs() < max_roll {
        0
    } else if sol.roll > 0.0 {
        1
    } else {
        -1
    };
    sol
}

/// The roll nearest `target` (wrapped) within the bank limit |roll| <= `max_roll`, with its
/// bound flag: H depends on the roll through cos(roll - target) on a roll branch, so the
/// constrained maximizer is the allowed roll nearest the branch's (the maximizing control
/// clamped, as alpha is on its bounds, Eq. (4.90)).
pub fn clamp_roll(target: f64, max_roll: f64) -> (f64, i8) {
    let w = wrap(target);
    if max_roll >= PI || w.abs() <= max_roll {
        return (w, 0);
    }
    if wrap(w - max_roll).abs() <= wrap(w + max_roll).abs() {
        (max_roll, 1)
    } else {
        (-max_roll, -1)
    }
}

/// The global maximizer of H over alpha in [alpha_min, alpha_max] and the roll (both branches):
/// the optimality condition, Eq. (4.8) and Eq. (6.4), as the maximum principle.
pub fn optimal_control(
    models: &Models<'_>,
    env: &Environment,
    s: &OcpSettings,
    x: &[f64; 7],
    p: &[f64; 7],
    roll_hint: f64,
) -> Result<ControlSolution, Error> {
    let hz = HamiltonianAt::new(models, env, s, x, p)?;
    let roll = hz.pv_roll(roll_hint);
    let (ra, fa) = clamp_roll(roll, s.max_roll);
    let (rb, fb) = clamp_roll(wrap(roll + PI), s.max_roll);
    let brs = [hz.branch(ra)?, hz.branch(rb)?];
    let scans = scan_branches(&hz, &brs)?;
    // The scan's leading branch is refined; the other only where it can come within `margin`
    // of it (a relaxed switch weighs maxima within 36 mix_eps): it rarely can, and its
    // refinement was half the search's work. A regularized roll polishes both in 2-D.
    let lead = usize::from(scans[1].1 > scans[0].1);
    let mut sols = [ControlSolution::default(); 2];
    sols[lead] = refine_on_branch(&hz, &brs[lead], scans[lead].0, scans[lead].1)?;
    let other = 1 - lead;
    let (ko, ho) = scans[other];
    let margin = s.search.tie_tol * (1.0 + sols[lead].h.abs()) + 36.0 * s.mix_eps.max(0.0);
    sols[other] = match trailing_bound(&hz, &brs[other], ko, ho)? {
        Some(scan) if s.eps_roll == 0.0 && scan.upper < sols[lead].h - margin => scan.sol,
        _ => refine_on_branch(&hz, &brs[other], ko, ho)?,
    };
    let [mut a, mut b] = sols;
    a.roll_bound = fa;
    b.roll_bound = fb;
    if s.eps_roll > 0.0 {
        a = polish_2d(&hz, a)?;
        b = polish_2d(&hz, b)?;
    }
    // Prefer the branch nearer the hint when the two are equal to rounding (planar symmetry).
    let tie = (a.h - b.h).abs() <= s.search.tie_tol * (1.0 + a.h.abs());
    let best = if tie {
        let da = wrap(a.roll - roll_hint).abs();
        let db = wrap(b.roll - roll_hint).abs();
        if da <= db {
            a
        } else {
            b
        }
    } else if a.h >= b.h {
        a
    } else {
        b
    };
    if !(s.mix_eps > 0.0) {
        return Ok(best);
    }
    // The relaxed switch (`OcpSettings::mix_eps`): the second-best local maximizer among the
    // two branches and, on the bank limit, the other end of each clamped branch.
    let mut cands = [a, b, a, b];
    let mut n = 2;
    if s.eps_roll == 0.0 {
        for c in [a, b] {
            if c.roll_bound != 0 {
                let side = -c.roll_bound;
                let mut o = best_on_branch(&hz, f64::from(side) * s.max_roll)?;
                o.roll_bound = side;
                cands[n] = o;
                n += 1;
            }
        }
    }
    let same = |u: &ControlSolution| {
        (u.alpha - best.alpha).abs() < 1e-12 && wrap(u.roll - best.roll).abs() < 1e-12
    };
    let mut second: Option<ControlSolution> = None;
    for c in cands[..n].iter().filter(|c| !same(c)) {
        if second.is_none_or(|s2| c.h > s2.h) {
            second = Some(*c);
        }
    }
    let Some(sec) = second else {
        return Ok(best);
    };
    let gap = (best.h - sec.h) / s.mix_eps;
    // Beyond 36 eps the weight is below 2.3e-16: the maximizer alone.
    if !(gap < 36.0) {
        return Ok(best);
    }
    Ok(ControlSolution {
        mix: 1.0 / (1.0 + libm::exp(gap)),
        alt_alpha: sec.alpha,
        alt_roll: sec.roll,
        alt_h: sec.h,
        alt_bound: sec.bound,
        alt_roll_bound: sec.roll_bound,
        ..best
    })
}

crate::cpu::avx2_copy! {
    /// The local maximum of H reached by monotone ascent in (alpha, roll) from `start` (the roll
    /// moved first to the nearer optimal-roll branch when the roll is not regularized).
    pub fn local_control[](
        models: &Models<'_>,
        env: &Environment,
        s: &OcpSettings,
        x: &[f64; 7],
        p: &[f64; 7],
        start: &ControlSolution,
    ) -> Result<ControlSolution, Error> = local_control_body[]
}

/// [`local_control`]'s body (inlined into both of its copies).
#[inline(always)]
fn local_control_body(
    models: &Models<'_>,
    env: &Environment,
    s: &OcpSettings,
    x: &[f64; 7],
    p: &[f64; 7],
    start: &ControlSolution,
) -> Result<ControlSolution, Error> {
    let mut from = *start;
    from.alpha = from.alpha.clamp(s.alpha_min, s.alpha_max);
    let hz = HamiltonianAt::new(models, env, s, x, p)?;
    if s.eps_roll == 0.0 {
        let r = hz.pv_roll(start.roll);
        let flip = wrap(r + PI);
        let branch = if wrap(r - start.roll).abs() <= wrap(flip - start.roll).abs() {
            r
        } else {
            flip
        };
        let (roll, flag) = clamp_roll(branch, s.max_roll);
        from.roll = roll;
        // That roll is optimal for every alpha: a 1-D ascent in alpha is enough.
        let mut sol = polish_alpha(&hz, from)?;
        sol.roll_bound = flag;
        return Ok(sol);
    }
    polish_2d(&hz, from)
}

/// Monotone safeguarded Newton ascent of H in alpha at a fixed roll, projected on the alpha
/// bounds, capped: the local search when the roll needs no refinement.
fn polish_alpha(hz: &HamiltonianAt<'_>, start: ControlSolution) -> Result<ControlSolution, Error> {
    let s = hz.s;
    let (lo, hi) = (s.alpha_min, s.alpha_max);
    let (mut a, r) = (start.alpha, start.roll);
    let c = &s.search;
    let br = hz.branch(r)?;
    let mut j = hz.jet_on(&br, a)?;
    let max_da = c.max_alpha_step;
    for _ in 0..c.refine_iterations {
        let (g, hh) = (j.g[0], j.h[0][0]);
        if (a <= lo + c.bound_tol && g <= 0.0) || (a >= hi - c.bound_tol && g >= 0.0) {
            break;
        }
        let mut da = if hh < 0.0 {
            -g / hh
        } else {
            // Not concave here: a short step uphill.
            c.gradient_step * g.signum()
        };
        if !da.is_finite() || da.abs() < c.step_tol {
            break;
        }
        if hh < 0.0 && da.abs() < c.newton_take {
            // Quadratic convergence: this step leaves an error of order da^2; H changes by
            // less than its rounding, so a line search could not judge it. Off the bounds
            // the jet there is its quadratic model's (exact to order da^3: no evaluation).
            let at = (a + da).clamp(lo, hi);
            j = if at == a + da {
                stepped(&j, [da])
            } else {
                hz.jet_on(&br, at)?
            };
            a = at;
            break;
        }
        da = da.clamp(-max_da, max_da);
        let mut accepted = false;
        for _ in 0..c.line_search_halvings {
            let at = (a + da).clamp(lo, hi);
            let jt = hz.jet_on(&br, at)?;
            if jt.v >= j.v {
                accepted = true;
                let small = (at - a).abs() < c.small_step;
                a = at;
                j = jt;
                if small {
                    return Ok(finish(a, r, &j, lo, hi, c.bound_tol));
                }
                break;
            }
            da *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    Ok(finish(a, r, &j, lo, hi, c.bound_tol))
}
