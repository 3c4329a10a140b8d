//! A descriptor written back as TOML: what a dataflow was effectively run
//! with (every default filled in, relative paths made absolute), in a form
//! that [`crate::descriptor::parse`] reads back to the same descriptor.
//! Replay writes the descriptor it launches this way.

use crate::descriptor::{ActorEntry, ClockMode, Descriptor, ParamValue, RestartMode};
use toml::{Table, Value};

impl Descriptor {
    /// The descriptor as TOML text (no `[chaos]`: a written-back dataflow
    /// carries no fault schedule).
    pub fn to_toml(&self) -> String {
        let mut run = Table::new();
        let clock = match self.clock {
            ClockMode::Realtime => "realtime",
            ClockMode::Lockstep => "lockstep",
        };
        run.insert("clock".into(), clock.into());
        run.insert(
            "ready_timeout_s".into(),
            self.ready_timeout.as_secs_f64().into(),
        );
        run.insert(
            "stop_timeout_s".into(),
            self.stop_timeout.as_secs_f64().into(),
        );
        let heartbeat = self.heartbeat_timeout.as_secs_f64();
        run.insert("heartbeat_timeout_s".into(), heartbeat.into());
        let actors: Table = self
            .actors
            .iter()
            .map(|a| (a.name.clone(), Value::Table(actor_table(a))))
            .collect();
        let mut root = Table::new();
        root.insert("run".into(), Value::Table(run));
        root.insert("actors".into(), Value::Table(actors));
        if !self.hosts.is_empty() {
            let hosts: Table = self
                .hosts
                .iter()
                .map(|h| (h.name.clone(), Value::Table(host_table(h))))
                .collect();
            root.insert("hosts".into(), Value::Table(hosts));
        }
        let mut text = String::from(
            "# Written by vantage: a dataflow as it was run, every default filled in.\n\n",
        );
        text.push_str(&root.to_string());
        text
    }
}

fn host_table(h: &crate::hosts::HostEntry) -> Table {
    let list = |v: &[String]| Value::Array(v.iter().map(|s| Value::String(s.clone())).collect());
    let supervisor = h.supervisor.then(|| crate::hosts::SUPERVISOR.to_string());
    let actors: Vec<String> = supervisor
        .into_iter()
        .chain(h.actors.iter().cloned())
        .collect();
    let mut t = Table::new();
    t.insert("actors".into(), list(&actors));
    t.insert("listen".into(), list(&h.listen));
    t.insert("connect".into(), list(&h.connect));
    t.insert("scouting".into(), h.scouting.into());
    if let Some(domain) = &h.domain {
        t.insert("domain".into(), domain.clone().into());
    }
    t
}

fn actor_table(a: &ActorEntry) -> Table {
    let r = &a.restart;
    let mode = match r.mode {
        RestartMode::Never => "never",
        RestartMode::OnFailure => "on-failure",
        RestartMode::Always => "always",
    };
    let mut t = Table::new();
    t.insert("kind".into(), a.kind.clone().into());
    if let Some(argv) = &a.command {
        let argv: Vec<Value> = argv.iter().map(|s| Value::String(s.clone())).collect();
        t.insert("command".into(), Value::Array(argv));
    }
    if let Some(role) = &a.role {
        t.insert("role".into(), role.clone().into());
    }
    t.insert("restart".into(), mode.into());
    t.insert("max_restarts".into(), i64::from(r.max_restarts).into());
    t.insert("restart_window_s".into(), r.window.as_secs_f64().into());
    t.insert(
        "backoff_initial_ms".into(),
        (r.backoff_initial.as_secs_f64() * 1e3).into(),
    );
    t.insert(
        "backoff_max_ms".into(),
        (r.backoff_max.as_secs_f64() * 1e3).into(),
    );
    let params: Table = a
        .params
        .0
        .iter()
        .map(|(k, v)| (k.clone(), value(v)))
        .collect();
    t.insert("params".into(), Value::Table(params));
    t
}

/// A parameter as TOML.
pub fn value(v: &ParamValue) -> Value {
    match v {
        ParamValue::Bool(b) => Value::Boolean(*b),
        ParamValue::Int(i) => Value::Integer(*i),
        ParamValue::Float(f) => Value::Float(*f),
        ParamValue::Str(s) => Value::String(s.clone()),
    }
}

#[cfg(test)]
mod tests {
    use crate::descriptor::{parse, ActorSpec, ParamKind, ParamSpec};
    use std::path::Path;

    fn catalog() -> Vec<ActorSpec> {
        let p = |name: &'static str, kind, default| ParamSpec {
            name,
            kind,
            default,
            range: None,
            doc: "",
        };
        vec![ActorSpec {
            kind: "probe",
            doc: "",
            params: vec![
                p(
                    "rate_hz",
                    ParamKind::Float,
                    crate::descriptor::ParamValue::Float(20.0),
                ),
                p(
                    "points",
                    ParamKind::Int,
                    crate::descriptor::ParamValue::Int(10),
                ),
                p(
                    "file",
                    ParamKind::Path,
                    crate::descriptor::ParamValue::Str(String::new()),
                ),
                p(
                    "on",
                    ParamKind::Bool,
                    crate::descriptor::ParamValue::Bool(true),
                ),
            ],
        }]
    }

    #[test]
    fn a_written_back_descriptor_reads_back_the_same() {
        let text = r#"
[run]
clock = "realtime"
ready_timeout_s = 12.5
heartbeat_timeout_s = 0.8

[actors.a]
kind = "probe"
restart = "always"
max_restarts = 7
backoff_initial_ms = 15

[actors.a.params]
rate_hz = 33.25
file = "x/y.json"

[actors.b]
kind = "probe"
"#;
        let dir = std::env::temp_dir().join(format!("vantage-desc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("one.toml");
        std::fs::write(&file, text).unwrap();
        let first = parse(&file, text, &catalog()).unwrap();
        let written = first.to_toml();
        let again = parse(Path::new("/elsewhere/two.toml"), &written, &catalog()).unwrap();
        assert_eq!(again.clock, first.clock);
        assert_eq!(again.ready_timeout, first.ready_timeout);
        assert_eq!(again.heartbeat_timeout, first.heartbeat_timeout);
        assert_eq!(again.actors.len(), 2);
        for (a, b) in first.actors.iter().zip(&again.actors) {
            assert_eq!((&a.name, &a.kind, a.restart), (&b.name, &b.kind, b.restart));
            assert_eq!(a.params, b.params, "{written}");
        }
        // The relative path was made absolute against the first file's folder.
        let path = &again.actors[0].params.0["file"];
        let expected = dir.join("x/y.json").display().to_string();
        assert_eq!(path, &crate::descriptor::ParamValue::Str(expected));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
