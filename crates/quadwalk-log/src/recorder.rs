//! The recorder: the caller serialises, a writer thread compresses and writes.
//!
//! ```text
//! record_tick ─► the tick's messages filled in place (crate::TickMessages), prost-encoded
//!               into the batch buffer
//!             ─► (every 64 KiB or at a flush) batch ─► bounded queue ─► writer thread
//! writer thread: mcap::Writer (zstd chunks) ─► BufWriter<File>; flush jobs close the chunk
//! ```
//! The caller decides where chunks end (always between two ticks), so the writer thread only
//! follows orders; batches come back for reuse, so steady-state recording allocates nothing.

use crate::channels::index::{
    BODY_STATE, COMMAND, EVENTS, IMU, JOINT_COMMANDS, PHYSICS_STATE, PHYSICS_VERDICT,
    ROBOT_DESCRIPTION, TF, TF_STATIC,
};
use crate::channels::{
    CHANNELS, ChannelSpec, LOG_VERSION, METADATA_CALIBRATION, METADATA_LOG_VERSION, METADATA_NAME,
    METADATA_ROBOT_NAME, METADATA_SOFTWARE_VERSION, PHYSICS_CHANNELS,
};
use crate::encode::{EventLevel, TickMessages};
use crate::error::LogError;
use crate::proto;
use crate::robot_description::RobotDescription;
use mcap::records::{MessageHeader, Metadata};
use prost::Message;
use quadwalk_core::{Command, RobotConfig, TickOutput};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

/// What the log says about the robot, written once when the recorder is created.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobotInfo<'a> {
    /// The robot's name.
    pub name: &'a str,
    /// The URDF XML text, published on `/robot_description`.
    pub urdf: &'a str,
    /// The calibration file (TOML text).
    pub calibration: &'a str,
    /// The version of the software recording the log.
    pub software_version: &'a str,
}

/// How the recorder writes. [`RecorderOptions::default`] is what [`Recorder::create`] uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecorderOptions {
    /// The open chunk is closed (compressed, written and handed to the operating system) before
    /// the first tick that is this much recorded time after the chunk's first tick,
    /// nanoseconds. A crash loses at most this much of the log. Default: one second.
    pub flush_interval_ns: u64,
    /// The open chunk is also closed once it holds this many uncompressed bytes (a bound for
    /// recorded time that stands still or runs backwards). Default: 8 MiB.
    pub max_chunk_bytes: u64,
    /// zstd compression level (1–19; 0 is zstd's default, 3). Default: 9.
    pub zstd_level: u32,
    /// Batches of serialised messages the writer thread may lag behind before a record call
    /// waits for it (each holds up to 64 KiB, about 0.1 s at 100 Hz). Default: 32.
    pub queue_batches: usize,
    /// Also register the physics channels ([`PHYSICS_CHANNELS`]) for
    /// [`Recorder::record_physics`] and [`Recorder::record_verdict`]. Default: false.
    pub physics: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            flush_interval_ns: 1_000_000_000,
            max_chunk_bytes: 8 << 20,
            zstd_level: 9,
            queue_batches: 32,
            physics: false,
        }
    }
}

/// Serialised messages on their way to the writer thread.
#[derive(Default)]
struct Batch {
    bytes: Vec<u8>,
    messages: Vec<(MessageHeader, usize)>,
}

/// A batch is sent once it holds this many bytes.
const BATCH_BYTES: usize = 64 << 10;

impl Batch {
    fn with_capacity() -> Batch {
        Batch {
            bytes: Vec::with_capacity(BATCH_BYTES + (16 << 10)),
            messages: Vec::with_capacity(64),
        }
    }

    fn is_empty(&self) -> bool {
        self.messages.is_empty()
    }

    fn clear(&mut self) {
        self.bytes.clear();
        self.messages.clear();
    }
}

enum Job {
    Write(Batch),
    /// Close the chunk; then record `tick` as flushed and answer on `done`, if given.
    Flush {
        tick: Option<u64>,
        done: Option<SyncSender<()>>,
    },
}

/// The caller's end of the writer thread.
struct Worker {
    jobs: SyncSender<Job>,
    recycled: Receiver<Batch>,
    thread: JoinHandle<Result<(), LogError>>,
}

/// One channel's id and next sequence number.
#[derive(Clone, Copy, Debug)]
struct Channel {
    id: u16,
    sequence: u32,
}

