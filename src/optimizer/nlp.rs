//! The nonlinear program seen by the optimizer.

use serde::{Deserialize, Serialize};

/// min f(x) s.t. c_eq(x) = 0, c_in(x) <= 0, lower <= x <= upper.
///
/// All values are already scaled to order one by the caller. Infinite bounds
/// (`f64::INFINITY`, `f64::NEG_INFINITY`) mean "unbounded".
pub trait Nlp: Sync {
    fn num_vars(&self) -> usize;
    fn num_eq(&self) -> usize;
    fn num_ineq(&self) -> usize;
    fn bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// One evaluation gives objective and all constraints (a trajectory is flown
    /// once for all of them).
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvalError>;
    /// The values at `x`, a finite difference's perturbation of `base` (the point whose
    /// derivatives are formed): a model may compute them on the discretization it chose at
    /// `base`, so that the differences are those of one smooth function. It may be called
    /// before `base` itself is evaluated, beside it (neighbours flown ahead of a trial).
    fn evaluate_perturbed(&self, x: &[f64], base: &[f64]) -> Result<Evaluation, EvalError> {
        let _ = base;
        self.evaluate(x)
    }
    /// Called at each point a line search accepts, before anything else there: a model may
    /// let go of what it kept of the other points it evaluated, which no step from `x` returns to.
    fn accepted(&self, x: &[f64]) {
        let _ = x;
    }
    /// Called at each point a line search accepts: a model whose discretization was chosen at
    /// an earlier point (adaptive steps, replayed) may choose it afresh at `x` if it has grown
    /// inaccurate there, and says so (the evaluations at `x` then change).
    fn refresh(&self, x: &[f64]) -> bool {
        let _ = x;
        false
    }
    /// Takes the discretization [`Nlp::refresh`] chose at `x` (a resumed run's).
    fn discretize_at(&self, x: &[f64]) {
        let _ = x;
    }
    /// Estimated cost of a perturbation of the last evaluated point that moves variable
    /// `index`, relative to a whole evaluation: finite differences start the costliest first.
    fn neighbour_cost(&self, index: usize) -> f64 {
        let _ = index;
        1.0
    }
    /// Estimated cost (as [`Nlp::neighbour_cost`]) of the work the caller does at the run's
    /// last point once it ends, if [`Nlp::prepare_last_point`] can do it ahead.
    fn last_point_cost(&self) -> Option<f64> {
        None
    }
    /// Does that work at `x` ahead, in case `x` is the last point: the derivatives call it
    /// where a thread would otherwise wait. The outcome must not depend on when it is done.
    fn prepare_last_point(&self, x: &[f64]) {
        let _ = x;
    }
}

impl<T: Nlp + ?Sized> Nlp for &T {
    fn num_vars(&self) -> usize {
        (**self).num_vars()
    }
    fn num_eq(&self) -> usize {
        (**self).num_eq()
    }
    fn num_ineq(&self) -> usize {
        (**self).num_ineq()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (**self).bounds()
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvalError> {
        (**self).evaluate(x)
    }
    fn evaluate_perturbed(&self, x: &[f64], base: &[f64]) -> Result<Evaluation, EvalError> {
        (**self).evaluate_perturbed(x, base)
    }
    fn accepted(&self, x: &[f64]) {
        (**self).accepted(x)
    }
    fn refresh(&self, x: &[f64]) -> bool {
        (**self).refresh(x)
    }
    fn discretize_at(&self, x: &[f64]) {
        (**self).discretize_at(x)
    }
    fn neighbour_cost(&self, index: usize) -> f64 {
        (**self).neighbour_cost(index)
    }
    fn last_point_cost(&self) -> Option<f64> {
        (**self).last_point_cost()
    }
    fn prepare_last_point(&self, x: &[f64]) {
        (**self).prepare_last_point(x)
    }
}

/// Points equal to the bit.
pub fn same_point(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits())
}

/// Objective and constraint values at one point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub objective: f64,
    pub eq: Vec<f64>,
    pub ineq: Vec<f64>,
}

impl Evaluation {
    /// Largest violation: max(|c_eq|, max(0, c_in)), 0 without constraints.
    pub fn max_violation(&self) -> f64 {
        let eq = self.eq.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
        self.ineq.iter().fold(eq, |m, c| m.max(*c))
    }

    /// l1 violation: sum |c_eq| + sum max(0, c_in), summed in index order.
    pub fn l1_violation(&self) -> f64 {
        let eq: f64 = self.eq.iter().map(|c| c.abs()).sum();
        eq + self.ineq.iter().map(|c| c.max(0.0)).sum::<f64>()
    }
}

/// Why an evaluation gave no usable values.
#[derive(Clone, Debug, PartialEq, thiserror::Error, Serialize, Deserialize)]
pub enum EvalError {
    /// The model failed, e.g. "propagation failed: ground impact at t = 12.3 s".
    #[error("{0}")]
    Failed(String),
}

/// Evaluates `problem` at `x` and checks that the answer has the declared sizes
/// and only finite values (a NaN or wrong length is a failed evaluation).
pub fn evaluate_checked<P: Nlp + ?Sized>(problem: &P, x: &[f64]) -> Result<Evaluation, EvalError> {
    checked(problem, problem.evaluate(x)?)
}

/// [`Nlp::evaluate_perturbed`], checked as [`evaluate_checked`].
pub fn evaluate_perturbed_checked<P: Nlp + ?Sized>(
    problem: &P,
    x: &[f64],
    base: &[f64],
) -> Result<Evaluation, EvalError> {
    checked(problem, problem.evaluate_perturbed(x, base)?)
}

fn checked<P: Nlp + ?Sized>(problem: &P, eval: Evaluation) -> Result<Evaluation, EvalError> {
    let (m_eq, m_in) = (problem.num_eq(), problem.num_ineq());
    if eval.eq.len() != m_eq || eval.ineq.len() != m_in {
        return Err(EvalError::Failed(format!(
            "evaluation returned {} equality and {} inequality values, expected {m_eq} and {m_in}",
            eval.eq.len(),
            eval.ineq.len()
        )));
    }
    if !eval.objective.is_finite() {
        return Err(EvalError::Failed(format!(
            "objective is not finite ({})",
            eval.objective
        )));
    }
    if let Some(i) = eval.eq.iter().position(|c| !c.is_finite()) {
        return Err(EvalError::Failed(format!(
            "equality constraint {i} is not finite ({})",
            eval.eq[i]
        )));
    }
    if let Some(i) = eval.ineq.iter().position(|c| !c.is_finite()) {
        return Err(EvalError::Failed(format!(
            "inequality constraint {i} is not finite ({})",
            eval.ineq[i]
        )));
    }
    Ok(eval)
}
