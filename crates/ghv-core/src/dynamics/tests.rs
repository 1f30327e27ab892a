//! Tests of the equations of motion and the RK4 propagator, each against an independent
//! reference: Kepler's invariants, a geostationary point, a force balance on the rotating Earth,
//! planar motion on a non-rotating Earth, spherical trigonometry, central differences, and
//! typed errors on bad input.

use super::*;
use crate::atmosphere::{AtmosphereSample, Us76};
use crate::frames::{self, Vec3};
use crate::units::OMEGA_E_RAD_S;
use crate::vehicle::{AeroSample, EngineSample, GhameAero, GhameEngine};
use crate::wind::{NoWind, WindSample, WindTable};

const D: f64 = core::f64::consts::PI / 180.0;
const TWO_PI: f64 = 2.0 * core::f64::consts::PI;
const W0_LB: f64 = 280_000.0;
/// Kennedy Space Center, geocentric: the default launch site of ghv's scenarios.
const KSC_LAT: f64 = 28.5 * D;
const KSC_LON: f64 = -80.6 * D;

// ------------------------------------------------------------------------------------------
// Test models.

/// Zero density at every altitude, with a finite speed of sound (so Mach is defined).
struct Vacuum;

impl Atmosphere for Vacuum {
    fn sample(&self, altitude_ft: f64) -> Result<AtmosphereSample, Error> {
        Error::finite("altitude_ft", altitude_ft)?;
        Ok(AtmosphereSample {
            density: 0.0,
            pressure: 0.0,
            temperature: 300.0,
            speed_of_sound: 1_000.0,
            density_dh: 0.0,
            density_dh2: 0.0,
            speed_of_sound_dh: 0.0,
            speed_of_sound_dh2: 0.0,
        })
    }
}

/// All aerodynamic coefficients zero at any Mach and alpha.
struct NoAero;

impl Aerodynamics for NoAero {
    fn reference_area_ft2(&self) -> f64 {
        6000.0
    }
    fn alpha_range(&self) -> (f64, f64) {
        (-core::f64::consts::FRAC_PI_2, core::f64::consts::FRAC_PI_2)
    }
    fn coefficients(&self, _mach: f64, _alpha_rad: f64) -> Result<AeroSample, Error> {
        let z = Jet::constant(0.0);
        Ok(AeroSample {
            cl: z,
            cd: z,
            ca: z,
            cn: z,
        })
    }
}

/// A constant thrust (lbf) along the body axis with no fuel flow.
struct ConstantThrust(f64);

impl Engine for ConstantThrust {
    fn max_throttle(&self) -> f64 {
        2.0
    }
    fn sample(
        &self,
        _rho: f64,
        _vr: f64,
        _mach: f64,
        _alpha: f64,
        _throttle: f64,
    ) -> Result<EngineSample, Error> {
        Ok(EngineSample {
            thrust_lbf: Jet::constant(self.0),
            isp_s: Jet::constant(1000.0),
            fuel_flow_slug_s: Jet::constant(0.0),
            thrust_dthrottle: 0.0,
            isp_dthrottle: 0.0,
            fuel_flow_dthrottle: 0.0,
        })
    }
}

/// A uniform eastward wind (ft/s) at every altitude.
struct EastWind(f64);

impl Wind for EastWind {
    fn sample(&self, altitude_ft: f64) -> Result<WindSample, Error> {
        Error::finite("altitude_ft", altitude_ft)?;
        Ok(WindSample {
            east_ft_s: self.0,
            ..WindSample::default()
        })
    }
}

const US76: Us76 = Us76 {
    density_factor: 1.0,
    density_sinusoid: false,
    sinusoid_amplitude: crate::atmosphere::SINUSOID_AMPLITUDE,
    sinusoid_wavelength_km: crate::atmosphere::SINUSOID_WAVELENGTH_KM,
    sinusoid_phase_deg: 0.0,
    corner_smoothing_m: 0.0,
};

fn ghame() -> (GhameAero, GhameEngine) {
    (GhameAero::default(), GhameEngine::default())
}

fn state(r: &Vec3, v: &Vec3, m: f64) -> [f64; 7] {
    [r[0], r[1], r[2], v[0], v[1], v[2], m]
}

fn rv(x: &[f64; 7]) -> (Vec3, Vec3) {
    ([x[0], x[1], x[2]], [x[3], x[4], x[5]])
}

fn norm(a: &Vec3) -> f64 {
    v3::norm(a)
}

/// Rotates `r` about +Z by `angle` (radians).
fn rot_z(r: &Vec3, angle: f64) -> Vec3 {
    let (s, c) = (libm::sin(angle), libm::cos(angle));
    [c * r[0] - s * r[1], s * r[0] + c * r[1], r[2]]
}

