//! What to optimize, as typed values: the design, the objective, the constraints and the solver
//! settings. `problem::optimize` builds one from a file's `[optimize]` section and validates it
//! there; the shooting layer flies it.

use super::fd::FdKind;
use crate::design::Design;
use crate::quantity::Quantity;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectiveTarget {
    /// A quantity of the last flight point.
    Final(Quantity),
    /// Propellant burned by all stages.
    PropellantUsed,
    /// A design variable's value (e.g. the payload mass), by index.
    Design(usize),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Objective {
    pub target: ObjectiveTarget,
    pub maximize: bool,
    /// Divides the objective for the SQP (in its unit); default: its value at the start.
    pub scale: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    Equals(f64),
    Min(f64),
    Max(f64),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerminalConstraint {
    pub quantity: Quantity,
    pub bound: Bound,
    pub scale: f64,
}

/// Which side of a path limit is allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathKind {
    Max,
    /// A limit on the absolute value.
    MaxAbs,
    Min,
}

/// A path limit, enforced per phase on smooth envelopes (Kreisselmeier-Steinhauser) of its
/// values at the phase's integrator steps: one over the whole phase, or one over each of
/// `windows` equal shares of it.
#[derive(Debug, Clone, PartialEq)]
pub struct PathConstraint {
    pub quantity: Quantity,
    pub limit: f64,
    pub kind: PathKind,
    pub while_q_above_pa: Option<f64>,
    pub scale: f64,
    /// The phases (by index) it applies in; `None`: every phase.
    pub phases: Option<Vec<usize>>,
    /// Envelopes per phase (at least 1).
    pub windows: usize,
}

/// 0 below 0, 1 above 1, C1 in between (3s^2 - 2s^3).
fn smooth_step(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl PathConstraint {
    /// Whether the limit applies in phase `k`.
    pub fn in_phase(&self, k: usize) -> bool {
        self.phases.as_ref().is_none_or(|p| p.contains(&k))
    }

    /// How much the limit applies at dynamic pressure `q_pa`: 1 without a gate; with one, 0 up
    /// to 0.8 times the gate, 1 from 1.2 times, ramping smoothly in between so that a point
    /// crossing the gate does not make the constraint jump.
    pub fn gate_weight(&self, q_pa: f64) -> f64 {
        self.while_q_above_pa
            .map_or(1.0, |q| smooth_step((q_pa / q - 0.8) / 0.4))
    }

    /// The scaled value the optimizer keeps at or below 0 at a point: the excess of `value` over
    /// the limit divided by the scale, blended by the gate weight with -1 (met).
    pub fn scaled(&self, value: f64, q_pa: f64) -> f64 {
        let w = self.gate_weight(q_pa);
        let excess = match self.kind {
            PathKind::Max => value - self.limit,
            PathKind::MaxAbs => value.abs() - self.limit,
            PathKind::Min => self.limit - value,
        };
        w * excess / self.scale - (1.0 - w)
    }

    /// The bound that [`PathConstraint::scaled`] puts on the value (on |value| for `MaxAbs`) at
    /// `q_pa`: the limit where the gate is open in full, looser in its ramp, `None` where the
    /// gate is closed.
    pub fn bound_at(&self, q_pa: f64) -> Option<f64> {
        let w = self.gate_weight(q_pa);
        if w <= 0.0 || w.is_nan() {
            return None;
        }
        let slack = self.scale * (1.0 - w) / w;
        Some(match self.kind {
            PathKind::Max | PathKind::MaxAbs => self.limit + slack,
            PathKind::Min => self.limit - slack,
        })
    }
}

/// A bound on a quantity at the start of a phase (e.g. the perigee at a cut-off).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventConstraint {
    pub phase: usize,
    pub quantity: Quantity,
    pub bound: Bound,
    pub scale: f64,
}

/// Solver settings; `None` keeps the solver's default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub max_iterations: Option<u64>,
    pub optimality_tolerance: Option<f64>,
    pub feasibility_tolerance: Option<f64>,
    pub finite_difference: FdKind,
    /// Finite-difference step on the scaled variables.
    pub fd_step: Option<f64>,
    /// Spacing of the path limits' samples from each segment's start (s); without it they are
    /// sampled at every step of fixed-step integrations and every [`DEFAULT_PATH_SAMPLE_S`] of
    /// adaptive ones.
    pub path_sample_s: Option<f64>,
}

/// Path-limit sample spacing where an adaptive integration chooses the steps.
pub const DEFAULT_PATH_SAMPLE_S: f64 = 0.5;

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iterations: None,
            optimality_tolerance: None,
            feasibility_tolerance: None,
            finite_difference: FdKind::Forward,
            fd_step: None,
            path_sample_s: None,
        }
    }
}

/// An optimization problem over a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Formulation {
    pub design: Design,
    pub objective: Objective,
    pub terminal: Vec<TerminalConstraint>,
    pub event: Vec<EventConstraint>,
    pub path: Vec<PathConstraint>,
    pub settings: Settings,
}
