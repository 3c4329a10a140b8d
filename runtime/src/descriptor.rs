//! Launch descriptors: which actors a dataflow runs, their parameters and
//! their restart policies, read from TOML with errors that name file, line and
//! field and suggest the nearest valid key.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Duration;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The type of an actor parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// A whole number (a TOML integer).
    Int,
    /// A number; an integer is accepted and converted.
    Float,
    /// A string.
    Str,
    /// A file path; a relative one in a descriptor file is taken relative
    /// to that file's folder, so a descriptor works from any directory.
    Path,
    /// A boolean.
    Bool,
}

impl ParamKind {
    fn name(self) -> &'static str {
        match self {
            ParamKind::Int => "an integer",
            ParamKind::Float => "a number",
            ParamKind::Str => "a string",
            ParamKind::Path => "a path",
            ParamKind::Bool => "a boolean",
        }
    }
}

/// A parameter value after validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// A boolean value.
    Bool(bool),
    /// An integer value.
    Int(i64),
    /// A floating-point value.
    Float(f64),
    /// A string value.
    Str(String),
}

/// One parameter an actor kind accepts, with its default.
#[derive(Debug, Clone)]
pub struct ParamSpec {
    /// Parameter name, as written under `[actors.NAME.params]`.
    pub name: &'static str,
    /// The type a value must have.
    pub kind: ParamKind,
    /// The value used when the descriptor does not set the parameter.
    pub default: ParamValue,
    /// Inclusive bounds for numbers.
    pub range: Option<(f64, f64)>,
    /// One-line description of the parameter.
    pub doc: &'static str,
}

/// An actor kind that `vantage actor KIND` can run, and its parameters.
#[derive(Debug, Clone)]
pub struct ActorSpec {
    /// Kind name, as in `vantage actor KIND` and a descriptor's `kind` key.
    pub kind: &'static str,
    /// One-line description of what the kind does.
    pub doc: &'static str,
    /// Every parameter the kind accepts, with its default.
    pub params: Vec<ParamSpec>,
}

/// Validated parameters of one actor, every parameter present (defaults filled in).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Params(pub BTreeMap<String, ParamValue>);

impl Params {
    /// The defaults of a spec.
    pub fn defaults(spec: &ActorSpec) -> Self {
        Params(
            spec.params
                .iter()
                .map(|p| (p.name.to_string(), p.default.clone()))
                .collect(),
        )
    }

    fn get(&self, name: &str, expected: &'static str) -> ParamError {
        ParamError::WrongType {
            name: name.to_string(),
            expected,
            found: self.0.get(name).cloned(),
        }
    }

    /// An integer parameter.
    pub fn int(&self, name: &str) -> Result<i64, ParamError> {
        match self.0.get(name) {
            Some(ParamValue::Int(v)) => Ok(*v),
            _ => Err(self.get(name, "an integer")),
        }
    }

    /// A number parameter (an integer is accepted).
    pub fn float(&self, name: &str) -> Result<f64, ParamError> {
        match self.0.get(name) {
            Some(ParamValue::Float(v)) => Ok(*v),
            Some(ParamValue::Int(v)) => Ok(*v as f64),
            _ => Err(self.get(name, "a number")),
        }
    }

    /// A string parameter.
    pub fn string(&self, name: &str) -> Result<String, ParamError> {
        match self.0.get(name) {
            Some(ParamValue::Str(v)) => Ok(v.clone()),
            _ => Err(self.get(name, "a string")),
        }
    }

    /// A boolean parameter.
    pub fn boolean(&self, name: &str) -> Result<bool, ParamError> {
        match self.0.get(name) {
            Some(ParamValue::Bool(v)) => Ok(*v),
            _ => Err(self.get(name, "a boolean")),
        }
    }

    /// Parameters as passed to a child process (`--params JSON`), re-checked
    /// against the spec on arrival.
    pub fn from_json(spec: &ActorSpec, json: &str) -> Result<Self, ParamError> {
        let given: BTreeMap<String, ParamValue> =
            serde_json::from_str(json).map_err(ParamError::Json)?;
        let mut params = Params::defaults(spec);
        for (name, value) in given {
            let Some(p) = spec.params.iter().find(|p| p.name == name) else {
                return Err(ParamError::Unknown {
                    kind: spec.kind.to_string(),
                    name,
                });
            };
            let value = coerce(p, value).map_err(|reason| ParamError::Value {
                name: name.clone(),
                reason,
            })?;
            params.0.insert(name, value);
        }
        Ok(params)
    }