/// Flies `x0` under a constant control for `steps` RK4 steps of `h`, returning the final state
/// and the largest value of `metric(x)` seen along the way (including the start).
#[allow(clippy::too_many_arguments)] // a test helper: the arguments are the flight.
fn fly(
    models: &Models<'_>,
    env: &Environment,
    x0: &[f64; 7],
    u: Control<f64>,
    throttle: f64,
    h: f64,
    steps: usize,
    metric: &mut dyn FnMut(f64, &[f64; 7]) -> f64,
) -> ([f64; 7], f64) {
    let mut f = |_t: f64, x: &[f64; 7]| -> Result<[f64; 7], Error> {
        Ok(state_derivative(models, env, x, &u, throttle)?.0)
    };
    let mut worst = metric(0.0, x0);
    let mut obs = |t: f64, x: &[f64; 7]| {
        worst = worst.max(metric(t, x));
        true
    };
    let (t, x) = propagate(&mut f, 0.0, x0, h, steps, &mut obs).expect("propagation succeeds");
    assert!((t - h * steps as f64).abs() < 1e-9 * t.abs().max(1.0));
    (x, worst)
}

// ------------------------------------------------------------------------------------------
// Vacuum Kepler orbit.

/// In vacuum (zero density and zero aerodynamic coefficients, so no thrust, drag or fuel flow)
/// the motion is a Kepler orbit: specific energy v^2/2 - 1/r and angular momentum r x V are
/// constant, and after one period 2 pi a^(3/2) (mu = 1 in these units) the state returns.
/// Earth rotation is on: it must not leak into vacuum motion.
#[test]
fn vacuum_kepler_orbit_conserves_energy_and_momentum() {
    let models = Models {
        atmosphere: &Vacuum,
        aero: &NoAero,
        engine: &ConstantThrust(0.0),
        wind: &NoWind,
    };
    let env = Environment::new(W0_LB, true);
    // An inclined ellipse, e = 0.1, perigee 1.05 R0 over the launch site.
    let (rp, e) = (1.05, 0.1);
    let a = rp / (1.0 - e);
    let r0 = frames::position(rp, KSC_LAT, KSC_LON);
    let v0 = frames::velocity(&r0, libm::sqrt((1.0 + e) / rp), 0.0, 60.0 * D).unwrap();
    let x0 = state(&r0, &v0, 1.0);
    let energy = |x: &[f64; 7]| {
        let (r, v) = rv(x);
        0.5 * v3::dot(&v, &v) - 1.0 / norm(&r)
    };
    let momentum = |x: &[f64; 7]| {
        let (r, v) = rv(x);
        v3::cross(&r, &v)
    };
    let (e0, h0) = (energy(&x0), momentum(&x0));
    // Closed forms: E = -1/(2a), |h| = sqrt(a (1 - e^2)).
    assert!((e0 + 0.5 / a).abs() < 1e-15, "E0 = {e0}");
    assert!((norm(&h0) - libm::sqrt(a * (1.0 - e * e))).abs() < 1e-15);

    let period = TWO_PI * a * libm::sqrt(a);
    let steps = 4000;
    let mut worst_e = 0.0_f64;
    let (x, worst_h) = fly(
        &models,
        &env,
        &x0,
        Control {
            alpha: 2.0 * D,
            roll: 0.0,
        },
        1.0,
        period / steps as f64,
        steps,
        &mut |_t, x| {
            worst_e = worst_e.max(((energy(x) - e0) / e0).abs());
            norm(&v3::sub(&momentum(x), &h0)) / norm(&h0)
        },
    );
    assert_eq!(x[6], 1.0, "mass changed in vacuum");
    let (r, v) = rv(&x);
    let dr = norm(&v3::sub(&r, &r0)) / norm(&r0);
    let dv = norm(&v3::sub(&v, &v0)) / norm(&v0);
    std::println!(
        "Kepler orbit, {steps} RK4 steps: max |dE/E| = {worst_e:.2e}, max |dh|/|h| = {worst_h:.2e}, \
         return error |dr|/r = {dr:.2e}, |dV|/V = {dv:.2e}"
    );
    assert!(worst_e < 1e-9, "energy drift {worst_e:e}");
    assert!(worst_h < 1e-9, "angular momentum drift {worst_h:e}");
    assert!(dr < 1e-7 && dv < 1e-7, "no return to start: {dr:e} {dv:e}");
}

// ------------------------------------------------------------------------------------------
// At rest in the rotating Earth frame.

