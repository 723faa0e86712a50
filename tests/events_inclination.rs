//! Issue 11 items 4 and 7: apsis passages and wrapping quantities as phase triggers (a crossing
//! is located across the quantity's jump, or refused, never fired late), and launching into an
//! inclination. Expected numbers come from Kepler's equation and the spherical-trigonometry
//! launch-azimuth relation, computed here independently of the code.

use ascent::launch;
use ascent::mission::{fly, Status};
use ascent::output::Summary;
use ascent::problem;
use std::f64::consts::PI;
use std::process::Command;

const MU: f64 = 3.986004418e14;

/// True anomaly (rad) at mean anomaly `m` of an ellipse of eccentricity `e` (Newton on Kepler's
/// equation E - e sin E = M, then tan(f/2) = sqrt((1+e)/(1-e)) tan(E/2)).
fn true_from_mean(e: f64, m: f64) -> f64 {
    let mut ea = m;
    for _ in 0..50 {
        ea -= (ea - e * ea.sin() - m) / (1.0 - e * ea.cos());
    }
    2.0 * (((1.0 + e) / (1.0 - e)).sqrt() * (ea / 2.0).tan()).atan()
}

/// Mean anomaly (rad) at true anomaly `f`, in (-pi, pi].
fn mean_from_true(e: f64, f: f64) -> f64 {
    let ea = 2.0 * (((1.0 - e) / (1.0 + e)).sqrt() * (f / 2.0).tan()).atan();
    ea - e * ea.sin()
}

fn orbit_problem(a_m: f64, e: f64, anomaly_deg: f64, integrator: &str, phases: &str) -> String {
    format!(
        r#"
name = "kepler"
[earth]
model = "spherical"
radius_m = 6378137.0
mu_m3_s2 = {MU:e}
rotation_rad_s = 0.0
[atmosphere]
model = "vacuum"
[launch]
kind = "orbit"
semi_major_axis_m = {a_m:e}
eccentricity = {e}
true_anomaly_deg = {anomaly_deg:.17}
[vehicle]
payload_mass_kg = 100.0
[integrator]
{integrator}
[[phases]]
name = "coast"
start = {{ time_s = 0.0 }}
steering = {{ law = "prograde" }}
{phases}
"#
    )
}

const RK4_600: &str = "method = \"rk4\"\nstep_s = 600.0";
const DOPRI: &str =
    "method = \"dormand_prince\"\nrel_tol = 1e-13\nabs_tol = 1e-13\nmax_step_s = 600.0";

fn event_time(src: &str, name: &str) -> f64 {
    let p = problem::parse(src, "t.toml").expect("valid problem");
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    flight
        .events
        .iter()
        .find(|ev| ev.name == name)
        .unwrap_or_else(|| panic!("no event {name}"))
        .time_s
}

const WAIT_TTA_100: &str = r#"
[[phases]]
name = "burn2"
start = { time_to_apogee_s = 100.0 }
terminate = true
"#;

#[test]
fn time_to_apogee_shorter_than_an_rk4_step_fires_at_the_kepler_time() {
    // 400 s before apogee, RK4 steps of 600 s: the first step runs from time to apogee 400 s to
    // past the apogee (time to apogee about a period), stepping over the trigger value 100 s.
    let (a, e) = (7.0e6, 0.05);
    let n = (MU / (a * a * a)).sqrt();
    let f0 = true_from_mean(e, PI - 400.0 * n);
    let t = event_time(
        &orbit_problem(a, e, f0.to_degrees(), RK4_600, WAIT_TTA_100),
        "burn2",
    );
    // Kepler: apogee at 400 s, so time to apogee 100 s at 300 s. The event state is one RK4
    // step of about 300 s (0.35 rad of orbit) from the exact start: its truncation error shifts
    // the osculating apogee time by about 15 ms.
    assert!((t - 300.0).abs() < 0.05, "fired at {t}, Kepler 300 s");
}

#[test]
fn time_to_apogee_is_located_across_the_apogee_jump() {
    // 50 s before apogee, waiting for 100 s: it comes one period later, after the jump to a full
    // period at apogee, never at the apogee itself.
    let (a, e) = (7.0e6, 0.05);
    let n = (MU / (a * a * a)).sqrt();
    let period = 2.0 * PI / n;
    let f0 = true_from_mean(e, PI - 50.0 * n);
    let src = orbit_problem(a, e, f0.to_degrees(), DOPRI, WAIT_TTA_100);
    let t = event_time(&src, "burn2");
    let expected = 50.0 + period - 100.0;
    assert!(
        (t - expected).abs() < 1e-6,
        "fired at {t}, Kepler {expected}"
    );
    // And with 600 s RK4 steps: the same passage, not the apogee at 50 s nor an orbit later.
    // RK4 at 0.69 rad a step drifts about 7 s over the period (its own orbit is that far off
    // Kepler's), so the test asks for the right orbit to within 1% of a period.
    let src = orbit_problem(a, e, f0.to_degrees(), RK4_600, WAIT_TTA_100);
    let t = event_time(&src, "burn2");
    assert!(
        (t - expected).abs() < 0.01 * period,
        "RK4 fired at {t}, Kepler {expected}"
    );
}

