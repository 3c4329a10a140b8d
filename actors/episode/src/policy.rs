//! The fitted policy model: a versioned JSON file that maps the HAF state
//! (52 numbers, 60 with the gains) to a direction (standardise, one linear
//! projection that is PCA then LDA, then one linear score per direction;
//! version 2 may blend in a [`Forest`]'s scores). Fitting it is the
//! experiments' job (`vantage train`); the policy actor and the in-process
//! loop only load it and predict.

use crate::forest::Forest;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use vantage_perception::HafConfig;
use vantage_scene::files::WholeFile;
use vantage_schemas::{Direction, STATE_LEN};

/// The policy file's format name.
pub const POLICY_FORMAT: &str = "vantage.policy";
/// The newest policy file version this build reads and writes: version 2
/// may hold a [`Forest`]. A linear policy is still written as version 1
/// (`LINEAR_VERSION`), so that readers older than the forest keep reading it
/// and refuse only what they cannot score.
pub const POLICY_VERSION: u32 = 2;
/// The version of a policy without a forest.
pub const LINEAR_VERSION: u32 = 1;
/// The number of classes: the eight directions.
pub const CLASSES: usize = 8;

/// A setting as written: the encoder's numbers are f32, shown as such
/// (0.04, not 0.03999999910593033).
fn shown(v: &serde_json::Value) -> String {
    match v.as_f64() {
        Some(x) if v.is_f64() => format!("{}", x as f32),
        _ => v.to_string(),
    }
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The shipped policy (policies/default.json), built into the binary so it
/// works from any directory; docs/results.md says how it was made.
pub const SHIPPED: &str = include_str!("../../../policies/default.json");

/// A policy file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// The file could not be read.
    #[error("policy file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why it could not be read.
        source: std::io::Error,
    },
    /// The file is not valid JSON for a policy.
    #[error("policy file {origin}:{line}:{column}: {message}")]
    Parse {
        /// The file (or "the shipped policy").
        origin: String,
        /// Where in the file.
        line: usize,
        /// Where in the line.
        column: usize,
        /// What serde reported.
        message: String,
    },
    /// A field has the wrong shape or a number that cannot be used.
    #[error("policy file {origin}: field `{field}`: {problem}")]
    Field {
        /// The file (or "the shipped policy").
        origin: String,
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// The policy was trained on states of an encoder with other settings.
    #[error("policy file {origin}: trained on HAF states with {differ}; the encoder here uses other values, so its states would mean something else")]
    Encoder {
        /// The file (or "the shipped policy").
        origin: String,
        /// The settings that differ, as `field = policy's value (encoder's value)`.
        differ: String,
    },
    /// The policy could not be written.
    #[error("writing {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why it could not be written.
        source: std::io::Error,
    },
}

/// What the fit reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingReport {
    /// Samples fitted on.
    pub samples: usize,
    /// Samples per label, N..NW.
    pub label_counts: Vec<usize>,
    /// Principal components kept.
    pub pca_components: usize,
    /// Share of the variance they explain.
    pub pca_explained: f64,
    /// Discriminant dimensions.
    pub lda_dims: usize,
    /// Accuracy on the training samples.
    pub train_accuracy: f64,
    /// k-fold cross-validated accuracy (folds drawn with the seed).
    pub cv_accuracy: f64,
    /// Folds of the cross-validation.
    pub cv_folds: usize,
    /// The accuracy of always predicting the most common label, for scale.
    pub majority_accuracy: f64,
    /// The seed that drew the folds.
    pub seed: u64,
    /// Beyond the paper: "regress" when the scores are ridge regressions of
    /// each direction's cost (moves to a good grasp) instead of the
    /// classifier's logits; absent for the paper's classifier.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<String>,
    /// Beyond the paper: half of `samples` are the others' mirror images
    /// (`train --mirror`); absent when false, so older files read and
    /// write the same.
    #[serde(default, skip_serializing_if = "is_false")]
    pub mirrored: bool,
    /// Beyond the paper: with the cost regression, a direction's moves were
    /// counted up to this many (`train --cost-cap`), so that the fit ranks
    /// the early moves and not how long a failing walk took; absent when
    /// every move counted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost_cap: Option<usize>,
}

/// For serde: a false flag is left out of the file.
fn is_false(flag: &bool) -> bool {
    !*flag
}

