//! Solving the ascent: the BVP problem, the caller-owned workspace, warm solves, the
//! continuation driver and the cold start.

use super::control::{local_control, optimal_control, ControlSolution};
use super::guess::{fit_costates, fly_constant_control};
use super::{rhs_at, right_bc, split, Ascent, ControlSearch, OcpSettings, Target, NY};
use crate::bvp::{BvpProblem, BvpReport, BvpSettings, BvpStatus, BvpWorkspace};
use crate::dynamics::{Control, Environment, Models};
use crate::frames;
use crate::Error;
use nalgebra::{SMatrix, SVector};

/// A node vector of the ascent BVP.
pub type Node = SVector<f64, NY>;

/// The ascent as a [`BvpProblem`]: the optimal control is found at every midpoint (and at the
/// final node) by [`optimal_control`] and cached in `controls` for output and as the roll hint.
pub struct AscentProblem<'a, 'c> {
    /// The problem data.
    pub ascent: Ascent<'a>,
    /// Per-interval optimal controls (M entries) and the final node's (entry M).
    pub controls: &'c mut [ControlSolution],
    /// Reference controls the local search starts from (same layout), fixed during a solve.
    pub reference: &'c [ControlSolution],
}

impl AscentProblem<'_, '_> {
    fn control_at(&mut self, k: usize, y: &[f64; NY]) -> Result<ControlSolution, Error> {
        let (x, p) = split(y);
        let a = &self.ascent;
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
}

fn arr(y: &Node) -> [f64; NY] {
    core::array::from_fn(|i| y[i])
}

impl BvpProblem<NY> for AscentProblem<'_, '_> {
    fn n_left(&self) -> usize {
        7
    }

    fn rhs(&mut self, k: usize, _t: f64, y: &Node, f: &mut Node) -> Result<(), Error> {
        let ya = arr(y);
        let sol = self.control_at(k, &ya)?;
        let mut out = [0.0; NY];
        rhs_at(&self.ascent, &ya, &sol, &mut out, None)?;
        *f = Node::from_column_slice(&out);
        Ok(())
    }

    fn rhs_jacobian(
        &mut self,
        k: usize,
        _t: f64,
        y: &Node,
        f: &mut Node,
        j: &mut SMatrix<f64, NY, NY>,
    ) -> Result<(), Error> {
        let ya = arr(y);
        let sol = self.control_at(k, &ya)?;
        let mut out = [0.0; NY];
        let mut jac = [[0.0; NY]; NY];
        rhs_at(&self.ascent, &ya, &sol, &mut out, Some(&mut jac))?;
        *f = Node::from_column_slice(&out);
        for r in 0..NY {
            for c in 0..NY {
                j[(r, c)] = jac[r][c];
            }
        }
        Ok(())
    }

    fn left(&mut self, y0: &Node, r: &mut Node, j: &mut SMatrix<f64, NY, NY>) -> Result<(), Error> {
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

/// Newton settings for warm re-solves (guidance re-plans): chord iterations reuse the first
/// Jacobian's factorization while the residual keeps falling.
pub fn warm_bvp_settings() -> BvpSettings<NY> {
    BvpSettings {
        chord_iterations: 4,
        ..default_bvp_settings()
    }
}

/// Caller-owned storage for ascent solves with up to `CAP - 1` grid intervals.
///
/// # Memory
/// The BVP workspace ([`BvpWorkspace::MEMORY_BYTES`]) plus three node arrays and one control
/// array of `CAP` entries: about `8 CAP (4*19^2 + 5*19) + 3 * 152 CAP + 40 CAP` bytes,
/// 5.5 MB for `CAP = 401`. Build it once with [`AscentWorkspace::new_boxed`] (std) or in a static.
pub struct AscentWorkspace<const CAP: usize> {
    /// The finite-difference system.
    pub bvp: BvpWorkspace<NY, CAP>,
    /// Current nodes (the solution after a successful solve).
    pub nodes: [Node; CAP],
    /// Optimal controls of the current nodes: M intervals then the final node.
    pub controls: [ControlSolution; CAP],
    /// Reference controls of the local control search (the last accepted solution's).
    pub reference: [ControlSolution; CAP],
    /// Last two accepted continuation solutions (secant predictor).
    prev: [[Node; CAP]; 2],
    /// Grid intervals M in use.
    pub m: usize,
}

/// What a continuation reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationReport {
    /// Converged at the end of the path.
    pub converged: bool,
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

/// Step control of a continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationSettings {
    /// First step in s.
    pub first_step: f64,
    /// Smallest step before giving up.
    pub min_step: f64,
    /// Largest step.
    pub max_step: f64,
    /// Cap on accepted plus rejected steps.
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
            newton: BvpSettings {
                max_iterations: 15,
                ..default_bvp_settings()
            },
        }
    }
}

