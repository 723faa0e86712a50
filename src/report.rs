//! A human-readable report of one run: one self-contained `report.html` (inline CSS and
//! SVG, nothing fetched from elsewhere) next to the plots as separate `.svg` files.

use crate::markup::escape;
use crate::output::{write_atomic, OutputError, Summary};
use serde_json::Value;
use std::fmt::Write;
use std::path::Path;

const STYLE: &str = "body{font-family:sans-serif;margin:2em auto;max-width:960px;color:#222}\
table{border-collapse:collapse;margin:0.5em 0 1.5em}\
th,td{border:1px solid #bbb;padding:3px 10px;text-align:left}\
td.n{text-align:right;font-variant-numeric:tabular-nums}\
th{background:#eee}tr.active td{background:#fde8e8;font-weight:bold}\
.ok{color:#176417}.bad{color:#a01818}\
figure{margin:1em 0}svg{max-width:100%;height:auto}figcaption{color:#555;font-size:90%}\
.pair{display:flex;flex-wrap:wrap;gap:1em}.pair figure{flex:1 1 440px;margin:0.5em 0}";

/// A number with `decimals` decimals, "n/a" when not finite.
fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "n/a".to_string()
    }
}

/// As [`fixed`], "n/a" for `None`.
fn opt_fixed(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "n/a".to_string(), |v| fixed(v, decimals))
}

/// A JSON value as table text.
fn json_text(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => "n/a".to_string(),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Number(n)) => {
            if n.is_i64() || n.is_u64() {
                n.to_string()
            } else {
                let x = n.as_f64().unwrap_or(f64::NAN);
                let a = x.abs();
                if a != 0.0 && !(1e-3..1e7).contains(&a) {
                    format!("{x:.6e}")
                } else {
                    let s = format!("{x:.8}");
                    s.trim_end_matches('0').trim_end_matches('.').to_string()
                }
            }
        }
        Some(other) => other.to_string(),
    }
}

fn row(out: &mut String, cells: &[&str], class: Option<&str>) {
    match class {
        Some(c) => {
            let _ = write!(out, "<tr class=\"{}\">", escape(c));
        }
        None => out.push_str("<tr>"),
    }
    for c in cells {
        let _ = write!(out, "<td>{}</td>", escape(c));
    }
    out.push_str("</tr>\n");
}

/// A row of quantity, value (right-aligned) and unit.
fn qrow(out: &mut String, name: &str, value: String, unit: &str) {
    let _ = writeln!(
        out,
        "<tr><td>{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
        escape(name),
        escape(&value),
        escape(unit)
    );
}

/// The SVG text ready to inline: no XML declaration, no namespace URL (HTML does not need it).
fn inline_svg(svg: &str) -> String {
    let mut s = svg.trim();
    if s.starts_with("<?xml") {
        s = s.find("?>").map(|i| s[i + 2..].trim_start()).unwrap_or(s);
    }
    s.replace(" xmlns=\"http://www.w3.org/2000/svg\"", "")
}

