//! Named flight quantities: what events, constraints and outputs refer to.

use crate::dynamics::{Forces, Point, State};

macro_rules! quantities {
    ($($variant:ident => $name:literal),* $(,)?) => {
        /// A scalar quantity of a flight point, named as in the output files.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Quantity { $($variant),* }

        impl Quantity {
            pub const ALL: &'static [Quantity] = &[$(Quantity::$variant),*];

            pub fn name(self) -> &'static str {
                match self { $(Quantity::$variant => $name),* }
            }

            pub fn from_name(name: &str) -> Option<Quantity> {
                match name { $($name => Some(Quantity::$variant),)* _ => None }
            }
        }
    };
}

quantities! {
    Time => "time_s",
    Altitude => "altitude_m",
    Radius => "radius_m",
    DownrangeAngle => "downrange_angle_deg",
    Vr => "vr_m_s",
    Vv => "vv_m_s",
    Speed => "speed_m_s",
    AirSpeed => "air_speed_m_s",
    FlightPathAngle => "flight_path_angle_deg",
    AirFlightPathAngle => "air_flight_path_angle_deg",
    Pitch => "pitch_deg",
    Alpha => "alpha_deg",
    Mach => "mach",
    DynamicPressure => "q_pa",
    QAlpha => "q_alpha_pa_deg",
    Mass => "mass_kg",
    Thrust => "thrust_n",
    Drag => "drag_n",
    Lift => "lift_n",
    AxialAccel => "axial_accel_g",
    SemiMajorAxis => "a_m",
    Eccentricity => "e",
    ApogeeRadius => "apogee_radius_m",
    PerigeeRadius => "perigee_radius_m",
    ApogeeAltitude => "apogee_altitude_m",
    PerigeeAltitude => "perigee_altitude_m",
    TrueAnomaly => "true_anomaly_deg",
    TimeToApogee => "time_to_apogee_s",
}

impl Quantity {
    /// Value at a flight point. `surface_radius_m` converts radii to altitudes.
    pub fn value(self, p: &Point, surface_radius_m: f64) -> f64 {
        if let Some(v) = self.local_value(p.t, &p.x, &p.f) {
            return v;
        }
        match self {
            Quantity::SemiMajorAxis => p.shape().a_m,
            Quantity::Eccentricity => p.shape().e,
            Quantity::ApogeeRadius => p.shape().apoapsis_radius_m,
            Quantity::PerigeeRadius => p.shape().periapsis_radius_m,
            Quantity::ApogeeAltitude => p.shape().apoapsis_radius_m - surface_radius_m,
            Quantity::PerigeeAltitude => p.shape().periapsis_radius_m - surface_radius_m,
            Quantity::TrueAnomaly => p.orbit().true_anomaly_rad.to_degrees(),
            Quantity::TimeToApogee => p.orbit().time_to_apoapsis_s,
            _ => unreachable!("{} is a local quantity", self.name()),
        }
    }

    /// The range over which a quantity wraps, when it does: `time_to_apogee_s` jumps from 0 to
    /// a full period at apogee, `true_anomaly_deg` from 180 to -180. `None` for a quantity that
    /// never jumps (`downrange_angle_deg` is the integrated angle nu, never wrapped).
    pub fn wrap_range(self, p: &Point, mu: f64) -> Option<f64> {
        match self {
            // The point's elements, kept: its value needed them.
            Quantity::TimeToApogee => {
                Some(crate::orbit::period(mu, p.orbit().a_m).unwrap_or(f64::INFINITY))
            }
            Quantity::TrueAnomaly => Some(360.0),
            _ => None,
        }
    }

    /// The direction a wrapping quantity moves in on a Kepler orbit, the only direction it may
    /// be a crossing trigger in: time to apogee falls, true anomaly rises.
    pub fn natural_direction(self) -> Option<crate::integrators::Direction> {
        use crate::integrators::Direction;
        match self {
            Quantity::TimeToApogee => Some(Direction::Falling),
            Quantity::TrueAnomaly => Some(Direction::Rising),
            _ => None,
        }
    }

    /// Value from the time, state and forces alone; `None` for the orbit elements.
    pub fn local_value(self, t: f64, x: &State, f: &Forces) -> Option<f64> {
        Some(match self {
            Quantity::Time => t,
            Quantity::Altitude => f.altitude_m,
            Quantity::Radius => x.r_m,
            Quantity::DownrangeAngle => x.nu_rad.to_degrees(),
            Quantity::Vr => x.vr_m_s,
            Quantity::Vv => x.vv_m_s,
            Quantity::Speed => x.vr_m_s.hypot(x.vv_m_s),
            Quantity::AirSpeed => f.air_speed_m_s,
            Quantity::FlightPathAngle => x.vr_m_s.atan2(x.vv_m_s).to_degrees(),
            Quantity::AirFlightPathAngle => f.air_flight_path_angle_rad.to_degrees(),
            Quantity::Pitch => f.pitch_rad.to_degrees(),
            Quantity::Alpha => f.alpha_rad.to_degrees(),
            Quantity::Mach => f.mach,
            Quantity::DynamicPressure => f.q_pa,
            Quantity::QAlpha => f.q_pa * f.alpha_rad.to_degrees().abs(),
            Quantity::Mass => x.mass_kg,
            Quantity::Thrust => f.thrust_n,
            Quantity::Drag => f.drag_n,
            Quantity::Lift => f.lift_n,
            Quantity::AxialAccel => f.axial_accel_g(x.mass_kg),
            _ => return None,
        })
    }
}

/// `d` (a quantity minus its trigger value) brought into [-range/2, range/2) by whole wraps, so
/// that the quantity's own jump (at `range` away from itself) sits half a range away from the
/// trigger value. Unchanged, bit for bit, inside that interval; an infinite range changes nothing.
pub fn wrap_half(d: f64, range: f64) -> f64 {
    if !range.is_finite() {
        d
    } else if d >= 0.5 * range {
        d - range * ((d + 0.5 * range) / range).floor()
    } else if d < -0.5 * range {
        d + range * ((0.5 * range - d) / range).floor()
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_half_keeps_the_inner_interval_and_moves_whole_ranges() {
        assert_eq!(wrap_half(10.0, 100.0), 10.0);
        assert_eq!(wrap_half(-50.0, 100.0), -50.0);
        assert_eq!(wrap_half(50.0, 100.0), -50.0);
        assert_eq!(wrap_half(260.0, 100.0), -40.0);
        assert_eq!(wrap_half(-170.0, 100.0), 30.0);
        assert_eq!(wrap_half(1e9, f64::INFINITY), 1e9);
    }

    #[test]
    fn names_round_trip() {
        for &q in Quantity::ALL {
            assert_eq!(Quantity::from_name(q.name()), Some(q));
        }
        assert_eq!(Quantity::from_name("altitude_ft"), None);
    }
}
