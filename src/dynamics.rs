//! 2-D / 3-DOF point-mass equations of motion (docs/physics.md §1, plane geometry §2).
//!
//! [`State`]: radial and horizontal inertial velocity, radius, downrange angle, mass.

use std::cell::RefCell;
use std::sync::OnceLock;

use crate::atmosphere::{AirState, Atmosphere};
use crate::earth::{Earth, Shape, G0};
use crate::integrators::{System, Vector};
use crate::interp::{Hint, Table1};
use crate::orbit;
use crate::steering::{Steering, SteeringInput};
use crate::vehicle::{Aero, AeroHints, Engine, ThrustCurve};

/// The flight state `X = [Vr, Vv, r, nu, m]` of the equations of motion (docs/physics.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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
    /// The trait's sums, component by component, without indexing.
    #[inline]
    fn add_scaled_sum(&self, h: f64, terms: &[(f64, &Self)]) -> Self {
        let sum = |f: fn(&State) -> f64| terms.iter().map(|(c, k)| c * f(k)).sum::<f64>();
        State {
            vr_m_s: self.vr_m_s + h * sum(|k| k.vr_m_s),
            vv_m_s: self.vv_m_s + h * sum(|k| k.vv_m_s),
            r_m: self.r_m + h * sum(|k| k.r_m),
            nu_rad: self.nu_rad + h * sum(|k| k.nu_rad),
            mass_kg: self.mass_kg + h * sum(|k| k.mass_kg),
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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Geometry {
    /// Sine and cosine of the geocentric latitude ([`Geometry::lat`]).
    pub sin_lat: f64,
    pub cos_lat: f64,
    /// Sine and cosine of the plane's local azimuth.
    pub sin_az: f64,
    pub cos_az: f64,
    /// cos i = cos(lat0) sin(az0), the same all along the plane.
    pub cos_i: f64,
}

impl Geometry {
    /// Geocentric latitude (rad), from its sine and cosine.
    pub fn lat(&self) -> f64 {
        self.sin_lat.atan2(self.cos_lat)
    }

    /// At latitude `lat` with the azimuth's sine and cosine.
    fn at(lat: f64, sin_az: f64, cos_az: f64, cos_i: f64) -> Geometry {
        let (sin_lat, cos_lat) = lat.sin_cos();
        Geometry {
            sin_lat,
            cos_lat,
            sin_az,
            cos_az,
            cos_i,
        }
    }
}

impl Plane {
    /// cos i = cos(lat0) sin(az0) (docs/physics.md §2).
    pub fn cos_inclination(&self) -> f64 {
        self.lat0.cos() * self.az0.sin()
    }
}

/// The plane's launch latitude and azimuth as sines and cosines, from which the geometry after
/// any downrange angle follows with one sine and cosine of it (docs/physics.md §2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    sin_lat0: f64,
    cos_lat0: f64,
    sin_az0: f64,
    cos_az0: f64,
    /// The geometry at launch, used all along a flat earth.
    launch: Geometry,
    flat: bool,
}

impl Frame {
    pub fn new(plane: &Plane, flat: bool) -> Frame {
        let (sin_lat0, cos_lat0) = plane.lat0.sin_cos();
        let (sin_az0, cos_az0) = plane.az0.sin_cos();
        Frame {
            sin_lat0,
            cos_lat0,
            sin_az0,
            cos_az0,
            launch: Geometry::at(plane.lat0, sin_az0, cos_az0, cos_lat0 * sin_az0),
            flat,
        }
    }

    /// Sub-vehicle latitude and local azimuth after a downrange angle nu (docs/physics.md §2).
    pub fn geometry(&self, nu: f64) -> Geometry {
        if self.flat {
            return self.launch;
        }
        let (sl0, cl0, sa0, ca0) = (self.sin_lat0, self.cos_lat0, self.sin_az0, self.cos_az0);
        let (sn, cn) = nu.sin_cos();
        // sin(lat) = z . u, u the launch radial direction turned by nu about the plane's normal;
        // cos(lat) = |z x u|, u's part in the equator's plane (x through the launch meridian).
        let sin_lat = (sl0 * cn + cl0 * ca0 * sn).clamp(-1.0, 1.0);
        let (ux, uy) = (cn * cl0 - sn * sl0 * ca0, sn * sa0);
        let g = Geometry {
            sin_lat,
            cos_lat: (ux * ux + uy * uy).sqrt().min(1.0),
            sin_az: sa0,
            cos_az: ca0,
            cos_i: self.launch.cos_i,
        };
        if g.cos_lat < 1e-12 {
            return g;
        }
        // sin Az = cos i / cos lat; cos Az = (z . t) / cos lat, t the in-plane horizontal.
        Geometry {
            sin_az: g.cos_i / g.cos_lat,
            cos_az: (cn * ca0 * cl0 - sn * sl0) / g.cos_lat,
            ..g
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
    /// The flight plane's frame.
    pub fn frame(&self) -> Frame {
        Frame::new(&self.plane, self.earth.is_flat())
    }

    /// Whether the equations of motion read the latitude and azimuth along the plane: the
    /// surface radius of an oblate earth, the air of a turning one, J2's gravity, the wind.
    pub fn geometry_in_eom(&self) -> bool {
        let e = &self.earth;
        !matches!(e.shape, Shape::Spherical { .. })
            || e.rotation_rad_s != 0.0
            || e.j2 != 0.0
            || self.wind.is_some()
    }

    pub fn altitude(&self, r: f64, geo: &Geometry) -> f64 {
        r - self.earth.surface_radius_from_sin(geo.sin_lat)
    }

    /// Air-relative velocity: (radial, in-plane horizontal, out-of-plane), docs/physics.md §2.
    pub fn air_velocity(&self, x: &State, geo: &Geometry, altitude_m: f64) -> (f64, f64, f64) {
        let w = self.earth.rotation_rad_s * x.r_m;
        // Atmosphere: in-plane omega r cos i, out-of-plane -omega r cos(lat) cos(Az).
        let atm_in = w * geo.cos_i;
        let atm_out = -w * geo.cos_lat * geo.cos_az;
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
    engines: Vec<Burning<'a>>,
    /// Per engine in `engines`: its throttled vacuum thrust and mass flow where both its curves
    /// are constant, else the searches in its thrust and Isp tables.
    rates: Vec<Rate>,
    pub steering: &'a Steering,
    /// Time the steering law was engaged.
    pub steering_start_s: f64,
    frame: Frame,
    /// Whether the equations of motion read the plane's geometry at the vehicle (latitude and
    /// azimuth): on an oblate, turning or J2 earth, or in wind.
    geometry_in_eom: bool,
    /// Whether its points carry the vehicle's geometry where the equations of motion do not
    /// read it ([`Segment::for_values`]).
    point_geometry: bool,
    hints: Hints,
    /// The last (t, x) evaluated and its forces: an integrator step's end state is also the next
    /// step's first stage, the event functions' and the output's point.
    last: RefCell<Last>,
}

/// A burning engine's thrust and mass flow, fixed or from its tables.
enum Rate {
    /// T_vac * throttle and mdot * throttle.
    Fixed {
        vac_thrust_n: f64,
        mass_flow_kg_s: f64,
    },
    Tables([Hint; 2]),
}

/// Where the segment's table searches last landed.
#[derive(Default)]
struct Hints {
    air: Hint,
    steering: Hint,
    aero: AeroHints,
}

/// The remembered evaluation (`valid` false before the first).
#[derive(Default)]
struct Last {
    valid: bool,
    t: f64,
    x: State,
    f: Forces,
}

/// Forces and kinematics at one instant (everything the EOM needs).
#[derive(Debug, Clone, Copy, Default)]
pub struct Forces {
    pub geometry: Geometry,
    pub altitude_m: f64,
    pub air: AirState,
    pub air_speed_m_s: f64,
    pub air_flight_path_angle_rad: f64,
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

impl Forces {
    /// Body-axis specific force in g: thrust minus the axial parts of drag and lift.
    pub fn axial_accel_g(&self, mass_kg: f64) -> f64 {
        // Without lift and drag their terms are zeros: the thrust, to the bit, without the trig.
        let axial = if self.drag_n == 0.0 && self.lift_n == 0.0 {
            self.thrust_n
        } else {
            self.thrust_n - self.drag_n * self.alpha_rad.cos() + self.lift_n * self.alpha_rad.sin()
        };
        axial / (mass_kg * G0)
    }
}

/// All derived quantities of a flight point (outputs, events, constraints).
#[derive(Debug, Clone)]
pub struct Point {
    pub t: f64,
    pub x: State,
    pub f: Forces,
    mu_m3_s2: f64,
    /// Computed at the first [`Point::orbit`]: most points of a flight flown for the optimizer
    /// are only looked at for their forces.
    orbit: OnceLock<orbit::Elements>,
}

impl Point {
    /// The osculating orbit ([`orbit::elements`]).
    pub fn orbit(&self) -> &orbit::Elements {
        self.orbit.get_or_init(|| {
            orbit::elements(self.mu_m3_s2, self.x.r_m, self.x.vr_m_s, self.x.vv_m_s)
        })
    }

    /// The osculating orbit's size and shape ([`orbit::shape`]): no anomaly, not kept.
    pub fn shape(&self) -> orbit::Shape {
        orbit::shape(self.mu_m3_s2, self.x.r_m, self.x.vr_m_s, self.x.vv_m_s)
    }
}

/// Same bits in every component.
fn same_state(a: &State, b: &State) -> bool {
    (0..State::DIM).all(|i| a.component(i).to_bits() == b.component(i).to_bits())
}

impl<'a> Segment<'a> {
    pub fn new(
        env: &'a Environment,
        aero: Option<&'a Aero>,
        engines: Vec<Burning<'a>>,
        steering: &'a Steering,
        steering_start_s: f64,
    ) -> Segment<'a> {
        let rates = engines
            .iter()
            .map(|b| match (&b.engine.thrust_vac_n, &b.engine.isp_vac_s) {
                (ThrustCurve::Constant(thrust), ThrustCurve::Constant(_)) => Rate::Fixed {
                    vac_thrust_n: thrust * b.throttle,
                    mass_flow_kg_s: b.engine.mass_flow(0.0) * b.throttle,
                },
                _ => Rate::Tables(Default::default()),
            })
            .collect();
        Segment {
            env,
            aero,
            engines,
            rates,
            steering,
            steering_start_s,
            frame: env.frame(),
            geometry_in_eom: env.geometry_in_eom(),
            point_geometry: true,
            hints: Hints::default(),
            last: RefCell::default(),
        }
    }

    /// Times in (t0, t1), increasing, where the right-hand side has a kink in time: the
    /// steering law's ([`Steering::kinks_s`]) and the knots of the burning engines' thrust and
    /// Isp tables.
    pub fn breaks(&self, t0: f64, t1: f64) -> Vec<f64> {
        let steering = self.steering.kinks_between(self.steering_start_s, t0, t1);
        let engines = self.engines.iter().flat_map(|b| {
            [&b.engine.thrust_vac_n, &b.engine.isp_vac_s]
                .into_iter()
                .filter_map(|c| match c {
                    ThrustCurve::Table(t) => Some(t.x()),
                    ThrustCurve::Constant(_) => None,
                })
                .flatten()
                .map(move |k| b.t_start + (k - b.burn_time_before_s))
        });
        let mut breaks: Vec<f64> = steering
            .into_iter()
            .chain(engines.filter(|&t| t > t0 && t < t1))
            .collect();
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        breaks
    }

    /// The flight plane's frame.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// Forces at (t, x), with the geometry at the vehicle; a repeated (t, x) returns the
    /// remembered result.
    pub fn forces(&self, t: f64, x: &State) -> Forces {
        let mut f = self.with_forces(t, x, |f| *f);
        if !self.geometry_in_eom {
            f.geometry = self.frame.geometry(x.nu_rad);
        }
        f
    }

    /// `use_forces` applied to the forces at (t, x), remembered or evaluated. Where the equations
    /// of motion do not read it, their geometry is the launch point's ([`Segment::forces`] and
    /// [`Segment::point`] have the vehicle's).
    #[inline]
    pub(crate) fn with_forces<R>(
        &self,
        t: f64,
        x: &State,
        use_forces: impl FnOnce(&Forces) -> R,
    ) -> R {
        let mut last = self.last.borrow_mut();
        if !(last.valid && last.t.to_bits() == t.to_bits() && same_state(&last.x, x)) {
            self.evaluate(t, x, &mut last.f);
            (last.valid, last.t, last.x) = (true, t, *x);
        }
        use_forces(&last.f)
    }

    /// The air at geometric altitude z (m).
    pub fn air(&self, altitude_m: f64) -> AirState {
        self.env.atmosphere.at_near(altitude_m, &self.hints.air)
    }

    /// Drag and lift (N), see [`Aero::forces`]; none without aerodynamics.
    pub fn aero_forces(&self, q: f64, mach: f64, alpha: f64, mass_kg: f64) -> (f64, f64) {
        match self.aero {
            Some(aero) => aero.forces(q, mach, alpha, mass_kg, &self.hints.aero),
            None => (0.0, 0.0),
        }
    }

    /// Thrust (N) and mass flow (kg/s) of the burning engines together at time `t` and ambient
    /// pressure `pressure_pa`.
    #[inline]
    pub fn propulsion(&self, t: f64, pressure_pa: f64) -> (f64, f64) {
        let (mut thrust_n, mut mass_flow_kg_s) = (0.0, 0.0);
        for (b, rate) in self.engines.iter().zip(&self.rates) {
            let (vac_thrust_n, mass_flow) = match rate {
                Rate::Fixed {
                    vac_thrust_n,
                    mass_flow_kg_s,
                } => (*vac_thrust_n, *mass_flow_kg_s),
                Rate::Tables(hints) => {
                    let tb = b.burn_time(t);
                    (
                        b.engine.thrust_vac_n.at_near(tb, &hints[0]) * b.throttle,
                        b.engine.mass_flow_near(tb, hints) * b.throttle,
                    )
                }
            };
            thrust_n += b.engine.delivered(vac_thrust_n, pressure_pa);
            mass_flow_kg_s += mass_flow;
        }
        (thrust_n, mass_flow_kg_s)
    }

    /// The forces at (t, x), written to `out`.
    fn evaluate(&self, t: f64, x: &State, out: &mut Forces) {
        let env = self.env;
        // Where nothing here reads it (`geometry_in_eom`), it is not computed: a sine and cosine
        // a call.
        let geometry = if self.geometry_in_eom {
            self.frame.geometry(x.nu_rad)
        } else {
            self.frame.launch
        };
        let altitude_m = env.altitude(x.r_m, &geometry);
        let air = self.air(altitude_m);
        let (ar, ah, ao) = env.air_velocity(x, &geometry, altitude_m);
        let air_speed = (ar * ar + ah * ah + ao * ao).sqrt();
        // In-plane direction of the air-relative velocity; at rest relative to the air use the inertial one.
        let air_at_rest = ar * ar + ah * ah <= 1e-18;
        let air_fpa = if air_at_rest {
            x.vr_m_s.atan2(x.vv_m_s)
        } else {
            ar.atan2(ah)
        };
        let pitch_rad = self.steering.pitch(
            &SteeringInput {
                elapsed_s: t - self.steering_start_s,
                nu_rad: x.nu_rad,
                vr_m_s: x.vr_m_s,
                vv_m_s: x.vv_m_s,
                air_flight_path_angle_rad: air_fpa,
                air_at_rest,
                altitude_m,
            },
            &self.hints.steering,
        );
        let alpha_rad = wrap_angle(pitch_rad - air_fpa);
        let q_pa = 0.5 * air.density_kg_m3 * air_speed * air_speed;
        let mach = if air.speed_of_sound_m_s > 0.0 {
            air_speed / air.speed_of_sound_m_s
        } else {
            0.0
        };
        let (drag_n, lift_n) = if q_pa > 0.0 {
            self.aero_forces(q_pa, mach, alpha_rad, x.mass_kg)
        } else {
            (0.0, 0.0)
        };
        let (thrust_n, mass_flow_kg_s) = self.propulsion(t, air.pressure_pa);
        *out = Forces {
            geometry,
            altitude_m,
            air,
            air_speed_m_s: air_speed,
            air_flight_path_angle_rad: air_fpa,
            pitch_rad,
            alpha_rad,
            q_pa,
            mach,
            thrust_n,
            mass_flow_kg_s,
            drag_n,
            lift_n,
            gravity: env.earth.gravity(x.r_m, geometry.sin_lat, geometry.cos_lat),
        };
    }

    /// The segment of a flight flown only for values of its points' state and forces (no
    /// latitude or azimuth): its points carry the geometry the equations of motion have
    /// ([`Segment::eom_point`]).
    pub(crate) fn for_values(mut self) -> Self {
        self.point_geometry = false;
        self
    }

    /// Every derived quantity at (t, x).
    pub fn point(&self, t: f64, x: &State) -> Point {
        if self.point_geometry {
            self.point_with(t, x, self.forces(t, x))
        } else {
            self.eom_point(t, x)
        }
    }

    /// [`Segment::point`] with the forces as the equations of motion have them: where they do
    /// not read the vehicle's latitude and azimuth, the launch point's (for what reads only the
    /// state and the forces, as orbit elements and the optimizer's values do).
    pub(crate) fn eom_point(&self, t: f64, x: &State) -> Point {
        self.point_with(t, x, self.with_forces(t, x, |f| *f))
    }

    fn point_with(&self, t: f64, x: &State, f: Forces) -> Point {
        Point {
            t,
            x: *x,
            f,
            mu_m3_s2: self.env.earth.mu_m3_s2,
            orbit: OnceLock::new(),
        }
    }
}

/// Angle in (-pi, pi].
fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let turns = (a + std::f64::consts::PI) / two_pi;
    // floor(turns) = 0 there, and a - 2 pi * 0 is a: the same bits without the floor call.
    if (0.0..1.0).contains(&turns) {
        return a;
    }
    a - two_pi * turns.floor()
}

impl System<State> for Segment<'_> {
    fn rhs(&self, t: f64, x: &State) -> State {
        let earth = &self.env.earth;
        let flat_radius = earth.is_flat().then(|| earth.reference_radius());
        self.with_forces(t, x, |f| derivative(x, f, flat_radius))
    }
}

/// dX/dt from the forces at X (docs/physics.md §1), on a flat earth of radius `flat_radius` if
/// given.
fn derivative(x: &State, f: &Forces, flat_radius: Option<f64>) -> State {
    let (l, d, th, m) = (f.lift_n, f.drag_n, f.thrust_n, x.mass_kg);
    // With no force along or across the air path its direction does not matter (the terms
    // are zeros, to the bit): a coast in vacuum needs no trig.
    let (sg, cg) = if l == 0.0 && d == 0.0 && th == 0.0 {
        (0.0, 1.0)
    } else {
        f.air_flight_path_angle_rad.sin_cos()
    };
    // Without thrust its direction does not matter; along the air path it is the air path's.
    let (st, ct) = if th == 0.0 || f.pitch_rad == f.air_flight_path_angle_rad {
        (sg, cg)
    } else {
        f.pitch_rad.sin_cos()
    };
    let (g_up, g_north) = f.gravity;
    // Lift and drag in (radial, horizontal): L(cos g, -sin g), D(-sin g, -cos g) on the air-relative path.
    let a_r = (l * cg - d * sg + th * st) / m + g_up;
    let a_h = (-l * sg - d * cg + th * ct) / m + g_north * f.geometry.cos_az;
    if let Some(radius) = flat_radius {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The in-plane accelerations with every term written out, trig included (the oracle of the
    /// shortcuts).
    fn accelerations_in_full(x: &State, f: &Forces) -> (f64, f64) {
        let (l, d, th, m) = (f.lift_n, f.drag_n, f.thrust_n, x.mass_kg);
        let (sg, cg) = f.air_flight_path_angle_rad.sin_cos();
        let (st, ct) = f.pitch_rad.sin_cos();
        let a_r = (l * cg - d * sg + th * st) / m + f.gravity.0;
        let a_h = (-l * sg - d * cg + th * ct) / m + f.gravity.1 * f.geometry.cos_az;
        (a_r, a_h)
    }

    #[test]
    fn a_coast_in_vacuum_and_a_thrust_without_aero_skip_only_zero_terms() {
        let x = State {
            vr_m_s: 312.5,
            vv_m_s: 7012.25,
            r_m: 6.9e6,
            nu_rad: 0.4,
            mass_kg: 1234.5,
        };
        for fpa in [-2.9, -0.3, 0.0, 0.05, 1.7, 3.1] {
            for (thrust_n, drag_n, lift_n) in
                [(0.0, 0.0, 0.0), (0.0, 310.0, -45.0), (2.0e4, 0.0, 0.0)]
            {
                let f = Forces {
                    air_flight_path_angle_rad: fpa,
                    pitch_rad: fpa + 0.2,
                    alpha_rad: 0.2,
                    thrust_n,
                    drag_n,
                    lift_n,
                    mass_flow_kg_s: thrust_n / 3000.0,
                    gravity: (-8.37, 0.0021),
                    geometry: Geometry {
                        cos_az: 0.6,
                        ..Geometry::default()
                    },
                    ..Forces::default()
                };
                // On a flat earth dVr/dt and dVv/dt are the accelerations themselves.
                let flat = derivative(&x, &f, Some(6.4e6));
                let (a_r, a_h) = accelerations_in_full(&x, &f);
                assert_eq!(
                    (flat.vr_m_s, flat.vv_m_s),
                    (a_r, a_h),
                    "fpa {fpa}, {thrust_n} N"
                );
                let round = derivative(&x, &f, None);
                let centripetal = x.vv_m_s * x.vv_m_s / x.r_m;
                assert_eq!(round.vr_m_s, centripetal + a_r, "fpa {fpa}, {thrust_n} N");
                // Axial load: thrust - D cos(alpha) + L sin(alpha), in g.
                let axial = thrust_n - drag_n * 0.2_f64.cos() + lift_n * 0.2_f64.sin();
                assert_eq!(f.axial_accel_g(x.mass_kg), axial / (x.mass_kg * G0));
            }
        }
    }

    #[test]
    fn a_segment_that_skips_the_geometry_gives_the_bits_it_gives_with_it() {
        // A sphere that does not turn, without J2 or wind: the equations of motion do not read
        // the latitude and azimuth and skip them, and give what they give with them, to the bit
        // (a coast, whose horizontal acceleration is zeros plus 0 * cos Az); forces and points
        // carry the vehicle's geometry.
        let mut env = Environment {
            earth: Earth {
                shape: Shape::Spherical { radius_m: 6.378e6 },
                mu_m3_s2: 3.986e14,
                rotation_rad_s: 0.0,
                j2: 0.0,
            },
            atmosphere: Atmosphere::Vacuum,
            wind: None,
            plane: Plane {
                lat0: 0.5,
                az0: 1.1,
            },
        };
        assert!(!env.geometry_in_eom());
        let steering = Steering::Vertical;
        let seg = Segment::new(&env, None, Vec::new(), &steering, 0.0);
        for (nu, vr) in [(0.0, 0.0), (0.7, 312.5), (2.0, -40.0), (4.0, 0.0)] {
            let x = State {
                vr_m_s: vr,
                vv_m_s: 7012.25,
                r_m: 6.9e6,
                nu_rad: nu,
                mass_kg: 1234.5,
            };
            let f = seg.forces(10.0, &x);
            assert_eq!(f.geometry, seg.frame().geometry(nu));
            assert_eq!(seg.point(10.0, &x).f.geometry, f.geometry);
            let (skipped, read) = (seg.rhs(10.0, &x), derivative(&x, &f, None));
            for k in 0..State::DIM {
                let (a, b) = (skipped.component(k), read.component(k));
                assert_eq!(a.to_bits(), b.to_bits(), "nu {nu}, component {k}");
            }
        }
        // Anything that reads them keeps them.
        env.earth.j2 = 1.08e-3;
        assert!(env.geometry_in_eom());
        env.earth.j2 = 0.0;
        env.earth.rotation_rad_s = 7.29e-5;
        assert!(env.geometry_in_eom());
        env.earth.rotation_rad_s = 0.0;
        env.earth.shape = Shape::Oblate {
            equatorial_radius_m: 6.378e6,
            polar_radius_m: 6.357e6,
        };
        assert!(env.geometry_in_eom());
    }

    fn frame(lat0: f64, az0: f64) -> Frame {
        Frame::new(&Plane { lat0, az0 }, false)
    }

    #[test]
    fn latitude_along_due_north_plane_is_nu() {
        let g = frame(0.0, 0.0).geometry(0.3);
        assert!((g.lat() - 0.3).abs() < 1e-15);
        assert!((g.cos_az - 1.0).abs() < 1e-12);
    }

    #[test]
    fn geometry_azimuth_is_unit() {
        for nu in [0.0, 0.4, 1.3, 2.9] {
            let g = frame(0.6, 1.1).geometry(nu);
            assert!((g.sin_az.powi(2) + g.cos_az.powi(2) - 1.0).abs() < 1e-12);
            assert!((g.sin_lat.powi(2) + g.cos_lat.powi(2) - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn geometry_matches_the_great_circle_in_three_dimensions() {
        // Earth-fixed axes at t = 0: x through the launch meridian, z the spin axis.
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for (lat0, az0) in [(0.5, 1.2), (-0.9, 2.5), (0.1, -0.7), (1.3, 0.2)] {
            let (sl, cl) = f64::sin_cos(lat0);
            let (sa, ca) = f64::sin_cos(az0);
            let r0 = [cl, 0.0, sl];
            let h0 = [-sl * ca, sa, cl * ca];
            for nu in [0.0, 0.7, 2.0, 4.0] {
                let (sn, cn) = f64::sin_cos(nu);
                let u: [f64; 3] = std::array::from_fn(|k| cn * r0[k] + sn * h0[k]);
                let t: [f64; 3] = std::array::from_fn(|k| -sn * r0[k] + cn * h0[k]);
                let lat = u[2].asin();
                let north = [
                    -lat.sin() * u[0] / lat.cos(),
                    -lat.sin() * u[1] / lat.cos(),
                    lat.cos(),
                ];
                let east = [-u[1] / lat.cos(), u[0] / lat.cos(), 0.0];
                let g = frame(lat0, az0).geometry(nu);
                assert!((g.lat() - lat).abs() < 1e-14);
                assert!((g.cos_az - dot(t, north)).abs() < 1e-14);
                assert!((g.sin_az - dot(t, east)).abs() < 1e-14);
            }
        }
    }
}
