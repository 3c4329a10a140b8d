//! Every field of a core's serde config struct as a launch-descriptor
//! parameter: nested fields are joined with `_` (grasp's
//! `gripper.finger_width_m` is `gripper_finger_width_m`), array elements get
//! their index (`crop_centre_m_0`). Defaults come from the struct's
//! `Default`, which holds the values of docs/method.md, so the descriptor and the code
//! cannot disagree about them.

use crate::ShellError;
use serde::{de::DeserializeOwned, Serialize};
use serde_json::Value;
use vantage_runtime::descriptor::{ParamKind, ParamSpec, ParamValue, Params};

fn leaves(
    prefix: &str,
    v: &Value,
    out: &mut Vec<(String, Vec<PathPart>, Value)>,
    path: &[PathPart],
) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}_{k}")
                };
                let mut p = path.to_vec();
                p.push(PathPart::Key(k.clone()));
                leaves(&name, child, out, &p);
            }
        }
        Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                let mut p = path.to_vec();
                p.push(PathPart::Index(i));
                leaves(&format!("{prefix}_{i}"), child, out, &p);
            }
        }
        other => out.push((prefix.to_string(), path.to_vec(), other.clone())),
    }
}

#[derive(Debug, Clone)]
enum PathPart {
    Key(String),
    Index(usize),
}

fn flatten<T: Serialize + Default>() -> Vec<(String, Vec<PathPart>, Value)> {
    let v = serde_json::to_value(T::default()).unwrap_or(Value::Null);
    let mut out = Vec::new();
    leaves("", &v, &mut out, &[]);
    out
}

/// One hand-written parameter spec.
pub fn param(
    name: &'static str,
    kind: ParamKind,
    default: ParamValue,
    range: Option<(f64, f64)>,
    doc: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        kind,
        default,
        range,
        doc,
    }
}

/// The parameter specs of config `T`, named `<field>` (flattened), documented by `doc`.
pub fn specs<T: Serialize + Default>(doc: &'static str) -> Vec<ParamSpec> {
    flatten::<T>()
        .into_iter()
        .filter_map(|(name, _, v)| {
            let (kind, default, range) = match v {
                Value::Bool(b) => (ParamKind::Bool, ParamValue::Bool(b), None),
                Value::Number(n) if n.is_i64() || n.is_u64() => (
                    ParamKind::Int,
                    ParamValue::Int(n.as_i64().unwrap_or(i64::MAX)),
                    Some((0.0, 1e9)),
                ),
                Value::Number(n) => (
                    ParamKind::Float,
                    // f32 fields print as their shortest f32 form, not 0.007499999...
                    ParamValue::Float(shortest(n.as_f64().unwrap_or(0.0))),
                    Some((-1e6, 1e6)),
                ),
                Value::String(s) => (ParamKind::Str, ParamValue::Str(s), None),
                _ => return None,
            };
            Some(ParamSpec {
                // Specs are built once per process; the names live as long.
                name: Box::leak(name.into_boxed_str()),
                kind,
                default,
                range,
                doc,
            })
        })
        .collect()
}

fn shortest(x: f64) -> f64 {
    let f = x as f32;
    if f as f64 == x {
        f.to_string().parse().unwrap_or(x)
    } else {
        x
    }
}

/// Config `T` with every parameter of `params` that names one of its fields applied.
pub fn config<T: Serialize + DeserializeOwned + Default>(params: &Params) -> Result<T, ShellError> {
    let defaults = serde_json::to_value(T::default()).map_err(ShellError::Config)?;
    let mut v = defaults.clone();
    let given: Vec<_> = flatten::<T>()
        .into_iter()
        .filter_map(|(name, path, _)| params.0.get(&name).map(|value| (name, path, value)))
        .collect();
    for (_, path, value) in &given {
        set(&mut v, path, value)?;
    }
    serde_json::from_value(v).map_err(|e| {
        // Name the parameter: the first that does not fit on its own.
        let culprit = given.iter().find_map(|(name, path, value)| {
            let mut alone = defaults.clone();
            set(&mut alone, path, value).ok()?;
            let source = serde_json::from_value::<T>(alone).err()?;
            Some(ShellError::ConfigParam {
                name: name.clone(),
                value: serde_json::to_string(value).unwrap_or_default(),
                source,
            })
        });
        culprit.unwrap_or(ShellError::Config(e))
    })
}

fn set(v: &mut Value, path: &[PathPart], value: &ParamValue) -> Result<(), ShellError> {
    let mut slot = v;
    for part in path {
        slot = match part {
            PathPart::Key(k) => &mut slot[k.as_str()],
            PathPart::Index(i) => &mut slot[*i],
        };
    }
    *slot = serde_json::to_value(value).map_err(ShellError::Config)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use vantage_perception::GraspConfig;
    use vantage_runtime::descriptor::ActorSpec;

    #[test]
    fn every_grasp_field_is_a_parameter_and_a_setting_reaches_the_config() {
        let spec = ActorSpec {
            kind: "grasp",
            doc: "",
            params: specs::<GraspConfig>("grasp synthesis"),
        };
        let names: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
        for n in [
            "quality_threshold_deg",
            "max_gripper_width_m",
            "gripper_finger_width_m",
        ] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        let d = spec
            .params
            .iter()
            .find(|p| p.name == "voxel_size_m")
            .unwrap();
        assert_eq!(d.default, ParamValue::Float(0.0075));
        let params = Params::from_json(
            &spec,
            r#"{"quality_threshold_deg": 140, "gripper_finger_width_m": 0.03}"#,
        )
        .unwrap();
        let c: GraspConfig = config(&params).unwrap();
        assert_eq!(c.quality_threshold_deg, 140.0);
        assert_eq!(c.gripper.finger_width_m, 0.03);
        assert_eq!(c.min_width_m, GraspConfig::default().min_width_m);
        assert!(Params::from_json(&spec, r#"{"quality_treshold_deg": 1}"#).is_err());
    }

    #[test]
    fn a_value_outside_an_enum_names_its_parameter_and_the_choices() {
        let spec = ActorSpec {
            kind: "encoder",
            doc: "",
            params: specs::<vantage_perception::HafConfig>("HAF"),
        };
        let params = Params::from_json(&spec, r#"{"frame": "wrld", "cells": 5}"#).unwrap();
        let e = config::<vantage_perception::HafConfig>(&params)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("parameter `frame` = \"wrld\"") && e.contains("`world` or `camera`"),
            "{e}"
        );
    }
}
