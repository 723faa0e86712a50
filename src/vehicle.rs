//! Vehicle: stages with their engines, jettisonable masses, aerodynamics.

use crate::earth::G0;
use crate::interp::{Hint, Table1, Table2};

/// A stage: structure, propellant and one engine (or a cluster lumped as one).
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    pub name: String,
    pub dry_mass_kg: f64,
    pub propellant_mass_kg: f64,
    pub engine: Engine,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Engine {
    pub thrust_vac_n: ThrustCurve,
    pub isp_vac_s: ThrustCurve,
    pub exit_area_m2: f64,
    pub throttle_min: f64,
    pub throttle_max: f64,
    /// Propellant burned (kg) vs burn time at full throttle, for table engines.
    burned: Option<Table1>,
}

/// A constant or a function of burn time (solid-motor tables), clamped past the last knot.
#[derive(Debug, Clone, PartialEq)]
pub enum ThrustCurve {
    Constant(f64),
    Table(Table1),
}

impl ThrustCurve {
    pub fn at(&self, burn_time_s: f64) -> f64 {
        self.at_near(burn_time_s, &Hint::default())
    }

    /// [`ThrustCurve::at`], a table's search starting from `hint`'s interval.
    #[inline]
    pub fn at_near(&self, burn_time_s: f64, hint: &Hint) -> f64 {
        match self {
            ThrustCurve::Constant(v) => *v,
            ThrustCurve::Table(t) => t.linear_near(burn_time_s, hint),
        }
    }
}

impl Engine {
    pub fn new(
        thrust_vac_n: ThrustCurve,
        isp_vac_s: ThrustCurve,
        exit_area_m2: f64,
        throttle_min: f64,
        throttle_max: f64,
    ) -> Self {
        let mut engine = Engine {
            thrust_vac_n,
            isp_vac_s,
            exit_area_m2,
            throttle_min,
            throttle_max,
            burned: None,
        };
        engine.burned = engine.burn_table();
        engine
    }

    /// Vacuum mass flow (kg/s) at full throttle: mdot = T_vac / (g0 Isp_vac).
    pub fn mass_flow(&self, burn_time_s: f64) -> f64 {
        self.mass_flow_near(burn_time_s, &Default::default())
    }

    /// [`Engine::mass_flow`], the thrust and Isp table searches starting from `hints`'.
    #[inline]
    pub fn mass_flow_near(&self, burn_time_s: f64, hints: &[Hint; 2]) -> f64 {
        self.thrust_vac_n.at_near(burn_time_s, &hints[0])
            / (G0 * self.isp_vac_s.at_near(burn_time_s, &hints[1]))
    }

    /// Delivered thrust: T = T_vac * throttle - p_amb * A_exit, never negative (docs/physics.md §1).
    pub fn thrust(&self, burn_time_s: f64, throttle: f64, ambient_pressure_pa: f64) -> f64 {
        self.delivered(
            self.thrust_vac_n.at(burn_time_s) * throttle,
            ambient_pressure_pa,
        )
    }

    /// Delivered thrust from the throttled vacuum thrust T_vac * throttle (see [`Engine::thrust`]).
    #[inline]
    pub fn delivered(&self, throttled_vac_thrust_n: f64, ambient_pressure_pa: f64) -> f64 {
        (throttled_vac_thrust_n - ambient_pressure_pa * self.exit_area_m2).max(0.0)
    }

    /// Propellant burned (kg) after `burn_time_s` at `throttle`.
    pub fn propellant_burned(&self, burn_time_s: f64, throttle: f64) -> f64 {
        match &self.burned {
            None => self.mass_flow(0.0) * throttle * burn_time_s,
            Some(table) => {
                let end = *table.x().last().unwrap_or(&0.0);
                let last = *table.y().last().unwrap_or(&0.0);
                if burn_time_s <= end {
                    table.linear(burn_time_s)
                } else {
                    last + self.mass_flow(end) * (burn_time_s - end)
                }
            }
        }
    }

    /// Time (s) left until `propellant_kg` is burned, after `burn_time_s` of burning that used
    /// `used_kg`, at `throttle` from now on (tabulated engines run at full throttle).
    pub fn time_to_burnout(
        &self,
        burn_time_s: f64,
        used_kg: f64,
        propellant_kg: f64,
        throttle: f64,
    ) -> f64 {
        let left = match &self.burned {
            None => (propellant_kg - used_kg) / (self.mass_flow(0.0) * throttle),
            Some(_) => self.burn_time_for(propellant_kg, throttle) - burn_time_s,
        };
        left.max(0.0)
    }

