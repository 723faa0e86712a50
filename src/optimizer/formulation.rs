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

/// A path limit, enforced per phase on a smooth envelope (Kreisselmeier-Steinhauser) of its
/// values at the phase's integrator steps.
#[derive(Debug, Clone, PartialEq)]
pub struct PathConstraint {
    pub quantity: Quantity,
    pub limit: f64,
    pub kind: PathKind,
    pub while_q_above_pa: Option<f64>,
    pub scale: f64,
    /// The phases (by index) it applies in; `None`: every phase.
    pub phases: Option<Vec<usize>>,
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
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iterations: None,
            optimality_tolerance: None,
            feasibility_tolerance: None,
            finite_difference: FdKind::Forward,
            fd_step: None,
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
