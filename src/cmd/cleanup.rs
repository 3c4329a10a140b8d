//! `vantage cleanup`: remove what killed runs left in shared memory.

use vantage_runtime::launcher::clean_leftovers;

pub fn run() -> anyhow::Result<()> {
    let removed = clean_leftovers(None)?;
    let (nodes, services) = (removed.nodes, removed.services);
    eprintln!(
        "removed {} dead node(s) and {} orphan service(s)",
        nodes.len(),
        services.len()
    );
    for s in services {
        eprintln!("  {s}");
    }
    Ok(())
}
