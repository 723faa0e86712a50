//! Speed benchmarks (criterion): flying whole missions, and the cost of one
//! finite-difference gradient of the Minotaur V optimization with 1 and 2 rayon threads.
//!
//! Run with `cargo bench --bench propagate`. Sample sizes and measurement times are kept
//! short so the whole run takes a few minutes; results/BENCHMARKS.md records one run.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use ascent::mission;
use ascent::optimizer::{self, fd, nlp::Nlp, shooting::Shooting};
use ascent::problem::{self, Problem};
use criterion::{criterion_group, criterion_main, Criterion};

fn load(name: &str) -> Problem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(name);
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
    for name in ["minotaur_v_mto.toml", "v2.toml"] {
        let p = load(name);
        report_steps(name, &p);
        group.bench_function(name, |b| {
            b.iter(|| black_box(mission::fly(black_box(&p.mission))))
        });
    }
    group.finish();
}

fn bench_gradient(c: &mut Criterion) {
    let p = load("minotaur_v_mto.toml");
    let s = Shooting::new(&p.mission, p.formulation.as_ref().expect("[optimize]")).expect("shooting");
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

criterion_group!(benches, bench_fly, bench_gradient);
criterion_main!(benches);
