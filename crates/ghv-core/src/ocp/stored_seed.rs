//! Cold solves from the stored nominal solution ([`super::seed`]): continuation from it to the
//! goal, with the whole chain of [`cold_start`] as the fallback.

use super::atlas::{
    continue_from_entry, nearest_entries, AtlasAttempt, AtlasEntry, AtlasMap, ATLAS,
    ATLAS_WEIGHT_LB,
};
use super::cold_start::{
    cold_start, ColdProblem, ColdStage, ColdStartLink, ColdStartReport, ColdStartSettings,
    ColdStartStatus,
};
use super::continuation::{ContinuationSettings, ContinuationStatus};
use super::control::{wrap, ControlSolution};
use super::params::{goal_eps_roll, Params};
use super::seed::{seed_params, SEED_CONTROLS, SEED_INTERVALS, SEED_NODES};
use super::workspace::AscentWorkspace;
use crate::bvp::{BvpReport, BvpStatus};
use crate::dynamics::Models;
use crate::wind::{Wind, WindSample};
use crate::Error;

/// Most atlas entries a cold solve tries ([`ColdStartSettings::atlas_tries`] is capped here).
pub const MAX_ATLAS_TRIES: usize = 8;

/// Grid of the stored seed solution.
pub const SEED_CHAIN_INTERVALS: usize = 100;

/// How a cold solve started.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColdPath {
    /// Continuation from the stored nominal solution ([`super::seed`]).
    StoredSeed,
    /// The whole chain from nothing ([`cold_start`]).
    Chain,
    /// Continuation from this entry of the atlas ([`super::atlas`]).
    Atlas(usize),
    /// Continuation from this entry, finished one parameter group at a time where the straight
    /// path stalled near the goal ([`ColdStartSettings::atlas_staged_reached`]).
    AtlasStaged(usize),
}

/// Loads the stored nominal solution ([`super::seed`]) into the workspace on `m` intervals.
pub fn load_seed<const CAP: usize>(ws: &mut AscentWorkspace<CAP>, m: usize) -> Result<(), Error> {
    let controls: [ControlSolution; SEED_INTERVALS + 1] = core::array::from_fn(|k| {
        let [alpha, roll] = SEED_CONTROLS[k];
        ControlSolution {
            alpha,
            roll,
            ..ControlSolution::default()
        }
    });
    ws.load(&SEED_NODES[..], Some(&controls), m)
}

/// An exact symmetry of the ascent problem that a cold solve used: the goal was solved as
/// the image `T goal` with `T = Mz^mirrored Rz(rotation)` and the solution mapped back by
/// `T^-1` (see [`solve_cold`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ColdSymmetry {
    /// Rotation about the polar axis from the goal to the solved problem (rad): the stored
    /// seed's longitude minus the goal's.
    pub rotation: f64,
    /// The hemisphere mirror z -> -z was applied (latitude -phi, heading pi - psi).
    pub mirrored: bool,
}

impl ColdSymmetry {
    /// No map: the goal was solved as it is.
    pub fn is_identity(&self) -> bool {
        self.rotation == 0.0 && !self.mirrored
    }

    /// The goal's image: the initial longitude moved by `rotation` (onto the stored seed's), and, mirrored, latitude
    /// and heading reflected. Every other parameter is invariant (scalars, and the terminal
    /// conditions: radius, speed, flight path and inclination, cos i = h_z / |h|, which the
    /// reflection keeps since M(r x v) = -(Mr x Mv) flips h's x, y and keeps its z).
    pub fn apply(&self, goal: &Params) -> Params {
        let mut p = *goal;
        if self.rotation != 0.0 {
            // The rotation's end, exactly: the stored seed's longitude (goal + rotation would
            // miss it by rounding, and the seed path would then run a continuation for that).
            p.longitude = seed_params().longitude;
        }
        if self.mirrored {
            p.latitude = -goal.latitude;
            p.heading = core::f64::consts::PI - goal.heading;
        }
        p
    }

