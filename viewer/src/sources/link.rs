//! The viewer's end of `quadwalk-link`: one connection to a robot — a serial port (the Teensy's
//! USB serial, or the virtual robot's pseudo-terminal) or loopback TCP — kept open by a thread
//! that reconnects after an unplug, and the link's health for the HUD.
//!
//! The thread only moves bytes: frames the app queues with [`RobotLink::send`] go out, frames
//! that come in are decoded and handed over as [`LinkEvent`]s, read with [`RobotLink::poll`].
//! Requests queued while the link is down are dropped, never sent late: a stale walk command
//! must not reach a robot that was just plugged back in.
//!
//! Every connection starts with a synchronisation: the port may hold frames the robot wrote
//! while nobody listened (a pseudo-terminal or a USB serial buffer keeps them: telemetry of
//! steps long past, answers to an earlier host's requests). The thread sends a ping with a
//! fresh sequence number and drops everything that comes before its pong; only then does it
//! report [`LinkEvent::Connected`], so the first report after it is current.

use quadwalk_link::{DecodeError, Decoder, HostMessage, MAX_FRAME, Report, Request, encode};
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long the thread waits between attempts to (re)open the port.
pub const RECONNECT_INTERVAL: Duration = Duration::from_millis(500);
/// How long one read waits for bytes before the thread looks at its send queue again.
const READ_TIMEOUT: Duration = Duration::from_millis(2);
/// How long the synchronisation on connect waits for the pong of its ping.
pub const SYNC_TIMEOUT: Duration = Duration::from_secs(3);
/// The synchronisation pings again this often while it waits.
const SYNC_REPING: Duration = Duration::from_millis(250);

/// Where the robot is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Port {
    /// A serial device, e.g. `/dev/ttyACM0` or the virtual robot's `/dev/pts/N`.
    Device(PathBuf),
    /// `tcp:HOST:PORT`: a robot (usually the virtual one) on TCP.
    Tcp(String),
}

impl Port {
    /// `tcp:HOST:PORT` is TCP; anything else is a device path.
    pub fn parse(text: &str) -> Port {
        match text.strip_prefix("tcp:") {
            Some(addr) => Port::Tcp(addr.to_owned()),
            None => Port::Device(PathBuf::from(text)),
        }
    }
}

impl std::fmt::Display for Port {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Port::Device(p) => write!(f, "{}", p.display()),
            Port::Tcp(a) => write!(f, "tcp:{a}"),
        }
    }
}

/// What the link thread reports.
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // telemetry is most of the traffic: no point boxing it
pub enum LinkEvent {
    /// The port is open and synchronised: every report from now on was sent after the
    /// connection was made.
    Connected,
    /// The port closed or could not be opened; the thread retries every
    /// [`RECONNECT_INTERVAL`].
    Disconnected(LinkError),
    /// A frame from the robot.
    Report(Report),
    /// A frame that did not decode (corrupted on the way, or another protocol version).
    Rejected(DecodeError),
}

/// Why a connection to the robot ended, or could not start.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LinkError {
    /// The port could not be opened (its name, then the system's reason).
    #[error("{port}: {reason}")]
    Open {
        /// The port.
        port: String,
        /// The system's reason.
        reason: String,
    },
    /// No pong came back: not a quadwalk robot, or not running.
    #[error("no answer to a ping within {0} s (is a quadwalk robot on this port?)")]
    NoAnswer(u64),
    /// The robot's frames are of another protocol version: its firmware and this viewer differ.
    #[error(
        "the robot speaks quadwalk-link version {theirs}, this viewer version {ours}: flash the firmware of this version (cd firmware && cargo flash)"
    )]
    Version {
        /// The robot's version.
        theirs: u8,
        /// This viewer's.
        ours: u8,
    },
    /// A request could not be encoded (a bug: host messages are small).
    #[error("cannot encode a request: {0}")]
    Encode(String),
    /// Writing to the port failed.
    #[error("write failed: {0}")]
    Write(String),
    /// Reading from the port failed.
    #[error("read failed: {0}")]
    Read(String),
    /// The robot closed the connection.
    #[error("the robot closed the connection")]
    Closed,
    /// The viewer's end went away (the session was dropped).
    #[error("the viewer closed the link")]
    ViewerClosed,
    /// The link thread stopped.
    #[error("the link thread stopped")]
    Stopped,
}

