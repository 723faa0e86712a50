//! Fixed-step engine: classical RK4 and Heun's trapezoidal predictor-corrector on the grid
//! t0 + k*h; an event's state is a re-taken method step from the step start.

use super::events::EventScan;
use super::{IntegrationError, Interp, Outcome, Run, Step, Stop, System, Vector};

#[derive(Clone, Copy)]
pub(super) enum Fixed {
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

pub(super) fn fixed<X: Vector, S: System<X>>(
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
                error: 0.0,
                next_step: 0.0,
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
        error: 0.0,
        next_step: 0.0,
    })
}