/// A point moving with the Earth (V = omega x r) has zero Earth-relative velocity, and one
/// moving with the air has zero airspeed; with no wind the attitude of such a point is
/// undefined and the dynamics say so with an error instead of a NaN.
#[test]
fn point_at_rest_has_zero_relative_velocity() {
    let env = Environment::new(W0_LB, true);
    for (lat, lon, alt_ft) in [(KSC_LAT, KSC_LON, 0.0), (-60.0 * D, 2.0, 80_000.0)] {
        let r = frames::position(1.0 + alt_ft / R0_FT, lat, lon);
        let v = v3::cross(&frames::omega_vec(env.omega), &r);
        assert!(norm(&frames::relative_velocity(&r, &v, env.omega)) < 1e-18);
        let vr = air_velocity(&NoWind, &env, &r, &v, alt_ft).unwrap();
        assert!(norm(&vr) < 1e-18, "air velocity at rest {vr:?}");
        // Moving with a 100 ft/s east wind: zero airspeed.
        let (_, east, _) = frames::local_axes(&r).unwrap();
        let vw = v3::add(&v, &v3::scale(&east, env.scales.speed(100.0)));
        let vr = air_velocity(&EastWind(100.0), &env, &r, &vw, alt_ft).unwrap();
        assert!(norm(&vr) < 1e-17, "air velocity with the wind {vr:?}");
        // The surface speed of the rotating Earth, omega R cos(lat), in ft/s (1,525 ft/s at the
        // equator for R0 = 20,925,646 ft).
        let s = env.scales.speed_ft_s(norm(&v));
        let want = OMEGA_E_RAD_S * (R0_FT + alt_ft) * libm::cos(lat);
        assert!((s - want).abs() < 1e-9 * want, "{s} vs {want}");

        let (aero, engine) = ghame();
        let models = Models {
            atmosphere: &US76,
            aero: &aero,
            engine: &engine,
            wind: &NoWind,
        };
        let u = Control {
            alpha: 0.0,
            roll: 0.0,
        };
        let got = state_derivative(&models, &env, &state(&r, &v, 1.0), &u, 1.0);
        assert!(matches!(got, Err(Error::Invalid { .. })), "{got:?}");
    }
}

/// A geostationary point (equatorial, radius (mu/omega^2)^(1/3), V = omega x r) stays fixed
/// over the rotating Earth for a sidereal day under gravity alone. A uniform wind makes the
/// airspeed nonzero (so the attitude is defined) while the test models exert no force.
/// Reference: the geostationary radius 42,164 km (with this spherical Earth's mu = G0 R0^2, which
/// is 0.08 % above the WGS-84 value, the radius is 0.03 % larger).
#[test]
fn geostationary_point_stays_at_rest_over_the_rotating_earth() {
    let env = Environment::new(W0_LB, true);
    let models = Models {
        atmosphere: &Vacuum,
        aero: &NoAero,
        engine: &ConstantThrust(0.0),
        wind: &EastWind(50.0),
    };
    let r_geo = libm::cbrt(1.0 / (env.omega * env.omega));
    let km = r_geo * R0_FT * 0.3048 / 1000.0;
    assert!(
        (km / 42_164.0 - 1.0).abs() < 5e-4,
        "geostationary radius {km} km"
    );
    let r0 = frames::position(r_geo, 0.0, 0.3);
    let v0 = v3::cross(&frames::omega_vec(env.omega), &r0);
    let x0 = state(&r0, &v0, 1.0);
    let day = TWO_PI / env.omega;
    let steps = 2000;
    let drift = |t: f64, x: &[f64; 7]| {
        let (r, v) = rv(x);
        let fixed = rot_z(&r, -env.omega * t);
        let dr = norm(&v3::sub(&fixed, &r0)) / r_geo;
        let dv = norm(&frames::relative_velocity(&r, &v, env.omega)) / norm(&v0);
        dr.max(dv)
    };
    let (_, worst) = fly(
        &models,
        &env,
        &x0,
        Control {
            alpha: 0.0,
            roll: 0.0,
        },
        1.0,
        day / steps as f64,
        steps,
        &mut |t, x| drift(t, x),
    );
    std::println!("geostationary point over one sidereal day: max drift {worst:.2e}");
    assert!(worst < 1e-10, "geostationary drift {worst:e}");
}