/// Records a run into an MCAP file (see the crate docs for the channels).
///
/// Call [`Recorder::record_tick`] with every tick's output and [`Recorder::record_command`]
/// with every command received, then [`Recorder::finish`]. The calling thread only serialises;
/// a writer thread compresses and writes, so a slow disk never stalls the control loop (until
/// [`RecorderOptions::queue_batches`] are waiting). An error of the writer thread is returned
/// by the next call. Dropping an unfinished recorder finishes it and ignores any error; a
/// process killed mid-run leaves a file that [`crate::LogReader::recover`] reads up to the
/// last closed chunk.
///
/// Ctrl-C belongs to the program: set a flag in the handler and call `finish` from the loop
/// (it is idempotent), or let the recorder drop as `main` returns.
pub struct Recorder {
    path: PathBuf,
    options: RecorderOptions,
    worker: Option<Worker>,
    flushed: Arc<AtomicU64>,
    channels: [Channel; CHANNELS.len()],
    /// The physics channels, when registered.
    physics: Option<[Channel; PHYSICS_CHANNELS.len()]>,
    /// The robot description, until it is written before the first message.
    urdf: Option<String>,
    batch: Batch,
    messages: TickMessages,
    /// Recorded time of the open chunk's first message, if a chunk is open.
    chunk_start_ns: Option<u64>,
    chunk_bytes: u64,
    last_tick: Option<u64>,
    ticks: u64,
}

impl Recorder {
    /// Creates (or truncates) `path` and writes the robot's metadata and the channels.
    pub fn create(
        path: impl AsRef<Path>,
        robot: &RobotInfo<'_>,
        config: &RobotConfig,
    ) -> Result<Recorder, LogError> {
        Recorder::create_with_options(path, robot, config, RecorderOptions::default())
    }

