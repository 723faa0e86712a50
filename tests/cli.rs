//! End-to-end tests of `ascent simulate`: bad input is refused with exit code 2, a message that
//! names the file, the key and the line, and no result files; a good run writes its results; a
//! flight that hits the ground early exits 1 and still writes what it flew.
//!
//! Every expected line number is found in the test's own problem text (the line holding the broken
//! value), and every expected time or name comes from the problem text itself, not from a run.

use std::path::{Path, PathBuf};
use std::process::Command;

/// problems/nesc/atmos_06.toml (NESC check-case 6, dropped sphere), numbers unchanged, comments cut.
const ATMOS_06: &str = r#"# NESC atmospheric check-case 6: sphere with drag dropped over the WGS-84 rotating ellipsoid.
name = "nesc_atmos_06"
description = "NESC case 6: dropped sphere with drag, WGS-84 rotating earth with J2, still air"

[earth]
model = "wgs84"
equatorial_radius_m = 6378137.0
polar_radius_m = 6356752.314245179
mu_m3_s2 = 3.986004418e14
rotation_rad_s = 7.292115e-5
j2 = 0.00108262982

[atmosphere]
model = "us1976"

[launch]
kind = "air"
latitude_deg = 0.0
azimuth_deg = 90.0
altitude_m = 9144.0
speed_m_s = 0.0
impact_altitude_m = 0.0

[vehicle]
payload_mass_kg = 14.593902937

[aero.sphere]
reference_area_m2 = 0.018241469
cd = 0.1

[[phases]]
name = "drop"
start = { time_s = 0.0 }
steering = { law = "gravity_turn" }

[[phases]]
name = "end"
start = { time_s = 30.0 }
terminate = true

[integrator]
method = "rk4"
step_s = 0.01

[output]
interval_s = 1.0
"#;

/// ATMOS_06 with tables to break: a calm wind table, an unlit stage (only mass), CD = 0.1 written as a
/// Mach x alpha grid and a pitch table (a sphere without lift does not care about its attitude).
/// `extended_base_is_valid` checks that this text flies, so each case below fails for its one change.
fn extended() -> String {
    ATMOS_06
        .replace(
            "[launch]\n",
            "[wind]\naltitude_m = [\n  0.0,\n  10000.0,\n]\nspeed_m_s = [0.0, 0.0]\n\
             from_azimuth_deg = [270.0, 270.0]\n\n[launch]\n",
        )
        .replace(
            "[aero.sphere]\n",
            "[[vehicle.stages]]\nname = \"motor\"\ndry_mass_kg = 1.0\npropellant_mass_kg = 1.0\n\
             thrust_vac_n = 100.0\nisp_vac_s = 200.0\nexit_area_m2 = 0.001\n\n[aero.sphere]\n",
        )
        .replace(
            "cd = 0.1\n",
            "\n[aero.sphere.cd]\nmach = [0.0, 2.0]\nalpha_deg = [0.0, 90.0]\nvalues = [\n  [0.1, 0.1],\n  [0.1, 0.1],\n]\n",
        )
        .replace(
            "steering = { law = \"gravity_turn\" }",
            "steering = { law = \"pitch_table\", time_s = [0.0, 10.0, 30.0], pitch_deg = [-90.0, -90.0, -90.0] }",
        )
}

