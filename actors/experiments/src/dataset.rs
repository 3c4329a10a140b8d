//! The labelled training data on disk: the fused raw data of every sample
//! (object and unexplored clouds, table plane, viewsphere position) and its
//! labels, so that states can be recomputed with another encoder without
//! regenerating. A small binary format: a magic line, a version, a JSON
//! header, then per sample a JSON record and its two point arrays (f32,
//! little-endian). Samples are appended as they finish.

use crate::error::DatasetError;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use vantage_episode::state::next_views_around;
use vantage_episode::EpisodeConfig;
use vantage_perception::{encode, FusionOutput, HafConfig, Plane, P3};

/// The first 16 bytes of every dataset file.
pub const MAGIC: &[u8; 16] = b"VANTAGE-DATASET\n";
/// The format version this build writes and reads (a little-endian u32 after the magic).
pub const VERSION: u32 = 1;
/// No sample holds more points than this (a corrupt length is caught before allocating).
const MAX_POINTS: u32 = 20_000_000;
const MAX_JSON: u32 = 1 << 20;

/// What the generator was run with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// The generator's seed (`gen-data --seed`): every sample's trial seed derives from it.
    pub seed: u64,
    /// Names of the objects labelled.
    pub objects: Vec<String>,
    /// The move limit the labels were computed with (docs/method.md section 8).
    pub max_steps: usize,
    /// Random walks per direction (docs/method.md section 8).
    pub random_searches: usize,
    /// Fusion's voxel size the clouds were fused with, metres.
    pub voxel_size_m: f32,
    /// The policy the walks followed (none: random walks, as in the paper).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walk_policy: Option<String>,
    /// With `walk_policy`: the probability of a random move instead of the policy's, per move.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsilon: Option<f64>,
    /// Further moves tried exhaustively after each direction's first step
    /// (`gen-data --lookahead`; absent: none, as in the paper).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lookahead: Option<usize>,
    /// A shard's file: which slice of the samples it holds (absent for a
    /// whole run, or a merged one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<HeaderShard>,
}

/// The shard section of a dataset's header.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct HeaderShard {
    /// This shard, 0 to `count - 1`.
    pub index: usize,
    /// How many shards the samples are split into.
    pub count: usize,
    /// The whole run's samples per object, in the objects' order (the
    /// job order derives from it).
    pub per_object: Vec<usize>,
    /// Each object's identity (`shard::object_identity`), in that order.
    pub object_identities: Vec<String>,
    /// The walk policy file's `shard::fingerprint` (its path may differ
    /// between the machines that ran the shards).
    pub walk_policy: Option<String>,
}

/// One labelled sample: its record; the points travel beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    /// Name of the sample's object.
    pub object: String,
    /// Seed of the sample's trial: its pose, initial view, moves and walks derive from it.
    pub trial_seed: u64,
    /// Random moves made before the sample was taken (0 to max_steps - 1).
    pub moves_before: usize,
    /// Viewsphere position (theta, phi) of the episode's initial view, radians.
    pub start: [f64; 2],
    /// Viewsphere position (theta, phi) when the sample was taken, radians.
    pub view: [f64; 2],
    /// The table plane of the fused data.
    pub plane: Plane,
    /// The first view's object centroid (the viewsphere's centre), world frame, metres.
    pub first_centroid: [f32; 3],
    /// Per direction N..NW: the fewest moves to a good grasp (max_steps when none) ...
    pub steps: [usize; 8],
    /// ... and the quality there (or the best seen).
    pub qualities: [f32; 8],
    /// The label, 0 (N) to 7 (NW): the direction with the fewest steps, ties to the higher
    /// quality.
    pub label: usize,
}

/// A labelled sample: its record and its fused points.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The labels and the fused data other than the points.
    pub record: SampleRecord,
    /// Fused object points, world frame.
    pub object: Vec<P3>,
    /// Unexplored points left, world frame.
    pub unexplored: Vec<P3>,
}

