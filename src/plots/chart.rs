//! A small SVG chart writer: a linear x axis, which may be cut into segments to leave out long
//! coasts, a linear or logarithmic y axis, data series, limit curves, event lines and marked
//! points. Coordinates are written to 1/100 px. Labels are laid out so that none is dropped
//! and none overlaps another: event labels are spread apart along the top of the plot (a short
//! leader joins a moved label to its line), the others take the first free place of a list.

use super::{EVENT_STROKE, LIMIT_STROKE};
use crate::markup::escape;
use std::fmt::Write;

/// Size of every chart (px).
pub const WIDTH: f64 = 800.0;
pub const HEIGHT: f64 = 500.0;
const LEFT: f64 = 84.0;
const RIGHT: f64 = 24.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 56.0;
/// Space between two segments of a cut x axis (px).
const CUT_GAP: f64 = 14.0;
/// Values below this are drawn at this value on logarithmic axes.
pub const LOG_FLOOR: f64 = 1e-12;
/// Font size of event, limit and point labels (px).
const LABEL_FONT: f64 = 11.0;
/// Width of a character as a fraction of the font size (on the wide side for sans-serif).
const CHAR_WIDTH: f64 = 0.62;

/// A data series; non-finite points break the line.
#[derive(Clone)]
pub struct Series {
    pub label: String,
    pub color: &'static str,
    pub dash: Option<&'static str>,
    pub points: Vec<(f64, f64)>,
}

/// A limit: the bound it sets along x (non-finite where it does not apply, so that it is drawn
/// only where it does), and its nominal value, which the y axis spans when it is near the data.
#[derive(Clone)]
pub struct LimitCurve {
    pub label: String,
    pub level: f64,
    pub points: Vec<(f64, f64)>,
}

/// A marked point with a label.
#[derive(Clone)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// One chart to draw.
#[derive(Clone)]
pub struct Chart {
    /// Unique on a page that inlines several charts (it names the clip path).
    pub id: String,
    pub caption: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub limits: Vec<LimitCurve>,
    /// Vertical lines at x, with a label.
    pub events: Vec<(f64, String)>,
    pub markers: Vec<Marker>,
    /// More x values the axis must span (a time plot spans the whole flight even where its
    /// quantity is undefined).
    pub x_extent: Vec<f64>,
    /// The x ranges shown, in order, on an axis cut between them; `None`: the whole data.
    pub window: Option<Vec<(f64, f64)>>,
    pub log_y: bool,
    /// Pad the x range by 3 % (for points marked at its ends).
    pub pad_x: bool,
    /// A legend of the series' labels.
    pub legend: bool,
}

impl Chart {
    pub fn new(id: &str, caption: String, x_label: &str, y_label: &str) -> Chart {
        Chart {
            id: id.to_string(),
            caption,
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
            limits: Vec::new(),
            events: Vec::new(),
            markers: Vec::new(),
            x_extent: Vec::new(),
            window: None,
            log_y: false,
            pad_x: false,
            legend: false,
        }
    }
}

