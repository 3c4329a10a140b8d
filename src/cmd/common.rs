//! What several commands share: object lists, thread counts, progress bars,
//! a settled scene to look at.

use indicatif::ProgressBar;
use nalgebra::Point3;
use vantage_experiments::shard::Shard;
use vantage_physics::{MotionConfig, World};
use vantage_scene::camera::{Scene, Table};
use vantage_scene::objects::{self, ObjectModel, PoseSampler, Split};
use vantage_scene::rng::Rng;
use vantage_scene::viewsphere::{Viewsphere, ViewsphereConfig};

/// Objects from a LIST (built-in names or mesh@scale), or the given split.
pub fn objects_or(list: Option<&[String]>, split: Split) -> anyhow::Result<Vec<ObjectModel>> {
    match list {
        Some(list) => Ok(objects::resolve_all(list)?),
        None => Ok(objects::library()
            .into_iter()
            .filter(|o| o.split == split)
            .collect()),
    }
}

/// `--threads`' parser: 0 threads would run nothing, and was taken for 1
/// without a word.
pub fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("use at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// Worker threads: as asked (at least one), else one per core.
pub fn threads(requested: Option<usize>) -> usize {
    let cores = || std::thread::available_parallelism().map(|n| n.get());
    requested.unwrap_or_else(|| cores().unwrap_or(1)).max(1)
}

/// A progress bar on stderr with rate and time left (hidden when stderr is not a terminal).
pub fn progress_bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
        "{what} {{bar:30}} {{pos}}/{{len}} {{per_sec}} {{elapsed}} elapsed, {{eta}} left"
    )) {
        bar.set_style(style);
    }
    bar
}

/// A settled scene and its viewsphere, from an object and a seed.
pub struct Setup {
    pub world: World,
    pub object: ObjectModel,
    pub sphere: Viewsphere,
    pub scene: Scene,
    pub rest: String,
}

pub fn setup(object: &str, seed: u64) -> anyhow::Result<Setup> {
    let object = objects::resolve(object)?;
    let table = Table::default();
    let mut world = World::new(MotionConfig::default(), table)?;
    let mut rng = Rng::stream(seed, 1);
    let pose = PoseSampler::default().sample(&object, &mut rng)?;
    let settled = world.spawn_object(&object, &pose.iso)?;
    let placed = object.mesh.transformed(&settled.cast::<f32>());
    let (lo, hi) = placed.aabb().ok_or_else(|| anyhow::anyhow!("empty mesh"))?;
    // The viewsphere's centre is the middle of the object (docs/method.md uses the
    // first view's segmented centroid; rendering alone has no segmentation).
    let centre = nalgebra::center(&lo, &hi).cast::<f64>();
    let sphere = Viewsphere::new(Point3::from(centre), ViewsphereConfig::default());
    let scene = Scene::new(table, placed)?;
    Ok(Setup {
        world,
        object,
        sphere,
        scene,
        rest: pose.rest_name,
    })
}

/// A count with its noun, singular for one: "1 sample", "3 samples".
pub fn counted(n: usize, noun: &str) -> String {
    match n {
        1 => format!("1 {noun}"),
        _ => format!("{n} {noun}s"),
    }
}

/// A number as a message shows it: huge ones in exponent form.
pub fn shown(x: f64) -> String {
    if x.is_finite() && x.abs() >= 1e7 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// `--cycle-timeout` in seconds, checked: longer than an hour is no timeout
/// at all for a cycle of seconds.
pub fn cycle_timeout(seconds: f64) -> anyhow::Result<std::time::Duration> {
    if !(seconds.is_finite() && (0.01..=3600.0).contains(&seconds)) {
        anyhow::bail!(
            "--cycle-timeout {}: use 0.01 to 3600 seconds",
            shown(seconds)
        );
    }
    Ok(std::time::Duration::from_secs_f64(seconds))
}

/// The shard to run: `--shard I/N`, else the one a Kubernetes Indexed Job
/// or a Slurm array assigned through the environment, else the whole run.
pub fn shard(arg: Option<&str>) -> anyhow::Result<Option<Shard>> {
    if let Some(text) = arg {
        return Ok(Some(Shard::parse(text, "--shard")?));
    }
    let shard = Shard::from_env(|name| std::env::var(name).ok())?;
    if let Some(s) = shard {
        eprintln!("shard {s}, from the scheduler's environment");
    }
    Ok(shard)
}