/// The fitted policy: a small, versioned serde file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Policy {
    /// Always [`POLICY_FORMAT`].
    pub format: String,
    /// [`LINEAR_VERSION`], or [`POLICY_VERSION`] with a forest.
    pub version: u32,
    /// The encoder the states came from (the policy is only valid with it).
    pub haf: HafConfig,
    /// Numbers in a state (52).
    pub input_dims: usize,
    /// Standardisation: (x - mean) / scale.
    /// Per feature mean.
    pub mean: Vec<f64>,
    /// Per feature scale.
    pub scale: Vec<f64>,
    /// PCA then LDA as one input_dims x dims matrix, row-major.
    pub projection: Vec<f64>,
    /// Columns of the projection.
    pub dims: usize,
    /// CLASSES x (dims + 1), row-major, the last column the bias.
    pub weights: Vec<f64>,
    /// Beyond the paper, with the encoder's `gains`: each direction's score
    /// adds this times its own gain (the state's numbers after the
    /// paper's [`STATE_LEN`]). 0 (and absent from the file) without.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gain_weight: f64,
    /// Beyond the paper: regression trees on the whole state whose scores
    /// are blended with the linear ones (`train --regress --forest`); absent
    /// (or null) for a linear policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forest: Option<Forest>,
    /// How the fit went.
    pub report: TrainingReport,
}

impl Policy {
    /// Class scores of a state: the linear model's (the logistic
    /// regression's logits, or minus its predicted costs), or with a forest
    /// its minus mean costs, blended with the linear ones by its `linear_share`.
    pub fn scores(&self, state: &[f32]) -> [f64; CLASSES] {
        match &self.forest {
            Some(f) if f.linear_share == 0.0 => f.scores(state),
            Some(f) => f.blend(self.linear_scores(state), f.scores(state)),
            None => self.linear_scores(state),
        }
    }

    /// The linear model's scores (a forest file carries one too, unused).
    fn linear_scores(&self, state: &[f32]) -> [f64; CLASSES] {
        let d = self.input_dims;
        let xs: Vec<f64> = (0..d)
            .map(|j| (state.get(j).copied().unwrap_or(0.0) as f64 - self.mean[j]) / self.scale[j])
            .collect();
        let f: Vec<f64> = (0..self.dims)
            .map(|k| {
                (0..d)
                    .map(|j| xs[j] * self.projection[j * self.dims + k])
                    .sum()
            })
            .collect();
        let mut out = [0.0; CLASSES];
        for (c, o) in out.iter_mut().enumerate() {
            let row = &self.weights[c * (self.dims + 1)..(c + 1) * (self.dims + 1)];
            *o = row[self.dims] + f.iter().zip(row).map(|(a, b)| a * b).sum::<f64>();
            if self.gain_weight != 0.0 {
                let gain = state.get(STATE_LEN + c).copied().unwrap_or(0.0);
                *o += self.gain_weight * gain as f64;
            }
        }
        out
    }

    /// The direction with the highest score (ties to the lower index).
    pub fn predict(&self, state: &[f32]) -> Direction {
        let s = self.scores(state);
        let mut best = 0;
        for c in 1..CLASSES {
            if s[c] > s[best] {
                best = c;
            }
        }
        Direction::ALL[best]
    }

