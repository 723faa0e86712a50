//! SVG plots of a flight and of an optimizer history, rendered to strings with plotters.
//!
//! Every function here returns `(file stem, SVG text)` pairs and never panics on odd data:
//! non-finite points are skipped, empty or constant series get a widened range, and a
//! drawing error yields a small SVG that says what went wrong.

use crate::dynamics::Point;
use crate::mission::{Flight, Mission};
use crate::optimizer::sqp::IterRecord;
use crate::quantity::Quantity;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A horizontal line to draw on the plot of `quantity`, with `value` in the quantity's own
/// units (the unit in its name: `q_pa` in Pa, `alpha_deg` in deg, `mass_kg` in kg, ...).
/// An angle-of-attack limit is a limit on |alpha|: it is drawn at +value and -value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    pub quantity: Quantity,
    pub value: f64,
}

/// Most points drawn for one series; longer series are thinned keeping each bucket's
/// minimum and maximum (and the first and last points), so peaks survive.
pub const MAX_POINTS: usize = 4000;
/// Stroke colour of the data series, as written in the SVG.
pub const SERIES_STROKE: &str = "#1F77B4";
/// Stroke colour of limit lines.
pub const LIMIT_STROKE: &str = "#D62728";
/// Stroke colour of the phase/event boundary lines.
pub const EVENT_STROKE: &str = "#7F7F7F";
/// Alpha is drawn only where the air speed exceeds this: at rest in the air (a vehicle on
/// its pad has an air speed of round-off size, ~1e-14 m/s) its direction is undefined.
pub const ALPHA_MIN_AIR_SPEED_M_S: f64 = 1e-6;
/// Values below this are drawn at this value on logarithmic axes.
pub const LOG_FLOOR: f64 = 1e-12;

const SERIES_COLOR: RGBColor = RGBColor(0x1F, 0x77, 0xB4);
const LIMIT_COLOR: RGBColor = RGBColor(0xD6, 0x27, 0x28);
const EVENT_COLOR: RGBColor = RGBColor(0x7F, 0x7F, 0x7F);
const SIZE: (u32, u32) = (800, 500);
const FONT: &str = "sans-serif";

/// One chart to draw.
#[derive(Clone)]
struct Chart {
    caption: String,
    x_label: String,
    y_label: String,
    points: Vec<(f64, f64)>,
    /// Vertical lines at x with a label.
    vlines: Vec<(f64, String)>,
    /// Horizontal lines at y with a label.
    hlines: Vec<(f64, String)>,
    /// Marked points with a label.
    markers: Vec<(f64, f64, String)>,
    /// More x values the axis must span (a time plot spans the whole flight even where
    /// its quantity is undefined).
    x_extent: Vec<f64>,
    log_y: bool,
}

impl Chart {
    fn new(caption: String, x_label: &str, y_label: &str, points: Vec<(f64, f64)>) -> Chart {
        Chart {
            caption,
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            points,
            vlines: Vec::new(),
            hlines: Vec::new(),
            markers: Vec::new(),
            x_extent: Vec::new(),
            log_y: false,
        }
    }
}

/// A time plot: stem, title, quantity, factor from the quantity's unit to the plotted unit,
/// axis label.
const TIME_PLOTS: &[(&str, &str, Quantity, f64, &str)] = &[
    (
        "altitude_vs_time",
        "altitude",
        Quantity::Altitude,
        1e-3,
        "altitude (km)",
    ),
    (
        "speed_vs_time",
        "inertial speed",
        Quantity::Speed,
        1e-3,
        "speed (km/s)",
    ),
    (
        "dynamic_pressure_vs_time",
        "dynamic pressure",
        Quantity::DynamicPressure,
        1e-3,
        "dynamic pressure (kPa)",
    ),
    (
        "alpha_vs_time",
        "angle of attack",
        Quantity::Alpha,
        1.0,
        "angle of attack (deg)",
    ),
    (
        "pitch_vs_time",
        "pitch",
        Quantity::Pitch,
        1.0,
        "pitch (deg)",
    ),
    ("mass_vs_time", "mass", Quantity::Mass, 1.0, "mass (kg)"),
    (
        "axial_accel_vs_time",
        "axial acceleration",
        Quantity::AxialAccel,
        1.0,
        "axial acceleration (g)",
    ),
];

