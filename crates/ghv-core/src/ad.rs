//! Second-order forward-mode automatic differentiation.
//!
//! [`Jet<N>`] carries a value with its gradient and Hessian in `N` independent variables. The
//! models (atmosphere, aerodynamics, engine) return their outputs as jets in their own few inputs
//! (altitude; Mach and alpha; ...), and the optimal-control code composes them with [`Jet::chain`]
//! into jets in the state and control, so the costate equations (`-dH/dx`) and their Jacobians
//! come out without a hand derivation. That is the change the dissertation's Sec. 6.6 asks for
//! when another vehicle or engine is plugged in: none.

use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A value with its gradient and (symmetric) Hessian in `N` variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<const N: usize> {
    /// The value.
    pub v: f64,
    /// First partial derivatives.
    pub g: [f64; N],
    /// Second partial derivatives (symmetric).
    pub h: [[f64; N]; N],
}

impl<const N: usize> Default for Jet<N> {
    fn default() -> Self {
        Self::constant(0.0)
    }
}

impl<const N: usize> Jet<N> {
    /// A constant (zero derivatives).
    pub const fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; N],
            h: [[0.0; N]; N],
        }
    }

    /// The independent variable number `i` with value `v`.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut j = Self::constant(v);
        if i < N {
            j.g[i] = 1.0;
        }
        j
    }

    /// The jet along variable `i` alone (the others held fixed): value, d/dx_i, d2/dx_i2.
    pub fn section(&self, i: usize) -> Jet<1> {
        Jet {
            v: self.v,
            g: [self.g[i]],
            h: [[self.h[i][i]]],
        }
    }

    /// A jet in `K <= N` variables as one in `N`: the same value and partials in the first `K`,
    /// zero in the others. Every operation computes each partial from the same partials of
    /// its operands, so padding after the fact gives the entries computing in `N` would.
    pub fn embed<const K: usize>(j: &Jet<K>) -> Self {
        let mut out = Self::constant(j.v);
        for i in 0..K.min(N) {
            out.g[i] = j.g[i];
            for k in 0..K.min(N) {
                out.h[i][k] = j.h[i][k];
            }
        }
        out
    }

    /// Applies a scalar function with value `f0`, first derivative `f1` and second derivative
    /// `f2` at `self.v` (second-order chain rule).
    #[inline(always)]
    pub fn map(&self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut out = Self::constant(f0);
        for i in 0..N {
            out.g[i] = f1 * self.g[i];
            for k in i..N {
                let h = f1 * self.h[i][k] + f2 * self.g[i] * self.g[k];
                out.h[i][k] = h;
                out.h[k][i] = h;
            }
        }
        out
    }

    /// Composes an outer jet in `K` inputs with the `K` inner jets that give those inputs:
    /// the second-order chain rule for `f(u_1(x), ..., u_K(x))`.
    #[inline(always)]
    pub fn chain<const K: usize>(outer: &Jet<K>, inner: &[Jet<N>; K]) -> Self {
        let mut out = Self::constant(outer.v);
        for a in 0..K {
            let fa = outer.g[a];
            // w = sum_b f_ab grad u_b first: the outer Hessian's term costs K N per input
            // instead of K N (N + 1) / 2.
            let mut w = [0.0; N];
            for b in 0..K {
                let fab = outer.h[a][b];
                if fab != 0.0 {
                    for k in 0..N {
                        w[k] += fab * inner[b].g[k];
                    }
                }
            }
            let (g, h) = (&inner[a].g, &inner[a].h);
            for i in 0..N {
                out.g[i] += fa * g[i];
                for k in i..N {
                    out.h[i][k] += fa * h[i][k] + g[i] * w[k];
                }
            }
        }
        // Only the upper triangle was accumulated for the second-order terms: symmetrize.
        for i in 0..N {
            for k in (i + 1)..N {
                out.h[k][i] = out.h[i][k];
            }
        }
        out
    }

    /// Square root.
    pub fn sqrt(&self) -> Self {
        let s = libm::sqrt(self.v);
        self.map(s, 0.5 / s, -0.25 / (s * self.v))
    }

    /// Exponential.
    pub fn exp(&self) -> Self {
        let e = libm::exp(self.v);
        self.map(e, e, e)
    }

    /// Natural logarithm.
    pub fn ln(&self) -> Self {
        self.map(libm::log(self.v), 1.0 / self.v, -1.0 / (self.v * self.v))
    }

    /// Sine.
    pub fn sin(&self) -> Self {
        let (s, c) = (libm::sin(self.v), libm::cos(self.v));
        self.map(s, c, -s)
    }

    /// Cosine.
    pub fn cos(&self) -> Self {
        let (s, c) = (libm::sin(self.v), libm::cos(self.v));
        self.map(c, -s, -c)
    }

    /// Sine and cosine from one argument reduction (`libm::sincos`: the kernels of `sin` and
    /// `cos`, the same values).
    pub fn sin_cos(&self) -> (Self, Self) {
        let (s, c) = libm::sincos(self.v);
        (self.map(s, c, -s), self.map(c, -s, -c))
    }

    /// Power with a constant exponent.
    pub fn powf(&self, p: f64) -> Self {
        let x = self.v;
        let f0 = libm::pow(x, p);
        self.map(f0, p * f0 / x, p * (p - 1.0) * f0 / (x * x))
    }

    /// Reciprocal.
    pub fn recip(&self) -> Self {
        let r = 1.0 / self.v;
        self.map(r, -r * r, 2.0 * r * r * r)
    }

    /// True if the value and every derivative are finite.
    pub fn is_finite(&self) -> bool {
        self.v.is_finite()
            && self.g.iter().all(|x| x.is_finite())
            && self.h.iter().all(|r| r.iter().all(|x| x.is_finite()))
    }
}

