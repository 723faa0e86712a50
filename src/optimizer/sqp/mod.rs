//! Sequential quadratic programming with a damped-BFGS Hessian, an l1 exact
//! penalty merit function and an elastic mode for inconsistent linearizations
//! (Nocedal & Wright, "Numerical Optimization", 2nd ed., 2006, chapter 18;
//! Powell, "A fast algorithm for nonlinearly constrained optimization
//! calculations", 1978; Fletcher's Sl1QP and Gill, Murray & Saunders' SNOPT
//! for elastic mode).
//!
//! Each iteration solves, with Clarabel,
//!
//! ```text
//! min 1/2 d'Bd + g'd   s.t.  c_eq + J_eq d = 0,  c_in + J_in d <= 0,  lower - x <= d <= upper - x
//! ```
//!
//! and searches along `d` on `phi(x) = f + rho (sum |c_eq| + sum max(0, c_in))`.
//! The solver is an argmin [`Solver`](argmin::core::Solver) ([`driver`]); [`solve`]
//! runs it with argmin's [`Executor`], a [`ProgressObserver`] and optional file
//! checkpoints ([`checkpoint`]). The QP and BFGS update are in [`qp`], the merit
//! and line search in [`line_search`], the iteration records in [`history`].

mod checkpoint;
mod driver;
mod history;
mod line_search;
mod qp;

use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;

use argmin::core::observers::ObserverMode;
use argmin::core::{Executor, IterState, State};
use serde::{Deserialize, Serialize};

use super::fd::{FdSettings, Neighbour};
use super::nlp::Nlp;
use checkpoint::ResumableCheckpoint;

pub use driver::Sqp;
pub use history::{history_csv, IterRecord, ProgressObserver};

/// The argmin state of the SQP solver: the parameter is `x`, the cost the merit.
pub type SqpState = IterState<Vec<f64>, (), (), (), (), f64>;

/// Called with each iteration's record as it is made.
pub type ProgressFn = Arc<dyn Fn(&IterRecord) + Send + Sync>;

/// Settings of [`solve`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SqpSettings {
    /// Maximum number of SQP iterations (QP solves).
    pub max_iters: u64,
    /// Bound on the scaled KKT stationarity ||grad L||_inf / max(1, ||g||_inf)
    /// and on the scaled complementarity (see [`SqpResult::complementarity`]).
    pub opt_tol: f64,
    /// Bound on the largest constraint violation.
    pub feas_tol: f64,
    /// A QP step with ||d||_inf <= step_tol * max(1, ||x||_inf) at a feasible
    /// point that fails the KKT test is a stall.
    pub step_tol: f64,
    /// Difference rule. Forward differences switch to central ones (steps
    /// h^(2/3), the optimal central step for the noise that makes h optimal
    /// for forward ones) when the run stalls with them.
    pub fd: FdSettings,
    /// Armijo sufficient-decrease fraction of the merit's directional derivative.
    pub armijo: f64,
    /// The line search fails below this step length.
    pub min_step: f64,
    /// Smallest l1 penalty on the elastic slacks.
    pub elastic_weight: f64,
    pub checkpoint: Option<CheckpointSettings>,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iters: 100,
            opt_tol: 1e-6,
            feas_tol: 1e-6,
            step_tol: 1e-10,
            fd: FdSettings::default(),
            armijo: 1e-4,
            min_step: 1e-10,
            elastic_weight: 100.0,
            checkpoint: None,
        }
    }
}

impl SqpSettings {
    fn validate(&self, n: usize) -> Result<(), SqpError> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SqpError::InvalidInput(format!(
                    "{name} must be positive and finite, got {v}"
                )))
            }
        };
        positive("opt_tol", self.opt_tol)?;
        positive("feas_tol", self.feas_tol)?;
        positive("step_tol", self.step_tol)?;
        positive("elastic_weight", self.elastic_weight)?;
        positive("min_step", self.min_step)?;
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return Err(SqpError::InvalidInput(format!(
                "armijo must be in (0, 0.5), got {}",
                self.armijo
            )));
        }
        if self.min_step >= 1.0 {
            return Err(SqpError::InvalidInput(format!(
                "min_step must be below 1, got {}",
                self.min_step
            )));
        }
        if let Some(c) = &self.checkpoint {
            if c.every == 0 {
                return Err(SqpError::InvalidInput(
                    "checkpoint.every must be at least 1".to_string(),
                ));
            }
        }
        self.fd
            .validate(n)
            .map_err(|e| SqpError::InvalidInput(e.to_string()))
    }
}