/// Checks that `port` is there, without opening a serial device: its device file exists (a
/// symlink, such as the virtual robot's `--link`, to one that exists), or a TCP listener
/// accepts a connection. Only a port that was there at the start is worth retrying.
pub fn probe(port: &Port) -> Result<(), String> {
    match port {
        Port::Device(path) => match std::fs::metadata(path) {
            Ok(_) => Ok(()),
            Err(e) if e.kind() == ErrorKind::NotFound => Err("no such port".to_owned()),
            Err(e) => Err(e.to_string()),
        },
        Port::Tcp(addr) => {
            use std::net::ToSocketAddrs;
            let addrs = addr.to_socket_addrs().map_err(|e| e.to_string())?;
            let mut last = "the address resolves to nothing".to_owned();
            for a in addrs {
                match TcpStream::connect_timeout(&a, Duration::from_secs(1)) {
                    Ok(_) => return Ok(()),
                    Err(e) => last = e.to_string(),
                }
            }
            Err(last)
        }
    }
}

/// A byte stream to the robot.
trait Connection: Read + Write + Send {}
impl<T: Read + Write + Send> Connection for T {}

fn open(port: &Port) -> Result<Box<dyn Connection>, LinkError> {
    let failed = |reason: &dyn std::fmt::Display| LinkError::Open {
        port: port.to_string(),
        reason: reason.to_string(),
    };
    match port {
        Port::Device(path) => {
            let name = path.to_string_lossy();
            // USB CDC ignores the baud rate; a real UART would use it.
            let serial = serialport::new(name.as_ref(), 115_200)
                .timeout(READ_TIMEOUT)
                .open()
                .map_err(|e| failed(&e))?;
            Ok(Box::new(serial))
        }
        Port::Tcp(addr) => {
            let stream = TcpStream::connect(addr).map_err(|e| failed(&e))?;
            stream
                .set_read_timeout(Some(READ_TIMEOUT))
                .map_err(|e| failed(&e))?;
            let _ = stream.set_nodelay(true);
            Ok(Box::new(stream))
        }
    }
}

/// A connection to a robot, kept open by a background thread.
pub struct RobotLink {
    port: Port,
    outgoing: Sender<HostMessage>,
    incoming: Receiver<LinkEvent>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    /// Sequence numbers, shared with the thread's synchronisation pings.
    seq: Arc<Sequence>,
    epoch: Instant,
}

/// The sequence numbers of one link: from 1, never 0, each used once (until they wrap).
#[derive(Debug)]
struct Sequence(AtomicU32);

impl Sequence {
    fn next(&self) -> u32 {
        loop {
            let seq = self.0.fetch_add(1, Ordering::Relaxed);
            if seq != 0 {
                return seq;
            }
        }
    }
}

impl RobotLink {
    /// Starts the thread that opens `port` (and reopens it after any failure).
    pub fn connect(port: Port) -> RobotLink {
        let (outgoing, to_send) = mpsc::channel::<HostMessage>();
        let (events, incoming) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let seq = Arc::new(Sequence(AtomicU32::new(1)));
        let thread = {
            let port = port.clone();
            let stop = Arc::clone(&stop);
            let seq = Arc::clone(&seq);
            std::thread::Builder::new()
                .name("quadwalk-link".to_owned())
                .spawn(move || io_thread(&port, &to_send, &events, &stop, &seq))
                .ok()
        };
        RobotLink {
            port,
            outgoing,
            incoming,
            stop,
            thread,
            seq,
            epoch: Instant::now(),
        }
    }

    /// The port.
    pub fn port(&self) -> &Port {
        &self.port
    }

    /// Queues `request`; returns its sequence number (the robot's answer carries it).
    pub fn send(&mut self, request: Request) -> u32 {
        let seq = self.seq.next();
        // A send fails only when the thread is gone, which `poll` reports.
        let _ = self.outgoing.send(HostMessage { seq, request });
        seq
    }

