//! An optimization run from the command line gets a pool of its own whose idle threads keep
//! looking for work (`optimizer::pool`). Whatever the number of threads, it writes the same
//! bytes: the same iterates, the same optimum, the same flight.

use std::path::Path;
use std::process::Command;

/// `ascent optimize <problem>` on `threads` threads: its folder's files but the run's own
/// timings, which `summary.json` and `report.html` carry; and where the optimum's flight for
/// output came from: "ahead" (flown by a spare thread, beside the derivatives there or beside the
/// last QP), "nominal" (recorded with its nominal) or "after".
fn optimized(problem: &str, threads: usize, out: &Path) -> (Vec<(String, Vec<u8>)>, &'static str) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(problem);
    let o = Command::new(env!("CARGO_BIN_EXE_ascent"))
        .args(["optimize", "--quiet", "--out"])
        .arg(out)
        .arg(&file)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .expect("run ascent");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{problem} on {threads} threads: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let mut ahead = None;
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .filter(|(name, _)| name != "report.html")
        .map(|(name, path)| {
            let mut bytes = std::fs::read(&path).unwrap();
            if name == "summary.json" {
                let mut s: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                let o = s["optimization"].as_object_mut().unwrap();
                assert_eq!(o["status"], "converged", "{problem} on {threads} threads");
                o.remove("wall_time_s");
                let timing = &o["timing"];
                ahead = match (
                    timing["final_flight_ahead"].as_bool(),
                    timing["final_flight_from_nominal"].as_bool(),
                ) {
                    (Some(true), Some(false)) => Some("ahead"),
                    (Some(false), Some(true)) => Some("nominal"),
                    (Some(false), Some(false)) => Some("after"),
                    other => panic!("{problem}: final flight {other:?}"),
                };
                o.remove("timing");
                bytes = serde_json::to_vec(&s).unwrap();
            }
            (name, bytes)
        })
        .collect();
    files.sort();
    (files, ahead.expect("timing.final_flight_ahead"))
}

/// The same bytes on 1, 2 and 3 threads; where the optimum's output flight came from on 1 and
/// on 2.
fn same_bytes_on_one_two_and_three_threads(problem: &str) -> (&'static str, &'static str) {
    let tmp = tempfile::tempdir().unwrap();
    let (one, on_one) = optimized(problem, 1, &tmp.path().join("1"));
    assert_ne!(
        on_one, "ahead",
        "{problem}: flown ahead on 1 thread, which has none to spare"
    );
    let mut on_two = on_one;
    for name in [
        "trajectory.csv",
        "history.csv",
        "optimum.toml",
        "summary.json",
    ] {
        assert!(one.iter().any(|(n, _)| n == name), "{problem}: no {name}");
    }
    for threads in [2, 3] {
        let (other, from) = optimized(problem, threads, &tmp.path().join(threads.to_string()));
        if threads == 2 {
            on_two = from;
        }
        assert_eq!(
            one.iter().map(|f| &f.0).collect::<Vec<_>>(),
            other.iter().map(|f| &f.0).collect::<Vec<_>>()
        );
        for ((name, a), (_, b)) in one.iter().zip(&other) {
            assert!(a == b, "{problem}: {name} differs on {threads} threads");
        }
    }
    (on_one, on_two)
}

#[test]
fn a_dormand_prince_optimization_writes_the_same_bytes_on_one_two_and_three_threads() {
    // Every perturbation flown on the reference's steps, from launch or resumed. Its last
    // iterate passes the KKT test with the multipliers before its QP: the output flight is
    // flown beside that QP.
    assert_eq!(
        same_bytes_on_one_two_and_three_threads("minotaur_v_mto_dp.toml"),
        ("after", "ahead")
    );
}

#[test]
fn an_optimum_flown_for_output_ahead_writes_the_same_bytes_as_one_flown_after() {
    // On Dormand-Prince steps (the nominals replay another design's), the output flight is
    // flown; 5 whole flights a pass leave the second thread a whole flight's time.
    assert_eq!(
        same_bytes_on_one_two_and_three_threads("flat_earth_linear_tangent_law.toml"),
        ("after", "ahead")
    );
}

#[test]
fn a_fixed_step_optimization_writes_the_same_bytes_on_one_two_and_three_threads() {
    // Second-order corrections and backtracked steps, flown ahead on spare threads; 15
    // iterations, past the nominals that sample for output, so the output flight is flown (its
    // last iterate passes the KKT test only with its own QP's multipliers: flown after).
    assert_eq!(
        same_bytes_on_one_two_and_three_threads("two_stage_parking_orbit.toml"),
        ("after", "after")
    );
}

#[test]
fn a_short_fixed_step_optimization_takes_its_output_flight_from_its_nominal_on_any_threads() {
    // Three iterations: every nominal samples for output beside every step, and the optimum's
    // gives the flight the file's sampling flies.
    assert_eq!(
        same_bytes_on_one_two_and_three_threads("leo_meo_two_burn.toml"),
        ("nominal", "nominal")
    );
}

#[test]
fn trajectory_csv_made_in_blocks_has_every_record_once_and_in_order() {
    // Its rows are formatted in blocks of 256 in parallel: a flight of thousands of records
    // must come out whole, one row per record, the blocks in their order.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/minotaur_v_mto.toml");
    let p = ascent::problem::load(&file).unwrap();
    let flight = ascent::mission::fly(&p.mission);
    assert!(
        flight.records.len() > 3 * 256,
        "{} records",
        flight.records.len()
    );
    let csv = ascent::output::trajectory_csv(&p.mission, &flight).unwrap();
    let mut reader = csv::Reader::from_reader(csv.as_slice());
    let header = reader.headers().unwrap().clone();
    assert_eq!(
        header.iter().collect::<Vec<_>>(),
        ascent::output::TRAJECTORY_COLUMNS
    );
    let times: Vec<f64> = reader
        .records()
        .map(|r| r.unwrap()[0].parse().unwrap())
        .collect();
    let expected: Vec<f64> = flight.records.iter().map(|r| r.point.t).collect();
    // Written as the shortest text that reads back to the same number.
    assert_eq!(times, expected);
}