    /// The parameters as a JSON object, as a child gets them in `--params`
    /// (read back by [`Params::from_json`]).
    pub fn to_json(&self) -> String {
        serde_json::to_string(&self.0).unwrap_or_else(|_| "{}".to_string())
    }
}

/// A parameter that cannot be read.
#[derive(Debug)]
pub enum ParamError {
    /// `--params` is not a JSON object of parameter values.
    Json(serde_json::Error),
    /// The kind has no parameter of this name.
    Unknown {
        /// The actor kind.
        kind: String,
        /// The parameter name given.
        name: String,
    },
    /// The value has the wrong type or lies outside the allowed range.
    Value {
        /// The parameter's name.
        name: String,
        /// What is wrong with the value.
        reason: String,
    },
    /// An actor read a parameter as a type its spec does not give it (a bug
    /// in the actor, not in the input).
    WrongType {
        /// The parameter's name.
        name: String,
        /// The type the actor asked for (`an integer`, `a number`, `a string`, `a boolean`).
        expected: &'static str,
        /// The value held, or `None` when the parameter is missing.
        found: Option<ParamValue>,
    },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::Json(e) => write!(f, "--params is not valid JSON: {e}"),
            ParamError::Unknown { kind, name } => {
                write!(f, "actor kind `{kind}` has no parameter `{name}`")
            }
            ParamError::Value { name, reason } => write!(f, "parameter `{name}`: {reason}"),
            ParamError::WrongType {
                name,
                expected,
                found,
            } => write!(f, "parameter `{name}`: expected {expected}, got {found:?}"),
        }
    }
}

impl std::error::Error for ParamError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ParamError::Json(e) => Some(e),
            _ => None,
        }
    }
}

fn coerce(spec: &ParamSpec, value: ParamValue) -> Result<ParamValue, String> {
    let value = match (spec.kind, value) {
        (ParamKind::Float, ParamValue::Int(v)) => ParamValue::Float(v as f64),
        (ParamKind::Int, v @ ParamValue::Int(_))
        | (ParamKind::Float, v @ ParamValue::Float(_))
        | (ParamKind::Str | ParamKind::Path, v @ ParamValue::Str(_))
        | (ParamKind::Bool, v @ ParamValue::Bool(_)) => v,
        (kind, other) => return Err(format!("expected {}, found {}", kind.name(), shown(&other))),
    };
    if let (Some((lo, hi)), Some(x)) = (spec.range, as_f64(&value)) {
        if !(x.is_finite() && x >= lo && x <= hi) {
            return Err(format!("{x} is outside the allowed range [{lo}, {hi}]"));
        }
    }
    Ok(value)
}

/// A value as a user wrote it, with what it is (`the string "NaN"`).
fn shown(v: &ParamValue) -> String {
    match v {
        ParamValue::Bool(b) => format!("the boolean {b}"),
        ParamValue::Int(i) => format!("the integer {i}"),
        ParamValue::Float(f) => format!("the number {f}"),
        ParamValue::Str(s) => format!("the string {s:?}"),
    }
}

/// A relative path parameter of a descriptor file, made absolute against
/// the file's folder (built-in descriptors have no folder: left as given).
fn relative_to_descriptor(file: &Path, value: ParamValue) -> ParamValue {
    match (&value, file.parent()) {
        (ParamValue::Str(p), Some(dir)) if !p.is_empty() && file.is_file() => {
            let joined = dir.join(p);
            let abs = std::path::absolute(&joined).unwrap_or(joined);
            ParamValue::Str(abs.display().to_string())
        }
        _ => value,
    }
}

fn as_f64(v: &ParamValue) -> Option<f64> {
    match v {
        ParamValue::Int(i) => Some(*i as f64),
        ParamValue::Float(f) => Some(*f),
        _ => None,
    }
}

/// When a dead actor is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RestartMode {
    /// Never restart: a death is final.
    Never,
    /// Restart after a non-zero exit or a signal; exit code 0 means the work is done.
    OnFailure,
    /// Restart after any exit, code 0 included.
    Always,
}

