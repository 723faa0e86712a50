//! Tests of the integrators against analytic solutions.
//!
//! Two-body formulas (vis-viva, period, perifocal state, Kepler's equation) are from
//! Curtis, Orbital Mechanics for Engineering Students, Ch. 2 and 3.

use approx::assert_relative_eq;
use ascent::integrators::*;
use std::f64::consts::PI;

const MU: f64 = 3.986004418e14;
const A: f64 = 1.0e7;
const ECC: f64 = 0.5;

fn kepler(_t: f64, s: &[f64; 4]) -> [f64; 4] {
    let r = s[0].hypot(s[1]);
    let k = -MU / (r * r * r);
    [s[2], s[3], k * s[0], k * s[1]]
}

/// Perifocal state at true anomaly `nu`: r = p/(1 + e cos nu), v = sqrt(mu/p) (-sin nu, e + cos nu).
fn state_at_true_anomaly(nu: f64) -> [f64; 4] {
    let p = A * (1.0 - ECC * ECC);
    let r = p / (1.0 + ECC * nu.cos());
    let v = (MU / p).sqrt();
    [
        r * nu.cos(),
        r * nu.sin(),
        -v * nu.sin(),
        v * (ECC + nu.cos()),
    ]
}

/// Orbital period 2 pi sqrt(a^3 / mu).
fn period() -> f64 {
    2.0 * PI * (A.powi(3) / MU).sqrt()
}

/// Mean anomaly from true anomaly via tan(E/2) = sqrt((1-e)/(1+e)) tan(nu/2), M = E - e sin E.
fn mean_anomaly(nu: f64) -> f64 {
    let ea = 2.0 * (((1.0 - ECC) / (1.0 + ECC)).sqrt() * (nu / 2.0).tan()).atan();
    ea - ECC * ea.sin()
}

/// Time from true anomaly 30 deg to apoapsis (M = pi): (pi - M0) / n, n = sqrt(mu / a^3).
fn apogee_time_from_30_deg() -> f64 {
    (PI - mean_anomaly(30f64.to_radians())) / (MU / A.powi(3)).sqrt()
}

fn radial_velocity(_t: f64, s: &[f64; 4]) -> f64 {
    s[0] * s[2] + s[1] * s[3]
}

fn settings(method: Method) -> Settings {
    Settings {
        method,
        max_steps: 1_000_000,
        event_time_tol_s: 1e-9,
        first_step_s: None,
    }
}

fn dopri(rel_tol: f64) -> Method {
    Method::DormandPrince {
        rel_tol,
        abs_tol: rel_tol * 1e-3,
        max_step_s: 1e4,
    }
}

