//! The named random streams of an episode.
//!
//! Every random draw of an episode comes from a stream named by the trial's
//! seed and what the draw is for (and the cycle), not from one sequential
//! generator: an actor process reproduces its own share of the draws from
//! the message's (seed, cycle) alone, also after a restart, and the closed
//! loop in lockstep equals the in-process evaluator bit for bit.

use vantage_scene::rng::Rng;

/// What a stream of draws is for. The ids are part of the reproducibility
/// contract: changing one changes every result for a seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The object's pose on the table.
    Pose,
    /// The initial view on the sphere.
    InitialView,
    /// The depth noise of frame `frame` (0 = the initial view).
    Noise {
        /// The frame's index in the episode.
        frame: usize,
    },
    /// The replacement draw when move `k` (0-based) is refused.
    Replace {
        /// The move's index.
        k: usize,
    },
    /// A method's own draws at move `k` (the random baseline).
    Method {
        /// The move's index.
        k: usize,
    },
    /// Labelling: the random moves that lead to sample `k`'s state.
    LabelStart {
        /// The sample's index within its trial.
        k: usize,
    },
    /// Labelling: random walk `n` after sample `k`'s first step.
    LabelWalk {
        /// The sample's index within its trial.
        k: usize,
        /// The walk's index.
        n: usize,
    },
    /// The supervisor's fault-injection schedule (kill targets).
    Chaos,
    /// The seed of the `attempt`-th redraw of a trial that could not be set
    /// up (its object never settled, or no rest was reachable).
    Redraw {
        /// The redraw's number, from 1.
        attempt: usize,
    },
}

impl Stream {
    /// The stream's id under the trial's seed.
    pub fn id(self) -> u64 {
        match self {
            Stream::Pose => 1,
            Stream::InitialView => 2,
            Stream::Replace { k } => 10 + k as u64,
            Stream::LabelStart { k } => 100 + k as u64,
            Stream::LabelWalk { k, n } => 1_000 + 10 * k as u64 + n as u64,
            Stream::Method { k } => 2_000 + k as u64,
            Stream::Noise { frame } => 3_000 + frame as u64,
            Stream::Chaos => 0x5eed,
            Stream::Redraw { attempt } => 4_000 + attempt as u64,
        }
    }

    /// The seed a trial of `seed` is redrawn with, the `attempt`-th time.
    pub fn redraw(seed: u64, attempt: usize) -> u64 {
        Stream::Redraw { attempt }.rng(seed).next_u64()
    }

    /// The generator of this stream for `seed`.
    pub fn rng(self, seed: u64) -> Rng {
        Rng::stream(seed, self.id())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_of_one_seed_do_not_share_ids_within_an_episode() {
        let mut ids: Vec<u64> = vec![
            Stream::Pose.id(),
            Stream::InitialView.id(),
            Stream::Chaos.id(),
        ];
        for k in 0..10 {
            ids.extend([
                Stream::Replace { k }.id(),
                Stream::Method { k }.id(),
                Stream::Noise { frame: k }.id(),
                Stream::LabelStart { k }.id(),
            ]);
            for n in 0..10 {
                ids.push(Stream::LabelWalk { k, n }.id());
            }
        }
        let mut sorted = ids.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), ids.len());
    }
}
