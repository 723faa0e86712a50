//! Adaptive Dormand-Prince 5(4): Hairer's DOPRI5 coefficients, starting step and PI step
//! control, with the 4th-order continuous extension as each step's interpolant; or the same
//! steps replayed from a record, without error control.

use super::events::EventScan;
use super::{IntegrationError, Interp, Outcome, Run, Step, Steps, Stop, System, Vector};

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
pub(super) struct Tol {
    pub(super) rel: f64,
    pub(super) abs: f64,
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
pub(super) fn dopri_dense_eval<X: Vector>(r: &[X; 5], theta: f64) -> X {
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

/// Integrates with step control, or on `steps`' recorded sizes (see [`Steps`]).
/// Steps closer than this (relative to the time, at least 1 s) to a stop are not taken: the grid
/// point is dropped, which moves the flight by far less than its rounding.
const SLIVER: f64 = 1e-10;

/// A recorded grid of step ends, as offsets from its integration's start, placed at `t0`;
/// past its last point it goes on at its last spacing.
struct Grid<'a> {
    t0: f64,
    offsets: &'a [f64],
    spacing: f64,
}

impl<'a> Grid<'a> {
    fn new(t0: f64, offsets: &'a [f64]) -> Grid<'a> {
        let n = offsets.len();
        let spacing = match n {
            1 => offsets[0],
            _ => offsets[n - 1] - offsets[n - 2],
        };
        Grid {
            t0,
            offsets,
            spacing,
        }
    }

    /// Grid point `k` (past the recorded ones, `spacing` apart; [`NO_POINT`] is none).
    fn point(&self, k: usize) -> f64 {
        let n = self.offsets.len();
        match self.offsets.get(k) {
            Some(o) => self.t0 + o,
            None if k == NO_POINT => f64::INFINITY,
            None => self.t0 + self.offsets[n - 1] + (k + 1 - n) as f64 * self.spacing,
        }
    }

    /// The first grid point from index `k` on that lies after `bound`. Past the recorded points
    /// they are counted, not stepped through: [`NO_POINT`] if they do not advance or would take
    /// more than [`MAX_EXTENSION`] of them (a grid recorded on a sliver of a phase, 1e-30 s long,
    /// had the search step through 1e20 points).
    fn first_after(&self, k: usize, bound: f64) -> usize {
        let n = self.offsets.len();
        let mut k = k;
        while k < n && self.point(k) <= bound {
            k += 1;
        }
        if k < n || k == NO_POINT {
            return k;
        }
        if self.spacing.is_nan() || self.spacing <= 0.0 {
            return NO_POINT;
        }
        let last = self.t0 + self.offsets[n - 1];
        let m = ((bound - last) / self.spacing).floor() + 1.0;
        if m >= MAX_EXTENSION {
            return NO_POINT;
        }
        let from = k;
        let mut k = (n - 1 + m.max(1.0) as usize).max(from);
        while k > from && self.point(k - 1) > bound {
            k -= 1;
        }
        while self.point(k) <= bound {
            k += 1;
        }
        k
    }
}

/// The index of no grid point: past the last, at infinity.
const NO_POINT: usize = usize::MAX;

/// Most grid points counted past the recorded ones.
const MAX_EXTENSION: f64 = 1e12;

pub(super) fn dopri<X: Vector, S: System<X>>(
    sys: &S,
    tol: Tol,
    h_max: f64,
    run: Run<'_, X>,
    scan: &mut EventScan<'_, '_, X>,
    mut steps_log: Steps<'_>,
    on_step: &mut dyn FnMut(&Step<X>),
) -> Result<Outcome<X>, IntegrationError<X>> {
    let (mut t, mut x) = (run.t0, *run.x0);
    let mut k1 = sys.rhs(t, &x);
    if !k1.all_finite() {
        return Err(IntegrationError::NonFinite { t, x });
    }
    let replay = match steps_log {
        Steps::Replay(grid) if !grid.is_empty() => Some(Grid::new(run.t0, grid)),
        _ => None,
    };
    // The steps end on each break in (t0, t_end), and on t_end.
    let t_end = run.t_end;
    let mut breaks = run
        .breaks
        .iter()
        .copied()
        .filter(|&b| b > run.t0 && b < t_end);
    let mut stop = breaks.next().unwrap_or(t_end);
    let mut h = match replay {
        Some(_) => 0.0,
        None => match run.first_step {
            Some(h) if h > 0.0 => h.min(h_max),
            _ => initial_step(sys, t, &x, &k1, tol, h_max.min(stop - t)),
        },
    };
    let mut next_point = 0;
    let (mut steps, mut fac_old, mut rejected) = (0, 1e-4_f64, false);
    let mut error = 0.0_f64;
    loop {
        if steps == run.max_steps {
            return Err(IntegrationError::MaxSteps { t, x, steps });
        }
        // Whether the step lands on the stop, and the grid point it ends on otherwise.
        let mut point = None;
        let lands = match &replay {
            // A replay steps to the next grid point, or to a stop before it (the grid point is
            // then skipped if within a sliver of the stop).
            Some(grid) => {
                let sliver = SLIVER * t.abs().max(1.0);
                next_point = grid.first_after(next_point, t + sliver);
                let p = grid.point(next_point);
                let lands = stop <= p + sliver;
                h = if lands { stop - t } else { p - t };
                point = (!lands).then_some(p);
                lands
            }
            // Hairer's rule: stretch by up to 1% to land on a stop rather than leave a sliver.
            None => t + 1.01 * h >= stop && stop - t <= h_max,
        };
        if 0.1 * h <= t.abs() * f64::EPSILON {
            return Err(IntegrationError::StepSizeTooSmall { t, h, x });
        }
        // The size proposed for this step, before it is cut to a stop.
        let proposed = h;
        if lands {
            h = stop - t;
        }
        let trial = dopri_trial(sys, t, &x, &k1, h, tol);
        let non_finite = || IntegrationError::NonFinite { t, x };
        if !trial.x1.all_finite() || !trial.k[6].all_finite() || !trial.err.is_finite() {
            return Err(non_finite());
        }
        let fac11 = trial.err.powf(EXPO1);
        if trial.err > 1.0 && replay.is_none() {
            h /= (1.0 / FAC_MIN).min(fac11 / SAFE);
            rejected = true;
            continue;
        }
        error = error.max(trial.err);
        let t1 = match point {
            _ if lands => stop,
            Some(p) => p,
            None => t + h,
        };
        if let Steps::Record(grid) = &mut steps_log {
            grid.push(t1 - run.t0);
        }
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
                error,
                next_step: proposed,
            });
        }
        on_step(&step);
        if lands && stop == t_end {
            return Ok(Outcome {
                t: t1,
                x: trial.x1,
                stop: Stop::EndTime,
                steps,
                error,
                next_step: proposed,
            });
        }
        let fac = (fac11 / fac_old.powf(BETA) / SAFE).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
        let h_new = (h / fac).min(h_max);
        h = if rejected { h_new.min(h) } else { h_new };
        if lands {
            // Cut short to land on a break: the size proposed before the cut still stands.
            h = h.max(proposed);
            stop = breaks.next().unwrap_or(t_end);
        }
        (t, x, k1, fac_old, rejected) = (t1, trial.x1, trial.k[6], trial.err.max(1e-4), false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The search `first_after` replaces: one point at a time.
    fn stepping(grid: &Grid<'_>, mut k: usize, bound: f64) -> usize {
        while grid.point(k) <= bound {
            k += 1;
        }
        k
    }

    #[test]
    fn the_first_point_after_a_bound_is_the_one_a_stepping_search_finds() {
        let offsets = [0.5, 1.25, 2.0, 2.5];
        let grid = Grid::new(10.0, &offsets);
        for k in 0..6 {
            for i in 0..400 {
                let bound = 9.0 + 0.0137 * i as f64;
                assert_eq!(
                    grid.first_after(k, bound),
                    stepping(&grid, k, bound),
                    "{k} {bound}"
                );
            }
        }
    }

    #[test]
    fn points_past_a_sliver_of_a_grid_are_counted_not_stepped_through() {
        // One recorded step of 1e-30 s: the points after it are 1e-30 s apart, and 1e-10 s on
        // is 1e20 of them (the search stepped through them for ever).
        let offsets = [1e-30];
        let grid = Grid::new(0.0, &offsets);
        assert_eq!(grid.first_after(0, 1e-10), NO_POINT);
        assert_eq!(grid.point(NO_POINT), f64::INFINITY);
        // Equal last offsets do not advance at all.
        let flat = [1.0, 1.0];
        assert_eq!(Grid::new(0.0, &flat).first_after(0, 2.0), NO_POINT);
        // A few thousand points past the record are counted exactly.
        let grid = Grid::new(0.0, &[1.0, 2.0]);
        assert_eq!(grid.first_after(0, 5000.5), 5000);
        assert_eq!(grid.point(5000), 5001.0);
    }
}
