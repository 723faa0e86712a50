//! The QP subproblem (solved with Clarabel) and the damped BFGS update.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolution, DefaultSolver, IPSolver,
    SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::super::fd::Derivatives;
use super::super::nlp::Evaluation;
use super::Multipliers;

/// An evaluated iterate with its derivatives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Iterate {
    pub(super) x: Vec<f64>,
    pub(super) eval: Evaluation,
    pub(super) deriv: Derivatives,
}

impl Iterate {
    /// grad f + J_eq' eq + J_in' ineq (bound terms are added by the caller).
    pub(super) fn lagrangian_gradient(&self, eq: &[f64], ineq: &[f64]) -> DVector<f64> {
        DVector::from_column_slice(&self.deriv.grad)
            + self.deriv.jac_eq.tr_mul(&DVector::from_column_slice(eq))
            + self.deriv.jac_in.tr_mul(&DVector::from_column_slice(ineq))
    }

    /// Scaled KKT optimality ||grad L||_inf / max(1, ||g||_inf).
    pub(super) fn kkt(&self, m: &Multipliers) -> f64 {
        let r = self.lagrangian_gradient(&m.eq, &m.ineq) + DVector::from_column_slice(&m.bounds);
        let g = self.deriv.grad.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        r.amax() / g.max(1.0)
    }

    /// Scaled complementarity max(|ineq_i c_i|, |bounds_j gap_j|) / max(1, |f|),
    /// the gap of a bound multiplier being the distance to the bound its sign
    /// names.
    pub(super) fn complementarity(&self, m: &Multipliers, lower: &[f64], upper: &[f64]) -> f64 {
        let constraints = self
            .eval
            .ineq
            .iter()
            .zip(&m.ineq)
            .fold(0.0_f64, |a, (c, l)| a.max((c * l).abs()));
        let bounds = (0..self.x.len()).fold(0.0_f64, |a, j| {
            let b = m.bounds[j];
            let gap = if b > 0.0 {
                upper[j] - self.x[j]
            } else {
                self.x[j] - lower[j]
            };
            if b == 0.0 {
                a
            } else {
                a.max((b * gap).abs())
            }
        });
        constraints.max(bounds) / self.eval.objective.abs().max(1.0)
    }

    /// l1 violation of the linearization c + J d.
    pub(super) fn linearized_violation(&self, d: &DVector<f64>) -> f64 {
        let eq = DVector::from_column_slice(&self.eval.eq) + &self.deriv.jac_eq * d;
        let ineq = DVector::from_column_slice(&self.eval.ineq) + &self.deriv.jac_in * d;
        eq.iter().map(|c| c.abs()).sum::<f64>() + ineq.iter().map(|c| c.max(0.0)).sum::<f64>()
    }
}

/// Solution of one QP subproblem.
pub(super) struct QpStep {
    pub(super) d: DVector<f64>,
    pub(super) multipliers: Multipliers,
}

/// The Clarabel solvers of the normal and of the elastic QP subproblem, kept from one solve to
/// the next and refilled through Clarabel's data updates while the subproblem keeps its
/// sparsity pattern (which the updates require): a refill skips the setup a new solver does
/// (ordering and symbolic factorization of the KKT matrix, allocations). The quasi-Newton
/// matrix is dense after its first update, so the pattern changes only where a Jacobian
/// entry becomes or stops being exactly zero, and then a new solver is built.
///
/// The kept solvers run without presolve and equilibration ([`kept_settings`]), so that a
/// refilled solver computes bit for bit what a new one would on the same data: a run resumed
/// from a checkpoint, which starts without them, takes the same steps.
#[derive(Default)]
pub(super) struct QpSolvers {
    normal: Option<Kept>,
    elastic: Option<Kept>,
}

/// A solver and the shape of the subproblem it was built for.
struct Kept {
    shape: Shape,
    solver: DefaultSolver<f64>,
}

/// Sizes and finite bounds: with the sparsity pattern, what the rows and cones depend on.
#[derive(Clone, PartialEq)]
struct Shape {
    n: usize,
    m_eq: usize,
    m_in: usize,
    /// Whether each variable's upper and lower bound is finite (and so has a row).
    finite: Vec<(bool, bool)>,
}

impl Clone for QpSolvers {
    /// A clone starts without solvers: they are only a cache.
    fn clone(&self) -> Self {
        QpSolvers::default()
    }
}

impl std::fmt::Debug for QpSolvers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QpSolvers")
            .field("normal", &self.normal.is_some())
            .field("elastic", &self.elastic.is_some())
            .finish()
    }
}

