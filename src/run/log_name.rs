//! Run-log file names: `<log dir>/<scenario name>-<UTC timestamp>.mcap`,
//! the timestamp `YYYYMMDDTHHMMSSZ`, with `-2`, `-3`, ... appended when
//! runs of the same scenario start within the same second.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// Most same-second runs of one scenario told apart by a counter.
const MAX_COUNTER: u32 = 10_000;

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

/// A log path for `scenario` in `dir` that does not exist yet (None when
/// every counter is taken, which would take ten thousand runs a second).
pub fn log_path(dir: &Path, scenario: &str) -> Option<PathBuf> {
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let stem = format!("{scenario}-{}", utc_stamp(now));
    (1..=MAX_COUNTER)
        .map(|n| {
            if n == 1 {
                dir.join(format!("{stem}.mcap"))
            } else {
                dir.join(format!("{stem}-{n}.mcap"))
            }
        })
        .find(|p| !p.exists())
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
        std::fs::write(&a, b"").unwrap();
        let b = log_path(dir.path(), "s").unwrap();
        assert_ne!(a, b);
        assert!(b
            .to_string_lossy()
            .starts_with(&*dir.path().join("s-").to_string_lossy()));
    }
}
