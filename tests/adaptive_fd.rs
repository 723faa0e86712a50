//! Optimizations flown with adaptive Dormand-Prince: error control picks the steps at the start,
//! and every flight of the optimization steps on their grid (`mission::fly_replaying`,
//! `mission::fly_near`), so the differences are those of one discretization
//! (docs/problem-format.md, "Fixed or adaptive steps").

use ascent::integrators::{Method, Vector};
use ascent::mission::{self, Flight, Mission};
use ascent::optimizer::fd::{self, FdKind, FdSettings};
use ascent::optimizer::nlp::{EvalError, Evaluation, Nlp};
use ascent::optimizer::shooting::Shooting;
use ascent::optimizer::sqp::SqpStatus;
use ascent::optimizer::{self, Optimum};
use ascent::problem::{self, Problem};
use common::{problems_dir, shipped, vertical_launch};
use std::path::Path;

mod common;

fn load(name: &str) -> Problem {
    problem::load(&problems_dir().join(name)).expect("shipped problem loads")
}

/// The shipped optimizations, by path in problems/.
const OPTIMIZATIONS: [&str; 16] = [
    "delta_iii.toml",
    "delta_iii_dp.toml",
    "flat_earth_linear_tangent.toml",
    "flat_earth_linear_tangent_law.toml",
    "leo_meo_apogee_kick.toml",
    "leo_meo_electric.toml",
    "leo_meo_two_burn.toml",
    "minotaur_v_mto.toml",
    "minotaur_v_mto_dp.toml",
    "orbit_raise.toml",
    "orbit_raise_dp.toml",
    "orbit_raise_polynomial.toml",
    "two_stage_parking_orbit.toml",
    "templates/air_launch.toml",
    "templates/ground_launch.toml",
    "templates/orbit_transfer.toml",
];

/// `m` with every integration (the top level and each phase's) on Dormand-Prince.
fn dormand_prince(m: &Mission, rel_tol: f64, max_step_s: f64) -> Mission {
    let method = Method::DormandPrince {
        rel_tol,
        abs_tol: rel_tol,
        max_step_s,
    };
    let mut m = m.clone();
    m.integrator.method = method;
    for p in &mut m.phases {
        if let Some(s) = &mut p.integrator {
            s.method = method;
        }
    }
    m
}

/// `m` (on Dormand-Prince) with its tolerances divided by `factor`.
fn tightened(m: &Mission, factor: f64) -> Mission {
    match m.integrator.method {
        Method::DormandPrince {
            rel_tol,
            max_step_s,
            ..
        } => dormand_prince(m, rel_tol / factor, max_step_s),
        _ => panic!("{} is not on Dormand-Prince", m.name),
    }
}

/// A shipped optimization on Dormand-Prince: the `_dp` files as they are, the others with every
/// integration on the file default's rel_tol 1e-10 and a 100 s cap.
fn posed_adaptive(name: &str) -> (Mission, optimizer::formulation::Formulation) {
    let p = load(name);
    let m = if name.ends_with("_dp.toml") {
        p.mission.clone()
    } else {
        dormand_prince(&p.mission, 1e-10, 100.0)
    };
    (m, p.formulation.expect("[optimize]"))
}

fn assert_same_flight(a: &Flight, b: &Flight, what: &str) {
    assert_eq!(a.status, b.status, "{what}");
    assert_eq!(a.events, b.events, "{what}");
    assert_eq!(a.records.len(), b.records.len(), "{what}");
    for (ra, rb) in a.records.iter().zip(&b.records) {
        assert_eq!(ra.phase, rb.phase, "{what}");
        assert_eq!(ra.point.t.to_bits(), rb.point.t.to_bits(), "{what}");
        for k in 0..5 {
            let (xa, xb) = (ra.point.x.component(k), rb.point.x.component(k));
            assert_eq!(xa.to_bits(), xb.to_bits(), "{what} at t = {}", ra.point.t);
        }
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.downrange_m), bits(&b.downrange_m), "{what}");
    assert_eq!(a.peaks, b.peaks, "{what}");
    assert_eq!(
        a.propellant_used_kg.to_bits(),
        b.propellant_used_kg.to_bits(),
        "{what}"
    );
}