/// Plots of a flight: altitude vs ground downrange, and altitude, speed, dynamic pressure, alpha,
/// pitch, mass (on a log axis) and axial acceleration vs time (alpha only above [`ALPHA_MIN_AIR_SPEED_M_S`]:
/// at rest in the air it is undefined). Event times are drawn as vertical lines labelled with
/// the event name (where labels do not crowd each other), phase starts are marked on the
/// altitude-downrange curve, and each limit is drawn on the plot of its quantity.
pub fn flight_svgs(m: &Mission, flight: &Flight, limits: &[Limit]) -> Vec<(String, String)> {
    let surface = m.env.earth.reference_radius();
    let value = |q: Quantity, p: &Point| q.value(p, surface);
    let mut out = Vec::new();

    // Altitude over the ground: against the great-circle distance from the (turning) launch site.
    let pts: Vec<(f64, f64)> = flight
        .records
        .iter()
        .map(|r| {
            let d = crate::output::ground_downrange_m(m, &r.point);
            (d * 1e-3, value(Quantity::Altitude, &r.point) * 1e-3)
        })
        .collect();
    let mut chart = Chart::new(
        format!("{}: altitude vs ground downrange", m.name),
        "ground downrange (km)",
        "altitude (km)",
        finite(&pts),
    );
    let mut last_phase = None;
    for (rec, &(x, y)) in flight.records.iter().zip(&pts) {
        if last_phase != Some(rec.phase) {
            last_phase = Some(rec.phase);
            if x.is_finite() && y.is_finite() {
                let name = m
                    .phases
                    .get(rec.phase)
                    .map(|p| p.name.clone())
                    .unwrap_or_default();
                chart.markers.push((x, y, name));
            }
        }
    }
    chart.hlines = limit_lines(limits, Quantity::Altitude, 1e-3, "km");
    out.push(("altitude_vs_downrange".to_string(), render(&chart)));

    let events: Vec<(f64, String)> = flight
        .events
        .iter()
        .map(|e| (e.time_s, e.name.clone()))
        .collect();
    for &(stem, title, q, factor, label) in TIME_PLOTS {
        let pts: Vec<(f64, f64)> = flight
            .records
            .iter()
            .map(|r| {
                // At rest in the air the angle of attack is undefined; skip it there.
                let v = if q == Quantity::Alpha
                    && (r.point.f.air_speed_m_s.is_nan()
                        || r.point.f.air_speed_m_s <= ALPHA_MIN_AIR_SPEED_M_S)
                {
                    f64::NAN
                } else {
                    value(q, &r.point) * factor
                };
                (r.point.t, v)
            })
            .collect();
        let mut chart = Chart::new(
            format!("{}: {title} vs time", m.name),
            "time (s)",
            label,
            finite(&pts),
        );
        chart.vlines = events.clone();
        chart.x_extent = flight.records.iter().map(|r| r.point.t).collect();
        // Mass spans orders of magnitude over staging: a log axis keeps the upper stages readable.
        chart.log_y = q == Quantity::Mass;
        let unit = label
            .rsplit_once('(')
            .map(|(_, u)| u.trim_end_matches(')'))
            .unwrap_or("");
        chart.hlines = limit_lines(limits, q, factor, unit);
        out.push((stem.to_string(), render(&chart)));
    }
    out
}

/// Plots of an optimizer history: the objective (linear) and the largest constraint violation
/// (logarithmic, values below [`LOG_FLOOR`] drawn at the floor) against the iteration.
pub fn history_svgs(history: &[IterRecord]) -> Vec<(String, String)> {
    history_svgs_in(history, "objective (scaled)", &|v| v)
}

/// As [`history_svgs`], the objective drawn as `physical(scaled)` under `label` (its name and
/// unit).
pub fn history_svgs_in(
    history: &[IterRecord],
    label: &str,
    physical: &dyn Fn(f64) -> f64,
) -> Vec<(String, String)> {
    let objective: Vec<(f64, f64)> = history
        .iter()
        .map(|r| (r.iteration as f64, physical(r.objective)))
        .collect();
    let violation: Vec<(f64, f64)> = history
        .iter()
        // f64::max would turn a NaN into the floor: keep it NaN so it is skipped.
        .map(|r| {
            let v = r.max_violation.abs();
            (
                r.iteration as f64,
                if v.is_nan() { v } else { v.max(LOG_FLOOR) },
            )
        })
        .collect();
    let obj = Chart::new(
        "optimizer: objective vs iteration".to_string(),
        "iteration",
        label,
        finite(&objective),
    );
    let mut viol = Chart::new(
        "optimizer: max constraint violation vs iteration".to_string(),
        "iteration",
        "max constraint violation (scaled, log)",
        finite(&violation),
    );
    viol.log_y = true;
    vec![
        ("objective_vs_iteration".to_string(), render(&obj)),
        ("violation_vs_iteration".to_string(), render(&viol)),
    ]
}

/// The lines of the limits on `q`, in plotted units.
fn limit_lines(limits: &[Limit], q: Quantity, factor: f64, unit: &str) -> Vec<(f64, String)> {
    let mut lines = Vec::new();
    for l in limits.iter().filter(|l| l.quantity == q) {
        let v = l.value * factor;
        if !v.is_finite() {
            continue;
        }
        lines.push((v, format!("limit {} {unit}", short(v))));
        if q == Quantity::Alpha && v != 0.0 {
            lines.push((-v, format!("limit {} {unit}", short(-v))));
        }
    }
    lines
}

