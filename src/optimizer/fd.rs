//! Finite-difference gradient and constraint Jacobians.
//!
//! Forward and central differences with per-variable steps (Dennis & Schnabel,
//! "Numerical Methods for Unconstrained Optimization and Nonlinear Equations",
//! 1983, chapter 5). One set of perturbed evaluations gives the
//! objective gradient and both Jacobians. Perturbed points never leave the bounds:
//! a step that would is taken to the other side (backward difference, or the
//! one-sided second-order formula for central differences). A perturbed evaluation
//! that fails is answered likewise: a failed forward difference is tried backward, and
//! a central difference with one failed side becomes the second-order formula on the
//! other (first order if its second point fails or leaves the bounds too).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::nlp::{evaluate_perturbed_checked, same_point, EvalError, Evaluation, Nlp};

/// Difference formula.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FdKind {
    /// (F(x + h) - F(x)) / h: one evaluation per variable, error O(h).
    Forward,
    /// (F(x + h) - F(x - h)) / 2h: two evaluations per variable, error O(h^2).
    Central,
}

/// Step rule: `step_i = rel_step * max(|x_i|, typical_i)`, or `abs_steps[i]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FdSettings {
    pub kind: FdKind,
    pub rel_step: f64,
    /// Typical magnitude of each variable; `None` means 1 for all.
    pub typical: Option<Vec<f64>>,
    /// Absolute step of each variable from the caller's scale; overrides `rel_step`.
    pub abs_steps: Option<Vec<f64>>,
}

impl FdSettings {
    /// Forward differences with `rel_step = sqrt(eps)` (Dennis & Schnabel, chapter 5).
    pub fn forward() -> Self {
        FdSettings {
            kind: FdKind::Forward,
            rel_step: f64::EPSILON.sqrt(),
            typical: None,
            abs_steps: None,
        }
    }

    /// Central differences with `rel_step = eps^(1/3)` (Dennis & Schnabel, chapter 5).
    pub fn central() -> Self {
        FdSettings {
            kind: FdKind::Central,
            rel_step: f64::EPSILON.cbrt(),
            typical: None,
            abs_steps: None,
        }
    }

    /// Central differences with the steps h^(2/3) of these forward ones: the
    /// optimal central step for the noise level that makes h the optimal
    /// forward step (Dennis & Schnabel, chapter 5).
    pub fn to_central(&self) -> Self {
        let rescale = |h: f64| h.powf(2.0 / 3.0);
        FdSettings {
            kind: FdKind::Central,
            rel_step: rescale(self.rel_step),
            typical: self.typical.clone(),
            abs_steps: self
                .abs_steps
                .as_ref()
                .map(|s| s.iter().map(|&h| rescale(h)).collect()),
        }
    }

    /// Checks the settings against a problem with `n` variables.
    pub fn validate(&self, n: usize) -> Result<(), FdError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.rel_step) {
            return Err(FdError::InvalidInput(format!(
                "rel_step must be positive and finite, got {}",
                self.rel_step
            )));
        }
        for (name, values) in [("typical", &self.typical), ("abs_steps", &self.abs_steps)] {
            if let Some(v) = values {
                if v.len() != n {
                    return Err(FdError::InvalidInput(format!(
                        "{name} has {} entries for {n} variables",
                        v.len()
                    )));
                }
                if let Some(i) = v.iter().position(|&s| !positive(s)) {
                    return Err(FdError::InvalidInput(format!(
                        "{name}[{i}] must be positive and finite, got {}",
                        v[i]
                    )));
                }
            }
        }
        Ok(())
    }

    fn step(&self, i: usize, x_i: f64) -> f64 {
        match &self.abs_steps {
            Some(steps) => steps[i],
            None => {
                let typical = self.typical.as_ref().map_or(1.0, |t| t[i]);
                self.rel_step * x_i.abs().max(typical)
            }
        }
    }
}

