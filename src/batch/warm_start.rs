//! Warm starts from an earlier batch's optima, and the payload a problem carries.

use ascent::optimizer::shooting::Shooting;
use ascent::problem;
use std::collections::BTreeMap;
use std::path::Path;

/// The vehicle's payload mass in a problem value tree.
pub(super) fn payload(value: &toml::Value) -> Option<f64> {
    match value.get("vehicle")?.get("payload_mass_kg")? {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Start the optimization from an earlier run's optimum: the old design written into the problem
/// at the variables' paths (and `initial` dropped so the written values are the starting guess).
/// Returns the re-parsed problem and the design applied, or why it was not.
pub(super) fn warm_start(
    p: &problem::Problem,
    dir: &Path,
) -> Result<(problem::Problem, BTreeMap<String, f64>), String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|_| "no earlier summary.json".to_string())?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let design = json
        .get("optimization")
        .and_then(|o| o.get("design"))
        .and_then(|d| d.as_object())
        .ok_or("the earlier summary has no optimization.design")?;
    let shooting = Shooting::new(p).map_err(|e| e.to_string())?;
    let names: Vec<&str> = shooting.variables.iter().map(|v| v.name.as_str()).collect();
    if names.len() != design.len() || names.iter().any(|n| !design.contains_key(*n)) {
        return Err("the design variables differ".into());
    }
    let x: Vec<f64> = names
        .iter()
        .map(|n| {
            design[*n]
                .as_f64()
                .ok_or(format!("design value {n} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let mut value = shooting.problem_value(&x);
    if let Some(vars) = value
        .get_mut("optimize")
        .and_then(|o| o.get_mut("variables"))
        .and_then(|v| v.as_array_mut())
    {
        for v in vars {
            if let Some(t) = v.as_table_mut() {
                t.remove("initial");
            }
        }
    }
    let text = toml::to_string(&value).map_err(|e| e.to_string())?;
    let problem = problem::parse(&text, &p.file).map_err(|e| e.to_string())?;
    let applied = names
        .iter()
        .map(|n| (n.to_string(), design[*n].as_f64().unwrap()))
        .collect();
    Ok((problem, applied))
}
