//! Lookup tables: 1-D linear, log-linear and monotone cubic (PCHIP), 2-D bilinear.
//!
//! All lookups clamp to the end values outside the breakpoint range, use a
//! binary search (the `_near` ones first try the interval of a [`Hint`]) and allocate
//! nothing.

use std::cell::Cell;

/// Why a table could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableError {
    /// A breakpoint axis has no points.
    #[error("{what} is empty: a table needs at least one point")]
    Empty { what: &'static str },
    /// A column does not have the length its breakpoints imply.
    #[error("{what} has {found} values, expected {expected}")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A breakpoint or value is NaN or infinite.
    #[error("{what} must be finite (index {index}: {value:?})")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    /// Breakpoints repeat or go backwards.
    #[error("{what} breakpoints must be strictly increasing (index {index}: {value:?} after {previous:?})")]
    NotIncreasing {
        what: &'static str,
        index: usize,
        previous: f64,
        value: f64,
    },
}

/// How a [`Table1`] is read between its breakpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interp {
    Linear,
    /// PCHIP ([`Table1::monotone_cubic`]).
    MonotoneCubic,
    /// One polynomial through every breakpoint ([`Table1::polynomial`]).
    Polynomial,
}

/// 1-D table y(x) on strictly increasing breakpoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1 {
    x: Vec<f64>,
    y: Vec<f64>,
    /// PCHIP slopes dy/dx at the breakpoints.
    slopes: Vec<f64>,
}

impl Table1 {
    /// Builds a table from at least one point (one point is a constant).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self, TableError> {
        check_breakpoints("x", &x)?;
        check_values("y", &y, x.len())?;
        let slopes = pchip_slopes(&x, &y);
        Ok(Self { x, y, slopes })
    }

    /// Breakpoints.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// Values at the breakpoints.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Piecewise-linear interpolation, clamped outside the range.
    #[inline]
    pub fn linear(&self, x: f64) -> f64 {
        self.linear_near(x, &Hint::default())
    }

    /// [`Table1::linear`], the search starting from `hint`'s interval.
    #[inline]
    pub fn linear_near(&self, x: f64, hint: &Hint) -> f64 {
        let b = bracket(&self.x, x, hint);
        lerp(self.y[b.lo], self.y[b.hi], b.t)
    }

    /// Piecewise-exponential (linear in ln y) interpolation, clamped outside the range.
    ///
    /// Segments with a non-positive end value fall back to linear interpolation.
    pub fn log_linear(&self, x: f64) -> f64 {
        self.log_linear_near(x, &Hint::default())
    }

    /// [`Table1::log_linear`], the search starting from `hint`'s interval.
    pub fn log_linear_near(&self, x: f64, hint: &Hint) -> f64 {
        let b = bracket(&self.x, x, hint);
        let (y0, y1) = (self.y[b.lo], self.y[b.hi]);
        if y0 > 0.0 && y1 > 0.0 {
            // Geometric interpolation: ln y linear in x.
            y0 * (y1 / y0).powf(b.t)
        } else {
            lerp(y0, y1, b.t)
        }
    }

    /// The polynomial through every breakpoint (Lagrange form), clamped outside the range.
    pub fn polynomial(&self, x: f64) -> f64 {
        let (xs, ys) = (&self.x, &self.y);
        let last = xs.len() - 1;
        if x <= xs[0] {
            return ys[0];
        }
        if x >= xs[last] {
            return ys[last];
        }
        // sum_j y_j prod_{m != j} (x - x_m) / (x_j - x_m) (Lagrange's interpolation formula).
        (0..=last).fold(0.0, |sum, j| {
            let l = (0..=last)
                .filter(|&m| m != j)
                .fold(1.0, |l, m| l * (x - xs[m]) / (xs[j] - xs[m]));
            sum + l * ys[j]
        })
    }

    /// The table read with `method`, the search starting from `hint`'s interval.
    pub fn interpolate(&self, method: Interp, x: f64, hint: &Hint) -> f64 {
        match method {
            Interp::Linear => self.linear_near(x, hint),
            Interp::MonotoneCubic => self.monotone_cubic_near(x, hint),
            Interp::Polynomial => self.polynomial(x),
        }
    }

    /// Monotone piecewise-cubic (PCHIP) interpolation, clamped outside the range.
    ///
    /// Monotone data give a monotone interpolant without overshoot
    /// (Fritsch & Carlson 1980); linear data are reproduced exactly.
    pub fn monotone_cubic(&self, x: f64) -> f64 {
        self.monotone_cubic_near(x, &Hint::default())
    }

    /// [`Table1::monotone_cubic`], the search starting from `hint`'s interval.
    pub fn monotone_cubic_near(&self, x: f64, hint: &Hint) -> f64 {
        let b = bracket(&self.x, x, hint);
        if b.lo == b.hi {
            return self.y[b.lo];
        }
        hermite(
            b.t,
            self.x[b.hi] - self.x[b.lo],
            [self.y[b.lo], self.y[b.hi]],
            [self.slopes[b.lo], self.slopes[b.hi]],
        )
    }
}