    /// Burn time (s) at which `propellant_kg` has been burned at `throttle`.
    pub fn burn_time_for(&self, propellant_kg: f64, throttle: f64) -> f64 {
        match &self.burned {
            None => propellant_kg / (self.mass_flow(0.0) * throttle),
            Some(table) => {
                let (xs, ys) = (table.x(), table.y());
                let n = ys.partition_point(|&y| y < propellant_kg);
                if n == 0 {
                    return 0.0;
                }
                if n == ys.len() {
                    let end = xs[n - 1];
                    return end + (propellant_kg - ys[n - 1]) / self.mass_flow(end);
                }
                let f = (propellant_kg - ys[n - 1]) / (ys[n] - ys[n - 1]);
                xs[n - 1] + f * (xs[n] - xs[n - 1])
            }
        }
    }

    /// Cumulative propellant on a fine grid (Simpson per segment) for tabulated engines.
    fn burn_table(&self) -> Option<Table1> {
        let mut knots: Vec<f64> = Vec::new();
        for c in [&self.thrust_vac_n, &self.isp_vac_s] {
            if let ThrustCurve::Table(t) = c {
                knots.extend_from_slice(t.x());
            }
        }
        if knots.is_empty() {
            return None;
        }
        knots.push(0.0);
        knots.sort_by(f64::total_cmp);
        knots.dedup();
        knots.retain(|&t| t >= 0.0);
        const SUB: usize = 16;
        let (mut xs, mut ys) = (vec![knots[0]], vec![0.0]);
        let mut total = 0.0;
        for w in knots.windows(2) {
            let h = (w[1] - w[0]) / SUB as f64;
            for k in 0..SUB {
                let t0 = w[0] + k as f64 * h;
                // Simpson's rule on each sub-interval.
                total += h / 6.0
                    * (self.mass_flow(t0)
                        + 4.0 * self.mass_flow(t0 + 0.5 * h)
                        + self.mass_flow(t0 + h));
                xs.push(t0 + h);
                ys.push(total);
            }
        }
        Table1::new(xs, ys).ok()
    }
}