    /// Sends a ping stamped with [`RobotLink::host_time_us`].
    pub fn ping(&mut self) -> u32 {
        let host_time_us = self.host_time_us();
        self.send(Request::Ping { host_time_us })
    }

    /// Microseconds since the link was made: the clock of pings.
    pub fn host_time_us(&self) -> u64 {
        u64::try_from(self.epoch.elapsed().as_micros()).unwrap_or(u64::MAX)
    }

    /// Everything the thread reported since the last call.
    pub fn poll(&mut self) -> Vec<LinkEvent> {
        let mut events = Vec::new();
        loop {
            match self.incoming.try_recv() {
                Ok(e) => events.push(e),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    events.push(LinkEvent::Disconnected(LinkError::Stopped));
                    break;
                }
            }
        }
        events
    }

    /// Waits up to `timeout` for the next event.
    pub fn wait(&mut self, timeout: Duration) -> Option<LinkEvent> {
        self.incoming.recv_timeout(timeout).ok()
    }
}

impl Drop for RobotLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn io_thread(
    port: &Port,
    to_send: &Receiver<HostMessage>,
    events: &Sender<LinkEvent>,
    stop: &AtomicBool,
    seq: &Sequence,
) {
    let mut last_error: Option<LinkError> = None;
    while !stop.load(Ordering::Relaxed) {
        // Whatever was queued while the link was down is stale.
        while to_send.try_recv().is_ok() {}
        match open(port) {
            Ok(mut conn) => {
                let mut decoder = Decoder::<Report>::new();
                let fresh = match synchronise(conn.as_mut(), &mut decoder, seq, stop) {
                    Ok(fresh) => fresh,
                    Err(e) => {
                        if events.send(LinkEvent::Disconnected(e.clone())).is_err() {
                            return;
                        }
                        last_error = Some(e);
                        wait_to_retry(stop);
                        continue;
                    }
                };
                // Requests queued before the link was synchronised are as stale.
                while to_send.try_recv().is_ok() {}
                if std::iter::once(LinkEvent::Connected)
                    .chain(fresh)
                    .any(|e| events.send(e).is_err())
                {
                    return;
                }
                let ended = pump(conn.as_mut(), &mut decoder, to_send, events, stop);
                last_error = Some(ended.clone());
                if events.send(LinkEvent::Disconnected(ended)).is_err() {
                    return;
                }
            }
            Err(e) => {
                if last_error.as_ref() != Some(&e) {
                    if events.send(LinkEvent::Disconnected(e.clone())).is_err() {
                        return;
                    }
                    last_error = Some(e);
                }
            }
        }
        wait_to_retry(stop);
    }
}

