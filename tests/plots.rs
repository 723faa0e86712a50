//! SVG plots (`ascent::plots`) and the HTML report (`ascent::report`).
//!
//! The checks here are structural and geometric, not numeric results of our physics: each SVG
//! must be well-formed XML with an <svg> root, draw one point per flight record, carry its
//! axis labels, draw a vertical line per event with a label that overlaps no other, a limit line
//! only where the limit applies, and map values to pixels linearly (or logarithmically) to
//! 1/100 px; every plot of every shipped problem must render to a PNG with its data drawn inside
//! its plot area; the report must be one self-contained page with the summary's events and
//! escaped text. Most checks fly the shipped V2 problem (problems/v2.toml, seed 000's worked
//! example) in well under a second.
//!
//! `ASCENT_PNG_DIR=/some/folder cargo test --release --test plots` also keeps the PNGs there,
//! to be looked at.

use ascent::mission::{self, EventRecord, Flight, Mission};
use ascent::optimizer::formulation::{PathConstraint, PathKind};
use ascent::optimizer::sqp::IterRecord;
use ascent::output::Summary;
use ascent::plots::{
    self, Track, EVENT_STROKE, LIMIT_STROKE, MAX_POINTS, POWERED_SUFFIX, RUN_STROKES, SERIES_STROKE,
};
use ascent::quantity::Quantity;
use ascent::report;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn load(file: &str) -> ascent::problem::Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(file);
    ascent::problem::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn v2() -> (Mission, Flight) {
    let m = load("v2.toml").mission;
    let f = mission::fly(&m);
    (m, f)
}

type Line = Vec<(f64, f64)>;

/// Parsed SVG: polylines by stroke colour, texts by class, the plot areas.
struct Svg {
    lines: BTreeMap<String, Vec<Line>>,
    /// (class, text, x, y) of every <text>.
    texts: Vec<(String, String, f64, f64)>,
    /// x, y, width, height of each plot area.
    areas: Vec<[f64; 4]>,
    /// (data-label, stroke) of each data polyline.
    series_labels: Vec<(String, String)>,
}

fn number(stem: &str, v: Option<&str>) -> f64 {
    let v = v.unwrap_or_else(|| panic!("{stem}: missing coordinate"));
    let x: f64 = v
        .parse()
        .unwrap_or_else(|_| panic!("{stem}: coordinate {v:?} is not a number"));
    assert!(x.is_finite(), "{stem}: coordinate {v}");
    x
}

