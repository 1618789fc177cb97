//! The log's channels live, over Foxglove's WebSocket protocol (the feature `live`).
//!
//! [`LiveServer`] is the [`Recorder`](crate::Recorder)'s twin: the same calls, the same channels
//! (topics, schema names, schema data and encodings from [`crate::channels::CHANNELS`]), the
//! same bytes (each tick's [`TickMessages`] encoded with prost) and the same log time (the
//! caller's), served to every Foxglove client connected to it instead of written to
//! a file. Open Foxglove → Open connection → Foxglove WebSocket → `ws://127.0.0.1:8765`.
//!
//! ```text
//! record_tick ─► TickMessages filled in place, prost-encoded into a reused buffer
//!             ─► RawChannel::log (this server's own foxglove::Context, not the global one)
//!             ─► one bounded queue per subscribed client ─► its WebSocket (tokio task)
//! ```
//!
//! ## Never waits on the network
//! A record call encodes and queues, nothing else: each client has its own queue, and a client
//! that reads too slowly loses its oldest messages rather than slowing the caller. A channel
//! nobody subscribes to costs nothing (its message is not even encoded).
//!
//! ## Clients that connect later
//! `/robot_description` and `/tf_static` are sent once, before the first message, as in a log,
//! and `/command` when the command changes. A client that subscribes to one of them later gets
//! its last message at once, on its own (`ServerListener::on_subscribe` sends the kept message
//! to that client's sink only), with the log time of the latest message so far (its bytes are
//! those sent, stamps included).

use crate::channels::{self, index};
use crate::encode::{EventLevel, TickMessages};
use crate::proto;
use crate::recorder::RobotInfo;
use crate::robot_description::RobotDescription;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use foxglove::{FoxgloveError, WebSocketServerHandle};
use prost::Message;
use quadwalk_core::{Command, RobotConfig, TickOutput};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Foxglove's default address, `127.0.0.1:8765`: where the Foxglove app looks first.
pub const DEFAULT_ADDR: SocketAddr = SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), 8765);

/// How long [`LiveServer::stop`] waits for the clients' connections to close.
const STOP_WAIT: Duration = Duration::from_secs(1);

/// Why the live server could not start. Each message is one line and starts with the address.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// The address cannot be listened on (in use, not this machine's, a privileged port).
    #[error("{addr}: {}", describe(source))]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The Foxglove SDK refused to create a channel or to start the server.
    #[error("{addr}: cannot start the Foxglove WebSocket server: {detail}")]
    Server {
        /// The address asked for.
        addr: SocketAddr,
        /// The SDK's reason.
        detail: String,
    },
}

/// A bind error as a person reads it: "address already in use", not "Address already in use
/// (os error 98)".
fn describe(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::AddrInUse => "address already in use".to_owned(),
        std::io::ErrorKind::AddrNotAvailable => {
            "address not available (not an address of this machine)".to_owned()
        }
        std::io::ErrorKind::PermissionDenied => "permission denied".to_owned(),
        _ => e.to_string(),
    }
}

/// Every channel of the log, in [`channels::CHANNELS`] order.
type Channels = [Arc<RawChannel>; channels::CHANNELS.len()];

/// The channels whose last message a client that subscribes later gets at once: the ones sent
/// once (the URDF, the fixed links) and the command, which changes seldom.
const LATCHED: [usize; 3] = [index::ROBOT_DESCRIPTION, index::TF_STATIC, index::COMMAND];

/// What the server's listener shares with the [`LiveServer`].
#[derive(Debug)]
struct Shared {
    channels: Channels,
    /// The last message of each channel in [`LATCHED`], encoded (in channel order; `None`
    /// until one is sent, and for the other channels).
    latched: [Mutex<Option<Vec<u8>>>; channels::CHANNELS.len()],
    /// Log time of the latest message, nanoseconds.
    last_time_ns: AtomicU64,
}

impl Shared {
    /// Keeps `bytes` as channel `i`'s latched message (if it is one of [`LATCHED`]).
    fn latch(&self, i: usize, bytes: &[u8]) {
        if !LATCHED.contains(&i) {
            return;
        }
        if let Some(Ok(mut slot)) = self.latched.get(i).map(Mutex::lock) {
            *slot = Some(bytes.to_vec());
        }
    }
}

/// Sends a client that subscribes to a latched channel its last message, to it alone.
struct Listener(Arc<Shared>);

