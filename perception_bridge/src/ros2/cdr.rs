//! Classic CDR (XCDR1, "plain CDR") as ROS 2 middlewares send it: a 4-byte encapsulation
//! header, then the fields in declaration order, each primitive aligned to its own size.
//!
//! - The header is `00 01 00 00` (CDR_LE) from [`CdrWriter`]; [`CdrReader`] also takes
//!   `00 00` (CDR_BE) and ignores the two option bytes.
//! - Alignment counts from the first byte after the header: a `u16` sits at an even offset, a
//!   `u32`/`i32`/`f32` at a multiple of 4, a `u64`/`i64`/`f64` at a multiple of 8 (XCDR1 aligns
//!   8-byte primitives to 8; XCDR2 would use 4). Padding bytes are written as 0 and skipped
//!   unread.
//! - A string is a `u32` length that counts the terminating NUL, the UTF-8 bytes, then NUL.
//! - A sequence (`T[]`) is a `u32` count then the elements; its elements align as they would
//!   anywhere, so an empty `float64[]` adds no padding after its count (rosbags and Fast-CDR do
//!   the same). A fixed array (`float64[36]`) has no count.
//! - Nothing is appended at the end: rosbags writes no trailing padding either; RTPS payloads
//!   may carry up to 3 bytes of it, which [`CdrReader::finish`] accepts.
//!
//! The reader never panics and never allocates for a length it reads: a sequence count whose
//! elements cannot fit in the bytes left is [`CdrError::SequenceTooLong`] before anything is
//! reserved. Every error names the field and the byte offset in the whole payload (header
//! included), so a hex dump of the payload shows the spot.

use core::fmt;

/// Bytes of the encapsulation header.
pub const HEADER_BYTES: usize = 4;
/// The encapsulation identifier of little-endian classic CDR (`CDR_LE`).
pub const CDR_LE: [u8; 2] = [0x00, 0x01];
/// The encapsulation identifier of big-endian classic CDR (`CDR_BE`).
pub const CDR_BE: [u8; 2] = [0x00, 0x00];
/// Trailing bytes [`CdrReader::finish`] accepts after the last field: the padding that RTPS
/// puts after a payload to a multiple of 4 bytes (its count is in the option bytes, which we
/// ignore). More is not padding: it means the payload holds another type than the one read.
pub const MAX_TRAILING_PADDING: usize = 3;

/// Why a CDR payload could not be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The payload ends inside a field (or inside the padding before it).
    #[error("{field}: payload ends at byte {offset}, inside this field")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Byte offset (header included) where the field or its padding starts.
        offset: usize,
    },
    /// The encapsulation identifier is neither CDR_LE (`00 01`) nor CDR_BE (`00 00`), or the
    /// payload is shorter than the 4-byte header.
    #[error("encapsulation header {0:02x?} is not classic CDR (00 01 little-endian or 00 00 big-endian)")]
    BadEncapsulation([u8; 2]),
    /// A sequence count whose elements cannot fit in the bytes that are left.
    #[error("{field}: sequence of {len} elements cannot fit in the {remaining} bytes left")]
    SequenceTooLong {
        /// The sequence field.
        field: &'static str,
        /// The count read.
        len: u32,
        /// Bytes left after the count.
        remaining: usize,
    },
    /// A string without its NUL terminator, with a length of 0, or not UTF-8.
    #[error("{field}: string at byte {offset} is not NUL-terminated UTF-8")]
    BadString {
        /// The string field.
        field: &'static str,
        /// Byte offset (header included) of the string's length.
        offset: usize,
    },
    /// More bytes follow the message than padding explains ([`MAX_TRAILING_PADDING`]).
    #[error("{count} bytes follow the message at byte {offset}: not the type that was read")]
    TrailingBytes {
        /// Bytes left over.
        count: usize,
        /// Byte offset (header included) where the message ended.
        offset: usize,
    },
}

