//! The caller-owned workspace and the modified Newton iteration, Eq. (6.24) and Eq. (6.25).

use nalgebra::{SMatrix, SVector};

use super::block::{self, FactorError, Last, Stage};
use super::{BvpProblem, BvpReport, BvpSettings, BvpStatus, STALL_WINDOW_MAX};
use crate::Error;

const PHASE_EMPTY: u8 = 0;
const PHASE_RESIDUAL: u8 = 1;
const PHASE_ASSEMBLED: u8 = 2;
const PHASE_FACTORED: u8 = 3;
const PHASE_STEPPED: u8 = 4;

/// Storage of the finite-difference system for up to `MAX_M` intervals of an `N`-component problem.
///
/// The node values themselves stay in the caller's array (`M + 1` vectors); the workspace holds
/// the residuals, the Jacobian blocks and their factorization, the Newton step and the
/// line-search backup.
///
/// # Memory
/// Per interval: four `N x N` blocks, five `N`-vectors and `N` pivot indices, i.e.
/// `8 (4 N^2 + 5 N)` bytes, so `size_of::<Self>() = 8 MAX_M (4 N^2 + 5 N) + 8 (N^2 + 5 N) + 40`
/// bytes ([`BvpWorkspace::MEMORY_BYTES`]); e.g. 4.9 MB for the ascent's `N = 19`, `MAX_M = 400`. Large
/// workspaces do not fit on a thread stack: build them with [`BvpWorkspace::new_boxed`] (std) or
/// in a `static`.
#[derive(Debug, Clone)]
pub struct BvpWorkspace<const N: usize, const MAX_M: usize> {
    stages: [Stage<N>; MAX_M],
    last: Last<N>,
    m: usize,
    nl: usize,
    t0: f64,
    h: f64,
    phase: u8,
    /// The blocks hold a factorization of a Jacobian on this grid (`m`, `nl`, `t0`, `h`): what
    /// [`BvpSettings::reuse_factorization`] reuses. Cleared when a Jacobian sweep starts
    /// overwriting the blocks or the grid changes.
    factored: bool,
}

impl<const N: usize, const MAX_M: usize> Default for BvpWorkspace<N, MAX_M> {
    fn default() -> Self {
        Self::new()
    }
}

/// Why a residual sweep failed.
enum EvalFail {
    Problem(Error),
    NonFinite,
}

impl<const N: usize, const MAX_M: usize> BvpWorkspace<N, MAX_M> {
    /// Size of the workspace in bytes.
    pub const MEMORY_BYTES: usize = core::mem::size_of::<Self>();

    /// A zeroed workspace (by value: fine for small sizes or a `static`).
    pub const fn new() -> Self {
        Self {
            stages: [Stage::ZERO; MAX_M],
            last: Last::ZERO,
            m: 0,
            nl: 0,
            t0: 0.0,
            h: 0.0,
            phase: PHASE_EMPTY,
            factored: false,
        }
    }

    /// A zeroed workspace built directly on the heap (no large stack temporary).
    #[cfg(feature = "std")]
    pub fn new_boxed() -> std::boxed::Box<Self> {
        let layout = std::alloc::Layout::new::<Self>();
        if layout.size() == 0 {
            return std::boxed::Box::new(Self::new());
        }
        // SAFETY: every field is an f64, a usize, a u8 or an array/nalgebra static matrix of
        // them, so the all-zero bit pattern is a valid value (equal to `Self::new()`). The
        // pointer comes from the global allocator with `Self`'s layout and is non-null, as
        // `Box::from_raw` requires.
        unsafe {
            let p = std::alloc::alloc_zeroed(layout) as *mut Self;
            if p.is_null() {
                std::alloc::handle_alloc_error(layout);
            }
            std::boxed::Box::from_raw(p)
        }
    }

    /// Copies the used part of another workspace (e.g. to keep an assembled system).
    pub fn copy_from(&mut self, other: &Self) {
        let m = other.m.min(MAX_M);
        self.stages[..m].copy_from_slice(&other.stages[..m]);
        self.last = other.last;
        self.m = other.m;
        self.nl = other.nl;
        self.t0 = other.t0;
        self.h = other.h;
        self.phase = other.phase;
        self.factored = other.factored;
    }

