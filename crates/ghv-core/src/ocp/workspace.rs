//! The caller-owned workspace of ascent solves: the Newton solve from its nodes, loading a
//! solution into it and resampling it onto another grid or time window.

use super::control::{wrap, ControlSolution};
use super::grid::Grid;
use super::problem::AscentProblem;
use super::{Ascent, Node, I_TF, NY};
use crate::bvp::{BvpReport, BvpSettings, BvpWorkspace};
use crate::Error;
use core::mem::MaybeUninit;

/// Caller-owned storage for ascent solves with up to `CAP - 1` grid intervals.
///
/// # Memory
/// The BVP workspace ([`BvpWorkspace::MEMORY_BYTES`]: `8 CAP (4*19^2 + 5*19) + 8 (19^2 + 5*19)
/// + 40` bytes), four node arrays (`nodes` and the three of `prev`: 152 bytes a node), two
/// control arrays (`controls`, `reference`: 72 bytes an entry) of `CAP` entries, `m` and the
/// grid (56 bytes): `13,064 CAP + 3,744` bytes ([`AscentWorkspace::MEMORY_BYTES`]), 5.24 MB for
/// `CAP = 401`.
/// Build it once: [`AscentWorkspace::new_boxed`] (std) or [`AscentWorkspace::init_in`] in
/// caller memory (a `static`, no std); nothing is allocated afterwards.
pub struct AscentWorkspace<const CAP: usize> {
    /// The finite-difference system.
    pub bvp: BvpWorkspace<NY, CAP>,
    /// Current nodes (the solution after a successful solve).
    pub nodes: [Node; CAP],
    /// Optimal controls of the current nodes: M intervals then the final node.
    pub controls: [ControlSolution; CAP],
    /// Reference controls of the local control search (the last accepted solution's).
    pub reference: [ControlSolution; CAP],
    /// Last three accepted continuation solutions (the predictor); scratch of `resample`.
    pub(super) prev: [[Node; CAP]; 3],
    /// Grid intervals M in use.
    pub m: usize,
    /// Where the nodes lie in scaled time: the grid of the current nodes and of every solve on
    /// them (set it before loading; [`AscentWorkspace::set_grid`] moves loaded nodes onto another).
    pub grid: Grid,
}

impl<const CAP: usize> AscentWorkspace<CAP> {
    /// Size of the workspace in bytes (see `# Memory`).
    pub const MEMORY_BYTES: usize = core::mem::size_of::<Self>();

    /// A zeroed workspace on the heap (no large stack temporary).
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

    /// Zero-fills caller memory (e.g. a `static` or a buffer of the onboard computer) into an
    /// empty workspace in place, without std, a heap or a stack temporary, and returns it. The
    /// result equals [`AscentWorkspace::new_boxed`]'s.
    pub fn init_in(mem: &mut MaybeUninit<Self>) -> &mut Self {
        // SAFETY: as in `new_boxed`: every field is plain f64/usize/i8 data (and the BVP
        // workspace, whose all-zero pattern is its `new()`), so the all-zero bit pattern written
        // over the whole of `mem` is a valid, initialized `Self`.
        unsafe {
            core::ptr::write_bytes(mem.as_mut_ptr(), 0, 1);
            mem.assume_init_mut()
        }
    }

    /// The nodes in use.
    pub fn solution(&self) -> &[Node] {
        &self.nodes[..=self.m]
    }

    /// The grid intervals M of the loaded solution, checked against the capacity.
    pub(super) fn intervals_in_use(&self) -> Result<usize, Error> {
        let m = self.m;
        if m == 0 || m >= CAP {
            return Err(Error::Capacity {
                what: "ascent grid intervals",
                needed: m,
                capacity: CAP - 1,
            });
        }
        Ok(m)
    }

    /// Newton solve of `ascent` from the current nodes (a warm start).
    pub fn solve(
        &mut self,
        ascent: &Ascent<'_>,
        settings: &BvpSettings<NY>,
    ) -> Result<BvpReport, Error> {
        ascent.validate()?;
        let m = self.intervals_in_use()?;
        let mut prob = AscentProblem {
            ascent: *ascent,
            grid: self.grid,
            controls: &mut self.controls[..=m],
            reference: &self.reference[..=m],
            correction: None,
        };
        self.bvp
            .solve(&mut prob, 0.0, 1.0, &mut self.nodes[..=m], settings)
    }

    /// Loads a solution on `nodes.len() - 1` intervals of the uniform grid (node vectors, e.g. a
    /// previous plan's or the stored seed's) and puts it on `m` intervals of the workspace's
    /// grid ([`AscentWorkspace::resample`] from t = 0 when the grids differ). With `controls`
    /// (one per interval then the final node's) they become the controls and the reference of
    /// the local search; without, the workspace's controls stay as they are (the last solve's:
    /// roll hints only).
    pub fn load<N>(
        &mut self,
        nodes: &[N],
        controls: Option<&[ControlSolution]>,
        m: usize,
    ) -> Result<(), Error>
    where
        N: Copy + Into<Node>,
    {
        self.load_on(nodes, controls, Grid::Uniform, m)
    }

