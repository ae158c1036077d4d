//! Why the optimizer refused to run: invalid settings or an invalid problem.

use thiserror::Error;

/// A setting or a problem definition the solver cannot work with.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptimError {
    #[error("population size {population_size} is too small: DE/rand/1 needs at least 4 vectors")]
    PopulationTooSmall { population_size: usize },
    #[error("population of {population_size} vectors of dimension {dim} does not fit in memory")]
    PopulationTooLarge { population_size: usize, dim: usize },
    #[error("mutation factor F = {mutation_factor} must lie in (0, 2]")]
    MutationFactor { mutation_factor: f64 },
    #[error("crossover rate CR = {crossover_rate} must lie in [0, 1]")]
    CrossoverRate { crossover_rate: f64 },
    #[error("target cost {target_cost} is not a number")]
    TargetCost { target_cost: f64 },
    #[error(
        "stall generations must be at least 1 (got 0); leave it unset to disable the stall rule"
    )]
    ZeroStallGenerations,
    #[error("the problem has no variables (dim = 0)")]
    ZeroDimension,
    #[error("the problem has dim = {dim} but {bounds} bounds")]
    BoundsLength { dim: usize, bounds: usize },
    #[error(
        "bound {index} = [{lower}, {upper}] must be finite with a finite width and lower < upper"
    )]
    Bound {
        index: usize,
        lower: f64,
        upper: f64,
    },
}
