//! The description of a run: every knob of the app's parameters panel and of the command line's
//! `classify`, in one struct, [`RunSettings`]. The command line flattens it into its arguments
//! (it derives [`clap::Args`]), the app edits and persists it, the result echoes it, and the tests
//! and benchmarks build their presets from [`RunSettings::for_mode`].
//!
//! [`Mode::Faithful`] is the paper's algorithm exactly (sections 3-6: Eq. 1, its K-medoids, Eq. 5,
//! K by the highest fitness over 5..20, cuts every second, a velocity term). [`Mode::Default`]
//! departs from it where that was measured to pay (see `docs/quality.md`): the set distance with
//! mirroring, FasterPAM, compression floored at 1 s per medoid, cuts every 0.5 s, no velocity
//! term, K at the knee of `ln E'` over 2..20, each pose compared within its half-second context
//! (a second when several captures are classified together), and cuts moved to frame resolution
//! once the search is done.
//!
//! A field that is an `Option` and says "the mode's choice" is `None` until the user sets it;
//! [`RunSettings::resolved`] fills each in from the mode, and the accessors
//! ([`RunSettings::k_range`], [`RunSettings::analysis_params`], …) read through it.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::analysis::AnalysisParams;
use crate::analysis::features::JointCompare;
use crate::analysis::fitness::{Engine, FitnessParams, Objective, SegmentMetric};
use crate::analysis::ga::GaParams;
use crate::analysis::kmedoids::KMedoidsMethod;
use crate::analysis::sweep::{KSelection, SweepPlan};

/// The default mode's pose context, in seconds, when several captures are classified together
/// ([`RunSettings::for_captures`]): a cycle of most movements, so that the same movement by two
/// performers, whose timing within a cycle differs, is compared as a whole. One capture keeps
/// 0.5 s, where a wider window reaches into the neighbouring movements.
pub const LIBRARY_CONTEXT_SECS: f64 = 1.0;

/// Which algorithm runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The improved default.
    #[default]
    Default,
    /// The paper's algorithm exactly.
    Faithful,
}

impl Mode {
    /// The mode's name as the JSON and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Default => "default",
            Mode::Faithful => "faithful",
        }
    }
}

/// Whether a run takes the hierarchical path (the paper's section 7): a search per chunk, then the
/// chunks' classes merged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Hierarchical {
    /// Hierarchical for several captures, or for one longer than
    /// [`RunSettings::direct_limit_frames`]; direct otherwise.
    #[default]
    Auto,
    /// Always hierarchical, even for one short capture.
    On,
    /// Always direct: one search and one distance table over one capture.
    Off,
}

/// What searches the segmentation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Baseline {
    /// The GA's unified search (the paper).
    #[default]
    None,
    /// Every candidate cut taken, then the same K-medoids: the two-phase approach.
    Uniform,
}

