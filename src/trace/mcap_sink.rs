//! An MCAP file of Protobuf-encoded Foxglove messages, stamped in simulation time.
//!
//! Channels are added the first time a topic is written, so every channel of a file has
//! messages. Log times are nanoseconds of simulation time since the trial's scene was built,
//! never wall time, and never go backwards: a message stamped before the last one is written
//! at the last one's time. The file is written under `<path>.part` as the trial runs and
//! renamed to `<path>` when it is finished, so that a file with the final name is always
//! complete (a killed run leaves only `.part` files, and a resumed run writes them again).

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::messages::Timestamp;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

/// Why a trace could not be written.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The file could not be created, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// A message could not be encoded.
    #[error("{path}: encoding a message on {topic}: {reason}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The encoder's reason.
        reason: String,
    },
}

/// A timestamp field of a Foxglove message from nanoseconds of simulation time.
pub fn timestamp(time_ns: u64) -> Timestamp {
    Timestamp::new((time_ns / 1_000_000_000) as u32, (time_ns % 1_000_000_000) as u32)
}

/// Simulation seconds as trace nanoseconds (negative and non-finite times are 0).
pub fn nanos(time_s: f64) -> u64 {
    if time_s.is_finite() && time_s > 0.0 { (time_s * 1e9).round() as u64 } else { 0 }
}

/// One MCAP file being written.
pub struct McapSink {
    writer: Writer<BufWriter<File>>,
    path: PathBuf,
    part: PathBuf,
    /// topic -> (channel id, next sequence number).
    channels: HashMap<String, (u16, u32)>,
    /// schema name -> schema id.
    schemas: HashMap<String, u16>,
    last_ns: u64,
    buf: Vec<u8>,
}

impl McapSink {
    /// Starts the file `path` (written as `<path>.part` until [`McapSink::finish`]), with
    /// zstd-compressed chunks.
    pub fn create(path: &Path) -> Result<Self, TraceError> {
        let mut part = path.as_os_str().to_owned();
        part.push(".part");
        let part = PathBuf::from(part);
        let file = File::create(&part).map_err(|source| TraceError::Io { path: part.clone(), source })?;
        // Trials already run in parallel on every core: compress on the trial's own thread.
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .compression_level(1)
            .library(concat!("graspbench ", env!("CARGO_PKG_VERSION")));
        let writer = options
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(|source| TraceError::Mcap { path: part.clone(), source })?;
        Ok(Self {
            writer,
            path: path.to_path_buf(),
            part,
            channels: HashMap::new(),
            schemas: HashMap::new(),
            last_ns: 0,
            buf: Vec::new(),
        })
    }

    /// The file being written (`<path>.part` until finished).
    pub fn part_path(&self) -> &Path {
        &self.part
    }

    /// The log time of the last message, nanoseconds of simulation time.
    pub fn last_ns(&self) -> u64 {
        self.last_ns
    }

    fn mcap_error(&self, source: mcap::McapError) -> TraceError {
        TraceError::Mcap { path: self.part.clone(), source }
    }

    /// Writes a message on `topic` at `time_ns` (or at the last message's time, if later).
    pub fn write<T: Encode>(&mut self, topic: &str, time_ns: u64, message: &T) -> Result<(), TraceError> {
        let time_ns = time_ns.max(self.last_ns);
        self.last_ns = time_ns;
        let (channel_id, sequence) = match self.channels.get_mut(topic) {
            Some((id, seq)) => {
                *seq += 1;
                (*id, *seq)
            }
            None => {
                let id = self.add_channel::<T>(topic)?;
                self.channels.insert(topic.to_string(), (id, 1));
                (id, 1)
            }
        };
        self.buf.clear();
        if let Some(n) = message.encoded_len() {
            self.buf.reserve(n);
        }
        message.encode(&mut self.buf).map_err(|e| TraceError::Encode {
            path: self.part.clone(),
            topic: topic.to_string(),
            reason: e.to_string(),
        })?;
        let header = MessageHeader { channel_id, sequence, log_time: time_ns, publish_time: time_ns };
        self.writer.write_to_known_channel(&header, &self.buf).map_err(|e| self.mcap_error(e))
    }

    fn add_channel<T: Encode>(&mut self, topic: &str) -> Result<u16, TraceError> {
        let schema_id = match T::get_schema() {
            None => 0,
            Some(schema) => match self.schemas.get(&schema.name) {
                Some(&id) => id,
                None => {
                    let id = self
                        .writer
                        .add_schema(&schema.name, &schema.encoding, &schema.data)
                        .map_err(|e| self.mcap_error(e))?;
                    self.schemas.insert(schema.name.clone(), id);
                    id
                }
            },
        };
        self.writer
            .add_channel(schema_id, topic, &T::get_message_encoding(), &BTreeMap::new())
            .map_err(|e| self.mcap_error(e))
    }

    /// Writes a metadata record (named key-value pairs, such as the trial's plan).
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<(), TraceError> {
        let record = Metadata { name: name.to_string(), metadata: entries };
        self.writer.write_metadata(&record).map_err(|e| self.mcap_error(e))
    }

    /// Writes the summary and the footer and gives the file its final name.
    pub fn finish(mut self) -> Result<PathBuf, TraceError> {
        self.writer.finish().map_err(|e| self.mcap_error(e))?;
        let Self { writer, path, part, .. } = self;
        let file = writer.into_inner();
        file.into_inner().map_err(|e| TraceError::Io { path: part.clone(), source: e.into_error() })?;
        std::fs::rename(&part, &path).map_err(|source| TraceError::Io { path: path.clone(), source })?;
        Ok(path)
    }
}
