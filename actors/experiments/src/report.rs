//! An evaluation's results as one typed document: per method, per object and
//! overall, the protocol's figures; the hard-case rate of each object; the
//! setup that produced them. `vantage eval` prints it, writes it as
//! results.json and results.csv, and draws its figures from it.

use crate::eval::{summarize, Evaluation, Replacement, Summary};
use crate::shard::ShardInfo;
use crate::Episode;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write;

/// One method's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodReport {
    /// Per object, by name.
    pub objects: BTreeMap<String, Summary>,
    /// Over every object.
    pub overall: Summary,
}

/// How the evaluation was run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EvalSetup {
    /// Trials per object.
    pub trials: usize,
    /// Moves allowed after the first view.
    pub max_steps: usize,
    /// The evaluation's seed.
    pub seed: u64,
    /// Worker threads (the results do not depend on it).
    pub threads: usize,
    /// Whether good grasps were executed in physics.
    pub execute: bool,
    /// With execution: whether hard episodes explored on past their good
    /// grasp until the planner expected a grasp to hold (false in results
    /// from before this rule, which executed at the first good view).
    #[serde(default)]
    pub explore_for_hold: bool,
    /// The oracle's search depth.
    pub oracle_depth: usize,
}

/// An evaluation's results. Serialised with its keys in alphabetical order
/// (see [`EvalReport::to_json`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Per method, by name.
    pub methods: BTreeMap<String, MethodReport>,
    /// Per object, the share of trials whose first view had no good grasp
    /// (null for an object none of whose trials ran).
    pub hard_case_rate: BTreeMap<String, Option<f64>>,
    /// Wall-clock seconds the evaluation took.
    pub elapsed_s: f64,
    /// Draws that could not be run and were drawn again, with the reason.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub replaced: Vec<Replacement>,
    /// Trials given up after every redraw failed, as (object, trial).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub given_up: Vec<(String, usize)>,
    /// How it was run.
    #[serde(flatten)]
    pub setup: EvalSetup,
    /// A shard's report: which slice of the trials it holds, and what its
    /// merge must agree on (absent for a whole run, or a merged one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardInfo>,
    /// The methods in the order they were asked for.
    #[serde(skip)]
    pub method_order: Vec<String>,
    /// The objects in the order they were given.
    #[serde(skip)]
    pub object_order: Vec<String>,
}

impl EvalReport {
    /// Summarises `episodes` of `methods` on `objects` (names, in the
    /// order to report them).
    pub fn new(
        objects: &[String],
        methods: &[String],
        evaluation: &Evaluation,
        setup: EvalSetup,
        elapsed_s: f64,
    ) -> EvalReport {
        let episodes = &evaluation.episodes;
        let of = |m: &str, o: Option<&str>| -> Vec<&Episode> {
            let mine = episodes.iter().filter(|e| e.method == m);
            mine.filter(|e| o.is_none_or(|o| e.object == o)).collect()
        };
        let max = setup.max_steps;
        let methods_report = methods
            .iter()
            .map(|m| {
                let objects = objects
                    .iter()
                    .map(|o| (o.clone(), summarize(&of(m, Some(o)), max, setup.execute)))
                    .collect();
                let overall = summarize(&of(m, None), max, setup.execute);
                (m.clone(), MethodReport { objects, overall })
            })
            .collect();
        // Hardness depends only on the trial, so any one method's episodes tell it.
        let first = methods.first().map(String::as_str).unwrap_or("");
        let hard_case_rate = objects
            .iter()
            .map(|o| {
                let eps = of(first, Some(o));
                let hard = eps.iter().filter(|e| e.hard).count();
                let rate = (!eps.is_empty()).then(|| hard as f64 / eps.len() as f64);
                (o.clone(), rate)
            })
            .collect();
        EvalReport {
            methods: methods_report,
            hard_case_rate,
            elapsed_s,
            replaced: evaluation.replaced.clone(),
            given_up: evaluation.given_up.clone(),
            setup,
            shard: None,
            method_order: methods.to_vec(),
            object_order: objects.to_vec(),
        }
    }

    /// The figures of `method` on `object` (empty when either is unknown).
    pub fn summary(&self, method: &str, object: &str) -> Summary {
        self.methods
            .get(method)
            .and_then(|m| m.objects.get(object))
            .cloned()
            .unwrap_or_else(|| summarize(&[], self.setup.max_steps, self.setup.execute))
    }

    /// The figures of `method` over every object.
    pub fn overall(&self, method: &str) -> Summary {
        self.methods
            .get(method)
            .map(|m| m.overall.clone())
            .unwrap_or_else(|| summarize(&[], self.setup.max_steps, self.setup.execute))
    }

    /// The report as JSON with every object's keys in alphabetical order,
    /// the form results.json has always had.
    pub fn to_json(&self) -> serde_json::Value {
        // serde_json's map without `preserve_order` is sorted: going through
        // a Value sorts the struct fields too.
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// One row per object and method: hard trials, success within 1..=max
    /// moves, mean moves.
    pub fn csv(&self) -> String {
        let max = self.setup.max_steps;
        let mut csv = String::from("object,method,hard_trials");
        for k in 1..=max {
            let _ = write!(csv, ",success_at_{k}");
        }
        csv.push_str(",mean_steps");
        if self.setup.execute {
            // Executed grasps, the share held among them, and the share of
            // hard trials with a held grasp within k moves.
            csv.push_str(",executed,held_rate");
            for k in 1..=max {
                let _ = write!(csv, ",held_at_{k}");
            }
        }
        csv.push('\n');
        for o in &self.object_order {
            for m in &self.method_order {
                let s = self.summary(m, o);
                let _ = write!(csv, "{o},{m},{}", s.hard_trials);
                for v in &s.success_at {
                    let _ = write!(csv, ",{v:.4}");
                }
                let mean = s.mean_steps.map(|m| format!("{m:.3}"));
                let _ = write!(csv, ",{}", mean.unwrap_or_default());
                if self.setup.execute {
                    let rate = s.held_rate.flatten().map(|r| format!("{r:.4}"));
                    let _ = write!(
                        csv,
                        ",{},{}",
                        s.executed.unwrap_or(0),
                        rate.unwrap_or_default()
                    );
                    for v in s.held_at.iter().flatten() {
                        let _ = write!(csv, ",{v:.4}");
                    }
                }
                csv.push('\n');
            }
        }
        csv
    }
}
