//! The byte streams the virtual robot speaks over: a pseudo-terminal or a loopback TCP
//! listener, both non-blocking, and the transmit queue between the robot and them.

use crate::Error;
use nix::fcntl::{FcntlArg, OFlag, fcntl};
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};
use quadwalk_robot::Transmit;
use std::collections::VecDeque;
use std::fs::File;
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::os::fd::AsFd;
use std::path::PathBuf;

/// Bytes the transmit queue holds: about 45 telemetry frames (~710 bytes each), close to half a
/// second at 100 Hz, so a host that is briefly slow loses nothing.
pub const TX_CAPACITY: usize = 32 * 1024;

/// Bytes read from the port at most per control step.
const READ_CHUNK: usize = 4096;

/// Frames for the host, waiting for the port: whole frames only, all or nothing.
#[derive(Debug)]
pub struct TxQueue {
    bytes: VecDeque<u8>,
    capacity: usize,
}

impl TxQueue {
    /// An empty queue of `capacity` bytes.
    pub fn new(capacity: usize) -> TxQueue {
        TxQueue {
            bytes: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    /// Bytes queued.
    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    /// Nothing queued.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// Drops everything queued (the peer went away: the next one starts at a frame).
    pub fn clear(&mut self) {
        self.bytes.clear();
    }

    /// Writes as much as `out` takes without blocking; a full `out` is not an error.
    fn write_to(&mut self, out: &mut impl Write) -> std::io::Result<()> {
        while !self.bytes.is_empty() {
            let (front, _) = self.bytes.as_slices();
            match out.write(front) {
                Ok(0) => return Err(ErrorKind::WriteZero.into()),
                Ok(n) => {
                    self.bytes.drain(..n.min(front.len()));
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

impl Transmit for TxQueue {
    fn send(&mut self, frame: &[u8]) -> bool {
        if self.capacity - self.bytes.len() < frame.len() {
            return false;
        }
        self.bytes.extend(frame);
        true
    }
}

/// Where a running virtual robot can be reached.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Endpoint {
    /// The slave side of its pseudo-terminal, e.g. `/dev/pts/7`, and the symlink to it, if one
    /// was asked for.
    Pty {
        /// The device.
        path: PathBuf,
        /// The symlink to it.
        link: Option<PathBuf>,
    },
    /// Its TCP listener.
    Tcp(SocketAddr),
}

impl Endpoint {
    /// The port as a host names it: the device path (the symlink when there is one), or
    /// `tcp:ADDR` — what the viewer's `--serial` takes.
    pub fn port_name(&self) -> String {
        match self {
            Endpoint::Pty {
                link: Some(link), ..
            } => link.display().to_string(),
            Endpoint::Pty { path, .. } => path.display().to_string(),
            Endpoint::Tcp(addr) => format!("tcp:{addr}"),
        }
    }
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::Pty { path, link: None } => write!(f, "serial port {}", path.display()),
            Endpoint::Pty {
                path,
                link: Some(link),
            } => write!(
                f,
                "serial port {} (linked from {})",
                path.display(),
                link.display()
            ),
            Endpoint::Tcp(addr) => write!(f, "tcp:{addr}"),
        }
    }
}

/// A non-blocking byte stream to whoever is on the other end.
pub(crate) trait Port: Send {
    /// Appends whatever arrived to `buf` without blocking.
    fn read_available(&mut self, buf: &mut Vec<u8>) -> Result<(), Error>;
    /// Writes as much of `queue` as the port takes now; drops it when nobody listens.
    fn write_queued(&mut self, queue: &mut TxQueue) -> Result<(), Error>;
}

/// A pseudo-terminal: the robot holds the master; hosts open the slave (`/dev/pts/N`) as they
/// would a USB serial port. The robot keeps the slave open too, so that hosts may come and go
/// without the master seeing a hang-up, and its raw settings stay.
pub(crate) struct PtyPort {
    master: File,
    /// Held open for the reasons above; never read.
    _slave: File,
}

impl PtyPort {
    /// A new pseudo-terminal in raw mode (no echo, no line editing, no byte translation); the
    /// slave's path.
    pub(crate) fn open() -> Result<(PtyPort, PathBuf), Error> {
        let pty = nix::pty::openpty(None, None).map_err(Error::Pty)?;
        let path = nix::unistd::ttyname(&pty.slave).map_err(Error::Pty)?;
        let mut termios = tcgetattr(pty.slave.as_fd()).map_err(Error::Pty)?;
        cfmakeraw(&mut termios);
        tcsetattr(pty.slave.as_fd(), SetArg::TCSANOW, &termios).map_err(Error::Pty)?;
        let flags = fcntl(pty.master.as_fd(), FcntlArg::F_GETFL).map_err(Error::Pty)?;
        let flags = OFlag::from_bits_retain(flags) | OFlag::O_NONBLOCK;
        fcntl(pty.master.as_fd(), FcntlArg::F_SETFL(flags)).map_err(Error::Pty)?;
        Ok((
            PtyPort {
                master: File::from(pty.master),
                _slave: File::from(pty.slave),
            },
            path,
        ))
    }
}

impl Port for PtyPort {
    fn read_available(&mut self, buf: &mut Vec<u8>) -> Result<(), Error> {
        let mut chunk = [0u8; READ_CHUNK];
        loop {
            match self.master.read(&mut chunk) {
                Ok(0) => return Ok(()),
                Ok(n) => buf.extend_from_slice(chunk.get(..n).unwrap_or_default()),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(Error::Io(e)),
            }
        }
    }

    fn write_queued(&mut self, queue: &mut TxQueue) -> Result<(), Error> {
        queue.write_to(&mut self.master).map_err(Error::Io)
    }
}

/// A TCP listener serving one client at a time; the next client is accepted once the last one
/// disconnected. With no client, frames are dropped as the firmware drops them with no USB host.
pub(crate) struct TcpPort {
    listener: TcpListener,
    client: Option<TcpStream>,
}

impl TcpPort {
    /// Listens on `addr` (port 0: any free port); the address it got.
    pub(crate) fn bind(addr: SocketAddr) -> Result<(TcpPort, SocketAddr), Error> {
        let tcp = |source| Error::Tcp { addr, source };
        let listener = TcpListener::bind(addr).map_err(tcp)?;
        listener.set_nonblocking(true).map_err(tcp)?;
        let local = listener.local_addr().map_err(tcp)?;
        Ok((
            TcpPort {
                listener,
                client: None,
            },
            local,
        ))
    }

    fn accept(&mut self) {
        if let Ok((stream, _)) = self.listener.accept()
            && stream.set_nonblocking(true).is_ok()
        {
            // Frames are small and latency matters more than packet count.
            let _ = stream.set_nodelay(true);
            self.client = Some(stream);
        }
    }
}

impl Port for TcpPort {
    fn read_available(&mut self, buf: &mut Vec<u8>) -> Result<(), Error> {
        if self.client.is_none() {
            self.accept();
        }
        let Some(client) = self.client.as_mut() else {
            return Ok(());
        };
        let mut chunk = [0u8; READ_CHUNK];
        loop {
            match client.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => buf.extend_from_slice(chunk.get(..n).unwrap_or_default()),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => break,
            }
        }
        // End of stream or a broken connection: wait for the next client.
        self.client = None;
        Ok(())
    }

    fn write_queued(&mut self, queue: &mut TxQueue) -> Result<(), Error> {
        let Some(client) = self.client.as_mut() else {
            queue.clear();
            return Ok(());
        };
        if queue.write_to(client).is_err() {
            self.client = None;
            queue.clear();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_queue_takes_whole_frames_or_none() {
        let mut queue = TxQueue::new(10);
        assert!(queue.send(&[1, 2, 3, 0]));
        assert!(queue.send(&[4, 5, 6, 0]));
        assert!(!queue.send(&[7, 8, 9, 0]));
        assert_eq!(queue.len(), 8);
        let mut out = Vec::new();
        queue.write_to(&mut out).unwrap();
        assert_eq!(out, [1, 2, 3, 0, 4, 5, 6, 0]);
        assert!(queue.is_empty());
        assert!(queue.send(&[7, 8, 9, 0]));
    }

    /// A writer that takes at most `room` bytes, then would block.
    struct Narrow {
        taken: Vec<u8>,
        room: usize,
    }

    impl Write for Narrow {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room == 0 {
                return Err(ErrorKind::WouldBlock.into());
            }
            let n = buf.len().min(self.room).min(3);
            self.taken.extend_from_slice(&buf[..n]);
            self.room -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_full_port_keeps_the_rest_queued_in_order() {
        let mut queue = TxQueue::new(100);
        queue.send(&[1, 2, 3, 4, 5, 0]);
        let mut out = Narrow {
            taken: Vec::new(),
            room: 4,
        };
        queue.write_to(&mut out).unwrap();
        assert_eq!(out.taken, [1, 2, 3, 4]);
        assert_eq!(queue.len(), 2);
        out.room = 10;
        queue.write_to(&mut out).unwrap();
        assert_eq!(out.taken, [1, 2, 3, 4, 5, 0]);
    }
}
