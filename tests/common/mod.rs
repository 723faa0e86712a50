//! What several test files share: the shipped problems, and a one-stage vertical launch.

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