impl Sample {
    /// The HAF state of this sample under `haf`; `episode`'s viewsphere
    /// and camera place the next views for the encoder's `gains`.
    pub fn state(&self, haf: &HafConfig, episode: &EpisodeConfig) -> Vec<f32> {
        let r = &self.record;
        let fused = FusionOutput {
            object: self.object.clone(),
            object_normals: Vec::new(),
            // The encoder reads neither the normals nor the voxel size.
            voxel_size_m: vantage_perception::FusionConfig::default().voxel_size_m,
            table: Vec::new(),
            plane: r.plane,
            unexplored: self.unexplored.clone(),
            first_centroid: Point3::from(r.first_centroid),
            frames: 0,
        };
        let next = next_views_around(fused.first_centroid, r.view, episode);
        encode(&fused, r.view, r.start, haf, &next)
    }
}

/// Appends samples to a dataset file.
pub struct Writer {
    out: std::io::BufWriter<std::fs::File>,
    path: String,
}

impl Writer {
    /// Creates (or truncates) `path` and writes the magic line, the version and `header`.
    pub fn create(path: &Path, header: &Header) -> Result<Writer, DatasetError> {
        let shown = path.display().to_string();
        let file = std::fs::File::create(path).map_err(|source| DatasetError::Io {
            path: shown.clone(),
            source,
        })?;
        let mut w = Writer {
            out: std::io::BufWriter::new(file),
            path: shown,
        };
        let json = w.encode(header)?;
        w.bytes(MAGIC)?;
        w.bytes(&VERSION.to_le_bytes())?;
        w.bytes(&(json.len() as u32).to_le_bytes())?;
        w.bytes(&json)?;
        w.flush()?;
        Ok(w)
    }

    fn io(&self, source: std::io::Error) -> DatasetError {
        DatasetError::Io {
            path: self.path.clone(),
            source,
        }
    }

    fn encode(&self, value: &impl serde::Serialize) -> Result<Vec<u8>, DatasetError> {
        serde_json::to_vec(value).map_err(|source| DatasetError::Encode {
            path: self.path.clone(),
            source,
        })
    }

    fn bytes(&mut self, b: &[u8]) -> Result<(), DatasetError> {
        self.out.write_all(b).map_err(|e| self.io(e))
    }

    fn points(&mut self, pts: &[P3]) -> Result<(), DatasetError> {
        self.bytes(&(pts.len() as u32).to_le_bytes())?;
        let mut buf = Vec::with_capacity(pts.len() * 12);
        for p in pts {
            for v in [p.x, p.y, p.z] {
                buf.extend_from_slice(&v.to_le_bytes());
            }
        }
        self.bytes(&buf)
    }

    /// Appends one sample and flushes it to disk (a killed run keeps what it wrote).
    pub fn append(&mut self, s: &Sample) -> Result<(), DatasetError> {
        let json = self.encode(&s.record)?;
        self.bytes(&(json.len() as u32).to_le_bytes())?;
        self.bytes(&json)?;
        self.points(&s.object)?;
        self.points(&s.unexplored)?;
        self.flush()
    }

    /// Flushes what was appended to disk.
    pub fn flush(&mut self) -> Result<(), DatasetError> {
        self.out.flush().map_err(|e| self.io(e))
    }
}

