//! The reader: a whole log, or a crashed one up to its last complete chunk.

use crate::channels::{
    self, CHANNELS, ChannelSpec, LOG_VERSION, METADATA_CALIBRATION, METADATA_LOG_VERSION,
    METADATA_NAME, METADATA_ROBOT_NAME, METADATA_SOFTWARE_VERSION,
};
use crate::error::LogError;
use crate::proto;
use crate::recorder::RobotInfo;
use crate::robot_description::RobotDescription;
use crate::v1;
use foxglove::messages::FrameTransforms;
use mcap::read::ChunkReader;
use mcap::records::{self, Record, op};
use prost::Message;
use std::borrow::Cow;
use std::collections::HashMap;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// One channel of a log.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelSummary {
    /// The topic, e.g. `/joint_commands`.
    pub topic: String,
    /// The schema's name, e.g. `quadwalk.JointCommands`.
    pub schema_name: String,
    /// The messages' encoding (`protobuf`, `cdr` for `/robot_description`; `json` in version 1
    /// logs).
    pub message_encoding: String,
    /// How many messages the (readable part of the) log holds on this channel.
    pub message_count: u64,
}

/// The robot a log was recorded on: its metadata record and its `/robot_description`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RobotMeta {
    /// The robot's name.
    pub name: String,
    /// The URDF XML text (empty if the log ended before its first message).
    pub urdf: String,
    /// The calibration file (TOML text).
    pub calibration: String,
    /// The version of the software that recorded the log.
    pub software_version: String,
    /// The log's version: [`LOG_VERSION`] for the logs this crate writes, 1 for the JSON logs
    /// of before.
    pub log_version: u32,
}

impl RobotMeta {
    /// The same information in the recorder's form, e.g. to record a replay.
    pub fn as_info(&self) -> RobotInfo<'_> {
        RobotInfo {
            name: &self.name,
            urdf: &self.urdf,
            calibration: &self.calibration,
            software_version: &self.software_version,
        }
    }
}

/// A message and its log time.
#[derive(Clone, Debug, PartialEq)]
pub struct Timed<T> {
    /// Log time (= publish time): simulated or robot time, nanoseconds.
    pub time_ns: u64,
    /// The message.
    pub message: T,
}

/// One tick as recorded: its joint commands and body state.
#[derive(Clone, Debug, PartialEq)]
pub struct TickRecord {
    /// Log time, nanoseconds.
    pub time_ns: u64,
    /// `/joint_commands`.
    pub joint_commands: proto::JointCommands,
    /// `/body_state`.
    pub body_state: proto::BodyState,
}

/// A message a [`LogReader`] decodes: this version's message of a channel, which the messages
/// of older logs are read into too (version 1's JSON; a protobuf message of an earlier version
/// lacks only the later fields, which read as absent or zero).
pub trait LogMessage: Sized {
    /// Decodes one message of a log of `log_version`.
    fn decode_message(log_version: u32, data: &[u8]) -> Result<Self, String>;
}

fn decode_either<V2: Message + Default, V1: serde::de::DeserializeOwned + Into<V2>>(
    log_version: u32,
    data: &[u8],
) -> Result<V2, String> {
    if log_version == 1 {
        serde_json::from_slice::<V1>(data)
            .map(Into::into)
            .map_err(|e| e.to_string())
    } else {
        V2::decode(data).map_err(|e| e.to_string())
    }
}

impl LogMessage for proto::JointCommands {
    fn decode_message(log_version: u32, data: &[u8]) -> Result<Self, String> {
        decode_either::<Self, v1::JointCommands>(log_version, data)
    }
}

impl LogMessage for proto::BodyState {
    fn decode_message(log_version: u32, data: &[u8]) -> Result<Self, String> {
        decode_either::<Self, v1::BodyState>(log_version, data)
    }
}

impl LogMessage for proto::Command {
    fn decode_message(log_version: u32, data: &[u8]) -> Result<Self, String> {
        decode_either::<Self, v1::Command>(log_version, data)
    }
}