    /// [`Recorder::create`] with explicit options.
    pub fn create_with_options(
        path: impl AsRef<Path>,
        robot: &RobotInfo<'_>,
        config: &RobotConfig,
        options: RecorderOptions,
    ) -> Result<Recorder, LogError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|e| LogError::io(&path, e))?;
        let write_options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.zstd_level)
            // The writer thread is the compression thread.
            .compression_threads(0)
            // The recorder closes chunks itself, always between two ticks.
            .chunk_size(None)
            .library(format!(
                "quadwalk-log/{} {}",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ));
        let mcap_err = |e| LogError::mcap(&path, e);
        let mut writer = write_options
            .create(BufWriter::with_capacity(256 << 10, file))
            .map_err(mcap_err)?;

        let metadata = BTreeMap::from([
            (METADATA_ROBOT_NAME.to_string(), robot.name.to_string()),
            (
                METADATA_CALIBRATION.to_string(),
                robot.calibration.to_string(),
            ),
            (
                METADATA_SOFTWARE_VERSION.to_string(),
                robot.software_version.to_string(),
            ),
            (METADATA_LOG_VERSION.to_string(), LOG_VERSION.to_string()),
        ]);
        writer
            .write_metadata(&Metadata {
                name: METADATA_NAME.to_string(),
                metadata,
            })
            .map_err(mcap_err)?;

        let mut register = |spec: ChannelSpec| -> Result<Channel, LogError> {
            let schema = writer
                .add_schema(
                    spec.schema_name,
                    spec.schema_encoding(),
                    &spec.schema_data(),
                )
                .map_err(mcap_err)?;
            let id = writer
                .add_channel(
                    schema,
                    spec.topic,
                    spec.message_encoding(),
                    &BTreeMap::new(),
                )
                .map_err(mcap_err)?;
            Ok(Channel { id, sequence: 0 })
        };
        let mut channels = [Channel { id: 0, sequence: 0 }; CHANNELS.len()];
        for (slot, spec) in channels.iter_mut().zip(CHANNELS) {
            *slot = register(spec)?;
        }
        let physics = if options.physics {
            let mut physics = [Channel { id: 0, sequence: 0 }; PHYSICS_CHANNELS.len()];
            for (slot, spec) in physics.iter_mut().zip(PHYSICS_CHANNELS) {
                *slot = register(spec)?;
            }
            Some(physics)
        } else {
            None
        };
        let messages = TickMessages::new(&config.geometry);

        let flushed = Arc::new(AtomicU64::new(0));
        let (jobs, queue) = sync_channel(options.queue_batches.max(1));
        let (recycle, recycled) = channel();
        let thread = {
            let (thread_path, flushed) = (path.clone(), Arc::clone(&flushed));
            std::thread::Builder::new()
                .name("quadwalk-log".into())
                .spawn(move || write_loop(&thread_path, writer, &queue, &recycle, &flushed))
                .map_err(|e| LogError::io(&path, e))?
        };

        Ok(Recorder {
            path,
            options,
            worker: Some(Worker {
                jobs,
                recycled,
                thread,
            }),
            flushed,
            channels,
            physics,
            urdf: Some(robot.urdf.to_string()),
            batch: Batch::with_capacity(),
            messages,
            chunk_start_ns: None,
            chunk_bytes: 0,
            last_tick: None,
            ticks: 0,
        })
    }

    /// Records one tick at `time_ns` (simulated or robot time, nanoseconds): `/joint_commands`,
    /// `/body_state` and `/tf`. Closes the open chunk first when it spans a flush interval.
    pub fn record_tick(&mut self, time_ns: u64, out: &TickOutput) -> Result<(), LogError> {
        self.before_write(time_ns)?;
        self.messages.update(time_ns, out);
        let Recorder {
            batch,
            channels,
            messages,
            ..
        } = self;
        let mut bytes = append(
            batch,
            &mut channels[JOINT_COMMANDS],
            time_ns,
            &messages.joint_commands,
        );
        bytes += append(
            batch,
            &mut channels[BODY_STATE],
            time_ns,
            &messages.body_state,
        );
        bytes += append(batch, &mut channels[TF], time_ns, &messages.tf);
        self.chunk_bytes += bytes;
        self.last_tick = Some(out.tick);
        self.ticks += 1;
        self.after_write()
    }

    /// Records one command at `time_ns` on `/command`.
    pub fn record_command(&mut self, time_ns: u64, command: &Command) -> Result<(), LogError> {
        self.before_write(time_ns)?;
        let msg = proto::Command::from(command);
        let channel = &mut self.channels[COMMAND];
        self.chunk_bytes += append(&mut self.batch, channel, time_ns, &msg);
        self.after_write()
    }

    /// Records an event at `time_ns` on `/events`: `source` says who saw it (`robot`, `link`,
    /// `viewer`), `text` what happened, in one line.
    pub fn record_event(
        &mut self,
        time_ns: u64,
        level: EventLevel,
        source: &str,
        text: &str,
    ) -> Result<(), LogError> {
        self.before_write(time_ns)?;
        let msg = crate::encode::event(time_ns, level, source, text);
        let channel = &mut self.channels[EVENTS];
        self.chunk_bytes += append(&mut self.batch, channel, time_ns, &msg);
        self.after_write()
    }

    /// Records `imu` on `/imu` at `time_ns` (the time of its tick).
    ///
    /// Which steps get a message is the caller's: every sample, and a step without one when
    /// the status (or its error) changed (see `proto/quadwalk/imu.proto`).
    pub fn record_imu(&mut self, time_ns: u64, imu: &crate::ImuRecord<'_>) -> Result<(), LogError> {
        self.before_write(time_ns)?;
        self.messages.update_imu(imu);
        let channel = &mut self.channels[IMU];
        self.chunk_bytes += append(&mut self.batch, channel, time_ns, &self.messages.imu);
        self.after_write()
    }

    /// Records what the physics measured at `time_ns` on `/physics/state` (a recorder created
    /// with [`RecorderOptions::physics`]; [`LogError::NoPhysics`] otherwise).
    pub fn record_physics(
        &mut self,
        time_ns: u64,
        state: &proto::PhysicsState,
    ) -> Result<(), LogError> {
        self.record_on_physics(PHYSICS_STATE, time_ns, state)
    }

    /// Records the run's verdict at `time_ns` on `/physics/verdict` (as
    /// [`Recorder::record_physics`]).
    pub fn record_verdict(
        &mut self,
        time_ns: u64,
        verdict: &proto::Verdict,
    ) -> Result<(), LogError> {
        self.record_on_physics(PHYSICS_VERDICT, time_ns, verdict)
    }

    fn record_on_physics(
        &mut self,
        index: usize,
        time_ns: u64,
        msg: &impl Message,
    ) -> Result<(), LogError> {
        if self.physics.is_none() {
            return Err(LogError::NoPhysics {
                path: self.path.clone(),
            });
        }
        self.before_write(time_ns)?;
        if let Some(channel) = self.physics.as_mut().and_then(|p| p.get_mut(index)) {
            self.chunk_bytes += append(&mut self.batch, channel, time_ns, msg);
        }
        self.after_write()
    }

    /// Closes the open chunk and waits until everything recorded so far is written to the
    /// operating system (on disk even if the process dies next).
    pub fn flush(&mut self) -> Result<(), LogError> {
        let (done, wait) = sync_channel(1);
        self.send_flush(Some(done))?;
        if wait.recv().is_err() {
            return Err(self.fail());
        }
        Ok(())
    }

    /// Writes the last chunk, the summary and the footer, syncs the file to disk and ends the
    /// writer thread.
    ///
    /// Idempotent: once finished (even by a failed call) it returns `Ok(())`, and the record
    /// calls return [`LogError::Finished`]. After an error the file is as a crash leaves it.
    pub fn finish(&mut self) -> Result<(), LogError> {
        if self.worker.is_none() {
            return Ok(());
        }
        // With nothing recorded the robot description still belongs in the log.
        self.write_robot_description(0);
        let sent = self.send_batch();
        let Some(worker) = self.worker.take() else {
            return Ok(());
        };
        // Closing the queue tells the writer thread to finish the file.
        drop(worker.jobs);
        let written = join(&self.path, worker.thread);
        if written.is_ok() {
            self.flushed
                .store(self.last_tick.map_or(0, |t| t + 1), Ordering::Release);
        }
        sent.and(written)
    }

    /// The log file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True once [`Recorder::finish`] ran (or the writer thread failed).
    pub fn is_finished(&self) -> bool {
        self.worker.is_none()
    }

    /// The last tick (by [`TickOutput::tick`]) in a closed chunk that the writer thread has
    /// handed to the operating system: on disk even if the process dies now.
    pub fn last_flushed_tick(&self) -> Option<u64> {
        self.flushed.load(Ordering::Acquire).checked_sub(1)
    }

    /// How many ticks were recorded.
    pub fn ticks_recorded(&self) -> u64 {
        self.ticks
    }

    /// Closes the chunk if due, and records the robot description and the static transforms
    /// before the first message.
    fn before_write(&mut self, time_ns: u64) -> Result<(), LogError> {
        if self.worker.is_none() {
            return Err(LogError::Finished {
                path: self.path.clone(),
            });
        }
        if let Some(start) = self.chunk_start_ns
            && (time_ns.saturating_sub(start) >= self.options.flush_interval_ns
                || self.chunk_bytes >= self.options.max_chunk_bytes)
        {
            self.send_flush(None)?;
        }
        self.write_robot_description(time_ns);
        if self.chunk_start_ns.is_none() {
            self.chunk_start_ns = Some(time_ns);
        }
        Ok(())
    }

    fn after_write(&mut self) -> Result<(), LogError> {
        if self.batch.bytes.len() >= BATCH_BYTES {
            self.send_batch()?;
        }
        Ok(())
    }

    fn write_robot_description(&mut self, time_ns: u64) {
        let Some(urdf) = self.urdf.take() else {
            return;
        };
        let msg = RobotDescription { data: urdf }.encode();
        let channel = &mut self.channels[ROBOT_DESCRIPTION];
        self.chunk_bytes += append_bytes(&mut self.batch, channel, time_ns, &msg);
        let tf_static = self.messages.tf_static(time_ns);
        let channel = &mut self.channels[TF_STATIC];
        self.chunk_bytes += append(&mut self.batch, channel, time_ns, &tf_static);
    }

    /// Hands the batch to the writer thread and takes a recycled one (or a new one).
    fn send_batch(&mut self) -> Result<(), LogError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let Some(worker) = self.worker.as_ref() else {
            return Err(LogError::Finished {
                path: self.path.clone(),
            });
        };
        let next = worker
            .recycled
            .try_recv()
            .unwrap_or_else(|_| Batch::with_capacity());
        let full = std::mem::replace(&mut self.batch, next);
        if worker.jobs.send(Job::Write(full)).is_err() {
            return Err(self.fail());
        }
        Ok(())
    }

    fn send_flush(&mut self, done: Option<SyncSender<()>>) -> Result<(), LogError> {
        self.send_batch()?;
        let Some(worker) = self.worker.as_ref() else {
            return Err(LogError::Finished {
                path: self.path.clone(),
            });
        };
        let job = Job::Flush {
            tick: self.last_tick,
            done,
        };
        if worker.jobs.send(job).is_err() {
            return Err(self.fail());
        }
        self.chunk_start_ns = None;
        self.chunk_bytes = 0;
        Ok(())
    }

    /// The writer thread has stopped: collect its error and end the recorder.
    fn fail(&mut self) -> LogError {
        let Some(worker) = self.worker.take() else {
            return LogError::Finished {
                path: self.path.clone(),
            };
        };
        drop(worker.jobs);
        match join(&self.path, worker.thread) {
            Err(e) => e,
            Ok(()) => LogError::io(
                &self.path,
                std::io::Error::other("the log writer thread stopped"),
            ),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Errors cannot be reported from drop; the file is then as a crash leaves it.
        let _ = self.finish();
    }
}

