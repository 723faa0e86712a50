//! Warm starts from an earlier batch's optima, and the payload a problem carries.

use ascent::problem;
use std::collections::BTreeMap;
use std::path::Path;

/// The vehicle's payload mass: the optimum's when the payload is designed, else the file's (none
/// when the file does not give one).
pub(super) fn payload(p: &problem::Problem, optimum: Option<&[f64]>) -> Option<f64> {
    let designed = p.formulation.as_ref().and_then(|f| {
        f.design
            .variables
            .iter()
            .position(|v| v.target == ascent::design::Target::PayloadMass)
    });
    if let (Some(i), Some(x)) = (designed, optimum) {
        return x.get(i).copied();
    }
    let value: toml::Value = toml::from_str(&p.source).ok()?;
    problem::keypath::KeyPath::parse("vehicle.payload_mass_kg")?
        .lookup(&value)
        .and_then(problem::keypath::number)
}

/// Start the optimization from an earlier run's optimum (its `optimization.design`), when it has
/// the same design variables. Returns the starting design and the design by name, or why not.
pub(super) fn warm_start(
    p: &problem::Problem,
    dir: &Path,
) -> Result<(Vec<f64>, BTreeMap<String, f64>), String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|_| "no earlier summary.json".to_string())?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let design = json
        .get("optimization")
        .and_then(|o| o.get("design"))
        .and_then(|d| d.as_object())
        .ok_or("the earlier summary has no optimization.design")?;
    let f = p
        .formulation
        .as_ref()
        .ok_or("the problem has no [optimize] section")?;
    let names: Vec<&str> = f.design.variables.iter().map(|v| v.name.as_str()).collect();
    if names.len() != design.len() || names.iter().any(|n| !design.contains_key(*n)) {
        return Err("the design variables differ".into());
    }
    let x: Vec<f64> = names
        .iter()
        .map(|n| {
            design[*n]
                .as_f64()
                .filter(|v| v.is_finite())
                .ok_or(format!("design value {n} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let applied = names
        .iter()
        .map(|n| n.to_string())
        .zip(x.iter().copied())
        .collect();
    Ok((x, applied))
}
