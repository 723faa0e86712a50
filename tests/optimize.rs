//! The optimizer on problems whose optima do not come from our code.

use ascent::integrators::Vector;
use ascent::optimizer::{self, sqp::SqpStatus};
use ascent::problem;
use std::path::Path;

/// Flat-earth vacuum ascent with constant thrust T and mass flow mdot, steered by
/// tan(theta) = a - b t, flown by an RK4 written here (independent of the crate's integrators).
/// Returns (altitude, vertical speed, horizontal speed) at tf.
fn fly_linear_tangent(a: f64, b: f64, tf: f64) -> [f64; 3] {
    let (g, thrust, m0) = (9.80665, 2.0e5, 1.0e4);
    let mdot = thrust / (9.80665 * 300.0);
    let f = |t: f64, s: [f64; 3]| {
        let th = (a - b * t).atan();
        let acc = thrust / (m0 - mdot * t);
        [s[1], acc * th.sin() - g, acc * th.cos()]
    };
    let n = 20_000;
    let h = tf / n as f64;
    let mut s = [0.0; 3];
    for k in 0..n {
        let t = k as f64 * h;
        let add =
            |s: [f64; 3], k: [f64; 3], c: f64| [s[0] + c * k[0], s[1] + c * k[1], s[2] + c * k[2]];
        let k1 = f(t, s);
        let k2 = f(t + h / 2.0, add(s, k1, h / 2.0));
        let k3 = f(t + h / 2.0, add(s, k2, h / 2.0));
        let k4 = f(t + h, add(s, k3, h));
        for i in 0..3 {
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    s
}

/// Indirect solution: with the costates of the minimum-time problem the steering is linear
/// tangent (Bryson & Ho sec. 2.7), leaving (a, b, tf) to meet the three terminal conditions;
/// Newton's method on them.
fn indirect_solution() -> (f64, f64, f64) {
    let target = [40_000.0, 0.0, 2_500.0];
    let residual = |p: [f64; 3]| {
        let s = fly_linear_tangent(p[0], p[1], p[2]);
        [
            (s[0] - target[0]) / 1e4,
            (s[1] - target[1]) / 1e3,
            (s[2] - target[2]) / 1e3,
        ]
    };
    let mut p = [1.5, 0.02, 100.0];
    for _ in 0..50 {
        let r = residual(p);
        if r.iter().all(|v| v.abs() < 1e-13) {
            break;
        }
        let mut j = [[0.0; 3]; 3];
        for k in 0..3 {
            let mut q = p;
            let d = 1e-7 * p[k].abs().max(1e-3);
            q[k] += d;
            let rq = residual(q);
            for i in 0..3 {
                j[i][k] = (rq[i] - r[i]) / d;
            }
        }
        let dp = solve3(j, [-r[0], -r[1], -r[2]]);
        for k in 0..3 {
            p[k] += dp[k];
        }
    }
    let r = residual(p);
    assert!(
        r.iter().all(|v| v.abs() < 1e-10),
        "indirect shooting did not converge: {r:?}"
    );
    (p[0], p[1], p[2])
}

/// Cramer's rule for a 3x3 system.
fn solve3(m: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    let mut x = [0.0; 3];
    for k in 0..3 {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = b[i];
        }
        x[k] = det(mk) / d;
    }
    x
}

/// Optimize a loaded problem as `ascent optimize` does, from `start` or the file's design.
fn optimize_from(
    p: &problem::Problem,
    checkpoint_dir: Option<&Path>,
) -> Result<optimizer::Optimum, optimizer::OptimizeError> {
    let options = optimizer::Options {
        checkpoint_dir,
        ..Default::default()
    };
    optimizer::optimize(
        &p.mission,
        p.formulation.as_ref().expect("[optimize]"),
        options,
    )
}

fn problem(name: &str) -> problem::Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
    problem::load(&path).expect("shipped problem loads")
}