impl<const N: usize> Add for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

impl<const N: usize> AddAssign for Jet<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        self.v += o.v;
        for i in 0..N {
            self.g[i] += o.g[i];
            for k in 0..N {
                self.h[i][k] += o.h[i][k];
            }
        }
    }
}

impl<const N: usize> Sub for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self -= o;
        self
    }
}

impl<const N: usize> SubAssign for Jet<N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        self.v -= o.v;
        for i in 0..N {
            self.g[i] -= o.g[i];
            for k in 0..N {
                self.h[i][k] -= o.h[i][k];
            }
        }
    }
}

impl<const N: usize> Neg for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self * -1.0
    }
}

impl<const N: usize> Mul for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut out = Self::constant(self.v * o.v);
        for i in 0..N {
            out.g[i] = self.g[i] * o.v + self.v * o.g[i];
            // The Hessian is symmetric: compute the upper triangle and mirror it.
            for k in i..N {
                let h = self.h[i][k] * o.v
                    + self.v * o.h[i][k]
                    + self.g[i] * o.g[k]
                    + o.g[i] * self.g[k];
                out.h[i][k] = h;
                out.h[k][i] = h;
            }
        }
        out
    }
}

impl<const N: usize> Div for Jet<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::suspicious_arithmetic_impl)] // a / b = a * (1/b), with the jet of 1/b
    fn div(self, o: Self) -> Self {
        // The value is the rounded quotient, as plain f64 division gives it (so a constant
        // jet's value is the plain number's, bit for bit); the partials are a * (1/b)'s.
        let mut q = self * o.recip();
        q.v = self.v / o.v;
        q
    }
}

impl<const N: usize> Add<f64> for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, c: f64) -> Self {
        self.v += c;
        self
    }
}

impl<const N: usize> Sub<f64> for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, c: f64) -> Self {
        self.v -= c;
        self
    }
}

impl<const N: usize> Mul<f64> for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, c: f64) -> Self {
        self *= c;
        self
    }
}

impl<const N: usize> MulAssign<f64> for Jet<N> {
    #[inline(always)]
    fn mul_assign(&mut self, c: f64) {
        self.v *= c;
        for i in 0..N {
            self.g[i] *= c;
            for k in 0..N {
                self.h[i][k] *= c;
            }
        }
    }
}

impl<const N: usize> Div<f64> for Jet<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, c: f64) -> Self {
        self * (1.0 / c)
    }
}

/// The arithmetic the models' callers need, implemented by `f64` (plain values) and by
/// [`Jet<N>`] (values with derivatives). The equations of motion are written once, generic over
/// it, and serve the propagator, the inner control search and the Newton Jacobians alike.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// False for plain values: models may then skip computing their partials.
    const HAS_DERIVATIVES: bool = true;
    /// False where only first partials are carried: models may then skip their second ones.
    const SECOND_ORDER: bool = true;
    /// A constant.
    fn cst(v: f64) -> Self;
    /// The value without derivatives.
    fn value(&self) -> f64;
    /// Reciprocal.
    fn recip(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// `(sin, cos)`, sharing the work of the two.
    fn sin_cos(self) -> (Self, Self);
    /// Composes a model output given as a jet in its `K` inputs with those inputs.
    fn lift<const K: usize>(outer: &Jet<K>, inner: &[Self; K]) -> Self;
}

impl Scalar for f64 {
    const HAS_DERIVATIVES: bool = false;
    const SECOND_ORDER: bool = false;
    #[inline(always)]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        *self
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline(always)]
    fn ln(self) -> Self {
        libm::log(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline(always)]
    fn lift<const K: usize>(outer: &Jet<K>, _inner: &[Self; K]) -> Self {
        outer.v
    }
}