fn run<const N: usize, S: System<[f64; N]>>(
    sys: &S,
    x0: &[f64; N],
    t_end: f64,
    s: &Settings,
    events: &[Event<'_, [f64; N]>],
) -> Outcome<[f64; N]> {
    integrate(sys, 0.0, x0, t_end, s, events, &mut |_| {}).expect("integration failed")
}

fn position_error(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

// Independent classical RK4 step (Kutta 1901) for comparisons.
fn manual_rk4(t: f64, x: &[f64; 4], h: f64) -> [f64; 4] {
    let add =
        |x: &[f64; 4], c: f64, k: &[f64; 4]| std::array::from_fn::<f64, 4, _>(|i| x[i] + c * k[i]);
    let k1 = kepler(t, x);
    let k2 = kepler(t + h / 2.0, &add(x, h / 2.0, &k1));
    let k3 = kepler(t + h / 2.0, &add(x, h / 2.0, &k2));
    let k4 = kepler(t + h, &add(x, h, &k3));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

// Independent Heun step (Euler predictor, trapezoidal corrector).
fn manual_heun(t: f64, x: &[f64; 4], h: f64) -> [f64; 4] {
    let k1 = kepler(t, x);
    let xp: [f64; 4] = std::array::from_fn(|i| x[i] + h * k1[i]);
    let k2 = kepler(t + h, &xp);
    std::array::from_fn(|i| x[i] + h / 2.0 * (k1[i] + k2[i]))
}

// ---------------------------------------------------------------------------
// 1. Conservation over ten revolutions
// ---------------------------------------------------------------------------

#[test]
fn dopri_kepler_ten_revolutions_conserves_energy_and_momentum() {
    let x0 = state_at_true_anomaly(0.0);
    // Analytic invariants: energy -mu/(2a), angular momentum sqrt(mu a (1 - e^2)).
    let energy = -MU / (2.0 * A);
    let h_mom = (MU * A * (1.0 - ECC * ECC)).sqrt();
    let mut worst = (0.0_f64, 0.0_f64);
    let mut check = |s: &Step<[f64; 4]>| {
        let x = &s.x1;
        let e = 0.5 * (x[2] * x[2] + x[3] * x[3]) - MU / x[0].hypot(x[1]);
        let h = x[0] * x[3] - x[1] * x[2];
        worst.0 = worst.0.max(((e - energy) / energy).abs());
        worst.1 = worst.1.max(((h - h_mom) / h_mom).abs());
    };
    let s = settings(dopri(1e-12));
    let out = integrate(&kepler, 0.0, &x0, 10.0 * period(), &s, &[], &mut check).unwrap();
    assert!(worst.0 < 1e-10, "energy drift {:e}", worst.0);
    assert!(worst.1 < 1e-10, "angular momentum drift {:e}", worst.1);
    // After ten periods the state returns to the start (Kepler's third law).
    let err = position_error(&out.x, &x0) / A;
    assert!(err < 1e-8, "position error / a = {err:e}");
    assert_eq!(out.t, 10.0 * period());
    assert_eq!(out.stop, Stop::EndTime);
}

// ---------------------------------------------------------------------------
// 2. Convergence orders
// ---------------------------------------------------------------------------

/// Position errors after one period with n, 2n, 4n, ... steps.
fn one_period_errors(method: fn(f64) -> Method, n0: usize, count: usize) -> Vec<f64> {
    let x0 = state_at_true_anomaly(0.0);
    (0..count)
        .map(|j| {
            let h = period() / (n0 << j) as f64;
            position_error(
                &run(&kepler, &x0, period(), &settings(method(h)), &[]).x,
                &x0,
            )
        })
        .collect()
}

#[test]
fn rk4_error_falls_sixteenfold_per_halving() {
    let errs = one_period_errors(|step_s| Method::Rk4 { step_s }, 1000, 4);
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (14.0..18.0).contains(&ratio),
            "errors {errs:?}, ratio {ratio}"
        );
    }
}

#[test]
fn trapezoidal_error_falls_fourfold_per_halving() {
    let errs = one_period_errors(|step_s| Method::Trapezoidal { step_s }, 20000, 4);
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (3.5..4.5).contains(&ratio),
            "errors {errs:?}, ratio {ratio}"
        );
    }
}

// ---------------------------------------------------------------------------
// 3. Apogee location
// ---------------------------------------------------------------------------

fn apogee_event(g: &dyn Fn(f64, &[f64; 4]) -> f64) -> [Event<'_, [f64; 4]>; 1] {
    [Event {
        g,
        direction: Direction::Falling,
        from_zero: false,
    }]
}

#[test]
fn dopri_locates_apogee_to_a_microsecond() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    let out = run(
        &kepler,
        &x0,
        period(),
        &settings(dopri(1e-12)),
        &apogee_event(&radial_velocity),
    );
    assert_eq!(out.stop, Stop::Event { index: 0 });
    let err = (out.t - apogee_time_from_30_deg()).abs();
    assert!(err < 1e-6, "apogee time error {err:e} s");
    // Apoapsis radius a (1 + e).
    assert_relative_eq!(
        out.x[0].hypot(out.x[1]),
        A * (1.0 + ECC),
        max_relative = 1e-10
    );
}

