//! Gaussian elimination with partial pivoting for the staircase (almost-block-diagonal) Jacobian
//! of Fig. 6.1.
//!
//! Rows are ordered: `n_left` left conditions, `E_1 .. E_M` (`N` rows each), `N - n_left` right
//! conditions; unknowns are `dy_0 .. dy_M`. Eliminating the `N` columns of node `k` only involves
//! the `n_left` rows left over from node `k - 1` and the `N` rows of `E_{k+1}` (the "window"),
//! and it fills only the columns of node `k + 1`. So ordinary row-pivoted elimination run window
//! by window is exactly partial pivoting on the full matrix (de Boor's SOLVEBLOK), with no fill
//! outside the window: `O(M N^3)` work, `4 M N^2` numbers of storage. The text's `solvde`
//! (Numerical Recipes) pivots only inside fixed blocks; this does the same job with the usual
//! partial-pivoting stability.

use nalgebra::{SMatrix, SVector};

/// Relative pivot threshold: a pivot below this times the largest entry of its column in the
/// window (before elimination) marks the Jacobian as singular.
pub(crate) const PIVOT_TOL: f64 = 1e-13;

/// Why a factorization failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FactorError {
    /// A pivot vanished.
    Singular,
    /// A NaN or infinity in the matrix.
    NonFinite,
}

/// The window of node `k` (`0 <= k < M`) and the per-node vectors.
///
/// Window rows `0..n_left` are the "top" rows (`tl | tr`): the left conditions for `k = 0`, the
/// rows left over from window `k - 1` otherwise. Window rows `n_left..n_left + N` are the rows of
/// `E_{k+1}` (`bl | br`, i.e. `dE/dy_k | dE/dy_{k+1}` after assembly). Left columns belong to node
/// `k`, right columns to node `k + 1`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stage<const N: usize> {
    pub tl: SMatrix<f64, N, N>,
    pub tr: SMatrix<f64, N, N>,
    pub bl: SMatrix<f64, N, N>,
    pub br: SMatrix<f64, N, N>,
    /// Row swapped with window row `j` at elimination step `j`.
    pub piv: [usize; N],
    /// Residual `E_{k+1}` of interval `k`, Eq. (6.12).
    pub e: SVector<f64, N>,
    /// Right-hand side of the `N` pivot rows after forward elimination.
    pub c: SVector<f64, N>,
    /// Node `k` of the last accepted iterate (line-search backup).
    pub y_old: SVector<f64, N>,
    /// Newton step at node `k`.
    pub dy: SVector<f64, N>,
}

/// The last window (node `M`): `n_left` rows left over from window `M - 1`, then the right conditions.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Last<const N: usize> {
    pub m: SMatrix<f64, N, N>,
    pub piv: [usize; N],
    /// Left residuals (rows `0..n_left`), Eq. (6.13).
    pub el: SVector<f64, N>,
    /// Right residuals (rows `0..N - n_left`), Eq. (6.14).
    pub er: SVector<f64, N>,
    pub y_old: SVector<f64, N>,
    pub dy: SVector<f64, N>,
}

const fn zm<const N: usize>() -> SMatrix<f64, N, N> {
    SMatrix::from_array_storage(nalgebra::ArrayStorage([[0.0; N]; N]))
}

const fn zv<const N: usize>() -> SVector<f64, N> {
    SVector::from_array_storage(nalgebra::ArrayStorage([[0.0; N]; 1]))
}

impl<const N: usize> Stage<N> {
    pub(crate) const ZERO: Self = Self {
        tl: zm(),
        tr: zm(),
        bl: zm(),
        br: zm(),
        piv: [0; N],
        e: zv(),
        c: zv(),
        y_old: zv(),
        dy: zv(),
    };
}

impl<const N: usize> Last<N> {
    pub(crate) const ZERO: Self = Self {
        m: zm(),
        piv: [0; N],
        el: zv(),
        er: zv(),
        y_old: zv(),
        dy: zv(),
    };
}

/// `max(m, |v|)`, ignoring a NaN `v` as `fmax` does (a compare, not a libm call).
#[inline(always)]
fn max_abs(m: f64, v: f64) -> f64 {
    let a = libm::fabs(v);
    if a > m {
        a
    } else {
        m
    }
}

/// Largest absolute entry of column `j` over rows `0..rows` of a window accessor.
fn col_max(rows: usize, j: usize, get: impl Fn(usize, usize) -> f64) -> f64 {
    let mut m = 0.0_f64;
    for r in 0..rows {
        m = max_abs(m, get(r, j));
    }
    m
}