/// Aerodynamic coefficients as functions of Mach and angle of attack (rad).
#[derive(Debug, Clone, PartialEq)]
pub struct Aero {
    pub reference_area_m2: f64,
    pub model: AeroModel,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Coefficient {
    Constant(f64),
    /// Linear in alpha: value per radian.
    Slope(f64),
    /// Table vs Mach (alpha ignored).
    Mach(Table1),
    /// Table vs (Mach, alpha in rad); `symmetric` tables start at alpha 0 and are mirrored.
    MachAlpha {
        table: Table2,
        symmetric: bool,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub enum AeroModel {
    /// Drag and lift coefficients along and across the air-relative velocity.
    DragLift { cd: Coefficient, cl: Coefficient },
    /// Axial and normal coefficients in body axes.
    AxialNormal { ca: Coefficient, cn: Coefficient },
    /// D = q m / beta (docs/physics.md §1), no lift.
    Ballistic { beta_kg_m2: f64 },
}

/// Where the table searches of an [`Aero`]'s two coefficients last landed ([`Hint`]), (Mach,
/// alpha) for each.
#[derive(Debug, Default)]
pub struct AeroHints {
    drag: [Hint; 2],
    lift: [Hint; 2],
}

impl Coefficient {
    /// Value at (Mach, alpha); `odd` mirrors symmetric tables as an odd function (lift, normal force).
    #[inline(always)]
    fn at(&self, mach: f64, alpha: f64, odd: bool, hints: &[Hint; 2]) -> f64 {
        match self {
            Coefficient::Constant(v) => *v,
            Coefficient::Slope(k) => k * alpha,
            Coefficient::Mach(t) => t.linear_near(mach, &hints[0]),
            Coefficient::MachAlpha { table, symmetric } => {
                if *symmetric {
                    let v = table.bilinear_near(mach, alpha.abs(), hints);
                    if odd && alpha < 0.0 {
                        -v
                    } else {
                        v
                    }
                } else {
                    table.bilinear_near(mach, alpha, hints)
                }
            }
        }
    }
}

impl Aero {
    /// Drag and lift (N) at dynamic pressure q, Mach, alpha (rad) and mass (for ballistic
    /// coefficients); table searches start from `hints`'.
    pub fn forces(
        &self,
        q: f64,
        mach: f64,
        alpha: f64,
        mass_kg: f64,
        hints: &AeroHints,
    ) -> (f64, f64) {
        let qs = q * self.reference_area_m2;
        match &self.model {
            AeroModel::DragLift { cd, cl } => (
                qs * cd.at(mach, alpha, false, &hints.drag),
                qs * cl.at(mach, alpha, true, &hints.lift),
            ),
            AeroModel::AxialNormal { ca, cn } => {
                let (ca, cn) = (
                    ca.at(mach, alpha, false, &hints.drag),
                    cn.at(mach, alpha, true, &hints.lift),
                );
                let (s, c) = alpha.sin_cos();
                // Body to wind axes: CD = CA cos a + CN sin a, CL = CN cos a - CA sin a.
                (qs * (ca * c + cn * s), qs * (cn * c - ca * s))
            }
            AeroModel::Ballistic { beta_kg_m2 } => (q * mass_kg / beta_kg_m2, 0.0),
        }
    }
}

/// A mass dropped at some phase (fairing, interstage, adaptor).
#[derive(Debug, Clone, PartialEq)]
pub struct Jettisonable {
    pub name: String,
    pub mass_kg: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    pub stages: Vec<Stage>,
    pub jettisonables: Vec<Jettisonable>,
    pub payload_mass_kg: f64,
}

impl Vehicle {
    /// Lift-off mass: payload, every stage loaded, every jettisonable mass.
    pub fn initial_mass(&self) -> f64 {
        self.payload_mass_kg
            + self
                .stages
                .iter()
                .map(|s| s.dry_mass_kg + s.propellant_mass_kg)
                .sum::<f64>()
            + self.jettisonables.iter().map(|j| j.mass_kg).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v2_engine() -> Engine {
        Engine::new(
            ThrustCurve::Constant(311_800.0),
            ThrustCurve::Constant(239.0),
            0.46439,
            1.0,
            1.0,
        )
    }

    #[test]
    fn v2_mass_flow_matches_seed() {
        // Seed 000 V2 thrust model: mdot 133.032 kg/s.
        assert!((v2_engine().mass_flow(0.0) - 133.032).abs() < 1e-3);
    }

    #[test]
    fn axial_normal_coefficients_rotate_into_drag_and_lift() {
        // Body to wind axes by the angle of attack: D = q S (CA cos a + CN sin a),
        // L = q S (CN cos a - CA sin a) (e.g. Anderson, Fundamentals of Aerodynamics, sec. 1.5).
        let aero = Aero {
            reference_area_m2: 2.0,
            model: AeroModel::AxialNormal {
                ca: Coefficient::Constant(0.3),
                cn: Coefficient::Slope(2.0),
            },
        };
        let a = 0.1_f64;
        let (d, l) = aero.forces(1000.0, 1.5, a, 1.0, &AeroHints::default());
        let (ca, cn) = (0.3, 2.0 * a);
        assert!((d - 2000.0 * (ca * a.cos() + cn * a.sin())).abs() < 1e-9);
        assert!((l - 2000.0 * (cn * a.cos() - ca * a.sin())).abs() < 1e-9);
        // Symmetric tables mirror: CN is odd, CA even in alpha.
        let (d2, l2) = aero.forces(1000.0, 1.5, -a, 1.0, &AeroHints::default());
        assert!((d2 - d).abs() < 1e-9 && (l2 + l).abs() < 1e-9);
    }

    #[test]
    fn burn_time_inverts_propellant_burned() {
        let table = Table1::new(vec![0.0, 10.0, 20.0], vec![1.0e5, 2.0e5, 5.0e4]).unwrap();
        let e = Engine::new(
            ThrustCurve::Table(table),
            ThrustCurve::Constant(250.0),
            0.0,
            1.0,
            1.0,
        );
        // Trapezoid of a piecewise-linear thrust curve over the first segment: 1.5e6 N s / (g0 Isp).
        let exact = 1.5e6 / (G0 * 250.0);
        assert!((e.propellant_burned(10.0, 1.0) - exact).abs() < 1e-9 * exact);
        for &t in &[3.0, 10.0, 17.5, 25.0] {
            let m = e.propellant_burned(t, 1.0);
            assert!((e.burn_time_for(m, 1.0) - t).abs() < 1e-6);
        }
    }
}
