//! `index.html`: the batch summary as a page linking to each problem's report.

use super::overlay::OVERLAY_DIR;
use super::{BatchSummary, Row};
use ascent::markup::escape;
use std::collections::{HashMap, HashSet};
use std::path::Path;

fn url_escape(s: &str) -> String {
    s.bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

/// The page; with a baseline, each row's payload and final-mass change from it and a link to its
/// overlay on the baseline run (for the folders in `overlaid`).
pub(super) fn index_html(
    out: &Path,
    s: &BatchSummary,
    baseline: Option<&[Row]>,
    overlaid: &HashSet<String>,
) -> String {
    let old: HashMap<&str, &Row> = baseline
        .into_iter()
        .flatten()
        .map(|r| (r.folder.as_str(), r))
        .collect();
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>ascent batch</title>\n<style>\n\
         body { font-family: sans-serif; margin: 2em; }\n\
         table { border-collapse: collapse; }\n\
         th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; }\n\
         th { background: #eee; }\n td.num { text-align: right; font-family: monospace; }\n\
         tr.fail td.status { background: #f8d0d0; }\n tr.ok td.status { background: #d4f0d4; }\n\
         td.regression { color: #a00; }\n</style>\n</head>\n<body>\n<h1>ascent batch</h1>\n",
    );
    h.push_str(&format!(
        "<p>{} problems: {} ok, {} failed, {} regressed{}{}.</p>\n",
        s.total,
        s.ok,
        s.failed,
        s.regressed,
        s.baseline
            .as_ref()
            .map(|b| format!(
                " (baseline {}, relative tolerance {})",
                escape(b),
                s.tolerance
            ))
            .unwrap_or_default(),
        s.shard
            .as_ref()
            .map(|k| format!("; shard {k}"))
            .unwrap_or_default()
    ));
    h.push_str(&format!(
        "<table>\n<tr><th>problem</th><th>mode</th><th>status</th><th>payload (kg)</th>\
         <th>final mass (kg)</th><th>max violation</th><th>iterations</th><th>wall time (s)</th>\
         <th>regression</th>{}<th>error</th><th>file</th></tr>\n",
        if baseline.is_some() {
            "<th>&Delta; payload (kg)</th><th>&Delta; final mass (kg)</th><th>vs baseline</th>"
        } else {
            ""
        }
    ));
    for r in &s.problems {
        let folder = out.join(&r.path);
        let link = if folder.join("report.html").is_file() {
            Some(format!("{}/report.html", r.path))
        } else if folder.join("summary.json").is_file() {
            Some(format!("{}/summary.json", r.path))
        } else {
            None
        };
        let name = match &link {
            Some(l) => format!(
                "<a href=\"{}\">{}</a> (<a href=\"{}/\">files</a>)",
                escape(&url_escape(l)),
                escape(&r.folder),
                escape(&url_escape(&r.path))
            ),
            None => escape(&r.folder),
        };
        let num = |x: Option<f64>, p: usize| x.map_or(String::new(), |v| format!("{v:.p$}"));
        let vs = if baseline.is_some() {
            let b = old.get(r.folder.as_str());
            let delta = |now: Option<f64>, then: Option<f64>| match (now, then) {
                (Some(a), Some(b)) => format!("{:+.3}", a - b),
                _ => String::new(),
            };
            let link = if overlaid.contains(&r.folder) {
                format!(
                    "<a href=\"{}\">overlay</a>",
                    escape(&url_escape(&format!(
                        "{}/{OVERLAY_DIR}/report.html",
                        r.folder
                    )))
                )
            } else if b.is_none() {
                "not in the baseline".into()
            } else {
                String::new()
            };
            format!(
                "<td class=\"num\">{}</td><td class=\"num\">{}</td><td>{link}</td>",
                delta(r.payload_kg, b.and_then(|b| b.payload_kg)),
                delta(r.final_mass_kg, b.and_then(|b| b.final_mass_kg)),
            )
        } else {
            String::new()
        };
        h.push_str(&format!(
            "<tr class=\"{}\"><td>{}</td><td>{}</td><td class=\"status\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{:.2}</td><td class=\"regression\">{}</td>\
             {vs}<td>{}</td><td>{}</td></tr>\n",
            if r.ok { "ok" } else { "fail" },
            name,
            r.mode,
            escape(&r.status),
            num(r.payload_kg, 3),
            num(r.final_mass_kg, 3),
            r.max_constraint_violation
                .map_or(String::new(), |v| format!("{v:.2e}")),
            r.iterations.map_or(String::new(), |i| i.to_string()),
            r.wall_time_s,
            escape(&r.regression),
            escape(&r.error),
            escape(&r.file)
        ));
    }
    h.push_str("</table>\n</body>\n</html>\n");
    h
}
