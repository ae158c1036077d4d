//! Pass criteria of a sweep (`[criteria]` of the sweep file) and the
//! verdict on one flown case.
//!
//! - `stops`: the stop reasons a passing run may end with (default
//!   `["completed"]`), so that divergence, a host failure, a timeout, and any
//!   stop reason the runner adds (a limit cycle) fail unless allowed;
//! - `settling_s`: per state, the settling time of the run's metrics (see
//!   [`crate::sim::metrics`]) at most this many seconds; not settled fails;
//! - `max_peak`: per state, the peak |error| at most this quantity, in any
//!   unit of the state's dimension.

use super::record::NOT_RUN;
use crate::log::schema::StopKind;
use crate::model::Signal;
use crate::run::FlightReport;
use crate::units::Quantity;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The stop reasons a run can end with (the log's); `tests` holds it to
/// every [`StopKind`].
const STOPS: [StopKind; 7] = [
    StopKind::Completed,
    StopKind::Diverged,
    StopKind::LimitCycle,
    StopKind::HostExited,
    StopKind::Timeout,
    StopKind::Error,
    StopKind::Interrupted,
];

/// The `stop` names a case's line can carry: a run's stop reason, or
/// [`NOT_RUN`] (`heli sweep run --refly` picks from these).
pub fn recorded_stops() -> Vec<&'static str> {
    let mut names: Vec<&str> = STOPS.iter().map(|k| k.as_str()).collect();
    names.push(NOT_RUN);
    names
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[criteria]` table")]
pub(super) struct RawCriteria {
    stops: Option<Vec<String>>,
    #[serde(default)]
    settling_s: BTreeMap<String, f64>,
    #[serde(default)]
    max_peak: BTreeMap<String, String>,
}

/// The criteria, checked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Criteria {
    pub stops: Vec<String>,
    pub settling_s: BTreeMap<String, f64>,
    /// As written (quantity text), with the parsed quantity alongside.
    #[serde(serialize_with = "peaks_as_text")]
    pub max_peak: BTreeMap<String, (String, Quantity)>,
}

fn peaks_as_text<S: serde::Serializer>(
    v: &BTreeMap<String, (String, Quantity)>,
    s: S,
) -> Result<S::Ok, S::Error> {
    s.collect_map(v.iter().map(|(k, (text, _))| (k, text)))
}

impl Criteria {
    /// Checks the raw table; `Err((field under criteria, problem))`.
    pub(super) fn check(raw: RawCriteria) -> Result<Self, (String, String)> {
        let stops = raw.stops.unwrap_or_else(|| vec!["completed".into()]);
        if stops.is_empty() {
            return Err(("stops".into(), "is empty: no run could pass".into()));
        }
        let names = STOPS.map(StopKind::as_str);
        if let Some(bad) = stops.iter().find(|s| !names.contains(&s.as_str())) {
            return Err((
                "stops".into(),
                format!("{bad:?} is not a stop reason ({})", names.join(", ")),
            ));
        }
        for (state, s) in &raw.settling_s {
            if !(s.is_finite() && *s >= 0.0) {
                return Err((
                    format!("settling_s.{state}"),
                    format!("{s} is not a time >= 0 s"),
                ));
            }
        }
        let max_peak = raw
            .max_peak
            .into_iter()
            .map(|(state, text)| {
                let field = format!("max_peak.{state}");
                let q = Quantity::parse(&text).map_err(|e| (field.clone(), e.to_string()))?;
                // A peak |error| is never negative: such a bound fails every run.
                if !(q.value_si.is_finite() && q.value_si >= 0.0) {
                    return Err((field, format!("{text:?} is not a peak >= 0")));
                }
                Ok((state, (text, q)))
            })
            .collect::<Result<_, (String, String)>>()?;
        Ok(Criteria {
            stops,
            settling_s: raw.settling_s,
            max_peak,
        })
    }

    /// Checks the criteria's states against the controller's, when known
    /// before flying: each exists, each peak's unit measures its state.
    pub fn check_states(&self, states: &[Signal]) -> Result<(), (String, String)> {
        let find = |field: String, name: &str| {
            states.iter().find(|s| s.name == name).ok_or_else(|| {
                let names: Vec<&str> = states.iter().map(|s| s.name.as_str()).collect();
                (
                    field,
                    format!("no state `{name}` (states: {})", names.join(", ")),
                )
            })
        };
        for name in self.settling_s.keys() {
            find(format!("settling_s.{name}"), name)?;
        }
        for (name, (text, q)) in &self.max_peak {
            let field = format!("max_peak.{name}");
            let s = find(field.clone(), name)?;
            let unit = s.unit;
            if q.in_unit(unit).is_none() {
                return Err((
                    field,
                    format!("{text:?} measures {}, `{name}` is in {unit}", q.dimension),
                ));
            }
        }
        Ok(())
    }

    /// Why `r` fails (empty: it passes).
    pub fn failures(&self, r: &FlightReport) -> Vec<String> {
        let mut out = Vec::new();
        let stop = r.stop.as_str();
        if !self.stops.iter().any(|s| s == stop) {
            out.push(format!("stopped {stop}: {}", r.message));
        }
        let Some(m) = &r.metrics else {
            if !self.settling_s.is_empty() || !self.max_peak.is_empty() {
                out.push("no metrics (the run did not finish its loop)".into());
            }
            return out;
        };
        for (name, limit) in &self.settling_s {
            match m.state(name).map(|s| s.settling_time_s) {
                None => out.push(format!("no state `{name}`")),
                Some(None) => out.push(format!("`{name}` not settled by the end of the run")),
                Some(Some(t)) if t > *limit => {
                    out.push(format!("`{name}` settled in {t} s > {limit} s"))
                }
                Some(Some(_)) => {}
            }
        }
        for (name, (text, q)) in &self.max_peak {
            let unit = r
                .state_units
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, u)| *u);
            match (
                m.state(name),
                unit.and_then(|u| q.in_unit(u).map(|l| (u, l))),
            ) {
                (Some(s), Some((unit, limit))) if s.peak_abs > limit => {
                    out.push(format!("`{name}` peak {} {unit} > {text}", s.peak_abs))
                }
                (Some(_), Some(_)) => {}
                _ => out.push(format!("no state `{name}` in a unit of {text:?}")),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(text: &str) -> RawCriteria {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn every_stop_reason_can_be_allowed() {
        // A new stop reason needs an arm here, with the next number, and
        // then fails this test until STOPS lists it.
        let number = |k: StopKind| match k {
            StopKind::Completed => 0,
            StopKind::HostExited => 1,
            StopKind::Timeout => 2,
            StopKind::Diverged => 3,
            StopKind::LimitCycle => 4,
            StopKind::Interrupted => 5,
            StopKind::Error => 6,
        };
        let mut numbers: Vec<usize> = STOPS.iter().map(|&k| number(k)).collect();
        numbers.sort_unstable();
        assert_eq!(numbers, (0..=6).collect::<Vec<_>>());
        let c = Criteria::check(raw("stops = [\"completed\", \"limit_cycle\"]")).unwrap();
        assert_eq!(c.stops, ["completed", "limit_cycle"]);
    }

    #[test]
    fn refuses_unknown_stops_negative_times_and_peaks_without_units() {
        assert!(Criteria::check(raw("stops = [\"landed\"]")).is_err());
        assert!(Criteria::check(raw("stops = []")).is_err());
        assert!(Criteria::check(raw("settling_s = { u = -1.0 }")).is_err());
        let (f, _) = Criteria::check(raw("max_peak = { q = \"-1 deg/s\" }")).unwrap_err();
        assert_eq!(f, "max_peak.q");
        let (f, _) = Criteria::check(raw("max_peak = { q = \"0.5\" }")).unwrap_err();
        assert_eq!(f, "max_peak.q");
        let c = Criteria::check(raw("max_peak = { q = \"30 deg/s\" }")).unwrap();
        assert_eq!(c.stops, ["completed"]);
        let q = Signal {
            name: "q".into(),
            unit: crate::units::PhysUnit::RadiansPerSecond,
        };
        assert!(c.check_states(std::slice::from_ref(&q)).is_ok());
        let c = Criteria::check(raw("max_peak = { q = \"30 deg\" }")).unwrap();
        let (f, p) = c.check_states(&[q]).unwrap_err();
        assert_eq!(f, "max_peak.q");
        assert!(p.contains("angle"), "{p}");
    }
}