/// A pixel coordinate as written: two decimals, trailing zeros dropped.
fn px(v: f64) -> String {
    // Far outside the canvas a point only sets the direction of a clipped line.
    let v = v.clamp(-1e5, 1e5);
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// Number with about four significant digits, for labels.
pub fn short(v: f64) -> String {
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

/// Beyond this the axis arithmetic (span, padding, ticks) overflows.
const BIG: f64 = 1e300;

/// Range of the values, widened when empty or degenerate, padded by 5 % when `pad`.
pub fn range(values: impl Iterator<Item = f64>, pad: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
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
pub fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        let v = v.max(LOG_FLOOR);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (LOG_FLOOR, 1.0);
    }
    let (lo, hi) = (lo.min(BIG), hi.min(BIG));
    if hi / lo < 10.0 {
        let mid = lo.sqrt() * hi.sqrt();
        return ((mid / 10.0).max(LOG_FLOOR / 10.0), mid * 10.0);
    }
    (lo / 2.0, hi * 2.0)
}

/// Round tick values in [lo, hi], about `target` of them.
fn linear_ticks(lo: f64, hi: f64, target: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return vec![lo];
    }
    let raw = span / target.max(1.0);
    let e = raw.log10().floor() as i32;
    let norm = raw / 10f64.powi(e);
    let m = if norm < 1.5 {
        1.0
    } else if norm < 3.0 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    // k m 10^e, dividing by 10^-e for small steps so that 0.1 steps give 0.3, not 0.30000000000000004.
    let value = |k: f64| {
        if e < 0 {
            k * m / 10f64.powi(-e)
        } else {
            k * m * 10f64.powi(e)
        }
    };
    let step = value(1.0);
    // Ends that are a tick but for round-off are ticks.
    let (first, last) = ((lo / step - 1e-9).ceil(), (hi / step + 1e-9).floor());
    let mut out = Vec::new();
    let mut k = first;
    while k <= last && out.len() < 100 {
        out.push(if k == 0.0 { 0.0 } else { value(k) });
        k += 1.0;
    }
    out
}

/// Decades in [lo, hi], with 2 and 5 between them when there are few.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().ceil() as i32, hi.log10().floor() as i32);
    let every = ((b - a + 1) / 10).max(1);
    let mut out: Vec<f64> = (a..=b)
        .filter(|e| (e - a) % every == 0)
        .map(|e| 10f64.powi(e))
        .collect();
    if b - a < 2 {
        for e in (a - 1)..=b {
            for m in [2.0, 5.0] {
                let v = m * 10f64.powi(e);
                if v >= lo && v <= hi {
                    out.push(v);
                }
            }
        }
        out.sort_by(f64::total_cmp);
    }
    out
}

/// Width of a text in px.
fn text_width(s: &str, size: f64) -> f64 {
    s.chars().count() as f64 * size * CHAR_WIDTH
}

/// An axis-aligned box: x0, y0, x1, y1.
#[derive(Clone, Copy, Debug)]
struct Box4(f64, f64, f64, f64);

impl Box4 {
    fn overlap(&self, o: &Box4) -> f64 {
        let w = (self.2.min(o.2) - self.0.max(o.0)).max(0.0);
        let h = (self.3.min(o.3) - self.1.max(o.1)).max(0.0);
        w * h
    }
    fn inside(&self, o: &Box4) -> bool {
        self.0 >= o.0 && self.1 >= o.1 && self.2 <= o.2 && self.3 <= o.3
    }
}

/// A place for a label: its box, its text anchor and the point it labels.
type LabelSpot = (Box4, (f64, f64), (f64, f64));

/// The labels placed so far.
struct Placer {
    taken: Vec<Box4>,
    area: Box4,
}

impl Placer {
    /// The first candidate inside the area that overlaps nothing placed, else the one that
    /// overlaps least; it is then taken.
    fn place(&mut self, candidates: &[Box4]) -> usize {
        let cost = |b: &Box4| -> f64 {
            let out = if b.inside(&self.area) { 0.0 } else { 1e9 };
            out + self.taken.iter().map(|t| t.overlap(b)).sum::<f64>()
        };
        let best = candidates
            .iter()
            .position(|b| cost(b) == 0.0)
            .unwrap_or_else(|| {
                (0..candidates.len())
                    .min_by(|&i, &j| cost(&candidates[i]).total_cmp(&cost(&candidates[j])))
                    .unwrap_or(0)
            });
        if let Some(b) = candidates.get(best) {
            self.taken.push(*b);
        }
        best
    }
}