/// Everything a user sets for one run. [`RunSettings::for_mode`] gives each mode's defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(default)]
pub struct RunSettings {
    /// The paper's algorithm exactly (Eq. 1, its K-medoids, its velocity weight). Without it the
    /// improved default mode runs; every option below can still be set by hand in either mode.
    #[arg(
        long = "faithful",
        num_args = 0,
        default_missing_value = "faithful",
        default_value = "default",
        value_enum
    )]
    pub mode: Mode,
    /// The number of classes (instead of a sweep).
    #[arg(long, conflicts_with = "k_range")]
    pub k: Option<usize>,
    /// The range of K to sweep, both ends included [default: 2..20; --faithful: 5..20, as the
    /// paper's section 6].
    #[arg(long, value_parser = parse_range)]
    pub k_range: Option<(usize, usize)>,
    /// Seeded GA runs per K; the best is kept.
    #[arg(long, default_value_t = 1)]
    pub runs_per_k: usize,
    /// Weight w of compression against reconstruction error (Eq. 5), in (0, 1].
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.25)]
    pub omega: f64,
    /// Seconds between candidate cuts [default: 0.5; --faithful: 1].
    #[arg(long, allow_negative_numbers = true)]
    pub cut_every_secs: Option<f64>,
    /// GA population `P`.
    #[arg(long, default_value_t = 100)]
    pub population: usize,
    /// GA generations `G`.
    #[arg(long, default_value_t = 500)]
    pub generations: usize,
    /// Elites copied unchanged each generation.
    #[arg(long, default_value_t = 10)]
    pub elites: usize,
    /// Stop when the best has not improved for this many generations (0: never stop early).
    #[arg(long, default_value_t = 100)]
    pub patience: usize,
    /// The seed of every random choice.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Analysis rate in frames per second (at most the capture's own).
    #[arg(long, allow_negative_numbers = true, default_value_t = 30.0)]
    pub analysis_fps: f64,
    /// Evaluation engine; both give the same classification.
    #[arg(long, value_enum, default_value_t = Engine::Fast)]
    pub engine: Engine,
    /// Run a baseline instead of the GA.
    #[arg(long, value_enum, default_value_t = Baseline::None)]
    pub baseline: Baseline,
    /// K-medoids algorithm inside the fitness [default: faster-pam; --faithful: paper].
    #[arg(long, value_enum)]
    pub kmedoids: Option<KMedoidsMethod>,
    /// Segment distance [default: chamfer; --faithful: utw].
    #[arg(long, value_enum)]
    pub segment_distance: Option<SegmentMetric>,
    /// Let a segment match the mirror image of another [default: true; --faithful: false].
    #[arg(long)]
    pub mirror: Option<bool>,
    /// Objective scoring a clustering [default: floored; --faithful: paper].
    #[arg(long, value_enum)]
    pub objective: Option<Objective>,
    /// The least length a medoid is charged in R under the floored objective, in seconds.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    pub min_medoid_secs: f64,
    /// How a sweep chooses K [default: log-knee; --faithful: fitness].
    #[arg(long, value_enum)]
    pub k_select: Option<KSelection>,
    /// Drop the last candidate cut when it leaves a tail shorter than half the spacing
    /// [default: false in both modes: measured to make no difference].
    #[arg(long)]
    pub merge_short_tail: Option<bool>,
    /// Half-width in seconds of the window of poses around each frame that the pose distance
    /// compares (0: single poses) [default: 0.5, or 1 when several captures are classified
    /// together; --faithful: 0].
    #[arg(long, allow_negative_numbers = true)]
    pub context_secs: Option<f64>,
    /// How far, in seconds, the search's cuts may then move to frame resolution where that
    /// lowers the objective (0: they stay on the candidate cuts) [default: 0.5; --faithful: 0].
    #[arg(long, allow_negative_numbers = true)]
    pub refine_secs: Option<f64>,
    /// Weight of pelvis height differences, per squared leg length.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    pub height_weight: f64,
    /// Weight of the velocity term, in s² [default: 0; --faithful: 0.01].
    #[arg(long, allow_negative_numbers = true)]
    pub velocity_weight: Option<f64>,
    /// Weight of pelvis linear velocity inside the velocity term, per squared leg length.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    pub root_velocity_weight: f64,
    /// What the pose distance compares of each weighted joint but the pelvis: its local rotation
    /// or its bone's direction in the body's heading frame [default: rotations].
    #[arg(long, value_enum)]
    pub compare_joints: Option<JointCompare>,
    /// Override a joint's weight: NAME=WEIGHT (repeatable).
    #[arg(long = "joint-weight", value_parser = parse_joint_weight)]
    pub joint_weights: Vec<(String, f64)>,
    /// The hierarchical path: a search per chunk, then the chunks' classes merged. `auto` takes
    /// it for several captures, or for a capture of more analysis frames than three chunks hold.
    #[arg(long, value_enum, default_value_t = Hierarchical::Auto)]
    pub hierarchical: Hierarchical,
    /// The longest chunk on the hierarchical path, in seconds; a cut is moved to the quietest
    /// moment within a tenth of a chunk of where it falls.
    #[arg(long, allow_negative_numbers = true, default_value_t = 30.0)]
    pub chunk_secs: f64,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self::for_mode(Mode::Default)
    }
}

