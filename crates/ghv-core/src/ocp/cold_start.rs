//! The cold start: a chain of continuations from nothing but the goal's parameters, each link
//! one [`AscentWorkspace::continuation`] on a linear blend of [`Params`]. It replaces the
//! dissertation's density homotopy from a vacuum solution, Eq. (6.38).

use super::continuation::{ContinuationSettings, ContinuationStatus};
use super::control::ControlSolution;
use super::guess::{fit_costates, fly_constant_control};
use super::params::{goal_eps_roll, Params};
use super::problem::default_bvp_settings;
use super::workspace::AscentWorkspace;
use super::{Ascent, OcpSettings, Target};
use crate::bvp::{BvpReport, BvpStatus};
use crate::dynamics::{Control, Models};
use crate::Error;

/// The links of the cold-start chain, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColdStartLink {
    /// The planar, non-rotating, regularized seed: a Newton solve of a constant-alpha flight.
    Seed,
    /// The target moved from the seed flight's end point to the goal's.
    Target,
    /// The alpha regularization removed (the roll's kept small).
    Regularization,
    /// Earth rotation turned on.
    EarthRotation,
    /// The initial state moved to the goal's.
    InitialState,
    /// The roll regularization removed (or set to the goal's).
    RollRegularization,
    /// The alpha bounds narrowed to the goal's.
    AlphaBounds,
}

impl ColdStartLink {
    /// Every link, in the chain's order.
    pub const ALL: [ColdStartLink; 7] = [
        ColdStartLink::Seed,
        ColdStartLink::Target,
        ColdStartLink::Regularization,
        ColdStartLink::EarthRotation,
        ColdStartLink::InitialState,
        ColdStartLink::RollRegularization,
        ColdStartLink::AlphaBounds,
    ];

    /// The link's name in logs, telemetry and error messages.
    pub const fn name(self) -> &'static str {
        match self {
            ColdStartLink::Seed => "seed",
            ColdStartLink::Target => "target",
            ColdStartLink::Regularization => "regularization",
            ColdStartLink::EarthRotation => "earth rotation",
            ColdStartLink::InitialState => "initial state",
            ColdStartLink::RollRegularization => "roll regularization",
            ColdStartLink::AlphaBounds => "alpha bounds",
        }
    }
}

impl core::fmt::Display for ColdStartLink {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.pad(self.name())
    }
}

/// A stage of a cold solve, as its log reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColdStage {
    /// Continuation from a stored atlas entry (its index) to the goal, all parameters at once.
    FromAtlas(usize),
    /// Continuation from the stored solution to the goal, all parameters at once.
    FromStoredSeed,
    /// Continuation from the stored solution, one parameter group at a time.
    StagedFromStoredSeed,
    /// A link of the chain from nothing.
    Chain(ColdStartLink),
}

impl ColdStage {
    /// The stage's name in logs.
    pub const fn name(self) -> &'static str {
        match self {
            ColdStage::FromAtlas(_) => "from atlas entry",
            ColdStage::FromStoredSeed => "from stored seed",
            ColdStage::StagedFromStoredSeed => "staged from stored seed",
            ColdStage::Chain(link) => link.name(),
        }
    }
}

impl core::fmt::Display for ColdStage {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.pad(self.name())
    }
}

/// A log that records nothing (the log type of [`ColdProblem::new`]).
pub type NoLog = fn(ColdStage, f64, &BvpReport);

fn no_log(_: ColdStage, _: f64, _: &BvpReport) {}

/// Everything a cold solve ([`cold_start`], [`super::solve_cold`]) needs besides the workspace:
/// the models, the scales, the base settings, the goal, the grid (and the finest grid a cold
/// solve may refine to), the cold-start settings and a log of every Newton solve.
#[derive(Clone, Copy)]
pub struct ColdProblem<'a, L> {
    /// The planning models.
    pub models: Models<'a>,
    /// The nondimensional scales.
    pub scales: crate::units::Scales,
    /// Base settings of every ascent problem (the alpha bounds and regularization come from
    /// the parameters).
    pub base: OcpSettings,
    /// The scenario to solve.
    pub goal: Params,
    /// Grid intervals M.
    pub m: usize,
    /// The finest grid the stored-seed paths may refine to (unused by [`cold_start`]).
    pub m_max: usize,
    /// Seed, regularization, step control and total budget.
    pub settings: ColdStartSettings,
    /// Called after every Newton solve with the stage, the homotopy parameter and the report.
    pub log: L,
}