fn parse(stem: &str, svg: &str) -> Svg {
    let doc = roxmltree::Document::parse(svg)
        .unwrap_or_else(|e| panic!("{stem}: not well-formed XML: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{stem}: root element");
    let mut s = Svg {
        lines: BTreeMap::new(),
        texts: Vec::new(),
        areas: Vec::new(),
        series_labels: Vec::new(),
    };
    for n in root.descendants() {
        match n.tag_name().name() {
            "polyline" => {
                let pts: Line = n
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').expect("x,y");
                        (number(stem, Some(x)), number(stem, Some(y)))
                    })
                    .collect();
                let stroke = n.attribute("stroke").unwrap_or("").to_string();
                if n.attribute("class") == Some("series") {
                    s.series_labels.push((
                        n.attribute("data-label").unwrap_or("").to_string(),
                        stroke.clone(),
                    ));
                }
                s.lines.entry(stroke).or_default().push(pts);
            }
            "text" => s.texts.push((
                n.attribute("class").unwrap_or("").to_string(),
                n.text().unwrap_or("").to_string(),
                number(stem, n.attribute("x")),
                number(stem, n.attribute("y")),
            )),
            "rect" if n.attribute("class") == Some("plot-area") => s
                .areas
                .push(["x", "y", "width", "height"].map(|a| number(stem, n.attribute(a)))),
            "line" => {
                for a in ["x1", "y1", "x2", "y2"] {
                    number(stem, n.attribute(a));
                }
            }
            "circle" => {
                for a in ["cx", "cy"] {
                    number(stem, n.attribute(a));
                }
            }
            _ => {}
        }
    }
    s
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
        self.texts.iter().any(|x| x.1.contains(t))
    }
    fn texts_of(&self, class: &str) -> Vec<&(String, String, f64, f64)> {
        self.texts.iter().filter(|t| t.0 == class).collect()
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

fn limit(quantity: Quantity, kind: PathKind, value: f64) -> PathConstraint {
    PathConstraint {
        quantity,
        limit: value,
        kind,
        while_q_above_pa: None,
        scale: value.abs().max(1.0),
        phases: None,
        windows: 1,
    }
}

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
    // The V2 burns 66 s of its 349 s: every time plot has its powered view; it comes down, so
    // it has a ground track.
    assert_eq!(
        plots.len(),
        1 + 2 * TIME_PLOTS.len() + 1,
        "stems: {:?}",
        plots.keys()
    );

    let ad = &plots["altitude_vs_downrange"];
    assert_eq!(ad.series().len(), n, "one point per record");
    assert!(ad.has_text("downrange (km)") && ad.has_text("altitude (km)"));
    // Downrange grows along the V2's flight, so the pixel x never decreases.
    assert!(ad.series().windows(2).all(|w| w[1].0 >= w[0].0));
    // Every phase start is labelled on the altitude-downrange curve, and so is the impact.
    for p in &m.phases {
        assert!(
            ad.texts_of("marker-label").iter().any(|t| t.1 == p.name),
            "phase {}",
            p.name
        );
    }
    assert!(ad.has_text("impact, "), "impact point");
    assert!(ad.lines(LIMIT_STROKE).is_empty(), "no limits asked for");
    // Points are not rounded to whole pixels.
    assert!(ad
        .series()
        .iter()
        .any(|p| p.0.fract() != 0.0 && p.1.fract() != 0.0));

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
        // Every event is labelled.
        let labels = p.texts_of("event-label");
        for e in &flight.events {
            assert!(labels.iter().any(|t| t.1 == e.name), "{stem}: {}", e.name);
        }
        assert!(p.lines(LIMIT_STROKE).is_empty());
        assert_eq!(p.areas.len(), 1, "{stem}: one plot area");

        // The powered view: the burn only, on a narrower time span, with the same labels.
        let w = &plots[&format!("{stem}{POWERED_SUFFIX}")];
        let ws = w.series();
        assert!(ws.len() < s.len() && ws.len() > 10, "{stem}: {}", ws.len());
        assert!(w.has_text(label) && w.has_text("time (s)"));
    }
    // The V2 starts on the ground and climbs: the first altitude point is drawn lower
    // (larger pixel y) than the highest one.
    let alt = plots["altitude_vs_time"].series();
    let top = alt.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert!(alt[0].1 > top + 100.0);

    // The ground track: launch and impact marked.
    let g = &plots["ground_track"];
    assert_eq!(g.series().len(), n);
    assert!(g.has_text("launch") && g.has_text("impact: latitude"));
}

