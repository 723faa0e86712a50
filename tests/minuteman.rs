//! Seed 004's Minuteman III first stage (problems/minuteman3_stage1.toml) against the thesis
//! (shared/seeds/004_3e75dc8f8b8fc710.txt; docs/vehicle-data.md sec. 2).
//!
//! Expected numbers come from the thesis: Table 6.1 (lines 779-790), the Appendix C printout
//! (lines 1726-1779) and its inputs (Appendix B, line 1720), or from the file's own masses.
//! `misspin` is the thesis's 6-DOF program transcribed (examples/minuteman_kick/misspin.rs; it
//! shares no code with ascent). The first two tests show that it reproduces the thesis's printed
//! numbers, and that it does so only with the atmosphere the thesis's code computes, not the one
//! its text describes. The thesis states no error figure for its atmosphere or its model.

#[path = "../examples/minuteman_kick/misspin.rs"]
mod misspin;

use ascent::atmosphere::us1976;
use ascent::interp::{Interp, Table1};
use ascent::mission::{fly, Flight, Status};
use ascent::problem::{load, parse, Problem};
use ascent::steering::Steering;
use misspin::{Air, Case};
use std::path::{Path, PathBuf};

const FT: f64 = 0.3048;
const SLUG: f64 = 14.5939029;

/// Table 6.1 (lines 782-788), one column each: X, Y, Z (ft), u, v, w, |V_cm| (ft/s).
const NO_SPIN: [f64; 7] = [131_680.0, 0.0, -80_106.0, 5_086.0, 0.0, -3_723.0, 6_303.0];
const SPIN: [f64; 7] = [
    134_650.0, 10_418.0, -72_713.0, 5_246.0, 487.0, -3_394.0, 6_267.0,
];
const SPIN_16_5: [f64; 7] = [
    131_760.0, 11_072.0, -78_954.0, 5_092.0, 516.0, -3_673.0, 6_300.0,
];
const ROWS: [&str; 7] = ["X", "Y", "Z", "u", "v", "w", "|V|"];

fn path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minuteman3_stage1.toml")
}

fn problem() -> Problem {
    load(&path()).unwrap_or_else(|e| panic!("{e}"))
}

fn with_speed([x, y, z, u, v, w]: [f64; 6]) -> [f64; 7] {
    [x, y, z, u, v, w, (u * u + v * v + w * w).sqrt()]
}

/// Burnout in the thesis's launch axes (ft, ft/s): X along the launch vertical from the start
/// radius, Z downrange (negative), u and w along them; Y = v = 0 in the plane.
fn burnout_ft(flight: &Flight, r0_m: f64) -> [f64; 7] {
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let x = &flight.last().unwrap().point.x;
    let (s, c) = x.nu_rad.sin_cos();
    with_speed([
        (x.r_m * c - r0_m) / FT,
        0.0,
        -x.r_m * s / FT,
        (x.vr_m_s * c - x.vv_m_s * s) / FT,
        0.0,
        -(x.vr_m_s * s + x.vv_m_s * c) / FT,
    ])
}

/// Prints `got` against `want` and returns the largest relative difference over the rows `want`
/// does not give as 0.
fn compare(label: &str, got: &[f64; 7], want: &[f64; 7]) -> f64 {
    let rows: Vec<usize> = (0..7).filter(|&i| want[i] != 0.0).collect();
    let rel = |i: usize| (got[i] - want[i]) / want[i].abs();
    let cells: Vec<String> = rows
        .iter()
        .map(|&i| format!("{} {:.1} ({:+.3} %)", ROWS[i], got[i], 100.0 * rel(i)))
        .collect();
    eprintln!("{label}: {}", cells.join(", "));
    rows.iter().map(|&i| rel(i).abs()).fold(0.0, f64::max)
}

/// The cubic alpha table a phase of the shipped file flies, and the phase's start time (s).
fn alpha_table(p: &Problem, phase: &str) -> (f64, Table1) {
    let i = p.mission.phases.iter().position(|ph| ph.name == phase);
    let ph = &p.mission.phases[i.unwrap_or_else(|| panic!("no phase {phase}"))];
    let Some(Steering::AlphaTable {
        table,
        interp: Interp::MonotoneCubic,
    }) = &ph.steering
    else {
        panic!("phase {phase} should fly a cubic alpha table");
    };
    let t0 = match phase {
        "kick" => 0.0,
        _ => 10.0, // `start = { time_s = 10.0 }`
    };
    (t0, table.clone())
}

