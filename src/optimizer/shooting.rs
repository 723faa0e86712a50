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

/// A design flown as a nominal, and its recorded flight.
#[derive(Debug)]
struct Nominal {
    design: Vec<f64>,
    recorded: mission::Recorded,
}

#[derive(Debug)]
pub struct Shooting {
    /// The starting design on the problem's mission.
    pub start: Start,
    /// The last designs flown as nominals, newest last.
    nominals: Mutex<Vec<Arc<Nominal>>>,
    /// Some integration controls its error, so perturbed flights replay a nominal's steps.
    adaptive: bool,
    pub objective: Objective,
    pub terminal: Vec<TerminalConstraint>,
    pub event: Vec<EventConstraint>,
    pub path: Vec<PathConstraint>,
    pub phases: usize,
    objective_scale: f64,
    pub settings: Settings,
}

/// Nominals kept: with spare threads a line search flies two trial points at once, and the
/// one accepted need not be the newest.
const KEPT_NOMINALS: usize = 4;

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

impl Shooting {
    /// Settle the starting design on `mission` and fly it once (for the default objective scale).
    pub fn new(mission: &Mission, f: &Formulation) -> Result<Shooting, ShootingError> {
        let start = f.design.start(mission)?;
        let mut shooting = Shooting {
            start,
            nominals: Mutex::new(Vec::new()),
            adaptive: mission.adaptive(),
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

    /// Design `x` flown from launch as a nominal, kept (with its resume points and step sizes)
    /// for the perturbations of `x` that follow; the kept one if it is `x`.
    fn nominal(&self, x: &[f64]) -> Result<Arc<Nominal>, ShootingError> {
        if let Some(n) = self.kept(x) {
            return Ok(n);
        }
        let rows = self.newest().map_or(0, |n| n.recorded.flight.records.len());
        let m = self.mission(x, true)?;
        let n = Arc::new(Nominal {
            design: x.to_vec(),
            recorded: mission::fly_recording(&m, mission::expected_rows(rows)),
        });
        // The list only ever holds finished flights, so a panic elsewhere leaves it usable.
        let mut kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
        if kept.len() == KEPT_NOMINALS {
            kept.remove(0);
        }
        kept.push(n.clone());
        Ok(n)
    }

    /// The kept nominal of design `x`, if any.
    fn kept(&self, x: &[f64]) -> Option<Arc<Nominal>> {
        let same = |n: &Nominal| {
            n.design
                .iter()
                .zip(x)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        };
        let kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
        kept.iter().rev().find(|n| same(n)).cloned()
    }

    /// The nominal flown last.
    fn newest(&self) -> Option<Arc<Nominal>> {
        let kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
        kept.last().cloned()
    }

    /// Whether a perturbation of variable `i` flies from launch on fixed steps, needing
    /// nothing of its base's flight.
    fn alone(&self, i: usize) -> bool {
        !self.adaptive && self.start.variables[i].first_phase == 0
    }

    /// Fly design `x` from launch (error control choosing the Dormand-Prince steps).
    pub fn fly(&self, x: &[f64]) -> Result<(Mission, Flight), ShootingError> {
        let m = self.mission(x, true)?;
        let flight = self.nominal(x)?.recorded.flight.clone();
        completed(m, flight)
    }

    /// Fly design `x`, a perturbation of design `base`, on `base`'s discretization
    /// ([`mission::fly_near`]): resumed from `base`'s flight where the first changed variable
    /// takes effect, on its Dormand-Prince steps.
    pub fn fly_perturbed(
        &self,
        x: &[f64],
        base: &[f64],
    ) -> Result<(Mission, Flight), ShootingError> {
        let m = self.mission(x, true)?;
        let changed: Vec<usize> = (0..x.len())
            .filter(|&i| x[i].to_bits() != base[i].to_bits())
            .collect();
        if !changed.is_empty() && changed.iter().all(|&i| self.alone(i)) {
            let rows = self.newest().map_or(0, |n| n.recorded.flight.records.len());
            let flight = mission::fly_sized(&m, mission::expected_rows(rows));
            return completed(m, flight);
        }
        let n = self.nominal(base)?;
        let phase = changed
            .iter()
            .map(|&i| self.start.variables[i].first_phase)
            .min();
        let flight = match phase {
            Some(k) => mission::fly_near(&m, &n.recorded, k),
            None => n.recorded.flight.clone(),
        };
        completed(m, flight)
    }

    /// Unscaled objective value, equality and inequality constraints (scaled to order one).
    pub fn evaluate_physical(&self, x: &[f64]) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
        let (m, flight) = self.fly(x)?;
        self.values(x, &m, &flight)
    }

    /// [`Shooting::evaluate_physical`] of `x`, a perturbation of `base`
    /// ([`Shooting::fly_perturbed`]).
    pub fn evaluate_physical_perturbed(
        &self,
        x: &[f64],
        base: &[f64],
    ) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
        let (m, flight) = self.fly_perturbed(x, base)?;
        self.values(x, &m, &flight)
    }

    /// The objective and constraints of design `x` from its mission `m` and flight.
    fn values(
        &self,
        x: &[f64],
        m: &Mission,
        flight: &Flight,
    ) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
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
                let v = c.quantity.value(&r.point, surface);
                samples[r.phase].push(c.scaled(v, r.point.f.q_pa));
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

    /// The evaluation the SQP sees from the physical values.
    fn scaled(
        &self,
        values: Result<(f64, Vec<f64>, Vec<f64>), ShootingError>,
    ) -> Result<Evaluation, EvalError> {
        let (f, eq, ineq) = values.map_err(|e| EvalError::Failed(e.to_string()))?;
        let sign = if self.objective.maximize { -1.0 } else { 1.0 };
        Ok(Evaluation {
            objective: sign * f / self.objective_scale,
            eq,
            ineq,
        })
    }
}

/// The flight, if it completed.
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
        self.scaled(self.evaluate_physical(&self.unscale(y)))
    }

    fn evaluate_perturbed(&self, y: &[f64], base: &[f64]) -> Result<Evaluation, EvalError> {
        self.scaled(self.evaluate_physical_perturbed(&self.unscale(y), &self.unscale(base)))
    }

    fn perturbed_alone(&self, index: usize) -> bool {
        self.alone(index)
    }

    /// The share of the newest nominal's flight from the phase variable `index` first changes.
    fn neighbour_cost(&self, index: usize) -> f64 {
        let k = self.start.variables[index].first_phase;
        self.newest().map_or(1.0, |n| n.recorded.share_from(k))
    }
}