/// Settings that cannot run.
#[derive(Debug, Error, PartialEq)]
pub enum SettingsError {
    /// The K range is empty or starts at 0.
    #[error("K range {0}..{1} must satisfy 1 <= A <= B")]
    KRange(usize, usize),
    /// K is 0.
    #[error("K must be at least 1")]
    ZeroK,
    /// A number is out of its range.
    #[error("{name} = {value} must be {rule}")]
    OutOfRange {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        rule: &'static str,
    },
    /// A number is NaN, infinite or outside its bounds.
    #[error("{name} {} must be a number from {lo} to {hi}", short_number(*.value))]
    NumberOutOfRange {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The least value allowed.
        lo: f64,
        /// The greatest value allowed.
        hi: f64,
    },
    /// A count is outside its bounds.
    #[error("{name} {value} must be from {lo} to {hi}")]
    CountOutOfRange {
        /// The option.
        name: &'static str,
        /// Its value.
        value: usize,
        /// The least value allowed.
        lo: usize,
        /// The greatest value allowed.
        hi: usize,
    },
    /// The capture has too few analysis frames for the K asked: no cut spacing can help.
    #[error(
        "the capture is too short to classify: it has {frames} analysis frame(s) ({secs} s), \
         and K = {k} needs at least {need}"
    )]
    TooShort {
        /// The smallest K asked for.
        k: usize,
        /// The fewest analysis frames that K needs (one per class, and at least two).
        need: usize,
        /// The capture's analysis frames.
        frames: usize,
        /// Its length in seconds.
        secs: f64,
    },
    /// Even the smallest K of the range does not fit the capture.
    #[error(
        "the capture allows at most {} (one per {every_secs} s of candidate cuts), fewer than \
         the smallest K of the range {from}..{to}",
        crate::text::count(*.max_k, "segment")
    )]
    RangeTooLarge {
        /// Most segments the cuts allow.
        max_k: usize,
        /// Cut spacing.
        every_secs: f64,
        /// Range start.
        from: usize,
        /// Range end.
        to: usize,
    },
}

impl RunSettings {
    /// The defaults of a mode: every "mode's choice" left to the mode.
    pub fn for_mode(mode: Mode) -> Self {
        Self {
            mode,
            k: None,
            k_range: None,
            runs_per_k: 1,
            omega: 0.25,
            cut_every_secs: None,
            population: 100,
            generations: 500,
            elites: 10,
            patience: 100,
            seed: 1,
            analysis_fps: 30.0,
            engine: Engine::Fast,
            baseline: Baseline::None,
            kmedoids: None,
            segment_distance: None,
            mirror: None,
            objective: None,
            min_medoid_secs: 1.0,
            k_select: None,
            merge_short_tail: None,
            context_secs: None,
            refine_secs: None,
            height_weight: 1.0,
            velocity_weight: None,
            root_velocity_weight: 1.0,
            joint_weights: Vec::new(),
            compare_joints: None,
            hierarchical: Hierarchical::Auto,
            chunk_secs: 30.0,
        }
    }

    /// These settings with every "mode's choice" filled in from the mode: what a result echoes.
    pub fn resolved(&self) -> Self {
        let faithful = self.mode == Mode::Faithful;
        Self {
            k_range: Some(self.k_range()),
            cut_every_secs: Some(self.cut_every_secs()),
            kmedoids: Some(self.kmedoids.unwrap_or(if faithful {
                KMedoidsMethod::Paper
            } else {
                KMedoidsMethod::FasterPam
            })),
            segment_distance: Some(self.segment_distance.unwrap_or(if faithful {
                SegmentMetric::Utw
            } else {
                SegmentMetric::Chamfer
            })),
            mirror: Some(self.mirror.unwrap_or(!faithful)),
            objective: Some(self.objective.unwrap_or(if faithful {
                Objective::Paper
            } else {
                Objective::FlooredCompression
            })),
            k_select: Some(self.k_select()),
            merge_short_tail: Some(self.merge_short_tail.unwrap_or(false)),
            context_secs: Some(self.context_secs()),
            refine_secs: Some(self.refine_secs()),
            compare_joints: Some(self.compare_joints()),
            velocity_weight: Some(self.velocity_weight.unwrap_or(if faithful {
                0.01
            } else {
                0.0
            })),
            ..self.clone()
        }
    }

    /// What the pose distance compares of each weighted joint.
    pub fn compare_joints(&self) -> JointCompare {
        self.compare_joints.unwrap_or(JointCompare::Rotations)
    }

    /// The K range swept when `k` is `None`, both ends included.
    pub fn k_range(&self) -> (usize, usize) {
        self.k_range.unwrap_or(match self.mode {
            Mode::Default => (2, 20),
            Mode::Faithful => (5, 20),
        })
    }

    /// Seconds between candidate cuts.
    pub fn cut_every_secs(&self) -> f64 {
        self.cut_every_secs.unwrap_or(match self.mode {
            Mode::Default => 0.5,
            Mode::Faithful => 1.0,
        })
    }

    /// These settings for a run given `captures` captures: with several, in the default mode, a
    /// pose context left to the mode is [`LIBRARY_CONTEXT_SECS`] (`docs/quality.md`, "Several
    /// performers"). One capture, a context set by hand and the faithful mode are left as they
    /// are. [`crate::run::classify`], [`crate::run::classify_chunks`] and [`crate::run::merge`]
    /// apply it to the settings they are given, and the result echoes what they ran.
    pub fn for_captures(&self, captures: usize) -> Self {
        let mut s = self.clone();
        if captures > 1 && s.mode == Mode::Default && s.context_secs.is_none() {
            s.context_secs = Some(LIBRARY_CONTEXT_SECS);
        }
        s
    }

