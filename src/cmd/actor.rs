//! `vantage actor KIND`: run one actor as this process (the launcher starts
//! every actor this way).

use vantage_runtime::RunId;

/// `vantage actor`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// The actor kind (`vantage launch` lists them in its errors).
    kind: String,
    /// The run the actor belongs to.
    #[arg(long)]
    run: String,
    /// The actor's name in the descriptor (default: its kind).
    #[arg(long)]
    name: Option<String>,
    /// Parameters as JSON (the launcher passes the descriptor's, validated).
    #[arg(long, default_value = "{}")]
    params: String,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let run = RunId::new(&args.run)?;
    let name = args.name.as_deref().unwrap_or(&args.kind);
    vantage_shells::run(&args.kind, &run, name, &args.params)
        .map_err(|e| anyhow::anyhow!("actor `{name}` ({}): {e}", args.kind))
}
