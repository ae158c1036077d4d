//! Sweeps: one scenario flown over a grid and a Monte Carlo of its fields
//! and of the plant's parameters, sharded over processes or a Slurm job
//! array, merged into one report.
//!
//! - [`file`]     — the `heli-sweep/1` file (below) read and checked;
//! - [`value`]    — axis values: quantities with units, numbers, draws;
//! - [`path`]     — a dotted path (`disturbance.0.u`) set in a scenario's TOML;
//! - [`perturb`]  — the plant parameter perturbations of a case;
//! - [`plan`]     — the deterministic case list, each case's scenario;
//! - [`criteria`] — pass or fail of one flown case;
//! - [`record`]   — one case's JSON line, a results directory read back;
//! - [`exec`]     — one shard's cases flown in parallel, resumable;
//! - [`report`]   — shards merged into `sweep.md`, `sweep.json` and figures.
//!
//! # The `heli-sweep/1` file
//!
//! ```toml
//! format = "heli-sweep/1"                 # required, exactly this
//! name = "envelope"                       # required: names the results; at
//!                                         # most 128 bytes, no control characters
//! scenario = "../scenarios/jsbsim-de-10mph.toml"  # the base scenario, relative
//!                                         # to this file's directory
//! seed = 1                                # required when an axis is random
//! cases = 100                             # random draws per grid cell (default 1)
//!
//! [[axis]]                                # a grid: every value, in order
//! path = "trim.speed"
//! grid = ["4 mph", "10 mph", "16 mph"]
//!
//! [[axis]]                                # uniform between low and high
//! path = "initial.u"
//! random = "uniform"
//! low = "-5 mph"
//! high = "5 mph"                          # any unit of low's dimension
//!
//! [[axis]]                                # integers when low and high are
//! path = "noise.seed"
//! random = "uniform"
//! low = 0
//! high = 1000000
//!
//! [[axis]]                                # normal, redrawn outside the
//! path = "plant.mass_scale"               # optional [low, high]
//! random = "normal"
//! mean = 1.0
//! std = 0.05
//! low = 0.8
//! high = 1.2
//!
//! [[axis]]                                # one of the values, equally likely
//! path = "disturbance.0.u"
//! random = "choice"
//! values = ["-2 m/s", "0 m/s", "2 m/s"]
//!
//! [criteria]                              # what a passing case is
//! stops = ["completed"]                   # allowed stop reasons (default this:
//!                                         # no divergence, no limit cycle, no failure)
//! settling_s = { u = 6.0, w = 6.0 }       # each state settled within, s
//! max_peak = { q = "0.6 rad/s" }          # peak |error| of a state at most
//! ```
//!
//! Paths are scenario fields as the scenario file spells them, dotted, with
//! array elements by index (`disturbance.0.u`: the first `[[disturbance]]`'s
//! `u`); values are written as the scenario field wants them (a quantity
//! with its unit, a bare number, an integer) and checked by the scenario's
//! own loader, so a case gets exactly the checks and units of a scenario
//! file. A path that is no scenario field, a value the field refuses (a
//! unit of the wrong dimension) and an index past the base scenario's array
//! are errors naming the axis, and so are random bounds that are no
//! longer numbers once in the first bound's unit, or whose span (uniform)
//! or spread (normal) would draw beyond f64. The paths `plant.<name>` of [`perturb`]
//! (`mass_scale`, `iyy_scale`, `cg_x_m`, `servo_lag_scale`,
//! `rotor_rpm_scale`) are not scenario fields: they perturb the plant.
//!
//! # The case list
//!
//! The grid axes span the cells (first axis slowest); every cell has `cases`
//! draws of the random axes. Case `i` is cell `i / cases`, draw
//! `j = i % cases`. Draw `j` comes from its own generator, ChaCha8 seeded
//! with `seed` on stream `j`, the random axes drawing in file order: case
//! `i` is the same on every machine and in every shard, whoever computes
//! it, and every cell sees the same draws (common random numbers, so cells
//! differ by their grid values alone). Shard `I/N` (`0 <= I < N`) flies the
//! cases with `i % N == I`.
//!
//! # What depends on the sharding
//!
//! Nothing: a case's metrics are the same bit for bit whatever the shard,
//! the worker count or the order. On a linear plant a run starts from its
//! model alone. On JSBSim a worker flies many cases on one host ([`exec`]),
//! and the host starts every trim, linearization and reset from a freshly
//! loaded JSBSim (the protocol's `reset`, `src/link/protocol.rs`), since
//! JSBSim keeps state no property restores (FGRotor's induced inflow): a
//! case's trim depends on its speed and perturbation alone, its run on
//! that trim and its own set-up (`tests/sweep_jsbsim.rs` checks three
//! shards against one worker pair, bit for bit).
//!
//! # Plant perturbations
//!
//! The `plant.*` axes ([`perturb`]) need a JSBSim base scenario. Every
//! value an axis can take (each grid or choice value, a uniform's or a
//! bounded normal's bounds) must lie within the host's range of that
//! field, or the sweep is refused when it is planned (`heli sweep plan`
//! and `run` exit 2 naming the axis and the range); a normal without
//! bounds is refused too. A case trims the host with its perturbation and
//! resets it so at every run: it starts from the perturbed plant's own
//! trim, and its law regulates about that trim (the flown trim, as every
//! run's, [`crate::run::resolve`]), so the case measures what the
//! perturbed dynamics do to the design, with no trim error. Each case's
//! line records the trim it flew (`trim`: speed, residual, controls,
//! perturbation).
//!
//! # Results directory
//!
//! `heli sweep run FILE --out DIR` writes `DIR/plan.json` (the sweep's
//! identity, case count, axes and criteria; the same from every shard) and
//! appends one JSON line per finished case to `DIR/shard-I-of-N.jsonl` (see
//! [`record`]), kept logs in `DIR/logs/`. `heli sweep report DIR...` reads
//! them back. The identity (`sweep_id`) hashes the sweep file, the base
//! scenario and the contents of the files they name (models, gains, a
//! schedule and its point models, the JSBSim aircraft's XML and the
//! host's Python sources), and of
//! those that each cell's scenario reads where a grid or choice value
//! names a file or an aircraft (a schedule per cell with its point
//! models): a run into a directory of results from before such a file
//! was edited is refused (exit 2), not mixed in. The report keeps a short
//! summary per case and reads each case's line back from its shard file
//! when it writes `sweep.json`, so its memory grows by a few hundred bytes
//! per case. A report it cannot write (a figure, `sweep.md`,
//! `sweep.json`) is an error naming the file, exit 3.

pub mod criteria;
pub mod exec;
pub mod file;
pub mod path;
pub mod perturb;
pub mod plan;
pub mod record;
pub mod report;
pub mod value;

pub use file::{SweepError, SweepFile};
pub use plan::{Case, Plan};
