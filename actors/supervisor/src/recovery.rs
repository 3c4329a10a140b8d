//! Recovery times: from an actor's death (or the fault that caused it) to
//! the restarted actor's first answer, read from the stage stamps that the
//! loop's messages carry (every actor stamps its stage with the shared
//! CLOCK_MONOTONIC), so the time is the restarted process's own. The
//! answer may be to a probe (`vantage_schemas::Probe`): the supervisor
//! probes a restarted stateless actor as soon as it is ready, since the loop
//! may not need it again until a move of seconds has ended.

use vantage_schemas::{Stage, Tag};
use vantage_shells::ActorKind;

/// Dead actors whose first answer after their restart is awaited.
#[derive(Debug, Default)]
pub struct Recoveries {
    waiting: Vec<(String, Stage, u64)>,
}

impl Recoveries {
    /// `actor` of `kind` died; its fault was at `since_ns` (CLOCK_MONOTONIC).
    pub fn died(&mut self, actor: &str, kind: Option<ActorKind>, since_ns: u64) {
        let Some(stage) = kind.and_then(ActorKind::stage) else {
            return;
        };
        self.waiting.retain(|(a, _, _)| a != actor);
        self.waiting.push((actor.to_string(), stage, since_ns));
    }

    /// The stage `actor` stamps, while its answer is awaited.
    pub fn awaited(&self, actor: &str) -> Option<Stage> {
        self.waiting
            .iter()
            .find(|(a, _, _)| a == actor)
            .map(|w| w.1)
    }

    /// Nanoseconds from `actor`'s fault to `now_ns`, when its answer is awaited.
    pub fn since(&self, actor: &str, now_ns: u64) -> Option<u64> {
        let fault = self.waiting.iter().find(|(a, _, _)| a == actor)?.2;
        Some(now_ns.saturating_sub(fault))
    }

    /// The recoveries a received message's stamps complete: (actor, ns).
    pub fn answered(&mut self, tag: &Tag) -> Vec<(String, u64)> {
        let mut done = Vec::new();
        self.waiting.retain(|(actor, stage, since)| {
            let stamp = tag.stamps_ns[*stage as usize];
            // A stamp from before the fault is the dead process's.
            let answered = stamp > *since;
            if answered {
                done.push((actor.clone(), stamp - since));
            }
            !answered
        });
        done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recovery_ends_at_the_restarted_actors_own_stamp() {
        let mut r = Recoveries::default();
        r.died("sensor", Some(ActorKind::Sensor), 1_000);
        r.died("policy", Some(ActorKind::Policy), 1_500);
        let mut tag = Tag::default();
        tag.stamps_ns[Stage::Capture as usize] = 900; // the dead sensor's frame
        assert!(r.answered(&tag).is_empty());
        tag.stamps_ns[Stage::Capture as usize] = 4_000;
        assert_eq!(r.answered(&tag), vec![("sensor".to_string(), 3_000)]);
        assert!(r.answered(&tag).is_empty(), "counted once");
        tag.stamps_ns[Stage::Policy as usize] = 2_000;
        assert_eq!(r.answered(&tag), vec![("policy".to_string(), 500)]);
    }
}
