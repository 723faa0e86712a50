//! The rail ride before free flight: speed, distance and mass along a straight rail, then the
//! hand-over to the flight's inertial state (docs/physics.md §3).

use super::runner::Runner;
use super::{Rail, Status};
use crate::dynamics::State;
use crate::integrators::{self, Direction, Event, Stop};

impl Runner<'_> {
    /// Ride the rail, dV/dt = T/m - D/m - g (sin g_rail + Cf cos g_rail), then hand over
    /// (docs/physics.md §3).
    pub(super) fn fly_rail(&mut self, rail: Rail) -> Result<(), (Status, String)> {
        let m = self.m;
        let mut steps = self.next_steps();
        let seg = self.segment();
        let env = &m.env;
        let x0 = self.s.x;
        let (s_el, c_el) = rail.elevation_rad.sin_cos();
        let geo = seg.frame().geometry(x0.nu_rad);
        let h0 = env.altitude(x0.r_m, &geo);
        let g = -env.earth.gravity(x0.r_m, geo.sin_lat, geo.cos_lat).0;
        // Rail state: [speed along the rail, distance along it, mass].
        let rhs = |t: f64, y: &[f64; 3]| -> [f64; 3] {
            let h = h0 + y[1] * s_el;
            let air = seg.air(h);
            let q = 0.5 * air.density_kg_m3 * y[0] * y[0];
            let mach = y[0] / air.speed_of_sound_m_s.max(1e-9);
            let drag = seg.aero_forces(q, mach, 0.0, y[2]).0;
            let (thrust, mdot) = seg.propulsion(t, air.pressure_pa);
            let accel = (thrust - drag) / y[2] - g * (s_el + rail.friction_coefficient * c_el);
            // Held on the rail until thrust overcomes gravity and friction.
            let accel = if y[0] <= 0.0 { accel.max(0.0) } else { accel };
            [accel, y[0], -mdot]
        };
        let end = |_: f64, y: &[f64; 3]| y[1] - rail.length_m;
        let events = [Event {
            g: &end,
            direction: Direction::Rising,
            from_zero: false,
        }];
        let out = integrators::integrate_steps(
            &rhs,
            0.0,
            &[0.0, 0.0, x0.mass_kg],
            m.max_time_s,
            &self.s.settings,
            steps.steps(),
            &seg.breaks(0.0, m.max_time_s),
            &events,
            &mut |_| {},
        )
        .map_err(|e| (Status::NonFinite, format!("on the rail: {e}")))?;
        self.keep_steps(steps);
        if !matches!(out.stop, Stop::Event { .. }) {
            return Err((
                Status::TimeLimit,
                format!(
                    "the vehicle did not leave the rail within {} s",
                    m.max_time_s
                ),
            ));
        }
        let [v, _, mass] = out.x;
        let r = x0.r_m + rail.length_m * s_el;
        // Rail exit state (docs/physics.md §3): Vr = V sin g, Vv = V cos g, nu = l cos g / r.
        let nu = if env.earth.is_flat() {
            rail.length_m * c_el / env.earth.reference_radius()
        } else {
            rail.length_m * c_el / r
        };
        self.s.x = State {
            vr_m_s: v * s_el,
            vv_m_s: v * c_el + env.earth.rotation_rad_s * r * env.plane.cos_inclination(),
            r_m: r,
            nu_rad: x0.nu_rad + nu,
            mass_kg: mass,
        };
        let dt = out.t;
        self.s.t = dt;
        for (k, s) in self.s.stages.iter_mut().enumerate() {
            if s.burning {
                let engine = &m.vehicle.stages[k].engine;
                s.used_kg += engine.propellant_burned(dt, s.throttle);
                s.burn_time_s = dt;
            }
        }
        self.event("rail_exit".into());
        let p = self.segment().point(self.s.t, &self.s.x);
        self.record(p);
        Ok(())
    }
}