    /// Maps the workspace's solution of the image problem back to the goal's frame: `T^-1`
    /// on r, V, Pr and Pv (orthogonal, so covectors map as vectors), the roll negated under
    /// the mirror (the reflection flips the side axis of the wind frame); m, Pm, tf and the
    /// multipliers are invariant.
    pub fn map_back<const CAP: usize>(&self, ws: &mut AscentWorkspace<CAP>) {
        if self.is_identity() {
            return;
        }
        let (s, c) = (libm::sin(-self.rotation), libm::cos(-self.rotation));
        let zs = if self.mirrored { -1.0 } else { 1.0 };
        let m = ws.m;
        for n in ws.nodes[..=m].iter_mut() {
            for i in [0, 3, 7, 10] {
                let (x, y, z) = (n[i], n[i + 1], zs * n[i + 2]);
                n[i] = c * x - s * y;
                n[i + 1] = s * x + c * y;
                n[i + 2] = z;
            }
        }
        if self.mirrored {
            for u in ws.controls[..=m]
                .iter_mut()
                .chain(ws.reference[..=m].iter_mut())
            {
                u.roll = -u.roll;
            }
        }
    }
}

/// A wind seen from the mirrored problem: the north component (and its derivative) negated,
/// which is what the reflection z -> -z does to the local north axis (east is kept).
struct NorthFlipped<'a>(&'a dyn Wind);

impl Wind for NorthFlipped<'_> {
    fn sample(&self, altitude_ft: f64) -> Result<WindSample, Error> {
        let w = self.0.sample(altitude_ft)?;
        Ok(WindSample {
            north_ft_s: -w.north_ft_s,
            north_dh: -w.north_dh,
            north_dh2: -w.north_dh2,
            ..w
        })
    }
}

/// The exact symmetries that map `goal` closest to the stored seed: the rotation about the
/// polar axis onto the seed's longitude, always; and the hemisphere mirror when it brings
/// (latitude, heading) closer to the seed's (sum of the absolute differences, radians): a
/// southern launch heading south-east mirrors onto a northern one heading north-east, one
/// heading north-east stays (its mirror would head south-east).
pub fn cold_symmetry(goal: &Params) -> ColdSymmetry {
    let seed = seed_params();
    let near = |lat: f64, heading: f64| {
        libm::fabs(lat - seed.latitude) + libm::fabs(wrap(heading - seed.heading))
    };
    let mirrored = goal.latitude < 0.0
        && near(-goal.latitude, core::f64::consts::PI - goal.heading)
            < near(goal.latitude, goal.heading);
    // A longitude that differs from the seed's by rounding only (degrees converted another
    // way) is solved as it is: nothing to gain, and the nominal case stays bit-identical.
    let rotation = seed.longitude - goal.longitude;
    ColdSymmetry {
        rotation: if libm::fabs(rotation) < 1e-12 {
            0.0
        } else {
            rotation
        },
        mirrored,
    }
}

/// Solves `goal` with no previous solution, through the problem's exact symmetries
/// ([`cold_symmetry`]): the image `T goal` is solved by [`solve_cold_image`]'s paths and the
/// solution mapped back ([`ColdSymmetry::map_back`]), also the report's figures (iterations,
/// steps, the last Newton report) are the image solve's.
///
/// Exact on a spherical Earth (gravity, atmosphere, aerodynamics and engine see only
/// altitude and the air-relative velocity; the terminal conditions are radius, speed, flight
/// path and inclination):
/// - longitude: a rotation Rz about the polar axis commutes with omega x (.), and the winds,
///   east/north functions of altitude, rotate along;
/// - the hemisphere mirror Mz (z -> -z, det -1): Mz(w x v) = -(Mz w) x (Mz v) and Mz w = -w
///   for w on the polar axis, so Mz(w x v) = w x (Mz v): the mirrored problem has the same
///   Earth rotation; it is exact with the winds' north component negated (done here), and
///   the roll changes sign.
///
/// A reflection through a plane containing the polar axis (or a half-turn about an
/// equatorial axis) reverses omega, so it maps onto a problem on an Earth spinning the other
/// way: not a symmetry of a rotating-Earth problem, not used.
pub fn solve_cold<const CAP: usize, L>(
    ws: &mut AscentWorkspace<CAP>,
    mut pb: ColdProblem<'_, L>,
) -> Result<(ColdStartReport, ColdPath, ColdSymmetry), Error>
where
    L: FnMut(ColdStage, f64, &BvpReport),
{
    pb.settings.validate()?;
    let atlas_its = match solve_from_atlas(ws, &mut pb, ATLAS)? {
        Ok(done) => return Ok(done),
        Err(its) => its,
    };
    let mut pb = pb;
    pb.settings.max_newton_iterations = pb.settings.max_newton_iterations.saturating_sub(atlas_its);
    let sym = cold_symmetry(&pb.goal);
    let (mut r, path) = if pb.settings.max_newton_iterations == 0 {
        (budget_spent(0), ColdPath::Chain)
    } else if sym.is_identity() {
        solve_cold_image(ws, pb.reborrow())?
    } else {
        let flipped = NorthFlipped(pb.models.wind);
        let mut image = pb.reborrow();
        if sym.mirrored {
            image.models = Models {
                wind: &flipped,
                ..image.models
            };
        }
        image.goal = sym.apply(&image.goal);
        let out = solve_cold_image(ws, image)?;
        sym.map_back(ws);
        out
    };
    r.newton_iterations += atlas_its;
    Ok((r, path, sym))
}

