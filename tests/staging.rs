//! Parallel staging: strap-on boosters around a core, each with its own propellant, burnout and
//! jettison, the core burning on after the boosters are dropped. Checked against the rocket
//! equation on a flat earth in vacuum, flying straight up.

use ascent::mission::{fly, Status};
use ascent::problem;

const G0: f64 = 9.80665;

const PROBLEM: &str = r#"
name = "core_and_boosters"
[earth]
model = "flat"
gravity_m_s2 = 9.80665
[atmosphere]
model = "vacuum"
[launch]
kind = "ground"
latitude_deg = 0.0
[vehicle]
payload_mass_kg = 1000.0
[[vehicle.stages]]
name = "boosters"
dry_mass_kg = 2000.0
propellant_mass_kg = 12000.0
thrust_vac_n = 600000.0
isp_vac_s = 250.0
[[vehicle.stages]]
name = "core"
dry_mass_kg = 3000.0
propellant_mass_kg = 30000.0
thrust_vac_n = 500000.0
isp_vac_s = 300.0
[[phases]]
name = "liftoff"
start = { time_s = 0.0 }
ignite = ["boosters", "core"]
steering = { law = "vertical" }
[[phases]]
name = "booster_separation"
start = { burnout = "boosters" }
jettison = ["boosters"]
[[phases]]
name = "core_burnout"
start = { burnout = "core" }
terminate = true
[integrator]
method = "rk4"
step_s = 0.05
"#;

#[test]
fn boosters_drop_at_their_burnout_and_the_core_burns_on() {
    let p = problem::parse(PROBLEM, "core_and_boosters.toml").expect("valid problem");
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let (mdot_b, mdot_c) = (600e3 / (G0 * 250.0), 500e3 / (G0 * 300.0));
    let m0 = 1000.0 + 14000.0 + 33000.0;
    // Burnouts at propellant / mass flow, each from its own tank.
    let (t_b, t_c) = (12000.0 / mdot_b, 30000.0 / mdot_c);
    let event = |name: &str| {
        flight
            .events
            .iter()
            .find(|e| e.name == name)
            .unwrap()
            .time_s
    };
    assert!((event("booster_separation") - t_b).abs() < 1e-9);
    assert!((event("core_burnout") - t_c).abs() < 1e-9);
    let names: Vec<&str> = flight.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "liftoff",
            "burnout boosters",
            "booster_separation",
            "burnout core",
            "core_burnout"
        ]
    );
    // Mass: both flows until the boosters burn out, their dry mass dropped, then the core alone.
    let at = |name: &str| {
        flight
            .records
            .iter()
            .rev()
            .find(|r| p.mission.phases[r.phase].name == name)
            .unwrap()
            .point
            .clone()
    };
    let m1 = m0 - (mdot_b + mdot_c) * t_b;
    let first_sep_row = flight
        .records
        .iter()
        .find(|r| p.mission.phases[r.phase].name == "booster_separation")
        .unwrap()
        .point
        .clone();
    assert!(
        (first_sep_row.x.mass_kg - (m1 - 2000.0)).abs() < 1e-6,
        "mass after separation"
    );
    let m2 = m1 - 2000.0 - mdot_c * (t_c - t_b);
    let end = at("core_burnout");
    assert!((end.x.mass_kg - m2).abs() < 1e-6);
    assert!(
        (end.x.mass_kg - (1000.0 + 3000.0)).abs() < 1e-6,
        "payload and core dry mass remain"
    );
    // Vertical speed from the rocket equation with gravity loss, phase by phase:
    // v = (T/mdot) ln(m_start/m_end) - g t.
    let v1 = (1.1e6 / (mdot_b + mdot_c)) * (m0 / m1).ln() - G0 * t_b;
    let v2 = v1 + G0 * 300.0 * ((m1 - 2000.0) / m2).ln() - G0 * (t_c - t_b);
    // RK4 at 0.05 s on these smooth flows is exact to ~1e-9 relative; 1e-6 m/s leaves room.
    assert!(
        (first_sep_row.x.vr_m_s - v1).abs() < 1e-6,
        "separation speed {} vs {v1}",
        first_sep_row.x.vr_m_s
    );
    assert!(
        (end.x.vr_m_s - v2).abs() < 1e-6,
        "burnout speed {} vs {v2}",
        end.x.vr_m_s
    );
}

#[test]
fn throttling_the_core_stretches_its_burn_by_the_throttle_ratio() {
    // Core alone from t = 0 (boosters dropped unlit); at 20 s it throttles to 80 %: the rest of
    // its propellant lasts remaining / (0.8 mdot) (mass flow proportional to throttle).
    let text = PROBLEM
        .replace(
            "ignite = [\"boosters\", \"core\"]",
            "jettison = [\"boosters\"]\nignite = [\"core\"]",
        )
        .replace(
            "isp_vac_s = 300.0\n",
            "isp_vac_s = 300.0\nthrottle_min = 0.4\nthrottle_max = 1.0\n",
        )
        .replace(
            "name = \"booster_separation\"\nstart = { burnout = \"boosters\" }\njettison = [\"boosters\"]",
            "name = \"throttle_down\"\nstart = { time_s = 20.0 }\nthrottle = { core = 0.8 }",
        );
    let p = problem::parse(&text, "throttle.toml").expect("valid problem");
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let mdot = 500e3 / (G0 * 300.0);
    let t_end = 20.0 + (30000.0 - mdot * 20.0) / (0.8 * mdot);
    let burnout = flight
        .events
        .iter()
        .find(|e| e.name == "core_burnout")
        .unwrap()
        .time_s;
    assert!((burnout - t_end).abs() < 1e-9, "{burnout} vs {t_end}");
    // All the core's propellant and nothing else is gone.
    let m = flight.last().unwrap().point.x.mass_kg;
    assert!((m - (1000.0 + 3000.0)).abs() < 1e-6, "{m}");
}
