//! Where a command's output goes, and the names it is given.
//!
//! - Every invocation that writes output gets its own *run directory*
//!   `<root>/<UTC stamp>-<what>/` ([`RunDir::create`]), the stamp
//!   `YYYYMMDDTHHMMSSZ`, with `-2`, `-3`, ... appended when two invocations
//!   start within the same second (the directory is created with
//!   `create_dir`, which fails when it exists, so two processes never share
//!   one). `<root>/latest` is then a symlink to it, made under a temporary
//!   name and renamed over the old link, so a reader sees either the old or
//!   the new run directory, never no link (replaced atomically). `<root>` is
//!   `logs/` or the command's `--log-dir`.
//! - A run log inside it is `<safe name>.mcap`, `-2`, `-3`, ... appended when
//!   one invocation flies the same scenario twice.
//! - A scenario's `name` may hold any text; its file name is
//!   [`safe_file_stem`]: the characters `A–Z a–z 0–9 . _ -` kept, every other
//!   character (`/`, `\`, spaces, control characters, non-ASCII) mapped to
//!   `_`, a leading `.` mapped to `_` (no hidden files, no `..`), at most
//!   [`MAX_STEM_BYTES`] bytes, and `run` for an empty name. A log therefore
//!   always lands inside its directory.
//! - A name printed to the terminal goes through [`crate::shown::shown`]:
//!   control characters are escaped, and a long name is cut with its length
//!   said.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};
use thiserror::Error;

/// Most same-second runs of one scenario (or invocations in one second) told
/// apart by a counter.
const MAX_COUNTER: u32 = 10_000;

/// Longest file stem made from a name: well under every file system's
/// 255-byte component limit, with room for the stamp and a counter.
pub const MAX_STEM_BYTES: usize = 64;

/// The name of the link to the newest run directory.
pub const LATEST: &str = "latest";

/// A run directory or its `latest` link could not be made.
#[derive(Debug, Error)]
pub enum LogNameError {
    #[error("cannot create the log directory {dir}: {source}")]
    Create {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error("log directory {0}: no free name (ten thousand taken this second)")]
    NoFreeName(PathBuf),
    #[error("cannot point {link} at {target}: {source}")]
    Latest {
        link: PathBuf,
        target: PathBuf,
        source: std::io::Error,
    },
}

