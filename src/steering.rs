//! Steering laws: the thrust (pitch) angle above the local horizontal.

use crate::interp::{Hint, Interp, Table1};
use std::f64::consts::FRAC_PI_2;

/// What a steering law may look at.
#[derive(Debug, Clone, Copy)]
pub struct SteeringInput {
    /// Time since the law was engaged (s).
    pub elapsed_s: f64,
    /// Downrange angle (rad): the local horizontal has turned by it since launch.
    pub nu_rad: f64,
    /// Radial and horizontal inertial velocity.
    pub vr_m_s: f64,
    pub vv_m_s: f64,
    pub air_flight_path_angle_rad: f64,
    /// At rest relative to the air (on the pad): the air-relative direction is undefined.
    pub air_at_rest: bool,
    pub altitude_m: f64,
}

impl SteeringInput {
    fn flight_path_angle_rad(&self) -> f64 {
        self.vr_m_s.atan2(self.vv_m_s)
    }
}

/// Independent variable of a pitch table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableVariable {
    ElapsedTime,
    Altitude,
    Speed,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Steering {
    /// Thrust along the local vertical.
    Vertical,
    /// Pitch falls linearly from `from_rad` by `angle_rad` at `rate_rad_s`, then holds.
    PitchOver {
        from_rad: f64,
        angle_rad: f64,
        rate_rad_s: f64,
    },
    /// Zero angle of attack: thrust along the air-relative velocity (vertical at rest).
    GravityTurn,
    /// Pitch (rad) vs a variable.
    PitchTable {
        variable: TableVariable,
        table: Table1,
        interp: Interp,
    },
    /// Angle of attack (rad) vs elapsed time, added to the air-relative flight-path angle.
    AlphaTable { table: Table1, interp: Interp },
    /// tan(theta) = tan0 + rate t (linear-tangent law, Bryson & Ho sec. 2.7).
    LinearTangent { tan0: f64, rate_per_s: f64 },
    /// tan(theta) = (a + b t) / (c + d t) (bilinear-tangent law).
    BilinearTangent { a: f64, b: f64, c: f64, d: f64 },
    /// Fixed inertial direction, pitch measured from the launch point's horizontal.
    InertialFixed { pitch_rad: f64 },
    /// Along the inertial velocity.
    Prograde,
    /// Against the inertial velocity.
    Retrograde,
}

impl Steering {
    /// Pitch angle (rad) above the local horizontal; a table's search starts from `hint`'s
    /// interval.
    pub fn pitch(&self, s: &SteeringInput, hint: &Hint) -> f64 {
        match self {
            Steering::Vertical => FRAC_PI_2,
            Steering::PitchOver {
                from_rad,
                angle_rad,
                rate_rad_s,
            } => from_rad - (rate_rad_s * s.elapsed_s).min(*angle_rad),
            Steering::GravityTurn if s.air_at_rest => FRAC_PI_2,
            Steering::GravityTurn => s.air_flight_path_angle_rad,
            Steering::PitchTable {
                variable,
                table,
                interp,
            } => {
                let v = match variable {
                    TableVariable::ElapsedTime => s.elapsed_s,
                    TableVariable::Altitude => s.altitude_m,
                    TableVariable::Speed => (s.vr_m_s * s.vr_m_s + s.vv_m_s * s.vv_m_s).sqrt(),
                };
                table.interpolate(*interp, v, hint)
            }
            Steering::AlphaTable { table, interp } => {
                s.air_flight_path_angle_rad + table.interpolate(*interp, s.elapsed_s, hint)
            }
            Steering::LinearTangent { tan0, rate_per_s } => {
                (tan0 + rate_per_s * s.elapsed_s).atan()
            }
            Steering::BilinearTangent { a, b, c, d } => {
                (a + b * s.elapsed_s).atan2(c + d * s.elapsed_s)
            }
            Steering::InertialFixed { pitch_rad } => pitch_rad - s.nu_rad,
            Steering::Prograde => s.flight_path_angle_rad(),
            Steering::Retrograde => s.flight_path_angle_rad() + std::f64::consts::PI,
        }
    }
}

