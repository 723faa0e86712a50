//! Side events (`[[side_events]]`) and "whichever comes first" starts (`any_of`), flown as a
//! user would write them. Expected times and masses come from the problem texts and from the
//! same flight posed with ordinary phases, which the runner has always flown.

use ascent::integrators::Vector;
use ascent::mission::{self, Flight};
use ascent::problem;

const EARTH: &str = "[earth]\nmodel = \"spherical\"\nradius_m = 6378137.0\nmu_m3_s2 = 3.986004418e14\nrotation_rad_s = 0.0\n\n[atmosphere]\nmodel = \"vacuum\"\n";

/// A vertical rise: one stage (1,000 kg dry, 500 kg propellant, 50 kN, Isp 300 s) with a 100 kg
/// fairing, burning out at 29.4 s, then coasting; `phases` and `extra` follow.
fn rocket(phases: &str, extra: &str) -> String {
    format!(
        "name = \"rise\"\n{EARTH}\n[launch]\nkind = \"ground\"\nlatitude_deg = 0.0\n\n[vehicle]\n\
         [[vehicle.stages]]\nname = \"s1\"\ndry_mass_kg = 1000.0\npropellant_mass_kg = 500.0\n\
         thrust_vac_n = 50000.0\nisp_vac_s = 300.0\n\n[[vehicle.jettison]]\nname = \"fairing\"\nmass_kg = 100.0\n\n\
         [[phases]]\nname = \"boost\"\nstart = {{ time_s = 0.0 }}\nignite = [\"s1\"]\nsteering = {{ law = \"vertical\" }}\n\n\
         {phases}\n[[phases]]\nname = \"end\"\nstart = {{ time_s = 60.0 }}\nterminate = true\n\n{extra}"
    )
}

fn fly(text: &str) -> Flight {
    let p = problem::parse(text, "rise.toml").expect("loads");
    mission::fly(&p.mission)
}

fn event_time(f: &Flight, name: &str) -> f64 {
    f.events
        .iter()
        .find(|e| e.name == name)
        .unwrap_or_else(|| panic!("no event {name}: {:?}", f.events))
        .time_s
}

#[test]
fn a_side_event_flies_exactly_as_the_same_crossing_posed_as_a_phase() {
    let jettison = "jettison = [\"fairing\"]\n";
    let as_phase = fly(&rocket(
        &format!(
            "[[phases]]\nname = \"fairing_off\"\nstart = {{ altitude_m = 2.0e3 }}\n{jettison}"
        ),
        "",
    ));
    let as_side = fly(&rocket(
        "",
        &format!(
            "[[side_events]]\nname = \"fairing_off\"\nwhen = {{ altitude_m = 2.0e3 }}\n{jettison}"
        ),
    ));
    assert_eq!(
        as_phase.status,
        mission::Status::Completed,
        "{}",
        as_phase.reason
    );
    assert_eq!(
        as_side.status,
        mission::Status::Completed,
        "{}",
        as_side.reason
    );
    let (a, b) = (
        &as_phase.last().unwrap().point,
        &as_side.last().unwrap().point,
    );
    assert_eq!(a.t, 60.0);
    for k in 0..5 {
        assert_eq!(
            a.x.component(k).to_bits(),
            b.x.component(k).to_bits(),
            "component {k}"
        );
    }
    let t = event_time(&as_side, "fairing_off");
    assert_eq!(t.to_bits(), event_time(&as_phase, "fairing_off").to_bits());
    // The fairing went at 2 km: 100 kg lighter from there on than the same rocket without it.
    let plain = fly(&rocket("", ""));
    assert!((plain.last().unwrap().point.x.mass_kg - b.x.mass_kg - 100.0).abs() < 1e-9);
}