#[test]
fn masses_and_burnout_time() {
    let p = problem();
    let m = &p.mission;
    // Table 4.1 / input file (line 1720): tmass 2362.1558 slug, maspro 1424.4421 slug; the file
    // writes the masses to 1e-6 kg.
    let liftoff = 2362.1558 * SLUG;
    let propellant = 1424.4421 * SLUG;
    assert!((m.vehicle.initial_mass() - liftoff).abs() < 1e-3);
    assert!((m.initial_state.mass_kg - liftoff).abs() < 1e-3);
    // Input X0 = 2.0925722570e7 ft (line 1720).
    assert!((m.initial_state.r_m - misspin::X0_FT * FT).abs() < 1e-3);
    let flight = fly(m);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    // Burn time 61 s (`burnt`): the derived Isp makes propellant / mdot 61 s; the burnout is an
    // event located to 1e-9 s, and the Isp is written to 16 digits.
    let t_bo = flight
        .events
        .iter()
        .find(|e| e.name == "burnout stage1")
        .unwrap()
        .time_s;
    assert!((t_bo - 61.0).abs() < 1e-6, "burnout at {t_bo} s");
    // Burnout mass = tmass - maspro (code line 1432), to the file's rounding.
    let last = flight.last().unwrap().point.x.mass_kg;
    assert!((last - (liftoff - propellant)).abs() < 1e-3, "{last}");
}

/// The transcription against Appendix C (the spin case of Appendix B). RK4 replaces Hamming's
/// predictor-corrector at the same 0.004 s step; both are fourth order, and the tolerances
/// (1e-5 rad, 0.01 %) are 5 to 10 times what they make the two differ. The atmosphere the
/// thesis's text describes moves the burnout 2 to 6 %: the printed state is the coded one's.
#[test]
fn misspin_reproduces_appendix_c() {
    let run = misspin::fly(&Case::appendix_b(Air::AsCoded));
    // Appendix C (line 1746): alfa and flpa (rad) every 0.25 s to 2 s.
    let printed = [
        (0.1183984109802, 0.1135910610128),
        (0.1349027162445e-1, 0.1576384415400),
        (0.6806496272313e-1, 0.1633206205755),
        (0.1080837271381, 0.1492277787722),
        (0.1119415232809, 0.1282593230884),
        (0.8545213815704e-1, 0.1105389365479),
        (0.4292624643032e-1, 0.1021869574191),
        (0.1116573412999e-2, 0.1040975924051),
    ];
    for (k, (alfa, flpa)) in printed.iter().enumerate() {
        let s = run.samples[(k + 1) * misspin::STEPS_PER_PRINT];
        assert!((s.t_s - 0.25 * (k + 1) as f64).abs() < 1e-9);
        assert!(
            (s.alfa_rad - alfa).abs() < 1e-5,
            "t {}: alfa {}",
            s.t_s,
            s.alfa_rad
        );
        assert!(
            (s.flpa_rad - flpa).abs() < 1e-5,
            "t {}: flpa {}",
            s.t_s,
            s.flpa_rad
        );
    }
    // Appendix C final state (line 1779): X - X0, Y, Z, u, v, w.
    let printed = with_speed([
        0.2106036754946e8 - misspin::X0_FT,
        0.1041772883904e5,
        -0.7271338505948e5,
        0.5246253808848e4,
        0.4870780460679e3,
        -0.3393730020379e4,
    ]);
    let coded = with_speed(run.table_6_1_rows());
    assert!(compare("Appendix C, air as coded", &coded, &printed) < 1e-4);
    let described = with_speed(misspin::fly(&Case::appendix_b(Air::AsDescribed)).table_6_1_rows());
    let off = compare("Appendix C, air as described", &described, &printed);
    assert!(
        off > 0.02,
        "the described air should not reproduce Appendix C"
    );
}

/// The transcription against the three columns of Table 6.1. Tolerance: the table's rounding
/// (X to 10 ft: its 134,650 is Appendix C's 134,645.5 ft; the rest to 1 ft or ft/s), plus the
/// 0.01 % of the integrator. The no-spin column's initial rates are not printed; zero is taken
/// (q0 = 0.01 rad/s, the spin case's, would move X by 1,100 ft).
#[test]
fn misspin_reproduces_table_6_1() {
    let no_spin = misspin::fly(&Case::no_spin(Air::AsCoded));
    let spin = misspin::fly(&Case::appendix_b(Air::AsCoded));
    let spin_16_5 = misspin::fly(&Case {
        kick_deg: 16.5,
        ..Case::appendix_b(Air::AsCoded)
    });
    for (label, run, want) in [
        ("15 deg, no spin", &no_spin, NO_SPIN),
        ("15 deg, spin", &spin, SPIN),
        ("16.5 deg, spin", &spin_16_5, SPIN_16_5),
    ] {
        let got = with_speed(run.table_6_1_rows());
        compare(label, &got, &want);
        for i in 0..7 {
            let rounding = if i == 0 { 5.0 } else { 0.5 };
            let tol = rounding + 1e-4 * want[i].abs();
            assert!(
                (got[i] - want[i]).abs() <= tol,
                "{label}: {} {} against {}",
                ROWS[i],
                got[i],
                want[i]
            );
        }
    }
}

