//! A solution's control at any time: the maximizer of H (Eq. (4.4); the optimality condition
//! Eq. (4.8), by the global search of `ghv_core::ocp::optimal_control`) at the states and
//! costates interpolated between the nodes by cubic Hermite polynomials with the Hamiltonian
//! system's own rates (`ghv_core::ocp::optimal_rhs`) as the end slopes.
//!
//! Why not the node controls interpolated: the costates are smooth where the optimal roll, which
//! follows the part of Pv normal to Vr, turns fast (a roll reversal of 85 deg inside one 1.1 s
//! interval on an envelope draw), and the interpolation of the states and costates is fourth
//! order where the solution is (a deferred-corrected one: `[solver] deferred_correction`), where a
//! linear interpolation of the node controls adds its own O(h^2) error (~1,000 ft at the end of a
//! re-flight of a steep pull-up). The histories and the guidance's plan keep the node controls.

use crate::models::ModelSet;
use crate::plan::{control_settings, PlanError, Planner, Solution};
use crate::scenario::Scenario;
use ghv_core::dynamics::Environment;
use ghv_core::ocp::{optimal_control, optimal_rhs, split, OcpSettings, NY};
use ghv_core::units::Scales;

/// The control of one interval as the midpoint scheme solved it (at the mean of its nodes).
#[derive(Clone, Copy, Debug)]
struct Midpoint {
    /// The maximizer of H (alpha, roll; rad).
    first: (f64, f64),
    /// The weight of the second maximizer where the switch is relaxed (0: none).
    weight: f64,
}

/// The control law of one solution ([`Planner::control_law`]).
pub struct ControlLaw {
    set: ModelSet,
    env: Environment,
    settings: OcpSettings,
    /// Node times (scaled, tau = t / tf in [0, 1]).
    tau: Vec<f64>,
    nodes: Vec<[f64; NY]>,
    /// dy/dtau at the nodes.
    rates: Vec<[f64; NY]>,
    /// Node roll (rad), the search's hint.
    roll: Vec<f64>,
    /// Per interval, the solve's control at its mean state (Eq. (6.11)).
    midpoints: Vec<Midpoint>,
    /// Final time (s).
    tf_s: f64,
}

impl ControlLaw {
    /// The control (angle of attack, roll about the relative velocity; rad) at `time_s` seconds
    /// from the start (clamped to the flight).
    pub fn at(&self, time_s: f64) -> Result<(f64, f64), PlanError> {
        let c = self.solution_at(time_s)?;
        Ok((c.alpha, c.roll))
    }

    /// The control at `time_s` as the solve flew it: on each interval the maximizer of H on
    /// the branch the midpoint scheme chose there (Eq. (6.11): the control at the mean of the
    /// interval's nodes), blended with the second maximizer where the solve kept the switch
    /// relaxed ([`Solution::mix_eps`] > 0), `[(1 - w, alpha, roll), (w, alpha2, roll2)]` (the
    /// rates flown are their convex combination, a chattering control; `ghv_core::ocp`
    /// `rhs_relaxed`). `w` is the solve's weight of the interval, held over it (0 where the
    /// interval's switch is exact, the second then the first).
    ///
    /// Why not [`ControlLaw::at`], the maximizer at each time: where two maxima of H swap
    /// inside an interval, the solve flies the midpoint's branch over the whole interval (or
    /// the fraction `w` of it on the second), and the maximizer switches at the time of the tie
    /// instead, a different control. Envelope draw 11 of the test's seed (a push-over of about
    /// one interval at 4 s, relaxed at 4 midpoints) re-flies 5,000 ft low by the maximizer's
    /// weight at each time; draw 20 of seed 23 (alpha from 21 to -3 deg with the roll flipped at
    /// 1.75 s, inside an interval whose midpoint is still on the first branch) 28,800 ft high.
    pub fn as_solved_at(&self, time_s: f64) -> Result<[(f64, f64, f64); 2], PlanError> {
        let k = self.interval(time_s)?;
        let mid = self.midpoints[k];
        // Both maximizers at this time (the blend weight is the interval's, not this gap's).
        let c = self.solution_with(time_s, f64::MAX)?;
        let here = if c.mix > 0.0 {
            [(c.alpha, c.roll), (c.alt_alpha, c.alt_roll)]
        } else {
            [(c.alpha, c.roll); 2]
        };
        let off = |u: (f64, f64), v: (f64, f64)| {
            libm::fabs(u.0 - v.0) + libm::fabs(libm::remainder(u.1 - v.1, core::f64::consts::TAU))
        };
        // The midpoint's first branch is the nearer of the two here; the other is its second.
        let (first, second) = if off(here[0], mid.first) <= off(here[1], mid.first) {
            (here[0], here[1])
        } else {
            (here[1], here[0])
        };
        let (w, second) = if mid.weight > 0.0 {
            (mid.weight, second)
        } else {
            (0.0, first)
        };
        Ok([(1.0 - w, first.0, first.1), (w, second.0, second.1)])
    }

