//! Constraints at events and path limits with a lower bound or on listed phases, as a mission
//! designer states them in `[optimize]`.

use ascent::optimizer::{self, sqp::SqpStatus};
use ascent::problem;
use std::path::Path;

fn delta_iii() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/delta_iii.toml");
    std::fs::read_to_string(path).unwrap()
}

fn with(text: &str, extra: &str) -> problem::Problem {
    let t = text.replacen(
        "[optimize.settings]",
        &format!("{extra}\n[optimize.settings]"),
        1,
    );
    problem::parse(&t, "variant.toml").expect("variant loads")
}

#[test]
fn an_altitude_held_at_staging_binds_and_costs_final_mass() {
    // The unconstrained optimum passes 150.4 s (the start of `stage1_alone`) at 58.4 km; asking for
    // 62 km there must be met (to the feasibility tolerance, 1e-8 of the 1 km scale) and can
    // only cost final mass (a constrained optimum is never above the free one, 7529.79 kg).
    let p = with(
        &delta_iii(),
        "event = [{ phase = \"stage1_alone\", quantity = \"altitude_m\", min = 62.0e3, scale = 1.0e3 }]",
    );
    let opt = optimizer::optimize(
        &p.mission,
        p.formulation.as_ref().unwrap(),
        Default::default(),
    )
    .expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );
    let at = opt
        .flight
        .records
        .iter()
        .find(|r| opt.mission.phases[r.phase].name == "stage1_alone")
        .unwrap();
    assert!(
        at.point.f.altitude_m >= 62.0e3 - 1e-5,
        "{} m",
        at.point.f.altitude_m
    );
    let mf = opt.flight.last().unwrap().point.x.mass_kg;
    assert!(mf < 7529.79, "final mass {mf} kg");
    let (_, names) = opt.shooting.constraint_names(
        &opt.mission
            .phases
            .iter()
            .map(|p| p.name.clone())
            .collect::<Vec<_>>(),
    );
    assert_eq!(
        names,
        ["altitude_m at the start of 'stage1_alone' >= 62000"]
    );
}

#[test]
fn path_limits_take_a_lower_bound_and_a_list_of_phases() {
    let p = with(
        &delta_iii(),
        "path = [{ quantity = \"altitude_m\", min = 0.0, phases = [\"stage2\"], scale = 1.0e3 },\n\
         { quantity = \"q_pa\", max = 1.0e5, phases = [\"liftoff\", \"solids3\"] }]",
    );
    let f = p.formulation.as_ref().unwrap();
    let s = optimizer::shooting::Shooting::new(&p.mission, f).expect("the start flies");
    let (_, names) = s.constraint_names(
        &p.mission
            .phases
            .iter()
            .map(|p| p.name.clone())
            .collect::<Vec<_>>(),
    );
    assert_eq!(
        names,
        [
            "altitude_m >= 0 in phase 'stage2'",
            "q_pa <= 100000 in phase 'liftoff'",
            "q_pa <= 100000 in phase 'solids3'",
        ]
    );
    // At the start the vehicle is above the ground in stage 2: the lower limit is met with room,
    // by at least the lowest altitude of that phase over the 1 km scale (minus the envelope's
    // ln(steps) / 50 margin, below 0.2 for a thousand steps).
    let (_, _, ineq) = s.evaluate_physical(&s.initial()).unwrap();
    assert!(ineq[0] < -50.0, "{ineq:?}");
}

#[test]
fn a_misnamed_phase_in_a_constraint_is_bad_input_naming_the_phases() {
    let text = delta_iii().replacen(
        "[optimize.settings]",
        "event = [{ phase = \"stage_1\", quantity = \"altitude_m\", min = 1.0 }]\n[optimize.settings]",
        1,
    );
    let e = problem::parse(&text, "bad.toml").unwrap_err().to_string();
    assert!(
        e.contains("key `optimize.event[0].phase`") && e.contains("no phase 'stage_1'"),
        "{e}"
    );
    assert!(e.contains("liftoff, solids3"), "{e}");
    let text = delta_iii().replacen(
        "[optimize.settings]",
        "path = [{ quantity = \"q_pa\", max = 1.0, min = 0.0 }]\n[optimize.settings]",
        1,
    );
    let e = problem::parse(&text, "bad.toml").unwrap_err().to_string();
    assert!(e.contains("exactly one of max, max_abs or min"), "{e}");
}
