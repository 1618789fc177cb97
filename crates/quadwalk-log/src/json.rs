//! JSON output: serde_json with one change to number formatting. A float below 8 in magnitude
//! that is a whole number of millionths (every value the messages round to 1 µm or 1e-6) is
//! written in fixed point: faster, and the same digits as the shortest form, since below 8 an
//! `f32` is finer than 1e-6. Every other float is written in serde_json's shortest round-trip
//! form. Both read back as the same `f32`.
//!
//! [`write`] serialises any message with serde; the direct writers below ([`f32`], [`micro`],
//! [`uint`], [`boolean`], [`string`]) append exactly the same text for one value, for the
//! recorder's hand-written per-tick messages (`crate::encode`).

use crate::messages::millionths;
use serde::Serialize;
use serde_json::ser::{CompactFormatter, Formatter};
use std::io;

/// The recorder's JSON formatter.
pub(crate) struct LogFormatter;

impl Formatter for LogFormatter {
    fn write_f32<W: ?Sized + io::Write>(&mut self, writer: &mut W, value: f32) -> io::Result<()> {
        match exact_millionths(value) {
            Some(n) => {
                let (word, len) = fixed_point(n);
                writer.write_all(&word.to_le_bytes()[..len])
            }
            None => CompactFormatter.write_f32(writer, value),
        }
    }
}

/// `value` as a whole number of millionths, if it is one and below 8 (then the fixed-point
/// text reads back as `value`).
fn exact_millionths(value: f32) -> Option<i32> {
    let n = millionths(f64::from(value));
    let exact = value.abs() < 8.0
        && (n as f64 / 1e6) as f32 == value
        && !(value == 0.0 && value.is_sign_negative());
    exact.then(|| i32::try_from(n).ok()).flatten()
}

// The numbers' text is built in a `u128`, byte 0 first, and appended with one 16-byte copy that
// is then cut to length: a few register operations, where a byte buffer read back whole stalls
// on its byte stores and a copy of the text's own length is a `memcpy` call.

/// `"00" "01" … "99"`, each as a little-endian `u16`.
const PAIRS: [u16; 100] = {
    let mut pairs = [0; 100];
    let mut i = 0;
    while i < 100 {
        pairs[i] = u16::from_le_bytes([b'0' + (i / 10) as u8, b'0' + (i % 10) as u8]);
        i += 1;
    }
    pairs
};

/// The two digits of `p < 100`, as the low bytes of a word.
fn pair(p: u64) -> u64 {
    PAIRS.get(p as usize).map_or(0, |&d| u64::from(d))
}

/// The last `count ≤ 16` decimal digits of `x`, with leading zeros, from byte 0.
fn digits(mut x: u64, count: usize) -> u128 {
    let mut word = 0;
    let mut end = count;
    while end >= 2 {
        end -= 2;
        word |= u128::from(pair(x % 100)) << (8 * end);
        x /= 100;
    }
    if end == 1 {
        word |= u128::from(b'0' + (x % 10) as u8);
    }
    word
}

/// How many decimal digits `x` has.
fn decimal_len(x: u64) -> usize {
    let mut count = 1;
    let mut rest = x / 10;
    while rest > 0 {
        count += 1;
        rest /= 10;
    }
    count
}

/// Appends the first `len` bytes of `word`.
fn append_word(out: &mut Vec<u8>, word: u128, len: usize) {
    let end = out.len() + len;
    out.extend_from_slice(&word.to_le_bytes());
    out.truncate(end);
}

/// `n / 10⁶` as a decimal without trailing zeros (`-0.1065`, `3`): its bytes and length (at
/// most 12: sign, four digits, point, six digits).
fn fixed_point(n: i32) -> (u128, usize) {
    let abs = n.unsigned_abs();
    let (whole, frac) = (u64::from(abs / 1_000_000), u64::from(abs % 1_000_000));
    let (mut word, mut len) = if whole < 10 {
        (u128::from(b'0' + whole as u8), 1)
    } else {
        let count = decimal_len(whole);
        (digits(whole, count), count)
    };
    if n < 0 {
        word = word << 8 | u128::from(b'-');
        len += 1;
    }
    if frac != 0 {
        // `.` and six digits; the trailing zeros are the high bytes that equal `0`.
        let text = u64::from(b'.')
            | pair(frac / 10_000) << 8
            | pair(frac / 100 % 100) << 24
            | pair(frac % 100) << 40;
        let significant = text ^ 0x0030_3030_3030_3000;
        word |= u128::from(text) << (8 * len);
        len += 8 - significant.leading_zeros() as usize / 8;
    }
    (word, len)
}

/// Appends `value` as [`write`] writes an `f32` (`null` when it is not finite, as serde_json).
pub(crate) fn f32(out: &mut Vec<u8>, value: f32) -> io::Result<()> {
    if !value.is_finite() {
        out.extend_from_slice(b"null");
        Ok(())
    } else if let Some(n) = exact_millionths(value) {
        let (word, len) = fixed_point(n);
        append_word(out, word, len);
        Ok(())
    } else {
        CompactFormatter.write_f32(out, value)
    }
}