/// Reads a whole dataset, checking every length, number and label.
pub fn read(path: &Path) -> Result<(Header, Vec<Sample>), DatasetError> {
    let mut bytes = Vec::new();
    let name = path.display().to_string();
    // A device or a pipe (/dev/zero) would be read for ever.
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        let source = std::io::Error::other("not a regular file");
        return Err(DatasetError::Io { path: name, source });
    }
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|source| DatasetError::Io {
            path: name.clone(),
            source,
        })?;
    let corrupt = |reason: String| DatasetError::Corrupt {
        path: name.clone(),
        reason,
    };
    let mut r = Cursor {
        bytes: &bytes,
        at: 0,
        name: &name,
        truncated: false,
        not_json: false,
    };
    if r.take(16, "the magic line")? != MAGIC {
        return Err(corrupt("not a vantage dataset (bad magic line)".into()));
    }
    let version = r.u32("the version")?;
    if version != VERSION {
        return Err(corrupt(format!(
            "dataset version {version}, this build reads version {VERSION}"
        )));
    }
    let header: Header = r.json("the header")?;
    if let Some(reason) = implausible_header(&header) {
        return Err(corrupt(format!("the header: {reason}")));
    }
    let mut samples = Vec::new();
    while r.at < bytes.len() {
        let (k, begun) = (samples.len(), r.at);
        let what = format!("sample {k}");
        let parts = r
            .json::<SampleRecord>(&what)
            .map_err(|e| misaligned(e, k, begun, r.not_json && !r.truncated))
            .and_then(|record| {
                let object = r.points(&format!("{what}, object points"))?;
                let unexplored = r.points(&format!("{what}, unexplored points"))?;
                Ok((record, object, unexplored))
            });
        let (record, object, unexplored) = match parts {
            Ok(parts) => parts,
            // A run killed while appending leaves the last sample short:
            // the whole ones before it are kept. A damaged length mid-file
            // also reads past the end, but another sample follows it.
            Err(e) if r.truncated => match next_record(&bytes, begun) {
                None => {
                    eprintln!("{name}: ignoring the torn last sample ({})", reason(e));
                    break;
                }
                Some(next) => {
                    let said = reason(e);
                    return Err(corrupt(format!(
                        "{said}, yet another sample begins at byte {next}: a length in sample {k} (from byte {begun}) is damaged ({k} whole samples before it)"
                    )));
                }
            },
            Err(e) => return Err(e),
        };
        let where_ = implausible(&record, header.max_steps)
            .or_else(|| unknown_object(&record, &header))
            .or_else(|| {
                far_point(&object, "object").or_else(|| far_point(&unexplored, "unexplored"))
            });
        if let Some(reason) = where_ {
            return Err(corrupt(format!("{what}: {reason}")));
        }
        samples.push(Sample {
            record,
            object,
            unexplored,
        });
    }
    Ok((header, samples))
}

/// A sample's record that cannot be read where the sample before it
/// ended: a point count lowered in that one ends it early, so the error
/// would blame the wrong sample without this hint.
fn misaligned(e: DatasetError, k: usize, begun: usize, not_json: bool) -> DatasetError {
    match e {
        DatasetError::Corrupt { path, reason } if k > 0 && not_json => DatasetError::Corrupt {
            path,
            reason: format!(
                "{reason} (if no sample begins at byte {begun}, a point count in sample {} is damaged)",
                k - 1
            ),
        },
        other => other,
    }
}

/// A read error's reason without the file's name, for a message that
/// already names it.
fn reason(e: DatasetError) -> String {
    match e {
        DatasetError::Corrupt { reason, .. } => reason,
        other => other.to_string(),
    }
}

/// Several datasets read to be fitted together: every file's header, and
/// their samples in the order given. Refused: a file given twice (its
/// samples would count double), and one labelled with another move limit
/// or fused at another voxel size than the first (its costs and clouds do
/// not mean the same).
pub fn read_all(paths: &[PathBuf]) -> Result<(Vec<Header>, Vec<Sample>), DatasetError> {
    let mut headers: Vec<Header> = Vec::new();
    let mut samples = Vec::new();
    let mut seen = Vec::new();
    let mut sample_seen = SampleSeen::default();
    for (file, path) in paths.iter().enumerate() {
        let mismatch = |reason: String| DatasetError::Mismatch {
            path: path.display().to_string(),
            reason,
        };
        let same = file_id(path);
        if same.is_some() && seen.contains(&same) {
            return Err(mismatch(
                "given twice (or a link to one given before); its samples would count double"
                    .into(),
            ));
        }
        let (header, read) = read(path)?;
        if let Some(first) = headers.first() {
            let field = if first.max_steps != header.max_steps {
                Some((
                    "max_steps",
                    first.max_steps.to_string(),
                    header.max_steps.to_string(),
                ))
            } else if first.voxel_size_m != header.voxel_size_m {
                let (a, b) = (first.voxel_size_m, header.voxel_size_m);
                Some(("voxel_size_m", a.to_string(), b.to_string()))
            } else {
                None
            };
            if let Some((field, ours, theirs)) = field {
                return Err(mismatch(format!(
                    "its header's {field} is {theirs}, where {} has {ours}; datasets fitted together must agree on it",
                    paths[0].display()
                )));
            }
        }
        if let Some(reason) = copied_sample(&read, file, &mut sample_seen, paths) {
            return Err(mismatch(reason));
        }
        seen.push(same);
        headers.push(header);
        samples.extend(read);
    }
    Ok((headers, samples))
}

/// Where each sample read so far came from, by its scene: file index,
/// sample index.
type SampleSeen = std::collections::HashMap<String, (usize, usize)>;

