//! Propagator physics against numbers from outside the code: the seeds' worked examples (source
//! documents, docs/physics.md §8) and two-body analytic solutions, flown through problem files
//! as a user would.

use ascent::atmosphere::us1976;
use ascent::dynamics::{Environment, Plane, State, Wind};
use ascent::earth::{Earth, Shape};
use ascent::interp::Table1;
use ascent::mission::{fly, Status};
use ascent::{orbit, problem};
use std::f64::consts::PI;

const MU: f64 = 3.986004418e14;

/// Seed 000 app. 1: launch latitude 35 N, plane azimuth 65 deg, inertial speed 1 km/s at 85 deg,
/// 10 km altitude, wind 50 m/s from 75 deg, earth surface speed 0.4638 km/s at the equator.
fn seed_airspeed(speed: f64, gamma_deg: f64, az_deg: f64) -> f64 {
    let omega = 7.292115e-5;
    let r = 463.8 / omega; // the seed's equatorial surface speed 0.4638 km/s
    let env = Environment {
        earth: Earth {
            shape: Shape::Spherical { radius_m: r },
            mu_m3_s2: MU,
            rotation_rad_s: omega,
            j2: 0.0,
        },
        atmosphere: ascent::atmosphere::Atmosphere::Us1976,
        wind: Some(Wind {
            speed_m_s: Table1::new(vec![0.0], vec![50.0]).unwrap(),
            from_azimuth_rad: Table1::new(vec![0.0], vec![75f64.to_radians()]).unwrap(),
        }),
        plane: Plane {
            lat0: 35f64.to_radians(),
            az0: az_deg.to_radians(),
        },
    };
    let g = gamma_deg.to_radians();
    let x = State {
        vr_m_s: speed * g.sin(),
        vv_m_s: speed * g.cos(),
        r_m: r,
        nu_rad: 0.0,
        mass_kg: 1.0,
    };
    let geo = env.frame().geometry(0.0);
    let (a, b, c) = env.air_velocity(&x, &geo, 10_000.0);
    (a * a + b * b + c * c).sqrt()
}

#[test]
fn seed_000_airspeed_dynamic_pressure_and_mach() {
    // Seed 000 app. 1 prints 1028.93 m/s from components rounded to 4-5 digits: 0.01 m/s.
    let v = seed_airspeed(1000.0, 85.0, 65.0);
    assert!((v - 1028.93).abs() < 0.01, "airspeed {v}");
    // The seed's q and Mach use rho 0.4127 kg/m^3 and T 223.15 K, the 10 km *geopotential* row.
    let h = 6_356_766.0 * 10_000.0 / (6_356_766.0 - 10_000.0);
    let air = us1976(h);
    let q = 0.5 * air.density_kg_m3 * v * v;
    assert!((q / 1e3 - 218.46).abs() < 0.02, "q {q}");
    // The seed uses R = 287.055 for a = 299.46 m/s; M = 3.44 to the printed two decimals.
    assert!((v / air.speed_of_sound_m_s - 3.44).abs() < 0.005);
    // Due-east case: 2 km/s at 45 deg gives 1781.05 m/s.
    let v_east = seed_airspeed(2000.0, 45.0, 90.0);
    assert!(
        (v_east - 1781.05).abs() < 0.02,
        "due-east airspeed {v_east}"
    );
}

fn orbit_problem(a_m: f64, e: f64, anomaly_deg: f64, phases: &str) -> String {
    format!(
        r#"
name = "kepler"
[earth]
model = "spherical"
radius_m = 6378137.0
mu_m3_s2 = {MU:e}
rotation_rad_s = 0.0
[atmosphere]
model = "vacuum"
[launch]
kind = "orbit"
semi_major_axis_m = {a_m:e}
eccentricity = {e}
true_anomaly_deg = {anomaly_deg}
[vehicle]
payload_mass_kg = 100.0
[integrator]
method = "dormand_prince"
rel_tol = 1e-13
abs_tol = 1e-13
max_step_s = 600.0
{phases}
"#
    )
}

#[test]
fn kepler_orbit_conserves_energy_and_momentum_over_ten_revolutions() {
    let (a, e) = (1.2e7, 0.3);
    let period = 2.0 * PI * (a * a * a / MU).sqrt();
    let src = orbit_problem(
        a,
        e,
        0.0,
        &format!(
            r#"
[[phases]]
name = "coast"
start = {{ time_s = 0.0 }}
steering = {{ law = "prograde" }}
[[phases]]
name = "end"
start = {{ time_s = {} }}
terminate = true
"#,
            10.0 * period
        ),
    );
    let p = problem::parse(&src, "kepler.toml").expect("valid problem");
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    // Two-body invariants: energy -mu/(2a), angular momentum sqrt(mu a (1 - e^2)).
    let energy = -MU / (2.0 * a);
    let h = (MU * a * (1.0 - e * e)).sqrt();
    for r in &flight.records {
        let x = r.point.x;
        let en = 0.5 * (x.vr_m_s * x.vr_m_s + x.vv_m_s * x.vv_m_s) - MU / x.r_m;
        assert!(
            ((en - energy) / energy).abs() < 1e-10,
            "energy drift at t = {}",
            r.point.t
        );
        assert!(
            ((x.r_m * x.vv_m_s - h) / h).abs() < 1e-10,
            "momentum drift at t = {}",
            r.point.t
        );
    }
    // Back at periapsis after ten periods: radius a(1 - e) and ten full turns of nu.
    let end = flight.last().unwrap().point.x;
    assert!((end.r_m - a * (1.0 - e)).abs() < 1e-3, "radius {}", end.r_m);
    assert!((end.nu_rad - 20.0 * PI).abs() < 1e-9, "nu {}", end.nu_rad);
}

#[test]
fn apogee_passage_is_located_at_the_kepler_time() {
    let (a, e, f0) = (2.0e7, 0.4, 30f64);
    let src = orbit_problem(
        a,
        e,
        f0,
        r#"
[[phases]]
name = "coast"
start = { time_s = 0.0 }
steering = { law = "prograde" }
[[phases]]
name = "apogee"
start = { apogee = true }
terminate = true
"#,
    );
    let p = problem::parse(&src, "apogee.toml").expect("valid problem");
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    // Kepler's equation: t_apo = (pi - M0) / n.
    let n = (MU / a.powi(3)).sqrt();
    let expected = (PI - orbit::mean_anomaly(e, f0.to_radians())) / n;
    let t = flight
        .events
        .iter()
        .find(|ev| ev.name == "apogee")
        .unwrap()
        .time_s;
    assert!(
        (t - expected).abs() < 1e-6,
        "apogee at {t}, Kepler {expected}"
    );
}
