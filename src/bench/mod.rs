//! `vantage bench ...`: each benchmark measures one part of the system and
//! prints its figures (`--json` for one JSON document); docs/benchmarks.md
//! records them with the command and the machine.

pub mod bridge;
pub mod cycle;
pub mod idle;
pub mod ipc;
pub mod motion;
pub mod perception;
pub mod physics;
pub mod python;
pub mod render;
pub mod replay;
pub mod shards;

use crate::cmd::run::ClockArg;
use clap::Subcommand;
use std::path::PathBuf;

/// The benchmarks.
#[derive(Subcommand)]
pub enum Bench {
    /// Zero-copy shared memory against a Unix-socket copy, 1k to 300k points.
    Ipc {
        #[arg(long)]
        json: bool,
        /// Round trips measured per size and transport.
        #[arg(long, default_value_t = 400)]
        iterations: usize,
        /// Write per-size HDR histograms (.hgrm) and a Chrome trace here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Depth frames of every test object, 640x480, one core.
    Render {
        #[arg(long)]
        json: bool,
        /// Views rendered per object (the first 3 warm caches and are not timed).
        #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u64).range(4..=100_000))]
        views: u64,
    },
    /// Fusing one depth frame into an episode's cloud, on simulated episodes.
    Fusion {
        #[arg(long)]
        json: bool,
        /// Episodes per test object.
        #[arg(long, default_value_t = 8)]
        episodes: usize,
    },
    /// Grasp synthesis on the fused clouds of simulated episodes.
    Grasp {
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 8)]
        episodes: usize,
    },
    /// The closed loop in realtime mode: cycle latency (capture to direction) and recovery from kills.
    Cycle {
        #[arg(long)]
        json: bool,
        /// Episodes (four per test object by default).
        #[arg(long, default_value_t = 20)]
        episodes: usize,
        /// Also kill each actor in turn this long after the last recovery (e.g. 2s) to time recovery.
        #[arg(long)]
        kill_every: Option<String>,
        /// With --kill-every: freeze the actor (SIGSTOP) instead of killing it,
        /// to time the heartbeat's detection and the restart.
        #[arg(long, requires = "kill_every")]
        freeze: bool,
        /// realtime is the goal's mode.
        #[arg(long, value_enum, default_value = "realtime")]
        clock: ClockArg,
        /// Also execute each grasp found, as `vantage run` does (the cycle
        /// and recovery figures are the exploration loop's without it).
        #[arg(long)]
        execute: bool,
        /// Also record the run as `vantage run` does (fused clouds, poses,
        /// grasps), to measure what recording costs the cycle.
        #[arg(long)]
        record: bool,
    },
    /// The README's realtime run, recorded, against its replays: speed-up and identity.
    Replay {
        #[arg(long)]
        json: bool,
        /// Episodes of the realtime run.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=10_000))]
        episodes: u64,
        /// Replays timed.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=1000))]
        replays: u64,
    },
    /// Viewsphere moves of the arm under physics: along the arc, within the joints' limits.
    Motion {
        #[arg(long)]
        json: bool,
        /// Random walks per test object.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=10_000))]
        walks: u64,
        /// Moves per walk.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=1000))]
        steps: u64,
    },
    /// The Python actors beside the Rust ones: a 1k to 300k-point cloud read
    /// in place as a numpy array, and the policy stage.
    Python {
        #[arg(long)]
        json: bool,
        /// Clouds timed per size and receiver (10 to 100000).
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(10..=100_000))]
        iterations: u64,
        /// HAF states sent to each policy (30 to 1000000).
        #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(30..=1_000_000))]
        states: u64,
        /// The repository's python/ folder (default: ./python, else the one
        /// beside the binary's target folder).
        #[arg(long)]
        python_dir: Option<PathBuf>,
    },
    /// Clouds to another iceoryx2 system through the Zenoh bridges on loopback, beside zero-copy on this system and a plain TCP copy.
    Bridge {
        #[arg(long)]
        json: bool,
        /// Clouds per size and transport.
        #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(10..=100_000))]
        iterations: u64,
    },
    /// Sharded eval and gen-data: N one-thread shards, S at a time, against one alone.
    Shards {
        #[arg(long)]
        json: bool,
        /// Shards the work is split into (default: one per slot).
        #[arg(long, value_parser = clap::value_parser!(u64).range(2..=1_000))]
        shards: Option<u64>,
        /// Shards run at a time, the rest queued as an Indexed Job's
        /// parallelism or a Slurm array's %N throttle queues them (default:
        /// one per core).
        #[arg(long, value_parser = clap::value_parser!(u64).range(2..=1_000))]
        slots: Option<u64>,
        /// Eval trials per test object (policy, random, heuristic; no execution).
        #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..=100_000))]
        trials: u64,
        /// Gen-data samples per training object.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=100_000))]
        samples: u64,
        /// Rounds of both workloads.
        #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=100))]
        rounds: u64,
    },
    /// Physics speed of the full world against real time.
    Physics {
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
    },
    /// CPU use of an idle dataflow of seven actor processes.
    Idle {
        #[arg(long)]
        json: bool,
        /// Measurement window in seconds.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Measure this descriptor's actors instead of seven probe sinks.
        #[arg(long)]
        launch: Option<PathBuf>,
    },
}