impl LogMessage for RobotDescription {
    fn decode_message(log_version: u32, data: &[u8]) -> Result<Self, String> {
        if log_version == 1 {
            serde_json::from_slice::<v1::RobotDescription>(data)
                .map(Into::into)
                .map_err(|e| e.to_string())
        } else {
            RobotDescription::decode(data)
        }
    }
}

impl LogMessage for foxglove::messages::Log {
    fn decode_message(_: u32, data: &[u8]) -> Result<Self, String> {
        Self::decode(data).map_err(|e| e.to_string())
    }
}

impl LogMessage for FrameTransforms {
    fn decode_message(log_version: u32, data: &[u8]) -> Result<Self, String> {
        decode_either::<Self, v1::Transforms>(log_version, data)
    }
}

impl LogMessage for proto::ImuSample {
    fn decode_message(_: u32, data: &[u8]) -> Result<Self, String> {
        Self::decode(data).map_err(|e| e.to_string())
    }
}

impl LogMessage for proto::PhysicsState {
    fn decode_message(_: u32, data: &[u8]) -> Result<Self, String> {
        Self::decode(data).map_err(|e| e.to_string())
    }
}

impl LogMessage for proto::Verdict {
    fn decode_message(_: u32, data: &[u8]) -> Result<Self, String> {
        Self::decode(data).map_err(|e| e.to_string())
    }
}

/// The raw bytes of a message, as written.
impl LogMessage for Vec<u8> {
    fn decode_message(_: u32, data: &[u8]) -> Result<Self, String> {
        Ok(data.to_vec())
    }
}

/// A top-level record holding messages, schemas or channels: a chunk or a loose record.
#[derive(Clone, Copy, Debug)]
struct Item {
    op: u8,
    start: usize,
    end: usize,
}

/// A quadwalk log in memory, checked and indexed.
///
/// [`LogReader::open`] wants a finished log; [`LogReader::recover`] reads a crashed one up to
/// its last complete chunk. Both check that every channel of the log's version and the
/// metadata are there; the message iterators decode lazily and report a message that does not
/// match its schema as [`LogError::Schema`]. Logs of older versions read into the same
/// messages (version 1's JSON too; a channel newer than the log is empty); a log of a later
/// version than this crate's is refused with a message naming both versions.
#[derive(Debug)]
pub struct LogReader {
    path: PathBuf,
    bytes: Vec<u8>,
    items: Vec<Item>,
    channels: Vec<ChannelSummary>,
    channel_ids: HashMap<String, u16>,
    robot: RobotMeta,
    complete: bool,
    end_offset: u64,
}

impl LogReader {
    /// Opens a finished log. A log without its end (a crashed recorder) is
    /// [`LogError::Truncated`]; use [`LogReader::recover`] for it.
    pub fn open(path: impl AsRef<Path>) -> Result<LogReader, LogError> {
        LogReader::load(path.as_ref(), false)
    }

    /// Opens a log that may be truncated: everything up to its last complete chunk (every tick
    /// up to the recorder's last flush). A finished log reads as with [`LogReader::open`].
    pub fn recover(path: impl AsRef<Path>) -> Result<LogReader, LogError> {
        LogReader::load(path.as_ref(), true)
    }

    /// The log file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Every channel, sorted by topic.
    pub fn channels(&self) -> &[ChannelSummary] {
        &self.channels
    }

    /// The channel of `topic`.
    pub fn channel(&self, topic: &str) -> Option<&ChannelSummary> {
        self.channels.iter().find(|c| c.topic == topic)
    }

    /// The robot the log was recorded on.
    pub fn robot(&self) -> &RobotMeta {
        &self.robot
    }

    /// True when the recorder finished the log (its data end and footer are there).
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// Where the readable part of the file ends, bytes (the file's length unless recovered).
    pub fn readable_len(&self) -> u64 {
        self.end_offset
    }

