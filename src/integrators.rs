//! Fixed-step (RK4, Heun) and adaptive (Dormand-Prince 5(4)) ODE integrators with
//! dense output and zero-crossing events (docs/physics.md §5).
//!
//! States are any [`Vector`] (`[f64; N]`, the flight state); nothing is allocated inside
//! the stepping loop (the event buffers are allocated once per call).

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

/// Settings for one call of [`integrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub method: Method,
    /// Maximum number of accepted steps.
    pub max_steps: usize,
    /// Width of the final bracket around an event time; also the dead time after the
    /// start during which no event fires (see [`integrate`]).
    pub event_time_tol_s: f64,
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
/// * No event fires within `event_time_tol_s` after t0 (nor for g(t0) = 0), so restarting
///   at an event's time and state does not fire it again.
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
    validate(t0, x0, t_end, settings).map_err(IntegrationError::InvalidSettings)?;
    if t_end == t0 {
        return Ok(Outcome {
            t: t0,
            x: *x0,
            stop: Stop::EndTime,
            steps: 0,
        });
    }
    let mut scan = EventScan::new(events, t0, settings.event_time_tol_s);
    let run = Run {
        t0,
        x0,
        t_end,
        max_steps: settings.max_steps,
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
            dopri(sys, tol, max_step_s, run, &mut scan, on_step)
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

/// Start, end and step budget of one integration.
#[derive(Clone, Copy)]
struct Run<'x, X> {
    t0: f64,
    x0: &'x X,
    t_end: f64,
    max_steps: usize,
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

// ---------------------------------------------------------------------------
// Fixed-step methods
// ---------------------------------------------------------------------------

#[derive(Clone, Copy)]
enum Fixed {
    Rk4,
    Heun,
}

impl Fixed {
    /// One step of length `h` from (t, x), given k1 = f(t, x).
    fn step<X: Vector, S: System<X>>(self, sys: &S, t: f64, x: &X, k1: &X, h: f64) -> X {
        match self {
            Self::Rk4 => rk4_step(sys, t, x, k1, h),
            Self::Heun => heun_step(sys, t, x, k1, h),
        }
    }
}

// Kutta 1901, the classical 4th-order method; Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.1.
fn rk4_step<X: Vector, S: System<X>>(sys: &S, t: f64, x: &X, k1: &X, h: f64) -> X {
    let k2 = sys.rhs(t + 0.5 * h, &x.add_scaled_sum(0.5 * h, &[(1.0, k1)]));
    let k3 = sys.rhs(t + 0.5 * h, &x.add_scaled_sum(0.5 * h, &[(1.0, &k2)]));
    let k4 = sys.rhs(t + h, &x.add_scaled_sum(h, &[(1.0, &k3)]));
    x.add_scaled_sum(
        h,
        &[
            (1.0 / 6.0, k1),
            (1.0 / 3.0, &k2),
            (1.0 / 3.0, &k3),
            (1.0 / 6.0, &k4),
        ],
    )
}

// Heun 1900, explicit trapezoidal rule; Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.1.
fn heun_step<X: Vector, S: System<X>>(sys: &S, t: f64, x: &X, k1: &X, h: f64) -> X {
    let k2 = sys.rhs(t + h, &x.add_scaled_sum(h, &[(1.0, k1)]));
    x.add_scaled_sum(h, &[(0.5, k1), (0.5, &k2)])
}

/// Number of grid steps over `span`; a remainder below 1e-9*h is merged into the last step.
fn fixed_step_count(span: f64, h: f64) -> usize {
    let full = (span / h).floor();
    let n = if span - full * h < 1e-9 * h {
        full
    } else {
        full + 1.0
    };
    (n as usize).max(1)
}

fn fixed<X: Vector, S: System<X>>(
    sys: &S,
    scheme: Fixed,
    h: f64,
    run: Run<'_, X>,
    scan: &mut EventScan<'_, '_, X>,
    on_step: &mut dyn FnMut(&Step<X>),
) -> Result<Outcome<X>, IntegrationError<X>> {
    let n = fixed_step_count(run.t_end - run.t0, h);
    let (mut t, mut x) = (run.t0, *run.x0);
    let mut k1 = sys.rhs(t, &x);
    if !k1.all_finite() {
        return Err(IntegrationError::NonFinite { t, x });
    }
    for k in 0..n {
        if k == run.max_steps {
            return Err(IntegrationError::MaxSteps { t, x, steps: k });
        }
        let t1 = if k + 1 == n {
            run.t_end
        } else {
            run.t0 + (k + 1) as f64 * h
        };
        let non_finite = || IntegrationError::NonFinite { t, x };
        let x1 = scheme.step(sys, t, &x, &k1, t1 - t);
        let f1 = sys.rhs(t1, &x1);
        if !x1.all_finite() || !f1.all_finite() {
            return Err(non_finite());
        }
        let restep = |te: f64| scheme.step(sys, t, &x, &k1, te - t);
        if let Some((index, te)) = scan.scan(t, t1, &x1, restep).map_err(|_| non_finite())? {
            let xe = restep(te);
            let fe = sys.rhs(te, &xe);
            if !fe.all_finite() {
                return Err(non_finite());
            }
            let interp = Interp::Hermite { f0: k1, f1: fe };
            on_step(&Step {
                t0: t,
                x0: x,
                t1: te,
                x1: xe,
                interp,
            });
            let stop = Stop::Event { index };
            return Ok(Outcome {
                t: te,
                x: xe,
                stop,
                steps: k + 1,
            });
        }
        let interp = Interp::Hermite { f0: k1, f1 };
        on_step(&Step {
            t0: t,
            x0: x,
            t1,
            x1,
            interp,
        });
        (t, x, k1) = (t1, x1, f1);
    }
    Ok(Outcome {
        t,
        x,
        stop: Stop::EndTime,
        steps: n,
    })
}

// ---------------------------------------------------------------------------
// Dormand-Prince 5(4)
// ---------------------------------------------------------------------------

// Dormand & Prince 1980, coefficients from Hairer, Norsett & Wanner, Solving ODEs I, Table 5.2.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
// Error weights b - b_hat, from Hairer's DOPRI5 code.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension, Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.6, as in DOPRI5's CONTD5.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;
// Step control of Hairer's DOPRI5 (PI control, Hairer & Wanner, Solving ODEs II, Sec. IV.2).
const SAFE: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;

#[derive(Clone, Copy)]
struct Tol {
    rel: f64,
    abs: f64,
}

/// A trial step: stages k1..k7 (k7 = f(t + h, x1)), the new state and the scaled error norm.
struct Trial<X> {
    k: [X; 7],
    x1: X,
    err: f64,
}

fn dopri_trial<X: Vector, S: System<X>>(
    sys: &S,
    t: f64,
    x: &X,
    k1: &X,
    h: f64,
    tol: Tol,
) -> Trial<X> {
    let k2 = sys.rhs(t + C2 * h, &x.add_scaled_sum(h, &[(A21, k1)]));
    let k3 = sys.rhs(t + C3 * h, &x.add_scaled_sum(h, &[(A31, k1), (A32, &k2)]));
    let k4 = sys.rhs(
        t + C4 * h,
        &x.add_scaled_sum(h, &[(A41, k1), (A42, &k2), (A43, &k3)]),
    );
    let k5 = sys.rhs(
        t + C5 * h,
        &x.add_scaled_sum(h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
    );
    let x6 = x.add_scaled_sum(
        h,
        &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
    );
    let k6 = sys.rhs(t + h, &x6);
    let x1 = x.add_scaled_sum(
        h,
        &[(A71, k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)],
    );
    let k7 = sys.rhs(t + h, &x1);
    let e = X::zero().add_scaled_sum(
        h,
        &[
            (E1, k1),
            (E3, &k3),
            (E4, &k4),
            (E5, &k5),
            (E6, &k6),
            (E7, &k7),
        ],
    );
    let sum =
        e.scaled_sum_sq(|i| tol.abs + tol.rel * x.component(i).abs().max(x1.component(i).abs()));
    let err = (sum / X::DIM as f64).sqrt();
    Trial {
        k: [*k1, k2, k3, k4, k5, k6, k7],
        x1,
        err,
    }
}

/// Coefficients of the continuous extension of an accepted step.
fn dopri_dense<X: Vector>(x0: &X, tr: &Trial<X>, h: f64) -> [X; 5] {
    let k = &tr.k;
    let dx = tr.x1.sub(x0);
    let bspl = X::from_fn(|i| h * k[0].component(i) - dx.component(i));
    let r4 = X::from_fn(|i| dx.component(i) - h * k[6].component(i) - bspl.component(i));
    let r5 = X::zero().add_scaled_sum(
        h,
        &[
            (D1, &k[0]),
            (D3, &k[2]),
            (D4, &k[3]),
            (D5, &k[4]),
            (D6, &k[5]),
            (D7, &k[6]),
        ],
    );
    [*x0, dx, bspl, r4, r5]
}

/// Evaluates the continuous extension at fraction `theta` of the step.
fn dopri_dense_eval<X: Vector>(r: &[X; 5], theta: f64) -> X {
    let theta1 = 1.0 - theta;
    let c = |j: usize, i: usize| r[j].component(i);
    X::from_fn(|i| {
        c(0, i) + theta * (c(1, i) + theta1 * (c(2, i) + theta * (c(3, i) + theta1 * c(4, i))))
    })
}

// Starting step size, Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.4 (DOPRI5's HINIT), order 5.
fn initial_step<X: Vector, S: System<X>>(
    sys: &S,
    t: f64,
    x: &X,
    f0: &X,
    tol: Tol,
    h_max: f64,
) -> f64 {
    let sk = |i: usize| tol.abs + tol.rel * x.component(i).abs();
    let dnf = f0.scaled_sum_sq(sk);
    let dny = x.scaled_sum_sq(sk);
    let h0 = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    let h0 = h0.min(h_max);
    let f1 = sys.rhs(t + h0, &x.add_scaled_sum(h0, &[(1.0, f0)]));
    let der2 = f1.sub(f0).scaled_sum_sq(sk).sqrt() / h0;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    (100.0 * h0).min(h1).min(h_max)
}

fn dopri<X: Vector, S: System<X>>(
    sys: &S,
    tol: Tol,
    h_max: f64,
    run: Run<'_, X>,
    scan: &mut EventScan<'_, '_, X>,
    on_step: &mut dyn FnMut(&Step<X>),
) -> Result<Outcome<X>, IntegrationError<X>> {
    let (mut t, mut x) = (run.t0, *run.x0);
    let mut k1 = sys.rhs(t, &x);
    if !k1.all_finite() {
        return Err(IntegrationError::NonFinite { t, x });
    }
    let mut h = initial_step(sys, t, &x, &k1, tol, h_max.min(run.t_end - t));
    let (mut steps, mut fac_old, mut rejected) = (0, 1e-4_f64, false);
    loop {
        if steps == run.max_steps {
            return Err(IntegrationError::MaxSteps { t, x, steps });
        }
        if 0.1 * h <= t.abs() * f64::EPSILON {
            return Err(IntegrationError::StepSizeTooSmall { t, h, x });
        }
        // Hairer's rule: stretch by up to 1% to land on t_end rather than leave a sliver.
        let last = t + 1.01 * h >= run.t_end && run.t_end - t <= h_max;
        if last {
            h = run.t_end - t;
        }
        let trial = dopri_trial(sys, t, &x, &k1, h, tol);
        let non_finite = || IntegrationError::NonFinite { t, x };
        if !trial.x1.all_finite() || !trial.k[6].all_finite() || !trial.err.is_finite() {
            return Err(non_finite());
        }
        let fac11 = trial.err.powf(EXPO1);
        if trial.err > 1.0 {
            h /= (1.0 / FAC_MIN).min(fac11 / SAFE);
            rejected = true;
            continue;
        }
        let t1 = if last { run.t_end } else { t + h };
        let interp = Interp::Dopri {
            h,
            r: dopri_dense(&x, &trial, h),
        };
        let step = Step {
            t0: t,
            x0: x,
            t1,
            x1: trial.x1,
            interp,
        };
        steps += 1;
        if let Some((index, te)) = scan
            .scan(t, t1, &trial.x1, |s| step.state_at(s))
            .map_err(|_| non_finite())?
        {
            let xe = step.state_at(te);
            on_step(&Step {
                t1: te,
                x1: xe,
                ..step
            });
            return Ok(Outcome {
                t: te,
                x: xe,
                stop: Stop::Event { index },
                steps,
            });
        }
        on_step(&step);
        if last {
            return Ok(Outcome {
                t: t1,
                x: trial.x1,
                stop: Stop::EndTime,
                steps,
            });
        }
        let fac = (fac11 / fac_old.powf(BETA) / SAFE).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
        let h_new = (h / fac).min(h_max);
        h = if rejected { h_new.min(h) } else { h_new };
        (t, x, k1, fac_old, rejected) = (t1, trial.x1, trial.k[6], trial.err.max(1e-4), false);
    }
}

// ---------------------------------------------------------------------------
// Events
// ---------------------------------------------------------------------------

/// A non-finite event value, or a non-finite state met while locating an event.
struct NotFinite;

fn crosses(direction: Direction, g0: f64, g1: f64) -> bool {
    let rising = g0 < 0.0 && g1 >= 0.0;
    let falling = g0 > 0.0 && g1 <= 0.0;
    match direction {
        Direction::Rising => rising,
        Direction::Falling => falling,
        Direction::Either => rising || falling,
    }
}

fn eval_events<X: Vector>(
    events: &[Event<'_, X>],
    t: f64,
    x: &X,
    out: &mut [f64],
) -> Result<(), NotFinite> {
    for (o, ev) in out.iter_mut().zip(events) {
        *o = (ev.g)(t, x);
        if !o.is_finite() {
            return Err(NotFinite);
        }
    }
    Ok(())
}

/// Event values carried from step to step, and the dead time after the start.
struct EventScan<'e, 'a, X> {
    events: &'e [Event<'a, X>],
    tol: f64,
    dead_until: f64,
    g_left: Vec<f64>,
    g_right: Vec<f64>,
}

impl<'e, 'a, X: Vector> EventScan<'e, 'a, X> {
    fn new(events: &'e [Event<'a, X>], t0: f64, tol: f64) -> Self {
        let g = vec![0.0; events.len()];
        Self {
            events,
            tol,
            dead_until: t0 + tol,
            g_left: g.clone(),
            g_right: g,
        }
    }

    /// The earliest event (index, time) in the step [t0, t1] ending at x1; `state(t)` is
    /// the state inside the step.
    fn scan(
        &mut self,
        t0: f64,
        t1: f64,
        x1: &X,
        state: impl Fn(f64) -> X,
    ) -> Result<Option<(usize, f64)>, NotFinite> {
        if self.events.is_empty() {
            return Ok(None);
        }
        eval_events(self.events, t1, x1, &mut self.g_right)?;
        let tl = t0.max(self.dead_until);
        let found = if tl >= t1 {
            None
        } else {
            if tl > t0 {
                eval_events(self.events, tl, &state(tl), &mut self.g_left)?;
            }
            earliest_event(
                self.events,
                tl,
                &self.g_left,
                t1,
                &self.g_right,
                self.tol,
                &state,
            )?
        };
        std::mem::swap(&mut self.g_left, &mut self.g_right);
        Ok(found)
    }
}

/// Locates every event that fires between (tl, gl) and (t1, gr); returns the earliest.
fn earliest_event<X: Vector>(
    events: &[Event<'_, X>],
    tl: f64,
    gl: &[f64],
    t1: f64,
    gr: &[f64],
    tol: f64,
    state: &impl Fn(f64) -> X,
) -> Result<Option<(usize, f64)>, NotFinite> {
    let mut best: Option<(usize, f64)> = None;
    for (i, ev) in events.iter().enumerate() {
        if crosses(ev.direction, gl[i], gr[i]) {
            let root =
                brent(|t| (ev.g)(t, &state(t)), tl, t1, gl[i], gr[i], tol).ok_or(NotFinite)?;
            if best.is_none_or(|(_, tb)| root < tb) {
                best = Some((i, root));
            }
        }
    }
    Ok(best)
}

// Brent 1973, Algorithms for Minimization without Derivatives, Ch. 4 (procedure zero).
/// Root of `f` in [a, b] given f(a) = fa, f(b) = fb of opposite signs (or one zero); the
/// final bracket is narrower than `tol` (plus rounding). None if `f` turns non-finite.
fn brent(
    f: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    tol: f64,
) -> Option<f64> {
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    loop {
        if (fb > 0.0) == (fc > 0.0) && fb != 0.0 && fc != 0.0 {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol1 || fb == 0.0 {
            return Some(b);
        }
        if e.abs() < tol1 || fa.abs() <= fb.abs() {
            (d, e) = (m, m);
        } else {
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * m * s, 1.0 - s)
            } else {
                let (q, r) = (fa / fc, fb / fc);
                (
                    s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0)),
                    (q - 1.0) * (r - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < 3.0 * m * q - (tol1 * q).abs() && p < (0.5 * e * q).abs() {
                e = d;
                d = p / q;
            } else {
                (d, e) = (m, m);
            }
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol1 { d } else { tol1.copysign(m) };
        fb = f(b);
        if !fb.is_finite() {
            return None;
        }
    }
}
