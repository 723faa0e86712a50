//! NASA NESC atmospheric check-cases 1 and 4 to 8 (NASA/TM-2015-218675), flown from the problem
//! files in `problems/nesc/` and compared with the NASA SIM 5 time histories.
//!
//! Reference data: `tests/data/nesc/atmos_NN_sim05.csv`, the whole-second rows (t = 0..30 s) of
//! `shared/reference/nesc/Atmos_NN_*/Atmos_NN_sim_05.csv`, copied from nasa/simupy-flight (see
//! `tests/data/nesc/README.md`). These are NASA's results, not ours.
//!
//! Mapping from our planar state on the equator (shared/reference/nesc/README.md, "Mapping to a
//! planar inertial-polar state"; docs/physics.md §2 for a general plane):
//!   altitude = r - R_surface (r - a for WGS-84 at the equator, r - r2 for the sphere of cases 4/5),
//!   down  = -Vr,
//!   east  = Vv - omega r cos(i)   (the in-plane speed of the rotating atmosphere; cos i = 1 here),
//!   north = 0                     (the flight stays in the equatorial plane).
//!
//! Tolerances: 1 ft in altitude and 0.05 ft/s in each earth-relative velocity component, at every
//! whole second. NASA's sims 4, 5 and 6 agree with each other to about 0.01 ft and a few
//! thousandths of a ft/s (shared README), so the reference itself is good to far better than this.
//! Our integration error is smaller still: RK4 at 0.01 s on a 30 s drop whose accelerations change
//! on a time scale of seconds has a global error of order (0.01 s)^4 relative. The bands leave room
//! for modelling details of the size of the spread between NASA tools (e.g. the reference area
//! 0.1963495 ft^2 vs pi/16 ft^2, 2e-7 relative in drag), yet they fail on any real modelling error.
//! Checked by editing the problem files once (then restoring them), errors at t = 30 s:
//! wind from the east instead of the west in case 7: -5.7 ft/s east; the case 8 shear reversed:
//! -6.5 ft/s east and -6.2 ft; J2 dropped in case 6: +21 ft, -1.2 ft/s down; a = 6378137 m instead of
//! r2 in case 4: +29 ft, -1.7 ft/s down; no rotation in case 5: -45 ft, -1.8 ft/s east.

use std::path::{Path, PathBuf};

const FT: f64 = 0.3048; // m per ft, exact
const ALTITUDE_TOL_FT: f64 = 1.0;
const VELOCITY_TOL_FT_S: f64 = 0.05;

/// One row of the trimmed sim 5 reference: t, altitude, earth-relative velocity north/east/down.
struct Reference {
    t: f64,
    altitude_ft: f64,
    v_ned_ft_s: [f64; 3],
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn reference(case: &str) -> Vec<Reference> {
    let path = root().join(format!("tests/data/nesc/atmos_{case}_sim05.csv"));
    let mut reader =
        csv::Reader::from_path(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{}: no column {name}", path.display()))
    };
    let (it, ih, ix, iy, iz) = (
        col("time"),
        col("altitudeMsl_ft"),
        col("feVelocity_ft_s_X"),
        col("feVelocity_ft_s_Y"),
        col("feVelocity_ft_s_Z"),
    );
    let rows: Vec<Reference> = reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            let v = |i: usize| -> f64 { r[i].parse().unwrap() };
            Reference {
                t: v(it),
                altitude_ft: v(ih),
                v_ned_ft_s: [v(ix), v(iy), v(iz)],
            }
        })
        .collect();
    assert_eq!(
        rows.len(),
        31,
        "{}: expected the whole seconds 0..30",
        path.display()
    );
    rows
}

/// Fly `problems/nesc/atmos_NN.toml` and compare with sim 5 at every whole second.
fn check(case: &str) {
    let file = root().join(format!("problems/nesc/atmos_{case}.toml"));
    let problem = ascent::problem::load(Path::new(&file)).unwrap_or_else(|e| panic!("{e}"));
    let mission = &problem.mission;
    let flight = ascent::mission::fly(mission);
    let omega = mission.env.earth.rotation_rad_s;
    let cos_i = mission.env.plane.cos_inclination();

    let (mut worst_h, mut worst_v) = ((0.0f64, 0.0), (0.0f64, 0.0, ""));
    let mut failures = Vec::new();
    for want in reference(case) {
        let rec = flight
            .records
            .iter()
            .find(|rec| (rec.point.t - want.t).abs() < 1e-6)
            .unwrap_or_else(|| {
                panic!(
                    "case {case}: no record at t = {} s (status {:?}: {})",
                    want.t, flight.status, flight.reason
                )
            });
        let p = &rec.point.clone();
        let altitude_ft = p.f.altitude_m / FT;
        let down = -p.x.vr_m_s / FT;
        let east = (p.x.vv_m_s - omega * p.x.r_m * cos_i) / FT;
        let north = 0.0;
        let dh = altitude_ft - want.altitude_ft;
        if dh.abs() > worst_h.0.abs() {
            worst_h = (dh, want.t);
        }
        if dh.abs() > ALTITUDE_TOL_FT {
            failures.push(format!(
                "t = {} s: altitude {altitude_ft:.4} ft vs {:.4} ft (diff {dh:+.4})",
                want.t, want.altitude_ft
            ));
        }
        for (name, got, exp) in [
            ("north", north, want.v_ned_ft_s[0]),
            ("east", east, want.v_ned_ft_s[1]),
            ("down", down, want.v_ned_ft_s[2]),
        ] {
            let d = got - exp;
            if d.abs() > worst_v.0.abs() {
                worst_v = (d, want.t, name);
            }
            if d.abs() > VELOCITY_TOL_FT_S {
                failures.push(format!(
                    "t = {} s: {name} velocity {got:.5} ft/s vs {exp:.5} ft/s (diff {d:+.5})",
                    want.t
                ));
            }
        }
    }
    eprintln!(
        "NESC case {case}: worst altitude error {:+.3e} ft at t = {} s; worst velocity error {:+.3e} ft/s ({}) at t = {} s",
        worst_h.0, worst_h.1, worst_v.0, worst_v.2, worst_v.1
    );
    assert!(
        failures.is_empty(),
        "NESC case {case} vs sim 5:\n{}",
        failures.join("\n")
    );
}

#[test]
fn case_01_dragless_sphere_wgs84_rotating_j2() {
    check("01");
}

#[test]
fn case_04_sphere_round_nonrotating_earth() {
    check("04");
}

#[test]
fn case_05_sphere_round_rotating_earth() {
    check("05");
}

#[test]
fn case_06_sphere_wgs84_rotating_j2_still_air() {
    check("06");
}

#[test]
fn case_07_sphere_steady_wind_from_west() {
    check("07");
}

#[test]
fn case_08_sphere_linear_wind_shear() {
    check("08");
}
