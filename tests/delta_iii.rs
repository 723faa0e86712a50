//! The shipped Delta III problem (problems/delta_iii.toml, docs/delta-iii.md): Betts's four-phase
//! launch to a geostationary transfer orbit, posed in the plane, flown and optimized as a user
//! would with `ascent optimize problems/delta_iii.toml`.

use ascent::optimizer::{self, sqp::SqpStatus};
use ascent::problem;
use std::path::Path;

/// Target orbit (Betts sec. 6.15; the GPOPS-II, yapss and ASSET examples).
const A_TARGET_M: f64 = 24_361_140.0;
const E_TARGET: f64 = 0.7308;
/// The planar optimum the issue states (issue 9 item 8). For comparison, the 3-D problem, which
/// also fixes the node and the argument of perigee, has 7529.71 kg (GPOPS-II) and 7529.712 kg
/// (Betts, as quoted by the ASSET example).
const PLANAR_OPTIMUM_KG: f64 = 7529.79;

fn shipped() -> problem::Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/delta_iii.toml");
    problem::load(&path).expect("problems/delta_iii.toml loads")
}

#[test]
fn each_burn_lasts_its_published_time() {
    // The file's own (unoptimized) flight: the Isp values are thrust * burn / (g0 * propellant),
    // so the burnouts, and the phases they start, fall on Betts's phase boundaries.
    let p = shipped();
    let flight = ascent::mission::fly(&p.mission);
    let at = |name: &str| {
        flight
            .events
            .iter()
            .find(|e| e.name == name)
            .unwrap_or_else(|| panic!("no event {name}: {:?}", flight.events))
            .time_s
    };
    for (event, t) in [
        ("burnout solids6", 75.2),
        ("solids3", 75.2),
        ("burnout solids3", 150.4),
        ("stage1_alone", 150.4),
        ("burnout stage1", 261.0),
        ("stage2", 261.0),
    ] {
        assert!(
            (at(event) - t).abs() < 1e-9,
            "{event} at {} s, not {t} s",
            at(event)
        );
    }
    // Lift-off mass: payload + stage 2 + stage 1 + nine solids (Betts: 301,454 kg).
    let m0 = flight.records[0].point.x.mass_kg;
    assert!((m0 - 301_454.0).abs() < 1e-9, "lift-off mass {m0}");
}

#[test]
fn optimum_reaches_the_gto_with_the_planar_maximum_mass() {
    let p = shipped();
    let formulation = p.formulation.as_ref().expect("[optimize]");
    let opt = optimizer::optimize(&p.mission, formulation, optimizer::Options::default())
        .expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );

    // The terminal orbit, within the file's feasibility tolerance on the constraints as the SQP
    // sees them: a is the cut-off event (scale max(|a|, 1) = a, as a terminal default would be),
    // e a terminal equality with scale 0.01.
    let tol = formulation
        .settings
        .feasibility_tolerance
        .expect("set in the file");
    let end = opt.flight.records.last().unwrap().point.clone();
    assert!(
        (end.orbit().a_m - A_TARGET_M).abs() / A_TARGET_M <= tol,
        "a = {} m",
        end.orbit().a_m
    );
    assert!(
        (end.orbit().e - E_TARGET).abs() / 0.01 <= tol,
        "e = {}",
        end.orbit().e
    );

    // Each burn still lasts its published time, and stage 2 is cut off before its burnout.
    for (event, t) in [
        ("burnout solids6", 75.2),
        ("burnout solids3", 150.4),
        ("burnout stage1", 261.0),
    ] {
        let got = opt
            .flight
            .events
            .iter()
            .find(|e| e.name == event)
            .unwrap()
            .time_s;
        assert!((got - t).abs() < 1e-9, "{event} at {got} s");
    }
    assert!(!opt.flight.events.iter().any(|e| e.name == "burnout stage2"));

    // Final mass. Tolerance 0.01 kg, from what the number can differ by: 7529.79 is quoted to
    // 0.01 kg (so +-0.005); the 33-knot piecewise-linear pitch lies 0.0012 kg below the
    // knot-converged planar optimum 7529.7925 kg (65 and 129 knots, docs/delta-iii.md); the RK4
    // step and the solver's stopping point move it by about 1e-5 kg. This run gives 7529.7913.
    // 0.01 kg still refuses a coarser answer (17 knots: 7529.772 kg) and the 3-D optimum.
    let m = end.x.mass_kg;
    assert!(
        (m - PLANAR_OPTIMUM_KG).abs() < 0.01,
        "final mass {m} kg vs the planar optimum {PLANAR_OPTIMUM_KG} kg"
    );
    // A pitch table cannot beat the continuous optimum (7529.7925 kg, measured).
    assert!(
        m < 7529.7925 + 1e-3,
        "final mass {m} kg beats the knot-converged optimum"
    );
}
