//! Where the nodes lie in scaled time: uniform (the dissertation's grid, Eq. (6.10)) or graded,
//! dense where the optimal controls move fast (the initial pull-up, the last seconds' roll).
//!
//! A graded grid is a fixed, smooth stretching `tau = g(sigma)` of scaled time `tau = t / tf`
//! in [0, 1]: the BVP keeps its uniform grid in `sigma` (nodes `sigma_k = k / M`) and solves
//! `dy/dsigma = g'(sigma) dy/dtau`, the same Hamiltonian system in another time variable (tf,
//! the multipliers and the boundary conditions are unchanged). Its midpoint scheme, Eq. (6.11)
//! and Eq. (6.12), is then `E_k = y_k - y_{k-1} - h_k f(t_{k-1/2}, (y_k + y_{k-1}) / 2)` with
//! the unequal step `h_k = g'(sigma_{k-1/2}) / M` (equal to `g(sigma_k) - g(sigma_{k-1})` up to
//! `O(M^-3)`) at the midpoint time `g(sigma_{k-1/2})`: the midpoint rule on the nonuniform
//! nodes `t_k = tf g(k / M)`, still second-order accurate (Eq. (6.16)) because `g` is smooth,
//! and the Jacobian blocks of Eq. (6.18)-Eq. (6.23) are those of the uniform scheme with `h`
//! replaced by `h_k`. The grid is fixed for a scenario: it depends on the settings only.
//!
//! The stretching is the integral of a node density: `g'(sigma) = (1 - a e^(-sigma/w) -
//! b e^(-(1-sigma)/w)) / N`, `N` normalizing `g(1) = 1`; at `sigma = 0` the step is
//! `(1 - a - b e^(-1/w)) / N` of the uniform one, over a width of about `w` of the nodes
//! (likewise `b` at the end). Closed form but the inverse (bisection, capped).
//!
//! A clustered grid is dense around up to two interior times instead (roll reversals that the
//! uniform grid puts inside one interval): `g'(sigma) = (1 - sum_i c_i sech^2((sigma -
//! sigma_i) / w)) / N`, steps about `1 - c_i` of the uniform one at `sigma_i` over about `w`
//! of the nodes, the integral `sigma - sum_i c_i w (tanh((sigma - sigma_i) / w) + tanh(sigma_i
//! / w))` in closed form.

use crate::Error;

/// Parameters of [`Grid::Graded`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradedGrid {
    /// Refinement at the start `a` in [0, 1): the first steps are `1 - a` (about) of the
    /// uniform one.
    pub start: f64,
    /// Refinement at the end `b` in [0, 1), likewise for the last steps.
    pub end: f64,
    /// Width `w` of the refined zones, as a fraction of the nodes (0.005-0.5).
    pub width: f64,
}

impl Default for GradedGrid {
    /// Steps about a sixth of the uniform one at the start, over about 4 % of the nodes (the
    /// pull-up's first ~7 s of a 170 s ascent), and 0.9 of it at the end: of the grids tried
    /// (issue 11) the one with the smallest RK4 re-flight miss of the planar pull-up at M = 100
    /// and the only one converging every 180,000-200,000 ft target of Tables 7.2-7.3 at M = 100.
    fn default() -> Self {
        Self {
            start: 0.85,
            end: 0.1,
            width: 0.04,
        }
    }
}

/// Parameters of [`Grid::Clustered`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusteredGrid {
    /// Centres `sigma_i` in [0, 1] of the dense zones, in the grid variable (see
    /// [`Grid::clustered_at`] for centres in scaled time).
    pub at: [f64; 2],
    /// Refinements `c_i` in [0, 0.99] (0: no zone; where the zones overlap the node density
    /// `1 - sum_i c_i sech^2` must stay above 0.01): the steps at a centre are about `1 - c_i`
    /// of the uniform one.
    pub depth: [f64; 2],
    /// Width `w` of the dense zones, as a fraction of the nodes (0.001-0.5).
    pub width: f64,
}

/// Node placement in scaled time.
///
/// `#[repr(C, u8)]`: the all-zero bit pattern is [`Grid::Uniform`], so zero-filled workspaces
/// hold a valid grid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, u8)]
pub enum Grid {
    /// Equal steps (the dissertation's grid): node `k` at `tau = k / M`.
    #[default]
    Uniform = 0,
    /// Dense at the ends: node `k` at `tau = g(k / M)` (see the module doc).
    Graded(GradedGrid) = 1,
    /// Dense around up to two interior times: node `k` at `tau = g(k / M)` (see the module
    /// doc).
    Clustered(ClusteredGrid) = 2,
}

