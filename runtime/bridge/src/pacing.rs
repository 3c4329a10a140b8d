//! When the link looks for services that appeared or went, here and on the
//! other hosts: often while the hosts meet, rarely once they have, and then
//! between the dataflow's bursts.
//!
//! A discovery lists every service of the host's iceoryx2 system, about
//! 20 ms with the closed loop's 40, and samples wait for it: every 20 ms it
//! would cost a cloud 10 ms on average. The bridged topics' services live as
//! long as the bridge (it holds them), and their channels find a restarted
//! peer without a discovery, so once set up the link rarely has anything new
//! to find, unless the other host goes away and comes back.

use std::time::{Duration, Instant};

/// How often the link looks while the hosts find each other...
const MEETING_PERIOD: Duration = Duration::from_millis(20);

/// ... until a sample from another host has arrived and this long after
/// (the hosts' offers are then known: each announces all of its at once),
/// and at most [`MEETING_AT_MOST`]; after that, every [`SETTLED_PERIOD`].
const MEETING_FOR: Duration = Duration::from_millis(300);

/// See [`MEETING_FOR`].
const MEETING_AT_MOST: Duration = Duration::from_secs(5);

/// See [`MEETING_FOR`].
const SETTLED_PERIOD: Duration = Duration::from_secs(10);

/// Heartbeats cross every 100 ms: after this long without any sample the
/// other host is gone, stopped, restarting or not started yet...
const SILENT_AFTER: Duration = Duration::from_secs(1);

/// ... and the link looks this often, so that a host that starts late or
/// again (a new bridge, new offers) is met within a fraction of a second
/// rather than at the next settled discovery.
const SILENT_PERIOD: Duration = Duration::from_millis(250);

/// Once settled, a due discovery waits for the dataflow to pause: until no
/// sample but the hosts' heartbeats has arrived for this long. A cycle of
/// the closed loop arrives as a burst (the frame on one host; the grasp and
/// direction on the other) and then the arm moves for hundreds of
/// milliseconds, so a discovery lands between cycles instead of inside one
/// (on 2026-12-22 the slowest cycles of a realtime run across hosts came
/// every 10 s, with the discoveries).
const QUIET_BEFORE: Duration = Duration::from_millis(50);

/// A dataflow that never pauses (lockstep) still gets its discovery this
/// long after it was due.
const DEFERRED_AT_MOST: Duration = Duration::from_secs(20);

/// The link's discovery clock.
#[derive(Debug, Clone)]
pub(crate) struct Pacing {
    started: Instant,
    /// When a sample from another host first arrived.
    heard: Option<Instant>,
    /// When the link last looked (None: not yet).
    discovered: Option<Instant>,
    /// When a sample of the dataflow (not a heartbeat) last arrived.
    flowed: Option<Instant>,
    /// When any sample last arrived.
    arrived: Instant,
}

impl Pacing {
    pub(crate) fn new(now: Instant) -> Self {
        Self {
            started: now,
            heard: None,
            discovered: None,
            flowed: None,
            arrived: now,
        }
    }

    fn settled(&self, now: Instant) -> bool {
        now - self.started > MEETING_AT_MOST || self.heard.is_some_and(|t| now - t > MEETING_FOR)
    }

    fn period(&self, now: Instant) -> Duration {
        match (self.settled(now), now - self.arrived > SILENT_AFTER) {
            (false, _) => MEETING_PERIOD,
            (true, true) => SILENT_PERIOD,
            (true, false) => SETTLED_PERIOD,
        }
    }

    /// How long ago the next discovery fell due (None: not due yet).
    fn overdue(&self, now: Instant) -> Option<Duration> {
        let Some(last) = self.discovered else {
            return Some(Duration::ZERO);
        };
        (now - last).checked_sub(self.period(now))
    }

    fn quiet_for(&self, now: Instant) -> Duration {
        self.flowed.map_or(Duration::MAX, |t| now - t)
    }

    /// Whether the link should look now.
    pub(crate) fn should_discover(&self, now: Instant) -> bool {
        match self.overdue(now) {
            None => false,
            Some(_) if !self.settled(now) => true,
            Some(late) => self.quiet_for(now) >= QUIET_BEFORE || late >= DEFERRED_AT_MOST,
        }
    }