impl QpSolvers {
    /// Builds and solves the QP subproblem at `it` with Clarabel; with
    /// `elastic = Some(weight)`, the elastic QP: c_eq + J_eq d = v - w,
    /// c_in + J_in d <= t, v, w, t >= 0, objective + weight * sum(v + w + t),
    /// always feasible (Nocedal & Wright, section 18.3, "Handling inconsistent
    /// linearizations").
    ///
    /// The kept solver answers if it solves the QP, its objective scaled by
    /// [`objective_scale`], to its tolerances ([`kept_settings`]). Otherwise (it reports
    /// infeasibility wrongly on some badly scaled QPs, without equilibration) a new solver
    /// with Clarabel's default settings solves the QP unscaled, as every QP was solved before
    /// the solvers were kept, and its answer stands.
    pub(super) fn solve(
        &mut self,
        it: &Iterate,
        constants: (&[f64], &[f64]),
        hessian: &DMatrix<f64>,
        lower: &[f64],
        upper: &[f64],
        elastic: Option<f64>,
    ) -> Result<QpStep, String> {
        let n = it.x.len();
        let shape = Shape {
            n,
            m_eq: constants.0.len(),
            m_in: constants.1.len(),
            finite: (0..n)
                .map(|i| (upper[i].is_finite(), lower[i].is_finite()))
                .collect(),
        };
        let pose = |scale| {
            QpData::new(
                it,
                constants,
                hessian,
                (lower, upper),
                &shape,
                elastic,
                scale,
            )
        };
        let data = pose(objective_scale(hessian));
        let slot = if elastic.is_some() {
            &mut self.elastic
        } else {
            &mut self.normal
        };
        if let Some(sol) = solve_kept(slot, &data, &shape) {
            return Ok(data.step(sol));
        }
        solve_new(&pose(1.0))
    }
}

/// Solves the QP of `data` with a new solver with Clarabel's default settings.
fn solve_new(data: &QpData) -> Result<QpStep, String> {
    let mut solver = DefaultSolver::new(
        &data.p,
        &data.q,
        &data.a,
        &data.b,
        &data.cones(),
        reference_settings()?,
    )
    .map_err(|e| format!("Clarabel setup: {e}"))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        status => return Err(format!("Clarabel status {status:?}")),
    }
    if !is_finite(sol) {
        return Err("Clarabel returned a non-finite solution".to_string());
    }
    Ok(data.step(sol))
}

/// Solves the QP of `data` with the solver kept in `slot`, refilled, or else with a new one
/// kept in its place; the solution if Clarabel solved the QP to the kept solvers' tolerances.
fn solve_kept<'a>(
    slot: &'a mut Option<Kept>,
    data: &QpData,
    shape: &Shape,
) -> Option<&'a DefaultSolution<f64>> {
    let refilled = slot.as_mut().is_some_and(|kept| {
        let s = &mut kept.solver;
        kept.shape == *shape
            && s.update_P(&data.p).is_ok()
            && s.update_A(&data.a).is_ok()
            && s.update_q(&data.q).is_ok()
            && s.update_b(&data.b).is_ok()
    });
    if !refilled {
        // Dropped first: a failed refill may have left it half updated.
        *slot = None;
        let solver = DefaultSolver::new(
            &data.p,
            &data.q,
            &data.a,
            &data.b,
            &data.cones(),
            kept_settings().ok()?,
        )
        .ok()?;
        *slot = Some(Kept {
            shape: shape.clone(),
            solver,
        });
    }
    let solver = &mut slot.as_mut()?.solver;
    solver.solve();
    let sol = &solver.solution;
    (sol.status == SolverStatus::Solved && is_finite(sol)).then_some(sol)
}

fn is_finite(sol: &DefaultSolution<f64>) -> bool {
    sol.x.iter().chain(&sol.z).all(|v| v.is_finite())
}

/// Settings of the kept solvers: quiet; no presolve (it would remove nothing: infinite
/// bounds have no rows) and no equilibration, as data updates require, the second because a
/// refill keeps the first solve's scaling and would answer otherwise than a new solver; no
/// iterative refinement of the KKT solves, which on these small dense subproblems costs
/// about as much as the factorizations and changes no interior-point iteration count; and
/// stopping tolerances 100 times tighter than Clarabel's defaults (1e-8). Clarabel's
/// defaults with equilibration usually return residuals far below 1e-8, and the SQP's last
/// iterations rely on it: where steps of 1e-5 predict merit decreases of 1e-11, a QP step
/// violating its linearized constraints by 1e-11 stalls the line search (HS035 stalled so
/// in a trial stopping these solvers at 1e-8). At 1e-10 each QP takes about one
/// interior-point iteration more; at most [`KEPT_MAX_ITER`], beyond which the default
/// solver takes over.
fn kept_settings() -> Result<DefaultSettings<f64>, String> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .equilibrate_enable(false)
        .iterative_refinement_enable(false)
        .tol_gap_abs(KEPT_TOL)
        .tol_gap_rel(KEPT_TOL)
        .tol_feas(KEPT_TOL)
        .max_iter(KEPT_MAX_ITER)
        .build()
        .map_err(|e| format!("Clarabel settings: {e}"))
}