/// `text` with `from` replaced once; panics if `from` is not there (the case would test nothing).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(
        text.matches(from).count(),
        1,
        "`{from}` must occur exactly once"
    );
    text.replacen(from, to, 1)
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn simulate(problem: &Path, out: &Path) -> Run {
    let o = Command::new(env!("CARGO_BIN_EXE_ascent"))
        .arg("simulate")
        .arg(problem)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run ascent");
    Run {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn write_problem(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("problem.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// 1-based number of the only line containing `marker`.
fn line_of(text: &str, marker: &str) -> usize {
    let lines: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.contains(marker))
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(
        lines.len(),
        1,
        "marker `{marker}` must be on exactly one line"
    );
    lines[0]
}

fn listing(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// A bad problem: exit 2, stderr names the file, `key` (if any) and the line holding `marker`,
/// no panic, no new output folder, and an existing results folder left byte for byte as it was.
fn refused(text: &str, key: Option<&str>, marker: &str) {
    refused_at(text, key, line_of(text, marker));
}

/// As `refused`, with the expected line given.
fn refused_at(text: &str, key: Option<&str>, expected_line: usize) {
    let tmp = tempfile::tempdir().unwrap();
    let problem = write_problem(tmp.path(), text);
    let fresh = tmp.path().join("fresh_out");
    let run = simulate(&problem, &fresh);
    let err = &run.stderr;
    assert_eq!(run.code, Some(2), "exit code; stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        !fresh.exists(),
        "--out folder was created for a bad input: {err}"
    );
    assert!(
        run.stdout.is_empty(),
        "stdout for a bad input: {}",
        run.stdout
    );
    // "error: <file>:<line>:<column>: ..."
    let file = problem.display().to_string();
    let rest = err
        .strip_prefix(&format!("error: {file}:"))
        .unwrap_or_else(|| panic!("stderr does not start with the file and a location: {err}"));
    let mut parts = rest.splitn(3, ':');
    let line: usize = parts
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|_| panic!("no line in: {err}"));
    let column: usize = parts
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|_| panic!("no column in: {err}"));
    assert_eq!(line, expected_line, "line in: {err}");
    let width = text.lines().nth(line - 1).unwrap().len();
    assert!(
        column >= 1 && column <= width + 1,
        "column {column} beyond the line: {err}"
    );
    if let Some(key) = key {
        assert!(
            err.contains(&format!("key `{key}`")),
            "key `{key}` not named in: {err}"
        );
    }
    assert!(
        !err.contains("did not match any variant"),
        "serde's untagged-enum message: {err}"
    );

    // A results folder from an earlier run is not touched.
    let old = tmp.path().join("old_out");
    std::fs::create_dir(&old).unwrap();
    std::fs::write(
        old.join("summary.json"),
        "{\"problem\": \"an older run\"}\n",
    )
    .unwrap();
    std::fs::write(old.join("trajectory.csv"), "time_s\n0\n").unwrap();
    let before = listing(&old);
    let run = simulate(&problem, &old);
    assert_eq!(run.code, Some(2));
    assert_eq!(
        listing(&old),
        before,
        "an existing results folder was changed"
    );
}

#[test]
fn extended_base_is_valid() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let run = simulate(&write_problem(tmp.path(), &extended()), &out);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

#[test]
fn malformed_toml() {
    refused(
        &edit(ATMOS_06, "cd = 0.1", "cd = = 0.1"),
        None,
        "cd = = 0.1",
    );
    refused(
        &edit(ATMOS_06, "[atmosphere]", "[atmosphere"),
        None,
        "[atmosphere",
    );
    refused(
        &edit(ATMOS_06, "step_s = 0.01", "step_s = 0.0.1"),
        None,
        "step_s = 0.0.1",
    );
}

#[test]
fn unknown_keys() {
    let t = edit(ATMOS_06, "description =", "colour = \"red\"\ndescription =");
    refused(&t, Some("colour"), "colour");
    let t = edit(ATMOS_06, "altitude_m = 9144.0", "altitude_ft = 30000.0");
    refused(&t, Some("launch.altitude_ft"), "altitude_ft");
    let t = edit(
        &extended(),
        "exit_area_m2 = 0.001",
        "exit_area_m2 = 0.001\nnozzle_kg = 1.0",
    );
    refused(&t, Some("vehicle.stages[0].nozzle_kg"), "nozzle_kg");
    let t = edit(
        &extended(),
        "pitch_deg = [-90.0, -90.0, -90.0] }",
        "pitch_deg = [-90.0, -90.0, -90.0], smooth = true }",
    );
    refused(&t, Some("phases[0].steering.smooth"), "smooth");
    // A law without parameters must refuse them too.
    let t = edit(
        ATMOS_06,
        "{ law = \"gravity_turn\" }",
        "{ law = \"gravity_turn\", rate_deg_s = 1.0 }",
    );
    refused(&t, Some("phases[0].steering.rate_deg_s"), "rate_deg_s");
    let t = edit(
        &extended(),
        "alpha_deg = [0.0, 90.0]",
        "alpha_deg = [0.0, 90.0]\nbeta_deg = [0.0]",
    );
    refused(&t, Some("aero.sphere.cd.beta_deg"), "beta_deg");
    let t = edit(ATMOS_06, "step_s = 0.01", "step = 0.01");
    refused(&t, Some("integrator.step"), "step = 0.01");
}

#[test]
fn missing_required_keys() {
    // The location is the table the key belongs in.
    let t = edit(ATMOS_06, "altitude_m = 9144.0\n", "");
    refused(&t, Some("launch.altitude_m"), "[launch]");
    let t = edit(&extended(), "dry_mass_kg = 1.0\n", "");
    refused(
        &t,
        Some("vehicle.stages[0].dry_mass_kg"),
        "[[vehicle.stages]]",
    );
    let t = edit(ATMOS_06, "name = \"end\"\n", "");
    // At the header of the second phase: the second `[[phases]]` line.
    let second = t
        .lines()
        .enumerate()
        .filter(|(_, l)| *l == "[[phases]]")
        .nth(1)
        .unwrap()
        .0
        + 1;
    refused_at(&t, Some("phases[1].name"), second);
    // An empty name is refused where it is written, not where it is used.
    let minotaur = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml"),
    )
    .unwrap();
    let t = edit(&minotaur, "name = \"fairing\"", "name = \"\"");
    refused(&t, Some("vehicle.jettison[0].name"), "name = \"\"");
    // A misspelt required key is named where it is written, with the key it should be.
    let t = edit(ATMOS_06, "name = \"end\"\n", "nmae = \"end\"\n");
    refused(&t, Some("phases[1].nmae"), "nmae");
    let t = edit(
        ATMOS_06,
        "{ law = \"gravity_turn\" }",
        "{ lawx = \"gravity_turn\" }",
    );
    refused(&t, Some("phases[0].steering.lawx"), "lawx");
}

#[test]
fn non_positive_values() {
    let t = edit(&extended(), "dry_mass_kg = 1.0", "dry_mass_kg = 0.0");
    refused(&t, Some("vehicle.stages[0].dry_mass_kg"), "dry_mass_kg");
    let t = edit(
        ATMOS_06,
        "payload_mass_kg = 14.593902937",
        "payload_mass_kg = -14.593902937",
    );
    refused(&t, Some("vehicle.payload_mass_kg"), "payload_mass_kg");
    let t = edit(&extended(), "thrust_vac_n = 100.0", "thrust_vac_n = 0.0");
    refused(&t, Some("vehicle.stages[0].thrust_vac_n"), "thrust_vac_n");
    let t = edit(&extended(), "isp_vac_s = 200.0", "isp_vac_s = -200.0");
    refused(&t, Some("vehicle.stages[0].isp_vac_s"), "isp_vac_s");
    let t = edit(
        ATMOS_06,
        "reference_area_m2 = 0.018241469",
        "reference_area_m2 = 0.0",
    );
    refused(
        &t,
        Some("aero.sphere.reference_area_m2"),
        "reference_area_m2",
    );
    let t = edit(&extended(), "exit_area_m2 = 0.001", "exit_area_m2 = -0.001");
    refused(&t, Some("vehicle.stages[0].exit_area_m2"), "exit_area_m2");
}

#[test]
fn unsorted_tables() {
    let t = edit(
        &extended(),
        "time_s = [0.0, 10.0, 30.0]",
        "time_s = [0.0, 30.0, 10.0]",
    );
    refused(
        &t,
        Some("phases[0].steering.time_s[2]"),
        "time_s = [0.0, 30.0, 10.0]",
    );
    let t = edit(&extended(), "  10000.0,\n", "  -10.0,\n");
    refused(&t, Some("wind.altitude_m[1]"), "-10.0,");
    let t = edit(&extended(), "mach = [0.0, 2.0]", "mach = [2.0, 0.0]");
    refused(&t, Some("aero.sphere.cd.mach[1]"), "mach = [2.0, 0.0]");
}

#[test]
fn a_misspelt_choice_inside_a_tagged_table_names_its_key() {
    // serde reports an unknown variant of a key inside a steering table (chosen by its `law`)
    // at the table's header; the message must name the key and its own line.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minuteman3_stage1.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let first = text.find("interpolation = \"cubic\"").unwrap();
    let mut bad = text.clone();
    bad.replace_range(
        first..first + "interpolation = \"cubic\"".len(),
        "interpolation = \"RISING\"",
    );
    refused(&bad, Some("phases[0].steering.interpolation"), "\"RISING\"");
}

#[test]
fn a_polynomial_through_too_many_knots_is_refused() {
    // Nine knots: the polynomial through them would oscillate between them (Runge).
    let nine = "steering = { law = \"pitch_table\", interpolation = \"polynomial\", \
                time_s = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0], pitch_deg = [-90.0, -90.0, \
                -90.0, -90.0, -90.0, -90.0, -90.0, -90.0, -90.0] }";
    let t = edit(
        &extended(),
        "steering = { law = \"pitch_table\", time_s = [0.0, 10.0, 30.0], pitch_deg = [-90.0, -90.0, -90.0] }",
        nine,
    );
    refused(&t, Some("phases[0].steering.interpolation"), "polynomial");
    // Three knots fly.
    let three = edit(
        &extended(),
        "law = \"pitch_table\",",
        "law = \"pitch_table\", interpolation = \"polynomial\",",
    );
    let dir = tempfile::tempdir().unwrap();
    let run = simulate(&write_problem(dir.path(), &three), &dir.path().join("out"));
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

#[test]
fn ragged_tables() {
    let t = edit(
        &extended(),
        "pitch_deg = [-90.0, -90.0, -90.0]",
        "pitch_deg = [-90.0, -90.0]",
    );
    refused(&t, Some("phases[0].steering.pitch_deg"), "pitch_deg");
    let t = edit(
        &extended(),
        "speed_m_s = [0.0, 0.0]",
        "speed_m_s = [0.0, 0.0, 0.0]",
    );
    refused(&t, Some("wind.speed_m_s"), "speed_m_s = [0.0, 0.0, 0.0]");
    // The second Mach row of the grid is one alpha short.
    let t = edit(&extended(), "  [0.1, 0.1],\n]", "  [0.1],\n]");
    refused(&t, Some("aero.sphere.cd.values[1]"), "  [0.1],");
    let t = edit(&extended(), "  [0.1, 0.1],\n]", "]");
    refused(&t, Some("aero.sphere.cd.values"), "values = [");
    // A row that is not a list of numbers at all: named at the row.
    let t = edit(&extended(), "  [0.1, 0.1],\n]", "  0.1,\n]");
    refused(&t, Some("aero.sphere.cd.values[1]"), "  0.1,");
}

#[test]
fn nan_and_infinite_values() {
    let t = edit(ATMOS_06, "mu_m3_s2 = 3.986004418e14", "mu_m3_s2 = nan");
    refused(&t, Some("earth.mu_m3_s2"), "mu_m3_s2");
    let t = edit(ATMOS_06, "altitude_m = 9144.0", "altitude_m = inf");
    refused(&t, Some("launch.altitude_m"), "altitude_m = inf");
    let t = edit(ATMOS_06, "cd = 0.1", "cd = -inf");
    refused(&t, Some("aero.sphere.cd"), "cd = -inf");
    let t = edit(&extended(), "thrust_vac_n = 100.0", "thrust_vac_n = +inf");
    refused(&t, Some("vehicle.stages[0].thrust_vac_n"), "thrust_vac_n");
    let t = edit(
        &extended(),
        "  [0.1, 0.1],\n  [0.1, 0.1],",
        "  [0.1, nan],\n  [0.1, 0.1],",
    );
    refused(&t, Some("aero.sphere.cd.values[0][1]"), "[0.1, nan]");
    let t = edit(
        &extended(),
        "from_azimuth_deg = [270.0, 270.0]",
        "from_azimuth_deg = [270.0, nan]",
    );
    refused(&t, Some("wind.from_azimuth_deg[1]"), "from_azimuth_deg");
    let t = edit(
        ATMOS_06,
        "start = { time_s = 30.0 }",
        "start = { time_s = nan }",
    );
    refused(&t, Some("phases[1].start.time_s"), "time_s = nan");
}

#[test]
fn unknown_stage_names() {
    let t = edit(
        &extended(),
        "start = { time_s = 0.0 }",
        "start = { time_s = 0.0 }\nignite = [\"booster\"]",
    );
    refused(&t, Some("phases[0].ignite[0]"), "booster");
    let t = edit(
        &extended(),
        "start = { time_s = 30.0 }",
        "start = { burnout = \"booster\" }",
    );
    refused(&t, Some("phases[1].start.burnout"), "booster");
    let t = edit(
        &extended(),
        "start = { time_s = 30.0 }",
        "start = { time_s = 30.0 }\njettison = [\"fairing\"]",
    );
    refused(&t, Some("phases[1].jettison[0]"), "fairing");
}

#[test]
fn unknown_quantities_in_start_conditions() {
    let t = edit(
        ATMOS_06,
        "start = { time_s = 30.0 }",
        "start = { altitude_ft = 1000.0 }",
    );
    refused(&t, Some("phases[1].start.altitude_ft"), "altitude_ft");
    let t = edit(
        ATMOS_06,
        "start = { time_s = 30.0 }",
        "start = { quantity = \"height_m\", value = 1000.0 }",
    );
    refused(&t, Some("phases[1].start.quantity"), "height_m");
}

/// Columns of trajectory.csv as documented in docs/problem-format.md.
const DOCUMENTED_COLUMNS: &[&str] = &[
    "time_s",
    "phase",
    "altitude_m",
    "downrange_m",
    "vr_m_s",
    "vv_m_s",
    "speed_m_s",
    "air_speed_m_s",
    "flight_path_angle_deg",
    "pitch_deg",
    "alpha_deg",
    "mach",
    "q_pa",
    "mass_kg",
    "thrust_n",
    "drag_n",
    "lift_n",
    "a_m",
    "e",
    "apogee_altitude_m",
    "perigee_altitude_m",
    "ground_downrange_m",
    "air_flight_path_angle_deg",
    "axial_accel_g",
    "latitude_deg",
    "radius_m",
    "downrange_angle_deg",
    "true_anomaly_deg",
];

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let i = header.iter().position(|h| h == name).unwrap();
    rows.iter().map(|r| r[i].parse().unwrap()).collect()
}

/// A simulate run leaves its result files, the report and its plots, and no temporary file.
fn assert_result_files(names: &[String]) {
    for required in [
        "summary.json",
        "trajectory.csv",
        "report.html",
        "altitude_vs_time.svg",
    ] {
        assert!(
            names.iter().any(|n| n == required),
            "{required} missing from {names:?}"
        );
    }
    assert!(
        names.iter().all(|n| n.ends_with(".json")
            || n.ends_with(".csv")
            || n.ends_with(".html")
            || n.ends_with(".svg")),
        "unexpected files (temporary?) in {names:?}"
    );
}

#[test]
fn valid_run_writes_summary_and_trajectory() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("results").join("atmos_06");
    let run = simulate(&write_problem(tmp.path(), ATMOS_06), &out);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"));
    let names: Vec<String> = listing(&out).into_iter().map(|(n, _)| n).collect();
    assert_result_files(&names);

    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["problem"], "nesc_atmos_06");
    assert_eq!(s["status"], "completed");
    for k in [
        "time_s",
        "altitude_m",
        "downrange_m",
        "speed_m_s",
        "flight_path_angle_deg",
        "mass_kg",
        "a_m",
        "e",
        "apogee_altitude_m",
        "perigee_altitude_m",
    ] {
        assert!(
            s["final"][k].is_number(),
            "final.{k} missing or not a number: {s}"
        );
    }
    for k in [
        "max_q_pa",
        "max_q_time_s",
        "max_alpha_deg",
        "max_axial_accel_g",
    ] {
        assert!(s[k].is_number(), "{k} missing or not a number");
    }
    // The problem ends when phase "end" starts at time_s = 30; nothing burns, so the mass stays 1 slug.
    assert_eq!(s["final"]["time_s"].as_f64().unwrap(), 30.0);
    assert_eq!(s["final"]["mass_kg"].as_f64().unwrap(), 14.593902937);
    let events: Vec<(String, f64)> = s["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["name"].as_str().unwrap().to_string(),
                e["time_s"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        events,
        [("drop".to_string(), 0.0), ("end".to_string(), 30.0)]
    );

    let (header, rows) = read_csv(&out.join("trajectory.csv"));
    assert_eq!(header, DOCUMENTED_COLUMNS);
    assert_eq!(header, ascent::output::TRAJECTORY_COLUMNS);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    // output.interval_s = 1 over 30 s: at least the 31 samples 0, 1, ..., 30.
    let t = column(&header, &rows, "time_s");
    assert!(t.len() >= 31, "{} rows", t.len());
    assert_eq!(t[0], 0.0);
    assert_eq!(*t.last().unwrap(), 30.0);
    assert!(t.windows(2).all(|w| w[1] >= w[0]));
    // Launch state from the file: 9144 m, at rest relative to the earth.
    let h = column(&header, &rows, "altitude_m");
    assert_eq!(h[0], 9144.0);

    // A second run over the same folder replaces the files and leaves nothing else.
    let before = listing(&out).len();
    let run = simulate(&write_problem(tmp.path(), ATMOS_06), &out);
    assert_eq!(run.code, Some(0));
    assert_eq!(listing(&out).len(), before);
}