#[test]
fn true_anomaly_is_located_across_its_wrap() {
    // From f = 170 deg (before apogee) to f = -150 deg, through the wrap at 180 deg.
    let (a, e) = (2.0e7, 0.4);
    let n = (MU / (a * a * a)).sqrt();
    let m0 = mean_from_true(e, 170f64.to_radians());
    let m1 = mean_from_true(e, (-150f64).to_radians()) + 2.0 * PI;
    let src = orbit_problem(
        a,
        e,
        170.0,
        DOPRI,
        r#"
[[phases]]
name = "there"
start = { true_anomaly_deg = -150.0 }
terminate = true
"#,
    );
    let t = event_time(&src, "there");
    let expected = (m1 - m0) / n;
    assert!(
        (t - expected).abs() < 1e-6,
        "fired at {t}, Kepler {expected}"
    );
}

#[test]
fn perigee_passage_is_located_at_the_kepler_time() {
    let (a, e, f0) = (2.0e7, 0.4, 200f64);
    let src = orbit_problem(
        a,
        e,
        f0,
        DOPRI,
        r#"
[[phases]]
name = "perigee"
start = { perigee = true }
terminate = true
"#,
    );
    let t = event_time(&src, "perigee");
    let n = (MU / (a * a * a)).sqrt();
    // f0 = 200 deg is f = -160 deg: the mean anomaly is negative and perigee comes at M = 0.
    let expected = -mean_from_true(e, (f0 - 360.0).to_radians()) / n;
    assert!(
        (t - expected).abs() < 1e-6,
        "perigee at {t}, Kepler {expected}"
    );
}

#[test]
fn a_trigger_jumping_through_its_value_is_a_missed_event() {
    // A near-circular orbit's true anomaly is set by rounding: it jumps wherever the
    // eccentricity vector turns. On an exactly circular start the first crossing of 90 deg is
    // either a jump (missed: an error naming the phase) or a genuine crossing; never a late fire.
    let src = orbit_problem(
        7.0e6,
        0.0,
        0.0,
        DOPRI,
        r#"
[[phases]]
name = "burn2"
start = { true_anomaly_deg = 90.0 }
terminate = true
"#,
    );
    let p = problem::parse(&src, "t.toml").expect("valid problem");
    let flight = fly(&p.mission);
    match flight.status {
        Status::EventMissed => {
            assert!(flight.reason.contains("'burn2'"), "{}", flight.reason);
            assert!(
                flight.reason.contains("true_anomaly_deg"),
                "{}",
                flight.reason
            );
        }
        Status::Completed | Status::EventUnreachable => {}
        s => panic!("unexpected {s:?}: {}", flight.reason),
    }
}

/// Exit code and stderr of `ascent simulate` on `text`.
fn simulate(text: &str) -> (Option<i32>, String, String) {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("problem.toml");
    std::fs::write(&path, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ascent"))
        .arg("simulate")
        .arg(&path)
        .arg("--out")
        .arg(tmp.path().join("out"))
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        path.display().to_string(),
    )
}

/// Refused with exit 2 at `key` on the line holding `marker`.
fn refused(text: &str, key: &str, marker: &str, words: &[&str]) {
    let line = text.lines().position(|l| l.contains(marker)).unwrap() + 1;
    let (code, err, file) = simulate(text);
    assert_eq!(code, Some(2), "{err}");
    let at = format!("error: {file}:{line}:");
    assert!(err.starts_with(&at), "expected {at} in: {err}");
    assert!(err.contains(&format!("`{key}`")), "key {key} in: {err}");
    for w in words {
        assert!(err.contains(w), "'{w}' in: {err}");
    }
}

#[test]
fn wrapping_quantities_against_their_motion_are_refused_at_load() {
    for (phase, key, words) in [
        (
            "start = { quantity = \"time_to_apogee_s\", value = 100.0, direction = \"rising\" } # here",
            "phases[1].start.direction",
            &["time_to_apogee_s", "apogee = true", "elapsed_s"][..],
        ),
        (
            "start = { time_to_apogee_s = 100.0, direction = \"either\" } # here",
            "phases[1].start.direction",
            &["time_to_apogee_s", "apogee = true", "elapsed_s"][..],
        ),
        (
            "start = { true_anomaly_deg = 10.0, direction = \"falling\" } # here",
            "phases[1].start.direction",
            &["true_anomaly_deg", "perigee = true", "elapsed_s"][..],
        ),
    ] {
        let text = orbit_problem(
            7.0e6,
            0.01,
            0.0,
            DOPRI,
            &format!("[[phases]]\nname = \"b\"\n{phase}\nterminate = true\n"),
        );
        refused(&text, key, "# here", words);
    }
}

// ---- inclination ----

