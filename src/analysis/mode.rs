//! The two modes and the settings of a whole run, shared by the command line and the app.
//!
//! [`Mode::Faithful`] is the paper's algorithm exactly (sections 3-6: Eq. 1, its K-medoids, Eq. 5,
//! K by the highest fitness over 5..20, cuts every second, a velocity term). [`Mode::Default`]
//! departs from it where that was measured to pay (see `docs/quality.md`): the set distance with
//! mirroring, FasterPAM, compression floored at 1 s per medoid, cuts every 0.5 s, no velocity
//! term, K at the knee of `ln E'` over 2..20.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::AnalysisParams;
use super::fitness::{FitnessParams, Objective, SegmentMetric};
use super::ga::GaParams;
use super::kmedoids::KMedoidsMethod;
use super::sweep::{KSelection, SweepPlan};

/// Which algorithm runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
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

/// Everything a user sets for one run: the knobs of the app's parameters panel, and the command
/// line's common options. [`RunSettings::for_mode`] gives each mode's defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RunSettings {
    /// The algorithm. Default [`Mode::Default`].
    pub mode: Mode,
    /// A fixed number of classes; `None` sweeps `k_range` and chooses K. Default `None`.
    pub k: Option<usize>,
    /// The K swept when `k` is `None`, both ends included. Default 2..20 (faithful 5..20).
    pub k_range: (usize, usize),
    /// Seeded GA runs per K; the best is kept. Default 1.
    pub runs_per_k: usize,
    /// The weight `w` of compression against reconstruction error (Eq. 5), in (0, 1].
    /// Default 0.25.
    pub omega: f64,
    /// Seconds between candidate cuts. Default 0.5 (faithful 1.0).
    pub cut_every_secs: f64,
    /// GA population `P`. Default 100.
    pub population: usize,
    /// GA generations `G`. Default 500.
    pub generations: usize,
    /// Elites copied unchanged each generation. Default 10.
    pub elites: usize,
    /// Generations without improvement before a run stops early; 0 never stops early.
    /// Default 100.
    pub patience: usize,
    /// The seed of every random choice. Default 1.
    pub seed: u64,
    /// The analysis rate in frames per second (at most the capture's own). Default 30.
    pub analysis_fps: f64,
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
    /// Even the smallest K of the range does not fit the capture.
    #[error(
        "the capture allows at most {max_k} segments (one per {every_secs} s of candidate cuts), \
         fewer than the smallest K of the range {from}..{to}"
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
    /// The defaults of a mode.
    pub fn for_mode(mode: Mode) -> Self {
        let faithful = mode == Mode::Faithful;
        Self {
            mode,
            k: None,
            k_range: if faithful { (5, 20) } else { (2, 20) },
            runs_per_k: 1,
            omega: 0.25,
            cut_every_secs: if faithful { 1.0 } else { 0.5 },
            population: 100,
            generations: 500,
            elites: 10,
            patience: 100,
            seed: 1,
            analysis_fps: 30.0,
        }
    }

    /// Checks what can be checked without a capture.
    pub fn check(&self) -> Result<(), SettingsError> {
        if self.k == Some(0) {
            return Err(SettingsError::ZeroK);
        }
        let (a, b) = self.k_range;
        if self.k.is_none() && (a == 0 || b < a) {
            return Err(SettingsError::KRange(a, b));
        }
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(SettingsError::OutOfRange {
                    name,
                    value,
                    rule: "a positive number",
                })
            }
        };
        positive("cut spacing (s)", self.cut_every_secs)?;
        positive("analysis rate (fps)", self.analysis_fps)?;
        if !(self.omega > 0.0 && self.omega <= 1.0) {
            return Err(SettingsError::OutOfRange {
                name: "w",
                value: self.omega,
                rule: "in (0, 1]",
            });
        }
        Ok(())
    }

    /// How the motion is prepared: the mode's segment distance, mirroring and velocity weight.
    pub fn analysis_params(&self) -> AnalysisParams {
        let faithful = self.mode == Mode::Faithful;
        let mut p = AnalysisParams {
            analysis_fps: self.analysis_fps,
            cut_every_secs: self.cut_every_secs,
            segment_metric: if faithful {
                SegmentMetric::Utw
            } else {
                SegmentMetric::Chamfer
            },
            mirror: !faithful,
            merge_short_tail: false,
            ..Default::default()
        };
        p.features.velocity_weight = if faithful { 0.01 } else { 0.0 };
        p
    }

    /// Every fitness parameter but K (set to 1 here).
    pub fn fitness_template(&self) -> FitnessParams {
        let faithful = self.mode == Mode::Faithful;
        FitnessParams {
            k: 1,
            omega: self.omega,
            kmedoids: if faithful {
                KMedoidsMethod::Paper
            } else {
                KMedoidsMethod::FasterPam
            },
            objective: if faithful {
                Objective::Paper
            } else {
                Objective::FlooredCompression
            },
            min_medoid_secs: 1.0,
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

    /// How a sweep chooses K.
    pub fn k_select(&self) -> KSelection {
        match self.mode {
            Mode::Faithful => KSelection::Fitness,
            Mode::Default => KSelection::LogKnee,
        }
    }

    /// The sweep plan for a capture that allows at most `max_k` segments, and a warning when the
    /// range had to be clipped to it. A K the user fixed is never clipped (the GA reports it).
    pub fn plan(&self, max_k: usize) -> Result<(SweepPlan, Option<String>), SettingsError> {
        self.check()?;
        let (ks, warning) = clip_ks(self.k, self.k_range, max_k, self.cut_every_secs)?;
        Ok((
            SweepPlan {
                ks,
                runs_per_k: self.runs_per_k.max(1),
                seed: self.seed,
                select: self.k_select(),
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
            "the capture allows at most {max_k} segments, so K is swept over {from}..{max_k}"
        );
        return Ok(((from..=max_k).collect(), Some(warning)));
    }
    Ok(((from..=to).collect(), None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_have_the_documented_defaults() {
        let d = RunSettings::for_mode(Mode::Default);
        let f = RunSettings::for_mode(Mode::Faithful);
        assert_eq!((d.k_range, d.cut_every_secs), ((2, 20), 0.5));
        assert_eq!((f.k_range, f.cut_every_secs), ((5, 20), 1.0));
        assert_eq!(d.analysis_params().segment_metric, SegmentMetric::Chamfer);
        assert_eq!(f.analysis_params().segment_metric, SegmentMetric::Utw);
        assert_eq!(f.analysis_params().features.velocity_weight, 0.01);
        assert_eq!(f.fitness_template().kmedoids, KMedoidsMethod::Paper);
        assert_eq!(d.k_select(), KSelection::LogKnee);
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
        assert!(s.check().unwrap_err().to_string().contains("w = 0"));
        s.omega = 0.25;
        s.k_range = (6, 3);
        assert_eq!(s.check(), Err(SettingsError::KRange(6, 3)));
        s.k = Some(4);
        assert_eq!(s.check(), Ok(()));
    }
}