#[test]
fn ground_impact_before_the_last_phase_exits_1_and_writes_results() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let text = edit(
        ATMOS_06,
        "start = { time_s = 30.0 }",
        "start = { time_s = 300.0 }",
    );
    let run = simulate(&write_problem(tmp.path(), &text), &out);
    assert_eq!(run.code, Some(1), "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"));
    assert!(run.stderr.contains("ground_impact"), "{}", run.stderr);
    let names: Vec<String> = listing(&out).into_iter().map(|(n, _)| n).collect();
    assert_result_files(&names);

    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "ground_impact");
    let reason = s["reason"].as_str().unwrap();
    assert!(
        reason.contains("'drop'") && reason.contains("'end'"),
        "reason names the phases: {reason}"
    );
    let t_impact = s["final"]["time_s"].as_f64().unwrap();
    // The sphere starts at rest 9144 m up: in vacuum it would land at sqrt(2 h / g) = 43.2 s, and drag
    // only delays it, so impact is after that and well before the end phase at 300 s.
    assert!(
        t_impact > (2.0 * 9144.0 / 9.80665f64).sqrt() && t_impact < 300.0,
        "{t_impact}"
    );

    let (header, rows) = read_csv(&out.join("trajectory.csv"));
    let t = column(&header, &rows, "time_s");
    let h = column(&header, &rows, "altitude_m");
    assert!(
        t.len() >= 44,
        "rows up to impact at 1 s spacing: {}",
        t.len()
    );
    assert_eq!(*t.last().unwrap(), t_impact);
    // The impact event is located by root finding on impact_altitude_m = 0: at ~300 m/s an event time
    // error of even 1e-6 s is 0.3 mm, so the last row is at the ground to 1 mm.
    assert!(
        h.last().unwrap().abs() < 1e-3,
        "last altitude {}",
        h.last().unwrap()
    );
    assert!(h[..h.len() - 1].iter().all(|&x| x > 0.0));
}

