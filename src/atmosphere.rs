//! Atmosphere models: U.S. Standard Atmosphere 1976, exponential, user table, vacuum
//! (docs/physics.md §4).
//!
//! "USSA76" below is U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562, NASA-TM-X-74335);
//! equation and table numbers refer to it. SI units throughout.

use std::sync::LazyLock;

use crate::interp::{bracket, hermite, pchip_slopes, Hint, Table1, TableError};

/// Local air properties.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AirState {
    pub density_kg_m3: f64,
    pub pressure_pa: f64,
    pub temperature_k: f64,
    pub speed_of_sound_m_s: f64,
}

/// Standard sea-level gravity g0, m/s^2 (USSA76 Table 2).
const G0: f64 = 9.80665;
/// Universal gas constant R*, J/(mol K) (USSA76 Table 2).
const R_STAR: f64 = 8.31432;
/// Sea-level mean molar mass M0, kg/mol (USSA76 Table 2).
const M0: f64 = 0.0289644;
/// Ratio of specific heats (USSA76 Table 2).
const GAMMA: f64 = 1.4;
/// Effective Earth radius r0 for gravity and geopotential, m (USSA76 Table 2).
const R0: f64 = 6_356_766.0;
/// Sea-level temperature T0, K (USSA76 Table 2).
const T0: f64 = 288.15;

/// Lowest altitude of the standard; lower inputs are clamped to it.
const Z_MIN_M: f64 = -5_000.0;
/// Geometric altitude where the homosphere ends (Z7).
const Z7_M: f64 = 86_000.0;
/// Top of the standard; above it pressure decays at the 1000 km scale height.
const Z_TOP_M: f64 = 1_000_000.0;

/// One layer of the molecular-scale temperature profile below 86 km.
struct Layer {
    /// Base geopotential height H_b, m'.
    base_m: f64,
    /// Molecular-scale temperature T_M,b at the base, K.
    base_temperature_k: f64,
    /// Pressure P_b at the base, Pa.
    base_pressure_pa: f64,
    /// Gradient L_M,b, K/m'.
    lapse_k_per_m: f64,
}

/// USSA76 Table 4 layers; base pressures from eq. 33a/33b chained up from 101325 Pa
/// (checked by the unit test `base_pressures_follow_from_hydrostatics`).
const LAYERS: [Layer; 7] = [
    Layer {
        base_m: 0.0,
        base_temperature_k: 288.15,
        base_pressure_pa: 101_325.0,
        lapse_k_per_m: -0.0065,
    },
    Layer {
        base_m: 11_000.0,
        base_temperature_k: 216.65,
        base_pressure_pa: 22_632.063_973_462_92,
        lapse_k_per_m: 0.0,
    },
    Layer {
        base_m: 20_000.0,
        base_temperature_k: 216.65,
        base_pressure_pa: 5_474.888_669_677_776,
        lapse_k_per_m: 0.001,
    },
    Layer {
        base_m: 32_000.0,
        base_temperature_k: 228.65,
        base_pressure_pa: 868.018_684_755_228_3,
        lapse_k_per_m: 0.0028,
    },
    Layer {
        base_m: 47_000.0,
        base_temperature_k: 270.65,
        base_pressure_pa: 110.906_305_554_965_98,
        lapse_k_per_m: 0.0,
    },
    Layer {
        base_m: 51_000.0,
        base_temperature_k: 270.65,
        base_pressure_pa: 66.938_873_118_687_33,
        lapse_k_per_m: -0.0028,
    },
    Layer {
        base_m: 71_000.0,
        base_temperature_k: 214.65,
        base_pressure_pa: 3.956_420_428_040_730_5,
        lapse_k_per_m: -0.002,
    },
];

/// Molar-mass ratio M/M0 at 80.0, 80.5, ..., 86.0 km geometric (USSA76 Table 8).
const MOLAR_MASS_RATIO_80_86: [f64; 13] = [
    1.000000, 0.999996, 0.999989, 0.999971, 0.999941, 0.999909, 0.999870, 0.999829, 0.999786,
    0.999741, 0.999694, 0.999641, 0.999579,
];
/// First altitude of Table 8, m.
const RATIO_START_M: f64 = 80_000.0;
/// Row spacing of Table 8, m.
const RATIO_STEP_M: f64 = 500.0;