/// `YYYYMMDDTHHMMSSZ` for `seconds` since the Unix epoch (UTC).
pub fn utc_stamp(seconds: u64) -> String {
    let (days, rem) = (seconds / 86_400, seconds % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Proleptic Gregorian date of a day count since 1970-01-01 (Howard
/// Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

fn now_s() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// A file stem for `name` that is one safe path component (module doc).
pub fn safe_file_stem(name: &str) -> String {
    let mut stem: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if stem.starts_with('.') {
        stem.replace_range(..1, "_");
    }
    // ASCII only by now, so any byte index is a char boundary.
    stem.truncate(MAX_STEM_BYTES);
    if stem.is_empty() {
        "run".to_string()
    } else {
        stem
    }
}

/// `base`, then `base-2`, `base-3`, ... in `dir`, with `ext` appended.
fn numbered<'a>(dir: &'a Path, base: &str, ext: &str) -> impl Iterator<Item = PathBuf> + 'a {
    let (base, ext) = (base.to_string(), ext.to_string());
    (1..=MAX_COUNTER).map(move |n| {
        if n == 1 {
            dir.join(format!("{base}{ext}"))
        } else {
            dir.join(format!("{base}-{n}{ext}"))
        }
    })
}

/// The stem a log file name was numbered from ([`numbered`]: `STEM.mcap`,
/// `STEM-2.mcap`, ...); None for a name that is no `.mcap`. A stem that
/// itself ends in `-N` reads as numbered: [`log_path`]'s callers whose
/// stems never do (a sweep's `...-case000012`) can invert it.
pub fn numbered_stem(file_name: &str) -> Option<&str> {
    let stem = file_name.strip_suffix(".mcap")?;
    Some(match stem.rsplit_once('-') {
        Some((base, n)) if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => base,
        _ => stem,
    })
}

/// A log path for the scenario `name` in `dir` that did not exist, claimed
/// by creating it empty with `O_EXCL`, so that the concurrent runs of one
/// invocation (`--jobs`) never take the same name between looking and
/// writing; None when every counter is taken. A creation that fails for
/// another reason than the name being taken gives that path, for the log
/// writer to report the error with it.
pub fn log_path(dir: &Path, name: &str) -> Option<PathBuf> {
    numbered(dir, &safe_file_stem(name), ".mcap").find(|p| {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(p)
        {
            Ok(_) => true,
            Err(e) => e.kind() != std::io::ErrorKind::AlreadyExists,
        }
    })
}

/// One invocation's own output directory (module doc).
#[derive(Debug, Clone)]
pub struct RunDir {
    /// `<root>/<stamp>-<what>`.
    pub path: PathBuf,
    /// Set when `<root>/latest` could not be pointed at it (a warning: the
    /// output is there all the same).
    pub latest_warning: Option<String>,
    root: PathBuf,
    /// Where `latest` pointed before, put back by [`RunDir::discard_if_empty`].
    previous: Option<PathBuf>,
}

impl RunDir {
    /// Creates `<root>/<now>-<what>/` (and `root` if missing) and points
    /// `<root>/latest` at it.
    pub fn create(root: &Path, what: &str) -> Result<RunDir, LogNameError> {
        Self::create_at(root, what, now_s())
    }

    fn create_at(root: &Path, what: &str, seconds: u64) -> Result<RunDir, LogNameError> {
        std::fs::create_dir_all(root).map_err(|source| LogNameError::Create {
            dir: root.to_path_buf(),
            source,
        })?;
        let base = format!("{}-{}", utc_stamp(seconds), safe_file_stem(what));
        let mut made = None;
        for path in numbered(root, &base, "") {
            match std::fs::create_dir(&path) {
                Ok(()) => {
                    made = Some(path);
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(source) => return Err(LogNameError::Create { dir: path, source }),
            }
        }
        let path = made.ok_or_else(|| LogNameError::NoFreeName(root.to_path_buf()))?;
        let previous = std::fs::read_link(root.join(LATEST)).ok();
        let latest_warning = point_latest(root, &path).err().map(|e| e.to_string());
        Ok(RunDir {
            path,
            latest_warning,
            root: root.to_path_buf(),
            previous,
        })
    }

    /// Removes the directory when nothing was written into it (every run
    /// failed before its log), and points `latest` back where it was.
    /// Returns whether it did.
    pub fn discard_if_empty(&self) -> bool {
        let empty = std::fs::read_dir(&self.path).is_ok_and(|mut d| d.next().is_none());
        if !empty || std::fs::remove_dir(&self.path).is_err() {
            return false;
        }
        let link = self.root.join(LATEST);
        let ours =
            std::fs::read_link(&link).is_ok_and(|t| Some(t.as_os_str()) == self.path.file_name());
        if ours {
            match &self.previous {
                Some(before) => {
                    let _ = point_latest(&self.root, &self.root.join(before));
                }
                None => {
                    let _ = std::fs::remove_file(&link);
                }
            }
        }
        true
    }
}

/// Points `<root>/latest` at `dir` (a relative link to its last component),
/// replacing an older link atomically; anything else called `latest` is
/// left alone, an error.
pub fn point_latest(root: &Path, dir: &Path) -> Result<(), LogNameError> {
    let link = root.join(LATEST);
    let target = PathBuf::from(dir.file_name().unwrap_or(dir.as_os_str()));
    let err = |source| LogNameError::Latest {
        link: link.clone(),
        target: target.clone(),
        source,
    };
    // Only a link is ours to replace: the rename would put it over a file
    // of the user's called `latest` (over a directory it fails anyway).
    if std::fs::symlink_metadata(&link).is_ok_and(|m| !m.file_type().is_symlink()) {
        return Err(err(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            "it exists and is not a link, so it is left as it is",
        )));
    }
    // A name of our own for the new link: the process id tells concurrent
    // invocations apart.
    let tmp = root.join(format!(".{LATEST}.{}.tmp", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    make_link(&target, &tmp).map_err(err)?;
    std::fs::rename(&tmp, &link).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}

#[cfg(unix)]
fn make_link(target: &Path, link: &Path) -> std::io::Result<()> {
    std::os::unix::fs::symlink(target, link)
}

#[cfg(not(unix))]
fn make_link(_target: &Path, _link: &Path) -> std::io::Result<()> {
    Err(std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "the `latest` link needs a Unix symlink",
    ))
}

/// The `<what>` of a run directory for flying `names`: the one scenario's
/// name, or the first's and how many more.
pub fn what_of_scenarios<'a>(mut names: impl Iterator<Item = &'a str>) -> String {
    match (names.next(), names.count()) {
        (None, _) => "run".to_string(),
        (Some(first), 0) => safe_file_stem(first),
        (Some(first), more) => {
            let mut stem = safe_file_stem(first);
            stem.truncate(MAX_STEM_BYTES - 16);
            format!("{stem}-and-{more}-more")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_match_known_dates() {
        // `date -u -d @0 +%Y%m%dT%H%M%SZ` and `date -u -d @1781375025 ...`.
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        assert_eq!(utc_stamp(951_782_400), "20000229T000000Z");
        assert_eq!(utc_stamp(1_781_375_025), "20260613T182345Z");
    }

    #[test]
    fn paths_do_not_collide() {
        let dir = tempfile::tempdir().unwrap();
        let a = log_path(dir.path(), "s").unwrap();
        let b = log_path(dir.path(), "s").unwrap();
        assert_eq!(a, dir.path().join("s.mcap"));
        assert_eq!(b, dir.path().join("s-2.mcap"));
    }

    #[test]
    fn concurrent_claims_get_distinct_paths() {
        let dir = tempfile::tempdir().unwrap();
        let mut paths: Vec<PathBuf> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..8)
                .map(|_| scope.spawn(|| log_path(dir.path(), "s").unwrap()))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        paths.sort();
        paths.dedup();
        assert_eq!(paths.len(), 8, "{paths:?}");
    }

    #[test]
    fn hostile_names_stay_one_component() {
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "../x",
            "/etc/passwd",
            "a/b",
            "..",
            ".",
            "",
            "a\u{1b}[2Jb",
            "c:\\win",
            "ünï",
            &"n".repeat(300),
        ] {
            let stem = safe_file_stem(name);
            assert!(
                !stem.is_empty() && stem.len() <= MAX_STEM_BYTES,
                "{name:?} -> {stem:?}"
            );
            assert!(!stem.starts_with('.'), "{name:?} -> {stem:?}");
            assert!(
                stem.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')),
                "{name:?} -> {stem:?}"
            );
            let path = log_path(dir.path(), name).unwrap();
            assert_eq!(path.parent(), Some(dir.path()), "{name:?}");
        }
        assert_eq!(safe_file_stem("jsbsim-de-10mph"), "jsbsim-de-10mph");
        assert_eq!(safe_file_stem("../x"), "_._x");
        assert_eq!(safe_file_stem(".."), "_.");
    }

    #[test]
    fn run_dirs_are_fresh_and_latest_follows() {
        let root = tempfile::tempdir().unwrap();
        let a = RunDir::create_at(root.path(), "s", 1_781_375_025).unwrap();
        let b = RunDir::create_at(root.path(), "s", 1_781_375_025).unwrap();
        assert_eq!(a.path, root.path().join("20260613T182345Z-s"));
        assert_eq!(b.path, root.path().join("20260613T182345Z-s-2"));
        assert!(a.latest_warning.is_none() && b.latest_warning.is_none());
        let latest = root.path().join(LATEST);
        assert_eq!(
            std::fs::read_link(&latest).unwrap(),
            PathBuf::from("20260613T182345Z-s-2")
        );
        assert_eq!(
            std::fs::canonicalize(&latest).unwrap(),
            std::fs::canonicalize(&b.path).unwrap()
        );
        // No temporary link is left behind.
        let names: Vec<_> = std::fs::read_dir(root.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }

    #[test]
    fn an_empty_run_dir_is_removed_and_latest_restored() {
        let root = tempfile::tempdir().unwrap();
        let a = RunDir::create_at(root.path(), "a", 0).unwrap();
        std::fs::write(a.path.join("x.mcap"), b"x").unwrap();
        let b = RunDir::create_at(root.path(), "b", 0).unwrap();
        assert!(!a.discard_if_empty(), "a holds a file");
        assert!(b.discard_if_empty());
        assert!(!b.path.exists());
        let latest = root.path().join(LATEST);
        assert_eq!(
            std::fs::read_link(&latest).unwrap(),
            a.path.file_name().unwrap()
        );
        assert!(!a.discard_if_empty() && a.path.is_dir());
        let lone = tempfile::tempdir().unwrap();
        let c = RunDir::create_at(lone.path(), "c", 0).unwrap();
        assert!(c.discard_if_empty());
        assert!(std::fs::symlink_metadata(lone.path().join(LATEST)).is_err());
    }

    #[test]
    fn a_real_latest_directory_is_a_warning_not_a_loss() {
        let root = tempfile::tempdir().unwrap();
        std::fs::create_dir(root.path().join(LATEST)).unwrap();
        std::fs::write(root.path().join(LATEST).join("keep"), b"x").unwrap();
        let a = RunDir::create_at(root.path(), "s", 0).unwrap();
        assert!(a.path.is_dir());
        assert!(a.latest_warning.is_some());
        assert!(root.path().join(LATEST).join("keep").exists());
    }

    #[test]
    fn numbered_names_give_back_their_stem() {
        let dir = Path::new("/d");
        for stem in ["s-case000012", "run"] {
            for path in numbered(dir, stem, ".mcap").take(3) {
                let name = path.file_name().unwrap().to_str().unwrap();
                assert_eq!(numbered_stem(name), Some(stem), "{name}");
            }
        }
        assert_eq!(numbered_stem("notes.txt"), None);
    }

    #[test]
    fn a_real_latest_file_is_a_warning_not_a_loss() {
        let root = tempfile::tempdir().unwrap();
        std::fs::write(root.path().join(LATEST), b"notes").unwrap();
        let a = RunDir::create_at(root.path(), "s", 0).unwrap();
        assert!(a.path.is_dir());
        let warning = a.latest_warning.as_deref().expect("a warning");
        assert!(warning.contains("not a link"), "{warning}");
        assert_eq!(std::fs::read(root.path().join(LATEST)).unwrap(), b"notes");
    }

    #[test]
    fn several_scenarios_name_the_first_and_count() {
        assert_eq!(what_of_scenarios(["a"].into_iter()), "a");
        assert_eq!(
            what_of_scenarios(["a", "b", "c"].into_iter()),
            "a-and-2-more"
        );
        assert_eq!(what_of_scenarios(std::iter::empty()), "run");
    }
}
