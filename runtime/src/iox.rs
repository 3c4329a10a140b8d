//! iceoryx2 set-up shared by every process: one configuration, run-scoped
//! service names, node creation and the clean-up of what dead processes left.

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use std::fmt;
use std::sync::OnceLock;

/// Root of all service names: `vantage/<run>/<topic>`.
pub const SERVICE_ROOT: &str = "vantage";

/// A run id that cannot name shared-memory services.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunIdError {
    /// Empty or longer than 32 characters.
    Length {
        /// The id as given.
        name: String,
        /// Its length in bytes.
        len: usize,
    },
    /// A character other than a letter, digit, `-` or `_`.
    Character {
        /// The id as given.
        name: String,
        /// The first character that is not allowed.
        character: char,
    },
}

impl fmt::Display for RunIdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunIdError::Length { name, len } => {
                write!(
                    f,
                    "run id `{name}` must have 1 to 32 characters, it has {len}"
                )
            }
            RunIdError::Character { name, character } => write!(
                f,
                "run id `{name}` has `{character}`: use letters, digits, `-` and `_` only"
            ),
        }
    }
}

impl std::error::Error for RunIdError {}

/// Identifies one run. Every service of a run is named under it, so two runs on
/// one machine never cross-talk and one run's leftovers can be found.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

impl RunId {
    /// A run id from a user-given name: letters, digits, `-` and `_` only, at most 32.
    pub fn new(name: &str) -> Result<Self, RunIdError> {
        if name.is_empty() || name.len() > 32 {
            return Err(RunIdError::Length {
                name: name.to_string(),
                len: name.len(),
            });
        }
        if let Some(c) = name
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
        {
            return Err(RunIdError::Character {
                name: name.to_string(),
                character: c,
            });
        }
        Ok(Self(name.to_string()))
    }

    /// A fresh id, unique on this machine: pid and start time.
    pub fn generate() -> Self {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_micros())
            .unwrap_or(0);
        Self(format!("r{:x}-{:x}", std::process::id(), now & 0xffff_ffff))
    }

    /// The id as given, as it appears in service names.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// A numeric form for message headers (FNV-1a of the id).
    pub fn as_u64(&self) -> u64 {
        self.0.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }

    /// The full service name of `topic` in this run.
    pub fn service(&self, topic: &str) -> String {
        format!("{SERVICE_ROOT}/{}/{topic}", self.0)
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The iceoryx2 configuration every vantage process uses.
pub fn config() -> &'static Config {
    static CONFIG: OnceLock<Config> = OnceLock::new();
    CONFIG.get_or_init(|| {
        // iceoryx2 logs a warning when it finds no config file; vantage sets
        // everything it needs here, so only errors are worth showing.
        // VANTAGE_IOX_LOG=info|debug|trace brings the rest back.
        let level = match std::env::var("VANTAGE_IOX_LOG").as_deref() {
            Ok("trace") => LogLevel::Trace,
            Ok("debug") => LogLevel::Debug,
            Ok("info") => LogLevel::Info,
            Ok("warn") => LogLevel::Warn,
            _ => LogLevel::Error,
        };
        set_log_level(level);
        // Every process that opens shared memory rescues itself from a wait
        // on a file a killed process never finished (crate::unfinished).
        crate::unfinished::watch();
        config_for(&crate::private::prefix(), &crate::private::root())
    })
}

/// An iceoryx2 configuration whose files are named with `prefix` and whose
/// root folder is `root`. [`config`] is this user's; a test or a separate
/// instance (`VANTAGE_IOX_PREFIX`, `VANTAGE_IOX_ROOT`) looks at another.
pub fn config_for(prefix: &str, root: &std::path::Path) -> Config {
    let mut config = Config::default();
    // A per-user prefix and root (crate::private): no other user's
    // vantage, nor any other iceoryx2 application, shares these files.
    if let Ok(prefix) = FileName::new(prefix.as_bytes()) {
        config.global.prefix = prefix;
    }
    let root = format!("{}/", root.display());
    if let Ok(root) = iceoryx2::prelude::Path::new(root.as_bytes()) {
        config.global.set_root_path(&root);
    }
    config
}

