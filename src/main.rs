//! `vantage`: the command-line program. Every process of a dataflow is this
//! binary: the launcher, the supervisor and each actor (`vantage actor KIND`).

mod bench_idle;
mod bench_ipc;
mod eval_cmd;
mod figures;
mod launch_cmd;
mod learn_cmd;
mod perception_cmd;
mod run_cmd;
mod world_cmd;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "vantage",
    version,
    about = "Active-vision grasping on a zero-copy actor runtime"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the closed loop across processes: episodes on the test objects with the default policy.
    Run {
        /// The dataflow descriptor (six actors; default: the built-in launch/default.toml).
        #[arg(long)]
        launch: Option<PathBuf>,
        /// Episodes (default: two per object). Episode i is trial i / objects of object i % objects, as in `vantage eval`.
        #[arg(long)]
        episodes: Option<usize>,
        /// Built-in objects, comma-separated (default: the test objects).
        #[arg(long)]
        objects: Option<String>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Default: the descriptor's [run] clock.
        #[arg(long, value_enum)]
        clock: Option<run_cmd::ClockArg>,
        /// Fault injection, e.g. `kill=random,every=1s`, `kill=fusion,at=3s`, `corrupt=sensor,rate=0.1`.
        #[arg(long)]
        chaos: Option<String>,
        /// The run's folder (default: runs/run-ID).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue the killed run in this folder without repeating finished episodes.
        #[arg(long, conflicts_with_all = ["out", "episodes", "objects", "chaos", "clock"])]
        resume: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        /// Seconds without an answer before a cycle is re-issued (a driven move can take several).
        #[arg(long, default_value_t = 20.0)]
        cycle_timeout: f64,
    },
    /// Launch a dataflow descriptor and supervise it until SIGINT/SIGTERM or --for.
    Launch {
        /// Descriptor file (TOML; default: the built-in launch/probe.toml).
        descriptor: Option<PathBuf>,
        /// Run id; every service of the run is named under it (default: generated).
        #[arg(long)]
        run: Option<String>,
        /// Stop after this many seconds (default: run until signalled).
        #[arg(long = "for", value_name = "SECONDS")]
        duration: Option<f64>,
        /// Print one JSON document with the run's events on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Measure a part of the system.
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
    /// Evaluate methods on the paper's protocol (hard cases only), in process.
    Eval {
        /// Objects: built-in names or mesh files with a scale (default: the test objects).
        #[arg(long)]
        objects: Option<String>,
        #[arg(long, default_value_t = 200)]
        trials: usize,
        /// Methods, comma-separated: policy, random, heuristic, infogain, oracle.
        #[arg(long, default_value = "policy,random,heuristic")]
        methods: String,
        #[arg(long, default_value_t = 5)]
        max_steps: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Folder for results.json, episodes.jsonl and results.csv.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        /// Worker threads (default: every core). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// The policy file for method `policy` (default: the shipped policy, built in).
        #[arg(long)]
        policy: Option<PathBuf>,
        /// Execute every good grasp in physics and report the share that held.
        #[arg(long)]
        execute: bool,
        /// The oracle's breadth-first search depth.
        #[arg(long, default_value_t = 3)]
        oracle_depth: usize,
    },
    /// Generate labelled training data (docs/method.md section 8).
    GenData {
        /// Objects: built-in names or mesh files with a scale (default: the training objects).
        #[arg(long)]
        objects: Option<String>,
        /// Samples per object (default: the paper's 200 square prisms and 50 bowls).
        #[arg(long)]
        per_object: Option<usize>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
        /// Worker threads (default: every core). The file does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Random walks per direction.
        #[arg(long, default_value_t = 3)]
        random_searches: usize,
        /// Beyond the paper: the walks follow this policy (epsilon-greedy) instead of moving at random.
        #[arg(long)]
        walk_policy: Option<PathBuf>,
        /// With --walk-policy: the share of random moves in a walk.
        #[arg(long, default_value_t = 0.2)]
        epsilon: f64,
    },
    /// Fit the policy to labelled data (docs/method.md section 9).
    Train {
        #[arg(long)]
        data: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Seed of the cross-validation folds.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print the training report as JSON on stdout.
        #[arg(long)]
        json: bool,
        /// Beyond the paper: regress each direction's cost instead of classifying the label.
        #[arg(long)]
        regress: bool,
    },
    /// List the built-in objects.
    Objects {
        #[arg(long)]
        json: bool,
    },
    /// Render one depth view of a settled scene to a PLY or PCD file.
    Render {
        /// A built-in object (see `vantage objects`) or a mesh: path.obj@scale.
        #[arg(long)]
        object: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output file, .ply or .pcd.
        #[arg(long)]
        out: PathBuf,
        /// Points in the camera frame (organised, as the sensor sends them) or the world frame.
        #[arg(long, default_value = "camera")]
        frame: String,
        /// Add the Kinect-like depth noise.
        #[arg(long)]
        noise: bool,
    },
    /// Remove what killed runs left in shared memory (dead nodes, orphan services).
    Cleanup,
    /// Run one actor (used by the launcher).
    Actor {
        kind: String,
        #[arg(long)]
        run: String,
        #[arg(long)]
        name: Option<String>,
        /// Parameters as JSON (the launcher passes the descriptor's, validated).
        #[arg(long, default_value = "{}")]
        params: String,
    },
    /// The other end of a benchmark (started by `vantage bench`).
    #[command(hide = true)]
    BenchPeer {
        #[command(subcommand)]
        what: PeerCmd,
    },
}

