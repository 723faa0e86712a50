//! Seed 000's "Major Project 1", LEO 8530 km -> MEO 13,200 km with a final mass of 1000 kg
//! (results/leo_meo/README.md): the three parts optimized from their problem files, the
//! impulsive estimates they are compared with (written out here from the formulas, not taken
//! from ascent), the apogee kick flown at growing thrust, and fixed-step RK4 and trapezoidal
//! flights of the part-a spiral against a tight Dormand-Prince reference.
//!
//! Shared by the example (`cargo run --release --example leo_meo_study`) and by
//! tests/leo_meo_study.rs, which runs a cheap subset.

#![allow(dead_code)] // each of the two users calls a part

use ascent::dynamics::Point;
use ascent::integrators::{Direction, Method, Settings};
use ascent::mission::{self, Flight, Mission, Status, Trigger};
use ascent::optimizer::{self, Optimum};
use ascent::problem::{self, Problem};
use ascent::quantity::Quantity;
use ascent::vehicle::{Engine, ThrustCurve};
use std::path::Path;

/// The problem files' mu (seed 000 lines 1247, 1265: 3.986e5 km^3/s^2).
pub const MU_M3_S2: f64 = 3.986e14;
/// Seed 000 line 1435.
pub const R_LEO_M: f64 = 8530.0e3;
pub const R_MEO_M: f64 = 13_200.0e3;
/// ascent's standard gravity (the seed uses 9.806 to 9.8067).
pub const G0_M_S2: f64 = 9.80665;
/// Seed 000 lines 1466, 1518.
pub const FINAL_MASS_KG: f64 = 1000.0;
pub const ISP_ELECTRIC_S: f64 = 2000.0;
pub const ISP_CHEMICAL_S: f64 = 270.0;

pub const PART_A: &str = "leo_meo_electric.toml";
pub const PART_B: &str = "leo_meo_apogee_kick.toml";
pub const PART_C: &str = "leo_meo_two_burn.toml";

/// A shipped problem file.
pub fn problem(file: &str) -> Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(file);
    problem::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Optimize a problem as its file poses it.
pub fn optimize(p: &Problem) -> Optimum {
    optimize_mission(p, &p.mission)
}

fn optimize_mission(p: &Problem, m: &Mission) -> Optimum {
    let f = p.formulation.as_ref().expect("an [optimize] section");
    optimizer::optimize(m, f, Default::default()).unwrap_or_else(|e| panic!("{}: {e}", p.file))
}

// ------------------------------------------------------------------------------------------
// Impulsive estimates, from the formulas (vis-viva, Hohmann, rocket equation, Edelbaum)
// ------------------------------------------------------------------------------------------

/// Circular speed sqrt(mu/r).
pub fn circular_speed(r: f64) -> f64 {
    (MU_M3_S2 / r).sqrt()
}

/// Vis-viva: the speed at radius r on an orbit of semi-major axis a.
pub fn orbit_speed(r: f64, a: f64) -> f64 {
    (MU_M3_S2 * (2.0 / r - 1.0 / a)).sqrt()
}

/// Impulsive Hohmann transfer between circles r1 -> r2: (dV1, dV2).
pub fn hohmann(r1: f64, r2: f64) -> (f64, f64) {
    let at = 0.5 * (r1 + r2);
    (
        orbit_speed(r1, at) - circular_speed(r1),
        circular_speed(r2) - orbit_speed(r2, at),
    )
}

/// Propellant burned to give `dv` at `isp`, ending at `final_kg` (rocket equation).
pub fn propellant_for(final_kg: f64, dv: f64, isp: f64) -> f64 {
    final_kg * ((dv / (G0_M_S2 * isp)).exp() - 1.0)
}

/// Rocket equation: dV of burning from `m0` to `m1` at `isp`.
pub fn rocket_dv(m0: f64, m1: f64, isp: f64) -> f64 {
    G0_M_S2 * isp * (m0 / m1).ln()
}