/// Checks a pivot against its column scale.
fn check_pivot(p: f64, scale: f64) -> Result<(), FactorError> {
    if !p.is_finite() || !scale.is_finite() {
        Err(FactorError::NonFinite)
    } else if scale == 0.0 || libm::fabs(p) <= PIVOT_TOL * scale {
        Err(FactorError::Singular)
    } else {
        Ok(())
    }
}

/// Column `c` of a column-major `N x N` block, mutable.
#[inline]
fn col_mut<const N: usize>(a: &mut SMatrix<f64, N, N>, c: usize) -> &mut [f64] {
    &mut a.as_mut_slice()[c * N..(c + 1) * N]
}

/// Column `c` of a column-major `N x N` block.
#[inline]
fn col<const N: usize>(a: &SMatrix<f64, N, N>, c: usize) -> &[f64] {
    &a.as_slice()[c * N..(c + 1) * N]
}

/// One window in row-major order: rows of `tl | tr` (block 0), then rows of `bl | br`
/// (block 1). The elimination's row updates then run over contiguous memory; the arithmetic is
/// the row-by-row elimination's, operation for operation.
struct RowWindow<const N: usize> {
    l: [[[f64; N]; N]; 2],
    r: [[[f64; N]; N]; 2],
}

impl<const N: usize> RowWindow<N> {
    /// Block and local row of window row `i`.
    #[inline]
    fn at(nl: usize, i: usize) -> (usize, usize) {
        if i < nl {
            (0, i)
        } else {
            (1, i - nl)
        }
    }

    /// Left part (node k's columns) of window row `i`.
    #[inline]
    fn left(&self, nl: usize, i: usize) -> &[f64; N] {
        let (b, r) = Self::at(nl, i);
        &self.l[b][r]
    }

    /// Swaps window rows `j < p`.
    fn swap(&mut self, nl: usize, j: usize, p: usize) {
        let ((bj, rj), (bp, rp)) = (Self::at(nl, j), Self::at(nl, p));
        for half in [&mut self.l, &mut self.r] {
            if bj == bp {
                half[bj].swap(rj, rp);
            } else {
                let (top, bottom) = half.split_at_mut(1);
                core::mem::swap(&mut top[0][rj], &mut bottom[0][rp]);
            }
        }
    }

    const ZERO: Self = Self {
        l: [[[0.0; N]; N]; 2],
        r: [[[0.0; N]; N]; 2],
    };

    /// Loads window `st` (rows `nl..N` of block 0 are not part of it and keep what they held).
    fn load(&mut self, st: &Stage<N>, nl: usize) {
        let w = self;
        for c in 0..N {
            let (tl, tr) = (col(&st.tl, c), col(&st.tr, c));
            let (bl, br) = (col(&st.bl, c), col(&st.br, c));
            for r in 0..nl {
                w.l[0][r][c] = tl[r];
                w.r[0][r][c] = tr[r];
            }
            for r in 0..N {
                w.l[1][r][c] = bl[r];
                w.r[1][r][c] = br[r];
            }
        }
    }

    fn store(&self, st: &mut Stage<N>, nl: usize) {
        for c in 0..N {
            let tl = col_mut(&mut st.tl, c);
            for r in 0..nl {
                tl[r] = self.l[0][r][c];
            }
            let tr = col_mut(&mut st.tr, c);
            for r in 0..nl {
                tr[r] = self.r[0][r][c];
            }
            let bl = col_mut(&mut st.bl, c);
            for r in 0..N {
                bl[r] = self.l[1][r][c];
            }
            let br = col_mut(&mut st.br, c);
            for r in 0..N {
                br[r] = self.r[1][r][c];
            }
        }
    }
}

crate::cpu::avx2_copy! {
    /// Factors the assembled staircase in place. `stages.len()` is `M >= 1`.
    ///
    /// Expects `stages[0].tl` rows `0..nl` = left-condition Jacobian, `stages[k].bl | br` =
    /// `dE_{k+1}/dy_k | dE_{k+1}/dy_{k+1}`, `last.m` rows `nl..N` = right-condition Jacobian.
    pub(crate) fn factor[const N: usize](
        stages: &mut [Stage<N>],
        last: &mut Last<N>,
        nl: usize,
    ) -> Result<(), FactorError> = factor_body[N]
}

