//! The recording's topics, frames and JSON records (docs/visualise.md shows
//! each). Clouds, transforms, scene entities, joint states and log lines use
//! Foxglove's well-known schemas in protobuf, which Foxglove, Lichtblick and
//! Rerun all draw; the loop's own records (a cycle's verdict and latencies,
//! a direction, an executed grasp) are JSON with a JSON schema each.

/// Transforms of the camera, gripper and object (and the grasp being
/// executed) in the world (`foxglove.FrameTransforms`).
pub const TF: &str = "/tf";
/// The raw depth cloud in the camera frame, when recorded (`foxglove.PointCloud`).
pub const RAW_CLOUD: &str = "/camera/cloud";
/// The fused object points, world frame (`foxglove.PointCloud`).
pub const OBJECT_CLOUD: &str = "/fusion/object";
/// The table's points (`foxglove.PointCloud`).
pub const TABLE_CLOUD: &str = "/fusion/table";
/// The unexplored region: cells no view has seen yet (`foxglove.PointCloud`).
pub const UNEXPLORED_CLOUD: &str = "/fusion/unexplored";
/// The fitted table plane (`foxglove.SceneUpdate`).
pub const PLANE: &str = "/fusion/plane";
/// The best grasp found and the plans for execution, coloured by quality
/// from red (0 degrees) to green (the threshold) (`foxglove.SceneUpdate`).
pub const CANDIDATES: &str = "/grasp/candidates";
/// The grasp chosen for execution (`foxglove.SceneUpdate`).
pub const CHOSEN: &str = "/grasp/chosen";
/// Each move on the viewsphere, an arrow named by the direction asked and
/// the one made (`foxglove.SceneUpdate`).
pub const MOVES: &str = "/policy/moves";
/// The arm's joint angles during driven moves (`foxglove.JointStates`).
pub const JOINTS: &str = "/arm/joints";
/// Events worth a line: each executed grasp's outcome (`foxglove.Log`).
pub const LOG: &str = "/log";
/// Per cycle: episode, cycle, attempt, the planner's verdict and each
/// stage's latency in milliseconds (JSON, schema `vantage.Cycle`).
pub const CYCLES: &str = "/vantage/cycle";
/// Per chosen direction: its index and the encoder and policy latencies
/// (JSON, schema `vantage.Direction`).
pub const DIRECTIONS: &str = "/vantage/direction";
/// Per executed grasp: held, failure, lift, reason (JSON, `vantage.Execution`).
pub const EXECUTIONS: &str = "/vantage/execution";
/// Per grasp sent for execution: its pose and width (JSON, `vantage.Execute`).
pub const EXECUTES: &str = "/vantage/execute";
/// Per view: motion's whole camera state (object, poses, view angles, the
/// move asked and made, its duration), as JSON (`vantage.Camera`), so a
/// view can be fed to the sensor again.
pub const CAMERAS: &str = "/vantage/camera";

/// The camera's optical frame (x right, y down, z forward).
pub const CAMERA_FRAME: &str = "camera";
/// The gripper frame (x closing axis, z approach), at the camera's view.
pub const GRIPPER_FRAME: &str = "gripper";
/// The object's true pose (the simulation's, for comparison).
pub const OBJECT_FRAME: &str = "object";
/// The grasp being executed.
pub const GRASP_FRAME: &str = "grasp";