    /// [`AscentWorkspace::load`] of nodes that lie on grid `from` (e.g. a previous solution on
    /// a graded grid).
    pub fn load_on<N>(
        &mut self,
        nodes: &[N],
        controls: Option<&[ControlSolution]>,
        from: Grid,
        m: usize,
    ) -> Result<(), Error>
    where
        N: Copy + Into<Node>,
    {
        from.validate()?;
        self.grid.validate()?;
        let m_old = nodes.len().saturating_sub(1);
        if m_old == 0 {
            return Err(Error::Invalid {
                what: "a solution to load needs at least two nodes",
            });
        }
        for need in [m_old, m] {
            if need == 0 || need >= CAP {
                return Err(Error::Capacity {
                    what: "ascent grid intervals",
                    needed: need,
                    capacity: CAP - 1,
                });
            }
        }
        if controls.is_some_and(|c| c.len() != nodes.len()) {
            return Err(Error::Invalid {
                what: "a loaded solution needs one control per node",
            });
        }
        for (k, n) in nodes.iter().enumerate() {
            self.nodes[k] = (*n).into();
        }
        if let Some(c) = controls {
            self.controls[..=m_old].copy_from_slice(c);
            self.reference[..=m_old].copy_from_slice(c);
        }
        self.m = m_old;
        let to = self.grid;
        self.grid = from;
        if m != m_old || from != to {
            self.resample_onto(m, 0.0, to)?;
        }
        Ok(())
    }

    /// Moves the current solution onto grid `grid` (same intervals, linear interpolation in
    /// time as [`AscentWorkspace::resample`]); nothing when it is already there.
    pub fn set_grid(&mut self, grid: Grid) -> Result<(), Error> {
        grid.validate()?;
        if grid != self.grid && self.m > 0 {
            self.resample_onto(self.m, 0.0, grid)?;
        }
        self.grid = grid;
        Ok(())
    }

    /// Resamples the current solution onto `m` intervals over the time window
    /// `[t_from, tf]` of the old solution (nondimensional, `0 <= t_from < tf`), by linear
    /// interpolation in time of every component: the warm start of a re-plan from a later
    /// state on the same trajectory (`t_from > 0`) or of a different grid (`t_from = 0`).
    /// The final time of the new nodes is `tf - t_from`; the controls are interpolated too
    /// and become the reference of the local search.
    pub fn resample(&mut self, m: usize, t_from: f64) -> Result<(), Error> {
        self.resample_onto(m, t_from, self.grid)
    }

    /// [`AscentWorkspace::resample`] onto `m` intervals of grid `to` (from the workspace's
    /// grid, which becomes `to`).
    pub fn resample_onto(&mut self, m: usize, t_from: f64, to: Grid) -> Result<(), Error> {
        let m_old = self.m;
        let from = self.grid;
        // Both uniform: the original arithmetic (bit for bit).
        let uniform = from == Grid::Uniform && to == Grid::Uniform;
        if m == 0 || m >= CAP || m_old == 0 {
            return Err(Error::Capacity {
                what: "ascent grid intervals",
                needed: m,
                capacity: CAP - 1,
            });
        }
        let tf = self.nodes[m_old][I_TF];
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
            let pos = if uniform {
                let t = t_from + tf_new * k as f64 / m as f64;
                t / tf * m_old as f64
            } else {
                let t = t_from + tf_new * to.node_time(k, m);
                from.sigma(t / tf) * m_old as f64
            };
            let pos = pos.clamp(0.0, m_old as f64);
            let i = (libm::floor(pos) as usize).min(m_old - 1);
            let w = pos - i as f64;
            self.nodes[k] = self.prev[1][i] * (1.0 - w) + self.prev[1][i + 1] * w;
            self.nodes[k][I_TF] = tf_new;
            // Controls live on interval midpoints (k < m) and the final node (k = m).
            let pc = if k == m {
                m_old as f64
            } else if uniform {
                let tc = t_from + tf_new * (k as f64 + 0.5) / m as f64;
                tc / tf * m_old as f64 - 0.5
            } else {
                let tc = t_from + tf_new * to.midpoint_time(k, m);
                from.sigma(tc / tf) * m_old as f64 - 0.5
            };
            let pc = pc.clamp(0.0, (m_old - 1) as f64);
            let j = (libm::floor(pc) as usize).min(m_old - 1);
            let wc = pc - j as f64;
            let (ca, cb) = (old_controls[j], old_controls[(j + 1).min(m_old - 1)]);
            let mut c = ca;
            c.alpha = ca.alpha + wc * (cb.alpha - ca.alpha);
            c.roll = ca.roll + wc * wrap(cb.roll - ca.roll);
            self.controls[k] = if k == m { old_controls[m_old] } else { c };
        }
        self.m = m;
        self.grid = to;
        self.reference[..=m].copy_from_slice(&self.controls[..=m]);
        Ok(())
    }
}