#[test]
fn flat_earth_pitch_table_optimum_is_the_linear_tangent_law() {
    let (a, b, tf) = indirect_solution();
    let opt =
        optimize_from(&problem("flat_earth_linear_tangent.toml"), None).expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );
    // A bound from our own runs, not from a published count: its QP steps outgrew what the search
    // accepts near feasibility (iterations 10 to 24), and before the quasi-Newton matrix restarted
    // there it took 97 iterations (35 since).
    let iterations = opt.result.iterations;
    assert!(iterations < 50, "{iterations} iterations");
    let t_opt = opt.flight.last().unwrap().point.t;
    // The pitch table is piecewise linear, so it can only approach the linear-tangent minimum
    // from above; the issue asks for 0.1 %.
    assert!(
        t_opt >= tf * (1.0 - 1e-5),
        "optimum {t_opt} s beats the analytic minimum {tf} s"
    );
    assert!(
        (t_opt - tf).abs() / tf < 1e-3,
        "minimum time {t_opt} s vs indirect {tf} s"
    );
    // Knots inside the burn follow tan(theta) = a - b t. Between knots 6 s apart a straight line
    // departs from the law by up to ~0.3 deg (its curvature), which the optimum spreads over the
    // knots, and the minimum time is flat to such errors; so 0.5 deg at every knot before tf - 6 s.
    let knots: Vec<f64> = (0..16).map(|k| 6.0 * k as f64).collect();
    for (k, t) in knots.iter().enumerate() {
        let law = (a - b * t).atan().to_degrees();
        let got = opt.design[k];
        assert!(
            (got - law).abs() < 0.5,
            "knot {t} s: {got} deg vs linear tangent {law} deg"
        );
    }
}

#[test]
fn flat_earth_linear_tangent_law_optimum_is_the_indirect_solution() {
    // The same problem steered by the law tan(theta) = tan(theta0) + rate t itself, on
    // Dormand-Prince 1e-12: the optimum is the indirect solution's (a = tan(theta0), b = -rate),
    // to the accuracy of the two integrations (the indirect one is RK4 with 20,000 steps, its
    // error ~(5 ms)^4 relative) and of the terminal conditions (1e-9 scaled).
    let (a, b, tf) = indirect_solution();
    let opt = optimize_from(&problem("flat_earth_linear_tangent_law.toml"), None)
        .expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );
    assert!(opt.result.kkt_optimality <= 1e-5 && opt.result.max_violation <= 1e-9);
    let t_opt = opt.flight.last().unwrap().point.t;
    assert!(
        (t_opt - tf).abs() / tf < 1e-8,
        "minimum time {t_opt} s vs indirect {tf} s"
    );
    let (theta0, rate) = (opt.design[0], opt.design[1]);
    assert!(
        (theta0.to_radians().tan() - a).abs() < 1e-6 * a.abs(),
        "tan(theta0) = {} vs a = {a}",
        theta0.to_radians().tan()
    );
    assert!(
        (rate + b).abs() < 1e-6 * b.abs(),
        "rate {rate} vs -b = {}",
        -b
    );
    // Three numbers instead of 22: a few iterations, not the table's dozens.
    assert!(
        opt.result.iterations <= 15,
        "{} iterations",
        opt.result.iterations
    );
}

#[test]
fn minotaur_iterates_are_bit_identical_with_one_two_and_three_threads() {
    // Its later-phase variables resume the nominal flight, whichever thread flew it.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("max_iterations = 100", "max_iterations = 12");
    let p = problem::parse(&text, "minotaur_12.toml").unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| optimize_from(&p, None).expect("optimizer runs"))
    };
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    // Every iteration: its numbers, step and evaluations (12 iterations include second-order
    // corrections and backtracked steps, which spare threads fly ahead).
    let history = |r: &ascent::optimizer::sqp::SqpResult| {
        r.history
            .iter()
            .map(|h| {
                let mut v = bits(&[h.objective, h.max_violation, h.kkt, h.step, h.merit]);
                v.extend([h.evaluations, u64::from(h.corrected)]);
                v
            })
            .collect::<Vec<_>>()
    };
    let one = run(1);
    assert_eq!(one.result.iterations, 12);
    assert!(one.result.history.iter().any(|h| h.corrected));
    assert!(one.result.history.iter().any(|h| h.step < 1.0));
    for threads in [2, 3] {
        let other = run(threads);
        assert_eq!(bits(&one.design), bits(&other.design), "{threads} threads");
        assert_eq!(bits(&one.result.ineq), bits(&other.result.ineq));
        assert_eq!(history(&one.result), history(&other.result));
        assert_eq!(one.result.evaluations, other.result.evaluations);
    }
}

