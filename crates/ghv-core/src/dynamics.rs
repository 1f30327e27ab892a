//! Nondimensional 3-D point-mass equations of motion over a rotating spherical Earth (Sec. 3.3,
//! cited equation by equation at [`state_derivative`]), and a fixed-step RK4 propagator.
//!
//! State x = (r, V, m): inertial position and velocity (units R0 and sqrt(R0 G0)) and mass
//! (fraction of m0). Control: angle of attack `alpha` and roll `roll` about the relative velocity
//! (the zero-sideslip frame of Sec. 3.1.5, parametrized by the two angles rather than by the
//! body axis, so nothing divides by sin alpha or by the sine of the angle between Pv and Vr as
//! Eq. (4.53) does, and alpha may cross zero): with 1_Vr the relative-velocity
//! direction, e1 the unit vector normal to it in the vertical plane (pointing up) and
//! e2 = 1_Vr x e1 (pointing right), the lift-side normal is 1_s = cos(roll) e1 + sin(roll) e2,
//! the body axis 1_b = cos(alpha) 1_Vr + sin(alpha) 1_s and the body normal
//! 1_n = -sin(alpha) 1_Vr + cos(alpha) 1_s. Thrust acts along 1_b, the axial force along -1_b and
//! the normal force along 1_n. Roll 0 is wings level with lift up; positive roll tilts the lift
//! to the right. Everything is generic over [`Scalar`] so the same code yields values (f64) and
//! derivatives ([`crate::ad::Jet`]).

use crate::ad::{v3, Jet, Scalar};
use crate::atmosphere::Atmosphere;
use crate::units::{speed_unit_ft_s, time_unit_s, Scales, R0_FT};
use crate::vehicle::{AeroSample, Aerodynamics, Engine, EngineSample};
use crate::wind::{Wind, WindSample};
use crate::Error;

/// The models a trajectory is flown (or planned) with.
#[derive(Clone, Copy)]
pub struct Models<'a> {
    /// Atmosphere (density and speed of sound versus altitude).
    pub atmosphere: &'a dyn Atmosphere,
    /// Aerodynamic coefficients.
    pub aero: &'a dyn Aerodynamics,
    /// Engine thrust and fuel flow.
    pub engine: &'a dyn Engine,
    /// Wind versus altitude.
    pub wind: &'a dyn Wind,
}

/// Fixed parameters of the dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Interface-unit scales (reference weight m0 G0).
    pub scales: Scales,
    /// Nondimensional Earth rotation rate (0 for a non-rotating Earth).
    pub omega: f64,
}

impl Environment {
    /// Rotating (or not) Earth for an initial weight `weight0_lb`.
    pub fn new(weight0_lb: f64, rotating: bool) -> Self {
        let scales = Scales::new(weight0_lb);
        let omega = if rotating { scales.omega_e() } else { 0.0 };
        Self { scales, omega }
    }
}

/// Angle of attack and roll about the relative velocity (radians), and throttle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Control<S> {
    /// Angle of attack.
    pub alpha: S,
    /// Roll (bank) about the relative velocity.
    pub roll: S,
}

/// Plain-number by-products of one evaluation (interface units), for telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Aux {
    /// Geometric altitude (ft).
    pub altitude_ft: f64,
    /// Earth-relative airspeed (ft/s).
    pub relative_speed_ft_s: f64,
    /// Mach number.
    pub mach: f64,
    /// Dynamic pressure (psf).
    pub qbar_psf: f64,
    /// Thrust (lbf).
    pub thrust_lbf: f64,
    /// Density (slug/ft^3).
    pub density: f64,
    /// Speed of sound (ft/s).
    pub speed_of_sound_ft_s: f64,
}

/// Unit vectors (1_Vr, e1, e2) of the relative-velocity frame and |Vr|.
pub type WindFrame<S> = ([S; 3], [S; 3], [S; 3], S);

