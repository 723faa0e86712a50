//! `ascent merge`: shards' summaries joined into one.

use super::discovery::relative;
use super::summary::{finish, read_summary};
use super::{bad_input, MergeOptions, Row};
use std::process::ExitCode;

/// `ascent merge`: join shards' summaries into one, linking to the shards' problem folders.
pub fn merge(opts: MergeOptions) -> ExitCode {
    let baseline = match &opts.baseline {
        Some(b) => match read_summary(b) {
            Ok((_, s)) => Some(s),
            Err(e) => return bad_input(e),
        },
        None => None,
    };
    let mut rows: Vec<Row> = Vec::new();
    let mut tolerance = opts.tolerance;
    for d in &opts.dirs {
        let (dir, s) = match read_summary(d) {
            Ok(x) => x,
            Err(e) => return bad_input(e),
        };
        if opts.baseline.is_none() && s.baseline.is_some() {
            tolerance = s.tolerance;
        }
        let prefix = relative(&opts.out, &dir);
        // The folder, checked by `read_summary`, not the row's own `path`, which could lead anywhere.
        for mut r in s.problems {
            r.path = if prefix == "." {
                r.folder.clone()
            } else {
                format!("{prefix}/{}", r.folder)
            };
            rows.push(r);
        }
    }
    rows.sort_by(|a, b| (&a.file, &a.folder).cmp(&(&b.file, &b.folder)));
    let before = rows.len();
    rows.dedup_by(|a, b| a.folder == b.folder && a.file == b.file);
    if rows.len() < before {
        eprintln!(
            "warning: {} problems appear in more than one summary; kept the first",
            before - rows.len()
        );
    }
    if let Err(e) = std::fs::create_dir_all(&opts.out) {
        return bad_input(format!("{}: {e}", opts.out.display()));
    }
    finish(
        &opts.out,
        rows,
        opts.baseline.as_deref().zip(baseline.as_ref()),
        tolerance,
        None,
        opts.quiet,
    )
}