#[derive(Subcommand)]
enum BenchCmd {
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
        /// Views rendered per object.
        #[arg(long, default_value_t = 60)]
        views: usize,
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
        /// Episodes (two per test object by default).
        #[arg(long, default_value_t = 20)]
        episodes: usize,
        /// Also kill each actor in turn this long after the last recovery (e.g. 2s) to time recovery.
        #[arg(long)]
        kill_every: Option<String>,
        /// realtime is the goal's mode.
        #[arg(long, value_enum, default_value = "realtime")]
        clock: run_cmd::ClockArg,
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

#[derive(Subcommand)]
enum PeerCmd {
    Ipc {
        #[arg(long)]
        run: String,
        #[arg(long)]
        socket: PathBuf,
        #[arg(long, default_value = "block")]
        wait: String,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Run {
            launch,
            episodes,
            objects,
            seed,
            clock,
            chaos,
            out,
            resume,
            json,
            cycle_timeout,
        } => run_cmd::run(run_cmd::RunArgs {
            launch: launch.as_deref(),
            episodes,
            objects: objects.as_deref(),
            seed,
            clock,
            chaos: chaos.as_deref(),
            out: out.as_deref(),
            resume: resume.as_deref(),
            json,
            cycle_timeout_s: cycle_timeout,
        }),
        Cmd::Launch {
            descriptor,
            run,
            duration,
            json,
        } => launch_cmd::launch(descriptor.as_deref(), run.as_deref(), duration, json),
        Cmd::Bench { what } => match what {
            BenchCmd::Ipc {
                json,
                iterations,
                out,
            } => bench_ipc::run(json, iterations, out.as_deref()),
            BenchCmd::Idle {
                json,
                seconds,
                launch,
            } => bench_idle::run(json, seconds, launch.as_deref()),
            BenchCmd::Render { json, views } => world_cmd::bench_render(json, views),
            BenchCmd::Fusion { json, episodes } => perception_cmd::bench("fusion", json, episodes),
            BenchCmd::Grasp { json, episodes } => perception_cmd::bench("grasp", json, episodes),
            BenchCmd::Cycle {
                json,
                episodes,
                kill_every,
                clock,
            } => run_cmd::bench_cycle(episodes, kill_every.as_deref(), clock, json),
            BenchCmd::Physics { json, seconds } => world_cmd::bench_physics(json, seconds),
        },
        Cmd::Cleanup => launch_cmd::cleanup(),
        Cmd::Objects { json } => world_cmd::list_objects(json),
        Cmd::Eval {
            objects,
            trials,
            methods,
            max_steps,
            seed,
            out,
            json,
            threads,
            policy,
            execute,
            oracle_depth,
        } => eval_cmd::run(eval_cmd::EvalArgs {
            objects: objects.as_deref(),
            trials,
            methods: &methods,
            max_steps,
            seed,
            out: out.as_deref(),
            json,
            threads,
            policy: policy.as_deref(),
            execute,
            oracle_depth,
        }),
        Cmd::GenData {
            objects,
            per_object,
            seed,
            out,
            threads,
            random_searches,
            walk_policy,
            epsilon,
        } => learn_cmd::gen_data(learn_cmd::GenArgs {
            objects: objects.as_deref(),
            per_object,
            seed,
            out: &out,
            threads,
            random_searches,
            walk_policy: walk_policy.as_deref(),
            epsilon,
        }),
        Cmd::Train {
            data,
            out,
            seed,
            json,
            regress,
        } => learn_cmd::train(&data, &out, seed, regress, json),
        Cmd::Render {
            object,
            seed,
            out,
            frame,
            noise,
        } => world_cmd::render(&object, seed, &out, &frame, noise),
        Cmd::Actor {
            kind,
            run,
            name,
            params,
        } => vantage_runtime::RunId::new(&run).and_then(|run| {
            let name = name.unwrap_or_else(|| kind.clone());
            vantage_shells::run(&kind, &run, &name, &params)
        }),
        Cmd::BenchPeer { what } => match what {
            PeerCmd::Ipc { run, socket, wait } => bench_ipc::peer(&run, &socket, &wait),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
