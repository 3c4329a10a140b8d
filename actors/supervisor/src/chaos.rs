//! Fault injection: the `--chaos` spec and its kill schedule.
//!
//! `kill=NAME|random|each,every=DUR|at=DUR[,times=N][,signal=kill|stop]`
//! and `corrupt=sensor,rate=R`, clauses separated by `;`. Kills go through the
//! launcher, which then sees the death as it sees any other; `signal=stop`
//! freezes the actor instead (SIGSTOP), which the launcher notices by its
//! silent heartbeat.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use vantage_episode::Stream;
use vantage_runtime::descriptor::ParamValue;
use vantage_scene::rng::Rng;

/// Whom to kill.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KillTarget {
    /// This actor.
    Actor(String),
    /// An actor drawn at random for each kill.
    Random,
    /// Every actor in turn, in the descriptor's order.
    Each,
}

/// A parsed chaos spec.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChaosSpec {
    /// Whom to kill, if anyone.
    pub kill: Option<KillTarget>,
    /// Kill again this long after the previous kill was recovered from.
    pub every: Option<Duration>,
    /// The first kill this long after the start.
    pub at: Option<Duration>,
    /// Share of the sensor's clouds sent corrupt.
    pub corrupt_rate: f64,
    /// Freeze the actor (SIGSTOP) instead of killing it.
    pub freeze: bool,
    /// At most this many kills (none: no limit). A bounded number lets a
    /// run with long episodes finish however slow the machine: a killed
    /// actor's episode is replayed from its start.
    pub times: Option<u32>,
}

/// A chaos clause that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChaosError {
    /// An item that is not `key=value`.
    #[error("chaos `{0}`: expected key=value")]
    NotKeyValue(String),
    /// `kill=` names no actor of the descriptor.
    #[error("chaos kill={name}: no such actor (actors: {actors}, or random, or each in turn)")]
    NoSuchActor {
        /// The name given.
        name: String,
        /// The descriptor's actors, comma-separated.
        actors: String,
    },
    /// `corrupt=` names something other than the sensor.
    #[error("chaos corrupt={0}: only the sensor's clouds can be corrupted")]
    CorruptTarget(String),
    /// `every=` or `at=` is not a positive duration.
    #[error("chaos {key}: `{value}` is not a duration from 1ns to 86400s (e.g. 500ms, 2s)")]
    Duration {
        /// `every` or `at`.
        key: &'static str,
        /// The value given.
        value: String,
    },
    /// `rate=` is not a number from 0 to 1.
    #[error("chaos rate={0}: use a number from 0 to 1")]
    Rate(String),
    /// `signal=` other than kill or stop.
    #[error("chaos signal={0}: use kill (SIGKILL) or stop (SIGSTOP, a freeze)")]
    Signal(String),
    /// `times=` is not a whole number from 1 to [`MAX_TIMES`].
    #[error("chaos times={0}: use a whole number of kills from 1 to 1000000")]
    Times(String),
    /// A key chaos does not have.
    #[error("chaos: unknown key `{0}` (kill, every, at, times, signal, corrupt, rate)")]
    UnknownKey(String),
    /// A kill without a time.
    #[error("chaos `{0}`: kill needs every=DUR or at=DUR")]
    KillWithoutTime(String),
    /// `times=` in a clause that kills nothing.
    #[error("chaos `{0}`: times=N counts kills, and the clause has no kill=...")]
    TimesWithoutKill(String),
    /// A clause that neither kills nor corrupts.
    #[error("chaos `{0}`: needs kill=... or corrupt=...")]
    NothingToDo(String),
}

/// The most kills `times=` takes.
pub const MAX_TIMES: u32 = 1_000_000;

/// The longest duration a chaos clause takes: a day.
pub const MAX_DURATION_S: f64 = 86_400.0;

/// A positive duration such as `500ms` or `2s` (a bare number is seconds),
/// at most [`MAX_DURATION_S`].
pub fn duration(s: &str) -> Option<Duration> {
    let s = s.trim();
    let (num, scale) = if let Some(v) = s.strip_suffix("ms") {
        (v, 1e-3)
    } else if let Some(v) = s.strip_suffix('s') {
        (v, 1.0)
    } else {
        (s, 1.0)
    };
    let v: f64 = num.parse().ok()?;
    let secs = v * scale;
    (secs.is_finite() && secs > 0.0 && secs <= MAX_DURATION_S)
        .then(|| Duration::from_secs_f64(secs))
}