impl Grid {
    /// Checks the parameters (`a, b` in [0, 0.99], `w` in [0.005, 0.5], the node density
    /// positive: `1 - a - b e^(-1/w)` and `1 - b - a e^(-1/w)` at least 0.01).
    pub fn validate(&self) -> Result<(), Error> {
        if let Grid::Graded(g) = self {
            Error::in_range("grid start", g.start, 0.0, 0.99)?;
            Error::in_range("grid end", g.end, 0.0, 0.99)?;
            Error::in_range("grid width", g.width, 0.005, 0.5)?;
            // The density 1 - a e^(-s/w) - b e^(-(1-s)/w) is concave: positive on [0, 1] when
            // positive at both ends.
            let e = libm::exp(-1.0 / g.width);
            if 1.0 - g.start - g.end * e < 0.01 || 1.0 - g.end - g.start * e < 0.01 {
                return Err(Error::Invalid {
                    what:
                        "grid start/end too large for the width (node density must stay positive)",
                });
            }
        }
        if let Grid::Clustered(c) = self {
            for i in 0..2 {
                Error::in_range("grid cluster centre", c.at[i], 0.0, 1.0)?;
                Error::in_range("grid cluster depth", c.depth[i], 0.0, 0.99)?;
            }
            Error::in_range("grid cluster width", c.width, 0.001, 0.5)?;
            // The density 1 - sum_i c_i sech^2 is smallest at a centre or between the two
            // (where they overlap): sampled there and every 1e-3.
            let d = |s: f64| Self::density_clustered(c, s);
            let mid = 0.5 * (c.at[0] + c.at[1]);
            let lowest = (0..=1000)
                .map(|j| d(j as f64 / 1000.0))
                .chain([d(c.at[0]), d(c.at[1]), d(mid)])
                .fold(f64::INFINITY, f64::min);
            if !(lowest >= 0.01) {
                return Err(Error::Invalid {
                    what: "grid clusters overlap too deeply (node density must stay positive)",
                });
            }
        }
        Ok(())
    }

    /// Whether node `k` sits at `k / M` (the BVP's variable is scaled time itself).
    pub fn is_uniform(&self) -> bool {
        matches!(self, Grid::Uniform)
    }

    /// A [`Grid::Clustered`] whose dense zones are centred at scaled times `tau` in [0, 1]
    /// (each `at_i` solved from `g(at_i) = tau_i` by bisection, at most 60 halvings, the two in
    /// turn over at most 8 sweeps: they couple only through the normalization), or an error
    /// naming the bad parameter.
    pub fn clustered_at(tau: [f64; 2], depth: [f64; 2], width: f64) -> Result<Self, Error> {
        let mut c = ClusteredGrid {
            at: tau,
            depth,
            width,
        };
        for t in tau {
            Error::in_range("grid cluster time", t, 0.0, 1.0)?;
        }
        Grid::Clustered(c).validate()?;
        for _ in 0..8 {
            let before = c.at;
            for i in 0..2 {
                // g(at_i) - tau_i is -tau_i at at_i = 0, 1 - tau_i at 1, continuous in at_i.
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..60 {
                    c.at[i] = 0.5 * (lo + hi);
                    if Grid::Clustered(c).time(c.at[i]) < tau[i] {
                        lo = c.at[i];
                    } else {
                        hi = c.at[i];
                    }
                    if hi - lo < 1e-15 {
                        break;
                    }
                }
            }
            if (0..2).all(|i| libm::fabs(c.at[i] - before[i]) < 1e-14) {
                break;
            }
        }
        Ok(Grid::Clustered(c))
    }

    /// The unnormalized stretching `G(sigma)` and its value at 1.
    fn raw(g: &GradedGrid, s: f64) -> f64 {
        let w = g.width;
        s - g.start * w * (1.0 - libm::exp(-s / w))
            - g.end * w * (libm::exp(-(1.0 - s) / w) - libm::exp(-1.0 / w))
    }