/// Edelbaum's quasi-circular low-thrust dV between circles: v_c(r1) - v_c(r2).
pub fn edelbaum(r1: f64, r2: f64) -> f64 {
    circular_speed(r1) - circular_speed(r2)
}

/// The impulsive two-burn transfer from the circle r0 to the ellipse (rp, ra), rp >= r0, burning
/// at r0 onto a transfer orbit up to ra and raising the perigee there: (dV1, dV2).
pub fn two_impulse_to_ellipse(r0: f64, rp: f64, ra: f64) -> (f64, f64) {
    let at = 0.5 * (r0 + ra);
    (
        orbit_speed(r0, at) - circular_speed(r0),
        orbit_speed(ra, 0.5 * (rp + ra)) - orbit_speed(ra, at),
    )
}

/// Finite-burn loss of a centred tangential burn of `dv` over an arc `beta` (rad) that must
/// leave Vr = 0 and a given Vv, to second order in beta: dv beta^2 / 12 (the Clohessy-
/// Wiltshire derivation in results/leo_meo/README.md).
pub fn centred_burn_loss(dv: f64, beta: f64) -> f64 {
    dv * beta * beta / 12.0
}

// ------------------------------------------------------------------------------------------
// A part's numbers from its optimum
// ------------------------------------------------------------------------------------------

#[derive(Debug, Clone)]
pub struct Burn {
    pub phase: String,
    pub start_s: f64,
    pub duration_s: f64,
    pub propellant_kg: f64,
    /// Rocket equation on the burn's start and end masses.
    pub dv_m_s: f64,
    pub isp_s: f64,
}

#[derive(Debug, Clone)]
pub struct Part {
    pub name: String,
    pub status: String,
    pub iterations: u64,
    pub kkt: f64,
    pub violation: f64,
    pub initial_mass_kg: f64,
    pub final_mass_kg: f64,
    pub propellant_kg: f64,
    pub burns: Vec<Burn>,
    /// The final osculating orbit.
    pub a_m: f64,
    pub e: f64,
    pub r_m: f64,
    /// The orbit where the first burn ended.
    pub transfer_a_m: f64,
    pub transfer_e: f64,
}

fn phase_index(m: &Mission, name: &str) -> usize {
    m.phases
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("no phase '{name}'"))
}

/// The point recorded as phase `name` started.
pub fn phase_start(m: &Mission, f: &Flight, name: &str) -> Point {
    let i = phase_index(m, name);
    f.records
        .iter()
        .find(|r| r.phase == i)
        .unwrap_or_else(|| panic!("phase '{name}' never started"))
        .point
        .clone()
}

/// The burns are the named phases, each ending where the next phase starts, at the given Isp.
pub fn part(opt: &Optimum, burns: &[(&str, f64)]) -> Part {
    let (m, f) = (&opt.mission, &opt.flight);
    let burns: Vec<Burn> = burns
        .iter()
        .map(|&(name, isp)| {
            let i = phase_index(m, name);
            let start = phase_start(m, f, name);
            let end = phase_start(m, f, &m.phases[i + 1].name);
            Burn {
                phase: name.to_string(),
                start_s: start.t,
                duration_s: end.t - start.t,
                propellant_kg: start.x.mass_kg - end.x.mass_kg,
                dv_m_s: rocket_dv(start.x.mass_kg, end.x.mass_kg, isp),
                isp_s: isp,
            }
        })
        .collect();
    let first_end = phase_start(m, f, &m.phases[phase_index(m, &burns[0].phase) + 1].name);
    let last = f.last().expect("a flight").point.clone();
    Part {
        name: m.name.clone(),
        status: opt.result.status.name().to_string(),
        iterations: opt.result.iterations,
        kkt: opt.result.kkt_optimality,
        violation: opt.result.max_violation,
        initial_mass_kg: m.vehicle.initial_mass(),
        final_mass_kg: last.x.mass_kg,
        propellant_kg: f.propellant_used_kg,
        burns,
        a_m: last.orbit().a_m,
        e: last.orbit().e,
        r_m: last.x.r_m,
        transfer_a_m: first_end.orbit().a_m,
        transfer_e: first_end.orbit().e,
    }
}

