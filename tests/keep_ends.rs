//! A flight flown only for a design's values keeps only the first and the last record of each
//! phase (`Mission::keep = Keep::Ends`): the optimizer's perturbed flights of a problem without path
//! limits fly so, writing a few records instead of one a step. Such a flight must be the full
//! flight in everything it keeps, to the bit, and give the optimizer the same values.

use ascent::mission::{self, Flight, Keep, Mission};
use ascent::optimizer::shooting::Shooting;
use ascent::problem;
use common::{assert_same_outcome, assert_same_record, bits, shipped, vertical_launch};

mod common;

/// `ends` is `all` with only the first and the last record of each phase kept.
fn assert_ends_of(ends: &Flight, all: &Flight, what: &str) {
    assert_same_outcome(ends, all, what);
    let r = &all.records;
    let kept: Vec<usize> = (0..r.len())
        .filter(|&i| {
            i == 0
                || r[i - 1].phase != r[i].phase
                || r.get(i + 1).is_none_or(|n| n.phase != r[i].phase)
        })
        .collect();
    assert_eq!(ends.records.len(), kept.len(), "{what}");
    assert_eq!(ends.downrange_m.len(), kept.len(), "{what}");
    for (k, &i) in kept.iter().enumerate() {
        assert_same_record(&ends.records[k], &r[i], what);
        let t = r[i].point.t;
        let (a, b) = (ends.downrange_m[k], all.downrange_m[i]);
        assert_eq!(a.to_bits(), b.to_bits(), "{what} at t = {t}");
    }
}

fn with_keep(m: &Mission, keep: Keep) -> Mission {
    let mut m = m.clone();
    m.keep = keep;
    m
}

#[test]
fn a_flight_keeping_its_ends_is_the_full_flight_where_it_keeps_a_record() {
    // Every shipped mission (fixed steps and Dormand-Prince, rail launches, coasts, burns to
    // depletion, side events), sampled as its file samples and at every step, and a launch held
    // on the pad until its propellant is light enough to lift.
    let held = vertical_launch("held", 500.0, 12000.0, "");
    let mut missions = vec![problem::parse(&held, "held.toml").unwrap().mission];
    missions.extend(shipped().into_iter().map(|p| p.mission));
    for m in &missions {
        let mut every_step = m.clone();
        every_step.output_interval_s = None;
        for (m, how) in [(m, "sampled"), (&every_step, "every step")] {
            let what = format!("{} ({how})", m.name);
            let all = mission::fly(&with_keep(m, Keep::All));
            let ends = mission::fly(&with_keep(m, Keep::Ends));
            assert_ends_of(&ends, &all, &what);
        }
    }
}

#[test]
fn a_flight_resumed_keeping_its_ends_is_the_full_flight_resumed() {
    // Resumed from a recorded flight at each phase start: the copy of the records before the
    // resume point keeps the ends too, and the downrange goes on from the last of them.
    for p in shipped() {
        let mut m = p.mission.clone();
        m.output_interval_s = None;
        let recorded = mission::fly_recording(&m, 0);
        for phase in 1..m.phases.len() {
            let what = format!("{} resumed at phase {phase}", m.name);
            let all = mission::fly_near(&with_keep(&m, Keep::All), &recorded, phase);
            let ends = mission::fly_near(&with_keep(&m, Keep::Ends), &recorded, phase);
            assert_ends_of(&ends, &all, &what);
        }
    }
}

#[test]
fn perturbed_values_keeping_the_ends_are_those_of_the_design_flown_from_launch() {
    // Every shipped optimization without path limits: each variable's perturbation of the
    // start, flown by the optimizer from the start's flight, against the same design flown from
    // launch and recording every step.
    let mut checked = 0;
    for p in shipped() {
        let Some(f) = p.formulation.as_ref() else {
            continue;
        };
        if !f.path.is_empty() {
            continue;
        }
        let s = Shooting::new(&p.mission, f).expect("design builds");
        let x0 = s.initial();
        for i in 0..x0.len() {
            let mut x = x0.clone();
            x[i] += 1e-3 * x0[i].abs().max(1.0);
            let perturbed = s.evaluate_physical_perturbed(&x, &x0).expect("flies");
            let from_launch = s.evaluate_physical(&x).expect("flies");
            let what = format!("{} variable {i}", p.mission.name);
            assert_eq!(perturbed.0.to_bits(), from_launch.0.to_bits(), "{what}");
            assert_eq!(bits(&perturbed.1), bits(&from_launch.1), "{what}");
            assert_eq!(bits(&perturbed.2), bits(&from_launch.2), "{what}");
            checked += 1;
        }
    }
    assert!(checked >= 30, "only {checked} perturbations checked");
}
