//! A host for the tests: opens the virtual robot's port like any host would, sends requests as
//! link frames and collects the robot's reports on a reader thread.
#![allow(dead_code)] // each test file uses its own part

use quadwalk_core::{Command, Mode, RobotConfig};
use quadwalk_link::{Decoder, HostMessage, MAX_FRAME, Report, Request, Telemetry, encode};
use quadwalk_robot::Settings;
use quadwalk_virtual::Endpoint;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// The settings the tests run with: the default ones, with a shorter home hold so the boot
/// takes less of the tests' time.
pub const SETTINGS: Settings = Settings {
    home_hold_ms: 200,
    ..Settings::DEFAULT
};

pub const CONFIG: RobotConfig = RobotConfig::SEED;

/// The longest a test waits for anything, seconds.
pub const PATIENCE: Duration = Duration::from_secs(20);

/// One connection to the robot.
pub struct Client {
    writer: Box<dyn Write + Send>,
    reports: Receiver<Report>,
    /// Every report received so far, in order.
    pub seen: Vec<Report>,
    seq: u32,
}

impl Client {
    /// Opens `port` (a device path, or `tcp:ADDR`) and starts reading.
    pub fn open(port: &str) -> Client {
        let (reader, writer): (Box<dyn Read + Send>, Box<dyn Write + Send>) =
            match port.strip_prefix("tcp:") {
                Some(addr) => {
                    let stream = TcpStream::connect(addr).unwrap();
                    stream.set_nodelay(true).unwrap();
                    (Box::new(stream.try_clone().unwrap()), Box::new(stream))
                }
                None => {
                    let file = std::fs::OpenOptions::new()
                        .read(true)
                        .write(true)
                        .open(port)
                        .unwrap();
                    (Box::new(file.try_clone().unwrap()), Box::new(file))
                }
            };
        let (tx, reports) = channel();
        std::thread::spawn(move || {
            let mut reader = reader;
            let mut decoder = Decoder::<Report>::new();
            let mut buf = [0u8; 4096];
            // Ends when the robot closes its end (EOF or EIO) or the test drops the receiver.
            while let Ok(n) = reader.read(&mut buf) {
                if n == 0 {
                    break;
                }
                let mut alive = true;
                decoder.feed(&buf[..n], |frame| match frame {
                    Ok(report) => alive &= tx.send(report).is_ok(),
                    Err(e) => panic!("the robot sent a frame that did not decode: {e}"),
                });
                if !alive {
                    break;
                }
            }
        });
        Client {
            writer,
            reports,
            seen: Vec::new(),
            seq: 0,
        }
    }

    /// Opens the robot's endpoint.
    pub fn connect(endpoint: &Endpoint) -> Client {
        Client::open(&endpoint.port_name())
    }

    /// Sends one request, framed after a delimiter (a receiver that lost its place
    /// resynchronises there); its sequence number.
    pub fn send(&mut self, request: Request) -> u32 {
        self.seq += 1;
        let mut buf = [0u8; MAX_FRAME];
        let frame = encode(
            &HostMessage {
                seq: self.seq,
                request,
            },
            &mut buf,
        )
        .unwrap();
        let mut bytes = vec![0];
        bytes.extend_from_slice(frame);
        self.send_raw(&bytes);
        self.seq
    }

    /// Sends bytes as they are.
    pub fn send_raw(&mut self, bytes: &[u8]) {
        self.writer.write_all(bytes).unwrap();
        self.writer.flush().unwrap();
    }

    /// Collects reports until `done` says so for one of them (returned), or panics after
    /// `within`.
    pub fn wait_for(&mut self, within: Duration, mut done: impl FnMut(&Report) -> bool) -> Report {
        let deadline = Instant::now() + within;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.reports.recv_timeout(left) {
                Ok(report) => {
                    self.seen.push(report);
                    if done(&report) {
                        return report;
                    }
                }
                Err(RecvTimeoutError::Timeout) => panic!("nothing suitable within {within:?}"),
                Err(RecvTimeoutError::Disconnected) => panic!("the robot closed the port"),
            }
        }
    }

    /// Collects whatever arrives for `time`.
    pub fn collect_for(&mut self, time: Duration) {
        let deadline = Instant::now() + time;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return;
            }
            match self.reports.recv_timeout(left) {
                Ok(report) => self.seen.push(report),
                Err(_) => return,
            }
        }
    }

    /// The answer (ack, rejection or pong) to `seq`: received already, or waited for.
    pub fn answer(&mut self, seq: u32) -> Report {
        if let Some(report) = self.seen.iter().find(|r| answer_seq(r) == Some(seq)) {
            return *report;
        }
        self.wait_for(PATIENCE, |r| answer_seq(r) == Some(seq))
    }

    /// Waits for telemetry in the ready phase; the step of the robot's `Ready` event.
    pub fn wait_ready(&mut self) -> u64 {
        self.wait_for(
            PATIENCE,
            |r| matches!(r, Report::Telemetry(t) if t.phase == quadwalk_link::Phase::Ready),
        );
        self.seen
            .iter()
            .find_map(|r| match r {
                Report::Event {
                    step,
                    event: quadwalk_link::Event::Ready,
                } => Some(*step),
                _ => None,
            })
            .unwrap()
    }

    /// The telemetry received, in order.
    pub fn telemetry(&self) -> Vec<Telemetry> {
        self.seen
            .iter()
            .filter_map(Report::as_telemetry)
            .copied()
            .collect()
    }

    /// The events received, with their steps.
    pub fn events(&self) -> Vec<(u64, quadwalk_link::Event)> {
        self.seen
            .iter()
            .filter_map(|r| match r {
                Report::Event { step, event } => Some((*step, *event)),
                _ => None,
            })
            .collect()
    }
}

/// The sequence number an answer carries.
pub fn answer_seq(report: &Report) -> Option<u32> {
    match report {
        Report::Ack { seq, .. } | Report::Rejected { seq, .. } | Report::Pong { seq, .. } => {
            Some(*seq)
        }
        _ => None,
    }
}

pub fn walk(forward: f32, turn: f32) -> Command {
    Command::walk(forward, turn)
}

/// The command the robot holds when it becomes ready.
pub fn boot_stand() -> Command {
    Command {
        mode: Mode::Stand,
        ..Command::STAND
    }
}

/// The soak's seeded generator: the same bytes on every run.
#[allow(unused_imports, reason = "each test file uses part of this module")]
pub use quadwalk_virtual::soak::Rng;

/// Checks that `telemetry` holds every step from its first to its last.
pub fn assert_contiguous(telemetry: &[Telemetry]) {
    for pair in telemetry.windows(2) {
        assert_eq!(pair[1].step, pair[0].step + 1, "a telemetry frame was lost");
    }
}