#[test]
fn rk4_locates_apogee_to_its_truncation_error() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    let t_apo = apogee_time_from_30_deg();
    let tol = 1e-9;
    let mut errs = [0.0; 2];
    for (err, step_s) in errs.iter_mut().zip([20.0, 10.0]) {
        let s = Settings {
            event_time_tol_s: tol,
            first_step_s: None,
            ..settings(Method::Rk4 { step_s })
        };
        let out = run(&kepler, &x0, period(), &s, &apogee_event(&radial_velocity));
        assert_eq!(out.stop, Stop::Event { index: 0 });
        // |g| at the located time is bounded by |dg/dt| * tol, dg/dt = v^2 - mu/r.
        let r = out.x[0].hypot(out.x[1]);
        let gdot = out.x[2].powi(2) + out.x[3].powi(2) - MU / r;
        assert!(
            radial_velocity(0.0, &out.x).abs() <= gdot.abs() * tol,
            "r.v = {:e}",
            radial_velocity(0.0, &out.x)
        );
        *err = (out.t - t_apo).abs();
    }
    // The time error is RK4's own: small, and falling at 4th order when the step halves.
    assert!(errs[0] < 1e-3, "errors {errs:?}");
    let ratio = errs[0] / errs[1];
    assert!(
        (12.0..20.0).contains(&ratio),
        "errors {errs:?}, ratio {ratio}"
    );
}

// ---------------------------------------------------------------------------
// 4. Event semantics
// ---------------------------------------------------------------------------

#[test]
fn direction_filters_crossings() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    let t_apo = apogee_time_from_30_deg();
    // Periapsis (M = 2 pi) is where r.v rises through zero.
    let t_peri = (2.0 * PI - mean_anomaly(30f64.to_radians())) / (MU / A.powi(3)).sqrt();
    for method in [dopri(1e-12), Method::Rk4 { step_s: 5.0 }] {
        let s = settings(method);
        let rising = [Event {
            g: &radial_velocity,
            direction: Direction::Rising,
            from_zero: false,
        }];
        let out = run(&kepler, &x0, t_apo + 100.0, &s, &rising);
        assert_eq!(
            out.stop,
            Stop::EndTime,
            "rising event fired on the falling crossing"
        );
        let out = run(&kepler, &x0, period(), &s, &rising);
        assert_eq!(out.stop, Stop::Event { index: 0 });
        assert!((out.t - t_peri).abs() < 1e-3, "{} vs {t_peri}", out.t);
        let either = [Event {
            g: &radial_velocity,
            direction: Direction::Either,
            from_zero: false,
        }];
        let out = run(&kepler, &x0, period(), &s, &either);
        assert!((out.t - t_apo).abs() < 1e-3, "{} vs {t_apo}", out.t);
    }
}

#[test]
fn zero_at_start_does_not_fire() {
    // x' = 1 from x = 0: g = x is exactly zero at t0 and rises after it.
    let sys = |_t: f64, _x: &[f64; 1]| [1.0];
    let g = |_t: f64, x: &[f64; 1]| x[0];
    for method in [
        dopri(1e-8),
        Method::Rk4 { step_s: 0.1 },
        Method::Trapezoidal { step_s: 0.1 },
    ] {
        for direction in [Direction::Rising, Direction::Either] {
            let out = run(
                &sys,
                &[0.0],
                1.0,
                &settings(method),
                &[Event {
                    g: &g,
                    direction,
                    from_zero: false,
                }],
            );
            assert_eq!(out.stop, Stop::EndTime);
        }
    }
}

#[test]
fn restart_at_event_does_not_refire() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    for method in [
        dopri(1e-12),
        Method::Rk4 { step_s: 10.0 },
        Method::Trapezoidal { step_s: 1.0 },
    ] {
        let s = settings(method);
        let ev = apogee_event(&radial_velocity);
        let first = run(&kepler, &x0, period(), &s, &ev);
        assert_eq!(first.stop, Stop::Event { index: 0 });
        // The next apogee is a period later, so half a period more must reach the end time.
        let t_end = first.t + 0.5 * period();
        let second = integrate(&kepler, first.t, &first.x, t_end, &s, &ev, &mut |_| {}).unwrap();
        assert_eq!(second.stop, Stop::EndTime, "{method:?}");
    }
}