    /// Half-width of the pose context, in seconds (for one capture: see
    /// [`RunSettings::for_captures`]).
    pub fn context_secs(&self) -> f64 {
        self.context_secs.unwrap_or(match self.mode {
            Mode::Default => 0.5,
            Mode::Faithful => 0.0,
        })
    }

    /// How far the search's cuts may move to frame resolution, in seconds.
    pub fn refine_secs(&self) -> f64 {
        self.refine_secs.unwrap_or(match self.mode {
            Mode::Default => 0.5,
            Mode::Faithful => 0.0,
        })
    }

    /// Checks what can be checked without a capture: every number against its bounds (see
    /// [`BOUNDS`](RunSettings::BOUNDS)), NaN and infinity refused everywhere. The seed is free.
    pub fn check(&self) -> Result<(), SettingsError> {
        if self.k == Some(0) {
            return Err(SettingsError::ZeroK);
        }
        let (a, b) = self.k_range();
        if self.k.is_none() && (a == 0 || b < a) {
            return Err(SettingsError::KRange(a, b));
        }
        let counts = [
            ("--k", self.k.unwrap_or(1)),
            ("--k-range end", if self.k.is_none() { b } else { 1 }),
            ("--runs-per-k", self.runs_per_k),
            ("--population", self.population),
            ("--generations", self.generations),
            ("--elites", self.elites),
            ("--patience", self.patience),
        ];
        for (name, value) in counts {
            let (lo, hi) = Self::count_bounds(name);
            if !(lo..=hi).contains(&value) {
                return Err(SettingsError::CountOutOfRange {
                    name,
                    value,
                    lo,
                    hi,
                });
            }
        }
        if self.elites >= self.population {
            return Err(SettingsError::CountOutOfRange {
                name: "--elites",
                value: self.elites,
                lo: 0,
                hi: self.population - 1,
            });
        }
        let mut numbers = vec![
            ("--cut-every-secs", self.cut_every_secs()),
            ("--analysis-fps", self.analysis_fps),
            ("--min-medoid-secs", self.min_medoid_secs),
            ("--height-weight", self.height_weight),
            ("--velocity-weight", self.velocity_weight.unwrap_or(0.0)),
            ("--root-velocity-weight", self.root_velocity_weight),
            ("--chunk-secs", self.chunk_secs),
            ("--context-secs", self.context_secs()),
            ("--refine-secs", self.refine_secs()),
        ];
        numbers.extend(
            self.joint_weights
                .iter()
                .map(|(_, w)| ("--joint-weight", *w)),
        );
        for (name, value) in numbers {
            check_number(name, value, Self::number_bounds(name))?;
        }
        if !(self.omega > 0.0 && self.omega <= 1.0) {
            return Err(SettingsError::OutOfRange {
                name: "--omega",
                value: self.omega,
                rule: "in (0, 1]",
            });
        }
        Ok(())
    }