    /// The unnormalized node density `1 - sum_i c_i sech^2((s - sigma_i) / w)` of a clustered
    /// grid (the derivative of [`Self::raw_clustered`]).
    fn density_clustered(c: &ClusteredGrid, s: f64) -> f64 {
        let mut d = 1.0;
        for i in 0..2 {
            let sech = 1.0 / libm::cosh((s - c.at[i]) / c.width);
            d -= c.depth[i] * sech * sech;
        }
        d
    }

    /// The unnormalized stretching of a clustered grid.
    fn raw_clustered(c: &ClusteredGrid, s: f64) -> f64 {
        let w = c.width;
        let mut g = s;
        for i in 0..2 {
            g -= c.depth[i] * w * (libm::tanh((s - c.at[i]) / w) + libm::tanh(c.at[i] / w));
        }
        g
    }

    /// Scaled time `tau = g(sigma)` of the grid variable `sigma` in [0, 1].
    pub fn time(&self, sigma: f64) -> f64 {
        match self {
            Grid::Uniform => sigma,
            Grid::Graded(g) => Self::raw(g, sigma) / Self::raw(g, 1.0),
            Grid::Clustered(c) => Self::raw_clustered(c, sigma) / Self::raw_clustered(c, 1.0),
        }
    }

    /// `d tau / d sigma` at `sigma` (1 on the uniform grid).
    pub fn rate(&self, sigma: f64) -> f64 {
        match self {
            Grid::Uniform => 1.0,
            Grid::Graded(g) => {
                let w = g.width;
                (1.0 - g.start * libm::exp(-sigma / w) - g.end * libm::exp(-(1.0 - sigma) / w))
                    / Self::raw(g, 1.0)
            }
            Grid::Clustered(c) => Self::density_clustered(c, sigma) / Self::raw_clustered(c, 1.0),
        }
    }

    /// The grid variable `sigma` of scaled time `tau` in [0, 1] (the inverse of
    /// [`Grid::time`]; bisection to 1e-15, at most 60 halvings).
    pub fn sigma(&self, tau: f64) -> f64 {
        match self {
            Grid::Uniform => tau,
            Grid::Graded(_) | Grid::Clustered(_) => {
                let tau = tau.clamp(0.0, 1.0);
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if self.time(mid) < tau {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                    if hi - lo < 1e-15 {
                        break;
                    }
                }
                0.5 * (lo + hi)
            }
        }
    }

    /// Scaled time of node `k` of `m` intervals: `k / m` exactly on the uniform grid.
    pub fn node_time(&self, k: usize, m: usize) -> f64 {
        match self {
            Grid::Uniform => k as f64 / m as f64,
            _ => self.time(k as f64 / m as f64),
        }
    }

    /// Scaled time of the midpoint of interval `k` (between nodes `k` and `k + 1`): where the
    /// controls of the intervals live.
    pub fn midpoint_time(&self, k: usize, m: usize) -> f64 {
        match self {
            Grid::Uniform => (k as f64 + 0.5) / m as f64,
            _ => self.time((k as f64 + 0.5) / m as f64),
        }
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;

    /// At `n + 1` points of [0, 1]: the rate is the map's derivative (central differences,
    /// within `tol`) and `sigma` inverts `time`.
    fn rate_is_the_derivative_and_sigma_inverts(g: &Grid, n: usize, tol: f64) {
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let d = 1e-6;
            let (a, b) = ((s - d).max(0.0), (s + d).min(1.0));
            let fd = (g.time(b) - g.time(a)) / (b - a);
            assert!((g.rate(s) - fd).abs() < tol, "{s}: {} vs {fd}", g.rate(s));
            assert!((g.sigma(g.time(s)) - s).abs() < 1e-14, "{s}");
        }
    }

