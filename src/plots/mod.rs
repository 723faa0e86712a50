//! SVG plots of a flight, of an optimizer history and of several runs side by side, as
//! `(file stem, SVG text)` pairs. Nothing here panics on odd data: non-finite points are
//! skipped, empty or constant series get a widened range, and limits far off the data's scale
//! are left out. The drawing itself is in [`chart`].

mod chart;

pub use chart::LOG_FLOOR;

use crate::mission::{Flight, Mission};
use crate::optimizer::formulation::{PathConstraint, PathKind};
use crate::optimizer::sqp::IterRecord;
use crate::output::{ground_downrange_m, ground_point_deg};
use crate::quantity::Quantity;
use chart::{short, Chart, LimitCurve, Marker, Series};
use rayon::prelude::*;

/// Most points drawn for one series; longer series are thinned keeping each bucket's
/// minimum and maximum (and the first and last points), so peaks survive.
pub const MAX_POINTS: usize = 4000;
/// Stroke colour of the data series of a single run, as written in the SVG.
pub const SERIES_STROKE: &str = "#1F77B4";
/// Stroke colour of limit lines.
pub const LIMIT_STROKE: &str = "#D62728";
/// Stroke colour of the phase/event boundary lines.
pub const EVENT_STROKE: &str = "#7F7F7F";
/// Colours of the runs of an overlay, in order (after these, the colours repeat dashed).
pub const RUN_STROKES: [&str; 8] = [
    SERIES_STROKE,
    "#FF7F0E",
    "#2CA02C",
    "#9467BD",
    "#8C564B",
    "#E377C2",
    "#BCBD22",
    "#17BECF",
];
const RUN_DASHES: [&str; 3] = ["8 4", "2 3", "10 3 2 3"];
/// Alpha is drawn only where the air speed exceeds this: at rest in the air (a vehicle on
/// its pad has an air speed of round-off size, ~1e-14 m/s) its direction is undefined.
pub const ALPHA_MIN_AIR_SPEED_M_S: f64 = 1e-6;
/// Burns closer together than this (s) are one burn of the powered view.
pub const BURN_GAP_S: f64 = 120.0;
/// The powered view shows at most this much (s) of each burn.
pub const BURN_VIEW_S: f64 = 600.0;
/// The powered view is drawn only when its windows cover less than this part of the flight.
pub const POWERED_VIEW_MAX_SHARE: f64 = 0.6;
/// Most windows of a powered view (the closest burns are joined beyond this).
pub const MAX_WINDOWS: usize = 6;
/// Stem suffix of a plot's powered view.
pub const POWERED_SUFFIX: &str = "_powered";

/// The columns of `trajectory.csv` the plots read, the columns of a [`Track`].
pub const TRACK_COLUMNS: &[&str] = &[
    "time_s",
    "altitude_m",
    "ground_downrange_m",
    "speed_m_s",
    "air_speed_m_s",
    "q_pa",
    "alpha_deg",
    "pitch_deg",
    "mass_kg",
    "axial_accel_g",
    "thrust_n",
];

/// The plotted numbers of one run, by column of [`TRACK_COLUMNS`]; from a flight or read back
/// from its `trajectory.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub label: String,
    /// One vector per name of [`TRACK_COLUMNS`], in that order, all of one length.
    pub columns: Vec<Vec<f64>>,
}

impl Track {
    pub fn from_flight(label: &str, m: &Mission, flight: &Flight) -> Track {
        let surface = m.env.earth.reference_radius();
        let columns = TRACK_COLUMNS
            .iter()
            .map(|&name| {
                let q = Quantity::from_name(name);
                flight
                    .records
                    .iter()
                    .map(|r| match (name, q) {
                        ("ground_downrange_m", _) => ground_downrange_m(m, &r.point),
                        (_, Some(q)) => q.value(&r.point, surface),
                        (_, None) => f64::NAN,
                    })
                    .collect()
            })
            .collect();
        Track {
            label: label.to_string(),
            columns,
        }
    }

    /// The column of that name (empty for a name not in [`TRACK_COLUMNS`]).
    pub fn column(&self, name: &str) -> &[f64] {
        TRACK_COLUMNS
            .iter()
            .position(|&c| c == name)
            .and_then(|i| self.columns.get(i))
            .map_or(&[], |v| v.as_slice())
    }