/// The file's two alpha tables are the thesis's steering: the thrust's angle above the velocity
/// in its program, no spin, in its atmosphere as described (the one the file flies). Knot values
/// to their 4 decimals (5e-5 deg) plus the linear reading between the program's steps (1e-5 deg).
/// The cubic between knots: its mean over the first 3 s within 0.001 deg (a 0.01 deg bias there
/// moves the burnout Z by 0.4 %), its largest departure within 0.05 deg.
#[test]
fn file_steering_is_the_thesis_controller() {
    let p = problem();
    let run = misspin::fly(&Case::no_spin(Air::AsDescribed));
    for phase in ["kick", "gravity_turn"] {
        let (t0, table) = alpha_table(&p, phase);
        for (t, a) in table.x().iter().zip(table.y()) {
            let want = run.thrust_alpha_deg(t0 + t);
            assert!(
                (a.to_degrees() - want).abs() < 6e-5,
                "{phase} at {t} s: {} deg, the thesis {want} deg",
                a.to_degrees()
            );
        }
        let t_end = t0 + table.x().last().unwrap();
        let (mut worst, mut sum, mut n): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for s in run.samples.iter().filter(|s| s.t_s >= t0 && s.t_s <= t_end) {
            let e = table.monotone_cubic(s.t_s - t0).to_degrees() - s.thrust_alpha_deg;
            worst = worst.max(e.abs());
            if s.t_s <= 3.0 {
                sum += e;
                n += 1.0;
            }
        }
        eprintln!(
            "{phase}: cubic within {worst:.1e} deg, mean to 3 s {:.1e} deg",
            sum / n.max(1.0)
        );
        assert!(worst < 0.05, "{phase}: {worst} deg");
        if n > 0.0 {
            assert!((sum / n).abs() < 1e-3, "mean {} deg", sum / n);
        }
    }
}

/// Cd on A_f is Eq. 45's area law: (0.3 + 0.1 alpha)(cos alpha + A_s/A_f sin alpha), A_s by
/// Eq. 47 with the input lengths and radii (line 1720). Within 0.1 % to 30 deg, 0.5 % above,
/// as the file says; the flight stays below 30 deg.
#[test]
fn cd_table_is_eq_45() {
    let p = problem();
    let aero = &p.mission.aero[0];
    let (r1, r) = (2.75, 2.15);
    let a_f = std::f64::consts::PI * r1 * r1;
    let a_s = std::f64::consts::PI * (2.0 * (r1 * 25.3 + r * (13.1 + 7.1 + 14.4)) + r1 * r1);
    assert!((aero.reference_area_m2 - a_f * FT * FT).abs() < 1e-4);
    for i in 0..=180 {
        let alpha = (0.5 * i as f64).to_radians();
        let eq45 = (0.3 + 0.1 * alpha) * (alpha.cos() + a_s / a_f * alpha.sin());
        let cd = aero.forces(1.0, 0.5, alpha, 1.0, &Default::default()).0 / aero.reference_area_m2;
        let tol = if i <= 60 { 1e-3 } else { 5e-3 };
        assert!(
            (cd / eq45 - 1.0).abs() < tol,
            "alpha {} deg",
            0.5 * i as f64
        );
    }
    let flight = fly(&p.mission);
    assert!(flight.peaks.max_alpha_deg < 30.0);
}

