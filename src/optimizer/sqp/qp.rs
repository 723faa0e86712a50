//! The QP subproblem (solved with Clarabel) and the damped BFGS update.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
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

/// Builds and solves the QP subproblem at `it` with Clarabel; with
/// `elastic = Some(weight)`, the elastic QP: c_eq + J_eq d = v - w,
/// c_in + J_in d <= t, v, w, t >= 0, objective + weight * sum(v + w + t),
/// always feasible (Nocedal & Wright, section 18.3, "Handling inconsistent
/// linearizations").
pub(super) fn solve_qp(
    it: &Iterate,
    (c_eq, c_in): (&[f64], &[f64]),
    hessian: &DMatrix<f64>,
    lower: &[f64],
    upper: &[f64],
    elastic: Option<f64>,
) -> Result<QpStep, String> {
    let n = it.x.len();
    let (m_eq, m_in) = (c_eq.len(), c_in.len());
    let slacks = if elastic.is_some() {
        2 * m_eq + m_in
    } else {
        0
    };
    let nv = n + slacks;

    // Clarabel reads the upper triangle of P only.
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            if hessian[(i, j)] != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(hessian[(i, j)]);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv);
    let mut q = it.deriv.grad.clone();
    q.extend(std::iter::repeat_n(elastic.unwrap_or(0.0), slacks));

    // Rows: A d + s = b; equalities first (zero cone), then the nonnegative cone.
    let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut push_row = |entries: &[(usize, f64)], rhs: f64| {
        let row = b.len();
        for &(j, v) in entries.iter().filter(|(_, v)| *v != 0.0) {
            ai.push(row);
            aj.push(j);
            av.push(v);
        }
        b.push(rhs);
        row
    };
    for (r, c) in c_eq.iter().enumerate() {
        let mut entries: Vec<(usize, f64)> = (0..n).map(|j| (j, it.deriv.jac_eq[(r, j)])).collect();
        if elastic.is_some() {
            entries.extend([(n + r, -1.0), (n + m_eq + r, 1.0)]);
        }
        push_row(&entries, -c);
    }
    for (r, c) in c_in.iter().enumerate() {
        let mut entries: Vec<(usize, f64)> = (0..n).map(|j| (j, it.deriv.jac_in[(r, j)])).collect();
        if elastic.is_some() {
            entries.push((n + 2 * m_eq + r, -1.0));
        }
        push_row(&entries, -c);
    }
    let mut bound_rows = Vec::with_capacity(n);
    for i in 0..n {
        let up = upper[i]
            .is_finite()
            .then(|| push_row(&[(i, 1.0)], upper[i] - it.x[i]));
        let lo = lower[i]
            .is_finite()
            .then(|| push_row(&[(i, -1.0)], it.x[i] - lower[i]));
        bound_rows.push((up, lo));
    }
    for k in n..nv {
        push_row(&[(k, -1.0)], 0.0);
    }
    let rows = b.len();
    let a = CscMatrix::new_from_triplets(rows, nv, ai, aj, av);
    let mut cones = Vec::new();
    if m_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(m_eq));
    }
    if rows > m_eq {
        cones.push(SupportedConeT::NonnegativeConeT(rows - m_eq));
    }

    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .map_err(|e| format!("Clarabel settings: {e}"))?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| format!("Clarabel setup: {e}"))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        status => return Err(format!("Clarabel status {status:?}")),
    }
    if sol.x.iter().chain(&sol.z).any(|v| !v.is_finite()) {
        return Err("Clarabel returned a non-finite solution".to_string());
    }
    // Duals satisfy P x + q + A'z = 0, so z are the KKT multipliers of the rows.
    let bounds = bound_rows
        .iter()
        .map(|(up, lo)| up.map_or(0.0, |r| sol.z[r]) - lo.map_or(0.0, |r| sol.z[r]))
        .collect();
    Ok(QpStep {
        d: DVector::from_column_slice(&sol.x[..n]),
        multipliers: Multipliers {
            eq: sol.z[..m_eq].to_vec(),
            ineq: sol.z[m_eq..m_eq + m_in].to_vec(),
            bounds,
        },
    })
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