#[test]
fn a_wrong_type_inside_a_tagged_table_names_its_key() {
    // `[launch]` is chosen by its `kind`: serde reports the wrong type at the table; the message
    // must still name the key and its line.
    let text = edit(ATMOS_06, "altitude_m = 9144.0", "altitude_m = \"high\"");
    refused(&text, Some("launch.altitude_m"), "altitude_m = \"high\"");
}

#[test]
fn a_list_inside_a_tagged_tables_list_of_numbers_names_its_element() {
    // serde places it at another key of the steering table; the message names the element.
    let text = edit(
        &extended(),
        "time_s = [0.0, 10.0, 30.0]",
        "time_s = [0.0, [], 30.0]",
    );
    refused(
        &text,
        Some("phases[0].steering.time_s[1]"),
        "time_s = [0.0, [], 30.0]",
    );
}

#[test]
fn a_file_that_is_not_utf8_is_placed_at_its_first_bad_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let problem = tmp.path().join("problem.toml");
    let mut bytes = ATMOS_06.as_bytes().to_vec();
    let at = ATMOS_06.find("[launch]").unwrap();
    bytes.insert(at, 0xff);
    std::fs::write(&problem, &bytes).unwrap();
    let run = simulate(&problem, &tmp.path().join("out"));
    assert_eq!(run.code, Some(2), "{}", run.stderr);
    let line = line_of(ATMOS_06, "[launch]");
    let expected = format!("error: {}:{line}:1: ", problem.display());
    assert!(run.stderr.starts_with(&expected), "{}", run.stderr);
    assert!(run.stderr.contains("not UTF-8"), "{}", run.stderr);
}