/// The relative-velocity frame (1_Vr, e1, e2) and |Vr| at position `r`.
#[inline(always)]
pub fn wind_frame<S: Scalar>(r: &[S; 3], vr: &[S; 3]) -> Result<WindFrame<S>, Error> {
    let vrn = v3::norm(vr);
    if !(vrn.value() > 1e-12) {
        return Err(Error::Invalid {
            what: "relative speed is zero: attitude undefined",
        });
    }
    let one_vr = v3::scale(vr, S::cst(1.0) / vrn);
    let rn = v3::norm(r);
    let up = v3::scale(r, S::cst(1.0) / rn);
    let c = v3::dot(&up, &one_vr);
    let e1 = v3::sub(&up, &v3::scale(&one_vr, c));
    let e1n = v3::norm(&e1);
    if !(e1n.value() > 1e-9) {
        return Err(Error::Invalid {
            what: "relative velocity is vertical: roll reference undefined",
        });
    }
    let e1 = v3::scale(&e1, S::cst(1.0) / e1n);
    let e2 = v3::cross(&one_vr, &e1);
    Ok((one_vr, e1, e2, vrn))
}

/// Body axis 1_b and body normal 1_n for a control in the relative-velocity frame.
///
/// Replaces Eq. (4.53): 1_b = cos(alpha) 1_Vr + sin(alpha) 1_s lies in the plane of Vr and 1_s
/// (the plane of Pv and Vr when the roll is the optimal one, Eq. (4.46)) without dividing by
/// sin Phi, which is small on some intermediate solutions.
pub fn body_axes<S: Scalar>(
    one_vr: &[S; 3],
    e1: &[S; 3],
    e2: &[S; 3],
    u: &Control<S>,
) -> ([S; 3], [S; 3]) {
    body_axes_on_side(one_vr, &roll_side(e1, e2, u.roll), u.alpha)
}

/// The unit vector 1_s normal to Vr on the lift side of a roll: cos(roll) e1 + sin(roll) e2.
/// It depends on the roll alone, so a search over alpha at one roll computes it once.
#[inline(always)]
pub fn roll_side<S: Scalar>(e1: &[S; 3], e2: &[S; 3], roll: S) -> [S; 3] {
    let (sr, cr) = roll.sin_cos();
    v3::add(&v3::scale(e1, cr), &v3::scale(e2, sr))
}

/// [`body_axes`] from the lift side [`roll_side`] of the roll.
#[inline(always)]
pub fn body_axes_on_side<S: Scalar>(one_vr: &[S; 3], side: &[S; 3], alpha: S) -> ([S; 3], [S; 3]) {
    let (sa, ca) = alpha.sin_cos();
    let b = v3::add(&v3::scale(one_vr, ca), &v3::scale(side, sa));
    let n = v3::sub(&v3::scale(side, ca), &v3::scale(one_vr, sa));
    (b, n)
}

/// Earth-relative air velocity, Eq. (3.29): V - omega x r - V_wind(r), nondimensional.
#[inline(always)]
pub fn air_velocity<S: Scalar>(
    wind: &dyn Wind,
    env: &Environment,
    r: &[S; 3],
    v: &[S; 3],
    altitude_ft: S,
) -> Result<[S; 3], Error> {
    let w = env.omega;
    let mut vr = [v[0] + r[1] * w, v[1] - r[0] * w, v[2]];
    let ws = wind.sample(altitude_ft.value())?;
    if ws != WindSample::default() {
        let vu = speed_unit_ft_s();
        let e_amp = S::lift(
            &Jet::<1> {
                v: ws.east_ft_s / vu,
                g: [ws.east_dh / vu],
                h: [[ws.east_dh2 / vu]],
            },
            &[altitude_ft],
        );
        let n_amp = S::lift(
            &Jet::<1> {
                v: ws.north_ft_s / vu,
                g: [ws.north_dh / vu],
                h: [[ws.north_dh2 / vu]],
            },
            &[altitude_ft],
        );
        // east = z x r / |z x r|, north = up x east.
        let rho = (r[0] * r[0] + r[1] * r[1]).sqrt();
        let east = [-r[1] / rho, r[0] / rho, S::cst(0.0)];
        let rn = v3::norm(r);
        let up = v3::scale(r, S::cst(1.0) / rn);
        let north = v3::cross(&up, &east);
        for i in 0..3 {
            vr[i] = vr[i] - east[i] * e_amp - north[i] * n_amp;
        }
    }
    Ok(vr)
}