impl<'a> ColdProblem<'a, NoLog> {
    /// `goal` on `m` intervals with the models' base settings, refinement up to `2 m`, the
    /// default cold-start settings and no log.
    pub fn new(models: Models<'a>, scales: crate::units::Scales, goal: Params, m: usize) -> Self {
        Self {
            models,
            scales,
            base: OcpSettings::for_models(&models),
            goal,
            m,
            m_max: 2 * m,
            settings: ColdStartSettings::default(),
            log: no_log,
        }
    }
}

impl<'a, L> ColdProblem<'a, L>
where
    L: FnMut(ColdStage, f64, &BvpReport),
{
    /// The same problem with another log.
    pub fn with_log<L2>(self, log: L2) -> ColdProblem<'a, L2>
    where
        L2: FnMut(ColdStage, f64, &BvpReport),
    {
        ColdProblem {
            models: self.models,
            scales: self.scales,
            base: self.base,
            goal: self.goal,
            m: self.m,
            m_max: self.m_max,
            settings: self.settings,
            log,
        }
    }

    /// The same problem logging through this one's log (for a sub-solve).
    pub fn reborrow(&mut self) -> ColdProblem<'a, &mut L> {
        ColdProblem {
            models: self.models,
            scales: self.scales,
            base: self.base,
            goal: self.goal,
            m: self.m,
            m_max: self.m_max,
            settings: self.settings,
            log: &mut self.log,
        }
    }
}

/// How a cold start ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColdStartStatus {
    /// The goal problem converged.
    Converged,
    /// This link did not reach its end (the report's `reached` says how far; `None` for the
    /// seed solve, which is no continuation).
    Failed(ColdStartLink, Option<ContinuationStatus>),
}

/// What a cold start reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColdStartReport {
    /// How it ended.
    pub status: ColdStartStatus,
    /// Links completed (of [`ColdStartLink::ALL`]).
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

impl ColdStartReport {
    /// The goal problem converged.
    pub fn converged(&self) -> bool {
        self.status == ColdStartStatus::Converged
    }

    /// The link that failed (`None` when converged).
    pub fn failed_link(&self) -> Option<ColdStartLink> {
        match self.status {
            ColdStartStatus::Converged => None,
            ColdStartStatus::Failed(link, _) => Some(link),
        }
    }
}