#[test]
fn earliest_of_two_events_in_one_step_wins() {
    // x = t exactly; both crossings fall in the first (10 s) step.
    let sys = |_t: f64, _x: &[f64; 1]| [1.0];
    let late = |_t: f64, x: &[f64; 1]| x[0] - 3.7;
    let early = |_t: f64, x: &[f64; 1]| x[0] - 3.2;
    let events = [
        Event {
            g: &late,
            direction: Direction::Rising,
            from_zero: false,
        },
        Event {
            g: &early,
            direction: Direction::Either,
            from_zero: false,
        },
    ];
    let methods = [
        Method::DormandPrince {
            rel_tol: 1e-8,
            abs_tol: 1e-8,
            max_step_s: 10.0,
        },
        Method::Rk4 { step_s: 10.0 },
        Method::Trapezoidal { step_s: 10.0 },
    ];
    for method in methods {
        let mut steps = 0;
        let out = integrate(
            &sys,
            0.0,
            &[0.0],
            100.0,
            &settings(method),
            &events,
            &mut |_| steps += 1,
        )
        .unwrap();
        assert_eq!(out.stop, Stop::Event { index: 1 }, "{method:?}");
        assert_relative_eq!(out.t, 3.2, max_relative = 1e-12);
        assert_relative_eq!(out.x[0], 3.2, max_relative = 1e-12);
        assert_eq!(out.steps, steps);
    }
}

#[test]
fn last_step_ends_exactly_at_event() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    for method in [
        dopri(1e-10),
        Method::Rk4 { step_s: 10.0 },
        Method::Trapezoidal { step_s: 1.0 },
    ] {
        let mut last: Option<Step<[f64; 4]>> = None;
        let mut prev_t1 = 0.0;
        let mut contiguous = true;
        let mut record = |s: &Step<[f64; 4]>| {
            contiguous &= s.t0 == prev_t1;
            prev_t1 = s.t1;
            last = Some(*s);
        };
        let s = settings(method);
        let out = integrate(
            &kepler,
            0.0,
            &x0,
            period(),
            &s,
            &apogee_event(&radial_velocity),
            &mut record,
        )
        .unwrap();
        let last = last.unwrap();
        assert!(contiguous);
        assert_eq!(last.t1, out.t);
        assert_eq!(last.x1, out.x);
        assert_eq!(last.state_at(out.t), out.x);
    }
}

#[test]
fn fixed_step_event_state_is_one_method_step_from_the_grid() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    type Manual = fn(f64, &[f64; 4], f64) -> [f64; 4];
    let cases: [(Method, f64, Manual); 2] = [
        (Method::Rk4 { step_s: 10.0 }, 10.0, manual_rk4),
        (Method::Trapezoidal { step_s: 2.0 }, 2.0, manual_heun),
    ];
    for (method, h, manual) in cases {
        let mut last: Option<Step<[f64; 4]>> = None;
        let s = settings(method);
        let out = integrate(
            &kepler,
            0.0,
            &x0,
            period(),
            &s,
            &apogee_event(&radial_velocity),
            &mut |st| last = Some(*st),
        )
        .unwrap();
        let last = last.unwrap();
        // The last step starts on the grid t0 + k h.
        let k = (last.t0 / h).round();
        assert_eq!(last.t0, k * h);
        let expected = manual(last.t0, &last.x0, out.t - last.t0);
        for i in 0..4 {
            assert_relative_eq!(out.x[i], expected[i], max_relative = 1e-13, epsilon = 1e-9);
        }
    }
}

#[test]
fn fixed_grid_shortens_last_step_and_merges_slivers() {
    let sys = |_t: f64, x: &[f64; 1]| [-x[0]];
    let ends = |t_end: f64| {
        let mut ends = Vec::new();
        run_collect(&sys, t_end, &mut ends);
        ends
    };
    assert_eq!(ends(2.5), vec![1.0, 2.0, 2.5]);
    // A remainder below 1e-9 h stretches the last step instead of adding a sliver.
    assert_eq!(ends(3.0 + 1e-12), vec![1.0, 2.0, 3.0 + 1e-12]);
    assert_eq!(ends(1e-12), vec![1e-12]);
}