#[test]
fn a_side_event_fires_whatever_phase_is_running() {
    // The old failure: a fairing jettison at 2 km posed as the phase after `coast`, whose
    // crossing comes during `boost`, was never seen. As a side event it fires during `boost`
    // (the stage burns out at 500 / (50000 / (9.80665 x 300)) = 29.42 s, far above 2 km).
    let coast = "[[phases]]\nname = \"coast\"\nstart = { burnout = \"s1\" }\n";
    let f = fly(&rocket(
        coast,
        "[[side_events]]\nname = \"fairing_off\"\nwhen = { altitude_m = 2.0e3 }\njettison = [\"fairing\"]\n",
    ));
    assert_eq!(f.status, mission::Status::Completed, "{}", f.reason);
    let t_bo = 500.0 / (50_000.0 / (9.80665 * 300.0));
    let t = event_time(&f, "fairing_off");
    assert!(t < t_bo, "fired at {t} s");
    assert!((event_time(&f, "coast") - t_bo).abs() < 1e-9);
    // It fires once only.
    assert_eq!(
        f.events.iter().filter(|e| e.name == "fairing_off").count(),
        1
    );
    // Where it fired, the altitude is 2 km (to the event tolerance times the climb rate).
    let r = f
        .records
        .iter()
        .find(|r| r.point.t == t)
        .expect("a row at the event");
    assert!(
        (r.point.f.altitude_m - 2.0e3).abs() < 1e-3,
        "{}",
        r.point.f.altitude_m
    );
}

#[test]
fn any_of_starts_the_phase_on_whichever_comes_first() {
    let phase = |conds: &str| {
        format!(
            "[[phases]]\nname = \"coast\"\nstart = {{ any_of = [{conds}] }}\ncutoff = [\"s1\"]\n"
        )
    };
    // 1,000 km is not reached by 20 s: the time comes first.
    let f = fly(&rocket(
        &phase("{ altitude_m = 1.0e6 }, { time_s = 20.0 }"),
        "",
    ));
    assert_eq!(event_time(&f, "coast"), 20.0);
    // 2 km comes long before 20 s: the crossing fires, at 2 km.
    let f = fly(&rocket(
        &phase("{ time_s = 20.0 }, { altitude_m = 2.0e3 }"),
        "",
    ));
    let t = event_time(&f, "coast");
    assert!(t < 20.0);
    let alone = fly(&rocket(
        "[[phases]]\nname = \"coast\"\nstart = { altitude_m = 2.0e3 }\ncutoff = [\"s1\"]\n",
        "",
    ));
    assert_eq!(t.to_bits(), event_time(&alone, "coast").to_bits());
    // A burnout that has not happened and a time: the burnout (29.42 s) before 40 s.
    let f = fly(&rocket(
        &phase("{ time_s = 40.0 }, { burnout = \"s1\" }"),
        "",
    ));
    let t_bo = 500.0 / (50_000.0 / (9.80665 * 300.0));
    assert!((event_time(&f, "coast") - t_bo).abs() < 1e-9);
}

#[test]
fn at_one_instant_the_phase_starts_first_then_the_side_events_in_file_order() {
    let f = fly(&rocket(
        "[[phases]]\nname = \"coast\"\nstart = { time_s = 10.0 }\n",
        "[[side_events]]\nname = \"b\"\nwhen = { time_s = 10.0 }\n\n\
         [[side_events]]\nname = \"a\"\nwhen = { time_s = 10.0 }\njettison = [\"fairing\"]\n",
    ));
    let names: Vec<&str> = f.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["boost", "coast", "b", "a", "burnout s1", "end"]);
}

#[test]
fn side_events_with_bad_conditions_are_refused_with_their_key() {
    for (extra, key, what) in [
        (
            "when = { elapsed_s = 5.0 }",
            "side_events[0].when",
            "elapsed_s",
        ),
        (
            "when = { any_of = [{ time_s = 1.0 }] }",
            "side_events[0].when.any_of",
            "at least two",
        ),
        (
            "when = { any_of = [{ time_s = 1.0 }, { any_of = [] }] }",
            "side_events[0].when.any_of[1]",
            "nested",
        ),
        (
            "when = { time_s = 1.0 }\ncutoff = [\"s9\"]",
            "side_events[0].cutoff[0]",
            "no stage",
        ),
    ] {
        let text = rocket("", &format!("[[side_events]]\nname = \"x\"\n{extra}\n"));
        let e = problem::parse(&text, "rise.toml")
            .expect_err(extra)
            .to_string();
        assert!(
            e.contains(&format!("key `{key}`")) && e.contains(what),
            "{extra}: {e}"
        );
    }
    let text = rocket(
        "",
        "[[side_events]]\nname = \"boost\"\nwhen = { time_s = 1.0 }\n",
    );
    let e = problem::parse(&text, "rise.toml").unwrap_err().to_string();
    assert!(
        e.contains("side_events[0].name") && e.contains("already"),
        "{e}"
    );
}
