//! The minimal line-based text protocol over the serial port, parsed without allocation.
//!
//! One command per line (`\n`, `\r` or `\r\n`), tokens separated by spaces. Numbers are plain
//! decimals (`0.5`, `-1`, `1e-1`). This is a stop-gap until the `quadwalk-link` frames exist.
//!
//! | command | meaning | reply |
//! | --- | --- | --- |
//! | `p` | ping (also keeps the watchdog fed) | `ok pong` |
//! | `?` | status | `ok phase=… state=… mode=… gait=… tick=… faults=…` |
//! | `w F L T [S]` | walk: forward, left, turn in [−1, 1], optional speed in m/s | `ok` |
//! | `s` | stop walking and stand | `ok` |
//! | `h` | home: stop, then move every servo to its home degrees | `ok` |
//! | `g NAME` | gait: `walk`, `trot`, `pace`, `canter`, `jack-sparrow`, `bound` | `ok` |
//! | `b H R P Y` | body posture: height, roll, pitch, yaw in [−1, 1] | `ok` |
//! | `t N` | telemetry every N control ticks (0: off) | `ok` |
//! | `x` | disarm: safe state now (outputs off) | `ok` |
//! | `r` | re-arm after a fault or `x`: attach → home → walking position | `ok` |
//!
//! An invalid line is answered `err <reason>` and changes nothing (it does not feed the
//! watchdog either). The robot also sends, unasked, `e <event>` lines (see
//! [`crate::Event`]) and telemetry lines
//! `t <tick> <phase> <state> <gait> <margin_mm> <pulse × 12>` with the pulses in PCA9685 ticks,
//! ordered LF coax, femur, tibia, RF …, LR …, RR ….

use quadwalk_core::Gait;

/// Longest accepted line, bytes (without the line end).
pub const MAX_LINE: usize = 64;

/// One parsed command line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// `p`
    Ping,
    /// `?`
    Status,
    /// `w F L T [S]`
    Walk {
        /// Forward input.
        forward: f32,
        /// Left input.
        left: f32,
        /// Turn input.
        turn: f32,
        /// Cadence speed, m/s; `None` keeps the current one.
        speed_mps: Option<f32>,
    },
    /// `s`
    Stand,
    /// `h`
    Home,
    /// `g NAME`
    Gait(Gait),
    /// `b H R P Y`
    Posture {
        /// Height input.
        height: f32,
        /// Roll input.
        roll: f32,
        /// Pitch input.
        pitch: f32,
        /// Yaw input.
        yaw: f32,
    },
    /// `t N`
    Telemetry {
        /// Control ticks between telemetry lines; 0 turns telemetry off.
        every: u32,
    },
    /// `x`
    Disarm,
    /// `r`
    Arm,
}

/// Why a line was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParseError {
    /// The line is not UTF-8.
    NotText,
    /// The line is longer than [`MAX_LINE`].
    TooLong,
    /// The first token is not a command.
    UnknownCommand,
    /// An argument is missing.
    MissingArgument,
    /// There are more arguments than the command takes.
    TooManyArguments,
    /// An argument is not a number (or not a whole number where one is needed).
    BadNumber,
    /// The gait name is not one of the named gaits.
    UnknownGait,
}

impl core::fmt::Display for ParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ParseError::NotText => "line is not text",
            ParseError::TooLong => "line too long",
            ParseError::UnknownCommand => "unknown command",
            ParseError::MissingArgument => "missing argument",
            ParseError::TooManyArguments => "too many arguments",
            ParseError::BadNumber => "bad number",
            ParseError::UnknownGait => "unknown gait",
        })
    }
}

/// Parses one line (without its line end). `Ok(None)` for a blank line.
pub fn parse(line: &[u8]) -> Result<Option<Request>, ParseError> {
    let text = core::str::from_utf8(line).map_err(|_| ParseError::NotText)?;
    let mut tokens = text.split_ascii_whitespace();
    let Some(command) = tokens.next() else {
        return Ok(None);
    };
    let mut number = || -> Result<f32, ParseError> {
        let token = tokens.next().ok_or(ParseError::MissingArgument)?;
        token.parse::<f32>().map_err(|_| ParseError::BadNumber)
    };
    let request = match command {
        "p" => Request::Ping,
        "?" => Request::Status,
        "s" => Request::Stand,
        "h" => Request::Home,
        "x" => Request::Disarm,
        "r" => Request::Arm,
        "w" => {
            let (forward, left, turn) = (number()?, number()?, number()?);
            let speed_mps = match number() {
                Ok(s) => Some(s),
                Err(ParseError::MissingArgument) => None,
                Err(e) => return Err(e),
            };
            Request::Walk {
                forward,
                left,
                turn,
                speed_mps,
            }
        }
        "b" => Request::Posture {
            height: number()?,
            roll: number()?,
            pitch: number()?,
            yaw: number()?,
        },
        "g" => {
            let name = tokens.next().ok_or(ParseError::MissingArgument)?;
            Request::Gait(Gait::from_name(name).ok_or(ParseError::UnknownGait)?)
        }
        "t" => {
            let token = tokens.next().ok_or(ParseError::MissingArgument)?;
            let every = token.parse::<u32>().map_err(|_| ParseError::BadNumber)?;
            Request::Telemetry { every }
        }
        _ => return Err(ParseError::UnknownCommand),
    };
    match tokens.next() {
        Some(_) => Err(ParseError::TooManyArguments),
        None => Ok(Some(request)),
    }
}

