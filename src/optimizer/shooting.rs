//! The shooting layer: a design vector in, a flown trajectory's objective and constraints out,
//! scaled to order one for the SQP. The design is applied as typed edits to a copy of the
//! mission ([`crate::design`]); nothing here reads files.

use super::formulation::{
    Bound, Formulation, Objective, ObjectiveTarget, PathConstraint, Settings, TerminalConstraint,
};
use super::nlp::{EvalError, Evaluation, Nlp};
use crate::design::{Settled, Start};
use crate::mission::{self, Flight, Mission, Status};
use std::sync::{Arc, Mutex};

/// The last flight flown from launch, with its resume points.
#[derive(Debug)]
struct Nominal {
    design: Vec<f64>,
    flight: Flight,
    resumes: Vec<mission::Resume>,
}

#[derive(Debug)]
pub struct Shooting {
    /// The starting design on the problem's mission.
    pub start: Start,
    nominal: Mutex<Option<Arc<Nominal>>>,
    pub variables: Vec<Settled>,
    pub objective: Objective,
    pub terminal: Vec<TerminalConstraint>,
    pub path: Vec<PathConstraint>,
    pub phases: usize,
    objective_scale: f64,
    pub settings: Settings,
}

/// What a shooting evaluation can report besides numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShootingError {
    #[error("the design cannot be applied: {0}")]
    Design(String),
    #[error("{0}")]
    Flight(String),
}

/// Sharpness of the path-limit aggregate, per unit of the constraint's scale: the aggregate lies
/// between the largest sample and that plus ln(samples near it) / rho.
const KS_RHO: f64 = 50.0;

/// Kreisselmeier-Steinhauser envelope of samples, max g + ln(sum exp(rho (g - max g))) / rho
/// (Kreisselmeier & Steinhauser 1979): smooth where the largest sample changes, never below it;
/// -1 (inactive) without samples.
fn ks_max(g: &[f64], rho: f64) -> f64 {
    if g.iter().any(|x| x.is_nan()) {
        return f64::NAN;
    }
    let top = g.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !top.is_finite() {
        return if g.is_empty() { -1.0 } else { top };
    }
    top + g.iter().map(|&x| (rho * (x - top)).exp()).sum::<f64>().ln() / rho
}