/// The atlas part of [`solve_cold`]: the goal mapped into the atlas frame ([`AtlasMap`]),
/// continued from the nearest entries that are nearer than the stored seed (at most
/// [`ColdStartSettings::atlas_tries`], each within
/// [`ColdStartSettings::atlas_newton_iterations`] and the whole budget; all on `pb.m`
/// intervals first, then the finer grids; the first that stalls near the goal finishes one
/// parameter group at a time, [`ColdStartSettings::atlas_staged_reached`]); the solution
/// mapped back. `Err(iterations)` when none converged (or the atlas does not apply: 0).
#[allow(clippy::type_complexity)]
fn solve_from_atlas<const CAP: usize, L>(
    ws: &mut AscentWorkspace<CAP>,
    pb: &mut ColdProblem<'_, L>,
    atlas: &[AtlasEntry<'_>],
) -> Result<Result<(ColdStartReport, ColdPath, ColdSymmetry), usize>, Error>
where
    L: FnMut(ColdStage, f64, &BvpReport),
{
    let Some(map) = AtlasMap::of(&pb.goal, pb.scales) else {
        return Ok(Err(0));
    };
    if atlas.is_empty() || pb.settings.atlas_tries == 0 {
        return Ok(Err(0));
    }
    let image_goal = map.apply(&pb.goal);
    let (cand, n) = nearest_entries::<MAX_ATLAS_TRIES>(atlas, &image_goal);
    let flipped = NorthFlipped(pb.models.wind);
    let mut iterations = 0;
    // The entries nearer than the stored seed (which is tried by today's path after them).
    let tries = cand[..n]
        .iter()
        .take(pb.settings.atlas_tries)
        .take_while(|c| c.0.is_some())
        .count();
    // Two passes: every entry on `pb.m` intervals first, then the finer grids for those that
    // stalled near the end (cheapest first: an iteration on twice the grid costs twice, and
    // an entry that folds short of the goal on `pb.m` mostly folds on the finer grid too,
    // where a farther entry reaches the goal on `pb.m`: seed 1140850's draw 14 of the envelope
    // test, whose nearest seven entries fold at s = 0.989-0.997 on both grids).
    // An atlas try's step control (the stored seed's paths and the chain keep the settings').
    let st = &pb.settings;
    let mut atlas_continuation = ContinuationSettings {
        path_tol_residual: st.atlas_path_tol_residual,
        predictor_fraction: st.atlas_predictor_fraction,
        end_tol_residual: st.atlas_end_tol_residual,
        min_step: st.atlas_min_step,
        local_fallback: st.atlas_local_fallback,
        ..st.continuation
    };
    let newton = &mut atlas_continuation.newton;
    newton.max_halvings = newton.max_halvings.min(st.atlas_max_halvings);
    let mut spent = [0usize; MAX_ATLAS_TRIES];
    let mut near = [false; MAX_ATLAS_TRIES];
    let mut staged = false;
    // A try's cap: what the whole budget and its own cap have left.
    let (budget, per_try) = (st.max_newton_iterations, st.atlas_newton_iterations);
    let cap_of = |iterations: usize, spent: usize| {
        budget
            .saturating_sub(iterations)
            .min(per_try.saturating_sub(spent))
    };
    for finer in [false, true] {
        for (j, c) in cand[..tries].iter().enumerate() {
            let Some(k) = c.0 else { break };
            if finer && !(near[j] && 2 * pb.m.max(1) <= pb.m_max) {
                continue;
            }
            let cap = cap_of(iterations, spent[j]);
            if iterations >= budget {
                return Ok(Err(iterations));
            }
            if cap == 0 {
                continue;
            }
            let mut sub = pb.reborrow();
            if map.symmetry.mirrored {
                sub.models = Models {
                    wind: &flipped,
                    ..sub.models
                };
            }
            sub.goal = image_goal;
            sub.scales = crate::units::Scales::new(ATLAS_WEIGHT_LB);
            sub.settings.continuation = atlas_continuation;
            if finer {
                sub.m = 2 * sub.m.max(1);
            } else {
                sub.m_max = sub.m;
            }
            let e = &atlas[k];
            let att = continue_from_entry(
                ws,
                &mut sub,
                Some(e),
                &e.params,
                ColdStage::FromAtlas(k),
                cap,
            )?;
            iterations += att.newton_iterations;
            spent[j] += att.newton_iterations;
            near[j] = !att.converged && att.reached >= sub.settings.refine_reached;
            let mut att = att;
            let mut path = ColdPath::Atlas(k);
            // Once per solve: a try stalled near the goal finishes one group at a time.
            if !att.converged && att.reached >= sub.settings.atlas_staged_reached && !staged {
                staged = true;
                let from = Params::blend(&e.params, &image_goal, att.reached);
                let cap = cap_of(iterations, spent[j]);
                let fin = finish_staged(ws, &mut sub, &from, ColdStage::FromAtlas(k), cap)?;
                iterations += fin.newton_iterations;
                spent[j] += fin.newton_iterations;
                if fin.converged {
                    path = ColdPath::AtlasStaged(k);
                    att = AtlasAttempt {
                        steps: att.steps + fin.steps,
                        ..fin
                    };
                }
            }
            if att.converged {
                map.map_back(ws);
                let r = ColdStartReport {
                    status: ColdStartStatus::Converged,
                    links_done: ColdStartLink::ALL.len(),
                    reached: 1.0,
                    steps: att.steps,
                    newton_iterations: iterations,
                    last: att.last,
                };
                return Ok(Ok((r, path, map.symmetry)));
            }
        }
    }
    Ok(Err(iterations))
}

/// From the solution in the workspace (parameters `from`, in the goal's frame) to `pb.goal`
/// one parameter group at a time (as the stored seed's staged path, [`advance_group`]), then a
/// Newton solve of the goal, within `budget` Newton iterations
/// ([`ColdStartSettings::atlas_staged_reached`]).
fn finish_staged<const CAP: usize, L>(
    ws: &mut AscentWorkspace<CAP>,
    pb: &mut ColdProblem<'_, L>,
    from: &Params,
    stage: ColdStage,
    budget: usize,
) -> Result<AtlasAttempt, Error>
where
    L: FnMut(ColdStage, f64, &BvpReport),
{
    let cs0 = pb.settings.continuation;
    let (models, scales, base, goal) = (pb.models, pb.scales, pb.base, pb.goal);
    let mut att = AtlasAttempt::new();
    let mut cur = *from;
    for g in 0..6 {
        let next = advance_group(&cur, &goal, g);
        if next == cur {
            continue;
        }
        if budget <= att.newton_iterations {
            return Ok(att);
        }
        let c = att.continue_path(
            ws,
            |s| Params::blend(&cur, &next, s).ascent(models, scales, &base),
            &cs0,
            budget,
            |s, r| (pb.log)(stage, s, r),
        )?;
        if !c.converged() {
            return Ok(att);
        }
        cur = next;
    }
    if budget <= att.newton_iterations {
        return Ok(att);
    }
    att.reached = 1.0;
    att.solve_goal(ws, &goal.ascent(models, scales, &base)?, &cs0, budget)?;
    Ok(att)
}

/// The report of a cold solve whose budget ran out before the chain.
fn budget_spent(iterations: usize) -> ColdStartReport {
    ColdStartReport {
        status: ColdStartStatus::Failed(
            ColdStartLink::Seed,
            Some(ContinuationStatus::IterationBudget),
        ),
        links_done: 0,
        reached: 0.0,
        steps: 0,
        newton_iterations: iterations,
        last: BvpReport::new(BvpStatus::MaxIterations),
    }
}

/// Solves `goal` as it is (no symmetry map; [`solve_cold`] is the entry point) with no previous
/// solution: first by continuation from the stored nominal
/// solution (fast: one link), and if that does not converge by the whole chain of
/// [`cold_start`] on `m` intervals (the stored solution is what that chain produces for the
/// nominal case; a test regenerates it). Returns the report and the path that succeeded (or
/// was tried last); `ws.m` is the grid solved.
///
/// The paths from the stored solution run on `m` intervals and, if neither converges but one
/// stalled near the end of a link ([`ColdStartSettings::refine_reached`]), again on grids twice
/// as fine up to `m_max`; then the chain runs on `m`. Why: near the highest targets the optimal
/// roll swings fast in the last seconds (the roll is undefined where Pv lies along Vr), and on a
/// coarse grid the discrete family folds short of the target (90,000 ft to 200,000 ft at
/// 16,000 ft/s: M = 100 stalls near 199,600 ft, M = 200 converges). A stalled coarse solution
/// resampled to the fine grid is no good start there (tried), so each rung starts from the
/// stored solution.
pub fn solve_cold_image<const CAP: usize, L>(
    ws: &mut AscentWorkspace<CAP>,
    mut pb: ColdProblem<'_, L>,
) -> Result<(ColdStartReport, ColdPath), Error>
where
    L: FnMut(ColdStage, f64, &BvpReport),
{
    let ColdProblem {
        models,
        scales,
        base,
        goal,
        m,
        m_max,
        settings,
        ..
    } = pb;
    let (base, goal, settings) = (&base, &goal, &settings);
    let log = &mut pb.log;
    settings.validate()?;
    let cs = &settings.continuation;
    let from = seed_params();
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
            let stage = if staged {
                ColdStage::StagedFromStoredSeed
            } else {
                ColdStage::FromStoredSeed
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
                // The whole solve's budget ([`ColdStartSettings::max_newton_iterations`]).
                let left = settings.max_newton_iterations.saturating_sub(iterations);
                if left == 0 {
                    ok = false;
                    break;
                }
                let cs = ContinuationSettings {
                    max_newton_iterations: cs.max_newton_iterations.min(left),
                    ..*cs
                };
                let c = ws.continuation(
                    |s| {
                        let mut b = *base;
                        b.eps_roll = r0 + s * (r1 - r0);
                        Params::blend(&cur, &next, s).ascent(models, scales, &b)
                    },
                    &cs,
                    |s, r, _| log(stage, s, r),
                )?;
                iterations += c.newton_iterations;
                steps += c.steps;
                last = c.last;
                if !c.converged() {
                    near |= c.reached >= settings.refine_reached;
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
                        status: ColdStartStatus::Converged,
                        links_done: ColdStartLink::ALL.len(),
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
    // The chain gets what the stored-seed paths left of the budget.
    let left = settings.max_newton_iterations.saturating_sub(iterations);
    if left == 0 {
        return Ok((budget_spent(iterations), ColdPath::Chain));
    }
    let chain = ColdStartSettings {
        max_newton_iterations: left,
        ..*settings
    };
    let mut sub = pb.reborrow();
    sub.settings = chain;
    let mut r = cold_start(ws, sub)?;
    r.newton_iterations += iterations;
    Ok((r, ColdPath::Chain))
}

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
