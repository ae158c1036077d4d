//! From the host's linearization to `heli::model` files: the full model as
//! the host sent it, and sub-models (the paper's longitudinal
//! `[u w q theta a1] x [delta_coll delta_lon]`) picked out by signal name,
//! never by position.

use super::protocol::LinearizeReply;
use crate::model::{LinearModel, ModelError, OperatingPoint};
use serde_json::json;

/// The paper's longitudinal state, in its order.
pub const LONGITUDINAL_STATES: [&str; 5] = crate::design::paper::PAPER_STATES;
/// The paper's longitudinal inputs, in its order.
pub const LONGITUDINAL_INPUTS: [&str; 2] = crate::design::paper::PAPER_INPUTS;
/// The realistic plant's servo-position state behind each command input.
pub const SERVO_STATE_OF: [(&str, &str); 4] = [
    ("delta_coll", "servo_coll"),
    ("delta_lon", "servo_lon"),
    ("delta_lat", "servo_lat"),
    ("delta_ped", "servo_ped"),
];
/// Whether the host's step updates `state` with the commands just written:
/// the FCS's flapping angles and servo positions do, while the rigid body
/// feels a command one JSBSim step later (`src/link/protocol.rs`, "Timing").
pub fn feels_commands_in_step(state: &str) -> bool {
    matches!(state, "a1" | "b1") || SERVO_STATE_OF.iter().any(|(_, s)| *s == state)
}

/// The longitudinal design states plus the two longitudinal servos: the
/// `-servo` model, driven by the servo commands.
pub const SERVO_MODEL_STATES: [&str; 7] = ["u", "w", "q", "theta", "a1", "servo_coll", "servo_lon"];

/// What the model files say about where a linearization came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    pub name: String,
    /// Free text; keep it date-free so that files are reproducible.
    pub source: String,
    pub operating_point: OperatingPoint,
    pub notes: Option<String>,
}

/// The full linear model of a `linearize` reply, checked by
/// [`LinearModel`]'s own validation (shapes, units, finite numbers).
pub fn full_model(
    reply: &LinearizeReply,
    provenance: &Provenance,
) -> Result<LinearModel, ModelError> {
    let signals = |s: &[super::protocol::SignalName]| -> Vec<serde_json::Value> {
        s.iter()
            .map(|s| json!({"name": s.name, "unit": s.unit}))
            .collect()
    };
    let mut file = json!({
        "name": provenance.name,
        "source": provenance.source,
        "operating_point": provenance.operating_point,
        "states": signals(&reply.states),
        "inputs": signals(&reply.inputs),
        "a": reply.a,
        "b": reply.b,
        "trim": {"x": reply.x_trim, "u": reply.u_trim},
    });
    if let Some(b_wind) = &reply.b_wind {
        file["b_wind"] = json!(b_wind);
    }
    if let Some(notes) = &provenance.notes {
        file["notes"] = json!(notes);
    }
    LinearModel::from_json_str(&file.to_string())
}