    #[test]
    fn graded_grid_is_a_smooth_monotone_map_with_dense_ends() {
        let g = Grid::Graded(GradedGrid::default());
        g.validate().unwrap();
        assert_eq!(g.time(0.0), 0.0);
        assert!((g.time(1.0) - 1.0).abs() < 1e-15);
        let m = 100;
        let steps: Vec<f64> = (0..m)
            .map(|k| g.node_time(k + 1, m) - g.node_time(k, m))
            .collect();
        assert!(steps.iter().all(|&h| h > 0.0));
        // Steps h_k = rate at the midpoint / M (to O(M^-3)); the rate at the ends is
        // (1 - a - b e^(-1/w)) / N and (1 - b - a e^(-1/w)) / N, about 1 / N in the middle.
        let d = GradedGrid::default();
        let n = Grid::raw(&d, 1.0);
        for (k, h) in steps.iter().enumerate() {
            let mid = g.rate((k as f64 + 0.5) / m as f64);
            // The midpoint rule's error, rate'' / (24 M^2) ~ 2.3e-3 at the start (w = 0.04).
            assert!((h * m as f64 - mid).abs() < 3e-3, "{k}: {h} vs {mid}");
        }
        let e = (-1.0 / d.width).exp();
        assert!((g.rate(0.0) - (1.0 - d.start - d.end * e) / n).abs() < 1e-15);
        assert!((g.rate(1.0) - (1.0 - d.end - d.start * e) / n).abs() < 1e-15);
        assert!((g.rate(0.5) * n - 1.0).abs() < 1e-3);
        assert!(steps[0] < 0.3 * steps[m / 2] && steps[m - 1] < steps[m / 2]);
        rate_is_the_derivative_and_sigma_inverts(&g, 20, 5e-5);
        // The uniform grid is the identity, exactly.
        let u = Grid::Uniform;
        for k in 0..=m {
            assert_eq!(u.node_time(k, m), k as f64 / m as f64);
        }
    }

    /// A clustered grid is a monotone map whose rate is its derivative (central differences),
    /// with steps `1 - c` of the uniform one (to the normalization) at its centres, which
    /// `clustered_at` puts at the scaled times asked; bad parameters are errors.
    #[test]
    fn clustered_grid_is_dense_at_the_times_asked() {
        let (tau, depth, w) = ([0.1, 0.44], [0.9, 0.9], 0.05);
        let g = Grid::clustered_at(tau, depth, w).unwrap();
        let Grid::Clustered(c) = g else {
            panic!("not clustered: {g:?}");
        };
        for i in 0..2 {
            assert!((g.time(c.at[i]) - tau[i]).abs() < 1e-13, "{i}: {c:?}");
        }
        assert_eq!(g.time(0.0), 0.0);
        assert!((g.time(1.0) - 1.0).abs() < 1e-15);
        let n = Grid::raw_clustered(&c, 1.0);
        let m = 100;
        let steps: Vec<f64> = (0..m)
            .map(|k| g.node_time(k + 1, m) - g.node_time(k, m))
            .collect();
        assert!(steps.iter().all(|&h| h > 0.0));
        // At a centre the density is 1 - c less the other zone's tail (sech^2 of 6.8 widths).
        for i in 0..2 {
            let other = 1.0 / libm::cosh((c.at[i] - c.at[1 - i]) / w);
            let d = 1.0 - depth[i] - depth[1 - i] * other * other;
            assert!((g.rate(c.at[i]) * n - d).abs() < 1e-15);
        }
        let dense = steps.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(dense < 0.12 * steps[75], "{dense} vs {}", steps[75]);
        rate_is_the_derivative_and_sigma_inverts(&g, 40, 1e-6);
        // Overlapping zones too deep, a depth, width or time out of range: errors.
        assert!(Grid::clustered_at([0.3, 0.3], [0.6, 0.6], w).is_err());
        assert!(Grid::clustered_at([0.3, 0.6], [1.0, 0.0], w).is_err());
        assert!(Grid::clustered_at([0.3, 0.6], [0.5, 0.5], 0.0).is_err());
        assert!(Grid::clustered_at([f64::NAN, 0.6], [0.5, 0.5], w).is_err());
        assert!(Grid::clustered_at([0.3, 1.5], [0.5, 0.5], w).is_err());
    }

    #[test]
    fn invalid_grids_are_errors_and_zero_bytes_are_uniform() {
        for (a, b, w) in [
            (1.0, 0.0, 0.1),
            (0.9, 0.9, 0.5),
            (0.2, 0.2, 0.0),
            (f64::NAN, 0.0, 0.1),
        ] {
            let g = Grid::Graded(GradedGrid {
                start: a,
                end: b,
                width: w,
            });
            assert!(g.validate().is_err(), "{a} {b} {w}");
        }
        // SAFETY: Grid is `repr(C, u8)` with discriminant 0 = Uniform and plain f64 payload.
        let z: Grid = unsafe { core::mem::zeroed() };
        assert_eq!(z, Grid::Uniform);
    }
}