fn run_collect(sys: &impl System<[f64; 1]>, t_end: f64, ends: &mut Vec<f64>) {
    let s = settings(Method::Rk4 { step_s: 1.0 });
    integrate(sys, 0.0, &[1.0], t_end, &s, &[], &mut |st| ends.push(st.t1)).unwrap();
}

#[test]
fn equal_end_time_is_a_no_op() {
    let out = run(
        &kepler,
        &[A, 0.0, 0.0, 1.0],
        0.0,
        &settings(dopri(1e-9)),
        &[],
    );
    assert_eq!((out.t, out.steps, out.stop), (0.0, 0, Stop::EndTime));
}

#[test]
fn dopri_dense_output_matches_exponential() {
    // y' = -y, y = exp(-t).
    let sys = |_t: f64, x: &[f64; 1]| [-x[0]];
    let s = settings(Method::DormandPrince {
        rel_tol: 1e-8,
        abs_tol: 1e-10,
        max_step_s: 1.0,
    });
    let mut worst = 0.0_f64;
    integrate(&sys, 0.0, &[1.0], 5.0, &s, &[], &mut |st| {
        for j in 1..4 {
            let t = st.t0 + (st.t1 - st.t0) * j as f64 / 4.0;
            worst = worst.max((st.state_at(t)[0] - (-t).exp()).abs());
        }
    })
    .unwrap();
    assert!(worst < 1e-8, "dense output error {worst:e}");
}

// ---------------------------------------------------------------------------
// 5. Errors
// ---------------------------------------------------------------------------

#[test]
fn nan_in_rhs_reports_last_good_state() {
    // x' = 1 until t = 5, then NaN; x = t exactly while finite.
    let sys = |t: f64, _x: &[f64; 1]| [if t > 5.0 { f64::NAN } else { 1.0 }];
    for method in [
        Method::Rk4 { step_s: 1.0 },
        Method::Trapezoidal { step_s: 1.0 },
        dopri(1e-8),
    ] {
        let err =
            integrate(&sys, 0.0, &[0.0], 10.0, &settings(method), &[], &mut |_| {}).unwrap_err();
        let IntegrationError::NonFinite { t, x } = err else {
            panic!("{err:?}")
        };
        assert!(t <= 5.0 && t > 0.0, "{method:?}: t = {t}");
        assert_relative_eq!(x[0], t, max_relative = 1e-12);
        if !matches!(method, Method::DormandPrince { .. }) {
            assert_eq!(t, 5.0);
        }
    }
}

#[test]
fn nan_event_function_is_non_finite() {
    let sys = |_t: f64, _x: &[f64; 1]| [1.0];
    let g = |t: f64, _x: &[f64; 1]| if t > 2.0 { f64::NAN } else { -1.0 };
    let ev = [Event {
        g: &g,
        direction: Direction::Either,
        from_zero: false,
    }];
    let err = integrate(
        &sys,
        0.0,
        &[0.0],
        10.0,
        &settings(Method::Rk4 { step_s: 1.0 }),
        &ev,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(err, IntegrationError::NonFinite { t, .. } if t == 2.0),
        "{err:?}"
    );
}

#[test]
fn max_steps_reports_last_good_state() {
    let sys = |_t: f64, _x: &[f64; 1]| [1.0];
    let s = Settings {
        max_steps: 10,
        ..settings(Method::Rk4 { step_s: 1.0 })
    };
    let err = integrate(&sys, 0.0, &[0.0], 100.0, &s, &[], &mut |_| {}).unwrap_err();
    let (t, x) = err.last_good().unwrap();
    assert_eq!(t, 10.0);
    assert_relative_eq!(x[0], 10.0, max_relative = 1e-14);
    assert!(matches!(err, IntegrationError::MaxSteps { steps: 10, .. }));
    let s = Settings {
        max_steps: 3,
        ..settings(dopri(1e-12))
    };
    let x0 = state_at_true_anomaly(0.0);
    let err = integrate(&kepler, 0.0, &x0, period(), &s, &[], &mut |_| {}).unwrap_err();
    assert!(
        matches!(err, IntegrationError::MaxSteps { steps: 3, t, .. } if t > 0.0),
        "{err:?}"
    );
}