/// On the equator at sea level, a vertical specific force equal to gravity minus the centripetal
/// acceleration, 1/r^2 - omega^2 r (g's; 0.99655 g: the 0.34 % centrifugal relief), holds a
/// point at rest relative to the Earth. The force is a constant thrust along the body axis
/// pointed up (alpha = 90 deg from a horizontal airspeed made by an east wind), so the check
/// covers gravity, the body axes, the force scaling by weight and the rotation rate. With 0.1 %
/// less thrust the acceleration shows the 0.001-g shortfall.
#[test]
fn equatorial_force_balance_holds_a_point_at_rest() {
    let env = Environment::new(W0_LB, true);
    let r_mag: f64 = 1.0;
    let need_g = 1.0 / (r_mag * r_mag) - env.omega * env.omega * r_mag;
    let centrifugal = OMEGA_E_RAD_S * OMEGA_E_RAD_S * R0_FT / crate::units::G0_FT_S2;
    assert!((1.0 - need_g - centrifugal).abs() < 1e-15, "{need_g}");
    let m = 0.8;
    let r0 = frames::position(r_mag, 0.0, 1.1);
    let v0 = v3::cross(&frames::omega_vec(env.omega), &r0);
    let x0 = state(&r0, &v0, m);
    let u = Control {
        alpha: 90.0 * D,
        roll: 0.0,
    };
    let seconds = 600.0;
    let steps = 600;
    let t_end = env.scales.time(seconds);
    let thrust = ConstantThrust(need_g * m * W0_LB);
    let models = Models {
        atmosphere: &US76,
        aero: &NoAero,
        engine: &thrust,
        wind: &EastWind(100.0),
    };
    let up0 = v3::scale(&r0, 1.0 / r_mag);
    let (x, worst) = fly(
        &models,
        &env,
        &x0,
        u,
        1.0,
        t_end / steps as f64,
        steps,
        &mut |t, x| {
            let (r, _) = rv(x);
            let fixed = rot_z(&r, -env.omega * t);
            // Horizontal drift only (the vertical is checked at the end).
            let d = v3::sub(&fixed, &r0);
            let horiz = v3::sub(&d, &v3::scale(&up0, v3::dot(&d, &up0)));
            norm(&horiz) * R0_FT
        },
    );
    let (r, v) = rv(&x);
    let sink_ft = (r_mag - norm(&r)) * R0_FT;
    let v_rel = env
        .scales
        .speed_ft_s(norm(&frames::relative_velocity(&r, &v, env.omega)));
    std::println!(
        "force balance on the equator, {seconds} s: sink {sink_ft:.2e} ft, horizontal drift \
         {worst:.2e} ft, |Vrel| {v_rel:.2e} ft/s"
    );
    assert!(sink_ft.abs() < 1e-5, "sink {sink_ft} ft");
    // No horizontal drift beyond the rounding of 600 position updates (1 ulp of r is 4.7e-9 ft).
    assert!(worst < 1e-4, "horizontal drift {worst} ft");
    assert!(v_rel < 1e-6, "relative speed {v_rel} ft/s");

    // With 0.1 % less thrust the inertial acceleration is the centripetal one, -omega^2 r, plus
    // a 0.001-g shortfall downward (the balance is not built into the dynamics).
    let weak = ConstantThrust(0.999 * need_g * m * W0_LB);
    let models = Models {
        engine: &weak,
        ..models
    };
    let (d, _) = state_derivative(&models, &env, &x0, &u, 1.0).unwrap();
    let mut err = 0.0_f64;
    for i in 0..3 {
        let want = -env.omega * env.omega * r0[i] - 1e-3 * need_g * up0[i];
        err = err.max((d[3 + i] - want).abs());
    }
    assert!(
        err < 1e-14,
        "acceleration with 0.999 thrust: error {err:e} g"
    );
}

// ------------------------------------------------------------------------------------------
// Planar flight on a non-rotating Earth.

