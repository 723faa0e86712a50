//! 2-D / 3-DOF point-mass equations of motion (docs/physics.md §1, plane geometry §2).
//!
//! [`State`]: radial and horizontal inertial velocity, radius, downrange angle, mass.

use crate::atmosphere::{AirState, Atmosphere};
use crate::earth::{Earth, G0};
use crate::integrators::{System, Vector};
use crate::interp::Table1;
use crate::orbit;
use crate::steering::{Steering, SteeringInput};
use crate::vehicle::{Aero, Engine};

/// The flight state `X = [Vr, Vv, r, nu, m]` of the equations of motion (docs/physics.md §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Radial inertial velocity Vr.
    pub vr_m_s: f64,
    /// In-plane horizontal inertial velocity Vv.
    pub vv_m_s: f64,
    /// Radius from the earth's centre.
    pub r_m: f64,
    /// Downrange (central) angle from the launch point.
    pub nu_rad: f64,
    pub mass_kg: f64,
}

/// Components in the order [Vr, Vv, r, nu, m].
impl Vector for State {
    const DIM: usize = 5;
    fn component(&self, i: usize) -> f64 {
        match i {
            0 => self.vr_m_s,
            1 => self.vv_m_s,
            2 => self.r_m,
            3 => self.nu_rad,
            4 => self.mass_kg,
            _ => panic!("State has 5 components, asked for component {i}"),
        }
    }
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        State {
            vr_m_s: f(0),
            vv_m_s: f(1),
            r_m: f(2),
            nu_rad: f(3),
            mass_kg: f(4),
        }
    }
}

/// The flight plane: launch latitude `lat0` and inertial azimuth `az0` (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub lat0: f64,
    pub az0: f64,
}

/// Where along the plane the vehicle is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Geocentric latitude (rad).
    pub lat: f64,
    pub sin_az: f64,
    pub cos_az: f64,
}

impl Plane {
    /// cos i = cos(lat0) sin(az0) (docs/physics.md §2).
    pub fn cos_inclination(&self) -> f64 {
        self.lat0.cos() * self.az0.sin()
    }

    /// Sub-vehicle latitude and local azimuth of the plane after a downrange angle nu (docs/physics.md §2).
    pub fn geometry(&self, nu: f64) -> Geometry {
        let (sl0, cl0) = self.lat0.sin_cos();
        let (sa0, ca0) = self.az0.sin_cos();
        let (sn, cn) = nu.sin_cos();
        let sin_lat = (sl0 * cn + cl0 * ca0 * sn).clamp(-1.0, 1.0);
        let lat = sin_lat.asin();
        let cl = lat.cos();
        if cl < 1e-12 {
            return Geometry {
                lat,
                sin_az: sa0,
                cos_az: ca0,
            };
        }
        // sin Az = cos i / cos lat; cos Az = t . north / cos lat with t the in-plane horizontal.
        Geometry {
            lat,
            sin_az: cl0 * sa0 / cl,
            cos_az: (cn * ca0 * cl0 - sn * sl0) / cl,
        }
    }
}

/// Wind speed and the azimuth it blows from, vs geometric altitude.
#[derive(Debug, Clone, PartialEq)]
pub struct Wind {
    pub speed_m_s: Table1,
    pub from_azimuth_rad: Table1,
}

impl Wind {
    /// North and east components: (-W cos psi, -W sin psi) for a wind from azimuth psi (docs/physics.md §2).
    pub fn north_east(&self, altitude_m: f64) -> (f64, f64) {
        let w = self.speed_m_s.linear(altitude_m);
        let (s, c) = self.from_azimuth_rad.linear(altitude_m).sin_cos();
        (-w * c, -w * s)
    }
}

/// Everything outside the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    pub earth: Earth,
    pub atmosphere: Atmosphere,
    pub wind: Option<Wind>,
    pub plane: Plane,
}

impl Environment {
    pub fn geometry(&self, nu: f64) -> Geometry {
        if self.earth.is_flat() {
            let (sin_az, cos_az) = self.plane.az0.sin_cos();
            return Geometry {
                lat: self.plane.lat0,
                sin_az,
                cos_az,
            };
        }
        self.plane.geometry(nu)
    }