#[test]
fn q_limit_line_is_drawn_at_its_value() {
    let (m, flight) = v2();
    let max_q = Summary::new(&m, &flight).max_q_pa;
    assert!(max_q > 0.0);
    // Two limits, at twice and at half the flight's own peak: the first must be drawn above
    // the whole curve, the second across it.
    let limits = [
        limit(Quantity::DynamicPressure, PathKind::Max, 2.0 * max_q),
        limit(Quantity::DynamicPressure, PathKind::Max, 0.5 * max_q),
        limit(Quantity::Alpha, PathKind::MaxAbs, 5.0),
    ];
    let plots = by_stem(&plots::flight_svgs(&m, &flight, &limits));
    let q = &plots["dynamic_pressure_vs_time"];
    let lim = q.lines(LIMIT_STROKE);
    assert_eq!(lim.len(), 2);
    for l in lim {
        assert_eq!(l.len(), 2);
        assert_eq!(l[0].1, l[1].1, "limit lines are horizontal");
    }
    assert_eq!(q.texts_of("limit-label").len(), 2, "both limits labelled");
    assert!(q.has_text("limit") && q.has_text("kPa"), "limit label");
    let s = q.series();
    let y_peak = s.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    // The V2 starts at rest in the air (q = 0), so the first point is the q = 0 pixel. With a
    // linear axis, the 2x limit is twice as far above it as the peak, and the 0.5x limit half
    // as far, to the 1/100 px the coordinates are written with.
    let y0 = s[0].1;
    let (hi, lo) = (lim[0][0].1, lim[1][0].1);
    assert!(hi < y_peak, "2x limit above the whole curve");
    assert!(
        (y0 - hi - 2.0 * (y0 - y_peak)).abs() <= 0.03,
        "{y0} {hi} {y_peak}"
    );
    assert!(
        (y0 - lo - 0.5 * (y0 - y_peak)).abs() <= 0.02,
        "{y0} {lo} {y_peak}"
    );
    // An |alpha| limit is drawn at +5 and -5 deg, symmetric about alpha = 0 (the V2 flies at
    // zero alpha except in its kick), and on no other plot.
    let a = &plots["alpha_vs_time"];
    let al = a.lines(LIMIT_STROKE);
    assert_eq!(al.len(), 2);
    assert!(al[0][0].1 < al[1][0].1, "+5 above -5");
    for (stem, p) in &plots {
        if !stem.starts_with("alpha_vs_time") && !stem.starts_with("dynamic_pressure_vs_time") {
            assert!(p.lines(LIMIT_STROKE).is_empty(), "{stem}: no limit");
        }
    }
}

/// The pixel x of time `t` on a single-segment time plot, from the series (time t_i at x_i).
fn time_to_px(svg: &Svg, times: &[f64]) -> impl Fn(f64) -> f64 {
    let s = svg.series().clone();
    let (t0, t1) = (times[0], times[times.len() - 1]);
    let (x0, x1) = (s[0].0, s[s.len() - 1].0);
    move |t| x0 + (t - t0) / (t1 - t0) * (x1 - x0)
}