#[test]
fn replayed_at_the_recorded_design_every_shipped_flight_is_the_recorded_one_to_the_bit() {
    // Every shipped problem with every integration on Dormand-Prince (the rail, pad holds, side
    // events, every start condition), and a launch held on the pad for 67 s: a flight on the
    // grid recorded by error control ends as the recorded flight does, to round-off; replayed
    // from each of its phases' starts, the same mission flies that flight to the bit.
    let held = vertical_launch("held", 500.0, 12000.0, "");
    let held = problem::parse(&held, "held.toml").unwrap();
    let mut missions: Vec<Mission> = vec![held.mission];
    for p in shipped() {
        missions.push(dormand_prince(&p.mission, 1e-10, 10.0));
        missions.push(p.mission);
    }
    for m in &missions {
        let recorded = mission::fly_recording(m, 0);
        assert_same_flight(&recorded.flight, &mission::fly(m), &m.name);
        let nominal = mission::fly_replaying(m, &recorded, 0);
        let (a, b) = (
            recorded.flight.last().unwrap(),
            nominal.flight.last().unwrap(),
        );
        assert_eq!(recorded.flight.status, nominal.flight.status, "{}", m.name);
        assert_eq!(recorded.flight.events.len(), nominal.flight.events.len());
        // Round-off, grown over the flight (rel_tol 1e-10 keeps the flights far closer).
        let close = |p: f64, q: f64| (p - q).abs() <= 1e-9 * p.abs().max(1.0);
        assert!(close(a.point.t, b.point.t), "{}", m.name);
        assert!(close(a.point.x.r_m, b.point.x.r_m), "{}", m.name);
        assert!(close(a.point.x.mass_kg, b.point.x.mass_kg), "{}", m.name);
        for k in 0..m.phases.len() {
            let what = format!("{} from phase {k}", m.name);
            assert_same_flight(&mission::fly_near(m, &nominal, k), &nominal.flight, &what);
        }
    }
    let held = &missions[0];
    let events = &mission::fly(held).events;
    assert!(events
        .iter()
        .any(|e| e.name == "liftoff" && e.time_s > 60.0));
}

#[test]
fn the_dormand_prince_files_pose_the_same_problems_as_their_rk4_files() {
    for (rk4, dp) in [
        ("orbit_raise.toml", "orbit_raise_dp.toml"),
        ("delta_iii.toml", "delta_iii_dp.toml"),
    ] {
        let (a, b) = (load(rk4), load(dp));
        let mut m = b.mission.clone();
        assert!(matches!(m.integrator.method, Method::DormandPrince { .. }));
        m.name = a.mission.name.clone();
        m.integrator = a.mission.integrator;
        assert_eq!(m, a.mission, "{dp}");
        assert_eq!(b.formulation, a.formulation, "{dp}");
    }
    // The Minotaur file also drops its phases' fixed steps, samples its path limits every 0.5 s
    // through the stage 2 burn only, and takes forward differences.
    let (a, b) = (load("minotaur_v_mto.toml"), load("minotaur_v_mto_dp.toml"));
    let mut m = b.mission.clone();
    m.name = a.mission.name.clone();
    m.integrator = a.mission.integrator;
    for (p, q) in m.phases.iter_mut().zip(&a.mission.phases) {
        assert!(p.integrator.is_none());
        p.integrator = q.integrator;
    }
    assert_eq!(m, a.mission);
    let (mut fb, fa) = (b.formulation.unwrap(), a.formulation.unwrap());
    assert_eq!(fb.settings.path_sample_s, Some(0.5));
    assert_eq!(fb.settings.fd_step, Some(3e-5));
    assert_eq!(fb.settings.finite_difference, FdKind::Forward);
    fb.settings.path_sample_s = None;
    fb.settings.fd_step = fa.settings.fd_step;
    fb.settings.finite_difference = fa.settings.finite_difference;
    // Both limits apply in the four air phases; the RK4 file's q limit over the whole flight.
    for c in &fb.path {
        assert_eq!(c.phases, Some(vec![0, 1, 2, 3]));
    }
    assert_eq!(fa.path[0].phases, None);
    fb.path[0].phases = None;
    assert_eq!(fb, fa);
    // The steps end on the pitch knots: burn 1's every 100 s from t = 0.
    let m = load("orbit_raise_dp.toml").mission;
    let ends: Vec<f64> = mission::fly(&dormand_prince(&m, 1e-10, 100.0))
        .records
        .iter()
        .map(|r| r.point.t)
        .collect();
    for k in 1..=19 {
        assert!(
            ends.contains(&(100.0 * k as f64)),
            "no step ends at {k}00 s"
        );
    }
}

