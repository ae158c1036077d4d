//! The lockstep socket link to the JSBSim host process
//! (`scripts/jsbsim_host.py`, Python, where JSBSim lives).
//!
//! - [`protocol`] — the wire protocol (its normative text) and message types;
//! - [`frame`] — the allocation-free binary step frame and where a message ends;
//! - [`host`] — spawning the host from the venv in a private socket
//!   directory, its stderr, killing it on drop;
//! - [`session`] — the async [`Session`]: handshake, trim, linearize, reset,
//!   step, bench, bye, each under a timeout;
//! - [`blocking`] — the same session behind a synchronous facade;
//! - [`linear`] — turning a linearization into `heli::model` files;
//! - [`profile`] — the plant profile and the frame/integration rates;
//! - [`perturbation`] — plant perturbations for sweeps;
//! - [`error`] — [`LinkError`].

pub mod blocking;
pub mod error;
pub mod frame;
pub mod host;
pub mod linear;
pub mod operating_point;
pub mod perturbation;
pub mod profile;
pub mod protocol;
pub mod session;

pub use blocking::BlockingSession;
pub use error::{LinkError, StderrTail};
pub use host::{spin_suits, Fault, FaultMode, HostConfig};
pub use operating_point::{trim_and_linearize, OperatingModels, OperatingPointError};
pub use perturbation::{PerturbationError, PlantPerturbation};
pub use profile::{Profile, ProfileError, Stepping};
pub use protocol::{Commands, State, TrimRequest};
pub use session::{HostTrim, Session, Timeouts};
