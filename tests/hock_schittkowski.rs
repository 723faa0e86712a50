//! SQP tests on problems of Hock & Schittkowski, "Test Examples for Nonlinear
//! Programming Codes", Lecture Notes in Economics and Mathematical Systems 187,
//! Springer, 1981 (problem numbers and published optima cited per test), plus
//! failure handling, determinism, checkpoints and finite differences.

use approx::assert_relative_eq;
use ascent::optimizer::fd::{derivatives, FdKind, FdSettings};
use ascent::optimizer::nlp::{EvalError, Evaluation, Nlp};
use ascent::optimizer::sqp::{
    solve, CheckpointSettings, SqpError, SqpResult, SqpSettings, SqpStatus,
};

const INF: f64 = f64::INFINITY;

/// A test problem given by closures.
struct Problem<F: Fn(&[f64]) -> Result<Evaluation, EvalError> + Sync> {
    n: usize,
    m_eq: usize,
    m_in: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
    eval: F,
}

impl<F: Fn(&[f64]) -> Result<Evaluation, EvalError> + Sync> Nlp for Problem<F> {
    fn num_vars(&self) -> usize {
        self.n
    }
    fn num_eq(&self) -> usize {
        self.m_eq
    }
    fn num_ineq(&self) -> usize {
        self.m_in
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.lower.clone(), self.upper.clone())
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvalError> {
        (self.eval)(x)
    }
}

fn ev(objective: f64, eq: Vec<f64>, ineq: Vec<f64>) -> Result<Evaluation, EvalError> {
    Ok(Evaluation {
        objective,
        eq,
        ineq,
    })
}

/// HS071: min x1 x4 (x1 + x2 + x3) + x3 s.t. x1 x2 x3 x4 >= 25,
/// x1^2 + x2^2 + x3^2 + x4^2 = 40, 1 <= x <= 5.
fn hs071() -> Problem<impl Fn(&[f64]) -> Result<Evaluation, EvalError> + Sync> {
    Problem {
        n: 4,
        m_eq: 1,
        m_in: 1,
        lower: vec![1.0; 4],
        upper: vec![5.0; 4],
        eval: |x: &[f64]| {
            ev(
                x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
                vec![x.iter().map(|v| v * v).sum::<f64>() - 40.0],
                vec![25.0 - x[0] * x[1] * x[2] * x[3]],
            )
        },
    }
}

const HS071_F: f64 = 17.0140173;
const HS071_X: [f64; 4] = [1.0, 4.7429994, 3.8211503, 1.3794082];

fn central() -> SqpSettings {
    SqpSettings {
        fd: FdSettings::central(),
        ..SqpSettings::default()
    }
}

fn print(name: &str, r: &SqpResult) {
    println!(
        "{name}: {:?} ({}) f = {:.10} x = {:?} iters {} evals {} kkt {:.2e} viol {:.2e}",
        r.status,
        r.message,
        r.objective,
        r.x,
        r.iterations,
        r.evaluations,
        r.kkt_optimality,
        r.max_violation
    );
}

fn assert_optimum(r: &SqpResult, f: f64, x: &[f64], f_rel: f64, x_tol: f64) {
    assert_eq!(r.status, SqpStatus::Converged, "{}", r.message);
    assert_relative_eq!(r.objective, f, max_relative = f_rel);
    for (a, b) in r.x.iter().zip(x) {
        assert!((a - b).abs() <= x_tol, "x = {:?}, expected {x:?}", r.x);
    }
    assert!(r.max_violation <= 1e-6);
}

/// HS071 from the published start x0 = (1, 5, 5, 1): f* = 17.0140173,
/// x* = (1, 4.7429994, 3.8211503, 1.3794082).
#[test]
fn hs071_from_published_start() {
    for (name, settings) in [("forward", SqpSettings::default()), ("central", central())] {
        let r = solve(&hs071(), &[1.0, 5.0, 5.0, 1.0], &settings, None).unwrap();
        print(name, &r);
        assert_optimum(&r, HS071_F, &HS071_X, 1e-6, 1e-4);
        // One record per iteration; the last describes the final iterate.
        assert_eq!(r.history.len() as u64, r.iterations);
        let last = r.history.last().unwrap();
        assert_eq!(last.objective, r.objective);
        assert_eq!(last.step, 0.0);
        // x1 sits on its lower bound: its multiplier is negative.
        assert!(r.multipliers.bounds[0] < 0.0);
        assert!(r.multipliers.ineq[0] > 0.0);
    }
}