/// The kept solvers' stopping tolerance on the gaps and the primal and dual residuals.
const KEPT_TOL: f64 = 1e-10;

/// The kept solvers' iteration limit: the shipped problems' QPs take 6 to 14.
const KEPT_MAX_ITER: u32 = 50;

/// Clarabel's default settings, quiet.
fn reference_settings() -> Result<DefaultSettings<f64>, String> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .map_err(|e| format!("Clarabel settings: {e}"))
}

/// The factor sigma = max(1, 1 / max_i B_ii) by which the kept solvers' QPs have their
/// objective scaled (the default solver equilibrates instead). The BFGS scaling y'y/s'y
/// makes the quasi-Newton matrix small on the shipped problems (diagonal 1e-3 to 1e-1
/// against Jacobian entries up to 4e3), and Clarabel then takes more interior-point
/// iterations: 286 instead of 268 on orbit_raise_dp's 36 QPs. The scaling leaves the
/// minimizer alone and multiplies the multipliers by sigma (divided out again); since
/// sigma >= 1 it only tightens Clarabel's stopping tests (the dual residual and the gaps are
/// measured against max(1, ...) terms), never loosens them.
fn objective_scale(hessian: &DMatrix<f64>) -> f64 {
    let largest = hessian.diagonal().iter().fold(0.0_f64, |a, v| a.max(*v));
    if largest > 0.0 && largest < 1.0 {
        1.0 / largest
    } else {
        1.0
    }
}

/// The QP data in Clarabel's form: min 1/2 x'Px + q'x s.t. A x + s = b, s in the cones
/// (equality rows first), the objective scaled by `scale`.
struct QpData {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    scale: f64,
    n: usize,
    m_eq: usize,
    m_in: usize,
    /// The rows of each variable's upper and lower bound.
    bound_rows: Vec<(Option<usize>, Option<usize>)>,
}