/// The JSON schema of a JSON topic: its name and text.
pub fn json_schema(topic: &str) -> (&'static str, String) {
    let tag = r#""episode": {"type": "integer"}, "cycle": {"type": "integer"}, "attempt": {"type": "integer"}, "seed": {"type": "integer"}"#;
    let pose = r#"{"type": "object", "properties": {"position_m": {"type": "array", "items": {"type": "number"}}, "orientation_xyzw": {"type": "array", "items": {"type": "number"}}}}"#;
    let ms = |names: &[&str]| {
        names
            .iter()
            .map(|n| {
                // One type, not ["number", "null"]: Lichtblick's schema
                // reader takes a single type and drops the whole channel
                // otherwise. A latency not measured is left out instead.
                format!(r#""{n}": {{"type": "number", "description": "milliseconds; absent when not measured"}}"#)
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (name, fields) = match topic {
        CYCLES => (
            "vantage.Cycle",
            format!(
                r#"{tag}, "success": {{"type": "boolean"}}, "quality_deg": {{"type": "number"}}, "object_points": {{"type": "integer"}}, "plans": {{"type": "integer"}}, {}, "stamps_ns": {{"type": "array", "items": {{"type": "integer"}}}}"#,
                ms(&[
                    "start_ms",
                    "motion_ms",
                    "render_ms",
                    "sensor_send_ms",
                    "fusion_ms",
                    "grasp_ms",
                    "capture_to_grasp_ms"
                ])
            ),
        ),
        CAMERAS => (
            "vantage.Camera",
            format!(
                r#"{tag}, "object_id": {{"type": "integer"}}, "replaced": {{"type": "integer"}}, "object_pose": {pose}, "camera_pose": {pose}, "view_rad": {pair}, "start_rad": {pair}, "asked": {{"type": "integer"}}, "made": {{"type": "integer"}}, "move_s": {{"type": "number"}}, "fresh": {{"type": "boolean"}}"#,
                pair =
                    r#"{"type": "array", "items": {"type": "number"}, "description": "radians"}"#,
            ),
        ),
        DIRECTIONS => (
            "vantage.Direction",
            format!(
                r#"{tag}, "direction": {{"type": "integer", "description": "0 N, 1 NE, ... 7 NW"}}, {}"#,
                ms(&["encoder_ms", "policy_ms"])
            ),
        ),
        EXECUTES => (
            "vantage.Execute",
            format!(
                r#"{tag}, "execution": {{"type": "integer"}}, "gripper_pose": {pose}, "width_m": {{"type": "number"}}"#
            ),
        ),
        _ => (
            "vantage.Execution",
            format!(
                r#"{tag}, "execution": {{"type": "integer"}}, "held": {{"type": "boolean"}}, "failure": {{"type": "integer"}}, "lift_m": {{"type": "number"}}, "moved": {{"type": "boolean"}}, "stopped": {{"type": "boolean"}}, "reason": {{"type": "string"}}, "stopped_why": {{"type": "string"}}"#
            ),
        ),
    };
    let text = format!(r#"{{"title": "{name}", "type": "object", "properties": {{{fields}}}}}"#);
    (name, with_constraints(topic, &text))
}

/// `text` with what a reader can check beyond types: every field the
/// writer always writes is required (a latency not measured is left out,
/// and a direction's record has no seed), and counts are at least 0.
fn with_constraints(topic: &str, text: &str) -> String {
    let Ok(mut schema) = serde_json::from_str::<serde_json::Value>(text) else {
        return text.to_string(); // the unit test below says which
    };
    let names: Vec<String> = schema["properties"]
        .as_object()
        .map(|p| p.keys().cloned().collect())
        .unwrap_or_default();
    let required: Vec<String> = names
        .into_iter()
        .filter(|n| {
            let optional = n.ends_with("_ms") || (topic == DIRECTIONS && n == "seed");
            !optional
        })
        .collect();
    if let Some(props) = schema["properties"].as_object_mut() {
        for field in props.values_mut() {
            if field["type"] == "integer" {
                field["minimum"] = 0.into();
            }
        }
    }
    schema["required"] = required.into();
    schema.to_string()
}

/// A JSON schema's text as a JSON object, or why it is none.
pub fn parse_schema(text: &str) -> Result<serde_json::Value, String> {
    match serde_json::from_str(text) {
        Ok(v @ serde_json::Value::Object(_)) => Ok(v),
        Ok(_) => Err("its channel's schema is not a JSON object".into()),
        Err(e) => Err(format!("its channel's schema is not JSON ({e})")),
    }
}

/// What is wrong with `record` by `schema` (a channel's JSON schema as the
/// file holds it, parsed by [`parse_schema`]), or None: a schema that
/// declares an unknown type, a required field missing, a value not of its
/// declared type (a null included) or below its minimum. A field declared
/// with a list of types (older recordings: `["number", "null"]`) is not
/// type-checked.
pub fn record_mismatch(schema: &serde_json::Value, record: &serde_json::Value) -> Option<String> {
    let Some(fields) = record.as_object() else {
        return Some("not a JSON object".into());
    };
    let required = schema["required"].as_array().into_iter().flatten();
    if let Some(missing) = required
        .filter_map(|r| r.as_str())
        .find(|r| !fields.contains_key(*r))
    {
        return Some(format!("{missing} is missing, the schema requires it"));
    }
    for (name, value) in fields {
        let declared = &schema["properties"][name];
        if let Some(why) = field_mismatch(declared, value) {
            return Some(format!("{name}: {value}, {why}"));
        }
    }
    None
}

/// Why `value` does not fit `declared` (a property's schema), or None.
fn field_mismatch(declared: &serde_json::Value, value: &serde_json::Value) -> Option<String> {
    let Some(kind) = declared["type"].as_str() else {
        return None; // undeclared, or a list of types: nothing to check against
    };
    let fits = match kind {
        "number" => value.is_number(),
        "integer" => value.is_i64() || value.is_u64(),
        "boolean" => value.is_boolean(),
        "string" => value.is_string(),
        "array" => value.is_array(),
        "object" => value.is_object(),
        "null" => value.is_null(),
        other => return Some(format!("the schema declares an unknown type {other:?}")),
    };
    if !fits {
        return Some(format!("the schema says {kind}"));
    }
    match (declared["minimum"].as_f64(), value.as_f64()) {
        (Some(min), Some(v)) if v < min => Some(format!("the schema says at least {min}")),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record judged by a schema's text, as the reader judges it.
    fn schema_mismatch(schema: &str, record: &serde_json::Value) -> Option<String> {
        match parse_schema(schema) {
            Ok(schema) => record_mismatch(&schema, record),
            Err(why) => Some(why),
        }
    }

    /// Lichtblick's JSON-schema reader takes one type name per field and
    /// drops a channel whose schema has a list of them.
    #[test]
    fn every_field_of_every_json_schema_has_one_type() {
        fn single_types(v: &serde_json::Value, at: &str) {
            if let Some(t) = v.get("type") {
                assert!(t.is_string(), "{at}: type {t}");
            }
            for (k, child) in v.as_object().into_iter().flatten() {
                if child.is_object() {
                    single_types(child, &format!("{at}.{k}"));
                }
            }
        }
        for topic in [CYCLES, DIRECTIONS, EXECUTIONS, EXECUTES, CAMERAS] {
            let (_, text) = json_schema(topic);
            single_types(&serde_json::from_str(&text).unwrap(), topic);
        }
        let (_, cycles) = json_schema(CYCLES);
        let record = serde_json::json!({"episode": 1, "cycle": 0, "attempt": 1, "seed": 4,
            "success": true, "quality_deg": 170.0, "object_points": 12, "plans": 2,
            "stamps_ns": [1, 2], "fusion_ms": 3.5});
        assert_eq!(schema_mismatch(&cycles, &record), None);
        let mut bad = record.clone();
        bad["fusion_ms"] = serde_json::Value::Null;
        assert_eq!(
            schema_mismatch(&cycles, &bad).as_deref(),
            Some("fusion_ms: null, the schema says number")
        );
        let old = r#"{"properties": {"fusion_ms": {"type": ["number", "null"]}}}"#;
        assert_eq!(schema_mismatch(old, &bad), None);
        let without = |field: &str| {
            let mut r = record.clone();
            r.as_object_mut().unwrap().remove(field);
            r
        };
        assert_eq!(
            schema_mismatch(&cycles, &without("quality_deg")).as_deref(),
            Some("quality_deg is missing, the schema requires it")
        );
        assert_eq!(schema_mismatch(&cycles, &without("fusion_ms")), None);
        let mut negative = record.clone();
        negative["episode"] = (-1).into();
        assert_eq!(
            schema_mismatch(&cycles, &negative).as_deref(),
            Some("episode: -1, the schema says at least 0")
        );
        for broken in ["{not json", "", "[1]"] {
            assert!(schema_mismatch(broken, &record).is_some(), "{broken:?}");
        }
        let unknown = r#"{"properties": {"episode": {"type": "bogus"}}}"#;
        assert!(
            schema_mismatch(unknown, &record).is_some_and(|w| w.contains("unknown type \"bogus\""))
        );
    }

    #[test]
    fn every_json_schema_is_json() {
        for topic in [CYCLES, DIRECTIONS, EXECUTIONS, EXECUTES, CAMERAS] {
            let (name, text) = json_schema(topic);
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(v["title"], name);
            assert!(v["properties"]["episode"].is_object());
        }
    }
}