#[test]
fn gated_limits_are_drawn_only_where_they_apply() {
    let (m, flight) = v2();
    let max_q = Summary::new(&m, &flight).max_q_pa;
    let burning = m
        .phases
        .iter()
        .position(|p| p.name == "gravity_turn")
        .unwrap();
    // A gate at a quarter of the turn's own peak (the V2's largest q is on its way down).
    let turn_q = flight
        .records
        .iter()
        .filter(|r| r.phase == burning)
        .map(|r| r.point.f.q_pa)
        .fold(0.0, f64::max);
    let gate = 0.25 * turn_q;
    // |alpha| <= 3 deg while q > a quarter of the peak, in the gravity turn only; and a q limit
    // in the gravity turn only.
    let mut alpha = limit(Quantity::Alpha, PathKind::MaxAbs, 3.0);
    alpha.while_q_above_pa = Some(gate);
    alpha.phases = Some(vec![burning]);
    let mut q = limit(Quantity::DynamicPressure, PathKind::Max, 2.0 * max_q);
    q.phases = Some(vec![burning]);
    let plots = by_stem(&plots::flight_svgs(&m, &flight, &[alpha.clone(), q]));

    let times: Vec<f64> = flight.records.iter().map(|r| r.point.t).collect();
    let qp = &plots["dynamic_pressure_vs_time"];
    let to_px = time_to_px(qp, &times);
    // The q limit spans the gravity turn's records, not the flight.
    let in_turn: Vec<f64> = flight
        .records
        .iter()
        .filter(|r| r.phase == burning)
        .map(|r| r.point.t)
        .collect();
    let lim = qp.lines(LIMIT_STROKE);
    assert_eq!(lim.len(), 1);
    let (a, b) = (lim[0][0].0, lim[0][lim[0].len() - 1].0);
    // Its ends are the turn's first and last records, or their neighbours (the line reaches
    // the edge of where it applies).
    let first = times.iter().position(|&t| t == in_turn[0]).unwrap();
    let last = times
        .iter()
        .rposition(|&t| t == *in_turn.last().unwrap())
        .unwrap();
    assert!(a >= to_px(times[first.saturating_sub(1)]) - 0.02 && a <= to_px(times[first]) + 0.02);
    assert!(
        b <= to_px(times[(last + 1).min(times.len() - 1)]) + 0.02 && b >= to_px(times[last]) - 0.02
    );

    // The alpha limit: only at times where the gate has opened (q > 0.8 gate) in the turn, and
    // at 3 deg exactly where it is open in full (q >= 1.2 gate).
    let ap = &plots["alpha_vs_time"];
    let lines = ap.lines(LIMIT_STROKE);
    assert!(!lines.is_empty());
    let open: Vec<(f64, f64)> = flight
        .records
        .iter()
        .filter(|r| r.phase == burning && r.point.f.q_pa > 0.8 * gate)
        .map(|r| (to_px(r.point.t), r.point.f.q_pa))
        .collect();
    assert!(!open.is_empty());
    let step = (to_px(times[times.len() - 1]) - to_px(times[0])) / times.len() as f64;
    let (lo, hi) = (open[0].0, open[open.len() - 1].0);
    for l in lines {
        for p in l {
            // Within the open stretch, give or take the neighbour that reaches its edge.
            assert!(
                p.0 >= lo - 20.0 * step && p.0 <= hi + 20.0 * step,
                "{} not in [{lo}, {hi}]",
                p.0
            );
        }
    }
    // The gated limit is drawn above and below zero, flat at +-3 deg where fully open.
    let full: Vec<f64> = open
        .iter()
        .filter(|o| o.1 >= 1.2 * gate)
        .map(|o| o.0)
        .collect();
    assert!(
        !full.is_empty(),
        "the test needs points with the gate open in full"
    );
    let ys: Vec<f64> = lines
        .iter()
        .flat_map(|l| l.iter())
        .filter(|p| full.iter().any(|x| (x - p.0).abs() < 0.01))
        .map(|p| p.1)
        .collect();
    let mut levels = ys.clone();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    assert_eq!(levels.len(), 2, "two flat levels, +3 and -3: {levels:?}");
    assert!(ap.has_text("where q >"), "the gate in the label");
    // The gate's ramp in the library agrees: no bound where it is closed, the limit where open.
    assert_eq!(alpha.bound_at(0.5 * gate), None);
    assert_eq!(alpha.bound_at(1.3 * gate), Some(3.0));
    assert!(alpha.bound_at(gate).unwrap() > 3.0);
}

#[test]
fn event_labels_never_collide_or_vanish() {
    let (m, mut flight) = v2();
    // Three events at one time, two more a fraction of a second later, one near the end.
    let t = flight.events[2].time_s;
    let end = flight.last().unwrap().point.t;
    for (dt, name) in [
        (0.0, "same time A"),
        (0.0, "same time B"),
        (0.2, "just after"),
        (0.3, "just after that"),
    ] {
        flight.events.push(EventRecord {
            name: name.into(),
            time_s: t + dt,
        });
    }
    flight.events.push(EventRecord {
        name: "at the very end".into(),
        time_s: end,
    });
    flight.events.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    for (stem, svg) in plots::flight_svgs(&m, &flight, &[]) {
        if !stem.ends_with("_vs_time") {
            continue;
        }
        let p = parse(&stem, &svg);
        let labels = p.texts_of("event-label");
        assert_eq!(
            labels.len(),
            flight.events.len(),
            "{stem}: every event labelled"
        );
        for e in &flight.events {
            assert!(labels.iter().any(|l| l.1 == e.name), "{stem}: {}", e.name);
        }
        // Rotated labels are a line tall across: their x positions at least 11 px apart, and
        // all inside the plot area.
        let mut xs: Vec<f64> = labels.iter().map(|l| l.2).collect();
        xs.sort_by(f64::total_cmp);
        assert!(xs.windows(2).all(|w| w[1] - w[0] >= 11.0), "{stem}: {xs:?}");
        let [ax, _, aw, _] = p.areas[0];
        assert!(
            xs[0] > ax && xs[xs.len() - 1] < ax + aw + 6.0,
            "{stem}: {xs:?}"
        );
    }
}