impl<const N: usize> Scalar for Jet<N> {
    #[inline(always)]
    fn cst(v: f64) -> Self {
        Jet::constant(v)
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn recip(self) -> Self {
        Jet::recip(&self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        Jet::ln(&self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Jet::sqrt(&self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        Jet::sin(&self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        Jet::cos(&self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        Jet::sin_cos(&self)
    }
    #[inline(always)]
    fn lift<const K: usize>(outer: &Jet<K>, inner: &[Self; K]) -> Self {
        Jet::chain(outer, inner)
    }
}

/// 3-vector helpers over any [`Scalar`].
pub mod v3 {
    use super::Scalar;

    /// Dot product.
    #[inline(always)]
    pub fn dot<S: Scalar>(a: &[S; 3], b: &[S; 3]) -> S {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    /// Cross product.
    #[inline(always)]
    pub fn cross<S: Scalar>(a: &[S; 3], b: &[S; 3]) -> [S; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    /// Euclidean norm.
    #[inline(always)]
    pub fn norm<S: Scalar>(a: &[S; 3]) -> S {
        dot(a, a).sqrt()
    }
    /// `a * s`.
    #[inline(always)]
    pub fn scale<S: Scalar>(a: &[S; 3], s: S) -> [S; 3] {
        [a[0] * s, a[1] * s, a[2] * s]
    }
    /// `a + b`.
    #[inline(always)]
    pub fn add<S: Scalar>(a: &[S; 3], b: &[S; 3]) -> [S; 3] {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    /// `a - b`.
    #[inline(always)]
    pub fn sub<S: Scalar>(a: &[S; 3], b: &[S; 3]) -> [S; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    /// Lifts a plain vector to constants.
    #[inline(always)]
    pub fn cst<S: Scalar>(a: &[f64; 3]) -> [S; 3] {
        [S::cst(a[0]), S::cst(a[1]), S::cst(a[2])]
    }
    /// Values of a vector.
    #[inline(always)]
    pub fn value<S: Scalar>(a: &[S; 3]) -> [f64; 3] {
        [a[0].value(), a[1].value(), a[2].value()]
    }
}

/// A value with its gradient in `N` variables (first-order forward mode): the cheap path when
/// no second derivatives are needed (the costate right-hand side of a residual evaluation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const N: usize> {
    /// The value.
    pub v: f64,
    /// First partial derivatives.
    pub g: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The same value and first partials as a jet, its second partials zero.
    pub fn to_jet(&self) -> Jet<N> {
        Jet {
            v: self.v,
            g: self.g,
            h: [[0.0; N]; N],
        }
    }

    /// A constant.
    pub const fn constant(v: f64) -> Self {
        Self { v, g: [0.0; N] }
    }
    /// The value and first partials of a jet in `K <= N` variables, zero in the others (as
    /// [`Jet::embed`], dropping the second partials).
    pub fn first_order_of<const K: usize>(j: &Jet<K>) -> Self {
        let mut d = Self::constant(j.v);
        for i in 0..K.min(N) {
            d.g[i] = j.g[i];
        }
        d
    }
    /// The independent variable number `i` with value `v`.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut d = Self::constant(v);
        if i < N {
            d.g[i] = 1.0;
        }
        d
    }
    #[inline(always)]
    fn map(&self, f0: f64, f1: f64) -> Self {
        let mut o = Self::constant(f0);
        for i in 0..N {
            o.g[i] = f1 * self.g[i];
        }
        o
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for i in 0..N {
            self.g[i] += o.g[i];
        }
        self
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for i in 0..N {
            self.g[i] -= o.g[i];
        }
        self
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut r = Self::constant(self.v * o.v);
        for i in 0..N {
            r.g[i] = self.g[i] * o.v + self.v * o.g[i];
        }
        r
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let v = self.v * inv;
        let mut r = Self::constant(v);
        for i in 0..N {
            r.g[i] = (self.g[i] - v * o.g[i]) * inv;
        }
        r
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self * -1.0
    }
}

impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, c: f64) -> Self {
        self.v += c;
        self
    }
}

impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, c: f64) -> Self {
        self.v -= c;
        self
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, c: f64) -> Self {
        self.v *= c;
        for i in 0..N {
            self.g[i] *= c;
        }
        self
    }
}

impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, c: f64) -> Self {
        self * (1.0 / c)
    }
}

impl<const N: usize> Scalar for Dual<N> {
    const SECOND_ORDER: bool = false;
    #[inline(always)]
    fn cst(v: f64) -> Self {
        Dual::constant(v)
    }
    #[inline(always)]
    fn value(&self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.map(r, -r * r)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.map(libm::log(self.v), 1.0 / self.v)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = libm::sqrt(self.v);
        self.map(s, 0.5 / s)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.map(libm::sin(self.v), libm::cos(self.v))
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.map(libm::cos(self.v), -libm::sin(self.v))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = libm::sincos(self.v);
        (self.map(s, c), self.map(c, -s))
    }
    #[inline(always)]
    fn lift<const K: usize>(outer: &Jet<K>, inner: &[Self; K]) -> Self {
        let mut o = Self::constant(outer.v);
        for a in 0..K {
            let fa = outer.g[a];
            for i in 0..N {
                o.g[i] += fa * inner[a].g[i];
            }
        }
        o
    }
}

#[cfg(test)]
mod tests;