/// Gradient and Jacobians at `y`, flattened, by `kind` differences with steps `h`.
fn derivatives<P: Nlp>(p: &P, y: &[f64], kind: FdKind, h: f64) -> Vec<f64> {
    let (lo, hi) = p.bounds();
    let base = p.evaluate(y).expect("the base flies");
    let mut s = match kind {
        FdKind::Forward => FdSettings::forward(),
        FdKind::Central => FdSettings::central(),
    };
    s.abs_steps = Some(vec![h; y.len()]);
    let d = fd::derivatives(p, y, &base, &lo, &hi, &s, &mut 0).expect("perturbations fly");
    let mut v = d.grad;
    v.extend(d.jac_eq.iter());
    v.extend(d.jac_in.iter());
    v
}

/// ||a - b|| / ||b||.
fn relative(a: &[f64], b: &[f64]) -> f64 {
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    norm(&mut a.iter().zip(b).map(|(x, y)| x - y)) / norm(&mut b.iter().copied())
}

/// The forward differences' distance from central ones at the same step, relative: the second
/// difference, (h / 2) |F''| + O(h^2) for a smooth F, plus rounding over h.
fn forward_minus_central<P: Nlp>(p: &P, y: &[f64], h: f64) -> f64 {
    let central = derivatives(p, y, FdKind::Central, h);
    relative(&derivatives(p, y, FdKind::Forward, h), &central)
}

/// A shooting whose every point is flown on steps of its own: error control picks new steps
/// for each (flown on one thread, as the steps are the shooting's).
struct Controlled<'a>(&'a Shooting);

impl Nlp for Controlled<'_> {
    fn num_vars(&self) -> usize {
        self.0.num_vars()
    }
    fn num_eq(&self) -> usize {
        self.0.num_eq()
    }
    fn num_ineq(&self) -> usize {
        self.0.num_ineq()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.bounds()
    }
    fn evaluate(&self, y: &[f64]) -> Result<Evaluation, EvalError> {
        self.0.discretize_at(y);
        self.0.evaluate(y)
    }
}

#[test]
fn finite_differences_on_replayed_steps_shrink_with_the_step_as_the_theory_says() {
    // At each shipped optimization's start, posed on Dormand-Prince: forward minus central
    // differences falls tenfold from h = 1e-4 to 1e-5 (both truncation-dominated: the rounding
    // term shows only near 1e-7).
    for name in OPTIMIZATIONS {
        let (m, f) = posed_adaptive(name);
        let s = Shooting::new(&m, &f).expect("the start flies");
        let y = s.scale(&s.initial());
        let (d4, d5) = (
            forward_minus_central(&s, &y, 1e-4),
            forward_minus_central(&s, &y, 1e-5),
        );
        assert!(
            (9.0..11.0).contains(&(d4 / d5)),
            "{name}: {d4:.3e} at 1e-4, {d5:.3e} at 1e-5"
        );
    }
    // Perturbations with steps of their own: noise of the order of the tolerance over h
    // dominates, and the difference grows as h shrinks.
    let (m, f) = posed_adaptive("two_stage_parking_orbit.toml");
    let s = Shooting::new(&m, &f).unwrap();
    let y = s.scale(&s.initial());
    let c = Controlled(&s);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (d4, d5) = one.install(|| {
        (
            forward_minus_central(&c, &y, 1e-4),
            forward_minus_central(&c, &y, 1e-5),
        )
    });
    assert!(d4 / d5 < 1.0, "{d4:.3e} at 1e-4, {d5:.3e} at 1e-5");
}