    /// Points (x column, y column times `factor`); alpha is NaN where it is undefined.
    fn points(&self, x: &str, y: &str, x_factor: f64, factor: f64) -> Vec<(f64, f64)> {
        let air = self.column("air_speed_m_s");
        self.column(x)
            .iter()
            .zip(self.column(y))
            .enumerate()
            .map(|(i, (&a, &b))| {
                let undefined = y == "alpha_deg"
                    && air
                        .get(i)
                        .is_none_or(|v| v.is_nan() || *v <= ALPHA_MIN_AIR_SPEED_M_S);
                (a * x_factor, if undefined { f64::NAN } else { b * factor })
            })
            .collect()
    }
}

/// A time plot: stem, title, column, factor from the column's unit to the plotted one, axis
/// label, logarithmic.
struct TimePlot {
    stem: &'static str,
    title: &'static str,
    column: &'static str,
    factor: f64,
    label: &'static str,
    unit: &'static str,
    log: bool,
}

const TIME_PLOTS: &[TimePlot] = &[
    TimePlot {
        stem: "altitude_vs_time",
        title: "altitude",
        column: "altitude_m",
        factor: 1e-3,
        label: "altitude (km)",
        unit: "km",
        log: false,
    },
    TimePlot {
        stem: "speed_vs_time",
        title: "inertial speed",
        column: "speed_m_s",
        factor: 1e-3,
        label: "speed (km/s)",
        unit: "km/s",
        log: false,
    },
    TimePlot {
        stem: "dynamic_pressure_vs_time",
        title: "dynamic pressure",
        column: "q_pa",
        factor: 1e-3,
        label: "dynamic pressure (kPa)",
        unit: "kPa",
        log: false,
    },
    TimePlot {
        stem: "alpha_vs_time",
        title: "angle of attack",
        column: "alpha_deg",
        factor: 1.0,
        label: "angle of attack (deg)",
        unit: "deg",
        log: false,
    },
    TimePlot {
        stem: "pitch_vs_time",
        title: "pitch",
        column: "pitch_deg",
        factor: 1.0,
        label: "pitch (deg)",
        unit: "deg",
        log: false,
    },
    // Mass spans orders of magnitude over staging: a log axis keeps the upper stages readable.
    TimePlot {
        stem: "mass_vs_time",
        title: "mass",
        column: "mass_kg",
        factor: 1.0,
        label: "mass (kg)",
        unit: "kg",
        log: true,
    },
    TimePlot {
        stem: "axial_accel_vs_time",
        title: "axial acceleration",
        column: "axial_accel_g",
        factor: 1.0,
        label: "axial acceleration (g)",
        unit: "g",
        log: false,
    },
];

/// The time windows of the powered flight, from (time, thrust) samples in time order: each burn
/// (thrust above 0; burns less than [`BURN_GAP_S`] apart are one), at most its first
/// [`BURN_VIEW_S`], padded by 5 % (at least 1 s), at most [`MAX_WINDOWS`] of them (the closest
/// joined). `None` without thrust, or when the windows
/// would cover [`POWERED_VIEW_MAX_SHARE`] of the flight or more (the whole-flight plot shows it).
pub fn powered_windows(samples: &[(f64, f64)]) -> Option<Vec<(f64, f64)>> {
    let times = samples.iter().map(|s| s.0).filter(|t| t.is_finite());
    let (t0, t1) = times
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    if t1 <= t0 {
        return None;
    }
    // Burns: runs of powered samples, joined across short unpowered stretches.
    let mut burns: Vec<(f64, f64)> = Vec::new();
    let mut coasting = true;
    for &(t, thrust) in samples.iter().filter(|s| s.0.is_finite()) {
        if thrust.is_nan() || thrust <= 0.0 {
            coasting = true;
            continue;
        }
        match burns.last_mut() {
            Some(b) if !coasting || t - b.1 <= BURN_GAP_S => b.1 = b.1.max(t),
            _ => burns.push((t, t)),
        }
        coasting = false;
    }
    let mut windows: Vec<(f64, f64)> = Vec::new();
    for (s, e) in burns {
        let e = e.min(s + BURN_VIEW_S);
        let pad = (0.05 * (e - s)).max(1.0);
        let w = ((s - pad).max(t0), (e + pad).min(t1));
        match windows.last_mut() {
            Some(last) if w.0 <= last.1 => last.1 = last.1.max(w.1),
            _ => windows.push(w),
        }
    }
    // Many short burns: the closest ones are shown together.
    while windows.len() > MAX_WINDOWS {
        let k = (1..windows.len())
            .min_by(|&i, &j| {
                let gap = |k: usize| windows[k].0 - windows[k - 1].1;
                gap(i).total_cmp(&gap(j))
            })
            .unwrap_or(1);
        windows[k - 1].1 = windows[k].1;
        windows.remove(k);
    }
    let shown: f64 = windows.iter().map(|w| w.1 - w.0).sum();
    (!windows.is_empty() && shown < POWERED_VIEW_MAX_SHARE * (t1 - t0)).then_some(windows)
}

