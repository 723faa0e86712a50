//! The l1 merit function and its backtracking Armijo line search with a
//! second-order correction.

use argmin::core::{Error, Problem};
use nalgebra::{DMatrix, DVector};

use super::super::nlp::{Evaluation, Nlp};
use super::driver::Sqp;
use super::qp::{clamp_to_bounds, solve_qp, Iterate};

impl Sqp {
    pub(super) fn merit(&self, eval: &Evaluation) -> f64 {
        eval.objective + self.penalty * eval.l1_violation()
    }

    /// Backtracking Armijo search on the l1 merit along `search.d`; a failed
    /// evaluation halves the step. When the full step is rejected, one
    /// second-order correction is tried first against the Maratos effect
    /// (Nocedal & Wright, sections 15.5-15.6 and 18.3): the QP is re-solved with
    /// the constraints' constants c(x + d) - J d.
    pub(super) fn line_search<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        cur: &Iterate,
        search: &LineSearch<'_>,
    ) -> Result<Result<Accepted, String>, Error> {
        let (merit0, slope) = (search.merit0, search.slope);
        let mut alpha = 1.0;
        let mut last_failure: Option<String> = None;
        loop {
            if alpha < self.settings.min_step {
                let mut reason = format!(
                    "no sufficient decrease of the l1 merit function down to step {alpha:.3e} (merit {merit0:.9e}, slope {slope:.3e})"
                );
                if let Some(f) = &last_failure {
                    reason.push_str("; last failed evaluation ");
                    reason.push_str(f);
                }
                return Ok(Err(reason));
            }
            let xt = self.trial_point(cur, search.d, alpha);
            match self.evaluate(problem, &xt)? {
                Err(e) => {
                    last_failure = Some(format!("at step {alpha:.3e}: {e}"));
                    alpha *= 0.5;
                }
                Ok(et) => {
                    let mt = self.merit(&et);
                    if mt <= merit0 + self.settings.armijo * alpha * slope {
                        return Ok(Ok(Accepted {
                            x: xt,
                            eval: et,
                            merit: mt,
                            alpha,
                            corrected: false,
                        }));
                    }
                    if alpha == 1.0 && search.second_order_correction {
                        if let Some(a) = self.corrected_step(problem, cur, search, &et)? {
                            return Ok(Ok(a));
                        }
                    }
                    // Safeguarded quadratic interpolation (Nocedal & Wright, 3.5).
                    let curvature = mt - merit0 - slope * alpha;
                    let trial = -slope * alpha * alpha / (2.0 * curvature);
                    alpha = trial.clamp(0.1 * alpha, 0.5 * alpha);
                }
            }
        }
    }

    /// The second-order-corrected full step, if it gives sufficient decrease.
    fn corrected_step<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        cur: &Iterate,
        search: &LineSearch<'_>,
        full: &Evaluation,
    ) -> Result<Option<Accepted>, Error> {
        let shift = |c: &[f64], jac: &DMatrix<f64>| -> Vec<f64> {
            (DVector::from_column_slice(c) - jac * search.d)
                .iter()
                .copied()
                .collect()
        };
        let c_eq = shift(&full.eq, &cur.deriv.jac_eq);
        let c_in = shift(&full.ineq, &cur.deriv.jac_in);
        let Ok(qp) = solve_qp(
            cur,
            (&c_eq, &c_in),
            &self.hessian,
            &self.lower,
            &self.upper,
            None,
        ) else {
            return Ok(None);
        };
        let xt = self.trial_point(cur, &qp.d, 1.0);
        let Ok(et) = self.evaluate(problem, &xt)? else {
            return Ok(None);
        };
        let mt = self.merit(&et);
        Ok(
            (mt <= search.merit0 + self.settings.armijo * search.slope).then_some(Accepted {
                x: xt,
                eval: et,
                merit: mt,
                alpha: 1.0,
                corrected: true,
            }),
        )
    }

    /// x + alpha d, kept exactly inside the bounds.
    fn trial_point(&self, cur: &Iterate, d: &DVector<f64>, alpha: f64) -> Vec<f64> {
        let mut xt: Vec<f64> = cur
            .x
            .iter()
            .zip(d.iter())
            .map(|(x, d)| x + alpha * d)
            .collect();
        clamp_to_bounds(&mut xt, &self.lower, &self.upper);
        xt
    }
}

/// A line search along `d` from merit `merit0` with directional derivative `slope`.
pub(super) struct LineSearch<'a> {
    pub(super) d: &'a DVector<f64>,
    pub(super) merit0: f64,
    pub(super) slope: f64,
    pub(super) second_order_correction: bool,
}

/// The point a line search accepted.
pub(super) struct Accepted {
    pub(super) x: Vec<f64>,
    pub(super) eval: Evaluation,
    pub(super) merit: f64,
    pub(super) alpha: f64,
    /// Reached by the second-order correction.
    pub(super) corrected: bool,
}