#[test]
fn finite_differences_on_replayed_steps_match_a_tight_tolerance_reference() {
    // Central differences at 1e-4 on the file's discretization (rel_tol 1e-10) against the same
    // at rel_tol = abs_tol = 1e-14: the same truncation (to O(h^2) of the discretization error), so what
    // differs is the discretization's. With error control holding each step's error below
    // rel_tol, N steps are off by at most about N rel_tol (tolerance proportionality). At the
    // file's start and at the RK4 file's optimum (results/); optimizations without path limits,
    // whose per-step samples move with the steps.
    for name in [
        "orbit_raise_dp.toml",
        "delta_iii_dp.toml",
        "flat_earth_linear_tangent.toml",
        "leo_meo_two_burn.toml",
    ] {
        let (m, f) = posed_adaptive(name);
        let tight = tightened(&m, 1e4);
        let rk4 = name.replace("_dp", "").replace(".toml", "");
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("results")
            .join(&rk4);
        let optimum = problem::load(&dir.join("optimum.toml")).expect("the optimum loads");
        let at_optimum = optimum.formulation.unwrap().design.start(&optimum.mission);
        let designs = [
            Shooting::new(&m, &f).unwrap().initial(),
            at_optimum.unwrap().initial(),
        ];
        for x in designs {
            let f = optimizer::started_from(&f, Some(&x));
            let (s, t) = (
                Shooting::new(&m, &f).unwrap(),
                Shooting::new(&tight, &f).unwrap(),
            );
            let y = s.scale(&s.initial());
            let steps = s.fly(&s.initial()).unwrap().1.records.len() as f64;
            let got = derivatives(&s, &y, FdKind::Central, 1e-4);
            let reference = derivatives(&t, &y, FdKind::Central, 1e-4);
            let err = relative(&got, &reference);
            assert!(
                err < steps * 1e-10,
                "{name}: {err:.3e} from the reference, {steps} steps"
            );
        }
    }
}

fn optimize(m: &Mission, f: &optimizer::formulation::Formulation) -> Optimum {
    optimizer::optimize(m, f, optimizer::Options::default()).expect("the optimizer runs")
}

#[test]
fn a_dormand_prince_optimization_is_bit_identical_with_one_and_two_threads() {
    // With two threads finite-difference neighbours are flown ahead, from launch on the grid;
    // minotaur_v_mto_dp also chooses its grid afresh, which drops them.
    for name in ["orbit_raise_dp.toml", "minotaur_v_mto_dp.toml"] {
        same_with_one_and_two_threads(name);
    }
}

