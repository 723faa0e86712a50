//! `ascent compare` and the batch's overlays on its baseline, through the binary: every run's
//! series in every overlay with its name in the legend (escaped), the difference table equal to
//! the summaries' own differences, and bad input refused with exit code 2 and nothing written.
//!
//! The runs are the shipped V2 (problems/v2.toml) flown as written and with a lighter payload,
//! under a name with markup; each flies in well under a second.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ascent(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ascent"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const NAME_A: &str = "V2 <b>\"heavy\"</b> & co";
const NAME_B: &str = "V2 light";

/// The V2 problem text under another name and payload.
fn v2(name: &str, payload_kg: Option<f64>) -> String {
    let src =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/v2.toml"))
            .unwrap();
    src.lines()
        .map(|l| {
            if l.starts_with("name = \"v2\"") {
                format!("name = {}", toml::Value::String(name.into()))
            } else if let (true, Some(p)) = (l.starts_with("payload_mass_kg"), payload_kg) {
                format!("payload_mass_kg = {p}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Two simulated runs in `tmp/a` and `tmp/b`.
fn two_runs() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (dir, text) in [(&a, v2(NAME_A, None)), (&b, v2(NAME_B, Some(500.0)))] {
        let file = tmp.path().join(format!(
            "{}.toml",
            dir.file_name().unwrap().to_string_lossy()
        ));
        std::fs::write(&file, text).unwrap();
        let o = ascent(
            &[
                "simulate",
                file.to_str().unwrap(),
                "--out",
                dir.to_str().unwrap(),
                "--quiet",
            ],
            tmp.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    (tmp, a, b)
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn at<'a>(v: &'a Value, key: &str) -> &'a Value {
    key.split('.').fold(v, |v, k| &v[k])
}

/// The series labels (data-label of each data polyline) and all texts of an SVG.
fn series_and_texts(svg: &str) -> (Vec<String>, Vec<String>) {
    let doc = roxmltree::Document::parse(svg).unwrap();
    let series = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("class") == Some("series"))
        .map(|n| n.attribute("data-label").unwrap().to_string())
        .collect();
    let texts = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").to_string())
        .collect();
    (series, texts)
}

/// The number in `attr="..."` of the cell of `key` and `run`.
fn cell(html: &str, key: &str, run: usize, attr: &str) -> f64 {
    let tag = format!("data-key=\"{key}\" data-run=\"{run}\" {attr}=\"");
    let i = html
        .find(&tag)
        .unwrap_or_else(|| panic!("no {attr} cell for {key}, run {run}"))
        + tag.len();
    let v = &html[i..i + html[i..].find('"').unwrap()];
    v.parse().unwrap()
}

#[test]
fn overlays_carry_every_run_and_the_table_their_differences() {
    let (tmp, a, b) = two_runs();
    let out = tmp.path().join("cmp");
    let o = ascent(
        &[
            "compare",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            "cmp",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));

    // Every overlay has one series per run, labelled with its name, and the names in its legend.
    let stems = [
        "altitude_vs_downrange",
        "altitude_vs_time",
        "speed_vs_time",
        "dynamic_pressure_vs_time",
        "alpha_vs_time",
        "pitch_vs_time",
        "mass_vs_time",
    ];
    for stem in stems {
        for file in [format!("{stem}.svg"), format!("{stem}_powered.svg")] {
            let path = out.join(&file);
            if file.ends_with("_powered.svg") && stem == "altitude_vs_downrange" {
                continue;
            }
            let svg = std::fs::read_to_string(&path).unwrap_or_else(|_| panic!("{file}"));
            let (series, texts) = series_and_texts(&svg);
            for name in [NAME_A, NAME_B] {
                assert!(series.iter().any(|s| s == name), "{file}: series of {name}");
                assert!(texts.iter().any(|t| t == name), "{file}: legend {name}");
            }
            assert!(
                series.iter().all(|s| s == NAME_A || s == NAME_B),
                "{file}: {series:?}"
            );
            // The raw name never appears as markup.
            assert!(!svg.contains("<b>"), "{file}: name not escaped");
        }
    }

    let (sa, sb) = (json(&a.join("summary.json")), json(&b.join("summary.json")));
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        !report.contains("<b>\"heavy\"</b>"),
        "names escaped in the page"
    );
    assert!(report.contains(&ascent::markup::escape(NAME_A)));
    let cmp = json(&out.join("compare.json"));
    let rows = cmp["rows"].as_array().unwrap();
    let mut numbers = 0;
    for row in rows {
        let key = row["key"].as_str().unwrap();
        if key.starts_with("path_limits") {
            continue;
        }
        let (va, vb) = (at(&sa, key), at(&sb, key));
        assert_eq!(row["values"][0], *va, "{key}");
        assert_eq!(row["values"][1], *vb, "{key}");
        if let (Some(x), Some(y)) = (va.as_f64(), vb.as_f64()) {
            numbers += 1;
            let d = y - x;
            assert_eq!(row["deltas"][1].as_f64(), Some(d), "{key}");
            // The page shows the same numbers: each value and the difference.
            assert_eq!(cell(&report, key, 0, "data-value"), x, "{key}");
            assert_eq!(cell(&report, key, 1, "data-value"), y, "{key}");
            assert_eq!(cell(&report, key, 1, "data-delta"), d, "{key}");
        } else {
            let same = if va == vb { "same" } else { "changed" };
            assert_eq!(row["deltas"][1], same, "{key}");
        }
    }
    assert!(numbers >= 15, "{numbers} numeric rows");
    // The payload change shows: 1043.56 kg -> 500 kg, final mass down by the same.
    let dm = cell(&report, "final.mass_kg", 1, "data-delta");
    assert!((dm + 543.56).abs() < 1e-6, "{dm}");
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let (tmp, a, _b) = two_runs();
    let t = tmp.path();
    // A folder without summary.json, one without trajectory.csv, one whose trajectory lacks a
    // column, a batch's summary.json, a missing folder.
    std::fs::create_dir_all(t.join("empty")).unwrap();
    std::fs::create_dir_all(t.join("no_csv")).unwrap();
    std::fs::copy(a.join("summary.json"), t.join("no_csv/summary.json")).unwrap();
    std::fs::create_dir_all(t.join("short_csv")).unwrap();
    std::fs::copy(a.join("summary.json"), t.join("short_csv/summary.json")).unwrap();
    std::fs::write(
        t.join("short_csv/trajectory.csv"),
        "time_s,altitude_m\n0,0\n",
    )
    .unwrap();
    std::fs::create_dir_all(t.join("bad_number")).unwrap();
    std::fs::copy(a.join("summary.json"), t.join("bad_number/summary.json")).unwrap();
    let csv = std::fs::read_to_string(a.join("trajectory.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    lines[3] = format!("abc{}", &lines[3][lines[3].find(',').unwrap()..]);
    std::fs::write(t.join("bad_number/trajectory.csv"), lines.join("\n")).unwrap();
    std::fs::create_dir_all(t.join("batch")).unwrap();
    std::fs::write(
        t.join("batch/summary.json"),
        r#"{"total": 0, "problems": []}"#,
    )
    .unwrap();
    std::fs::write(t.join("batch/trajectory.csv"), csv).unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["compare", "a", "empty", "--out", "o"], "summary.json"),
        (&["compare", "a", "no_csv", "--out", "o"], "trajectory.csv"),
        (
            &["compare", "a", "short_csv", "--out", "o"],
            "no column ground_downrange_m",
        ),
        (
            &["compare", "a", "bad_number", "--out", "o"],
            "is not a number",
        ),
        (
            &["compare", "a", "batch", "--out", "o"],
            "not a run's summary",
        ),
        (&["compare", "a", "missing", "--out", "o"], "no such folder"),
        (&["compare", "a", "--out", "o"], "2 values required"),
        (&["compare", "a", "b"], "--out"),
        (&["compare", "a", "b", "--out", "a"], "would be overwritten"),
    ];
    for (args, why) in cases {
        let o = ascent(args, t);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains(why), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!t.join("o").exists(), "{args:?}: wrote its output");
    }
    // The run given as --out is untouched.
    assert!(!a.join("compare.json").exists());
}

#[test]
fn a_batch_with_a_baseline_links_each_problem_to_its_overlay() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    std::fs::create_dir_all(t.join("p")).unwrap();
    std::fs::write(t.join("p/v2.toml"), v2("v2", None)).unwrap();
    let o = ascent(&["batch", "p", "--out", "last", "--quiet"], t);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(t.join("p/v2.toml"), v2("v2", Some(500.0))).unwrap();
    let o = ascent(
        &[
            "batch",
            "p",
            "--out",
            "now",
            "--baseline",
            "last",
            "--quiet",
        ],
        t,
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "the payload change is a regression"
    );

    let index = std::fs::read_to_string(t.join("now/index.html")).unwrap();
    assert!(
        index.contains("href=\"v2/vs_baseline/report.html\""),
        "{index}"
    );
    let (then, now) = (
        json(&t.join("last/v2/summary.json")),
        json(&t.join("now/v2/summary.json")),
    );
    let d = now["final"]["mass_kg"].as_f64().unwrap() - then["final"]["mass_kg"].as_f64().unwrap();
    assert!(
        index.contains(&format!("{d:+.3}")),
        "the final mass change in the index"
    );
    let page = std::fs::read_to_string(t.join("now/v2/vs_baseline/report.html")).unwrap();
    assert_eq!(cell(&page, "final.mass_kg", 1, "data-delta"), d);
    let svg = std::fs::read_to_string(t.join("now/v2/vs_baseline/altitude_vs_time.svg")).unwrap();
    let (series, _) = series_and_texts(&svg);
    assert_eq!(series, ["baseline", "this run"]);
    // Nothing was written into the baseline.
    assert!(!t.join("last/v2/vs_baseline").exists());
}
