//! Reading the files a user names: every input file is a regular file no
//! larger than a cap, so that a device (`/dev/zero`), a FIFO, a directory
//! or a runaway file is refused at once instead of being read without end.
//!
//! # Size caps
//!
//! | what | cap | why |
//! |---|---|---|
//! | text inputs: scenarios, models, gains, schedules ([`TEXT_CAP_BYTES`]) | 16 MiB | the largest shipped input is 5.1 kB (`jsbsim-10mph-full.json`); a 300-state model written compactly is 0.47 MB, far over the model size cap and still read in milliseconds |
//!
//! Run logs (MCAP) have no size cap, as a long run's log is legitimately
//! large; they are streamed, and only checked to be regular files
//! ([`check_regular_file`]).

use std::io::Read;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The size cap of a text input file (module doc, "Size caps").
pub const TEXT_CAP_BYTES: u64 = 16 * 1024 * 1024;

/// Why an input file was not read.
#[derive(Debug, Error)]
pub enum InputError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is {kind}, not a regular file")]
    NotRegular { path: PathBuf, kind: &'static str },
    #[error("{path} is larger than the {cap} byte limit of an input file")]
    TooLarge { path: PathBuf, cap: u64 },
    #[error("{path} is not UTF-8 text")]
    NotUtf8 { path: PathBuf },
}

impl InputError {
    /// Whether the file is not there at all (for callers to whom that is
    /// no error, or who say where it was looked for).
    pub fn is_not_found(&self) -> bool {
        matches!(self, InputError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

fn kind_of(ft: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_dir() {
        "a directory"
    } else if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Checks that `path` (after symlinks) is a regular file.
pub fn check_regular_file(path: &Path) -> Result<std::fs::Metadata, InputError> {
    let meta = std::fs::metadata(path).map_err(|source| InputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if !meta.file_type().is_file() {
        return Err(InputError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(meta.file_type()),
        });
    }
    Ok(meta)
}

/// Like [`check_regular_file`], with a missing file told apart (`None`)
/// for callers that explain where the path was looked for.
pub fn find_regular_file(path: &Path) -> Result<Option<std::fs::Metadata>, InputError> {
    match check_regular_file(path) {
        Ok(meta) => Ok(Some(meta)),
        Err(e) if e.is_not_found() => Ok(None),
        Err(e) => Err(e),
    }
}

/// Opens `path` with `options`, refusing anything but a regular file, as
/// checked before the open (a device is never opened) and after it (a
/// FIFO swapped in meanwhile cannot hang the open: it is opened without
/// blocking). A missing file is left to the open, which creates it when
/// `options` say so.
pub fn open_regular_file(
    path: &Path,
    options: &mut std::fs::OpenOptions,
) -> Result<std::fs::File, InputError> {
    use std::os::unix::fs::OpenOptionsExt;
    let io = |source| InputError::Io {
        path: path.to_path_buf(),
        source,
    };
    let not_regular = |ft: std::fs::FileType| InputError::NotRegular {
        path: path.to_path_buf(),
        kind: kind_of(ft),
    };
    match std::fs::metadata(path) {
        Ok(meta) if !meta.file_type().is_file() => return Err(not_regular(meta.file_type())),
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io(e)),
    }
    let file = options
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(io)?;
    let opened = file.metadata().map_err(io)?;
    if !opened.file_type().is_file() {
        return Err(not_regular(opened.file_type()));
    }
    Ok(file)
}

/// Reads a regular file of at most `cap_bytes` whole ([`open_regular_file`]),
/// through a `cap_bytes + 1` limit (a file that grows after the check is
/// still refused).
pub fn read_input_bytes(path: &Path, cap_bytes: u64) -> Result<Vec<u8>, InputError> {
    let io = |source| InputError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = open_regular_file(path, std::fs::OpenOptions::new().read(true))?;
    let too_large = || InputError::TooLarge {
        path: path.to_path_buf(),
        cap: cap_bytes,
    };
    let len = file.metadata().map_err(io)?.len();
    if len > cap_bytes {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(len.min(cap_bytes) as usize);
    file.take(cap_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > cap_bytes {
        return Err(too_large());
    }
    Ok(bytes)
}

/// [`read_input_bytes`] as UTF-8 text.
pub fn read_input_file(path: &Path, cap_bytes: u64) -> Result<String, InputError> {
    String::from_utf8(read_input_bytes(path, cap_bytes)?).map_err(|_| InputError::NotUtf8 {
        path: path.to_path_buf(),
    })
}

/// A text input file under [`TEXT_CAP_BYTES`].
pub fn read_text_input(path: &Path) -> Result<String, InputError> {
    read_input_file(path, TEXT_CAP_BYTES)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_devices_fifos_directories_and_oversized_files() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            read_text_input(Path::new("/dev/zero")),
            Err(InputError::NotRegular {
                kind: "a character device",
                ..
            })
        ));
        assert!(matches!(
            read_text_input(dir.path()),
            Err(InputError::NotRegular {
                kind: "a directory",
                ..
            })
        ));
        let fifo = dir.path().join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        assert!(matches!(
            read_text_input(&fifo),
            Err(InputError::NotRegular { kind: "a FIFO", .. })
        ));
        let big = dir.path().join("big");
        std::fs::write(&big, vec![b' '; 101]).unwrap();
        assert!(matches!(
            read_input_file(&big, 100),
            Err(InputError::TooLarge { cap: 100, .. })
        ));
        assert_eq!(read_input_file(&big, 101).unwrap().len(), 101);
        std::fs::write(&big, [0xff, 0xfe]).unwrap();
        assert!(matches!(
            read_input_file(&big, 100),
            Err(InputError::NotUtf8 { .. })
        ));
        assert!(matches!(
            read_text_input(&dir.path().join("missing")),
            Err(InputError::Io { .. })
        ));
    }
}
