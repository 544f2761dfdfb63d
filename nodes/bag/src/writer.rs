//! The episode file writer.

use std::collections::{BTreeMap, HashMap};
use std::fs::{self, File};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use crate::qos::OfferedQos;

/// Written into every file's header, so a reader knows what produced it.
pub const LIBRARY: &str = concat!("toddler/", env!("CARGO_PKG_VERSION"), "; mcap-rust/0.26");

#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: MCAP: {source}")]
    Mcap { path: PathBuf, source: mcap::McapError },
    #[error("{path}: topic {topic}: {source}")]
    Schema {
        path: PathBuf,
        topic: String,
        source: toddler_msgs::definition::DefinitionError,
    },
    #[error("{path}: topic {topic} was recorded as {first}, now offered as {now}")]
    TypeChanged {
        path: PathBuf,
        topic: String,
        first: String,
        now: String,
    },
}

/// One episode's MCAP file. Files are written as `<name>.mcap.part` and
/// renamed on [`EpisodeBag::finish`], so a file without the suffix is always
/// complete and readable.
pub struct EpisodeBag {
    writer: Writer<BufWriter<File>>,
    part: PathBuf,
    path: PathBuf,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, (u16, String)>,
    sequence: u32,
}

impl EpisodeBag {
    /// Creates the file and writes the episode's metadata (run id, episode,
    /// seed, slope, θ at start, software version, ...) as a record named
    /// `episode`, before any schema or message.
    pub fn create(path: &Path, metadata: &BTreeMap<String, String>) -> Result<Self, BagError> {
        let part = path.with_extension("mcap.part");
        let io = |source| BagError::Io {
            path: part.clone(),
            source,
        };
        if let Some(dir) = part.parent() {
            fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(&part).map_err(io)?;
        let mcap_err = |source| BagError::Mcap {
            path: part.clone(),
            source,
        };
        let mut writer = WriteOptions::new()
            .profile("ros2")
            .library(LIBRARY)
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        writer
            .write_metadata(&Metadata {
                name: "episode".into(),
                metadata: metadata.clone(),
            })
            .map_err(mcap_err)?;
        Ok(EpisodeBag {
            writer,
            part,
            path: path.to_path_buf(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: 0,
        })
    }

    /// Records one serialised sample (a CDR payload with its 4-byte
    /// encapsulation header) of `type_name` (`pkg/msg/Type`) on `topic` at
    /// simulated time `time_ns`. The channel and its schema are created on a
    /// topic's first message, so no chunk ever holds only channel records.
    pub fn write(
        &mut self,
        topic: &str,
        type_name: &str,
        qos: OfferedQos,
        time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), BagError> {
        let channel = self.channel(topic, type_name, qos)?;
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    sequence: self.sequence,
                    log_time: time_ns,
                    publish_time: time_ns,
                },
                cdr,
            )
            .map_err(|source| BagError::Mcap {
                path: self.part.clone(),
                source,
            })?;
        self.sequence = self.sequence.wrapping_add(1);
        Ok(())
    }

    fn channel(&mut self, topic: &str, type_name: &str, qos: OfferedQos) -> Result<u16, BagError> {
        if let Some((id, ty)) = self.channels.get(topic) {
            if ty != type_name {
                return Err(BagError::TypeChanged {
                    path: self.part.clone(),
                    topic: topic.into(),
                    first: ty.clone(),
                    now: type_name.into(),
                });
            }
            return Ok(*id);
        }
        let mcap_err = |source| BagError::Mcap {
            path: self.part.clone(),
            source,
        };
        let schema_err = |source| BagError::Schema {
            path: self.part.clone(),
            topic: topic.into(),
            source,
        };
        let schema = match self.schemas.get(type_name) {
            Some(id) => *id,
            None => {
                let text = toddler_msgs::definition::schema_text(type_name).map_err(schema_err)?;
                let id = self
                    .writer
                    .add_schema(type_name, "ros2msg", text.as_bytes())
                    .map_err(mcap_err)?;
                self.schemas.insert(type_name.into(), id);
                id
            }
        };
        // rosbag2 (Jazzy and later) writes the REP-2011 type hash beside the QoS.
        let hash = toddler_msgs::type_hash::rihs01(type_name).map_err(schema_err)?;
        let meta = BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos.to_yaml()),
            ("topic_type_hash".to_string(), hash),
        ]);
        let id = self.writer.add_channel(schema, topic, "cdr", &meta).map_err(mcap_err)?;
        self.channels.insert(topic.into(), (id, type_name.into()));
        Ok(id)
    }

    /// Writes the `episode_end` metadata record (after the last message),
    /// the summary section, and renames the file to its final name.
    pub fn finish(mut self, end: &BTreeMap<String, String>) -> Result<PathBuf, BagError> {
        let mcap_err = |source| BagError::Mcap {
            path: self.part.clone(),
            source,
        };
        self.writer
            .write_metadata(&Metadata {
                name: "episode_end".into(),
                metadata: end.clone(),
            })
            .map_err(mcap_err)?;
        self.writer.finish().map_err(mcap_err)?;
        // Flush and close the file before the rename.
        let EpisodeBag { writer, part, path, .. } = self;
        let io = |source| BagError::Io {
            path: path.clone(),
            source,
        };
        drop(writer.into_inner().into_inner().map_err(|e| io(e.into_error()))?);
        fs::rename(&part, &path).map_err(io)?;
        Ok(path)
    }
}