impl<const CAP: usize> AscentWorkspace<CAP> {
    /// A zeroed workspace on the heap.
    #[cfg(feature = "std")]
    pub fn new_boxed() -> std::boxed::Box<Self> {
        let layout = std::alloc::Layout::new::<Self>();
        // SAFETY: all fields are plain f64/usize/i8 data (nalgebra static matrices, arrays, the
        // BVP workspace whose all-zero pattern is its `new()`), so zero bytes are a valid value.
        unsafe {
            let p = std::alloc::alloc_zeroed(layout) as *mut Self;
            if p.is_null() {
                std::alloc::handle_alloc_error(layout);
            }
            std::boxed::Box::from_raw(p)
        }
    }

    /// The nodes in use.
    pub fn solution(&self) -> &[Node] {
        &self.nodes[..=self.m]
    }

    /// Newton solve of `ascent` from the current nodes (a warm start).
    pub fn solve(
        &mut self,
        ascent: &Ascent<'_>,
        settings: &BvpSettings<NY>,
    ) -> Result<BvpReport, Error> {
        ascent.settings.validate()?;
        let m = self.m;
        if m == 0 || m >= CAP {
            return Err(Error::Capacity {
                what: "ascent grid intervals",
                needed: m,
                capacity: CAP - 1,
            });
        }
        let mut prob = AscentProblem {
            ascent: *ascent,
            controls: &mut self.controls[..=m],
            reference: &self.reference[..=m],
        };
        self.bvp
            .solve(&mut prob, 0.0, 1.0, &mut self.nodes[..=m], settings)
    }

    /// Follows the path `path(s)`, s from 0 to 1, from a solution of `path(0)` in the nodes,
    /// with adaptive steps (halve on failure, double after easy solves) and a secant predictor.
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
        let m = self.m;
        let mut rep = ContinuationReport {
            converged: false,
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
        let mut s_prev = f64::NAN; // parameter of prev[1] (the solution before the current)
        let mut ds_good = ds;
        let mut fails_in_row = 0;
        let mut leaped = false;
        self.prev[0][..=m].copy_from_slice(&self.nodes[..=m]);
        let mut newton = cs.newton;
        for _ in 0..cs.max_steps {
            let left = cs
                .max_newton_iterations
                .saturating_sub(rep.newton_iterations);
            if left == 0 {
                break;
            }
            newton.max_iterations = cs.newton.max_iterations.min(left);
            let s_next = (s + ds).min(1.0);
            // Predictor: secant through the last two solutions, else the current one.
            if s_prev.is_finite() {
                let w = (s_next - s) / (s - s_prev);
                for k in 0..=m {
                    self.nodes[k] = self.prev[0][k] + (self.prev[0][k] - self.prev[1][k]) * w;
                }
            } else {
                self.nodes[..=m].copy_from_slice(&self.prev[0][..=m]);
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
                let (a, b) = self.prev.split_at_mut(1);
                b[0][..=m].copy_from_slice(&a[0][..=m]);
                self.reference[..=m].copy_from_slice(&self.controls[..=m]);
                self.prev[0][..=m].copy_from_slice(&self.nodes[..=m]);
                s_prev = s;
                s = s_next;
                rep.reached = s;
                if s >= 1.0 {
                    rep.converged = true;
                    if local {
                        self.global_polish(&path(1.0)?, cs, &mut rep)?;
                    }
                    return Ok(rep);
                }
                ds_good = ds;
                fails_in_row = 0;
                leaped = false;
                if r.iterations <= cs.easy_iterations {
                    ds = (2.0 * ds).min(cs.max_step);
                }
            } else {
                rep.failures += 1;
                fails_in_row += 1;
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
                    break;
                }
            }
        }
        // Leave the last converged solution (and its controls) in the workspace.
        self.nodes[..=m].copy_from_slice(&self.prev[0][..=m]);
        self.controls[..=m].copy_from_slice(&self.reference[..=m]);
        Ok(rep)
    }
}

