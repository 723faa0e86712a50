//! Fixed-step (RK4, Heun) and adaptive (Dormand-Prince 5(4)) ODE integrators with
//! dense output and zero-crossing events (docs/physics.md §5).
//!
//! States are any [`Vector`] (`[f64; N]`, the flight state); nothing is allocated inside
//! the stepping loop (the event buffers are allocated once per call).

mod dormand_prince;
mod events;
mod fixed;

use dormand_prince::{dopri, dopri_dense_eval, Tol};
use events::EventScan;
use fixed::{fixed, Fixed};

/// A state the integrators can step: a fixed number of real components, combined component
/// by component in index order.
pub trait Vector: Copy {
    /// Number of components.
    const DIM: usize;
    /// Component `i`, `0 <= i < DIM`.
    fn component(&self, i: usize) -> f64;
    /// The vector whose component `i` is `f(i)`, built in index order.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;

    /// `self + h * sum(c_j * k_j)`, per component.
    fn add_scaled_sum(&self, h: f64, terms: &[(f64, &Self)]) -> Self {
        Self::from_fn(|i| {
            self.component(i) + h * terms.iter().map(|(c, k)| c * k.component(i)).sum::<f64>()
        })
    }

    /// The vector of zeros.
    fn zero() -> Self {
        Self::from_fn(|_| 0.0)
    }

    /// `self - other`, per component.
    fn sub(&self, other: &Self) -> Self {
        Self::from_fn(|i| self.component(i) - other.component(i))
    }

    /// Every component is finite.
    fn all_finite(&self) -> bool {
        (0..Self::DIM).all(|i| self.component(i).is_finite())
    }

    /// `sum((self_i / scale(i))^2)` over the components.
    fn scaled_sum_sq(&self, scale: impl Fn(usize) -> f64) -> f64 {
        (0..Self::DIM)
            .map(|i| (self.component(i) / scale(i)).powi(2))
            .sum()
    }
}

impl<const N: usize> Vector for [f64; N] {
    const DIM: usize = N;
    fn component(&self, i: usize) -> f64 {
        self[i]
    }
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        std::array::from_fn(f)
    }
}

/// Right-hand side dx/dt = f(t, x).
pub trait System<X> {
    /// The derivative of the state `x` at time `t`.
    fn rhs(&self, t: f64, x: &X) -> X;
}

impl<X, F: Fn(f64, &X) -> X> System<X> for F {
    fn rhs(&self, t: f64, x: &X) -> X {
        self(t, x)
    }
}

/// Integration scheme and its step parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Classical 4th-order Runge-Kutta, fixed step.
    Rk4 { step_s: f64 },
    /// Trapezoidal predictor-corrector (Heun: Euler predictor, trapezoidal corrector),
    /// fixed step, 2nd order.
    Trapezoidal { step_s: f64 },
    /// Dormand-Prince 5(4) adaptive with 4th-order dense output (Hairer's continuous
    /// extension) and Hairer's DOPRI5 PI step control.
    DormandPrince {
        rel_tol: f64,
        abs_tol: f64,
        max_step_s: f64,
    },
}

/// Where Dormand-Prince takes its step sizes from (fixed-step methods take theirs from
/// [`Method`] whatever this says).
#[derive(Debug)]
pub enum Steps<'a> {
    /// Error control chooses them.
    Controlled,
    /// Error control chooses them, and each accepted step's end is appended here, as its
    /// offset from the integration's start: the grid a replay steps on.
    Record(&'a mut Vec<f64>),
    /// A recorded grid replayed without error control, placed at the integration's start: the
    /// steps end on its points (at its last spacing past its end) and on the breaks and t_end
    /// between them. The steps move continuously with the start, the breaks and t_end, so the
    /// flight is a smooth function of the initial state and the right-hand side (a grid point
    /// within a sliver of a stop is dropped, a change far below rounding). An empty record is
    /// `Controlled`.
    Replay(&'a [f64]),
}

/// Settings for one call of [`integrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub method: Method,
    /// Maximum number of accepted steps.
    pub max_steps: usize,
    /// Width of the final bracket around an event time; also the dead time after the
    /// start during which no event fires (see [`integrate`]).
    pub event_time_tol_s: f64,
    /// The first step of an adaptive method (s), e.g. the size proposed where an integration
    /// just like this one ended; `None`: chosen from the derivatives at the start.
    pub first_step_s: Option<f64>,
}

