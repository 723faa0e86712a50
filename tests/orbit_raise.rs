//! The shipped finite-burn orbit raise (problems/orbit_raise.toml, docs/orbit-raise.md): Dymos'
//! two-burn orbit raise, 1 DU -> 3 DU circular with c = 1.5 DU/TU and a0 = 0.1 DU/TU^2, posed in
//! SI and optimized as `ascent optimize problems/orbit_raise.toml` does.

use ascent::optimizer::{self, sqp::SqpStatus};
use ascent::problem;
use ascent::vehicle::ThrustCurve;
use std::path::Path;

/// Canonical units of the file: DU is the start radius (a 300 km orbit; see the file's header).
const DU_M: f64 = 6_678_137.0;
const MU_M3_S2: f64 = 3.986004418e14;
const G0: f64 = 9.80665;
/// Dymos' result (finite_burn_orbit_raise/test/test_ex_two_burn_orbit_raise.py asserts
/// deltav = 0.3995 DU/TU with a relative tolerance of 2e-3).
const DYMOS_DV: f64 = 0.3995;
const TARGET_R_DU: f64 = 3.0;

fn tu_s() -> f64 {
    (DU_M.powi(3) / MU_M3_S2).sqrt()
}
fn vu_m_s() -> f64 {
    DU_M / tu_s()
}

fn shipped() -> problem::Problem {
    load("orbit_raise.toml")
}

fn load(name: &str) -> problem::Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    problem::load(&path).unwrap_or_else(|e| panic!("problems/{name} loads: {e}"))
}

fn constant(c: &ThrustCurve) -> f64 {
    match c {
        ThrustCurve::Constant(v) => *v,
        ThrustCurve::Table(_) => panic!("the motor has constant thrust and Isp"),
    }
}

/// Exhaust velocity of the file's motor, m/s.
fn exhaust_velocity_m_s(p: &problem::Problem) -> f64 {
    G0 * constant(&p.mission.vehicle.stages[0].engine.isp_vac_s)
}

/// The impulsive Hohmann transfer r1 -> r2 in canonical units (mu = 1), written out here.
fn hohmann_dv(r1: f64, r2: f64) -> f64 {
    (1.0 / r1).sqrt() * ((2.0 * r2 / (r1 + r2)).sqrt() - 1.0)
        + (1.0 / r2).sqrt() * (1.0 - (2.0 * r1 / (r1 + r2)).sqrt())
}

#[test]
fn the_file_poses_the_canonical_problem() {
    let p = shipped();
    let m = &p.mission;
    assert_eq!(m.env.earth.mu_m3_s2, MU_M3_S2);
    let x0 = m.initial_state;
    // Circular at 1 DU: r = 1, Vr = 0, Vv = 1 DU/TU.
    assert!((x0.r_m / DU_M - 1.0).abs() < 1e-12, "r0 = {} m", x0.r_m);
    assert!(x0.vr_m_s.abs() < 1e-9, "Vr0 = {}", x0.vr_m_s);
    assert!(
        (x0.vv_m_s / vu_m_s() - 1.0).abs() < 1e-12,
        "Vv0 = {}",
        x0.vv_m_s
    );
    // c = 1.5 DU/TU and T/m0 = 0.1 DU/TU^2.
    let c = exhaust_velocity_m_s(&p) / vu_m_s();
    assert!((c - 1.5).abs() < 1e-12, "c = {c} DU/TU");
    let thrust = constant(&m.vehicle.stages[0].engine.thrust_vac_n);
    let a0 = thrust / m.vehicle.initial_mass() / (DU_M / tu_s().powi(2));
    assert!((a0 - 0.1).abs() < 1e-12, "a0 = {a0} DU/TU^2");
    // Vacuum, no rotation: nothing but gravity and thrust.
    assert_eq!(m.env.earth.rotation_rad_s, 0.0);
}

#[test]
fn optimum_circularizes_at_3_du_with_dymos_delta_v() {
    assert_dymos_optimum(&shipped());
}

