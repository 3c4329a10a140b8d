//! `vantage`: the command-line program. Every process of a dataflow is this
//! binary: the launcher, the supervisor and each actor (`vantage actor KIND`).
//! Each command is one file under `cmd/` (benchmarks under `bench/`) that
//! parses its arguments and calls the libraries.

mod bench;
mod cmd;
mod figures;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "vantage",
    version,
    about = "Active-vision grasping on a zero-copy actor runtime"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the closed loop across processes: episodes on the test objects with the default policy.
    Run(cmd::run::Args),
    /// Launch a dataflow descriptor and supervise it until SIGINT/SIGTERM or --for.
    Launch(cmd::launch::Args),
    /// Measure a part of the system.
    Bench {
        #[command(subcommand)]
        what: bench::Bench,
    },
    /// Evaluate methods on the paper's protocol (hard cases only), in process.
    Eval(cmd::eval::Args),
    /// Generate labelled training data (docs/method.md section 8).
    GenData(cmd::gen_data::Args),
    /// Put the shards of one eval (folders) or gen-data (files) back together: the unsharded result.
    Merge(cmd::merge::Args),
    /// Fit the policy to labelled data (docs/method.md section 9).
    Train(cmd::train::Args),
    /// List the built-in objects.
    Objects(cmd::objects::Args),
    /// Render one depth view of a settled scene to a PLY or PCD file.
    Render(cmd::render::Args),
    /// Feed a run's recording back through the dataflow without physics; --set changes a parameter and reports what changed.
    Replay(cmd::replay::Args),
    /// List what a run's recording holds, or write a recorded cycle's cloud to PLY or PCD.
    Export(cmd::export::Args),
    /// Remove what killed runs left in shared memory (dead nodes, orphan services).
    Cleanup,
    /// Run one actor (used by the launcher).
    Actor(cmd::actor::Args),
    /// The other end of a benchmark (started by `vantage bench`).
    #[command(hide = true)]
    BenchPeer {
        #[command(subcommand)]
        what: bench::Peer,
    },
}

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so a write to a closed pipe (`vantage run 2>&1 |
    // head`) fails and eprintln! panics. Take the default action instead, as
    // Unix tools do: the process ends quietly when its reader has gone. A
    // killed run keeps its journal and can be resumed; actors die with it
    // (PDEATHSIG) or on their own next write to the same pipe.
    // SAFETY: called before any thread starts; SIG_DFL is a valid handler.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let result = match Cli::parse().command {
        Command::Run(args) => cmd::run::run(args),
        Command::Launch(args) => cmd::launch::run(args),
        Command::Bench { what } => bench::run(what),
        Command::Eval(args) => cmd::eval::run(args),
        Command::GenData(args) => cmd::gen_data::run(args),
        Command::Merge(args) => cmd::merge::run(args),
        Command::Train(args) => cmd::train::run(args),
        Command::Objects(args) => cmd::objects::run(args),
        Command::Render(args) => cmd::render::run(args),
        Command::Export(args) => cmd::export::run(args),
        Command::Replay(args) => cmd::replay::run(args),
        Command::Cleanup => cmd::cleanup::run(),
        Command::Actor(args) => cmd::actor::run(args),
        Command::BenchPeer { what } => bench::peer(what),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            // The libraries' messages already carry their causes.
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}