/// What the equations of motion need of the state alone (the control not yet chosen): the
/// atmosphere, the air-relative velocity frame, Mach, dynamic pressure, the weight and gravity.
/// The control search evaluates it once per point and H at many controls from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightCondition<S> {
    /// Position (R0).
    pub r: [S; 3],
    /// Inertial velocity (sqrt(R0 G0)).
    pub v: [S; 3],
    /// |r|.
    pub rn: S,
    /// Geometric altitude (ft).
    pub h_ft: S,
    /// Density (slug/ft^3).
    pub rho: S,
    /// The relative-velocity frame (1_Vr, e1, e2).
    pub one_vr: [S; 3],
    /// Unit normal to 1_Vr in the vertical plane, pointing up.
    pub e1: [S; 3],
    /// 1_Vr x e1, pointing right.
    pub e2: [S; 3],
    /// Earth-relative airspeed (ft/s).
    pub vr_ft: S,
    /// Mach number.
    pub mach: S,
    /// Dynamic pressure (psf), Eq. (4.64).
    pub qbar: S,
    /// 1 / (m m0 G0): forces in lbf to accelerations in g's of the current weight.
    pub inv_w: S,
    /// Gravity over r: -1/|r|^3.
    pub grav: S,
    /// Density (plain number, for telemetry).
    pub density: f64,
    /// Speed of sound (ft/s, plain number, for telemetry).
    pub speed_of_sound_ft_s: f64,
}

impl<S: Scalar> FlightCondition<S> {
    /// The same condition with every scalar mapped by `f` (values out of jets, constants in).
    pub fn map<T>(&self, f: impl Fn(S) -> T) -> FlightCondition<T> {
        let m3 = |a: &[S; 3]| [f(a[0]), f(a[1]), f(a[2])];
        FlightCondition {
            r: m3(&self.r),
            v: m3(&self.v),
            rn: f(self.rn),
            h_ft: f(self.h_ft),
            rho: f(self.rho),
            one_vr: m3(&self.one_vr),
            e1: m3(&self.e1),
            e2: m3(&self.e2),
            vr_ft: f(self.vr_ft),
            mach: f(self.mach),
            qbar: f(self.qbar),
            inv_w: f(self.inv_w),
            grav: f(self.grav),
            density: self.density,
            speed_of_sound_ft_s: self.speed_of_sound_ft_s,
        }
    }
}

/// The flight condition at state `x = (r, V, m)`.
// Inlined: over Jet<9> the condition is ~18 KB, and a call would copy it.
#[inline(always)]
pub fn flight_condition<S: Scalar>(
    models: &Models<'_>,
    env: &Environment,
    x: &[S; 7],
) -> Result<FlightCondition<S>, Error> {
    let r = [x[0], x[1], x[2]];
    let v = [x[3], x[4], x[5]];
    let m = x[6];
    Error::finite("mass", m.value())?;
    if !(m.value() > 0.0) {
        return Err(Error::Invalid {
            what: "mass is not positive",
        });
    }
    let rn = v3::norm(&r);
    let h_ft = (rn - 1.0) * R0_FT;
    let atm = models.atmosphere.sample(h_ft.value())?;
    let rho = S::lift(
        &Jet::<1> {
            v: atm.density,
            g: [atm.density_dh],
            h: [[atm.density_dh2]],
        },
        &[h_ft],
    );
    let a_snd = S::lift(
        &Jet::<1> {
            v: atm.speed_of_sound,
            g: [atm.speed_of_sound_dh],
            h: [[atm.speed_of_sound_dh2]],
        },
        &[h_ft],
    );
    let vr = air_velocity(models.wind, env, &r, &v, h_ft)?;
    let (one_vr, e1, e2, vrn) = wind_frame(&r, &vr)?;
    let vr_ft = vrn * speed_unit_ft_s();
    Ok(FlightCondition {
        r,
        v,
        rn,
        h_ft,
        rho,
        one_vr,
        e1,
        e2,
        vr_ft,
        mach: vr_ft / a_snd,
        // Eq. (4.64): dynamic pressure (psf).
        qbar: rho * vr_ft * vr_ft * 0.5,
        inv_w: inverse_weight(env, m),
        grav: S::cst(-1.0) / (rn * rn * rn),
        density: atm.density,
        speed_of_sound_ft_s: atm.speed_of_sound,
    })
}