/// The atmosphere the thesis's code flew, as a table: density from `misspin::Atmos` (back to
/// kg/m^3 by the code's own 515.4), 2 m apart (its log is quadratic in the altitude: log-linear
/// reading within 0.2 %), zero from 300 m; temperature that of its first level.
fn thesis_air_table() -> String {
    let mut atmos = misspin::Atmos::new(Air::AsCoded);
    atmos.density(0.0); // the first call, the only one that converts ft to km
    let (mut h, mut rho, mut p, mut t) = (vec![], vec![], vec![], vec![]);
    for i in 0..=200 {
        let z_m = 2.0 * i as f64;
        let d = atmos.density((z_m / FT) as f32) as f64 * 515.4;
        h.push(format!("{z_m:.1}"));
        rho.push(format!("{d:e}"));
        p.push(format!("{:e}", d * 287.0 * 288.1));
        t.push("288.1".to_string());
    }
    assert_eq!(rho.last().unwrap(), "0e0", "the coded air ends below 400 m");
    format!(
        "model = \"table\"\naltitude_m = [{}]\ndensity_kg_m3 = [{}]\npressure_pa = [{}]\ntemperature_k = [{}]",
        h.join(", "),
        rho.join(", "),
        p.join(", "),
        t.join(", ")
    )
}

/// The file's steering replaced by the thesis's steering in another air, at the same knots.
fn steer_as(p: &mut Problem, run: &misspin::Run) {
    for phase in ["kick", "gravity_turn"] {
        let (t0, table) = alpha_table(p, phase);
        let alpha: Vec<f64> = table
            .x()
            .iter()
            .map(|t| run.thrust_alpha_deg(t0 + t).to_radians())
            .collect();
        let i = p.mission.phases.iter().position(|ph| ph.name == phase);
        p.mission.phases[i.unwrap()].steering = Some(Steering::AlphaTable {
            table: Table1::new(table.x().to_vec(), alpha).unwrap(),
            interp: Interp::MonotoneCubic,
        });
    }
}

/// The file flown as the thesis flew: its coded air, and its steering in that air. Against
/// Table 6.1, no spin, all five numbers within 0.07 %: the table's rounding (0.013 % on w), the
/// transcription's own distance from the column (18 ft, 0.014 % on X, previous test) and the
/// steering's 0.001 deg mean (0.04 % on Z).
#[test]
fn file_in_the_thesis_air_matches_table_6_1() {
    let text = std::fs::read_to_string(path()).unwrap();
    assert!(text.contains("model = \"us1976\""));
    let text = text.replacen("model = \"us1976\"", &thesis_air_table(), 1);
    let mut thesis =
        parse(&text, "minuteman3_stage1 (thesis air)").unwrap_or_else(|e| panic!("{e}"));
    steer_as(&mut thesis, &misspin::fly(&Case::no_spin(Air::AsCoded)));
    let got = burnout_ft(&fly(&thesis.mission), thesis.mission.initial_state.r_m);
    assert!(compare("file, thesis's coded air", &got, &NO_SPIN) < 7e-4);
}

/// The shipped file (U.S. 1976 air) against Table 6.1 moved by the thesis's atmosphere error:
/// Table 6.1 plus what the thesis's own program changes when its atmosphere is the one its text
/// describes instead of the coded one. Tolerance 0.25 %: the 0.07 % above, plus U.S. 1976
/// against the thesis's table (density within 2.5 % to 45 km, checked here) times the 6.3 %
/// the air moves the burnout (0.16 %). Against Table 6.1 itself the file is 4.8 % slower: drag
/// can only cost speed.
#[test]
fn file_matches_table_6_1_moved_by_the_thesis_air() {
    let mut described = misspin::Atmos::new(Air::AsDescribed);
    for i in 0..=45 {
        let z_m = 1000.0 * i as f64;
        let d = described.density((z_m / FT) as f32) as f64 * 515.4;
        let us = us1976(z_m).density_kg_m3;
        assert!((d / us - 1.0).abs() < 0.025, "{z_m} m: {d} against {us}");
    }
    let p = problem();
    let got = burnout_ft(&fly(&p.mission), p.mission.initial_state.r_m);
    let coded = with_speed(misspin::fly(&Case::no_spin(Air::AsCoded)).table_6_1_rows());
    let as_described = with_speed(misspin::fly(&Case::no_spin(Air::AsDescribed)).table_6_1_rows());
    // Y = v = 0 in the plane.
    let moved: [f64; 7] = std::array::from_fn(|i| match NO_SPIN[i] {
        0.0 => 0.0,
        t => t + as_described[i] - coded[i],
    });
    let shift = compare("Table 6.1 moved", &moved, &NO_SPIN);
    assert!(shift < 0.065, "the air moves the burnout by {shift}");
    compare("file vs Table 6.1", &got, &NO_SPIN);
    assert!(compare("file vs Table 6.1 moved", &got, &moved) < 2.5e-3);
    assert!(got[6] < NO_SPIN[6], "|V| {} ft/s", got[6]);
}