/// A sample's scene, whatever its labels: its object, trial seed, moves
/// before it, views, first centroid and point counts. The same scene
/// labelled twice (a copy, or a run of the same seed with other walks)
/// has them all; the same mesh at another scale has another centroid.
fn scene_key(s: &Sample) -> String {
    let r = &s.record;
    format!(
        "{} {} {} {:?} {:?} {:?} {} {}",
        r.object,
        r.trial_seed,
        r.moves_before,
        r.start,
        r.view,
        r.first_centroid,
        s.object.len(),
        s.unexplored.len()
    )
}

/// Why the samples `read` of `paths[file]` repeat a scene read before: a
/// copy of a dataset under another name, or a run of the same objects with
/// the same seed (with other walks or not), whose scenes would count double.
fn copied_sample(
    read: &[Sample],
    file: usize,
    seen: &mut SampleSeen,
    paths: &[PathBuf],
) -> Option<String> {
    for (k, s) in read.iter().enumerate() {
        let key = scene_key(s);
        if let Some(&(f, j)) = seen.get(&key) {
            return Some(format!(
                "sample {k} is the scene of sample {j} of {} (the same object, trial seed and views): a copy of it, or labelled from the same seed; its scenes would count double",
                paths[f].display()
            ));
        }
        seen.insert(key, (file, k));
    }
    None
}

