//! The committed JSBSim linear models (`aircraft/xcell60/linear/jsbsim-*.json`,
//! written by `scripts/plant/validate.py --write-models`) load with the
//! project's model reader and keep the properties the plant guarantees: the
//! paper's state and input order, the a1 lag and cyclic gain of the FCS
//! flapping model, a cyclic that acts on a1 only, and wind inputs that act
//! as minus the air-relative velocity.

use heli::model::LinearModel;

/// -A[a1][a1] and B[a1][delta_lon] of the FCS flapping model
/// (aircraft/xcell60/xcell60.xml: 1/tau = 8.35 1/s, A_lon = 4.2 rad/rad).
const A1_RATE_PER_S: f64 = 8.35;
const A1_CYCLIC_GAIN: f64 = 8.35 * 4.2;
/// The finite differences reproduce these linear FCS terms to rounding:
/// the XML stores tau = 0.119760479 s (nine digits).
const FCS_TERM_TOL: f64 = 1e-6;

#[test]
fn committed_jsbsim_models_have_the_flapping_structure() {
    let root = heli::pyenv::project_root();
    for mph in [4, 10, 16] {
        let path = root.join(format!("aircraft/xcell60/linear/jsbsim-{mph}mph.json"));
        let model = LinearModel::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let states: Vec<&str> = model.states.iter().map(|s| s.name.as_str()).collect();
        let inputs: Vec<&str> = model.inputs.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(states, ["u", "w", "q", "theta", "a1"], "{mph} mph");
        assert_eq!(inputs, ["delta_coll", "delta_lon"], "{mph} mph");
        assert!(
            (model.a[(4, 4)] + A1_RATE_PER_S).abs() < FCS_TERM_TOL,
            "{mph} mph: A[a1][a1] = {}",
            model.a[(4, 4)]
        );
        assert!(
            (model.a[(4, 2)] + 1.0).abs() < FCS_TERM_TOL,
            "{mph} mph: A[a1][q] = {}",
            model.a[(4, 2)]
        );
        assert!(
            (model.b[(4, 1)] - A1_CYCLIC_GAIN).abs() < FCS_TERM_TOL,
            "{mph} mph: B[a1][lon] = {}",
            model.b[(4, 1)]
        );
        for row in 0..4 {
            assert!(
                model.b[(row, 1)].abs() < FCS_TERM_TOL,
                "{mph} mph: delta_lon acts on state {row}"
            );
        }
    }
}

/// How far the linearized wind inputs may sit from `−A[:, {u, w}]`: the
/// fuselage's side drag `v|v|` has no second derivative at `v = 0`, so the
/// central differences of the `v` row (full models) carry an error
/// proportional to the step, measured at 1.5e-4 1/s; elsewhere they agree
/// to the settling noise.
const WIND_IDENTITY_TOL: f64 = 5e-4;

/// Every committed JSBSim model carries the wind inputs its linearization
/// measured (`b_wind`), and they are what air-relative aerodynamics implies:
/// a wind of the air mass acts as minus the same ground velocity.
#[test]
fn committed_jsbsim_models_have_air_relative_wind_inputs() {
    let dir = heli::pyenv::project_root().join("aircraft/xcell60/linear");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.starts_with("jsbsim-") {
            continue;
        }
        let model = LinearModel::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let b_wind = model
            .b_wind
            .as_ref()
            .unwrap_or_else(|| panic!("{name}: no b_wind"));
        for (j, state) in ["u", "w"].iter().enumerate() {
            let col = model.state_index(state).unwrap();
            for i in 0..model.n() {
                let (got, want) = (b_wind[(i, j)], -model.a[(i, col)]);
                assert!(
                    (got - want).abs() <= WIND_IDENTITY_TOL,
                    "{name}: b_wind[{}][{state}] = {got}, −A = {want}",
                    model.states[i].name
                );
            }
        }
        checked += 1;
    }
    assert_eq!(
        checked,
        15,
        "the committed JSBSim models in {}",
        dir.display()
    );
}
