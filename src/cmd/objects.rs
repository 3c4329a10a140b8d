//! `vantage objects`: the built-in objects.

use vantage_scene::objects::{self, Split};

/// `vantage objects`'s arguments.
#[derive(clap::Args)]
pub struct Args {
    /// One JSON array on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let json = args.json;
    let lib = objects::library();
    if json {
        let rows: Vec<serde_json::Value> = lib
            .iter()
            .enumerate()
            .map(|(id, o)| {
                let e = o.mesh.extents();
                serde_json::json!({
                    "id": id,
                    "name": o.name,
                    "split": o.split,
                    "description": o.description,
                    "extents_mm": [e.x * 1e3, e.y * 1e3, e.z * 1e3],
                    "triangles": o.mesh.triangles.len(),
                    "mass_kg": o.mass_kg,
                    "rests": o.rests.iter().map(|r| r.name.clone()).collect::<Vec<_>>(),
                })
            })
            .collect();
        println!("{}", serde_json::Value::Array(rows));
        return Ok(());
    }
    println!(
        "{:<3} {:<18} {:<6} {:>22} {:>9} {:>7}  rests",
        "id", "name", "split", "extents (mm)", "triangles", "mass kg"
    );
    for (id, o) in lib.iter().enumerate() {
        let e = o.mesh.extents();
        let split = match o.split {
            Split::Train => "train",
            Split::Test => "test",
        };
        println!(
            "{id:<3} {:<18} {split:<6} {:>22} {:>9} {:>7.3}  {}",
            o.name,
            format!("{:.0} x {:.0} x {:.0}", e.x * 1e3, e.y * 1e3, e.z * 1e3),
            o.mesh.triangles.len(),
            o.mass_kg,
            o.rests
                .iter()
                .map(|r| r.name.clone())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    println!("\nAny OBJ or STL mesh works too, by path and scale: path/to/mug.obj@0.001 (millimetres to metres).");
    Ok(())
}