/// Errors from setting up iceoryx2 entities: the service or node they
/// concern and iceoryx2's own error as the source.
#[derive(Debug)]
pub struct IoxError {
    /// What was being set up (`opening topic \`run/frame\``).
    pub what: String,
    /// iceoryx2's error.
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

impl fmt::Display for IoxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.what, self.source)
    }
}

impl std::error::Error for IoxError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(self.source.as_ref())
    }
}

impl IoxError {
    /// `what` failed because of `source`.
    pub fn new(
        what: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        Self {
            what: what.into(),
            source: Box::new(source),
        }
    }
}

/// A vantage process's iceoryx2 node.
pub type IoxNode = Node<ipc::Service>;

/// Creates this process's node. Its name is the actor name, which makes dead
/// nodes attributable in logs. iceoryx2's own signal handling is off: the actor
/// loop and the launcher install theirs.
pub fn node(name: &str) -> Result<IoxNode, IoxError> {
    crate::private::ensure()?;
    let node_name =
        NodeName::new(name).map_err(|e| IoxError::new(format!("node name `{name}`"), e))?;
    let create = || {
        NodeBuilder::new()
            .name(&node_name)
            .config(config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
    };
    let node = match create() {
        Err(iceoryx2::node::NodeCreationFailure::UnableToGenerateUniqueNodeId) => {
            // Garbage in the management segment: remove it and try once more.
            for path in crate::private::remove_management() {
                eprintln!("{}: a damaged management segment; removed", path.display());
            }
            create()
        }
        other => other,
    }
    .map_err(|e| IoxError::new(format!("creating node `{name}`"), e))?;
    crate::private::seal_management();
    Ok(node)
}

/// The iceoryx2 service name for the full name `name` (see [`RunId::service`]).
pub fn service_name(name: &str) -> Result<ServiceName, IoxError> {
    ServiceName::new(name).map_err(|e| IoxError::new(format!("service name `{name}`"), e))
}

/// What [`remove_dead_nodes`] found and did.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct CleanupReport {
    /// Names and pids of dead nodes whose resources were removed.
    pub removed: Vec<(String, u32)>,
    /// Dead nodes whose resources could not be removed yet (another process
    /// was cleaning them at the same time, or permissions).
    pub failed: Vec<(String, u32)>,
}

/// Finds every dead vantage node (its process is gone: SIGKILL, crash) and
/// removes its stale iceoryx2 resources, so a restarted actor can open its
/// services again. Safe while other runs are alive: only dead nodes are touched.
pub fn remove_dead_nodes() -> Result<CleanupReport, IoxError> {
    // A dead node's clean-up opens its services' storages; an empty one
    // would hold it for ever (crate::unfinished).
    crate::unfinished::remove_unfinished_storage();
    let mut report = CleanupReport::default();
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(config(), |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IoxError::new("listing iceoryx2 nodes", e))?;
    for view in dead {
        let (name, pid) = view
            .details()
            .as_ref()
            .map(|d| (d.name().to_string(), d.process_id().value() as u32))
            .unwrap_or_else(|| ("<unnamed>".to_string(), 0));
        match view.try_remove_stale_resources() {
            Ok(()) => report.removed.push((name, pid)),
            Err(_) => report.failed.push((name, pid)),
        }
    }
    Ok(report)
}

/// Names of every vantage service that exists now (all runs), each once.
pub fn list_services() -> Result<Vec<String>, IoxError> {
    list_services_in(config())
}

/// [`list_services`] under another configuration ([`config_for`]).
pub fn list_services_in(config: &Config) -> Result<Vec<String>, IoxError> {
    crate::unfinished::remove_unfinished_of(&config.global.prefix.to_string());
    let mut names = Vec::new();
    ipc::Service::list(config, |details| {
        names.push(details.static_details.name().to_string());
        CallbackProgression::Continue
    })
    .map_err(|e| IoxError::new("listing iceoryx2 services", e))?;
    names.sort();
    names.dedup();
    Ok(names)
}

