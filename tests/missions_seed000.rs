//! Seed 000's missions flown from the shipped problem files, checked against the seed's worked
//! numbers (the lecture slides "Launch Dynamics II: 2-Dimensional Equations of Motion",
//! docs/physics.md §8, shared/seeds/000_2fcc02d732df7018.txt; line numbers below) and analytic
//! two-body relations.
//!
//! ascent uses g0 = 9.80665 m/s^2; seed 000 uses 9.8067 (V2) and 9.806 (kick motor). Where
//! the seed's g0 matters the tolerance below says how much it moves the number.

use ascent::dynamics::Point;
use ascent::earth::G0;
use ascent::mission::{self, Flight, Mission, Status};
use ascent::problem;
use std::path::Path;

fn load(name: &str) -> Mission {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    problem::load(&path)
        .unwrap_or_else(|e| panic!("{e}"))
        .mission
}

fn phase_index(m: &Mission, name: &str) -> usize {
    m.phases
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("no phase '{name}'"))
}

/// The point recorded when phase `name` started (its first record).
fn phase_start(m: &Mission, f: &Flight, name: &str) -> Point {
    let i = phase_index(m, name);
    f.records
        .iter()
        .find(|r| r.phase == i)
        .unwrap_or_else(|| panic!("phase '{name}' never started"))
        .point
        .clone()
}

fn event_time(f: &Flight, name: &str) -> f64 {
    f.events
        .iter()
        .find(|e| e.name == name)
        .unwrap_or_else(|| panic!("no event '{name}' in {:?}", f.events))
        .time_s
}

fn fly_completed(m: &Mission) -> Flight {
    let f = mission::fly(m);
    assert_eq!(f.status, Status::Completed, "{}: {}", m.name, f.reason);
    f
}

// ------------------------------------------------------------------------------------------
// V2 (problems/v2.toml)
// ------------------------------------------------------------------------------------------

/// Seed 000 V2 thrust model (lines 952-1000), evaluated through ascent::vehicle.
#[test]
fn v2_thrust_model_matches_seed() {
    let m = load("v2.toml");
    let stage = &m.vehicle.stages[0];
    let e = &stage.engine;
    let p0 = 101_325.0; // sea-level pressure, seed line 960

    // F_vac 311,800 N (line 901) and F_sl 264,745.3 N (line 902). The seed rounds A_exit to
    // 0.46439 m^2 (5 digits, +-5e-6 m^2), which moves F_sl by up to 5e-6 * 101325 = 0.51 N.
    let f_vac = e.thrust(0.0, 1.0, 0.0);
    let f_sl = e.thrust(0.0, 1.0, p0);
    assert!((f_vac - 311_800.0).abs() < 1e-6, "F_vac {f_vac}");
    assert!((f_sl - 264_745.3).abs() < 0.6, "F_sl {f_sl}");
    // A_exit = (F_vac - F_sl)/p0 = 0.46439 m^2 (line 960), recovered from the thrust model.
    let a_exit = (f_vac - f_sl) / p0;
    assert!((a_exit - 0.46439).abs() < 5e-6, "A_exit {a_exit}");

    // mdot = F_vac/(g0 Isp) = 133.032 kg/s (line 966, g0 9.8067). Our g0 is 5.1e-6 smaller in
    // relative terms, which raises mdot by 6.8e-4 kg/s; with the seed's rounding (5e-4) the
    // tolerance is 1.5e-3 kg/s.
    let mdot = e.mass_flow(0.0);
    assert!((mdot - 133.032).abs() < 1.5e-3, "mdot {mdot}");

    // P_exit = (F_vac - mdot V_exit)/A_exit = 41,192.96 Pa with V_exit 2200 m/s (lines 976-978).
    // dP/dmdot = -V_exit/A_exit = -4737 Pa per kg/s, so our 4.3e-4 kg/s larger mdot lowers
    // P_exit by about 2.05 Pa: tolerance 3 Pa.
    let p_exit = (f_vac - mdot * 2200.0) / e.exit_area_m2;
    assert!((p_exit - 41_192.96).abs() < 3.0, "P_exit {p_exit}");

    // Burn time = propellant / mdot = 8797/133.032 = 66.13 s (line 968; the "68 s" of line 920
    // is the seed's inconsistency, lines 970-972). Seed rounding 0.005 s, g0 difference
    // 66.13 * 5.1e-6 = 3.4e-4 s: tolerance 0.006 s.
    let t_burn = e.burn_time_for(stage.propellant_mass_kg, 1.0);
    assert!((t_burn - 66.13).abs() < 0.006, "burn time {t_burn}");

    // Ideal dV = g0 Isp ln(12805/4008) = 2722.42 m/s (lines 990-992). Our lift-off mass is
    // 2964.4 + 8797 + 1043.56 = 12804.96 kg and burnout mass 4007.96 kg (the seed rounds both
    // to the kg): ln changes by 6.9e-6, i.e. 0.016 m/s; the g0 difference adds 0.014 m/s.
    // Tolerance 0.05 m/s.
    let m0 = m.vehicle.initial_mass();
    let mf = m0 - stage.propellant_mass_kg;
    let dv = G0 * e.isp_vac_s.at(0.0) * (m0 / mf).ln();
    assert!((dv - 2722.42).abs() < 0.05, "ideal dV {dv}");
}