    /// The bounds of every number of the settings but the seed (free) and `w` (in (0, 1]): name,
    /// least and greatest value, both included. They are far outside any useful value and exist
    /// so that no setting can make a run loop for days, overflow a sum or allocate without limit:
    /// - the cut spacing from 1 ms (closer than any analysis frame) to an hour;
    /// - the analysis rate from 0.1 to 10,000 frames a second (the capture's own rate caps it);
    /// - the medoid floor from 0 to an hour;
    /// - every weight from 0 to 1e6 (the defaults are 0 to 1; a squared distance of a real
    ///   capture times 1e6 stays far inside `f64`).
    /// - a chunk from 5 s (a few cuts) to an hour.
    pub const BOUNDS: [(&'static str, f64, f64); 10] = [
        ("--cut-every-secs", 1e-3, 3600.0),
        ("--analysis-fps", 0.1, 10_000.0),
        ("--min-medoid-secs", 0.0, 3600.0),
        ("--height-weight", 0.0, 1e6),
        ("--velocity-weight", 0.0, 1e6),
        ("--root-velocity-weight", 0.0, 1e6),
        ("--joint-weight", 0.0, 1e6),
        ("--chunk-secs", 5.0, 3600.0),
        ("--context-secs", 0.0, 60.0),
        ("--refine-secs", 0.0, 60.0),
    ];

    /// The bounds of every count: K and the K range at most 1,000 classes; at most 1,000 runs per
    /// K; a population of 2 to 100,000; 1 to 1,000,000 generations; elites and patience up to
    /// those (elites must also be fewer than the population, which the GA checks; patience 0 means
    /// never stop early).
    pub const COUNT_BOUNDS: [(&'static str, usize, usize); 7] = [
        ("--k", 1, 1000),
        ("--k-range end", 1, 1000),
        ("--runs-per-k", 1, 1000),
        ("--population", 2, 100_000),
        ("--generations", 1, 1_000_000),
        ("--elites", 0, 100_000),
        ("--patience", 0, 1_000_000),
    ];

    /// The bounds of the number `name` in [`BOUNDS`](RunSettings::BOUNDS) (unbounded for a name
    /// it does not list).
    pub fn number_bounds(name: &str) -> (f64, f64) {
        Self::BOUNDS
            .iter()
            .find(|(n, _, _)| *n == name)
            .map_or((f64::NEG_INFINITY, f64::INFINITY), |&(_, lo, hi)| (lo, hi))
    }

    /// The bounds of the count `name` in [`COUNT_BOUNDS`](RunSettings::COUNT_BOUNDS) (0 to
    /// `usize::MAX` for a name it does not list).
    pub fn count_bounds(name: &str) -> (usize, usize) {
        Self::COUNT_BOUNDS
            .iter()
            .find(|(n, _, _)| *n == name)
            .map_or((0, usize::MAX), |&(_, lo, hi)| (lo, hi))
    }

    /// How the motion is prepared: the segment distance, mirroring, cuts and feature weights.
    pub fn analysis_params(&self) -> AnalysisParams {
        let r = self.resolved();
        let mut p = AnalysisParams {
            analysis_fps: r.analysis_fps,
            cut_every_secs: r.cut_every_secs(),
            engine: r.engine,
            segment_metric: r.segment_distance.unwrap_or_default(),
            mirror: r.mirror.unwrap_or_default(),
            merge_short_tail: r.merge_short_tail.unwrap_or_default(),
            context_secs: r.context_secs(),
            ..Default::default()
        };
        p.features.height_weight = r.height_weight;
        p.features.velocity_weight = r.velocity_weight.unwrap_or_default();
        p.features.root_velocity_weight = r.root_velocity_weight;
        p.features.joint_weights = r.joint_weights.iter().cloned().collect();
        p.features.compare = r.compare_joints();
        p
    }

    /// Every fitness parameter but K (set to 1 here).
    pub fn fitness_template(&self) -> FitnessParams {
        let r = self.resolved();
        FitnessParams {
            k: 1,
            omega: r.omega,
            kmedoids: r.kmedoids.unwrap_or_default(),
            objective: r.objective.unwrap_or_default(),
            min_medoid_secs: r.min_medoid_secs,
        }
    }

    /// The GA parameters.
    pub fn ga_params(&self) -> GaParams {
        GaParams {
            population: self.population,
            generations: self.generations,
            elites: self.elites,
            patience: (self.patience > 0).then_some(self.patience),
        }
    }

    /// The most analysis frames a capture may have for `--hierarchical auto` to search it
    /// directly: three chunks' worth (2,700 frames by default: 90 s at 30 fps, a 28 MiB table).
    /// This is a cost rule: the direct search's time grows faster than the square of the length
    /// (its table and its sweep), the hierarchical one's about linearly; past three chunks the
    /// hierarchical path is several times faster (`benches/scale.sh`).
    pub fn direct_limit_frames(&self) -> usize {
        (3.0 * self.chunk_secs * self.analysis_fps).ceil() as usize
    }

    /// The most candidate cuts a capture may have for `--hierarchical auto` to search it
    /// directly: those of three chunks at the analysis frame rate and this run's cut spacing (179
    /// by default). The search's genome has one bit per cut, so this bounds the GA's cost where
    /// the frames do not: a capture recorded at a low frame rate has few frames for its length.
    pub fn direct_limit_cuts(&self) -> usize {
        super::library::candidate_cuts(
            self.direct_limit_frames(),
            1.0 / self.analysis_fps,
            self.cut_every_secs(),
        )
    }

    /// How a sweep chooses K.
    pub fn k_select(&self) -> KSelection {
        self.k_select.unwrap_or(match self.mode {
            Mode::Faithful => KSelection::Fitness,
            Mode::Default => KSelection::LogKnee,
        })
    }

    /// Checks that a capture of `frames` analysis frames of `frame_time_secs` each can hold the
    /// smallest K asked for at all: with fewer frames than classes, no cut spacing can help, so
    /// the error says the capture is too short rather than suggesting closer cuts.
    pub fn check_length(&self, frames: usize, frame_time_secs: f64) -> Result<(), SettingsError> {
        let k = self.k.unwrap_or(self.k_range().0);
        if frames < k.max(2) {
            return Err(SettingsError::TooShort {
                k,
                need: k.max(2),
                frames,
                secs: frames as f64 * frame_time_secs,
            });
        }
        Ok(())
    }

    /// The K to run for a capture that allows at most `max_k` segments, and a warning when the
    /// range had to be clipped to it. A K the user fixed is never clipped (the GA reports it).
    pub fn ks(&self, max_k: usize) -> Result<(Vec<usize>, Option<String>), SettingsError> {
        self.check()?;
        clip_ks(self.k, self.k_range(), max_k, self.cut_every_secs())
    }

    /// The sweep plan for a capture that allows at most `max_k` segments, with the warning of
    /// [`RunSettings::ks`].
    pub fn plan(&self, max_k: usize) -> Result<(SweepPlan, Option<String>), SettingsError> {
        let (ks, warning) = self.ks(max_k)?;
        Ok((
            SweepPlan {
                ks,
                runs_per_k: self.runs_per_k.max(1),
                seed: self.seed,
                select: self.k_select(),
                refine_secs: if self.baseline == Baseline::Uniform {
                    0.0
                } else {
                    self.refine_secs()
                },
            },
            warning,
        ))
    }
}

/// The K to run: `[k]` when fixed, else the range clipped to `max_k` with a warning saying so.
pub fn clip_ks(
    k: Option<usize>,
    (from, to): (usize, usize),
    max_k: usize,
    every_secs: f64,
) -> Result<(Vec<usize>, Option<String>), SettingsError> {
    if let Some(k) = k {
        return Ok((vec![k], None));
    }
    if from > max_k {
        return Err(SettingsError::RangeTooLarge {
            max_k,
            every_secs,
            from,
            to,
        });
    }
    if to > max_k {
        let warning = format!(
            "the capture allows at most {}, so K is swept over {from}..{max_k}",
            crate::text::count(max_k, "segment")
        );
        return Ok(((from..=max_k).collect(), Some(warning)));
    }
    Ok(((from..=to).collect(), None))
}

/// `v` for a message: plain decimals for ordinary magnitudes, exponent form for tiny and huge
/// ones (`1e-300`, not three hundred zeros).
fn short_number(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// Checks that `value` is a finite number within `(lo, hi)`, both included.
fn check_number(name: &'static str, value: f64, (lo, hi): (f64, f64)) -> Result<(), SettingsError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(SettingsError::NumberOutOfRange {
            name,
            value,
            lo,
            hi,
        })
    }
}