/// Where the flight came down: its last record, when it ended descending at (or below) its
/// impact altitude or the altitude it started from.
fn impact(m: &Mission, flight: &Flight) -> Option<usize> {
    let last = flight.records.len().checked_sub(1)?;
    let surface = m.env.earth.reference_radius();
    let alt = |k: usize| Quantity::Altitude.value(&flight.records[k].point, surface);
    let ground = m.impact_altitude_m.max(alt(0));
    (alt(last) <= ground + 1.0 && flight.records[last].point.x.vr_m_s < 0.0).then_some(last)
}

/// A flight that does not reach orbit: it came down, or its last osculating perigee is below
/// the surface.
fn suborbital(m: &Mission, flight: &Flight) -> bool {
    impact(m, flight).is_some()
        || flight.last().is_some_and(|r| {
            Quantity::PerigeeAltitude.value(&r.point, m.env.earth.reference_radius()) < 0.0
        })
}

/// The curves of the path limits on `column`, against `x` (one value per record), in plotted
/// units: drawn only where the limit applies (its phases, and its gate open), where it is
/// relaxed by the gate's ramp, and at plus and minus the limit for a limit on the absolute
/// value.
fn limit_curves(
    limits: &[PathConstraint],
    flight: &Flight,
    column: &str,
    x: &[f64],
    factor: f64,
    unit: &str,
) -> Vec<LimitCurve> {
    let mut out = Vec::new();
    for c in limits.iter().filter(|c| c.quantity.name() == column) {
        let bound: Vec<f64> = flight
            .records
            .iter()
            .map(|r| {
                let b = c
                    .in_phase(r.phase)
                    .then(|| c.bound_at(r.point.f.q_pa))
                    .flatten();
                b.map_or(f64::NAN, |b| b * factor)
            })
            .collect();
        let gate = c
            .while_q_above_pa
            .map(|g| format!(" where q > {} kPa", short(g * 1e-3)))
            .unwrap_or_default();
        let signs: &[f64] = if c.kind == PathKind::MaxAbs && c.limit != 0.0 {
            &[1.0, -1.0]
        } else {
            &[1.0]
        };
        for &sign in signs {
            let level = sign * c.limit * factor;
            out.push(LimitCurve {
                label: format!("limit {} {unit}{gate}", short(level)),
                level,
                points: x.iter().zip(&bound).map(|(&x, &b)| (x, sign * b)).collect(),
            });
        }
    }
    out
}

