//! Decoding one MCAP chunk without trusting it.
//!
//! The `mcap` crate's chunk reader sizes its buffers from length fields
//! inside the decompressed stream before the chunk's CRC is checked, so a
//! damaged chunk can ask for exabytes. Here a chunk is decompressed as a
//! stream cut at its declared size (bounded by [`MAX_CHUNK_BYTES`]), its CRC
//! is checked, and only then are its records parsed — by a record reader whose
//! length limit is the buffer itself.

use mcap::records::{ChunkHeader, Record};
use std::io::Read;

/// The largest uncompressed chunk accepted; our writer's chunks are
/// [`super::writer::CHUNK_SIZE`] (or smaller) plus one message, other
/// tools' a few MiB.
pub(crate) const MAX_CHUNK_BYTES: u64 = 256 * 1024 * 1024;

/// A chunk's records are parsed out of its decompressed bytes, borrowing
/// them: a message's data is not copied.
pub(crate) struct PlainChunk(Vec<u8>);

impl PlainChunk {
    /// Every record of the chunk, or a description of the damage; all or
    /// nothing, so a chunk is used whole or not at all.
    pub fn records(&self) -> Result<Vec<Record<'_>>, String> {
        mcap::read::LinearReader::sans_magic(&self.0)
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())
    }
}

/// The chunk decompressed and its CRC checked, or a description of the
/// damage.
pub(crate) fn decode_chunk(header: &ChunkHeader, data: &[u8]) -> Result<PlainChunk, String> {
    if header.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(format!(
            "it declares {} bytes uncompressed, more than the {MAX_CHUNK_BYTES} this reader accepts",
            header.uncompressed_size
        ));
    }
    let plain = decompress(header, data)?;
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

fn decompress(header: &ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    let size = header.uncompressed_size;
    let decoder: Box<dyn Read + '_> = match header.compression.as_str() {
        "" => Box::new(data),
        "zstd" => {
            Box::new(zstd::stream::read::Decoder::with_buffer(data).map_err(|e| e.to_string())?)
        }
        "lz4" => Box::new(lz4::Decoder::new(data).map_err(|e| e.to_string())?),
        other => return Err(format!("its compression {other:?} is not zstd or lz4")),
    };
    // One byte more than declared tells a too-long stream from an exact
    // one, and bounds the buffer by what the header declares.
    let mut out = Vec::new();
    decoder
        .take(size + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("it does not decompress: {e}"))?;
    if out.len() as u64 != size {
        return Err(format!(
            "it decompresses to {}{} bytes, but declares {size}",
            out.len(),
            if out.len() as u64 > size {
                " or more"
            } else {
                ""
            }
        ));
    }
    Ok(out)
}