    /// The interval of the solution's grid that `time_s` lies in.
    fn interval(&self, time_s: f64) -> Result<usize, PlanError> {
        ghv_core::Error::finite("control law time", time_s)?;
        let tau = (time_s / self.tf_s).clamp(0.0, 1.0);
        let m = self.nodes.len() - 1;
        Ok(self.tau.partition_point(|&t| t <= tau).clamp(1, m) - 1)
    }

    fn solution_at(&self, time_s: f64) -> Result<ghv_core::ocp::ControlSolution, PlanError> {
        self.solution_with(time_s, self.settings.mix_eps)
    }

    /// The maximizer of H at `time_s` with the switches relaxed by `mix_eps`.
    fn solution_with(
        &self,
        time_s: f64,
        mix_eps: f64,
    ) -> Result<ghv_core::ocp::ControlSolution, PlanError> {
        let k = self.interval(time_s)?;
        let tau = (time_s / self.tf_s).clamp(0.0, 1.0);
        let h = self.tau[k + 1] - self.tau[k];
        let u = (tau - self.tau[k]) / h;
        let (u2, u3) = (u * u, u * u * u);
        let (h00, h10) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u);
        let (h01, h11) = (3.0 * u2 - 2.0 * u3, u3 - u2);
        let (y0, y1) = (&self.nodes[k], &self.nodes[k + 1]);
        let (f0, f1) = (&self.rates[k], &self.rates[k + 1]);
        let y: [f64; 14] =
            core::array::from_fn(|i| h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]);
        let (x, p) = split(&y);
        let hint = if u < 0.5 {
            self.roll[k]
        } else {
            self.roll[k + 1]
        };
        let models = self.set.models();
        let settings = OcpSettings {
            mix_eps,
            ..self.settings
        };
        Ok(optimal_control(
            &models, &self.env, &settings, &x, &p, hint,
        )?)
    }

    /// Final time of the solution (s).
    pub fn final_time_s(&self) -> f64 {
        self.tf_s
    }
}

impl Planner {
    /// The control law of `sol`, a solution of `sc` by this planner ([`ControlLaw`]): the same
    /// models (the scenario's `[model]` factors, the layer corners `sol` keeps) and the same
    /// control definition (alpha and bank bounds, the planar roll regularization) as the solve.
    pub fn control_law(&self, sc: &Scenario, sol: &Solution) -> Result<ControlLaw, PlanError> {
        let goal = sol.params.ok_or(ghv_core::Error::Invalid {
            what: "a control law needs a solution of Planner::solve (its parameters)",
        })?;
        let mut set = self.planning_models(sc)?;
        set.atmosphere.corner_smoothing_m = sol.corner_smoothing_m;
        let max_roll = sc.constraints.max_roll()?;
        let models = set.models();
        // The solve's own control definition, its relaxed switches included.
        let settings = OcpSettings {
            mix_eps: sol.mix_eps,
            ..control_settings(&goal, max_roll, &models)
        };
        let env = Environment {
            scales: Scales::new(sc.initial.weight_lb),
            omega: goal.omega,
        };
        let a = goal.ascent(models, env.scales, &settings)?;
        let m = sol.nodes.len().saturating_sub(1);
        if m == 0 || sol.histories.get("bank_deg").map(Vec::len) != Some(m + 1) {
            return Err(ghv_core::Error::Invalid {
                what: "a control law needs the solution's nodes and bank history",
            }
            .into());
        }
        let roll: Vec<f64> = sol.histories["bank_deg"]
            .iter()
            .map(|b| b / ghv_core::units::DEG)
            .collect();
        let mut rates = Vec::with_capacity(m + 1);
        for (y, r) in sol.nodes.iter().zip(&roll) {
            rates.push(optimal_rhs(&a, y, *r)?.0);
        }
        let tau = (0..=m).map(|k| sol.grid.node_time(k, m)).collect();
        // The midpoint scheme's controls (Eq. (6.11): at the mean of the interval's nodes).
        let mut midpoints = Vec::with_capacity(m);
        for (ends, hint) in sol.nodes.windows(2).zip(&roll) {
            let y: [f64; NY] = core::array::from_fn(|i| 0.5 * (ends[0][i] + ends[1][i]));
            let (x, p) = split(&y);
            let c = optimal_control(&models, &env, &settings, &x, &p, *hint)?;
            midpoints.push(Midpoint {
                first: (c.alpha, c.roll),
                weight: c.mix,
            });
        }
        Ok(ControlLaw {
            set,
            env,
            settings,
            tau,
            nodes: sol.nodes.clone(),
            rates,
            roll,
            midpoints,
            tf_s: sol.final_time_s,
        })
    }
}
