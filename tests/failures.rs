//! Flights that cannot succeed end quickly with a status that says why, exit 1, and their
//! results written: no vehicle flies underground, no coast waits forever.
//!
//! Expected times come from the problem texts (the phase limits) and from Kepler's third law
//! (T = 2 pi sqrt(a^3 / mu)), not from runs.

use std::process::Command;

const EARTH: &str = "[earth]\nmodel = \"spherical\"\nradius_m = 6378137.0\nmu_m3_s2 = 3.986004418e14\nrotation_rad_s = 0.0\n\n[atmosphere]\nmodel = \"vacuum\"\n";

/// A one-stage vehicle on the pad; `thrust` newtons, 1,000 kg dry, 500 kg propellant, Isp 300 s.
fn pad(thrust: f64, ignite: bool) -> String {
    format!(
        "name = \"pad\"\n{EARTH}\n[launch]\nkind = \"ground\"\nlatitude_deg = 0.0\n\n[vehicle]\n\
         [[vehicle.stages]]\nname = \"s1\"\ndry_mass_kg = 1000.0\npropellant_mass_kg = 500.0\n\
         thrust_vac_n = {thrust:?}\nisp_vac_s = 300.0\n\n[[phases]]\nname = \"lift\"\nstart = {{ time_s = 0.0 }}\n\
         {}steering = {{ law = \"vertical\" }}\n\n[[phases]]\nname = \"end\"\nstart = {{ time_s = 60.0 }}\nterminate = true\n",
        if ignite { "ignite = [\"s1\"]\n" } else { "" }
    )
}