impl<const CAP: usize> AscentWorkspace<CAP> {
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
        let r = self.solve(&g, &cs.newton)?;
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

/// The scenario parameters a continuation moves between (nondimensional, radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Initial altitude (R0).
    pub altitude: f64,
    /// Initial inertial speed.
    pub speed: f64,
    /// Initial inertial flight-path angle.
    pub flight_path: f64,
    /// Initial inertial heading from north.
    pub heading: f64,
    /// Initial geocentric latitude.
    pub latitude: f64,
    /// Initial longitude.
    pub longitude: f64,
    /// Initial mass (fraction of the reference mass).
    pub mass: f64,
    /// Terminal conditions.
    pub target: Target,
    /// Earth rotation rate (nondimensional).
    pub omega: f64,
    /// Alpha regularization weight.
    pub eps_alpha: f64,
    /// Alpha bounds.
    pub alpha_min: f64,
    /// Alpha bounds.
    pub alpha_max: f64,
}

impl Params {
    /// Linear blend `(1 - s) a + s b` of every parameter.
    pub fn blend(a: &Params, b: &Params, s: f64) -> Params {
        let l = |x: f64, y: f64| x + s * (y - x);
        Params {
            altitude: l(a.altitude, b.altitude),
            speed: l(a.speed, b.speed),
            flight_path: l(a.flight_path, b.flight_path),
            heading: l(a.heading, b.heading),
            latitude: l(a.latitude, b.latitude),
            longitude: l(a.longitude, b.longitude),
            mass: l(a.mass, b.mass),
            target: Target::blend(&a.target, &b.target, s),
            omega: l(a.omega, b.omega),
            eps_alpha: l(a.eps_alpha, b.eps_alpha),
            alpha_min: l(a.alpha_min, b.alpha_min),
            alpha_max: l(a.alpha_max, b.alpha_max),
        }
    }

    /// The initial state (r, V, m).
    pub fn initial_state(&self) -> Result<[f64; 7], Error> {
        let r = frames::position(1.0 + self.altitude, self.latitude, self.longitude);
        let v = frames::velocity(&r, self.speed, self.flight_path, self.heading)?;
        Ok([r[0], r[1], r[2], v[0], v[1], v[2], self.mass])
    }

    /// The ascent problem these parameters define.
    pub fn ascent<'a>(
        &self,
        models: Models<'a>,
        scales: crate::units::Scales,
        base: &OcpSettings,
    ) -> Result<Ascent<'a>, Error> {
        Ok(Ascent {
            models,
            env: Environment {
                scales,
                omega: self.omega,
            },
            x0: self.initial_state()?,
            target: self.target,
            settings: OcpSettings {
                eps_alpha: self.eps_alpha,
                alpha_min: self.alpha_min,
                alpha_max: self.alpha_max,
                ..*base
            },
            fixed_tf: 0.0,
        })
    }
}