/// 0 below 0, 1 above 1, C1 in between (3s^2 - 2s^3).
fn smooth_step(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl Shooting {
    /// Settle the starting design on `mission` and fly it once (for the default objective scale).
    pub fn new(mission: &Mission, f: &Formulation) -> Result<Shooting, ShootingError> {
        let start = f.design.start(mission).map_err(ShootingError::Design)?;
        let mut shooting = Shooting {
            variables: start.variables.clone(),
            start,
            nominal: Mutex::new(None),
            objective: f.objective,
            terminal: f.terminal.clone(),
            path: f.path.clone(),
            phases: mission.phases.len(),
            objective_scale: 1.0,
            settings: f.settings,
        };
        let x0 = shooting.initial();
        let (f0, _, _) = shooting
            .evaluate_physical(&x0)
            .map_err(|e| ShootingError::Flight(format!("the starting design does not fly: {e}")))?;
        shooting.objective_scale = f.objective.scale.unwrap_or(f0.abs().max(1e-9));
        Ok(shooting)
    }

    pub fn initial(&self) -> Vec<f64> {
        self.start.initial()
    }

    /// The mission flown by design `x`; `every_step` records each integrator step (for path limits).
    pub fn mission(&self, x: &[f64], every_step: bool) -> Result<Mission, ShootingError> {
        let mut m = self.start.mission(x).map_err(ShootingError::Design)?;
        if every_step {
            m.output_interval_s = None;
        }
        Ok(m)
    }

    /// Fly design `x`. A design that differs from the last flight flown from launch only in
    /// variables of later phases resumes that flight where the first of them takes effect.
    pub fn fly(&self, x: &[f64]) -> Result<(Mission, Flight), ShootingError> {
        let m = self.mission(x, true)?;
        let nominal = self.nominal.lock().ok().and_then(|n| n.clone());
        let changed: Vec<usize> = nominal.as_ref().map_or(Vec::new(), |n| {
            (0..x.len())
                .filter(|&i| x[i].to_bits() != n.design[i].to_bits())
                .collect()
        });
        let resume = nominal.as_ref().and_then(|n| {
            let k = changed
                .iter()
                .map(|&i| self.variables[i].first_phase)
                .min()?;
            n.resumes.iter().find(|r| r.phase == k).map(|r| (n, r))
        });
        let flight = match (resume, &nominal) {
            (Some((n, r)), _) => mission::fly_resumed(&m, &n.flight, r),
            (None, Some(n)) if changed.is_empty() => n.flight.clone(),
            (None, _) => {
                let (flight, resumes) = mission::fly_recording(&m);
                // A finite-difference perturbation (one variable changed) keeps the nominal.
                let perturbation = nominal.is_some() && changed.len() == 1;
                if let (false, Ok(mut slot)) = (perturbation, self.nominal.lock()) {
                    *slot = Some(Arc::new(Nominal {
                        design: x.to_vec(),
                        flight: flight.clone(),
                        resumes,
                    }));
                }
                flight
            }
        };
        if flight.status != Status::Completed {
            return Err(ShootingError::Flight(format!(
                "flight {}: {}",
                flight.status.name(),
                flight.reason
            )));
        }
        Ok((m, flight))
    }

    /// Unscaled objective value, equality and inequality constraints (scaled to order one).
    pub fn evaluate_physical(&self, x: &[f64]) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
        let (m, flight) = self.fly(x)?;
        let surface = m.env.earth.reference_radius();
        let last = flight
            .last()
            .ok_or_else(|| ShootingError::Flight("the flight has no points".into()))?;
        let objective = match self.objective.target {
            ObjectiveTarget::Final(q) => q.value(&last.point, surface),
            ObjectiveTarget::PropellantUsed => flight.propellant_used_kg,
            ObjectiveTarget::Design(i) => x[i],
        };
        let (mut eq, mut ineq) = (Vec::new(), Vec::new());
        for c in &self.terminal {
            let v = c.quantity.value(&last.point, surface);
            match c.bound {
                Bound::Equals(t) => eq.push((v - t) / c.scale),
                Bound::Min(t) => ineq.push((t - v) / c.scale),
                Bound::Max(t) => ineq.push((v - t) / c.scale),
            }
        }
        for c in &self.path {
            let mut samples: Vec<Vec<f64>> = vec![Vec::new(); self.phases];
            for r in &flight.records {
                // The "while q above" gate ramps in smoothly over +/-20 % of its threshold, so a
                // point crossing it does not make the constraint jump.
                let w = c
                    .while_q_above_pa
                    .map_or(1.0, |q| smooth_step((r.point.f.q_pa / q - 0.8) / 0.4));
                let mut v = c.quantity.value(&r.point, surface);
                if c.absolute {
                    v = v.abs();
                }
                samples[r.phase].push(w * (v - c.max) / c.scale - (1.0 - w));
            }
            ineq.extend(samples.iter().map(|g| ks_max(g, KS_RHO)));
        }
        Ok((objective, eq, ineq))
    }

    /// Names of the equality and the inequality constraints, in evaluation order.
    pub fn constraint_names(&self, phase_names: &[String]) -> (Vec<String>, Vec<String>) {
        let (mut eq, mut ineq) = (Vec::new(), Vec::new());
        for c in &self.terminal {
            match c.bound {
                Bound::Equals(v) => eq.push(format!("final {} = {v}", c.quantity.name())),
                Bound::Min(v) => ineq.push(format!("final {} >= {v}", c.quantity.name())),
                Bound::Max(v) => ineq.push(format!("final {} <= {v}", c.quantity.name())),
            }
        }
        for c in &self.path {
            for phase in phase_names {
                let q = if c.absolute {
                    format!("|{}|", c.quantity.name())
                } else {
                    c.quantity.name().to_string()
                };
                let gate = c
                    .while_q_above_pa
                    .map(|g| format!(" while q_pa > {g}"))
                    .unwrap_or_default();
                ineq.push(format!("{q} <= {} in phase '{phase}'{gate}", c.max));
            }
        }
        (eq, ineq)
    }

    /// Physical design from scaled variables.
    pub fn unscale(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(&self.variables)
            .map(|(y, v)| y * v.scale)
            .collect()
    }

    pub fn scale(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.variables)
            .map(|(x, v)| x / v.scale)
            .collect()
    }
}

impl Nlp for Shooting {
    fn num_vars(&self) -> usize {
        self.variables.len()
    }

    fn num_eq(&self) -> usize {
        self.terminal
            .iter()
            .filter(|c| matches!(c.bound, Bound::Equals(_)))
            .count()
    }

    fn num_ineq(&self) -> usize {
        self.terminal.len() - self.num_eq() + self.path.len() * self.phases
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.variables.iter().map(|v| v.lower / v.scale).collect(),
            self.variables.iter().map(|v| v.upper / v.scale).collect(),
        )
    }

    fn evaluate(&self, y: &[f64]) -> Result<Evaluation, EvalError> {
        let (f, eq, ineq) = self
            .evaluate_physical(&self.unscale(y))
            .map_err(|e| EvalError::Failed(e.to_string()))?;
        let sign = if self.objective.maximize { -1.0 } else { 1.0 };
        Ok(Evaluation {
            objective: sign * f / self.objective_scale,
            eq,
            ineq,
        })
    }
}
