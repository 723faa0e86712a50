//! Events: sign changes of the event functions across each step, located by Brent's method
//! on the state inside the step; the earliest in a step wins.

use super::{Direction, Event, Vector};

/// A non-finite event value, or a non-finite state met while locating an event.
pub(super) struct NotFinite;

fn crosses(direction: Direction, from_zero: bool, g0: f64, g1: f64) -> bool {
    let rising = (g0 < 0.0 && g1 >= 0.0) || (from_zero && g0 == 0.0 && g1 > 0.0);
    let falling = (g0 > 0.0 && g1 <= 0.0) || (from_zero && g0 == 0.0 && g1 < 0.0);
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
pub(super) struct EventScan<'e, 'a, X> {
    events: &'e [Event<'a, X>],
    tol: f64,
    dead_until: f64,
    g_left: Vec<f64>,
    g_right: Vec<f64>,
}

impl<'e, 'a, X: Vector> EventScan<'e, 'a, X> {
    pub(super) fn new(events: &'e [Event<'a, X>], t0: f64, tol: f64) -> Self {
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
    pub(super) fn scan(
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
        if crosses(ev.direction, ev.from_zero, gl[i], gr[i]) {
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