impl ServerListener for Listener {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let shared = &self.0;
        let Some(i) = shared.channels.iter().position(|c| c.id() == channel.id()) else {
            return;
        };
        // The subscription is in place before this is called: a message sent after the lock
        // below reaches the client anyway (at worst it gets the message twice).
        let Some(Ok(latched)) = shared.latched.get(i).map(Mutex::lock) else {
            return;
        };
        if let (Some(bytes), Some(channel)) = (latched.as_ref(), shared.channels.get(i)) {
            // Stamped with the latest time, so that the client's time never goes back.
            let time = shared.last_time_ns.load(Ordering::Acquire);
            channel.log_with_meta_to_sink(
                bytes,
                PartialMetadata::with_log_time(time),
                client.sink_id(),
            );
        }
    }
}

/// The log's channels served live to Foxglove (see the module docs).
///
/// Call [`LiveServer::record_tick`] with every tick's output and [`LiveServer::record_command`]
/// with every command received, as with a [`Recorder`](crate::Recorder); [`LiveServer::stop`]
/// (or dropping it) closes every connection.
pub struct LiveServer {
    addr: SocketAddr,
    handle: Option<WebSocketServerHandle>,
    /// The server's own context (its channels are this server's and nobody else's); held, as
    /// the channels and the server only hold weak references to it.
    _context: Arc<Context>,
    shared: Arc<Shared>,
    messages: TickMessages,
    /// The robot description, encoded, until the first message.
    urdf: Option<Vec<u8>>,
    buffer: Vec<u8>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .field("running", &self.handle.is_some())
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Starts serving on `addr` (port 0: any free port, see [`LiveServer::local_addr`]) the
    /// channels of a log of `robot`; returns once the server listens.
    ///
    /// Must not be called from within an async runtime (the server runs on the Foxglove SDK's
    /// own tokio runtime).
    pub fn start(
        addr: SocketAddr,
        robot: &RobotInfo<'_>,
        config: &RobotConfig,
    ) -> Result<LiveServer, LiveError> {
        let context = Context::new();
        let server_error = |e: FoxgloveError| LiveError::Server {
            addr,
            detail: e.to_string(),
        };
        // In the recorder's order, so that clients list them as a log does.
        let mut built = Vec::with_capacity(channels::CHANNELS.len());
        for spec in channels::CHANNELS {
            let channel = context
                .channel_builder(spec.topic)
                .message_encoding(spec.message_encoding())
                .schema(Schema::new(
                    spec.schema_name,
                    spec.schema_encoding(),
                    spec.schema_data(),
                ))
                .build_raw()
                .map_err(server_error)?;
            built.push(channel);
        }
        let channels: Channels = built.try_into().map_err(|_| LiveError::Server {
            addr,
            detail: "the log's channels could not all be made".to_owned(),
        })?;
        let shared = Arc::new(Shared {
            channels,
            latched: std::array::from_fn(|_| Mutex::new(None)),
            last_time_ns: AtomicU64::new(0),
        });
        let handle = WebSocketServer::new()
            .context(&context)
            .name(robot.name)
            .bind(addr.ip().to_string(), addr.port())
            .listener(Arc::new(Listener(Arc::clone(&shared))))
            .start_blocking()
            .map_err(|e| match e {
                FoxgloveError::Bind(source) => LiveError::Bind { addr, source },
                other => server_error(other),
            })?;
        let urdf = RobotDescription {
            data: robot.urdf.to_owned(),
        }
        .encode();
        Ok(LiveServer {
            addr: SocketAddr::new(addr.ip(), handle.port()),
            handle: Some(handle),
            _context: context,
            shared,
            messages: TickMessages::new(&config.geometry),
            urdf: Some(urdf),
            buffer: Vec::with_capacity(4 << 10),
        })
    }

    /// The address the server listens on (with the port it got, if 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// How many clients are connected now.
    pub fn client_count(&self) -> usize {
        self.handle
            .as_ref()
            .map_or(0, WebSocketServerHandle::client_count)
    }

    /// True once [`LiveServer::stop`] ran.
    pub fn is_stopped(&self) -> bool {
        self.handle.is_none()
    }

