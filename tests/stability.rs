//! The optimum moves with the vehicle as the rocket equation says, not with solver noise: small
//! changes of the last stage's Isp and dry mass, each optimized afresh, converge every time and
//! shift the result by the first-order rocket-equation amount.
//!
//! Expected shifts (Tsiolkovsky, the last stage delivering a fixed delta-v dV = g0 Isp ln(m0/mf)
//! on the optimal path; to first order the path does not matter, by the envelope theorem):
//! * Isp x (1 + eps): mf x exp(ln(m0/mf) eps), i.e. d mf = mf ln(m0/mf) eps.
//! * dry mass + d: m0 + d and mf + d mf/m0; what is left above the dry mass moves by
//!   d (mf/m0 - 1).

use ascent::optimizer::{self, sqp::SqpStatus};
use ascent::problem;
use std::path::Path;

fn text(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(name),
    )
    .unwrap()
}

/// Optimize `text`; the design and the final mass.
fn optimum(text: &str) -> (Vec<f64>, f64) {
    let p = problem::parse(text, "variant.toml").expect("variant loads");
    let opt = optimizer::optimize(
        &p.mission,
        p.formulation.as_ref().unwrap(),
        Default::default(),
    )
    .expect("optimizer runs");
    assert_eq!(
        opt.result.status,
        SqpStatus::Converged,
        "{}",
        opt.result.message
    );
    (opt.design, opt.flight.last().unwrap().point.x.mass_kg)
}

