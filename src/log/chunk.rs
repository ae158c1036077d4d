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

/// A chunk's records are parsed out of its decompressed bytes, borrowing
/// them: a message's data is not copied.
pub(crate) struct PlainChunk(Vec<u8>);

/// One record of a chunk.
pub(crate) enum ChunkRecord<'a> {
    /// A message: its channel and its data, borrowed from the chunk.
    Message { channel_id: u16, data: &'a [u8] },
    /// Any other record (a chunk also holds schemas and channels); boxed,
    /// since a `Record` is several times a message's size and a chunk is
    /// nearly all messages, each pushed to the chunk's list.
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

    /// Every record of the chunk, or a description of the damage; all or
    /// nothing, so a chunk is used whole or not at all.
    pub fn records(&self) -> Result<Vec<ChunkRecord<'_>>, String> {
        let mut records = Vec::new();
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
            records.push(if opcode == op::MESSAGE {
                message(body)?
            } else {
                ChunkRecord::Other(Box::new(
                    super::records::parse_record(opcode, body).map_err(|e| e.to_string())?,
                ))
            });
        }
        Ok(records)
    }
}

/// A message record's body read in place.
fn message(body: &[u8]) -> Result<ChunkRecord<'_>, String> {
    match body.split_first_chunk::<MESSAGE_HEADER_BYTES>() {
        Some((header, data)) => Ok(ChunkRecord::Message {
            channel_id: u16::from_le_bytes([header[0], header[1]]),
            data,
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
    /// The chunk decompressed into `buffer` (emptied first: a buffer
    /// reused keeps its pages, where a new one costs a page fault per 4 KiB,
    /// 124,000 of them in a replay of the 3.6 M-frame log) and its CRC
    /// checked, or a description of the damage.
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
        // exact one. A buffer reused may hold more (what an earlier chunk
        // declared, so at most MAX_CHUNK_BYTES + 1 too): a longer output
        // is still an error below.
        out.clear();
        out.reserve(size + 1);
        match header.compression.as_str() {
            "zstd" => {
                let zstd = match &mut self.zstd {
                    Some(z) => z,
                    None => self
                        .zstd
                        .insert(zstd::bulk::Decompressor::new().map_err(|e| e.to_string())?),
                };
                // Into the buffer's spare capacity, which it cannot exceed:
                // a longer output is an error here.
                zstd.decompress_to_buffer(data, &mut out)
                    .map_err(|e| format!("it does not decompress to at most {size} bytes: {e}"))?;
            }
            other => {
                let decoder: Box<dyn Read + '_> = match other {
                    "" => Box::new(data),
                    "lz4" => Box::new(lz4::Decoder::new(data).map_err(|e| e.to_string())?),
                    other => return Err(format!("its compression {other:?} is not zstd or lz4")),
                };
                decoder
                    .take(size as u64 + 1)
                    .read_to_end(&mut out)
                    .map_err(|e| format!("it does not decompress: {e}"))?;
            }
        }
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

    fn header(uncompressed_size: u64, crc: u32) -> ChunkHeader {
        ChunkHeader {
            message_start_time: 0,
            message_end_time: 0,
            uncompressed_size,
            uncompressed_crc: crc,
            compression: "zstd".into(),
            compressed_size: 0,
        }
    }

    /// A buffer reused from a longer chunk, still holding its bytes, gives
    /// the chunk's bytes alone; and a chunk whose data decompress to more
    /// than its header declares is refused however much room the buffer
    /// has (the room a fresh buffer lacked).
    #[test]
    fn a_reused_buffer_decodes_as_a_fresh_one() {
        let plain: Vec<u8> = (0..1000u32).map(|i| (i * 7 % 251) as u8).collect();
        let data = zstd::bulk::compress(&plain, 3).unwrap();
        let mut chunks = ChunkDecoder::default();
        let used = vec![0xAB; 5000];
        let crc = crc32fast::hash(&plain);
        let decoded = chunks.decode(&header(1000, crc), &data, used).unwrap();
        assert_eq!(decoded.bytes(), &plain[..]);
        let roomy = decoded.into_buffer();
        assert!(roomy.capacity() >= 5000);
        let too_long = chunks.decode(&header(500, 0), &data, roomy);
        assert!(too_long.is_err_and(|e| e.contains("declares 500")));
        let fresh = chunks.decode(&header(500, 0), &data, Vec::new());
        assert!(fresh.is_err());
    }
}