    pub fn altitude(&self, r: f64, lat: f64) -> f64 {
        r - self.earth.surface_radius(lat)
    }

    /// Air-relative velocity: (radial, in-plane horizontal, out-of-plane), docs/physics.md §2.
    pub fn air_velocity(&self, x: &State, geo: &Geometry, altitude_m: f64) -> (f64, f64, f64) {
        let w = self.earth.rotation_rad_s * x.r_m;
        // Atmosphere: in-plane omega r cos i, out-of-plane -omega r cos(lat) cos(Az).
        let atm_in = w * self.plane.cos_inclination();
        let atm_out = -w * geo.lat.cos() * geo.cos_az;
        let (wind_in, wind_out) = match &self.wind {
            None => (0.0, 0.0),
            Some(wind) => {
                let (wn, we) = wind.north_east(altitude_m);
                // In-plane along (cos Az, sin Az) in (N, E); out of plane along (sin Az, -cos Az).
                (
                    wn * geo.cos_az + we * geo.sin_az,
                    wn * geo.sin_az - we * geo.cos_az,
                )
            }
        };
        (x.vr_m_s, x.vv_m_s - atm_in - wind_in, -atm_out - wind_out)
    }
}

/// An engine burning during a segment, with its burn-time bookkeeping.
#[derive(Debug, Clone, Copy)]
pub struct Burning<'a> {
    pub engine: &'a Engine,
    pub throttle: f64,
    /// Segment time at which this bookkeeping starts.
    pub t_start: f64,
    /// Burn time accumulated before `t_start`.
    pub burn_time_before_s: f64,
}

impl Burning<'_> {
    pub fn burn_time(&self, t: f64) -> f64 {
        self.burn_time_before_s + (t - self.t_start).max(0.0)
    }
}

/// The right-hand side for one segment: fixed engines, steering and aerodynamics.
pub struct Segment<'a> {
    pub env: &'a Environment,
    pub aero: Option<&'a Aero>,
    pub engines: Vec<Burning<'a>>,
    pub steering: &'a Steering,
    /// Time the steering law was engaged.
    pub steering_start_s: f64,
}

/// Forces and kinematics at one instant (everything the EOM needs).
#[derive(Debug, Clone, Copy)]
pub struct Forces {
    pub geometry: Geometry,
    pub altitude_m: f64,
    pub air: AirState,
    pub air_speed_m_s: f64,
    pub air_flight_path_angle_rad: f64,
    pub flight_path_angle_rad: f64,
    pub pitch_rad: f64,
    pub alpha_rad: f64,
    pub q_pa: f64,
    pub mach: f64,
    pub thrust_n: f64,
    pub mass_flow_kg_s: f64,
    pub drag_n: f64,
    pub lift_n: f64,
    pub gravity: (f64, f64),
}

/// All derived quantities of a flight point (outputs, events, constraints).
#[derive(Debug, Clone, Copy)]
pub struct Point {
    pub t: f64,
    pub x: State,
    pub f: Forces,
    pub orbit: orbit::Elements,
    pub axial_accel_g: f64,
}

