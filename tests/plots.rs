//! SVG plots (`ascent::plots`) and the HTML report (`ascent::report`).
//!
//! The checks here are structural and geometric, not numeric results of our physics: each SVG
//! must be well-formed XML with an <svg> root, draw one point per flight record, carry its
//! axis labels, draw a vertical line per event and a limit line where asked, and map values
//! to pixels linearly (or logarithmically); the report must be one self-contained page with
//! the summary's events and escaped text. The flight is the shipped V2 problem
//! (problems/v2.toml, seed 000's worked example), flown in well under a second.

use ascent::mission::{self, Flight, Mission};
use ascent::optimizer::sqp::IterRecord;
use ascent::output::Summary;
use ascent::plots::{self, Limit, EVENT_STROKE, LIMIT_STROKE, MAX_POINTS, SERIES_STROKE};
use ascent::quantity::Quantity;
use ascent::report;
use std::collections::BTreeMap;
use std::path::Path;

fn v2() -> (Mission, Flight) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/v2.toml");
    let m = ascent::problem::load(&path)
        .unwrap_or_else(|e| panic!("{e}"))
        .mission;
    let f = mission::fly(&m);
    (m, f)
}

type Line = Vec<(f64, f64)>;

/// Parsed SVG: polylines by stroke colour and all text.
struct Svg {
    lines: BTreeMap<String, Vec<Line>>,
    texts: Vec<String>,
}

