//! A dotted path (`trim.speed`, `disturbance.0.u`) set in a scenario's TOML
//! before the scenario is read, so that the scenario's own loader checks
//! the field, its unit and its consistency with the rest.
//!
//! Segments are table keys; an all-digit segment indexes an array
//! (`disturbance.0`: the first `[[disturbance]]`). A missing key is
//! created (a table on the way, the value at the end): whether the
//! scenario has such a field is for its loader to say. An index past the
//! end of the base scenario's array, or into an array it does not have, is
//! refused here, since an element made of one field would only fail for
//! its missing ones.

use thiserror::Error;

/// Why a path cannot be set.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PathError {
    #[error("empty path segment in `{0}`")]
    Empty(String),
    #[error(
        "`{path}`: the base scenario has {len} `{array}` entries, so index {index} is not one"
    )]
    Index {
        path: String,
        array: String,
        index: usize,
        len: usize,
    },
    #[error("`{path}`: `{at}` is a {found}, not a table or an array")]
    NotContainer {
        path: String,
        at: String,
        found: &'static str,
    },
    #[error("`{path}`: `{at}` is an array; index it by number (`{at}.0`)")]
    NeedsIndex { path: String, at: String },
}

/// Sets `path` in `root` to `value`.
pub fn set(root: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), PathError> {
    let segments: Vec<&str> = path.split('.').collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err(PathError::Empty(path.to_string()));
    }
    let mut at = root;
    for (k, seg) in segments.iter().enumerate() {
        let last = k + 1 == segments.len();
        let here = segments[..k].join(".");
        at = match at {
            toml::Value::Table(t) => {
                if last {
                    t.insert(seg.to_string(), value);
                    return Ok(());
                }
                // An index next: the array is the base scenario's, and
                // one it lacks has no element to set a field of.
                if !t.contains_key(*seg) && is_index(segments[k + 1]) {
                    return Err(PathError::Index {
                        path: path.to_string(),
                        array: segments[..=k].join("."),
                        index: segments[k + 1].parse().unwrap_or(usize::MAX),
                        len: 0,
                    });
                }
                t.entry(seg.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::map::Map::new()))
            }
            toml::Value::Array(a) => {
                let index: usize = seg.parse().map_err(|_| PathError::NeedsIndex {
                    path: path.to_string(),
                    at: here.clone(),
                })?;
                let len = a.len();
                let slot = a.get_mut(index).ok_or(PathError::Index {
                    path: path.to_string(),
                    array: here,
                    index,
                    len,
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            other => {
                return Err(PathError::NotContainer {
                    path: path.to_string(),
                    at: here,
                    found: other.type_str(),
                })
            }
        };
    }
    unreachable!("the loop returns at the last segment")
}

fn is_index(segment: &str) -> bool {
    segment.bytes().all(|b| b.is_ascii_digit())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> toml::Value {
        toml::from_str(
            r#"
            name = "x"
            [trim]
            speed = "10 mph"
            [[disturbance]]
            kind = "gust"
            u = "1 m/s"
            "#,
        )
        .unwrap()
    }

    #[test]
    fn sets_keys_array_elements_and_creates_tables() {
        let mut d = doc();
        set(&mut d, "trim.speed", "4 mph".into()).unwrap();
        set(&mut d, "disturbance.0.u", "-2 m/s".into()).unwrap();
        set(&mut d, "initial.u", "5 mph".into()).unwrap();
        assert_eq!(d["trim"]["speed"].as_str(), Some("4 mph"));
        assert_eq!(d["disturbance"][0]["u"].as_str(), Some("-2 m/s"));
        assert_eq!(d["disturbance"][0]["kind"].as_str(), Some("gust"));
        assert_eq!(d["initial"]["u"].as_str(), Some("5 mph"));
    }

    #[test]
    fn refuses_missing_elements_scalars_on_the_way_and_empty_segments() {
        let mut d = doc();
        let e = set(&mut d, "disturbance.1.u", "0 m/s".into()).unwrap_err();
        assert!(e.to_string().contains("1 `disturbance`"), "{e}");
        // An array the base scenario lacks has no element either (made as
        // a table, it would fail in the scenario's reader as "a map").
        let e = set(&mut d, "wind.0.u", "0 m/s".into()).unwrap_err();
        assert!(e.to_string().contains("0 `wind` entries"), "{e}");
        assert!(d.get("wind").is_none());
        let e = set(&mut d, "trim.speed.value", 1.into()).unwrap_err();
        assert!(e.to_string().contains("`trim.speed` is a string"), "{e}");
        assert!(matches!(
            set(&mut d, "disturbance.u", 1.into()),
            Err(PathError::NeedsIndex { .. })
        ));
        assert!(matches!(
            set(&mut d, "trim..speed", 1.into()),
            Err(PathError::Empty(_))
        ));
    }
}