/// Number with about four significant digits, for labels.
fn short(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".to_string()
        } else {
            s.to_string()
        }
    }
}

/// The finite points, thinned to at most [`MAX_POINTS`].
fn finite(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    thin(pts, MAX_POINTS)
}

/// Keep the first and last points and, in index buckets of the rest, the minimum and maximum.
fn thin(pts: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if pts.len() <= max || max < 4 {
        return pts;
    }
    let n = pts.len();
    let interior = &pts[1..n - 1];
    let buckets = (max - 2) / 2;
    let size = interior.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(max);
    out.push(pts[0]);
    for chunk in interior.chunks(size) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = (lo.min(hi), lo.max(hi));
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out.push(pts[n - 1]);
    out
}

/// Range of the values, widened when empty or degenerate, padded by 5 % when `pad`.
fn range(values: impl Iterator<Item = f64>, pad: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    // Beyond this the axis arithmetic (span, padding, ticks) overflows.
    const BIG: f64 = 1e300;
    let (lo, hi) = (lo.clamp(-BIG, BIG), hi.clamp(-BIG, BIG));
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()) || span == 0.0 {
        let w = (lo.abs() * 0.05).max(1.0);
        return (lo - w, hi + w);
    }
    if pad {
        (lo - 0.05 * span, hi + 0.05 * span)
    } else {
        (lo, hi)
    }
}

/// Range of positive values for a log axis, one decade wider when degenerate.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        let v = v.max(LOG_FLOOR);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (LOG_FLOOR, 1.0);
    }
    // Beyond this the axis arithmetic (products, padding, ticks) overflows.
    const BIG: f64 = 1e300;
    let (lo, hi) = (lo.min(BIG), hi.min(BIG));
    if hi / lo < 10.0 {
        let mid = lo.sqrt() * hi.sqrt();
        return ((mid / 10.0).max(LOG_FLOOR / 10.0), mid * 10.0);
    }
    (lo / 2.0, hi * 2.0)
}

/// The chart as SVG text; a drawing error gives a small SVG with the message.
fn render(chart: &Chart) -> String {
    match try_render(chart) {
        Ok(s) => s,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\"><text x=\"10\" y=\"20\">{}</text></svg>",
            SIZE.0,
            SIZE.1,
            crate::report::escape(&format!("{}: plot failed: {e}", chart.caption))
        ),
    }
}

