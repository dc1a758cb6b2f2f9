//! The recording's output: a complete MCAP file after every closed chunk, so a recorder killed
//! with SIGKILL leaves a file that any MCAP reader reads.
//!
//! The MCAP writer ends a file (data end record, summary, footer, end magic) only when it
//! finishes. A file cut off before that has no footer, and an indexed reader, which starts at
//! the footer (Python's `mcap` `SeekingReader`, the `mcap` CLI), refuses it. [`SealedOutput`]
//! sits between the MCAP writer and the file. It keeps what the writer wrote since the last
//! flush in memory (the recording writer flushes when it closes a chunk, so that is one chunk
//! and its message indexes), and on each flush writes it out followed by a **seal**: a data
//! end record with the CRC of the data section so far, a footer with summary start 0 ("this
//! file has no summary") and the end magic. The next flush writes over the seal. Between
//! flushes the file on disk is therefore a valid MCAP of every closed chunk; a reader that
//! finds no summary reads it front to back. Once the MCAP writer writes its own data end
//! record (`finish`), sealing stops and its summary and footer replace the last seal, so a
//! finished file is byte for byte what the MCAP writer wrote.
//!
//! Each flush is one write at the seal's offset, the chunk and the new seal together. A kill
//! that lands inside that write (the kernel copies the bytes page by page and stops at a
//! fatal signal) can leave the new chunk cut short where the old seal was; every chunk before
//! it is intact, and `astron recover` or [`super::ReadMode::Salvage`] reads them. The seal
//! survives the process, not the machine: nothing here calls `fsync`, so a power cut loses
//! what the kernel had not yet written back.

use std::io::{self, Seek, SeekFrom, Write};

/// MCAP's magic.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Data end record opcode.
const DATA_END: u8 = 0x0F;
/// Footer record opcode.
const FOOTER: u8 = 0x02;
/// Opcode and record length.
const RECORD_HEADER_BYTES: usize = 9;
/// Data end record (CRC) + footer (summary start, summary offset start, summary CRC) + magic.
pub(super) const SEAL_BYTES: usize = RECORD_HEADER_BYTES + 4 + RECORD_HEADER_BYTES + 20 + 8;

/// Where the output is in MCAP's top-level record framing, to find the data end record.
#[derive(Debug, Clone, Copy)]
struct Framing {
    /// Bytes of the leading magic still to come.
    magic_left: usize,
    /// The record header being read.
    head: [u8; RECORD_HEADER_BYTES],
    /// How much of it has arrived.
    head_len: usize,
    /// Bytes of the current record's body still to come.
    body_left: u64,
}

/// A `Write + Seek` for the MCAP writer that keeps the file a complete MCAP after every flush
/// (module docs). Only appends: the one seek it accepts is "where am I".
#[derive(Debug)]
pub(super) struct SealedOutput<W: Write + Seek> {
    inner: W,
    /// Bytes of the output that are final: everything before the seal.
    written: u64,
    /// What the MCAP writer wrote since the last flush.
    pending: Vec<u8>,
    /// CRC of the data section so far (from the magic to the last complete record).
    data_crc: crc32fast::Hasher,
    framing: Framing,
    /// Whether the MCAP writer has written its data end record: from there on, pass through.
    data_ended: bool,
    /// Where the seal on disk starts, if the output ends with one.
    seal_at: Option<u64>,
}

impl<W: Write + Seek> SealedOutput<W> {
    /// An output on `inner`, which should be empty and positioned at its start.
    pub(super) fn new(inner: W) -> Self {
        Self {
            inner,
            written: 0,
            pending: Vec::with_capacity(64 << 10),
            data_crc: crc32fast::Hasher::new(),
            framing: Framing {
                magic_left: MAGIC.len(),
                head: [0; RECORD_HEADER_BYTES],
                head_len: 0,
                body_left: 0,
            },
            data_ended: false,
            seal_at: None,
        }
    }

    /// Writes what is pending and hands the output back.
    pub(super) fn into_inner(mut self) -> io::Result<W> {
        self.flush()?;
        // The MCAP writer's own ending (data end, footer, magic and more) is never shorter than
        // a seal, so it covers the last one; the check makes sure no seal bytes remain behind.
        if self.data_ended
            && self
                .seal_at
                .is_some_and(|seal_at| self.written < seal_at + SEAL_BYTES as u64)
        {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "the recording ends before the end of its last seal",
            ));
        }
        Ok(self.inner)
    }

    /// Follows the framing of `bytes` (the next bytes of the output) and adds those of the data
    /// section to its CRC.
    fn track(&mut self, mut bytes: &[u8]) {
        let framing = &mut self.framing;
        while !bytes.is_empty() && !self.data_ended {
            let taken = if framing.magic_left > 0 {
                let taken = framing.magic_left.min(bytes.len());
                framing.magic_left -= taken;
                taken
            } else if framing.body_left > 0 {
                let taken =
                    usize::try_from(framing.body_left).map_or(bytes.len(), |left| left.min(bytes.len()));
                framing.body_left -= taken as u64;
                taken
            } else if framing.head_len == 0 && bytes[0] == DATA_END {
                // The data section ends before this record; the MCAP writer is finishing.
                self.data_ended = true;
                break;
            } else {
                let taken = (RECORD_HEADER_BYTES - framing.head_len).min(bytes.len());
                framing.head[framing.head_len..framing.head_len + taken].copy_from_slice(&bytes[..taken]);
                framing.head_len += taken;
                if framing.head_len == RECORD_HEADER_BYTES {
                    let mut length = [0u8; 8];
                    length.copy_from_slice(&framing.head[1..]);
                    framing.body_left = u64::from_le_bytes(length);
                    framing.head_len = 0;
                }
                taken
            };
            self.data_crc.update(&bytes[..taken]);
            bytes = &bytes[taken..];
        }
    }

    /// The seal after the data written so far. Only valid between records, which is where the
    /// MCAP writer is when it flushes.
    fn seal(&self) -> [u8; SEAL_BYTES] {
        let mut seal = [0u8; SEAL_BYTES];
        seal[0] = DATA_END;
        seal[1..9].copy_from_slice(&4u64.to_le_bytes());
        seal[9..13].copy_from_slice(&self.data_crc.clone().finalize().to_le_bytes());
        seal[13] = FOOTER;
        seal[14..22].copy_from_slice(&20u64.to_le_bytes());
        // Summary start, summary offset start and summary CRC are all 0: no summary.
        seal[SEAL_BYTES - MAGIC.len()..].copy_from_slice(MAGIC);
        seal
    }

    fn between_records(&self) -> bool {
        self.framing.magic_left == 0 && self.framing.head_len == 0 && self.framing.body_left == 0
    }
}