    /// Number of intervals `M` of the last call (0 before any).
    pub fn intervals(&self) -> usize {
        self.m
    }

    /// Order of the assembled system, `N (M + 1)`.
    pub fn system_size(&self) -> usize {
        N * (self.m + 1)
    }

    /// Time of node `k` of the last call, Eq. (6.10).
    pub fn node_time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.h
    }

    /// Time of the midpoint of interval `k` (between nodes `k` and `k + 1`) of the last call.
    pub fn midpoint_time(&self, k: usize) -> f64 {
        self.t0 + (k as f64 + 0.5) * self.h
    }

    /// Checks the call's inputs and stores the grid.
    fn setup(&mut self, nl: usize, t0: f64, t1: f64, y: &[SVector<f64, N>]) -> Result<(), Error> {
        if N == 0 {
            return Err(Error::Invalid {
                what: "BVP state dimension N is zero",
            });
        }
        if y.len() < 2 {
            return Err(Error::Invalid {
                what: "BVP needs at least two nodes (one interval)",
            });
        }
        let m = y.len() - 1;
        if m > MAX_M {
            return Err(Error::Capacity {
                what: "BVP intervals",
                needed: m,
                capacity: MAX_M,
            });
        }
        if nl > N {
            return Err(Error::OutOfRange {
                what: "n_left",
                value: nl as f64,
                min: 0.0,
                max: N as f64,
            });
        }
        Error::finite("t0", t0)?;
        Error::finite("t1", t1)?;
        if t1 == t0 {
            return Err(Error::Invalid {
                what: "BVP interval is empty (t1 == t0)",
            });
        }
        if y.iter().any(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(Error::NonFinite {
                what: "BVP node values",
            });
        }
        let h = (t1 - t0) / m as f64;
        if m != self.m || nl != self.nl || t0 != self.t0 || h != self.h {
            self.factored = false;
        }
        self.m = m;
        self.nl = nl;
        self.t0 = t0;
        self.h = h;
        Error::finite("BVP step h", self.h)?;
        Ok(())
    }

    /// Residual sweep: fills `E` (and the Jacobian blocks if `jac`); returns `(max |E|, ||E||^2)`.
    /// `at_last`: `y` is where the last residual sweep was made (the Jacobian then comes from
    /// [`BvpProblem::rhs_jacobian_at_last_rhs`]).
    fn sweep<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        y: &[SVector<f64, N>],
        jac: bool,
        at_last: bool,
        calls: &mut usize,
    ) -> Result<(f64, f64), EvalFail> {
        let m = self.m;
        let nl = self.nl;
        let nr = N - nl;
        let h = self.h;
        let mut f = SVector::<f64, N>::zeros();
        let mut j = SMatrix::<f64, N, N>::zeros();
        let mut r = SVector::<f64, N>::zeros();
        let mut max = 0.0_f64;
        let mut sum = 0.0_f64;
        let id = SMatrix::<f64, N, N>::identity();

        // Left conditions, Eq. (6.13); their Jacobian is the block of Eq. (6.20).
        r.fill(0.0);
        j.fill(0.0);
        problem
            .left(&y[0], &mut r, &mut j)
            .map_err(EvalFail::Problem)?;
        self.last.el.fill(0.0);
        for i in 0..nl {
            self.last.el[i] = r[i];
            max = libm::fmax(max, libm::fabs(r[i]));
            sum += r[i] * r[i];
        }
        if jac {
            // The blocks are overwritten from here on.
            self.factored = false;
            let tl = &mut self.stages[0].tl;
            tl.fill(0.0);
            for i in 0..nl {
                for c in 0..N {
                    tl[(i, c)] = j[(i, c)];
                }
            }
        }
        // Interior, Eq. (6.12) at the midpoint.
        for k in 0..m {
            let t = self.t0 + (k as f64 + 0.5) * h;
            let ymid = (y[k] + y[k + 1]) * 0.5;
            // Zeroed over the slices (nalgebra's `fill` iterates entry by entry).
            f.as_mut_slice().fill(0.0);
            *calls += 1;
            if jac {
                j.as_mut_slice().fill(0.0);
                if at_last {
                    problem.rhs_jacobian_at_last_rhs(k, t, &ymid, &mut f, &mut j)
                } else {
                    problem.rhs_jacobian(k, t, &ymid, &mut f, &mut j)
                }
                .map_err(EvalFail::Problem)?;
                // Over the slice: nalgebra's matrix iterator costs ~30 instructions an entry.
                if j.as_slice().iter().any(|v| !v.is_finite()) {
                    return Err(EvalFail::NonFinite);
                }
                // Eq. (6.17), the linearization, with the blocks of Eq. (6.18): dE_{k+1}/dy_k and
                // dE_{k+1}/dy_{k+1} of the midpoint rule.
                // Entry by entry over the slices (the same operations as `-I - hJ`, `I - hJ`
                // with hJ = J (h/2); nalgebra's matrix operators iterate several times slower).
                let st = &mut self.stages[k];
                let half_h = 0.5 * h;
                let blocks = st.bl.as_mut_slice().iter_mut().zip(st.br.as_mut_slice());
                for ((bl, br), (&jv, &iv)) in blocks.zip(j.as_slice().iter().zip(id.as_slice())) {
                    let hj = jv * half_h;
                    *bl = -iv - hj;
                    *br = iv - hj;
                }
            } else {
                problem
                    .rhs(k, t, &ymid, &mut f)
                    .map_err(EvalFail::Problem)?;
            }
            // Eq. (6.12) (Eq. (6.11) with the midpoint corrected).
            let e = y[k + 1] - y[k] - f * h;
            for v in e.iter() {
                max = libm::fmax(max, libm::fabs(*v));
                sum += v * v;
            }
            self.stages[k].e = e;
        }
        // Right conditions, Eq. (6.14); their Jacobian is the block of Eq. (6.22).
        r.fill(0.0);
        j.fill(0.0);
        problem
            .right(&y[m], &mut r, &mut j)
            .map_err(EvalFail::Problem)?;
        self.last.er.fill(0.0);
        for i in 0..nr {
            self.last.er[i] = r[i];
            max = libm::fmax(max, libm::fabs(r[i]));
            sum += r[i] * r[i];
        }
        if jac {
            self.last.m.fill(0.0);
            for i in 0..nr {
                for c in 0..N {
                    self.last.m[(nl + i, c)] = j[(i, c)];
                }
            }
            let lm = &self.last.m;
            let tl = &self.stages[0].tl;
            if lm.iter().chain(tl.iter()).any(|v| !v.is_finite()) {
                return Err(EvalFail::NonFinite);
            }
        }
        if !sum.is_finite() || !max.is_finite() {
            return Err(EvalFail::NonFinite);
        }
        Ok((max, sum))
    }

    /// Evaluates the residual `E(Y)` of Eq. (6.15) (Eq. (6.12) to Eq. (6.14)) at the nodes `y`
    /// (`M + 1` of them) on `[t0, t1]` without solving; returns `max |E|`. Read it with
    /// [`Self::for_each_residual`].
    pub fn residual<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        t0: f64,
        t1: f64,
        y: &[SVector<f64, N>],
    ) -> Result<f64, Error> {
        self.evaluate(problem, t0, t1, y, false)
    }

    /// Evaluates the residual and assembles the Jacobian `dE/dY` at `y`; returns `max |E|`.
    /// Read them with [`Self::for_each_residual`] and [`Self::for_each_jacobian_entry`].
    pub fn assemble<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        t0: f64,
        t1: f64,
        y: &[SVector<f64, N>],
    ) -> Result<f64, Error> {
        self.evaluate(problem, t0, t1, y, true)
    }

    fn evaluate<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        t0: f64,
        t1: f64,
        y: &[SVector<f64, N>],
        jacobian: bool,
    ) -> Result<f64, Error> {
        self.setup(problem.n_left(), t0, t1, y)?;
        self.phase = PHASE_EMPTY;
        let mut calls = 0;
        match self.sweep(problem, y, jacobian, false, &mut calls) {
            Ok((max, _)) => {
                self.phase = if jacobian {
                    PHASE_ASSEMBLED
                } else {
                    PHASE_RESIDUAL
                };
                Ok(max)
            }
            Err(EvalFail::Problem(e)) => Err(e),
            Err(EvalFail::NonFinite) => Err(Error::NonFinite {
                what: if jacobian {
                    "BVP Jacobian"
                } else {
                    "BVP residual"
                },
            }),
        }
    }

    /// Calls `f(row, value)` for every residual row in the staircase order of Fig. 6.1 (left
    /// conditions, `E_1 .. E_M`, right conditions). Does nothing before a residual evaluation.
    pub fn for_each_residual(&self, mut f: impl FnMut(usize, f64)) {
        if self.phase == PHASE_EMPTY {
            return;
        }
        let (m, nl) = (self.m, self.nl);
        for i in 0..nl {
            f(i, self.last.el[i]);
        }
        for k in 0..m {
            for i in 0..N {
                f(nl + k * N + i, self.stages[k].e[i]);
            }
        }
        for i in 0..N - nl {
            f(nl + m * N + i, self.last.er[i]);
        }
    }

    /// Calls `f(row, column, value)` for every entry of the assembled Jacobian's nonzero blocks
    /// (columns: node-major, `k N + j`). Only valid between [`Self::assemble`] and
    /// [`Self::newton_step`], which factors it in place; otherwise returns an error.
    pub fn for_each_jacobian_entry(
        &self,
        mut f: impl FnMut(usize, usize, f64),
    ) -> Result<(), Error> {
        if self.phase != PHASE_ASSEMBLED {
            return Err(Error::Invalid {
                what: "BVP Jacobian not assembled (or already factored)",
            });
        }
        let (m, nl) = (self.m, self.nl);
        for i in 0..nl {
            for c in 0..N {
                f(i, c, self.stages[0].tl[(i, c)]);
            }
        }
        for k in 0..m {
            let st = &self.stages[k];
            for i in 0..N {
                for c in 0..N {
                    f(nl + k * N + i, k * N + c, st.bl[(i, c)]);
                    f(nl + k * N + i, (k + 1) * N + c, st.br[(i, c)]);
                }
            }
        }
        for i in 0..N - nl {
            for c in 0..N {
                f(nl + m * N + i, m * N + c, self.last.m[(nl + i, c)]);
            }
        }
        Ok(())
    }

    /// Factors the assembled Jacobian (block elimination) and solves `J dY = -E` for the Newton
    /// step; read it with [`Self::step`].
    pub fn newton_step(&mut self) -> Result<(), Error> {
        if self.phase != PHASE_ASSEMBLED {
            return Err(Error::Invalid {
                what: "BVP Jacobian not assembled",
            });
        }
        self.phase = PHASE_FACTORED;
        match self.factor_and_solve() {
            Ok(()) => {
                self.phase = PHASE_STEPPED;
                Ok(())
            }
            Err(FactorError::Singular) => Err(Error::Invalid {
                what: "BVP Jacobian is singular",
            }),
            Err(FactorError::NonFinite) => Err(Error::NonFinite {
                what: "BVP Newton step",
            }),
        }
    }

    /// After [`Self::newton_step`]: the residual of `problem` at `y` (the same grid) solved
    /// with the factorization kept, the chord step `J0 dY = -E(Y)`; read it with
    /// [`Self::step`]. One factorization then serves several problems near the factored one.
    pub fn chord_step<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        t0: f64,
        t1: f64,
        y: &[SVector<f64, N>],
    ) -> Result<(), Error> {
        let same_grid = y.len() == self.m + 1
            && problem.n_left() == self.nl
            && t0 == self.t0
            && self.h == (t1 - t0) / self.m as f64;
        if self.phase != PHASE_STEPPED || !same_grid {
            return Err(Error::Invalid {
                what: "BVP chord step without a factored Jacobian on this grid",
            });
        }
        let mut calls = 0;
        // A residual sweep leaves the factored blocks as they are (as the solver's chord
        // iterations rely on).
        match self.sweep(problem, y, false, false, &mut calls) {
            Ok(_) => {}
            Err(EvalFail::Problem(e)) => return Err(e),
            Err(EvalFail::NonFinite) => {
                return Err(Error::NonFinite {
                    what: "BVP residual",
                })
            }
        }
        if !block::solve(&mut self.stages[..self.m], &mut self.last, self.nl) {
            return Err(Error::NonFinite {
                what: "BVP chord step",
            });
        }
        self.phase = PHASE_STEPPED;
        Ok(())
    }

    /// After [`Self::newton_step`]: the step `J0 dY = -E` of a residual that is zero in the
    /// interior, `el` in the left rows (`0..n_left`) and `er` in the right ones (rows
    /// `0..N - n_left` of `er`): how the chord step changes when only the boundary conditions
    /// move (the interior residuals are the same, so no sweep). Read it with [`Self::step`];
    /// the stored residual is then that one.
    pub fn boundary_step(
        &mut self,
        el: &SVector<f64, N>,
        er: &SVector<f64, N>,
    ) -> Result<(), Error> {
        if self.phase != PHASE_STEPPED {
            return Err(Error::Invalid {
                what: "BVP boundary step without a factored Jacobian",
            });
        }
        let (m, nl) = (self.m, self.nl);
        for st in &mut self.stages[..m] {
            st.e.fill(0.0);
        }
        self.last.el.fill(0.0);
        self.last.er.fill(0.0);
        for i in 0..nl {
            self.last.el[i] = el[i];
        }
        for i in 0..N - nl {
            self.last.er[i] = er[i];
        }
        if self
            .last
            .el
            .iter()
            .chain(self.last.er.iter())
            .any(|v| !v.is_finite())
            || !block::solve(&mut self.stages[..m], &mut self.last, nl)
        {
            return Err(Error::NonFinite {
                what: "BVP boundary step",
            });
        }
        Ok(())
    }

    fn factor_and_solve(&mut self) -> Result<(), FactorError> {
        let (m, nl) = (self.m, self.nl);
        // The linear system of Eq. (6.19), Eq. (6.21) and Eq. (6.23) for the Newton step.
        block::factor(&mut self.stages[..m], &mut self.last, nl)?;
        self.factored = true;
        if block::solve(&mut self.stages[..m], &mut self.last, nl) {
            Ok(())
        } else {
            Err(FactorError::NonFinite)
        }
    }

    /// The Newton step at node `k` (`0..=M`) after [`Self::newton_step`] or a solve iteration.
    pub fn step(&self, k: usize) -> Option<&SVector<f64, N>> {
        if self.phase != PHASE_STEPPED {
            None
        } else if k < self.m {
            Some(&self.stages[k].dy)
        } else if k == self.m {
            Some(&self.last.dy)
        } else {
            None
        }
    }

    /// Residual `E_{k+1}` of interval `k` (`0..M`), Eq. (6.12), from the last evaluation.
    pub fn interval_residual(&self, k: usize) -> Option<&SVector<f64, N>> {
        if self.phase == PHASE_EMPTY || k >= self.m {
            None
        } else {
            Some(&self.stages[k].e)
        }
    }

    fn backup(&mut self, y: &[SVector<f64, N>]) {
        let m = self.m;
        for (st, yk) in self.stages[..m].iter_mut().zip(y) {
            st.y_old = *yk;
        }
        self.last.y_old = y[m];
    }

    fn restore(&self, y: &mut [SVector<f64, N>]) {
        let m = self.m;
        for (yk, st) in y.iter_mut().zip(&self.stages[..m]) {
            *yk = st.y_old;
        }
        y[m] = self.last.y_old;
    }

    /// `y = y_old + sigma dy`.
    fn trial(&self, y: &mut [SVector<f64, N>], sigma: f64) {
        // Eq. (6.24): Y_j = Y_{j-1} + sigma dY.
        let m = self.m;
        for (yk, st) in y.iter_mut().zip(&self.stages[..m]) {
            *yk = st.y_old + st.dy * sigma;
        }
        y[m] = self.last.y_old + self.last.dy * sigma;
    }

    /// Residual sweep recording counts in the report.
    fn eval<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        y: &[SVector<f64, N>],
        rep: &mut BvpReport,
    ) -> Option<(f64, f64)> {
        rep.residual_evaluations += 1;
        match self.sweep(problem, y, false, false, &mut rep.rhs_calls) {
            Ok(v) => Some(v),
            Err(EvalFail::Problem(e)) => {
                rep.problem_error = Some(e);
                None
            }
            Err(EvalFail::NonFinite) => None,
        }
    }

    /// Puts back the last accepted iterate and re-evaluates there, so the problem's per-interval
    /// caches and the stored residual match the returned nodes.
    fn restore_and_finish<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        y: &mut [SVector<f64, N>],
        rep: &mut BvpReport,
        status: BvpStatus,
    ) -> BvpReport {
        self.restore(y);
        if let Some((max, _)) = self.eval(problem, y, rep) {
            rep.residual = max;
        }
        self.phase = PHASE_RESIDUAL;
        rep.status = status;
        *rep
    }

    /// Solves the BVP on `[t0, t1]` by modified Newton with step halving, Eq. (6.24) and
    /// Eq. (6.25).
    ///
    /// `y` holds the `M + 1` node values (`1 <= M <= MAX_M`): the initial guess on entry, the
    /// last accepted iterate on return (never a non-finite one). Bad settings or inputs are an
    /// `Err`; a solve that ran returns a report whose status says how it ended. Does not allocate.
    pub fn solve<P: BvpProblem<N>>(
        &mut self,
        problem: &mut P,
        t0: f64,
        t1: f64,
        y: &mut [SVector<f64, N>],
        settings: &BvpSettings<N>,
    ) -> Result<BvpReport, Error> {
        settings.validate()?;
        self.setup(problem.n_left(), t0, t1, y)?;
        self.phase = PHASE_EMPTY;
        let mut rep = BvpReport::new(BvpStatus::MaxIterations);
        let (mut rmax, mut phi) = match self.eval(problem, y, &mut rep) {
            Some(v) => v,
            None => {
                rep.status = BvpStatus::NonFinite;
                return Ok(rep);
            }
        };
        self.phase = PHASE_RESIDUAL;
        rep.residual = rmax;
        rep.record(rmax);
        self.backup(y);
        // Iterations since the last fresh Jacobian.
        let mut since_fresh = usize::MAX;
        // A factorization kept from an earlier solve on this grid (a stale Jacobian) serves the
        // first iteration when asked for: the real-time iteration's step.
        let stale_first = settings.reuse_factorization && self.factored;
        // `y` was put back after a refused reused step without a sweep there: the problem's
        // per-interval caches are the refused trial's, so the fresh Jacobian sweep evaluates
        // from scratch (and gives the residual the restore sweep would have).
        let mut restored = false;
        // max |E| after the last accepted iterations (a ring; entry 0 the initial guess's),
        // for the stall test.
        let mut past = [0.0_f64; STALL_WINDOW_MAX + 1];
        past[0] = rmax;
        let mut accepted_count = 0_usize;
        let mut it = 0;
        while it < settings.max_iterations {
            rep.iterations = it + 1;
            let stale = it == 0 && stale_first && !rep.stale_refused;
            let reuse = stale || since_fresh < settings.chord_iterations;
            if reuse {
                // Chord step: the stored factorization with the residual of the accepted iterate.
                since_fresh = since_fresh.saturating_add(1);
                if !block::solve(&mut self.stages[..self.m], &mut self.last, self.nl) {
                    return Ok(self.restore_and_finish(problem, y, &mut rep, BvpStatus::NonFinite));
                }
                self.phase = PHASE_STEPPED;
            } else {
                since_fresh = 0;
                // Jacobian at the accepted iterate (the backup equals y here), which is where
                // the last residual sweep was made (the initial one or the accepted trial's)
                // unless `restored`.
                rep.jacobian_calls += self.m;
                let mut unused = 0;
                match self.sweep(problem, y, true, !restored, &mut unused) {
                    Ok((rm, ph)) => {
                        self.phase = PHASE_ASSEMBLED;
                        if restored {
                            (rmax, phi) = (rm, ph);
                            restored = false;
                        }
                    }
                    Err(fail) => {
                        if let EvalFail::Problem(e) = fail {
                            rep.problem_error = Some(e);
                        }
                        return Ok(self.restore_and_finish(
                            problem,
                            y,
                            &mut rep,
                            BvpStatus::NonFinite,
                        ));
                    }
                }
                self.phase = PHASE_FACTORED;
                match self.factor_and_solve() {
                    Ok(()) => self.phase = PHASE_STEPPED,
                    Err(FactorError::Singular) => {
                        return Ok(self.restore_and_finish(
                            problem,
                            y,
                            &mut rep,
                            BvpStatus::SingularJacobian,
                        ))
                    }
                    Err(FactorError::NonFinite) => {
                        return Ok(self.restore_and_finish(
                            problem,
                            y,
                            &mut rep,
                            BvpStatus::NonFinite,
                        ))
                    }
                }
            }
            // Scaled step size and the uniform shortening for max_step.
            let mut s = 0.0_f64;
            let mut sigma0 = 1.0_f64;
            for k in 0..=self.m {
                let d = if k < self.m {
                    &self.stages[k].dy
                } else {
                    &self.last.dy
                };
                for jc in 0..N {
                    let a = libm::fabs(d[jc]);
                    s = libm::fmax(s, a / settings.scale[jc]);
                    if a > settings.max_step[jc] {
                        sigma0 = libm::fmin(sigma0, settings.max_step[jc] / a);
                    }
                }
            }
            rep.last_step = s;
            let small = rmax <= settings.tol_residual && s <= settings.tol_step;
            // Step halving, Eq. (6.25): the first sigma = 2^-i that decreases ||E||^2.
            let mut accepted = None;
            let mut sigma = sigma0;
            let halvings = if stale {
                settings.max_halvings.min(settings.stale_max_halvings)
            } else {
                settings.max_halvings
            };
            for i in 0..=halvings {
                self.trial(y, sigma);
                if let Some((rm, ph)) = self.eval(problem, y, &mut rep) {
                    if small && rm <= settings.tol_residual {
                        accepted = Some((rm, ph, sigma));
                        rep.halvings += i;
                        break;
                    }
                    if ph < phi {
                        // The stale step's monitor judges the first decreasing trial.
                        if !stale
                            || (rm <= settings.stale_max_residual
                                && rm <= settings.stale_contraction * rmax)
                        {
                            accepted = Some((rm, ph, sigma));
                            rep.halvings += i;
                        }
                        break;
                    }
                }
                if small {
                    // Already converged; a worse full step is simply not taken.
                    break;
                }
                sigma *= 0.5;
            }
            match accepted {
                Some((rm, ph, sg)) => {
                    rmax = rm;
                    phi = ph;
                    rep.residual = rm;
                    rep.record(rm);
                    self.phase = PHASE_RESIDUAL;
                    if small || (rm <= settings.tol_residual && sg * s <= settings.tol_step) {
                        rep.status = BvpStatus::Converged;
                        return Ok(rep);
                    }
                    self.backup(y);
                    accepted_count += 1;
                    let w = settings.stall_window;
                    let ring = STALL_WINDOW_MAX + 1;
                    if w > 0
                        && accepted_count >= w
                        && rm > settings.stall_factor * past[(accepted_count - w) % ring]
                    {
                        rep.status = BvpStatus::Stalled;
                        return Ok(rep);
                    }
                    past[accepted_count % ring] = rm;
                }
                None if reuse && !small => {
                    // The stale Jacobian's step failed: back to the accepted iterate, fresh
                    // Jacobian (in this iteration for the stale step, else in the next one).
                    self.restore(y);
                    since_fresh = usize::MAX;
                    if stale {
                        rep.stale_refused = true;
                        restored = true;
                        continue;
                    }
                    if it + 1 < settings.max_iterations {
                        restored = true;
                    } else if self.eval(problem, y, &mut rep).is_none() {
                        return Ok(self.restore_and_finish(
                            problem,
                            y,
                            &mut rep,
                            BvpStatus::NonFinite,
                        ));
                    }
                }
                None => {
                    let status = if small {
                        BvpStatus::Converged
                    } else {
                        BvpStatus::LineSearchStalled
                    };
                    return Ok(self.restore_and_finish(problem, y, &mut rep, status));
                }
            }
            it += 1;
        }
        rep.status = BvpStatus::MaxIterations;
        Ok(rep)
    }
}