/// (geometric altitude km, pressure Pa, density kg/m^3) from USSA76 Table I, 93 to 1000 km, as
/// transcribed in PDAS atmos76.f90 (R. L. Carmichael, Public Domain Aeronautical Software),
/// subroutine UpperAtmosphere. The 86 km row is taken from the homosphere model instead.
const THERMOSPHERE_ROWS: [(f64, f64, f64); 22] = [
    (93.0, 1.0801e-1, 1.9997e-6),
    (100.0, 3.2011e-2, 5.6041e-7),
    (107.0, 1.0751e-2, 1.6426e-7),
    (114.0, 4.4473e-3, 4.9752e-8),
    (121.0, 2.3402e-3, 1.9768e-8),
    (128.0, 1.4183e-3, 9.7173e-9),
    (135.0, 9.3572e-4, 5.4652e-9),
    (142.0, 6.5297e-4, 3.3580e-9),
    (150.0, 4.5422e-4, 2.0757e-9),
    (160.0, 3.0397e-4, 1.2332e-9),
    (170.0, 2.1212e-4, 7.8155e-10),
    (180.0, 1.5273e-4, 5.1944e-10),
    (190.0, 1.1267e-4, 3.5808e-10),
    (200.0, 8.4743e-5, 2.5409e-10),
    (250.0, 2.4767e-5, 6.0732e-11),
    (300.0, 8.7704e-6, 1.9160e-11),
    (400.0, 1.4518e-6, 2.8031e-12),
    (500.0, 3.0236e-7, 5.2159e-13),
    (600.0, 8.2130e-8, 1.1369e-13),
    (700.0, 3.1908e-8, 3.0698e-14),
    (800.0, 1.7036e-8, 1.1361e-14),
    (1000.0, 7.5138e-9, 3.5614e-15),
];

/// U.S. Standard Atmosphere 1976 at geometric altitude z (m).
///
/// * -5 km to 86 km: the seven geopotential layers in closed form; temperature is the kinetic
///   temperature T = T_M M/M0 with M/M0 from Table 8 (exactly 1 below 80 km).
/// * 86 km to 1000 km: kinetic temperature from the standard's defining profile; ln p by cubic
///   Hermite interpolation of Table I with hydrostatic slopes d(ln p)/dz = -g rho / p; mean
///   molar mass M = rho R* T / p by PCHIP between rows; rho = p M / (R* T). Table I rows are
///   reproduced exactly; between rows the error is about 0.3 % or less.
/// * Above 1000 km: isothermal at T(1000 km), M fixed, pressure and density decaying
///   exponentially with the 1000 km pressure scale height (about 290 km).
/// * Below -5 km: the -5 km state.
///
/// Speed of sound is sqrt(gamma R* T / M) with gamma = 1.4 at all heights: the standard's
/// eq. 50 below 86 km (where T/M = T_M/M0) and the same formula with the mean molar mass above.
/// Pressure, density and speed of sound are continuous at 86 km; temperature jumps by
/// 5e-7 relative there (rounding of Table 8 and of T7 in the standard).
#[inline]
pub fn us1976(geometric_altitude_m: f64) -> AirState {
    us1976_near(geometric_altitude_m, &Hint::default())
}

/// [`us1976`], the layer (or Table I interval) search starting from `hint`'s.
#[inline]
pub fn us1976_near(geometric_altitude_m: f64, hint: &Hint) -> AirState {
    if geometric_altitude_m < Z7_M {
        homosphere(geometric_altitude_m, hint)
    } else {
        thermosphere(geometric_altitude_m, hint)
    }
}

/// Index of the layer holding geopotential height h: the last whose base is at or below h
/// (the first below its base); tries `hint`'s first.
fn layer_index(h: f64, hint: &Hint) -> usize {
    let k = hint.get();
    let top = LAYERS.len() - 1;
    let index = if k <= top && LAYERS[k].base_m <= h && (k == top || h < LAYERS[k + 1].base_m) {
        k
    } else {
        LAYERS.partition_point(|l| l.base_m <= h).saturating_sub(1)
    };
    hint.set(index);
    index
}