#[test]
fn cape_canaveral_due_east_is_its_latitude() {
    let lat = 28.5f64.to_radians();
    let i = launch::inclination(lat, 90f64.to_radians());
    assert!((i.to_degrees() - 28.5).abs() < 1e-12);
    // And asking for 28.5 deg points due east, north- or southbound alike.
    for south in [false, true] {
        let (bi, br) =
            launch::launch_azimuths(lat, 28.5f64.to_radians(), south, 7784.0, 408.0).unwrap();
        assert!((bi.to_degrees() - 90.0).abs() < 1e-6, "{}", bi.to_degrees());
        assert!((br.to_degrees() - 90.0).abs() < 1e-6, "{}", br.to_degrees());
    }
}

#[test]
fn baikonur_to_51_6_deg_azimuths() {
    let (lat, inc) = (45.96f64.to_radians(), 51.6f64.to_radians());
    // Spherical trigonometry: sin(beta_i) = cos(i) / cos(lat) = 0.62115 / 0.69516, 63.32 deg.
    let expected = (inc.cos() / lat.cos()).asin();
    assert!(
        (expected.to_degrees() - 63.32).abs() < 0.005,
        "{}",
        expected.to_degrees()
    );
    let (v, v_site) = (7784.0, 7.292115e-5 * 6378137.0 * lat.cos());
    let (bi, br) = launch::launch_azimuths(lat, inc, false, v, v_site).unwrap();
    assert!((bi - expected).abs() < 1e-12);
    // Vallado: tan(beta_rot) = (v sin beta_i - v_eq cos lat) / (v cos beta_i).
    let rot = ((v * expected.sin() - v_site) / (v * expected.cos())).atan();
    assert!(
        (br - rot).abs() < 1e-12,
        "{} vs {}",
        br.to_degrees(),
        rot.to_degrees()
    );
    // The earth's eastward speed turns the earth-relative launch azimuth north of the inertial.
    assert!(br < bi);
    let (bs, _) = launch::launch_azimuths(lat, inc, true, v, v_site).unwrap();
    assert!((bs - (PI - expected)).abs() < 1e-12);
    // Out of reach below the latitude and above 180 - latitude.
    assert!(launch::launch_azimuths(lat, 40f64.to_radians(), false, v, v_site).is_none());
    assert!(launch::launch_azimuths(lat, 135f64.to_radians(), false, v, v_site).is_none());
}

fn inclined_problem(launch_extra: &str, rotation: f64) -> String {
    format!(
        r#"
name = "inclined"
[earth]
model = "spherical"
radius_m = 6378137.0
mu_m3_s2 = {MU:e}
rotation_rad_s = {rotation:e}
[atmosphere]
model = "vacuum"
[launch]
kind = "orbit"
semi_major_axis_m = 6.8e6
eccentricity = 0.001
latitude_deg = 45.96
{launch_extra}
[vehicle]
payload_mass_kg = 100.0
[integrator]
{DOPRI}
[[phases]]
name = "coast"
start = {{ time_s = 0.0 }}
steering = {{ law = "prograde" }}
[[phases]]
name = "end"
start = {{ time_s = 2000.0 }}
terminate = true
"#
    )
}

#[test]
fn flying_the_plane_keeps_the_requested_inclination() {
    for (extra, rotation) in [
        ("inclination_deg = 51.6", 0.0),
        ("inclination_deg = 51.6\nheading = \"southbound\"", 0.0),
        (
            "inclination_deg = 97.4\ntarget_speed_m_s = 7600.0",
            7.292115e-5,
        ),
    ] {
        let want: f64 = extra.split_whitespace().nth(2).unwrap().parse().unwrap();
        let p = problem::parse(&inclined_problem(extra, rotation), "i.toml").expect("valid");
        let flight = fly(&p.mission);
        assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
        // A third of an orbit on: the point has moved along the great circle.
        let last = flight.last().unwrap();
        assert!(last.point.x.nu_rad > 1.5, "nu {}", last.point.x.nu_rad);
        let s = Summary::new(&p.mission, &flight);
        let i = s.final_state.inclination_deg;
        assert!((i - want).abs() < 1e-6, "{extra}: final inclination {i}");
    }
}

#[test]
fn unreachable_inclinations_and_conflicting_keys_are_refused() {
    let bad = [
        (
            "inclination_deg = 30.0 # here",
            "launch.inclination_deg",
            "[45.96, 134.04]",
        ),
        (
            "inclination_deg = 140.0 # here",
            "launch.inclination_deg",
            "cannot be reached",
        ),
        (
            "inclination_deg = 60.0\nheading = \"westbound\" # here",
            "launch.heading",
            "northbound",
        ),
        (
            "azimuth_deg = 80.0\ninclination_deg = 60.0 # here",
            "launch.azimuth_deg",
            "not both",
        ),
        (
            "target_speed_m_s = 7600.0 # here",
            "launch.target_speed_m_s",
            "inclination_deg",
        ),
    ];
    for (extra, key, word) in bad {
        let text = inclined_problem(extra, 0.0);
        let marker = if key == "launch.azimuth_deg" {
            "azimuth_deg"
        } else {
            "# here"
        };
        refused(&text, key, marker, &[word]);
    }
}
