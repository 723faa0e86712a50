//! A flight recording every step can record itself, beside that, as the file's output sampling
//! records it (`mission::fly_recording_sampled`): the optimizer's last nominal then gives the
//! optimum's output flight without flying it again. That flight must be the one the file's own
//! sampling flies, to the bit, in everything written from it.

use ascent::mission::{self, Flight};
use ascent::output;
use ascent::problem;
use common::{
    assert_same_outcome, assert_same_record, bits, problems_dir, shipped, vertical_launch,
};

mod common;

fn assert_same_flight(a: &Flight, b: &Flight, what: &str) {
    assert_same_outcome(a, b, what);
    assert_eq!(a.records.len(), b.records.len(), "{what}");
    for (ra, rb) in a.records.iter().zip(&b.records) {
        assert_same_record(ra, rb, what);
    }
    assert_eq!(bits(&a.downrange_m), bits(&b.downrange_m), "{what}");
    assert_eq!(a.tapered, b.tapered, "{what}");
}

#[test]
fn every_shipped_flight_sampled_beside_every_step_is_the_flight_its_sampling_flies() {
    // Every shipped mission that samples at an interval (fixed steps and Dormand-Prince, rail
    // launches, coasts, burns to depletion, side events), and a launch held on the pad: flown
    // recording every step and sampled beside, against flown with the file's sampling.
    let held = vertical_launch("held", 500.0, 12000.0, "[output]\ninterval_s = 7.0\n");
    let mut missions = vec![problem::parse(&held, "held.toml").unwrap().mission];
    missions.extend(shipped().into_iter().map(|p| p.mission));
    let mut sampled = 0;
    for m in &missions {
        let Some(dt) = m.output_interval_s else {
            continue;
        };
        let mut every_step = m.clone();
        every_step.output_interval_s = None;
        let recorded = mission::fly_recording_sampled(&every_step, 0, dt, 0);
        let own = mission::fly(m);
        let beside = recorded
            .output
            .as_ref()
            .unwrap_or_else(|| panic!("{}: no sampled flight ({:?})", m.name, own.status));
        assert_same_flight(beside, &own, &m.name);
        assert_eq!(
            output::trajectory_csv(m, beside).unwrap(),
            output::trajectory_csv(m, &own).unwrap(),
            "{}",
            m.name
        );
        // The flight recording every step is the one it would be alone.
        let alone = mission::fly_recording(&every_step, 0).flight;
        assert_same_flight(&recorded.flight, &alone, &format!("{} every step", m.name));
        sampled += 1;
    }
    assert!(
        sampled >= 20,
        "only {sampled} missions sample at an interval"
    );
    let held = &missions[0];
    assert!(mission::fly(held)
        .events
        .iter()
        .any(|e| e.name == "liftoff" && e.time_s > 60.0));
}

#[test]
fn a_flight_that_fails_gives_no_sampled_flight() {
    // Without propellant enough to climb, the vehicle is held on the pad until it burns out:
    // the flight fails, and what it sampled is not a flight to write.
    let text = vertical_launch("stuck", 50.0, 5000.0, "");
    let m = problem::parse(&text, "stuck.toml").unwrap().mission;
    let recorded = mission::fly_recording_sampled(&m, 0, 5.0, 0);
    assert_ne!(recorded.flight.status, mission::Status::Completed);
    assert!(recorded.output.is_none());
}

#[test]
fn an_optimum_on_fixed_steps_takes_its_output_flight_from_its_nominal() {
    // Fixed 2 s steps, every step recorded for the optimizer: the optimum's nominal carries the
    // file's 10 s sampling, which is the flight the optimum's design flies with it.
    let p = problem::load(&problems_dir().join("leo_meo_apogee_kick.toml")).unwrap();
    let opt = ascent::optimizer::optimize(
        &p.mission,
        p.formulation.as_ref().unwrap(),
        Default::default(),
    )
    .unwrap();
    assert_eq!(opt.final_flight, ascent::optimizer::OutputFlight::Nominal);
    let m = opt.shooting.mission(&opt.design, false).unwrap();
    assert_eq!(m.output_interval_s, Some(10.0));
    let flown = mission::fly(&m);
    assert_same_flight(&opt.flight, &flown, "leo_meo_apogee_kick");
    assert_eq!(
        output::trajectory_csv(&m, &opt.flight).unwrap(),
        output::trajectory_csv(&m, &flown).unwrap()
    );
    // Sampled every 10 s, not every step.
    let span = flown.last().unwrap().point.t;
    assert!(flown.records.len() as f64 <= span / 10.0 + 2.0 * flown.events.len() as f64 + 2.0);
}
