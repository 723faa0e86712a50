//! The SQP iteration as an argmin [`Solver`].

use std::time::Instant;

use argmin::core::{ArgminError, Error, Problem, Solver, State, TerminationReason, KV};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::super::fd::{derivatives_with, Derivatives, FdError, FdKind, FdSettings, Neighbour};
use super::super::nlp::{evaluate_checked, EvalError, Evaluation, Nlp};
use super::history::IterRecord;
use super::line_search::{Accepted, LineSearch, SearchFailure};
use super::qp::{clamp_to_bounds, damped_bfgs, inf_norm, Iterate, QpSolvers, QpStep};
use super::{check_input, Multipliers, SqpSettings, SqpState, SqpStatus, Timing};

/// Initial l1 penalty: order one, since the problem is scaled.
const INITIAL_PENALTY: f64 = 1.0;

/// Multipliers above this times max(1, ||grad f||_inf) come from
/// near-dependent constraint gradients (or from a point where no multipliers
/// exist): the penalty does not follow them, since a larger one drowns the
/// merit's objective part in round-off and stalls the line search, and the KKT
/// test does not accept them, since their product with the derivatives'
/// error is not small.
const MULTIPLIER_LIMIT: f64 = 1e6;

/// The penalty stays above the multipliers of this many last iterations, and
/// doubles when the violation has not halved over as many.
const PENALTY_MEMORY: usize = 5;

/// Consecutive accepted steps without progress that make a stall.
const STALL_ITERATIONS: u32 = 3;

/// An accepted step moving x by at most this, relative to max(1, ||x||_inf),
/// makes no progress; so does one changing the objective by at most this
/// relative to max(1, |f|) and the violation by at most this relative to
/// max(feas_tol, violation).
const STALL_TOL: f64 = 1e-10;

/// Accepted steps this short (of the QP step), this many in a row, restart the
/// quasi-Newton matrix: it no longer models the curvature along the QP steps.
const SHORT_STEP: f64 = 0.01;
const SHORT_STEPS_BEFORE_RESET: u32 = 5;

/// Near a feasible point (violation at most this times feas_tol) a QP step is mostly along the
/// constraints, and its length is the quasi-Newton matrix's: accepted steps shorter than
/// [`NEAR_SHORT_STEP`], [`NEAR_SHORT_STEPS_BEFORE_RESET`] in a row, restart it too (on
/// `flat_earth_linear_tangent` the QP steps grew twentyfold over iterations 10 to 24 while the
/// accepted ones stayed at 0.003 to 0.12 of them).
const NEAR_FEASIBLE: f64 = 1e3;
const NEAR_SHORT_STEP: f64 = 0.2;
const NEAR_SHORT_STEPS_BEFORE_RESET: u32 = 3;

/// What `next_iter` returns.
type Step = Result<(SqpState, Option<KV>), Error>;

/// The SQP solver (serializable for checkpoints: its Clarabel solvers are not saved).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sqp {
    pub(super) settings: SqpSettings,
    pub(super) lower: Vec<f64>,
    pub(super) upper: Vec<f64>,
    pub(super) current: Option<Iterate>,
    pub(super) hessian: DMatrix<f64>,
    pub(super) hessian_scaled: bool,
    pub(super) multipliers: Multipliers,
    pub(super) penalty: f64,
    pub(super) kkt: f64,
    pub(super) complementarity: f64,
    /// The difference rule in use: `settings.fd` until a stall switches it.
    pub(super) fd: FdSettings,
    /// Largest multiplier (capped) and violation of each of the last
    /// iterations, oldest first.
    pub(super) recent: Vec<(f64, f64)>,
    /// Consecutive accepted steps without progress.
    pub(super) quiet_steps: u32,
    /// Consecutive accepted steps shorter than [`SHORT_STEP`].
    #[serde(default)]
    pub(super) short_steps: u32,
    /// Consecutive accepted steps shorter than [`NEAR_SHORT_STEP`] from near-feasible points.
    #[serde(default)]
    pub(super) near_short_steps: u32,
    pub(super) evaluations: u64,
    /// The last point at which the problem chose its discretization afresh ([`Nlp::refresh`]).
    #[serde(default)]
    pub(super) discretized_at: Option<Vec<f64>>,
    /// Neighbours of trial points flown on spare threads while the trial was, for the
    /// derivatives at the one accepted.
    #[serde(skip)]
    pub(super) ahead: Vec<Neighbour>,
    /// The last line search accepted a backtracked step (it guides what is flown ahead).
    #[serde(skip)]
    pub(super) backtracked: bool,
    /// The last line search accepted a second-order correction (it guides what is flown
    /// beside the next one).
    #[serde(skip)]
    pub(super) corrected: bool,
    /// Where this process's time went.
    #[serde(skip)]
    pub(super) timing: Timing,
    /// One record per iteration (checkpointed with the solver, so a resumed
    /// run keeps the whole history).
    pub(super) history: Vec<IterRecord>,
    pub(super) status: Option<SqpStatus>,
    pub(super) message: String,
    /// The QP subproblems' solvers, kept between iterations (not checkpointed: a resumed run
    /// builds them afresh, to the same effect).
    #[serde(skip)]
    pub(super) qp: QpSolvers,
}