/// Settings of a cold solve: the seed of the chain, its regularization, the step control of
/// every link and when the stored-seed paths try a finer grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColdStartSettings {
    /// Initial altitude of the planar seed (ft): from here the constant-alpha seed flight
    /// climbs; from 85,000 ft it ends descending and the target continuation from it fails at
    /// any step size tried (down to 1e-4).
    pub seed_altitude_ft: f64,
    /// Angle of attack of the seed flight (rad).
    pub seed_alpha: f64,
    /// Duration of the seed flight (s).
    pub seed_duration_s: f64,
    /// Alpha regularization weight of the seed (removed by the regularization link).
    pub seed_eps_alpha: f64,
    /// Roll regularization weight of the seed (lowered to `hold_eps_roll` by the
    /// regularization link).
    pub seed_eps_roll: f64,
    /// Roll regularization held through the Earth-rotation and initial-state links: the
    /// planar extremal is a saddle in roll.
    pub hold_eps_roll: f64,
    /// The stored-seed paths of [`super::solve_cold`] try a finer grid only when a path
    /// stalled at least this close to the end of its link (a fold just short of the target);
    /// a stall far from it (an unreachable target) is not a matter of the grid.
    pub refine_reached: f64,
    /// Cap on Newton iterations over the whole cold solve (every stored-seed path, grid rung
    /// and chain link of [`super::solve_cold`], or the chain of [`cold_start`]): each
    /// continuation gets at most what is left ([`ContinuationSettings::max_newton_iterations`]),
    /// so a hopeless solve stops with [`ContinuationStatus::IterationBudget`]. The default,
    /// 5,000, leaves the stored seed's paths and the chain 3,400 after eight failed atlas tries
    /// (as 4,000 did after three) and is about twice the most any envelope scenario that
    /// converged took (2,779, issue 11); each iteration costs ~3-20 ms at M = 100, so the cap
    /// is ~15 s to 1.5 min of work.
    pub max_newton_iterations: usize,
    /// Atlas entries a cold solve tries, nearest first, before the stored seed's paths
    /// (at most [`super::MAX_ATLAS_TRIES`]; 0: the atlas is not used). The default, 8: which
    /// entry reaches a scenario is poorly predicted by the distance, and the stored seed, far
    /// from most of the envelope, can lead to a worse extremal (issue 11, README: envelope
    /// draw 22 ends 3,527 lb lighter from it than from its fourth nearest entry).
    pub atlas_tries: usize,
    /// Cap on Newton iterations of each atlas try (within the whole budget).
    pub atlas_newton_iterations: usize,
    /// Step halvings per Newton iteration of an atlas try's continuation steps (the stored
    /// seed's paths and the chain keep `continuation.newton.max_halvings`). A step whose
    /// Newton iterates need a shorter line-search step than 2^-2 is rejected (halved) at once:
    /// a failing continuation step used to spend 3 iterations and ~27 residual sweeps; over the
    /// envelope test's 40 draws the cold solves take 38 % less time (README, session 15).
    pub atlas_max_halvings: usize,
    /// [`ContinuationSettings::path_tol_residual`] of an atlas try's continuation (the stored
    /// seed's paths and the chain keep `continuation`'s): its intermediate steps stop at
    /// `max |E| <= 1e-4`, one Newton iteration short of the end's tolerance. Over the envelope
    /// test's 40 draws: Newton iterations median 71 -> 61, sum 15,051 -> 13,830, every final
    /// weight the same (README, session 16). With it on every path three slow tests' chain
    /// paths failed (its step control reads the iteration counts), so the others keep exact
    /// steps.
    pub atlas_path_tol_residual: f64,
    /// [`ContinuationSettings::predictor_fraction`] of an atlas try's continuation (the stored
    /// seed's paths and the chain keep `continuation`'s). Over four seeds of 40 envelope draws:
    /// Newton iterations median 61 -> 55, 65 -> 56, 65 -> 60, 110 -> 82, sums 13,830 ->
    /// 13,164, 8,162 -> 6,514, 10,687 <- 9,223 (seed 99: two draws' first tries no longer
    /// converge), 17,805 -> 16,423; the same final weights but one (README, session 16).
    pub atlas_predictor_fraction: f64,
    /// [`ContinuationSettings::end_tol_residual`] of an atlas try (0, the default: the end as
    /// exact as `continuation`'s Newton tolerance). For a cold solve whose solution only
    /// starts another Newton solve: the planner's first stage on the smoothed models sets
    /// `1e-4`, its exact polish converging from there in the same 3-4 iterations (saving ~2
    /// a solve: the envelope test's 40 draws' iterations sum 10,056 -> 9,951, the same
    /// weights; README, session 17).
    pub atlas_end_tol_residual: f64,
    /// [`ContinuationSettings::min_step`] of an atlas try (the stored seed's paths and the
    /// chain keep `continuation`'s, 1e-4): a try that folds short of the goal gives up
    /// sooner. With [`ColdStartSettings::atlas_local_fallback`] off: over seven seeds of 40
    /// envelope draws Newton iterations fall 3-11 % per seed, seed 2011's draw 7 converges
    /// within the planner's 600-iteration budget, and every final weight is the same but one,
    /// which returns to its value before the budget (README, session 19). The smallest step an
    /// envelope draw's successful first-stage try accepted was 8.6e-4, most above 2e-3.
    pub atlas_min_step: f64,
    /// [`ContinuationSettings::local_fallback`] of an atlas try (false; the stored seed's paths
    /// and the chain keep `continuation`'s): a try whose step fell below its minimum stops
    /// instead of following the current maximum of H from its last good step (which near a
    /// fold repeats the same failed solves).
    pub atlas_local_fallback: bool,
    /// An atlas try whose straight path stalls at least this far along (0.98; above 1: never)
    /// finishes from its last solution one parameter group at a time (as the stored seed's
    /// staged path), once per cold solve, within the try's cap: near the goal the straight
    /// path's steps can fail where each group's own short path converges in a few iterations
    /// (envelope seed 23's draw 31: entry 55 stalls at s = 0.994, then its six groups take one
    /// iteration a step; the draw failed within the budget before, 1 of 480).
    pub atlas_staged_reached: f64,
    /// Step control of every link.
    pub continuation: ContinuationSettings,
}