pub fn part_a(opt: &Optimum) -> Part {
    part(opt, &[("spiral", ISP_ELECTRIC_S), ("kick", ISP_CHEMICAL_S)])
}

pub fn part_b(opt: &Optimum) -> Part {
    part(opt, &[("burn1", ISP_CHEMICAL_S), ("kick", ISP_CHEMICAL_S)])
}

pub fn part_c(opt: &Optimum) -> Part {
    part(opt, &[("burn1", ISP_CHEMICAL_S), ("burn2", ISP_CHEMICAL_S)])
}

// ------------------------------------------------------------------------------------------
// The apogee kick at growing thrust
// ------------------------------------------------------------------------------------------

#[derive(Debug, Clone)]
pub struct KickRun {
    pub thrust_n: f64,
    pub status: String,
    pub burn_s: f64,
    /// The arc the kick sweeps, n t (rad), n = v_c / r at 13,200 km.
    pub arc_rad: f64,
    pub propellant_kg: f64,
    /// Rocket equation on the impulsive circularization of the orbit the first burn left.
    pub impulsive_kg: f64,
    /// propellant_kg - impulsive_kg.
    pub loss_kg: f64,
    /// The centred-burn loss dV beta^2/12 turned into propellant.
    pub predicted_loss_kg: f64,
    pub final_e: f64,
    pub final_r_m: f64,
    /// Both burns.
    pub total_propellant_kg: f64,
}

/// Which problem the kick sweep flies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KickCase {
    /// Part a as posed: the electric spiral, then the kick.
    Electric,
    /// Part a's posing with the spiral replaced by the 2000 N, 270 s first burn of parts b
    /// and c: a finite first burn with a centred kick (part b with an impulsive kick).
    Chemical,
}

