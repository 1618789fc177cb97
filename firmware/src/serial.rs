//! The byte queues between the USB task and the control task, and the frame writer the robot
//! sends its `quadwalk-link` frames through.

use heapless::Deque;
use quadwalk_link::MAX_FRAME;
use quadwalk_robot::Transmit;

/// Bytes from the host, waiting for the next control step.
pub type RxQueue = Deque<u8, RX_CAPACITY>;
/// Frames for the host, waiting for the USB task.
pub type TxQueue = Deque<u8, TX_CAPACITY>;

/// Capacity of [`RxQueue`], bytes: two of the longest frames, several steps of commands (a
/// command frame is about 70 bytes). When it is full the USB task leaves the rest in the USB
/// endpoint: the host is held off, nothing is lost.
pub const RX_CAPACITY: usize = 2 * MAX_FRAME;
/// Capacity of [`TxQueue`], bytes: 8 KiB, about eleven telemetry frames (~710 bytes each, one
/// per control step at 100 Hz) and the answers and events between them, so a host that
/// reads late for 100 ms loses nothing.
pub const TX_CAPACITY: usize = 8 * 1024;

/// Queues whole frames into a [`TxQueue`]: a frame that does not fit is dropped entirely (never
/// part of a frame on the wire); the robot counts the refusals
/// ([`quadwalk_robot::Robot::dropped_frames`]).
pub struct FrameWriter<'a> {
    queue: &'a mut TxQueue,
}

impl<'a> FrameWriter<'a> {
    /// A writer appending to `queue`.
    pub fn new(queue: &'a mut TxQueue) -> Self {
        FrameWriter { queue }
    }
}

impl Transmit for FrameWriter<'_> {
    fn send(&mut self, frame: &[u8]) -> bool {
        if self.queue.capacity() - self.queue.len() < frame.len() {
            return false;
        }
        for &byte in frame {
            // Cannot fail: the room was checked above.
            let _ = self.queue.push_back(byte);
        }
        true
    }
}
