//! The shipped example problems other than the NESC cases: Minuteman III first stage (seed 004),
//! rail-launched sounding rocket (seeds 000/001), Minotaur-V-like MTO ascent (seed 000).
//!
//! Expected numbers come from the seeds (source documents, docs/physics.md §8), from closed-form
//! solutions computed here, or from the problem files' own masses (bookkeeping identities); none
//! comes from a run of our code.

use ascent::atmosphere::us1976;
use ascent::mission::{fly, Flight, Status};
use ascent::problem::{load, parse, Problem};
use std::path::Path;

const FT: f64 = 0.3048;
const SLUG: f64 = 14.5939029;
const G0: f64 = 9.80665;

fn problem(name: &str) -> Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn source(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

/// Replace `from` by `to` in a problem text, insisting that `from` is there.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(
        text.contains(from),
        "variant edit: `{from}` not found in the problem text"
    );
    text.replacen(from, to, 1)
}

fn event_time(flight: &Flight, name: &str) -> f64 {
    flight
        .events
        .iter()
        .find(|e| e.name == name)
        .unwrap_or_else(|| panic!("no event '{name}' in {:?}", flight.events))
        .time_s
}

fn relative(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

// ---------------------------------------------------------------------------------------------
// Minuteman III first stage (seed 004)
// ---------------------------------------------------------------------------------------------

/// Table 6.1 burnout state in the launch-centred inertial axes of seed 004: X along the launch
/// vertical minus the launch radius, Z downrange (negative), u, w the velocity along them.
fn launch_axes(x: &ascent::dynamics::State, r0: f64) -> (f64, f64, f64, f64) {
    let (s, c) = x.nu_rad.sin_cos();
    (
        x.r_m * c - r0,
        -x.r_m * s,
        x.vr_m_s * c - x.vv_m_s * s,
        -(x.vr_m_s * s + x.vv_m_s * c),
    )
}

#[test]
fn minuteman_masses_and_burnout_time() {
    let p = problem("minuteman3_stage1.toml");
    let m = &p.mission;
    // Seed 004 Table 4.1 / input file (line 1720): tmass 2362.1558 slug, maspro 1424.4421 slug.
    // The file's masses are rounded to 1e-6 kg.
    let liftoff = 2362.1558 * SLUG;
    let propellant = 1424.4421 * SLUG;
    assert!(
        (m.vehicle.initial_mass() - liftoff).abs() < 1e-3,
        "{}",
        m.vehicle.initial_mass()
    );
    assert!((m.initial_state.mass_kg - liftoff).abs() < 1e-3);
    let flight = fly(m);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    // Burn time 61 s (seed 004 `burnt`): the derived Isp makes propellant / mdot exactly 61 s;
    // the burnout is a time event, located to the integrator's event tolerance (1e-9 s), and the
    // Isp is written to 16 digits.
    let t_bo = event_time(&flight, "burnout stage1");
    assert!((t_bo - 61.0).abs() < 1e-6, "burnout at {t_bo} s");
    // Burnout mass = liftoff - propellant (seed 004 code line 1432: mass = tmass - maspro),
    // 937.7137 slug; exact bookkeeping up to the file's 1e-6 kg rounding.
    let last = flight.last().unwrap().point;
    assert!(
        (last.x.mass_kg - (liftoff - propellant)).abs() < 1e-3,
        "burnout mass {}",
        last.x.mass_kg
    );
    assert!(
        (last.x.mass_kg - (m.vehicle.initial_mass() - m.vehicle.stages[0].propellant_mass_kg))
            .abs()
            < 1e-6
    );
}

/// Burnout against seed 004 Table 6.1, column "15 deg, no spin" (lines 781-788):
/// X 131,680 ft, Z -80,106 ft, |V_cm| 6,303 ft/s.
///
/// What we get, and why it differs (it cannot match closely):
/// * the thesis flies a 6-DOF, controller-damped vehicle; a point mass cannot. The file takes the
///   velocity tilt at the end of the thesis's kick transient (5.96 deg, Appendix C, spin case);
///   the no-spin transient is not printed.
/// * the thesis's atmosphere routine reads the density at ~3.28 times the true altitude after its
///   first call (docs/physics.md §8; docs/vehicle-data.md 2.4), i.e. it flew almost without drag above a few km.
///   With the U.S. 1976 atmosphere the vehicle reaches q ~ 170 kPa at 40 s and D ~ 110 kN, about
///   12 % of the thrust, which costs a few percent of the burnout speed. The same flight in vacuum
///   (an upper bound on what any atmosphere allows) is about 1 % below 6,303 ft/s, and the
///   thesis's thin-air flight lies between the two.
///
/// Observed when this test was written: X -1.8 %, |V| -5.4 %, Z -17 %.
/// Tolerances: altitude 5 % (the brief's figure; the kick transient changes it by ~1 % per
/// 0.5 deg of tilt); speed 7 %, since the drag loss the thesis did not have is itself ~5 % of
/// the burnout speed (and the speed must be BELOW the table's: denser air can only cost speed);
/// downrange 25 %, as the downrange changes ~8 % per 0.5 deg of kick tilt and the no-spin tilt
/// is probably ~10 % (0.6 deg) larger than the spin case's (seed 004: the 16.5 deg spin case
/// matches the 15 deg no-spin one).
#[test]
fn minuteman_burnout_vs_table_6_1() {
    let p = problem("minuteman3_stage1.toml");
    let r0 = p.mission.initial_state.r_m;
    // Seed 004 input X0 = 2.0925722570e7 ft (line 1720).
    assert!((r0 - 2.0925722570e7 * FT).abs() < 1e-3);
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let (x, z, u, w) = launch_axes(&flight.last().unwrap().point.x, r0);
    let v = u.hypot(w);
    let (x_ref, z_ref, v_ref) = (131_680.0 * FT, -80_106.0 * FT, 6_303.0 * FT);
    eprintln!(
        "Minuteman burnout: X {:.0} ft ({:+.1} %), Z {:.0} ft ({:+.1} %), |V| {:.0} ft/s ({:+.1} %)",
        x / FT,
        100.0 * (x - x_ref) / x_ref,
        z / FT,
        100.0 * (z.abs() - z_ref.abs()) / z_ref.abs(),
        v / FT,
        100.0 * (v - v_ref) / v_ref
    );
    assert!(relative(x, x_ref) < 0.05, "X {} ft", x / FT);
    assert!(relative(v, v_ref) < 0.07, "|V| {} ft/s", v / FT);
    assert!(
        v < v_ref,
        "a denser atmosphere than the thesis's must cost speed: {} ft/s",
        v / FT
    );
    assert!(z < 0.0 && relative(z, z_ref) < 0.25, "Z {} ft", z / FT);
}

/// The same flight with the thesis's atmosphere bug reproduced (density taken at 3.281 times the
/// altitude, seed 004 lines 1511-1520 and 1584) removes most of the drag difference, so the
/// burnout speed should come within the kick approximation's effect of Table 6.1's 6,303 ft/s.
/// The kick moves |V| by < 0.5 % per 0.5 deg of tilt (gravity loss), so 2.5 % is allowed.
/// Observed when this test was written: |V| 6,213 ft/s (-1.4 %), X 135,253 ft (+2.7 %), against
/// -5.4 % and -1.8 % with the correct atmosphere: the bug accounts for most of the speed gap.
#[test]
fn minuteman_with_the_thesis_atmosphere_bug() {
    let text = source("minuteman3_stage1.toml");
    let (mut h, mut rho, mut p, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..=240 {
        let z = 250.0 * i as f64; // 0 to 60 km, burnout is near 40 km
        let air = us1976(3.281 * z); // seed 004: altitude in ft read against a table in m
        h.push(format!("{z:.1}"));
        rho.push(format!("{:e}", air.density_kg_m3));
        p.push(format!("{:e}", air.pressure_pa));
        t.push(format!("{:e}", air.temperature_k));
    }
    let table = format!(
        "model = \"table\"\naltitude_m = [{}]\ndensity_kg_m3 = [{}]\npressure_pa = [{}]\ntemperature_k = [{}]",
        h.join(", "),
        rho.join(", "),
        p.join(", "),
        t.join(", ")
    );
    let text = edit(&text, "model = \"us1976\"", &table);
    let variant =
        parse(&text, "minuteman3_stage1 (thesis atmosphere)").unwrap_or_else(|e| panic!("{e}"));
    let flight = fly(&variant.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let (x, _, u, w) = launch_axes(
        &flight.last().unwrap().point.x,
        variant.mission.initial_state.r_m,
    );
    let v = u.hypot(w);
    eprintln!(
        "with the thesis's density bug: X {:.0} ft, |V| {:.0} ft/s",
        x / FT,
        v / FT
    );
    assert!(relative(v, 6_303.0 * FT) < 0.025, "|V| {} ft/s", v / FT);
    assert!(relative(x, 131_680.0 * FT) < 0.05, "X {} ft", x / FT);
}

// ---------------------------------------------------------------------------------------------
// Sounding rocket on a rail (seeds 000/001)
// ---------------------------------------------------------------------------------------------

/// The vehicle numbers of the shipped file, read from the loaded problem (the test's inputs).
struct Rocket {
    m0: f64,
    mdot: f64,
    ve: f64,
    prop: f64,
    length: f64,
    elev: f64,
    cf: f64,
}

fn rocket(p: &Problem) -> Rocket {
    let m = &p.mission;
    let stage = &m.vehicle.stages[0];
    let cfg = &p.config.vehicle.stages[0];
    let thrust = cfg.thrust_vac_n.unwrap();
    let isp = cfg.isp_vac_s.unwrap();
    let rail = m.rail.unwrap();
    Rocket {
        m0: m.vehicle.initial_mass(),
        mdot: thrust / (G0 * isp),
        ve: G0 * isp,
        prop: stage.propellant_mass_kg,
        length: rail.length_m,
        elev: rail.elevation_rad,
        cf: rail.friction_coefficient,
    }
}

/// Closed-form rail ride (seed 001 rail equation, no drag, constant thrust, constant g):
/// V(t) = -ve ln(1 - k t) - g (sin e + Cf cos e) t,  k = mdot/m0,
/// s(t) = (ve/k) [(1 - k t) ln(1 - k t) + k t] - g (sin e + Cf cos e) t^2 / 2.
/// Returns (exit time, exit speed) with s(t) = L solved by Newton's method (ds/dt = V).
fn rail_exit(r: &Rocket, g: f64) -> (f64, f64) {
    let k = r.mdot / r.m0;
    let a_g = g * (r.elev.sin() + r.cf * r.elev.cos());
    let v = |t: f64| -r.ve * (1.0 - k * t).ln() - a_g * t;
    let s = |t: f64| r.ve / k * ((1.0 - k * t) * (1.0 - k * t).ln() + k * t) - 0.5 * a_g * t * t;
    let mut t = (2.0 * r.length * r.m0 / (r.mdot * r.ve)).sqrt();
    for _ in 0..50 {
        t -= (s(t) - r.length) / v(t);
    }
    assert!((s(t) - r.length).abs() < 1e-9);
    (t, v(t))
}

/// Vacuum, flat-earth variant of the shipped file (constant g), with the powered flight after the
/// rail held at the rail's elevation so that it too has a closed form.
fn flat_vacuum_variant() -> Problem {
    let text = source("sounding_rocket_rail.toml");
    let text = edit(&text, "model = \"us1976\"", "model = \"vacuum\"");
    let earth_start = text.find("[earth]").unwrap();
    let earth_end = text.find("[atmosphere]").unwrap();
    let text = format!(
        "{}[earth]\nmodel = \"flat\"\nradius_m = 6378136.49\ngravity_m_s2 = 9.80665\n\n{}",
        &text[..earth_start],
        &text[earth_end..]
    );
    let text = edit(
        &text,
        "steering = { law = \"gravity_turn\" }",
        "steering = { law = \"pitch_table\", time_s = [0.0, 10.0], pitch_deg = [85.0, 85.0] }",
    );
    parse(&text, "sounding_rocket_rail (flat, vacuum)").unwrap_or_else(|e| panic!("{e}"))
}

/// (a) Rail exit against the closed form. DOPRI 1e-10 and a 1e-9 s event tolerance resolve the
/// exit speed to ~1e-8 relative; 1e-6 is allowed.
#[test]
fn rail_exit_speed_matches_closed_form() {
    let p = flat_vacuum_variant();
    let r = rocket(&p);
    let (t_exit, v_exit) = rail_exit(&r, 9.80665);
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let t = event_time(&flight, "rail_exit");
    let rec = flight.records.iter().find(|rec| rec.point.t == t).unwrap();
    let v = rec.point.x.vr_m_s.hypot(rec.point.x.vv_m_s);
    eprintln!(
        "rail exit: t {t:.6} s (closed form {t_exit:.6}), V {v:.6} m/s (closed form {v_exit:.6})"
    );
    assert!((t - t_exit).abs() < 1e-6, "exit time {t} vs {t_exit}");
    assert!(relative(v, v_exit) < 1e-6, "exit speed {v} vs {v_exit}");
    // The velocity leaves along the rail (seed 001 exit state, corrected as in docs/physics.md §3).
    assert!((rec.point.x.vr_m_s.atan2(rec.point.x.vv_m_s) - r.elev).abs() < 1e-12);
}

/// (b) Powered flight along the rail direction, then the projectile, in vacuum over a flat
/// earth: everything in closed form. After the rail (time t_e, speed V_e, mass m_e) the thrust
/// stays along u = (cos e, sin e):
///   v(t) = [V_e + ve ln(m_e/m(t))] u - g tau z,
///   p(t) = p_e + [V_e tau + (m_e/mdot) ve ((1 - k' tau) ln(1 - k' tau) + k' tau)] u - g tau^2/2 z,
/// k' = mdot/m_e, tau = t - t_e, p_e = L u. After burnout the projectile: apogee
/// z_b + vz_b^2 / (2g), impact (back at the site altitude) after (vz_b + sqrt(vz_b^2 + 2 g z_b))/g,
/// range x_b + vx_b T. Tolerances: 1e-6 relative (integrator tolerance 1e-10, events 1e-9 s).
#[test]
fn flat_vacuum_flight_matches_projectile() {
    let p = flat_vacuum_variant();
    let r = rocket(&p);
    let g = 9.80665;
    let (t_e, v_e) = rail_exit(&r, g);
    let m_e = r.m0 - r.mdot * t_e;
    let t_b = r.prop / r.mdot;
    let tau = t_b - t_e;
    let kp = r.mdot / m_e;
    let (c, s) = (r.elev.cos(), r.elev.sin());
    let along_v = v_e + r.ve * (m_e / (m_e - r.mdot * tau)).ln();
    let along_p =
        r.length + v_e * tau + r.ve / kp * ((1.0 - kp * tau) * (1.0 - kp * tau).ln() + kp * tau);
    let (vx_b, vz_b) = (along_v * c, along_v * s - g * tau);
    let (x_b, z_b) = (along_p * c, along_p * s - 0.5 * g * tau * tau);
    let apogee = z_b + vz_b * vz_b / (2.0 * g);
    let t_fall = (vz_b + (vz_b * vz_b + 2.0 * g * z_b).sqrt()) / g;
    let range = x_b + vx_b * t_fall;

    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let names: Vec<&str> = flight.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "boost",
            "rail_exit",
            "burnout cajun",
            "coast",
            "apogee",
            "impact"
        ]
    );
    let site = 1210.0;
    let radius = 6378136.49;
    let at = |name: &str| {
        let t = event_time(&flight, name);
        flight
            .records
            .iter()
            .find(|rec| rec.point.t == t)
            .unwrap()
            .point
    };
    let bo = at("burnout cajun");
    assert!((bo.t - t_b).abs() < 1e-6);
    assert!(
        relative(bo.f.altitude_m - site, z_b) < 1e-6,
        "burnout height {} vs {z_b}",
        bo.f.altitude_m - site
    );
    assert!(relative(bo.x.vr_m_s, vz_b) < 1e-6 && relative(bo.x.vv_m_s, vx_b) < 1e-6);
    let top = at("apogee");
    eprintln!(
        "flat vacuum: apogee {:.3} m above the site (analytic {apogee:.3}), range {:.3} m (analytic {range:.3})",
        top.f.altitude_m - site,
        flight.last().unwrap().point.x.nu_rad * radius
    );
    assert!(relative(top.f.altitude_m - site, apogee) < 1e-6);
    assert!((top.t - (t_b + vz_b / g)).abs() < 1e-5);
    let end = flight.last().unwrap().point;
    assert!((end.f.altitude_m - site).abs() < 1e-6);
    assert!((end.t - (t_b + t_fall)).abs() < 1e-5);
    assert!(
        relative(end.x.nu_rad * radius, range) < 1e-6,
        "range {} vs {range}",
        end.x.nu_rad * radius
    );
}

/// The shipped (realistic) file: rail, burnout, apogee, impact in order. On the rail the drag is
/// tiny (q ~ 2.5 kPa at 67 m/s on 0.0214 m^2: ~20 N against 36 kN), so the exit speed is within
/// 0.1 % of the no-drag closed form (with the local gravity mu/r^2 at the site; seed 000 radii),
/// and not above it. Drag can only lower the apogee below the vacuum flat-earth projectile's
/// (a round earth's weaker gravity adds < 1 % at ~100 km; the drag loss here is far larger).
#[test]
fn shipped_sounding_rocket_flies_rail_apogee_impact() {
    let p = problem("sounding_rocket_rail.toml");
    let flight = fly(&p.mission);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let names: Vec<&str> = flight.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "boost",
            "rail_exit",
            "burnout cajun",
            "coast",
            "apogee",
            "impact"
        ]
    );
    let r = rocket(&p);
    // Seed 000 appendix 2: surface radius at 38 deg from a = 6378.13649 km, b = 6356.7515 km.
    let (a, b) = (6378136.49f64, 6356751.5f64);
    let e2 = 1.0 - (b / a).powi(2);
    let lat = 38f64.to_radians();
    let r_site = a / (1.0 + e2 / (1.0 - e2) * lat.sin().powi(2)).sqrt() + 1210.0;
    let (_, v_closed) = rail_exit(&r, 3.986e14 / (r_site * r_site));
    let t = event_time(&flight, "rail_exit");
    let rec = flight.records.iter().find(|rec| rec.point.t == t).unwrap();
    let v = rec.point.x.vr_m_s.hypot(rec.point.x.vv_m_s);
    assert!(
        v <= v_closed && relative(v, v_closed) < 1e-3,
        "rail exit {v} vs {v_closed}"
    );
    let vacuum = fly(&flat_vacuum_variant().mission);
    let h_top = |f: &Flight| {
        let t = event_time(f, "apogee");
        f.records
            .iter()
            .find(|rec| rec.point.t == t)
            .unwrap()
            .point
            .f
            .altitude_m
    };
    let (top, top_vacuum) = (h_top(&flight), h_top(&vacuum));
    eprintln!(
        "realistic apogee {top:.0} m, vacuum {top_vacuum:.0} m; impact downrange {:.0} m",
        flight.downrange_m.last().unwrap()
    );
    assert!(top > 1210.0 && top < top_vacuum);
    let end = flight.last().unwrap().point;
    assert!((end.f.altitude_m - 1210.0).abs() < 1e-6);
    assert!(end.x.nu_rad > 0.0, "the rocket must land downrange");
}