impl Default for FdSettings {
    fn default() -> Self {
        FdSettings::forward()
    }
}

/// Gradient of the objective and Jacobians (one row per constraint) at a point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Derivatives {
    pub grad: Vec<f64>,
    pub jac_eq: DMatrix<f64>,
    pub jac_in: DMatrix<f64>,
}

/// Why derivatives could not be formed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FdError {
    #[error("invalid finite-difference input: {0}")]
    InvalidInput(String),
    #[error(
        "finite-difference evaluation for variable {index} (x[{index}] = {value}) failed: {source}"
    )]
    Evaluation {
        index: usize,
        value: f64,
        source: EvalError,
    },
}

/// One difference formula for one variable:
/// dF/dx_i = base_weight * F(x) + sum_j weights[j] * F(x + offsets[j] e_i).
struct Stencil {
    base_weight: f64,
    offsets: Vec<f64>,
    weights: Vec<f64>,
}

impl Stencil {
    /// A fixed variable (lower == upper) cannot move: zero derivative.
    fn fixed() -> Self {
        Stencil {
            base_weight: 0.0,
            offsets: Vec::new(),
            weights: Vec::new(),
        }
    }

    /// Forward (h > 0) or backward (h < 0) difference.
    fn one_sided(h: f64) -> Self {
        Stencil {
            base_weight: -1.0 / h,
            offsets: vec![h],
            weights: vec![1.0 / h],
        }
    }

    fn central(h: f64) -> Self {
        Stencil {
            base_weight: 0.0,
            offsets: vec![h, -h],
            weights: vec![0.5 / h, -0.5 / h],
        }
    }

    /// (-3 F(x) + 4 F(x + h) - F(x + 2h)) / 2h, second order, for h of either sign.
    fn one_sided_second_order(h: f64) -> Self {
        Stencil {
            base_weight: -1.5 / h,
            offsets: vec![h, 2.0 * h],
            weights: vec![2.0 / h, -0.5 / h],
        }
    }
}

/// The formula for variable `i` at `x_i` within `[lo, hi]`, with the step taken
/// as the representable difference (x + h) - x (Dennis & Schnabel, chapter 5).
fn stencil(kind: FdKind, x_i: f64, h: f64, lo: f64, hi: f64) -> Stencil {
    let inside = |t: f64| {
        let p = x_i + t;
        p >= lo && p <= hi
    };
    let up = (x_i + h) - x_i;
    let down = (x_i - h) - x_i;
    if kind == FdKind::Central {
        if inside(up) && inside(-up) {
            return Stencil::central(up);
        }
        if inside(2.0 * up) {
            return Stencil::one_sided_second_order(up);
        }
        if inside(2.0 * down) {
            return Stencil::one_sided_second_order(down);
        }
    }
    if inside(up) {
        return Stencil::one_sided(up);
    }
    if inside(down) {
        return Stencil::one_sided(down);
    }
    // The box is narrower than the step: use its wider side whole.
    let (room_up, room_down) = (hi - x_i, lo - x_i);
    if room_up <= 0.0 && room_down >= 0.0 {
        Stencil::fixed()
    } else if room_up >= -room_down {
        Stencil::one_sided(room_up)
    } else {
        Stencil::one_sided(room_down)
    }
}

/// How a variable some of whose difference points failed (a flight that no longer reaches its
/// end, say) still gets a derivative.
struct Rescue {
    /// The surviving point nearest `x`: (offset, evaluation).
    survivor: Option<(f64, Evaluation)>,
    /// The offset of one more point to evaluate.
    retry: Option<f64>,
    /// The first failure (offset, error), reported when nothing serves.
    failure: (f64, EvalError),
}