/// Positions near `want` (sorted) at least `gap` apart within [lo, hi], each as close to its
/// own as the others allow (pooled adjacent violators on `want[i] - i gap`); closer than `gap`
/// only when they cannot all fit.
fn spread(want: &[f64], gap: f64, lo: f64, hi: f64) -> Vec<f64> {
    let n = want.len();
    if n == 0 {
        return Vec::new();
    }
    let gap = if n > 1 {
        gap.min((hi - lo) / (n - 1) as f64)
    } else {
        gap
    };
    // Blocks of (sum of z, count); z_i = want_i - i gap must become non-decreasing.
    let mut blocks: Vec<(f64, usize)> = Vec::new();
    for (i, w) in want.iter().enumerate() {
        blocks.push((w - i as f64 * gap, 1));
        while blocks.len() > 1 {
            let (s1, n1) = blocks[blocks.len() - 1];
            let (s0, n0) = blocks[blocks.len() - 2];
            if s0 / n0 as f64 <= s1 / n1 as f64 {
                break;
            }
            blocks.pop();
            *blocks.last_mut().unwrap() = (s0 + s1, n0 + n1);
        }
    }
    let mut out = Vec::with_capacity(n);
    for (s, c) in blocks {
        for _ in 0..c {
            let i = out.len();
            out.push(s / c as f64 + i as f64 * gap);
        }
    }
    // Into the range, keeping the spacing.
    for i in 0..n {
        let floor = if i == 0 { lo } else { out[i - 1] + gap };
        out[i] = out[i].max(floor);
    }
    for i in (0..n).rev() {
        let ceil = if i == n - 1 { hi } else { out[i + 1] - gap };
        out[i] = out[i].min(ceil);
    }
    out
}

/// The x axis: segments of data values and the pixels they take.
struct XAxis {
    /// (a, b, px0, px1)
    segments: Vec<(f64, f64, f64, f64)>,
}

impl XAxis {
    fn segment(&self, x: f64) -> Option<usize> {
        self.segments
            .iter()
            .position(|&(a, b, _, _)| x >= a && x <= b)
    }
    fn map_in(&self, k: usize, x: f64) -> f64 {
        let (a, b, p0, p1) = self.segments[k];
        p0 + (x - a) / (b - a) * (p1 - p0)
    }
    fn map(&self, x: f64) -> Option<f64> {
        self.segment(x).map(|k| self.map_in(k, x))
    }
}

