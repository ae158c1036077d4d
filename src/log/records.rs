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
                    return Some(mcap::parse_record(opcode, data).map(Record::into_owned));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}