/// USSA76 below 86 km (input clamped at -5 km).
fn homosphere(geometric_altitude_m: f64, hint: &Hint) -> AirState {
    let z = if geometric_altitude_m < Z_MIN_M {
        Z_MIN_M
    } else {
        geometric_altitude_m
    };
    let h = geopotential_height(z);
    let layer = &LAYERS[layer_index(h, hint)];
    let t_m = molecular_scale_temperature(layer, h);
    let p = layer_pressure(layer, h, t_m);
    AirState {
        density_kg_m3: ideal_gas_density(p, M0, t_m),
        pressure_pa: p,
        temperature_k: t_m * molar_mass_ratio(z),
        speed_of_sound_m_s: speed_of_sound(t_m, M0),
    }
}

/// Geopotential height H (m') from geometric altitude z (m).
fn geopotential_height(z: f64) -> f64 {
    // USSA76 eq. 18: H = r0 Z / (r0 + Z).
    R0 * z / (R0 + z)
}

/// Acceleration of gravity at geometric altitude z (m).
fn gravity(z: f64) -> f64 {
    // USSA76 eq. 17: g = g0 (r0 / (r0 + Z))^2.
    let ratio = R0 / (R0 + z);
    G0 * ratio * ratio
}

/// Molecular-scale temperature T_M in a layer at geopotential height h.
fn molecular_scale_temperature(layer: &Layer, h: f64) -> f64 {
    // USSA76 eq. 23: T_M = T_M,b + L_M,b (H - H_b).
    layer.base_temperature_k + layer.lapse_k_per_m * (h - layer.base_m)
}

/// Hydrostatic pressure in a layer at geopotential height h with temperature t_m there.
fn layer_pressure(layer: &Layer, h: f64, t_m: f64) -> f64 {
    let g0_m0_over_r = G0 * M0 / R_STAR;
    if layer.lapse_k_per_m == 0.0 {
        // USSA76 eq. 33b: P = P_b exp(-g0 M0 (H - H_b) / (R* T_M,b)).
        layer.base_pressure_pa
            * (-g0_m0_over_r * (h - layer.base_m) / layer.base_temperature_k).exp()
    } else {
        // USSA76 eq. 33a: P = P_b (T_M,b / T_M)^(g0 M0 / (R* L_M,b)).
        layer.base_pressure_pa
            * (layer.base_temperature_k / t_m).powf(g0_m0_over_r / layer.lapse_k_per_m)
    }
}

/// Density of an ideal gas of molar mass m at pressure p and temperature t.
fn ideal_gas_density(p: f64, molar_mass: f64, t: f64) -> f64 {
    // USSA76 eq. 42: rho = M P / (R* T).
    molar_mass * p / (R_STAR * t)
}

/// Speed of sound in an ideal gas of molar mass m at temperature t.
fn speed_of_sound(t: f64, molar_mass: f64) -> f64 {
    // USSA76 eq. 50: C_s = (gamma R* T / M)^(1/2).
    (GAMMA * R_STAR * t / molar_mass).sqrt()
}

/// M/M0 at geometric altitude z: 1 below 80 km, Table 8 linearly interpolated to 86 km.
fn molar_mass_ratio(z: f64) -> f64 {
    if z <= RATIO_START_M {
        return 1.0;
    }
    let last = MOLAR_MASS_RATIO_80_86.len() - 1;
    let position = ((z - RATIO_START_M) / RATIO_STEP_M).min(last as f64);
    // `position` is in (0, last]; the cast truncates towards zero.
    let i = (position as usize).min(last - 1);
    let t = position - i as f64;
    let r = &MOLAR_MASS_RATIO_80_86;
    r[i] + t * (r[i + 1] - r[i])
}

/// Kinetic temperature above 86 km geometric (z in m).
fn kinetic_temperature(z: f64) -> f64 {
    // USSA76 sec. 1.2.5 constants: T7 at 86 km, ellipse centre Tc, A, a; gradient L_K,9; T_inf, lambda.
    const T7: f64 = 186.8673;
    const Z8_M: f64 = 91_000.0;
    const TC: f64 = 263.1905;
    const A: f64 = -76.3232;
    const SMALL_A_M: f64 = -19_942.9;
    const Z9_M: f64 = 110_000.0;
    const T9: f64 = 240.0;
    const LK9: f64 = 0.012;
    const Z10_M: f64 = 120_000.0;
    const T10: f64 = 360.0;
    const T_INF: f64 = 1000.0;
    const LAMBDA_PER_M: f64 = 1.875e-5;
    if z <= Z8_M {
        // USSA76 eq. 25: isothermal from 86 to 91 km.
        T7
    } else if z <= Z9_M {
        // USSA76 eq. 27: T = Tc + A [1 - ((Z - Z8)/a)^2]^(1/2).
        let x = (z - Z8_M) / SMALL_A_M;
        TC + A * (1.0 - x * x).max(0.0).sqrt()
    } else if z <= Z10_M {
        // USSA76 eq. 29: T = T9 + L_K,9 (Z - Z9).
        T9 + LK9 * (z - Z9_M)
    } else {
        // USSA76 eq. 31: T = T_inf - (T_inf - T10) exp(-lambda xi), xi = (Z - Z10)(r0 + Z10)/(r0 + Z).
        let xi = (z - Z10_M) * (R0 + Z10_M) / (R0 + z);
        T_INF - (T_INF - T10) * (-LAMBDA_PER_M * xi).exp()
    }
}