/// The chart as SVG text.
pub fn render(c: &Chart) -> String {
    let (left, right, top, bottom) = (LEFT, WIDTH - RIGHT, TOP, HEIGHT - BOTTOM);
    let id: String =
        c.id.chars()
            .map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '-' })
            .collect();

    // The x segments.
    let windows: Vec<(f64, f64)> = c
        .window
        .iter()
        .flatten()
        .copied()
        .filter(|(a, b)| a.is_finite() && b.is_finite() && a < b)
        .map(|(a, b)| (a.clamp(-BIG, BIG), b.clamp(-BIG, BIG)))
        .collect();
    let windows = if windows.is_empty() {
        let xs = c
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0))
            .chain(c.markers.iter().map(|m| m.x))
            .chain(c.x_extent.iter().copied());
        let (a, b) = range(xs, false);
        let pad = if c.pad_x { 0.03 * (b - a) } else { 0.0 };
        vec![(a - pad, b + pad)]
    } else {
        windows
    };
    let cut = windows.len() > 1;
    let total: f64 = windows.iter().map(|(a, b)| b - a).sum();
    let avail = right - left - CUT_GAP * (windows.len() - 1) as f64;
    // Each segment's width follows its span, but none is narrower than a quarter of its share.
    let weights: Vec<f64> = windows
        .iter()
        .map(|(a, b)| ((b - a) / total).max(0.25 / windows.len() as f64))
        .collect();
    let wsum: f64 = weights.iter().sum();
    let mut x_px = left;
    let mut segments = Vec::new();
    for (&(a, b), w) in windows.iter().zip(&weights) {
        let width = avail * w / wsum;
        segments.push((a, b, x_px, x_px + width));
        x_px += width + CUT_GAP;
    }
    let xaxis = XAxis { segments };
    let in_view = |x: f64| xaxis.segment(x).is_some();

    // The y range: the data in view, then the limits near it (far ones are not drawn, so that a
    // huge limit cannot make the axis unbounded).
    let data = || {
        c.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| in_view(p.0))
            .map(|p| p.1)
            .chain(c.markers.iter().filter(|m| in_view(m.x)).map(|m| m.y))
    };
    let (d0, d1) = range(data(), false);
    let reach = 2.0 * (d1 - d0).max(d0.abs()).max(d1.abs());
    let near = |v: f64| v.is_finite() && ((v - d0).abs() <= reach || (v - d1).abs() <= reach);
    let limits: Vec<&LimitCurve> = c
        .limits
        .iter()
        .filter(|l| near(l.level) && (!c.log_y || l.level > 0.0))
        .collect();
    let ys = data().chain(limits.iter().map(|l| l.level));
    let (y0, y1) = if c.log_y {
        log_range(ys)
    } else {
        range(ys, true)
    };
    let fy = |y: f64| -> f64 {
        let t = if c.log_y {
            (y.max(LOG_FLOOR).log10() - y0.log10()) / (y1.log10() - y0.log10())
        } else {
            (y - y0) / (y1 - y0)
        };
        bottom - t * (bottom - top)
    };

    let mut o = String::new();
    let _ = writeln!(
        o,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\">",
        w = WIDTH,
        h = HEIGHT
    );
    let _ = writeln!(
        o,
        "<rect x=\"0\" y=\"0\" width=\"{WIDTH}\" height=\"{HEIGHT}\" fill=\"#FFFFFF\"/>"
    );
    let _ = writeln!(
        o,
        "<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"16\">{}</text>",
        px(WIDTH / 2.0),
        escape(&c.caption)
    );
    o.push_str("<defs>");
    let _ = write!(o, "<clipPath id=\"clip-{id}\">");
    for &(_, _, p0, p1) in &xaxis.segments {
        let _ = write!(
            o,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/>",
            px(p0),
            px(top),
            px(p1 - p0),
            px(bottom - top)
        );
    }
    o.push_str("</clipPath>");
    // Each segment's own, for the lines drawn in it (their ends reach past its edges).
    for (k, &(_, _, p0, p1)) in xaxis.segments.iter().enumerate() {
        let _ = write!(
            o,
            "<clipPath id=\"clip-{id}-{k}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
            px(p0),
            px(top),
            px(p1 - p0),
            px(bottom - top)
        );
    }
    o.push_str("</defs>\n");

    // Grid, ticks and tick labels.
    let y_ticks = if c.log_y {
        log_ticks(y0, y1)
    } else {
        linear_ticks(y0, y1, 8.0)
    };
    let y_fmt = |v: f64| {
        if c.log_y {
            format!("{v:.0e}")
        } else {
            short(v)
        }
    };
    for &v in &y_ticks {
        let y = fy(v);
        for &(_, _, p0, p1) in &xaxis.segments {
            let _ = writeln!(
                o,
                "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#E4E4E4\" stroke-width=\"1\"/>",
                px(p0),
                px(p1),
                y = px(y)
            );
        }
        let _ = writeln!(
            o,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\" font-size=\"12\">{}</text>",
            px(left - 6.0),
            px(y + 4.0),
            escape(&y_fmt(v))
        );
    }
    let mut last_label_end = f64::NEG_INFINITY;
    for (k, &(a, b, p0, p1)) in xaxis.segments.iter().enumerate() {
        for v in linear_ticks(a, b, ((p1 - p0) / 90.0).max(1.5)) {
            let x = xaxis.map_in(k, v);
            let _ = writeln!(
                o,
                "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\" stroke=\"#E4E4E4\" stroke-width=\"1\"/>",
                px(top),
                px(bottom),
                x = px(x)
            );
            let text = short(v);
            let w = text_width(&text, 12.0);
            // A tick label that would touch the previous one is left out (its grid line stays).
            if x - w / 2.0 > last_label_end + 6.0 {
                last_label_end = x + w / 2.0;
                let _ = writeln!(
                    o,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"12\">{}</text>",
                    px(x),
                    px(bottom + 17.0),
                    escape(&text)
                );
            }
        }
    }
    for &(_, _, p0, p1) in &xaxis.segments {
        let _ = writeln!(
            o,
            "<rect class=\"plot-area\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444444\" stroke-width=\"1\"/>",
            px(p0),
            px(top),
            px(p1 - p0),
            px(bottom - top)
        );
    }
    // Cut marks between segments.
    for w in xaxis.segments.windows(2) {
        let mid = (w[0].3 + w[1].2) / 2.0;
        for dx in [-3.0, 3.0] {
            let _ = writeln!(
                o,
                "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#444444\" stroke-width=\"1.5\"/>",
                px(mid + dx - 3.0),
                px(bottom + 5.0),
                px(mid + dx + 3.0),
                px(bottom - 5.0)
            );
        }
    }
    let x_label = if cut {
        format!("{} (axis cut between the windows shown)", c.x_label)
    } else {
        c.x_label.clone()
    };
    let _ = writeln!(
        o,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"14\">{}</text>",
        px((left + right) / 2.0),
        px(HEIGHT - 12.0),
        escape(&x_label)
    );
    let _ = writeln!(
        o,
        "<text x=\"18\" y=\"{y}\" text-anchor=\"middle\" font-size=\"14\" transform=\"rotate(-90 18 {y})\">{}</text>",
        escape(&c.y_label),
        y = px((top + bottom) / 2.0)
    );

    // Drawn inside the plot area only.
    let _ = writeln!(o, "<g clip-path=\"url(#clip-{id})\">");
    let events: Vec<(f64, &str)> = {
        let mut e: Vec<(f64, &str)> = c
            .events
            .iter()
            .filter_map(|(t, name)| xaxis.map(*t).map(|x| (x, name.as_str())))
            .collect();
        e.sort_by(|a, b| a.0.total_cmp(&b.0));
        e
    };
    for (x, _) in &events {
        let _ = writeln!(
            o,
            "<polyline fill=\"none\" stroke=\"{EVENT_STROKE}\" stroke-width=\"1\" points=\"{x},{} {x},{}\"/>",
            px(top),
            px(bottom),
            x = px(*x)
        );
    }
    // Each limit piece, with where its label may go (right end first).
    let mut limit_ends: Vec<(&LimitCurve, Vec<(f64, f64)>)> = Vec::new();
    for l in &limits {
        let pieces = pieces(&xaxis, &l.points, true);
        let mut ends = Vec::new();
        for (k, line) in &pieces {
            let mapped: Vec<(f64, f64)> = line
                .iter()
                .map(|&(x, y)| (xaxis.map_in(*k, x), fy(y)))
                .collect();
            let _ = writeln!(
                o,
                "<polyline clip-path=\"url(#clip-{id}-{k})\" fill=\"none\" stroke=\"{LIMIT_STROKE}\" stroke-width=\"2\" points=\"{}\"/>",
                points(&mapped)
            );
            // A flat stretch of the piece that lies in the plot area.
            let (p0, p1) = (xaxis.segments[*k].2, xaxis.segments[*k].3);
            for w in mapped.windows(2).rev() {
                if w[0].1 == w[1].1 && w[0].1 >= top && w[0].1 <= bottom {
                    ends.push((w[1].0.min(p1), w[0].1));
                    ends.push((w[0].0.max(p0) + 1.0, w[0].1));
                }
            }
        }
        limit_ends.push((l, ends));
    }
    for s in &c.series {
        let dash = s
            .dash
            .map(|d| format!(" stroke-dasharray=\"{d}\""))
            .unwrap_or_default();
        for (k, line) in pieces(&xaxis, &s.points, false) {
            let mapped: Vec<(f64, f64)> = line
                .iter()
                .map(|&(x, y)| (xaxis.map_in(k, x), fy(y)))
                .collect();
            let _ = writeln!(
                o,
                "<polyline class=\"series\" data-label=\"{}\" clip-path=\"url(#clip-{id}-{k})\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{dash} points=\"{}\"/>",
                escape(&s.label),
                s.color,
                points(&mapped)
            );
        }
    }
    let markers: Vec<(f64, f64, &str)> = c
        .markers
        .iter()
        .filter(|m| m.y.is_finite())
        .filter_map(|m| xaxis.map(m.x).map(|x| (x, fy(m.y), m.label.as_str())))
        .collect();
    for (x, y, _) in &markers {
        let _ = writeln!(
            o,
            "<circle cx=\"{}\" cy=\"{}\" r=\"3.5\" fill=\"{EVENT_STROKE}\"/>",
            px(*x),
            px(*y)
        );
    }
    o.push_str("</g>\n");

    // Labels, on a white halo, none dropped and none overlapping another.
    let halo =
        "paint-order=\"stroke\" stroke=\"#FFFFFF\" stroke-width=\"3\" stroke-linejoin=\"round\"";
    let mut placer = Placer {
        taken: Vec::new(),
        area: Box4(left, top, right, bottom),
    };
    let fs = LABEL_FONT;
    let wanted: Vec<f64> = events.iter().map(|e| e.0).collect();
    let at = spread(&wanted, fs + 2.0, left + fs * 0.6, right - fs * 0.6);
    for ((x, name), q) in events.iter().zip(&at) {
        let y = top + 8.0;
        if (q - x).abs() > 0.5 {
            let _ = writeln!(
                o,
                "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{EVENT_STROKE}\" stroke-width=\"1\"/>",
                px(*x),
                px(top),
                px(*q),
                px(y - 2.0)
            );
        }
        let bx = q + 0.3 * fs;
        let _ = writeln!(
            o,
            "<text class=\"event-label\" x=\"{bx}\" y=\"{y}\" text-anchor=\"end\" font-size=\"{fs}\" fill=\"{EVENT_STROKE}\" {halo} transform=\"rotate(-90 {bx} {y})\">{}</text>",
            escape(name),
            bx = px(bx),
            y = px(y)
        );
        placer.taken.push(Box4(
            q - 0.5 * fs,
            y,
            q + 0.5 * fs,
            y + text_width(name, fs),
        ));
    }

    if c.legend && !c.series.is_empty() {
        legend(&mut o, c, &mut placer, &xaxis, &fy);
    }

    for (l, ends) in &limit_ends {
        let lf = 12.0;
        let w = text_width(&l.label, lf);
        let mut candidates: Vec<LabelSpot> = Vec::new();
        // Above or below the line at either end of a flat stretch, then further off it, then
        // further along it (with a leader).
        for shift in 0..12 {
            for step in 0..6 {
                let off = 14.0 * step as f64;
                for &(x, y) in ends {
                    for dy in [-4.0 - off, lf + 4.0 + off] {
                        for right_aligned in [true, false] {
                            let x0 = if right_aligned {
                                x - 4.0 - w - 40.0 * shift as f64
                            } else {
                                x + 4.0 + 40.0 * shift as f64
                            };
                            candidates.push((
                                Box4(x0, y + dy - lf, x0 + w, y + dy),
                                (x0, y + dy - 2.0),
                                (x, y),
                            ));
                        }
                    }
                }
            }
        }
        if candidates.is_empty() {
            continue;
        }
        let boxes: Vec<Box4> = candidates.iter().map(|c| c.0).collect();
        let (b, (x, y), (lx, ly)) = candidates[placer.place(&boxes)];
        // A label off its line gets a leader to the nearest point of its box.
        let (nx, ny) = (lx.clamp(b.0, b.2), ly.clamp(b.1, b.3));
        if (nx - lx).hypot(ny - ly) > 8.0 {
            let _ = writeln!(
                o,
                "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{LIMIT_STROKE}\" stroke-width=\"0.8\"/>",
                px(lx),
                px(ly),
                px(nx),
                px(ny)
            );
        }
        let _ = writeln!(
            o,
            "<text class=\"limit-label\" x=\"{}\" y=\"{}\" font-size=\"{lf}\" fill=\"{LIMIT_STROKE}\" {halo}>{}</text>",
            px(x),
            px(y),
            escape(&l.label)
        );
    }

    for (x, y, name) in &markers {
        let w = text_width(name, fs);
        let mut candidates = Vec::new();
        for k in 0..8 {
            let dy = 14.0 * k as f64;
            for sign in [1.0, -1.0] {
                if k == 0 && sign < 0.0 {
                    continue;
                }
                let yc = y + sign * dy;
                candidates.push(Box4(x + 6.0, yc - fs / 2.0, x + 6.0 + w, yc + fs / 2.0));
                candidates.push(Box4(x - 6.0 - w, yc - fs / 2.0, x - 6.0, yc + fs / 2.0));
            }
        }
        let k = placer.place(&candidates);
        let b = candidates[k];
        let (cy, left_side) = ((b.1 + b.3) / 2.0, b.0 < *x);
        if (cy - y).abs() > 1.0 {
            let lx = if left_side { b.2 } else { b.0 };
            let _ = writeln!(
                o,
                "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{EVENT_STROKE}\" stroke-width=\"0.8\"/>",
                px(*x),
                px(*y),
                px(lx),
                px(cy)
            );
        }
        let _ = writeln!(
            o,
            "<text class=\"marker-label\" x=\"{}\" y=\"{}\" font-size=\"{fs}\" fill=\"#333333\" {halo}>{}</text>",
            px(b.0),
            px(cy + 0.35 * fs),
            escape(name)
        );
    }
    o.push_str("</svg>\n");
    o
}