    /// The link looked.
    pub(crate) fn discovered(&mut self, now: Instant) {
        self.discovered = Some(now);
    }

    /// A round saw `any` samples arrive from other hosts, `dataflow` of
    /// them not heartbeats.
    pub(crate) fn arrived(&mut self, now: Instant, any: usize, dataflow: usize) {
        if any > 0 {
            self.heard.get_or_insert(now);
            self.arrived = now;
        }
        if dataflow > 0 {
            self.flowed = Some(now);
        }
    }

    /// How long the link may wait for samples before it looks again
    /// (at least 1 ms, so that a wait never spins).
    pub(crate) fn wait(&self, now: Instant) -> Duration {
        let wait = match (self.overdue(now), self.discovered) {
            (None, Some(last)) => self.period(now).saturating_sub(now - last),
            // Due (the first discovery always is): until the dataflow pauses.
            _ => QUIET_BEFORE.saturating_sub(self.quiet_for(now)),
        };
        wait.max(Duration::from_millis(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    /// Heartbeats every 100 ms from `from` to `to`, each round then looking
    /// as the link does; returns when the link looked.
    fn beats(p: &mut Pacing, t0: Instant, from: u64, to: u64) -> Vec<u64> {
        let mut looked = Vec::new();
        for t in (from..=to).step_by(10) {
            let now = t0 + ms(t);
            if p.should_discover(now) {
                p.discovered(now);
                looked.push(t);
            }
            if t % 100 == 0 {
                p.arrived(now, 1, 0);
            }
        }
        looked
    }

    #[test]
    fn it_looks_often_while_the_hosts_meet_then_every_ten_seconds() {
        let t0 = Instant::now();
        let mut p = Pacing::new(t0);
        assert!(p.should_discover(t0));
        p.discovered(t0);
        assert!(!p.should_discover(t0 + ms(19)));
        assert!(p.should_discover(t0 + ms(20)));
        p.discovered(t0 + ms(20));
        // Heard at 100 ms, so settled from 400 ms on.
        let looked = beats(&mut p, t0, 30, 25_000);
        let meeting: Vec<u64> = (40..=400).step_by(20).collect();
        let settled = [10_400, 20_400];
        assert_eq!(looked, [&meeting[..], &settled[..]].concat());
    }

    #[test]
    fn a_due_discovery_waits_for_the_dataflow_to_pause_but_not_for_ever() {
        let t0 = Instant::now();
        let mut p = Pacing::new(t0);
        p.arrived(t0, 1, 0);
        p.discovered(t0 + ms(6_000));
        // Due at 16 s; a frame came 10 ms before.
        p.arrived(t0 + ms(15_990), 1, 1);
        assert!(!p.should_discover(t0 + ms(16_000)));
        assert_eq!(p.wait(t0 + ms(16_000)), ms(40));
        assert!(p.should_discover(t0 + ms(16_040)));
        // A dataflow that never pauses: at most 20 s late.
        for t in (16_000..36_000).step_by(10) {
            p.arrived(t0 + ms(t), 1, 1);
            assert!(!p.should_discover(t0 + ms(t)), "looked at {t} ms");
        }
        p.arrived(t0 + ms(36_000), 1, 1);
        assert!(p.should_discover(t0 + ms(36_000)));
    }

    #[test]
    fn a_silent_host_is_looked_for_four_times_a_second() {
        let t0 = Instant::now();
        let mut p = Pacing::new(t0);
        p.arrived(t0, 1, 1);
        p.discovered(t0 + ms(6_000));
        p.arrived(t0 + ms(6_000), 1, 0);
        // Silent from 7 s on: the next look at 7 s, 250 ms after the last
        // one would have been, then every 250 ms.
        assert!(!p.should_discover(t0 + ms(6_900)));
        assert!(p.should_discover(t0 + ms(7_001)));
        p.discovered(t0 + ms(7_001));
        assert!(!p.should_discover(t0 + ms(7_200)));
        assert!(p.should_discover(t0 + ms(7_251)));
        assert_eq!(p.wait(t0 + ms(7_100)), ms(151));
    }
}