#[test]
fn path_limit_windows_out_of_range_are_refused_at_their_key() {
    let minotaur = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml"),
    )
    .unwrap();
    for bad in [
        "windows = 0",
        "windows = 65",
        "windows = -1",
        "windows = 2.5",
    ] {
        let t = edit(&minotaur, "windows = 16", bad);
        refused(&t, Some("optimize.path[1].windows"), bad);
    }
}

#[test]
fn a_table_axis_is_checked_before_its_values_count() {
    // A repeated or missing axis value is the axis's fault, whatever the values' length.
    let t = edit(
        &extended(),
        "altitude_m = [\n  0.0,\n  10000.0,\n]",
        "altitude_m = [\n  0.0,\n  0.0,\n  10000.0,\n]",
    );
    refused_at(
        &t,
        Some("wind.altitude_m[1]"),
        line_of(&t, "altitude_m = [") + 2,
    );
    let t = edit(
        &extended(),
        "altitude_m = [\n  0.0,\n  10000.0,\n]",
        "altitude_m = []",
    );
    refused(&t, Some("wind.altitude_m"), "altitude_m = []");
    // One axis value short stays a ragged table, named at the values.
    let t = edit(
        &extended(),
        "altitude_m = [\n  0.0,\n  10000.0,\n]",
        "altitude_m = [0.0]",
    );
    refused(&t, Some("wind.speed_m_s"), "speed_m_s = [0.0, 0.0]");
}

