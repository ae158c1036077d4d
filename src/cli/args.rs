//! Flags shared by several subcommands.

use super::Failure;
use crate::control::Wedge;
use crate::design::integral::Integral;
use crate::design::{paper, preset};
use crate::model::LinearModel;
use crate::units::{parse_speed_list, Speed, SpeedUnit};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Integral action (`design::integral`), as `heli design` and `heli
/// schedule` take it.
#[derive(Debug, Clone, clap::Args)]
pub struct IntegralArgs {
    /// Integral action: augment every model with the integral of these
    /// states' error (`u`, `u,w`; `none` for none), so the gain is 2×6
    /// (2×7) with the integrators `int_u` (`int_w`) after the design
    /// states. Default: `u` with --robust (the preset's), else none (the
    /// paper).
    #[arg(long, value_name = "u[,w]|none")]
    pub integral: Option<String>,
}

impl IntegralArgs {
    /// The integral action asked for: the flag's, else the robust
    /// preset's when `robust`, else none.
    pub fn integral(&self, robust: bool) -> Result<Integral, Failure> {
        match &self.integral {
            Some(text) => Integral::parse(text).map_err(Failure::input),
            None if robust => Ok(preset::integral()),
            None => Ok(Integral::none()),
        }
    }
}

/// The pole region (paper Table II defaults, no speed limit).
#[derive(Debug, Clone, clap::Args)]
pub struct WedgeArgs {
    /// Minimum damping ratio of every closed-loop pole.
    #[arg(long, default_value_t = paper::WEDGE_ZETA)]
    pub zeta: f64,
    /// Largest allowed real part of a closed-loop pole (1/s).
    #[arg(long, default_value_t = paper::WEDGE_RHO, allow_hyphen_values = true)]
    pub rho: f64,
    /// Largest allowed closed-loop pole magnitude (rad/s; in discrete time
    /// the largest oscillation frequency): the disk of the region
    /// wedge ∩ disk. `inf` (the paper's region) for none.
    #[arg(long, default_value_t = f64::INFINITY)]
    pub omega_max: f64,
}

impl WedgeArgs {
    pub fn wedge(&self) -> Result<Wedge, Failure> {
        if !(0.0..=1.0).contains(&self.zeta) {
            return Err(Failure::input(anyhow::anyhow!(
                "--zeta {} is not a damping ratio in [0, 1]",
                self.zeta
            )));
        }
        if !self.rho.is_finite() || self.rho > 0.0 {
            return Err(Failure::input(anyhow::anyhow!(
                "--rho {} must be finite and <= 0 (a stable region)",
                self.rho
            )));
        }
        if self.omega_max.is_nan() || self.omega_max <= 0.0 {
            return Err(Failure::input(anyhow::anyhow!(
                "--omega-max {} must be positive (rad/s), or inf for no limit",
                self.omega_max
            )));
        }
        Ok(Wedge {
            zeta: self.zeta,
            rho: self.rho,
            omega_max_radps: self.omega_max,
        })
    }
}

/// A list of operating points: `--speeds 4,10,16 --unit mph`.
#[derive(Debug, Clone, clap::Args)]
pub struct SpeedListArgs {
    /// Comma-separated speeds, each with its unit ("10 mph", "4.5m/s") or a
    /// bare number in `--unit`.
    #[arg(long, default_value = "4,10,16")]
    pub speeds: String,
    /// The unit of bare numbers in `--speeds`: m/s, mph, kt, km/h, ft/s.
    #[arg(long, default_value = "mph")]
    pub unit: SpeedUnit,
}

impl SpeedListArgs {
    /// The speeds, each checked finite and not negative.
    pub fn speeds(&self) -> Result<Vec<Speed>, Failure> {
        speed_list("--speeds", &self.speeds, self.unit)
    }
}

/// A `--speeds` list in the unit grammar of [`crate::units`], bare numbers
/// in `bare_unit`; each speed finite and not negative.
pub fn speed_list(flag: &str, list: &str, bare_unit: SpeedUnit) -> Result<Vec<Speed>, Failure> {
    let speeds = parse_speed_list(list, bare_unit)
        .with_context(|| format!("{flag} {list:?}"))
        .map_err(Failure::Input)?;
    if let Some(bad) = speeds.iter().find(|s| s.value < 0.0) {
        return Err(Failure::input(anyhow::anyhow!(
            "{flag}: speed {bad} is negative"
        )));
    }
    Ok(speeds)
}

/// The paper's nominal model, shipped with the project.
pub fn default_model_path() -> PathBuf {
    crate::pyenv::project_root().join("aircraft/xcell60/linear/paper-10mph.json")
}

/// Loads a model file, as an input error when it is bad.
pub fn load_model(path: &Path) -> Result<LinearModel, Failure> {
    LinearModel::load(path)
        .with_context(|| format!("model {}", path.display()))
        .map_err(Failure::Input)
}

/// Runs `f` on a rayon pool of `threads` threads (all cores when `None`).
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<T, Failure> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(Failure::input(anyhow::anyhow!(
                "--threads must be at least 1"
            )));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder.build().map_err(Failure::runtime)?;
    Ok(pool.install(f))
}