/// The report as one self-contained HTML page.
pub fn html(summary: &Summary, problem_description: &str, svgs: &[(String, String)]) -> String {
    let mut o = String::new();
    let name = escape(&summary.problem);
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>ascent report: {name}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
         <h1>{name}</h1>\n<p>{}</p>\n",
        escape(problem_description)
    );

    let ok = summary.status == "completed";
    let _ = writeln!(
        o,
        "<h2>Flight</h2>\n<p>Status: <b class=\"{}\">{}</b>{}</p>",
        if ok { "ok" } else { "bad" },
        escape(&summary.status),
        if summary.reason.is_empty() {
            String::new()
        } else {
            format!(" &mdash; {}", escape(&summary.reason))
        }
    );

    let f = &summary.final_state;
    o.push_str("<h3>Final state and orbit</h3>\n<table>\n<tr><th>quantity</th><th>value</th><th>unit</th></tr>\n");
    qrow(&mut o, "time", fixed(f.time_s, 3), "s");
    qrow(&mut o, "altitude", fixed(f.altitude_m * 1e-3, 3), "km");
    qrow(
        &mut o,
        "downrange (inertial)",
        fixed(f.downrange_m * 1e-3, 3),
        "km",
    );
    qrow(
        &mut o,
        "ground downrange",
        fixed(f.ground_downrange_m * 1e-3, 3),
        "km",
    );
    qrow(&mut o, "inertial speed", fixed(f.speed_m_s, 2), "m/s");
    qrow(
        &mut o,
        "flight-path angle",
        fixed(f.flight_path_angle_deg, 3),
        "deg",
    );
    qrow(&mut o, "mass", fixed(f.mass_kg, 2), "kg");
    qrow(&mut o, "semi-major axis", fixed(f.a_m * 1e-3, 3), "km");
    qrow(&mut o, "eccentricity", fixed(f.e, 6), "");
    qrow(
        &mut o,
        "apogee altitude",
        fixed(f.apogee_altitude_m * 1e-3, 3),
        "km",
    );
    qrow(
        &mut o,
        "perigee altitude",
        fixed(f.perigee_altitude_m * 1e-3, 3),
        "km",
    );
    // A quantity whose path limit applies only in some phases or above a gate is headlined
    // where the limit applies; its peak over the whole flight follows, labelled so.
    let limited = |q: &'static str| {
        summary.path_limits.iter().filter(move |l| {
            l.quantity == q && (l.phases.is_some() || l.while_q_above_pa.is_some())
        })
    };
    for l in limited("q_pa") {
        qrow(
            &mut o,
            &format!(
                "max dynamic pressure where its limit applies: {} (written rows, at {} s)",
                l.applies,
                opt_fixed(l.peak_time_s, 2)
            ),
            opt_fixed(l.peak.map(|v| v * 1e-3), 3),
            "kPa",
        );
    }
    let whole = if limited("q_pa").next().is_some() {
        " over the whole flight"
    } else {
        ""
    };
    qrow(
        &mut o,
        &format!(
            "max dynamic pressure{whole} (at {} s)",
            fixed(summary.max_q_time_s, 2)
        ),
        fixed(summary.max_q_pa * 1e-3, 3),
        "kPa",
    );
    for l in limited("alpha_deg") {
        let abs = if l.kind == "max_abs" {
            "|angle of attack|"
        } else {
            "angle of attack"
        };
        let extreme = if l.kind == "min" { "min" } else { "max" };
        qrow(
            &mut o,
            &format!(
                "{extreme} {abs} where its limit applies: {} (written rows, at {} s)",
                l.applies,
                opt_fixed(l.peak_time_s, 2)
            ),
            opt_fixed(l.peak, 3),
            "deg",
        );
    }
    let whole = if limited("alpha_deg").next().is_some() {
        " over the whole flight"
    } else {
        ""
    };
    qrow(
        &mut o,
        &format!(
            "max |angle of attack|{whole} (air speed > {} m/s)",
            crate::mission::MIN_AIR_SPEED_FOR_ALPHA_M_S
        ),
        fixed(summary.max_alpha_deg, 3),
        "deg",
    );
    qrow(
        &mut o,
        "max axial acceleration",
        fixed(summary.max_axial_accel_g, 3),
        "g",
    );
    o.push_str("</table>\n");

    if !summary.path_limits.is_empty() {
        o.push_str(
            "<h3>Path limits</h3>\n<p>Each limit over the written rows: its peak where it applies in full, \
             and the largest scaled value the optimizer keeps at or below 0 (the gate's ramp included).</p>\n\
             <table>\n<tr><th>limit</th><th>applies</th><th>peak there</th><th>at (s)</th>\
             <th>largest scaled value</th><th>met</th></tr>\n",
        );
        for l in &summary.path_limits {
            let text = match l.kind.as_str() {
                "max_abs" => format!("|{}| <= {}", l.quantity, l.limit),
                "min" => format!("{} >= {}", l.quantity, l.limit),
                _ => format!("{} <= {}", l.quantity, l.limit),
            };
            let met = l
                .max_scaled
                .map_or("n/a", |g| if g <= 0.0 { "yes" } else { "no" });
            let _ = writeln!(
                o,
                "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"{}\">{}</td></tr>",
                escape(&text),
                escape(&l.applies),
                escape(&opt_fixed(l.peak, 4)),
                escape(&opt_fixed(l.peak_time_s, 2)),
                escape(&opt_fixed(l.max_scaled, 4)),
                if met == "no" { "bad" } else { "ok" },
                met
            );
        }
        o.push_str("</table>\n");
    }

    o.push_str("<h3>Events</h3>\n<table>\n<tr><th>event</th><th>time (s)</th></tr>\n");
    for e in &summary.events {
        let _ = writeln!(
            o,
            "<tr><td>{}</td><td class=\"n\">{}</td></tr>",
            escape(&e.name),
            escape(&fixed(e.time_s, 3))
        );
    }
    o.push_str("</table>\n");

    if let Some(opt) = &summary.optimization {
        optimization(&mut o, opt);
    }

    if !svgs.is_empty() {
        o.push_str("<h2>Plots</h2>\n");
        figures(&mut o, svgs);
    }
    o.push_str("</body>\n</html>\n");
    o
}

/// The plots, each whole-flight plot beside its powered view.
pub(crate) fn figures(o: &mut String, svgs: &[(String, String)]) {
    let figure = |o: &mut String, stem: &str, svg: &str| {
        let _ = writeln!(
            o,
            "<figure>\n{}\n<figcaption>{}.svg</figcaption>\n</figure>",
            inline_svg(svg),
            escape(stem)
        );
    };
    let powered = |stem: &str| format!("{stem}{}", crate::plots::POWERED_SUFFIX);
    for (stem, svg) in svgs {
        if stem.ends_with(crate::plots::POWERED_SUFFIX) {
            continue;
        }
        match svgs.iter().find(|(s, _)| *s == powered(stem)) {
            Some((p, psvg)) => {
                o.push_str("<div class=\"pair\">\n");
                figure(o, stem, svg);
                figure(o, p, psvg);
                o.push_str("</div>\n");
            }
            None => figure(o, stem, svg),
        }
    }
    // A powered view whose whole-flight plot is missing still shows.
    for (stem, svg) in svgs {
        if let Some(base) = stem.strip_suffix(crate::plots::POWERED_SUFFIX) {
            if !svgs.iter().any(|(s, _)| s == base) {
                figure(o, stem, svg);
            }
        }
    }
}