/// The flown V2: burnout time, burnout mass and speed, apogee of the burnout orbit, impact.
#[test]
fn v2_flight_matches_seed() {
    let m = load("v2.toml");
    let f = fly_completed(&m);
    let stage = &m.vehicle.stages[0];

    // Lift-off thrust is the sea-level thrust of the seed's model, 264,745.3 N (line 902),
    // within the 0.51 N that the 5-digit A_exit allows (see above).
    let liftoff = f.records[0].point.clone();
    assert!(
        (liftoff.f.thrust_n - 264_745.3).abs() < 0.6,
        "lift-off thrust {}",
        liftoff.f.thrust_n
    );

    // Burnout on propellant depletion at propellant/mdot = 8797 g0 239 / 311800 (lines 966-968),
    // located to the event tolerance (1e-9 s; 1e-6 s allows for rounding of the 66 s time).
    let t_bo = event_time(&f, "burnout a4");
    let t_expected = 8797.0 * G0 * 239.0 / 311_800.0;
    assert!(
        (t_bo - t_expected).abs() < 1e-6,
        "burnout at {t_bo}, expected {t_expected}"
    );
    // ... which is the seed's 66.13 s (line 968) to its rounding plus the g0 difference (0.006 s).
    assert!((t_bo - 66.13).abs() < 0.006, "burnout at {t_bo}");

    let bo = phase_start(&m, &f, "coast");
    assert!((bo.t - t_bo).abs() < 1e-9);
    // Burnout mass: the seed's 4008 kg "M_dry" (lines 905, 917) = 2964.4 + 1043.56 kg (lines
    // 1039, 1041); the whole 8797 kg of propellant is burned.
    let dry = m.vehicle.initial_mass() - stage.propellant_mass_kg;
    assert!(
        (bo.x.mass_kg - dry).abs() < 1e-6,
        "burnout mass {}",
        bo.x.mass_kg
    );
    assert!((dry - 4008.0).abs() < 0.05);

    // Burnout speed vs the seed's "Burnout Velocity 5,500 km/hr" (line 924) = 1527.8 m/s. That
    // figure is a V2 specification (earth-relative), so the earth-relative (air) speed is
    // compared. Tolerance 10 % (153 m/s), which the seed's own data allow:
    //  * its burn-time inconsistency: reading "68 s" needs Isp 245.77 s (line 972), 77 m/s more
    //    ideal dV (2799.54 vs 2722.42 m/s, lines 992, 1000), 5 % of 1528 m/s;
    //  * its unstated trajectory (no kick, site or azimuth in the text): the gravity loss
    //    g int(sin gamma) dt is 648 m/s for a vertical 66 s burn and about 0.7-0.85 of that
    //    for burnout flight-path angles of 40-60 deg, a spread of about +-50 m/s (3 %);
    //  * "~5,500" has two significant figures (+-50 km/h = +-14 m/s, 1 %).
    let v_bo = bo.f.air_speed_m_s;
    assert!(
        (v_bo / 1527.8 - 1.0).abs() < 0.10,
        "burnout air speed {v_bo} m/s"
    );

    // Apogee altitude of the instantaneous orbit at burnout vs the seed's 93.45 km above its
    // oblate earth (lines 1063-1066), measured here the same way (apogee radius minus the
    // ellipsoid's radius at the burnout latitude). Only a loose range, [0.6, 1.4] x 93.45 km:
    // the apogee height is about h_bo + (V sin gamma)^2 / (2 g), set by the burnout flight-path
    // angle, which the seed leaves unstated (kick, site and azimuth are not in its text); near
    // 45 deg each degree of gamma moves (V sin gamma)^2 / 2g by about 3.5 %, and the earth's
    // rotation (275 m/s east at 54 N, direction unknown in the seed) moves the inertial orbit
    // too. The range still rejects a vertical shot (V2: 206 km, line 938) and a flat one.
    let h_apo = bo.orbit().apoapsis_radius_m - m.env.earth.surface_radius(bo.f.geometry.lat());
    assert!(
        (0.6 * 93.45e3..1.4 * 93.45e3).contains(&h_apo),
        "burnout-orbit apogee altitude {} km",
        h_apo / 1e3
    );

    // The flight goes on over apogee and ends at impact: the terminating phase at altitude 0.
    assert!(event_time(&f, "descent") > t_bo);
    let last = f.last().unwrap().point.clone();
    assert_eq!(f.last().unwrap().phase, phase_index(&m, "impact"));
    assert!(
        last.f.altitude_m.abs() < 1e-3,
        "final altitude {}",
        last.f.altitude_m
    );
    eprintln!(
        "v2: burnout t {t_bo:.4} s, air speed {v_bo:.1} m/s (inertial {:.1}), burnout-orbit apogee {:.2} km, impact t {:.2} s",
        bo.x.vr_m_s.hypot(bo.x.vv_m_s),
        h_apo / 1e3,
        last.t
    );
}

