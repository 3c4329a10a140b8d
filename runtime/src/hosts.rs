//! A descriptor's `[hosts.NAME]` tables: which host runs which actors, and
//! how the hosts' bridges reach each other.
//!
//! ```toml
//! [hosts.robot]
//! actors = ["supervisor", "motion", "sensor"]
//! listen = ["tcp/127.0.0.1:7447"]
//! [hosts.compute]
//! actors = ["fusion", "grasp", "encoder", "policy"]
//! connect = ["tcp/127.0.0.1:7447"]
//! ```
//!
//! A descriptor without hosts is one host, as before. With hosts, every
//! actor is on exactly one, and so is the supervisor (the name
//! [`SUPERVISOR`]).

use crate::descriptor::{as_table, string, type_name, Ctx, DescriptorError, Entry};
use toml::de::DeValue;
use toml::Spanned;

/// The name that places the supervisor in a host's `actors`.
pub const SUPERVISOR: &str = "supervisor";

const HOST_KEYS: [&str; 5] = ["actors", "listen", "connect", "scouting", "domain"];

/// One host of a dataflow across hosts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostEntry {
    /// The table's name, as `vantage run --host NAME` names it.
    pub name: String,
    /// The actors it runs, in the descriptor's order ([`SUPERVISOR`] not among them).
    pub actors: Vec<String>,
    /// Whether the supervisor runs here.
    pub supervisor: bool,
    /// Zenoh locators its bridge listens on.
    pub listen: Vec<String>,
    /// Zenoh locators of other hosts its bridge connects to.
    pub connect: Vec<String>,
    /// Multicast scouting for peers (off unless set).
    pub scouting: bool,
    /// An iceoryx2 domain of its own on its machine (several hosts on one
    /// machine, each apart as on machines of their own).
    pub domain: Option<String>,
    /// The line of its table, for messages.
    pub line: usize,
}

fn strings(ctx: &Ctx, (k, v): Entry, where_: &str) -> Result<Vec<String>, DescriptorError> {
    let bad = || {
        ctx.err(
            v.span(),
            format!(
                "{where_}: `{}` must be an array of strings, found {}",
                k.get_ref(),
                type_name(v.get_ref())
            ),
        )
    };
    let DeValue::Array(items) = v.get_ref() else {
        return Err(bad());
    };
    items
        .iter()
        .map(|item| item.get_ref().as_str().map(str::to_string).ok_or_else(bad))
        .collect()
}

fn parse_host(
    ctx: &Ctx,
    name: &Spanned<std::borrow::Cow<'_, str>>,
    body: &Spanned<DeValue<'_>>,
) -> Result<HostEntry, DescriptorError> {
    let where_ = format!("[hosts.{}]", name.get_ref());
    let valid = |s: &str| {
        !s.is_empty() && s.len() <= 16 && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
    };
    if !valid(name.get_ref()) {
        return Err(ctx.err(
            name.span(),
            format!("{where_}: host names have 1 to 16 letters, digits and `-`"),
        ));
    }
    let mut host = HostEntry {
        name: name.get_ref().to_string(),
        actors: Vec::new(),
        supervisor: false,
        listen: Vec::new(),
        connect: Vec::new(),
        scouting: false,
        domain: None,
        line: ctx.line_of(name.span().start),
    };
    for entry in as_table(ctx, body, &where_)?.iter() {
        let (k, v) = entry;
        match k.get_ref().as_ref() {
            "actors" => host.actors = strings(ctx, entry, &where_)?,
            "listen" => host.listen = strings(ctx, entry, &where_)?,
            "connect" => host.connect = strings(ctx, entry, &where_)?,
            "scouting" => {
                host.scouting = v.get_ref().as_bool().ok_or_else(|| {
                    ctx.err(
                        v.span(),
                        format!("{where_}: `scouting` must be true or false"),
                    )
                })?
            }
            "domain" => {
                let domain = string(ctx, entry, &where_)?;
                if !valid(domain) {
                    return Err(ctx.err(
                        v.span(),
                        format!("{where_}: `domain` has 1 to 16 letters, digits and `-`"),
                    ));
                }
                host.domain = Some(domain.to_string());
            }
            other => {
                return Err(ctx.err(
                    k.span(),
                    format!(
                        "{where_}: unknown key `{other}`{}",
                        crate::descriptor::did_you_mean(other, HOST_KEYS)
                    ),
                ))
            }
        }
    }
    if host.listen.is_empty() && host.connect.is_empty() && !host.scouting {
        return Err(ctx.err(
            name.span(),
            format!("{where_}: give `listen` or `connect` endpoints (e.g. listen = [\"tcp/127.0.0.1:7447\"]): a host must reach the others"),
        ));
    }
    host.supervisor = host.actors.iter().any(|a| a == SUPERVISOR);
    host.actors.retain(|a| a != SUPERVISOR);
    Ok(host)
}

/// Parses the `[hosts]` table.
pub(crate) fn parse(
    ctx: &Ctx,
    value: &Spanned<DeValue<'_>>,
) -> Result<Vec<HostEntry>, DescriptorError> {
    as_table(ctx, value, "[hosts]")?
        .iter()
        .map(|(name, body)| parse_host(ctx, name, body))
        .collect()
}