// ---------------------------------------------------------------------------------------------
// Minotaur-V-like ascent to MTO (seed 000)
// ---------------------------------------------------------------------------------------------

#[test]
fn minotaur_v_flies_its_sequence_with_exact_mass_bookkeeping() {
    let p = problem("minotaur_v_mto.toml");
    let m = &p.mission;
    let v = &m.vehicle;
    // Lift-off mass = the sum of the file's masses (payload, every stage loaded, fairing).
    let cfg = &p.config.vehicle;
    let sum: f64 = cfg.payload_mass_kg
        + cfg
            .stages
            .iter()
            .map(|s| s.dry_mass_kg + s.propellant_mass_kg)
            .sum::<f64>()
        + cfg.jettison.iter().map(|j| j.mass_kg).sum::<f64>();
    assert!(
        (m.initial_state.mass_kg - sum).abs() < 1e-9 * sum,
        "{} vs {sum}",
        m.initial_state.mass_kg
    );

    let flight = fly(m);
    assert_eq!(flight.status, Status::Completed, "{}", flight.reason);
    let names: Vec<&str> = flight.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "liftoff",
            "kick",
            "gravity_turn",
            "burnout stage1",
            "stage2_ignition",
            "fairing_jettison",
            "burnout stage2",
            "stage3_ignition",
            "burnout stage3",
            "stage3_separation",
            "stage4_ignition",
            "burnout stage4",
            "stage4_separation",
            "stage5_ignition",
            "burnout stage5",
            "final_orbit",
        ]
    );
    // Each stage burns propellant / mdot with mdot = T/(g0 Isp) (constant-thrust motors).
    let ignition = [
        "liftoff",
        "stage2_ignition",
        "stage3_ignition",
        "stage4_ignition",
        "stage5_ignition",
    ];
    for (k, s) in cfg.stages.iter().enumerate() {
        let burn = s.propellant_mass_kg / (s.thrust_vac_n.unwrap() / (G0 * s.isp_vac_s.unwrap()));
        let t =
            event_time(&flight, &format!("burnout {}", s.name)) - event_time(&flight, ignition[k]);
        assert!(
            (t - burn).abs() < 1e-6,
            "{}: burned {t} s, expected {burn} s",
            s.name
        );
    }
    // Across each jettison the mass drops by exactly the jettisoned mass: the two records at the
    // event time are the state before and after the phase's actions.
    let drop = |name: &str| {
        let t = event_time(&flight, name);
        let at: Vec<f64> = flight
            .records
            .iter()
            .filter(|r| r.point.t == t)
            .map(|r| r.point.x.mass_kg)
            .collect();
        assert!(at.len() >= 2, "{name}: need the records before and after");
        at[0] - at[at.len() - 1]
    };
    let stage = |i: usize| v.stages[i].dry_mass_kg; // burned out: only the inert mass is left
    let tol = 1e-9 * sum;
    assert!((drop("stage2_ignition") - stage(0)).abs() < tol);
    assert!((drop("fairing_jettison") - cfg.jettison[0].mass_kg).abs() < tol);
    assert!((drop("stage3_ignition") - stage(1)).abs() < tol);
    assert!((drop("stage3_separation") - stage(2)).abs() < tol);
    assert!((drop("stage4_separation") - stage(3)).abs() < tol);
    // Final mass: payload plus the stage-5 inert mass, exactly.
    let end = flight.last().unwrap().point;
    assert!((end.x.mass_kg - (cfg.payload_mass_kg + v.stages[4].dry_mass_kg)).abs() < tol);
    // The right class of orbit: a bound orbit whose apogee is thousands of km up and whose
    // perigee stage 5 has lifted far above the atmosphere (target 13,000 x 19,000 km).
    let re = 6_378_137.0;
    let (apo, peri) = (
        end.orbit.apoapsis_radius_m - re,
        end.orbit.periapsis_radius_m - re,
    );
    eprintln!(
        "Minotaur V final orbit {:.0} x {:.0} km",
        peri / 1e3,
        apo / 1e3
    );
    assert!(
        end.orbit.e < 1.0 && apo > 5.0e6 && peri > 1.0e6,
        "{peri} x {apo} m"
    );
}