impl Sqp {
    pub fn new(settings: SqpSettings) -> Self {
        Sqp {
            fd: settings.fd.clone(),
            settings,
            lower: Vec::new(),
            upper: Vec::new(),
            current: None,
            hessian: DMatrix::zeros(0, 0),
            hessian_scaled: false,
            multipliers: Multipliers {
                eq: Vec::new(),
                ineq: Vec::new(),
                bounds: Vec::new(),
            },
            penalty: INITIAL_PENALTY,
            kkt: f64::NAN,
            complementarity: f64::NAN,
            recent: Vec::new(),
            quiet_steps: 0,
            short_steps: 0,
            near_short_steps: 0,
            evaluations: 0,
            discretized_at: None,
            ahead: Vec::new(),
            backtracked: false,
            corrected: false,
            timing: Timing::default(),
            history: Vec::new(),
            status: None,
            message: String::new(),
            qp: QpSolvers::default(),
        }
    }

    /// The status set by the solver; `None` while running or at the iteration limit.
    pub fn status(&self) -> Option<&SqpStatus> {
        self.status.as_ref()
    }

    fn finish(&mut self, state: SqpState, status: SqpStatus, message: String) -> SqpState {
        let reason = if status == SqpStatus::Converged {
            TerminationReason::SolverConverged
        } else {
            TerminationReason::SolverExit(status.to_string())
        };
        self.status = Some(status);
        self.message = message;
        state.terminate_with(reason)
    }

    /// The key of the checkpoint settings the solver was made with.
    pub(super) fn checkpoint_key(&self) -> Option<u64> {
        self.settings.checkpoint.as_ref().map(|c| c.key)
    }

    /// Keeps the iteration `record` and returns it for the observers.
    fn emit(&mut self, record: IterRecord) -> Option<KV> {
        let kv = record.to_kv();
        self.history.push(record);
        Some(kv)
    }

    /// Ends the run with `status` and `message` after the iteration `record`.
    fn exit(
        &mut self,
        state: SqpState,
        record: IterRecord,
        status: SqpStatus,
        message: String,
    ) -> Step {
        let state = self.finish(state, status, message);
        Ok((state, self.emit(record)))
    }