/// Writes one CDR_LE payload. Reuse one writer for a stream of messages ([`CdrWriter::reset`]):
/// its buffer keeps its capacity, so in steady state encoding allocates nothing.
///
/// ```
/// use perception_bridge::ros2::cdr::{CdrReader, CdrWriter};
///
/// let mut writer = CdrWriter::new();
/// writer.string("map"); // length 4 (NUL counted), "map", NUL: 8 bytes
/// writer.f64(1.5); // already 8-aligned after the 8 bytes
/// let bytes = writer.finish();
/// assert_eq!(&bytes[..8], &[0, 1, 0, 0, 4, 0, 0, 0]);
/// let mut reader = CdrReader::new(&bytes).unwrap();
/// assert_eq!(reader.string("frame_id").unwrap(), "map");
/// assert_eq!(reader.f64("x").unwrap(), 1.5);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrWriter {
    buffer: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

macro_rules! write_primitive {
    ($($name:ident: $ty:ty),* $(,)?) => {
        $(
            #[doc = concat!("Appends a `", stringify!($ty), "`, aligned to its size.")]
            pub fn $name(&mut self, value: $ty) {
                self.align(core::mem::size_of::<$ty>());
                self.buffer.extend_from_slice(&value.to_le_bytes());
            }
        )*
    };
}

impl CdrWriter {
    /// A writer holding the encapsulation header `00 01 00 00` (CDR_LE, no options).
    pub fn new() -> Self {
        Self::with_capacity(64)
    }

    /// As [`CdrWriter::new`] with room for `capacity` bytes (header included) before the buffer
    /// grows.
    pub fn with_capacity(capacity: usize) -> Self {
        let mut buffer = Vec::with_capacity(capacity.max(HEADER_BYTES));
        buffer.extend_from_slice(&[CDR_LE[0], CDR_LE[1], 0, 0]);
        Self { buffer }
    }

    /// Starts a new payload in the same buffer: only the header is left; the capacity stays.
    pub fn reset(&mut self) {
        self.buffer.truncate(HEADER_BYTES);
    }

    /// The payload so far, header included.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buffer
    }

    /// The payload, header included.
    pub fn finish(self) -> Vec<u8> {
        self.buffer
    }

    /// Pads with zeros to a multiple of `alignment` counted from the end of the header.
    fn align(&mut self, alignment: usize) {
        let position = self.buffer.len() - HEADER_BYTES;
        let padding = (alignment - position % alignment) % alignment;
        self.buffer.resize(self.buffer.len() + padding, 0);
    }

    write_primitive!(u16: u16, i16: i16, u32: u32, i32: i32, u64: u64, i64: i64, f32: f32, f64: f64);

    /// Appends a `u8` (no alignment).
    pub fn u8(&mut self, value: u8) {
        self.buffer.push(value);
    }

    /// Appends an `i8` (no alignment).
    pub fn i8(&mut self, value: i8) {
        self.buffer.push(value as u8);
    }

    /// Appends a `bool` as one byte, 0 or 1.
    pub fn bool(&mut self, value: bool) {
        self.buffer.push(u8::from(value));
    }

    /// Appends a string: `u32` length counting the NUL, the bytes, NUL. CDR has no way to
    /// carry an interior NUL distinctly; one is written as is and a C reader stops there.
    pub fn string(&mut self, value: &str) {
        self.seq_len(value.len() + 1);
        self.buffer.extend_from_slice(value.as_bytes());
        self.buffer.push(0);
    }

    /// Appends a sequence count; the caller writes the `n` elements next. A count beyond
    /// `u32::MAX` cannot be encoded and is saturated (no message of ours comes near: the
    /// largest is a 4096 × 4096 map).
    pub fn seq_len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// Appends a `float32[]` sequence: count, then the values.
    pub fn f32_seq(&mut self, values: &[f32]) {
        self.seq_len(values.len());
        self.f32_array(values);
    }

    /// Appends the values of a fixed `float32[N]` array (no count).
    pub fn f32_array(&mut self, values: &[f32]) {
        if !values.is_empty() {
            self.align(4);
        }
        self.buffer.reserve(values.len() * 4);
        for value in values {
            self.buffer.extend_from_slice(&value.to_le_bytes());
        }
    }

    /// Appends the values of a fixed `float64[N]` array (no count), such as a covariance.
    pub fn f64_array(&mut self, values: &[f64]) {
        if !values.is_empty() {
            self.align(8);
        }
        self.buffer.reserve(values.len() * 8);
        for value in values {
            self.buffer.extend_from_slice(&value.to_le_bytes());
        }
    }

    /// Appends an `int8[]` sequence: count, then the bytes.
    pub fn i8_seq(&mut self, values: &[i8]) {
        self.seq_len(values.len());
        self.buffer.reserve(values.len());
        self.buffer.extend(values.iter().map(|&value| value as u8));
    }

    /// Appends a `uint8[]` sequence: count, then the bytes.
    pub fn u8_seq(&mut self, values: &[u8]) {
        self.seq_len(values.len());
        self.buffer.extend_from_slice(values);
    }
}