/// The legend in the corner of the plot where it hides the fewest points.
fn legend(o: &mut String, c: &Chart, placer: &mut Placer, xaxis: &XAxis, fy: &dyn Fn(f64) -> f64) {
    let (left, right, top, bottom) = (LEFT, WIDTH - RIGHT, TOP, HEIGHT - BOTTOM);
    let row = 16.0;
    let w = 40.0
        + c.series
            .iter()
            .map(|s| text_width(&s.label, 12.0))
            .fold(0.0, f64::max);
    let w = w.min(right - left - 8.0);
    let h = 8.0 + row * c.series.len() as f64;
    let corners = [
        Box4(right - 6.0 - w, top + 6.0, right - 6.0, top + 6.0 + h),
        Box4(left + 6.0, top + 6.0, left + 6.0 + w, top + 6.0 + h),
        Box4(right - 6.0 - w, bottom - 6.0 - h, right - 6.0, bottom - 6.0),
        Box4(left + 6.0, bottom - 6.0 - h, left + 6.0 + w, bottom - 6.0),
    ];
    let pts: Vec<(f64, f64)> = c
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter_map(|&(x, y)| Some((xaxis.map(x)?, fy(y))))
        .collect();
    let hidden = |b: &Box4| {
        pts.iter()
            .filter(|p| p.0 >= b.0 && p.0 <= b.2 && p.1 >= b.1 && p.1 <= b.3)
            .count() as f64
            + placer.taken.iter().map(|t| t.overlap(b)).sum::<f64>()
    };
    let b = corners
        .iter()
        .min_by(|a, b| hidden(a).total_cmp(&hidden(b)))
        .copied()
        .unwrap_or(corners[0]);
    placer.taken.push(b);
    let _ = writeln!(
        o,
        "<g class=\"legend\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#FFFFFF\" fill-opacity=\"0.85\" stroke=\"#999999\"/>",
        px(b.0),
        px(b.1),
        px(b.2 - b.0),
        px(b.3 - b.1)
    );
    for (i, s) in c.series.iter().enumerate() {
        let y = b.1 + 4.0 + row * (i as f64 + 0.5);
        let dash = s
            .dash
            .map(|d| format!(" stroke-dasharray=\"{d}\""))
            .unwrap_or_default();
        let _ = writeln!(
            o,
            "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{}\" stroke-width=\"2\"{dash}/><text x=\"{}\" y=\"{}\" font-size=\"12\">{}</text>",
            px(b.0 + 6.0),
            px(b.0 + 30.0),
            s.color,
            px(b.0 + 36.0),
            px(y + 4.0),
            escape(&s.label),
            y = px(y)
        );
    }
    o.push_str("</g>\n");
}