/// 2-D table z(x, y) on a rectangular grid, bilinear, clamped.
///
/// Values are row-major: `z[i * ny + j] = z(x[i], y[j])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Table2 {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl Table2 {
    /// Builds a grid from at least one breakpoint per axis and `x.len() * y.len()` values.
    pub fn new(x: Vec<f64>, y: Vec<f64>, z: Vec<f64>) -> Result<Self, TableError> {
        check_breakpoints("x", &x)?;
        check_breakpoints("y", &y)?;
        let expected = x.len().saturating_mul(y.len());
        check_values("z", &z, expected)?;
        Ok(Self { x, y, z })
    }

    /// Bilinear interpolation, each axis clamped to its range.
    pub fn bilinear(&self, x: f64, y: f64) -> f64 {
        self.bilinear_near(x, y, &Default::default())
    }

    /// [`Table2::bilinear`], the searches starting from
    /// the intervals of `hints` (x, y).
    #[inline]
    pub fn bilinear_near(&self, x: f64, y: f64, hints: &[Hint; 2]) -> f64 {
        let bx = bracket(&self.x, x, &hints[0]);
        let by = bracket(&self.y, y, &hints[1]);
        let ny = self.y.len();
        let at = |i: usize, j: usize| self.z[i * ny + j];
        let lower = lerp(at(bx.lo, by.lo), at(bx.lo, by.hi), by.t);
        let upper = lerp(at(bx.hi, by.lo), at(bx.hi, by.hi), by.t);
        lerp(lower, upper, bx.t)
    }
}

/// Position of a query point among breakpoints: `x = x[lo] + t (x[hi] - x[lo])`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bracket {
    pub lo: usize,
    pub hi: usize,
    pub t: f64,
}

/// The interval a lookup last landed in, where the next one starts its search: lookups along
/// a trajectory mostly stay in it or move to the next. A hint never changes a result.
#[derive(Debug, Default)]
pub struct Hint(Cell<usize>);

impl Hint {
    pub(crate) fn get(&self) -> usize {
        self.0.get()
    }

    pub(crate) fn set(&self, k: usize) {
        self.0.set(k)
    }
}

/// Brackets `x` in non-empty, strictly increasing `xs`; clamps outside (then `lo == hi`).
/// Tries `hint`'s interval and the one after it before a binary search, and keeps the result.
///
/// A NaN query lands in the first segment with `t = NaN`, so NaN propagates.
#[inline(always)]
pub(crate) fn bracket(xs: &[f64], x: f64, hint: &Hint) -> Bracket {
    let last = xs.len().saturating_sub(1);
    if last == 0 || x <= xs[0] {
        return Bracket {
            lo: 0,
            hi: 0,
            t: 0.0,
        };
    }
    if x >= xs[last] {
        return Bracket {
            lo: last,
            hi: last,
            t: 0.0,
        };
    }
    // The lo with xs[lo] <= x < xs[lo + 1], one interval only.
    let inside = |k: usize| k < last && xs[k] <= x && x < xs[k + 1];
    let h = hint.get();
    let lo = if inside(h) {
        h
    } else if inside(h + 1) {
        h + 1
    } else {
        search(xs, x, last)
    };
    hint.set(lo);
    let t = (x - xs[lo]) / (xs[lo + 1] - xs[lo]);
    Bracket { lo, hi: lo + 1, t }
}

/// The binary search of [`bracket`], out of line.
#[cold]
#[inline(never)]
fn search(xs: &[f64], x: f64, last: usize) -> usize {
    xs.partition_point(|&b| b <= x).clamp(1, last) - 1
}

/// Linear blend of `a` and `b` at fraction `t`.
#[inline]
fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + t * (b - a)
}

/// Cubic Hermite on one interval of width `h` at fraction `t`, from end values and slopes.
#[inline]
pub(crate) fn hermite(t: f64, h: f64, y: [f64; 2], dydx: [f64; 2]) -> f64 {
    // Cubic Hermite basis functions (de Boor, A Practical Guide to Splines, ch. IV).
    let t2 = t * t;
    let t3 = t2 * t;
    (2.0 * t3 - 3.0 * t2 + 1.0) * y[0]
        + (t3 - 2.0 * t2 + t) * h * dydx[0]
        + (3.0 * t2 - 2.0 * t3) * y[1]
        + (t3 - t2) * h * dydx[1]
}