/// Encodes `msg` at the end of the batch; returns its size in bytes.
fn append(batch: &mut Batch, channel: &mut Channel, time_ns: u64, msg: &impl Message) -> u64 {
    let start = batch.bytes.len();
    // Encoding into a `Vec` cannot fail: it grows as needed.
    msg.encode_raw(&mut batch.bytes);
    push_header(batch, channel, time_ns, start)
}

/// Appends an encoded message to the batch; returns its size in bytes.
fn append_bytes(batch: &mut Batch, channel: &mut Channel, time_ns: u64, msg: &[u8]) -> u64 {
    let start = batch.bytes.len();
    batch.bytes.extend_from_slice(msg);
    push_header(batch, channel, time_ns, start)
}

/// Records the header of the message that starts at `start` in the batch.
fn push_header(batch: &mut Batch, channel: &mut Channel, time_ns: u64, start: usize) -> u64 {
    let header = MessageHeader {
        channel_id: channel.id,
        sequence: channel.sequence,
        log_time: time_ns,
        publish_time: time_ns,
    };
    channel.sequence = channel.sequence.wrapping_add(1);
    let len = batch.bytes.len() - start;
    batch.messages.push((header, len));
    len as u64
}

fn join(path: &Path, thread: JoinHandle<Result<(), LogError>>) -> Result<(), LogError> {
    thread.join().unwrap_or_else(|_| {
        Err(LogError::io(
            path,
            std::io::Error::other("the log writer thread panicked"),
        ))
    })
}