/// 1 / (m m0 G0): forces in g's of the current weight are the dimensional forces over m m0 G0.
#[inline(always)]
pub fn inverse_weight<S: Scalar>(env: &Environment, m: S) -> S {
    S::cst(1.0) / (m * env.scales.weight0_lb)
}

/// The model outputs one evaluation needs: axial and normal coefficients, thrust (lbf) and fuel
/// flow (slug/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces<S> {
    /// Axial-force coefficient C_A.
    pub ca: S,
    /// Normal-force coefficient C_N.
    pub cn: S,
    /// Thrust (lbf).
    pub thrust: S,
    /// Fuel mass flow (slug/s).
    pub flow: S,
}

/// The models sampled at a flight condition and control (full partials over jets, the models'
/// fast paths over plain values).
#[inline(always)]
pub fn forces<S: Scalar>(
    models: &Models<'_>,
    c: &FlightCondition<S>,
    alpha: S,
    throttle: f64,
) -> Result<Forces<S>, Error> {
    let (rho, vr_ft, mach) = (c.rho, c.vr_ft, c.mach);
    if S::HAS_DERIVATIVES {
        let s = ModelSample::at(models, c, alpha.value(), throttle, S::SECOND_ORDER)?;
        Ok(s.lift(rho, vr_ft, mach, alpha))
    } else {
        // Plain values: the models' fast paths, no partials.
        let aero = models
            .aero
            .coefficient_values(mach.value(), alpha.value())?;
        let eng = models.engine.values(
            rho.value(),
            vr_ft.value(),
            mach.value(),
            alpha.value(),
            throttle,
        )?;
        Ok(Forces {
            ca: S::cst(aero.ca),
            cn: S::cst(aero.cn),
            thrust: S::cst(eng.thrust_lbf),
            flow: S::cst(eng.fuel_flow_slug_s),
        })
    }
}

/// The aerodynamic and engine models sampled once with their partials in their own inputs, so
/// one sample serves jets of several orders ([`ModelSample::lift`]).
#[derive(Debug, Clone, Copy)]
pub struct ModelSample {
    /// C_A and C_N with partials in (Mach, alpha).
    pub aero: AeroSample,
    /// Thrust and fuel flow with partials in (density, relative speed, Mach, alpha).
    pub engine: EngineSample,
}

impl ModelSample {
    /// Samples the models at the values of a flight condition and `alpha`; with
    /// `second_order` false the models may leave their second partials zero.
    #[inline(always)]
    pub fn at<S: Scalar>(
        models: &Models<'_>,
        c: &FlightCondition<S>,
        alpha: f64,
        throttle: f64,
        second_order: bool,
    ) -> Result<Self, Error> {
        let (rho, vr, m) = (c.rho.value(), c.vr_ft.value(), c.mach.value());
        Ok(if second_order {
            Self {
                aero: models.aero.coefficients(m, alpha)?,
                engine: models.engine.sample(rho, vr, m, alpha, throttle)?,
            }
        } else {
            Self {
                aero: models.aero.coefficients_first_order(m, alpha)?,
                engine: models
                    .engine
                    .sample_first_order(rho, vr, m, alpha, throttle)?,
            }
        })
    }

    /// The model outputs as scalars of type `S`, composed with their inputs.
    #[inline(always)]
    pub fn lift<S: Scalar>(&self, rho: S, vr_ft: S, mach: S, alpha: S) -> Forces<S> {
        let e_in = [rho, vr_ft, mach, alpha];
        Forces {
            ca: S::lift(&self.aero.ca, &[mach, alpha]),
            cn: S::lift(&self.aero.cn, &[mach, alpha]),
            thrust: S::lift(&self.engine.thrust_lbf, &e_in),
            flow: S::lift(&self.engine.fuel_flow_slug_s, &e_in),
        }
    }
}

