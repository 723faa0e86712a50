//! The shooting layer: a design vector in, a flown trajectory's objective and constraints out,
//! scaled to order one for the SQP. The design is applied as typed edits to a copy of the
//! mission ([`crate::design`]); nothing here reads files.

use super::formulation::{
    Bound, EventConstraint, Formulation, Objective, ObjectiveTarget, PathConstraint, PathKind,
    Settings, TerminalConstraint,
};
use super::nlp::{EvalError, Evaluation, Nlp};
use crate::design::{Settled, Start};
use crate::mission::{self, Flight, Mission, Status};
use std::sync::{Arc, Mutex};

/// A flight flown from launch, with its resume points.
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
    /// The last flights flown from launch (but finite-difference neighbours'), newest last.
    nominals: Mutex<Vec<Arc<Nominal>>>,
    pub objective: Objective,
    pub terminal: Vec<TerminalConstraint>,
    pub event: Vec<EventConstraint>,
    pub path: Vec<PathConstraint>,
    pub phases: usize,
    objective_scale: f64,
    pub settings: Settings,
}

/// Flights kept to resume from: with spare threads a line search flies two trial points at
/// once, and the one accepted need not be the newest.
const KEPT_FLIGHTS: usize = 4;

/// What a shooting evaluation can report besides numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShootingError {
    #[error("the design cannot be applied: {0}")]
    Design(#[from] crate::design::DesignError),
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

/// The phases a path limit applies in.
fn path_phases(c: &PathConstraint, phases: usize) -> Vec<usize> {
    c.phases.clone().unwrap_or_else(|| (0..phases).collect())
}

/// 0 below 0, 1 above 1, C1 in between (3s^2 - 2s^3).
fn smooth_step(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl Shooting {
    /// Settle the starting design on `mission` and fly it once (for the default objective scale).
    pub fn new(mission: &Mission, f: &Formulation) -> Result<Shooting, ShootingError> {
        let start = f.design.start(mission)?;
        let mut shooting = Shooting {
            start,
            nominals: Mutex::new(Vec::new()),
            objective: f.objective,
            terminal: f.terminal.clone(),
            event: f.event.clone(),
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

    /// The design variables, settled on the mission.
    pub fn variables(&self) -> &[Settled] {
        &self.start.variables
    }

    /// The objective in its own unit from the value the SQP sees (scaled, negated to maximize).
    pub fn physical_objective(&self, scaled: f64) -> f64 {
        let sign = if self.objective.maximize { -1.0 } else { 1.0 };
        sign * scaled * self.objective_scale
    }

    /// The mission flown by design `x`; `every_step` records each integrator step (for path limits).
    pub fn mission(&self, x: &[f64], every_step: bool) -> Result<Mission, ShootingError> {
        let mut m = self.start.mission(x)?;
        if every_step {
            m.output_interval_s = None;
        }
        Ok(m)
    }

    /// Fly design `x`. A design that differs from a kept flight (one of the last flown from
    /// launch) only in variables of later phases resumes it where the first of them takes effect.
    pub fn fly(&self, x: &[f64]) -> Result<(Mission, Flight), ShootingError> {
        self.fly_as(x, true)
    }

    /// [`Shooting::fly`]; a flight from launch is kept to resume from if `keep`.
    fn fly_as(&self, x: &[f64], keep: bool) -> Result<(Mission, Flight), ShootingError> {
        let m = self.mission(x, true)?;
        let kept: Vec<Arc<Nominal>> = self.nominals.lock().map(|n| n.clone()).unwrap_or_default();
        // The first phase whose inputs differ from kept flight `n`'s (`None`: the same design).
        let first_change = |n: &Nominal| {
            (0..x.len())
                .filter(|&i| x[i].to_bits() != n.design[i].to_bits())
                .map(|i| self.start.variables[i].first_phase)
                .min()
        };
        if let Some(n) = kept.iter().rev().find(|n| first_change(n).is_none()) {
            return Self::completed(m, n.flight.clone());
        }
        // The kept flight that resumes latest (the newest of equals).
        let resume = kept
            .iter()
            .filter_map(|n| {
                let k = first_change(n)?;
                n.resumes.iter().find(|r| r.phase == k).map(|r| (k, n, r))
            })
            .max_by_key(|&(k, _, _)| k);
        let flight = match resume {
            Some((_, n, r)) => mission::fly_resumed(&m, &n.flight, r),
            None => {
                let rows = kept.last().map_or(0, |n| n.flight.records.len());
                let (flight, resumes) = mission::fly_recording(&m, mission::expected_rows(rows));
                if let (true, Ok(mut list)) = (keep, self.nominals.lock()) {
                    if list.len() == KEPT_FLIGHTS {
                        list.remove(0);
                    }
                    list.push(Arc::new(Nominal {
                        design: x.to_vec(),
                        flight: flight.clone(),
                        resumes,
                    }));
                }
                flight
            }
        };
        Self::completed(m, flight)
    }

    /// The mission and its flight, if it completed.
    fn completed(m: Mission, flight: Flight) -> Result<(Mission, Flight), ShootingError> {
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
        self.values(x, true)
    }

    /// [`Shooting::evaluate_physical`]; its flight is kept to resume from if `keep`.
    fn values(&self, x: &[f64], keep: bool) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
        let (m, flight) = self.fly_as(x, keep)?;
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
        let mut bounded = |v: f64, bound: Bound, scale: f64| match bound {
            Bound::Equals(t) => eq.push((v - t) / scale),
            Bound::Min(t) => ineq.push((t - v) / scale),
            Bound::Max(t) => ineq.push((v - t) / scale),
        };
        for c in &self.terminal {
            bounded(c.quantity.value(&last.point, surface), c.bound, c.scale);
        }
        for c in &self.event {
            // The point recorded as the phase starts (its actions applied).
            let at = flight
                .records
                .iter()
                .find(|r| r.phase == c.phase)
                .ok_or_else(|| {
                    ShootingError::Flight(format!("the flight never reached phase {}", c.phase))
                })?;
            bounded(c.quantity.value(&at.point, surface), c.bound, c.scale);
        }
        for c in &self.path {
            let mut samples: Vec<Vec<f64>> = vec![Vec::new(); self.phases];
            for r in &flight.records {
                // The "while q above" gate ramps in smoothly over +/-20 % of its threshold, so a
                // point crossing it does not make the constraint jump.
                let w = c
                    .while_q_above_pa
                    .map_or(1.0, |q| smooth_step((r.point.f.q_pa / q - 0.8) / 0.4));
                let v = c.quantity.value(&r.point, surface);
                let excess = match c.kind {
                    PathKind::Max => v - c.limit,
                    PathKind::MaxAbs => v.abs() - c.limit,
                    PathKind::Min => c.limit - v,
                };
                samples[r.phase].push(w * excess / c.scale - (1.0 - w));
            }
            ineq.extend(
                path_phases(c, self.phases)
                    .into_iter()
                    .map(|k| ks_max(&samples[k], KS_RHO)),
            );
        }
        Ok((objective, eq, ineq))
    }

    /// Names of the equality and the inequality constraints, in evaluation order.
    pub fn constraint_names(&self, phase_names: &[String]) -> (Vec<String>, Vec<String>) {
        let (mut eq, mut ineq) = (Vec::new(), Vec::new());
        let mut named = |what: String, bound: Bound| match bound {
            Bound::Equals(v) => eq.push(format!("{what} = {v}")),
            Bound::Min(v) => ineq.push(format!("{what} >= {v}")),
            Bound::Max(v) => ineq.push(format!("{what} <= {v}")),
        };
        for c in &self.terminal {
            named(format!("final {}", c.quantity.name()), c.bound);
        }
        for c in &self.event {
            let phase = phase_names.get(c.phase).map_or("?", String::as_str);
            named(
                format!("{} at the start of '{phase}'", c.quantity.name()),
                c.bound,
            );
        }
        for c in &self.path {
            let q = c.quantity.name();
            let gate = c
                .while_q_above_pa
                .map(|g| format!(" while q_pa > {g}"))
                .unwrap_or_default();
            for k in path_phases(c, self.phases) {
                let phase = phase_names.get(k).map_or("?", String::as_str);
                let limit = match c.kind {
                    PathKind::Max => format!("{q} <= {}", c.limit),
                    PathKind::MaxAbs => format!("|{q}| <= {}", c.limit),
                    PathKind::Min => format!("{q} >= {}", c.limit),
                };
                ineq.push(format!("{limit} in phase '{phase}'{gate}"));
            }
        }
        (eq, ineq)
    }

    /// Physical design from scaled variables.
    pub fn unscale(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(&self.start.variables)
            .map(|(y, v)| y * v.scale)
            .collect()
    }

    pub fn scale(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.start.variables)
            .map(|(x, v)| x / v.scale)
            .collect()
    }
}

impl Nlp for Shooting {
    fn num_vars(&self) -> usize {
        self.start.variables.len()
    }

    fn num_eq(&self) -> usize {
        let equalities = |b: &Bound| matches!(b, Bound::Equals(_));
        self.terminal
            .iter()
            .filter(|c| equalities(&c.bound))
            .count()
            + self.event.iter().filter(|c| equalities(&c.bound)).count()
    }

    fn num_ineq(&self) -> usize {
        let path: usize = self
            .path
            .iter()
            .map(|c| path_phases(c, self.phases).len())
            .sum();
        self.terminal.len() + self.event.len() - self.num_eq() + path
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.start
                .variables
                .iter()
                .map(|v| v.lower / v.scale)
                .collect(),
            self.start
                .variables
                .iter()
                .map(|v| v.upper / v.scale)
                .collect(),
        )
    }

    fn evaluate(&self, y: &[f64]) -> Result<Evaluation, EvalError> {
        self.scaled(y, true)
    }

    fn evaluate_neighbour(&self, y: &[f64]) -> Result<Evaluation, EvalError> {
        self.scaled(y, false)
    }

    /// The share of the newest kept flight after the phase variable `index` first changes.
    fn neighbour_cost(&self, index: usize) -> f64 {
        let k = self.start.variables[index].first_phase;
        let newest = self.nominals.lock().ok().and_then(|n| n.last().cloned());
        let share = newest.and_then(|n| {
            let total = n.flight.records.len();
            let r = n.resumes.iter().find(|r| r.phase == k)?;
            Some(total.saturating_sub(r.records()) as f64 / total.max(1) as f64)
        });
        share.unwrap_or(1.0)
    }
}

impl Shooting {
    fn scaled(&self, y: &[f64], keep: bool) -> Result<Evaluation, EvalError> {
        let (f, eq, ineq) = self
            .values(&self.unscale(y), keep)
            .map_err(|e| EvalError::Failed(e.to_string()))?;
        let sign = if self.objective.maximize { -1.0 } else { 1.0 };
        Ok(Evaluation {
            objective: sign * f / self.objective_scale,
            eq,
            ineq,
        })
    }
}
