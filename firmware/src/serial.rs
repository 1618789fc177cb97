//! The byte queues between the USB task and the control task, and the writer the robot
//! writes its lines into.

use heapless::Deque;

/// Bytes from the host, waiting for the next control step.
pub type RxQueue = Deque<u8, RX_CAPACITY>;
/// Lines for the host, waiting for the USB task.
pub type TxQueue = Deque<u8, TX_CAPACITY>;

/// Capacity of [`RxQueue`], bytes: several command lines per control step.
pub const RX_CAPACITY: usize = 256;
/// Capacity of [`TxQueue`], bytes: a few control steps of telemetry and replies.
pub const TX_CAPACITY: usize = 2048;

/// Writes whole lines into a [`TxQueue`]: a line that does not fit is dropped entirely
/// (never half a line on the wire), and counted.
pub struct LineWriter<'a> {
    queue: &'a mut TxQueue,
    /// Bytes of the current, unfinished line already in the queue.
    pending: usize,
    /// The current line overflowed: drop the rest of it.
    dropping: bool,
    /// Lines dropped.
    pub dropped: u32,
}

impl<'a> LineWriter<'a> {
    /// A writer appending to `queue`.
    pub fn new(queue: &'a mut TxQueue) -> Self {
        LineWriter {
            queue,
            pending: 0,
            dropping: false,
            dropped: 0,
        }
    }
}

impl core::fmt::Write for LineWriter<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        for &byte in s.as_bytes() {
            if !self.dropping {
                if self.queue.push_back(byte).is_ok() {
                    self.pending += 1;
                } else {
                    // Take back what this line already queued.
                    for _ in 0..self.pending {
                        self.queue.pop_back();
                    }
                    self.dropping = true;
                    self.dropped = self.dropped.saturating_add(1);
                }
            }
            if byte == b'\n' {
                self.pending = 0;
                self.dropping = false;
            }
        }
        Ok(())
    }
}