/// The file a path names, however it is spelt (`./`, `..`, a symbolic or a
/// hard link): its device and inode; none when it does not exist.
pub fn file_id(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

/// Where a sample's record begins after the one at `begun` (its length
/// prefix), if one does: each record is JSON that starts with its object's
/// name, which a run of point coordinates does not spell by chance.
fn next_record(bytes: &[u8], begun: usize) -> Option<usize> {
    const START: &[u8] = b"{\"object\":";
    let from = (begun + 5).min(bytes.len());
    let at = bytes[from..]
        .windows(START.len())
        .position(|w| w == START)?;
    // The record's own length prefix is the sample's first byte.
    Some((from + at).saturating_sub(4))
}

/// Farther than this from the world's origin, metres, no fused point,
/// centroid or table lies: the arm reaches about one metre.
const MAX_DISTANCE_M: f32 = 100.0;

/// What is out of range in a header, if anything.
fn implausible_header(h: &Header) -> Option<String> {
    if !(1..=MAX_STEPS).contains(&h.max_steps) {
        return Some(format!(
            "field `max_steps` is {}, outside 1 to {MAX_STEPS}",
            h.max_steps
        ));
    }
    let v = h.voxel_size_m;
    if !(v.is_finite() && v > 0.0 && v <= 1.0) {
        return Some(format!(
            "field `voxel_size_m` is {v}, outside 0 (excluded) to 1 metre"
        ));
    }
    None
}

/// The move limit a dataset can have been labelled with at most (eval's
/// `--max-steps` allows 1 to 20).
const MAX_STEPS: usize = 20;

/// A sample of an object the header does not list.
fn unknown_object(r: &SampleRecord, h: &Header) -> Option<String> {
    (!h.objects.contains(&r.object)).then(|| {
        format!(
            "field `object` is `{}`, which the header's objects ({}) do not list",
            r.object,
            h.objects.join(", ")
        )
    })
}

/// The first point farther than [`MAX_DISTANCE_M`] from the origin.
fn far_point(points: &[P3], cloud: &str) -> Option<String> {
    // In f64: a coordinate near f32's limit would square to infinity.
    let distance = |p: &P3| p.coords.cast::<f64>().norm();
    let i = points
        .iter()
        .position(|p| distance(p) > f64::from(MAX_DISTANCE_M))?;
    Some(format!(
        "{cloud} point {i} is {:.3e} m from the origin, beyond {MAX_DISTANCE_M} m",
        distance(&points[i])
    ))
}

/// What is wrong with a record's numbers, if anything: each is finite;
/// then see [`implausible_labels`] and [`implausible_geometry`].
fn implausible(r: &SampleRecord, max_steps: usize) -> Option<String> {
    let finite = r.qualities.iter().all(|q| q.is_finite())
        && r.plane
            .normal
            .iter()
            .chain([&r.plane.d])
            .all(|v| v.is_finite())
        && r.start.iter().chain(&r.view).all(|v| v.is_finite())
        && r.first_centroid.iter().all(|v| v.is_finite());
    if !finite {
        return Some("a number is not finite".into());
    }
    implausible_labels(r, max_steps).or_else(|| implausible_geometry(r))
}

/// Labels the labelling cannot give: every step count is a move count
/// (1 to the header's `max_steps`), the label a direction with the fewest,
/// the earlier moves fewer than the limit, the qualities 0 to 180 degrees.
fn implausible_labels(r: &SampleRecord, max_steps: usize) -> Option<String> {
    if let Some(k) = r.steps.iter().position(|s| !(1..=max_steps).contains(s)) {
        let s = r.steps[k];
        return Some(format!(
            "field `steps[{k}]` is {s}, outside 1 to {max_steps} (the header's max_steps)"
        ));
    }
    if r.label >= 8 {
        return Some(format!("field `label` is {}, outside 0 to 7", r.label));
    }
    let fewest = r.steps.iter().min().copied().unwrap_or(0);
    if r.steps[r.label] != fewest {
        return Some(format!(
            "field `label` is {} with {} steps, but another direction has {fewest}",
            r.label, r.steps[r.label]
        ));
    }
    if r.moves_before >= max_steps.max(1) {
        return Some(format!(
            "field `moves_before` is {}, outside 0 to {}",
            r.moves_before,
            max_steps.max(1) - 1
        ));
    }
    let k = r
        .qualities
        .iter()
        .position(|q| !(0.0..=180.0).contains(q))?;
    Some(format!(
        "field `qualities[{k}]` is {}, outside 0 to 180 degrees",
        r.qualities[k]
    ))
}

/// A scene no fusion gives: angles within 4 pi, the centroid and table
/// within [`MAX_DISTANCE_M`], the plane's normal a unit vector pointing up.
fn implausible_geometry(r: &SampleRecord) -> Option<String> {
    let turned = |a: &f64| a.abs() > 2.0 * std::f64::consts::TAU;
    if r.start.iter().chain(&r.view).any(turned) {
        return Some(format!(
            "fields `start` {:?} and `view` {:?}: an angle beyond 4 pi radians",
            r.start, r.view
        ));
    }
    let far = |v: &f32| v.abs() > MAX_DISTANCE_M;
    if r.first_centroid.iter().chain([&r.plane.d]).any(far) {
        return Some(format!(
            "fields `first_centroid` {:?} and `plane.d` {}: beyond {MAX_DISTANCE_M} m from the origin",
            r.first_centroid, r.plane.d
        ));
    }
    let norm = r.plane.normal.iter().map(|v| v * v).sum::<f32>().sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Some(format!(
            "field `plane.normal` has length {norm}, where a unit vector is expected"
        ));
    }
    // Fusion orients the table's normal up, away from the table.
    (r.plane.normal[2] <= 0.0).then(|| {
        format!(
            "field `plane.normal` {:?} does not point up (its z is not positive)",
            r.plane.normal
        )
    })
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    name: &'a str,
    /// A read ran past the end of the file.
    truncated: bool,
    /// The last JSON read was not JSON at all (an implausible length, a
    /// syntax error): the bytes there may not be where a record begins.
    not_json: bool,
}

