//! The plant profile the host flies (`ideal` or `realistic`, see the
//! aircraft README) and the frame/integration rate pair: the controller's
//! frame rate, JSBSim's integration rate, and the sub-steps per frame that
//! follow from them.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// Which plant the host builds from the aircraft file.
/// `Default` is `Realistic`, the default for JSBSim plants.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// Commands straight to the rotor, rotor speed dictated: the plant the
    /// paper's designs were transplanted to.
    Ideal,
    /// Servos, a power-limited engine under an rpm governor, a thrust bound,
    /// no double-counted pitch damping, speed flap-back.
    #[default]
    Realistic,
}

impl Profile {
    pub fn as_str(self) -> &'static str {
        match self {
            Profile::Ideal => "ideal",
            Profile::Realistic => "realistic",
        }
    }

    /// The default JSBSim integration rate, Hz: the 1 kHz step the ideal
    /// plant was validated at.
    pub const DEFAULT_INTEGRATION_HZ: u32 = 1000;

    /// The controller's default frame rate on this profile, Hz: the ideal
    /// plant runs one JSBSim step per frame; a realistic flight computer
    /// of this class runs at 50-100 Hz.
    pub fn default_rate_hz(self) -> u32 {
        match self {
            Profile::Ideal => Self::DEFAULT_INTEGRATION_HZ,
            Profile::Realistic => 100,
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ProfileError {
    #[error("unknown plant profile {0:?} (ideal, realistic)")]
    Unknown(String),
    #[error("the integration rate {integration_hz} Hz is not an integer multiple of the controller rate {rate_hz} Hz")]
    NotAMultiple { rate_hz: u32, integration_hz: u32 },
    #[error("the controller rate {rate_hz} Hz and the integration rate {integration_hz} Hz must both be positive")]
    Zero { rate_hz: u32, integration_hz: u32 },
}

impl FromStr for Profile {
    type Err = ProfileError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ideal" => Ok(Profile::Ideal),
            "realistic" => Ok(Profile::Realistic),
            other => Err(ProfileError::Unknown(other.to_string())),
        }
    }
}

/// A controller frame rate and the JSBSim integration rate under it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stepping {
    pub rate_hz: u32,
    pub integration_hz: u32,
}

impl Stepping {
    /// Checks that `integration_hz` is a positive integer multiple of `rate_hz`.
    pub fn new(rate_hz: u32, integration_hz: u32) -> Result<Self, ProfileError> {
        if rate_hz == 0 || integration_hz == 0 {
            return Err(ProfileError::Zero {
                rate_hz,
                integration_hz,
            });
        }
        if !integration_hz.is_multiple_of(rate_hz) {
            return Err(ProfileError::NotAMultiple {
                rate_hz,
                integration_hz,
            });
        }
        Ok(Stepping {
            rate_hz,
            integration_hz,
        })
    }

    /// JSBSim steps per controller frame.
    pub fn substeps(self) -> u32 {
        self.integration_hz / self.rate_hz
    }

    /// The controller frame, s.
    pub fn frame_dt_s(self) -> f64 {
        1.0 / f64::from(self.rate_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_parse_and_print() {
        for p in [Profile::Ideal, Profile::Realistic] {
            assert_eq!(p.as_str().parse::<Profile>(), Ok(p));
        }
        let err = "real".parse::<Profile>().unwrap_err().to_string();
        assert!(err.contains("\"real\""), "{err}");
    }

    #[test]
    fn the_integration_rate_must_be_a_multiple_of_the_frame_rate() {
        let s = Stepping::new(100, 1000).unwrap();
        assert_eq!(s.substeps(), 10);
        assert_eq!(s.frame_dt_s(), 0.01);
        assert_eq!(Stepping::new(1000, 1000).unwrap().substeps(), 1);
        let err = Stepping::new(300, 1000).unwrap_err().to_string();
        assert!(err.contains("300") && err.contains("1000"), "{err}");
        assert!(Stepping::new(0, 1000).is_err());
        assert!(Stepping::new(2000, 1000).is_err());
    }
}