#[test]
fn a_coefficient_value_of_the_wrong_type_is_named_at_its_element() {
    let t = edit(
        &extended(),
        "  [0.1, 0.1],\n  [0.1, 0.1],\n]",
        "  [0.1, 0.1],\n  [0.1, true],\n]",
    );
    refused(&t, Some("aero.sphere.cd.values[1][1]"), "[0.1, true]");
}

#[test]
fn a_reference_to_a_stage_or_mass_that_is_not_there_lists_those_that_are() {
    // A renamed stage is refused where the old name is used; the message shows the new one.
    let minotaur = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml"),
    )
    .unwrap();
    let cases = [
        (
            "name = \"stage1\"",
            "name = \"first\"",
            "(they are: first, stage2, stage3, stage4, stage5)",
        ),
        (
            "name = \"fairing\"",
            "name = \"shroud\"",
            "(the stages are: stage1, stage2, stage3, stage4, stage5; the masses: shroud)",
        ),
    ];
    for (old, new, listed) in cases {
        let tmp = tempfile::tempdir().unwrap();
        let problem = write_problem(tmp.path(), &edit(&minotaur, old, new));
        let run = simulate(&problem, &tmp.path().join("out"));
        assert_eq!(run.code, Some(2), "{}", run.stderr);
        assert!(run.stderr.contains(listed), "{}", run.stderr);
    }
}

#[test]
fn a_misspelt_crossing_value_is_named_where_it_is_written() {
    let transfer = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems/templates/orbit_transfer.toml"),
    )
    .unwrap();
    let t = edit(&transfer, "value = 107.0685", "valuex = 107.0685");
    refused(&t, Some("phases[2].start.valuex"), "valuex = 107.0685");
}