    pub(super) fn evaluate<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        x: &[f64],
    ) -> Result<Result<Evaluation, EvalError>, Error> {
        self.evaluations += 1;
        let start = Instant::now();
        let eval = problem.problem("evaluate", |p| Ok(evaluate_checked(p, x)));
        Timing::add(&mut self.timing.evaluations_s, start, eval)
    }

    pub(super) fn derivatives<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        x: &[f64],
        eval: &Evaluation,
    ) -> Result<Result<Derivatives, FdError>, Error> {
        let mut count = 0;
        let ahead = std::mem::take(&mut self.ahead);
        let (lower, upper, fd) = (&self.lower, &self.upper, &self.fd);
        let start = Instant::now();
        let result = problem.problem("derivatives", |p| {
            Ok(derivatives_with(
                p, x, eval, lower, upper, fd, &ahead, &mut count,
            ))
        });
        let result = Timing::add(&mut self.timing.derivatives_s, start, result)?;
        self.evaluations += count;
        Ok(result)
    }

    /// The record of the iteration from `cur`, before any step is taken.
    fn record(&self, iteration: u64, cur: &Iterate, elastic: bool) -> IterRecord {
        IterRecord {
            iteration,
            objective: cur.eval.objective,
            max_violation: cur.eval.max_violation(),
            kkt: self.kkt,
            complementarity: self.complementarity,
            step: 0.0,
            merit: self.merit(&cur.eval),
            penalty: self.penalty,
            elastic,
            corrected: false,
            evaluations: self.evaluations,
        }
    }

    /// The QP subproblem at `cur`, and whether it is the elastic one: elastic
    /// mode if the normal QP is infeasible, fails, or leaves the linearization
    /// violated.
    fn subproblem(&mut self, cur: &Iterate) -> Result<(QpStep, bool), String> {
        let constants = (&cur.eval.eq[..], &cur.eval.ineq[..]);
        let normal = self
            .qp
            .solve(
                cur,
                constants,
                &self.hessian,
                &self.lower,
                &self.upper,
                None,
            )
            .and_then(|s| {
                let v_lin = cur.linearized_violation(&s.d);
                if v_lin <= self.settings.feas_tol {
                    Ok(s)
                } else {
                    Err(format!("QP leaves the linearization violated by {v_lin:e}"))
                }
            });
        match normal {
            Ok(s) => Ok((s, false)),
            Err(normal_reason) => {
                self.penalty = self.penalty.max(self.settings.elastic_weight);
                let weight = Some(self.penalty);
                self.qp
                    .solve(
                        cur,
                        constants,
                        &self.hessian,
                        &self.lower,
                        &self.upper,
                        weight,
                    )
                    .map(|s| (s, true))
                    .map_err(|reason| format!("{normal_reason}; elastic QP: {reason}"))
            }
        }
    }

    /// The QP step with x + d kept exactly inside the bounds (Clarabel meets
    /// them to its tolerance).
    fn bounded_step(&self, cur: &Iterate, d: &DVector<f64>) -> DVector<f64> {
        let mut x_full: Vec<f64> = cur.x.iter().zip(d.iter()).map(|(x, d)| x + d).collect();
        clamp_to_bounds(&mut x_full, &self.lower, &self.upper);
        DVector::from_iterator(cur.x.len(), x_full.iter().zip(&cur.x).map(|(a, b)| a - b))
    }

    /// Powell's (1978) penalty rule, rho = max(r, (rho + r) / 2), with
    /// r = 2 ||lambda||_inf above the exact-penalty threshold (Nocedal &
    /// Wright, Theorem 17.3). So that it cannot collapse where the multipliers
    /// vanish or trade violation for objective, it stays above the largest
    /// multiplier of the last [`PENALTY_MEMORY`] iterations and doubles when
    /// the violation (above feas_tol) has not halved over that many
    /// iterations; multipliers count up to [`MULTIPLIER_LIMIT`].
    fn update_penalty(&mut self, viol: f64) {
        let lam_max = self
            .largest_current_multiplier()
            .min(self.multiplier_limit());
        if self.recent.len() == PENALTY_MEMORY {
            self.recent.remove(0);
        }
        self.recent.push((lam_max, viol));
        let floor = self.recent.iter().fold(0.0_f64, |a, &(l, _)| a.max(l));
        let r = 2.0 * lam_max;
        self.penalty = r.max(0.5 * (self.penalty + r)).max(floor);
        let stuck = self.recent.len() == PENALTY_MEMORY
            && viol > self.settings.feas_tol
            && viol > 0.5 * self.recent[0].1;
        if stuck {
            self.penalty *= 2.0;
            self.recent.clear();
        }
    }

    /// Stationarity and complementarity at `it` with the current multipliers.
    fn measure(&mut self, it: &Iterate) {
        self.kkt = it.kkt(&self.multipliers);
        self.complementarity = it.complementarity(&self.multipliers, &self.lower, &self.upper);
    }

    fn largest_current_multiplier(&self) -> f64 {
        let m = &self.multipliers;
        inf_norm(&m.eq).max(inf_norm(&m.ineq))
    }

    /// [`MULTIPLIER_LIMIT`] at the current iterate.
    fn multiplier_limit(&self) -> f64 {
        let g = self
            .current
            .as_ref()
            .map_or(0.0, |c| inf_norm(&c.deriv.grad));
        MULTIPLIER_LIMIT * g.max(1.0)
    }

    /// Whether `cur` passes the KKT test with the multipliers of the QP before it, on more than
    /// one thread: it will likely pass it with those of its own.
    fn likely_last(&self, cur: &Iterate) -> bool {
        rayon::current_num_threads() > 1 && self.kkt_passes(cur.eval.max_violation())
    }

    /// The KKT test: stationarity, feasibility and complementarity, with
    /// multipliers below [`MULTIPLIER_LIMIT`].
    fn kkt_passes(&self, viol: f64) -> bool {
        let tol = &self.settings;
        self.kkt <= tol.opt_tol
            && self.complementarity <= tol.opt_tol
            && viol <= tol.feas_tol
            && self.largest_current_multiplier() <= self.multiplier_limit()
    }

    /// A stall message: `what`, then the KKT figures.
    fn stall_message(&self, what: &str, viol: f64) -> String {
        format!(
            "{what}; KKT stationarity {:.3e}, complementarity {:.3e} (opt_tol {:.1e}), largest multiplier {:.3e}, violation {viol:.3e} (feas_tol {:.1e}), {} differences",
            self.kkt,
            self.complementarity,
            self.settings.opt_tol,
            self.largest_current_multiplier(),
            self.settings.feas_tol,
            match self.fd.kind {
                FdKind::Forward => "forward",
                FdKind::Central => "central",
            }
        )
    }

    /// On a stall with forward differences, switches to central ones and
    /// recomputes the derivatives at `cur`; false if already central (or the
    /// central differences fail), when the stall ends the run.
    fn refine_derivatives<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        cur: &Iterate,
    ) -> Result<bool, Error> {
        if self.fd.kind == FdKind::Central {
            return Ok(false);
        }
        let central = self.fd.to_central();
        let forward = std::mem::replace(&mut self.fd, central);
        match self.derivatives(problem, &cur.x, &cur.eval)? {
            Ok(deriv) => {
                let it = Iterate {
                    x: cur.x.clone(),
                    eval: cur.eval.clone(),
                    deriv,
                };
                self.measure(&it);
                self.current = Some(it);
                self.quiet_steps = 0;
                Ok(true)
            }
            Err(_) => {
                self.fd = forward;
                Ok(false)
            }
        }
    }

    /// Counts an accepted step from `cur` to `next` that makes no progress.
    fn count_quiet_step(&mut self, cur: &Iterate, next: &Iterate) {
        let dx = next
            .x
            .iter()
            .zip(&cur.x)
            .fold(0.0_f64, |a, (p, q)| a.max((p - q).abs()));
        let (f0, f1) = (cur.eval.objective, next.eval.objective);
        let (v0, v1) = (cur.eval.max_violation(), next.eval.max_violation());
        let still = dx <= STALL_TOL * inf_norm(&cur.x).max(1.0)
            || ((f1 - f0).abs() <= STALL_TOL * f0.abs().max(1.0)
                && (v1 - v0).abs() <= STALL_TOL * v0.max(self.settings.feas_tol));
        self.quiet_steps = if still { self.quiet_steps + 1 } else { 0 };
    }

    /// The status and message that end the run at `cur` before a line search
    /// along the QP step `d`, if any.
    fn stop_before_search(
        &self,
        cur: &Iterate,
        d: &DVector<f64>,
        v_lin: f64,
        elastic: bool,
    ) -> Option<(SqpStatus, String)> {
        let tol = &self.settings;
        let v1 = cur.eval.l1_violation();
        let viol = cur.eval.max_violation();
        if self.kkt_passes(viol) {
            let message = format!(
                "KKT stationarity {:.3e} and complementarity {:.3e} <= {:.1e}, violation {viol:.3e} <= {:.1e}",
                self.kkt, self.complementarity, tol.opt_tol, tol.feas_tol
            );
            return Some((SqpStatus::Converged, message));
        }
        if self.quiet_steps >= STALL_ITERATIONS {
            let what = format!(
                "{STALL_ITERATIONS} accepted steps in a row changed neither x nor objective and violation"
            );
            return Some((SqpStatus::Stalled, self.stall_message(&what, viol)));
        }
        if elastic && viol > tol.feas_tol && v1 - v_lin <= 0.1 * tol.feas_tol {
            let message = format!(
                "the elastic QP predicts a violation decrease of only {:.3e} from {v1:.3e} (l1); max violation {viol:.3e}",
                v1 - v_lin
            );
            return Some((SqpStatus::Infeasible { violation: viol }, message));
        }
        let d_norm = d.amax();
        if d_norm <= tol.step_tol * inf_norm(&cur.x).max(1.0) {
            if viol <= tol.feas_tol {
                let what = format!("QP step {d_norm:.3e} below step_tol at a feasible point");
                return Some((SqpStatus::Stalled, self.stall_message(&what, viol)));
            }
            let status = SqpStatus::LineSearchFailed {
                reason: format!(
                    "QP step {d_norm:.3e} below step_tol while the violation is {viol:.3e}"
                ),
            };
            let message = status.to_string();
            return Some((status, message));
        }
        None
    }

    /// Directional derivative of the l1 merit along d (Nocedal & Wright,
    /// Theorem 18.2, with the linearized violation), capped by the QP's
    /// guaranteed decrease -1/2 d'Bd against round-off.
    fn merit_slope(&self, cur: &Iterate, d: &DVector<f64>, v_lin: f64) -> f64 {
        let g = DVector::from_column_slice(&cur.deriv.grad);
        let d_b_d = d.dot(&(&self.hessian * d));
        (g.dot(d) + self.penalty * (v_lin - cur.eval.l1_violation())).min(-0.5 * d_b_d)
    }

    /// Status and message when the line search from `cur` failed with `reason`.
    fn line_search_failure(
        &self,
        cur: &Iterate,
        search: &LineSearch<'_>,
        reason: String,
    ) -> (SqpStatus, String) {
        let viol = cur.eval.max_violation();
        // At a feasible point where the QP step promises a merit decrease below opt_tol
        // (relative), no step can show a decrease through the finite-difference noise: a
        // stationary point to the accuracy the derivatives allow.
        if viol <= self.settings.feas_tol
            && -search.slope <= self.settings.opt_tol * search.merit0.abs().max(1.0)
        {
            let what = format!(
                "predicted merit decrease {:.3e} below opt_tol at a feasible point ({reason})",
                -search.slope
            );
            return (SqpStatus::Stalled, self.stall_message(&what, viol));
        }
        let status = SqpStatus::LineSearchFailed { reason };
        let message = status.to_string();
        (status, message)
    }

    /// Quasi-Newton update from `cur` to `next` with the current multipliers at
    /// both points, those above [`MULTIPLIER_LIMIT`] left out (the update would
    /// carry their size into B and so into every later step).
    fn update_hessian(&mut self, cur: &Iterate, next: &Iterate) {
        let n = cur.x.len();
        let limit = self.multiplier_limit();
        let trusted = |l: &Vec<f64>| -> Vec<f64> {
            l.iter()
                .map(|&v| if v.abs() <= limit { v } else { 0.0 })
                .collect()
        };
        let (eq, ineq) = (
            trusted(&self.multipliers.eq),
            trusted(&self.multipliers.ineq),
        );
        let s = DVector::from_iterator(n, next.x.iter().zip(&cur.x).map(|(a, b)| a - b));
        let y = next.lagrangian_gradient(&eq, &ineq) - cur.lagrangian_gradient(&eq, &ineq);
        let sy = s.dot(&y);
        if !self.hessian_scaled && sy > 0.0 {
            // Initial scaling B0 = (y'y / s'y) I, the inverse of Nocedal & Wright's (6.20).
            self.hessian = DMatrix::identity(n, n) * (y.dot(&y) / sy);
            self.hessian_scaled = true;
        }
        damped_bfgs(&mut self.hessian, &s, &y);
    }
}