impl QpData {
    /// Variables d (n), then with `elastic` the slacks v, w (m_eq each) and t (m_in). Rows:
    /// c_eq + J_eq d (- v + w) = 0; c_in + J_in d (- t) <= 0; d_i <= upper_i - x_i and
    /// -d_i <= x_i - lower_i where finite; -v, -w, -t <= 0. Built column by column straight
    /// into compressed-column form, zero entries of the quasi-Newton matrix and Jacobians left
    /// out.
    fn new(
        it: &Iterate,
        (c_eq, c_in): (&[f64], &[f64]),
        hessian: &DMatrix<f64>,
        (lower, upper): (&[f64], &[f64]),
        shape: &Shape,
        elastic: Option<f64>,
        scale: f64,
    ) -> QpData {
        let Shape { n, m_eq, m_in, .. } = *shape;
        let slacks = if elastic.is_some() {
            2 * m_eq + m_in
        } else {
            0
        };
        let nv = n + slacks;

        // Clarabel reads the upper triangle of P only.
        let mut colptr = Vec::with_capacity(nv + 1);
        let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
        let mut nzval = Vec::with_capacity(n * (n + 1) / 2);
        colptr.push(0);
        for j in 0..n {
            for (i, &v) in hessian.column(j).as_slice()[..=j].iter().enumerate() {
                if v != 0.0 {
                    rowval.push(i);
                    nzval.push(scale * v);
                }
            }
            colptr.push(rowval.len());
        }
        colptr.resize(nv + 1, rowval.len());
        let p = CscMatrix::new(nv, nv, colptr, rowval, nzval);

        let mut q = Vec::with_capacity(nv);
        q.extend(it.deriv.grad.iter().map(|g| scale * g));
        q.resize(nv, scale * elastic.unwrap_or(0.0));

        let mut b = Vec::with_capacity(m_eq + m_in + 2 * n + slacks);
        b.extend(c_eq.iter().chain(c_in).map(|c| -c));
        let mut bound_rows = Vec::with_capacity(n);
        for (i, &(up, lo)) in shape.finite.iter().enumerate() {
            let up = up.then(|| {
                b.push(upper[i] - it.x[i]);
                b.len() - 1
            });
            let lo = lo.then(|| {
                b.push(it.x[i] - lower[i]);
                b.len() - 1
            });
            bound_rows.push((up, lo));
        }
        let slack_row = b.len();
        b.resize(slack_row + slacks, 0.0);

        let capacity = n * (m_eq + m_in) + 2 * n + 2 * slacks;
        let mut colptr = Vec::with_capacity(nv + 1);
        let mut rowval = Vec::with_capacity(capacity);
        let mut nzval = Vec::with_capacity(capacity);
        colptr.push(0);
        for (j, &(up, lo)) in bound_rows.iter().enumerate() {
            let (eq, ineq) = (it.deriv.jac_eq.column(j), it.deriv.jac_in.column(j));
            for (row, &v) in eq.iter().chain(ineq.iter()).enumerate() {
                if v != 0.0 {
                    rowval.push(row);
                    nzval.push(v);
                }
            }
            for (row, v) in [(up, 1.0), (lo, -1.0)] {
                if let Some(row) = row {
                    rowval.push(row);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        // Slack k (v_r, w_r or t_r): its constraint's row, then its own sign row.
        for k in 0..slacks {
            let (row, v) = if k < m_eq {
                (k, -1.0)
            } else if k < 2 * m_eq {
                (k - m_eq, 1.0)
            } else {
                (k - m_eq, -1.0)
            };
            rowval.extend([row, slack_row + k]);
            nzval.extend([v, -1.0]);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(b.len(), nv, colptr, rowval, nzval);
        QpData {
            p,
            q,
            a,
            b,
            scale,
            n,
            m_eq,
            m_in,
            bound_rows,
        }
    }

    /// The zero cone of the equality rows, then the nonnegative cone of the others.
    fn cones(&self) -> Vec<SupportedConeT<f64>> {
        let mut cones = Vec::with_capacity(2);
        if self.m_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.m_eq));
        }
        if self.b.len() > self.m_eq {
            cones.push(SupportedConeT::NonnegativeConeT(self.b.len() - self.m_eq));
        }
        cones
    }

    /// The step and multipliers of a solution. Its duals satisfy P x + q + A'z = 0: divided
    /// by the objective's scale, they are the KKT multipliers of the rows.
    fn step(&self, sol: &DefaultSolution<f64>) -> QpStep {
        let (n, m_eq, m_in) = (self.n, self.m_eq, self.m_in);
        let z = |r: usize| sol.z[r] / self.scale;
        let bounds = self
            .bound_rows
            .iter()
            .map(|(up, lo)| up.map_or(0.0, z) - lo.map_or(0.0, z))
            .collect();
        QpStep {
            d: DVector::from_column_slice(&sol.x[..n]),
            multipliers: Multipliers {
                eq: (0..m_eq).map(z).collect(),
                ineq: (m_eq..m_eq + m_in).map(z).collect(),
                bounds,
            },
        }
    }
}

/// Damped BFGS update of B keeping it positive definite (Powell 1978;
/// Nocedal & Wright, Procedure 18.2).
pub(super) fn damped_bfgs(b: &mut DMatrix<f64>, s: &DVector<f64>, y: &DVector<f64>) {
    let bs = &*b * s;
    let sbs = s.dot(&bs);
    if sbs <= 0.0 || !sbs.is_finite() {
        return;
    }
    let sy = s.dot(y);
    let theta = if sy >= 0.2 * sbs {
        1.0
    } else {
        0.8 * sbs / (sbs - sy)
    };
    let r = y * theta + &bs * (1.0 - theta);
    let sr = s.dot(&r);
    if sr <= 0.0 || !sr.is_finite() {
        return;
    }
    *b += &r * r.transpose() / sr - &bs * bs.transpose() / sbs;
}

pub(super) fn clamp_to_bounds(x: &mut [f64], lower: &[f64], upper: &[f64]) {
    for ((v, lo), hi) in x.iter_mut().zip(lower).zip(upper) {
        *v = v.max(*lo).min(*hi);
    }
}

pub(super) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const LOWER: [f64; 4] = [-1.0, -1.0, f64::NEG_INFINITY, -0.5];
    const UPPER: [f64; 4] = [1.0, 0.1, 2.0, 0.5];