impl Default for ColdStartSettings {
    fn default() -> Self {
        Self {
            seed_altitude_ft: 76_000.0,
            seed_alpha: 4.0 * (core::f64::consts::PI / 180.0),
            seed_duration_s: 20.0,
            seed_eps_alpha: 30.0,
            seed_eps_roll: 30.0,
            hold_eps_roll: 0.05,
            refine_reached: 0.9,
            max_newton_iterations: 5_000,
            atlas_tries: 8,
            atlas_newton_iterations: 200,
            atlas_max_halvings: 2,
            atlas_path_tol_residual: 1e-4,
            atlas_predictor_fraction: 0.6,
            atlas_end_tol_residual: 0.0,
            atlas_min_step: 1e-3,
            atlas_local_fallback: false,
            atlas_staged_reached: 0.98,
            continuation: ContinuationSettings::default(),
        }
    }
}

impl ColdStartSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), Error> {
        Error::in_range(
            "cold start seed_altitude_ft",
            self.seed_altitude_ft,
            0.0,
            1e6,
        )?;
        Error::finite("cold start seed_alpha", self.seed_alpha)?;
        Error::in_range(
            "cold start seed_duration_s",
            self.seed_duration_s,
            1e-3,
            1e4,
        )?;
        Error::in_range("cold start seed_eps_alpha", self.seed_eps_alpha, 0.0, 1e6)?;
        Error::in_range("cold start seed_eps_roll", self.seed_eps_roll, 0.0, 1e6)?;
        Error::in_range("cold start hold_eps_roll", self.hold_eps_roll, 0.0, 1e6)?;
        Error::in_range("cold start refine_reached", self.refine_reached, 0.0, 1.0)?;
        if self.max_newton_iterations == 0 {
            return Err(Error::Invalid {
                what: "cold start max_newton_iterations must be at least 1",
            });
        }
        Error::in_range(
            "cold start atlas_path_tol_residual",
            self.atlas_path_tol_residual,
            0.0,
            1.0,
        )?;
        Error::in_range(
            "cold start atlas_predictor_fraction",
            self.atlas_predictor_fraction,
            0.0,
            1.0,
        )?;
        Error::in_range(
            "cold start atlas_end_tol_residual",
            self.atlas_end_tol_residual,
            0.0,
            1.0,
        )?;
        Error::in_range(
            "cold start atlas_staged_reached",
            self.atlas_staged_reached,
            0.0,
            f64::INFINITY,
        )?;
        // An atlas try's steps start at the continuation's first step.
        Error::in_range(
            "cold start atlas_min_step",
            self.atlas_min_step,
            f64::MIN_POSITIVE,
            self.continuation.first_step,
        )?;
        if self.atlas_tries > super::MAX_ATLAS_TRIES || self.atlas_newton_iterations == 0 {
            return Err(Error::Invalid {
                what: "cold start atlas_tries must be at most MAX_ATLAS_TRIES (8) and atlas_newton_iterations at least 1",
            });
        }
        self.continuation.validate()
    }
}

/// Fills the workspace with the regularized solution of a short constant-alpha flight from the
/// initial state of `a` (its end point as the target): the flight, costates from backward
/// sweeps with nu fitted by least squares ([`super::guess`]), and a Newton solve with the
/// regularization -(eps/2)(alpha - alpha_ref)^2 at alpha_ref = the flown alpha, which makes that
/// flight nearly optimal for its own end point. Returns the flown target.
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