/// Reads one CDR payload of either byte order. Each read names its field for the error.
///
/// ```
/// use perception_bridge::ros2::cdr::{CdrError, CdrReader};
///
/// // Header, then a u32 count of 0xFFFF_FFFF floats and nothing after it.
/// let lying = [0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff];
/// let mut reader = CdrReader::new(&lying).unwrap();
/// let mut ranges = Vec::new();
/// assert_eq!(
///     reader.f32_seq_into("ranges", &mut ranges),
///     Err(CdrError::SequenceTooLong { field: "ranges", len: u32::MAX, remaining: 0 })
/// );
/// assert_eq!(ranges.capacity(), 0, "nothing was reserved for the lie");
/// ```
#[derive(Clone, PartialEq, Eq)]
pub struct CdrReader<'a> {
    bytes: &'a [u8],
    /// Offset of the next byte, header included.
    position: usize,
    little_endian: bool,
}

impl fmt::Debug for CdrReader<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CdrReader")
            .field("len", &self.bytes.len())
            .field("position", &self.position)
            .field("little_endian", &self.little_endian)
            .finish()
    }
}

macro_rules! read_primitive {
    ($($name:ident: $ty:ty),* $(,)?) => {
        $(
            #[doc = concat!("Reads a `", stringify!($ty), "`, aligned to its size.")]
            pub fn $name(&mut self, field: &'static str) -> Result<$ty, CdrError> {
                const SIZE: usize = core::mem::size_of::<$ty>();
                let bytes: [u8; SIZE] = self.take_aligned(SIZE, SIZE, field)?.try_into().map_err(
                    // take_aligned returned exactly SIZE bytes; kept as an error, not a panic.
                    |_| CdrError::Truncated { field, offset: self.position },
                )?;
                Ok(if self.little_endian { <$ty>::from_le_bytes(bytes) } else { <$ty>::from_be_bytes(bytes) })
            }
        )*
    };
}

impl<'a> CdrReader<'a> {
    /// A reader after the encapsulation header, which must be CDR_LE or CDR_BE (the option
    /// bytes are ignored).
    pub fn new(bytes: &'a [u8]) -> Result<Self, CdrError> {
        let Some(header) = bytes.get(..HEADER_BYTES) else {
            let mut identifier = [0xff; 2];
            for (slot, &byte) in identifier.iter_mut().zip(bytes) {
                *slot = byte;
            }
            return Err(CdrError::BadEncapsulation(identifier));
        };
        let identifier = [header[0], header[1]];
        let little_endian = match identifier {
            CDR_LE => true,
            CDR_BE => false,
            other => return Err(CdrError::BadEncapsulation(other)),
        };
        Ok(Self {
            bytes,
            position: HEADER_BYTES,
            little_endian,
        })
    }