/// HS071 from x0 = (1, 1, 1, 1): the first linearization asks
/// 4 + 2 (d1 + d2 + d3 + d4) = 40, i.e. sum d = 18, while the bounds allow
/// d_i <= 4: the QP is infeasible and elastic mode must take over.
#[test]
fn hs071_elastic_start() {
    let r = solve(&hs071(), &[1.0; 4], &central(), None).unwrap();
    print("hs071 elastic", &r);
    println!("{}", ascent::optimizer::sqp::IterRecord::header());
    for h in &r.history {
        println!("{h}");
    }
    assert!(r.history[0].elastic, "first QP should be elastic");
    assert!(!r.history.last().unwrap().elastic);
    assert_optimum(&r, HS071_F, &HS071_X, 1e-6, 1e-4);
}

/// HS035 (inequality): min 9 - 8x1 - 6x2 - 4x3 + 2x1^2 + 2x2^2 + x3^2 + 2x1x2 + 2x1x3
/// s.t. x1 + x2 + 2x3 <= 3, x >= 0; x0 = (0.5, 0.5, 0.5);
/// f* = 1/9, x* = (4/3, 7/9, 4/9).
#[test]
fn hs035() {
    let p = Problem {
        n: 3,
        m_eq: 0,
        m_in: 1,
        lower: vec![0.0; 3],
        upper: vec![INF; 3],
        eval: |x: &[f64]| {
            ev(
                9.0 - 8.0 * x[0] - 6.0 * x[1] - 4.0 * x[2]
                    + 2.0 * x[0] * x[0]
                    + 2.0 * x[1] * x[1]
                    + x[2] * x[2]
                    + 2.0 * x[0] * x[1]
                    + 2.0 * x[0] * x[2],
                vec![],
                vec![x[0] + x[1] + 2.0 * x[2] - 3.0],
            )
        },
    };
    let r = solve(&p, &[0.5; 3], &central(), None).unwrap();
    print("hs035", &r);
    assert_optimum(
        &r,
        1.0 / 9.0,
        &[4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0],
        1e-6,
        1e-5,
    );
}

/// HS039 (equalities): min -x1 s.t. x2 - x1^3 - x3^2 = 0, x1^2 - x2 - x4^2 = 0;
/// x0 = (2, 2, 2, 2); f* = -1, x* = (1, 1, 0, 0).
#[test]
fn hs039() {
    let p = Problem {
        n: 4,
        m_eq: 2,
        m_in: 0,
        lower: vec![-INF; 4],
        upper: vec![INF; 4],
        eval: |x: &[f64]| {
            ev(
                -x[0],
                vec![
                    x[1] - x[0].powi(3) - x[2] * x[2],
                    x[0] * x[0] - x[1] - x[3] * x[3],
                ],
                vec![],
            )
        },
    };
    let r = solve(&p, &[2.0; 4], &central(), None).unwrap();
    print("hs039", &r);
    assert_optimum(&r, -1.0, &[1.0, 1.0, 0.0, 0.0], 1e-6, 1e-4);
}

/// HS007 (equality): min ln(1 + x1^2) - x2 s.t. (1 + x1^2)^2 + x2^2 - 4 = 0;
/// x0 = (2, 2); f* = -sqrt(3), x* = (0, sqrt(3)).
#[test]
fn hs007() {
    let p = Problem {
        n: 2,
        m_eq: 1,
        m_in: 0,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        eval: |x: &[f64]| {
            let a = 1.0 + x[0] * x[0];
            ev(a.ln() - x[1], vec![a * a + x[1] * x[1] - 4.0], vec![])
        },
    };
    let r = solve(&p, &[2.0, 2.0], &SqpSettings::default(), None).unwrap();
    print("hs007", &r);
    let s3 = 3.0_f64.sqrt();
    assert_optimum(&r, -s3, &[0.0, s3], 1e-6, 1e-4);
}

