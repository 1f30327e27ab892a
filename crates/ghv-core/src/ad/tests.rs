use super::*;

/// f(x, y) = exp(x) * sin(y) / sqrt(x^2 + y^2) + ln(x) y^1.5, checked against central
/// differences of the plain f64 function.
#[test]
fn jet_matches_central_differences() {
    fn f64_f(x: f64, y: f64) -> f64 {
        libm::exp(x) * libm::sin(y) / libm::sqrt(x * x + y * y)
            + libm::log(x) * libm::pow(y, 1.5)
            + libm::cos(x * y)
    }
    let (x0, y0) = (0.7, 1.3);
    let x = Jet::<2>::variable(x0, 0);
    let y = Jet::<2>::variable(y0, 1);
    let j = x.exp() * y.sin() / (x * x + y * y).sqrt() + x.ln() * y.powf(1.5) + (x * y).cos();
    assert!((j.v - f64_f(x0, y0)).abs() < 1e-14);
    let e = 1e-4;
    let gx = (f64_f(x0 + e, y0) - f64_f(x0 - e, y0)) / (2.0 * e);
    let gy = (f64_f(x0, y0 + e) - f64_f(x0, y0 - e)) / (2.0 * e);
    let hxx = (f64_f(x0 + e, y0) - 2.0 * f64_f(x0, y0) + f64_f(x0 - e, y0)) / (e * e);
    let hxy = (f64_f(x0 + e, y0 + e) - f64_f(x0 + e, y0 - e) - f64_f(x0 - e, y0 + e)
        + f64_f(x0 - e, y0 - e))
        / (4.0 * e * e);
    assert!((j.g[0] - gx).abs() < 1e-7, "{} {}", j.g[0], gx);
    assert!((j.g[1] - gy).abs() < 1e-7);
    assert!((j.h[0][0] - hxx).abs() < 1e-5, "{} {}", j.h[0][0], hxx);
    assert!((j.h[0][1] - hxy).abs() < 1e-5);
    assert_eq!(j.h[0][1], j.h[1][0]);
}

#[test]
fn chain_equals_direct_evaluation() {
    // g(u, w) = u^2 w + sin(w) with u = x y, w = x + y^2: chain vs direct jets.
    let x = Jet::<2>::variable(0.4, 0);
    let y = Jet::<2>::variable(-1.1, 1);
    let u = x * y;
    let w = x + y * y;
    let direct = u * u * w + w.sin();
    let (u0, w0) = (u.v, w.v);
    let outer = Jet::<2> {
        v: u0 * u0 * w0 + libm::sin(w0),
        g: [2.0 * u0 * w0, u0 * u0 + libm::cos(w0)],
        h: [[2.0 * w0, 2.0 * u0], [2.0 * u0, -libm::sin(w0)]],
    };
    let chained = Jet::chain(&outer, &[u, w]);
    for i in 0..2 {
        assert!((chained.g[i] - direct.g[i]).abs() < 1e-13);
        for k in 0..2 {
            assert!((chained.h[i][k] - direct.h[i][k]).abs() < 1e-13);
        }
    }
}

#[test]
fn sin_cos_is_sin_and_cos() {
    // One argument reduction gives what the two functions give, bit for bit, over plain
    // numbers, jets and duals (small, moderate and reduced arguments, both signs).
    for i in -2000..=2000 {
        let x = i as f64 * 0.0137 + if i % 3 == 0 { 1e-9 } else { 0.0 };
        let (s, c) = Scalar::sin_cos(x);
        assert_eq!(
            (s.to_bits(), c.to_bits()),
            (libm::sin(x).to_bits(), libm::cos(x).to_bits()),
            "{x}"
        );
        let j = Jet::<2>::variable(x, 0) * 1.5 + Jet::<2>::variable(0.3, 1);
        let (js, jc) = Scalar::sin_cos(j);
        assert_eq!((js, jc), (Jet::sin(&j), Jet::cos(&j)), "{x}");
        let d = Dual::<3>::variable(x, 1) * 2.0;
        let (ds, dc) = Scalar::sin_cos(d);
        assert_eq!((ds, dc), (Scalar::sin(d), Scalar::cos(d)), "{x}");
    }
}