/// The pieces of a line to draw, by segment: runs of finite points inside a segment, each with
/// its neighbours outside so that it reaches the segment's edge (the clip path cuts it there).
/// `simplify` drops the inner points of flat stretches.
fn pieces(xaxis: &XAxis, pts: &[(f64, f64)], simplify: bool) -> Vec<(usize, Vec<(f64, f64)>)> {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let mut out: Vec<(usize, Vec<(f64, f64)>)> = Vec::new();
    let mut i = 0;
    while i < pts.len() {
        let Some(k) = finite(&pts[i]).then(|| xaxis.segment(pts[i].0)).flatten() else {
            i += 1;
            continue;
        };
        let mut line = Vec::new();
        if i > 0 && finite(&pts[i - 1]) {
            line.push(pts[i - 1]);
        }
        while i < pts.len() && finite(&pts[i]) && xaxis.segment(pts[i].0) == Some(k) {
            line.push(pts[i]);
            i += 1;
        }
        if i < pts.len() && finite(&pts[i]) {
            line.push(pts[i]);
        }
        if simplify {
            line = flatten(line);
        }
        out.push((k, line));
    }
    out
}

/// The points without the inner points of runs of equal y.
fn flatten(line: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let n = line.len();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let inner = i > 0 && i + 1 < n && line[i - 1].1 == line[i].1 && line[i + 1].1 == line[i].1;
        if !inner {
            out.push(line[i]);
        }
    }
    out
}