/// Part a (or its chemical variant) re-optimized with the kick motor at `thrust_n`.
pub fn kick_run(case: KickCase, thrust_n: f64) -> KickRun {
    let p = problem(PART_A);
    let mut m = p.mission.clone();
    let mut f = p.formulation.clone().expect("[optimize]");
    let stage = |m: &Mission, name: &str| {
        m.vehicle
            .stages
            .iter()
            .position(|s| s.name == name)
            .unwrap()
    };
    let (electric, kick) = (stage(&m, "electric"), stage(&m, "kick"));
    let var = |f: &optimizer::formulation::Formulation, name: &str| {
        f.design
            .variables
            .iter()
            .position(|v| v.name == name)
            .unwrap_or_else(|| panic!("no variable {name}"))
    };
    let (v_first, v_kick, v_lead) = (
        var(&f, "vehicle.stages.electric.propellant_mass_kg"),
        var(&f, "vehicle.stages.kick.propellant_mass_kg"),
        var(&f, "phases.kick.start.time_to_apogee_s"),
    );
    let c = G0_M_S2 * ISP_CHEMICAL_S;
    // Starting loads from the impulsive estimates (the files' headers).
    let kick_start_kg = match case {
        KickCase::Electric => 9.0,
        KickCase::Chemical => {
            let (dv1, dv2) = hohmann(R_LEO_M, R_MEO_M);
            let m1 = FINAL_MASS_KG + propellant_for(FINAL_MASS_KG, dv2, ISP_CHEMICAL_S);
            let first = propellant_for(m1, dv1, ISP_CHEMICAL_S);
            m.vehicle.stages[electric].engine = engine(2000.0, ISP_CHEMICAL_S);
            let v = &mut f.design.variables[v_first];
            (v.lower, v.upper, v.initial, v.scale) = (300.0, 500.0, Some(first), Some(100.0));
            m.integrator.method = Method::Rk4 { step_s: 2.0 };
            m1 - FINAL_MASS_KG
        }
    };
    {
        let v = &mut f.design.variables[v_kick];
        (v.lower, v.upper, v.initial) = (
            0.2 * kick_start_kg,
            3.0 * kick_start_kg,
            Some(kick_start_kg),
        );
        v.scale = Some(kick_start_kg);
    }
    m.vehicle.stages[kick].engine = engine(thrust_n, ISP_CHEMICAL_S);
    let burn_estimate_s = kick_start_kg * c / thrust_n;
    {
        let v = &mut f.design.variables[v_lead];
        (v.lower, v.upper, v.initial, v.scale) = (
            0.0,
            2.0 * burn_estimate_s,
            Some(0.5 * burn_estimate_s),
            Some(burn_estimate_s),
        );
    }
    let ik = phase_index(&m, "kick");
    m.phases[ik].integrator = Some(Settings {
        method: Method::Rk4 {
            step_s: burn_estimate_s / 200.0,
        },
        ..m.integrator
    });
    let opt = optimizer::optimize(&m, &f, Default::default())
        .unwrap_or_else(|e| panic!("kick at {thrust_n} N: {e}"));
    let (om, of) = (&opt.mission, &opt.flight);
    let coast = phase_start(om, of, "coast");
    let kick_start = phase_start(om, of, "kick");
    let end = of.last().unwrap().point.clone();
    // The impulsive kick at the 13,200 km apogee of the orbit the first burn left.
    let dv_imp = circular_speed(R_MEO_M) - orbit_speed(R_MEO_M, coast.orbit().a_m);
    let impulsive_kg = propellant_for(end.x.mass_kg, dv_imp, ISP_CHEMICAL_S);
    let burn_s = end.t - kick_start.t;
    let arc_rad = circular_speed(R_MEO_M) / R_MEO_M * burn_s;
    let loss_dv = centred_burn_loss(dv_imp, arc_rad);
    let predicted_loss_kg =
        propellant_for(end.x.mass_kg, dv_imp + loss_dv, ISP_CHEMICAL_S) - impulsive_kg;
    let propellant_kg = kick_start.x.mass_kg - end.x.mass_kg;
    KickRun {
        thrust_n,
        status: opt.result.status.name().to_string(),
        burn_s,
        arc_rad,
        propellant_kg,
        impulsive_kg,
        loss_kg: propellant_kg - impulsive_kg,
        predicted_loss_kg,
        final_e: end.orbit().e,
        final_r_m: end.x.r_m,
        total_propellant_kg: of.propellant_used_kg,
    }
}

fn engine(thrust_n: f64, isp_s: f64) -> Engine {
    Engine::new(
        ThrustCurve::Constant(thrust_n),
        ThrustCurve::Constant(isp_s),
        0.0,
        1.0,
        1.0,
    )
}

// ------------------------------------------------------------------------------------------
// RK4 and trapezoidal steps on the part-a spiral
// ------------------------------------------------------------------------------------------

/// A fixed-step scheme of the seed (its "trapezoidal rule" predictor-corrector is Heun's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scheme {
    Rk4,
    Trapezoidal,
}

impl Scheme {
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Rk4 => "rk4",
            Scheme::Trapezoidal => "trapezoidal",
        }
    }
    pub fn method(self, step_s: f64) -> Method {
        match self {
            Scheme::Rk4 => Method::Rk4 { step_s },
            Scheme::Trapezoidal => Method::Trapezoidal { step_s },
        }
    }
    /// Right-hand-side evaluations per step.
    pub fn stages(self) -> usize {
        match self {
            Scheme::Rk4 => 4,
            Scheme::Trapezoidal => 2,
        }
    }
    /// The order of the global error.
    pub fn order(self) -> f64 {
        match self {
            Scheme::Rk4 => 4.0,
            Scheme::Trapezoidal => 2.0,
        }
    }
}

/// The two spiral flights the schemes are compared on, both from part a's design `m`.
#[derive(Debug, Clone)]
pub struct Spiral {
    /// Launch to the electric burnout, a fixed time (the load over the mass flow): the state
    /// there is compared.
    pub to_burnout: Mission,
    /// Launch until R_apogee = a(1+e) rises through 13,200 km, the seed's cut-off, with a tank
    /// 10 kg larger (and the payload 10 kg smaller, the same initial mass) so the cut-off
    /// comes first: the propellant burned to it is compared.
    pub to_cutoff: Mission,
}