/// Parses `A..B` (or `A..=B`), both ends included, `1 <= A <= B`.
pub fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("{s:?}: expected A..B, e.g. 5..20"))?;
    let a: usize = a.trim().parse().map_err(|e| format!("{a:?}: {e}"))?;
    let b: usize = b
        .trim()
        .trim_start_matches('=')
        .parse()
        .map_err(|e| format!("{b:?}: {e}"))?;
    if a == 0 || b < a {
        return Err(format!("{s:?}: need 1 <= A <= B"));
    }
    Ok((a, b))
}

/// Parses `NAME=WEIGHT`; the name may itself contain `=` (the last one splits).
pub fn parse_joint_weight(s: &str) -> Result<(String, f64), String> {
    let (name, w) = s
        .rsplit_once('=')
        .ok_or_else(|| format!("{s:?}: expected NAME=WEIGHT"))?;
    let w: f64 = w.parse().map_err(|e| format!("{w:?}: {e}"))?;
    let (lo, hi) = RunSettings::number_bounds("--joint-weight");
    if !(w.is_finite() && (lo..=hi).contains(&w)) {
        return Err(format!(
            "{s:?}: the weight must be a number from {lo} to {hi}"
        ));
    }
    Ok((name.to_string(), w))
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    /// The settings as the command line parses them from `args`.
    fn parsed(args: &[&str]) -> RunSettings {
        #[derive(Parser)]
        struct Wrapper {
            #[command(flatten)]
            settings: RunSettings,
        }
        let argv = std::iter::once("repertoire").chain(args.iter().copied());
        Wrapper::parse_from(argv).settings
    }

    #[test]
    fn modes_have_the_documented_defaults() {
        let d = RunSettings::for_mode(Mode::Default);
        let f = RunSettings::for_mode(Mode::Faithful);
        assert_eq!((d.k_range(), d.cut_every_secs()), ((2, 20), 0.5));
        assert_eq!((f.k_range(), f.cut_every_secs()), ((5, 20), 1.0));
        assert_eq!(d.analysis_params().segment_metric, SegmentMetric::Chamfer);
        assert!(d.analysis_params().mirror);
        assert_eq!(d.analysis_params().features.velocity_weight, 0.0);
        assert!(!d.analysis_params().merge_short_tail);
        assert_eq!(f.analysis_params().segment_metric, SegmentMetric::Utw);
        assert!(!f.analysis_params().mirror);
        assert_eq!(f.analysis_params().features.velocity_weight, 0.01);
        assert_eq!(f.fitness_template().kmedoids, KMedoidsMethod::Paper);
        assert_eq!(d.fitness_template().kmedoids, KMedoidsMethod::FasterPam);
        assert_eq!(
            d.fitness_template().objective,
            Objective::FlooredCompression
        );
        assert_eq!(d.k_select(), KSelection::LogKnee);
        assert_eq!(f.k_select(), KSelection::Fitness);
        for s in [&d, &f] {
            assert_eq!(
                s.analysis_params().features.compare,
                JointCompare::Rotations
            );
            assert_eq!(s.resolved().compare_joints, Some(JointCompare::Rotations));
        }
    }

    #[test]
    fn several_captures_widen_only_a_default_context_left_to_the_mode() {
        let d = RunSettings::for_mode(Mode::Default);
        assert_eq!(d.for_captures(1), d);
        assert_eq!(d.for_captures(1).context_secs(), 0.5);
        assert_eq!(d.for_captures(2).context_secs(), LIBRARY_CONTEXT_SECS);
        assert_eq!(d.for_captures(2).resolved().context_secs, Some(1.0));
        // Only the context changes, and applying it twice changes nothing more.
        let two = d.for_captures(2);
        assert_eq!(
            RunSettings {
                context_secs: None,
                ..two.clone()
            },
            d
        );
        assert_eq!(two.for_captures(2), two);
        // A context set by hand stands, and the faithful mode keeps its single poses.
        let set = parsed(&["--context-secs", "0.25"]);
        assert_eq!(set.for_captures(3).context_secs(), 0.25);
        let f = RunSettings::for_mode(Mode::Faithful);
        assert_eq!(f.for_captures(3).context_secs(), 0.0);
    }

    #[test]
    fn the_command_line_defaults_are_the_library_defaults() {
        assert_eq!(parsed(&[]), RunSettings::for_mode(Mode::Default));
        assert_eq!(
            parsed(&["--faithful"]),
            RunSettings::for_mode(Mode::Faithful)
        );
        let s = parsed(&[
            "--k-range",
            "3..=9",
            "--objective",
            "floored",
            "--kmedoids",
            "faster-pam",
            "--mirror",
            "false",
            "--joint-weight",
            "Hips=2",
            "--compare-joints",
            "directions",
        ]);
        assert_eq!(s.k_range(), (3, 9));
        assert_eq!(
            s.analysis_params().features.compare,
            JointCompare::Directions
        );
        assert_eq!(s.objective, Some(Objective::FlooredCompression));
        assert_eq!(s.kmedoids, Some(KMedoidsMethod::FasterPam));
        assert_eq!(s.mirror, Some(false));
        assert_eq!(s.joint_weights, vec![("Hips".to_string(), 2.0)]);
    }

    #[test]
    fn what_the_user_sets_wins_over_the_mode() {
        let s = RunSettings {
            segment_distance: Some(SegmentMetric::Utw),
            mirror: Some(false),
            velocity_weight: Some(0.5),
            ..RunSettings::default()
        };
        let p = s.analysis_params();
        assert_eq!(p.segment_metric, SegmentMetric::Utw);
        assert!(!p.mirror);
        assert_eq!(p.features.velocity_weight, 0.5);
        // Resolving twice changes nothing, and a resolved copy prepares the same way.
        assert_eq!(s.resolved().resolved(), s.resolved());
        assert_eq!(s.resolved().analysis_params(), p);
    }

    #[test]
    fn ranges_are_clipped_to_the_capture_but_a_fixed_k_is_not() {
        assert_eq!(
            clip_ks(None, (2, 5), 10, 0.5).unwrap(),
            (vec![2, 3, 4, 5], None)
        );
        let (ks, warning) = clip_ks(None, (2, 20), 4, 0.5).unwrap();
        assert_eq!(ks, vec![2, 3, 4]);
        assert!(warning.unwrap().contains("2..4"));
        assert_eq!(clip_ks(Some(30), (2, 20), 4, 0.5).unwrap().0, vec![30]);
        assert!(matches!(
            clip_ks(None, (5, 20), 4, 1.0),
            Err(SettingsError::RangeTooLarge { max_k: 4, .. })
        ));
    }

    #[test]
    fn bad_settings_are_named() {
        let mut s = RunSettings {
            omega: 0.0,
            ..Default::default()
        };
        assert!(s.check().unwrap_err().to_string().contains("--omega = 0"));
        s.omega = 0.25;
        s.k_range = Some((6, 3));
        assert_eq!(s.check(), Err(SettingsError::KRange(6, 3)));
        s.k = Some(4);
        assert_eq!(s.check(), Ok(()));
        assert!(parse_range("0..3").is_err());
        assert!(parse_range("5").is_err());
        assert_eq!(parse_joint_weight("a=b=1.5"), Ok(("a=b".to_string(), 1.5)));
    }

    #[test]
    fn every_number_is_bounded_and_nan_is_refused() {
        type Edit = fn(&mut RunSettings);
        let with = |edit: Edit| {
            let mut s = RunSettings::default();
            edit(&mut s);
            s
        };
        assert_eq!(RunSettings::default().check(), Ok(()));
        let hostile: [(&str, Edit); 21] = [
            ("--cut-every-secs", |s| s.cut_every_secs = Some(1e-9)),
            ("--cut-every-secs", |s| s.cut_every_secs = Some(f64::NAN)),
            ("--analysis-fps", |s| s.analysis_fps = 1e-300),
            ("--analysis-fps", |s| s.analysis_fps = f64::INFINITY),
            ("--min-medoid-secs", |s| s.min_medoid_secs = 1e308),
            ("--min-medoid-secs", |s| s.min_medoid_secs = f64::NAN),
            ("--min-medoid-secs", |s| s.min_medoid_secs = -1.0),
            ("--height-weight", |s| s.height_weight = -0.5),
            ("--velocity-weight", |s| s.velocity_weight = Some(1e7)),
            ("--root-velocity-weight", |s| {
                s.root_velocity_weight = f64::NAN
            }),
            ("--joint-weight", |s| {
                s.joint_weights = vec![("Hips".into(), 1e308)]
            }),
            ("--runs-per-k", |s| s.runs_per_k = usize::MAX),
            ("--runs-per-k", |s| s.runs_per_k = 0),
            ("--population", |s| s.population = usize::MAX),
            ("--generations", |s| s.generations = 0),
            ("--generations", |s| s.generations = usize::MAX),
            ("--elites", |s| s.elites = usize::MAX),
            ("--elites", |s| s.elites = s.population),
            ("--patience", |s| s.patience = usize::MAX),
            ("--k", |s| s.k = Some(usize::MAX)),
            ("--k-range end", |s| s.k_range = Some((2, usize::MAX))),
        ];
        for (name, edit) in hostile {
            let e = with(edit).check().unwrap_err();
            assert!(e.to_string().starts_with(name), "{name}: {e}");
        }
        // The seed is free, and each bound is itself accepted.
        assert_eq!(with(|s| s.seed = u64::MAX).check(), Ok(()));
        let at_bounds = with(|s| {
            s.cut_every_secs = Some(1e-3);
            s.analysis_fps = 10_000.0;
            s.min_medoid_secs = 0.0;
            s.runs_per_k = 1000;
            s.joint_weights = vec![("Hips".into(), 1e6)];
        });
        assert_eq!(at_bounds.check(), Ok(()));
        let e = with(|s| s.analysis_fps = 1e-300).check().unwrap_err();
        assert_eq!(
            e.to_string(),
            "--analysis-fps 1e-300 must be a number from 0.1 to 10000"
        );
        assert!(parse_joint_weight("Hips=1e308").is_err());
        assert!(parse_joint_weight("Hips=nan").is_err());
        assert!(parse_joint_weight("Hips=-1").is_err());
    }

    #[test]
    fn a_capture_shorter_than_k_is_too_short_not_a_matter_of_cuts() {
        let s = RunSettings::default();
        let e = s.check_length(1, 1.0 / 30.0).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("too short to classify"), "{text}");
        assert!(text.contains("1 analysis frame(s)"), "{text}");
        assert!(!text.contains("closer cuts"), "{text}");
        assert_eq!(s.check_length(2, 1.0 / 30.0), Ok(()));
        let k6 = RunSettings { k: Some(6), ..s };
        assert!(k6.check_length(5, 0.1).is_err());
        assert_eq!(k6.check_length(6, 0.1), Ok(()));
    }
}