/// Fills the workspace with the regularized solution of a short constant-alpha flight from the
/// initial state of `a` (its end point as the target), method notes Sec. 4 steps 1-3. Returns the
/// flown target.
pub fn seed_flight<const CAP: usize>(
    ws: &mut AscentWorkspace<CAP>,
    a: &Ascent<'_>,
    m: usize,
    alpha: f64,
    duration: f64,
) -> Result<(Target, BvpReport), Error> {
    if m == 0 || m >= CAP {
        return Err(Error::Capacity {
            what: "ascent grid intervals",
            needed: m,
            capacity: CAP - 1,
        });
    }
    ws.m = m;
    let u = Control { alpha, roll: 0.0 };
    let flown = fly_constant_control(a, u, duration, &mut ws.nodes[..=m])?;
    let mut seeded = *a;
    seeded.target = flown;
    seeded.settings.alpha_ref = alpha;
    let controls = [u; CAP];
    fit_costates(&seeded, &controls[..=m], &mut ws.nodes[..=m])?;
    for c in ws.controls[..=m].iter_mut() {
        *c = ControlSolution {
            alpha,
            ..ControlSolution::default()
        };
    }
    ws.reference[..=m].copy_from_slice(&ws.controls[..=m]);
    let rep = ws.solve(&seeded, &default_bvp_settings())?;
    if rep.converged() {
        ws.reference[..=m].copy_from_slice(&ws.controls[..=m]);
    }
    Ok((flown, rep))
}

/// What a cold start reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColdStartReport {
    /// The goal problem converged.
    pub converged: bool,
    /// Name of the link that failed (or "" when converged).
    pub failed_link: &'static str,
    /// Links completed (of [`COLD_START_LINKS`]).
    pub links_done: usize,
    /// How far the failed link got (homotopy parameter in [0, 1]).
    pub reached: f64,
    /// Continuation steps accepted over all links.
    pub steps: usize,
    /// Newton iterations over all solves, seed included.
    pub newton_iterations: usize,
    /// The last Newton report.
    pub last: BvpReport,
}

/// The links of the cold-start chain, in order.
pub const COLD_START_LINKS: [&str; 7] = [
    "seed",
    "target",
    "regularization",
    "earth rotation",
    "initial state",
    "roll regularization",
    "alpha bounds",
];

/// Initial altitude of the cold start's planar seed (ft): from here the constant-alpha seed
/// flight climbs; from 85,000 ft it ends descending and the target continuation fails
/// (method notes Sec. 5).
pub const SEED_ALTITUDE_FT: f64 = 76_000.0;