pub fn spiral(m: &Mission) -> Spiral {
    let mut to_burnout = m.clone();
    to_burnout.phases.truncate(2); // spiral, coast (starting at the electric burnout)
    to_burnout.phases[1].terminate = true;
    for ph in to_burnout.phases.iter_mut() {
        ph.integrator = None;
    }
    to_burnout.output_interval_s = None; // every step recorded
    let mut to_cutoff = to_burnout.clone();
    let electric = to_cutoff
        .vehicle
        .stages
        .iter()
        .position(|s| s.name == "electric")
        .unwrap();
    to_cutoff.vehicle.stages[electric].propellant_mass_kg += 10.0;
    to_cutoff.vehicle.payload_mass_kg -= 10.0;
    to_cutoff.phases[1].start = Trigger::Crossing {
        quantity: Quantity::ApogeeRadius,
        value: R_MEO_M,
        direction: Direction::Rising,
    };
    to_cutoff.phases[1].actions.cutoff = vec![electric];
    Spiral {
        to_burnout,
        to_cutoff,
    }
}

/// Dormand-Prince at rel_tol 1e-12, abs_tol 1e-9 (m, m/s, rad, kg), steps up to 300 s.
pub const REFERENCE: Method = Method::DormandPrince {
    rel_tol: 1e-12,
    abs_tol: 1e-9,
    max_step_s: 300.0,
};

pub fn fly_with(m: &Mission, method: Method) -> Flight {
    let mut m = m.clone();
    m.integrator.method = method;
    mission::fly(&m)
}

#[derive(Debug, Clone)]
pub struct Reference {
    pub burnout: Point,
    pub cutoff_propellant_kg: f64,
    /// The largest osculating eccentricity along the spiral.
    pub e_max: f64,
    /// The integral of omega^4 = (Vv/r)^4 over the spiral (s^-3), for the trapezoidal growth.
    pub omega4_integral: f64,
    pub omega0_rad_s: f64,
    /// The same numbers at rel_tol 1e-13, abs_tol 1e-10: how far the reference itself is off.
    pub self_check_position_m: f64,
    pub self_check_propellant_kg: f64,
}

pub fn reference(s: &Spiral) -> Reference {
    let f = fly_with(&s.to_burnout, REFERENCE);
    assert_eq!(f.status, Status::Completed, "{}", f.reason);
    let cut = fly_with(&s.to_cutoff, REFERENCE);
    assert_eq!(cut.status, Status::Completed, "{}", cut.reason);
    let tighter = Method::DormandPrince {
        rel_tol: 1e-13,
        abs_tol: 1e-10,
        max_step_s: 300.0,
    };
    let f2 = fly_with(&s.to_burnout, tighter);
    let cut2 = fly_with(&s.to_cutoff, tighter);
    let burnout = f.last().unwrap().point.clone();
    let omega = |p: &Point| p.x.vv_m_s / p.x.r_m;
    let omega4_integral = f
        .records
        .windows(2)
        .map(|w| {
            let (a, b) = (&w[0].point, &w[1].point);
            0.5 * (omega(a).powi(4) + omega(b).powi(4)) * (b.t - a.t)
        })
        .sum();
    Reference {
        burnout: burnout.clone(),
        cutoff_propellant_kg: cut.propellant_used_kg,
        e_max: f
            .records
            .iter()
            .map(|r| r.point.orbit().e)
            .fold(0.0, f64::max),
        omega4_integral,
        omega0_rad_s: omega(&f.records[0].point),
        self_check_position_m: position_error(&burnout, &f2.last().unwrap().point),
        self_check_propellant_kg: (cut.propellant_used_kg - cut2.propellant_used_kg).abs(),
    }
}

/// Distance between the positions of two points of the plane.
pub fn position_error(a: &Point, b: &Point) -> f64 {
    let xy = |p: &Point| (p.x.r_m * p.x.nu_rad.cos(), p.x.r_m * p.x.nu_rad.sin());
    let ((x1, y1), (x2, y2)) = (xy(a), xy(b));
    (x1 - x2).hypot(y1 - y2)
}