/// Indices of the `wanted` signals in `have`, by name.
fn indices(
    field: &str,
    have: &[crate::model::Signal],
    wanted: &[&str],
) -> Result<Vec<usize>, ModelError> {
    wanted
        .iter()
        .map(|w| {
            have.iter()
                .position(|s| s.name == *w)
                .ok_or_else(|| ModelError::Field {
                    field: field.to_string(),
                    problem: format!(
                        "no signal named {w:?} (have: {})",
                        have.iter()
                            .map(|s| s.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                })
        })
        .collect()
}

/// The sub-model on the named states and inputs, in the order given (rows
/// and columns of `a`, `b` and the trim picked out; `e`, `h` identity).
pub fn select(
    model: &LinearModel,
    name: &str,
    states: &[&str],
    inputs: &[&str],
) -> Result<LinearModel, ModelError> {
    let si = indices("states", &model.states, states)?;
    let ui = indices("inputs", &model.inputs, inputs)?;
    let mut sub = model.clone();
    sub.name = name.to_string();
    sub.states = si.iter().map(|&i| model.states[i].clone()).collect();
    sub.inputs = ui.iter().map(|&j| model.inputs[j].clone()).collect();
    sub.b_wind = model.b_wind.as_ref().map(|bw| bw.select_rows(&si));
    sub.a = model.a.select_rows(&si).select_columns(&si);
    sub.b = model.b.select_rows(&si).select_columns(&ui);
    sub.e = nalgebra::DMatrix::identity(si.len(), si.len());
    sub.h = sub.e.clone();
    sub.e_given = false;
    sub.h_given = false;
    sub.trim = model.trim.as_ref().map(|t| crate::model::Trim {
        x: si.iter().map(|&i| t.x[i]).collect(),
        u: ui.iter().map(|&j| t.u[j]).collect(),
    });
    Ok(sub)
}

/// Whether `model` has servo states (the realistic plant's full model).
pub fn has_servo_states(model: &LinearModel) -> bool {
    SERVO_STATE_OF
        .iter()
        .all(|(_, servo)| model.state_index(servo).is_some())
}

/// The sub-model on `states` of a full model with servo states, with the
/// servo *positions* as its `inputs` (named as the commands they follow):
/// the design model of a plant whose servos are taken as ideal. Its `b`
/// is the full model's `a` in the servo states' columns (the commands
/// themselves act only on the servo states).
pub fn servo_positions_as_inputs(
    full: &LinearModel,
    name: &str,
    states: &[&str],
    inputs: &[&str],
) -> Result<LinearModel, ModelError> {
    let servos: Vec<&str> = inputs
        .iter()
        .map(|input| {
            SERVO_STATE_OF
                .iter()
                .find(|(i, _)| i == input)
                .map(|(_, servo)| *servo)
                .ok_or_else(|| ModelError::Field {
                    field: "inputs".into(),
                    problem: format!("{input:?} has no servo state"),
                })
        })
        .collect::<Result<_, _>>()?;
    let mut sub = select(full, name, states, inputs)?;
    let si = indices("states", &full.states, states)?;
    let vi = indices("states", &full.states, &servos)?;
    sub.b = full.a.select_rows(&si).select_columns(&vi);
    if let (Some(t), Some(ft)) = (sub.trim.as_mut(), full.trim.as_ref()) {
        t.u = vi.iter().map(|&i| ft.x[i]).collect();
    }
    Ok(sub)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::protocol::SignalName;
    use crate::units::SpeedUnit;

    fn sig(name: &str, unit: &str) -> SignalName {
        SignalName {
            name: name.into(),
            unit: unit.into(),
        }
    }

    fn reply() -> LinearizeReply {
        // a[i][j] = 10 i + j and b[i][j] = 100 + 10 i + j make every picked
        // entry identify its source row and column.
        let n = 3;
        LinearizeReply {
            states: vec![sig("u", "m/s"), sig("q", "rad/s"), sig("theta", "rad")],
            inputs: vec![sig("delta_coll", "rad"), sig("delta_lon", "rad")],
            a: (0..n)
                .map(|i| (0..n).map(|j| (10 * i + j) as f64).collect())
                .collect(),
            b: (0..n)
                .map(|i| (0..2).map(|j| (100 + 10 * i + j) as f64).collect())
                .collect(),
            b_wind: Some(
                (0..n)
                    .map(|i| (0..2).map(|j| (1000 + 10 * i + j) as f64).collect())
                    .collect(),
            ),
            x_trim: vec![4.0, 0.0, 0.1],
            u_trim: vec![0.05, -0.01],
            seconds: 0.0,
        }
    }

    fn provenance() -> Provenance {
        Provenance {
            name: "t".into(),
            source: "test".into(),
            operating_point: OperatingPoint {
                speed: 10.0,
                unit: SpeedUnit::MilesPerHour,
                altitude_m: None,
            },
            notes: None,
        }
    }

    #[test]
    fn selects_rows_and_columns_by_name_in_the_order_asked() {
        let full = full_model(&reply(), &provenance()).unwrap();
        let sub = select(&full, "sub", &["theta", "u"], &["delta_lon"]).unwrap();
        assert_eq!(sub.a[(0, 0)], 22.0);
        assert_eq!(sub.a[(0, 1)], 20.0);
        assert_eq!(sub.a[(1, 0)], 2.0);
        assert_eq!(sub.b[(0, 0)], 121.0);
        assert_eq!(sub.b[(1, 0)], 101.0);
        // The wind inputs follow the states' rows, both columns kept.
        let wind = sub.b_wind.as_ref().unwrap();
        assert_eq!((wind[(0, 0)], wind[(0, 1)]), (1020.0, 1021.0));
        assert_eq!((wind[(1, 0)], wind[(1, 1)]), (1000.0, 1001.0));
        assert_eq!(sub.wind_inputs().as_ref(), Some(wind));
        assert_eq!(sub.trim.as_ref().unwrap().x, vec![0.1, 4.0]);
        assert_eq!(sub.trim.as_ref().unwrap().u, vec![-0.01]);
        // The result is a valid model file.
        let again = LinearModel::from_json_str(&sub.to_json_string()).unwrap();
        assert_eq!(again, sub);
    }

    #[test]
    fn names_the_missing_signal() {
        let full = full_model(&reply(), &provenance()).unwrap();
        let err = select(&full, "sub", &LONGITUDINAL_STATES, &LONGITUDINAL_INPUTS).unwrap_err();
        assert!(err.to_string().contains("\"w\""), "{err}");
    }

    #[test]
    fn rejects_a_reply_with_bad_units_or_shapes() {
        let mut r = reply();
        r.states[0].unit = "furlong/s".into();
        assert!(full_model(&r, &provenance()).is_err());
        let mut r = reply();
        r.b.pop();
        assert!(full_model(&r, &provenance()).is_err());
    }
}
