//! The l1 merit function and its backtracking Armijo line search with a
//! second-order correction.

use std::time::Instant;

use argmin::core::{Error, Problem};
use nalgebra::{DMatrix, DVector};

use super::super::fd::{neighbours_ahead, Derivatives, FdError};
use super::super::nlp::{evaluate_checked, EvalError, Evaluation, Nlp};
use super::driver::Sqp;
use super::qp::{clamp_to_bounds, Iterate};
use super::Timing;

impl Sqp {
    pub(super) fn merit(&self, eval: &Evaluation) -> f64 {
        eval.objective + self.penalty * eval.l1_violation()
    }

    /// Backtracking Armijo search on the l1 merit along `search.d`; a failed
    /// evaluation halves the step. A point accepted is the next iterate only if its
    /// derivatives can be formed: if not, it is rejected and the search goes on as from a
    /// failed evaluation (or from a failed correction), up to [`DERIVATIVE_REJECTIONS`]
    /// times. When the full step is rejected, one
    /// second-order correction is tried first against the Maratos effect
    /// (Nocedal & Wright, sections 15.5-15.6 and 18.3): the QP is re-solved with
    /// the constraints' constants c(x + d) - J d.
    ///
    /// With more than one thread some trials are flown ahead, beside the one the
    /// search needs: the backtracked step beside the corrected one (or the step
    /// after it, if flown already); after a search that backtracked, the step
    /// [`GUESSED_STEP`] beside the full one; neighbours of a lone trial beside it.
    /// The search takes trials in the serial order and counts only those it takes,
    /// so it accepts the same step after the same evaluations whatever the threads.
    pub(super) fn line_search<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        cur: &Iterate,
        search: &LineSearch<'_>,
    ) -> Result<Result<Accepted, SearchFailure>, Error> {
        let (merit0, slope) = (search.merit0, search.slope);
        let spare = rayon::current_num_threads() > 1;
        let guess = std::mem::take(&mut self.backtracked) && spare;
        let correct_again = std::mem::take(&mut self.corrected);
        let mut alpha = 1.0;
        let mut last_failure: Option<String> = None;
        let mut rejected = Rejections::default();
        let mut flown: Vec<Flown> = Vec::new();
        self.ahead.clear();
        loop {
            if alpha < self.settings.min_step {
                if rejected.count > 0 {
                    return Ok(Err(SearchFailure::Derivatives(format!(
                        "{}; no other step down to {alpha:.3e} gave sufficient decrease of the l1 merit function",
                        rejected.account()
                    ))));
                }
                let mut reason = format!(
                    "no sufficient decrease of the l1 merit function down to step {alpha:.3e} (merit {merit0:.9e}, slope {slope:.3e})"
                );
                if let Some(f) = &last_failure {
                    reason.push_str("; last failed evaluation ");
                    reason.push_str(f);
                }
                return Ok(Err(SearchFailure::NoDecrease(reason)));
            }
            let xt = self.trial_point(cur, search.d, alpha);
            let evaluated = match flown.iter().position(|f| f.alpha == alpha) {
                Some(k) => {
                    self.count_evaluation(problem);
                    flown.swap_remove(k).eval
                }
                None if alpha == 1.0 && guess && GUESSED_STEP >= self.settings.min_step => {
                    let xg = self.trial_point(cur, search.d, GUESSED_STEP);
                    let (e, g) = self.evaluate_pair(problem, &xt, &xg)?;
                    flown.push(Flown {
                        alpha: GUESSED_STEP,
                        eval: g,
                    });
                    e
                }
                None => self.evaluate_trial(problem, &xt)?,
            };
            let et = match evaluated {
                Err(e) => {
                    last_failure = Some(format!("at step {alpha:.3e}: {e}"));
                    alpha *= 0.5;
                    continue;
                }
                Ok(et) => et,
            };
            let next = match self.judge(search, alpha, &et) {
                Judged::Accepted(merit) => match self.settle(problem, &xt, et, merit)? {
                    Settled::Formed(eval, merit, deriv) => {
                        self.backtracked = alpha < 1.0;
                        return Ok(Ok(Accepted {
                            x: xt,
                            eval,
                            deriv,
                            merit,
                            alpha,
                            corrected: false,
                        }));
                    }
                    Settled::NotFlown(e) => {
                        last_failure = Some(format!(
                            "at step {alpha:.3e}, on the steps chosen afresh there: {e}"
                        ));
                        alpha *= 0.5;
                        continue;
                    }
                    Settled::NoDerivatives(e) => {
                        if let Some(failure) = rejected.add(alpha, false, e) {
                            return Ok(Err(failure));
                        }
                        alpha *= 0.5;
                        continue;
                    }
                },
                Judged::Next(next) => next,
            };
            if alpha == 1.0 && search.second_order_correction {
                // After a search that took its correction, the correction's neighbours are
                // flown beside it (its derivatives if it is taken again), else the backtracked
                // step.
                let beside = (spare && !correct_again)
                    .then(|| self.step_after_flown(search, next, &flown))
                    .flatten();
                let xb = beside.map(|b| self.trial_point(cur, search.d, b));
                let (corrected, back) = self.corrected_step(problem, cur, search, &et, xb)?;
                if let Some((x, eval, merit)) = corrected {
                    match self.settle(problem, &x, eval, merit)? {
                        Settled::Formed(eval, merit, deriv) => {
                            self.corrected = true;
                            return Ok(Ok(Accepted {
                                x,
                                eval,
                                deriv,
                                merit,
                                alpha,
                                corrected: true,
                            }));
                        }
                        Settled::NotFlown(e) => {
                            last_failure =
                                Some(format!("corrected, on the steps chosen afresh there: {e}"));
                        }
                        Settled::NoDerivatives(e) => {
                            if let Some(failure) = rejected.add(alpha, true, e) {
                                return Ok(Err(failure));
                            }
                        }
                    }
                }
                if let (Some(alpha), Some(eval)) = (beside, back) {
                    flown.push(Flown { alpha, eval });
                }
            }
            alpha = next;
        }
    }

    /// Whether the trial at step `alpha` is accepted, with its merit, or else the step to try
    /// next by safeguarded quadratic interpolation (Nocedal & Wright, 3.5).
    fn judge(&self, search: &LineSearch<'_>, alpha: f64, et: &Evaluation) -> Judged {
        let (merit0, slope) = (search.merit0, search.slope);
        let mt = self.merit(et);
        if mt <= merit0 + self.settings.armijo * alpha * slope {
            return Judged::Accepted(mt);
        }
        let curvature = mt - merit0 - slope * alpha;
        let trial = -slope * alpha * alpha / (2.0 * curvature);
        Judged::Next(trial.clamp(0.1 * alpha, 0.5 * alpha))
    }

    /// The step to fly beside the correction: `next`, or if that was flown ahead and is
    /// rejected, the step after it (`None` if that is accepted or below the smallest step).
    fn step_after_flown(&self, search: &LineSearch<'_>, next: f64, flown: &[Flown]) -> Option<f64> {
        let step = match flown.iter().find(|f| f.alpha == next).map(|f| &f.eval) {
            None => next,
            Some(Err(_)) => 0.5 * next,
            Some(Ok(e)) => match self.judge(search, next, e) {
                Judged::Accepted(_) => return None,
                Judged::Next(after) => after,
            },
        };
        (step >= self.settings.min_step).then_some(step)
    }

    /// The derivatives at `x`, a point the search accepts with evaluation `eval` and merit
    /// `merit`; first, if the problem chooses its discretization afresh at `x`, its evaluation
    /// and merit on it.
    fn settle<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        x: &[f64],
        eval: Evaluation,
        merit: f64,
    ) -> Result<Settled, Error> {
        if let Some(p) = problem.problem.as_ref() {
            p.accepted(x);
        }
        let (eval, merit) = if problem.problem.as_ref().is_some_and(|p| p.refresh(x)) {
            self.discretized_at = Some(x.to_vec());
            // Neighbours flown ahead on the old discretization no longer apply.
            self.ahead.clear();
            match self.evaluate(problem, x)? {
                Ok(e) => {
                    let merit = self.merit(&e);
                    (e, merit)
                }
                Err(e) => return Ok(Settled::NotFlown(e)),
            }
        } else {
            (eval, merit)
        };
        Ok(match self.derivatives(problem, x, &eval)? {
            Ok(deriv) => Settled::Formed(eval, merit, deriv),
            Err(e) => Settled::NoDerivatives(e),
        })
    }

    /// Evaluates trial point `x`; spare threads meanwhile evaluate the neighbours of `x`
    /// the derivatives there would start first.
    fn evaluate_trial<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        x: &[f64],
    ) -> Result<Result<Evaluation, EvalError>, Error> {
        let spare = rayon::current_num_threads().saturating_sub(1);
        if spare == 0 {
            return self.evaluate(problem, x);
        }
        self.evaluations += 1;
        let (lower, upper, fd) = (&self.lower, &self.upper, &self.fd);
        let start = Instant::now();
        let flown = problem.problem("evaluate", |p| {
            Ok(rayon::join(
                || evaluate_checked(p, x),
                || neighbours_ahead(p, x, lower, upper, fd, spare),
            ))
        });
        let (eval, ahead) = Timing::add(&mut self.timing.evaluations_s, start, flown)?;
        self.ahead.extend(ahead);
        Ok(eval)
    }

    /// Evaluates `x` and, beside it, `ahead` (not counted: [`Sqp::count_evaluation`] counts
    /// it when the search takes it).
    #[allow(clippy::type_complexity)]
    fn evaluate_pair<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        x: &[f64],
        ahead: &[f64],
    ) -> Result<(Result<Evaluation, EvalError>, Result<Evaluation, EvalError>), Error> {
        self.evaluations += 1;
        let start = Instant::now();
        let flown = problem.problem("evaluate", |p| {
            Ok(rayon::join(
                || evaluate_checked(p, x),
                || evaluate_checked(p, ahead),
            ))
        });
        Timing::add(&mut self.timing.evaluations_s, start, flown)
    }

    /// Counts an evaluation made ahead, when it is used.
    fn count_evaluation<P>(&mut self, problem: &mut Problem<P>) {
        self.evaluations += 1;
        *problem.counts.entry("evaluate").or_insert(0) += 1;
    }

    /// The second-order-corrected full step (point, evaluation, merit), if it gives
    /// sufficient decrease; and the evaluation of `backtracked`, flown alongside it when given
    /// and the correction is tried.
    #[allow(clippy::type_complexity)]
    fn corrected_step<P: Nlp>(
        &mut self,
        problem: &mut Problem<P>,
        cur: &Iterate,
        search: &LineSearch<'_>,
        full: &Evaluation,
        backtracked: Option<Vec<f64>>,
    ) -> Result<(Option<Corrected>, Option<Result<Evaluation, EvalError>>), Error> {
        let shift = |c: &[f64], jac: &DMatrix<f64>| -> Vec<f64> {
            (DVector::from_column_slice(c) - jac * search.d)
                .iter()
                .copied()
                .collect()
        };
        let c_eq = shift(&full.eq, &cur.deriv.jac_eq);
        let c_in = shift(&full.ineq, &cur.deriv.jac_in);
        let start = Instant::now();
        let qp = self.qp.solve(
            cur,
            (&c_eq, &c_in),
            &self.hessian,
            &self.lower,
            &self.upper,
            None,
        );
        let Ok(qp) = Timing::add(&mut self.timing.qp_s, start, qp) else {
            return Ok((None, None));
        };
        let xt = self.trial_point(cur, &qp.d, 1.0);
        let (corrected, back) = match &backtracked {
            Some(xb) => {
                let (et, eb) = self.evaluate_pair(problem, &xt, xb)?;
                (et, Some(eb))
            }
            None => (self.evaluate_trial(problem, &xt)?, None),
        };
        let Ok(et) = corrected else {
            return Ok((None, back));
        };
        let mt = self.merit(&et);
        let accepted =
            (mt <= search.merit0 + self.settings.armijo * search.slope).then_some((xt, et, mt));
        Ok((accepted, back))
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

/// The step flown beside the full one after a search that backtracked: the safeguard's
/// lower end at the full step, which a full step whose merit rose far gives.
const GUESSED_STEP: f64 = 0.1;

/// An accepted point settled: evaluated again if the problem chose its discretization afresh
/// there ([`Nlp::refresh`]), with its derivatives.
enum Settled {
    Formed(Evaluation, f64, Derivatives),
    /// On the discretization chosen afresh it does not evaluate.
    NotFlown(EvalError),
    NoDerivatives(FdError),
}

/// Points accepted by a search but rejected for their derivatives, after which it ends.
const DERIVATIVE_REJECTIONS: u32 = 10;

/// A second-order-corrected point with sufficient decrease: point, evaluation, merit.
type Corrected = (Vec<f64>, Evaluation, f64);

/// The accepted points a search rejected because their derivatives failed.
#[derive(Default)]
struct Rejections {
    count: u32,
    /// The last: its step, whether corrected, and why.
    last: Option<(f64, bool, FdError)>,
}

impl Rejections {
    /// Notes a rejection; the failure that ends the search once there are
    /// [`DERIVATIVE_REJECTIONS`].
    fn add(&mut self, alpha: f64, corrected: bool, error: FdError) -> Option<SearchFailure> {
        self.count += 1;
        self.last = Some((alpha, corrected, error));
        (self.count >= DERIVATIVE_REJECTIONS).then(|| SearchFailure::Derivatives(self.account()))
    }

    fn account(&self) -> String {
        let (alpha, corrected, error) = self.last.as_ref().expect("a rejection was noted");
        let corrected = if *corrected { ", corrected" } else { "" };
        format!(
            "the finite differences failed at each of the {} point(s) the line search accepted, the last at step {alpha:.3e}{corrected}: {error}",
            self.count
        )
    }
}

/// Why a line search found no next iterate.
pub(super) enum SearchFailure {
    /// No step down to `min_step` gave sufficient decrease.
    NoDecrease(String),
    /// Steps that did had no derivatives.
    Derivatives(String),
}

/// A trial flown ahead of the search, with its step.
struct Flown {
    alpha: f64,
    eval: Result<Evaluation, EvalError>,
}

/// A trial judged: accepted with its merit, or the step to try next.
enum Judged {
    Accepted(f64),
    Next(f64),
}

/// A line search along `d` from merit `merit0` with directional derivative `slope`.
pub(super) struct LineSearch<'a> {
    pub(super) d: &'a DVector<f64>,
    pub(super) merit0: f64,
    pub(super) slope: f64,
    pub(super) second_order_correction: bool,
}

/// The point a line search accepted, with its derivatives.
pub(super) struct Accepted {
    pub(super) x: Vec<f64>,
    pub(super) eval: Evaluation,
    pub(super) deriv: Derivatives,
    pub(super) merit: f64,
    pub(super) alpha: f64,
    /// Reached by the second-order correction.
    pub(super) corrected: bool,
}
