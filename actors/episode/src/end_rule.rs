//! When an episode ends: the one rule the in-process loop and the
//! supervisor both apply.

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodeEnd {
    /// A good grasp after `moves` moves (0: the initial view was good, an
    /// easy case that the protocol does not count).
    Success {
        /// Moves made before the good grasp.
        moves: usize,
    },
    /// No good grasp within the step limit.
    Failure,
}

impl EpisodeEnd {
    /// Whether the initial view had no good grasp (only hard cases count).
    pub fn hard(&self) -> bool {
        !matches!(self, EpisodeEnd::Success { moves: 0 })
    }

    /// Moves until the good grasp, None for a failure.
    pub fn success_after(&self) -> Option<usize> {
        match self {
            EpisodeEnd::Success { moves } => Some(*moves),
            EpisodeEnd::Failure => None,
        }
    }
}

/// Whether the episode ends after the view taken following `moves` moves,
/// given whether that view had a good grasp; None means move again.
pub fn end_after(moves: usize, good: bool, max_steps: usize) -> Option<EpisodeEnd> {
    if good {
        Some(EpisodeEnd::Success { moves })
    } else if moves >= max_steps {
        Some(EpisodeEnd::Failure)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_good_view_ends_the_episode_and_the_step_limit_ends_it_as_a_failure() {
        assert_eq!(
            end_after(0, true, 5),
            Some(EpisodeEnd::Success { moves: 0 })
        );
        assert!(!end_after(0, true, 5).unwrap().hard());
        assert_eq!(end_after(3, true, 5).unwrap().success_after(), Some(3));
        assert!(end_after(3, true, 5).unwrap().hard());
        assert_eq!(end_after(4, false, 5), None);
        assert_eq!(end_after(5, false, 5), Some(EpisodeEnd::Failure));
        assert!(EpisodeEnd::Failure.hard());
    }
}
