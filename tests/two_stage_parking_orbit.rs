//! The Falcon-9-like ascent of problems/two_stage_parking_orbit.toml, optimized as a user would
//! with `ascent optimize`: a 200 km-perigee parking orbit held by an event constraint, a coast to
//! apogee, a circularization at 700 km, and the fairing dropped by a side event at 110 km.
//!
//! Expected numbers come from the file's own targets, the earth's rotation and the rocket
//! equation (g0 = 9.80665 m/s^2), not from runs.

use ascent::optimizer::{self, sqp::SqpStatus};
use ascent::problem;
use std::path::Path;

const MU: f64 = 3.986004418e14;
const R_EARTH_M: f64 = 6_378_137.0;

#[test]
fn the_parking_orbit_ascent_converges_with_its_perigee_held_and_ends_circular_at_700_km() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/two_stage_parking_orbit.toml");
    let p = problem::load(&path).expect("loads");
    let f = p.formulation.as_ref().expect("[optimize]");
    let opt = optimizer::optimize(&p.mission, f, optimizer::Options::default()).expect("runs");
    let r = &opt.result;
    assert_eq!(r.status, SqpStatus::Converged, "{}", r.message);
    // The file's tolerances: optimality 1e-6, feasibility 1e-7.
    assert!(
        r.kkt_optimality <= 1e-6 && r.max_violation <= 1e-7,
        "{}",
        r.message
    );

    // The parking orbit when stage 2 first cuts off: perigee >= 200 km (scale 10 km), and held
    // there: the constraint is active (a free perigee would sit elsewhere).
    let flight = &opt.flight;
    let coast = p
        .mission
        .phases
        .iter()
        .position(|ph| ph.name == "parking_coast")
        .unwrap();
    let at_cutoff = flight
        .records
        .iter()
        .find(|rec| rec.phase == coast)
        .unwrap()
        .point
        .clone();
    let perigee = at_cutoff.orbit().periapsis_radius_m - R_EARTH_M;
    assert!(perigee >= 200.0e3 - 1e-7 * 1e4, "perigee {perigee} m");
    assert!(
        perigee <= 200.0e3 + 1.0,
        "the perigee constraint is not active: {perigee} m"
    );

    // The final orbit: radius 7,078,137 m (scale 1 km), e <= 1e-4, so both apsides within
    // a e = 708 m of 700 km, and the speed within e v of the circular sqrt(mu / r).
    let end = flight.last().unwrap().point.clone();
    let r_target = R_EARTH_M + 700.0e3;
    assert!(
        (end.x.r_m - r_target).abs() <= 1e-7 * 1e3,
        "r = {} m",
        end.x.r_m
    );
    assert!(
        end.orbit().e <= 1e-4 * (1.0 + 1e-7),
        "e = {}",
        end.orbit().e
    );
    let v = (end.x.vr_m_s.powi(2) + end.x.vv_m_s.powi(2)).sqrt();
    let v_circ = (MU / r_target).sqrt();
    assert!(
        (v - v_circ).abs() <= 1e-4 * v_circ,
        "v = {v} m/s vs {v_circ} m/s"
    );

    // The plane: launched for an inclination of 28.56 deg (the site's latitude, so due east), the
    // 2-D flight keeps it; and the coast stays above its 150 km path floor.
    // (cos i = cos(latitude) sin(azimuth) on the flight's great circle, spherical trigonometry)
    let g = &end.f.geometry;
    let inclination = (g.cos_lat * g.sin_az).clamp(-1.0, 1.0).acos().to_degrees();
    assert!((inclination - 28.56).abs() < 1e-9, "{inclination} deg");
    let lowest = flight
        .records
        .iter()
        .filter(|rec| rec.phase == coast)
        .map(|rec| rec.point.f.altitude_m)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest >= 150.0e3, "the coast dips to {lowest} m");

    // Burned to depletion: final mass = payload + stage-2 dry mass (fairing and stage 1 gone).
    let payload = opt.design[0];
    assert!(
        (end.x.mass_kg - (payload + 3900.0)).abs() < 1e-6,
        "{} kg",
        end.x.mass_kg
    );

    // The fairing went at 110 km, during the stage-2 burn (the side event fires in any phase).
    let jettison = flight
        .events
        .iter()
        .find(|e| e.name == "fairing_jettison")
        .unwrap();
    let row = flight
        .records
        .iter()
        .find(|rec| rec.point.t == jettison.time_s)
        .unwrap();
    assert!(
        (row.point.f.altitude_m - 110.0e3).abs() < 1.0,
        "{} m",
        row.point.f.altitude_m
    );
    assert_eq!(p.mission.phases[row.phase].name, "stage2_burn1");

    // Delta-v, the flight's integral of thrust / mass, against the rocket equation
    // dV = g0 Isp ln(m0 / m1). Stage 2 burns in vacuum: its two burns, split where the fairing
    // drops (287.46 kg/s = 981 kN / (g0 348 s) burned until then), agree to the trapezoidal
    // rule's error on 1 s steps (1e-4 is far above it). Stage 1 flies through the air: its
    // thrust is below the vacuum value by at most the sea-level loss, 1 - 7607 / 8227 = 7.5 %.
    let g0 = 9.80665;
    let start2 = p
        .mission
        .phases
        .iter()
        .position(|ph| ph.name == "stage2_burn1")
        .unwrap();
    let dv1 = flight.phase_start_delta_v_m_s[start2];
    let dv2 = flight.peaks.delta_v_m_s - dv1;
    let m_liftoff = flight.records[0].point.x.mass_kg;
    let m1 = m_liftoff - 395_700.0;
    let rocket1 = g0 * 311.0 * (m_liftoff / m1).ln();
    assert!(
        dv1 < rocket1 && dv1 > (1.0 - 0.075) * rocket1,
        "stage 1: {dv1} vs {rocket1} m/s"
    );
    let t_ignition = flight
        .events
        .iter()
        .find(|e| e.name == "stage2_burn1")
        .unwrap()
        .time_s;
    let m2 = m1 - 25_600.0;
    let m_drop = m2 - 981.0e3 / (g0 * 348.0) * (jettison.time_s - t_ignition);
    let rocket2 = g0 * 348.0 * ((m2 / m_drop).ln() + ((m_drop - 1900.0) / end.x.mass_kg).ln());
    assert!(
        (dv2 - rocket2).abs() < 1e-4 * rocket2,
        "stage 2: {dv2} vs {rocket2} m/s"
    );
    // No flight reaches the orbit with less than its circular speed less the pad's eastward
    // speed (465.1 m/s x cos 28.56 deg), 7,096 m/s; an ascent loses 1 to 2.5 km/s to gravity and
    // drag on top.
    let dv = dv1 + dv2;
    let ideal = v_circ - 465.1 * 28.56_f64.to_radians().cos();
    assert!(
        dv > ideal + 1000.0 && dv < ideal + 2500.0,
        "dV {dv} m/s, ideal {ideal} m/s"
    );
}