fn same_with_one_and_two_threads(name: &str) {
    let p = load(name);
    let f = p.formulation.as_ref().unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| optimize(&p.mission, f))
    };
    let (one, two) = (run(1), run(2));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.design), bits(&two.design));
    assert_eq!(bits(&one.result.eq), bits(&two.result.eq));
    assert_eq!(one.result.iterations, two.result.iterations);
    assert_eq!(one.result.evaluations, two.result.evaluations);
    let history = |o: &Optimum| {
        o.result
            .history
            .iter()
            .map(|h| (h.objective.to_bits(), h.kkt.to_bits(), h.step.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(history(&one), history(&two));
}

/// First-order estimate of how far the optimal objective (in its unit) lies from the exact
/// problem's: the multipliers times the constraints left unmet (their values move the optimum
/// by lambda c), plus the change of the Lagrangian at the optimum when the discretization is
/// refined to `refined`, times `richardson` (the envelope theorem: the optimal value moves with
/// the model as the Lagrangian does).
fn optimum_error(
    o: &Optimum,
    f: &optimizer::formulation::Formulation,
    refined: &Mission,
    richardson: f64,
) -> f64 {
    // The physical objective is sign * scale * the SQP's, and L = f + lambda . c.
    let sign_scale = o.shooting.physical_objective(1.0);
    let m = &o.result.multipliers;
    let lagrange = |c_eq: &[f64], c_in: &[f64]| -> f64 {
        let dot = |l: &[f64], c: &[f64]| l.iter().zip(c).map(|(l, c)| l * c).sum::<f64>();
        sign_scale * (dot(&m.eq, c_eq) + dot(&m.ineq, c_in))
    };
    let unmet = lagrange(&o.result.eq, &o.result.ineq);
    let f = optimizer::started_from(f, Some(&o.design));
    let value = |m: &Mission| {
        let s = Shooting::new(m, &f).unwrap();
        s.evaluate_physical(&s.initial()).unwrap()
    };
    let ((f0, eq0, in0), (f1, eq1, in1)) = (value(&o.mission), value(refined));
    let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a - b).collect::<Vec<_>>();
    let refinement = f1 - f0 + lagrange(&diff(&eq1, &eq0), &diff(&in1, &in0));
    unmet + richardson * refinement
}

#[test]
fn the_dormand_prince_files_converge_to_their_rk4_files_optimum() {
    for (rk4, dp, step) in [
        ("orbit_raise.toml", "orbit_raise_dp.toml", 5.0),
        ("delta_iii.toml", "delta_iii_dp.toml", 1.0),
    ] {
        let (a, b) = (load(rk4), load(dp));
        let (fa, fb) = (a.formulation.unwrap(), b.formulation.unwrap());
        let (oa, ob) = (optimize(&a.mission, &fa), optimize(&b.mission, &fb));
        let settings = fb.settings;
        assert_eq!(
            ob.result.status,
            SqpStatus::Converged,
            "{dp}: {}",
            ob.result.message
        );
        assert!(ob.result.kkt_optimality <= settings.optimality_tolerance.unwrap());
        assert!(ob.result.max_violation <= settings.feasibility_tolerance.unwrap());
        // Each optimum's error from the exact problem's: RK4's estimated by Richardson from
        // half its step (16/15 of the change, 4th order); Dormand-Prince's as the change to a
        // hundredth of its tolerance (its error is about proportional to the tolerance).
        let mut half = a.mission.clone();
        half.integrator.method = Method::Rk4 { step_s: step / 2.0 };
        let tight = tightened(&b.mission, 100.0);
        let (ea, eb) = (
            optimum_error(&oa, &fa, &half, 16.0 / 15.0),
            optimum_error(&ob, &fb, &tight, 1.0),
        );
        let (va, vb) = (oa.objective_value(), ob.objective_value());
        // First-order estimates: within twice their sum.
        assert!(
            (va - vb).abs() <= 2.0 * (ea.abs() + eb.abs()),
            "{dp}: {vb} vs {rk4}'s {va}, estimated errors {ea:.3e} and {eb:.3e}"
        );
    }
}

#[test]
fn path_limits_on_adaptive_steps_are_sampled_on_each_integrations_own_grid() {
    // minotaur_v_mto_dp as the optimizer flies it: in the phases its limits apply to, records
    // every 0.5 s from each integration's start (and at its end), whatever the steps; in the
    // others only the integrations' ends. Its events are burnouts and crossings, so each
    // integration is one phase here but for the fairing's altitude crossing inside stage 2's.
    let p = load("minotaur_v_mto_dp.toml");
    let s = Shooting::new(&p.mission, p.formulation.as_ref().unwrap()).unwrap();
    let m = s.mission(&s.initial(), true).unwrap();
    let flight = mission::fly(&m);
    assert_eq!(flight.status, mission::Status::Completed);
    let mut starts: Vec<f64> = vec![0.0];
    starts.extend(flight.events.iter().map(|e| e.time_s));
    let start_of = |t: f64| {
        starts
            .iter()
            .copied()
            .filter(|&s| s <= t)
            .fold(0.0, f64::max)
    };
    let mut per_phase = vec![0usize; m.phases.len()];
    for (k, r) in flight.records.iter().enumerate() {
        per_phase[r.phase] += 1;
        let t = r.point.t;
        let next = flight.records.get(k + 1).map(|n| n.point.t);
        let on_grid = |t0: f64| {
            let k = ((t - t0) / 0.5).round();
            k >= 1.0 && (t - (t0 + 0.5 * k)).abs() <= 1e-9 * t.max(1.0)
        };
        // A record is on its integration's grid, or an integration's start or end.
        let boundary =
            starts.iter().any(|&e| (t - e).abs() < 1e-9) || next.is_none_or(|n| n > t + 0.5);
        if r.phase <= 3 {
            assert!(
                on_grid(start_of(t)) || boundary || next == Some(t),
                "t = {t} s"
            );
        }
    }
    // About one sample per 0.5 s through the stage 2 burn; a handful after.
    let sampled: usize = per_phase[..4].iter().sum();
    let t2 = starts.iter().copied().filter(|&t| t > 0.0).nth(3).unwrap();
    assert!(sampled as f64 >= t2 / 0.5, "{sampled} samples to {t2} s");
    for (k, &n) in per_phase.iter().enumerate().skip(4) {
        assert!(n <= 4, "phase {k}: {n} records");
    }
    // The last grid sample before each sampled integration's end is weighted by its distance.
    assert!(!flight.tapered.is_empty());
    for &(i, w) in &flight.tapered {
        assert!((0.0..1.0).contains(&w) && flight.records[i].phase <= 3);
    }
}

#[test]
fn minotaur_on_dormand_prince_converges_to_the_rk4_files_optimum() {
    // minotaur_v_mto_dp (q and alpha limits on the 0.5 s path grid) against minotaur_v_mto (RK4
    // 0.5 s, limits at every step): both converge, to payloads 0.4 g apart (402.20111 and
    // 402.20071 kg), which the two discretizations and the two samplings of the limits (the
    // same spacing, at other times) account for. The Dormand-Prince optimum's own error, the
    // first-order change when its tolerance is divided by 10, is far below that bound.
    let (a, b) = (load("minotaur_v_mto.toml"), load("minotaur_v_mto_dp.toml"));
    let (fa, fb) = (a.formulation.unwrap(), b.formulation.unwrap());
    let (oa, ob) = (optimize(&a.mission, &fa), optimize(&b.mission, &fb));
    for (o, f) in [(&oa, &fa), (&ob, &fb)] {
        assert_eq!(
            o.result.status,
            SqpStatus::Converged,
            "{}",
            o.result.message
        );
        assert!(o.result.kkt_optimality <= f.settings.optimality_tolerance.unwrap());
        assert!(o.result.max_violation <= f.settings.feasibility_tolerance.unwrap());
    }
    let (va, vb) = (oa.objective_value(), ob.objective_value());
    let tight = tightened(&b.mission, 10.0);
    let eb = optimum_error(&ob, &fb, &tight, 1.0);
    assert!(eb.abs() < 1e-3, "Dormand-Prince's own error {eb:.3e} kg");
    // 402.201 kg either way, within a gram.
    assert!((va - vb).abs() < 1e-3, "{vb} kg vs RK4's {va} kg");
}

#[test]
fn a_pitch_knot_perturbation_resumes_at_the_kink_before_it_as_if_flown_from_launch() {
    // delta_iii_dp as the optimizer flies it: its integrations end at the pitch knots, and a
    // flight whose knot k moved is resumed at knot k - 1 (linear interpolation: nothing before
    // it changes). It ends as the same flight from launch on the same grid does.
    let p = load("delta_iii_dp.toml");
    let s = Shooting::new(&p.mission, p.formulation.as_ref().unwrap()).unwrap();
    let x0 = s.initial();
    let m0 = s.mission(&x0, true).unwrap();
    assert!(m0.split_at_kinks);
    let nominal = mission::fly_replaying(&m0, &mission::fly_recording(&m0, 0), 0);
    let knots = [
        0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 115.0, 130.0,
    ];
    for k in [2, 5, 12] {
        let mut x = x0.clone();
        x[k] += 0.5;
        let m = s.mission(&x, true).unwrap();
        let resumed = mission::fly_near_from(&m, &nominal, 0, knots[k - 1]);
        let launched = mission::fly_near(&m, &nominal, 0);
        assert_eq!(resumed.status, mission::Status::Completed);
        assert_eq!(resumed.records.len(), launched.records.len(), "knot {k}");
        let (a, b) = (resumed.last().unwrap(), launched.last().unwrap());
        assert_eq!(a.point.t.to_bits(), b.point.t.to_bits(), "knot {k}");
        assert_eq!(a.point.x.mass_kg.to_bits(), b.point.x.mass_kg.to_bits());
        assert_eq!(a.point.x.r_m.to_bits(), b.point.x.r_m.to_bits(), "knot {k}");
        // And it did move the flight.
        let n = nominal.flight.last().unwrap();
        assert!(a.point.x.r_m != n.point.x.r_m || a.point.t != n.point.t);
    }
}

#[test]
fn a_polynomial_tables_perturbation_flies_its_whole_phase_as_if_flown_from_launch() {
    // orbit_raise_polynomial: each pitch value moves the cubic over its whole burn, so a flight
    // with one value moved is not resumed at the knot before it (as a linear table's is) but
    // flown from its phase's start: the same bits as the flight from launch.
    let p = load("orbit_raise_polynomial.toml");
    let s = Shooting::new(&p.mission, p.formulation.as_ref().unwrap()).unwrap();
    let y0 = s.scale(&s.initial());
    let nominal = s.evaluate(&y0).unwrap();
    let bits = |e: &Evaluation| {
        std::iter::once(e.objective)
            .chain(e.eq.iter().copied())
            .map(f64::to_bits)
            .collect::<Vec<_>>()
    };
    // Variables 3 to 10: burn 1's and burn 2's 4 knots.
    for k in 3..11 {
        let mut y = y0.clone();
        y[k] += 1e-3;
        let resumed = s.evaluate_perturbed(&y, &y0).unwrap();
        let launched = s.evaluate(&y).unwrap();
        assert_eq!(bits(&resumed), bits(&launched), "variable {k}");
        assert_ne!(bits(&resumed), bits(&nominal), "variable {k} moved nothing");
    }
}

#[test]
fn a_dormand_prince_run_resumed_from_its_checkpoint_ends_as_the_uninterrupted_one() {
    // minotaur_v_mto_dp chooses its steps afresh at its first accepted point (the start's steps
    // are 10 times too coarse there); a run stopped after 5 iterations and resumed from its
    // checkpoint must fly on those steps again, and end bit for bit as one run does.
    let p = load("minotaur_v_mto_dp.toml");
    let f = p.formulation.clone().unwrap();
    let dir = std::env::temp_dir().join(format!("ascent-dp-checkpoint-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |f: &optimizer::formulation::Formulation, checkpoint: bool| {
        let options = optimizer::Options {
            checkpoint_dir: checkpoint.then_some(dir.as_path()),
            ..Default::default()
        };
        optimizer::optimize(&p.mission, f, options).expect("optimizer runs")
    };
    let full = run(&f, false);
    let mut short = f.clone();
    short.settings.max_iterations = Some(5);
    let part = run(&short, true);
    assert_eq!(part.result.status, SqpStatus::IterationLimit);
    let resumed = run(&f, true);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        resumed.result.status, full.result.status,
        "{}",
        resumed.result.message
    );
    assert_eq!(resumed.result.iterations, full.result.iterations);
    assert_eq!(resumed.result.evaluations, full.result.evaluations);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&resumed.design), bits(&full.design));
}