    /// A subproblem with an equality, an inequality, bounds (one infinite) and a zero
    /// Jacobian entry; `k` moves its data, not its pattern.
    fn iterate(k: f64) -> Iterate {
        Iterate {
            x: vec![0.5, -0.2, 1.0, 0.0],
            eval: Evaluation {
                objective: 1.0,
                eq: vec![0.3 * k],
                ineq: vec![-0.1],
            },
            deriv: Derivatives {
                grad: vec![1.0, -2.0 * k, 0.5, 0.1],
                jac_eq: DMatrix::from_row_slice(1, 4, &[1.0, 2.0, 0.0, -k]),
                jac_in: DMatrix::from_row_slice(1, 4, &[0.5, -1.0, 1.0, 0.3]),
            },
        }
    }

    /// Dense and positive definite, and small, as the scaled BFGS matrix is.
    fn hessian(k: f64) -> DMatrix<f64> {
        DMatrix::from_fn(4, 4, |i, j| {
            if i == j {
                0.04 + 0.01 * k
            } else {
                0.01 / (1.0 + (i + j) as f64)
            }
        })
    }

    fn shape() -> Shape {
        Shape {
            n: 4,
            m_eq: 1,
            m_in: 1,
            finite: (0..4)
                .map(|i| (UPPER[i].is_finite(), LOWER[i].is_finite()))
                .collect(),
        }
    }

    fn pose(k: f64, elastic: Option<f64>, scale: f64) -> QpData {
        let it = iterate(k);
        let constants = (&it.eval.eq[..], &it.eval.ineq[..]);
        let bounds = (&LOWER[..], &UPPER[..]);
        QpData::new(
            &it,
            constants,
            &hessian(k),
            bounds,
            &shape(),
            elastic,
            scale,
        )
    }

    /// The kept solver's step for the QP at `k`, with the solver in `slot`.
    fn kept_step(slot: &mut Option<Kept>, k: f64, elastic: Option<f64>) -> QpStep {
        let data = pose(k, elastic, objective_scale(&hessian(k)));
        let sol = solve_kept(slot, &data, &shape()).expect("the kept solver solves it");
        data.step(sol)
    }

    fn bits(s: &QpStep) -> Vec<u64> {
        let m = &s.multipliers;
        s.d.iter()
            .chain(&m.eq)
            .chain(&m.ineq)
            .chain(&m.bounds)
            .map(|v| v.to_bits())
            .collect()
    }

    /// What checkpoint resumption relies on: a refilled solver answers bit for bit as a new one.
    #[test]
    fn a_refilled_solver_answers_as_a_new_one() {
        for elastic in [None, Some(10.0)] {
            let mut slot = None;
            for k in [1.0, 1.5, 2.0, 0.5] {
                let refilled = kept_step(&mut slot, k, elastic);
                let new = kept_step(&mut None, k, elastic);
                assert_eq!(bits(&refilled), bits(&new), "k = {k}, elastic {elastic:?}");
            }
        }
    }

    /// The kept solvers' QP (objective scaled, no equilibration) has the solution and
    /// multipliers of the QP as a solver with Clarabel's default settings solves it.
    #[test]
    fn the_kept_solvers_solve_the_qp_a_default_solver_solves() {
        let close = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .all(|(a, b)| (a - b).abs() <= 1e-6 * a.abs().max(1.0))
        };
        for elastic in [None, Some(10.0)] {
            let mut slot = None;
            for k in [1.0, 1.5, 2.0, 0.5] {
                assert!(objective_scale(&hessian(k)) > 1.0);
                let ours = kept_step(&mut slot, k, elastic);
                let reference = solve_new(&pose(k, elastic, 1.0)).expect("solves");
                let (m, r) = (&ours.multipliers, &reference.multipliers);
                assert!(close(ours.d.as_slice(), reference.d.as_slice()), "k = {k}");
                assert!(close(&m.eq, &r.eq) && close(&m.ineq, &r.ineq), "k = {k}");
                assert!(close(&m.bounds, &r.bounds), "k = {k}");
                assert!(m.bounds.iter().any(|b| *b != 0.0), "a bound is active");
            }
        }
    }

    /// The public entry point answers with the kept solver's step.
    #[test]
    fn solve_answers_with_the_kept_solver() {
        let mut qp = QpSolvers::default();
        for k in [1.0, 1.5] {
            let it = iterate(k);
            let constants = (&it.eval.eq[..], &it.eval.ineq[..]);
            let step = qp
                .solve(&it, constants, &hessian(k), &LOWER, &UPPER, None)
                .expect("solves");
            assert_eq!(bits(&step), bits(&kept_step(&mut None, k, None)));
        }
        assert!(qp.normal.is_some() && qp.elastic.is_none());
    }
}
