//! What `summary.json` reports beyond the state: the delta-v of each burn and the final radius
//! and velocity components, against the rocket equation.

use ascent::{mission, output::Summary, problem};
use std::path::Path;

#[test]
fn delta_v_of_each_burn_is_the_rocket_equation_in_vacuum() {
    // The orbit raise in vacuum: constant thrust and Isp, no back-pressure, so the integral of
    // thrust / mass over each burn is c ln(m_start / m_end) with c = g0 Isp (Tsiolkovsky).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/orbit_raise.toml");
    let p = problem::load(&path).unwrap();
    let flight = mission::fly(&p.mission);
    let s = Summary::new(&p.mission, &flight);
    let c = 9.80665 * p.config.vehicle.stages[0].isp_vac_s.unwrap();
    let mass_at = |phase: &str| {
        let k = p
            .mission
            .phases
            .iter()
            .position(|ph| ph.name == phase)
            .unwrap();
        flight
            .records
            .iter()
            .find(|r| r.phase == k)
            .unwrap()
            .point
            .x
            .mass_kg
    };
    let burns: Vec<(&str, f64)> = s
        .delta_v
        .burns
        .iter()
        .map(|b| (b.phase.as_str(), b.delta_v_m_s))
        .collect();
    assert_eq!(
        burns.iter().map(|b| b.0).collect::<Vec<_>>(),
        ["burn1", "burn2"]
    );
    // RK4 steps of 5 s on a smooth 1/m: the trapezoidal rule is good to about 1e-7 relative.
    let expect1 = c * (mass_at("burn1") / mass_at("coast")).ln();
    let expect2 = c * (mass_at("burn2") / mass_at("end")).ln();
    assert!(
        (burns[0].1 - expect1).abs() < 1e-6 * expect1,
        "{} vs {expect1}",
        burns[0].1
    );
    assert!(
        (burns[1].1 - expect2).abs() < 1e-6 * expect2,
        "{} vs {expect2}",
        burns[1].1
    );
    assert!((s.delta_v.total_m_s - burns[0].1 - burns[1].1).abs() < 1e-9);
    let last = flight.last().unwrap().point.clone();
    assert_eq!(s.final_state.radius_m, last.x.r_m);
    assert_eq!(
        (s.final_state.vr_m_s, s.final_state.vv_m_s),
        (last.x.vr_m_s, last.x.vv_m_s)
    );
}

#[test]
fn the_objective_is_reported_and_plotted_in_its_own_unit() {
    // Delta III maximizes the final mass: the SQP sees -m / 100 kg; the user sees kilograms.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/delta_iii.toml");
    let p = problem::load(&path).unwrap();
    let opt = ascent::optimizer::optimize(
        &p.mission,
        p.formulation.as_ref().unwrap(),
        Default::default(),
    )
    .unwrap();
    let mf = opt.flight.last().unwrap().point.x.mass_kg;
    assert_eq!(opt.objective_name(), "final.mass_kg");
    assert_eq!(opt.objective_value(), mf);
    let last = opt.result.history.last().unwrap().objective;
    assert!((opt.shooting.physical_objective(last) - mf).abs() < 1e-9 * mf);
    let physical = |v: f64| opt.shooting.physical_objective(v);
    let svgs =
        ascent::plots::history_svgs_in(&opt.result.history, &opt.objective_name(), &physical);
    let (_, objective_svg) = svgs
        .iter()
        .find(|(n, _)| n == "objective_vs_iteration")
        .unwrap();
    assert!(objective_svg.contains("final.mass_kg"));
    // The axis is in kilograms: a tick at 7500 (the scaled, negated values lie near -75).
    assert!(
        objective_svg.contains(">7500<") || objective_svg.contains("7500\n"),
        "axis in kg"
    );
}

#[test]
fn the_wall_time_is_accounted_for_by_its_parts() {
    // Each part is timed once: setup, the points' evaluations, the derivatives, the QPs and the
    // optimum's output flight may not add up to more than the run's wall time. An output flight
    // flown ahead, beside the derivatives, is in theirs: only its pick-up is left.
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/flat_earth_linear_tangent_law.toml");
    let p = problem::load(&path).unwrap();
    let opt = ascent::optimizer::optimize(
        &p.mission,
        p.formulation.as_ref().unwrap(),
        Default::default(),
    )
    .unwrap();
    let summary = ascent::run::optimization_summary(&opt);
    let o = summary.optimization.as_ref().unwrap();
    let wall = o["wall_time_s"].as_f64().unwrap();
    let t = &o["timing"];
    let part = |k: &str| t[k].as_f64().unwrap_or_else(|| panic!("timing.{k}"));
    let parts = [
        "setup_s",
        "evaluations_s",
        "derivatives_s",
        "qp_s",
        "final_flight_s",
    ];
    // Picked up, not flown: flown ahead, or recorded with the optimum's nominal.
    let ahead = t["final_flight_ahead"]
        .as_bool()
        .expect("timing.final_flight_ahead")
        || t["final_flight_from_nominal"]
            .as_bool()
            .expect("timing.final_flight_from_nominal");
    for k in parts {
        assert!(
            part(k) > 0.0 || (k == "final_flight_s" && ahead && part(k) == 0.0),
            "{k} = {}",
            part(k)
        );
    }
    let sum: f64 = parts.iter().map(|k| part(k)).sum();
    assert!(sum <= wall, "parts {sum} s > wall {wall} s");
    assert!((sum + part("other_s") - wall).abs() <= 1e-12 * wall.max(1.0));
}