/// The rescue of a variable at `x_i` within `[lo, hi]` from its stencil's `outcome` (offset
/// and result, at least one failed); `down` is the backward step. A survivor gives a one-sided
/// difference, of second order if the failure was the other side of a central difference (one
/// more point, as at a bound); a failed one-sided difference is tried on the other side.
fn rescue(
    outcome: Vec<(f64, Result<Evaluation, EvalError>)>,
    x_i: f64,
    down: f64,
    lo: f64,
    hi: f64,
) -> Rescue {
    let inside = |t: f64| {
        let p = x_i + t;
        p >= lo && p <= hi
    };
    let offsets: Vec<f64> = outcome.iter().map(|(t, _)| *t).collect();
    let mut failure = None;
    let mut survivor: Option<(f64, Evaluation)> = None;
    for (t, result) in outcome {
        match result {
            Ok(e) if survivor.as_ref().is_none_or(|s| t.abs() < s.0.abs()) => {
                survivor = Some((t, e))
            }
            Ok(_) => {}
            Err(e) => {
                failure.get_or_insert((t, e));
            }
        }
    }
    let retry = match &survivor {
        Some((t, _)) => (offsets.contains(&-t) && inside(2.0 * t)).then_some(2.0 * t),
        None => (offsets.len() == 1 && offsets[0] != down && inside(down)).then_some(down),
    };
    Rescue {
        survivor,
        retry,
        failure: failure.expect("a rescue follows a failure"),
    }
}

impl Rescue {
    /// The formula and its points, given the retry's offset and result.
    fn resolve(
        self,
        retry: Option<(f64, Result<Evaluation, EvalError>)>,
    ) -> Result<(Stencil, Vec<Evaluation>), (f64, EvalError)> {
        match (self.survivor, retry) {
            (Some((t, e)), Some((_, Ok(far)))) => {
                Ok((Stencil::one_sided_second_order(t), vec![e, far]))
            }
            (Some((t, e)), _) => Ok((Stencil::one_sided(t), vec![e])),
            (None, Some((t, Ok(e)))) => Ok((Stencil::one_sided(t), vec![e])),
            (None, _) => Err(self.failure),
        }
    }
}

/// A finite-difference neighbour evaluated ahead of its derivatives: `x` with `x[index]` set
/// to `value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Neighbour {
    pub x: Vec<f64>,
    pub index: usize,
    pub value: f64,
    pub result: Result<Evaluation, EvalError>,
}

impl Neighbour {
    fn is(&self, x: &[f64], index: usize, value: f64) -> bool {
        self.index == index && self.value.to_bits() == value.to_bits() && same_point(&self.x, x)
    }
}

fn stencils(x: &[f64], lower: &[f64], upper: &[f64], settings: &FdSettings) -> Vec<Stencil> {
    (0..x.len())
        .map(|i| {
            stencil(
                settings.kind,
                x[i],
                settings.step(i, x[i]),
                lower[i],
                upper[i],
            )
        })
        .collect()
}

/// The perturbed points `(index, offset)` of the derivatives at `x`, in index order.
fn tasks(stencils: &[Stencil]) -> Vec<(usize, f64)> {
    stencils
        .iter()
        .enumerate()
        .flat_map(|(i, s)| s.offsets.iter().map(move |&t| (i, t)))
        .collect()
}

/// `f` of each of `0..costs.len()`, the costliest started first, each by whichever thread
/// is free (list scheduling, longest first); the results in index order. `last`, if given,
/// is run after them by the first thread left without one.
fn longest_first<T: Send>(
    costs: &[f64],
    f: impl Fn(usize) -> T + Sync,
    last: Option<&(dyn Fn() + Sync)>,
) -> Vec<T> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]));
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<T>>> = order.iter().map(|_| Mutex::new(None)).collect();
    let work = || loop {
        let k = next.fetch_add(1, Ordering::Relaxed);
        match order.get(k) {
            Some(&i) => {
                let value = f(i);
                *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(value);
            }
            None => {
                if let (Some(last), true) = (last, k == order.len()) {
                    last();
                }
                break;
            }
        }
    };
    let workers = rayon::current_num_threads().min(order.len() + usize::from(last.is_some()));
    if workers > 1 {
        rayon::scope(|s| {
            for _ in 0..workers {
                s.spawn(|_| work());
            }
        });
    } else {
        work();
    }
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every task ran")
        })
        .collect()
}