fn wait_to_retry(stop: &AtomicBool) {
    let until = Instant::now() + RECONNECT_INTERVAL;
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Writes one message after a delimiter of its own: whatever noise the robot heard before (a
/// half frame from an unplug, line garbage) ends there instead of spoiling this frame.
fn write_message(conn: &mut dyn Connection, message: &HostMessage) -> Result<(), LinkError> {
    let mut frame = [0u8; MAX_FRAME + 1];
    // Host messages are small: failing to encode one is a bug, and the robot would reject it.
    let len = encode(message, &mut frame[1..])
        .map_err(|e| LinkError::Encode(e.to_string()))?
        .len()
        + 1;
    conn.write_all(&frame[..len])
        .and_then(|()| conn.flush())
        .map_err(|e| LinkError::Write(e.to_string()))
}

/// Reads what is there into `decoder`; `Ok(false)` when nothing came within the read timeout.
fn read_some(
    conn: &mut dyn Connection,
    decoder: &mut Decoder<Report>,
    mut each: impl FnMut(LinkEvent),
) -> Result<bool, LinkError> {
    let mut buf = [0u8; 4096];
    match conn.read(&mut buf) {
        Ok(0) => Err(LinkError::Closed),
        Ok(n) => {
            decoder.feed(&buf[..n], |result| {
                each(match result {
                    Ok(report) => LinkEvent::Report(report),
                    Err(e) => LinkEvent::Rejected(e),
                });
            });
            Ok(true)
        }
        Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => Ok(false),
        Err(e) if e.kind() == ErrorKind::Interrupted => Ok(false),
        Err(e) => Err(LinkError::Read(e.to_string())),
    }
}

/// The synchronisation on connect (see the module docs): pings with fresh sequence numbers
/// until one's pong comes back, drops everything before it, and returns what came after it
/// in the same read.
fn synchronise(
    conn: &mut dyn Connection,
    decoder: &mut Decoder<Report>,
    seq: &Sequence,
    stop: &AtomicBool,
) -> Result<Vec<LinkEvent>, LinkError> {
    // The host clock stamps the pings: with the sequence number, a pong that an earlier host
    // (or an earlier connection of this one) left in the port cannot pass for ours.
    let stamp = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_micros()).unwrap_or(u64::MAX))
    };
    let started = Instant::now();
    let mut pings: Vec<(u32, u64)> = Vec::new();
    let mut last_ping: Option<Instant> = None;
    let mut synced = false;
    let mut fresh = Vec::new();
    // Frames of another protocol version: a robot whose firmware is older or newer than this
    // viewer. Saying so beats "no answer".
    let mut other_version = None;
    while !stop.load(Ordering::Relaxed) {
        if started.elapsed() > SYNC_TIMEOUT {
            return Err(match other_version {
                Some(theirs) => LinkError::Version {
                    theirs,
                    ours: quadwalk_link::VERSION,
                },
                None => LinkError::NoAnswer(SYNC_TIMEOUT.as_secs()),
            });
        }
        if last_ping.is_none_or(|t| t.elapsed() >= SYNC_REPING) {
            let ping = (seq.next(), stamp());
            write_message(
                conn,
                &HostMessage {
                    seq: ping.0,
                    request: Request::Ping {
                        host_time_us: ping.1,
                    },
                },
            )?;
            pings.push(ping);
            last_ping = Some(Instant::now());
        }
        read_some(conn, decoder, |event| match event {
            _ if synced => fresh.push(event),
            LinkEvent::Report(Report::Pong {
                seq, host_time_us, ..
            }) if pings.contains(&(seq, host_time_us)) => synced = true,
            LinkEvent::Rejected(DecodeError::Version(v)) => other_version = Some(v),
            _ => {}
        })?;
        if synced {
            return Ok(fresh);
        }
    }
    Err(LinkError::Stopped)
}