/// Collects bytes into lines of at most [`MAX_LINE`] bytes, without allocation.
#[derive(Clone, Debug)]
pub struct LineBuffer {
    bytes: [u8; MAX_LINE],
    len: usize,
    overflow: bool,
}

impl Default for LineBuffer {
    fn default() -> Self {
        LineBuffer::new()
    }
}

/// What one byte completed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line<'a> {
    /// A whole line (without its line end).
    Complete(&'a [u8]),
    /// A line longer than [`MAX_LINE`] ended; its bytes were dropped.
    TooLong,
}

impl LineBuffer {
    /// An empty buffer.
    pub const fn new() -> LineBuffer {
        LineBuffer {
            bytes: [0; MAX_LINE],
            len: 0,
            overflow: false,
        }
    }

    /// Adds one byte; returns the line it ends, if it is a line end.
    pub fn push(&mut self, byte: u8) -> Option<Line<'_>> {
        if byte == b'\n' || byte == b'\r' {
            let len = core::mem::take(&mut self.len);
            if core::mem::take(&mut self.overflow) {
                return Some(Line::TooLong);
            }
            return self.bytes.get(..len).map(Line::Complete);
        }
        match self.bytes.get_mut(self.len) {
            Some(slot) => {
                *slot = byte;
                self.len += 1;
            }
            None => self.overflow = true,
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(line: &str, expected: Result<Option<Request>, ParseError>) {
        assert_eq!(parse(line.as_bytes()), expected, "line {line:?}");
    }

    #[test]
    fn every_command_parses() {
        check("p", Ok(Some(Request::Ping)));
        check(" ?  ", Ok(Some(Request::Status)));
        check("s", Ok(Some(Request::Stand)));
        check("h", Ok(Some(Request::Home)));
        check("x", Ok(Some(Request::Disarm)));
        check("r", Ok(Some(Request::Arm)));
        check(
            "w 1 -0.5 0.25",
            Ok(Some(Request::Walk {
                forward: 1.0,
                left: -0.5,
                turn: 0.25,
                speed_mps: None,
            })),
        );
        check(
            "w 0 0 0 0.3",
            Ok(Some(Request::Walk {
                forward: 0.0,
                left: 0.0,
                turn: 0.0,
                speed_mps: Some(0.3),
            })),
        );
        check("g jack-sparrow", Ok(Some(Request::Gait(Gait::JackSparrow))));
        check(
            "b 0.1 0 -0.2 1e-1",
            Ok(Some(Request::Posture {
                height: 0.1,
                roll: 0.0,
                pitch: -0.2,
                yaw: 0.1,
            })),
        );
        check("t 10", Ok(Some(Request::Telemetry { every: 10 })));
        check("", Ok(None));
        check("   ", Ok(None));
    }

    #[test]
    fn malformed_lines_are_rejected_with_a_reason() {
        check("q", Err(ParseError::UnknownCommand));
        check("walk", Err(ParseError::UnknownCommand));
        check("w 1 0", Err(ParseError::MissingArgument));
        check("w 1 0 x", Err(ParseError::BadNumber));
        check("w 1 0 0 0.2 7", Err(ParseError::TooManyArguments));
        check("w 1 0 0 fast", Err(ParseError::BadNumber));
        check("p now", Err(ParseError::TooManyArguments));
        check("g", Err(ParseError::MissingArgument));
        check("g gallop", Err(ParseError::UnknownGait));
        check("t -1", Err(ParseError::BadNumber));
        check("t 1.5", Err(ParseError::BadNumber));
        check("b 1 2 3", Err(ParseError::MissingArgument));
        assert_eq!(parse(&[b'p', 0xFF]), Err(ParseError::NotText));
    }

    #[test]
    fn lines_are_split_on_any_line_end_and_overlong_lines_dropped() {
        let mut buf = LineBuffer::new();
        let mut lines = 0;
        for &b in b"p\r\n?\n" {
            if let Some(line) = buf.push(b) {
                match lines {
                    0 => assert_eq!(line, Line::Complete(b"p")),
                    1 => assert_eq!(line, Line::Complete(b"")),
                    2 => assert_eq!(line, Line::Complete(b"?")),
                    _ => unreachable!(),
                }
                lines += 1;
            }
        }
        assert_eq!(lines, 3);
        for _ in 0..MAX_LINE + 10 {
            assert_eq!(buf.push(b'a'), None);
        }
        assert_eq!(buf.push(b'\n'), Some(Line::TooLong));
        for &b in b"s" {
            buf.push(b);
        }
        assert_eq!(buf.push(b'\n'), Some(Line::Complete(b"s")));
        // Exactly MAX_LINE bytes still fit.
        for _ in 0..MAX_LINE {
            buf.push(b' ');
        }
        assert!(matches!(buf.push(b'\n'), Some(Line::Complete(l)) if l.len() == MAX_LINE));
    }
}