/// Run `ascent CMD` on the text: exit code, stderr, summary.json (null if none), the output folder
/// (inside the returned temporary folder).
fn run(
    text: &str,
    cmd: &str,
) -> (
    Option<i32>,
    String,
    serde_json::Value,
    std::path::PathBuf,
    tempfile::TempDir,
) {
    let dir = tempfile::tempdir().unwrap();
    let tmp = dir.path();
    let file = tmp.join("p.toml");
    std::fs::write(&file, text).unwrap();
    let out = tmp.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_ascent"))
        .args([
            cmd,
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let summary = std::fs::read_to_string(out.join("summary.json"))
        .map(|t| serde_json::from_str(&t).unwrap())
        .unwrap_or(serde_json::Value::Null);
    (o.status.code(), stderr, summary, out, dir)
}

fn assert_failed(text: &str, status: &str) -> serde_json::Value {
    let (code, err, summary, out, _dir) = run(text, "simulate");
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(summary["status"], status, "{summary}");
    assert!(out.join("trajectory.csv").is_file());
    // Nothing below the ground in what was flown.
    let rows = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
    let h = header.iter().position(|c| *c == "altitude_m").unwrap();
    for line in rows.lines().skip(1) {
        let alt: f64 = line.split(',').nth(h).unwrap().parse().unwrap();
        assert!(alt >= -1e-6, "flew underground: {line}");
    }
    summary
}

#[test]
fn thrust_below_weight_waits_on_the_pad_and_never_lifts_off() {
    // 5 kN against 1,500 kg x 9.8 m/s^2 = 14.7 kN (still 9.8 kN at burnout): held on the pad,
    // burning 5000 / (9.80665 x 300) kg/s, until the flight ends at 60 s.
    let s = assert_failed(&pad(5000.0, true), "no_liftoff");
    assert!(
        s["reason"].as_str().unwrap().contains("still on the pad"),
        "{s}"
    );
    assert_eq!(s["final"]["time_s"], 60.0);
    assert_eq!(s["final"]["altitude_m"], 0.0);
    let burned = 60.0 * 5000.0 / (9.80665 * 300.0);
    let m = s["final"]["mass_kg"].as_f64().unwrap();
    assert!((m - (1500.0 - burned)).abs() < 1e-6, "mass {m} kg");
    // Given until burnout (294.2 s), it ends there, the engine out and the vehicle on the pad.
    let s = assert_failed(
        &pad(5000.0, true).replace("time_s = 60.0", "time_s = 400.0"),
        "no_liftoff",
    );
    let t_burnout = 500.0 / (5000.0 / (9.80665 * 300.0));
    let t = s["final"]["time_s"].as_f64().unwrap();
    assert!((t - t_burnout).abs() < 1e-9 * t_burnout, "{t} s");
    assert!(
        s["reason"].as_str().unwrap().contains("engines stopped"),
        "{s}"
    );
}

#[test]
fn the_pad_turns_with_the_earth_and_only_a_vehicle_at_rest_on_it_is_held() {
    // On a rotating earth the pad moves east at omega r cos(latitude): still on the pad.
    let turning = pad(5000.0, true)
        .replace("rotation_rad_s = 0.0", "rotation_rad_s = 7.292115e-5")
        .replace("latitude_deg = 0.0", "latitude_deg = 28.5");
    let s = assert_failed(&turning, "no_liftoff");
    assert_eq!(s["final"]["time_s"], 60.0);
    // Launched at the ground's altitude but moving (an air start at 0 m, 200 m/s level), with
    // thrust below weight: not a pad, so it has hit the ground.
    let moving = format!(
        "name = \"skim\"\n{EARTH}\n[launch]\nkind = \"air\"\naltitude_m = 0.0\nspeed_m_s = 200.0\n\n[vehicle]\n\
         [[vehicle.stages]]\nname = \"s1\"\ndry_mass_kg = 1000.0\npropellant_mass_kg = 500.0\n\
         thrust_vac_n = 5000.0\nisp_vac_s = 300.0\n\n[[phases]]\nname = \"lift\"\nstart = {{ time_s = 0.0 }}\n\
         ignite = [\"s1\"]\nsteering = {{ law = \"gravity_turn\" }}\n\n[[phases]]\nname = \"end\"\nstart = {{ time_s = 60.0 }}\nterminate = true\n"
    );
    let s = assert_failed(&moving, "ground_impact");
    assert_eq!(s["final"]["time_s"], 0.0);
}

#[test]
fn a_vehicle_held_on_the_pad_of_an_oblate_earth_stays_at_the_pads_altitude() {
    // The pad moves with the earth along the flight plane: due east from 37.84 deg the plane's
    // latitude falls, and WGS-84's surface radius under it grows (by up to 21 km from pole to
    // equator). Held for 20,000 s (the pad 7,300 km along the plane), the vehicle keeps the
    // pad's altitude instead of sinking into the ground that rises under it.
    let oblate = pad(5000.0, true)
        .replace(
            "model = \"spherical\"\nradius_m = 6378137.0",
            "model = \"wgs84\"",
        )
        .replace("rotation_rad_s = 0.0", "rotation_rad_s = 7.292115e-5")
        .replace(
            "latitude_deg = 0.0",
            "latitude_deg = 37.84\naltitude_m = 5.0\nazimuth_deg = 90.0",
        )
        .replace("propellant_mass_kg = 500.0", "propellant_mass_kg = 50000.0")
        .replace("time_s = 60.0", "time_s = 20000.0");
    let s = assert_failed(&oblate, "no_liftoff");
    assert_eq!(s["final"]["time_s"], 20000.0);
    let h = s["final"]["altitude_m"].as_f64().unwrap();
    assert!((h - 5.0).abs() < 1e-6, "altitude {h} m");
}

#[test]
fn a_vehicle_held_on_the_pad_lifts_off_when_its_thrust_exceeds_its_weight() {
    // 12 kN against 1,500 kg: it lifts when the mass has fallen to T / g(R) with
    // g(R) = mu / R^2, burning T / (g0 Isp) kg/s from t = 0.
    let text = pad(12_000.0, true).replace("time_s = 60.0", "time_s = 100.0");
    let (code, err, s, out, _dir) = run(&text, "simulate");
    assert_eq!(code, Some(0), "{err}");
    let g = 3.986004418e14 / 6378137.0_f64.powi(2);
    let t_lift = (1500.0 - 12_000.0 / g) / (12_000.0 / (9.80665 * 300.0));
    let events = s["events"].as_array().unwrap();
    let liftoff = events.iter().find(|e| e["name"] == "liftoff").expect("{s}");
    let t = liftoff["time_s"].as_f64().unwrap();
    // Located to the event tolerance (1e-9 s by default).
    assert!(
        (t - t_lift).abs() < 1e-6,
        "lift-off at {t} s, expected {t_lift} s"
    );
    // On the pad until then, climbing after.
    let rows = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (ct, ch) = (col("time_s"), col("altitude_m"));
    for line in rows.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        let (t, h): (f64, f64) = (v[ct].parse().unwrap(), v[ch].parse().unwrap());
        if t <= t_lift - 1e-6 {
            assert_eq!(h, 0.0, "{line}");
        }
    }
    assert!(s["final"]["altitude_m"].as_f64().unwrap() > 100.0, "{s}");
}

#[test]
fn a_vehicle_on_the_pad_with_no_engine_lit_stays_there() {
    assert_failed(&pad(50_000.0, false), "ground_impact");
}

#[test]
fn enough_thrust_lifts_off() {
    // 50 kN against 14.7 kN: the flight completes at 60 s.
    let (code, err, s, ..) = run(&pad(50_000.0, true), "simulate");
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(s["final"]["time_s"], 60.0);
}

#[test]
fn a_drop_from_the_impact_altitude_ends_at_once() {
    let text = format!(
        "name = \"drop\"\n{EARTH}\n[launch]\nkind = \"air\"\naltitude_m = 0.0\nspeed_m_s = 0.0\n\n\
         [vehicle]\npayload_mass_kg = 10.0\n\n[[phases]]\nname = \"fall\"\nstart = {{ time_s = 0.0 }}\n\
         steering = {{ law = \"vertical\" }}\n\n[[phases]]\nname = \"end\"\nstart = {{ time_s = 30.0 }}\nterminate = true\n"
    );
    assert_failed(&text, "ground_impact");
}

#[test]
fn a_motor_that_burns_out_at_once_leaves_the_vehicle_on_the_ground() {
    // 50 kN lifts 1,000 kg, but 1e-300, 1e-12 or 1e-6 kg of propellant burns out within 6e-8 s:
    // the vehicle climbs at most (50 kN / 1000 kg - g) 6e-8 s = 2.4e-6 m/s, so it rises at most
    // v^2 / 2g = 3e-13 m, below the resolution of an altitude (1e-9 m at the earth's radius):
    // to the ground event it is on the ground from the start, and it lands at once instead of
    // flying underground for the rest of the minute.
    for load in ["1e-300", "1e-12", "1e-6"] {
        let text = pad(50_000.0, true).replace(
            "propellant_mass_kg = 500.0",
            &format!("propellant_mass_kg = {load}"),
        );
        let s = assert_failed(&text, "ground_impact");
        assert!(
            s["final"]["time_s"].as_f64().unwrap() < 1e-6,
            "{load} kg: {s}"
        );
    }
}

/// A circular orbit of radius 7,000 km waiting for an altitude it never reaches.
fn coast(extra: &str) -> String {
    format!(
        "name = \"coast\"\n{EARTH}\n[launch]\nkind = \"orbit\"\nsemi_major_axis_m = 7.0e6\neccentricity = 0.0\n\n\
         [vehicle]\npayload_mass_kg = 10.0\n\n[[phases]]\nname = \"coast\"\nstart = {{ time_s = 0.0 }}\n\
         steering = {{ law = \"prograde\" }}\n{extra}\n[[phases]]\nname = \"high\"\n\
         start = {{ altitude_m = 2.0e6, direction = \"rising\" }}\nterminate = true\n"
    )
}

#[test]
fn a_coast_waits_at_most_about_one_orbital_period() {
    let s = assert_failed(&coast(""), "event_unreachable");
    let period = 2.0 * std::f64::consts::PI * (7.0e6_f64.powi(3) / 3.986004418e14).sqrt();
    let t = s["final"]["time_s"].as_f64().unwrap();
    assert!(
        (t - 1.05 * period).abs() < 1e-6 * period,
        "stopped at {t} s, period {period} s"
    );
}

#[test]
fn a_phase_stops_at_its_max_duration() {
    let s = assert_failed(&coast("max_duration_s = 100.0\n"), "time_limit");
    assert_eq!(s["final"]["time_s"], 100.0);
    assert!(
        s["reason"]
            .as_str()
            .unwrap()
            .contains("max_duration_s of 100 s"),
        "{s}"
    );
}

#[test]
fn an_orbit_start_inside_the_earth_is_bad_input() {
    let text = coast("").replace("semi_major_axis_m = 7.0e6", "semi_major_axis_m = 6.0e6");
    let (code, err, _, out, _dir) = run(&text, "simulate");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("key `launch.semi_major_axis_m`") && err.contains("inside the earth"),
        "{err}"
    );
    // The other key the check reads, as a radius too large makes the orbit start inside.
    assert!(err.contains("from `earth.radius_m`"), "{err}");
    assert!(!out.exists());
}