impl Steering {
    /// Its kinks ([`Steering::kinks_s`]) as times in (t0, t1), increasing, for a law started at
    /// `start_s`.
    pub fn kinks_between(&self, start_s: f64, t0: f64, t1: f64) -> Vec<f64> {
        let mut kinks: Vec<f64> = self
            .kinks_s()
            .into_iter()
            .map(|k| start_s + k)
            .filter(|&t| t > t0 && t < t1)
            .collect();
        kinks.sort_by(f64::total_cmp);
        kinks
    }

    /// Elapsed times (s) where the pitch has a kink in time: the knots of a time-indexed table
    /// (a polynomial's ends only) and the end of a pitch-over.
    pub fn kinks_s(&self) -> Vec<f64> {
        match self {
            Steering::PitchOver {
                angle_rad,
                rate_rad_s,
                ..
            } if *rate_rad_s > 0.0 => vec![angle_rad / rate_rad_s],
            Steering::PitchTable {
                variable: TableVariable::ElapsedTime,
                table,
                interp,
            }
            | Steering::AlphaTable { table, interp } => match interp {
                Interp::Polynomial => {
                    let x = table.x();
                    let mut ends = vec![x[0], x[x.len() - 1]];
                    ends.dedup();
                    ends
                }
                _ => table.x().to_vec(),
            },
            _ => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(t: f64) -> SteeringInput {
        SteeringInput {
            elapsed_s: t,
            nu_rad: 0.1,
            vr_m_s: 150.0,
            vv_m_s: 480.0,
            air_flight_path_angle_rad: 0.35,
            air_at_rest: false,
            altitude_m: 1e4,
        }
    }

    #[test]
    fn pitch_over_stops_at_its_angle() {
        let law = Steering::PitchOver {
            from_rad: FRAC_PI_2,
            angle_rad: 0.1,
            rate_rad_s: 0.02,
        };
        assert!((law.pitch(&input(2.0), &Hint::default()) - (FRAC_PI_2 - 0.04)).abs() < 1e-15);
        assert!((law.pitch(&input(9.0), &Hint::default()) - (FRAC_PI_2 - 0.1)).abs() < 1e-15);
    }

    #[test]
    fn a_gravity_turn_at_rest_points_up() {
        let rest = SteeringInput {
            air_at_rest: true,
            air_flight_path_angle_rad: 0.0,
            ..input(0.0)
        };
        assert_eq!(
            Steering::GravityTurn.pitch(&rest, &Hint::default()),
            FRAC_PI_2
        );
        assert_eq!(
            Steering::GravityTurn.pitch(&input(0.0), &Hint::default()),
            0.35
        );
    }

    #[test]
    fn inertial_fixed_turns_against_downrange() {
        let law = Steering::InertialFixed { pitch_rad: 0.5 };
        assert!((law.pitch(&input(0.0), &Hint::default()) - 0.4).abs() < 1e-15);
    }

    #[test]
    fn bilinear_reduces_to_linear_tangent() {
        let lt = Steering::LinearTangent {
            tan0: 2.0,
            rate_per_s: -0.01,
        };
        let blt = Steering::BilinearTangent {
            a: 2.0,
            b: -0.01,
            c: 1.0,
            d: 0.0,
        };
        for t in [0.0, 50.0, 150.0] {
            assert!(
                (lt.pitch(&input(t), &Hint::default()) - blt.pitch(&input(t), &Hint::default()))
                    .abs()
                    < 1e-14
            );
        }
    }

    #[test]
    fn a_polynomial_tables_kinks_are_its_ends() {
        let table = |x: &[f64]| Table1::new(x.to_vec(), vec![0.0; x.len()]).unwrap();
        let law = |x: &[f64], interp| Steering::PitchTable {
            variable: TableVariable::ElapsedTime,
            table: table(x),
            interp,
        };
        let x = [0.0, 10.0, 30.0, 60.0];
        assert_eq!(law(&x, Interp::Linear).kinks_s(), x.to_vec());
        assert_eq!(law(&x, Interp::Polynomial).kinks_s(), vec![0.0, 60.0]);
        assert_eq!(law(&[5.0], Interp::Polynomial).kinks_s(), vec![5.0]);
    }
}