/// Shape-preserving PCHIP slopes at the breakpoints (`xs`, `ys` of equal length).
pub(crate) fn pchip_slopes(xs: &[f64], ys: &[f64]) -> Vec<f64> {
    let n = xs.len().min(ys.len());
    if n < 2 {
        return vec![0.0; n];
    }
    let h: Vec<f64> = xs.windows(2).map(|w| w[1] - w[0]).collect();
    let delta: Vec<f64> = ys
        .windows(2)
        .zip(&h)
        .map(|(w, hk)| (w[1] - w[0]) / hk)
        .collect();
    if n == 2 {
        return vec![delta[0]; 2];
    }
    let mut d = Vec::with_capacity(n);
    d.push(pchip_end_slope(h[0], h[1], delta[0], delta[1]));
    for k in 1..n - 1 {
        d.push(pchip_interior_slope(h[k - 1], h[k], delta[k - 1], delta[k]));
    }
    d.push(pchip_end_slope(
        h[n - 2],
        h[n - 3],
        delta[n - 2],
        delta[n - 3],
    ));
    d
}

/// Interior slope: zero at extrema, else a weighted harmonic mean of the secants.
fn pchip_interior_slope(h0: f64, h1: f64, delta0: f64, delta1: f64) -> f64 {
    // Fritsch & Carlson (1980) monotonicity; weights of Fritsch & Butland (1984), as in Moler's pchip.
    if delta0 * delta1 <= 0.0 {
        return 0.0;
    }
    let w0 = 2.0 * h1 + h0;
    let w1 = h1 + 2.0 * h0;
    (w0 + w1) / (w0 / delta0 + w1 / delta1)
}

/// End slope: one-sided three-point estimate limited to keep the end interval monotone.
fn pchip_end_slope(h0: f64, h1: f64, delta0: f64, delta1: f64) -> f64 {
    // Non-centred three-point formula with shape limits (Moler, Numerical Computing with MATLAB, sec. 3.4).
    let d = ((2.0 * h0 + h1) * delta0 - h0 * delta1) / (h0 + h1);
    if d * delta0 <= 0.0 {
        0.0
    } else if delta0 * delta1 <= 0.0 && d.abs() > (3.0 * delta0).abs() {
        3.0 * delta0
    } else {
        d
    }
}

/// Checks that breakpoints are non-empty, finite and strictly increasing.
pub fn check_breakpoints(what: &'static str, xs: &[f64]) -> Result<(), TableError> {
    if xs.is_empty() {
        return Err(TableError::Empty { what });
    }
    check_finite(what, xs)?;
    match xs.windows(2).position(|w| w[1] <= w[0]) {
        Some(k) => Err(TableError::NotIncreasing {
            what,
            index: k + 1,
            previous: xs[k],
            value: xs[k + 1],
        }),
        None => Ok(()),
    }
}

/// Checks that a value column has the expected length and is finite.
fn check_values(what: &'static str, ys: &[f64], expected: usize) -> Result<(), TableError> {
    if ys.len() != expected {
        return Err(TableError::LengthMismatch {
            what,
            expected,
            found: ys.len(),
        });
    }
    check_finite(what, ys)
}