/// With rotation off and no wind, thrust, lift and drag at roll 0 all lie in the plane of r and
/// V, so a trajectory started over KSC at the launch azimuth of the target inclination stays in
/// that orbital plane: the direction of r x V and the inclination hold while the vehicle climbs,
/// accelerates and burns fuel (GHAME with US76 at full throttle for 60 s: from 76,000 ft and
/// Mach 5.6 to about 135,000 ft and Mach 19.5).
#[test]
fn non_rotating_flight_stays_in_the_target_plane() {
    let env = Environment::new(W0_LB, false);
    let (aero, engine) = ghame();
    let models = Models {
        atmosphere: &US76,
        aero: &aero,
        engine: &engine,
        wind: &NoWind,
    };
    for (inc_deg, ascending) in [(45.0, true), (28.5, true), (70.0, false)] {
        let inc = inc_deg * D;
        let az = frames::launch_azimuth(inc, KSC_LAT, ascending).unwrap();
        let r0 = frames::position(1.0 + 76_000.0 / R0_FT, KSC_LAT, KSC_LON);
        let v0 = frames::velocity(&r0, env.scales.speed(5_500.0), 0.0, az).unwrap();
        let x0 = state(&r0, &v0, 1.0);
        let h0 = v3::cross(&r0, &v0);
        let n0 = v3::scale(&h0, 1.0 / norm(&h0));
        let mut worst_inc = (frames::inclination(&r0, &v0) - inc).abs();
        let u = Control {
            alpha: 3.0 * D,
            roll: 0.0,
        };
        let seconds = 60.0;
        let steps = 600;
        let (x, worst_dir) = fly(
            &models,
            &env,
            &x0,
            u,
            2.0,
            env.scales.time(seconds) / steps as f64,
            steps,
            &mut |_t, x| {
                let (r, v) = rv(x);
                worst_inc = worst_inc.max((frames::inclination(&r, &v) - inc).abs());
                let h = v3::cross(&r, &v);
                let n = v3::scale(&h, 1.0 / norm(&h));
                norm(&v3::sub(&n, &n0)).max((v3::dot(&r, &n0) / norm(&r)).abs())
            },
        );
        let (r, v) = rv(&x);
        let (_, aux) = state_derivative(&models, &env, &x, &u, 2.0).unwrap();
        let h_ft = (norm(&r) - 1.0) * R0_FT;
        std::println!(
            "i = {inc_deg} deg: after {seconds} s at {h_ft:.0} ft, {:.0} ft/s, {:.0} lb: max |n - n0| \
             and |r.n0|/r {worst_dir:.2e}, max |i - i_target| {worst_inc:.2e} rad",
            env.scales.speed_ft_s(norm(&v)),
            env.scales.weight_lb(x[6])
        );
        // The flight did something: it burned fuel, sped up and moved far along the plane.
        assert!(
            x[6] < 0.97 && aux.mach > 6.0,
            "m {} Mach {}",
            x[6],
            aux.mach
        );
        assert!(norm(&v3::sub(&r, &r0)) * R0_FT > 500_000.0);
        assert!(worst_dir < 1e-12, "plane deviation {worst_dir:e}");
        assert!(worst_inc < 1e-12, "inclination deviation {worst_inc:e}");
    }
}

// ------------------------------------------------------------------------------------------
// Conversions.

/// velocity() and speed_path_heading() invert each other; flight_path_angle() returns the
/// flight-path angle given; inclination() equals the spherical-trigonometry value
/// cos i = cos(lat) sin(heading) (independent of the flight-path angle); and the launch azimuth
/// of that inclination gives the heading back (ascending for northward headings, descending for
/// southward ones).
#[test]
fn conversions_invert_each_other() {
    let mut worst = [0.0_f64; 5];
    for lat_deg in [-75.0, -28.5, 0.0, 10.0, 28.5, 51.6, 80.0] {
        for lon_deg in [-80.6, 0.0, 135.0] {
            let r = frames::position(1.02, lat_deg * D, lon_deg * D);
            let (rr, lat, lon) = frames::spherical(&r);
            worst[0] = worst[0]
                .max((rr - 1.02).abs())
                .max((lat - lat_deg * D).abs())
                .max((lon - lon_deg * D).abs());
            for head_deg in [-150.0, -90.0, -45.0, 0.0, 30.0, 89.0, 90.0, 120.0, 179.0] {
                for gam_deg in [-20.0, -1.0, 0.0, 3.0, 45.0, 85.0] {
                    let (spd, gam, head) = (0.7, gam_deg * D, head_deg * D);
                    let v = frames::velocity(&r, spd, gam, head).unwrap();
                    let (s, g, h) = frames::speed_path_heading(&r, &v).unwrap();
                    let dh = libm::remainder(h - head, TWO_PI).abs();
                    worst[1] = worst[1]
                        .max((s - spd).abs() / spd)
                        .max((g - gam).abs())
                        .max(dh);
                    worst[2] = worst[2].max((frames::flight_path_angle(&r, &v) - gam).abs());
                    let inc = frames::inclination(&r, &v);
                    let cos_want = libm::cos(lat_deg * D) * libm::sin(head);
                    worst[3] = worst[3].max((libm::cos(inc) - cos_want).abs());
                    // Heading back from the inclination (acos is ill-conditioned near i = 0 or
                    // 180 deg, asin near a due east or west heading: those are left out).
                    if libm::fabs(cos_want) < 0.999 && libm::fabs(libm::cos(head)) > 0.05 {
                        let northward = libm::cos(head) >= 0.0;
                        let az = frames::launch_azimuth(inc, lat_deg * D, northward).unwrap();
                        let d = libm::remainder(az - head, TWO_PI).abs();
                        worst[4] = worst[4].max(d);
                        assert!(d < 1e-9, "lat {lat_deg} head {head_deg}: az {}", az / D);
                    }
                }
            }
        }
    }
    // Inertial <-> Earth-relative velocity.
    let env = Environment::new(W0_LB, true);
    let r = frames::position(1.01, KSC_LAT, KSC_LON);
    let v = frames::velocity(&r, 0.25, 2.0 * D, 70.0 * D).unwrap();
    let back =
        frames::inertial_velocity(&r, &frames::relative_velocity(&r, &v, env.omega), env.omega);
    assert!(norm(&v3::sub(&back, &v)) < 1e-16);
    std::println!(
        "conversion round trips: position {:.1e}, (speed, gamma, heading) {:.1e}, flight-path angle \
         {:.1e}, cos(inclination) {:.1e}, heading via launch azimuth {:.1e} rad",
        worst[0], worst[1], worst[2], worst[3], worst[4]
    );
    assert!(worst[0] < 1e-14, "position round trip {:e}", worst[0]);
    assert!(worst[1] < 1e-13, "velocity round trip {:e}", worst[1]);
    assert!(worst[2] < 1e-12, "flight-path angle {:e}", worst[2]);
    assert!(worst[3] < 1e-14, "inclination {:e}", worst[3]);
}