fn parse(stem: &str, svg: &str) -> Svg {
    let doc = roxmltree::Document::parse(svg)
        .unwrap_or_else(|e| panic!("{stem}: not well-formed XML: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{stem}: root element");
    let mut lines: BTreeMap<String, Vec<Line>> = BTreeMap::new();
    let mut texts = Vec::new();
    for n in root.descendants() {
        match n.tag_name().name() {
            "polyline" => {
                let pts: Line = n
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').expect("x,y");
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect();
                let stroke = n.attribute("stroke").unwrap_or("").to_string();
                lines.entry(stroke).or_default().push(pts);
            }
            "text" => texts.push(n.text().unwrap_or("").to_string()),
            _ => {}
        }
    }
    Svg { lines, texts }
}

impl Svg {
    fn lines(&self, stroke: &str) -> &[Line] {
        self.lines.get(stroke).map(|v| v.as_slice()).unwrap_or(&[])
    }
    /// The one data series.
    fn series(&self) -> &Line {
        let s = self.lines(SERIES_STROKE);
        assert_eq!(s.len(), 1, "one data series");
        &s[0]
    }
    fn has_text(&self, t: &str) -> bool {
        self.texts.iter().any(|x| x.contains(t))
    }
}

fn by_stem(svgs: &[(String, String)]) -> BTreeMap<String, Svg> {
    svgs.iter().map(|(s, t)| (s.clone(), parse(s, t))).collect()
}

const TIME_PLOTS: &[(&str, &str)] = &[
    ("altitude_vs_time", "altitude (km)"),
    ("speed_vs_time", "speed (km/s)"),
    ("dynamic_pressure_vs_time", "dynamic pressure (kPa)"),
    ("alpha_vs_time", "angle of attack (deg)"),
    ("pitch_vs_time", "pitch (deg)"),
    ("mass_vs_time", "mass (kg)"),
    ("axial_accel_vs_time", "axial acceleration (g)"),
];

#[test]
fn flight_plots_are_well_formed_and_complete() {
    let (m, flight) = v2();
    let n = flight.records.len();
    assert!(
        n > 10 && n <= MAX_POINTS,
        "the test needs an unthinned flight ({n} records)"
    );
    let svgs = plots::flight_svgs(&m, &flight, &[]);
    let plots = by_stem(&svgs);
    assert_eq!(plots.len(), 8, "stems: {:?}", plots.keys());

    let ad = &plots["altitude_vs_downrange"];
    assert_eq!(ad.series().len(), n, "one point per record");
    assert!(ad.has_text("downrange (km)") && ad.has_text("altitude (km)"));
    // Downrange grows along the V2's flight, so the pixel x never decreases.
    assert!(ad.series().windows(2).all(|w| w[1].0 >= w[0].0));
    // Every phase start is labelled on the altitude-downrange curve, where labels do not crowd.
    assert!(ad.has_text(&m.phases[0].name));
    assert!(ad.lines(LIMIT_STROKE).is_empty(), "no limits asked for");

    // Alpha is undefined at rest in the air (the V2 on its stand) and not drawn there.
    let moving = flight
        .records
        .iter()
        .filter(|r| r.point.f.air_speed_m_s > plots::ALPHA_MIN_AIR_SPEED_M_S)
        .count();
    assert!(moving < n && moving > 10);
    for (stem, label) in TIME_PLOTS {
        let p = &plots[*stem];
        let s = p.series();
        let expected = if *stem == "alpha_vs_time" { moving } else { n };
        assert_eq!(s.len(), expected, "{stem}: one point per record");
        assert!(p.has_text(label), "{stem}: y label '{label}'");
        assert!(p.has_text("time (s)"), "{stem}: x label");
        assert!(
            s.windows(2).all(|w| w[1].0 >= w[0].0),
            "{stem}: time runs left to right"
        );
        // One vertical line per event (all lie within the flight's time span), in time order.
        let ev = p.lines(EVENT_STROKE);
        assert_eq!(ev.len(), flight.events.len(), "{stem}: event lines");
        for l in ev {
            assert_eq!(l.len(), 2);
            assert_eq!(l[0].0, l[1].0, "{stem}: event lines are vertical");
        }
        assert!(ev.windows(2).all(|w| w[1][0].0 >= w[0][0].0));
        // The first event (lift-off) always has room for its label.
        assert!(p.has_text(&flight.events[0].name), "{stem}: event label");
        assert!(p.lines(LIMIT_STROKE).is_empty());
    }
    // The V2 starts on the ground and climbs: the first altitude point is drawn lower
    // (larger pixel y) than the highest one.
    let alt = plots["altitude_vs_time"].series();
    let top = alt.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert!(alt[0].1 > top + 100.0);
}

#[test]
fn q_limit_line_is_drawn_at_its_value() {
    let (m, flight) = v2();
    let max_q = Summary::new(&m, &flight).max_q_pa;
    assert!(max_q > 0.0);
    // Two limits, at twice and at half the flight's own peak: the first must be drawn above
    // the whole curve, the second across it.
    let limits = [
        Limit {
            quantity: Quantity::DynamicPressure,
            value: 2.0 * max_q,
        },
        Limit {
            quantity: Quantity::DynamicPressure,
            value: 0.5 * max_q,
        },
        Limit {
            quantity: Quantity::Alpha,
            value: 5.0,
        },
    ];
    let plots = by_stem(&plots::flight_svgs(&m, &flight, &limits));
    let q = &plots["dynamic_pressure_vs_time"];
    let lim = q.lines(LIMIT_STROKE);
    assert_eq!(lim.len(), 2);
    for l in lim {
        assert_eq!(l.len(), 2);
        assert_eq!(l[0].1, l[1].1, "limit lines are horizontal");
    }
    assert!(q.has_text("limit") && q.has_text("kPa"), "limit label");
    let s = q.series();
    let y_peak = s.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    // The V2 starts at rest in the air (q = 0), so the first point is the q = 0 pixel. With a
    // linear axis, the 2x limit is twice as far above it as the peak, and the 0.5x limit
    // half as far; pixels are whole numbers, so allow 2 px.
    let y0 = s[0].1;
    let (hi, lo) = (lim[0][0].1, lim[1][0].1);
    assert!(hi < y_peak, "2x limit above the whole curve");
    assert!(
        (y0 - hi - 2.0 * (y0 - y_peak)).abs() <= 2.0,
        "{y0} {hi} {y_peak}"
    );
    assert!(
        (y0 - lo - 0.5 * (y0 - y_peak)).abs() <= 2.0,
        "{y0} {lo} {y_peak}"
    );
    // An |alpha| limit is drawn at +5 and -5 deg, symmetric about alpha = 0 (the V2 flies at
    // zero alpha except in its kick), and on no other plot.
    let a = &plots["alpha_vs_time"];
    let al = a.lines(LIMIT_STROKE);
    assert_eq!(al.len(), 2);
    assert!(al[0][0].1 < al[1][0].1, "+5 above -5");
    for (stem, p) in &plots {
        if stem != "alpha_vs_time" && stem != "dynamic_pressure_vs_time" {
            assert!(p.lines(LIMIT_STROKE).is_empty(), "{stem}: no limit");
        }
    }
}

fn iter(i: u64, objective: f64, max_violation: f64) -> IterRecord {
    IterRecord {
        iteration: i,
        objective,
        max_violation,
        kkt: 1.0,
        complementarity: 0.0,
        step: 1.0,
        merit: objective,
        penalty: 1.0,
        elastic: false,
        corrected: false,
        evaluations: 10 * i,
    }
}

#[test]
fn history_plots_use_a_floored_log_axis() {
    let h = [
        iter(0, 3.0, 1e-1),
        iter(1, 2.0, 1e-3),
        iter(2, 1.5, 1e-8),
        iter(3, f64::NAN, f64::NAN),
        iter(4, 1.4, 0.0),
    ];
    let plots = by_stem(&plots::history_svgs(&h));
    assert_eq!(plots.len(), 2);
    let obj = &plots["objective_vs_iteration"];
    assert_eq!(obj.series().len(), 4, "the NaN iterate is skipped");
    assert!(obj.has_text("iteration"));
    let v = &plots["violation_vs_iteration"];
    let s = v.series();
    assert_eq!(s.len(), 4, "NaN skipped, zero floored");
    assert!(v.has_text("violation"));
    // Logarithmic: 1e-1 -> 1e-3 is 2 decades and 1e-3 -> 1e-8 is 5, so the pixel drops are
    // in the ratio 2:5 (whole pixels: allow 2 px).
    let (d1, d2) = (s[1].1 - s[0].1, s[2].1 - s[1].1);
    assert!(d1 > 0.0 && (d2 - 2.5 * d1).abs() <= 2.0, "{d1} {d2}");
    // The zero violation is drawn at the floor, below all the others.
    assert!(s[3].1 > s[2].1);
    // No history at all: still valid SVGs, with no data line.
    for (stem, svg) in plots::history_svgs(&[]) {
        assert!(parse(&stem, &svg).lines(SERIES_STROKE).is_empty());
    }
}

#[test]
fn degenerate_flights_do_not_panic() {
    let (m, flight) = v2();
    // One record.
    let mut one = flight.clone();
    one.records.truncate(1);
    one.downrange_m.truncate(1);
    for (stem, svg) in plots::flight_svgs(&m, &one, &[]) {
        // The one record is the V2 at rest on its stand, where alpha is not drawn.
        let expected = usize::from(stem != "alpha_vs_time");
        let lines = parse(&stem, &svg).lines(SERIES_STROKE).to_vec();
        assert_eq!(
            lines.iter().map(|l| l.len()).sum::<usize>(),
            expected,
            "{stem}"
        );
    }
    // No records, no events.
    let mut none = flight.clone();
    none.records.clear();
    none.downrange_m.clear();
    none.events.clear();
    for (stem, svg) in plots::flight_svgs(&m, &none, &[]) {
        assert!(parse(&stem, &svg).lines(SERIES_STROKE).is_empty(), "{stem}");
    }
    let html = report::html(&Summary::new(&m, &none), "", &[]);
    assert!(html.contains("n/a"), "non-finite final state shown as n/a");
    // NaN values in every other record, and a constant mass.
    let mut odd = flight.clone();
    for (i, r) in odd.records.iter_mut().enumerate() {
        if i % 2 == 0 {
            r.point.f.q_pa = f64::NAN;
        }
        r.point.x.mass_kg = 1000.0;
    }
    let plots = by_stem(&plots::flight_svgs(&m, &odd, &[]));
    let n = odd.records.len();
    assert_eq!(
        plots["dynamic_pressure_vs_time"].series().len(),
        n / 2,
        "NaN points skipped"
    );
    let mass = plots["mass_vs_time"].series();
    assert_eq!(mass.len(), n);
    assert!(
        mass.iter().all(|p| p.1 == mass[0].1),
        "constant series drawn flat"
    );
}

#[test]
fn long_flights_are_thinned() {
    let (m, flight) = v2();
    let base = flight.records[flight.records.len() / 2];
    let n = 3 * MAX_POINTS + 17;
    let mut long = flight.clone();
    long.records = (0..n)
        .map(|i| {
            let mut r = base;
            r.point.t = i as f64;
            r
        })
        .collect();
    long.downrange_m = (0..n).map(|i| i as f64).collect();
    for (stem, svg) in plots::flight_svgs(&m, &long, &[]) {
        let len = parse(&stem, &svg).series().len();
        assert!((2..=MAX_POINTS).contains(&len), "{stem}: {len} points");
    }
}

fn optimization_block() -> serde_json::Value {
    serde_json::json!({
        "status": "converged",
        "message": "KKT conditions satisfied",
        "iterations": 12,
        "objective": -1234.5,
        "kkt_optimality": 1e-7,
        "max_constraint_violation": 3e-9,
        "function_evaluations": 345,
        "wall_time_s": 1.25,
        "design": {"kick_angle_deg": 3.5, "pitch_rate_deg_s": -0.25},
        "constraints": [
            {"name": "final.altitude_m = 200000", "kind": "equality", "scaled_value": 1e-9, "active": true},
            {"name": "path.q_pa <= 45000", "kind": "inequality", "scaled_value": -0.4, "active": false},
            {"name": "path.alpha_deg <= 5", "kind": "inequality", "scaled_value": 0.0, "active": true}
        ]
    })
}

#[test]
fn report_is_one_self_contained_page() {
    let (m, flight) = v2();
    let mut summary = Summary::new(&m, &flight);
    summary.optimization = Some(optimization_block());
    let svgs = plots::flight_svgs(&m, &flight, &[]);
    let description = "V2 <test> & \"quotes\"";
    let html = report::html(&summary, description, &svgs);

    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(
        html.matches("<svg").count(),
        svgs.len(),
        "every plot inline"
    );
    assert!(html.contains("V2 &lt;test&gt; &amp; &quot;quotes&quot;"));
    assert!(!html.contains("<test>"), "description escaped");
    for e in &flight.events {
        assert!(html.contains(&report::escape(&e.name)), "event {}", e.name);
    }
    assert!(html.contains(&summary.status));
    // Nothing fetched from elsewhere.
    for bad in [
        "http://", "https://", " src=", " href=", "url(", "@import", "<script", "<link",
    ] {
        assert!(!html.contains(bad), "report contains {bad}");
    }
    // Optimization tables: design variables, and the active constraints marked (the text
    // of each row is escaped: "<=" appears as "&lt;=").
    assert!(html.contains("kick_angle_deg") && html.contains("pitch_rate_deg_s"));
    assert!(html.contains("<tr class=\"active\"><td>path.alpha_deg &lt;= 5</td>"));
    assert!(html.contains("<tr class=\"active\"><td>final.altitude_m = 200000</td>"));
    assert!(html.contains("<tr><td>path.q_pa &lt;= 45000</td>"));
    assert!(html.contains("converged") && html.contains("KKT conditions satisfied"));
}

#[test]
fn write_puts_svgs_and_report_in_the_folder() {
    let (m, flight) = v2();
    let summary = Summary::new(&m, &flight);
    let mut svgs = plots::flight_svgs(&m, &flight, &[]);
    svgs.extend(plots::history_svgs(&[
        iter(0, 1.0, 1.0),
        iter(1, 0.5, 1e-6),
    ]));
    let dir = tempfile::tempdir().unwrap();
    report::write(dir.path(), &summary, "the V2", &svgs).unwrap();
    for (stem, svg) in &svgs {
        let text = std::fs::read_to_string(dir.path().join(format!("{stem}.svg"))).unwrap();
        assert_eq!(&text, svg);
    }
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(html.contains("the V2"));
    assert_eq!(html.matches("<svg").count(), svgs.len());
}

#[test]
fn mass_is_on_a_log_axis_and_altitude_is_over_the_ground() {
    let (m, flight) = v2();
    let plots = by_stem(&plots::flight_svgs(&m, &flight, &[]));
    // The V2 burns from 12.8 t to 4 t: decades are labelled 1eN on a log axis.
    assert!(
        plots["mass_vs_time"].has_text("1e4"),
        "no decade labels on the mass axis"
    );
    assert!(plots["altitude_vs_downrange"].has_text("ground downrange (km)"));
}
