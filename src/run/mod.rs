//! One run, described once and started in one place.
//!
//! [`RunSettings`] ([`settings`]) is the single description of a run: the command line flattens
//! it into its arguments, the app edits and saves it, the result echoes it. [`classify`] is the
//! single entry point that runs it: the command line, the app's worker thread, the tests and the
//! benchmarks all call it, so they prepare, search and build the result the same way.
//!
//! `classify` reports as it goes through a callback ([`Report`]), which also steers the run: it
//! returns [`Control::Stop`] to end the search at the next generation, keeping the best found so
//! far, and it pauses the run simply by not returning until the run should go on (the app's
//! worker waits there for its Resume command).

mod classify;
pub mod library;
pub mod settings;

pub use classify::{
    Callback, Capture, Control, Outcome, Progress, Ready, Report, RunError, Stage, Timings,
    classify,
};
pub use library::{canonical_order, chunk_seed, classify_chunks, merge};
pub use settings::{Baseline, Hierarchical, Mode, RunSettings, SettingsError, clip_ks};