#[test]
fn optimum_is_bit_identical_with_one_and_two_threads() {
    let p = problem("flat_earth_linear_tangent.toml");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| optimize_from(&p, None).expect("optimizer runs"))
    };
    let (one, two) = (run(1), run(2));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.design), bits(&two.design));
    assert_eq!(one.result.iterations, two.result.iterations);
    assert_eq!(one.result.evaluations, two.result.evaluations);
    let hist = |r: &ascent::optimizer::sqp::SqpResult| {
        r.history
            .iter()
            .map(|h| {
                (
                    h.objective.to_bits(),
                    h.max_violation.to_bits(),
                    h.kkt.to_bits(),
                )
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(hist(&one.result), hist(&two.result));
}

#[test]
fn two_burn_transfer_circularizes_at_13200_km_near_the_hohmann_propellant() {
    let p = problem("leo_meo_two_burn.toml");
    let opt = optimize_from(&p, None).expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );
    let end = opt.flight.last().unwrap().point.clone();
    assert!(end.orbit().e < 1e-4, "e = {}", end.orbit().e);
    assert!(
        (end.orbit().a_m - 13.2e6).abs() < 1e3,
        "a = {} m",
        end.orbit().a_m
    );
    // Impulsive Hohmann 8530 -> 13200 km (mu 3.986e14 as the file) and the rocket equation at
    // Isp 270 s back from the file's final 1000 kg: the least any two-burn transfer can burn.
    // Finite 2 kN burns lose a little to gravity; the issue bounds the loss at 1 %.
    let mu = 3.986e14;
    let (dv1, dv2) = ascent::orbit::hohmann_dv(mu, 8530e3, 13200e3);
    let hohmann = 1000.0 * (((dv1 + dv2) / (9.80665 * 270.0)).exp() - 1.0);
    let used = opt.flight.propellant_used_kg;
    assert!((end.x.mass_kg - 1000.0).abs() < 1e-9, "{}", end.x.mass_kg);
    assert!(
        used > hohmann,
        "{used} kg beats the impulsive bound {hohmann} kg"
    );
    assert!(used < 1.01 * hohmann, "{used} kg vs Hohmann {hohmann} kg");
}

#[test]
fn minotaur_payload_optimum_meets_every_constraint_and_reflies_from_its_written_design() {
    let p = problem("minotaur_v_mto.toml");
    let opt = optimize_from(&p, None).expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );
    // The numbers behind the status: the file's tolerances, 1e-6 on the scaled KKT residual and
    // on the scaled violation.
    let tol = 1e-6;
    assert!(
        opt.result.kkt_optimality <= tol,
        "KKT {}",
        opt.result.kkt_optimality
    );
    assert!(
        opt.result.complementarity <= tol,
        "{}",
        opt.result.complementarity
    );
    assert!(
        opt.result.eq.iter().all(|c| c.abs() <= tol),
        "terminal miss {:?}",
        opt.result.eq
    );
    assert!(
        opt.result.ineq.iter().all(|c| *c <= tol),
        "limit exceeded {:?}",
        opt.result.ineq
    );
    // The target orbit itself, 13,000 x 19,000 km altitude (seed 000 line 2151): within the
    // 1e-6 scaled tolerance times the 100 km scale, i.e. 0.1 m.
    let end = opt.flight.last().unwrap().point.clone();
    let surface = opt.mission.env.earth.reference_radius();
    assert!((end.orbit().apoapsis_radius_m - surface - 19.0e6).abs() < 0.1);
    assert!((end.orbit().periapsis_radius_m - surface - 13.0e6).abs() < 0.1);
    // At least one of the dynamic-pressure and angle-of-attack limits binds at the optimum.
    let (_, names) = opt.shooting.constraint_names(
        &opt.mission
            .phases
            .iter()
            .map(|p| p.name.clone())
            .collect::<Vec<_>>(),
    );
    let active: Vec<&String> = names
        .iter()
        .zip(&opt.result.ineq)
        .filter(|(_, c)| **c > -1e-4)
        .map(|(n, _)| n)
        .collect();
    assert!(!active.is_empty(), "no path limit is active");
    // Re-simulate from the optimum written as a problem file: same payload, same orbit.
    let text =
        problem::optimum_toml(&p, &opt.shooting.start, &opt.design).expect("optimum serializes");
    let again = problem::parse(&text, "optimum.toml").expect("optimum file is valid");
    assert_eq!(again.mission.vehicle.payload_mass_kg, opt.design[0]);
    let flight = ascent::mission::fly(&again.mission);
    assert_eq!(flight.status, ascent::mission::Status::Completed);
    let e2 = flight.last().unwrap().point.clone();
    assert_eq!(
        e2.x.mass_kg.to_bits(),
        end.x.mass_kg.to_bits(),
        "final mass differs"
    );
    assert!((e2.orbit().apoapsis_radius_m - end.orbit().apoapsis_radius_m).abs() < 1e-6);
    // The limits hold at every integrator step of the optimum flown: q <= 82 kPa, and the alpha
    // limit as the file states it (|alpha| <= 8 deg where q > 6 kPa; between 4 and 6 kPa the
    // gate ramps in, w (|alpha| - 8) - (1 - w) <= 0 with w = 3s^2 - 2s^3, s = (q/5 kPa - 0.8)/0.4).
    let every_step = ascent::mission::fly(&opt.shooting.mission(&opt.design, true).unwrap());
    for r in &every_step.records {
        let (q, alpha) = (r.point.f.q_pa, r.point.f.alpha_rad.to_degrees().abs());
        assert!(q <= 82.0e3, "q {q} Pa at t = {}", r.point.t);
        let s = ((q / 5.0e3 - 0.8) / 0.4).clamp(0.0, 1.0);
        let w = s * s * (3.0 - 2.0 * s);
        assert!(
            w * (alpha - 8.0) - (1.0 - w) <= 1e-9,
            "alpha {alpha} deg at q {q} Pa"
        );
    }
    // The smooth aggregate of the limits costs little: the optimum under the per-phase maxima
    // (the earlier formulation, which stalled at KKT 6e-2) was 402.215 kg.
    assert!(
        opt.design[0] > 402.215 - 0.1,
        "payload {} kg",
        opt.design[0]
    );
    // Seed 000 (line 2152) expects "400+ kg" to this orbit from the real vehicle; our motor data
    // are partly estimated (see the file), so only the class is checked: 300 to 600 kg.
    assert!(
        (300.0..600.0).contains(&opt.design[0]),
        "payload {} kg",
        opt.design[0]
    );
}

