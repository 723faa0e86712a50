//! Spare buffers of finished flights. A flight records every step into buffers of hundreds of
//! kilobytes to megabytes, and fresh memory costs a page fault a page (about 5 us on a virtual
//! machine: a quarter of a short optimization's time on 2 threads), so flights fill the buffers
//! of the flights done before them.

use std::sync::Mutex;

use super::{Flight, Record};
use crate::dynamics::Point;

/// Spares kept of each kind.
const SPARES: usize = 4;

/// The largest buffer kept as a spare: a larger one (a flight of a million rows) is freed.
const MAX_SPARE_BYTES: usize = 64 << 20;

/// The fewest records a kept spare holds: a smaller one (a flight's that kept only its phases'
/// ends, `Keep::Ends`) would be outgrown by any flight that took it.
const MIN_SPARE_RECORDS: usize = 64;

type Buffers = Mutex<Vec<(Vec<Record>, Vec<f64>)>>;

static RECORDS: Buffers = Mutex::new(Vec::new());
/// Those of flights sampled beside every step ([`super::fly_recording_sampled`]), a fraction
/// of the size: kept apart, so that neither kind takes the other's.
static SAMPLED: Buffers = Mutex::new(Vec::new());
static POINTS: Mutex<Vec<Vec<Point>>> = Mutex::new(Vec::new());

/// The spare that best holds `rows`: the smallest that does, else the largest.
fn take<T>(spares: &Mutex<Vec<T>>, capacity: impl Fn(&T) -> usize, rows: usize) -> Option<T> {
    let mut spares = spares.lock().unwrap_or_else(|e| e.into_inner());
    let holding = (0..spares.len())
        .filter(|&k| capacity(&spares[k]) >= rows)
        .min_by_key(|&k| capacity(&spares[k]));
    let k = holding.or_else(|| (0..spares.len()).max_by_key(|&k| capacity(&spares[k])))?;
    Some(spares.swap_remove(k))
}

/// Keeps `spare` (emptied) for a later flight, and the largest [`SPARES`] of its kind.
fn give<T>(spares: &Mutex<Vec<T>>, capacity: impl Fn(&T) -> usize, spare: T) {
    if capacity(&spare) == 0 {
        return;
    }
    let mut spares = spares.lock().unwrap_or_else(|e| e.into_inner());
    spares.push(spare);
    if spares.len() > SPARES {
        let smallest = (0..spares.len())
            .min_by_key(|&k| capacity(&spares[k]))
            .expect("spares");
        spares.swap_remove(smallest);
    }
}

/// Empty buffers for a flight's records and downrange distances, with room for `rows`.
pub(super) fn records(rows: usize) -> (Vec<Record>, Vec<f64>) {
    records_of(&RECORDS, rows)
}

/// [`records`] for a flight sampled beside every step.
pub(super) fn sampled(rows: usize) -> (Vec<Record>, Vec<f64>) {
    records_of(&SAMPLED, rows)
}

fn records_of(spares: &Buffers, rows: usize) -> (Vec<Record>, Vec<f64>) {
    match take(spares, |(r, _)| r.capacity(), rows) {
        Some((mut records, mut downrange)) => {
            records.reserve(rows);
            downrange.reserve(rows);
            (records, downrange)
        }
        None => (Vec::with_capacity(rows), Vec::with_capacity(rows)),
    }
}

/// An empty buffer for a segment's rows, with room for `rows`.
pub(super) fn points(rows: usize) -> Vec<Point> {
    match take(&POINTS, Vec::capacity, rows) {
        Some(mut points) => {
            points.reserve(rows);
            points
        }
        None => Vec::with_capacity(rows),
    }
}

/// Whether a buffer of `capacity` elements of `T` is small enough to keep.
fn keepable<T>(capacity: usize) -> bool {
    capacity.saturating_mul(std::mem::size_of::<T>()) <= MAX_SPARE_BYTES
}

/// Whether a record buffer of `capacity` is worth keeping and small enough to keep.
fn keepable_records(capacity: usize) -> bool {
    capacity >= MIN_SPARE_RECORDS && keepable::<Record>(capacity)
}

/// Keeps a segment's row buffer for a later flight.
pub(super) fn give_points(mut points: Vec<Point>) {
    if keepable::<Point>(points.capacity()) {
        points.clear();
        give(&POINTS, Vec::capacity, points);
    }
}

/// Hands `flight`'s record buffers to the flights after it; its records are dropped.
pub fn recycle(flight: Flight) {
    recycle_into(&RECORDS, flight);
}

/// [`recycle`] for a flight sampled beside every step.
pub fn recycle_sampled(flight: Flight) {
    recycle_into(&SAMPLED, flight);
}

fn recycle_into(spares: &Buffers, flight: Flight) {
    let (mut records, mut downrange) = (flight.records, flight.downrange_m);
    if keepable_records(records.capacity()) {
        records.clear();
        downrange.clear();
        give(spares, |(r, _)| r.capacity(), (records, downrange));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smallest spare that holds the rows is taken, else the largest; the smallest is let
    /// go beyond `SPARES`.
    #[test]
    fn the_spare_that_best_holds_the_rows_is_taken() {
        let spares = Mutex::new(Vec::new());
        let cap = |v: &Vec<u8>| v.capacity();
        for c in [10, 40, 20, 30, 50] {
            give(&spares, cap, Vec::<u8>::with_capacity(c));
        }
        let kept: Vec<usize> = spares
            .lock()
            .unwrap()
            .iter()
            .map(|v| v.capacity())
            .collect();
        assert_eq!(kept.len(), SPARES);
        assert!(!kept.contains(&10), "{kept:?}");
        assert!(take(&spares, cap, 25).unwrap().capacity() >= 30);
        assert!(take(&spares, cap, 25).unwrap().capacity() >= 40);
        // None holds 100: the largest left.
        assert!(take(&spares, cap, 100).unwrap().capacity() >= 50);
        assert!(take(&spares, cap, 1).unwrap().capacity() >= 20);
        assert!(take(&spares, cap, 1).is_none());
    }

    /// A buffer beyond `MAX_SPARE_BYTES` is freed, not kept.
    #[test]
    fn a_buffer_too_large_to_keep_is_freed() {
        assert!(keepable::<Record>(
            MAX_SPARE_BYTES / std::mem::size_of::<Record>()
        ));
        assert!(!keepable::<Record>(
            MAX_SPARE_BYTES / std::mem::size_of::<Record>() + 1
        ));
        assert!(!keepable::<Point>(usize::MAX));
    }

    /// A record buffer below `MIN_SPARE_RECORDS` (one that kept only its phases' ends) is freed.
    #[test]
    fn a_record_buffer_too_small_to_be_worth_keeping_is_freed() {
        assert!(!keepable_records(MIN_SPARE_RECORDS - 1));
        assert!(keepable_records(MIN_SPARE_RECORDS));
        assert!(!keepable_records(
            MAX_SPARE_BYTES / std::mem::size_of::<Record>() + 1
        ));
    }
}