    /// Every tick: `/joint_commands` and `/body_state` paired by tick, in recorded order.
    pub fn ticks(&self) -> Ticks<'_> {
        Ticks {
            raw: self.raw(&[channels::JOINT_COMMANDS, channels::BODY_STATE]),
            pending: None,
            done: false,
        }
    }

    /// Every `/command`.
    pub fn commands(&self) -> Messages<'_, proto::Command> {
        self.messages(channels::COMMAND)
    }

    /// Every `/events` message (none in a version 1 log).
    pub fn events(&self) -> Messages<'_, foxglove::messages::Log> {
        self.messages(channels::EVENTS)
    }

    /// Every `/imu` message: the IMU's samples and changes of its status (none in a log of
    /// before version 4, nor in a run without an IMU).
    pub fn imu(&self) -> Messages<'_, proto::ImuSample> {
        self.messages(channels::IMU)
    }

    /// Every `/tf`.
    pub fn transforms(&self) -> Messages<'_, FrameTransforms> {
        self.messages(channels::TF)
    }

    /// Every message of one of the channels, decoded as `T` (e.g. [`proto::JointCommands`],
    /// or `Vec<u8>` for the bytes as written).
    pub fn messages<T: LogMessage>(&self, channel: ChannelSpec) -> Messages<'_, T> {
        Messages {
            raw: self.raw(&[channel]),
            _message: PhantomData,
        }
    }

    fn raw(&self, specs: &[ChannelSpec]) -> RawMessages<'_> {
        let mut wanted = [None; 2];
        for (slot, spec) in wanted.iter_mut().zip(specs) {
            *slot = self.channel_ids.get(spec.topic).map(|id| (*id, spec.topic));
        }
        RawMessages {
            reader: self,
            wanted,
            next_item: 0,
            current: None,
            done: false,
        }
    }

    fn load(path: &Path, recover: bool) -> Result<LogReader, LogError> {
        let bytes = std::fs::read(path).map_err(|e| LogError::io(path, e))?;
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(LogError::not_quadwalk(path, "not an MCAP file (no magic)"));
        }
        let scan = scan(path, &bytes)?;
        let complete = scan.truncated_at.is_none();
        if let (Some(offset), false) = (scan.truncated_at, recover) {
            return Err(LogError::Truncated {
                path: path.to_path_buf(),
                offset: offset as u64,
            });
        }

        // Index every record; in recovery a last chunk that does not read is the crash's.
        let mut index = Index::default();
        let mut items = scan.items;
        let mut end_offset = scan.truncated_at.unwrap_or(bytes.len());
        let mut keep = items.len();
        for (i, item) in items.iter().enumerate() {
            let mut found = Index::default();
            match found.add_item(&bytes, item) {
                Ok(()) => index.merge(found),
                Err(_) if recover && !complete && i + 1 == items.len() => {
                    keep = i;
                    end_offset = item.start - 9;
                }
                Err(e) => return Err(LogError::mcap(path, e)),
            }
        }
        items.truncate(keep);
        if !complete && items.is_empty() {
            return Err(LogError::Truncated {
                path: path.to_path_buf(),
                offset: end_offset as u64,
            });
        }

        let metadata = scan
            .metadata
            .into_iter()
            .find(|m| m.name == METADATA_NAME)
            .ok_or_else(|| {
                LogError::not_quadwalk(path, format!("no `{METADATA_NAME}` metadata record"))
            })?;
        let get = |key: &str| metadata.metadata.get(key).cloned().unwrap_or_default();
        let log_version = match metadata.metadata.get(METADATA_LOG_VERSION) {
            None => 1,
            Some(v) => v.parse::<u32>().map_err(|_| {
                LogError::not_quadwalk(path, format!("log_version `{v}` is not a number"))
            })?,
        };
        if log_version > LOG_VERSION {
            return Err(LogError::not_quadwalk(
                path,
                format!(
                    "it is a log of version {log_version}, and this quadwalk reads versions 1 to \
                     {LOG_VERSION}: open it with the quadwalk that wrote it ({})",
                    get(METADATA_SOFTWARE_VERSION)
                ),
            ));
        }
        let mut robot = RobotMeta {
            name: get(METADATA_ROBOT_NAME),
            urdf: String::new(),
            calibration: get(METADATA_CALIBRATION),
            software_version: get(METADATA_SOFTWARE_VERSION),
            log_version,
        };

        let mut channels = Vec::new();
        let mut channel_ids = HashMap::new();
        for (id, ch) in &index.channels {
            let schema_name = index
                .schemas
                .get(&ch.schema_id)
                .map(|s| s.0.clone())
                .unwrap_or_default();
            channels.push(ChannelSummary {
                topic: ch.topic.clone(),
                schema_name,
                message_encoding: ch.message_encoding.clone(),
                message_count: index.counts.get(id).copied().unwrap_or(0),
            });
            channel_ids.entry(ch.topic.clone()).or_insert(*id);
        }
        channels.sort_by(|a, b| a.topic.cmp(&b.topic));
        for spec in CHANNELS {
            // A channel newer than the log is not in it (`/tf_static` and `/events` since
            // version 2, `/imu` since version 4).
            if log_version < channels::since_version(spec) {
                continue;
            }
            let (schema_name, schema_encoding, message_encoding) = if log_version == 1 {
                let name = if spec == channels::ROBOT_DESCRIPTION {
                    v1::ROBOT_DESCRIPTION_SCHEMA
                } else {
                    spec.schema_name
                };
                (name, v1::SCHEMA_ENCODING, v1::MESSAGE_ENCODING)
            } else {
                (
                    spec.schema_name,
                    spec.schema_encoding(),
                    spec.message_encoding(),
                )
            };
            let Some(id) = channel_ids.get(spec.topic) else {
                return Err(LogError::not_quadwalk(
                    path,
                    format!("no {} channel", spec.topic),
                ));
            };
            let ch = &index.channels[id];
            let (name, encoding) = index
                .schemas
                .get(&ch.schema_id)
                .map(|s| (s.0.as_str(), s.1.as_str()))
                .unwrap_or(("", ""));
            if name != schema_name
                || encoding != schema_encoding
                || ch.message_encoding != message_encoding
            {
                return Err(LogError::schema(
                    path,
                    spec.topic,
                    format!(
                        "schema `{name}` ({encoding}, messages {}), expected `{schema_name}` \
                         ({schema_encoding}, messages {message_encoding}) in a log of version \
                         {log_version}",
                        ch.message_encoding
                    ),
                ));
            }
        }

        let mut reader = LogReader {
            path: path.to_path_buf(),
            bytes,
            items,
            channels,
            channel_ids,
            robot: RobotMeta {
                log_version,
                ..RobotMeta::default()
            },
            complete,
            end_offset: end_offset as u64,
        };
        if let Some(first) = reader
            .messages::<RobotDescription>(channels::ROBOT_DESCRIPTION)
            .next()
        {
            robot.urdf = first?.message.data;
        }
        reader.robot = robot;
        Ok(reader)
    }
}