/// The costates projected on the flight condition: what P . f needs of the state once the
/// control is left out ([`costate_rate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostateProjections<S> {
    /// Pr . V + (Pv . r) g_r: the terms of P . f that no control changes.
    pub free: S,
    /// Pv . 1_Vr.
    pub along: S,
    /// Pv . e1.
    pub e1: S,
    /// Pv . e2.
    pub e2: S,
    /// Pm (a plain number: the costates are constants here).
    pub pm: f64,
}

impl<S: Scalar> CostateProjections<S> {
    /// The projections of the costates `p` = (Pr, Pv, Pm) at flight condition `c`.
    #[inline(always)]
    pub fn of(c: &FlightCondition<S>, p: &[f64; 7]) -> Self {
        let dot = |a: &[S; 3], o: usize| a[0] * p[o] + a[1] * p[o + 1] + a[2] * p[o + 2];
        Self {
            free: dot(&c.v, 0) + dot(&c.r, 3) * c.grav,
            along: dot(&c.one_vr, 3),
            e1: dot(&c.e1, 3),
            e2: dot(&c.e2, 3),
            pm: p[6],
        }
    }

    /// The same projections with every scalar mapped by `f`.
    pub fn map<T>(&self, f: impl Fn(S) -> T) -> CostateProjections<T> {
        CostateProjections {
            free: f(self.free),
            along: f(self.along),
            e1: f(self.e1),
            e2: f(self.e2),
            pm: self.pm,
        }
    }
}

/// P . f for the equations of [`rates_on_side`], summed term by term on the projections `q`
/// instead of forming f: Eq. (3.24) dotted with Pr, Eq. (3.25) with Pv (the body axes enter only
/// through Pv . 1_b and Pv . 1_n) and Eq. (3.26) with Pm. Equal to `P . rates(..)` to rounding
/// (test `costate_rate_is_p_dot_f`); over second-order jets it is the cheap way to the Hessian
/// of H, since no 3-vector of jets is formed.
#[inline(always)]
pub fn costate_rate<S: Scalar>(
    env: &Environment,
    reference_area_ft2: f64,
    q: &CostateProjections<S>,
    qbar: S,
    inv_w: S,
    u: &Control<S>,
    f: &Forces<S>,
) -> S {
    let (sr, cr) = u.roll.sin_cos();
    let q_side = q.e1 * cr + q.e2 * sr;
    let (sa, ca) = u.alpha.sin_cos();
    let q_b = q.along * ca + q_side * sa;
    let q_n = q_side * ca - q.along * sa;
    let qs_w = qbar * reference_area_ft2 * inv_w;
    let axial = f.thrust * inv_w - qs_w * f.ca;
    q.free + axial * q_b + qs_w * f.cn * q_n
        - f.flow * (q.pm * time_unit_s() / env.scales.mass0_slug())
}

/// The state derivative from a flight condition, a control and the model outputs there.
#[inline(always)]
pub fn rates<S: Scalar>(
    env: &Environment,
    reference_area_ft2: f64,
    c: &FlightCondition<S>,
    u: &Control<S>,
    f: &Forces<S>,
) -> [S; 7] {
    let side = roll_side(&c.e1, &c.e2, u.roll);
    rates_on_side(env, reference_area_ft2, c, &side, u.alpha, f)
}