impl ChaosSpec {
    /// Parses `spec` against the descriptor's actor names.
    pub fn parse(spec: &str, actors: &[String]) -> Result<ChaosSpec, ChaosError> {
        let mut c = ChaosSpec::default();
        for clause in spec.split(';').filter(|c| !c.trim().is_empty()) {
            c.clause(clause, actors)?;
        }
        Ok(c)
    }

    fn clause(&mut self, clause: &str, actors: &[String]) -> Result<(), ChaosError> {
        let (mut kills, mut corrupts, mut counts) = (false, false, false);
        for kv in clause.split(',') {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| ChaosError::NotKeyValue(kv.to_string()))?;
            let (k, v) = (k.trim(), v.trim());
            let when = |key| {
                duration(v).ok_or_else(|| ChaosError::Duration {
                    key,
                    value: v.to_string(),
                })
            };
            match k {
                "kill" => {
                    self.kill = Some(match v {
                        "random" => KillTarget::Random,
                        "each" => KillTarget::Each,
                        name if actors.iter().any(|a| a == name) => {
                            KillTarget::Actor(name.to_string())
                        }
                        _ => {
                            return Err(ChaosError::NoSuchActor {
                                name: v.to_string(),
                                actors: actors.join(", "),
                            })
                        }
                    });
                    kills = true;
                }
                "corrupt" if v == "sensor" => corrupts = true,
                "corrupt" => return Err(ChaosError::CorruptTarget(v.to_string())),
                "every" => self.every = Some(when("every")?),
                "signal" => {
                    self.freeze = match v {
                        "kill" => false,
                        "stop" => true,
                        _ => return Err(ChaosError::Signal(v.to_string())),
                    }
                }
                "at" => self.at = Some(when("at")?),
                "times" => {
                    counts = true;
                    let n = v
                        .parse::<u32>()
                        .ok()
                        .filter(|n| (1..=MAX_TIMES).contains(n));
                    self.times = Some(n.ok_or_else(|| ChaosError::Times(v.to_string()))?);
                }
                "rate" => {
                    let r = v.parse::<f64>().ok().filter(|r| (0.0..=1.0).contains(r));
                    self.corrupt_rate = r.ok_or_else(|| ChaosError::Rate(v.to_string()))?;
                }
                other => return Err(ChaosError::UnknownKey(other.to_string())),
            }
        }
        if kills && self.every.is_none() && self.at.is_none() {
            return Err(ChaosError::KillWithoutTime(clause.to_string()));
        }
        if !kills && !corrupts {
            return Err(ChaosError::NothingToDo(clause.to_string()));
        }
        if counts && !kills {
            return Err(ChaosError::TimesWithoutKill(clause.to_string()));
        }
        if corrupts && self.corrupt_rate == 0.0 {
            // Without a rate the clause would corrupt nothing.
            return Err(ChaosError::Rate("(missing)".to_string()));
        }
        Ok(())
    }
}