/// Save the solver, with the history so far, every `every` iterations to
/// `directory/name.arg` (atomically). A run whose checkpoint file exists
/// resumes from it (with the new `max_iters`) if it was saved with the same
/// `key`; delete the file to start afresh.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointSettings {
    pub directory: PathBuf,
    pub name: String,
    pub every: u64,
    /// Identifies the problem (e.g. a hash of its file): a checkpoint saved
    /// with another key is refused.
    pub key: u64,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SqpStatus {
    /// KKT stationarity, feasibility and complementarity within tolerance.
    Converged,
    /// No further progress (negligible steps, no change of objective and
    /// violation, or no decrease the derivatives can resolve) without the KKT
    /// test passing; the message gives the KKT figures.
    Stalled,
    IterationLimit,
    /// Even the elastic QP cannot reduce the violation: locally infeasible.
    Infeasible {
        violation: f64,
    },
    /// The starting point, or its derivatives, could not be evaluated.
    EvaluationFailed {
        reason: String,
    },
    /// Every point the line search accepted (down to `min_step`, or a bounded number of
    /// them) was rejected because its finite-difference derivatives could not be formed.
    DerivativesFailed {
        reason: String,
    },
    LineSearchFailed {
        reason: String,
    },
    QpFailed {
        reason: String,
    },
}

impl SqpStatus {
    /// Short machine name.
    pub fn name(&self) -> &'static str {
        match self {
            SqpStatus::Converged => "converged",
            SqpStatus::Stalled => "stalled",
            SqpStatus::IterationLimit => "iteration_limit",
            SqpStatus::Infeasible { .. } => "infeasible",
            SqpStatus::EvaluationFailed { .. } => "evaluation_failed",
            SqpStatus::DerivativesFailed { .. } => "derivatives_failed",
            SqpStatus::LineSearchFailed { .. } => "line_search_failed",
            SqpStatus::QpFailed { .. } => "qp_failed",
        }
    }
}

impl fmt::Display for SqpStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SqpStatus::Converged => write!(f, "converged"),
            SqpStatus::Stalled => write!(f, "stalled short of the KKT tolerances"),
            SqpStatus::IterationLimit => write!(f, "iteration limit reached"),
            SqpStatus::Infeasible { violation } => write!(
                f,
                "locally infeasible: the elastic QP cannot reduce the constraint violation {violation:e}"
            ),
            SqpStatus::EvaluationFailed { reason } => write!(f, "evaluation failed: {reason}"),
            SqpStatus::DerivativesFailed { reason } => {
                write!(f, "derivatives failed: {reason}")
            }
            SqpStatus::LineSearchFailed { reason } => write!(f, "line search failed: {reason}"),
            SqpStatus::QpFailed { reason } => write!(f, "QP subproblem failed: {reason}"),
        }
    }
}

/// Errors that prevent a run: bad input, or argmin's framework (checkpoint files).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SqpError {
    #[error("invalid input: {0}")]
    InvalidInput(String),
    #[error("optimizer framework error: {0}")]
    Framework(String),
    #[error(
        "checkpoint {} belongs to another version of the problem (key {}, expected {expected:#018x}); delete it to start afresh",
        path.display(),
        found.map_or("none".to_string(), |k| format!("{k:#018x}"))
    )]
    ForeignCheckpoint {
        path: PathBuf,
        expected: u64,
        /// The checkpoint's key (`None`: saved without checkpoint settings).
        found: Option<u64>,
    },
}

/// Lagrange multipliers, with L = f + eq'c_eq + ineq'c_in + bounds'x: `bounds[i]`
/// is positive at an active upper bound and negative at an active lower bound.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Multipliers {
    pub eq: Vec<f64>,
    pub ineq: Vec<f64>,
    pub bounds: Vec<f64>,
}

/// Outcome of [`solve`]: the final iterate (not argmin's lowest-cost one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SqpResult {
    pub status: SqpStatus,
    /// Human-readable account of the status.
    pub message: String,
    pub x: Vec<f64>,
    /// Objective and constraints at `x` (NaN and empty if `x` was never evaluated).
    pub objective: f64,
    pub eq: Vec<f64>,
    pub ineq: Vec<f64>,
    /// Scaled KKT stationarity at `x` with `multipliers` (NaN if never evaluated).
    pub kkt_optimality: f64,
    /// Scaled complementarity at `x` with `multipliers`: the largest
    /// |lambda_i c_i| over inequality constraints and |lambda_j (x_j - bound_j)|
    /// over bounds, divided by max(1, |f|) (NaN if never evaluated).
    pub complementarity: f64,
    pub max_violation: f64,
    pub multipliers: Multipliers,
    pub iterations: u64,
    /// Problem evaluations, finite differences included.
    pub evaluations: u64,
    pub history: Vec<IterRecord>,
    /// Where the run's wall time went (this process only, not a checkpointed run's earlier part).
    #[serde(default)]
    pub timing: Timing,
}

/// Wall time by kind of work (seconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Evaluations of points (the start, the line search's trials, a point's evaluation on steps
    /// chosen afresh), with what spare threads flew beside them.
    pub evaluations_s: f64,
    /// The finite-difference evaluations not already flown beside a trial.
    pub derivatives_s: f64,
    /// The QP subproblems, second-order corrections included, with what a spare thread did
    /// beside one (the work at the run's last point, where it likely was that point).
    pub qp_s: f64,
}