/// Which sign changes of an event function count.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Direction {
    /// From g < 0 to g >= 0.
    Rising,
    /// From g > 0 to g <= 0.
    Falling,
    /// Either of the above.
    Either,
}

/// An event fires when g(t, x) crosses zero in `direction` inside a step.
pub struct Event<'a, X> {
    pub g: &'a dyn Fn(f64, &X) -> f64,
    pub direction: Direction,
    /// It also fires on a step from g = 0 to the far side (after the dead time at the start):
    /// the ground, which a vehicle starting on it and unable to climb meets at once.
    pub from_zero: bool,
}

/// Interpolant of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Interp<X> {
    /// Cubic Hermite from the derivatives at both ends.
    Hermite { f0: X, f1: X },
    /// Hairer's continuous extension of a Dormand-Prince step of length `h` from `t0`.
    Dopri { h: f64, r: [X; 5] },
}

/// One accepted step with its interpolant: Hairer's continuous extension for
/// Dormand-Prince, a cubic Hermite from the end derivatives for fixed-step methods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<X> {
    pub t0: f64,
    pub x0: X,
    pub t1: f64,
    pub x1: X,
    interp: Interp<X>,
}

impl<X: Vector> Step<X> {
    /// The interpolated state at `t`; exact at both ends, extrapolated outside [t0, t1].
    pub fn state_at(&self, t: f64) -> X {
        if t == self.t0 {
            return self.x0;
        }
        if t == self.t1 {
            return self.x1;
        }
        match &self.interp {
            Interp::Hermite { f0, f1 } => hermite(self.t0, &self.x0, f0, self.t1, &self.x1, f1, t),
            Interp::Dopri { h, r } => dopri_dense_eval(r, (t - self.t0) / h),
        }
    }
}

/// Why an integration stopped normally.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    EndTime,
    /// Event number `index` of the `events` slice fired.
    Event {
        index: usize,
    },
}

/// Final time and state of a successful integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome<X> {
    pub t: f64,
    pub x: X,
    pub stop: Stop,
    /// Accepted steps, including the final shortened one.
    pub steps: usize,
    /// The largest error estimate of a step relative to the tolerance (error control accepts
    /// up to 1; replayed steps may exceed it); 0 for fixed steps.
    pub error: f64,
    /// The size error control proposed for the last step before it was cut to the end (an
    /// adaptive method's; 0 for fixed steps or none taken).
    pub next_step: f64,
}

/// Integration failure; every variant but `InvalidSettings` carries the last good time and state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError<X> {
    #[error("non-finite state, derivative or event value in the step after t = {t} s")]
    NonFinite { t: f64, x: X },
    #[error("step size {h} s too small at t = {t} s")]
    StepSizeTooSmall { t: f64, h: f64, x: X },
    #[error("maximum of {steps} steps reached at t = {t} s")]
    MaxSteps { t: f64, x: X, steps: usize },
    #[error("invalid settings: {0}")]
    InvalidSettings(String),
}

impl<X: Copy> IntegrationError<X> {
    /// The last good time and state, if any integration happened.
    pub fn last_good(&self) -> Option<(f64, X)> {
        match self {
            Self::NonFinite { t, x }
            | Self::StepSizeTooSmall { t, x, .. }
            | Self::MaxSteps { t, x, .. } => Some((*t, *x)),
            Self::InvalidSettings(_) => None,
        }
    }
}

