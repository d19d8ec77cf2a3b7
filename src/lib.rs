//! Repertoire: movement classes from unlabelled motion capture.
//!
//! The crate implements Lee, Park and Lee, "Movement Classes from Human Motion Data": a genetic
//! algorithm searches over segmentations of a capture (bit strings of candidate cuts) for the one
//! whose K-medoids clustering scores best on compression and reconstruction error.
//!
//! Data flows left to right through the modules:
//! - [`motion`]: skeletons, poses, BVH read and write, the synthetic sample capture;
//! - [`analysis`]: pose features and distances, segment distance, K-medoids, fitness, the GA and the
//!   K sweep;
//! - [`authoring`]: the timeline of classes, joining clips into a new motion, projects;
//! - [`run`]: the one description of a run ([`run::RunSettings`]) and the one entry point that
//!   runs it ([`run::classify`]), for the command line, the worker, the tests and the benchmarks;
//! - [`report`]: the versioned JSON form of a classification, shared by the command line and tests;
//! - [`worker`]: the `ga-worker` thread that streams a run's progress to the app;
//! - [`eval`]: scoring a classification against ground-truth labels, apart from the search, which
//!   never sees them.
//!
//! None of these modules touch a window or a GPU: they are pure, seeded and benchmarkable.

pub mod analysis;
pub mod authoring;
pub mod eval;
pub mod files;
pub mod motion;
#[cfg(feature = "gui")]
pub mod render;
pub mod report;
pub mod run;
pub mod text;
#[cfg(feature = "gui")]
pub mod ui;
pub mod worker;