/// Restart policy of one actor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestartPolicy {
    /// When a dead actor is started again (default on-failure).
    pub mode: RestartMode,
    /// At most this many restarts within `window`; one more and the launcher gives up.
    pub max_restarts: u32,
    /// Span over which restarts are counted against `max_restarts` (default 30 s).
    pub window: Duration,
    /// Delay before a restart after a death; doubled for each further death
    /// within a second of its start (a crash loop), up to `backoff_max`. A
    /// process that ran longer restarts after this delay again.
    pub backoff_initial: Duration,
    /// Upper bound of the doubled delay (default 2 s; never below `backoff_initial`).
    pub backoff_max: Duration,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        Self {
            mode: RestartMode::OnFailure,
            max_restarts: 5,
            window: Duration::from_secs(30),
            backoff_initial: Duration::from_millis(20),
            backoff_max: Duration::from_secs(2),
        }
    }
}

/// One actor of a dataflow.
#[derive(Debug, Clone)]
pub struct ActorEntry {
    /// Instance name (the table name), unique in the descriptor.
    pub name: String,
    /// Actor kind, run as `vantage actor KIND`.
    pub kind: String,
    /// Restart policy: keys `restart`, `max_restarts`, `restart_window_s`,
    /// `backoff_initial_ms` and `backoff_max_ms`.
    pub restart: RestartPolicy,
    /// The kind's parameters, validated, every default filled in (an
    /// external actor's as written: no spec checks them).
    pub params: Params,
    /// An external actor's command line (kind [`EXTERNAL_KIND`]): any
    /// executable, run and supervised as a built-in actor is; `{dir}` in
    /// it was made the descriptor's folder, and at launch `{run}`,
    /// `{name}` and `{python}` become the run id, the actor's name and
    /// the Python interpreter (`launcher::python_interpreter`).
    pub command: Option<Vec<String>>,
    /// The part an external actor plays in the application (`role =
    /// "policy"`): the runtime does not read it; a supervisor does.
    pub role: Option<String>,
}

/// The kind of an actor that is not built in: `command` names its executable.
pub const EXTERNAL_KIND: &str = "external";

/// How the dataflow's time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ClockMode {
    /// Physics and camera paced by the wall clock (soft real time).
    Realtime,
    /// As fast as possible, deterministic for a seed.
    Lockstep,
}

/// A parsed and validated descriptor.
#[derive(Debug, Clone)]
pub struct Descriptor {
    /// The file the descriptor was read from (used in messages).
    pub path: PathBuf,
    /// How time advances (`[run] clock`; default lockstep).
    pub clock: ClockMode,
    /// How long the launcher waits for every actor to report ready.
    pub ready_timeout: Duration,
    /// How long actors get between SIGTERM and SIGKILL at shutdown.
    pub stop_timeout: Duration,
    /// How long a ready actor may go without a heartbeat before the
    /// launcher takes it for frozen, kills it and applies its restart
    /// policy (`[run] heartbeat_timeout_s`; default 0.75 s).
    pub heartbeat_timeout: Duration,
    /// Every actor of the dataflow (at least one).
    pub actors: Vec<ActorEntry>,
    /// The raw `[chaos]` table, if any, for the fault injector to read.
    pub chaos: BTreeMap<String, ParamValue>,
    /// The hosts the dataflow spans (`[hosts.NAME]`); empty for one host.
    pub hosts: Vec<crate::hosts::HostEntry>,
}

/// A descriptor error, located in its file.
#[derive(Debug, Clone, PartialEq)]
pub struct DescriptorError {
    /// The descriptor file.
    pub file: PathBuf,
    /// 1-based line, 0 when the error concerns the whole file.
    pub line: usize,
    /// What is wrong, often with the nearest valid key.
    pub message: String,
}

impl fmt::Display for DescriptorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file.display(), self.message)
        } else {
            write!(f, "{}:{}: {}", self.file.display(), self.line, self.message)
        }
    }
}

impl std::error::Error for DescriptorError {}

/// Edit distance, for "did you mean" suggestions.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The nearest candidate, if it is near enough to be a likely typo (or a prefix).
pub fn suggest<'a>(given: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| {
            let d = if c.starts_with(given) || given.starts_with(c) {
                0
            } else {
                edit_distance(given, c)
            };
            (d, c)
        })
        .filter(|(d, c)| *d <= (c.len().max(given.len()) / 3).max(1))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

pub(crate) fn did_you_mean<'a>(
    given: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> String {
    let candidates: Vec<&str> = candidates.into_iter().collect();
    match suggest(given, candidates.iter().copied()) {
        Some(s) => format!(", did you mean `{s}`?"),
        None => format!(" (expected one of: {})", candidates.join(", ")),
    }
}

pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a Path,
    pub(crate) text: &'a str,
}

impl Ctx<'_> {
    pub(crate) fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .bytes()
            .filter(|&b| b == b'\n')
            .count()
            + 1
    }

    pub(crate) fn err(&self, span: std::ops::Range<usize>, message: String) -> DescriptorError {
        DescriptorError {
            file: self.file.to_path_buf(),
            line: self.line_of(span.start),
            message,
        }
    }
}

fn value_to_param(v: &DeValue<'_>) -> Option<ParamValue> {
    match v {
        DeValue::Boolean(b) => Some(ParamValue::Bool(*b)),
        DeValue::String(s) => Some(ParamValue::Str(s.to_string())),
        DeValue::Integer(i) => {
            let digits = i.as_str().replace('_', "");
            let radix = i.radix();
            let body = digits
                .trim_start_matches('+')
                .trim_start_matches("0x")
                .trim_start_matches("0o")
                .trim_start_matches("0b");
            let neg = digits.starts_with('-');
            let body = body.trim_start_matches('-');
            i64::from_str_radix(body, radix)
                .ok()
                .map(|v| ParamValue::Int(if neg { -v } else { v }))
        }
        DeValue::Float(f) => f
            .as_str()
            .replace('_', "")
            .parse::<f64>()
            .ok()
            .map(ParamValue::Float),
        _ => None,
    }
}

pub(crate) fn type_name(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a number",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

const RUN_KEYS: [&str; 4] = [
    "clock",
    "ready_timeout_s",
    "stop_timeout_s",
    "heartbeat_timeout_s",
];
const TOP_KEYS: [&str; 4] = ["run", "actors", "chaos", "hosts"];
const ACTOR_KEYS: [&str; 9] = [
    "kind",
    "command",
    "role",
    "restart",
    "max_restarts",
    "restart_window_s",
    "backoff_initial_ms",
    "backoff_max_ms",
    "params",
];

pub(crate) type Entry<'i> = (
    &'i Spanned<std::borrow::Cow<'i, str>>,
    &'i Spanned<DeValue<'i>>,
);

pub(crate) fn as_table<'a, 'i>(
    ctx: &Ctx,
    v: &'a Spanned<DeValue<'i>>,
    what: &str,
) -> Result<&'a DeTable<'i>, DescriptorError> {
    v.get_ref().as_table().ok_or_else(|| {
        ctx.err(
            v.span(),
            format!("{what} must be a table, found {}", type_name(v.get_ref())),
        )
    })
}

fn number(ctx: &Ctx, (k, v): Entry, field: &str, lo: f64, hi: f64) -> Result<f64, DescriptorError> {
    let x = match value_to_param(v.get_ref()) {
        Some(ParamValue::Int(i)) => i as f64,
        Some(ParamValue::Float(f)) => f,
        _ => {
            return Err(ctx.err(
                v.span(),
                format!(
                    "{field}: `{}` must be a number, found {}",
                    k.get_ref(),
                    type_name(v.get_ref())
                ),
            ))
        }
    };
    if !(x.is_finite() && x >= lo && x <= hi) {
        return Err(ctx.err(
            v.span(),
            format!("{field}: `{}` = {x} is outside [{lo}, {hi}]", k.get_ref()),
        ));
    }
    Ok(x)
}

pub(crate) fn string<'a>(
    ctx: &Ctx,
    (k, v): Entry<'a>,
    field: &str,
) -> Result<&'a str, DescriptorError> {
    v.get_ref().as_str().ok_or_else(|| {
        ctx.err(
            v.span(),
            format!(
                "{field}: `{}` must be a string, found {}",
                k.get_ref(),
                type_name(v.get_ref())
            ),
        )
    })
}

/// Reads and validates a descriptor file against the actor kinds in `catalog`.
pub fn load(path: &Path, catalog: &[ActorSpec]) -> Result<Descriptor, DescriptorError> {
    // A device or a pipe (/dev/zero) would be read for ever.
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Err(DescriptorError {
            file: path.to_path_buf(),
            line: 0,
            message: "cannot read the descriptor: not a regular file".into(),
        });
    }
    let text = std::fs::read_to_string(path).map_err(|e| DescriptorError {
        file: path.to_path_buf(),
        line: 0,
        message: format!("cannot read the descriptor: {e}"),
    })?;
    parse(path, &text, catalog)
}