/// Knots of the thermosphere model (86 km and the Table I rows above it).
struct Thermosphere {
    z_m: Vec<f64>,
    ln_p: Vec<f64>,
    dln_p_dz: Vec<f64>,
    molar_mass: Vec<f64>,
    dmolar_mass_dz: Vec<f64>,
    /// Kinetic temperature at the top of the standard, held above it.
    top_temperature_k: f64,
}

/// Built once from the constant rows; the 86 km knot is the homosphere value there.
static THERMOSPHERE: LazyLock<Thermosphere> = LazyLock::new(|| {
    let base = homosphere(Z7_M, &Hint::default());
    let rows: Vec<(f64, f64, f64)> = std::iter::once((Z7_M, base.pressure_pa, base.density_kg_m3))
        .chain(
            THERMOSPHERE_ROWS
                .iter()
                .map(|&(z_km, p, rho)| (z_km * 1000.0, p, rho)),
        )
        .collect();
    let z_m: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let molar_mass: Vec<f64> = rows
        .iter()
        .map(|&(z, p, rho)| rho * R_STAR * kinetic_temperature(z) / p)
        .collect();
    let dmolar_mass_dz = pchip_slopes(&z_m, &molar_mass);
    Thermosphere {
        ln_p: rows.iter().map(|r| r.1.ln()).collect(),
        // USSA76 eq. 33a differential form dP/dZ = -g rho, divided by P.
        dln_p_dz: rows
            .iter()
            .map(|&(z, p, rho)| -gravity(z) * rho / p)
            .collect(),
        z_m,
        molar_mass,
        dmolar_mass_dz,
        top_temperature_k: kinetic_temperature(Z_TOP_M),
    }
});

/// USSA76 at and above 86 km (see [`us1976`]).
fn thermosphere(z: f64, hint: &Hint) -> AirState {
    let th = &*THERMOSPHERE;
    let b = bracket(&th.z_m, z, hint);
    let (ln_p, molar_mass) = if b.lo == b.hi {
        // At a clamped end: exponential decay with the end knot's scale height.
        (
            th.ln_p[b.lo] + th.dln_p_dz[b.lo] * (z - th.z_m[b.lo]),
            th.molar_mass[b.lo],
        )
    } else {
        let h = th.z_m[b.hi] - th.z_m[b.lo];
        (
            hermite(
                b.t,
                h,
                [th.ln_p[b.lo], th.ln_p[b.hi]],
                [th.dln_p_dz[b.lo], th.dln_p_dz[b.hi]],
            ),
            hermite(
                b.t,
                h,
                [th.molar_mass[b.lo], th.molar_mass[b.hi]],
                [th.dmolar_mass_dz[b.lo], th.dmolar_mass_dz[b.hi]],
            ),
        )
    };
    let t = if z > Z_TOP_M {
        th.top_temperature_k
    } else {
        kinetic_temperature(z)
    };
    let p = ln_p.exp();
    AirState {
        density_kg_m3: ideal_gas_density(p, molar_mass, t),
        pressure_pa: p,
        temperature_k: t,
        speed_of_sound_m_s: speed_of_sound(t, molar_mass),
    }
}

/// Why an [`AtmosphereTable`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AtmosphereTableError {
    /// A column failed table validation; its `x` is the altitude column.
    #[error("{column} column: {source}")]
    Column {
        column: &'static str,
        source: TableError,
    },
    #[error("density must be >= 0 (row {index}: {value:?} kg/m^3)")]
    NegativeDensity { index: usize, value: f64 },
    #[error("pressure must be >= 0 (row {index}: {value:?} Pa)")]
    NegativePressure { index: usize, value: f64 },
    #[error("temperature must be > 0 (row {index}: {value:?} K)")]
    NonPositiveTemperature { index: usize, value: f64 },
}