/// A descriptor's `[chaos]` table as a spec string.
pub fn from_table(table: &BTreeMap<String, ParamValue>) -> String {
    table
        .iter()
        .map(|(k, v)| match v {
            ParamValue::Str(s) => format!("{k}={s}"),
            ParamValue::Int(i) => format!("{k}={i}"),
            ParamValue::Float(f) => format!("{k}={f}"),
            ParamValue::Bool(b) => format!("{k}={b}"),
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// When to kill whom. The next kill is scheduled only once the previous one
/// was recovered from, so that every kill is followed by progress.
#[derive(Debug)]
pub struct KillSchedule {
    spec: ChaosSpec,
    actors: Vec<String>,
    next: Option<Instant>,
    awaiting_recovery: bool,
    rng: Rng,
    kills: usize,
}

impl KillSchedule {
    /// The schedule of `spec` over `actors`, starting at `t0`; random targets
    /// are drawn from the run seed's chaos stream.
    pub fn new(spec: &ChaosSpec, actors: Vec<String>, seed: u64, t0: Instant) -> Self {
        Self {
            next: spec
                .kill
                .as_ref()
                .and(spec.at.or(spec.every))
                .map(|d| t0 + d),
            spec: spec.clone(),
            actors,
            awaiting_recovery: false,
            rng: Stream::Chaos.rng(seed),
            kills: 0,
        }
    }

    /// The actor to kill now, if a kill is due.
    pub fn due(&mut self, now: Instant) -> Option<String> {
        if self.next.is_none_or(|t| now < t) || self.actors.is_empty() {
            return None;
        }
        if self.spec.times.is_some_and(|n| self.kills >= n as usize) {
            self.next = None;
            return None;
        }
        self.next = None;
        self.awaiting_recovery = self.spec.every.is_some();
        self.kills += 1;
        match self.spec.kill.as_ref()? {
            KillTarget::Actor(name) => Some(name.clone()),
            KillTarget::Random => Some(self.actors[self.rng.below(self.actors.len())].clone()),
            KillTarget::Each => Some(self.actors[(self.kills - 1) % self.actors.len()].clone()),
        }
    }

    /// The loop made progress with no actor down: schedule the next kill.
    pub fn progressed(&mut self, now: Instant) {
        if std::mem::take(&mut self.awaiting_recovery) {
            self.next = self.spec.every.map(|d| now + d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn actors() -> Vec<String> {
        ["motion", "sensor", "fusion"].map(String::from).to_vec()
    }

    #[test]
    fn specs_parse_and_bad_ones_say_what_is_wrong() {
        let c =
            ChaosSpec::parse("kill=each,every=50ms;corrupt=sensor,rate=0.3", &actors()).unwrap();
        assert_eq!(c.kill, Some(KillTarget::Each));
        assert_eq!(c.every, Some(Duration::from_millis(50)));
        assert_eq!(c.corrupt_rate, 0.3);
        for (spec, says) in [
            (
                "kill=arm,every=1s",
                "no such actor (actors: motion, sensor, fusion",
            ),
            ("kill=sensor", "kill needs every=DUR or at=DUR"),
            ("corrupt=fusion", "only the sensor's clouds"),
            ("rate=2", "use a number from 0 to 1"),
            ("every=-1s", "not a duration from 1ns to 86400s"),
            (
                "kill=fusion,every=99999999999999999999s",
                "not a duration from 1ns to 86400s",
            ),
            ("kill=fusion,every=nans", "not a duration"),
            ("kil=sensor", "unknown key `kil`"),
            (
                "kill=fusion,every=1s,times=0",
                "times=0: use a whole number",
            ),
            (
                "kill=fusion,every=1s,times=2.5",
                "times=2.5: use a whole number",
            ),
            ("every=1s", "needs kill=... or corrupt=..."),
        ] {
            let e = ChaosSpec::parse(spec, &actors()).unwrap_err().to_string();
            assert!(e.contains(says), "{spec}: {e}");
        }
    }

    #[test]
    fn kills_come_in_turn_and_each_waits_for_progress() {
        let spec = ChaosSpec::parse("kill=each,every=10ms", &actors()).unwrap();
        let t0 = Instant::now();
        let mut s = KillSchedule::new(&spec, actors(), 1, t0);
        assert_eq!(s.due(t0), None, "not before `every`");
        let t1 = t0 + Duration::from_millis(10);
        assert_eq!(s.due(t1).as_deref(), Some("motion"));
        assert_eq!(s.due(t1 + Duration::from_secs(1)), None, "no progress yet");
        s.progressed(t1 + Duration::from_secs(1));
        let t2 = t1 + Duration::from_millis(1010);
        assert_eq!(s.due(t2).as_deref(), Some("sensor"));
    }

    #[test]
    fn times_bounds_the_number_of_kills() {
        let spec = ChaosSpec::parse("kill=fusion,every=10ms,times=2", &actors()).unwrap();
        let t0 = Instant::now();
        let mut s = KillSchedule::new(&spec, actors(), 1, t0);
        let mut t = t0;
        let mut kills = 0;
        for _ in 0..10 {
            t += Duration::from_millis(20);
            kills += usize::from(s.due(t).is_some());
            s.progressed(t);
        }
        assert_eq!(kills, 2);
    }

    #[test]
    fn a_one_off_kill_at_a_time_happens_once() {
        let spec = ChaosSpec::parse("kill=fusion,at=1s", &actors()).unwrap();
        let t0 = Instant::now();
        let mut s = KillSchedule::new(&spec, actors(), 1, t0);
        let t = t0 + Duration::from_secs(2);
        assert_eq!(s.due(t).as_deref(), Some("fusion"));
        s.progressed(t);
        assert_eq!(s.due(t + Duration::from_secs(60)), None);
    }
}