impl Timing {
    /// Adds the time since `start` to `field`; returns `value`.
    pub(super) fn add<T>(field: &mut f64, start: std::time::Instant, value: T) -> T {
        *field += start.elapsed().as_secs_f64();
        value
    }
}

/// Checks the starting point, bounds and settings; returns the bounds.
pub(super) fn check_input<P: Nlp + ?Sized>(
    problem: &P,
    x0: &[f64],
    settings: &SqpSettings,
) -> Result<(Vec<f64>, Vec<f64>), SqpError> {
    let n = problem.num_vars();
    if x0.len() != n {
        return Err(SqpError::InvalidInput(format!(
            "starting point has {} entries for {n} variables",
            x0.len()
        )));
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(SqpError::InvalidInput(format!(
            "starting point x[{i}] = {} is not finite",
            x0[i]
        )));
    }
    let (lower, upper) = problem.bounds();
    if lower.len() != n || upper.len() != n {
        return Err(SqpError::InvalidInput(format!(
            "bounds have {} lower and {} upper entries for {n} variables",
            lower.len(),
            upper.len()
        )));
    }
    if let Some(i) = (0..n).find(|&i| lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i])
    {
        return Err(SqpError::InvalidInput(format!(
            "bounds of x[{i}] are inconsistent: [{}, {}]",
            lower[i], upper[i]
        )));
    }
    settings.validate(n)?;
    Ok((lower, upper))
}

/// Minimizes `problem` from `x0` (projected onto the bounds). Problems found
/// while solving (failed evaluations, infeasibility, ...) are statuses in the
/// result; errors are only bad input and framework failures.
pub fn solve<P: Nlp + ?Sized>(
    problem: &P,
    x0: &[f64],
    settings: &SqpSettings,
    progress: Option<ProgressFn>,
) -> Result<SqpResult, SqpError> {
    solve_from(problem, x0, settings, progress, Vec::new())
}

/// [`solve`], taking the neighbours of `x0` in `ahead` (from
/// [`neighbours_ahead`](super::fd::neighbours_ahead)) instead of evaluating them again.
pub fn solve_from<P: Nlp + ?Sized>(
    problem: &P,
    x0: &[f64],
    settings: &SqpSettings,
    progress: Option<ProgressFn>,
    ahead: Vec<Neighbour>,
) -> Result<SqpResult, SqpError> {
    check_input(problem, x0, settings)?;
    super::pool::run_alone(|| solve_here(problem, x0, settings, progress, ahead))
}

fn solve_here<P: Nlp + ?Sized>(
    problem: &P,
    x0: &[f64],
    settings: &SqpSettings,
    progress: Option<ProgressFn>,
    ahead: Vec<Neighbour>,
) -> Result<SqpResult, SqpError> {
    let max_iters = settings.max_iters;
    let mut sqp = Sqp::new(settings.clone());
    sqp.ahead = ahead;
    let mut executor = Executor::new(problem, sqp)
        .configure(|s| s.param(x0.to_vec()).max_iters(max_iters))
        .ctrlc(false);
    if let Some(callback) = progress {
        executor = executor.add_observer(ProgressObserver::new(callback), ObserverMode::Always);
    }
    if let Some(c) = &settings.checkpoint {
        let checkpoint = ResumableCheckpoint::new(c, max_iters);
        checkpoint.remove_stale_temp()?;
        executor = executor.checkpointing(checkpoint);
    }
    let result = executor.run().map_err(|e| {
        e.downcast::<SqpError>()
            .unwrap_or_else(|e| SqpError::Framework(e.to_string()))
    })?;
    let solver = result.solver();
    let state = result.state();
    let history = solver.history.clone();
    let (status, message) = match &solver.status {
        Some(s) => (s.clone(), solver.message.clone()),
        None => (
            SqpStatus::IterationLimit,
            format!(
                "{} after {} iterations (KKT stationarity {:.3e}, complementarity {:.3e}, violation {:.3e})",
                state.termination_status,
                state.get_iter(),
                solver.kkt,
                solver.complementarity,
                solver
                    .current
                    .as_ref()
                    .map_or(f64::NAN, |c| c.eval.max_violation())
            ),
        ),
    };
    let (x, objective, eq, ineq, max_violation) = match &solver.current {
        Some(c) => (
            c.x.clone(),
            c.eval.objective,
            c.eval.eq.clone(),
            c.eval.ineq.clone(),
            c.eval.max_violation(),
        ),
        None => (
            state.get_param().cloned().unwrap_or_else(|| x0.to_vec()),
            f64::NAN,
            Vec::new(),
            Vec::new(),
            f64::NAN,
        ),
    };
    Ok(SqpResult {
        status,
        message,
        x,
        objective,
        eq,
        ineq,
        kkt_optimality: solver.kkt,
        complementarity: solver.complementarity,
        max_violation,
        multipliers: solver.multipliers.clone(),
        iterations: state.get_iter(),
        evaluations: solver.evaluations,
        history,
        timing: solver.timing,
    })
}