/// `text` with the number after `key = ` on the line containing `marker` replaced by `value`.
fn set(text: &str, marker: &str, key: &str, value: f64) -> String {
    let mut done = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.contains(marker) && l.trim_start().starts_with(key) && !done {
                done = true;
                let comment = l.find('#').map(|i| &l[i..]).unwrap_or("");
                format!("{key} = {value:?} {comment}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(done, "no `{key}` line with `{marker}`");
    out.join("\n") + "\n"
}

#[test]
fn delta_iii_final_mass_follows_the_rocket_equation() {
    let base = text("delta_iii.toml");
    let isp: f64 = 467.21311371054946;
    let dry = 2480.0;
    let (_, mf) = optimum(&base);
    // Stage 2 ignites at 261 s with the payload and its full load: 4,164 + 19,300 kg.
    let m0 = 4164.0 + 19300.0;
    for eps in [-0.003, -0.0015, 0.001, 0.002, 0.003] {
        let v = set(&base, "110,094 * 700", "isp_vac_s", isp * (1.0 + eps));
        let (_, m) = optimum(&v);
        let expected = mf * (m0 / mf).ln() * eps;
        let shift = m - mf;
        assert!(
            (shift - expected).abs() <= 0.05 * expected.abs() + 0.01,
            "Isp x (1 {eps:+}): final mass moved {shift} kg, the rocket equation says {expected}"
        );
    }
    // The stage-2 dry mass is carried through phases 1-3 too, whose propellant is fixed: each
    // loses c ln((ms + d)/(me + d)) - c ln(ms/me) = c d (1/ms - 1/me) of delta-v, which stage 2
    // makes up: c2 (d/m0 - d mf/mf) = -sum. Phases (published thrusts, propellants, burn times):
    // (c = T/mdot, mass at start, at end).
    let g = |t: f64, mdot: f64, ms: f64, dt: f64| (t / mdot, ms, ms - mdot * dt);
    let (s6, s3, s1) = (102_060.0 / 75.2, 51_030.0 / 75.2, 95_550.0 / 261.0);
    let p1 = g(6.0 * 628_500.0 + 1_083_100.0, s6 + s1, 301_454.0, 75.2);
    let p2 = g(
        3.0 * 628_500.0 + 1_083_100.0,
        s3 + s1,
        p1.2 - 13_680.0,
        75.2,
    );
    let p3 = g(1_083_100.0, s1, p2.2 - 6_840.0, 110.6);
    assert!(
        (p3.2 - 8_830.0 - m0).abs() < 1e-6,
        "stage 2 ignites at {} kg",
        p3.2 - 8_830.0
    );
    let lost_per_kg: f64 = [p1, p2, p3]
        .iter()
        .map(|(c, ms, me)| c * (1.0 / ms - 1.0 / me))
        .sum();
    let c2 = 110_094.0 / (16_820.0 / 700.0);
    let mut per_kg = Vec::new();
    for frac in [-0.005, -0.0025, 0.0015, 0.003, 0.005] {
        let d = dry * frac;
        let v = set(&base, "19,300 - 16,820", "dry_mass_kg", dry + d);
        let (_, m) = optimum(&v);
        let expected = mf * (d / m0 + lost_per_kg * d / c2);
        let shift = m - mf;
        // This estimate holds the phases' delta-v losses fixed; a lighter vehicle also climbs
        // faster and loses less to gravity, an effect of the same order: sign and size only.
        assert!(
            (shift - expected).abs() <= 0.4 * expected.abs(),
            "dry {d:+} kg: final mass moved {shift} kg, the rocket equation says {expected}"
        );
        per_kg.push(shift / d);
    }
    // Solver noise would show as a scatter of the response per kilogram; the physics is smooth
    // (its curvature is of order d / m ~ 1e-3 here).
    let mean = per_kg.iter().sum::<f64>() / per_kg.len() as f64;
    assert!(
        per_kg.iter().all(|r| (r - mean).abs() <= 0.01 * mean.abs()),
        "final mass per kg of dry mass: {per_kg:?}"
    );
}

#[test]
fn minotaur_payload_follows_the_rocket_equation() {
    let base = text("minotaur_v_mto.toml");
    let (x, _) = optimum(&base);
    let payload = x[0];
    // Stages (dry, propellant, Isp) as the file gives them; the 400 kg fairing rides stage 1.
    let stages = [
        (4350.0, 45843.0, 280.0),
        (2205.0, 25358.0, 300.0),
        (786.0, 7073.0, 300.0),
        (116.9, 2000.0, 292.1),
        (24.31, 250.245, 287.9),
    ];
    let above = |k: usize| stages[k..].iter().map(|s| s.0 + s.1).sum::<f64>();
    // A kilogram more payload costs every stage c (1/mf - 1/m0) of delta-v (c in g0 s).
    let cost_per_kg: f64 = (0..5)
        .map(|k| {
            let m0 = payload + above(k) + if k == 0 { 400.0 } else { 0.0 };
            let mf = m0 - stages[k].1;
            stages[k].2 * (1.0 / mf - 1.0 / m0)
        })
        .sum();
    let (dry5, prop5, isp5) = stages[4];
    let u5 = ((payload + dry5 + prop5) / (payload + dry5)).ln();
    for eps in [-0.003, -0.0015, 0.001, 0.002, 0.003] {
        let v = set(&base, "287.9", "isp_vac_s", isp5 * (1.0 + eps));
        let (x, _) = optimum(&v);
        // Stage 5 gains isp5 u5 eps of delta-v, spent on payload at cost_per_kg.
        let expected = isp5 * u5 * eps / cost_per_kg;
        let shift = x[0] - payload;
        // First order in a path the optimizer re-shapes: 10 %.
        assert!(
            (shift - expected).abs() <= 0.1 * expected.abs() + 0.01,
            "Isp x (1 {eps:+}): payload moved {shift} kg, the rocket equation says {expected}"
        );
    }
    for frac in [-0.005, -0.0025, 0.0015, 0.003, 0.005] {
        let d = dry5 * frac;
        let v = set(&base, "24.31", "dry_mass_kg", dry5 + d);
        let (x, _) = optimum(&v);
        // The last stage's dry mass rides every burn exactly as payload does.
        let shift = x[0] - payload;
        assert!(
            (shift + d).abs() <= 0.01 * d.abs() + 0.005,
            "dry {d:+} kg: payload moved {shift} kg, expected {}",
            -d
        );
    }
}