// ------------------------------------------------------------------------------------------
// Jets against central differences.

/// `state_derivative` on `Jet<9>` (variables r, V, m, alpha, roll) has gradients equal to
/// central differences of the f64 version, with the guidance wind profile on, a rotating Earth,
/// US76 and GHAME at a Mach-6 condition; its values equal the f64 values.
#[test]
fn jet_gradients_match_central_differences() {
    let env = Environment::new(W0_LB, true);
    let (aero, engine) = ghame();
    let wind = WindTable::guidance().unwrap();
    let models = Models {
        atmosphere: &US76,
        aero: &aero,
        engine: &engine,
        wind: &wind,
    };
    let throttle = 1.5;
    let r = frames::position(1.0 + 81_200.0 / R0_FT, 29.1 * D, -79.0 * D);
    let v_rel = frames::velocity(&r, env.scales.speed(6_000.0), 1.5 * D, 62.0 * D).unwrap();
    let v = frames::inertial_velocity(&r, &v_rel, env.omega);
    let x0 = state(&r, &v, 0.93);
    let (alpha, roll) = (4.0 * D, 10.0 * D);
    let point = [x0[0], x0[1], x0[2], x0[3], x0[4], x0[5], x0[6], alpha, roll];

    let f = |p: &[f64; 9]| -> [f64; 7] {
        let x = [p[0], p[1], p[2], p[3], p[4], p[5], p[6]];
        let u = Control {
            alpha: p[7],
            roll: p[8],
        };
        state_derivative(&models, &env, &x, &u, throttle).unwrap().0
    };
    let mut xj = [Jet::<9>::constant(0.0); 7];
    for i in 0..7 {
        xj[i] = Jet::variable(point[i], i);
    }
    let uj = Control {
        alpha: Jet::variable(alpha, 7),
        roll: Jet::variable(roll, 8),
    };
    let (dj, aux) = state_derivative(&models, &env, &xj, &uj, throttle).unwrap();
    assert!(aux.mach > 5.0 && aux.thrust_lbf > 0.0, "{aux:?}");
    let d0 = f(&point);
    for i in 0..7 {
        assert!((dj[i].v - d0[i]).abs() <= 1e-15 * d0[i].abs(), "value {i}");
    }
    // Steps: about 1e-6 of each variable's scale.
    let steps = [1e-7, 1e-7, 1e-7, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6];
    let mut worst = 0.0_f64;
    for i in 3..7 {
        // Row scale: the largest |partial| times its variable's typical size.
        let scale = (0..9).fold(0.0_f64, |s, j| s.max(dj[i].g[j].abs()));
        for j in 0..9 {
            let (mut p, mut q) = (point, point);
            p[j] += steps[j];
            q[j] -= steps[j];
            let fd = (f(&p)[i] - f(&q)[i]) / (2.0 * steps[j]);
            let err = (dj[i].g[j] - fd).abs() / scale;
            worst = worst.max(err);
            assert!(
                err < 1e-6,
                "d(dx[{i}])/d(p[{j}]): jet {:e}, central difference {fd:e}, rel {err:e}",
                dj[i].g[j]
            );
        }
    }
    // Kinematics rows are exact: d(r')/dV = I.
    for i in 0..3 {
        for j in 0..9 {
            assert_eq!(dj[i].g[j], if j == i + 3 { 1.0 } else { 0.0 });
        }
    }
    std::println!("Jet<9> gradients vs central differences: max relative difference {worst:.2e}");
}

