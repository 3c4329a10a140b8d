//! The baselines' per-step choices, stateless so that the policy actor
//! reproduces them after a restart from the message's (seed, step) alone.

use crate::Stream;
use vantage_schemas::Direction;

/// The heuristic's fixed sequence: W, N, N, E, E.
pub const HEURISTIC: [Direction; 5] = [
    Direction::W,
    Direction::N,
    Direction::N,
    Direction::E,
    Direction::E,
];

/// The random baseline's draw at move `step` of the trial with `seed`.
pub fn random_direction(seed: u64, step: usize) -> Direction {
    Direction::ALL[Stream::Method { k: step }.rng(seed).below(8)]
}

/// The heuristic's direction at move `step`.
pub fn heuristic_direction(step: usize) -> Direction {
    HEURISTIC[step % HEURISTIC.len()]
}