impl Segment<'_> {
    pub fn forces(&self, t: f64, x: &State) -> Forces {
        let env = self.env;
        let geometry = env.geometry(x.nu_rad);
        let altitude_m = env.altitude(x.r_m, geometry.lat);
        let air = env.atmosphere.at(altitude_m);
        let (ar, ah, ao) = env.air_velocity(x, &geometry, altitude_m);
        let air_speed = (ar * ar + ah * ah + ao * ao).sqrt();
        let flight_path_angle_rad = x.vr_m_s.atan2(x.vv_m_s);
        // In-plane direction of the air-relative velocity; at rest relative to the air use the inertial one.
        let air_fpa = if ar * ar + ah * ah > 1e-18 {
            ar.atan2(ah)
        } else {
            flight_path_angle_rad
        };
        let pitch_rad = self.steering.pitch(&SteeringInput {
            elapsed_s: t - self.steering_start_s,
            nu_rad: x.nu_rad,
            flight_path_angle_rad,
            air_flight_path_angle_rad: air_fpa,
            altitude_m,
            speed_m_s: (x.vr_m_s * x.vr_m_s + x.vv_m_s * x.vv_m_s).sqrt(),
        });
        let alpha_rad = wrap_angle(pitch_rad - air_fpa);
        let q_pa = 0.5 * air.density_kg_m3 * air_speed * air_speed;
        let mach = if air.speed_of_sound_m_s > 0.0 {
            air_speed / air.speed_of_sound_m_s
        } else {
            0.0
        };
        let (drag_n, lift_n) = match self.aero {
            Some(aero) if q_pa > 0.0 => aero.forces(q_pa, mach, alpha_rad, x.mass_kg),
            _ => (0.0, 0.0),
        };
        let (mut thrust_n, mut mass_flow_kg_s) = (0.0, 0.0);
        for b in &self.engines {
            let tb = b.burn_time(t);
            thrust_n += b.engine.thrust(tb, b.throttle, air.pressure_pa);
            mass_flow_kg_s += b.engine.mass_flow(tb) * b.throttle;
        }
        Forces {
            geometry,
            altitude_m,
            air,
            air_speed_m_s: air_speed,
            air_flight_path_angle_rad: air_fpa,
            flight_path_angle_rad,
            pitch_rad,
            alpha_rad,
            q_pa,
            mach,
            thrust_n,
            mass_flow_kg_s,
            drag_n,
            lift_n,
            gravity: env.earth.gravity(x.r_m, geometry.lat),
        }
    }

    /// Every derived quantity at (t, x).
    pub fn point(&self, t: f64, x: &State) -> Point {
        let f = self.forces(t, x);
        let orbit = orbit::elements(self.env.earth.mu_m3_s2, x.r_m, x.vr_m_s, x.vv_m_s);
        // Body-axis specific force: thrust minus the axial part of drag and lift.
        let axial = f.thrust_n - f.drag_n * f.alpha_rad.cos() + f.lift_n * f.alpha_rad.sin();
        Point {
            t,
            x: *x,
            f,
            orbit,
            axial_accel_g: axial / (x.mass_kg * G0),
        }
    }
}

/// Angle in (-pi, pi].
fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

impl System<State> for Segment<'_> {
    fn rhs(&self, t: f64, x: &State) -> State {
        let f = self.forces(t, x);
        let (l, d, th, m) = (f.lift_n, f.drag_n, f.thrust_n, x.mass_kg);
        let (sg, cg) = f.air_flight_path_angle_rad.sin_cos();
        let (st, ct) = f.pitch_rad.sin_cos();
        let (g_up, g_north) = f.gravity;
        // Lift and drag in (radial, horizontal): L(cos g, -sin g), D(-sin g, -cos g) on the air-relative path.
        let a_r = (l * cg - d * sg + th * st) / m + g_up;
        let a_h = (-l * sg - d * cg + th * ct) / m + g_north * f.geometry.cos_az;
        if self.env.earth.is_flat() {
            let radius = self.env.earth.reference_radius();
            return State {
                vr_m_s: a_r,
                vv_m_s: a_h,
                r_m: x.vr_m_s,
                nu_rad: x.vv_m_s / radius,
                mass_kg: -f.mass_flow_kg_s,
            };
        }
        // dVr = Vv^2/r - mu/r^2 + ..., dVv = -Vr Vv / r + ... (docs/physics.md §1).
        State {
            vr_m_s: x.vv_m_s * x.vv_m_s / x.r_m + a_r,
            vv_m_s: -x.vr_m_s * x.vv_m_s / x.r_m + a_h,
            r_m: x.vr_m_s,
            nu_rad: x.vv_m_s / x.r_m,
            mass_kg: -f.mass_flow_kg_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latitude_along_due_north_plane_is_nu() {
        let p = Plane {
            lat0: 0.0,
            az0: 0.0,
        };
        let g = p.geometry(0.3);
        assert!((g.lat - 0.3).abs() < 1e-15);
        assert!((g.cos_az - 1.0).abs() < 1e-12);
    }

    #[test]
    fn geometry_azimuth_is_unit() {
        let p = Plane {
            lat0: 0.6,
            az0: 1.1,
        };
        for nu in [0.0, 0.4, 1.3, 2.9] {
            let g = p.geometry(nu);
            assert!((g.sin_az.powi(2) + g.cos_az.powi(2) - 1.0).abs() < 1e-12);
        }
    }
}