/// `costate_rate` (P . f summed on the costates' projections) equals P . f with f from
/// `rates`, to rounding, over random states, costates and controls with winds on a rotating
/// Earth: the value in plain numbers, the value, gradient and Hessian over jets in
/// (r, V, m, alpha, roll) against the jets of `P . rates`.
#[test]
fn costate_rate_is_p_dot_f() {
    let env = Environment::new(W0_LB, true);
    let (aero, engine) = ghame();
    let wind = WindTable::guidance().unwrap();
    let models = Models {
        atmosphere: &US76,
        aero: &aero,
        engine: &engine,
        wind: &wind,
    };
    let area = aero.reference_area_ft2();
    let mut seed = 0x0C05_7A7Eu64;
    let mut uniform = |lo: f64, hi: f64| {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut worst = 0.0_f64;
    for _ in 0..200 {
        let r = frames::position(
            1.0 + uniform(60_000.0, 200_000.0) / R0_FT,
            uniform(-50.0, 50.0) * D,
            uniform(-180.0, 180.0) * D,
        );
        let v_rel = frames::velocity(
            &r,
            env.scales.speed(uniform(4_000.0, 16_000.0)),
            uniform(-5.0, 10.0) * D,
            uniform(0.0, 360.0) * D,
        )
        .unwrap();
        let v = frames::inertial_velocity(&r, &v_rel, env.omega);
        let x = state(&r, &v, uniform(0.7, 1.0));
        let p: [f64; 7] = core::array::from_fn(|_| uniform(-3.0, 3.0));
        let (alpha, roll) = (uniform(-2.0, 20.0) * D, uniform(-3.0, 3.0));
        let throttle = uniform(0.2, 2.0);
        // Plain numbers.
        let c = flight_condition(&models, &env, &x).unwrap();
        let u = Control { alpha, roll };
        let f = forces(&models, &c, alpha, throttle).unwrap();
        let dx = rates(&env, area, &c, &u, &f);
        let q = CostateProjections::of(&c, &p);
        let h = costate_rate(&env, area, &q, c.qbar, c.inv_w, &u, &f);
        let (mut want, mut mag) = (0.0, 0.0);
        for i in 0..7 {
            want += p[i] * dx[i];
            mag += (p[i] * dx[i]).abs();
        }
        assert!(
            (h - want).abs() <= 1e-14 * mag,
            "H {h} against P . f {want}"
        );
        // Jets.
        let xj: [Jet<9>; 7] = core::array::from_fn(|i| Jet::variable(x[i], i));
        let uj = Control {
            alpha: Jet::variable(alpha, 7),
            roll: Jet::variable(roll, 8),
        };
        let cj = flight_condition(&models, &env, &xj).unwrap();
        let fj = forces(&models, &cj, uj.alpha, throttle).unwrap();
        let dxj = rates(&env, area, &cj, &uj, &fj);
        let hj = costate_rate(
            &env,
            area,
            &CostateProjections::of(&cj, &p),
            cj.qbar,
            cj.inv_w,
            &uj,
            &fj,
        );
        for k in 0..9 {
            let (mut g, mut gm) = (0.0, 0.0);
            for i in 0..7 {
                g += p[i] * dxj[i].g[k];
                gm += (p[i] * dxj[i].g[k]).abs();
            }
            assert!((hj.g[k] - g).abs() <= 1e-13 * gm, "dH/dy_{k}");
            for l in 0..9 {
                let (mut hh, mut hm) = (0.0, 0.0);
                for i in 0..7 {
                    hh += p[i] * dxj[i].h[k][l];
                    hm += (p[i] * dxj[i].h[k][l]).abs();
                }
                let err = (hj.h[k][l] - hh).abs() / hm.max(f64::MIN_POSITIVE);
                worst = worst.max(err);
                assert!(
                    err <= 1e-13,
                    "d2H/dy_{k}dy_{l}: {} against {hh}",
                    hj.h[k][l]
                );
            }
        }
    }
    std::println!("costate_rate vs P . rates: worst Hessian error {worst:.2e} of the terms' sum");
}

// ------------------------------------------------------------------------------------------
// Bad input.

/// Non-finite state, non-positive mass, Mach, alpha or altitude outside the models, throttle out
/// of range and a bad step give typed errors (no panic, no NaN).
#[test]
fn bad_input_gives_typed_errors() {
    let env = Environment::new(W0_LB, true);
    let (aero, engine) = ghame();
    let models = Models {
        atmosphere: &US76,
        aero: &aero,
        engine: &engine,
        wind: &NoWind,
    };
    let r = frames::position(1.0 + 80_000.0 / R0_FT, KSC_LAT, KSC_LON);
    let v_at = |ft_s: f64, r: &Vec3| {
        frames::inertial_velocity(
            r,
            &frames::velocity(r, env.scales.speed(ft_s), 0.0, 80.0 * D).unwrap(),
            env.omega,
        )
    };
    let v = v_at(6_000.0, &r);
    let good = state(&r, &v, 1.0);
    let u = Control {
        alpha: 4.0 * D,
        roll: 0.0,
    };
    let eval = |x: &[f64; 7], u: &Control<f64>, throttle: f64| {
        state_derivative(&models, &env, x, u, throttle).map(|(d, _)| d)
    };
    let d = eval(&good, &u, 1.0).unwrap();
    assert!(d.iter().all(|z| z.is_finite()));

    let is_out_of_range = |res: Result<[f64; 7], Error>, name: &str| match res {
        Err(Error::OutOfRange { what, .. }) => assert_eq!(what, name),
        other => panic!("want OutOfRange({name}), got {other:?}"),
    };
    // Non-finite state components: position, velocity, mass.
    for k in 0..7 {
        for bad in [f64::NAN, f64::INFINITY] {
            let mut x = good;
            x[k] = bad;
            let res = eval(&x, &u, 1.0);
            assert!(
                matches!(res, Err(Error::NonFinite { .. } | Error::Invalid { .. })),
                "x[{k}] = {bad}: {res:?}"
            );
        }
    }
    // Zero and negative mass.
    for m in [0.0, -0.5] {
        let mut x = good;
        x[6] = m;
        assert!(matches!(eval(&x, &u, 1.0), Err(Error::Invalid { .. })));
    }
    // Mach 30 (above the model's 24).
    let a = US76.sample(80_000.0).unwrap().speed_of_sound;
    let x = state(&r, &v_at(30.0 * a, &r), 1.0);
    is_out_of_range(eval(&x, &u, 1.0), "mach");
    // Alpha outside [-3, 21] deg, and NaN alpha or roll.
    for alpha in [-5.0 * D, 25.0 * D] {
        let u = Control { alpha, roll: 0.0 };
        is_out_of_range(eval(&good, &u, 1.0), "alpha_rad");
    }
    let nan_alpha = Control {
        alpha: f64::NAN,
        roll: 0.0,
    };
    assert!(matches!(
        eval(&good, &nan_alpha, 1.0),
        Err(Error::NonFinite { .. })
    ));
    let nan_roll = Control {
        alpha: 0.0,
        roll: f64::NAN,
    };
    assert!(matches!(
        eval(&good, &nan_roll, 1.0),
        Err(Error::NonFinite { what: "roll" })
    ));
    // Altitude below -5 km (US76's lower limit).
    let deep = frames::position(1.0 - 6_000.0 / 0.3048 / R0_FT, KSC_LAT, KSC_LON);
    is_out_of_range(
        eval(&state(&deep, &v_at(3_000.0, &deep), 1.0), &u, 1.0),
        "altitude_ft",
    );
    // Throttle out of [0, 2].
    is_out_of_range(eval(&good, &u, 2.5), "throttle");
    is_out_of_range(eval(&good, &u, -0.1), "throttle");
    assert!(eval(&good, &u, f64::NAN).is_err());
    // The same errors on the jet path.
    let mut xj = [Jet::<9>::constant(0.0); 7];
    for i in 0..7 {
        xj[i] = Jet::variable(good[i], i);
    }
    let uj = Control {
        alpha: Jet::variable(25.0 * D, 7),
        roll: Jet::constant(0.0),
    };
    assert!(matches!(
        state_derivative(&models, &env, &xj, &uj, 1.0),
        Err(Error::OutOfRange {
            what: "alpha_rad",
            ..
        })
    ));
    // The propagator: a NaN step is an error, and a trajectory that dives out of the atmosphere
    // model stops with the model's error instead of running on with NaN.
    let mut f = |_t: f64, x: &[f64; 7]| eval(x, &u, 1.0);
    let mut obs = |_t: f64, _x: &[f64; 7]| true;
    assert!(matches!(
        propagate(&mut f, 0.0, &good, f64::NAN, 10, &mut obs),
        Err(Error::NonFinite { .. })
    ));
    let low = frames::position(1.0 - 4_900.0 / 0.3048 / R0_FT, KSC_LAT, KSC_LON);
    let mut dive = state(&low, &v_at(3_000.0, &low), 1.0);
    let vdown = v3::scale(&low, -env.scales.speed(500.0) / norm(&low));
    for i in 0..3 {
        dive[3 + i] += vdown[i];
    }
    let mut f = |_t: f64, x: &[f64; 7]| -> Result<[f64; 7], Error> {
        let u = Control {
            alpha: 0.0,
            roll: 0.0,
        };
        state_derivative(&models, &env, x, &u, 0.0).map(|(d, _)| d)
    };
    let res = propagate(&mut f, 0.0, &dive, env.scales.time(0.5), 100, &mut obs);
    assert!(
        matches!(res, Err(Error::OutOfRange { .. })),
        "dive below -5 km: {res:?}"
    );
}