/// Solves `goal` from nothing but its parameters, by the chain of [`ColdStartLink::ALL`]
/// (in place of the density homotopy of Eq. (6.38)): a planar, non-rotating, regularized seed
/// from a constant-alpha flight ([`ColdStartSettings`]: 20 s at 4 deg from 76,000 ft); the
/// target moved from that flight's end point to the goal's; the regularization removed (roll
/// kept at `hold_eps_roll`: the planar extremal is a saddle in roll); Earth rotation turned on
/// (it picks the roll branch); the initial state moved to the goal's; the roll regularization
/// removed; the alpha bounds narrowed to the goal's. Each link is the same mechanism:
/// [`AscentWorkspace::continuation`] on a linear blend of [`Params`].
pub fn cold_start<const CAP: usize, L>(
    ws: &mut AscentWorkspace<CAP>,
    pb: ColdProblem<'_, L>,
) -> Result<ColdStartReport, Error>
where
    L: FnMut(ColdStage, f64, &BvpReport),
{
    let ColdProblem {
        models,
        scales,
        base,
        goal,
        m,
        settings,
        mut log,
        ..
    } = pb;
    let (goal, settings, base) = (&goal, &settings, &base);
    settings.validate()?;
    let cs = &settings.continuation;
    let mut rep = ColdStartReport {
        status: ColdStartStatus::Failed(ColdStartLink::Seed, None),
        links_done: 0,
        reached: 0.0,
        steps: 0,
        newton_iterations: 0,
        last: BvpReport::new(BvpStatus::MaxIterations),
    };
    let (eps_a, eps_r) = (settings.seed_eps_alpha, settings.seed_eps_roll);
    let mut p = *goal;
    p.altitude = settings.seed_altitude_ft / crate::units::R0_FT;
    p.omega = 0.0;
    p.eps_alpha = eps_a;
    (p.alpha_min, p.alpha_max) = models.aero.alpha_range();
    let eps_roll_hold = settings.hold_eps_roll;
    let mut base = *base;
    base.eps_roll = eps_r;
    let a0 = p.ascent(models, scales, &base)?;
    let (flown, seed) = seed_flight(
        ws,
        &a0,
        m,
        settings.seed_alpha,
        scales.time(settings.seed_duration_s),
    )?;
    rep.newton_iterations += seed.iterations;
    rep.last = seed;
    log(ColdStage::Chain(ColdStartLink::Seed), 1.0, &seed);
    if !seed.converged() {
        return Ok(rep);
    }
    rep.links_done = 1;
    // Each link: (link, from, to, eps_roll from, eps_roll to).
    let mut from = p;
    from.target = flown;
    let mut links: [(ColdStartLink, Params, Params, f64, f64); 6] =
        [(ColdStartLink::Target, from, p, eps_r, eps_r); 6];
    let mut q = p;
    q.eps_alpha = 0.0;
    links[1] = (ColdStartLink::Regularization, p, q, eps_r, eps_roll_hold);
    let mut r = q;
    r.omega = goal.omega;
    links[2] = (
        ColdStartLink::EarthRotation,
        q,
        r,
        eps_roll_hold,
        eps_roll_hold,
    );
    let mut t = *goal;
    t.eps_alpha = 0.0;
    t.alpha_min = r.alpha_min;
    t.alpha_max = r.alpha_max;
    links[3] = (
        ColdStartLink::InitialState,
        r,
        t,
        eps_roll_hold,
        eps_roll_hold,
    );
    links[4] = (
        ColdStartLink::RollRegularization,
        t,
        t,
        eps_roll_hold,
        goal_eps_roll(goal),
    );
    let mut g = *goal;
    g.eps_alpha = 0.0;
    links[5] = (
        ColdStartLink::AlphaBounds,
        t,
        g,
        goal_eps_roll(goal),
        goal_eps_roll(goal),
    );
    for (i, &(link, a, b, ra, rb)) in links.iter().enumerate() {
        if a == b && ra == rb {
            rep.links_done = i + 2;
            continue;
        }
        let left = settings
            .max_newton_iterations
            .saturating_sub(rep.newton_iterations);
        if left == 0 {
            rep.status = ColdStartStatus::Failed(link, Some(ContinuationStatus::IterationBudget));
            rep.reached = 0.0;
            return Ok(rep);
        }
        let cs = ContinuationSettings {
            max_newton_iterations: cs.max_newton_iterations.min(left),
            ..*cs
        };
        let c = ws.continuation(
            |s| {
                let mut bs = base;
                bs.eps_roll = ra + s * (rb - ra);
                Params::blend(&a, &b, s).ascent(models, scales, &bs)
            },
            &cs,
            |s, r, _| log(ColdStage::Chain(link), s, r),
        )?;
        rep.steps += c.steps;
        rep.newton_iterations += c.newton_iterations;
        rep.last = c.last;
        rep.reached = c.reached;
        if !c.converged() {
            rep.status = ColdStartStatus::Failed(link, Some(c.status));
            return Ok(rep);
        }
        rep.links_done = i + 2;
    }
    rep.status = ColdStartStatus::Converged;
    rep.reached = 1.0;
    Ok(rep)
}