    /// Checks a loaded file's shapes and numbers; `origin` names it in errors.
    fn check(&self, origin: &str) -> Result<(), PolicyError> {
        let field = |field: &'static str, problem: String| PolicyError::Field {
            origin: origin.to_string(),
            field,
            problem,
        };
        if self.format != POLICY_FORMAT {
            let got = format!("`{}`, expected `{POLICY_FORMAT}`", self.format);
            return Err(field("format", got));
        }
        if !(LINEAR_VERSION..=POLICY_VERSION).contains(&self.version) {
            let got = format!(
                "{}, this build reads versions {LINEAR_VERSION} to {POLICY_VERSION}",
                self.version
            );
            return Err(field("version", got));
        }
        if self.version == LINEAR_VERSION && self.forest.is_some() {
            let got = format!("{LINEAR_VERSION} holds no forest; a forest needs {POLICY_VERSION}");
            return Err(field("version", got));
        }
        // The encoder settings it was fitted with are the ones eval and
        // gen-data encode its states with: the encoder's own ranges.
        if let Err(e) = self.haf.validate() {
            return Err(field("haf", e.to_string()));
        }
        let d = self.input_dims;
        let state = vantage_perception::state_len(&self.haf);
        if d != state {
            let with = if self.haf.gains { "with" } else { "without" };
            let got = format!("{d}, but a state {with} the encoder's gains has {state} numbers");
            return Err(field("input_dims", got));
        }
        if !self.gain_weight.is_finite() || (self.gain_weight != 0.0 && !self.haf.gains) {
            let got = format!(
                "{}: a finite weight, and 0 unless the encoder's `gains` is set",
                self.gain_weight
            );
            return Err(field("gain_weight", got));
        }
        if let Some(problem) = self.forest.as_ref().and_then(|f| f.problem(d)) {
            return Err(field("forest", problem));
        }
        let expect = [
            ("mean", self.mean.len(), d),
            ("scale", self.scale.len(), d),
            ("projection", self.projection.len(), d * self.dims),
            ("weights", self.weights.len(), CLASSES * (self.dims + 1)),
        ];
        for (name, got, want) in expect {
            if got != want {
                return Err(field(name, format!("{got} numbers, expected {want}")));
            }
        }
        for (name, v) in [
            ("mean", &self.mean),
            ("scale", &self.scale),
            ("projection", &self.projection),
            ("weights", &self.weights),
        ] {
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(field(name, format!("number {k} is not finite")));
            }
        }
        if let Some(k) = self.scale.iter().position(|&s| s <= 0.0) {
            return Err(field("scale", format!("number {k} is not positive")));
        }
        // Finite numbers can still overflow together: every score would be
        // infinite or NaN, and the policy would pick direction 0 for ever.
        // A state of zeros and one of ones stand for the encoder's range.
        for probe in [0.0f32, 1.0] {
            let state = vec![probe; d];
            let scores = self.linear_scores(&state);
            if let Some(c) = scores.iter().position(|x| !x.is_finite()) {
                let problem = format!(
                    "the score of class {c} for a state of all {probe} is not finite: the numbers are too large"
                );
                return Err(field("weights", problem));
            }
        }
        Ok(())
    }

    /// Checks that this policy's states come from an encoder configured as
    /// `haf`; `origin` names the policy in errors.
    pub fn check_encoder(&self, haf: &HafConfig, origin: &str) -> Result<(), PolicyError> {
        // Without gains on either side the gains' margin changes nothing.
        let mut mine = self.haf;
        if !mine.gains && !haf.gains {
            mine.gain_margin_m = haf.gain_margin_m;
        }
        if mine == *haf {
            return Ok(());
        }
        let (mine, theirs) = (serde_json::to_value(mine), serde_json::to_value(haf));
        let (Ok(serde_json::Value::Object(mine)), Ok(serde_json::Value::Object(theirs))) =
            (mine, theirs)
        else {
            let differ = format!("{:?} (encoder: {haf:?})", self.haf);
            return Err(PolicyError::Encoder {
                origin: origin.to_string(),
                differ,
            });
        };
        let differ: Vec<String> = mine
            .iter()
            .filter(|(k, v)| theirs.get(k.as_str()) != Some(*v))
            .map(|(k, v)| format!("{k} = {} ({})", shown(v), shown(&theirs[k.as_str()])))
            .collect();
        Err(PolicyError::Encoder {
            origin: origin.to_string(),
            differ: differ.join(", "),
        })
    }

    /// Parses and checks a policy from its JSON text; `origin` names it in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Policy, PolicyError> {
        let p: Policy = serde_json::from_str(text).map_err(|e| PolicyError::Parse {
            origin: origin.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        p.check(origin)?;
        Ok(p)
    }

    /// Loads and checks a policy file.
    pub fn load(path: &Path) -> Result<Policy, PolicyError> {
        Self::read(path).map(|(policy, _)| policy)
    }

    /// Loads and checks a policy file, with the text it was parsed from
    /// (to fingerprint the very bytes that were used).
    pub fn read(path: &Path) -> Result<(Policy, String), PolicyError> {
        // A device or a pipe (/dev/zero) would be read for ever.
        if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
            return Err(PolicyError::Read {
                path: path.to_path_buf(),
                source: std::io::Error::other("not a regular file"),
            });
        }
        let text = std::fs::read_to_string(path).map_err(|source| PolicyError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let policy = Self::from_json(&text, &path.display().to_string())?;
        Ok((policy, text))
    }

    /// The policy that ships with vantage (built into the binary).
    pub fn shipped() -> Result<Policy, PolicyError> {
        Self::from_json(SHIPPED, "(shipped) policies/default.json")
    }

    /// Writes the policy as pretty JSON, whole or not at all
    /// ([`WholeFile`]: a write cut short never leaves a torn policy in
    /// place of a whole one).
    pub fn save(&self, path: &Path) -> Result<(), PolicyError> {
        // What could not be loaded back is never written (a diverged fit).
        self.check(&path.display().to_string())?;
        let write = |source| PolicyError::Write {
            path: path.to_path_buf(),
            source,
        };
        let text =
            serde_json::to_string_pretty(self).map_err(|e| write(std::io::Error::other(e)))?;
        let out = WholeFile::new(path);
        match std::fs::write(out.path(), text + "\n") {
            Ok(()) => out.commit().map_err(write),
            Err(e) => {
                out.abandon();
                Err(write(e))
            }
        }
    }

    /// Whether a policy could be written to `path`, found out before a fit
    /// that takes a while rather than after it.
    pub fn check_writable(path: &Path) -> Result<(), PolicyError> {
        WholeFile::new(path)
            .check()
            .map_err(|source| PolicyError::Write {
                path: path.to_path_buf(),
                source,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_policy_of_another_encoder_or_with_non_finite_numbers_is_refused() {
        let p = Policy::shipped().unwrap();
        assert!(p.check_encoder(&p.haf, "x").is_ok());
        let other = HafConfig {
            unexplored_scale: 2.0,
            ..p.haf
        };
        let e = p.check_encoder(&other, "x").unwrap_err().to_string();
        assert!(e.contains("unexplored_scale = 1.5 (2)"), "{e}");
        // The gains' margin is shown as the f32 it is, and compared only
        // where a side has gains.
        let margin = HafConfig {
            gain_margin_m: 0.5,
            ..p.haf
        };
        let e = p.check_encoder(&margin, "x").unwrap_err().to_string();
        assert!(e.contains("gain_margin_m = 0.04 (0.5)"), "{e}");
        let paper = |m: f32| HafConfig {
            gains: false,
            gain_margin_m: m,
            ..p.haf
        };
        let mut old = p.clone();
        old.haf = paper(0.07);
        assert!(old.check_encoder(&paper(0.04), "x").is_ok());
        // A file's encoder settings are checked as the encoder's are.
        let mut wide = p.clone();
        wide.haf.gain_margin_m = -1.0;
        let e = wide.check("x").unwrap_err().to_string();
        assert!(
            e.contains("field `haf`") && e.contains("gain_margin_m"),
            "{e}"
        );
        let toggled = HafConfig {
            gains: !p.haf.gains,
            ..p.haf
        };
        let e = p.check_encoder(&toggled, "x").unwrap_err().to_string();
        assert!(
            e.contains(&format!("gains = {} ({})", p.haf.gains, !p.haf.gains)),
            "{e}"
        );
        // The state's length follows the encoder's gains, and a gain weight
        // needs gains.
        let mut wrong = p.clone();
        wrong.haf.gains = !p.haf.gains;
        let e = wrong.check("x").unwrap_err().to_string();
        assert!(e.contains("field `input_dims`"), "{e}");
        let mut weighted = p.clone();
        weighted.gain_weight = if p.haf.gains { f64::INFINITY } else { 0.5 };
        let e = weighted.check("x").unwrap_err().to_string();
        assert!(e.contains("field `gain_weight`"), "{e}");
        // A diverged fit is never written.
        let mut bad = p.clone();
        bad.weights[3] = f64::NAN;
        let path = std::env::temp_dir().join(format!("vantage-nan-{}.json", std::process::id()));
        let e = bad.save(&path).unwrap_err().to_string();
        assert!(e.contains("weights") && e.contains("not finite"), "{e}");
        assert!(!path.exists());
    }

    #[test]
    fn the_shipped_policy_loads_and_a_damaged_one_names_its_field() {
        let p = Policy::shipped().unwrap();
        // The camera frame with the information gains (docs/results.md).
        assert_eq!((p.input_dims, p.haf.gains), (60, true));
        assert!(p.gain_weight > 0.0);
        let mut doc: serde_json::Value = serde_json::from_str(SHIPPED).unwrap();
        doc["scale"][3] = serde_json::json!(0.0);
        let e = Policy::from_json(&doc.to_string(), "x.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "policy file x.json: field `scale`: number 3 is not positive"
        );
    }

    #[test]
    fn a_policy_whose_finite_numbers_overflow_is_refused() {
        let mut doc: serde_json::Value = serde_json::from_str(SHIPPED).unwrap();
        for w in doc["weights"].as_array_mut().unwrap() {
            *w = serde_json::json!(1e308);
        }
        let e = Policy::from_json(&doc.to_string(), "huge.json").unwrap_err();
        let e = e.to_string();
        assert!(e.contains("field `weights`"), "{e}");
        assert!(
            e.contains("is not finite: the numbers are too large"),
            "{e}"
        );
    }
}