/// User atmosphere: density, pressure and temperature against geometric altitude.
///
/// Density and pressure are interpolated log-linearly (linearly next to a zero), temperature
/// linearly; all are clamped to the end rows outside the table. Speed of sound is
/// sqrt(gamma R* T / M0) with the sea-level molar mass.
#[derive(Debug, Clone, PartialEq)]
pub struct AtmosphereTable {
    density: Table1,
    pressure: Table1,
    temperature: Table1,
}

impl AtmosphereTable {
    /// Validates and builds the table: at least one row, altitudes finite and strictly
    /// increasing, columns of equal length, density and pressure finite and >= 0,
    /// temperature finite and > 0.
    pub fn new(
        geometric_altitude_m: Vec<f64>,
        density_kg_m3: Vec<f64>,
        pressure_pa: Vec<f64>,
        temperature_k: Vec<f64>,
    ) -> Result<Self, AtmosphereTableError> {
        let column = |column: &'static str, values: Vec<f64>| {
            Table1::new(geometric_altitude_m.clone(), values)
                .map_err(|source| AtmosphereTableError::Column { column, source })
        };
        let density = column("density", density_kg_m3)?;
        let pressure = column("pressure", pressure_pa)?;
        let temperature = column("temperature", temperature_k)?;
        if let Some((index, &value)) = density.y().iter().enumerate().find(|(_, v)| **v < 0.0) {
            return Err(AtmosphereTableError::NegativeDensity { index, value });
        }
        if let Some((index, &value)) = pressure.y().iter().enumerate().find(|(_, v)| **v < 0.0) {
            return Err(AtmosphereTableError::NegativePressure { index, value });
        }
        if let Some((index, &value)) = temperature.y().iter().enumerate().find(|(_, v)| **v <= 0.0)
        {
            return Err(AtmosphereTableError::NonPositiveTemperature { index, value });
        }
        Ok(Self {
            density,
            pressure,
            temperature,
        })
    }

    /// Air state at geometric altitude z (m).
    pub fn at(&self, geometric_altitude_m: f64) -> AirState {
        self.at_near(geometric_altitude_m, &Hint::default())
    }

    /// [`AtmosphereTable::at`], the searches starting from `hint`'s interval (the columns
    /// share their altitudes, so one hint serves all three).
    pub fn at_near(&self, geometric_altitude_m: f64, hint: &Hint) -> AirState {
        let t = self.temperature.linear_near(geometric_altitude_m, hint);
        AirState {
            density_kg_m3: self.density.log_linear_near(geometric_altitude_m, hint),
            pressure_pa: self.pressure.log_linear_near(geometric_altitude_m, hint),
            temperature_k: t,
            speed_of_sound_m_s: speed_of_sound(t, M0),
        }
    }
}

/// Atmosphere model used by the propagator.
#[derive(Debug, Clone, PartialEq)]
pub enum Atmosphere {
    /// U.S. Standard Atmosphere 1976, see [`us1976`].
    Us1976,
    /// rho = rho0 exp(-z/H), vacuum pressure (p = 0) as in textbook/benchmark problems;
    /// constant speed of sound as given, temperature T = a^2 M0 / (gamma R*) to match it.
    Exponential {
        density0_kg_m3: f64,
        scale_height_m: f64,
        speed_of_sound_m_s: f64,
    },
    /// User table against geometric altitude, see [`AtmosphereTable`].
    Table(AtmosphereTable),
    /// No air: zero density and pressure. Temperature and speed of sound are the sea-level
    /// standard values, only so that a Mach number computed from them stays finite.
    Vacuum,
}

impl Atmosphere {
    /// Air state at geometric altitude z (m).
    pub fn at(&self, geometric_altitude_m: f64) -> AirState {
        self.at_near(geometric_altitude_m, &Hint::default())
    }