/// [`rates`] with the roll given by its lift side [`roll_side`] (computed once per roll).
#[inline(always)]
pub fn rates_on_side<S: Scalar>(
    env: &Environment,
    reference_area_ft2: f64,
    c: &FlightCondition<S>,
    side: &[S; 3],
    alpha: S,
    f: &Forces<S>,
) -> [S; 7] {
    // Eq. (3.21) (lbf) in g's: Eq. (3.27).
    let a_ax = c.qbar * f.ca * reference_area_ft2 * c.inv_w;
    // Eq. (3.22) (lbf) in g's: Eq. (3.28).
    let a_n = c.qbar * f.cn * reference_area_ft2 * c.inv_w;
    // Eq. (3.30); with the thrust of Eq. (5.10) this is Eq. (5.11).
    let a_t = f.thrust * c.inv_w;
    let (b, n) = body_axes_on_side(&c.one_vr, side, alpha);
    let mut dx = [S::cst(0.0); 7];
    for i in 0..3 {
        // Eq. (3.24).
        dx[i] = c.v[i];
        // Eq. (3.25).
        dx[3 + i] = c.r[i] * c.grav + b[i] * (a_t - a_ax) + n[i] * a_n;
    }
    // Eq. (3.26): m' = -(mdot / m0) in time units sqrt(R0/G0), mdot = T / (G0 Isp).
    dx[6] = -(f.flow * (time_unit_s() / env.scales.mass0_slug()));
    dx
}

/// The state derivative dx/dt (Sec. 3.3) for state `x = (r, V, m)` and control `u` at throttle
/// `throttle`. Returns it with plain-number by-products.
///
/// Over [`Jet`] scalars its partials in x are those the costate equations need: the hand
/// expansions of the text (the partials of rho, Vr, alpha, A, N and T in r, V and m of Sec. 4.1.2
/// and 5.3, and Appendix B) are never written out.
#[inline(always)]
pub fn state_derivative<S: Scalar>(
    models: &Models<'_>,
    env: &Environment,
    x: &[S; 7],
    u: &Control<S>,
    throttle: f64,
) -> Result<([S; 7], Aux), Error> {
    Error::finite("roll", u.roll.value())?;
    // The mass is checked with the condition (finite and positive).
    let c = flight_condition(models, env, x)?;
    let f = forces(models, &c, u.alpha, throttle)?;
    let dx = rates(env, models.aero.reference_area_ft2(), &c, u, &f);
    let aux = Aux {
        altitude_ft: c.h_ft.value(),
        relative_speed_ft_s: c.vr_ft.value(),
        mach: c.mach.value(),
        qbar_psf: c.qbar.value(),
        thrust_lbf: f.thrust.value(),
        density: c.density,
        speed_of_sound_ft_s: c.speed_of_sound_ft_s,
    };
    Ok((dx, aux))
}

/// One classical RK4 step of `dx/dt = f(t, x)` with step `h`.
pub fn rk4_step<const N: usize, F>(
    f: &mut F,
    t: f64,
    x: &[f64; N],
    h: f64,
) -> Result<[f64; N], Error>
where
    F: FnMut(f64, &[f64; N]) -> Result<[f64; N], Error>,
{
    let k1 = f(t, x)?;
    let mut y = [0.0; N];
    for i in 0..N {
        y[i] = x[i] + 0.5 * h * k1[i];
    }
    let k2 = f(t + 0.5 * h, &y)?;
    for i in 0..N {
        y[i] = x[i] + 0.5 * h * k2[i];
    }
    let k3 = f(t + 0.5 * h, &y)?;
    for i in 0..N {
        y[i] = x[i] + h * k3[i];
    }
    let k4 = f(t + h, &y)?;
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if !out[i].is_finite() {
            return Err(Error::NonFinite { what: "RK4 state" });
        }
    }
    Ok(out)
}

/// Integrates `dx/dt = f(t, x)` from `t0` over `steps` fixed RK4 steps of size `h`, calling
/// `observe(t, x)` after every step (return `false` from it to stop early). Returns the final
/// time and state.
pub fn propagate<const N: usize, F, O>(
    f: &mut F,
    t0: f64,
    x0: &[f64; N],
    h: f64,
    steps: usize,
    observe: &mut O,
) -> Result<(f64, [f64; N]), Error>
where
    F: FnMut(f64, &[f64; N]) -> Result<[f64; N], Error>,
    O: FnMut(f64, &[f64; N]) -> bool,
{
    Error::finite("RK4 step", h)?;
    let mut x = *x0;
    let mut t = t0;
    for k in 0..steps {
        x = rk4_step(f, t, &x, h)?;
        t = t0 + (k + 1) as f64 * h;
        if !observe(t, &x) {
            break;
        }
    }
    Ok((t, x))
}

#[cfg(test)]
mod tests;