/// Checks the hosts against the actors: each actor on exactly one host,
/// no unknown actor, one supervisor, no two hosts in one domain.
pub(crate) fn check(
    ctx: &Ctx,
    hosts: &[HostEntry],
    actors: &[crate::descriptor::ActorEntry],
) -> Result<(), DescriptorError> {
    if hosts.is_empty() {
        return Ok(());
    }
    let at = |line: usize, message: String| DescriptorError {
        file: ctx.file.to_path_buf(),
        line,
        message,
    };
    let names: Vec<&str> = actors.iter().map(|a| a.name.as_str()).collect();
    for host in hosts {
        for actor in &host.actors {
            if !names.contains(&actor.as_str()) {
                let known = names.iter().copied().chain([SUPERVISOR]);
                return Err(at(
                    host.line,
                    format!(
                        "[hosts.{}]: no actor `{actor}`{}",
                        host.name,
                        crate::descriptor::did_you_mean(actor, known)
                    ),
                ));
            }
        }
    }
    for actor in &names {
        let on: Vec<&str> = hosts
            .iter()
            .filter(|h| h.actors.iter().any(|a| a == actor))
            .map(|h| h.name.as_str())
            .collect();
        match on.as_slice() {
            [_] => {}
            [] => {
                return Err(at(
                    0,
                    format!(
                        "[hosts]: actor `{actor}` is on no host: add it to one host's `actors`"
                    ),
                ))
            }
            many => {
                return Err(at(
                    0,
                    format!(
                        "[hosts]: actor `{actor}` is on {} hosts ({}): put it on one",
                        many.len(),
                        many.join(", ")
                    ),
                ))
            }
        }
    }
    let supervisors: Vec<&str> = hosts
        .iter()
        .filter(|h| h.supervisor)
        .map(|h| h.name.as_str())
        .collect();
    if supervisors.len() != 1 {
        return Err(at(
            0,
            format!(
                "[hosts]: exactly one host runs the `{SUPERVISOR}` (in its `actors`); {} do ({})",
                supervisors.len(),
                supervisors.join(", ")
            ),
        ));
    }
    for (i, a) in hosts.iter().enumerate() {
        if let Some(b) = hosts[..i]
            .iter()
            .find(|b| b.domain.is_some() && b.domain == a.domain)
        {
            return Err(at(
                a.line,
                format!(
                    "[hosts.{}]: domain `{}` is host `{}`'s too: each host needs its own",
                    a.name,
                    a.domain.as_deref().unwrap_or(""),
                    b.name
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::descriptor::{parse, ActorSpec};
    use std::path::Path;

    fn catalog() -> Vec<ActorSpec> {
        ["a", "b"]
            .map(|kind| ActorSpec {
                kind,
                doc: "",
                params: vec![],
            })
            .to_vec()
    }

    fn parsed(hosts: &str) -> Result<Vec<super::HostEntry>, String> {
        let text = format!("[actors.a]\n[actors.b]\n{hosts}");
        parse(Path::new("h.toml"), &text, &catalog())
            .map(|d| d.hosts)
            .map_err(|e| e.to_string())
    }

    const TWO: &str = "[hosts.one]\nactors = [\"supervisor\", \"a\"]\nlisten = [\"tcp/127.0.0.1:7447\"]\n[hosts.two]\nactors = [\"b\"]\nconnect = [\"tcp/127.0.0.1:7447\"]\n";

    #[test]
    fn hosts_place_every_actor_and_the_supervisor_once() {
        let hosts = parsed(TWO).unwrap();
        assert_eq!(hosts.len(), 2);
        assert!(hosts[0].supervisor && !hosts[1].supervisor);
        assert_eq!(hosts[0].actors, vec!["a"]);
        assert_eq!(hosts[1].connect, vec!["tcp/127.0.0.1:7447"]);
        assert!(parsed("").unwrap().is_empty(), "no hosts: one host");
    }

    #[test]
    fn a_misplaced_actor_or_supervisor_is_refused_with_its_line() {
        let nowhere = TWO.replace("actors = [\"b\"]", "actors = []");
        let e = parsed(&nowhere).unwrap_err();
        assert!(e.contains("actor `b` is on no host"), "{e}");
        let twice = TWO.replace("actors = [\"b\"]", "actors = [\"b\", \"a\"]");
        assert!(parsed(&twice)
            .unwrap_err()
            .contains("actor `a` is on 2 hosts"));
        let typo = TWO.replace("actors = [\"b\"]", "actors = [\"bb\"]");
        let e = parsed(&typo).unwrap_err();
        assert!(
            e.contains("h.toml:6") && e.contains("no actor `bb`, did you mean `b`?"),
            "{e}"
        );
        let no_supervisor = TWO.replace("\"supervisor\", ", "");
        assert!(parsed(&no_supervisor)
            .unwrap_err()
            .contains("exactly one host runs the `supervisor`"));
        let deaf = TWO.replace("connect = [\"tcp/127.0.0.1:7447\"]\n", "");
        assert!(parsed(&deaf)
            .unwrap_err()
            .contains("give `listen` or `connect`"));
        let key = TWO.replace("listen =", "lisen =");
        assert!(parsed(&key).unwrap_err().contains("did you mean `listen`"));
        let same = TWO
            .replace("[hosts.two]\n", "[hosts.two]\ndomain = \"d\"\n")
            .replace("[hosts.one]\n", "[hosts.one]\ndomain = \"d\"\n");
        assert!(parsed(&same)
            .unwrap_err()
            .contains("domain `d` is host `one`'s too"));
    }
}