/// Leaving the steering tables out lets ascent build the starting design itself (alpha 0, pitch
/// from a gravity-turn flight), and the file's own settings converge from it.
#[test]
fn minotaur_converges_from_the_built_default_start() {
    let opt = optimize_from(&problem("minotaur_v_mto.toml"), None).expect("optimizer runs");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let auto = text
        .replace(", alpha_deg = [0.0, -18.0, -18.0, 0.0] }", " }")
        .replace(", pitch_deg = [10.0, 0.0] }", " }")
        .replace(", pitch_deg = [0.0, 0.0] }", " }");
    assert_eq!(
        auto.matches("_deg = [").count() + 3,
        text.matches("_deg = [").count()
    );
    let auto = problem::parse(&auto, "minotaur_auto.toml").expect("tables may be left out");
    let from_default = optimize_from(&auto, None).expect("optimizer runs");
    assert_eq!(
        from_default.result.status,
        SqpStatus::Converged,
        "{}",
        from_default.result.message
    );
    // The file's tolerances (optimality 1e-6, feasibility 1e-6).
    assert!(from_default.result.kkt_optimality <= 1e-6);
    assert!(from_default.result.max_violation <= 1e-6);
    let rel = (from_default.design[0] - opt.design[0]).abs() / opt.design[0];
    assert!(
        rel < 1e-4,
        "payload {} kg from the default start vs {} kg",
        from_default.design[0],
        opt.design[0]
    );
}

