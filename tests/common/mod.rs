//! What several test files share: the shipped problems, a one-stage vertical launch, and the
//! comparisons of flights to the bit.
// Each test file uses some of it.
#![allow(dead_code)]

use ascent::integrators::Vector;
use ascent::mission::{Flight, Record};
use ascent::problem::{self, Problem};
use std::path::{Path, PathBuf};

pub fn problems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// Every shipped problem file: problems/, problems/nesc/, problems/templates/.
pub fn shipped() -> Vec<Problem> {
    let mut files = Vec::new();
    for dir in ["", "nesc", "templates"] {
        for e in std::fs::read_dir(problems_dir().join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
        .iter()
        .map(|f| problem::load(f).expect("shipped problem loads"))
        .collect()
}

/// A problem file: one stage of 1000 kg dry, lit at t = 0 on a spherical earth's equator and
/// steered vertically, its flight ended at t = 100 s; then `tail` (more tables).
pub fn vertical_launch(name: &str, propellant_kg: f64, thrust_n: f64, tail: &str) -> String {
    format!(
        "name = \"{name}\"\n[earth]\nmodel = \"spherical\"\nradius_m = 6378137.0\n\
        [launch]\nkind = \"ground\"\nlatitude_deg = 0.0\n[vehicle]\n[[vehicle.stages]]\n\
        name = \"s1\"\ndry_mass_kg = 1000.0\npropellant_mass_kg = {propellant_kg:?}\n\
        thrust_vac_n = {thrust_n:?}\nisp_vac_s = 300.0\n[[phases]]\nname = \"lift\"\n\
        start = {{ time_s = 0.0 }}\nignite = [\"s1\"]\nsteering = {{ law = \"vertical\" }}\n\
        [[phases]]\nname = \"end\"\nstart = {{ time_s = 100.0 }}\nterminate = true\n{tail}"
    )
}

pub fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The same record to the bit: phase, time and state.
pub fn assert_same_record(a: &Record, b: &Record, what: &str) {
    assert_eq!(a.phase, b.phase, "{what}");
    assert_eq!(a.point.t.to_bits(), b.point.t.to_bits(), "{what}");
    for k in 0..5 {
        let (xa, xb) = (a.point.x.component(k), b.point.x.component(k));
        assert_eq!(xa.to_bits(), xb.to_bits(), "{what} at t = {}", a.point.t);
    }
}

/// The same flight to the bit in all but its records and downrange: how it ended, its events,
/// peaks, propellant, delta-v at each phase start and step error.
pub fn assert_same_outcome(a: &Flight, b: &Flight, what: &str) {
    assert_eq!(a.status, b.status, "{what}");
    assert_eq!(a.reason, b.reason, "{what}");
    assert_eq!(a.events, b.events, "{what}");
    assert_eq!(a.peaks, b.peaks, "{what}");
    assert_eq!(
        a.propellant_used_kg.to_bits(),
        b.propellant_used_kg.to_bits(),
        "{what}"
    );
    assert_eq!(
        bits(&a.phase_start_delta_v_m_s),
        bits(&b.phase_start_delta_v_m_s),
        "{what}"
    );
    assert_eq!(a.step_error.to_bits(), b.step_error.to_bits(), "{what}");
}