    /// Sends one tick at `time_ns` (the log time: simulated or robot time, nanoseconds) to the
    /// subscribers of `/joint_commands`, `/body_state` and `/tf`. Never waits; after
    /// [`LiveServer::stop`] it does nothing.
    pub fn record_tick(&mut self, time_ns: u64, out: &TickOutput) {
        if !self.before_send(time_ns) {
            return;
        }
        let [joint_commands, body_state, tf] =
            [index::JOINT_COMMANDS, index::BODY_STATE, index::TF].map(|i| &self.shared.channels[i]);
        if ![joint_commands, body_state, tf]
            .iter()
            .any(|c| c.has_sinks())
        {
            return;
        }
        self.messages.update(time_ns, out);
        let buffer = &mut self.buffer;
        send(
            joint_commands,
            buffer,
            time_ns,
            &self.messages.joint_commands,
        );
        send(body_state, buffer, time_ns, &self.messages.body_state);
        send(tf, buffer, time_ns, &self.messages.tf);
    }

    /// Sends one command at `time_ns` on `/command`, and keeps it for the clients that
    /// subscribe later. Never waits; after [`LiveServer::stop`] it does nothing.
    pub fn record_command(&mut self, time_ns: u64, command: &Command) {
        if !self.before_send(time_ns) {
            return;
        }
        let bytes = proto::Command::from(command).encode_to_vec();
        self.shared.latch(index::COMMAND, &bytes);
        let channel = &self.shared.channels[index::COMMAND];
        channel.log_with_meta(&bytes, PartialMetadata::with_log_time(time_ns));
    }

    /// Sends an event at `time_ns` on `/events` (`source`: who saw it, `robot`, `link`,
    /// `viewer`; `text`: what happened, in one line), as [`Recorder::record_event`] records
    /// it. Never waits; after [`LiveServer::stop`] it does nothing.
    ///
    /// [`Recorder::record_event`]: crate::Recorder::record_event
    pub fn record_event(&mut self, time_ns: u64, level: EventLevel, source: &str, text: &str) {
        if !self.before_send(time_ns) {
            return;
        }
        let msg = crate::encode::event(time_ns, level, source, text);
        send(
            &self.shared.channels[index::EVENTS],
            &mut self.buffer,
            time_ns,
            &msg,
        );
    }

    /// Sends an IMU sample (or a change of the IMU's status) at `time_ns` on `/imu`, as
    /// [`Recorder::record_imu`] records it. Never waits; after [`LiveServer::stop`] it does
    /// nothing.
    ///
    /// [`Recorder::record_imu`]: crate::Recorder::record_imu
    pub fn record_imu(&mut self, time_ns: u64, imu: &crate::ImuRecord<'_>) {
        if !self.before_send(time_ns) {
            return;
        }
        let channel = &self.shared.channels[index::IMU];
        if !channel.has_sinks() {
            return;
        }
        self.messages.update_imu(imu);
        send(channel, &mut self.buffer, time_ns, &self.messages.imu);
    }

    /// Closes every connection (what is still queued for a client is dropped) and stops
    /// listening (the port is free again moments later); waits up to a second for the
    /// connections to close. Idempotent; also runs on drop.
    pub fn stop(&mut self) {
        let Some(handle) = self.handle.take() else {
            return;
        };
        let shutdown = handle.stop();
        // A client that does not read could hold its close frame back for ever: wait on
        // another thread, a bounded time.
        let (done, wait) = std::sync::mpsc::sync_channel(1);
        let waiter = std::thread::Builder::new()
            .name("quadwalk-live-stop".into())
            .spawn(move || {
                shutdown.wait_blocking();
                let _ = done.send(());
            });
        if waiter.is_ok() {
            let _ = wait.recv_timeout(STOP_WAIT);
        }
        for channel in &self.shared.channels {
            channel.close();
        }
    }

