//! Roll reversals that the uniform grid puts inside one interval, and the clustered grids that
//! resolve them ([`crate::Planner`] re-solves such a solution there: `Planner::cluster_reversals`).
//!
//! The midpoint rule (Eq. (6.12)) holds each interval's control at its midpoint, so a reversal
//! of the optimal roll within one interval (the bank flipping by a radian or more between two
//! neighbouring midpoints) is not resolved: the RK4 re-flight of the solution's control law
//! then misses the target by 0.05-2 kft on the envelope draws that have one. A grid dense there
//! (`Grid::Clustered`) resolves it with the same number of nodes.

use ghv_core::ocp::{wrap, ControlSolution, Grid};
use ghv_core::Error;

/// The roll turn (rad) between neighbouring intervals' controls beyond which a solution is
/// re-solved on a clustered grid (envelope draws: the RK4 re-flight misses from 1.03 rad up,
/// passes up to 0.75).
pub const REVERSAL_TURN: f64 = 0.8;
/// The roll turn (rad) beyond which a second reversal is refined with one beyond
/// [`REVERSAL_TURN`] (the deferred correction's own limit for half an interval).
pub const REVERSAL_TURN_SECOND: f64 = 0.5;
/// The clustered grid's refinement at a reversal ([`ghv_core::ocp::ClusteredGrid::depth`]).
pub const REVERSAL_DEPTH: f64 = 0.9;
/// The clustered grid's zone width ([`ghv_core::ocp::ClusteredGrid::width`], a fraction of
/// the nodes).
pub const REVERSAL_WIDTH: f64 = 0.05;

/// A roll reversal between two neighbouring intervals of a uniform grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reversal {
    /// The roll turn between the two intervals' controls (rad).
    pub turn: f64,
    /// Scaled time t / tf of the node between them.
    pub tau: f64,
}

/// The reversals of the interval controls `controls` (M entries, on the uniform grid) worth a
/// clustered grid, the largest first: none unless one turns by more than [`REVERSAL_TURN`];
/// then it and the next largest beyond [`REVERSAL_TURN_SECOND`], if any. A reversal is a run of
/// neighbouring intervals whose roll turns by more than half [`REVERSAL_TURN`] from each to the
/// next, at the largest turn of the run.
pub fn reversals(controls: &[ControlSolution]) -> Vec<Reversal> {
    let m = controls.len();
    let turn = |k: usize| libm::fabs(wrap(controls[k + 1].roll - controls[k].roll));
    let mut out: Vec<Reversal> = Vec::new();
    let mut k = 0;
    while k + 1 < m {
        if turn(k) > 0.5 * REVERSAL_TURN {
            let mut best = (turn(k), k + 1);
            while k + 1 < m && turn(k) > 0.5 * REVERSAL_TURN {
                if turn(k) > best.0 {
                    best = (turn(k), k + 1);
                }
                k += 1;
            }
            out.push(Reversal {
                turn: best.0,
                tau: best.1 as f64 / m as f64,
            });
        }
        k += 1;
    }
    out.sort_by(|a, b| b.turn.total_cmp(&a.turn));
    if out.first().is_none_or(|r| r.turn <= REVERSAL_TURN) {
        return Vec::new();
    }
    // With the grid re-made anyway, a second fast turn is refined too.
    out.retain(|r| r.turn > REVERSAL_TURN_SECOND);
    out.truncate(2);
    out
}

/// The grid clustered at `at` (one or two reversals) with `f` of the full refinement
/// ([`REVERSAL_DEPTH`] at each, [`REVERSAL_WIDTH`]); an error where the zones overlap too
/// deeply for a valid grid.
pub fn clustered_grid(at: &[Reversal], f: f64) -> Result<Grid, Error> {
    let (Some(first), second) = (at.first(), at.get(1)) else {
        return Err(Error::Invalid {
            what: "clustered grid without a reversal",
        });
    };
    Grid::clustered_at(
        [first.tau, second.map_or(0.5, |r| r.tau)],
        [
            f * REVERSAL_DEPTH,
            if second.is_some() {
                f * REVERSAL_DEPTH
            } else {
                0.0
            },
        ],
        REVERSAL_WIDTH,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controls(roll: impl Fn(usize) -> f64, m: usize) -> Vec<ControlSolution> {
        (0..m)
            .map(|k| ControlSolution {
                roll: roll(k),
                ..ControlSolution::default()
            })
            .collect()
    }

    /// A roll flipping by 1.0 rad between intervals 30 and 31 and by 0.6 rad between 70 and 71
    /// is two reversals at the nodes between (tau 0.31 and 0.71), the larger first; the 0.6 rad
    /// alone is none; a turn across +-pi is the short way round (0.28 rad: none); a run of
    /// turns 0.45, 0.5, 0.9 is one reversal at the 0.9.
    #[test]
    fn reversals_are_the_large_turns_between_neighbouring_intervals() {
        let m = 100;
        let two = reversals(&controls(
            |k| match k {
                0..=30 => 0.0,
                31..=70 => 1.0,
                _ => 1.6,
            },
            m,
        ));
        assert_eq!(two.len(), 2, "{two:?}");
        assert!((two[0].turn - 1.0).abs() < 1e-12 && (two[0].tau - 0.31).abs() < 1e-12);
        assert!((two[1].turn - 0.6).abs() < 1e-12 && (two[1].tau - 0.71).abs() < 1e-12);
        assert!(reversals(&controls(|k| if k > 70 { 0.6 } else { 0.0 }, m)).is_empty());
        assert!(reversals(&controls(|k| if k > 50 { -3.0 } else { 3.0 }, m)).is_empty());
        let run = reversals(&controls(
            |k| match k {
                0..=40 => 0.0,
                41 => 0.45,
                42 => 0.95,
                _ => 1.85,
            },
            m,
        ));
        assert_eq!(run.len(), 1, "{run:?}");
        assert!((run[0].turn - 0.9).abs() < 1e-12 && (run[0].tau - 0.43).abs() < 1e-12);
        // The grid they ask for is dense at them; none is an error.
        let Grid::Clustered(c) = clustered_grid(&two, 1.0).unwrap() else {
            panic!("not clustered");
        };
        assert_eq!(c.depth, [REVERSAL_DEPTH, REVERSAL_DEPTH]);
        let g = Grid::Clustered(c);
        assert!((g.time(c.at[0]) - 0.31).abs() < 1e-12 && (g.time(c.at[1]) - 0.71).abs() < 1e-12);
        assert!(clustered_grid(&[], 1.0).is_err());
    }
}