/// Whether a task of cost `extra`, run after `costs` by the first of `workers` threads left
/// without one, ends by when they would all end, or within [`IDLE_SLACK`] of its own cost
/// after (list scheduling, longest first, on the estimated costs): whether it only takes up
/// time a thread would wait. Not in a pass estimated longer than [`IDLE_PASS`], whose
/// estimates' errors add up to a flight's.
fn fits_idle(costs: &[f64], workers: usize, extra: f64) -> bool {
    if workers < 2 {
        return false;
    }
    let mut order = costs.to_vec();
    order.sort_by(|a, b| b.total_cmp(a));
    let mut loads = vec![0.0_f64; workers];
    for c in order {
        let least = (0..workers)
            .min_by(|&a, &b| loads[a].total_cmp(&loads[b]))
            .expect("workers");
        loads[least] += c;
    }
    let end = loads.iter().copied().fold(0.0, f64::max);
    let free = loads.iter().copied().fold(f64::INFINITY, f64::min);
    end <= IDLE_PASS && free + extra <= end + IDLE_SLACK * extra
}

/// The longest pass, in whole flights, in which a task is flown in idle time.
const IDLE_PASS: f64 = 3.0;

/// How far past the other tasks' end a task flown in idle time may be estimated to run,
/// relative to its own cost: the costs are estimates (shares of a flight's records).
const IDLE_SLACK: f64 = 0.1;

/// The first `count` neighbours the derivatives at `x` would start (the costliest), evaluated
/// in parallel, before or beside `x` itself; [`derivatives_with`] takes them instead of
/// evaluating them again.
pub fn neighbours_ahead<P: Nlp + ?Sized>(
    problem: &P,
    x: &[f64],
    lower: &[f64],
    upper: &[f64],
    settings: &FdSettings,
    count: usize,
) -> Vec<Neighbour> {
    if settings.validate(x.len()).is_err() || lower.len() != x.len() || upper.len() != x.len() {
        return Vec::new();
    }
    let all = tasks(&stencils(x, lower, upper, settings));
    let cost: Vec<f64> = all
        .iter()
        .map(|&(i, _)| problem.neighbour_cost(i))
        .collect();
    let mut order: Vec<usize> = (0..all.len()).collect();
    order.sort_by(|&a, &b| cost[b].total_cmp(&cost[a]));
    order.truncate(count);
    let tasks: Vec<(usize, f64)> = order.iter().map(|&k| all[k]).collect();
    let costs: Vec<f64> = order.iter().map(|&k| cost[k]).collect();
    longest_first(
        &costs,
        |k| {
            let (index, t) = tasks[k];
            let mut xp = x.to_vec();
            xp[index] = x[index] + t;
            Neighbour {
                x: x.to_vec(),
                index,
                value: xp[index],
                result: evaluate_perturbed_checked(problem, &xp, x),
            }
        },
        None,
    )
}

/// Gradient and Jacobians at `x` (inside `[lower, upper]`), `base` being the
/// evaluation at `x`. All perturbed evaluations run in parallel, the costliest
/// ([`Nlp::neighbour_cost`]) first, and are combined in index order, so the result
/// does not depend on the number of threads; so are the points a failure asks for
/// (see the module's account). `evaluations` is increased by the number of perturbed
/// evaluations run.
pub fn derivatives<P: Nlp + ?Sized>(
    problem: &P,
    x: &[f64],
    base: &Evaluation,
    lower: &[f64],
    upper: &[f64],
    settings: &FdSettings,
    evaluations: &mut u64,
) -> Result<Derivatives, FdError> {
    derivatives_with(problem, x, base, lower, upper, settings, &[], evaluations)
}