/// [`factor`]'s body (inlined into both of its copies).
#[inline(always)]
fn factor_body<const N: usize>(
    stages: &mut [Stage<N>],
    last: &mut Last<N>,
    nl: usize,
) -> Result<(), FactorError> {
    let m = stages.len();
    let rows = nl + N;
    stages[0].tr = zm();
    // One window buffer for all windows (zeroed once, not per window).
    let mut w = RowWindow::<N>::ZERO;
    for k in 0..m {
        let st = &mut stages[k];
        w.load(st, nl);
        // Column scales of node k's columns (rows in order, as `col_max` takes them).
        let mut scale = [0.0_f64; N];
        for r in 0..rows {
            for (s, &v) in scale.iter_mut().zip(w.left(nl, r)) {
                *s = max_abs(*s, v);
            }
        }
        for j in 0..N {
            // Partial pivoting over the window rows not yet used (in row order: the first of
            // equal magnitudes wins), the top block's rows then the bottom block's.
            let mut p = j;
            let mut best = libm::fabs(w.left(nl, j)[j]);
            for r in j + 1..nl {
                let v = libm::fabs(w.l[0][r][j]);
                if v > best {
                    best = v;
                    p = r;
                }
            }
            for r in (j + 1).max(nl) - nl..N {
                let v = libm::fabs(w.l[1][r][j]);
                if v > best {
                    best = v;
                    p = nl + r;
                }
            }
            st.piv[j] = p;
            if p != j {
                w.swap(nl, j, p);
            }
            let pivot = w.left(nl, j)[j];
            check_pivot(pivot, scale[j])?;
            let (bj, rj) = RowWindow::<N>::at(nl, j);
            let pl = w.l[bj][rj];
            let pr = w.r[bj][rj];
            let inv = 1.0 / pivot;
            // Rows below the pivot, each updated on its own: the top block's rows j+1..nl,
            // then the bottom block's.
            let first = [(j + 1).min(nl), (j + 1).max(nl) - nl];
            let last = [nl, N];
            for b in 0..2 {
                for ri in first[b]..last[b] {
                    let row = &mut w.l[b][ri];
                    let l = row[j] * inv;
                    row[j] = l;
                    if l != 0.0 {
                        for (a, &q) in row[j + 1..].iter_mut().zip(&pl[j + 1..]) {
                            *a -= l * q;
                        }
                        for (a, &q) in w.r[b][ri].iter_mut().zip(&pr) {
                            *a -= l * q;
                        }
                    }
                }
            }
        }
        w.store(st, nl);
        // The pivot rows' U and R parts as whole N x N blocks: bottom pivot rows (`bl`, `br`
        // rows 0..N-nl) copied under the top ones, into rows nl..N of `tl` and `tr`, which no
        // window reads (a window's top rows are rows 0..nl), so the back substitution runs
        // over fixed-size blocks.
        for c in 0..N {
            for r in nl..N {
                st.tl[(r, c)] = st.bl[(r - nl, c)];
                st.tr[(r, c)] = st.br[(r - nl, c)];
            }
        }
        // Window rows N..nl+N (= bottom rows N-nl..N) now have zeros in node k's columns; their
        // node-(k+1) columns are the top rows of the next window.
        let left_over = stages[k].br;
        let dst: &mut SMatrix<f64, N, N> = if k + 1 < m {
            // The next window's top rows have nothing in node k+2's columns (rows 0..nl of
            // `tr`; the window reads no others).
            for c in 0..N {
                col_mut(&mut stages[k + 1].tr, c)[..nl].fill(0.0);
            }
            &mut stages[k + 1].tl
        } else {
            &mut last.m
        };
        for r in 0..nl {
            for c in 0..N {
                dst[(r, c)] = left_over[(N - nl + r, c)];
            }
        }
    }
    // The last window: a plain N x N partially pivoted LU.
    let a = &mut last.m;
    let mut scale = [0.0_f64; N];
    for (j, s) in scale.iter_mut().enumerate() {
        *s = col_max(N, j, |r, c| a[(r, c)]);
    }
    for j in 0..N {
        let mut p = j;
        let mut best = libm::fabs(a[(j, j)]);
        for r in j + 1..N {
            let v = libm::fabs(a[(r, j)]);
            if v > best {
                best = v;
                p = r;
            }
        }
        last.piv[j] = p;
        if p != j {
            a.swap_rows(j, p);
        }
        let pivot = a[(j, j)];
        check_pivot(pivot, scale[j])?;
        let inv = 1.0 / pivot;
        for i in j + 1..N {
            let l = a[(i, j)] * inv;
            a[(i, j)] = l;
            if l != 0.0 {
                for c in j + 1..N {
                    a[(i, c)] -= l * a[(j, c)];
                }
            }
        }
    }
    Ok(())
}