/// Validates descriptor text; `path` is only used in messages.
pub fn parse(
    path: &Path,
    text: &str,
    catalog: &[ActorSpec],
) -> Result<Descriptor, DescriptorError> {
    let ctx = Ctx { file: path, text };
    let root = DeTable::parse(text).map_err(|e| DescriptorError {
        file: path.to_path_buf(),
        line: e.span().map(|s| ctx.line_of(s.start)).unwrap_or(0),
        message: format!("not valid TOML: {}", e.message().trim()),
    })?;
    let mut desc = Descriptor {
        path: path.to_path_buf(),
        clock: ClockMode::Lockstep,
        ready_timeout: Duration::from_secs(20),
        stop_timeout: Duration::from_secs(2),
        heartbeat_timeout: Duration::from_millis(750),
        actors: Vec::new(),
        chaos: BTreeMap::new(),
        hosts: Vec::new(),
    };
    let mut actors_seen = false;
    for (key, value) in root.get_ref().iter() {
        match key.get_ref().as_ref() {
            "run" => {
                for entry in as_table(&ctx, value, "[run]")?.iter() {
                    let (k, v) = entry;
                    match k.get_ref().as_ref() {
                        "clock" => {
                            desc.clock = match string(&ctx, entry, "[run]")? {
                                "realtime" => ClockMode::Realtime,
                                "lockstep" => ClockMode::Lockstep,
                                other => {
                                    return Err(ctx.err(
                                        v.span(),
                                        format!(
                                            "[run]: clock `{other}` is not a clock mode{}",
                                            did_you_mean(other, ["realtime", "lockstep"])
                                        ),
                                    ))
                                }
                            }
                        }
                        "ready_timeout_s" => {
                            desc.ready_timeout =
                                Duration::from_secs_f64(number(&ctx, entry, "[run]", 0.1, 600.0)?)
                        }
                        "stop_timeout_s" => {
                            desc.stop_timeout =
                                Duration::from_secs_f64(number(&ctx, entry, "[run]", 0.0, 60.0)?)
                        }
                        "heartbeat_timeout_s" => {
                            // Below 0.3 s a busy machine's scheduling delays
                            // would look like freezes.
                            let s = number(&ctx, entry, "[run]", 0.3, 3600.0)?;
                            desc.heartbeat_timeout = Duration::from_secs_f64(s)
                        }
                        other => {
                            return Err(ctx.err(
                                k.span(),
                                format!(
                                    "[run]: unknown key `{other}`{}",
                                    did_you_mean(other, RUN_KEYS)
                                ),
                            ))
                        }
                    }
                }
            }
            "actors" => {
                actors_seen = true;
                for (name, body) in as_table(&ctx, value, "[actors]")?.iter() {
                    desc.actors.push(parse_actor(&ctx, name, body, catalog)?);
                }
            }
            "hosts" => desc.hosts = crate::hosts::parse(&ctx, value)?,
            "chaos" => {
                for (k, v) in as_table(&ctx, value, "[chaos]")?.iter() {
                    let p = value_to_param(v.get_ref()).ok_or_else(|| {
                        ctx.err(
                            v.span(),
                            format!(
                                "[chaos]: `{}` must be a string, number or boolean",
                                k.get_ref()
                            ),
                        )
                    })?;
                    desc.chaos.insert(k.get_ref().to_string(), p);
                }
            }
            other => {
                return Err(ctx.err(
                    key.span(),
                    format!(
                        "unknown top-level key `{other}`{}",
                        did_you_mean(other, TOP_KEYS)
                    ),
                ))
            }
        }
    }
    if !actors_seen || desc.actors.is_empty() {
        return Err(DescriptorError {
            file: path.to_path_buf(),
            line: 0,
            message: "no actors: add at least one `[actors.NAME]` table".to_string(),
        });
    }
    crate::hosts::check(&ctx, &desc.hosts, &desc.actors)?;
    Ok(desc)
}