    /// [`Atmosphere::at`], table searches starting from `hint`'s interval.
    #[inline]
    pub fn at_near(&self, geometric_altitude_m: f64, hint: &Hint) -> AirState {
        match self {
            Self::Us1976 => us1976_near(geometric_altitude_m, hint),
            Self::Exponential {
                density0_kg_m3,
                scale_height_m,
                speed_of_sound_m_s,
            } => AirState {
                density_kg_m3: exponential_density(
                    *density0_kg_m3,
                    *scale_height_m,
                    geometric_altitude_m,
                ),
                pressure_pa: 0.0,
                temperature_k: temperature_for_speed_of_sound(*speed_of_sound_m_s),
                speed_of_sound_m_s: *speed_of_sound_m_s,
            },
            Self::Table(table) => table.at_near(geometric_altitude_m, hint),
            Self::Vacuum => AirState {
                density_kg_m3: 0.0,
                pressure_pa: 0.0,
                temperature_k: T0,
                speed_of_sound_m_s: speed_of_sound(T0, M0),
            },
        }
    }
}

/// Isothermal exponential density profile.
fn exponential_density(density0: f64, scale_height: f64, z: f64) -> f64 {
    // Barometric formula: rho = rho0 exp(-z / H).
    density0 * (-z / scale_height).exp()
}

/// Temperature of sea-level-composition air with speed of sound a.
fn temperature_for_speed_of_sound(a: f64) -> f64 {
    // USSA76 eq. 50 solved for T: T = a^2 M0 / (gamma R*).
    a * a * M0 / (GAMMA * R_STAR)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn base_pressures_follow_from_hydrostatics() {
        for pair in LAYERS.windows(2) {
            let (below, above) = (&pair[0], &pair[1]);
            let t_top = molecular_scale_temperature(below, above.base_m);
            assert_relative_eq!(t_top, above.base_temperature_k, max_relative = 1e-14);
            assert_relative_eq!(
                layer_pressure(below, above.base_m, t_top),
                above.base_pressure_pa,
                max_relative = 1e-13
            );
        }
    }

    #[test]
    fn layers_are_sorted() {
        assert!(LAYERS.windows(2).all(|w| w[0].base_m < w[1].base_m));
        assert!(THERMOSPHERE_ROWS.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(THERMOSPHERE_ROWS[0].0 * 1000.0 > Z7_M);
    }

    #[test]
    fn molar_mass_ratio_follows_table_8() {
        assert_eq!(molar_mass_ratio(50_000.0), 1.0);
        assert_eq!(molar_mass_ratio(80_000.0), 1.0);
        assert_relative_eq!(molar_mass_ratio(83_000.0), 0.999870, max_relative = 1e-15);
        assert_relative_eq!(
            molar_mass_ratio(83_250.0),
            0.5 * (0.999870 + 0.999829),
            max_relative = 1e-15
        );
        assert_eq!(molar_mass_ratio(86_000.0), 0.999579);
        assert_eq!(molar_mass_ratio(90_000.0), 0.999579);
    }

    #[test]
    fn kinetic_temperature_matches_defining_points() {
        // USSA76 Table 5 / sec. 1.2.5: T7, T9, T10, and T at 500 km (999.2356 K).
        assert_eq!(kinetic_temperature(86_000.0), 186.8673);
        assert_eq!(kinetic_temperature(91_000.0), 186.8673);
        // The ellipse's rounded constants give 239.99973 K at 110 km.
        assert_relative_eq!(kinetic_temperature(110_000.0), 240.0, max_relative = 2e-6);
        assert_relative_eq!(kinetic_temperature(120_000.0), 360.0, max_relative = 1e-12);
        assert_relative_eq!(
            kinetic_temperature(500_000.0),
            999.2356,
            max_relative = 1e-7
        );
        // Continuous at the segment joins, to the standard's rounding (2.7e-4 K at 110 km).
        for z in [91_000.0, 110_000.0, 120_000.0] {
            assert_relative_eq!(
                kinetic_temperature(z - 1e-6),
                kinetic_temperature(z + 1e-6),
                max_relative = 2e-6
            );
        }
    }

    #[test]
    fn thermosphere_slope_matches_homosphere_at_86_km() {
        // d(ln p)/dz just below 86 km equals the hydrostatic knot slope used above.
        let dz = 0.01;
        let below = (homosphere(Z7_M, &Hint::default()).pressure_pa.ln()
            - homosphere(Z7_M - dz, &Hint::default()).pressure_pa.ln())
            / dz;
        assert_relative_eq!(below, THERMOSPHERE.dln_p_dz[0], max_relative = 1e-6);
    }
}