#[test]
fn blow_up_stops_with_an_error() {
    // x' = x^2, x(0) = 1 has x = 1/(1 - t), singular at t = 1.
    let sys = |_t: f64, x: &[f64; 1]| [x[0] * x[0]];
    let err = integrate(
        &sys,
        0.0,
        &[1.0],
        2.0,
        &settings(dopri(1e-10)),
        &[],
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(err, IntegrationError::StepSizeTooSmall { .. }),
        "{err:?}"
    );
    let (t, x) = err.last_good().unwrap();
    assert!(t < 1.0 && x[0] > 1e3, "{err:?}");
}

#[test]
fn invalid_settings_are_errors() {
    let sys = |_t: f64, x: &[f64; 1]| [-x[0]];
    let base = settings(Method::Rk4 { step_s: 1.0 });
    let bad_methods = [
        Method::Rk4 { step_s: 0.0 },
        Method::Rk4 { step_s: -1.0 },
        Method::Rk4 { step_s: f64::NAN },
        Method::Trapezoidal {
            step_s: f64::INFINITY,
        },
        Method::DormandPrince {
            rel_tol: 0.0,
            abs_tol: 1e-9,
            max_step_s: 1.0,
        },
        Method::DormandPrince {
            rel_tol: 1e-9,
            abs_tol: -1e-9,
            max_step_s: 1.0,
        },
        Method::DormandPrince {
            rel_tol: 1e-9,
            abs_tol: 1e-9,
            max_step_s: 0.0,
        },
        Method::DormandPrince {
            rel_tol: f64::NAN,
            abs_tol: 1e-9,
            max_step_s: 1.0,
        },
    ];
    let mut cases: Vec<(Settings, [f64; 1], f64)> = bad_methods
        .iter()
        .map(|&method| (Settings { method, ..base }, [1.0], 1.0))
        .collect();
    cases.push((
        Settings {
            event_time_tol_s: 0.0,
            first_step_s: None,
            ..base
        },
        [1.0],
        1.0,
    ));
    cases.push((base, [f64::NAN], 1.0));
    cases.push((base, [1.0], -1.0));
    cases.push((base, [1.0], f64::NAN));
    for (s, x0, t_end) in cases {
        let err = integrate(&sys, 0.0, &x0, t_end, &s, &[], &mut |_| {}).unwrap_err();
        assert!(
            matches!(err, IntegrationError::InvalidSettings(_)),
            "{s:?}: {err:?}"
        );
        assert_eq!(err.last_good(), None);
    }
}

// ---------------------------------------------------------------------------
// 6. Smoothness for finite differences
// ---------------------------------------------------------------------------

#[test]
fn rk4_event_time_is_smooth_in_initial_speed() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    let s = settings(Method::Rk4 { step_s: 10.0 });
    let ev = apogee_event(&radial_velocity);
    let t_event = |p: f64| {
        let x = [x0[0], x0[1], x0[2] * p, x0[3] * p];
        run(&kepler, &x, 2.0 * period(), &s, &ev).t
    };
    let fd = |dp: f64| (t_event(1.0 + dp) - t_event(1.0 - dp)) / (2.0 * dp);
    let (d2, d4, d5) = (fd(2e-4), fd(1e-4), fd(1e-5));
    assert!(((d4 - d5) / d5).abs() < 1e-6, "d/dp t_event: {d4} vs {d5}");
    // The remaining difference is the O(dp^2) truncation of central differences, not noise.
    let scaling = (d2 - d5) / (d4 - d5);
    assert!(
        (3.9..4.1).contains(&scaling),
        "{d2} {d4} {d5}: scaling {scaling}"
    );
}