impl<W: Write + Seek> Write for SealedOutput<W> {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.track(bytes);
        self.pending.extend_from_slice(bytes);
        Ok(bytes.len())
    }

    /// Writes what is pending at the end of the final bytes, and a seal after it unless the
    /// data section has ended; then flushes the inner output.
    fn flush(&mut self) -> io::Result<()> {
        let sealed = !self.data_ended && self.between_records();
        if self.pending.is_empty() && (!sealed || self.seal_at == Some(self.written)) {
            return self.inner.flush();
        }
        let final_len = self.pending.len();
        if sealed {
            let seal = self.seal();
            self.pending.extend_from_slice(&seal);
        }
        // One write for the chunk and its seal (module docs).
        let result = self
            .inner
            .seek(SeekFrom::Start(self.written))
            .and_then(|_| self.inner.write_all(&self.pending))
            .and_then(|()| self.inner.flush());
        self.pending.truncate(final_len);
        result?;
        self.written += final_len as u64;
        self.pending.clear();
        if sealed {
            self.seal_at = Some(self.written);
        } else if self
            .seal_at
            .is_some_and(|seal_at| self.written >= seal_at + SEAL_BYTES as u64)
        {
            self.seal_at = None;
        }
        Ok(())
    }
}

impl<W: Write + Seek> Seek for SealedOutput<W> {
    fn seek(&mut self, position: SeekFrom) -> io::Result<u64> {
        match position {
            SeekFrom::Current(0) => self.stream_position(),
            _ => Err(io::Error::new(
                io::ErrorKind::Unsupported,
                "a recording's output is only appended to",
            )),
        }
    }

    fn stream_position(&mut self) -> io::Result<u64> {
        Ok(self.written + self.pending.len() as u64)
    }
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use super::*;

    fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut bytes = vec![opcode];
        bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
        bytes.extend_from_slice(body);
        bytes
    }

    #[test]
    fn every_flush_ends_the_file_with_a_seal_over_the_previous_one() {
        let mut output = SealedOutput::new(Cursor::new(Vec::new()));
        let header = record(0x01, &[0; 8]);
        output.write_all(MAGIC).unwrap();
        output.write_all(&header).unwrap();
        output.flush().unwrap();
        let data = [MAGIC.as_slice(), &header].concat();
        let bytes = output.inner.get_ref().clone();
        assert_eq!(bytes.len(), data.len() + SEAL_BYTES);
        assert_eq!(&bytes[..data.len()], data.as_slice());
        // The data end record carries the CRC of everything before it.
        let crc = u32::from_le_bytes(bytes[data.len() + 9..data.len() + 13].try_into().unwrap());
        assert_eq!(crc, crc32fast::hash(&data));
        assert!(bytes.ends_with(MAGIC));

        // A record written in two pieces, then flushed: the seal moves behind it.
        let chunk = record(0x06, &[7; 40]);
        output.write_all(&chunk[..5]).unwrap();
        output.write_all(&chunk[5..]).unwrap();
        assert_eq!(
            output.stream_position().unwrap(),
            (data.len() + chunk.len()) as u64
        );
        output.flush().unwrap();
        let data = [data.as_slice(), &chunk].concat();
        let bytes = output.inner.get_ref().clone();
        assert_eq!(bytes.len(), data.len() + SEAL_BYTES);
        assert_eq!(&bytes[..data.len()], data.as_slice());
        let crc = u32::from_le_bytes(bytes[data.len() + 9..data.len() + 13].try_into().unwrap());
        assert_eq!(crc, crc32fast::hash(&data));
    }

    #[test]
    fn after_the_data_end_record_bytes_pass_through_without_a_seal() {
        let mut output = SealedOutput::new(Cursor::new(Vec::new()));
        output.write_all(MAGIC).unwrap();
        output.flush().unwrap();
        let ending = [
            record(DATA_END, &[0; 4]),
            record(FOOTER, &[0; 20]),
            MAGIC.to_vec(),
        ]
        .concat();
        output.write_all(&ending).unwrap();
        output.flush().unwrap();
        let bytes = output.into_inner().unwrap().into_inner();
        assert_eq!(bytes, [MAGIC.as_slice(), &ending].concat());
    }

    #[test]
    fn seeking_anywhere_but_here_is_refused() {
        let mut output = SealedOutput::new(Cursor::new(Vec::new()));
        output.write_all(b"abc").unwrap();
        assert_eq!(output.stream_position().unwrap(), 3);
        assert!(output.seek(SeekFrom::Start(0)).is_err());
    }
}
