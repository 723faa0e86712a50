//! The SQP iteration as an argmin [`Solver`].

use argmin::core::{ArgminError, Error, Problem, Solver, State, TerminationReason, KV};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::super::fd::{derivatives, Derivatives, FdError};
use super::super::nlp::{evaluate_checked, EvalError, Evaluation, Nlp};
use super::history::IterRecord;
use super::line_search::{Accepted, LineSearch};
use super::qp::{clamp_to_bounds, damped_bfgs, inf_norm, solve_qp, Iterate, QpStep};
use super::{check_input, Multipliers, SqpSettings, SqpState, SqpStatus};

/// Initial l1 penalty: order one, since the problem is scaled.
const INITIAL_PENALTY: f64 = 1.0;

/// What `next_iter` returns.
type Step = Result<(SqpState, Option<KV>), Error>;

/// The SQP solver (serializable for checkpoints: it owns no Clarabel solver).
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
    pub(super) evaluations: u64,
    pub(super) status: Option<SqpStatus>,
    pub(super) message: String,
}

impl Sqp {
    pub fn new(settings: SqpSettings) -> Self {
        Sqp {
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
            evaluations: 0,
            status: None,
            message: String::new(),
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

    /// Ends the run with `status` and `message` after the iteration `record`.
    fn exit(
        &mut self,
        state: SqpState,
        record: IterRecord,
        status: SqpStatus,
        message: String,
    ) -> Step {
        let state = self.finish(state, status, message);
        Ok((state, Some(record.to_kv())))
    }

    pub(super) fn evaluate<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        x: &[f64],
    ) -> Result<Result<Evaluation, EvalError>, Error> {
        self.evaluations += 1;
        problem.problem("evaluate", |p| Ok(evaluate_checked(p, x)))
    }

    fn derivatives<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        x: &[f64],
        eval: &Evaluation,
    ) -> Result<Result<Derivatives, FdError>, Error> {
        let mut count = 0;
        let (lower, upper, fd) = (&self.lower, &self.upper, &self.settings.fd);
        let result = problem.problem("derivatives", |p| {
            Ok(derivatives(p, x, eval, lower, upper, fd, &mut count))
        })?;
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
        let normal = solve_qp(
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
                solve_qp(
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
    /// Wright, Theorem 17.3): it may decay after elastic iterations.
    fn update_penalty(&mut self) {
        let lam_max = inf_norm(&self.multipliers.eq).max(inf_norm(&self.multipliers.ineq));
        let r = 2.0 * lam_max;
        self.penalty = r.max(0.5 * (self.penalty + r));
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
        if self.kkt <= tol.opt_tol && viol <= tol.feas_tol {
            let message = format!(
                "KKT optimality {:.3e} <= {:.1e} and violation {viol:.3e} <= {:.1e}",
                self.kkt, tol.opt_tol, tol.feas_tol
            );
            return Some((SqpStatus::Converged, message));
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
                let message = format!(
                    "QP step {d_norm:.3e} below step_tol at a feasible point (violation {viol:.3e}, KKT optimality {:.3e})",
                    self.kkt
                );
                return Some((SqpStatus::Converged, message));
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
            let message = format!(
                "predicted merit decrease {:.3e} below opt_tol at a feasible point (violation {viol:.3e}, KKT optimality {:.3e}; {reason})",
                -search.slope, self.kkt
            );
            return (SqpStatus::Converged, message);
        }
        let status = SqpStatus::LineSearchFailed { reason };
        let message = status.to_string();
        (status, message)
    }

    /// Quasi-Newton update from `cur` to `next` with the current multipliers at both points.
    fn update_hessian(&mut self, cur: &Iterate, next: &Iterate) {
        let n = cur.x.len();
        let (eq, ineq) = (&self.multipliers.eq, &self.multipliers.ineq);
        let s = DVector::from_iterator(n, next.x.iter().zip(&cur.x).map(|(a, b)| a - b));
        let y = next.lagrangian_gradient(eq, ineq) - cur.lagrangian_gradient(eq, ineq);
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
        self.kkt = it.kkt(&self.multipliers);
        let cost = self.merit(&it.eval);
        self.current = Some(it);
        Ok((state.cost(cost), None))
    }

    fn next_iter(&mut self, problem: &mut Problem<P>, state: SqpState) -> Step {
        let cur = self.current.clone().ok_or(ArgminError::NotInitialized {
            text: "SQP iterate missing".to_string(),
        })?;
        let iteration = state.get_iter();
        let (qp, elastic) = match self.subproblem(&cur) {
            Ok(s) => s,
            Err(reason) => {
                let record = self.record(iteration, &cur, true);
                let status = SqpStatus::QpFailed { reason };
                let message = status.to_string();
                return self.exit(state, record, status, message);
            }
        };
        self.multipliers = qp.multipliers;
        self.kkt = cur.kkt(&self.multipliers);
        let d = self.bounded_step(&cur, &qp.d);
        let v_lin = cur.linearized_violation(&d);
        if !elastic {
            self.update_penalty();
        }
        let mut record = self.record(iteration, &cur, elastic);
        if let Some((status, message)) = self.stop_before_search(&cur, &d, v_lin, elastic) {
            return self.exit(state, record, status, message);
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
            merit,
            alpha,
            corrected,
        } = match searched {
            Ok(a) => a,
            Err(reason) => {
                let (status, message) = self.line_search_failure(&cur, &search, reason);
                return self.exit(state, record, status, message);
            }
        };

        let deriv = match self.derivatives(problem, &x, &eval)? {
            Ok(dv) => dv,
            Err(e) => {
                let status = SqpStatus::EvaluationFailed {
                    reason: format!(
                        "at the point accepted by the line search (step {alpha:.3e}): {e}"
                    ),
                };
                let message = format!("{status}; the result is the iterate before that step");
                record.evaluations = self.evaluations;
                return self.exit(state, record, status, message);
            }
        };
        let next = Iterate { x, eval, deriv };
        self.update_hessian(&cur, &next);
        self.kkt = next.kkt(&self.multipliers);
        record.step = alpha;
        record.corrected = corrected;
        record.evaluations = self.evaluations;
        let state = state.param(next.x.clone()).cost(merit);
        self.current = Some(next);
        Ok((state, Some(record.to_kv())))
    }
}