/// `x,y x,y ...`
fn points(p: &[(f64, f64)]) -> String {
    let mut s = String::with_capacity(p.len() * 14);
    for (i, (x, y)) in p.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        s.push_str(&px(*x));
        s.push(',');
        s.push_str(&px(*y));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn spread_keeps_labels_apart_and_close() {
        // Three at one place and one far away: the three fan out around their place, the
        // fourth stays where it is.
        let q = spread(&[100.0, 100.0, 100.0, 300.0], 10.0, 0.0, 400.0);
        assert_eq!(q, vec![90.0, 100.0, 110.0, 300.0]);
        // At the edge they are pushed inside.
        let q = spread(&[0.0, 0.0], 10.0, 5.0, 400.0);
        assert_eq!(q, vec![5.0, 15.0]);
        // Too many to fit: evenly over the range, none outside it.
        let q = spread(&[50.0; 11], 10.0, 0.0, 50.0);
        assert!(
            q.windows(2).all(|w| (w[1] - w[0] - 5.0).abs() < 1e-9),
            "{q:?}"
        );
        assert!(q[0] >= 0.0 && q[10] <= 50.0 + 1e-9);
    }

    #[test]
    fn ticks_are_round_and_in_range() {
        assert_eq!(
            linear_ticks(0.0, 10.0, 5.0),
            vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
        );
        assert_eq!(
            linear_ticks(-0.3, 0.3, 6.0),
            vec![-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
        );
        assert_eq!(log_ticks(0.5e3, 2e6), vec![1e3, 1e4, 1e5, 1e6]);
        assert_eq!(log_ticks(3e3, 6e4), vec![5e3, 1e4, 2e4, 5e4]);
    }

    #[test]
    fn pixels_keep_two_decimals() {
        assert_eq!(px(12.345678), "12.35");
        assert_eq!(px(12.0), "12");
        assert_eq!(px(-0.001), "0");
        assert_eq!(px(f64::INFINITY), "100000");
    }
}
