//! `[earth]`, `[atmosphere]`, `[wind]`: the environment the flight passes through.

use super::checks::{finite, invalid, positive, table, Invalid};
use crate::atmosphere::{Atmosphere, AtmosphereTable};
use crate::dynamics::Wind;
use crate::earth::{Earth, Shape};
use serde::Deserialize;

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EarthModel {
    Spherical,
    Wgs84,
    Flat,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarthConfig {
    pub model: EarthModel,
    pub radius_m: Option<f64>,
    pub equatorial_radius_m: Option<f64>,
    pub polar_radius_m: Option<f64>,
    pub mu_m3_s2: Option<f64>,
    pub rotation_rad_s: Option<f64>,
    #[serde(default)]
    pub j2: f64,
    pub gravity_m_s2: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AtmosphereModel {
    #[default]
    Us1976,
    Exponential,
    Table,
    Vacuum,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AtmosphereConfig {
    #[serde(default)]
    pub model: AtmosphereModel,
    pub density0_kg_m3: Option<f64>,
    pub scale_height_m: Option<f64>,
    pub speed_of_sound_m_s: Option<f64>,
    pub altitude_m: Option<Vec<f64>>,
    pub density_kg_m3: Option<Vec<f64>>,
    pub pressure_pa: Option<Vec<f64>>,
    pub temperature_k: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindConfig {
    pub altitude_m: Vec<f64>,
    pub speed_m_s: Vec<f64>,
    pub from_azimuth_deg: Vec<f64>,
}

impl EarthConfig {
    pub(crate) fn build(&self) -> Result<Earth, Invalid> {
        let mu_m3_s2 = positive("earth.mu_m3_s2", self.mu_m3_s2.unwrap_or(3.986004418e14))?;
        let j2 = finite("earth.j2", self.j2)?;
        let rotation = self
            .rotation_rad_s
            .map(|w| finite("earth.rotation_rad_s", w))
            .transpose()?;
        let forbid = |key: &str, v: Option<f64>, why: &str| match v {
            Some(_) => Err(invalid(format!("earth.{key}"), why.to_string())),
            None => Ok(()),
        };
        let shape = match self.model {
            EarthModel::Spherical => {
                forbid(
                    "equatorial_radius_m",
                    self.equatorial_radius_m,
                    "belongs to model = \"wgs84\"; use radius_m",
                )?;
                forbid(
                    "polar_radius_m",
                    self.polar_radius_m,
                    "belongs to model = \"wgs84\"; use radius_m",
                )?;
                forbid(
                    "gravity_m_s2",
                    self.gravity_m_s2,
                    "belongs to model = \"flat\"",
                )?;
                Shape::Spherical {
                    radius_m: positive(
                        "earth.radius_m",
                        self.radius_m
                            .ok_or_else(|| invalid("earth", "missing key `radius_m`"))?,
                    )?,
                }
            }
            EarthModel::Wgs84 => {
                forbid(
                    "radius_m",
                    self.radius_m,
                    "belongs to model = \"spherical\"; use equatorial_radius_m",
                )?;
                forbid(
                    "gravity_m_s2",
                    self.gravity_m_s2,
                    "belongs to model = \"flat\"",
                )?;
                // WGS-84: a = 6378137 m, 1/f = 298.257223563 (NIMA TR8350.2).
                let a = positive(
                    "earth.equatorial_radius_m",
                    self.equatorial_radius_m.unwrap_or(6_378_137.0),
                )?;
                let b = positive(
                    "earth.polar_radius_m",
                    self.polar_radius_m
                        .unwrap_or(6_378_137.0 * (1.0 - 1.0 / 298.257223563)),
                )?;
                if b > a {
                    return Err(invalid(
                        "earth.polar_radius_m",
                        "must not exceed equatorial_radius_m",
                    ));
                }
                Shape::Oblate {
                    equatorial_radius_m: a,
                    polar_radius_m: b,
                }
            }
            EarthModel::Flat => {
                if rotation.is_some_and(|w| w != 0.0) || j2 != 0.0 {
                    return Err(invalid("earth", "a flat earth neither rotates nor has J2"));
                }
                Shape::Flat {
                    radius_m: positive("earth.radius_m", self.radius_m.unwrap_or(6_378_137.0))?,
                    gravity_m_s2: positive(
                        "earth.gravity_m_s2",
                        self.gravity_m_s2.unwrap_or(crate::earth::G0),
                    )?,
                }
            }
        };
        let rotation_rad_s = match self.model {
            EarthModel::Flat => 0.0,
            // IERS mean rotation rate, as in NESC TM-2015-218675 Table 73.
            _ => rotation.unwrap_or(7.292115e-5),
        };
        Ok(Earth {
            shape,
            mu_m3_s2,
            rotation_rad_s,
            j2,
        })
    }
}

impl AtmosphereConfig {
    pub(crate) fn build(&self) -> Result<Atmosphere, Invalid> {
        let k = |s: &str| format!("atmosphere.{s}");
        let need = |name: &str, v: Option<f64>| {
            v.ok_or_else(|| invalid("atmosphere", format!("model needs `{name}`")))
        };
        match self.model {
            AtmosphereModel::Us1976 => Ok(Atmosphere::Us1976),
            AtmosphereModel::Vacuum => Ok(Atmosphere::Vacuum),
            AtmosphereModel::Exponential => Ok(Atmosphere::Exponential {
                density0_kg_m3: positive(
                    &k("density0_kg_m3"),
                    need("density0_kg_m3", self.density0_kg_m3)?,
                )?,
                scale_height_m: positive(
                    &k("scale_height_m"),
                    need("scale_height_m", self.scale_height_m)?,
                )?,
                speed_of_sound_m_s: positive(
                    &k("speed_of_sound_m_s"),
                    self.speed_of_sound_m_s.unwrap_or(340.294),
                )?,
            }),
            AtmosphereModel::Table => {
                let col = |name: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>, Invalid> {
                    let v = v.clone().ok_or_else(|| {
                        invalid("atmosphere", format!("model = \"table\" needs `{name}`"))
                    })?;
                    for (i, x) in v.iter().enumerate() {
                        finite(&format!("atmosphere.{name}[{i}]"), *x)?;
                    }
                    Ok(v)
                };
                let h = col("altitude_m", &self.altitude_m)?;
                let rho = col("density_kg_m3", &self.density_kg_m3)?;
                let p = col("pressure_pa", &self.pressure_pa)?;
                let t = col("temperature_k", &self.temperature_k)?;
                for (name, len) in [
                    ("density_kg_m3", rho.len()),
                    ("pressure_pa", p.len()),
                    ("temperature_k", t.len()),
                ] {
                    if len != h.len() {
                        return Err(invalid(
                            k(name),
                            format!("has {len} values but altitude_m has {}", h.len()),
                        ));
                    }
                }
                AtmosphereTable::new(h, rho, p, t)
                    .map(Atmosphere::Table)
                    .map_err(|e| invalid("atmosphere", e.to_string()))
            }
        }
    }
}

impl WindConfig {
    pub(crate) fn build(&self) -> Result<Wind, Invalid> {
        let az: Vec<f64> = self
            .from_azimuth_deg
            .iter()
            .map(|d| d.to_radians())
            .collect();
        Ok(Wind {
            speed_m_s: table(
                "wind.altitude_m",
                "wind.speed_m_s",
                &self.altitude_m,
                &self.speed_m_s,
            )?,
            from_azimuth_rad: table(
                "wind.altitude_m",
                "wind.from_azimuth_deg",
                &self.altitude_m,
                &az,
            )?,
        })
    }
}