/// HS076 (inequalities): min x1^2 + 0.5x2^2 + x3^2 + 0.5x4^2 - x1x3 + x3x4 - x1 - 3x2 + x3 - x4
/// s.t. x1 + 2x2 + x3 + x4 <= 5, 3x1 + x2 + 2x3 - x4 <= 4, x2 + 4x3 >= 1.5, x >= 0;
/// x0 = (0.5, 0.5, 0.5, 0.5); f* = -4.681818181,
/// x* = (0.2727273, 2.090909, -0.26e-10, 0.5454545).
#[test]
fn hs076() {
    let p = Problem {
        n: 4,
        m_eq: 0,
        m_in: 3,
        lower: vec![0.0; 4],
        upper: vec![INF; 4],
        eval: |x: &[f64]| {
            ev(
                x[0] * x[0] + 0.5 * x[1] * x[1] + x[2] * x[2] + 0.5 * x[3] * x[3] - x[0] * x[2]
                    + x[2] * x[3]
                    - x[0]
                    - 3.0 * x[1]
                    + x[2]
                    - x[3],
                vec![],
                vec![
                    x[0] + 2.0 * x[1] + x[2] + x[3] - 5.0,
                    3.0 * x[0] + x[1] + 2.0 * x[2] - x[3] - 4.0,
                    1.5 - x[1] - 4.0 * x[2],
                ],
            )
        },
    };
    let r = solve(&p, &[0.5; 4], &central(), None).unwrap();
    print("hs076", &r);
    assert_optimum(
        &r,
        -4.681818181,
        &[0.2727273, 2.090909, 0.0, 0.5454545],
        1e-6,
        1e-5,
    );
}

/// Unconstrained Rosenbrock (HS001 without its bound): f* = 0 at (1, 1) from
/// (-1.2, 1); a QP with no constraint rows at all.
#[test]
fn rosenbrock_unconstrained() {
    let p = Problem {
        n: 2,
        m_eq: 0,
        m_in: 0,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        eval: |x: &[f64]| {
            ev(
                100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2),
                vec![],
                vec![],
            )
        },
    };
    let settings = SqpSettings {
        max_iters: 200,
        ..central()
    };
    let r = solve(&p, &[-1.2, 1.0], &settings, None).unwrap();
    print("rosenbrock", &r);
    assert_eq!(r.status, SqpStatus::Converged, "{}", r.message);
    assert!((r.x[0] - 1.0).abs() < 1e-4 && (r.x[1] - 1.0).abs() < 1e-4);
}

/// x1 + x2 >= 3 cannot hold in the box [0, 1]^2: the run must end Infeasible
/// with the smallest violation, 1, at x = (1, 1).
#[test]
fn infeasible_problem() {
    let p = Problem {
        n: 2,
        m_eq: 0,
        m_in: 1,
        lower: vec![0.0; 2],
        upper: vec![1.0; 2],
        eval: |x: &[f64]| ev(x[0] * x[0] + x[1] * x[1], vec![], vec![3.0 - x[0] - x[1]]),
    };
    let r = solve(&p, &[0.2, 0.3], &SqpSettings::default(), None).unwrap();
    print("infeasible", &r);
    match r.status {
        SqpStatus::Infeasible { violation } => assert!((violation - 1.0).abs() < 1e-6),
        ref s => panic!("expected Infeasible, got {s:?}: {}", r.message),
    }
    assert!(r.history.iter().all(|h| h.elastic));
}

/// Nonlinear infeasible: x1^2 + x2^2 <= 1 and x1 + x2 >= 3 are disjoint; the
/// least violation, 3 - sqrt(2), is at x = (1, 1) / sqrt(2) on the circle.
#[test]
fn infeasible_nonlinear_problem() {
    let p = Problem {
        n: 2,
        m_eq: 0,
        m_in: 2,
        lower: vec![-10.0; 2],
        upper: vec![10.0; 2],
        eval: |x: &[f64]| {
            ev(
                x[0] + 2.0 * x[1],
                vec![],
                vec![x[0] * x[0] + x[1] * x[1] - 1.0, 3.0 - x[0] - x[1]],
            )
        },
    };
    let r = solve(&p, &[0.0, 0.0], &SqpSettings::default(), None).unwrap();
    print("infeasible nonlinear", &r);
    match r.status {
        SqpStatus::Infeasible { violation } => {
            assert!((violation - (3.0 - 2.0_f64.sqrt())).abs() < 1e-4)
        }
        ref s => panic!("expected Infeasible, got {s:?}: {}", r.message),
    }
}

/// The first full step lands at x0 = 4, where the model fails: the line
/// search halves the step to the optimum (1.5, 0) of
/// min (x0 - 1.5)^2 + x1^2 s.t. x0 - x1 = 1.5.
#[test]
fn failed_trial_evaluation_shrinks_step() {
    let p = Problem {
        n: 2,
        m_eq: 1,
        m_in: 0,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        eval: |x: &[f64]| {
            if x[0] > 2.0 {
                return Err(EvalError::Failed(format!(
                    "propagation failed: ground impact at x0 = {}",
                    x[0]
                )));
            }
            ev(
                (x[0] - 1.5).powi(2) + x[1] * x[1],
                vec![x[0] - x[1] - 1.5],
                vec![],
            )
        },
    };
    let r = solve(&p, &[-1.0, -2.5], &SqpSettings::default(), None).unwrap();
    print("failed trial", &r);
    assert_optimum(&r, 0.0, &[1.5, 0.0], 1.0, 1e-6);
    assert_eq!(r.history[0].step, 0.5);
}