fn optimization(o: &mut String, opt: &Value) {
    let status = json_text(opt.get("status"));
    let _ = writeln!(
        o,
        "<h2>Optimization</h2>\n<p>Status: <b class=\"{}\">{}</b> &mdash; {}</p>",
        if status == "converged" { "ok" } else { "bad" },
        escape(&status),
        escape(&json_text(opt.get("message")))
    );
    o.push_str("<table>\n<tr><th>quantity</th><th>value</th><th>unit</th></tr>\n");
    for (key, label, unit) in [
        ("iterations", "iterations", ""),
        ("objective", "objective", "scaled"),
        ("kkt_optimality", "KKT optimality", "scaled"),
        (
            "max_constraint_violation",
            "max constraint violation",
            "scaled",
        ),
        ("function_evaluations", "function evaluations", ""),
        ("wall_time_s", "wall time", "s"),
    ] {
        qrow(o, label, json_text(opt.get(key)), unit);
    }
    o.push_str("</table>\n");
    if let Some(timing) = opt.get("timing") {
        o.push_str(
            "<h3>Wall time</h3>\n<table>\n<tr><th>part</th><th>value</th><th>unit</th></tr>\n",
        );
        for (key, label) in [
            ("setup_s", "setup (the start flown)"),
            ("evaluations_s", "trial and point evaluations"),
            ("derivatives_s", "finite-difference derivatives"),
            ("qp_s", "QP subproblems"),
            ("final_flight_s", "the optimum flown for output"),
            ("other_s", "other"),
        ] {
            qrow(o, label, json_text(timing.get(key)), "s");
        }
        o.push_str("</table>\n");
    }

    o.push_str("<h3>Optimum design</h3>\n<table>\n<tr><th>variable</th><th>value</th></tr>\n");
    if let Some(Value::Object(design)) = opt.get("design") {
        for (name, v) in design {
            let _ = writeln!(
                o,
                "<tr><td>{}</td><td class=\"n\">{}</td></tr>",
                escape(name),
                escape(&json_text(Some(v)))
            );
        }
    }
    o.push_str("</table>\n");

    o.push_str(
        "<h3>Constraints</h3>\n<p>Active constraints (equalities, and inequalities at their bound) are highlighted.</p>\n\
         <table>\n<tr><th>constraint</th><th>kind</th><th>scaled value</th><th>active</th></tr>\n",
    );
    if let Some(Value::Array(cons)) = opt.get("constraints") {
        for c in cons {
            let active = c.get("active").and_then(Value::as_bool).unwrap_or(false);
            row(
                o,
                &[
                    &json_text(c.get("name")),
                    &json_text(c.get("kind")),
                    &json_text(c.get("scaled_value")),
                    if active { "active" } else { "" },
                ],
                active.then_some("active"),
            );
        }
    }
    o.push_str("</table>\n");
}

/// Plots drawn only for some flights (powered views, the ground track).
fn optional_plot(file_name: &str) -> bool {
    file_name == "ground_track.svg"
        || file_name.ends_with(&format!("{}.svg", crate::plots::POWERED_SUFFIX))
}

/// Write each SVG as `dir/<stem>.svg`, and remove the optional plots an earlier run left there
/// that this one does not draw (so that none is taken for this run's).
pub fn write_svgs(dir: &Path, svgs: &[(String, String)]) -> Result<(), OutputError> {
    let mut written = Vec::new();
    for (stem, svg) in svgs {
        let name = format!(
            "{}.svg",
            crate::output::folder_name(stem).unwrap_or_else(|| "plot".into())
        );
        write_atomic(&dir.join(&name), svg.as_bytes())?;
        written.push(name);
    }
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if optional_plot(&name) && !written.contains(&name) {
            std::fs::remove_file(e.path()).map_err(|source| OutputError::Io {
                path: e.path().display().to_string(),
                source,
            })?;
        }
    }
    Ok(())
}

/// Write each SVG as `dir/<stem>.svg` ([`write_svgs`]) and the report as `dir/report.html`.
pub fn write(
    dir: &Path,
    summary: &Summary,
    problem_description: &str,
    svgs: &[(String, String)],
) -> Result<(), OutputError> {
    write_svgs(dir, svgs)?;
    write_atomic(
        &dir.join("report.html"),
        html(summary, problem_description, svgs).as_bytes(),
    )
}