/// The top-level records of a file.
struct Scan {
    items: Vec<Item>,
    metadata: Vec<records::Metadata>,
    /// Where the file stops making sense, if it has no data end and footer.
    truncated_at: Option<usize>,
}

/// Walks the file's top-level records (opcode, u64 length, body). Cheap: nothing decompresses.
fn scan(path: &Path, bytes: &[u8]) -> Result<Scan, LogError> {
    const OP_LEN: usize = 9;
    let mut scan = Scan {
        items: Vec::new(),
        metadata: Vec::new(),
        truncated_at: None,
    };
    let mut pos = mcap::MAGIC.len();
    loop {
        let rest = &bytes[pos..];
        let Some((head, tail)) = rest.split_first_chunk::<OP_LEN>() else {
            scan.truncated_at = Some(pos);
            return Ok(scan);
        };
        let opcode = head[0];
        let mut len = [0u8; 8];
        len.copy_from_slice(&head[1..]);
        let len = u64::from_le_bytes(len);
        // An open chunk's placeholder length is u64::MAX: it, too, ends the readable part.
        let Some(len) = usize::try_from(len).ok().filter(|len| *len <= tail.len()) else {
            scan.truncated_at = Some(pos);
            return Ok(scan);
        };
        let (start, end) = (pos + OP_LEN, pos + OP_LEN + len);
        match opcode {
            op::CHUNK | op::SCHEMA | op::CHANNEL | op::MESSAGE => scan.items.push(Item {
                op: opcode,
                start,
                end,
            }),
            op::METADATA => match mcap::parse_record(opcode, &bytes[start..end]) {
                Ok(Record::Metadata(m)) => scan.metadata.push(m),
                Ok(_) => {}
                Err(e) => return Err(LogError::mcap(path, e)),
            },
            op::DATA_END => {
                if mcap::read::footer(bytes).is_err() {
                    scan.truncated_at = Some(end);
                }
                return Ok(scan);
            }
            _ => {}
        }
        pos = end;
    }
}