#[test]
fn failure_at_start_is_reported() {
    let p = Problem {
        n: 2,
        m_eq: 0,
        m_in: 0,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        eval: |_: &[f64]| -> Result<Evaluation, EvalError> {
            Err(EvalError::Failed(
                "propagation failed: ground impact at t = 12.3 s".to_string(),
            ))
        },
    };
    let r = solve(&p, &[0.0, 0.0], &SqpSettings::default(), None).unwrap();
    print("failure at start", &r);
    match &r.status {
        SqpStatus::EvaluationFailed { reason } => {
            assert!(reason.contains("starting point"), "{reason}");
            assert!(reason.contains("ground impact at t = 12.3 s"), "{reason}");
        }
        s => panic!("expected EvaluationFailed, got {s:?}"),
    }
    assert!(r.objective.is_nan());
    assert_eq!(r.iterations, 0);
    assert_eq!(r.evaluations, 1);
}

/// The forward-difference point of variable 1 fails, the backward one does not: the derivative
/// is taken backward and the run goes on to the unconstrained minimum (0, 1) of the feasible side.
#[test]
fn failed_forward_difference_is_retried_backward() {
    let p = Problem {
        n: 2,
        m_eq: 0,
        m_in: 0,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        eval: |x: &[f64]| {
            if x[1] > 1.0 {
                return Err(EvalError::Failed("ground impact".to_string()));
            }
            ev(x[0] * x[0] + (x[1] - 2.0).powi(2), vec![], vec![])
        },
    };
    let r = solve(&p, &[0.5, 0.5], &SqpSettings::default(), None).unwrap();
    assert!(r.x[1] <= 1.0 && r.x[1] > 0.99, "{:?} {:?}", r.x, r.status);
}

/// The start evaluates, but both difference points of variable 1 fail.
#[test]
fn finite_difference_failure_names_the_variable() {
    let p = Problem {
        n: 2,
        m_eq: 0,
        m_in: 0,
        lower: vec![-INF; 2],
        upper: vec![INF; 2],
        eval: |x: &[f64]| {
            if x[1] != 1.0 {
                return Err(EvalError::Failed(
                    "integrator step size underflow".to_string(),
                ));
            }
            ev(x[0] * x[0] + x[1] * x[1], vec![], vec![])
        },
    };
    let r = solve(&p, &[0.5, 1.0], &SqpSettings::default(), None).unwrap();
    match &r.status {
        SqpStatus::EvaluationFailed { reason } => {
            assert!(reason.contains("variable 1"), "{reason}");
            assert!(
                reason.contains("integrator step size underflow"),
                "{reason}"
            );
        }
        s => panic!("expected EvaluationFailed, got {s:?}"),
    }
}

/// min 0.75 (x0^2 + x1^2) s.t. x0 + x1 = 2: x* = (1, 1), f* = 1.5, multiplier -1.5. Every
/// point evaluates, but the perturbed evaluations of a base where `fragile` holds fail (a
/// nominal flight that completes while its perturbations, replayed on its steps, do not).
struct Fragile {
    fragile: fn(&[f64]) -> bool,
}

impl Nlp for Fragile {
    fn num_vars(&self) -> usize {
        2
    }
    fn num_eq(&self) -> usize {
        1
    }
    fn num_ineq(&self) -> usize {
        0
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![-INF; 2], vec![INF; 2])
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvalError> {
        ev(
            0.75 * (x[0] * x[0] + x[1] * x[1]),
            vec![x[0] + x[1] - 2.0],
            vec![],
        )
    }
    fn evaluate_perturbed(&self, x: &[f64], base: &[f64]) -> Result<Evaluation, EvalError> {
        if (self.fragile)(base) {
            return Err(EvalError::Failed(format!(
                "propagation failed: ground impact near x = {base:?}"
            )));
        }
        self.evaluate(x)
    }
}

const FRAGILE_START: [f64; 2] = [-2.0, 4.0];

/// From (-2, 4), on the constraint, the first QP step (B = I, half the curvature) overshoots to
/// (2.5, -0.5): sufficient decrease, but no derivatives beyond x0 = 2. The step is rejected
/// and halved, and the run converges to the optimum.
fn beyond_two() -> Fragile {
    Fragile {
        fragile: |x| x[0] > 2.0,
    }
}