#[test]
fn perturbed_late_phase_variables_resume_the_nominal_flight_with_the_same_bits() {
    use ascent::optimizer::shooting::Shooting;
    let p = problem("minotaur_v_mto.toml");
    let s = Shooting::new(&p.mission, p.formulation.as_ref().unwrap()).expect("design builds"); // flies the start from launch
    let x0 = s.initial();
    for name in [
        "phases.stage3_ignition.steering.pitch_deg[1]",
        "phases.stage4_ignition.steering.pitch_deg[0]",
        "phases.stage2_ignition.steering.alpha_deg[2]",
    ] {
        let i = s.variables().iter().position(|v| v.name == name).unwrap();
        let mut x = x0.clone();
        x[i] += 0.01;
        let (_, resumed) = s.fly_perturbed(&x, &x0).expect("flies");
        let full = ascent::mission::fly(&s.mission(&x, true).unwrap());
        assert_eq!(resumed.records.len(), full.records.len(), "{name}");
        for (a, b) in resumed.records.iter().zip(&full.records) {
            assert_eq!(a.point.t.to_bits(), b.point.t.to_bits(), "{name}");
            for k in 0..5 {
                let (xa, xb) = (a.point.x.component(k), b.point.x.component(k));
                assert_eq!(xa.to_bits(), xb.to_bits(), "{name}");
            }
        }
        assert_eq!(resumed.events, full.events);
        // It really changed the flight after the resume point.
        let nominal = ascent::mission::fly(&s.mission(&x0, true).unwrap());
        assert_ne!(
            nominal.last().unwrap().point.x.r_m.to_bits(),
            full.last().unwrap().point.x.r_m.to_bits()
        );
    }
}

#[test]
fn a_design_resumed_from_an_older_kept_flight_flies_the_same_bits() {
    use ascent::optimizer::shooting::Shooting;
    let p = problem("minotaur_v_mto.toml");
    let s = Shooting::new(&p.mission, p.formulation.as_ref().unwrap()).expect("design builds");
    let x0 = s.initial();
    // Another design flown from launch after the start: kept too, and newer.
    let mut other = x0.clone();
    other[0] += 1.0;
    s.fly(&other).expect("flies");
    let i = s
        .variables()
        .iter()
        .position(|v| v.name == "phases.stage4_ignition.steering.pitch_deg[0]")
        .unwrap();
    let mut x = x0.clone();
    x[i] += 0.01;
    let (_, resumed) = s.fly(&x).expect("flies");
    let full = ascent::mission::fly(&s.mission(&x, true).unwrap());
    assert_eq!(resumed.records.len(), full.records.len());
    for (a, b) in resumed.records.iter().zip(&full.records) {
        assert_eq!(a.point.t.to_bits(), b.point.t.to_bits());
        for k in 0..5 {
            assert_eq!(
                a.point.x.component(k).to_bits(),
                b.point.x.component(k).to_bits()
            );
        }
    }
    assert_eq!(resumed.events, full.events);
}

#[test]
fn an_interrupted_optimization_resumes_from_its_checkpoint_to_the_same_optimum() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/leo_meo_two_burn.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let full = problem::parse(&text, "two_burn.toml").unwrap();
    let cut = problem::parse(
        &text.replace("max_iterations = 100", "max_iterations = 1"),
        "cut.toml",
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let straight = optimize_from(&full, None).unwrap();
    // "Killed" after one iteration: the checkpoint stays behind; the rerun picks it up.
    let first = optimize_from(&cut, Some(dir.path())).unwrap();
    assert_eq!(first.result.status, SqpStatus::IterationLimit);
    let resumed = optimize_from(&full, Some(dir.path())).unwrap();
    assert_eq!(
        resumed.result.status,
        SqpStatus::Converged,
        "{}",
        resumed.result.message
    );
    assert_eq!(resumed.result.iterations, straight.result.iterations);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&resumed.design), bits(&straight.design));
}

#[test]
fn linear_tangent_problem_converges_from_the_built_starting_design_too() {
    // Without pitch values ascent builds the start itself: from rest a gravity turn would rise
    // vertically for ever, so the pitch starts as a ramp from 90 deg down to 0, timed so that
    // the flight reaches its end.
    let (_, _, tf) = indirect_solution();
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/flat_earth_linear_tangent.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let start = text.find(", pitch_deg = [").unwrap();
    let end = start + text[start..].find(']').unwrap() + 1;
    let auto = format!("{}{}", &text[..start], &text[end..]);
    let p = problem::parse(&auto, "lt_auto.toml").expect("pitch_deg may be left out");
    let opt = optimize_from(&p, None).expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );
    // The file's tolerances: optimality 1e-5, feasibility 1e-9.
    assert!(opt.result.kkt_optimality <= 1e-5 && opt.result.max_violation <= 1e-9);
    let t_opt = opt.flight.last().unwrap().point.t;
    assert!(
        (t_opt - tf).abs() / tf < 1e-3,
        "minimum time {t_opt} s vs indirect {tf} s"
    );
}

