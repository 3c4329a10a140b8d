//! Reads a recording back: every message of every complete chunk, and, for
//! a recording cut short (a killed recorder), where and why it stops.

use crate::channels::{CYCLES, OBJECT_CLOUD, RAW_CLOUD, TABLE_CLOUD, UNEXPLORED_CLOUD};
use crate::convert::cloud_points;
use crate::error::ReadError;
use foxglove::messages::PointCloud;
use foxglove::Decode;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use vantage_schemas::Stage;

/// One recorded message.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// Its channel's topic.
    pub topic: String,
    /// Its channel's schema name (`foxglove.PointCloud`, `vantage.Cycle`, ...).
    pub schema: String,
    /// The message encoding (`protobuf` or `json`).
    pub encoding: String,
    /// Unix-epoch nanoseconds.
    pub log_time: u64,
    /// The encoded message.
    pub data: Vec<u8>,
}

/// A recording as read.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Every message, in file order.
    pub messages: Vec<RecordedMessage>,
    /// The file's `vantage` metadata record (run id, clock, ...).
    pub metadata: BTreeMap<String, String>,
    /// None for a finished recording; else why reading stopped early.
    pub cut_short: Option<String>,
    /// Each JSON topic's schema text, as the file holds it: its messages
    /// are checked against it (an older file's own, not today's).
    pub json_schemas: BTreeMap<String, String>,
}

/// Which of a cycle's clouds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudKind {
    /// The raw depth cloud (camera frame), when it was recorded.
    Raw,
    /// The fused object points.
    Object,
    /// The table's points.
    Table,
    /// The unexplored region.
    Unexplored,
}

impl CloudKind {
    /// Its topic.
    pub fn topic(self) -> &'static str {
        match self {
            CloudKind::Raw => RAW_CLOUD,
            CloudKind::Object => OBJECT_CLOUD,
            CloudKind::Table => TABLE_CLOUD,
            CloudKind::Unexplored => UNEXPLORED_CLOUD,
        }
    }
}

/// Messages in the chunks before the first whose CRC fails, or None when
/// every chunk read is intact (a cut file's torn end is the stream's to
/// report). The recorder writes its chunks uncompressed, so a chunk's CRC
/// is of the bytes as they lie.
fn messages_in_intact_chunks(bytes: &[u8]) -> Option<usize> {
    use mcap::records::Record;
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let records = mcap::read::LinearReader::new_with_options(bytes, options).ok()?;
    let mut count = 0;
    for record in records {
        match record {
            Ok(Record::Chunk { header, data }) => {
                let crc = header.uncompressed_crc;
                if header.compression.is_empty() && crc != 0 && crc32fast::hash(&data) != crc {
                    return Some(count);
                }
                let inner = mcap::read::ChunkReader::new(header, &data).ok()?;
                count += inner
                    .filter(|r| matches!(r, Ok(Record::Message { .. })))
                    .count();
            }
            Ok(Record::Message { .. }) => count += 1,
            Ok(_) => {}
            Err(_) => return None,
        }
    }
    None
}