fn try_render(chart: &Chart) -> Result<String, String> {
    let xs = chart
        .points
        .iter()
        .map(|p| p.0)
        .chain(chart.markers.iter().map(|m| m.0))
        .chain(chart.x_extent.iter().copied());
    let (x0, x1) = range(xs, false);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        // Limits far off the data's scale are left out of the range (and not drawn), so that a
        // huge limit cannot make the axis, its ticks or the drawing unbounded.
        let data = || {
            chart
                .points
                .iter()
                .map(|p| p.1)
                .chain(chart.markers.iter().map(|m| m.1))
        };
        let (d0, d1) = range(data(), false);
        let reach = 2.0 * (d1 - d0).max(d0.abs()).max(d1.abs());
        let near = |v: f64| (v - d0).abs() <= reach || (v - d1).abs() <= reach;
        let hlines: Vec<(f64, String)> =
            chart.hlines.iter().filter(|h| near(h.0)).cloned().collect();
        let chart = &Chart {
            hlines,
            ..chart.clone()
        };
        let ys = data().chain(chart.hlines.iter().map(|h| h.0));
        let builder = |root| {
            let mut b = ChartBuilder::on(root);
            b.caption(&chart.caption, (FONT, 20))
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(75);
            b
        };
        if chart.log_y {
            let (y0, y1) = log_range(ys);
            let y: LogCoord<f64> = (y0..y1).log_scale().into();
            let ctx = builder(&root)
                .build_cartesian_2d(RangedCoordf64::from(x0..x1), y)
                .map_err(|e| e.to_string())?;
            draw(ctx, chart, (y0, y1), &|v: &f64| format!("{v:.0e}"))?;
        } else {
            let (y0, y1) = range(ys, true);
            let ctx = builder(&root)
                .build_cartesian_2d(RangedCoordf64::from(x0..x1), RangedCoordf64::from(y0..y1))
                .map_err(|e| e.to_string())?;
            draw(ctx, chart, (y0, y1), &|v: &f64| short(*v))?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

type Ctx<'a, 'b, Y> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, Y>>;

fn draw<Y>(
    mut ctx: Ctx<'_, '_, Y>,
    chart: &Chart,
    (y0, y1): (f64, f64),
    y_fmt: &dyn Fn(&f64) -> String,
) -> Result<(), String>
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    ctx.configure_mesh()
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .y_label_formatter(y_fmt)
        .x_label_formatter(&|v: &f64| short(*v))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    let xr = ctx.x_range();
    let (x0, x1) = (xr.start, xr.end);
    let small = TextStyle::from((FONT, 11).into_font()).color(&EVENT_COLOR);

    // Event lines, labelled where the label does not crowd the previous one.
    let mut last_px: Option<i32> = None;
    for (t, name) in &chart.vlines {
        if !t.is_finite() || *t < x0 || *t > x1 {
            continue;
        }
        ctx.draw_series(std::iter::once(PathElement::new(
            vec![(*t, y0), (*t, y1)],
            EVENT_COLOR.stroke_width(1),
        )))
        .map_err(err)?;
        let px = ctx.backend_coord(&(*t, y1)).0;
        let right_px = ctx.backend_coord(&(x1, y1)).0;
        if last_px.is_none_or(|l| (px - l).abs() >= 16) {
            last_px = Some(px);
            ctx.draw_series(std::iter::once(
                EmptyElement::at((*t, y1))
                    + Text::new(
                        name.clone(),
                        // Rotated text hangs left of its anchor by one line: anchor it a line
                        // right of the event line, or just left of it at the right edge.
                        (if right_px - px < 20 { -2 } else { 15 }, 4),
                        small.transform(FontTransform::Rotate90),
                    ),
            ))
            .map_err(err)?;
        }
    }

    // Limit lines.
    let limit_text = TextStyle::from((FONT, 12).into_font()).color(&LIMIT_COLOR);
    for (v, label) in &chart.hlines {
        ctx.draw_series(std::iter::once(PathElement::new(
            vec![(x0, *v), (x1, *v)],
            LIMIT_COLOR.stroke_width(2),
        )))
        .map_err(err)?;
        ctx.draw_series(std::iter::once(
            // At the right end, clear of the event labels near lift-off.
            EmptyElement::at((x1, *v))
                + Text::new(
                    label.clone(),
                    (-6, -16),
                    limit_text.pos(Pos::new(HPos::Right, VPos::Top)),
                ),
        ))
        .map_err(err)?;
    }

    // The data.
    if !chart.points.is_empty() {
        ctx.draw_series(LineSeries::new(
            chart.points.iter().copied(),
            SERIES_COLOR.stroke_width(2),
        ))
        .map_err(err)?;
    }

    // Marked points (phase starts), labelled where the label does not crowd the previous one.
    let mut last: Option<(i32, i32)> = None;
    for (x, y, name) in &chart.markers {
        ctx.draw_series(std::iter::once(Circle::new(
            (*x, *y),
            3,
            EVENT_COLOR.filled(),
        )))
        .map_err(err)?;
        let p = ctx.backend_coord(&(*x, *y));
        // Near the right edge, put the label on the left of the point.
        let right_edge = ctx.backend_coord(&(x1, *y)).0;
        let (offset, style) = if right_edge - p.0 < 120 {
            ((-5, 2), small.pos(Pos::new(HPos::Right, VPos::Top)))
        } else {
            ((5, 2), small.clone())
        };
        if last.is_none_or(|l| (p.0 - l.0).abs() >= 40 || (p.1 - l.1).abs() >= 14) {
            last = Some(p);
            ctx.draw_series(std::iter::once(
                EmptyElement::at((*x, *y)) + Text::new(name.clone(), offset, style),
            ))
            .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thin_keeps_extremes_and_ends() {
        // A spike in the middle of a long series must survive thinning (the reason for min/max buckets).
        let mut pts: Vec<(f64, f64)> = (0..100_000).map(|i| (i as f64, 0.0)).collect();
        pts[54_321].1 = 7.0;
        pts[99_999].1 = -1.0;
        let t = thin(pts, 1000);
        assert!(t.len() <= 1000);
        assert_eq!(t[0], (0.0, 0.0));
        assert_eq!(*t.last().unwrap(), (99_999.0, -1.0));
        assert!(t.contains(&(54_321.0, 7.0)));
        assert!(t.windows(2).all(|w| w[0].0 < w[1].0), "order kept");
    }

    #[test]
    fn degenerate_ranges_are_widened() {
        assert_eq!(range(std::iter::empty(), true), (0.0, 1.0));
        let (a, b) = log_range([1e308, 1e308].into_iter());
        assert!(a.is_finite() && b.is_finite() && a < b, "{a} {b}");
        let (a, b) = range([5.0, 5.0, f64::NAN].into_iter(), true);
        assert!(a < 5.0 && b > 5.0);
        let (a, b) = log_range([0.0, 0.0].into_iter());
        assert!(a > 0.0 && b > a && a <= LOG_FLOOR && b >= LOG_FLOOR);
    }
}
