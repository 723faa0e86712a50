//! The shipped example problems other than the NESC cases: rail-launched sounding rocket (seeds
//! 000/001), Minotaur-V-like MTO ascent (seed 000). The Minuteman III first stage (seed 004) is in
//! tests/minuteman.rs.
//!
//! Expected numbers come from the seeds (source documents, docs/physics.md §8), from closed-form
//! solutions computed here, or from the problem files' own masses (bookkeeping identities); none
//! comes from a run of our code.

use ascent::mission::{fly, Flight, Status};
use ascent::problem::{load, parse, Problem};
use std::path::Path;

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
            .clone()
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
    let end = flight.last().unwrap().point.clone();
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
    let end = flight.last().unwrap().point.clone();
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
    let end = flight.last().unwrap().point.clone();
    assert!((end.x.mass_kg - (cfg.payload_mass_kg + v.stages[4].dry_mass_kg)).abs() < tol);
    // The right class of orbit: a bound orbit whose apogee is thousands of km up and whose
    // perigee stage 5 has lifted far above the atmosphere (target 13,000 x 19,000 km).
    let re = 6_378_137.0;
    let (apo, peri) = (
        end.orbit().apoapsis_radius_m - re,
        end.orbit().periapsis_radius_m - re,
    );
    eprintln!(
        "Minotaur V final orbit {:.0} x {:.0} km",
        peri / 1e3,
        apo / 1e3
    );
    assert!(
        end.orbit().e < 1.0 && apo > 5.0e6 && peri > 1.0e6,
        "{peri} x {apo} m"
    );
}