/// The writer thread: writes batches, closes chunks on request, finishes the file when the
/// queue closes.
fn write_loop(
    path: &Path,
    mut writer: mcap::Writer<BufWriter<File>>,
    jobs: &Receiver<Job>,
    recycle: &Sender<Batch>,
    flushed: &AtomicU64,
) -> Result<(), LogError> {
    let mcap_err = |e| LogError::mcap(path, e);
    for job in jobs {
        match job {
            Job::Write(mut batch) => {
                let mut start = 0;
                for (header, len) in &batch.messages {
                    let data = &batch.bytes[start..start + len];
                    writer
                        .write_to_known_channel(header, data)
                        .map_err(mcap_err)?;
                    start += len;
                }
                batch.clear();
                // The recorder may be gone already; then the batch is simply dropped.
                let _ = recycle.send(batch);
            }
            Job::Flush { tick, done } => {
                writer.flush().map_err(mcap_err)?;
                if let Some(tick) = tick {
                    flushed.store(tick + 1, Ordering::Release);
                }
                if let Some(done) = done {
                    let _ = done.send(());
                }
            }
        }
    }
    writer.finish().map_err(mcap_err)?;
    let file = writer
        .into_inner()
        .into_inner()
        .map_err(|e| LogError::io(path, e.into_error()))?;
    file.sync_all().map_err(|e| LogError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorder_can_move_to_another_thread() {
        fn send<T: Send>() {}
        send::<Recorder>();
    }

    #[test]
    fn a_failed_writer_surfaces_on_the_next_call() {
        let dir = tempfile::tempdir().unwrap();
        let robot = RobotInfo {
            name: "t",
            urdf: "",
            calibration: "",
            software_version: "",
        };
        let mut rec =
            Recorder::create(dir.path().join("a.mcap"), &robot, &RobotConfig::SEED).unwrap();
        // Replace the writer thread by one that failed the way a full disk makes it fail: it
        // returned its error and takes no more jobs.
        let worker = rec.worker.take().unwrap();
        drop(worker.jobs);
        let _ = worker.thread.join();
        let (jobs, queue) = sync_channel(1);
        drop(queue);
        rec.worker = Some(Worker {
            jobs,
            recycled: worker.recycled,
            thread: std::thread::spawn(|| {
                Err(LogError::io(
                    Path::new("a.mcap"),
                    std::io::Error::other("disk full"),
                ))
            }),
        });
        let mut body = quadwalk_core::Body::new(RobotConfig::SEED).unwrap();
        let out = body.tick(0.01, &Command::STAND);
        rec.record_tick(10_000_000, &out).unwrap(); // Only queued in the batch.
        let err = rec.flush().unwrap_err();
        assert!(err.to_string().contains("disk full"), "{err}");
        assert!(rec.is_finished());
        assert!(matches!(
            rec.record_tick(20_000_000, &out),
            Err(LogError::Finished { .. })
        ));
        rec.finish().unwrap();
    }
}