/// Solves `goal` from nothing but its parameters, by a chain of continuations (method notes
/// Secs. 4-5): a planar, non-rotating, regularized seed from a 20 s constant-alpha flight at
/// 4 deg starting at [`SEED_ALTITUDE_FT`]; the target moved from that flight's end point to the
/// goal's; the regularization removed (roll kept at 0.05: the planar extremal is a saddle in
/// roll); Earth rotation turned on (it picks the roll branch); the initial state moved to the
/// goal's; the roll regularization removed; the alpha bounds narrowed to the goal's. Each link
/// is the same mechanism: [`AscentWorkspace::continuation`] on a linear blend of [`Params`].
#[allow(clippy::too_many_arguments)]
pub fn cold_start<const CAP: usize, L>(
    ws: &mut AscentWorkspace<CAP>,
    models: Models<'_>,
    scales: crate::units::Scales,
    base: &OcpSettings,
    goal: &Params,
    m: usize,
    cs: &ContinuationSettings,
    mut log: L,
) -> Result<ColdStartReport, Error>
where
    L: FnMut(&'static str, f64, &BvpReport),
{
    let d = core::f64::consts::PI / 180.0;
    let mut rep = ColdStartReport {
        converged: false,
        failed_link: COLD_START_LINKS[0],
        links_done: 0,
        reached: 0.0,
        steps: 0,
        newton_iterations: 0,
        last: BvpReport::new(BvpStatus::MaxIterations),
    };
    let mut p = *goal;
    p.altitude = SEED_ALTITUDE_FT / crate::units::R0_FT;
    p.omega = 0.0;
    p.eps_alpha = 30.0;
    p.alpha_min = -3.0 * d;
    p.alpha_max = 21.0 * d;
    let eps_roll_hold = 0.05;
    let mut base = *base;
    base.eps_roll = 30.0;
    let a0 = p.ascent(models, scales, &base)?;
    let (flown, seed) = seed_flight(ws, &a0, m, 4.0 * d, scales.time(20.0))?;
    rep.newton_iterations += seed.iterations;
    rep.last = seed;
    log(COLD_START_LINKS[0], 1.0, &seed);
    if !seed.converged() {
        return Ok(rep);
    }
    rep.links_done = 1;
    // Each link: (name, from, to, eps_roll from, eps_roll to).
    let mut from = p;
    from.target = flown;
    let mut links: [(&'static str, Params, Params, f64, f64); 6] =
        [(COLD_START_LINKS[1], from, p, 30.0, 30.0); 6];
    let mut q = p;
    q.eps_alpha = 0.0;
    links[1] = (COLD_START_LINKS[2], p, q, 30.0, eps_roll_hold);
    let mut r = q;
    r.omega = goal.omega;
    links[2] = (COLD_START_LINKS[3], q, r, eps_roll_hold, eps_roll_hold);
    let mut t = *goal;
    t.eps_alpha = 0.0;
    t.alpha_min = r.alpha_min;
    t.alpha_max = r.alpha_max;
    links[3] = (COLD_START_LINKS[4], r, t, eps_roll_hold, eps_roll_hold);
    links[4] = (
        COLD_START_LINKS[5],
        t,
        t,
        eps_roll_hold,
        goal_eps_roll(goal),
    );
    let mut g = *goal;
    g.eps_alpha = 0.0;
    links[5] = (
        COLD_START_LINKS[6],
        t,
        g,
        goal_eps_roll(goal),
        goal_eps_roll(goal),
    );
    for (i, (name, a, b, ra, rb)) in links.iter().enumerate() {
        rep.failed_link = name;
        if a == b && ra == rb {
            rep.links_done = i + 2;
            continue;
        }
        let c = ws.continuation(
            |s| {
                let mut bs = base;
                bs.eps_roll = ra + s * (rb - ra);
                Params::blend(a, b, s).ascent(models, scales, &bs)
            },
            cs,
            |s, r, _| log(name, s, r),
        )?;
        rep.steps += c.steps;
        rep.newton_iterations += c.newton_iterations;
        rep.last = c.last;
        rep.reached = c.reached;
        if !c.converged {
            return Ok(rep);
        }
        rep.links_done = i + 2;
    }
    rep.converged = true;
    rep.failed_link = "";
    rep.reached = 1.0;
    Ok(rep)
}

/// Roll regularization of the goal problem: none, except for a planar goal (non-rotating
/// Earth, initial orbital plane at the target inclination), where the roll is 0 by symmetry
/// and the planar extremal is a saddle in roll (method notes Sec. 5): a small regularization
/// (0.05) selects it without changing it (at roll 0 the term and its gradient vanish).
pub fn goal_eps_roll(goal: &Params) -> f64 {
    let planar = goal.omega == 0.0
        && goal.initial_state().is_ok_and(|x| {
            let i0 = frames::inclination(&[x[0], x[1], x[2]], &[x[3], x[4], x[5]]);
            libm::fabs(i0 - goal.target.inclination) < 1e-9
        });
    if planar {
        0.05
    } else {
        0.0
    }
}

impl<const CAP: usize> AscentWorkspace<CAP> {
    /// Resamples the current solution onto `m` intervals over the time window
    /// `[t_from, tf]` of the old solution (nondimensional, `0 <= t_from < tf`), by linear
    /// interpolation in time of every component: the warm start of a re-plan from a later
    /// state on the same trajectory (`t_from > 0`) or of a different grid (`t_from = 0`).
    /// The final time of the new nodes is `tf - t_from`; the controls are interpolated too
    /// and become the reference of the local search.
    pub fn resample(&mut self, m: usize, t_from: f64) -> Result<(), Error> {
        let m_old = self.m;
        if m == 0 || m >= CAP || m_old == 0 {
            return Err(Error::Capacity {
                what: "ascent grid intervals",
                needed: m,
                capacity: CAP - 1,
            });
        }
        let tf = self.nodes[m_old][super::I_TF];
        if !(t_from >= 0.0 && t_from < tf) {
            return Err(Error::OutOfRange {
                what: "re-plan time",
                value: t_from,
                min: 0.0,
                max: tf,
            });
        }
        self.prev[1][..=m_old].copy_from_slice(&self.nodes[..=m_old]);
        let old_controls = self.controls;
        let tf_new = tf - t_from;
        for k in 0..=m {
            let t = t_from + tf_new * k as f64 / m as f64;
            let pos = (t / tf * m_old as f64).clamp(0.0, m_old as f64);
            let i = (libm::floor(pos) as usize).min(m_old - 1);
            let w = pos - i as f64;
            self.nodes[k] = self.prev[1][i] * (1.0 - w) + self.prev[1][i + 1] * w;
            self.nodes[k][super::I_TF] = tf_new;
            // Controls live on interval midpoints (k < m) and the final node (k = m).
            let tc = if k < m {
                t_from + tf_new * (k as f64 + 0.5) / m as f64
            } else {
                tf
            };
            let pc = (tc / tf * m_old as f64 - 0.5).clamp(0.0, (m_old - 1) as f64);
            let j = (libm::floor(pc) as usize).min(m_old - 1);
            let wc = pc - j as f64;
            let (ca, cb) = (old_controls[j], old_controls[(j + 1).min(m_old - 1)]);
            let mut c = ca;
            c.alpha = ca.alpha + wc * (cb.alpha - ca.alpha);
            c.roll = ca.roll + wc * super::control::wrap(cb.roll - ca.roll);
            self.controls[k] = if k == m { old_controls[m_old] } else { c };
        }
        self.m = m;
        self.reference[..=m].copy_from_slice(&self.controls[..=m]);
        Ok(())
    }
}

/// What the secant iteration on the final time did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecantReport {
    /// |H(tf)| fell below the tolerance.
    pub converged: bool,
    /// Secant iterations (fixed-final-time solves).
    pub secant_iterations: usize,
    /// Newton iterations over all fixed-final-time solves.
    pub newton_iterations: usize,
    /// |H(tf)| at the end.
    pub h_final: f64,
    /// The last Newton report.
    pub last: BvpReport,
}

impl<const CAP: usize> AscentWorkspace<CAP> {
    /// The dissertation's free-final-time method (Sec. 6.4, Eqs. 6.34-6.35): fixed-final-time
    /// solves with a secant iteration on H(tf) = 0, starting from the final time in the nodes
    /// and `tf * (1 + rel_perturbation)`. (ghv's default instead carries tf as an unknown of
    /// the one Newton system; [`AscentWorkspace::solve`] with `free_final_time`.)
    pub fn solve_secant(
        &mut self,
        ascent: &Ascent<'_>,
        settings: &BvpSettings<NY>,
        rel_perturbation: f64,
        h_tolerance: f64,
        max_secant: usize,
    ) -> Result<SecantReport, Error> {
        let m = self.m;
        let mut a = *ascent;
        a.settings.free_final_time = false;
        let mut rep = SecantReport {
            converged: false,
            secant_iterations: 0,
            newton_iterations: 0,
            h_final: f64::INFINITY,
            last: BvpReport::new(BvpStatus::MaxIterations),
        };
        let set_tf = |nodes: &mut [Node], tf: f64| {
            for n in nodes.iter_mut() {
                n[super::I_TF] = tf;
            }
        };
        let mut tf_prev = self.nodes[m][super::I_TF];
        let mut h_prev = f64::NAN;
        let mut tf = tf_prev;
        for it in 0..max_secant {
            set_tf(&mut self.nodes[..=m], tf);
            a.fixed_tf = tf;
            let r = self.solve(&a, settings)?;
            rep.newton_iterations += r.iterations;
            rep.secant_iterations = it + 1;
            rep.last = r;
            if !r.converged() {
                return Ok(rep);
            }
            let h = self.controls[m].h;
            rep.h_final = libm::fabs(h);
            if rep.h_final < h_tolerance {
                rep.converged = true;
                return Ok(rep);
            }
            let next = if h_prev.is_finite() && h != h_prev {
                tf - (tf - tf_prev) / (h - h_prev) * h
            } else {
                tf * (1.0 + rel_perturbation)
            };
            if !next.is_finite() || next <= 0.0 {
                return Ok(rep);
            }
            tf_prev = tf;
            h_prev = h;
            tf = next;
        }
        Ok(rep)
    }
}

/// Grid of the stored seed solution.
pub const SEED_CHAIN_INTERVALS: usize = 100;

/// How a cold solve started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColdPath {
    /// Continuation from the stored nominal solution ([`super::seed`]).
    StoredSeed,
    /// The whole chain from nothing ([`cold_start`]).
    Chain,
}

/// Loads the stored nominal solution ([`super::seed`]) into the workspace on `m` intervals.
pub fn load_seed<const CAP: usize>(ws: &mut AscentWorkspace<CAP>, m: usize) -> Result<(), Error> {
    let ms = super::seed::SEED_INTERVALS;
    if ms >= CAP {
        return Err(Error::Capacity {
            what: "ascent grid intervals",
            needed: ms,
            capacity: CAP - 1,
        });
    }
    for k in 0..=ms {
        ws.nodes[k] = Node::from_column_slice(&super::seed::SEED_NODES[k]);
        let [alpha, roll] = super::seed::SEED_CONTROLS[k];
        ws.controls[k] = ControlSolution {
            alpha,
            roll,
            ..ControlSolution::default()
        };
    }
    ws.m = ms;
    ws.reference[..=ms].copy_from_slice(&ws.controls[..=ms]);
    if m != ms {
        ws.resample(m, 0.0)?;
    }
    Ok(())
}

/// Solves `goal` with no previous solution: first by continuation from the stored nominal
/// solution (fast: one link), and if that does not converge by the whole chain of
/// [`cold_start`] on `m` intervals (the stored solution is what that chain produces for the
/// nominal case; a test regenerates it). Returns the report and the path that succeeded (or
/// was tried last); `ws.m` is the grid solved.
///
/// The paths from the stored solution run on `m` intervals and, if neither converges but one
/// stalled near the end of a link ([`REFINE_REACHED`]), again on grids twice as fine up to
/// `m_max`; then the chain runs on `m`. Why: near the highest targets the optimal roll swings
/// fast in the last seconds (the roll is undefined where Pv lies along Vr), and on a coarse
/// grid the discrete family folds short of the target (90,000 ft to 200,000 ft at 16,000 ft/s:
/// M = 100 stalls near 199,600 ft, M = 200 converges). A stalled coarse solution resampled to
/// the fine grid is no good start there (tried), so each rung starts from the stored solution.
#[allow(clippy::too_many_arguments)]
pub fn solve_cold<const CAP: usize, L>(
    ws: &mut AscentWorkspace<CAP>,
    models: Models<'_>,
    scales: crate::units::Scales,
    base: &OcpSettings,
    goal: &Params,
    m: usize,
    m_max: usize,
    cs: &ContinuationSettings,
    mut log: L,
) -> Result<(ColdStartReport, ColdPath), Error>
where
    L: FnMut(&'static str, f64, &BvpReport),
{
    let from = super::seed::seed_params();
    let eps_roll = goal_eps_roll(goal);
    let mut iterations = 0;
    // First all parameters at once, then one group at a time (target speed, initial state,
    // target altitude, target plane and flight path, Earth rotation, alpha bounds): a path
    // that moves one thing at a time avoids folds that the straight blend meets (e.g. a high,
    // fast target from a higher start).
    // The grid ladder m, 2m, 4m, ... <= m_max (the grid doubles: a few rungs at most).
    let mut grid = m.max(1);
    let mut near = true; // a path of the last rung stalled near its end
    while near && grid <= m_max.max(m) && grid < CAP {
        near = false;
        for staged in [false, true] {
            load_seed(ws, grid)?;
            let mut cur = from;
            let mut ok = true;
            let mut last = BvpReport::new(BvpStatus::Converged);
            let mut steps = 0;
            let groups = if staged { 6 } else { 1 };
            let link = if staged {
                "staged from stored seed"
            } else {
                "from stored seed"
            };
            for g in 0..groups {
                let next = if staged {
                    advance_group(&cur, goal, g)
                } else {
                    *goal
                };
                if next == cur {
                    continue;
                }
                let (r0, r1) = (
                    eps_roll_at(&cur, &from, goal, eps_roll),
                    eps_roll_at(&next, &from, goal, eps_roll),
                );
                let c = ws.continuation(
                    |s| {
                        let mut b = *base;
                        b.eps_roll = r0 + s * (r1 - r0);
                        Params::blend(&cur, &next, s).ascent(models, scales, &b)
                    },
                    cs,
                    |s, r, _| log(link, s, r),
                )?;
                iterations += c.newton_iterations;
                steps += c.steps;
                last = c.last;
                if !c.converged {
                    near |= c.reached >= REFINE_REACHED;
                    ok = false;
                    break;
                }
                cur = next;
            }
            if ok {
                // Always end on a Newton solve of the goal itself (also when the goal is the stored
                // case): the report then certifies the returned nodes.
                let mut b = *base;
                b.eps_roll = eps_roll;
                let r = ws.solve(&goal.ascent(models, scales, &b)?, &cs.newton)?;
                iterations += r.iterations;
                last = r;
                ok = r.converged();
            }
            if ok {
                return Ok((
                    ColdStartReport {
                        converged: true,
                        failed_link: "",
                        links_done: COLD_START_LINKS.len(),
                        reached: 1.0,
                        steps,
                        newton_iterations: iterations,
                        last,
                    },
                    ColdPath::StoredSeed,
                ));
            }
        }
        grid *= 2;
    }
    let mut r = cold_start(ws, models, scales, base, goal, m, cs, log)?;
    r.newton_iterations += iterations;
    Ok((r, ColdPath::Chain))
}

/// [`solve_cold`] tries a finer grid only when a path stalled this close to the end of its
/// link (a fold just short of the target); a stall far from it (an unreachable target) is
/// not a matter of the grid.
pub const REFINE_REACHED: f64 = 0.9;

/// `cur` with parameter group `g` of the staged path taken from `goal`.
fn advance_group(cur: &Params, goal: &Params, g: usize) -> Params {
    let mut n = *cur;
    match g {
        0 => n.target.speed = goal.target.speed,
        1 => {
            n.altitude = goal.altitude;
            n.speed = goal.speed;
            n.flight_path = goal.flight_path;
            n.heading = goal.heading;
            n.latitude = goal.latitude;
            n.longitude = goal.longitude;
            n.mass = goal.mass;
        }
        2 => n.target.radius = goal.target.radius,
        3 => {
            n.target.inclination = goal.target.inclination;
            n.target.flight_path = goal.target.flight_path;
        }
        4 => n.omega = goal.omega,
        _ => {
            n.alpha_min = goal.alpha_min;
            n.alpha_max = goal.alpha_max;
            n.eps_alpha = goal.eps_alpha;
        }
    }
    n
}

/// The roll regularization along a path from the seed to the goal: the goal's, reached with
/// the last parameter that makes the problem planar (the Earth rotation), else 0.
fn eps_roll_at(p: &Params, from: &Params, goal: &Params, eps_goal: f64) -> f64 {
    if eps_goal == 0.0 || from.omega == goal.omega {
        return if p == goal { eps_goal } else { 0.0 };
    }
    eps_goal * ((p.omega - from.omega) / (goal.omega - from.omega)).clamp(0.0, 1.0)
}
