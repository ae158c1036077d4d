//! heli-cosim: robust helicopter cruise-controller design by differential
//! evolution, proven on a JSBSim plant.
//!
//! Module map (each module's own doc says what it owns):
//!
//! - [`units`]   — quantities whose unit is part of the value (speeds).
//! - [`input`]   — reading the files a user names: regular files under a size cap.
//! - [`number`]  — measured numbers as plain decimals for people to read.
//! - [`model`]   — the linear-model file format (`x' = A x + B u`, with the
//!   perturbation structure `E`, `H` of the stability radius).
//! - [`control`] — control numerics: Riccati/LQR, H∞ norm and complex stability
//!   radius, pole regions, capped eigenvalue solvers.
//! - [`optim`]   — differential evolution over a generic constrained problem,
//!   with observers for progress and history.
//! - [`design`]  — the paper's design problem and study (LQR1, LQR2, DEFC, DE),
//!   gains files.
//! - [`pyenv`]   — the project-managed Python virtual environment.
//! - [`link`]    — the lockstep socket link to the JSBSim host process.
//! - [`shown`]   — outside text in messages: escaped and cut short.
//! - [`sim`]     — linear simulation, scenarios, gain schedules, control law.
//! - [`log`]     — the MCAP run-log schema, writer and reader.
//! - [`run`]     — flying scenarios: controller resolution, the JSBSim plant, logging, batches.
//! - [`plot`]    — time-history figures of a run, rendered to PNG/SVG.
//! - [`replay`]  — a run log against its linear prediction and re-simulated models.
//! - [`study`]   — `heli study paper`: the whole study and its report.
//! - [`sweep`]   — sweeps: grid and Monte Carlo cases of a scenario, sharded, merged.
//! - [`validate`] — `heli validate`: a controller over speeds × offsets × rates, margins on the plant.
//! - [`cli`]     — the `heli` command line, one file per subcommand.
//!
//! Failure: outside input (a file, a packet, a flag, a host's behaviour)
//! never panics; it is an `Err` of the owning module's error enum. The
//! crate denies `unwrap` outside tests (below); the `expect`s that remain
//! each name an invariant of this crate's own making (a value it built
//! serializes, a static template parses, a piped child has its pipes), not
//! a property of what a user gave it.

#![cfg_attr(not(test), deny(clippy::unwrap_used))]

pub mod cli;
pub mod control;
pub mod design;
pub mod input;
pub mod link;
pub mod log;
pub mod model;
pub mod number;
pub mod optim;
pub mod plot;
pub mod pyenv;
pub mod replay;
pub mod run;
pub mod shown;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod units;
pub mod validate;