/// Whether another living process uses a service of `run` (the run is going on).
pub fn run_is_live(run: &RunId) -> Result<bool, IoxError> {
    let prefix = format!("{SERVICE_ROOT}/{run}/");
    let mut live = false;
    ipc::Service::list(config(), |details| {
        let ours = details
            .static_details
            .name()
            .to_string()
            .starts_with(&prefix);
        // This process's own nodes do not count: a host's bridge holds
        // the run's bridged topics before its launcher starts.
        let me = std::process::id();
        let others = |n: &NodeState<ipc::Service>| match n {
            NodeState::Alive(view) => view
                .details()
                .as_ref()
                .is_none_or(|d| d.process_id().value() as u32 != me),
            _ => false,
        };
        let used = details
            .dynamic_details
            .as_ref()
            .is_some_and(|d| d.nodes.iter().any(others));
        live |= ours && used;
        CallbackProgression::Continue
    })
    .map_err(|e| IoxError::new("listing services", e))?;
    Ok(live)
}

/// Of `services` (full name, whether a living node has it open), the
/// indices of the orphans: vantage's, of runs other than `keep`, and of runs
/// none of whose services has a living node.
fn orphans(services: &[(String, bool)], keep: Option<&RunId>) -> Vec<usize> {
    let run_of = |name: &str| name.split('/').nth(1).unwrap_or("").to_string();
    let alive_runs: std::collections::BTreeSet<String> = services
        .iter()
        .filter(|(_, alive)| *alive)
        .map(|(name, _)| run_of(name))
        .collect();
    let ours = |name: &str| keep.is_some_and(|run| run_of(name) == run.as_str());
    (0..services.len())
        .filter(|&i| {
            let (name, alive) = &services[i];
            !alive
                && !ours(name)
                && name.starts_with(&format!("{SERVICE_ROOT}/"))
                && !alive_runs.contains(&run_of(name))
        })
        .collect()
}

/// Services of runs other than `keep` that no living node uses any more, and
/// their removal: what an earlier run that was killed before it could clean up
/// left behind. Returns the names removed.
///
/// A run counts as alive while any of its services has a living node: a
/// service it is creating right now has no node registered yet, and removing
/// it would leave its publisher and its subscribers on two different
/// services of one name (a run in CI lost every execution report so).
pub fn remove_orphan_services(
    node: &Node<ipc::Service>,
    keep: Option<&RunId>,
) -> Result<Vec<String>, IoxError> {
    crate::unfinished::remove_unfinished_storage();
    let (mut names, mut listed) = (Vec::new(), Vec::new());
    ipc::Service::list(config(), |details| {
        let alive = details.dynamic_details.as_ref().is_some_and(|d| {
            d.nodes
                .iter()
                .any(|n| matches!(n, NodeState::Alive(_) | NodeState::Inaccessible(_)))
        });
        use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as Static;
        let pattern = match details.static_details.messaging_pattern() {
            Static::PublishSubscribe(_) => Some(MessagingPattern::PublishSubscribe),
            Static::Event(_) => Some(MessagingPattern::Event),
            Static::RequestResponse(_) => Some(MessagingPattern::RequestResponse),
            // vantage creates no other kind of service.
            _ => None,
        };
        if let Some(pattern) = pattern {
            names.push((details.static_details.name().to_string(), alive));
            listed.push((*details.static_details.name(), pattern));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IoxError::new("listing iceoryx2 services", e))?;
    let mut removed = Vec::new();
    for (name, pattern) in orphans(&names, keep).into_iter().map(|i| &listed[i]) {
        // SAFETY (iceoryx2's contract for force removal): no living node uses
        // the service; we checked that its node list holds no alive node.
        let result = unsafe { node.force_remove_service(name, *pattern) };
        if let Ok(true) = result {
            removed.push(name.to_string());
        }
    }
    removed.sort();
    removed.dedup();
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_service_of_a_living_run_is_no_orphan_even_without_a_node() {
        let s = |name: &str, alive: bool| (name.to_string(), alive);
        let services = [
            // Run a lives: its `executed` is being created (no node yet).
            s("vantage/a/request", true),
            s("vantage/a/executed", false),
            // Run b was killed: every service is without a living node.
            s("vantage/b/request", false),
            s("vantage/b/frame", false),
            // Ours, and not vantage's: never touched.
            s("vantage/me/frame", false),
            s("other/x", false),
        ];
        let me = RunId::new("me").unwrap();
        assert_eq!(
            orphans(&services, Some(&me)),
            vec![2, 3],
            "run b's request and frame"
        );
    }
}