#[test]
fn an_optimization_whose_start_does_not_fly_writes_that_flight() {
    let text = pad(5000.0, true)
        + "\n[optimize]\nobjective = { maximize = \"vehicle.payload_mass_kg\" }\n\
           variables = [{ path = \"vehicle.payload_mass_kg\", lower = 0.0, upper = 100.0 }]\n\
           terminal = [{ quantity = \"altitude_m\", min = 1000.0 }]\n";
    let (code, err, s, out, _dir) = run(&text, "optimize");
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("does not fly"), "{err}");
    assert_eq!(s["status"], "no_liftoff", "{s}");
    assert_eq!(s["optimization"]["status"], "evaluation_failed", "{s}");
    assert!(out.join("trajectory.csv").is_file() && out.join("report.html").is_file());
}

#[test]
fn a_checkpoint_of_another_version_of_the_problem_is_refused() {
    // A checkpoint left by a run of the same file with a different apogee target (saved with
    // another key) must not be resumed as if it were this problem's.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/leo_meo_two_burn.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let edited = ascent::problem::parse(
        &text.replace("max_iterations = 100", "max_iterations = 1"),
        "cut.toml",
    )
    .unwrap();
    let options = ascent::optimizer::Options {
        checkpoint_dir: Some(&out.join("checkpoint")),
        checkpoint_key: 1,
        ..Default::default()
    };
    ascent::optimizer::optimize(
        &edited.mission,
        edited.formulation.as_ref().unwrap(),
        options,
    )
    .unwrap();
    assert!(
        out.join("checkpoint").read_dir().unwrap().next().is_some(),
        "a checkpoint is left"
    );
    let file = dir.path().join("p.toml");
    std::fs::write(&file, &text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ascent"))
        .args([
            "optimize",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--checkpoint",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("another version of the problem"), "{err}");
}

#[test]
fn inputs_that_would_take_unbounded_work_are_refused_at_load() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml");
    let text = std::fs::read_to_string(path).unwrap();
    for (from, to, key) in [
        ("\nstep_s = 0.5", "\nstep_s = 1e-300", "integrator.step_s"),
        // A coast's one step longer than the flight's time limit (1e7 s): its garbage state sent
        // the optimization's flights on for millions of steps each.
        (
            "integrator = { step_s = 5.0 }",
            "integrator = { step_s = 1e308 }",
            "phases[6].integrator.step_s",
        ),
        (
            "interval_s = 10.0",
            "interval_s = 1e-9",
            "output.interval_s",
        ),
        (
            "\naltitude_m = 5.0",
            "\naltitude_m = -1e308",
            "launch.altitude_m",
        ),
    ] {
        assert_eq!(text.matches(from).count(), 1, "{from}");
        let (code, err, _, out, _dir) = run(&text.replacen(from, to, 1), "simulate");
        assert_eq!(code, Some(2), "{to}: {err}");
        assert!(err.contains(&format!("key `{key}`")), "{to}: {err}");
        assert!(!out.exists());
    }
}

#[test]
fn a_coast_toward_a_time_or_a_downrange_angle_is_not_cut_at_one_period() {
    // Two and a half revolutions: time and the integrated downrange angle keep growing, so the
    // one-period coast limit must not apply to them (the circular period at 7,000 km is 5,828 s).
    for start in [
        "start = { quantity = \"time_s\", value = 15000.0, direction = \"rising\" }",
        "start = { downrange_angle_deg = 900.0, direction = \"rising\" }",
    ] {
        let text = coast("").replace(
            "start = { altitude_m = 2.0e6, direction = \"rising\" }",
            start,
        );
        let (code, err, s, ..) = run(&text, "simulate");
        assert_eq!(code, Some(0), "{start}: {err}");
        assert_eq!(s["status"], "completed", "{start}");
    }
}