/// [`derivatives`], taking the neighbours in `ahead` (from [`neighbours_ahead`]) instead of
/// evaluating them again; they count as evaluations as if run here.
#[allow(clippy::too_many_arguments)]
pub fn derivatives_with<P: Nlp + ?Sized>(
    problem: &P,
    x: &[f64],
    base: &Evaluation,
    lower: &[f64],
    upper: &[f64],
    settings: &FdSettings,
    ahead: &[Neighbour],
    evaluations: &mut u64,
) -> Result<Derivatives, FdError> {
    let n = x.len();
    settings.validate(n)?;
    let (m_eq, m_in) = (problem.num_eq(), problem.num_ineq());
    if problem.num_vars() != n || lower.len() != n || upper.len() != n {
        return Err(FdError::InvalidInput(format!(
            "x has {n} entries, bounds {} and {}, for {} variables",
            lower.len(),
            upper.len(),
            problem.num_vars()
        )));
    }
    if base.eq.len() != m_eq || base.ineq.len() != m_in {
        return Err(FdError::InvalidInput(format!(
            "base evaluation has {} equality and {} inequality values, expected {m_eq} and {m_in}",
            base.eq.len(),
            base.ineq.len()
        )));
    }
    let mut stencils = stencils(x, lower, upper, settings);
    let perturbed = |i: usize, t: f64| {
        let mut xp = x.to_vec();
        xp[i] = x[i] + t;
        evaluate_perturbed_checked(problem, &xp, x)
    };
    let tasks = tasks(&stencils);
    let known: Vec<Option<&Neighbour>> = tasks
        .iter()
        .map(|&(i, t)| ahead.iter().find(|a| a.is(x, i, x[i] + t)))
        .collect();
    let costs: Vec<f64> = tasks
        .iter()
        .zip(&known)
        .map(|(&(i, _), k)| {
            if k.is_some() {
                0.0
            } else {
                problem.neighbour_cost(i)
            }
        })
        .collect();
    // The work the caller does at the run's last point, done here in time a thread would
    // wait, in case `x` is that point.
    let workers = rayon::current_num_threads();
    let last = problem
        .last_point_cost()
        .filter(|&c| fits_idle(&costs, workers, c))
        .map(|_| || problem.prepare_last_point(x));
    let results: Vec<Result<Evaluation, EvalError>> = longest_first(
        &costs,
        |k| {
            let (i, t) = tasks[k];
            match known[k] {
                Some(a) => a.result.clone(),
                None => perturbed(i, t),
            }
        },
        last.as_ref().map(|f| f as &(dyn Fn() + Sync)),
    );
    *evaluations += tasks.len() as u64;

    // Each variable's results in the order of its stencil's offsets.
    let mut outcomes: Vec<Vec<(f64, Result<Evaluation, EvalError>)>> = vec![Vec::new(); n];
    for (&(index, t), result) in tasks.iter().zip(results) {
        outcomes[index].push((t, result));
    }
    let mut points: Vec<Vec<Evaluation>> = vec![Vec::new(); n];
    let mut rescues: Vec<(usize, Rescue)> = Vec::new();
    for (index, outcome) in outcomes.into_iter().enumerate() {
        if outcome.iter().all(|(_, r)| r.is_ok()) {
            points[index] = outcome.into_iter().filter_map(|(_, r)| r.ok()).collect();
        } else {
            let down = (x[index] - settings.step(index, x[index])) - x[index];
            rescues.push((
                index,
                rescue(outcome, x[index], down, lower[index], upper[index]),
            ));
        }
    }

    // The rescues' evaluations, in parallel like the first ones, then each in index order.
    let retries: Vec<(usize, f64)> = rescues
        .iter()
        .filter_map(|(i, r)| r.retry.map(|t| (*i, t)))
        .collect();
    let costs: Vec<f64> = retries
        .iter()
        .map(|&(i, _)| problem.neighbour_cost(i))
        .collect();
    let mut retried =
        longest_first(&costs, |k| perturbed(retries[k].0, retries[k].1), None).into_iter();
    *evaluations += retries.len() as u64;
    for (index, r) in rescues {
        let retry = r
            .retry
            .map(|t| (t, retried.next().expect("one result per retry")));
        let (s, p) = r
            .resolve(retry)
            .map_err(|(t, source)| FdError::Evaluation {
                index,
                value: x[index] + t,
                source,
            })?;
        stencils[index] = s;
        points[index] = p;
    }

    let mut grad = vec![0.0; n];
    let mut jac_eq = DMatrix::zeros(m_eq, n);
    let mut jac_in = DMatrix::zeros(m_in, n);
    for (i, s) in stencils.iter().enumerate() {
        let points = &points[i];
        let combine = |value: &dyn Fn(&Evaluation) -> f64| {
            points
                .iter()
                .zip(&s.weights)
                .fold(s.base_weight * value(base), |acc, (e, w)| {
                    acc + w * value(e)
                })
        };
        grad[i] = combine(&|e| e.objective);
        for r in 0..m_eq {
            jac_eq[(r, i)] = combine(&|e| e.eq[r]);
        }
        for r in 0..m_in {
            jac_in[(r, i)] = combine(&|e| e.ineq[r]);
        }
    }
    Ok(Derivatives {
        grad,
        jac_eq,
        jac_in,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x) = exp(x), failing where `fails` says.
    struct Exp {
        fails: fn(f64) -> bool,
    }

    impl Nlp for Exp {
        fn num_vars(&self) -> usize {
            1
        }
        fn num_eq(&self) -> usize {
            0
        }
        fn num_ineq(&self) -> usize {
            0
        }
        fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
            (vec![f64::NEG_INFINITY], vec![f64::INFINITY])
        }
        fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvalError> {
            if (self.fails)(x[0]) {
                return Err(EvalError::Failed(format!("ground impact at x = {}", x[0])));
            }
            Ok(Evaluation {
                objective: x[0].exp(),
                eq: Vec::new(),
                ineq: Vec::new(),
            })
        }
    }

    const X: f64 = 1.0;

    /// The central step at X: eps^(1/3) * max(|X|, 1).
    fn h() -> f64 {
        (X + f64::EPSILON.cbrt()) - X
    }

    /// The derivative at X by central differences and the evaluations it took.
    fn central(fails: fn(f64) -> bool) -> (Result<Derivatives, FdError>, u64) {
        let p = Exp { fails };
        let base = p.evaluate(&[X]).unwrap();
        let (lo, hi) = p.bounds();
        let mut count = 0;
        let d = derivatives(
            &p,
            &[X],
            &base,
            &lo,
            &hi,
            &FdSettings::central(),
            &mut count,
        );
        (d, count)
    }

    /// Rounding: each value is within one ulp of exp, so a formula with weights w_k / h is
    /// off by at most sum |w_k| ulp(e^(X + 2h)) / h.
    fn rounding(weights: f64) -> f64 {
        weights * (f64::EPSILON * (X + 2.0 * h()).exp()) / h()
    }

    /// x + h fails: the backward second-order formula (3 f(x) - 4 f(x - h) + f(x - 2h)) / 2h,
    /// whose error is -h^2/3 f'''(xi) for some xi in (x - 2h, x), |f'''| <= e^x there: about
    /// 3e-11, beside 4e-10 of rounding; the first-order backward difference is off by
    /// h/2 f'' = 8e-6.
    #[test]
    fn central_difference_with_the_upper_side_failed_is_second_order_backward() {
        let (d, count) = central(|x| x > X + 0.5 * h());
        let g = d.unwrap().grad[0];
        let tol = h() * h() / 3.0 * X.exp() + rounding(4.0);
        assert!(
            (g - X.exp()).abs() <= tol,
            "error {:e} > {tol:e}",
            g - X.exp()
        );
        assert_eq!(count, 3);
    }

    /// x - h and x + 2h fail: the forward difference (f(x + h) - f(x)) / h, which is
    /// f' + h/2 f'' + h^2/6 f'''(xi) for some xi in (x, x + h): within h^2/6 e^(x + h) (2e-11)
    /// and rounding (1 ulp / h per point, 2e-10) of f' + h/2 e^x.
    #[test]
    fn central_difference_with_only_the_forward_point_left_is_forward() {
        let (d, count) = central(|x| x < X - 0.5 * h() || x > X + 1.5 * h());
        let g = d.unwrap().grad[0];
        let want = X.exp() * (1.0 + 0.5 * h());
        let tol = h() * h() / 6.0 * (X + h()).exp() + rounding(2.0);
        assert!(
            (g - want).abs() <= tol,
            "{g} vs {want}: {:e} > {tol:e}",
            g - want
        );
        assert_eq!(count, 3);
    }

    /// Both sides fail: no derivative, the first failure named, no point evaluated again.
    #[test]
    fn central_difference_with_both_sides_failed_fails() {
        let (d, count) = central(|x| x != X);
        match d {
            Err(FdError::Evaluation { index, value, .. }) => {
                assert_eq!(index, 0);
                assert_eq!(value, X + h());
            }
            other => panic!("expected a failure, got {other:?}"),
        }
        assert_eq!(count, 2);
    }

    /// List scheduling, longest first, worked by hand: each thread takes the costliest task
    /// left when it is free; the extra task goes to the first thread left without one.
    #[test]
    fn work_fits_in_idle_time_only_where_a_thread_would_wait_for_it() {
        // One thread's neighbours already flown (cost 0): 0.9 and 0.04 leave 0.86 free.
        assert!(fits_idle(&[0.0, 0.9, 0.04], 2, 0.9));
        assert!(!fits_idle(&[0.0, 0.9, 0.04], 2, 1.0));
        // 0.04 + 1.0 = 1.04, past the pass's end at 1.0 by 4 % of a flight.
        assert!(fits_idle(&[0.0, 1.0, 0.04], 2, 1.0));
        assert!(!fits_idle(&[1.0, 0.9, 0.04], 2, 1.0));
        // Five whole flights on 2 threads: 3 and 2; one more on the second ends at 3.
        assert!(fits_idle(&[1.0; 5], 2, 1.0));
        assert!(!fits_idle(&[1.0; 4], 2, 1.0));
        // A long pass whose threads end near each other (8.0 and 7.9) has no flight to spare,
        // however small a share of it one flight is.
        assert!(!fits_idle(&[4.0, 4.0, 3.9, 4.0], 2, 1.0));
        // Nor has a pass of seven whole flights, on estimates: 4 and 3.
        assert!(!fits_idle(&[1.0; 7], 2, 1.0));
        // Nothing left to fly: any work would lengthen the pass.
        assert!(!fits_idle(&[0.0], 2, 1.0));
        assert!(!fits_idle(&[0.0, 1.0, 0.04], 1, 1.0));
    }

    /// The work after the tasks runs once, when every task has been started, whatever the
    /// threads; the tasks' results are in index order.
    #[test]
    fn the_last_work_runs_once_after_every_task_started() {
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let started = AtomicUsize::new(0);
            let runs = Mutex::new(Vec::new());
            let last = || {
                runs.lock().unwrap().push(started.load(Ordering::SeqCst));
            };
            let costs = [0.5, 2.0, 1.0, 0.0];
            let results = pool.install(|| {
                longest_first(
                    &costs,
                    |k| {
                        started.fetch_add(1, Ordering::SeqCst);
                        10 * k
                    },
                    Some(&last),
                )
            });
            assert_eq!(results, vec![0, 10, 20, 30], "{threads} threads");
            assert_eq!(*runs.lock().unwrap(), vec![4], "{threads} threads");
        }
    }
}