/// The other ends of benchmarks, started by the benchmark itself.
#[derive(Subcommand)]
pub enum Peer {
    /// The echo end of `bench ipc`.
    Ipc {
        #[arg(long)]
        run: String,
        #[arg(long)]
        socket: PathBuf,
        /// How the peer waits for a message.
        #[arg(long, value_enum, default_value = "block")]
        wait: ipc::Wait,
    },
    /// The receiving end of `bench bridge`.
    Bridge {
        #[arg(long)]
        run: String,
        /// The sender's bridge port on loopback (none: the same system).
        #[arg(long)]
        connect: Option<u16>,
        /// The sender's TCP port on loopback for the copies.
        #[arg(long)]
        tcp: Option<u16>,
    },
}

/// Runs one benchmark.
pub fn run(what: Bench) -> anyhow::Result<()> {
    match what {
        Bench::Ipc {
            json,
            iterations,
            out,
        } => ipc::run(json, iterations, out.as_deref()),
        Bench::Idle {
            json,
            seconds,
            launch,
        } => idle::run(json, seconds, launch.as_deref()),
        Bench::Render { json, views } => render::run(json, views as usize),
        Bench::Fusion { json, episodes } => perception::fusion(json, episodes),
        Bench::Grasp { json, episodes } => perception::grasp(json, episodes),
        Bench::Cycle {
            json,
            episodes,
            kill_every,
            freeze,
            clock,
            execute,
            record,
        } => {
            let signal = if freeze { ",signal=stop" } else { "" };
            let chaos = kill_every.map(|d| format!("kill=each,every={d}{signal}"));
            cycle::run(episodes, chaos, clock, execute, record, json)
        }
        Bench::Physics { json, seconds } => physics::run(json, seconds),
        Bench::Python {
            json,
            iterations,
            states,
            python_dir,
        } => python::run(
            json,
            iterations as usize,
            states as usize,
            python_dir.as_deref(),
        ),
        Bench::Replay {
            json,
            episodes,
            replays,
        } => replay::run(episodes as usize, replays as usize, json),
        Bench::Bridge { json, iterations } => bridge::run(json, iterations as usize),
        Bench::Motion { json, walks, steps } => motion::run(json, walks as usize, steps as usize),
        Bench::Shards {
            json,
            shards: n,
            slots,
            trials,
            samples,
            rounds,
        } => shards::run(
            json,
            shards::Split::new(n, slots)?,
            trials as usize,
            samples as usize,
            rounds as usize,
        ),
    }
}

/// Runs the other end of a benchmark.
pub fn peer(what: Peer) -> anyhow::Result<()> {
    match what {
        Peer::Ipc { run, socket, wait } => ipc::peer(&run, &socket, wait),
        Peer::Bridge { run, connect, tcp } => bridge::peer(&run, connect, tcp),
    }
}