fn parse_actor(
    ctx: &Ctx,
    name: &Spanned<std::borrow::Cow<'_, str>>,
    body: &Spanned<DeValue<'_>>,
    catalog: &[ActorSpec],
) -> Result<ActorEntry, DescriptorError> {
    let instance = name.get_ref().to_string();
    let where_ = format!("actor `{instance}`");
    if instance.is_empty()
        || !instance
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(ctx.err(
            name.span(),
            format!("{where_}: names use letters, digits, `-` and `_` only"),
        ));
    }
    let table = as_table(ctx, body, &where_)?;
    // The kind first: parameters are checked against it.
    let kind_entry = table.iter().find(|(k, _)| k.get_ref() == "kind");
    let (kind, kind_span) = match kind_entry {
        Some(entry) => (string(ctx, entry, &where_)?.to_string(), entry.1.span()),
        None => (instance.clone(), name.span()),
    };
    let external = kind == EXTERNAL_KIND;
    let spec = catalog.iter().find(|s| s.kind == kind);
    if spec.is_none() && !external {
        let known = catalog.iter().map(|s| s.kind).chain([EXTERNAL_KIND]);
        return Err(ctx.err(
            kind_span,
            format!(
                "{where_}: unknown actor kind `{kind}`{}",
                did_you_mean(&kind, known)
            ),
        ));
    }
    let mut entry = ActorEntry {
        name: instance.clone(),
        kind: kind.clone(),
        restart: RestartPolicy::default(),
        params: spec.map(Params::defaults).unwrap_or_default(),
        command: None,
        role: None,
    };
    for item in table.iter() {
        let (k, v) = item;
        let r = &mut entry.restart;
        match k.get_ref().as_ref() {
            "kind" => {}
            "command" if external => entry.command = Some(command(ctx, v, &where_)?),
            "role" if external => entry.role = Some(string(ctx, item, &where_)?.to_string()),
            "command" | "role" => {
                return Err(ctx.err(
                    k.span(),
                    format!(
                        "{where_}: only `kind = \"{EXTERNAL_KIND}\"` takes a `{}`",
                        k.get_ref()
                    ),
                ))
            }
            "restart" => {
                r.mode = match string(ctx, item, &where_)? {
                    "never" => RestartMode::Never,
                    "on-failure" => RestartMode::OnFailure,
                    "always" => RestartMode::Always,
                    other => {
                        return Err(ctx.err(
                            v.span(),
                            format!(
                                "{where_}: restart `{other}` is not a policy{}",
                                did_you_mean(other, ["never", "on-failure", "always"])
                            ),
                        ))
                    }
                }
            }
            "max_restarts" => r.max_restarts = number(ctx, item, &where_, 0.0, 1e6)? as u32,
            "restart_window_s" => {
                r.window = Duration::from_secs_f64(number(ctx, item, &where_, 0.001, 86400.0)?)
            }
            "backoff_initial_ms" => {
                r.backoff_initial =
                    Duration::from_secs_f64(number(ctx, item, &where_, 0.0, 60_000.0)? / 1e3)
            }
            "backoff_max_ms" => {
                r.backoff_max =
                    Duration::from_secs_f64(number(ctx, item, &where_, 0.0, 600_000.0)? / 1e3)
            }
            "params" if external => {
                for (pk, pv) in as_table(ctx, v, &format!("{where_}: params"))?.iter() {
                    let pname = pk.get_ref().as_ref();
                    let value = value_to_param(pv.get_ref()).ok_or_else(|| {
                        ctx.err(
                            pv.span(),
                            format!(
                                "{where_}: parameter `{pname}` must be a string, number or boolean"
                            ),
                        )
                    })?;
                    let value = match value {
                        // `{dir}` is the descriptor's folder, as in `command`.
                        ParamValue::Str(text) => {
                            let what = format!("{where_}: parameter `{pname}`");
                            ParamValue::Str(fill_dir(ctx, pv.span(), &what, &text)?)
                        }
                        other => other,
                    };
                    entry.params.0.insert(pname.to_string(), value);
                }
            }
            "params" => {
                let spec = spec.expect("a built-in kind has a spec");
                for (pk, pv) in as_table(ctx, v, &format!("{where_}: params"))?.iter() {
                    let pname = pk.get_ref().as_ref();
                    let pspec = spec
                        .params
                        .iter()
                        .find(|p| p.name == pname)
                        .ok_or_else(|| {
                            ctx.err(
                                pk.span(),
                                format!(
                                    "{where_}: unknown parameter `{pname}` for kind `{kind}`{}",
                                    did_you_mean(pname, spec.params.iter().map(|p| p.name))
                                ),
                            )
                        })?;
                    let raw = value_to_param(pv.get_ref()).ok_or_else(|| {
                        ctx.err(
                            pv.span(),
                            format!(
                                "{where_}: parameter `{pname}` must be {}, found {}",
                                pspec.kind.name(),
                                type_name(pv.get_ref())
                            ),
                        )
                    })?;
                    let mut value = coerce(pspec, raw).map_err(|e| {
                        ctx.err(pv.span(), format!("{where_}: parameter `{pname}`: {e}"))
                    })?;
                    if pspec.kind == ParamKind::Path {
                        value = relative_to_descriptor(ctx.file, value);
                    }
                    entry.params.0.insert(pname.to_string(), value);
                }
            }
            other => {
                let is_param = spec.is_some_and(|s| s.params.iter().any(|p| p.name == other));
                let hint = if is_param {
                    format!(", it is a parameter: put it under `[actors.{instance}.params]`")
                } else {
                    did_you_mean(other, ACTOR_KEYS)
                };
                return Err(ctx.err(k.span(), format!("{where_}: unknown key `{other}`{hint}")));
            }
        }
    }
    if entry.restart.backoff_max < entry.restart.backoff_initial {
        entry.restart.backoff_max = entry.restart.backoff_initial;
    }
    if external && entry.command.is_none() {
        return Err(ctx.err(
            name.span(),
            format!("{where_}: an external actor needs `command = [\"program\", \"arg\", ...]`"),
        ));
    }
    Ok(entry)
}