/// Checks that every entry is finite.
fn check_finite(what: &'static str, vs: &[f64]) -> Result<(), TableError> {
    match vs.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(TableError::NonFinite {
            what,
            index,
            value: vs[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn table(x: &[f64], y: &[f64]) -> Table1 {
        Table1::new(x.to_vec(), y.to_vec()).expect("valid test table")
    }

    #[test]
    fn reproduces_knots() {
        let t = table(&[0.0, 1.0, 3.0, 4.0], &[2.0, -1.0, 5.0, 5.5]);
        for (&x, &y) in t.x().iter().zip(t.y()) {
            assert_eq!(t.linear(x), y);
            assert_eq!(t.monotone_cubic(x), y);
            assert_eq!(t.polynomial(x), y);
        }
    }

    #[test]
    fn the_polynomial_through_n_knots_is_any_polynomial_of_degree_n_minus_1() {
        // p(x) = 2 - x + 0.5 x^2 - 0.25 x^3 through 4 unequally spaced knots is p itself.
        let p = |x: f64| 2.0 - x + 0.5 * x * x - 0.25 * x * x * x;
        let knots = [0.0, 0.7, 2.0, 3.0];
        let t = table(&knots, &knots.map(p));
        for x in [0.1, 0.35, 1.0, 1.9, 2.5, 2.99] {
            assert_relative_eq!(t.polynomial(x), p(x), max_relative = 1e-14);
        }
        // Two knots: the line; one knot: the constant.
        let line = table(&[1.0, 3.0], &[2.0, 6.0]);
        assert_relative_eq!(line.polynomial(2.5), 5.0, max_relative = 1e-15);
        assert_eq!(table(&[1.0], &[4.0]).polynomial(7.0), 4.0);
    }

    #[test]
    fn linear_between_knots() {
        let t = table(&[0.0, 2.0, 3.0], &[0.0, 4.0, 1.0]);
        assert_relative_eq!(t.linear(0.5), 1.0);
        assert_relative_eq!(t.linear(2.5), 2.5);
    }

    #[test]
    fn clamps_outside() {
        let t = table(&[0.0, 2.0, 3.0], &[1.0, 4.0, -1.0]);
        for f in [
            Table1::linear,
            Table1::monotone_cubic,
            Table1::log_linear,
            Table1::polynomial,
        ] {
            assert_eq!(f(&t, -10.0), 1.0);
            assert_eq!(f(&t, 1e9), -1.0);
            assert_eq!(f(&t, f64::NEG_INFINITY), 1.0);
            assert_eq!(f(&t, f64::INFINITY), -1.0);
        }
    }

    #[test]
    fn nan_query_gives_nan() {
        let t = table(&[0.0, 2.0, 3.0], &[1.0, 4.0, 2.0]);
        assert!(t.linear(f64::NAN).is_nan());
        assert!(t.monotone_cubic(f64::NAN).is_nan());
        assert!(t.log_linear(f64::NAN).is_nan());
    }

    #[test]
    fn single_point_is_constant() {
        let t = table(&[5.0], &[7.0]);
        for x in [-1.0, 5.0, 9.0] {
            assert_eq!(t.linear(x), 7.0);
            assert_eq!(t.monotone_cubic(x), 7.0);
            assert_eq!(t.log_linear(x), 7.0);
        }
    }

    #[test]
    fn two_points_cubic_is_linear() {
        let t = table(&[1.0, 3.0], &[2.0, 6.0]);
        assert_relative_eq!(t.monotone_cubic(2.5), 5.0, max_relative = 1e-14);
    }

    #[test]
    fn pchip_exact_on_linear_data() {
        let x = [0.0, 0.5, 2.0, 2.1, 5.0, 9.0];
        let y: Vec<f64> = x.iter().map(|v| 3.0 * v - 1.0).collect();
        let t = table(&x, &y);
        for k in 0..=900 {
            let xq = f64::from(k) * 0.01;
            assert_relative_eq!(
                t.monotone_cubic(xq),
                3.0 * xq - 1.0,
                epsilon = 1e-12,
                max_relative = 1e-12
            );
        }
    }

    #[test]
    fn pchip_no_overshoot_on_step() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let t = table(&x, &y);
        let mut previous = f64::NEG_INFINITY;
        for k in 0..=500 {
            let v = t.monotone_cubic(f64::from(k) * 0.01);
            assert!((0.0..=1.0).contains(&v), "overshoot {v}");
            assert!(v >= previous, "not monotone at {k}");
            previous = v;
        }
        // Flat neighbours stay flat.
        assert_eq!(t.monotone_cubic(1.5), 0.0);
        assert_eq!(t.monotone_cubic(3.5), 1.0);
    }

    #[test]
    fn pchip_monotone_on_uneven_steep_data() {
        let x = [0.0, 0.1, 0.2, 5.0, 5.1, 10.0];
        let y = [10.0, 9.9, 2.0, 1.9, 0.0, -0.1];
        let t = table(&x, &y);
        let mut previous = f64::INFINITY;
        for k in 0..=1000 {
            let v = t.monotone_cubic(f64::from(k) * 0.01);
            assert!(v <= previous + 1e-12, "increase at {k}");
            assert!((-0.1..=10.0).contains(&v));
            previous = v;
        }
    }

    #[test]
    fn log_linear_is_geometric() {
        let t = table(&[0.0, 10.0], &[100.0, 1.0]);
        assert_relative_eq!(t.log_linear(5.0), 10.0, max_relative = 1e-14);
        assert_relative_eq!(t.log_linear(2.5), 10f64.powf(1.5), max_relative = 1e-14);
    }

    #[test]
    fn log_linear_falls_back_to_linear_at_zero() {
        let t = table(&[0.0, 10.0, 20.0], &[4.0, 0.0, 0.0]);
        assert_relative_eq!(t.log_linear(5.0), 2.0);
        assert_eq!(t.log_linear(15.0), 0.0);
    }

    #[test]
    fn bilinear_grid() {
        // z = 1 + 2x + 3y + xy is reproduced exactly by bilinear interpolation.
        let f = |x: f64, y: f64| 1.0 + 2.0 * x + 3.0 * y + x * y;
        let xs = vec![0.0, 1.0, 4.0];
        let ys = vec![-1.0, 2.0];
        let z: Vec<f64> = xs
            .iter()
            .flat_map(|&x| ys.iter().map(move |&y| f(x, y)))
            .collect();
        let t = Table2::new(xs, ys, z).expect("valid grid");
        assert_eq!(t.bilinear(1.0, 2.0), f(1.0, 2.0));
        assert_relative_eq!(t.bilinear(2.5, 0.5), f(2.5, 0.5), max_relative = 1e-14);
        // Clamped on each axis independently.
        assert_relative_eq!(t.bilinear(-3.0, 0.5), f(0.0, 0.5), max_relative = 1e-14);
        assert_relative_eq!(t.bilinear(9.0, 7.0), f(4.0, 2.0), max_relative = 1e-14);
        assert!(t.bilinear(f64::NAN, 0.0).is_nan());
    }

    #[test]
    fn bilinear_single_row() {
        let t = Table2::new(vec![0.0, 1.0], vec![3.0], vec![1.0, 3.0]).expect("valid grid");
        assert_relative_eq!(t.bilinear(0.25, -100.0), 1.5);
    }

    #[test]
    fn table1_errors() {
        assert_eq!(
            Table1::new(vec![], vec![]),
            Err(TableError::Empty { what: "x" })
        );
        assert_eq!(
            Table1::new(vec![0.0, 1.0], vec![1.0]),
            Err(TableError::LengthMismatch {
                what: "y",
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            Table1::new(vec![0.0, f64::INFINITY], vec![1.0, 2.0]),
            Err(TableError::NonFinite {
                what: "x",
                index: 1,
                value: f64::INFINITY
            })
        );
        assert!(matches!(
            Table1::new(vec![0.0, 1.0], vec![f64::NAN, 2.0]),
            Err(TableError::NonFinite {
                what: "y",
                index: 0,
                ..
            })
        ));
        let err = Table1::new(vec![0.0, 1.0, 2.0, 2.0], vec![0.0; 4]).unwrap_err();
        assert_eq!(
            err,
            TableError::NotIncreasing {
                what: "x",
                index: 3,
                previous: 2.0,
                value: 2.0
            }
        );
        assert_eq!(
            err.to_string(),
            "x breakpoints must be strictly increasing (index 3: 2.0 after 2.0)"
        );
        assert!(matches!(
            Table1::new(vec![1.0, 0.0], vec![0.0; 2]),
            Err(TableError::NotIncreasing { index: 1, .. })
        ));
    }

    #[test]
    fn table2_errors() {
        assert_eq!(
            Table2::new(vec![0.0], vec![], vec![]),
            Err(TableError::Empty { what: "y" })
        );
        assert_eq!(
            Table2::new(vec![0.0, 1.0], vec![0.0, 1.0], vec![0.0; 3]),
            Err(TableError::LengthMismatch {
                what: "z",
                expected: 4,
                found: 3
            })
        );
        assert!(matches!(
            Table2::new(vec![0.0, 0.0], vec![0.0], vec![0.0; 2]),
            Err(TableError::NotIncreasing { what: "x", .. })
        ));
        assert!(matches!(
            Table2::new(vec![0.0], vec![0.0], vec![f64::NAN]),
            Err(TableError::NonFinite { what: "z", .. })
        ));
        assert_eq!(
            TableError::Empty { what: "x" }.to_string(),
            "x is empty: a table needs at least one point"
        );
    }

    #[test]
    fn bracket_positions() {
        let xs = [0.0, 1.0, 3.0];
        assert_eq!(
            bracket(&xs, 1.0, &Hint::default()),
            Bracket {
                lo: 1,
                hi: 2,
                t: 0.0
            }
        );
        assert_eq!(
            bracket(&xs, 2.0, &Hint::default()),
            Bracket {
                lo: 1,
                hi: 2,
                t: 0.5
            }
        );
        assert_eq!(bracket(&xs, 3.0, &Hint::default()).lo, 2);
    }
}