impl Recording {
    /// Reads `path`. A recording cut short is read up to its last complete
    /// chunk (see [`Recording::cut_short`]); a file with no complete chunk,
    /// or no MCAP at all, is refused.
    pub fn read(path: &Path) -> Result<Self, ReadError> {
        // A device or a pipe would be read for ever (/dev/zero), or read
        // once and gone for the next reader.
        if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
            return Err(ReadError::Unreadable {
                path: path.to_path_buf(),
                reason: "not a regular file".into(),
            });
        }
        let bytes = std::fs::read(path).map_err(|source| ReadError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        let unreadable = |reason: String| ReadError::Unreadable {
            path: path.to_path_buf(),
            reason,
        };
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(unreadable(
                "not an MCAP file (it does not begin with MCAP's magic bytes)".into(),
            ));
        }
        // Lenient about the end (a killed recorder's file has none), strict
        // about every chunk's checksum (a flipped byte is no cloud).
        let options = mcap::read::Options::IgnoreEndMagic | mcap::read::Options::ValidateChunkCrcs;
        let stream = mcap::MessageStream::new_with_options(&bytes, options)
            .map_err(|e| unreadable(e.to_string()))?;
        let mut messages = Vec::new();
        let mut cut_short = None;
        let mut json_schemas = BTreeMap::new();
        for m in stream {
            if let Ok(m) = &m {
                let json = m
                    .channel
                    .schema
                    .as_ref()
                    .filter(|s| s.encoding == "jsonschema");
                if let Some(s) = json {
                    json_schemas
                        .entry(m.channel.topic.clone())
                        .or_insert_with(|| String::from_utf8_lossy(&s.data).into_owned());
                }
            }
            match m {
                Ok(m) => messages.push(RecordedMessage {
                    topic: m.channel.topic.clone(),
                    schema: m
                        .channel
                        .schema
                        .as_ref()
                        .map_or(String::new(), |s| s.name.clone()),
                    encoding: m.channel.message_encoding.clone(),
                    log_time: m.log_time,
                    data: m.data.into_owned(),
                }),
                Err(e) => {
                    cut_short = Some(e.to_string());
                    break;
                }
            }
        }
        // The stream checks a chunk's CRC only after it has yielded the
        // chunk's messages: keep none of a chunk that fails it.
        if let Some(intact) = messages_in_intact_chunks(&bytes) {
            messages.truncate(intact);
        }
        // A finished recording ends in its summary, footer and magic; a cut
        // one whose last chunk happens to end cleanly lacks them.
        let finished = matches!(mcap::Summary::read(&bytes), Ok(Some(_)));
        if cut_short.is_none() && !finished {
            cut_short = Some("the file ends before its summary (not finished)".into());
        }
        if messages.is_empty() && (!finished || cut_short.is_some()) {
            // Nothing readable: a finished file whose chunks this reader
            // cannot open (compressed: vantage writes them uncompressed and
            // builds no decompressor) is no recording to list.
            let why = cut_short.unwrap_or_default();
            return Err(unreadable(format!("no readable chunk ({why})")));
        }
        Ok(Self {
            path: path.to_path_buf(),
            messages,
            metadata: read_metadata(&bytes),
            cut_short,
            json_schemas,
        })
    }

    /// The messages on `topic`.
    pub fn on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a RecordedMessage> + 'a {
        self.messages.iter().filter(move |m| m.topic == topic)
    }

    /// Messages per topic.
    pub fn counts(&self) -> BTreeMap<String, usize> {
        let mut counts = BTreeMap::new();
        for m in &self.messages {
            *counts.entry(m.topic.clone()).or_insert(0) += 1;
        }
        counts
    }

    /// Decodes a protobuf message as `M`.
    pub fn decode<M: Decode>(&self, index: usize) -> Result<M, ReadError> {
        let m = &self.messages[index];
        M::decode(&m.data[..]).map_err(|e| self.decode_error(index, e.to_string()))
    }

    /// Decodes a JSON record.
    pub fn json(&self, index: usize) -> Result<serde_json::Value, ReadError> {
        serde_json::from_slice(&self.messages[index].data)
            .map_err(|e| self.decode_error(index, e.to_string()))
    }

    fn decode_error(&self, index: usize, reason: String) -> ReadError {
        let m = &self.messages[index];
        ReadError::Decode {
            path: self.path.clone(),
            index,
            topic: m.topic.clone(),
            schema: m.schema.clone(),
            reason,
        }
    }

    /// Decodes every message as its channel's schema says: the protobuf
    /// ones as Foxglove's messages, the JSON ones as JSON objects. The
    /// first message that does not decode is the error.
    pub fn check(&self) -> Result<(), ReadError> {
        use foxglove::messages::{FrameTransforms, JointStates, Log, SceneUpdate};
        // Each channel's schema parsed once; a JSON channel without one is
        // judged as one whose schema is empty (not JSON).
        let schemas: BTreeMap<&str, Result<serde_json::Value, String>> = self
            .json_schemas
            .iter()
            .map(|(topic, text)| (topic.as_str(), crate::channels::parse_schema(text)))
            .collect();
        let no_schema = crate::channels::parse_schema("");
        for (i, m) in self.messages.iter().enumerate() {
            match (m.encoding.as_str(), m.schema.as_str()) {
                ("protobuf", "foxglove.PointCloud") => self.decode::<PointCloud>(i).map(drop),
                ("protobuf", "foxglove.FrameTransforms") => {
                    self.decode::<FrameTransforms>(i).map(drop)
                }
                ("protobuf", "foxglove.SceneUpdate") => self.decode::<SceneUpdate>(i).map(drop),
                ("protobuf", "foxglove.JointStates") => self.decode::<JointStates>(i).map(drop),
                ("protobuf", "foxglove.Log") => self.decode::<Log>(i).map(drop),
                ("json", _) => {
                    let record = self.json(i)?;
                    let why = match schemas.get(m.topic.as_str()).unwrap_or(&no_schema) {
                        Ok(schema) => crate::channels::record_mismatch(schema, &record),
                        Err(why) => Some(why.clone()),
                    };
                    match why {
                        None => Ok(()),
                        Some(why) => Err(self.decode_error(i, why)),
                    }
                }
                (encoding, schema) => Err(self.decode_error(
                    i,
                    format!("no decoder for {encoding} messages of schema {schema:?}"),
                )),
            }?;
        }
        Ok(())
    }

    /// Every cycle record, in order (`vantage.Cycle`).
    pub fn cycles(&self) -> Result<Vec<serde_json::Value>, ReadError> {
        (0..self.messages.len())
            .filter(|&i| self.messages[i].topic == CYCLES)
            .map(|i| self.json(i))
            .collect()
    }

    /// The points of cycle `cycle` of episode `episode` (its last attempt:
    /// a replayed cycle was recorded again), as (x, y, z) in the cloud's
    /// frame (`world`, or `camera` for the raw cloud); the cloud is the one
    /// stamped with that cycle's capture (raw) or fusion time.
    pub fn cloud(
        &self,
        episode: u32,
        cycle: u32,
        kind: CloudKind,
    ) -> Result<Vec<[f32; 3]>, ReadError> {
        let missing = |what: String| ReadError::NotRecorded {
            path: self.path.clone(),
            what,
        };
        let record = self
            .cycles()?
            .into_iter()
            .rfind(|c| c["episode"] == episode && c["cycle"] == cycle)
            .ok_or_else(|| missing(format!("no cycle {cycle} of episode {episode} is recorded")))?;
        let stage = if kind == CloudKind::Raw {
            Stage::Capture
        } else {
            Stage::Fusion
        } as usize;
        let stamp = record["stamps_ns"][stage].as_u64().unwrap_or(0);
        let topic = kind.topic();
        let index = self
            .messages
            .iter()
            .enumerate()
            .filter(|(_, m)| m.topic == topic)
            .map(|(i, m)| (i, m.log_time))
            .collect::<Vec<_>>();
        if index.is_empty() {
            return Err(missing(format!("nothing was recorded on {topic}")));
        }
        // The writer converts stamps to Unix time with one offset: the
        // cloud's time minus the cycle's stamp is the same for all.
        let offset = self
            .epoch_offset()
            .ok_or_else(|| missing("no cycle has a grasp stamp".into()))?;
        let want = (stamp as i128 + offset) as u64;
        let (i, _) = index.into_iter().find(|(_, t)| *t == want).ok_or_else(|| {
            missing(format!(
                "no {topic} message of episode {episode} cycle {cycle}"
            ))
        })?;
        let cloud: PointCloud = self.decode(i)?;
        cloud_points(&cloud).map_err(|reason| self.decode_error(i, reason))
    }

    /// Unix time minus the loop's CLOCK_MONOTONIC, from a cycle record's
    /// grasp stamp and its message's log time.
    fn epoch_offset(&self) -> Option<i128> {
        let i = self.messages.iter().position(|m| m.topic == CYCLES)?;
        let c = self.json(i).ok()?;
        let grasp = c["stamps_ns"][Stage::Grasp as usize].as_u64()?;
        Some(self.messages[i].log_time as i128 - grasp as i128)
    }
}

/// The `vantage` metadata record, if the file has one before any cut.
fn read_metadata(bytes: &[u8]) -> BTreeMap<String, String> {
    let lenient = mcap::read::Options::IgnoreEndMagic.into();
    let Ok(records) = mcap::read::LinearReader::new_with_options(bytes, lenient) else {
        return BTreeMap::new();
    };
    for r in records {
        match r {
            Ok(mcap::records::Record::Metadata(m)) if m.name == "vantage" => return m.metadata,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    BTreeMap::new()
}