#[derive(Debug, Clone)]
pub struct StepRun {
    pub scheme: Scheme,
    pub step_s: f64,
    pub status: String,
    pub rhs_evaluations: usize,
    /// Position at the electric burnout against the reference (m); NaN if it failed.
    pub position_error_m: f64,
    pub e_max: f64,
    /// Propellant to the seed's cut-off against the reference (kg); NaN if it failed.
    pub cutoff_propellant_error_kg: f64,
    pub cutoff_status: String,
}

pub fn step_run(s: &Spiral, r: &Reference, scheme: Scheme, step_s: f64) -> StepRun {
    let f = fly_with(&s.to_burnout, scheme.method(step_s));
    let cut = fly_with(&s.to_cutoff, scheme.method(step_s));
    let ok = f.status == Status::Completed;
    let last = f.last().unwrap().point.clone();
    let steps = (r.burnout.t / step_s).ceil() as usize;
    StepRun {
        scheme,
        step_s,
        status: f.status.name().to_string(),
        rhs_evaluations: scheme.stages() * steps,
        position_error_m: if ok {
            position_error(&last, &r.burnout)
        } else {
            f64::NAN
        },
        e_max: f
            .records
            .iter()
            .map(|r| r.point.orbit().e)
            .fold(0.0, f64::max),
        cutoff_propellant_error_kg: if cut.status == Status::Completed {
            cut.propellant_used_kg - r.cutoff_propellant_kg
        } else {
            f64::NAN
        },
        cutoff_status: cut.status.name().to_string(),
    }
}

/// The observed order between two steps h1 < h2: ln(err2/err1) / ln(h2/h1).
pub fn observed_order(a: &StepRun, b: &StepRun) -> f64 {
    (b.position_error_m / a.position_error_m).ln() / (b.step_s / a.step_s).ln()
}

/// A step "blows up" the spiral when the flight does not complete (it hits the ground or goes
/// non-finite) or its osculating eccentricity somewhere exceeds this many times the
/// reference's largest: the orbit's shape is lost.
pub const BLOW_UP_ECCENTRICITY_FACTOR: f64 = 10.0;

pub fn blows_up(s: &Spiral, r: &Reference, scheme: Scheme, step_s: f64) -> bool {
    let f = fly_with(&s.to_burnout, scheme.method(step_s));
    let e_max = f
        .records
        .iter()
        .map(|r| r.point.orbit().e)
        .fold(0.0, f64::max);
    f.status != Status::Completed || e_max > BLOW_UP_ECCENTRICITY_FACTOR * r.e_max
}

/// The first step of `from, from + by, ...` (up to `to`) that blows up.
pub fn first_blow_up(
    s: &Spiral,
    r: &Reference,
    scheme: Scheme,
    from: f64,
    to: f64,
    by: f64,
) -> Option<f64> {
    let n = ((to - from) / by).round() as usize;
    (0..=n)
        .map(|k| from + by * k as f64)
        .find(|&h| blows_up(s, r, scheme, h))
}

/// RK4's stability limit on the imaginary axis, |R(i y)| <= 1 for y <= 2 sqrt(2), at the
/// starting orbit's rate omega0 (the in-plane motion near a circle oscillates at omega).
pub fn rk4_stability_limit_s(omega0: f64) -> f64 {
    2.0 * 2f64.sqrt() / omega0
}

/// The trapezoidal (Heun) predictor-corrector has |R(i y)|^2 = 1 + y^4/4 > 1 at every step: an
/// oscillation at omega grows by (omega h)^4 / 8 a step, by exp(h^3 int(omega^4 dt) / 8) over
/// the spiral. The step at which that growth reaches `factor`.
pub fn trapezoidal_growth_step_s(omega4_integral: f64, factor: f64) -> f64 {
    (8.0 * factor.ln() / omega4_integral).cbrt()
}
