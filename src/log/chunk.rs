//! Decoding one MCAP chunk without trusting it.
//!
//! The `mcap` crate's chunk reader sizes its buffers from length fields
//! inside the decompressed stream before the chunk's CRC is checked, so a
//! damaged chunk can ask for exabytes. Here a chunk is decompressed as a
//! stream cut at its declared size (bounded by [`MAX_CHUNK_BYTES`]), its CRC
//! is checked, and only then are its records parsed — framed here, each
//! record's length checked against the bytes left, messages (nearly every
//! record) read in place and the rest by the `mcap` crate's record parser.

use mcap::records::{op, ChunkHeader, Record};
use std::io::Read;

/// The largest uncompressed chunk accepted; our writer's chunks are
/// [`super::writer::CHUNK_SIZE`] (or smaller) plus one message, other
/// tools' a few MiB.
pub(crate) const MAX_CHUNK_BYTES: u64 = 256 * 1024 * 1024;

/// A record's opcode (1 byte) and length (8).
const RECORD_HEADER_BYTES: usize = 9;

/// A message record's fields before its data: channel id (2 bytes),
/// sequence (4), log time (8) and publish time (8).
const MESSAGE_HEADER_BYTES: usize = 22;

/// A chunk's decompressed bytes. Its records are found once
/// ([`PlainChunk::index`]) and read in place ([`PlainChunk::records`]): a
/// message's data is not copied.
pub(crate) struct PlainChunk(Vec<u8>);

/// One record of a chunk.
pub(crate) enum ChunkRecord<'a> {
    /// A message: its channel and its data, borrowed from the chunk.
    Message { channel_id: u16, data: &'a [u8] },
    /// Any other record (a chunk also holds schemas and channels).
    Other(Box<Record<'a>>),
}

impl PlainChunk {
    /// A chunk of these decompressed bytes, for tests of what reads one.
    #[cfg(test)]
    pub fn from_bytes(bytes: Vec<u8>) -> Self {
        PlainChunk(bytes)
    }

    /// The decompressed bytes: every message's data is a part of them.
    pub fn bytes(&self) -> &[u8] {
        &self.0
    }

    /// The buffer, to decompress another chunk into ([`ChunkDecoder::decode`]).
    pub fn into_buffer(self) -> Vec<u8> {
        self.0
    }

    /// Every record of the chunk found, or a description of the damage;
    /// all or nothing, so a chunk is used whole or not at all. Run by the
    /// thread that decompressed the chunk, whose cache still holds it: on
    /// the decoding thread this walk from record header to record header
    /// was its first touch of the chunk's bytes, written on another core,
    /// and a seventh of a replay's CPU time (`perf record`).
    pub fn index(&self) -> Result<ChunkIndex, String> {
        let mut entries = Vec::new();
        let mut rest = &self.0[..];
        while !rest.is_empty() {
            let Some((header, after)) = rest.split_first_chunk::<RECORD_HEADER_BYTES>() else {
                return Err(format!(
                    "its last record is cut short: {} bytes, less than a record header",
                    rest.len()
                ));
            };
            let [opcode, length @ ..] = *header;
            let length = u64::from_le_bytes(length);
            let Some(body) = usize::try_from(length).ok().and_then(|n| after.get(..n)) else {
                return Err(format!(
                    "a record (opcode {opcode:#04x}) claims {length} bytes, but {} are left",
                    after.len()
                ));
            };
            rest = &after[body.len()..];
            if opcode == op::MESSAGE {
                // Within MAX_CHUNK_BYTES, so within u32.
                let end = (self.0.len() - rest.len()) as u32;
                entries.push(message(body, end)?);
                continue;
            }
            let record = super::records::parse_record(opcode, body).map_err(|e| e.to_string())?;
            // Checked, but kept only if the decoder uses it: a chunk of
            // 256 MiB of empty records (nine bytes each) would otherwise
            // hold 30 million of them at once.
            if super::reader::decoder_reads(&record) {
                entries.push(Entry::Other(Box::new(record.into_owned())));
            }
        }
        Ok(ChunkIndex(entries))
    }

    /// The records `index` found in this chunk, in order.
    pub fn records(&self, index: ChunkIndex) -> impl ExactSizeIterator<Item = ChunkRecord<'_>> {
        index.0.into_iter().map(|entry| match entry {
            Entry::Message {
                channel_id,
                start,
                end,
            } => ChunkRecord::Message {
                channel_id,
                data: &self.0[start as usize..end as usize],
            },
            Entry::Other(record) => ChunkRecord::Other(record),
        })
    }
}