crate::cpu::avx2_copy! {
    /// Solves the factored system for the Newton step `dy` with right-hand side `-E` (residuals in
    /// `last.el`, `stages[k].e`, `last.er`). Returns `false` if the step is not finite.
    pub(crate) fn solve[const N: usize](
        stages: &mut [Stage<N>],
        last: &mut Last<N>,
        nl: usize,
    ) -> bool = solve_body[N]
}

/// [`solve`]'s body (inlined into both of its copies).
#[inline(always)]
fn solve_body<const N: usize>(stages: &mut [Stage<N>], last: &mut Last<N>, nl: usize) -> bool {
    let m = stages.len();
    // The window's right-hand side in one buffer: its rows (the `nl` carried over, then the N
    // of E_{k+1}) at positions N - nl .. 2N, so window row r is `win[r]` (swaps and updates
    // index it directly).
    let mut buf = [[0.0_f64; N]; 2];
    let lo = N - nl;
    for (w, &e) in buf.as_flattened_mut()[lo..N].iter_mut().zip(last.el.iter()) {
        *w = -e;
    }
    for st in stages.iter_mut() {
        let flat = buf.as_flattened_mut();
        for (w, &e) in flat[N..].iter_mut().zip(st.e.iter()) {
            *w = -e;
        }
        let win = &mut flat[lo..];
        // The factorization swapped whole rows (its multipliers too): P first, then L.
        for j in 0..N {
            let p = st.piv[j];
            if p != j {
                win.swap(j, p);
            }
        }
        for j in 0..N {
            let wj = win[j];
            if wj != 0.0 {
                // Rows j+1..nl (the top block, `tl`'s column j), then rows max(j+1, nl)..nl+N
                // (the bottom block, `bl`'s column j): contiguous columns, so this vectorizes.
                if j + 1 < nl {
                    let ct = &col(&st.tl, j)[j + 1..nl];
                    for (t, &c) in win[j + 1..nl].iter_mut().zip(ct) {
                        *t -= c * wj;
                    }
                }
                let b0 = (j + 1).max(nl) - nl;
                let cb = &col(&st.bl, j)[b0..N];
                for (b, &c) in win[nl + b0..nl + N].iter_mut().zip(cb) {
                    *b -= c * wj;
                }
            }
        }
        st.c.as_mut_slice().copy_from_slice(&win[..N]);
        // Window rows N..N+nl are the next window's top rows.
        flat.copy_within(2 * N - nl..2 * N, lo);
    }
    // Last window: rows [left-over (nl); right conditions (N - nl)].
    let mut x = zv::<N>();
    x.as_mut_slice()[..nl].copy_from_slice(&buf.as_flattened()[lo..N]);
    for r in nl..N {
        x[r] = -last.er[r - nl];
    }
    let a = &last.m;
    for j in 0..N {
        let p = last.piv[j];
        if p != j {
            x.swap_rows(j, p);
        }
    }
    for j in 0..N {
        let xj = x[j];
        for i in j + 1..N {
            x[i] -= a[(i, j)] * xj;
        }
    }
    for j in (0..N).rev() {
        let mut s = x[j];
        for c in j + 1..N {
            s -= a[(j, c)] * x[c];
        }
        x[j] = s / a[(j, j)];
    }
    last.dy = x;
    let mut finite = x.iter().all(|v| v.is_finite());
    // Back substitution through the windows: U_k dy_k = c_k - R_k dy_{k+1}.
    let mut next = x;
    for k in (0..m).rev() {
        let st = &mut stages[k];
        let mut rhs = st.c;
        // R_k dy_{k+1}, row sums accumulated over c in order (as a row-by-row dot product),
        // column by column over contiguous storage (R_k is `tr`, rows nl..N copied in by the
        // factorization).
        let mut s = [0.0_f64; N];
        for (c, &nc) in next.iter().enumerate() {
            for (sr, &a) in s.iter_mut().zip(col(&st.tr, c)) {
                *sr += a * nc;
            }
        }
        for r in 0..N {
            rhs[r] -= s[r];
        }
        // U_k is `tl`'s upper triangle (rows nl..N copied in by the factorization).
        for j in (0..N).rev() {
            let mut s = rhs[j];
            for c in j + 1..N {
                s -= st.tl[(j, c)] * rhs[c];
            }
            rhs[j] = s / st.tl[(j, j)];
        }
        finite &= rhs.iter().all(|v| v.is_finite());
        st.dy = rhs;
        next = rhs;
    }
    finite
}