    /// Notes the time and sends the messages sent once before the first message; false once
    /// stopped.
    fn before_send(&mut self, time_ns: u64) -> bool {
        if self.handle.is_none() {
            return false;
        }
        self.shared.last_time_ns.store(time_ns, Ordering::Release);
        if let Some(urdf) = self.urdf.take() {
            let tf_static = self.messages.tf_static(time_ns).encode_to_vec();
            for (i, bytes) in [
                (index::ROBOT_DESCRIPTION, urdf),
                (index::TF_STATIC, tf_static),
            ] {
                // Kept first, then sent: a client subscribing in between gets it either way.
                self.shared.latch(i, &bytes);
                let channel = &self.shared.channels[i];
                channel.log_with_meta(&bytes, PartialMetadata::with_log_time(time_ns));
            }
        }
        true
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Encodes `msg` into `buffer` (reused: nothing allocated once it is large enough) and sends
/// it, if anybody subscribes to `channel`.
fn send(channel: &RawChannel, buffer: &mut Vec<u8>, time_ns: u64, msg: &impl Message) {
    if !channel.has_sinks() {
        return;
    }
    buffer.clear();
    // Encoding into a `Vec` cannot fail: it grows as needed.
    msg.encode_raw(buffer);
    channel.log_with_meta(buffer, PartialMetadata::with_log_time(time_ns));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> RobotInfo<'static> {
        RobotInfo {
            name: "quadwalk",
            urdf: "<robot name=\"quadwalk\"/>",
            calibration: "",
            software_version: "test",
        }
    }

    fn any_port() -> SocketAddr {
        SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), 0)
    }

    #[test]
    fn port_zero_gets_a_port_and_a_taken_port_is_one_line_naming_the_address() {
        let mut first = LiveServer::start(any_port(), &robot(), &RobotConfig::SEED).unwrap();
        let addr = first.local_addr();
        assert_ne!(addr.port(), 0);
        let err = LiveServer::start(addr, &robot(), &RobotConfig::SEED).unwrap_err();
        assert!(matches!(err, LiveError::Bind { .. }), "{err:?}");
        assert_eq!(err.to_string(), format!("{addr}: address already in use"));
        first.stop();
        assert!(first.is_stopped());
        // Stopped, the port is free again and record calls do nothing.
        let mut body = quadwalk_core::Body::new(RobotConfig::SEED).unwrap();
        first.record_tick(10_000_000, &body.tick(0.01, &Command::STAND));
        first.record_command(10_000_000, &Command::STAND);
        first.stop();
        // The listening task ends on the SDK's runtime, soon after stop returns.
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        let again = loop {
            match LiveServer::start(addr, &robot(), &RobotConfig::SEED) {
                Ok(again) => break again,
                Err(e) if std::time::Instant::now() < deadline => {
                    assert!(matches!(e, LiveError::Bind { .. }), "{e}");
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) => panic!("{e}"),
            }
        };
        assert_eq!(again.local_addr(), addr);
    }

    #[test]
    fn recording_without_a_client_sends_nothing_and_keeps_the_latched_messages() {
        let mut live = LiveServer::start(any_port(), &robot(), &RobotConfig::SEED).unwrap();
        assert_eq!(live.client_count(), 0);
        let mut body = quadwalk_core::Body::new(RobotConfig::SEED).unwrap();
        live.record_command(0, &Command::STAND);
        live.record_event(0, EventLevel::Info, "test", "started");
        for tick in 1..=10u64 {
            live.record_tick(tick * 10_000_000, &body.tick(0.01, &Command::STAND));
            let sample = Some([0.0, 0.0, 9.81]);
            let imu = crate::ImuRecord {
                tick,
                gyro_rad_s: sample,
                accel_m_s2: sample,
                status: "ok",
                error: "",
            };
            live.record_imu(tick * 10_000_000, &imu);
        }
        let latched = |i: usize| live.shared.latched[i].lock().unwrap().clone().unwrap();
        let urdf = RobotDescription::decode(&latched(index::ROBOT_DESCRIPTION)).unwrap();
        assert_eq!(urdf.data, robot().urdf);
        let tf_static =
            foxglove::messages::FrameTransforms::decode(latched(index::TF_STATIC).as_slice())
                .unwrap();
        assert_eq!(tf_static.transforms.len(), crate::STATIC_TRANSFORMS);
        let command = proto::Command::decode(latched(index::COMMAND).as_slice()).unwrap();
        assert_eq!(Command::from(&command), Command::STAND);
        // Only the latched channels keep a message.
        for i in [
            index::JOINT_COMMANDS,
            index::BODY_STATE,
            index::TF,
            index::EVENTS,
            index::IMU,
        ] {
            assert!(live.shared.latched[i].lock().unwrap().is_none(), "{i}");
        }
        assert_eq!(
            live.shared.last_time_ns.load(Ordering::Acquire),
            100_000_000
        );
    }

    #[test]
    fn the_default_address_is_foxgloves() {
        assert_eq!(DEFAULT_ADDR.to_string(), "127.0.0.1:8765");
    }
}