#[test]
fn accepted_point_without_derivatives_is_rejected_and_the_step_shrunk() {
    for (name, settings) in [("forward", SqpSettings::default()), ("central", central())] {
        let r = solve(&beyond_two(), &FRAGILE_START, &settings, None).unwrap();
        print(name, &r);
        assert_optimum(&r, 1.5, &[1.0, 1.0], 1e-6, 1e-6);
        assert!(
            r.kkt_optimality <= 1e-6,
            "{name}: KKT {:e}",
            r.kkt_optimality
        );
        assert!(r.complementarity <= 1e-6, "{name}");
        assert!(
            (r.multipliers.eq[0] + 1.5).abs() <= 1e-5,
            "{name}: {:?}",
            r.multipliers
        );
        assert_eq!(r.history[0].step, 0.5, "{name}");
        assert!(r.x[0] <= 2.0);
    }
}

#[test]
fn rejection_path_is_bit_identical_across_thread_counts() {
    for settings in [SqpSettings::default(), central()] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| solve(&beyond_two(), &FRAGILE_START, &settings, None).unwrap())
        };
        let one = run(1);
        assert_eq!(one.status, SqpStatus::Converged);
        for threads in [2, 3] {
            assert_eq!(bits(&one), bits(&run(threads)), "{threads} threads");
        }
    }
}

/// No point but the start has derivatives: after ten rejections (the step down to 2^-9), or
/// once the step falls below min_step, the run ends `derivatives_failed` at the start.
#[test]
fn derivatives_failing_at_every_accepted_point_end_the_run() {
    let p = Fragile {
        fragile: |x| x != FRAGILE_START,
    };
    let short = SqpSettings {
        min_step: 0.1,
        ..SqpSettings::default()
    };
    for (settings, rejections, other) in [
        (SqpSettings::default(), 10, false),
        (central(), 10, false),
        (short, 4, true),
    ] {
        let r = solve(&p, &FRAGILE_START, &settings, None).unwrap();
        print("derivatives failing", &r);
        assert_eq!(r.status.name(), "derivatives_failed");
        let SqpStatus::DerivativesFailed { reason } = &r.status else {
            panic!("expected DerivativesFailed, got {:?}", r.status);
        };
        assert!(
            reason.contains(&format!(
                "finite differences failed at each of the {rejections} point(s)"
            )),
            "{reason}"
        );
        assert!(reason.contains("ground impact"), "{reason}");
        assert_eq!(reason.contains("no other step down to"), other, "{reason}");
        assert!(
            r.message.starts_with("derivatives failed: "),
            "{}",
            r.message
        );
        assert_eq!(r.x, FRAGILE_START);
        assert_eq!(r.iterations, 1);
    }
}

#[test]
fn bad_input_is_an_error() {
    let p = hs071();
    assert!(solve(&p, &[1.0; 3], &SqpSettings::default(), None).is_err());
    let bad = SqpSettings {
        opt_tol: -1.0,
        ..SqpSettings::default()
    };
    assert!(solve(&p, &[1.0; 4], &bad, None).is_err());
}

fn bits(r: &SqpResult) -> Vec<u64> {
    let mut v: Vec<u64> = r.x.iter().map(|x| x.to_bits()).collect();
    for h in &r.history {
        v.extend(
            [
                h.objective,
                h.max_violation,
                h.kkt,
                h.step,
                h.merit,
                h.penalty,
            ]
            .map(f64::to_bits),
        );
        v.push(h.iteration);
        v.push(h.evaluations);
        v.push(h.elastic as u64);
    }
    v
}

#[test]
fn deterministic_across_thread_counts() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| solve(&hs071(), &[1.0; 4], &central(), None).unwrap())
    };
    let one = run(1);
    assert_eq!(one.status, SqpStatus::Converged);
    assert!(!one.history.is_empty());
    for threads in [2, 3] {
        assert_eq!(bits(&one), bits(&run(threads)), "{threads} threads");
    }
}

/// With spare threads the line search flies trials and neighbours ahead; every run of the set
/// (backtracking, second-order corrections, failed trials) takes the same steps after the same
/// evaluations as with one thread.
#[test]
fn set_is_bit_identical_across_thread_counts() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/hock_schittkowski.txt"
    ))
    .unwrap();
    let problems = set::load(&text).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            problems
                .iter()
                .map(|p| bits(&solve(p, &p.x0, &SqpSettings::default(), None).unwrap()))
                .collect::<Vec<_>>()
        })
    };
    let one = run(1);
    let backtracked = problems
        .iter()
        .filter(|p| {
            let r = solve(*p, &p.x0, &SqpSettings::default(), None).unwrap();
            r.history.iter().any(|h| h.step > 0.0 && h.step < 1.0)
        })
        .count();
    assert!(backtracked >= 10, "{backtracked} runs backtrack");
    for threads in [2, 3] {
        let other = run(threads);
        for (k, p) in problems.iter().enumerate() {
            assert_eq!(one[k], other[k], "{} with {threads} threads", p.name);
        }
    }
}