    /// Offset of the next byte to read, header included.
    pub fn offset(&self) -> usize {
        self.position
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.position
    }

    /// True for a CDR_LE payload.
    pub fn is_little_endian(&self) -> bool {
        self.little_endian
    }

    /// Checks that the message ended where the payload does, up to [`MAX_TRAILING_PADDING`]
    /// bytes of padding.
    pub fn finish(&self) -> Result<(), CdrError> {
        let count = self.remaining();
        if count > MAX_TRAILING_PADDING {
            return Err(CdrError::TrailingBytes {
                count,
                offset: self.position,
            });
        }
        Ok(())
    }

    /// Skips the padding to `alignment` and takes `len` bytes.
    fn take_aligned(
        &mut self,
        alignment: usize,
        len: usize,
        field: &'static str,
    ) -> Result<&'a [u8], CdrError> {
        let start = self.position;
        let relative = start - HEADER_BYTES;
        let padding = (alignment - relative % alignment) % alignment;
        let end = start
            .checked_add(padding)
            .and_then(|begin| begin.checked_add(len))
            .filter(|&end| end <= self.bytes.len())
            .ok_or(CdrError::Truncated { field, offset: start })?;
        self.position = end;
        Ok(&self.bytes[start + padding..end])
    }

    read_primitive!(u16: u16, i16: i16, u32: u32, i32: i32, u64: u64, i64: i64, f32: f32, f64: f64);

    /// Reads a `u8`.
    pub fn u8(&mut self, field: &'static str) -> Result<u8, CdrError> {
        Ok(self.take_aligned(1, 1, field)?[0])
    }

    /// Reads an `i8`.
    pub fn i8(&mut self, field: &'static str) -> Result<i8, CdrError> {
        Ok(self.u8(field)? as i8)
    }

    /// Reads a `bool`: any non-zero byte is true, as rosbags and Fast-CDR read it.
    pub fn bool(&mut self, field: &'static str) -> Result<bool, CdrError> {
        Ok(self.u8(field)? != 0)
    }

    /// Reads a string, borrowed from the payload: no allocation.
    pub fn string(&mut self, field: &'static str) -> Result<&'a str, CdrError> {
        // The length's own padding, so the error names where the string starts.
        let at = self.position;
        let length = self.u32(field)? as usize;
        let start = self.position;
        let bytes = start
            .checked_add(length)
            .and_then(|end| self.bytes.get(start..end))
            .ok_or(CdrError::Truncated { field, offset: at })?;
        let Some((&0, text)) = bytes.split_last() else {
            return Err(CdrError::BadString { field, offset: at });
        };
        let text = core::str::from_utf8(text).map_err(|_| CdrError::BadString { field, offset: at })?;
        self.position = start + length;
        Ok(text)
    }

    /// Reads a string into `out`, reusing its capacity.
    pub fn string_into(&mut self, field: &'static str, out: &mut String) -> Result<(), CdrError> {
        let text = self.string(field)?;
        out.clear();
        out.push_str(text);
        Ok(())
    }

    /// Reads a sequence count and checks that `count` elements of at least `element_size`
    /// bytes each fit in what is left, so the caller may reserve `count` elements. Use the
    /// smallest encoded size of an element (a string: 5 bytes; a struct: the sum of its
    /// primitives) — an underestimate only weakens the check, an overestimate refuses good
    /// payloads.
    pub fn seq_len(&mut self, field: &'static str, element_size: usize) -> Result<usize, CdrError> {
        let len = self.u32(field)?;
        let remaining = self.remaining();
        let fits = (len as usize)
            .checked_mul(element_size.max(1))
            .is_some_and(|bytes| bytes <= remaining);
        if !fits {
            return Err(CdrError::SequenceTooLong {
                field,
                len,
                remaining,
            });
        }
        Ok(len as usize)
    }

    /// Reads the values of a fixed `float32[N]` array into `out` (no count).
    pub fn f32_array(&mut self, field: &'static str, out: &mut [f32]) -> Result<(), CdrError> {
        let bytes = self.take_aligned(if out.is_empty() { 1 } else { 4 }, out.len() * 4, field)?;
        for (value, chunk) in out.iter_mut().zip(bytes.chunks_exact(4)) {
            let chunk = [chunk[0], chunk[1], chunk[2], chunk[3]];
            *value = if self.little_endian {
                f32::from_le_bytes(chunk)
            } else {
                f32::from_be_bytes(chunk)
            };
        }
        Ok(())
    }

    /// Reads the values of a fixed `float64[N]` array into `out` (no count).
    pub fn f64_array(&mut self, field: &'static str, out: &mut [f64]) -> Result<(), CdrError> {
        let bytes = self.take_aligned(if out.is_empty() { 1 } else { 8 }, out.len() * 8, field)?;
        for (value, chunk) in out.iter_mut().zip(bytes.chunks_exact(8)) {
            let mut array = [0; 8];
            array.copy_from_slice(chunk);
            *value = if self.little_endian {
                f64::from_le_bytes(array)
            } else {
                f64::from_be_bytes(array)
            };
        }
        Ok(())
    }

    /// Reads a `float32[]` sequence into `out`, replacing its contents and reusing its
    /// capacity.
    pub fn f32_seq_into(&mut self, field: &'static str, out: &mut Vec<f32>) -> Result<(), CdrError> {
        let len = self.seq_len(field, 4)?;
        out.clear();
        out.resize(len, 0.0);
        self.f32_array(field, out)
    }

    /// Reads an `int8[]` (or `uint8[]`) sequence, borrowed from the payload as bytes.
    pub fn i8_seq(&mut self, field: &'static str) -> Result<&'a [u8], CdrError> {
        let len = self.seq_len(field, 1)?;
        self.take_aligned(1, len, field)
    }

    /// Reads an `int8[]` sequence into `out`, replacing its contents and reusing its capacity.
    pub fn i8_seq_into(&mut self, field: &'static str, out: &mut Vec<i8>) -> Result<(), CdrError> {
        let bytes = self.i8_seq(field)?;
        out.clear();
        out.extend(bytes.iter().map(|&byte| byte as i8));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writer_starts_with_the_cdr_le_header_and_reset_keeps_only_it() {
        let mut writer = CdrWriter::new();
        assert_eq!(writer.as_bytes(), &[0, 1, 0, 0]);
        writer.u32(7);
        let capacity = writer.buffer.capacity();
        writer.reset();
        assert_eq!(writer.as_bytes(), &[0, 1, 0, 0]);
        assert_eq!(writer.buffer.capacity(), capacity);
    }

    #[test]
    fn a_string_of_length_3_then_an_f64_pads_to_8_from_the_header() {
        let mut writer = CdrWriter::new();
        writer.string("abc");
        writer.f64(2.0);
        let bytes = writer.finish();
        // length 4 (NUL included) at 0..4, "abc\0" at 4..8, the f64 at 8 (no padding needed).
        assert_eq!(&bytes[4..12], &[4, 0, 0, 0, b'a', b'b', b'c', 0]);
        assert_eq!(&bytes[12..20], &2.0f64.to_le_bytes());
        assert_eq!(bytes.len(), 20);

        // "ab" leaves the string at 7 bytes: one byte of padding before the f64's 8.
        let mut writer = CdrWriter::new();
        writer.string("ab");
        writer.f64(2.0);
        let bytes = writer.finish();
        assert_eq!(&bytes[4..12], &[3, 0, 0, 0, b'a', b'b', 0, 0]);
        assert_eq!(&bytes[12..20], &2.0f64.to_le_bytes());
        let mut reader = CdrReader::new(&bytes).unwrap();
        assert_eq!(reader.string("s").unwrap(), "ab");
        assert_eq!(reader.f64("x").unwrap(), 2.0);
        assert_eq!(reader.remaining(), 0);
    }

    #[test]
    fn primitives_align_to_their_own_size() {
        let mut writer = CdrWriter::new();
        writer.u8(1);
        writer.u16(2); // at 2
        writer.u8(3); // at 4
        writer.u32(4); // at 8
        writer.u8(5); // at 12
        writer.u64(6); // at 16
        writer.i8(-7); // at 24
        writer.f32(8.0); // at 28
        let bytes = writer.finish();
        assert_eq!(bytes.len(), HEADER_BYTES + 32);
        assert_eq!(&bytes[4 + 2..4 + 4], &[2, 0]);
        assert_eq!(bytes[4 + 4], 3);
        assert_eq!(&bytes[4 + 16..4 + 24], &6u64.to_le_bytes());
        let mut reader = CdrReader::new(&bytes).unwrap();
        assert_eq!(reader.u8("a").unwrap(), 1);
        assert_eq!(reader.u16("b").unwrap(), 2);
        assert_eq!(reader.u8("c").unwrap(), 3);
        assert_eq!(reader.u32("d").unwrap(), 4);
        assert_eq!(reader.u8("e").unwrap(), 5);
        assert_eq!(reader.u64("f").unwrap(), 6);
        assert_eq!(reader.i8("g").unwrap(), -7);
        assert_eq!(reader.f32("h").unwrap(), 8.0);
        reader.finish().unwrap();
    }

    #[test]
    fn empty_sequences_add_no_element_padding() {
        let mut writer = CdrWriter::new();
        writer.u8(1);
        writer.f32_seq(&[]); // count at 4, nothing after
        writer.u8(2); // at 8
        writer.f64_array(&[]);
        writer.u8(3); // at 9: an empty array aligns nothing
        let bytes = writer.finish();
        assert_eq!(bytes.len(), HEADER_BYTES + 10);
        let mut reader = CdrReader::new(&bytes).unwrap();
        reader.u8("a").unwrap();
        let mut out = vec![1.0];
        reader.f32_seq_into("s", &mut out).unwrap();
        assert!(out.is_empty());
        assert_eq!(reader.u8("b").unwrap(), 2);
        reader.f64_array("e", &mut []).unwrap();
        assert_eq!(reader.u8("c").unwrap(), 3);
    }

    #[test]
    fn big_endian_payloads_are_read() {
        let mut bytes = vec![0, 0, 0, 0];
        bytes.extend_from_slice(&[0, 0, 0, 3, b'a', b'b', 0, 0]);
        bytes.extend_from_slice(&1.25f64.to_be_bytes());
        bytes.extend_from_slice(&[0, 0, 0, 1]);
        bytes.extend_from_slice(&(-2.5f32).to_be_bytes());
        let mut reader = CdrReader::new(&bytes).unwrap();
        assert!(!reader.is_little_endian());
        assert_eq!(reader.string("s").unwrap(), "ab");
        assert_eq!(reader.f64("x").unwrap(), 1.25);
        let mut out = Vec::new();
        reader.f32_seq_into("r", &mut out).unwrap();
        assert_eq!(out, [-2.5]);
    }

    #[test]
    fn other_encapsulations_and_short_headers_are_refused() {
        for (bytes, identifier) in [
            (&[0u8, 2, 0, 0][..], [0, 2]), // PL_CDR_BE
            (&[0, 7, 0, 0][..], [0, 7]),   // XCDR2 (DELIMIT_CDR2_LE)
            (&[1, 1, 0, 0][..], [1, 1]),
            (&[0, 1, 0][..], [0, 1]),
            (&[][..], [0xff, 0xff]),
        ] {
            assert_eq!(
                CdrReader::new(bytes).unwrap_err(),
                CdrError::BadEncapsulation(identifier)
            );
        }
        // Options are ignored.
        assert!(CdrReader::new(&[0, 1, 0, 3]).is_ok());
    }

    #[test]
    fn a_lying_sequence_length_is_refused_before_anything_is_reserved() {
        let mut bytes = vec![0, 1, 0, 0];
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        bytes.extend_from_slice(&[0; 12]);
        let mut reader = CdrReader::new(&bytes).unwrap();
        let mut out = Vec::new();
        assert_eq!(
            reader.f32_seq_into("ranges", &mut out),
            Err(CdrError::SequenceTooLong {
                field: "ranges",
                len: u32::MAX,
                remaining: 12
            })
        );
        assert_eq!(out.capacity(), 0);
        let mut reader = CdrReader::new(&bytes).unwrap();
        assert!(matches!(
            reader.i8_seq("data"),
            Err(CdrError::SequenceTooLong { field: "data", .. })
        ));
        // 3 floats fit in 12 bytes, 4 do not; an element size that overflows is refused too.
        bytes[4..8].copy_from_slice(&3u32.to_le_bytes());
        assert_eq!(CdrReader::new(&bytes).unwrap().seq_len("s", 4), Ok(3));
        bytes[4..8].copy_from_slice(&4u32.to_le_bytes());
        assert!(CdrReader::new(&bytes).unwrap().seq_len("s", 4).is_err());
        assert!(CdrReader::new(&bytes).unwrap().seq_len("s", usize::MAX).is_err());
    }

    #[test]
    fn bad_strings_name_their_field_and_offset() {
        // Length 0: not even the NUL.
        let bytes = [0, 1, 0, 0, 0, 0, 0, 0];
        assert_eq!(
            CdrReader::new(&bytes).unwrap().string("frame_id"),
            Err(CdrError::BadString {
                field: "frame_id",
                offset: 4
            })
        );
        // No NUL at the end.
        let bytes = [0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b'];
        assert!(matches!(
            CdrReader::new(&bytes).unwrap().string("frame_id"),
            Err(CdrError::BadString { offset: 4, .. })
        ));
        // Not UTF-8.
        let bytes = [0, 1, 0, 0, 2, 0, 0, 0, 0xff, 0];
        assert!(matches!(
            CdrReader::new(&bytes).unwrap().string("frame_id"),
            Err(CdrError::BadString { .. })
        ));
        // Longer than the payload, by a lot.
        let bytes = [0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff, b'a', 0];
        assert_eq!(
            CdrReader::new(&bytes).unwrap().string("frame_id"),
            Err(CdrError::Truncated {
                field: "frame_id",
                offset: 4
            })
        );
        // After a u8, the length is padded to 8: the error names where the padding starts.
        let bytes = [0, 1, 0, 0, 9, 0, 0];
        let mut reader = CdrReader::new(&bytes).unwrap();
        reader.u8("a").unwrap();
        assert_eq!(
            reader.string("s"),
            Err(CdrError::Truncated {
                field: "s",
                offset: 5
            })
        );
    }

    #[test]
    fn trailing_padding_is_accepted_and_more_is_not() {
        let bytes = [0, 1, 0, 0, 1, 0, 0, 0];
        let mut reader = CdrReader::new(&bytes).unwrap();
        reader.u8("a").unwrap();
        assert_eq!(reader.finish(), Ok(()));
        let bytes = [0, 1, 0, 0, 1, 0, 0, 0, 0];
        let mut reader = CdrReader::new(&bytes).unwrap();
        reader.u8("a").unwrap();
        assert_eq!(
            reader.finish(),
            Err(CdrError::TrailingBytes { count: 4, offset: 5 })
        );
    }

    #[test]
    fn errors_print_field_and_offset() {
        let text = CdrError::Truncated {
            field: "ranges",
            offset: 40,
        }
        .to_string();
        assert!(text.contains("ranges") && text.contains("40"), "{text}");
        let text = CdrError::BadEncapsulation([0, 7]).to_string();
        assert!(text.contains("[00, 07]"), "{text}");
    }
}