#[test]
fn coincident_phase_starts_are_all_labelled() {
    let (m, mut flight) = v2();
    // A phase start recorded twice at the same point under two names (a zero-length phase).
    let mut m = m;
    let k = flight.records.iter().position(|r| r.phase == 3).unwrap();
    let mut extra = m.phases[3].clone();
    extra.name = "zero_length".into();
    m.phases.insert(3, extra);
    for r in flight.records.iter_mut() {
        if r.phase >= 3 {
            r.phase += 1;
        }
    }
    let mut rec = flight.records[k].clone();
    rec.phase = 3;
    flight.records.insert(k, rec);
    flight.downrange_m.insert(k, flight.downrange_m[k]);
    let p = parse(
        "altitude_vs_downrange",
        &plots::flight_svgs(&m, &flight, &[])[0].1,
    );
    let labels = p.texts_of("marker-label");
    let names: Vec<&str> = labels.iter().map(|l| l.1.as_str()).collect();
    assert!(names.contains(&"zero_length") && names.contains(&m.phases[4].name.as_str()));
    // No two marker labels overlap: boxes of their estimated size are apart.
    for (i, a) in labels.iter().enumerate() {
        for b in &labels[i + 1..] {
            let wa = a.1.chars().count() as f64 * 11.0 * 0.62;
            let wb = b.1.chars().count() as f64 * 11.0 * 0.62;
            let apart_x = a.2 + wa <= b.2 || b.2 + wb <= a.2;
            let apart_y = (a.3 - b.3).abs() >= 11.0;
            assert!(apart_x || apart_y, "{:?} and {:?} overlap", a.1, b.1);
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
    // in the ratio 2:5 (to the 1/100 px of the coordinates).
    let (d1, d2) = (s[1].1 - s[0].1, s[2].1 - s[1].1);
    assert!(d1 > 0.0 && (d2 - 2.5 * d1).abs() <= 0.05, "{d1} {d2}");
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
    let base = flight.records[flight.records.len() / 2].clone();
    let n = 3 * MAX_POINTS + 17;
    let mut long = flight.clone();
    long.records = (0..n)
        .map(|i| {
            let mut r = base.clone();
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

/// The SVG rendered to pixels (with the system's fonts, when it has any).
fn render(stem: &str, svg: &str) -> resvg::tiny_skia::Pixmap {
    use resvg::usvg;
    static OPTIONS: std::sync::OnceLock<usvg::Options<'static>> = std::sync::OnceLock::new();
    let opt = OPTIONS.get_or_init(|| {
        let mut o = usvg::Options::default();
        let db = o.fontdb_mut();
        db.load_system_fonts();
        // "sans-serif" means Arial to usvg: use a face this machine has.
        let family = db
            .faces()
            .find_map(|f| f.families.first().map(|x| x.0.clone()))
            .filter(|_| {
                !db.faces()
                    .any(|f| f.families.iter().any(|x| x.0 == "DejaVu Sans"))
            })
            .unwrap_or_else(|| "DejaVu Sans".into());
        db.set_sans_serif_family(family);
        o
    });
    let tree = usvg::Tree::from_str(svg, opt).unwrap_or_else(|e| panic!("{stem}: {e}"));
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .unwrap_or_else(|| panic!("{stem}: empty canvas"));
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap
}

/// Render a plot, keep it under ASCENT_PNG_DIR when set, and check that each of its plot areas
/// has coloured (not grey: not the frame, the grid, the text or the event lines) pixels, which
/// only its data and limits are drawn in.
fn check_rendered(name: &str, stem: &str, svg: &str, expect_data: bool) {
    let parsed = parse(stem, svg);
    assert!(!parsed.areas.is_empty(), "{name}/{stem}: no plot area");
    let pix = render(stem, svg);
    if let Some(dir) = std::env::var_os("ASCENT_PNG_DIR") {
        let dir = PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        pix.save_png(dir.join(format!("{name}-{stem}.png")))
            .unwrap();
    }
    // Something is drawn at all: the canvas is not one colour.
    let first = pix.pixels()[0];
    assert!(
        pix.pixels().iter().any(|p| *p != first),
        "{name}/{stem}: blank canvas"
    );
    if !expect_data {
        return;
    }
    for [x, y, w, h] in &parsed.areas {
        let mut coloured = 0;
        for py in (*y as u32 + 2)..((y + h) as u32).saturating_sub(2) {
            for px in (*x as u32 + 2)..((x + w) as u32).saturating_sub(2) {
                let c = pix.pixel(px, py).unwrap().demultiply();
                let (r, g, b) = (c.red() as i32, c.green() as i32, c.blue() as i32);
                if (r - g).abs().max((g - b).abs()).max((r - b).abs()) > 40 {
                    coloured += 1;
                }
            }
        }
        assert!(
            coloured >= 20,
            "{name}/{stem}: {coloured} data pixels in the plot area at x = {x}"
        );
    }
}

#[test]
fn every_plot_of_every_shipped_problem_renders() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let mut files: Vec<PathBuf> = Vec::new();
    let mut dirs = vec![root.clone()];
    while let Some(dir) = dirs.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 16, "{files:?}");
    let mut stems_seen = std::collections::BTreeSet::new();
    for file in &files {
        let problem = ascent::problem::load(file).unwrap_or_else(|e| panic!("{e}"));
        let m = &problem.mission;
        let flight = mission::fly(m);
        let limits = problem
            .formulation
            .as_ref()
            .map_or(Vec::new(), |f| f.path.clone());
        let name = file
            .strip_prefix(&root)
            .unwrap()
            .with_extension("")
            .to_string_lossy()
            .replace('/', "-");
        for (stem, svg) in plots::flight_svgs(m, &flight, &limits) {
            // A flight at rest in the air (the NESC drops start with the air's own speed)
            // may have no alpha anywhere; everything else always has data.
            let alpha_at_rest = stem.starts_with("alpha_vs_time")
                && flight
                    .records
                    .iter()
                    .all(|r| r.point.f.air_speed_m_s <= plots::ALPHA_MIN_AIR_SPEED_M_S);
            check_rendered(&name, &stem, &svg, !alpha_at_rest);
            stems_seen.insert(stem);
        }
    }
    // Between them the shipped problems draw every kind of plot.
    for stem in [
        "ground_track",
        "altitude_vs_time_powered",
        "mass_vs_time_powered",
    ] {
        assert!(stems_seen.contains(stem), "no problem drew {stem}");
    }
    // The history plots and an overlay of three runs.
    let h: Vec<IterRecord> = (0..12)
        .map(|i| iter(i, 10.0 / (1.0 + i as f64), 10f64.powi(-(i as i32))))
        .collect();
    for (stem, svg) in plots::history_svgs(&h) {
        check_rendered("history", &stem, &svg, true);
    }
    let tracks: Vec<Track> = [
        "v2.toml",
        "sounding_rocket_rail.toml",
        "minuteman3_stage1.toml",
    ]
    .iter()
    .map(|f| {
        let m = load(f).mission;
        Track::from_flight(f, &m, &mission::fly(&m))
    })
    .collect();
    for (stem, svg) in plots::overlay_svgs(&tracks) {
        check_rendered("overlay", &stem, &svg, true);
    }
}

#[test]
fn overlays_carry_one_series_per_run_and_a_legend() {
    let (m, flight) = v2();
    let mut tracks = Vec::new();
    // Ten runs: more than there are colours, so the last ones are dashed.
    for i in 0..10 {
        let mut t = Track::from_flight(&format!("run <{i}> & co"), &m, &flight);
        for v in t.columns[1].iter_mut() {
            *v *= 1.0 + 0.05 * i as f64;
        }
        tracks.push(t);
    }
    let svgs = plots::overlay_svgs(&tracks);
    let plots = by_stem(&svgs);
    for stem in ["altitude_vs_downrange", "altitude_vs_time", "mass_vs_time"] {
        let p = &plots[stem];
        let labels: Vec<&str> = p.series_labels.iter().map(|l| l.0.as_str()).collect();
        for t in &tracks {
            assert_eq!(
                labels.iter().filter(|l| **l == t.label).count(),
                1,
                "{stem}: {}",
                t.label
            );
            assert!(p.has_text(&t.label), "{stem}: legend {}", t.label);
        }
        assert_eq!(p.series_labels[0].1, RUN_STROKES[0]);
        assert_eq!(p.series_labels[1].1, RUN_STROKES[1]);
    }
    // The names are escaped in the SVG text.
    let (_, raw) = svgs.iter().find(|s| s.0 == "altitude_vs_time").unwrap();
    assert!(raw.contains("run &lt;3&gt; &amp; co") && !raw.contains("run <3>"));
    assert!(
        raw.contains("stroke-dasharray"),
        "runs past the palette are dashed"
    );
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
        assert!(
            html.contains(&ascent::markup::escape(&e.name)),
            "event {}",
            e.name
        );
    }
    assert!(html.contains(&summary.status));
    // Nothing fetched from elsewhere.
    for bad in [
        "http://", "https://", " src=", " href=", "@import", "<script", "<link",
    ] {
        assert!(!html.contains(bad), "report contains {bad}");
    }
    for (i, _) in html.match_indices("url(") {
        assert!(
            html[i..].starts_with("url(#"),
            "only references within the page"
        );
    }
    // Optimization tables: design variables, and the active constraints marked (the text
    // of each row is escaped: "<=" appears as "&lt;=").
    assert!(html.contains("kick_angle_deg") && html.contains("pitch_rate_deg_s"));
    assert!(html.contains("<tr class=\"active\"><td>path.alpha_deg &lt;= 5</td>"));
    assert!(html.contains("<tr class=\"active\"><td>final.altitude_m = 200000</td>"));
    assert!(html.contains("<tr><td>path.q_pa &lt;= 45000</td>"));
    assert!(html.contains("converged") && html.contains("KKT conditions satisfied"));
    // Each plot's clip path has its own id on the page.
    let ids: Vec<&str> = html
        .split("<clipPath id=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    let unique: std::collections::BTreeSet<&str> = ids.iter().copied().collect();
    assert!(ids.len() >= svgs.len());
    assert_eq!(ids.len(), unique.len(), "{ids:?}");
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

#[test]
fn a_gated_limit_is_headlined_where_it_applies() {
    let (m, flight) = v2();
    let turn = m
        .phases
        .iter()
        .position(|p| p.name == "gravity_turn")
        .unwrap();
    let gate = 0.25
        * flight
            .records
            .iter()
            .filter(|r| r.phase == turn)
            .map(|r| r.point.f.q_pa)
            .fold(0.0, f64::max);
    let mut alpha = limit(Quantity::Alpha, PathKind::MaxAbs, 3.0);
    alpha.while_q_above_pa = Some(gate);
    alpha.phases = Some(vec![turn]);
    let peaks = ascent::output::limit_peaks(&m, &flight, std::slice::from_ref(&alpha));
    // The peak counts only the rows of the turn with the gate open in full.
    let expected = flight
        .records
        .iter()
        .filter(|r| r.phase == turn && r.point.f.q_pa >= 1.2 * gate)
        .map(|r| r.point.f.alpha_rad.to_degrees().abs())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(expected.is_finite());
    assert_eq!(peaks[0].peak, Some(expected));
    assert_eq!(
        peaks[0].phases.as_deref(),
        Some(&["gravity_turn".to_string()][..])
    );
    let mut summary = Summary::new(&m, &flight);
    assert!(
        summary.max_alpha_deg > expected,
        "the whole flight's peak is larger (the kick): the test shows the difference"
    );
    summary.path_limits = peaks;
    let html = report::html(&summary, "", &[]);
    let row = html
        .lines()
        .find(|l| l.contains("where its limit applies"))
        .expect("the headline row");
    assert!(
        row.contains("in phase gravity_turn") && row.contains("open in full"),
        "{row}"
    );
    assert!(row.contains(&format!("{expected:.3}")), "{row}");
    assert!(html.contains("max |angle of attack| over the whole flight"));
    // The summary carries it.
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(json["path_limits"][0]["peak"].as_f64(), Some(expected));
}

#[test]
fn plots_a_run_no_longer_draws_are_removed() {
    let (m, flight) = v2();
    let summary = Summary::new(&m, &flight);
    let dir = tempfile::tempdir().unwrap();
    let svgs = plots::flight_svgs(&m, &flight, &[]);
    report::write(dir.path(), &summary, "", &svgs).unwrap();
    assert!(dir.path().join("ground_track.svg").is_file());
    assert!(dir.path().join("altitude_vs_time_powered.svg").is_file());
    std::fs::write(dir.path().join("notes_powered.txt"), "mine").unwrap();
    // Rewritten without the optional plots: they go, everything else stays.
    let kept: Vec<(String, String)> = svgs
        .into_iter()
        .filter(|(s, _)| s == "altitude_vs_time")
        .collect();
    report::write(dir.path(), &summary, "", &kept).unwrap();
    assert!(!dir.path().join("ground_track.svg").exists());
    assert!(!dir.path().join("altitude_vs_time_powered.svg").exists());
    assert!(dir.path().join("speed_vs_time.svg").is_file());
    assert!(dir.path().join("notes_powered.txt").is_file());
}

#[test]
fn lines_of_a_cut_axis_stay_in_their_window() {
    // The parking-orbit ascent: a long first burn, a long coast, a short second burn.
    let m = load("two_stage_parking_orbit.toml").mission;
    let flight = mission::fly(&m);
    let svgs = plots::flight_svgs(&m, &flight, &[]);
    let (_, svg) = svgs
        .iter()
        .find(|(s, _)| s == "alpha_vs_time_powered")
        .expect("a powered view");
    let doc = roxmltree::Document::parse(svg).unwrap();
    // Each window's clip rectangle, by id.
    let clips: BTreeMap<String, [f64; 2]> = doc
        .descendants()
        .filter(|n| n.has_tag_name("clipPath"))
        .filter_map(|n| {
            let r: Vec<_> = n.children().filter(|c| c.has_tag_name("rect")).collect();
            (r.len() == 1).then(|| {
                let x: f64 = r[0].attribute("x").unwrap().parse().unwrap();
                let w: f64 = r[0].attribute("width").unwrap().parse().unwrap();
                (n.attribute("id").unwrap().to_string(), [x, x + w])
            })
        })
        .collect();
    assert!(clips.len() >= 2, "{clips:?}");
    let series: Vec<_> = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("series"))
        .collect();
    assert!(series.len() >= 2, "a piece per window");
    for s in series {
        // Clipped to its own window, with every point but the two that reach past its edges
        // inside it.
        let clip = s.attribute("clip-path").unwrap();
        let id = clip.trim_start_matches("url(#").trim_end_matches(')');
        let [x0, x1] = clips[id];
        let xs: Vec<f64> = s
            .attribute("points")
            .unwrap()
            .split_whitespace()
            .map(|p| p.split_once(',').unwrap().0.parse().unwrap())
            .collect();
        let inner = &xs[1..xs.len().saturating_sub(1)];
        assert!(
            inner.iter().all(|x| *x >= x0 - 0.01 && *x <= x1 + 0.01),
            "{id}: {xs:?}"
        );
    }
}