/// Time from the state at true anomaly 30 deg, its velocity scaled by `p`, to the next apoapsis:
/// (pi - M0) / n from the elements of that state (vis-viva, e from h and E; Curtis, Ch. 2-3).
fn apogee_time_with_speed_factor(p: f64) -> f64 {
    let x = state_at_true_anomaly(30f64.to_radians());
    let (r, v) = (x[0].hypot(x[1]), p * x[2].hypot(x[3]));
    let a = 1.0 / (2.0 / r - v * v / MU);
    let h = p * (x[0] * x[3] - x[1] * x[2]);
    let e = (1.0 - h * h / (MU * a)).sqrt();
    let vr = p * (x[0] * x[2] + x[1] * x[3]) / r;
    // E from r = a (1 - e cos E), on the outbound half (vr > 0).
    let ea = ((1.0 - r / a) / e).acos().copysign(vr);
    let m0 = ea - e * ea.sin();
    (PI - m0) / (MU / a.powi(3)).sqrt()
}

#[test]
fn dopri_replays_its_recorded_grid() {
    let x0 = state_at_true_anomaly(30f64.to_radians());
    let s = settings(dopri(1e-9));
    let ev = apogee_event(&radial_velocity);
    let t_end = 2.0 * period();
    let (mut grid, mut recorded) = (Vec::new(), Vec::new());
    let rec = Steps::Record(&mut grid);
    let a = integrate_steps(&kepler, 0.0, &x0, t_end, &s, rec, &[], &ev, &mut |st| {
        recorded.push(*st)
    })
    .unwrap();
    let mut replayed = Vec::new();
    let rep = Steps::Replay(&grid);
    let b = integrate_steps(&kepler, 0.0, &x0, t_end, &s, rep, &[], &ev, &mut |st| {
        replayed.push(*st)
    })
    .unwrap();
    // The same steps, ending on the recorded grid to the bit; the states differ only by the
    // rounding of each step's size (t1 - t0 recomputed), far below the tolerance.
    assert_eq!(grid.len(), recorded.len());
    assert_eq!(recorded.len(), replayed.len());
    for (r, p) in recorded.iter().zip(&replayed).take(recorded.len() - 1) {
        assert_eq!(r.t1, p.t1);
    }
    assert_eq!(a.steps, b.steps);
    assert_relative_eq!(a.t, b.t, max_relative = 1e-13);
    for k in 0..4 {
        assert_relative_eq!(a.x[k], b.x[k], epsilon = 1e-6, max_relative = 1e-12);
    }
    // Replays are deterministic, and as accurate as the flight recorded.
    assert!(b.error <= 1.0 + 1e-6 && (a.error - b.error).abs() < 1e-6);
    // To a later end without the event: the recorded grid, then its last spacing repeated.
    let mut longer = Vec::new();
    let rep = Steps::Replay(&grid);
    integrate_steps(&kepler, 0.0, &x0, t_end, &s, rep, &[], &[], &mut |st| {
        longer.push(*st)
    })
    .unwrap();
    let n = recorded.len();
    for (k, st) in longer.iter().take(n).enumerate() {
        assert_eq!(st.t1, grid[k]);
    }
    let h = grid[n - 1] - grid[n - 2];
    for st in &longer[n..longer.len() - 1] {
        assert_relative_eq!(st.t1 - st.t0, h, max_relative = 1e-9);
    }
}

#[test]
fn dopri_replayed_grid_moves_with_a_break_without_jumps() {
    // x' = |t - b| from x(0) = 0 on the grid recorded for b = 1: as the break b moves across a
    // grid point, the steps split there and x(2) = (b^2 + (2 - b)^2) / 2 stays exact (each
    // piece linear), with no jump where the break passes the point.
    let s = settings(dopri(1e-8));
    let sys = |b: f64| move |t: f64, _: &[f64; 1]| [(t - b).abs()];
    let mut grid = Vec::new();
    integrate_steps(
        &sys(1.0),
        0.0,
        &[0.0],
        2.0,
        &s,
        Steps::Record(&mut grid),
        &[1.0],
        &[],
        &mut |_| {},
    )
    .unwrap();
    let p = grid[grid.len() / 2];
    for b in [p - 1e-6, p - 1e-12, p, p + 1e-12, p + 1e-6] {
        let out = integrate_steps(
            &sys(b),
            0.0,
            &[0.0],
            2.0,
            &s,
            Steps::Replay(&grid),
            &[b],
            &[],
            &mut |_| {},
        )
        .unwrap();
        let exact = (b * b + (2.0 - b) * (2.0 - b)) / 2.0;
        assert!(
            (out.x[0] - exact).abs() < 1e-14,
            "b = {b}: {} vs {exact}",
            out.x[0]
        );
    }
}