/// Appends [`crate::messages::micro`]`(x)` as [`f32`] writes it, without rounding twice in the
/// common case: `x` rounds to `n` millionths with `|n| < 8·10⁶`, so the rounded `f32` is below
/// 8, is the `f32` nearest `n / 10⁶` and reads back as `n` millionths (the fixed-point form of
/// `n`; `n = 0` also covers the `-0` that `micro` turns into `0`).
pub(crate) fn micro(out: &mut Vec<u8>, x: f32) -> io::Result<()> {
    // NaN fails the comparison and takes the general path (`null`).
    if x.abs() < 8.0
        && let Ok(n) = i32::try_from(millionths(f64::from(x)))
        && n.unsigned_abs() < 8_000_000
    {
        let (word, len) = fixed_point(n);
        append_word(out, word, len);
        return Ok(());
    }
    f32(out, crate::messages::micro(x))
}

/// Appends an unsigned integer as serde_json writes it.
pub(crate) fn uint(out: &mut Vec<u8>, value: u64) -> io::Result<()> {
    let count = decimal_len(value);
    if count <= 16 {
        append_word(out, digits(value, count), count);
        Ok(())
    } else {
        CompactFormatter.write_u64(out, value)
    }
}

/// Appends `true` or `false`.
pub(crate) fn boolean(out: &mut Vec<u8>, value: bool) {
    out.extend_from_slice(if value { b"true" } else { b"false" });
}

/// Appends `value` as a JSON string, escaped as serde_json escapes it (names never need
/// escaping; a string that does goes through serde_json).
pub(crate) fn string(out: &mut Vec<u8>, value: &str) -> io::Result<()> {
    if value.bytes().all(|b| b >= 0x20 && b != b'"' && b != b'\\') {
        out.push(b'"');
        out.extend_from_slice(value.as_bytes());
        out.push(b'"');
        Ok(())
    } else {
        serde_json::to_writer(out, value).map_err(io::Error::from)
    }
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

    fn direct(f: impl FnOnce(&mut Vec<u8>) -> io::Result<()>) -> String {
        let mut out = Vec::new();
        f(&mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    /// Arbitrary bit patterns, values on and next to the 1e-6 grid, and the edges of the
    /// fixed-point range.
    fn samples() -> impl Iterator<Item = f32> {
        let edges = [
            0.0,
            -0.0,
            4e-7,
            -4e-7,
            5e-7,
            -5e-7,
            7.999999,
            7.9999995,
            7.9999996,
            -7.9999995,
            8.0,
            -8.0,
            1e9,
            -1e9,
            f32::MAX,
            f32::MIN_POSITIVE,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        let mut x = 0x9e37_79b9u32;
        let random = (0..300_000u32).map(move |i| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            match i % 3 {
                0 => f32::from_bits(x),
                1 => ((f64::from(x % 20_000_000) - 1e7) / 1e6) as f32,
                _ => ((f64::from(x % 20_000_000) - 1e7) / 1e6) as f32 + 3e-7,
            }
        });
        edges.into_iter().chain(random)
    }

    #[test]
    fn fixed_point_is_the_decimal_without_trailing_zeros() {
        let edges = [1_000_000, -7_999_999, i32::MAX, i32::MIN];
        for n in (-8_000_000..8_000_000)
            .step_by(97)
            .chain(-20..20)
            .chain(edges)
        {
            let (word, len) = fixed_point(n);
            let text = String::from_utf8(word.to_le_bytes()[..len].to_vec()).unwrap();
            let decimal = format!("{:.6}", f64::from(n) / 1e6);
            let expected = decimal.trim_end_matches('0').trim_end_matches('.');
            assert_eq!(text, expected, "{n}");
        }
    }

    #[test]
    fn direct_writers_write_what_serde_writes() {
        for v in samples() {
            assert_eq!(direct(|o| f32(o, v)), text(v), "{v:e}");
            let m = crate::messages::micro(v);
            assert_eq!(direct(|o| micro(o, v)), text(m), "{v:e} -> {m:e}");
        }
        let powers = (0..20).flat_map(|k| [10u64.pow(k) - 1, 10u64.pow(k), 10u64.pow(k) + 1]);
        for n in [0, 7, 42, 99, 255, 65_535, u64::from(u32::MAX), u64::MAX]
            .into_iter()
            .chain(powers)
        {
            let mut reference = Vec::new();
            write(&mut reference, &n).unwrap();
            assert_eq!(direct(|o| uint(o, n)).into_bytes(), reference, "{n}");
        }
        for s in [
            "lf_coax",
            "jack-sparrow",
            "",
            "quote\"",
            "back\\slash",
            "tab\t",
            "é",
        ] {
            let mut reference = Vec::new();
            write(&mut reference, s).unwrap();
            assert_eq!(direct(|o| string(o, s)).into_bytes(), reference, "{s:?}");
        }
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