impl<P: Nlp> Solver<P, SqpState> for Sqp {
    fn name(&self) -> &str {
        "SQP (Clarabel QP, damped BFGS, l1 merit)"
    }

    fn init(&mut self, problem: &mut Problem<P>, state: SqpState) -> Step {
        let mut x = state
            .get_param()
            .cloned()
            .ok_or(ArgminError::NotInitialized {
                text: "SQP needs a starting point".to_string(),
            })?;
        let settings = &self.settings;
        let (lower, upper, m_eq, m_in) = problem.problem("bounds", |p| {
            let (l, u) =
                check_input(p, &x, settings).map_err(|e| ArgminError::InvalidParameter {
                    text: e.to_string(),
                })?;
            Ok((l, u, p.num_eq(), p.num_ineq()))
        })?;
        clamp_to_bounds(&mut x, &lower, &upper);
        let n = x.len();
        self.lower = lower;
        self.upper = upper;
        self.hessian = DMatrix::identity(n, n);
        self.multipliers = Multipliers {
            eq: vec![0.0; m_eq],
            ineq: vec![0.0; m_in],
            bounds: vec![0.0; n],
        };
        let state = state.param(x.clone());
        let evaluated = match self.evaluate(problem, &x)? {
            Ok(eval) => self
                .derivatives(problem, &x, &eval)?
                .map(|deriv| (eval, deriv))
                .map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        let (eval, deriv) = match evaluated {
            Ok(v) => v,
            Err(e) => {
                let status = SqpStatus::EvaluationFailed {
                    reason: format!("at the starting point: {e}"),
                };
                let message = status.to_string();
                return Ok((self.finish(state, status, message), None));
            }
        };
        let it = Iterate { x, eval, deriv };
        self.measure(&it);
        let cost = self.merit(&it.eval);
        self.current = Some(it);
        Ok((state.cost(cost), None))
    }

    fn next_iter(&mut self, problem: &mut Problem<P>, state: SqpState) -> Step {
        let cur = self.current.clone().ok_or(ArgminError::NotInitialized {
            text: "SQP iterate missing".to_string(),
        })?;
        let iteration = state.get_iter();
        let start = Instant::now();
        let subproblem = match problem.problem.as_ref() {
            // Where the QP's multipliers will likely pass the KKT test here, a spare thread
            // meanwhile does the work the caller does at the run's last point.
            Some(p) if self.likely_last(&cur) && p.last_point_cost().is_some() => {
                rayon::join(|| self.subproblem(&cur), || p.prepare_last_point(&cur.x)).0
            }
            _ => self.subproblem(&cur),
        };
        let (qp, elastic) = match Timing::add(&mut self.timing.qp_s, start, subproblem) {
            Ok(s) => s,
            Err(reason) => {
                let record = self.record(iteration, &cur, true);
                let status = SqpStatus::QpFailed { reason };
                let message = status.to_string();
                return self.exit(state, record, status, message);
            }
        };
        self.multipliers = qp.multipliers;
        self.measure(&cur);
        let d = self.bounded_step(&cur, &qp.d);
        let v_lin = cur.linearized_violation(&d);
        if !elastic {
            self.update_penalty(cur.eval.max_violation());
        }
        let mut record = self.record(iteration, &cur, elastic);
        if let Some((status, message)) = self.stop_before_search(&cur, &d, v_lin, elastic) {
            if status == SqpStatus::Stalled && self.refine_derivatives(problem, &cur)? {
                return Ok((state, self.emit(record)));
            }
            return self.exit(state, record, status, message);
        }

        if let (Some(x), Some(p)) = (&self.discretized_at, problem.problem.as_ref()) {
            // After a resume from a checkpoint the problem has its starting discretization.
            p.discretize_at(x);
        }
        let search = LineSearch {
            d: &d,
            merit0: record.merit,
            slope: self.merit_slope(&cur, &d, v_lin),
            second_order_correction: !elastic,
        };
        let searched = self.line_search(problem, &cur, &search)?;
        record.evaluations = self.evaluations;
        let Accepted {
            x,
            eval,
            deriv,
            merit,
            alpha,
            corrected,
        } = match searched {
            Ok(a) => a,
            Err(SearchFailure::NoDecrease(reason)) => {
                let (status, message) = self.line_search_failure(&cur, &search, reason);
                if status == SqpStatus::Stalled && self.refine_derivatives(problem, &cur)? {
                    record.evaluations = self.evaluations;
                    return Ok((state, self.emit(record)));
                }
                return self.exit(state, record, status, message);
            }
            Err(SearchFailure::Derivatives(reason)) => {
                let status = SqpStatus::DerivativesFailed { reason };
                let message = format!(
                    "{status}; the result is the last iterate whose derivatives were formed"
                );
                return self.exit(state, record, status, message);
            }
        };
        let next = Iterate { x, eval, deriv };
        self.short_steps = if alpha < SHORT_STEP {
            self.short_steps + 1
        } else {
            0
        };
        let near_feasible = cur.eval.max_violation() <= NEAR_FEASIBLE * self.settings.feas_tol;
        self.near_short_steps = if alpha < NEAR_SHORT_STEP && near_feasible {
            self.near_short_steps + 1
        } else {
            0
        };
        if self.short_steps >= SHORT_STEPS_BEFORE_RESET
            || self.near_short_steps >= NEAR_SHORT_STEPS_BEFORE_RESET
        {
            // Restart from the scaled identity at this update (Nocedal & Wright, 6.20).
            self.hessian_scaled = false;
            self.short_steps = 0;
            self.near_short_steps = 0;
        }
        self.update_hessian(&cur, &next);
        self.count_quiet_step(&cur, &next);
        self.measure(&next);
        record.step = alpha;
        record.corrected = corrected;
        record.evaluations = self.evaluations;
        let state = state.param(next.x.clone()).cost(merit);
        self.current = Some(next);
        Ok((state, self.emit(record)))
    }
}