#[test]
fn dopri_replayed_steps_give_the_event_time_a_smooth_derivative() {
    // The apogee time after a state whose speed is scaled by p, differenced in p with central
    // differences on the steps recorded at p = 1, against Kepler's equation.
    let x0 = state_at_true_anomaly(30f64.to_radians());
    let s = Settings {
        event_time_tol_s: 1e-12,
        first_step_s: None,
        ..settings(dopri(1e-9))
    };
    let ev = apogee_event(&radial_velocity);
    let t_end = 2.0 * period();
    let start = |p: f64| [x0[0], x0[1], x0[2] * p, x0[3] * p];
    let mut sizes = Vec::new();
    let rec = Steps::Record(&mut sizes);
    integrate_steps(
        &kepler,
        0.0,
        &start(1.0),
        t_end,
        &s,
        rec,
        &[],
        &ev,
        &mut |_| {},
    )
    .unwrap();
    let event_time = |p: f64| {
        let steps = Steps::Replay(&sizes);
        integrate_steps(
            &kepler,
            0.0,
            &start(p),
            t_end,
            &s,
            steps,
            &[],
            &ev,
            &mut |_| {},
        )
        .unwrap()
        .t
    };
    let central = |f: &dyn Fn(f64) -> f64, dp: f64| (f(1.0 + dp) - f(1.0 - dp)) / (2.0 * dp);
    // Kepler's equation differenced at 1e-6: truncation and rounding below 1e-9 of the slope.
    let exact = central(&apogee_time_with_speed_factor, 1e-6);
    let replayed = |dp: f64| central(&event_time, dp);
    let (r4, r5) = (replayed(1e-4), replayed(1e-5));
    // At 1e-5 what is left is the discretization's error: rel_tol per step at most, over the
    // steps taken.
    let bound = sizes.len() as f64 * 1e-9;
    assert!(
        (r5 / exact - 1.0).abs() < bound,
        "replayed {r5} s vs Kepler {exact} s, {} steps",
        sizes.len()
    );
    // Central differences: the truncation falls 100-fold from dp = 1e-4 to 1e-5.
    let r3 = replayed(1e-3);
    let scaling = (r3 - r5) / (r4 - r5);
    assert!(
        (99.0..101.0).contains(&scaling),
        "{r3} {r4} {r5}: {scaling}"
    );
}

#[test]
fn dopri_steps_end_on_breaks() {
    // x' = |t - 1| from x(0) = 0: x(2) = 1. Dormand-Prince integrates each linear piece exactly
    // when a step ends on the kink.
    let sys = |t: f64, _: &[f64; 1]| [(t - 1.0).abs()];
    let s = settings(dopri(1e-6));
    let mut ends = Vec::new();
    let steps = Steps::Controlled;
    let out = integrate_steps(&sys, 0.0, &[0.0], 2.0, &s, steps, &[1.0], &[], &mut |st| {
        ends.push(st.t1)
    })
    .unwrap();
    assert!(ends.contains(&1.0), "{ends:?}");
    assert!((out.x[0] - 1.0).abs() < 1e-14, "x(2) = {}", out.x[0]);
    // Breaks outside the interval are ignored; fixed steps keep their grid.
    let rk4 = settings(Method::Rk4 { step_s: 0.3 });
    let mut grid = Vec::new();
    let steps = Steps::Controlled;
    integrate_steps(
        &sys,
        0.0,
        &[0.0],
        2.0,
        &rk4,
        steps,
        &[-1.0, 1.0, 5.0],
        &[],
        &mut |st| grid.push(st.t1),
    )
    .unwrap();
    assert!(!grid.contains(&1.0), "{grid:?}");
}