/// Integrate from (t0, x0) to t_end (t_end > t0; equal is a no-op, less is
/// `InvalidSettings`) or the first event, whichever comes first.
///
/// * Fixed-step methods step on the grid t0 + k*h; the last step ends exactly at t_end.
///   A remainder below 1e-9*h is absorbed by stretching the last full step.
/// * An event fires when its g changes sign in its direction across a step; the earliest
///   in a step wins (lowest index on a tie). Dormand-Prince locates it on the dense output;
///   fixed-step methods re-take one method step of length tau from the step start, so the
///   state at the event is a true method step. The located time is Brent's best estimate,
///   within `event_time_tol_s` of the root.
/// * No event fires within `event_time_tol_s` after t0 (nor for g(t0) = 0, unless it fires
///   `from_zero`), so restarting at an event's time and state does not fire it again.
/// * `on_step` is called for every accepted step, including the last (shortened) one that
///   ends exactly at the event or at t_end.
pub fn integrate<X: Vector, S: System<X>>(
    sys: &S,
    t0: f64,
    x0: &X,
    t_end: f64,
    settings: &Settings,
    events: &[Event<'_, X>],
    on_step: &mut dyn FnMut(&Step<X>),
) -> Result<Outcome<X>, IntegrationError<X>> {
    let steps = Steps::Controlled;
    integrate_steps(sys, t0, x0, t_end, settings, steps, &[], events, on_step)
}

/// [`integrate`], Dormand-Prince taking its step sizes as `steps` says and ending steps on
/// each of `breaks` (increasing times where the right-hand side has a kink; those outside
/// (t0, t_end) are ignored); fixed-step methods keep their grid.
#[allow(clippy::too_many_arguments)]
pub fn integrate_steps<X: Vector, S: System<X>>(
    sys: &S,
    t0: f64,
    x0: &X,
    t_end: f64,
    settings: &Settings,
    steps: Steps<'_>,
    breaks: &[f64],
    events: &[Event<'_, X>],
    on_step: &mut dyn FnMut(&Step<X>),
) -> Result<Outcome<X>, IntegrationError<X>> {
    validate(t0, x0, t_end, settings).map_err(IntegrationError::InvalidSettings)?;
    if t_end == t0 {
        return Ok(Outcome {
            t: t0,
            x: *x0,
            stop: Stop::EndTime,
            steps: 0,
            error: 0.0,
            next_step: 0.0,
        });
    }
    let mut scan = EventScan::new(events, t0, settings.event_time_tol_s);
    let run = Run {
        t0,
        x0,
        t_end,
        max_steps: settings.max_steps,
        breaks,
        first_step: settings.first_step_s,
    };
    match settings.method {
        Method::Rk4 { step_s } => fixed(sys, Fixed::Rk4, step_s, run, &mut scan, on_step),
        Method::Trapezoidal { step_s } => fixed(sys, Fixed::Heun, step_s, run, &mut scan, on_step),
        Method::DormandPrince {
            rel_tol,
            abs_tol,
            max_step_s,
        } => {
            let tol = Tol {
                rel: rel_tol,
                abs: abs_tol,
            };
            dopri(sys, tol, max_step_s, run, &mut scan, steps, on_step)
        }
    }
}

/// Checks the inputs.
fn validate<X: Vector>(t0: f64, x0: &X, t_end: f64, s: &Settings) -> Result<(), String> {
    let positive = |v: f64| v > 0.0 && v.is_finite();
    if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
        return Err(format!(
            "need finite t0 <= t_end, got t0 = {t0}, t_end = {t_end}"
        ));
    }
    if !x0.all_finite() {
        return Err("initial state is not finite".into());
    }
    if !positive(s.event_time_tol_s) {
        return Err(format!(
            "event_time_tol_s must be positive, got {}",
            s.event_time_tol_s
        ));
    }
    let ok = match s.method {
        Method::Rk4 { step_s } | Method::Trapezoidal { step_s } => positive(step_s),
        // An infinite max_step_s means no limit.
        Method::DormandPrince {
            rel_tol,
            abs_tol,
            max_step_s,
        } => positive(rel_tol) && positive(abs_tol) && max_step_s > 0.0,
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "steps and tolerances must be positive and finite, got {:?}",
            s.method
        ))
    }
}

/// Start, end, step budget and breaks of one integration.
#[derive(Clone, Copy)]
struct Run<'x, X> {
    t0: f64,
    x0: &'x X,
    t_end: f64,
    max_steps: usize,
    /// Increasing times the Dormand-Prince steps end on.
    breaks: &'x [f64],
    first_step: Option<f64>,
}

/// Cubic Hermite interpolation between (t0, x0, f0) and (t1, x1, f1).
fn hermite<X: Vector>(t0: f64, x0: &X, f0: &X, t1: f64, x1: &X, f1: &X, t: f64) -> X {
    let h = t1 - t0;
    let s = (t - t0) / h;
    let (h00, h10) = (
        (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s),
        s * (1.0 - s) * (1.0 - s),
    );
    let (h01, h11) = (s * s * (3.0 - 2.0 * s), s * s * (s - 1.0));
    X::from_fn(|i| {
        h00 * x0.component(i)
            + h10 * h * f0.component(i)
            + h01 * x1.component(i)
            + h11 * h * f1.component(i)
    })
}
