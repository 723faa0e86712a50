//! How much slower a flight is while another runs beside it: the same mission flown alone, by
//! two threads of one process at once, and by two processes at once, round after round (the
//! machine drifts between rounds), and the median ratios. Two threads of an optimization on 2
//! cores can be at most 2 / (their ratio) times faster than one.
//!
//!     cargo run --release --example concurrent_flights -- problems/delta_iii.toml [flights] [rounds]

use ascent::{mission, problem};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

/// Milliseconds a flight over `n` flights of `m`, each flight's buffers handed to the next as the
/// optimizer's are.
fn fly_n(m: &mission::Mission, n: usize) -> f64 {
    let start = Instant::now();
    for _ in 0..n {
        let f = mission::fly(m);
        std::hint::black_box(&f);
        mission::recycle(f);
    }
    1e3 * start.elapsed().as_secs_f64() / n as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(file) = args.get(1) else {
        eprintln!("usage: concurrent_flights PROBLEM.toml [flights] [rounds]");
        std::process::exit(2);
    };
    let n: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(300);
    let m = match problem::load(Path::new(file)) {
        Ok(p) => p.mission,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    if args.get(3).map(String::as_str) == Some("--alone") {
        // A child of the two-process round, warmed as the parent is.
        fly_n(&m, n / 4 + 1);
        println!("{}", fly_n(&m, n));
        return;
    }
    let rounds: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(9);
    fly_n(&m, n / 4 + 1); // warm caches and buffers
    let exe = std::env::current_exe().expect("own path");
    let (mut threads, mut processes) = (Vec::new(), Vec::new());
    println!("ms a flight: alone | two threads | two processes");
    for _ in 0..rounds {
        let alone = fly_n(&m, n);
        let two: Vec<f64> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..2).map(|_| s.spawn(|| fly_n(&m, n))).collect();
            hs.into_iter().map(|h| h.join().expect("flies")).collect()
        });
        // Both started before either is waited for.
        let children: Vec<_> = (0..2)
            .map(|_| {
                Command::new(&exe)
                    .args([file, &n.to_string(), "--alone"])
                    .stdout(Stdio::piped())
                    .spawn()
            })
            .collect();
        let apart: Vec<f64> = children
            .into_iter()
            .filter_map(|c| {
                let out = c.ok()?.wait_with_output().ok()?;
                String::from_utf8_lossy(&out.stdout).trim().parse().ok()
            })
            .collect();
        let (t, p) = (
            two.iter().sum::<f64>() / 2.0,
            apart.iter().sum::<f64>() / apart.len().max(1) as f64,
        );
        println!("{alone:.4} | {t:.4} | {p:.4}");
        threads.push(t / alone);
        processes.push(p / alone);
    }
    println!(
        "median ratio to alone: two threads {:.3}, two processes {:.3}",
        median(threads),
        median(processes)
    );
}
