//! JSON output: serde_json with one change to number formatting. A float below 8 in magnitude
//! that is a whole number of millionths (every value the messages round to 1 µm or 1e-6) is
//! written in fixed point: faster, and the same digits as the shortest form, since below 8 an
//! `f32` is finer than 1e-6. Every other float is written in serde_json's shortest round-trip
//! form. Both read back as the same `f32`.

use crate::messages::millionths;
use serde::Serialize;
use serde_json::ser::{CompactFormatter, Formatter};
use std::io;

/// The recorder's JSON formatter.
pub(crate) struct LogFormatter;

impl Formatter for LogFormatter {
    fn write_f32<W: ?Sized + io::Write>(&mut self, writer: &mut W, value: f32) -> io::Result<()> {
        let n = millionths(f64::from(value));
        let exact = value.abs() < 8.0
            && (n as f64 / 1e6) as f32 == value
            && !(value == 0.0 && value.is_sign_negative());
        if exact {
            write_millionths(writer, n)
        } else {
            CompactFormatter.write_f32(writer, value)
        }
    }
}

/// Writes `n / 1e6` as a decimal without trailing zeros (`-0.1065`, `3`).
fn write_millionths<W: ?Sized + io::Write>(writer: &mut W, n: i64) -> io::Result<()> {
    let mut buf = [0u8; 24];
    let mut i = buf.len();
    let mut whole = n.unsigned_abs();
    let mut frac = whole % 1_000_000;
    whole /= 1_000_000;
    if frac != 0 {
        let mut digits = 6;
        while frac.is_multiple_of(10) {
            frac /= 10;
            digits -= 1;
        }
        for _ in 0..digits {
            i -= 1;
            buf[i] = b'0' + (frac % 10) as u8;
            frac /= 10;
        }
        i -= 1;
        buf[i] = b'.';
    }
    loop {
        i -= 1;
        buf[i] = b'0' + (whole % 10) as u8;
        whole /= 10;
        if whole == 0 {
            break;
        }
    }
    if n < 0 {
        i -= 1;
        buf[i] = b'-';
    }
    writer.write_all(&buf[i..])
}

/// Appends `value`'s JSON to `out`.
pub(crate) fn write<T: Serialize + ?Sized>(out: &mut Vec<u8>, value: &T) -> serde_json::Result<()> {
    let mut ser = serde_json::Serializer::with_formatter(out, LogFormatter);
    value.serialize(&mut ser)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: f32) -> String {
        let mut out = Vec::new();
        write(&mut out, &v).unwrap();
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn millionths_are_fixed_point_and_the_rest_shortest() {
        assert_eq!(text(0.0), "0");
        assert_eq!(text(-0.0), "-0.0");
        assert_eq!(text(3.0), "3");
        assert_eq!(text(-0.1065), "-0.1065");
        assert_eq!(text(0.000001), "0.000001");
        assert_eq!(text(7.654321), "7.654321");
        assert_eq!(text(12.345678), "12.345678");
        assert_eq!(text(142.943), "142.943");
        assert_eq!(text(0.13863964), "0.13863964");
        assert_eq!(text(1e-7), "1e-7");
    }

    #[test]
    fn every_float_reads_back_bit_for_bit() {
        let mut x = 0x1234_5678u32;
        for i in 0..200_000u32 {
            // A mix of arbitrary bit patterns and values on the 1e-6 grid.
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let v = if i % 2 == 0 {
                f32::from_bits(x)
            } else {
                ((f64::from(x % 20_000_000) - 1e7) / 1e6) as f32
            };
            if !v.is_finite() {
                continue;
            }
            let back: f32 = serde_json::from_str(&text(v)).unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v:e} -> {}", text(v));
        }
    }
}
