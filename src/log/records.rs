//! The top-level records of an MCAP file, streamed from any reader with the
//! `mcap` crate's sans-I/O linear reader, so a long run's log is never held
//! in memory whole: memory grows with the largest record (a chunk), not the
//! file. Chunks come out whole, for [`super::chunk`] to decode.
//!
//! Index and summary records are framed (their length checked) but not
//! parsed: a front-to-back read has no use for them, and a long run's
//! message indexes are most of its file (16 bytes per message, about 350 MB
//! of a 3.6 M-frame log), which parsing would allocate and throw away.

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use std::borrow::Cow;
use std::io::Read;

/// Records the reader skips unparsed (see the module doc).
const UNPARSED: [u8; 6] = [
    op::MESSAGE_INDEX,
    op::CHUNK_INDEX,
    op::ATTACHMENT_INDEX,
    op::METADATA_INDEX,
    op::STATISTICS,
    op::SUMMARY_OFFSET,
];

/// Iterator over the records of `source`, which holds at most
/// `length_limit` bytes (a record claiming more is an error, not an
/// allocation). Both magics are checked: a cut file yields its records up
/// to the cut, then an error.
pub(crate) struct Records<R> {
    reader: LinearReader,
    source: R,
}

impl<R: Read> Records<R> {
    pub fn new(source: R, length_limit: u64) -> Self {
        let options = LinearReaderOptions::default()
            .with_record_length_limit(usize::try_from(length_limit).unwrap_or(usize::MAX))
            .with_skip_end_magic(false)
            .with_emit_chunks(true);
        Records {
            reader: LinearReader::new_with_options(options),
            source,
        }
    }
}

impl<R: Read> Iterator for Records<R> {
    type Item = Result<Record<'static>, McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let buf = self.reader.insert(need);
                    let got = loop {
                        match self.source.read(buf) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => return Some(Err(e.into())),
                        }
                    };
                    // 0 bytes tells the reader the source has ended.
                    self.reader.notify_read(got);
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    if UNPARSED.contains(&opcode) {
                        return Some(Ok(Record::Unknown {
                            opcode,
                            data: Cow::Borrowed(&[]),
                        }));
                    }
                    return Some(parse_record(opcode, data).map(Record::into_owned));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

/// `mcap::parse_record` with the one framing check it lacks: an attachment
/// whose body ends before its CRC makes mcap 0.26 slice out of bounds
/// (`read.rs`: `&body[header_len..body.len() - 4]`), a panic on a damaged
/// file. Such a body is `UnexpectedEof` here, as a cut record is.
pub(crate) fn parse_record(opcode: u8, body: &[u8]) -> Result<Record<'_>, McapError> {
    if opcode == op::ATTACHMENT && !attachment_holds_its_crc(body) {
        return Err(McapError::UnexpectedEof);
    }
    mcap::parse_record(opcode, body)
}

/// Whether an attachment body is long enough for its header (two u64
/// times, then a name and a media type, each a u32 length and its bytes),
/// its u64 data length and its u32 CRC: what mcap slices without checking.
fn attachment_holds_its_crc(body: &[u8]) -> bool {
    const TIMES_BYTES: usize = 16;
    const STRINGS: usize = 2;
    const DATA_LEN_AND_CRC_BYTES: usize = 8 + 4;
    let mut at = TIMES_BYTES;
    for _ in 0..STRINGS {
        let Some(&len) = body.get(at..).and_then(|rest| rest.first_chunk::<4>()) else {
            return false;
        };
        let Some(next) = usize::try_from(u32::from_le_bytes(len))
            .ok()
            .and_then(|len| at.checked_add(4 + len))
        else {
            return false;
        };
        at = next;
    }
    at.checked_add(DATA_LEN_AND_CRC_BYTES)
        .is_some_and(|end| end <= body.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An attachment body with empty name and media type and no data:
    /// 16 bytes of times, two zero lengths, a zero data length, and the CRC
    /// when `with_crc`.
    fn attachment(with_crc: bool) -> Vec<u8> {
        let mut body = vec![0u8; 16 + 4 + 4 + 8];
        if with_crc {
            body.extend_from_slice(&[0; 4]);
        }
        body
    }

    #[test]
    fn an_attachment_cut_before_its_crc_is_an_error_not_a_panic() {
        assert!(matches!(
            parse_record(op::ATTACHMENT, &attachment(false)),
            Err(McapError::UnexpectedEof)
        ));
        for cut in 0..attachment(false).len() {
            assert!(parse_record(op::ATTACHMENT, &attachment(true)[..cut]).is_err());
        }
        // A name length pointing past the end.
        let mut long_name = attachment(true);
        long_name[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(parse_record(op::ATTACHMENT, &long_name).is_err());
        // The whole record still parses.
        assert!(matches!(
            parse_record(op::ATTACHMENT, &attachment(true)),
            Ok(Record::Attachment { .. })
        ));
    }
}