/// Plots of a flight: altitude vs ground downrange (phase starts and the impact point marked),
/// altitude, speed, dynamic pressure, alpha, pitch, mass (log axis) and axial acceleration vs
/// time with a vertical line per event, each beside its powered view (`<stem>_powered`, see
/// [`powered_windows`]) when the flight coasts for long, and for a suborbital flight on a round
/// earth its ground track. Each path limit is drawn on the plot of its quantity, only where it
/// applies.
pub fn flight_svgs(
    m: &Mission,
    flight: &Flight,
    limits: &[PathConstraint],
) -> Vec<(String, String)> {
    let track = Track::from_flight(&m.name, m, flight);
    // Drawn in parallel below: each chart's text is its own.
    let mut out: Vec<Chart> = Vec::new();
    let impact = impact(m, flight);

    let downrange: Vec<f64> = track
        .column("ground_downrange_m")
        .iter()
        .map(|d| d * 1e-3)
        .collect();
    let pts = track.points("ground_downrange_m", "altitude_m", 1e-3, 1e-3);
    let mut c = Chart::new(
        "altitude_vs_downrange",
        format!("{}: altitude vs ground downrange", m.name),
        "ground downrange (km)",
        "altitude (km)",
    );
    let mut last_phase = None;
    for (rec, &(x, y)) in flight.records.iter().zip(&pts) {
        if last_phase != Some(rec.phase) {
            last_phase = Some(rec.phase);
            let name = m.phases.get(rec.phase).map_or("", |p| p.name.as_str());
            c.markers.push(Marker {
                x,
                y,
                label: name.to_string(),
            });
        }
    }
    if let Some(i) = impact {
        let (x, y) = pts[i];
        c.markers.push(Marker {
            x,
            y,
            label: format!("impact, {} km downrange", short(x)),
        });
    }
    c.limits = limit_curves(limits, flight, "altitude_m", &downrange, 1e-3, "km");
    c.pad_x = true;
    c.series.push(single(&m.name, pts));
    out.push(c);

    let events: Vec<(f64, String)> = flight
        .events
        .iter()
        .map(|e| (e.time_s, e.name.clone()))
        .collect();
    let time = track.column("time_s");
    let thrust: Vec<(f64, f64)> = time
        .iter()
        .copied()
        .zip(track.column("thrust_n").iter().copied())
        .collect();
    let windows = powered_windows(&thrust);
    for p in TIME_PLOTS {
        let mut c = Chart::new(
            p.stem,
            format!("{}: {} vs time", m.name, p.title),
            "time (s)",
            p.label,
        );
        c.series.push(single(
            &m.name,
            track.points("time_s", p.column, 1.0, p.factor),
        ));
        c.events = events.clone();
        c.x_extent = time.to_vec();
        c.log_y = p.log;
        c.limits = limit_curves(limits, flight, p.column, time, p.factor, p.unit);
        if let Some(w) = &windows {
            let mut powered = c.clone();
            powered.id = format!("{}{POWERED_SUFFIX}", p.stem);
            powered.caption = format!("{}: {} vs time, powered flight", m.name, p.title);
            powered.window = Some(w.clone());
            out.extend([c, powered]);
        } else {
            out.push(c);
        }
    }

    if suborbital(m, flight) {
        let ground: Vec<Option<(f64, f64)>> = flight
            .records
            .iter()
            .map(|r| ground_point_deg(m, &r.point))
            .collect();
        if ground.iter().all(Option::is_some) && !ground.is_empty() {
            let pts: Vec<(f64, f64)> = ground.iter().flatten().map(|&(la, lo)| (lo, la)).collect();
            let mut c = Chart::new(
                "ground_track",
                format!("{}: ground track", m.name),
                "longitude east of the launch site (deg)",
                "geocentric latitude (deg)",
            );
            c.markers.push(Marker {
                x: pts[0].0,
                y: pts[0].1,
                label: "launch".into(),
            });
            if let Some(i) = impact {
                c.markers.push(Marker {
                    x: pts[i].0,
                    y: pts[i].1,
                    label: format!(
                        "impact: latitude {} deg, longitude {} deg",
                        short(pts[i].1),
                        short(pts[i].0)
                    ),
                });
            }
            c.series.push(single(&m.name, pts));
            c.pad_x = true;
            out.push(c);
        }
    }
    out.par_iter()
        .map(|c| (c.id.clone(), chart::render(c)))
        .collect()
}

/// The one series of a single run.
fn single(label: &str, points: Vec<(f64, f64)>) -> Series {
    Series {
        label: label.to_string(),
        color: SERIES_STROKE,
        dash: None,
        points: finite(&points),
    }
}

/// The series of run `i` of an overlay.
fn run_series(i: usize, label: &str, points: Vec<(f64, f64)>) -> Series {
    let k = RUN_STROKES.len();
    Series {
        label: label.to_string(),
        color: RUN_STROKES[i % k],
        dash: (i >= k).then(|| RUN_DASHES[(i / k - 1) % RUN_DASHES.len()]),
        points: finite(&points),
    }
}