/// The largest gated, scaled alpha excess w (|alpha| - 8 deg) - (1 - w) over the air phases'
/// integrator steps of `opt`'s optimum (the limit of minotaur_v_mto.toml, scale 1 deg).
fn largest_alpha_excess(opt: &optimizer::Optimum) -> f64 {
    let flight = ascent::mission::fly(&opt.shooting.mission(&opt.design, true).unwrap());
    flight
        .records
        .iter()
        .filter(|r| r.phase <= 3)
        .map(|r| {
            let s = ((r.point.f.q_pa / 5.0e3 - 0.8) / 0.4).clamp(0.0, 1.0);
            let w = s * s * (3.0 - 2.0 * s);
            w * (r.point.f.alpha_rad.to_degrees().abs() - 8.0) - (1.0 - w)
        })
        .fold(f64::MIN, f64::max)
}

#[test]
fn windowed_alpha_envelopes_relax_one_per_phase_towards_the_plain_maximum() {
    // Each window's envelope is the Kreisselmeier-Steinhauser sum over a subset of the phase's
    // samples at weights at most theirs, so it is never above the phase's envelope, and never
    // below the largest sample at full weight in its window: the 16-window problem lies between
    // the one-envelope problem and the plain maximum, and so does its optimum (a relaxation
    // ordering, not a figure of ours). The plain maximum's 402.215 kg is our own earlier run of
    // that formulation, which stalled at KKT 6e-2 (docs/problem-format.md, "Path limits"): an
    // upper bound only as far as that run came near its optimum. Both meet the limit at every
    // integrator step.
    let windowed = problem("minotaur_v_mto.toml");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let one = problem::parse(
        &text.replace("windows = 16", "windows = 1"),
        "one_window.toml",
    )
    .unwrap();
    let (ow, o1) = (
        optimize_from(&windowed, None).unwrap(),
        optimize_from(&one, None).unwrap(),
    );
    for o in [&ow, &o1] {
        assert_eq!(
            o.result.status,
            SqpStatus::Converged,
            "{}",
            o.result.message
        );
        assert!(o.result.kkt_optimality <= 1e-6 && o.result.max_violation <= 1e-6);
        let g = largest_alpha_excess(o);
        assert!(g <= 1e-6, "alpha over its limit by {g} deg");
    }
    let (pw, p1) = (ow.design[0], o1.design[0]);
    // 402.201 against 402.177 kg: the windows recover most of the 38 g the one envelope costs.
    assert!(
        p1 + 0.01 < pw && pw < 402.215,
        "payload {pw} kg with windows, {p1} kg without"
    );
}

#[test]
fn a_knot_a_sliver_after_the_start_changes_neither_the_run_nor_its_optimum() {
    // The orbit raise's first pitch knot at 1e-30 s instead of 0 (a fuzzed file): the grid
    // recorded on that sliver of the burn sent the replay's search for its next point through
    // 1e20 points, and the optimization never ended. Moving a knot by 1e-30 s moves nothing a
    // flight can resolve, so the optimum is the shipped file's to the optimizer's tolerance.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/orbit_raise_polynomial.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let from = "time_s = [0.0, 650.0";
    assert_eq!(text.matches(from).count(), 1);
    let moved = text.replacen(from, "time_s = [1e-30, 650.0", 1);
    let (sent, received) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let shipped = optimize_from(&problem("orbit_raise_polynomial.toml"), None).unwrap();
        let p = problem::parse(&moved, "orbit_raise_polynomial").expect("the moved knot loads");
        let _ = sent.send((shipped, optimize_from(&p, None).unwrap()));
    });
    let (shipped, moved) = received
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("both optimizations end within 60 s");
    assert_eq!(
        moved.result.status,
        SqpStatus::Converged,
        "{}",
        moved.result.message
    );
    let (a, b) = (
        shipped.flight.propellant_used_kg,
        moved.flight.propellant_used_kg,
    );
    assert!((a - b).abs() <= 1e-6 * a, "{a} kg against {b} kg");
}