/// Moves bytes both ways until the connection fails or `stop`; returns why it ended.
fn pump(
    conn: &mut dyn Connection,
    decoder: &mut Decoder<Report>,
    to_send: &Receiver<HostMessage>,
    events: &Sender<LinkEvent>,
    stop: &AtomicBool,
) -> LinkError {
    while !stop.load(Ordering::Relaxed) {
        loop {
            match to_send.try_recv() {
                Ok(message) => {
                    if let Err(e) = write_message(conn, &message) {
                        return e;
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return LinkError::ViewerClosed,
            }
        }
        let mut gone = false;
        if let Err(e) = read_some(conn, decoder, |event| gone |= events.send(event).is_err()) {
            return e;
        }
        if gone {
            return LinkError::ViewerClosed;
        }
    }
    LinkError::Stopped
}

/// The link's health, as the HUD shows it: kept by the app from the events it polls.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Health {
    /// The port is open.
    pub connected: bool,
    /// Why it is not, when it is not.
    pub last_error: Option<LinkError>,
    /// Times the link came up.
    pub connections: u32,
    /// Telemetry frames in the last second.
    pub telemetry_hz: f32,
    /// Frames from the robot that did not decode.
    pub rejected_here: u64,
    /// Frames the robot could not decode (from its telemetry).
    pub rejected_there: u32,
    /// Round trip of the latest ping, milliseconds.
    pub latency_ms: Option<f32>,
    /// Telemetry steps that never arrived (gaps in the step numbers).
    pub lost_steps: u64,
    telemetry_times: std::collections::VecDeque<Instant>,
    last_step: Option<u64>,
    port: String,
}

impl Health {
    /// The health of a link to `port`, before anything happened on it.
    pub fn new(port: &Port) -> Health {
        Health {
            port: port.to_string(),
            ..Health::default()
        }
    }

    /// Takes one event into account at `now`; `host_time_us` is the link's clock.
    pub fn note(&mut self, event: &LinkEvent, now: Instant, host_time_us: u64) {
        match event {
            LinkEvent::Connected => {
                self.connected = true;
                self.last_error = None;
                self.connections += 1;
                self.last_step = None;
            }
            LinkEvent::Disconnected(e) => {
                self.connected = false;
                self.last_error = Some(e.clone());
                self.telemetry_times.clear();
                self.telemetry_hz = 0.0;
            }
            LinkEvent::Rejected(_) => self.rejected_here += 1,
            LinkEvent::Report(Report::Telemetry(t)) => {
                self.telemetry_times.push_back(now);
                self.rejected_there = t.rejected_frames;
                if let Some(last) = self.last_step
                    && t.step > last + 1
                {
                    self.lost_steps += t.step - last - 1;
                }
                self.last_step = Some(t.step);
            }
            LinkEvent::Report(Report::Pong {
                host_time_us: sent, ..
            }) => {
                self.latency_ms = Some(host_time_us.saturating_sub(*sent) as f32 / 1_000.0);
            }
            LinkEvent::Report(_) => {}
        }
        while self
            .telemetry_times
            .front()
            .is_some_and(|t| now.duration_since(*t) > Duration::from_secs(1))
        {
            self.telemetry_times.pop_front();
        }
        self.telemetry_hz = self.telemetry_times.len() as f32;
    }

    /// One line for the HUD.
    pub fn summary(&self) -> String {
        let port = if self.port.is_empty() {
            "the port"
        } else {
            &self.port
        };
        if !self.connected {
            let why = self
                .last_error
                .as_ref()
                .map_or_else(String::new, |e| format!(" ({e})"));
            return if self.connections == 0 {
                format!("waiting for the robot on {port}{why}")
            } else {
                format!("disconnected from {port}{why}, retrying")
            };
        }
        if self.last_step.is_none() {
            return format!("connected to {port}, waiting for telemetry");
        }
        let latency = self
            .latency_ms
            .map_or_else(|| "–".to_owned(), |ms| format!("{ms:.1} ms"));
        format!(
            "{:.0} Hz telemetry, latency {latency}, rejected {} here / {} on the robot, {} steps lost",
            self.telemetry_hz, self.rejected_here, self.rejected_there, self.lost_steps
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_link::{Phase, Telemetry};

    #[test]
    fn ports_parse() {
        assert_eq!(
            Port::parse("tcp:127.0.0.1:5760"),
            Port::Tcp("127.0.0.1:5760".into())
        );
        assert_eq!(
            Port::parse("/dev/ttyACM0"),
            Port::Device("/dev/ttyACM0".into())
        );
        assert_eq!(Port::parse("tcp:x:1").to_string(), "tcp:x:1");
    }

    fn telemetry(step: u64, rejected: u32) -> LinkEvent {
        let mut body = quadwalk_core::Body::new(quadwalk_core::RobotConfig::SEED).unwrap();
        LinkEvent::Report(Report::Telemetry(Telemetry {
            step,
            time_us: step * 10_000,
            phase: Phase::Ready,
            mode: quadwalk_core::Mode::Stand,
            rejected_frames: rejected,
            overruns: 0,
            reset: quadwalk_link::ResetReason::PowerOn,
            bus: quadwalk_link::BusCounters::default(),
            imu: None,
            imu_status: quadwalk_link::ImuStatus::Absent,
            tick: body.tick(0.01, &quadwalk_core::Command::STAND),
        }))
    }

    #[test]
    fn health_counts_rate_gaps_errors_and_latency() {
        let mut h = Health::default();
        let t0 = Instant::now();
        assert_eq!(h.summary(), "waiting for the robot on the port");
        h.note(&LinkEvent::Connected, t0, 0);
        assert_eq!(h.summary(), "connected to the port, waiting for telemetry");
        for step in 1..=50 {
            h.note(
                &telemetry(step, 0),
                t0 + Duration::from_millis(step * 10),
                0,
            );
        }
        h.note(&telemetry(53, 2), t0 + Duration::from_millis(530), 0);
        assert_eq!(h.telemetry_hz, 51.0);
        assert_eq!(h.lost_steps, 2);
        assert_eq!(h.rejected_there, 2);
        h.note(&LinkEvent::Rejected(DecodeError::Crc), t0, 0);
        assert_eq!(h.rejected_here, 1);
        let pong = LinkEvent::Report(Report::Pong {
            seq: 1,
            host_time_us: 1_000,
            robot_time_us: 5,
        });
        h.note(&pong, t0, 3_500);
        assert_eq!(h.latency_ms, Some(2.5));
        // Two seconds later the old telemetry has aged out of the rate.
        h.note(&telemetry(300, 2), t0 + Duration::from_secs(3), 0);
        assert_eq!(h.telemetry_hz, 1.0);
        assert!(h.summary().contains("1 Hz telemetry"), "{}", h.summary());
        h.note(&LinkEvent::Disconnected(LinkError::Closed), t0, 0);
        assert_eq!(
            h.summary(),
            "disconnected from the port (the robot closed the connection), retrying"
        );
        assert_eq!(h.connections, 1);
    }

    #[test]
    fn before_the_first_connection_the_summary_names_the_port_it_waits_for() {
        let port = Port::parse("/dev/ttyACM7");
        let mut h = Health::new(&port);
        assert_eq!(h.summary(), "waiting for the robot on /dev/ttyACM7");
        h.note(
            &LinkEvent::Disconnected(LinkError::Open {
                port: "/dev/ttyACM7".into(),
                reason: "busy".into(),
            }),
            Instant::now(),
            0,
        );
        assert_eq!(
            h.summary(),
            "waiting for the robot on /dev/ttyACM7 (/dev/ttyACM7: busy)"
        );
    }

    #[test]
    fn probing_finds_what_is_there_and_names_what_is_not() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(probe(&Port::Device(dir.path().to_owned())), Ok(()));
        let missing = dir.path().join("ttyNONE");
        assert_eq!(
            probe(&Port::Device(missing.clone())),
            Err("no such port".to_owned())
        );
        // A dangling symlink (a virtual robot's --link after it stopped) is no port either.
        let link = dir.path().join("robot");
        std::os::unix::fs::symlink(&missing, &link).unwrap();
        assert_eq!(probe(&Port::Device(link)), Err("no such port".to_owned()));
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        assert_eq!(probe(&Port::Tcp(addr.to_string())), Ok(()));
        drop(listener);
        assert!(probe(&Port::Tcp(addr.to_string())).is_err());
    }

    /// A robot that answers every read with the same bytes, and takes what is written.
    struct Replies(&'static [u8]);

    impl Read for Replies {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.0.len().min(buf.len());
            buf[..n].copy_from_slice(&self.0[..n]);
            std::thread::sleep(Duration::from_millis(20));
            Ok(n)
        }
    }

    impl Write for Replies {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_robot_of_another_link_version_is_named_as_such() {
        // An `Ack { seq: 300, step: 500 }` of link version 2 (its golden frame): a robot whose
        // firmware is older than this viewer.
        let v2 = b"\x02\x02\x09\xac\x02\xf4\x03\x78\x07\xea\x11\x00";
        let mut robot = Replies(v2);
        let stop = AtomicBool::new(false);
        let e = synchronise(
            &mut robot,
            &mut Decoder::new(),
            &Sequence(AtomicU32::new(1)),
            &stop,
        )
        .expect_err("no pong of this version");
        assert_eq!(
            e,
            LinkError::Version {
                theirs: 2,
                ours: quadwalk_link::VERSION
            }
        );
        assert!(
            e.to_string()
                .starts_with("the robot speaks quadwalk-link version 2, this viewer version"),
            "{e}"
        );
    }

    #[test]
    fn a_link_to_nowhere_reports_and_keeps_trying() {
        // A port that cannot open: the thread says why, once, and the link stays usable.
        let mut link = RobotLink::connect(Port::Device("/nonexistent/tty".into()));
        let event = link.wait(Duration::from_secs(5));
        match event {
            Some(LinkEvent::Disconnected(e)) => {
                assert!(e.to_string().contains("/nonexistent/tty"), "{e}");
            }
            other => panic!("expected a disconnect, got {other:?}"),
        }
        assert!(link.send(Request::Ping { host_time_us: 0 }) > 0);
    }
}