#[test]
fn a_cubic_pitch_per_burn_reaches_the_knot_tables_optimum() {
    // orbit_raise_polynomial: 11 variables (each burn's pitch the cubic through 4 knots) against
    // orbit_raise_dp's 45 (21 linear knots a burn), both on Dormand-Prince. The optimal pitch is
    // smooth: the knot tables of 6 to 41 knots agree to 1e-7 of the propellant (see above), and
    // the cubic comes as close (2.3 mg, 1e-8, when written).
    let cubic = assert_dymos_optimum(&load("orbit_raise_polynomial.toml"));
    let knots = assert_dymos_optimum(&load("orbit_raise_dp.toml"));
    assert!(
        (cubic - knots).abs() <= 1e-7 * knots,
        "propellant {cubic} kg with cubics, {knots} kg with 21 knots a burn"
    );
}

/// Optimizes `p` and checks the optimum against Dymos' and the Hohmann transfer; the propellant
/// used (kg).
fn assert_dymos_optimum(p: &problem::Problem) -> f64 {
    let formulation = p.formulation.as_ref().expect("[optimize]");
    let opt = optimizer::optimize(&p.mission, formulation, optimizer::Options::default())
        .expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );

    // Circular at 3 DU, within the feasibility tolerance on the constraints as the SQP sees them
    // (scales 1 km, 1 m/s, 1 m/s in the file).
    let tol = formulation
        .settings
        .feasibility_tolerance
        .expect("set in the file");
    let end = opt.flight.records.last().unwrap().point.x;
    let r2 = TARGET_R_DU * DU_M;
    let v2 = (MU_M3_S2 / r2).sqrt();
    assert!((end.r_m - r2).abs() / 1.0e3 <= tol, "r = {} m", end.r_m);
    assert!(end.vr_m_s.abs() / 1.0 <= tol, "Vr = {} m/s", end.vr_m_s);
    assert!(
        (end.vv_m_s - v2).abs() / 1.0 <= tol,
        "Vv = {} m/s",
        end.vv_m_s
    );

    // Delta-v from the masses, dV = c ln(m0 / mf), in DU/TU.
    let m0 = opt.flight.records[0].point.x.mass_kg;
    let dv = exhaust_velocity_m_s(p) * (m0 / end.mass_kg).ln() / vu_m_s();

    // Against Dymos. Dymos' own test accepts +-0.2 % of 0.3995; the number is quoted to four
    // figures, so the exact optimum lies within +-0.00005 of it, and our errors are far smaller:
    // the RK4 step (5 s; 2 s and 1 s change dV by 1e-10), the pitch tables (6, 11, 21, 41 knots
    // agree to 1e-7 relative) and the solver's stopping point (1e-8). So we ask that dV rounds to
    // 0.3995, which is 40 times tighter than Dymos' tolerance (this run: 0.399488).
    assert!(
        (dv - DYMOS_DV).abs() <= 2.0e-3 * DYMOS_DV,
        "dV = {dv} DU/TU, Dymos 0.3995 +- 0.2 %"
    );
    assert!(
        (dv - DYMOS_DV).abs() <= 5.0e-5,
        "dV = {dv} DU/TU does not round to Dymos' 0.3995"
    );

    // Independent of the optimizer: no finite burn beats the impulsive Hohmann transfer
    // (0.3938 DU/TU), and these burns (about 2.2 and 1.3 TU, a quarter of the initial orbit) lose
    // only gravity losses of order a percent: within 3 % of it.
    let hohmann = hohmann_dv(1.0, TARGET_R_DU);
    assert!(
        (hohmann - 0.3938).abs() < 1e-4,
        "Hohmann 1 -> 3 DU = {hohmann}"
    );
    assert!(dv > hohmann, "dV = {dv} below the Hohmann {hohmann}");
    assert!(
        dv < 1.03 * hohmann,
        "dV = {dv} more than 3 % above the Hohmann {hohmann}"
    );

    // Burn, coast, burn: the motor is cut off, re-ignited near apogee and cut off at the end.
    let names: Vec<&str> = opt.flight.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["burn1", "coast", "burn2", "end"], "{names:?}");
    m0 - end.mass_kg
}
