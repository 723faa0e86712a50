//! Two-body orbit relations in the flight plane (polar state r, Vr, Vv).

use std::f64::consts::PI;

/// Instantaneous (osculating) orbit of a planar state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elements {
    /// Semi-major axis (m); negative for a hyperbola, infinite for a parabola.
    pub a_m: f64,
    pub e: f64,
    /// True anomaly (rad) in (-pi, pi].
    pub true_anomaly_rad: f64,
    /// a(1+e); infinite for an open orbit.
    pub apoapsis_radius_m: f64,
    /// a(1-e), computed as p/(1+e) so it stays finite for open orbits.
    pub periapsis_radius_m: f64,
    /// Time to the next apoapsis passage (s); infinite for an open orbit.
    pub time_to_apoapsis_s: f64,
}

/// Elements from r, Vr (radial) and Vv (horizontal) speeds.
pub fn elements(mu: f64, r: f64, vr: f64, vv: f64) -> Elements {
    let s = shape(mu, r, vr, vv);
    let p = semi_latus_rectum(mu, r, vv);
    // e cos f = p/r - 1, e sin f = Vr sqrt(p/mu) (conic equation and its time derivative).
    let f = (vr * (p / mu).sqrt()).atan2(p / r - 1.0);
    let tta = if s.e < 1.0 {
        let n = (mu / s.a_m.powi(3)).sqrt();
        (PI - mean_anomaly(s.e, f)) / n
    } else {
        f64::INFINITY
    };
    Elements {
        a_m: s.a_m,
        e: s.e,
        true_anomaly_rad: f,
        apoapsis_radius_m: s.apoapsis_radius_m,
        periapsis_radius_m: s.periapsis_radius_m,
        time_to_apoapsis_s: tta,
    }
}

/// The size and shape of the osculating orbit, the fields of [`elements`] that need no anomaly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    pub a_m: f64,
    pub e: f64,
    pub apoapsis_radius_m: f64,
    pub periapsis_radius_m: f64,
}

/// The [`Shape`] of the orbit through planar state (r, Vr, Vv), as [`elements`] gives it.
pub fn shape(mu: f64, r: f64, vr: f64, vv: f64) -> Shape {
    let v2 = vr * vr + vv * vv;
    // Vis-viva: V^2 = 2 mu / r - mu / a (docs/physics.md §1).
    let a = 1.0 / (2.0 / r - v2 / mu);
    // e = (r/mu) sqrt((Vv^2 - mu/r)^2 + (Vr Vv)^2) (docs/physics.md §1).
    let e = (r / mu) * ((vv * vv - mu / r).powi(2) + (vr * vv).powi(2)).sqrt();
    let periapsis = semi_latus_rectum(mu, r, vv) / (1.0 + e);
    let apoapsis = if e < 1.0 {
        a * (1.0 + e)
    } else {
        f64::INFINITY
    };
    Shape {
        a_m: a,
        e,
        apoapsis_radius_m: apoapsis,
        periapsis_radius_m: periapsis,
    }
}

/// Period T = 2 pi sqrt(a^3 / mu) of an ellipse of semi-major axis `a_m` (Kepler's third law);
/// `None` for an open orbit (a <= 0 or infinite).
pub fn period(mu: f64, a_m: f64) -> Option<f64> {
    (a_m > 0.0 && a_m.is_finite()).then(|| 2.0 * PI * (a_m.powi(3) / mu).sqrt())
}

/// p = h^2 / mu with h = r Vv.
fn semi_latus_rectum(mu: f64, r: f64, vv: f64) -> f64 {
    let h = r * vv;
    h * h / mu
}

/// Mean anomaly in (-pi, pi] of an ellipse from its true anomaly (Kepler's equation).
pub fn mean_anomaly(e: f64, true_anomaly_rad: f64) -> f64 {
    // tan(E/2) = sqrt((1-e)/(1+e)) tan(f/2), written with atan2 to keep the quadrant.
    let (s, c) = (true_anomaly_rad / 2.0).sin_cos();
    let ecc_anomaly = 2.0 * ((1.0 - e).sqrt() * s).atan2((1.0 + e).sqrt() * c);
    ecc_anomaly - e * ecc_anomaly.sin()
}

/// Planar state (r, Vr, Vv) at true anomaly f of the orbit (a, e).
pub fn state_from_elements(mu: f64, a: f64, e: f64, true_anomaly_rad: f64) -> (f64, f64, f64) {
    let p = a * (1.0 - e * e);
    let (s, c) = true_anomaly_rad.sin_cos();
    let r = p / (1.0 + e * c);
    let k = (mu / p).sqrt();
    // Vr = sqrt(mu/p) e sin f, Vv = sqrt(mu/p) (1 + e cos f) (Vallado, eq. 2-87 in polar form).
    (r, k * e * s, k * (1.0 + e * c))
}

/// Impulsive Hohmann transfer between circular radii: (dV1, dV2) in m/s (Vallado, Algorithm 36).
pub fn hohmann_dv(mu: f64, r1: f64, r2: f64) -> (f64, f64) {
    let at = 0.5 * (r1 + r2);
    let v1 = (mu / r1).sqrt();
    let v2 = (mu / r2).sqrt();
    let vp = (mu * (2.0 / r1 - 1.0 / at)).sqrt();
    let va = (mu * (2.0 / r2 - 1.0 / at)).sqrt();
    (vp - v1, v2 - va)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MU: f64 = 3.986004418e14;

    #[test]
    fn the_geostationary_orbit_takes_one_sidereal_day() {
        // a = 42,164.17 km (the geostationary radius) against 86,164.09 s, the sidereal day
        // (IERS); a parabola or hyperbola has no period.
        let t = period(MU, 42_164.17e3).unwrap();
        assert!((t - 86_164.09).abs() < 0.05, "{t} s");
        assert_eq!(period(MU, -7.0e6), None);
        assert_eq!(period(MU, f64::INFINITY), None);
    }

    #[test]
    fn round_trip_through_elements() {
        for &(a, e, f) in &[(7.0e6, 0.1, 0.3), (2.0e7, 0.7, -2.0), (8.0e6, 0.0001, 3.0)] {
            let (r, vr, vv) = state_from_elements(MU, a, e, f);
            let el = elements(MU, r, vr, vv);
            assert!((el.a_m - a).abs() / a < 1e-12);
            assert!((el.e - e).abs() < 1e-12);
            assert!((el.true_anomaly_rad - f).abs() < 1e-9);
        }
    }

    #[test]
    fn time_to_apoapsis_is_half_period_at_periapsis() {
        let a = 1.0e7;
        let (r, vr, vv) = state_from_elements(MU, a, 0.3, 0.0);
        let el = elements(MU, r, vr, vv);
        let half_period = PI * (a.powi(3) / MU).sqrt();
        assert!((el.time_to_apoapsis_s - half_period).abs() < 1e-6);
    }
}