/// `text` with `{dir}` made the descriptor file's absolute folder; an
/// error, naming `what`, for a built-in descriptor, which has none.
fn fill_dir(
    ctx: &Ctx,
    span: std::ops::Range<usize>,
    what: &str,
    text: &str,
) -> Result<String, DescriptorError> {
    if !text.contains("{dir}") {
        return Ok(text.to_string());
    }
    let Some(dir) = ctx.file.parent().filter(|_| ctx.file.is_file()) else {
        let why = format!("{what}: `{{dir}}` stands for the descriptor's folder, and this descriptor is not a file");
        return Err(ctx.err(span, why));
    };
    let abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    Ok(text.replace("{dir}", &abs.display().to_string()))
}

/// An external actor's command: a non-empty array of non-empty strings.
/// `{dir}` in any of them is the descriptor's folder. A relative program
/// path with a `/` is taken relative to that folder, as path parameters
/// are; a bare name is looked up in PATH.
fn command(
    ctx: &Ctx,
    v: &Spanned<DeValue<'_>>,
    where_: &str,
) -> Result<Vec<String>, DescriptorError> {
    let bad = || {
        ctx.err(
            v.span(),
            format!("{where_}: `command` must be a non-empty array of non-empty strings"),
        )
    };
    let DeValue::Array(items) = v.get_ref() else {
        return Err(bad());
    };
    let mut argv = Vec::new();
    for item in items.iter() {
        match item.get_ref() {
            DeValue::String(s) if !s.is_empty() => argv.push(s.to_string()),
            _ => return Err(bad()),
        }
    }
    for arg in &mut argv {
        *arg = fill_dir(ctx, v.span(), where_, arg)?;
    }
    let Some(program) = argv.first_mut() else {
        return Err(bad());
    };
    if program.contains('/') {
        if let ParamValue::Str(abs) =
            relative_to_descriptor(ctx.file, ParamValue::Str(program.clone()))
        {
            *program = abs;
        }
    }
    Ok(argv)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn catalog() -> Vec<ActorSpec> {
        vec![ActorSpec {
            kind: "fusion",
            doc: "",
            params: vec![
                ParamSpec {
                    name: "voxel_size",
                    kind: ParamKind::Float,
                    default: ParamValue::Float(0.0075),
                    range: Some((1e-4, 0.1)),
                    doc: "",
                },
                ParamSpec {
                    name: "label",
                    kind: ParamKind::Str,
                    default: ParamValue::Str("x".into()),
                    range: None,
                    doc: "",
                },
            ],
        }]
    }

    #[test]
    fn dir_in_an_external_command_is_the_descriptor_s_folder() {
        let dir = std::env::temp_dir().join(format!("vantage-dir-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("py.toml");
        let text = "[actors.p]\nkind = \"external\"\ncommand = [\"{python}\", \"{dir}/a.py\", \"--in={dir}\"]\n\n[actors.p.params]\nfile = \"{dir}/b.json\"\n";
        std::fs::write(&file, text).unwrap();
        let desc = load(&file, &catalog()).unwrap();
        let folder = std::path::absolute(&dir).unwrap().display().to_string();
        let argv = desc.actors[0].command.clone().unwrap();
        assert_eq!(
            argv,
            vec![
                "{python}".to_string(),
                format!("{folder}/a.py"),
                format!("--in={folder}")
            ]
        );
        assert_eq!(
            desc.actors[0].params.string("file").unwrap(),
            format!("{folder}/b.json")
        );
        // Text that is no file has no folder to stand for.
        let e = parse(Path::new("builtin:x"), text, &catalog()).unwrap_err();
        assert!(e.to_string().contains("{dir}"), "{e}");
        std::fs::remove_dir_all(dir).ok();
    }

    fn err(text: &str) -> String {
        parse(Path::new("launch/t.toml"), text, &catalog())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn good_descriptor_fills_defaults_and_policy() {
        let d = parse(
            Path::new("t.toml"),
            "[run]\nclock = \"realtime\"\n[actors.fusion]\nrestart = \"always\"\nmax_restarts = 3\n[actors.fusion.params]\nvoxel_size = 0.01\n",
            &catalog(),
        )
        .unwrap();
        assert_eq!(d.clock, ClockMode::Realtime);
        let a = &d.actors[0];
        assert_eq!(a.restart.mode, RestartMode::Always);
        assert_eq!(a.restart.max_restarts, 3);
        assert_eq!(a.params.float("voxel_size").unwrap(), 0.01);
        assert_eq!(a.params.string("label").unwrap(), "x");
    }

    #[test]
    fn unknown_param_names_line_and_suggests() {
        let e = err("[actors.fusion]\nkind = \"fusion\"\n\n[actors.fusion.params]\nvoxel = 0.01\n");
        assert_eq!(
            e,
            "launch/t.toml:5: actor `fusion`: unknown parameter `voxel` for kind `fusion`, did you mean `voxel_size`?"
        );
    }

    #[test]
    fn unknown_actor_kind_suggests_nearest() {
        let e = err("[actors.a]\nkind = \"fuson\"\n");
        assert_eq!(
            e,
            "launch/t.toml:2: actor `a`: unknown actor kind `fuson`, did you mean `fusion`?"
        );
    }

    #[test]
    fn wrong_type_names_expected_type() {
        let e = err("[actors.fusion.params]\nvoxel_size = \"big\"\n");
        assert_eq!(
            e,
            "launch/t.toml:2: actor `fusion`: parameter `voxel_size`: expected a number, found the string \"big\""
        );
    }

    #[test]
    fn out_of_range_and_unknown_keys() {
        assert!(
            err("[actors.fusion.params]\nvoxel_size = 5.0\n").contains("outside the allowed range")
        );
        assert_eq!(
            err("[actors.fusion]\nrestrat = \"always\"\n"),
            "launch/t.toml:2: actor `fusion`: unknown key `restrat`, did you mean `restart`?"
        );
        assert_eq!(
            err("[actors.fusion]\nvoxel_size = 0.01\n"),
            "launch/t.toml:2: actor `fusion`: unknown key `voxel_size`, it is a parameter: put it under `[actors.fusion.params]`"
        );
        assert_eq!(
            err("[rn]\nclock = 1\n[actors.fusion]\n"),
            "launch/t.toml:1: unknown top-level key `rn`, did you mean `run`?"
        );
        assert_eq!(
            err("[run]\nclock = \"realtme\"\n[actors.fusion]\n"),
            "launch/t.toml:2: [run]: clock `realtme` is not a clock mode, did you mean `realtime`?"
        );
        assert!(err("[actors.fusion]\nrestart = \"sometimes\"\n")
            .contains("expected one of: never, on-failure, always"));
    }

    #[test]
    fn syntax_error_and_missing_file_and_empty() {
        let e = err("[actors.fusion\n");
        assert!(e.starts_with("launch/t.toml:1: not valid TOML"), "{e}");
        let e = load(Path::new("/nonexistent/x.toml"), &catalog())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("/nonexistent/x.toml: cannot read the descriptor"),
            "{e}"
        );
        assert!(err("[run]\n").contains("no actors"));
    }

    #[test]
    fn params_survive_json_round_trip_and_are_rechecked() {
        let spec = &catalog()[0];
        let mut p = Params::defaults(spec);
        p.0.insert("voxel_size".into(), ParamValue::Float(0.02));
        let back = Params::from_json(spec, &p.to_json()).unwrap();
        assert_eq!(back, p);
        assert!(Params::from_json(spec, "{\"voxel_size\": 9.0}").is_err());
        assert!(Params::from_json(spec, "{\"nope\": 1}").is_err());
    }
}