/// Neighbours evaluated ahead give the derivatives bit for bit, counted as if run there; those
/// of another point are not taken.
#[test]
fn derivatives_take_neighbours_evaluated_ahead() {
    use ascent::optimizer::fd::{derivatives_with, neighbours_ahead};
    let p = hs071();
    let (lo, hi) = p.bounds();
    let settings = FdSettings::central();
    let x = [1.2, 4.1, 3.9, 1.4];
    let base = p.evaluate(&x).unwrap();
    let mut plain = 0;
    let want = derivatives(&p, &x, &base, &lo, &hi, &settings, &mut plain).unwrap();
    let mut ahead = neighbours_ahead(&p, &x, &lo, &hi, &settings, 3);
    assert_eq!(ahead.len(), 3);
    let elsewhere = [1.3, 4.1, 3.9, 1.4];
    ahead.extend(neighbours_ahead(&p, &elsewhere, &lo, &hi, &settings, 8));
    let mut count = 0;
    let got = derivatives_with(&p, &x, &base, &lo, &hi, &settings, &ahead, &mut count).unwrap();
    assert_eq!(count, plain);
    let bits = |d: &ascent::optimizer::fd::Derivatives| {
        let mut v: Vec<u64> = d.grad.iter().map(|g| g.to_bits()).collect();
        v.extend(d.jac_eq.iter().chain(d.jac_in.iter()).map(|g| g.to_bits()));
        v
    };
    assert_eq!(bits(&got), bits(&want));
}

#[test]
fn progress_callback_sees_every_iteration() {
    use std::sync::{Arc, Mutex};
    let seen = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&seen);
    let r = solve(
        &hs071(),
        &[1.0, 5.0, 5.0, 1.0],
        &SqpSettings::default(),
        Some(Arc::new(move |rec| {
            sink.lock().unwrap().push(rec.to_string())
        })),
    )
    .unwrap();
    let lines = seen.lock().unwrap();
    assert_eq!(lines.len(), r.history.len());
    println!("{}", ascent::optimizer::sqp::IterRecord::header());
    for l in lines.iter() {
        println!("{l}");
    }
}

#[test]
fn iteration_limit() {
    let settings = SqpSettings {
        max_iters: 2,
        ..SqpSettings::default()
    };
    let r = solve(&hs071(), &[1.0, 5.0, 5.0, 1.0], &settings, None).unwrap();
    assert_eq!(r.status, SqpStatus::IterationLimit);
    assert_eq!(r.iterations, 2);
    assert!(r.kkt_optimality.is_finite());
}

/// A run interrupted by its iteration limit and resumed from its checkpoint
/// ends bit-identical to an uninterrupted run.
#[test]
fn checkpoint_resume_matches_uninterrupted_run() {
    let dir = std::env::temp_dir().join(format!("sqp-checkpoint-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let checkpoint = Some(CheckpointSettings {
        directory: dir.clone(),
        name: "hs071".to_string(),
        every: 1,
        key: 71,
    });
    let full = solve(&hs071(), &[1.0; 4], &central(), None).unwrap();
    let first = SqpSettings {
        max_iters: 3,
        checkpoint: checkpoint.clone(),
        ..central()
    };
    let part = solve(&hs071(), &[1.0; 4], &first, None).unwrap();
    assert_eq!(part.status, SqpStatus::IterationLimit);
    let resumed_settings = SqpSettings {
        checkpoint,
        ..central()
    };
    let resumed = solve(&hs071(), &[1.0; 4], &resumed_settings, None).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(resumed.status, SqpStatus::Converged, "{}", resumed.message);
    assert_eq!(resumed.iterations, full.iterations);
    assert_eq!(resumed.evaluations, full.evaluations);
    let xb = |r: &SqpResult| r.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(xb(&resumed), xb(&full));
    // The checkpoint carries the history: the resumed run reports all of it.
    assert_eq!(resumed.history, full.history);
}