// ------------------------------------------------------------------------------------------
// Continuous-thrust GTO (problems/gto_electric.toml), seed 000 lines 1100-1364
// ------------------------------------------------------------------------------------------

#[test]
fn gto_electric_matches_seed() {
    let m = load("gto_electric.toml");
    let mu = m.env.earth.mu_m3_s2;
    let f = fly_completed(&m);
    let end = f.last().unwrap().point.clone();
    assert_eq!(f.last().unwrap().phase, phase_index(&m, "cutoff"));
    let (t, a, e, mass) = (end.t, end.orbit().a_m, end.orbit().e, end.x.mass_kg);
    eprintln!(
        "gto: t {t:.1} s, a {:.3} km, e {e:.6}, m {mass:.3} kg",
        a / 1e3
    );

    // Cut-off exactly on the event: a(1+e) = 42164.2 km (lines 1199-1201). The event is
    // root-found to 1e-9 s on the dense output and a(1+e) rises at well under 1 km/s, so 1 m
    // is generous.
    let r_apo = 42_164.2e3;
    assert!(
        (end.orbit().apoapsis_radius_m - r_apo).abs() < 1.0,
        "apogee radius {}",
        end.orbit().apoapsis_radius_m
    );
    assert!((a * (1.0 + e) - r_apo).abs() < 1.0);

    // The seed's results (lines 1194-1233) come from a coarse integration. Against them, with
    // this flight at rel_tol 1e-12: burn time 417,469 s (-0.13 %), a 38,801.9 km (-0.07 %),
    // mass 829.72 kg (+0.03 %), e 0.086652 (+0.95 %: the accurate e is about 1 % above the
    // seed's, docs/physics.md §8). Tolerances: 0.5 % for t, a, m; 2 % for e.
    assert!((t / 418_000.0 - 1.0).abs() < 0.005, "burn time {t}");
    assert!((a / 38_830.0e3 - 1.0).abs() < 0.005, "a {a}");
    assert!((mass / 829.5 - 1.0).abs() < 0.005, "final mass {mass}");
    assert!((e / 0.08584 - 1.0).abs() < 0.02, "e {e}");
    // Constant mass flow: m = m0 - F/(g0 Isp) t exactly (the seed's 170.5 kg, line 1233, is
    // this at its 418,000 s).
    let m0 = m.vehicle.initial_mass();
    assert!((mass - (m0 - 10.0 / (G0 * 2500.0) * t)).abs() < 1e-6);

    // Circularization at apogee (lines 1245-1269): dV = sqrt(mu/r) - sqrt(2 mu/r - mu/a)
    // = 3.0746 - 2.9397 = 0.135 km/s. The seed's 0.135 carries +-0.5 m/s of rounding; using
    // the accurate a, which is 0.08 % below the seed's because e is 1 % above it
    // (a = 42164.2 km / (1 + e)), raises dV by about mu/(2 V_apo a^2) * 30 km = 1.4 m/s.
    // Tolerance 2 m/s.
    let v_geo = (mu / r_apo).sqrt();
    let v_apo = (2.0 * mu / r_apo - mu / a).sqrt();
    let dv = v_geo - v_apo;
    // sqrt(3.986e5/42164.2) = 3.074657 km/s; the seed truncates it to 3.0746 (line 1247).
    assert!((v_geo - 3074.6).abs() < 0.1, "V_GEO {v_geo}");
    assert!((dv - 135.0).abs() < 2.0, "circularization dV {dv}");

    // Kick-motor propellant at Isp 270 s with the seed's g0 9.806 (lines 1277-1315):
    // m (1 - exp(-dV/(g0 Isp))) = 829.5 - 788.2 = 41.2 kg. It changes by m/(g0 Isp) = 0.31 kg
    // per m/s of dV, so the 1.4 m/s above moves it by 0.44 kg; with the seed's 0.05 kg
    // rounding the tolerance is 0.6 kg.
    let kick = mass * (1.0 - (-dv / (9.806 * 270.0)).exp());
    assert!((kick - 41.2).abs() < 0.6, "kick propellant {kick}");
    eprintln!("gto: circularization dV {dv:.2} m/s, kick propellant {kick:.2} kg");
}

// LEO 8530 km -> MEO 13,200 km (seed 000 lines 1429-1610, problems/leo_meo_*.toml): tests/leo_meo.rs.
