//! Speed benchmarks (criterion): flying whole missions, one right-hand-side call of the
//! equations of motion, the cost of one finite-difference gradient of the Minotaur V
//! optimization with 1 and 2 rayon threads, and every shipped optimization with 1 and 2.
//!
//! Run with `cargo bench --bench propagate`. Sample sizes and measurement times are kept
//! short so the whole run takes a few minutes; results/BENCHMARKS.md records one run.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use ascent::dynamics::{Burning, Segment, State};
use ascent::integrators::System;
use ascent::mission;
use ascent::optimizer::{self, fd, nlp::Nlp, shooting::Shooting};
use ascent::problem::{self, Problem};
use ascent::steering::Steering;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

/// A problem file under `problems/`, or under `benches/data/` for a name starting with `bench:`.
fn load(name: &str) -> Problem {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = match name.strip_prefix("bench:") {
        Some(file) => root.join("benches/data").join(file),
        None => root.join("problems").join(name),
    };
    problem::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Prints the integrator steps of one flight (every step recorded: records = steps + phases).
fn report_steps(name: &str, p: &Problem) {
    let mut m = p.mission.clone();
    m.output_interval_s = None;
    let flight = mission::fly(&m);
    let records = flight.records.len();
    let phases = m.phases.len();
    eprintln!(
        "{name}: status {}, {records} records with every step recorded, {} phases -> {} steps",
        flight.status.name(),
        phases,
        records.saturating_sub(phases)
    );
}

fn bench_fly(c: &mut Criterion) {
    let mut group = c.benchmark_group("fly");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    for name in [
        "minotaur_v_mto.toml",
        "minotaur_v_mto_dp.toml",
        "delta_iii.toml",
        "delta_iii_dp.toml",
        "v2.toml",
        "bench:delta3_like.toml",
    ] {
        let p = load(name);
        report_steps(name, &p);
        group.bench_function(name, |b| {
            b.iter(|| black_box(mission::fly(black_box(&p.mission))))
        });
    }
    group.finish();
}

/// One flight as an optimization on Dormand-Prince flies it: the starting design from launch on
/// the grid error control chose there, every step recorded (`mission::fly_replaying`).
fn bench_fly_replayed(c: &mut Criterion) {
    let mut group = c.benchmark_group("fly_replayed");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    for name in [
        "minotaur_v_mto_dp.toml",
        "delta_iii_dp.toml",
        "orbit_raise_dp.toml",
    ] {
        let p = load(name);
        let s = Shooting::new(&p.mission, p.formulation.as_ref().expect("[optimize]"))
            .expect("the start flies");
        let m = s.mission(&s.initial(), true).expect("the start's mission");
        let grid = mission::fly_recording(&m, 0);
        group.bench_function(name, |b| {
            b.iter(|| black_box(mission::fly_replaying(black_box(&m), &grid, 0)))
        });
    }
    group.finish();
}

/// Eight flights as a derivative pass flies them, on 1 and on 2 threads: the ratio is what the
/// machine gives two flights side by side, the ceiling of an optimization's speed-up.
fn bench_fly_eight(c: &mut Criterion) {
    use rayon::prelude::*;
    let mut group = c.benchmark_group("fly_eight");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    for name in [
        "delta_iii_dp.toml",
        "minotaur_v_mto_dp.toml",
        "orbit_raise.toml",
    ] {
        let p = load(name);
        let s = Shooting::new(&p.mission, p.formulation.as_ref().expect("[optimize]"))
            .expect("the start flies");
        let m = s.mission(&s.initial(), true).expect("the start's mission");
        let grid = mission::fly_recording(&m, 0);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            group.bench_function(format!("{name}/threads_{threads}"), |b| {
                b.iter(|| {
                    pool.install(|| {
                        (0..8)
                            .into_par_iter()
                            .map(|_| mission::fly_replaying(black_box(&m), &grid, 0))
                            .collect::<Vec<_>>()
                    })
                })
            });
        }
    }
    group.finish();
}

/// The Minotaur stage 1 right-hand side (US 1976 air, Mach table, thrust with back-pressure,
/// gravity turn) at every integrator step of the first 60 s of the flight.
fn bench_rhs(c: &mut Criterion) {
    let p = load("minotaur_v_mto.toml");
    let mut m = p.mission.clone();
    m.output_interval_s = None;
    let states: Vec<(f64, State)> = mission::fly(&m)
        .records
        .iter()
        .filter(|r| r.point.t > 10.0 && r.point.t < 60.0)
        .map(|r| (r.point.t, r.point.x))
        .collect();
    let steering = Steering::GravityTurn;
    let engines = vec![Burning {
        engine: &m.vehicle.stages[0].engine,
        throttle: 1.0,
        t_start: 0.0,
        burn_time_before_s: 0.0,
    }];
    let seg = Segment::new(&m.env, m.aero.first(), engines, &steering, 10.0);
    let mut group = c.benchmark_group("rhs");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements(states.len() as u64));
    group.bench_function(format!("minotaur_stage1_x{}", states.len()), |b| {
        b.iter(|| {
            for (t, x) in &states {
                black_box(seg.rhs(black_box(*t), black_box(x)));
            }
        })
    });
    group.finish();
}

fn bench_gradient(c: &mut Criterion) {
    let p = load("minotaur_v_mto.toml");
    let s =
        Shooting::new(&p.mission, p.formulation.as_ref().expect("[optimize]")).expect("shooting");
    let y = s.scale(&s.initial());
    let base = Nlp::evaluate(&s, &y).expect("base evaluation");
    let (lo, hi) = Nlp::bounds(&s);
    let fd_settings = optimizer::sqp_settings(&s).fd;
    let mut count = 0u64;
    fd::derivatives(&s, &y, &base, &lo, &hi, &fd_settings, &mut count).expect("derivatives");
    eprintln!(
        "minotaur gradient: {} variables, {} perturbed evaluations per gradient ({:?})",
        y.len(),
        count,
        fd_settings.kind
    );

    let mut group = c.benchmark_group("fd_gradient_minotaur");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        group.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| {
                pool.install(|| {
                    let mut n = 0u64;
                    let d = fd::derivatives(&s, &y, &base, &lo, &hi, &fd_settings, &mut n)
                        .expect("derivatives");
                    black_box((d, n))
                })
            })
        });
    }
    group.finish();
}

/// Every problem under `problems/` with an `[optimize]` section, optimized from its file with
/// 1 and 2 rayon threads (the run `ascent optimize` times as `wall_time_s`).
fn bench_optimize(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let mut names: Vec<String> = std::fs::read_dir(&root)
        .expect("problems/")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    let mut group = c.benchmark_group("optimize");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    for name in names {
        let p = load(&name);
        let Some(f) = p.formulation.as_ref() else {
            continue;
        };
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            let id = format!("{}/threads_{threads}", name.trim_end_matches(".toml"));
            group.bench_function(id, |b| {
                b.iter(|| {
                    pool.install(|| {
                        let o = optimizer::optimize(&p.mission, f, Default::default())
                            .expect("optimizes");
                        black_box(o.result.evaluations)
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_fly,
    bench_fly_replayed,
    bench_fly_eight,
    bench_rhs,
    bench_gradient,
    bench_optimize
);
criterion_main!(benches);