fn checkpointed(dir: &std::path::Path, key: u64, max_iters: u64) -> SqpSettings {
    SqpSettings {
        max_iters,
        checkpoint: Some(CheckpointSettings {
            directory: dir.to_path_buf(),
            name: "sqp".to_string(),
            every: 1,
            key,
        }),
        ..central()
    }
}

/// A checkpoint saved under another key is refused with a typed error, and
/// left in place.
#[test]
fn checkpoint_of_another_problem_version_is_refused() {
    let dir = std::env::temp_dir().join(format!("sqp-checkpoint-key-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let part = solve(&hs071(), &[1.0; 4], &checkpointed(&dir, 1, 2), None).unwrap();
    assert_eq!(part.status, SqpStatus::IterationLimit);
    let err = solve(&hs071(), &[1.0; 4], &checkpointed(&dir, 2, 100), None).unwrap_err();
    let file = dir.join("sqp.arg");
    assert!(file.exists());
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        err,
        SqpError::ForeignCheckpoint {
            path: file,
            expected: 2,
            found: Some(1)
        }
    );
    assert!(
        err.to_string().contains("another version of the problem"),
        "{err}"
    );
}

/// Checkpoints are written through a temporary file renamed over the
/// checkpoint: none is left after a run, and the one a killed run left behind
/// (here garbage) is removed by the next run, which resumes from the intact
/// checkpoint.
#[test]
fn checkpoint_temp_file_of_a_killed_run_is_removed() {
    let dir = std::env::temp_dir().join(format!("sqp-checkpoint-temp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let part = solve(&hs071(), &[1.0; 4], &checkpointed(&dir, 7, 2), None).unwrap();
    let temp = dir.join("sqp.arg.tmp");
    assert!(!temp.exists());
    std::fs::write(&temp, b"").unwrap();
    let resumed = solve(&hs071(), &[1.0; 4], &checkpointed(&dir, 7, 100), None).unwrap();
    let temp_left = temp.exists();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!temp_left);
    assert_eq!(resumed.status, SqpStatus::Converged, "{}", resumed.message);
    assert_eq!(resumed.history[..2], part.history[..]);
}

/// f = exp(x0) sin(x1) + x0^2 x1^3, c_eq = x0 x1, c_in = cos(x0) + x1^2.
fn smooth() -> Problem<impl Fn(&[f64]) -> Result<Evaluation, EvalError> + Sync> {
    Problem {
        n: 2,
        m_eq: 1,
        m_in: 1,
        lower: vec![-INF, -INF],
        upper: vec![INF, 0.7],
        eval: |x: &[f64]| {
            if x[1] > 0.7 {
                return Err(EvalError::Failed("outside the upper bound".to_string()));
            }
            ev(
                x[0].exp() * x[1].sin() + x[0] * x[0] * x[1].powi(3),
                vec![x[0] * x[1]],
                vec![x[0].cos() + x[1] * x[1]],
            )
        },
    }
}

fn smooth_exact(x: &[f64]) -> [f64; 6] {
    let (a, b) = (x[0], x[1]);
    [
        a.exp() * b.sin() + 2.0 * a * b.powi(3),
        a.exp() * b.cos() + 3.0 * a * a * b * b,
        b,
        a,
        -a.sin(),
        2.0 * b,
    ]
}

/// Largest error of the FD gradient and Jacobians at x with absolute step h.
fn fd_error(kind: FdKind, x: &[f64], h: f64) -> f64 {
    let p = smooth();
    let base = p.evaluate(x).unwrap();
    let settings = FdSettings {
        kind,
        rel_step: 1e-8,
        typical: None,
        abs_steps: Some(vec![h; 2]),
    };
    let (lower, upper) = p.bounds();
    let mut count = 0;
    let d = derivatives(&p, x, &base, &lower, &upper, &settings, &mut count).unwrap();
    let got = [
        d.grad[0],
        d.grad[1],
        d.jac_eq[(0, 0)],
        d.jac_eq[(0, 1)],
        d.jac_in[(0, 0)],
        d.jac_in[(0, 1)],
    ];
    got.iter()
        .zip(smooth_exact(x))
        .fold(0.0, |m, (g, e)| f64::max(m, (g - e).abs()))
}

/// Halving h halves the forward-difference error (O(h)) and quarters the
/// central one (O(h^2)); the same holds at an upper bound, where forward
/// becomes backward and central the one-sided second-order formula.
#[test]
fn finite_difference_truncation_order() {
    for x in [[0.3, -0.4], [0.3, 0.7]] {
        let (h, h2) = (1e-3, 5e-4);
        let fwd = fd_error(FdKind::Forward, &x, h) / fd_error(FdKind::Forward, &x, h2);
        let cen = fd_error(FdKind::Central, &x, h) / fd_error(FdKind::Central, &x, h2);
        println!("x = {x:?}: forward ratio {fwd:.3}, central ratio {cen:.3}");
        assert!((fwd - 2.0).abs() < 0.1, "forward ratio {fwd}");
        assert!((cen - 4.0).abs() < 0.2, "central ratio {cen}");
    }
}

/// With default relative steps, central differences are far more accurate.
#[test]
fn finite_difference_default_steps() {
    let p = smooth();
    let x = [0.3, -0.4];
    let base = p.evaluate(&x).unwrap();
    let (lower, upper) = p.bounds();
    let exact = smooth_exact(&x);
    let mut count = 0;
    let fwd = derivatives(
        &p,
        &x,
        &base,
        &lower,
        &upper,
        &FdSettings::forward(),
        &mut count,
    )
    .unwrap();
    assert_eq!(count, 2);
    let cen = derivatives(
        &p,
        &x,
        &base,
        &lower,
        &upper,
        &FdSettings::central(),
        &mut count,
    )
    .unwrap();
    assert_eq!(count, 6);
    let err = |d: &ascent::optimizer::fd::Derivatives| {
        (d.grad[0] - exact[0])
            .abs()
            .max((d.grad[1] - exact[1]).abs())
    };
    println!(
        "forward error {:.2e}, central error {:.2e}",
        err(&fwd),
        err(&cen)
    );
    assert!(err(&fwd) < 1e-6);
    assert!(err(&cen) < 1e-9);
}

#[path = "hock_schittkowski/set.rs"]
mod set;

/// Outcome of one problem of the set.
struct Outcome {
    name: String,
    status: String,
    solved: bool,
    false_convergence: bool,
    evaluations: u64,
    line: String,
}

fn run_set() -> Vec<Outcome> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/hock_schittkowski.txt"
    ))
    .unwrap();
    let problems = set::load(&text).unwrap();
    problems
        .iter()
        .map(|p| {
            let r = solve(p, &p.x0, &SqpSettings::default(), None).unwrap();
            let (stat, comp, sign) = p.exact_kkt(&r);
            let f_err = (r.objective - p.f_star).abs() / p.f_star.abs().max(1.0);
            let solved = f_err <= 1e-6 && r.max_violation <= 1e-6;
            let converged = r.status == SqpStatus::Converged;
            let false_convergence = converged
                && !(stat <= 1e-4 && comp <= 1e-4 && sign <= 1e-8 && r.max_violation <= 1e-6);
            let line = format!(
                "{:7} {:18} f {:>16.9e} f* {:>14.7e} err {:8.1e} viol {:8.1e} exact kkt {:8.1e} comp {:8.1e} evals {:5} | {}",
                p.name,
                ascent::optimizer::status_name(&r.status),
                r.objective,
                p.f_star,
                f_err,
                r.max_violation,
                stat,
                comp,
                r.evaluations,
                r.message
            );
            Outcome {
                name: p.name.clone(),
                status: ascent::optimizer::status_name(&r.status).to_string(),
                solved,
                false_convergence,
                evaluations: r.evaluations,
                line,
            }
        })
        .collect()
}