/// The records of one item: a chunk's, decompressed, or the loose record itself.
enum ItemRecords<'a> {
    Chunk(ChunkReader<'a>),
    One(Option<mcap::McapResult<Record<'a>>>),
}

impl<'a> ItemRecords<'a> {
    fn new(bytes: &'a [u8], item: &Item) -> mcap::McapResult<ItemRecords<'a>> {
        let body = &bytes[item.start..item.end];
        if item.op != op::CHUNK {
            return Ok(ItemRecords::One(Some(mcap::parse_record(item.op, body))));
        }
        match mcap::parse_record(op::CHUNK, body)? {
            Record::Chunk {
                header,
                data: Cow::Borrowed(data),
            } => Ok(ItemRecords::Chunk(ChunkReader::new(header, data)?)),
            _ => Err(mcap::McapError::BadIndex),
        }
    }
}

impl<'a> Iterator for ItemRecords<'a> {
    type Item = mcap::McapResult<Record<'a>>;

    fn next(&mut self) -> Option<Self::Item> {
        match self {
            ItemRecords::Chunk(reader) => reader.next(),
            ItemRecords::One(record) => record.take(),
        }
    }
}

/// Schemas (name, encoding), channels and message counts.
#[derive(Default)]
struct Index {
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, records::Channel>,
    counts: HashMap<u16, u64>,
}

impl Index {
    /// Reads every record of `item`, checking the chunk's CRC.
    fn add_item(&mut self, bytes: &[u8], item: &Item) -> mcap::McapResult<()> {
        for record in ItemRecords::new(bytes, item)? {
            match record? {
                Record::Schema { header, .. } => {
                    self.schemas
                        .insert(header.id, (header.name, header.encoding));
                }
                Record::Channel(channel) => {
                    self.channels.insert(channel.id, channel);
                }
                Record::Message { header, .. } => {
                    *self.counts.entry(header.channel_id).or_insert(0) += 1;
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn merge(&mut self, other: Index) {
        self.schemas.extend(other.schemas);
        self.channels.extend(other.channels);
        for (id, n) in other.counts {
            *self.counts.entry(id).or_insert(0) += n;
        }
    }
}

/// Messages of up to two channels, raw, in file order.
struct RawMessages<'a> {
    reader: &'a LogReader,
    wanted: [Option<(u16, &'static str)>; 2],
    next_item: usize,
    current: Option<ItemRecords<'a>>,
    done: bool,
}

/// One raw message: its topic, log time and bytes.
struct Raw<'a> {
    topic: &'static str,
    time_ns: u64,
    data: Cow<'a, [u8]>,
}

impl<'a> Iterator for RawMessages<'a> {
    type Item = Result<Raw<'a>, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let Some(records) = self.current.as_mut() else {
                let Some(item) = self.reader.items.get(self.next_item) else {
                    self.done = true;
                    break;
                };
                self.next_item += 1;
                match ItemRecords::new(&self.reader.bytes, item) {
                    Ok(records) => self.current = Some(records),
                    Err(e) => {
                        self.done = true;
                        return Some(Err(LogError::mcap(&self.reader.path, e)));
                    }
                }
                continue;
            };
            match records.next() {
                None => self.current = None,
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(LogError::mcap(&self.reader.path, e)));
                }
                Some(Ok(Record::Message { header, data })) => {
                    let wanted = self
                        .wanted
                        .iter()
                        .flatten()
                        .find(|(id, _)| *id == header.channel_id);
                    if let Some((_, topic)) = wanted {
                        return Some(Ok(Raw {
                            topic,
                            time_ns: header.log_time,
                            data,
                        }));
                    }
                }
                Some(Ok(_)) => {}
            }
        }
        None
    }
}

fn decode<T: LogMessage>(reader: &LogReader, raw: &Raw<'_>) -> Result<T, LogError> {
    T::decode_message(reader.robot.log_version, &raw.data).map_err(|e| {
        LogError::schema(
            &reader.path,
            raw.topic,
            format!(
                "the message at {} ns does not match its schema: {e}",
                raw.time_ns
            ),
        )
    })
}

/// Typed messages of one channel: see [`LogReader::messages`].
pub struct Messages<'a, T> {
    raw: RawMessages<'a>,
    _message: PhantomData<fn() -> T>,
}