/// Where a chunk's records are in its bytes ([`PlainChunk::index`]).
pub(crate) struct ChunkIndex(Vec<Entry>);

// The reader's memory figure counts 16 bytes per record of a chunk.
const _: () = assert!(std::mem::size_of::<Entry>() <= 16);

/// One record of a chunk, as [`ChunkIndex`] keeps it.
enum Entry {
    /// A message: its channel and where its data is in the chunk.
    Message {
        channel_id: u16,
        start: u32,
        end: u32,
    },
    /// Any other record, owned: they are few (a chunk also holds schemas
    /// and channels), and boxed, since a `Record` is several times an
    /// entry's size.
    Other(Box<Record<'static>>),
}

/// A message record's body, which ends at `end` in its chunk: its channel
/// and where its data is.
fn message(body: &[u8], end: u32) -> Result<Entry, String> {
    match body.split_first_chunk::<MESSAGE_HEADER_BYTES>() {
        Some((header, data)) => Ok(Entry::Message {
            channel_id: u16::from_le_bytes([header[0], header[1]]),
            start: end - data.len() as u32,
            end,
        }),
        None => Err(format!(
            "a message record has {} bytes, less than its {MESSAGE_HEADER_BYTES}-byte header",
            body.len()
        )),
    }
}

/// Decodes chunks one after another, reusing one zstd context.
#[derive(Default)]
pub(crate) struct ChunkDecoder {
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkDecoder {
    /// The chunk decompressed into `buffer` (its old bytes overwritten) and
    /// its CRC checked, or a description of the damage. A buffer reused
    /// keeps its pages: freed on the decoding thread, a buffer went back to
    /// the reading thread's heap, which gave pages back to the kernel for
    /// the next chunk to fault in again (124,538 page faults in a replay of
    /// the 3.6 M-frame log, 3,578 with the buffers reused, `perf stat`).
    /// The outcome does not depend on the buffer given.
    pub fn decode(
        &mut self,
        header: &ChunkHeader,
        data: &[u8],
        buffer: Vec<u8>,
    ) -> Result<PlainChunk, String> {
        if header.uncompressed_size > MAX_CHUNK_BYTES {
            return Err(format!(
                "it declares {} bytes uncompressed, more than the {MAX_CHUNK_BYTES} this reader accepts",
                header.uncompressed_size
            ));
        }
        let plain = self.decompress(header, data, buffer)?;
        if header.uncompressed_crc != 0 {
            let crc = crc32fast::hash(&plain);
            if crc != header.uncompressed_crc {
                return Err(format!(
                    "its CRC is {crc:#010x}, but its header says {:#010x}",
                    header.uncompressed_crc
                ));
            }
        }
        Ok(PlainChunk(plain))
    }

    fn decompress(
        &mut self,
        header: &ChunkHeader,
        data: &[u8],
        mut out: Vec<u8>,
    ) -> Result<Vec<u8>, String> {
        // At most MAX_CHUNK_BYTES, checked above.
        let size = header.uncompressed_size as usize;
        // One byte more than declared tells a too-long output from an
        // exact one, and bounds the output by what the header declares.
        let room = size + 1;
        match header.compression.as_str() {
            "zstd" => {
                let zstd = match &mut self.zstd {
                    Some(z) => z,
                    None => self
                        .zstd
                        .insert(zstd::bulk::Decompressor::new().map_err(|e| e.to_string())?),
                };
                // Into the buffer's first `room` bytes as a slice, so that
                // zstd has the room a fresh buffer gives it and a longer
                // output fails here whatever the buffer (it writes over a
                // Vec's whole capacity). The old bytes are overwritten; only
                // bytes the buffer never held are zeroed, and its capacity
                // stays the largest `room` it met.
                if out.len() < room {
                    out.reserve_exact(room - out.len());
                    out.resize(room, 0);
                }
                let n = zstd
                    .decompress_to_buffer(data, &mut out[..room])
                    .map_err(|e| format!("it does not decompress to at most {size} bytes: {e}"))?;
                out.truncate(n);
            }
            other => {
                let decoder: Box<dyn Read + '_> = match other {
                    "" => Box::new(data),
                    "lz4" => Box::new(lz4::Decoder::new(data).map_err(|e| e.to_string())?),
                    other => return Err(format!("its compression {other:?} is not zstd or lz4")),
                };
                out.clear();
                out.reserve_exact(room);
                decoder
                    .take(room as u64)
                    .read_to_end(&mut out)
                    .map_err(|e| format!("it does not decompress: {e}"))?;
            }
        }
        // Longer is `room` bytes: "or more".
        if out.len() != size {
            return Err(format!(
                "it decompresses to {}{} bytes, but declares {size}",
                out.len(),
                if out.len() > size { " or more" } else { "" }
            ));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn header(compression: &str, uncompressed_size: u64, crc: u32) -> ChunkHeader {
        ChunkHeader {
            message_start_time: 0,
            message_end_time: 0,
            uncompressed_size,
            uncompressed_crc: crc,
            compression: compression.into(),
            compressed_size: 0,
        }
    }

    /// `plain` compressed as `compression` names it.
    fn compressed(compression: &str, plain: &[u8]) -> Vec<u8> {
        match compression {
            "zstd" => zstd::bulk::compress(plain, 3).unwrap(),
            "lz4" => {
                let mut e = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
                e.write_all(plain).unwrap();
                let (out, done) = e.finish();
                done.unwrap();
                out
            }
            _ => plain.to_vec(),
        }
    }

    /// Records the decoder ignores are checked but not kept: a chunk of
    /// empty records (opcode 0, no body) lists none of them, while a
    /// message and a channel among them are kept, in order.
    #[test]
    fn ignored_records_are_not_kept() {
        let mut bytes = vec![0u8; 9 * 100_000];
        let mut message = vec![op::MESSAGE];
        message.extend(22u64.to_le_bytes());
        message.extend([7u8, 0]);
        message.extend([0u8; 20]);
        bytes.extend(&message);
        let chunk = PlainChunk::from_bytes(bytes);
        let records: Vec<_> = chunk.records(chunk.index().unwrap()).collect();
        assert_eq!(records.len(), 1);
        assert!(matches!(
            records[0],
            ChunkRecord::Message {
                channel_id: 7,
                data: []
            }
        ));
        // A record cut short among them is still an error.
        let mut cut = vec![0u8; 9 * 10];
        cut.extend([0u8; 5]);
        assert!(PlainChunk::from_bytes(cut).index().is_err());
    }

    /// Whatever buffer a chunk is decompressed into (fresh, reused from a
    /// longer chunk and still holding its bytes, reused from a shorter
    /// one), the outcome is the same: the chunk's bytes alone, or the same
    /// error for data longer or shorter than the header declares.
    #[test]
    fn the_buffer_given_does_not_change_the_outcome() {
        let plain: Vec<u8> = (0..1000u32).map(|i| (i * 7 % 251) as u8).collect();
        let crc = crc32fast::hash(&plain);
        for compression in ["zstd", "lz4", ""] {
            let data = compressed(compression, &plain);
            let mut chunks = ChunkDecoder::default();
            let mut decode = |declared, crc, buffer| {
                chunks
                    .decode(&header(compression, declared, crc), &data, buffer)
                    .map(PlainChunk::into_buffer)
            };
            let fresh = [1000, 500, 1500].map(|declared| decode(declared, 0, Vec::new()));
            assert_eq!(fresh[0].as_deref(), Ok(&plain[..]), "{compression:?}");
            assert!(
                fresh[1].as_ref().is_err_and(|e| e.contains("500")),
                "{compression:?}: {fresh:?}"
            );
            assert!(
                fresh[2].as_ref().is_err_and(|e| e.contains("1500")),
                "{compression:?}: {fresh:?}"
            );
            for old in [vec![0xAB; 5000], vec![0xCD; 10]] {
                for (declared, want) in [1000, 500, 1500].into_iter().zip(&fresh) {
                    let got = decode(declared, 0, old.clone());
                    assert_eq!(
                        got.as_ref().map(|b| &b[..]),
                        want.as_ref().map(|b| &b[..]),
                        "{compression:?}, {declared} declared, a buffer of {}",
                        old.len()
                    );
                }
            }
            // The CRC is of the chunk's bytes alone.
            assert!(decode(1000, crc, vec![0xAB; 5000]).is_ok());
        }
    }
}