/// The Hock-Schittkowski set from the book's starting points: no run may
/// claim convergence where the exact KKT conditions fail, and the solver must
/// solve at least as many problems as scipy's SLSQP does (see
/// results/BENCHMARKS.md).
#[test]
fn hock_schittkowski_set() {
    let outcomes = run_set();
    for o in &outcomes {
        println!("{}", o.line);
    }
    let solved: Vec<&Outcome> = outcomes.iter().filter(|o| o.solved).collect();
    let false_conv: Vec<&str> = outcomes
        .iter()
        .filter(|o| o.false_convergence)
        .map(|o| o.name.as_str())
        .collect();
    let not_converged = outcomes.iter().filter(|o| o.status != "converged").count();
    let evals: u64 = outcomes.iter().map(|o| o.evaluations).sum();
    let evals_solved: u64 = solved.iter().map(|o| o.evaluations).sum();
    println!(
        "problems {} solved {} false convergence {} not converged {} evaluations {} (on solved {})",
        outcomes.len(),
        solved.len(),
        false_conv.len(),
        not_converged,
        evals,
        evals_solved
    );
    assert!(outcomes.len() >= 60);
    assert!(
        false_conv.is_empty(),
        "converged without exact KKT: {false_conv:?}"
    );
    assert!(solved.len() >= 63, "solved only {}", solved.len());
}