impl<T: LogMessage> Iterator for Messages<'_, T> {
    type Item = Result<Timed<T>, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        let raw = match self.raw.next()? {
            Ok(raw) => raw,
            Err(e) => return Some(Err(e)),
        };
        Some(decode(self.raw.reader, &raw).map(|message| Timed {
            time_ns: raw.time_ns,
            message,
        }))
    }
}

/// Every tick of a log: see [`LogReader::ticks`].
pub struct Ticks<'a> {
    raw: RawMessages<'a>,
    pending: Option<(u64, proto::JointCommands)>,
    done: bool,
}

impl Ticks<'_> {
    fn fail(&mut self, topic: &str, detail: String) -> Option<Result<TickRecord, LogError>> {
        self.done = true;
        Some(Err(LogError::schema(&self.raw.reader.path, topic, detail)))
    }
}

impl Iterator for Ticks<'_> {
    type Item = Result<TickRecord, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let raw = match self.raw.next() {
                Some(Ok(raw)) => raw,
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                None => {
                    self.done = true;
                    let (_, joints) = self.pending.take()?;
                    return self.fail(
                        channels::BODY_STATE.topic,
                        format!("tick {} has joint commands but no body state", joints.tick),
                    );
                }
            };
            let reader = self.raw.reader;
            if raw.topic == channels::JOINT_COMMANDS.topic {
                let joints: proto::JointCommands = match decode(reader, &raw) {
                    Ok(m) => m,
                    Err(e) => {
                        self.done = true;
                        return Some(Err(e));
                    }
                };
                if let Some((_, earlier)) = self.pending.replace((raw.time_ns, joints)) {
                    return self.fail(
                        channels::BODY_STATE.topic,
                        format!("tick {} has joint commands but no body state", earlier.tick),
                    );
                }
            } else {
                let body: proto::BodyState = match decode(reader, &raw) {
                    Ok(m) => m,
                    Err(e) => {
                        self.done = true;
                        return Some(Err(e));
                    }
                };
                match self.pending.take() {
                    Some((time_ns, joints)) if joints.tick == body.tick => {
                        return Some(Ok(TickRecord {
                            time_ns,
                            joint_commands: joints,
                            body_state: body,
                        }));
                    }
                    _ => {
                        return self.fail(
                            channels::JOINT_COMMANDS.topic,
                            format!("tick {} has a body state but no joint commands", body.tick),
                        );
                    }
                }
            }
        }
        None
    }
}