impl<'a> Cursor<'a> {
    fn corrupt(&self, reason: String) -> DatasetError {
        DatasetError::Corrupt {
            path: self.name.to_string(),
            reason,
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], DatasetError> {
        if self.at + n > self.bytes.len() {
            self.truncated = true;
            return Err(self.corrupt(format!(
                "truncated in {what} (byte {}: {n} bytes needed, {} left)",
                self.at,
                self.bytes.len() - self.at
            )));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    fn u32(&mut self, what: &str) -> Result<u32, DatasetError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn json<T: serde::de::DeserializeOwned>(&mut self, what: &str) -> Result<T, DatasetError> {
        let at = self.at;
        let n = self.u32(what)?;
        self.not_json = n > MAX_JSON;
        if self.not_json {
            return Err(self.corrupt(format!("{what} at byte {at}: length {n} is implausible")));
        }
        let b = self.take(n as usize, what)?;
        // serde's line and column count from the JSON, after the length.
        serde_json::from_slice(b).map_err(|e| {
            use serde_json::error::Category;
            self.not_json = matches!(e.classify(), Category::Syntax | Category::Eof);
            self.corrupt(format!("{what}, JSON from byte {}: {e}", at + 4))
        })
    }

    fn points(&mut self, what: &str) -> Result<Vec<P3>, DatasetError> {
        let at = self.at;
        let n = self.u32(what)?;
        if n > MAX_POINTS {
            return Err(self.corrupt(format!("{what} at byte {at}: {n} points is implausible")));
        }
        let b = self.take(n as usize * 12, what)?;
        let f = |k: usize| f32::from_le_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
        let pts: Vec<P3> = (0..n as usize)
            .map(|i| Point3::new(f(i * 12), f(i * 12 + 4), f(i * 12 + 8)))
            .collect();
        if let Some(i) = pts
            .iter()
            .position(|p| !p.coords.iter().all(|v| v.is_finite()))
        {
            return Err(self.corrupt(format!("{what}: point {i} is not finite")));
        }
        Ok(pts)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A plausible record (learn's tests use it too).
    pub(crate) fn record() -> SampleRecord {
        SampleRecord {
            object: "square_prism".into(),
            trial_seed: 0,
            moves_before: 2,
            start: [2.9, 1.0],
            view: [-2.8, 1.05],
            plane: Plane {
                normal: [0.0, 0.0, 1.0],
                d: 0.0,
            },
            first_centroid: [0.6, 0.0, 0.08],
            steps: [5, 1, 3, 5, 5, 2, 5, 5],
            qualities: [40.0, 170.0, 165.0, 0.0, 20.0, 160.0, 50.0, 90.0],
            label: 1,
        }
    }

    /// What `implausible` says of the record after `change`.
    fn said(change: impl FnOnce(&mut SampleRecord)) -> String {
        let mut r = record();
        change(&mut r);
        implausible(&r, 5).unwrap_or_default()
    }

    #[test]
    fn a_labelled_record_passes_and_each_bad_field_is_named() {
        assert_eq!(implausible(&record(), 5), None);
        assert!(said(|r| r.steps[3] = 6).contains("`steps[3]` is 6"));
        assert!(said(|r| r.label = 2).contains("`label` is 2 with 3 steps"));
        assert!(said(|r| r.moves_before = 5).contains("`moves_before` is 5"));
        assert!(said(|r| r.qualities[4] = -1.0).contains("`qualities[4]`"));
        assert!(said(|r| r.view[0] = 13.0).contains("beyond 4 pi"));
        assert!(said(|r| r.plane.d = 1e6).contains("beyond 100 m"));
        assert!(said(|r| r.plane.normal = [0.0, 0.0, 2.0]).contains("has length 2"));
        assert!(said(|r| r.plane.normal = [0.0, 0.0, -1.0]).contains("does not point up"));
    }

    #[test]
    fn a_scene_labelled_twice_is_a_copy_and_one_at_another_scale_is_not() {
        let sample = |change: &dyn Fn(&mut SampleRecord)| {
            let mut record = record();
            change(&mut record);
            let point = Point3::new(0.6, 0.0, 0.1);
            Sample {
                record,
                object: vec![point; 3],
                unexplored: vec![point; 2],
            }
        };
        let paths = [PathBuf::from("a.vds"), PathBuf::from("b.vds")];
        let mut seen = SampleSeen::default();
        assert_eq!(
            copied_sample(&[sample(&|_| ())], 0, &mut seen, &paths),
            None
        );
        // Other walks gave other labels: the same scene all the same.
        let relabelled = sample(&|r| (r.steps[1], r.label) = (2, 5));
        let e = copied_sample(&[relabelled], 1, &mut seen, &paths).unwrap_or_default();
        assert!(
            e.contains("sample 0 is the scene of sample 0 of a.vds"),
            "{e}"
        );
        let scaled = sample(&|r| r.first_centroid[2] = 0.12);
        assert_eq!(copied_sample(&[scaled], 1, &mut seen, &paths), None);
    }

    #[test]
    fn a_number_that_is_not_finite_is_named_so_before_any_range() {
        assert_eq!(
            said(|r| r.qualities[0] = f32::NAN),
            "a number is not finite"
        );
        assert_eq!(
            said(|r| r.plane.normal[2] = f32::NAN),
            "a number is not finite"
        );
        assert_eq!(
            said(|r| r.first_centroid[1] = f32::INFINITY),
            "a number is not finite"
        );
    }
}