/// Several runs overlaid, one series per run with a legend of their labels: altitude vs ground
/// downrange, and the time plots of [`flight_svgs`], with the powered view of all the runs'
/// burns together.
pub fn overlay_svgs(tracks: &[Track]) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut c = Chart::new(
        "altitude_vs_downrange",
        "altitude vs ground downrange".into(),
        "ground downrange (km)",
        "altitude (km)",
    );
    c.legend = true;
    c.pad_x = true;
    for (i, t) in tracks.iter().enumerate() {
        c.series.push(run_series(
            i,
            &t.label,
            t.points("ground_downrange_m", "altitude_m", 1e-3, 1e-3),
        ));
    }
    out.push((c.id.clone(), chart::render(&c)));

    let mut thrust: Vec<(f64, f64)> = tracks
        .iter()
        .flat_map(|t| {
            t.column("time_s")
                .iter()
                .copied()
                .zip(t.column("thrust_n").iter().copied())
        })
        .collect();
    thrust.sort_by(|a, b| a.0.total_cmp(&b.0));
    let windows = powered_windows(&thrust);
    for p in TIME_PLOTS {
        let mut c = Chart::new(p.stem, format!("{} vs time", p.title), "time (s)", p.label);
        c.legend = true;
        c.log_y = p.log;
        for (i, t) in tracks.iter().enumerate() {
            c.series.push(run_series(
                i,
                &t.label,
                t.points("time_s", p.column, 1.0, p.factor),
            ));
            c.x_extent.extend_from_slice(t.column("time_s"));
        }
        out.push((p.stem.to_string(), chart::render(&c)));
        if let Some(w) = &windows {
            c.id = format!("{}{POWERED_SUFFIX}", p.stem);
            c.caption = format!("{} vs time, powered flight", p.title);
            c.window = Some(w.clone());
            out.push((c.id.clone(), chart::render(&c)));
        }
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
    let mut obj = Chart::new(
        "objective_vs_iteration",
        "optimizer: objective vs iteration".into(),
        "iteration",
        label,
    );
    obj.series.push(single("objective", objective));
    let mut viol = Chart::new(
        "violation_vs_iteration",
        "optimizer: max constraint violation vs iteration".into(),
        "iteration",
        "max constraint violation (scaled, log)",
    );
    viol.series.push(single("violation", violation));
    viol.log_y = true;
    vec![
        (obj.id.clone(), chart::render(&obj)),
        (viol.id.clone(), chart::render(&viol)),
    ]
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
    fn powered_windows_cut_out_long_coasts() {
        // Burns 0-100 s and 5000-5050 s of a 6000 s flight (samples every 10 s), a 30 s
        // staging coast inside the first.
        let samples: Vec<(f64, f64)> = (0..=600)
            .map(|i| {
                let t = 10.0 * i as f64;
                let on =
                    (t <= 100.0 && !(40.0..70.0).contains(&t)) || (5000.0..=5050.0).contains(&t);
                (t, if on { 1e5 } else { 0.0 })
            })
            .collect();
        let w = powered_windows(&samples).expect("a long coast");
        assert_eq!(w.len(), 2, "{w:?}");
        assert_eq!(w[0], (0.0, 105.0));
        assert_eq!(w[1], (4997.5, 5052.5));
        // A burn longer than BURN_VIEW_S is shown for its first BURN_VIEW_S.
        let long: Vec<(f64, f64)> = (0..=100_000).map(|i| (i as f64, 1.0)).collect();
        assert_eq!(
            powered_windows(&long),
            Some(vec![(0.0, BURN_VIEW_S + 30.0)])
        );
        // Powered most of the time, or never: no powered view.
        let most: Vec<(f64, f64)> = (0..=100).map(|i| (i as f64, f64::from(i < 90))).collect();
        assert_eq!(powered_windows(&most), None);
        // Sparse samples of one long burn are one burn, however far apart.
        let sparse: Vec<(f64, f64)> = (0..=100).map(|i| (600.0 * i as f64, 1.0)).collect();
        assert_eq!(powered_windows(&sparse), Some(vec![(0.0, 630.0)]));
        // Nine short burns, in pairs 300 s apart 20000 s from each other: the closest are
        // joined, down to MAX_WINDOWS windows.
        let pulses: Vec<(f64, f64)> = (0..=800)
            .map(|i| (100.0 * i as f64, f64::from(i % 200 == 0 || i % 200 == 3)))
            .collect();
        let w = powered_windows(&pulses).unwrap();
        assert_eq!(w.len(), MAX_WINDOWS, "{w:?}");
        assert_eq!(w[0], (0.0, 301.0), "the first pair joined");
        let never: Vec<(f64, f64)> = (0..=100).map(|i| (i as f64, 0.0)).collect();
        assert_eq!(powered_windows(&never), None);
        assert_eq!(powered_windows(&[]), None);
    }
}
