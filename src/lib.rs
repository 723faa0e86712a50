//! ascent: POST-style launch trajectory simulation and optimization.
//!
//! Physics modules (no files, no CLI): [`atmosphere`], [`earth`], [`orbit`],
//! [`vehicle`], [`steering`], [`dynamics`], [`integrators`], [`mission`].
//! [`problem`] reads and validates problem files; [`output`] writes results; [`compare`]
//! sets runs side by side.

pub mod atmosphere;
pub mod compare;
pub mod design;
pub mod dynamics;
pub mod earth;
pub mod integrators;
pub mod interp;
pub mod launch;
pub mod markup;
pub mod mission;
pub mod optimizer;
pub mod orbit;
pub mod output;
pub mod plots;
pub mod problem;
pub mod quantity;
pub mod report;
pub mod run;
pub mod steering;
pub mod vehicle;
